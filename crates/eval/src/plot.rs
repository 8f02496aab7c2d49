//! Scaffolding shared by the SVG plots ([`crate::report::plot_methods`],
//! [`crate::sweep::plot_axis`]): a plot frame in pixels with a `[0, 1]` y axis (grid lines and
//! tick labels every 0.2), interval whiskers, the colour cycle, and text drawn as SVG `<text>`
//! without font metrics (no system font needed).

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// An SVG drawing area.
pub(crate) type Svg<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// Font size of all plot text, pixels.
const TEXT_PX: u32 = 12;
/// Tick labels on the y axis: `0, 1/Y_TICKS, …, 1`.
const Y_TICKS: i32 = 5;
/// Length of the y tick labels' offset from the axis, pixels.
const TICK_LABEL_GAP_PX: i32 = 6;
/// Grid line colour.
const GRID: RGBColor = RGBColor(220, 220, 220);

/// The colour cycle (matplotlib's tab10 order).
pub(crate) const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// A drawing error as text.
pub(crate) fn err(e: DrawingAreaErrorKind<std::io::Error>) -> String {
    e.to_string()
}

/// Text at `(x, y)` anchored by `h`, `v`.
pub(crate) fn text(
    s: String,
    x: i32,
    y: i32,
    h: HPos,
    v: VPos,
) -> Text<'static, (i32, i32), String> {
    Text::new(
        s,
        (x, y),
        ("sans-serif", TEXT_PX)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(h, v)),
    )
}

/// The plot area inside the margins, pixels: left, right, top, bottom.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    /// Left edge.
    pub l: i32,
    /// Right edge.
    pub r: i32,
    /// Top edge.
    pub t: i32,
    /// Bottom edge (the x axis).
    pub b: i32,
}

impl Frame {
    /// The frame of a `w × h` picture with margins left, right, top, bottom.
    pub fn new(size: (u32, u32), margins: [i32; 4]) -> Frame {
        let [ml, mr, mt, mb] = margins;
        Frame {
            l: ml,
            r: size.0 as i32 - mr,
            t: mt,
            b: size.1 as i32 - mb,
        }
    }

    /// Pixel row of a value in `[0, 1]` (clamped).
    pub fn py(&self, y: f64) -> i32 {
        self.b - (y.clamp(0.0, 1.0) * (self.b - self.t) as f64).round() as i32
    }

    /// White background, the `[0, 1]` y grid with tick labels, then the axes over it.
    pub fn draw_unit_axes(&self, root: &Svg<'_>) -> Result<(), String> {
        root.fill(&WHITE).map_err(err)?;
        for k in 0..=Y_TICKS {
            let y = f64::from(k) / f64::from(Y_TICKS);
            let yy = self.py(y);
            root.draw(&PathElement::new(
                vec![(self.l, yy), (self.r, yy)],
                GRID.stroke_width(1),
            ))
            .map_err(err)?;
            root.draw(&text(
                format!("{y:.1}"),
                self.l - TICK_LABEL_GAP_PX,
                yy,
                HPos::Right,
                VPos::Center,
            ))
            .map_err(err)?;
        }
        root.draw(&PathElement::new(
            vec![(self.l, self.t), (self.l, self.b), (self.r, self.b)],
            BLACK.stroke_width(1),
        ))
        .map_err(err)
    }
}

/// A vertical interval whisker at column `x` from value `lo` to `hi` with caps `cap_px` wide on
/// each side.
pub(crate) fn whisker(
    root: &Svg<'_>,
    f: &Frame,
    x: i32,
    [lo, hi]: [f64; 2],
    cap_px: i32,
    style: ShapeStyle,
) -> Result<(), String> {
    let (lo, hi) = (f.py(lo), f.py(hi));
    for seg in [
        vec![(x, lo), (x, hi)],
        vec![(x - cap_px, lo), (x + cap_px, lo)],
        vec![(x - cap_px, hi), (x + cap_px, hi)],
    ] {
        root.draw(&PathElement::new(seg, style)).map_err(err)?;
    }
    Ok(())
}
