//! Qualitative pictures of one episode, as in the paper's figures: the world, the reference
//! (ground-truth) path, the agent's path, the start and the goal, and — from an agent trace
//! (`nlslam-trace/1`, written by `nlslam run --trace`) — the inferred waypoints and landmarks
//! with their 2σ covariance ellipses at chosen steps.
//!
//! Two outputs share one drawing routine ([`draw_episode`] over the [`Canvas`] trait): SVG via
//! the world crate's [`WorldSvg`] (with text labels), and PNG ([`render_episode_png`]) drawn
//! with plotters' bitmap backend in the same picture frame (same size, same world → pixel
//! transform, same colours) but **without text**: the repository ships no font and plotters
//! needs font bytes to draw glyphs, so labels (object names, `w3@120` waypoint tags) are left
//! to the SVG.

use nalgebra::{Matrix2, Point2, Vector2};
use nlslam_agent::TraceFile;
use nlslam_world::{RenderStyle, World, WorldSvg};
use plotters::prelude::*;

/// Colours of the overlays.
const REFERENCE: &str = "#2ca02c";
const AGENT: &str = "#1f77b4";
const GOAL: &str = "#d62728";
const WAYPOINT: &str = "#9467bd";
const LANDMARK: &str = "#ff7f0e";
/// Line widths and marker radii, metres.
const PATH_W_M: f64 = 0.06;
const MARK_M: f64 = 0.12;
/// Ellipses at this many standard deviations.
const N_SIGMA: f64 = 2.0;

/// What to draw over the world.
pub struct EpisodePicture<'a> {
    /// Reference path (world frame, m).
    pub reference_path: &'a [[f64; 2]],
    /// The agent's true positions.
    pub path: &'a [[f64; 2]],
    /// The goal.
    pub goal: [f64; 2],
    /// Optional agent trace.
    pub trace: Option<&'a TraceFile>,
    /// Trace steps whose estimates are drawn (empty: the last step).
    pub steps: &'a [usize],
}

fn pts(p: &[[f64; 2]]) -> Vec<Point2<f64>> {
    p.iter().map(|q| Point2::new(q[0], q[1])).collect()
}

/// What an episode picture is drawn on: the overlay primitives of [`WorldSvg`], in world
/// coordinates (metres) with sizes in metres unless named `_px`.
pub trait Canvas {
    /// A polyline `width_m` wide.
    fn polyline(&mut self, pts: &[Point2<f64>], colour: &str, width_m: f64);
    /// A filled dot.
    fn point(&mut self, p: Point2<f64>, colour: &str, radius_m: f64);
    /// A circle outline.
    fn circle(&mut self, c: Point2<f64>, radius_m: f64, colour: &str, width_m: f64);
    /// The `n_sigma` ellipse of a 2×2 position covariance (m²).
    fn covariance_ellipse(
        &mut self,
        mean: Point2<f64>,
        cov: &Matrix2<f64>,
        n_sigma: f64,
        colour: &str,
    );
    /// A pose arrow `length_m` long.
    fn pose(&mut self, p: Point2<f64>, yaw_rad: f64, colour: &str, length_m: f64);
    /// A text label (canvases without a font skip it).
    fn text(&mut self, p: Point2<f64>, text: &str, colour: &str, size_px: f64);
}

impl Canvas for WorldSvg {
    fn polyline(&mut self, pts: &[Point2<f64>], colour: &str, width_m: f64) {
        WorldSvg::polyline(self, pts, colour, width_m)
    }
    fn point(&mut self, p: Point2<f64>, colour: &str, radius_m: f64) {
        WorldSvg::point(self, p, colour, radius_m)
    }
    fn circle(&mut self, c: Point2<f64>, radius_m: f64, colour: &str, width_m: f64) {
        WorldSvg::circle(self, c, radius_m, colour, width_m)
    }
    fn covariance_ellipse(
        &mut self,
        mean: Point2<f64>,
        cov: &Matrix2<f64>,
        n_sigma: f64,
        colour: &str,
    ) {
        WorldSvg::covariance_ellipse(self, mean, cov, n_sigma, colour)
    }
    fn pose(&mut self, p: Point2<f64>, yaw_rad: f64, colour: &str, length_m: f64) {
        WorldSvg::pose(self, p, yaw_rad, colour, length_m)
    }
    fn text(&mut self, p: Point2<f64>, text: &str, colour: &str, size_px: f64) {
        WorldSvg::text(self, p, text, colour, size_px)
    }
}

/// The SVG document.
pub fn render_episode(world: &World, pic: &EpisodePicture<'_>) -> String {
    let mut svg = WorldSvg::new(world, &RenderStyle::default());
    draw_episode(&mut svg, pic);
    svg.finish()
}

/// Draw the overlays of `pic` (paths, start, goal, trace estimates) on `svg`.
pub fn draw_episode(svg: &mut impl Canvas, pic: &EpisodePicture<'_>) {
    svg.polyline(&pts(pic.reference_path), REFERENCE, PATH_W_M);
    svg.polyline(&pts(pic.path), AGENT, PATH_W_M);
    if let Some(s) = pic.path.first() {
        svg.point(Point2::new(s[0], s[1]), AGENT, MARK_M);
    }
    let goal = Point2::new(pic.goal[0], pic.goal[1]);
    svg.circle(goal, MARK_M * 2.0, GOAL, PATH_W_M);
    svg.point(goal, GOAL, MARK_M);
    if let Some(t) = pic.trace {
        let chosen: Vec<usize> = if pic.steps.is_empty() {
            t.trace.steps.last().map(|s| s.step).into_iter().collect()
        } else {
            pic.steps.to_vec()
        };
        for st in t.trace.steps.iter().filter(|s| chosen.contains(&s.step)) {
            for w in &st.waypoints {
                let m = Point2::new(w.mean[0], w.mean[1]);
                let c = Matrix2::new(
                    w.cov_xy[0][0],
                    w.cov_xy[0][1],
                    w.cov_xy[1][0],
                    w.cov_xy[1][1],
                );
                svg.covariance_ellipse(m, &c, N_SIGMA, WAYPOINT);
                svg.pose(m, w.mean[2], WAYPOINT, 0.4);
                svg.text(m, &format!("w{}@{}", w.index, st.step), WAYPOINT, 10.0);
            }
            for l in &st.landmarks {
                let m = Point2::new(l.mean[0], l.mean[1]);
                let c = Matrix2::new(l.cov[0][0], l.cov[0][1], l.cov[1][0], l.cov[1][1]);
                svg.covariance_ellipse(m, &c, N_SIGMA, LANDMARK);
                svg.point(m, LANDMARK, MARK_M * 0.6);
                svg.text(m, &l.label, LANDMARK, 9.0);
            }
            let p = st.estimated_pose;
            svg.pose(Point2::new(p.x_m, p.y_m), p.theta_rad, AGENT, 0.4);
        }
    }
}

/// Segments of the polygon that approximates an ellipse in a PNG.
const ELLIPSE_SEGMENTS: usize = 48;
/// Fill opacity of covariance ellipses (as in the SVG).
const ELLIPSE_FILL_ALPHA: f64 = 0.15;
/// Fill opacity of objects (as in the SVG).
const OBJECT_ALPHA: f64 = 0.85;
/// Line widths in pixels of the world's outlines and pose arrows (as in the SVG).
const ROOM_OUTLINE_PX: u32 = 1;
const DOORWAY_PX: u32 = 2;
const POSE_PX: u32 = 2;

/// `#rrggbb` → colour (black for anything else).
fn rgb(hex: &str) -> RGBColor {
    let h = hex.trim_start_matches('#');
    let c = |i: usize| {
        h.get(i..i + 2)
            .and_then(|s| u8::from_str_radix(s, 16).ok())
            .unwrap_or(0)
    };
    if h.len() == 6 {
        RGBColor(c(0), c(2), c(4))
    } else {
        BLACK
    }
}

/// A plotters drawing area in the picture frame of [`WorldSvg`] (same size and transform).
/// Keeps the first drawing error.
struct BitmapCanvas<'a> {
    area: DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>,
    min: [f64; 2],
    max: [f64; 2],
    style: RenderStyle,
    error: Option<String>,
}

impl BitmapCanvas<'_> {
    fn px(&self, p: Point2<f64>) -> (i32, i32) {
        let s = &self.style;
        (
            ((p.x - self.min[0] + s.margin_m) * s.px_per_m).round() as i32,
            ((self.max[1] - p.y + s.margin_m) * s.px_per_m).round() as i32,
        )
    }
    fn width_px(&self, metres: f64) -> u32 {
        (metres * self.style.px_per_m).round().max(1.0) as u32
    }
    fn draw<E: std::fmt::Display>(&mut self, r: Result<(), E>) {
        if let Err(e) = r {
            self.error.get_or_insert_with(|| e.to_string());
        }
    }
    fn polygon(&mut self, pts: impl Iterator<Item = Point2<f64>>, fill: ShapeStyle) {
        let v: Vec<(i32, i32)> = pts.map(|p| self.px(p)).collect();
        let r = self.area.draw(&Polygon::new(v, fill));
        self.draw(r);
    }
    fn path(&mut self, pts: impl Iterator<Item = Point2<f64>>, stroke: ShapeStyle) {
        let v: Vec<(i32, i32)> = pts.map(|p| self.px(p)).collect();
        let r = self.area.draw(&PathElement::new(v, stroke));
        self.draw(r);
    }
    /// The world underneath: rooms, walls, doorways, objects (as [`WorldSvg::new`], no text).
    fn world(&mut self, world: &World) {
        let s = self.style.clone();
        if s.rooms {
            for r in &world.rooms {
                self.polygon(r.polygon.points(), RGBColor(0xf7, 0xf7, 0xf2).filled());
                let closed = r.polygon.points().chain(r.polygon.points().take(1));
                self.path(
                    closed,
                    RGBColor(0xbb, 0xbb, 0xbb).stroke_width(ROOM_OUTLINE_PX),
                );
            }
        }
        for p in &world.obstacles {
            self.polygon(p.points(), rgb(&s.wall_colour).filled());
        }
        for d in &world.doorways {
            let [a, b] = d.segment;
            self.path(
                [Point2::new(a[0], a[1]), Point2::new(b[0], b[1])].into_iter(),
                rgb(&s.doorway_colour).stroke_width(DOORWAY_PX),
            );
        }
        for blocking in [false, true] {
            for o in world.objects.iter().filter(|o| o.blocking == blocking) {
                let fill = if blocking {
                    &s.object_colour
                } else {
                    &s.soft_object_colour
                };
                let f = o.footprint();
                self.polygon(f.points(), rgb(fill).mix(OBJECT_ALPHA).filled());
                let closed = f.points().chain(f.points().take(1));
                self.path(closed, RGBColor(0x22, 0x22, 0x22).stroke_width(1));
            }
        }
    }
}

impl Canvas for BitmapCanvas<'_> {
    fn polyline(&mut self, pts: &[Point2<f64>], colour: &str, width_m: f64) {
        let w = self.width_px(width_m);
        self.path(pts.iter().copied(), rgb(colour).stroke_width(w));
    }
    fn point(&mut self, p: Point2<f64>, colour: &str, radius_m: f64) {
        let r = self.width_px(radius_m);
        let c = self.px(p);
        let res = self.area.draw(&Circle::new(c, r, rgb(colour).filled()));
        self.draw(res);
    }
    fn circle(&mut self, c: Point2<f64>, radius_m: f64, colour: &str, width_m: f64) {
        let (r, w) = (self.width_px(radius_m), self.width_px(width_m));
        let c = self.px(c);
        let res = self
            .area
            .draw(&Circle::new(c, r, rgb(colour).stroke_width(w)));
        self.draw(res);
    }
    fn covariance_ellipse(
        &mut self,
        mean: Point2<f64>,
        cov: &Matrix2<f64>,
        n_sigma: f64,
        colour: &str,
    ) {
        if !cov.iter().all(|v| v.is_finite()) {
            return;
        }
        let sym = (cov + cov.transpose()) / 2.0;
        let eig = sym.symmetric_eigen();
        // Boundary points mean + n_sigma · V · diag(√λ) · (cos t, sin t).
        let axes: Vec<Vector2<f64>> = (0..2)
            .map(|k| eig.eigenvectors.column(k) * (n_sigma * eig.eigenvalues[k].max(0.0).sqrt()))
            .collect();
        let ring: Vec<Point2<f64>> = (0..=ELLIPSE_SEGMENTS)
            .map(|i| {
                let t = std::f64::consts::TAU * i as f64 / ELLIPSE_SEGMENTS as f64;
                mean + axes[0] * t.cos() + axes[1] * t.sin()
            })
            .collect();
        let c = rgb(colour);
        self.polygon(ring.iter().copied(), c.mix(ELLIPSE_FILL_ALPHA).filled());
        self.path(ring.into_iter(), c.stroke_width(1));
    }
    fn pose(&mut self, p: Point2<f64>, yaw_rad: f64, colour: &str, length_m: f64) {
        let q = p + Vector2::new(yaw_rad.cos(), yaw_rad.sin()) * length_m;
        self.point(p, colour, length_m / 4.0);
        self.path([p, q].into_iter(), rgb(colour).stroke_width(POSE_PX));
    }
    fn text(&mut self, _: Point2<f64>, _: &str, _: &str, _: f64) {
        // No font in the repository: labels are in the SVG only.
    }
}

/// The PNG file (bytes) of the same picture as [`render_episode`], without text, and its size
/// `(width, height)` in pixels (the SVG's `width` × `height`).
pub fn render_episode_png(
    world: &World,
    pic: &EpisodePicture<'_>,
) -> Result<(Vec<u8>, (u32, u32)), String> {
    let style = RenderStyle::default();
    let (w, h) = WorldSvg::new(world, &style).size_px();
    let size = (w.round().max(1.0) as u32, h.round().max(1.0) as u32);
    let (lo, hi) = world
        .bounds()
        .map(|(a, b)| ([a.x, a.y], [b.x, b.y]))
        .unwrap_or(([0.0, 0.0], [1.0, 1.0]));
    let mut rgb_buf = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let area = BitMapBackend::with_buffer(&mut rgb_buf, size).into_drawing_area();
        area.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut canvas = BitmapCanvas {
            area,
            min: lo,
            max: hi,
            style,
            error: None,
        };
        canvas.world(world);
        draw_episode(&mut canvas, pic);
        if let Some(e) = canvas.error {
            return Err(e);
        }
        canvas.area.present().map_err(|e| e.to_string())?;
    }
    let img = image::RgbImage::from_raw(size.0, size.1, rgb_buf)
        .ok_or_else(|| "picture buffer has the wrong size".to_string())?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    Ok((png, size))
}
