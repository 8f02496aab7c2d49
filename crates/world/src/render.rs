//! SVG pictures of a world, with overlays (paths, points, circles, covariance ellipses, text)
//! for the evaluation pictures.
//!
//! World frame → picture: `X = (x − min_x + margin)·px_per_m`, `Y = (max_y − y + margin)·px_per_m`
//! (y up in the world, down in SVG). Overlay sizes are in metres unless named `_px`.
//!
//! ```
//! # use nlslam_world::{render::{WorldSvg, RenderStyle}, World, Generator, GeneratorKind, Polygon};
//! # use nalgebra::{Point2, Matrix2};
//! # let mut w = World::new("w", Generator { kind: GeneratorKind::Manual, version: "t".into(), seed: None, source: None });
//! # w.obstacles.push(Polygon::rect([0.0, 0.0], [4.0, 0.1]));
//! let mut svg = WorldSvg::new(&w, &RenderStyle::default());
//! svg.polyline(&[Point2::new(0.5, 0.5), Point2::new(3.0, 1.0)], "#d62728", 0.05);
//! svg.covariance_ellipse(Point2::new(2.0, 1.0), &Matrix2::new(0.04, 0.0, 0.0, 0.01), 2.0, "#1f77b4");
//! assert!(svg.finish().starts_with("<svg"));
//! ```

use crate::model::{World, WorldError};
use nalgebra::{Matrix2, Point2};
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// Look of the picture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderStyle {
    /// Scale, pixels per metre. Default 50.
    pub px_per_m: f64,
    /// Blank border around the world, metres. Default 0.5.
    pub margin_m: f64,
    /// Font size of object labels, pixels. Default 9.
    pub label_px: f64,
    /// Font size of room names, pixels. Default 12.
    pub room_label_px: f64,
    /// Draw object labels. Default true.
    pub object_labels: bool,
    /// Draw room outlines and names. Default true.
    pub rooms: bool,
    /// Wall fill colour. Default `#333333`.
    pub wall_colour: String,
    /// Blocking object fill colour. Default `#8c6d46`.
    pub object_colour: String,
    /// Non-blocking object fill colour (rugs, doors, pictures). Default `#c9b79c`.
    pub soft_object_colour: String,
    /// Doorway colour. Default `#2ca02c`.
    pub doorway_colour: String,
}

impl Default for RenderStyle {
    fn default() -> Self {
        RenderStyle {
            px_per_m: 50.0,
            margin_m: 0.5,
            label_px: 9.0,
            room_label_px: 12.0,
            object_labels: true,
            rooms: true,
            wall_colour: "#333333".into(),
            object_colour: "#8c6d46".into(),
            soft_object_colour: "#c9b79c".into(),
            doorway_colour: "#2ca02c".into(),
        }
    }
}

/// An SVG picture of a world that overlays can be added to.
pub struct WorldSvg {
    min: [f64; 2],
    max: [f64; 2],
    style: RenderStyle,
    base: String,
    overlay: String,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

impl WorldSvg {
    /// Draw `world` (rooms, walls, doorways, objects with labels).
    pub fn new(world: &World, style: &RenderStyle) -> WorldSvg {
        let (lo, hi) = world
            .bounds()
            .map(|(a, b)| ([a.x, a.y], [b.x, b.y]))
            .unwrap_or(([0.0, 0.0], [1.0, 1.0]));
        let mut svg = WorldSvg {
            min: lo,
            max: hi,
            style: style.clone(),
            base: String::new(),
            overlay: String::new(),
        };
        let s = &style;
        let mut b = String::new();
        if s.rooms {
            for r in &world.rooms {
                let _ = writeln!(
                    b,
                    r##"<polygon points="{}" fill="#f7f7f2" stroke="#bbbbbb" stroke-width="1"/>"##,
                    svg.points(r.polygon.points())
                );
            }
        }
        for p in &world.obstacles {
            let _ = writeln!(
                b,
                r#"<polygon points="{}" fill="{}"/>"#,
                svg.points(p.points()),
                s.wall_colour
            );
        }
        for d in &world.doorways {
            let [a, c] = d.segment;
            let (a, c) = (
                svg.px(Point2::new(a[0], a[1])),
                svg.px(Point2::new(c[0], c[1])),
            );
            let _ = writeln!(
                b,
                r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{}" stroke-width="2" stroke-dasharray="4 2"/>"#,
                a.0, a.1, c.0, c.1, s.doorway_colour
            );
        }
        // Non-blocking objects underneath, blocking ones on top.
        for blocking in [false, true] {
            for o in world.objects.iter().filter(|o| o.blocking == blocking) {
                let fill = if o.blocking {
                    &s.object_colour
                } else {
                    &s.soft_object_colour
                };
                let _ = writeln!(
                    b,
                    r##"<polygon points="{}" fill="{}" fill-opacity="0.85" stroke="#222222" stroke-width="0.5"><title>#{} {}</title></polygon>"##,
                    svg.points(o.footprint().points()),
                    fill,
                    o.id,
                    esc(&o.label())
                );
            }
        }
        if s.rooms {
            for r in &world.rooms {
                let c = svg.px(r.polygon.centroid());
                let _ = writeln!(
                    b,
                    r##"<text x="{:.1}" y="{:.1}" font-family="sans-serif" font-size="{}" fill="#999999" text-anchor="middle">{}</text>"##,
                    c.0,
                    c.1,
                    s.room_label_px,
                    esc(&r.name)
                );
            }
        }
        if s.object_labels {
            for o in world.objects.iter().filter(|o| o.category != "door") {
                let c = svg.px(o.center());
                let _ = writeln!(
                    b,
                    r##"<text x="{:.1}" y="{:.1}" font-family="sans-serif" font-size="{}" fill="#000000" text-anchor="middle">{} #{}</text>"##,
                    c.0,
                    c.1 + s.label_px / 3.0,
                    s.label_px,
                    esc(&o.category),
                    o.id
                );
            }
        }
        svg.base = b;
        svg
    }

    /// Picture coordinates (pixels) of a world point.
    pub fn px(&self, p: Point2<f64>) -> (f64, f64) {
        let s = &self.style;
        (
            (p.x - self.min[0] + s.margin_m) * s.px_per_m,
            (self.max[1] - p.y + s.margin_m) * s.px_per_m,
        )
    }

    fn points(&self, pts: impl Iterator<Item = Point2<f64>>) -> String {
        let v: Vec<String> = pts
            .map(|p| {
                let (x, y) = self.px(p);
                format!("{x:.1},{y:.1}")
            })
            .collect();
        v.join(" ")
    }

    fn m(&self, metres: f64) -> f64 {
        metres * self.style.px_per_m
    }

    /// A polyline (e.g. a trajectory), `width_m` wide.
    pub fn polyline(&mut self, pts: &[Point2<f64>], colour: &str, width_m: f64) {
        let p = self.points(pts.iter().copied());
        let _ = writeln!(
            self.overlay,
            r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="{:.2}" stroke-linejoin="round"/>"#,
            p,
            esc(colour),
            self.m(width_m)
        );
    }

    /// A filled dot of radius `radius_m`.
    pub fn point(&mut self, p: Point2<f64>, colour: &str, radius_m: f64) {
        let (x, y) = self.px(p);
        let _ = writeln!(
            self.overlay,
            r#"<circle cx="{x:.1}" cy="{y:.1}" r="{:.2}" fill="{}"/>"#,
            self.m(radius_m),
            esc(colour)
        );
    }

    /// A circle outline of radius `radius_m` (e.g. a success radius).
    pub fn circle(&mut self, c: Point2<f64>, radius_m: f64, colour: &str, width_m: f64) {
        let (x, y) = self.px(c);
        let _ = writeln!(
            self.overlay,
            r#"<circle cx="{x:.1}" cy="{y:.1}" r="{:.2}" fill="none" stroke="{}" stroke-width="{:.2}"/>"#,
            self.m(radius_m),
            esc(colour),
            self.m(width_m)
        );
    }

    /// The `n_sigma` ellipse of a 2×2 position covariance (m²) centred at `mean`. Ignored when
    /// the matrix is not finite; negative eigenvalues are clamped to 0.
    pub fn covariance_ellipse(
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
        let (i, j) = if eig.eigenvalues[0] >= eig.eigenvalues[1] {
            (0, 1)
        } else {
            (1, 0)
        };
        let rx = n_sigma * eig.eigenvalues[i].max(0.0).sqrt();
        let ry = n_sigma * eig.eigenvalues[j].max(0.0).sqrt();
        let v = eig.eigenvectors.column(i);
        // SVG rotates clockwise on screen (y down): negate the world angle.
        let deg = -v[1].atan2(v[0]).to_degrees();
        let (x, y) = self.px(mean);
        let _ = writeln!(
            self.overlay,
            r#"<ellipse cx="{x:.1}" cy="{y:.1}" rx="{:.2}" ry="{:.2}" transform="rotate({deg:.2} {x:.1} {y:.1})" fill="{}" fill-opacity="0.15" stroke="{}" stroke-width="1"/>"#,
            self.m(rx),
            self.m(ry),
            esc(colour),
            esc(colour)
        );
    }

    /// A pose arrow: a dot at `p` and a line `length_m` long along `yaw_rad`.
    pub fn pose(&mut self, p: Point2<f64>, yaw_rad: f64, colour: &str, length_m: f64) {
        let q = p + nalgebra::Vector2::new(yaw_rad.cos(), yaw_rad.sin()) * length_m;
        self.point(p, colour, length_m / 4.0);
        let (a, b) = (self.px(p), self.px(q));
        let _ = writeln!(
            self.overlay,
            r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{}" stroke-width="2"/>"#,
            a.0,
            a.1,
            b.0,
            b.1,
            esc(colour)
        );
    }

    /// Text at `p`, `size_px` high.
    pub fn text(&mut self, p: Point2<f64>, text: &str, colour: &str, size_px: f64) {
        let (x, y) = self.px(p);
        let _ = writeln!(
            self.overlay,
            r#"<text x="{x:.1}" y="{y:.1}" font-family="sans-serif" font-size="{size_px}" fill="{}">{}</text>"#,
            esc(colour),
            esc(text)
        );
    }

    /// Picture size in pixels `(width, height)`.
    pub fn size_px(&self) -> (f64, f64) {
        let s = &self.style;
        (
            (self.max[0] - self.min[0] + 2.0 * s.margin_m) * s.px_per_m,
            (self.max[1] - self.min[1] + 2.0 * s.margin_m) * s.px_per_m,
        )
    }

    /// The SVG document.
    pub fn finish(&self) -> String {
        let (w, h) = self.size_px();
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w:.0}\" height=\"{h:.0}\" viewBox=\"0 0 {w:.1} {h:.1}\">\n<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n{}{}</svg>\n",
            self.base, self.overlay
        )
    }

    /// Write the SVG atomically.
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> Result<(), WorldError> {
        crate::model::write_atomic(path.as_ref(), self.finish().as_bytes())
    }
}
