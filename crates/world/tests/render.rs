//! SVG rendering of the shipped worlds and overlays.

use nalgebra::{Matrix2, Point2};
use nlslam_world::*;

#[test]
fn renders_world_with_overlays() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../worlds/house_00.json");
    let w = World::load(&path).unwrap();
    let mut svg = WorldSvg::new(&w, &RenderStyle::default());
    svg.polyline(&[Point2::new(1.0, 1.0), Point2::new(2.0, 2.0)], "red", 0.05);
    svg.point(Point2::new(1.0, 1.0), "blue", 0.1);
    svg.circle(Point2::new(2.0, 2.0), 1.0, "green", 0.02);
    svg.covariance_ellipse(
        Point2::new(3.0, 3.0),
        &Matrix2::new(0.09, 0.0, 0.0, 0.01),
        1.0,
        "#1f77b4",
    );
    svg.text(Point2::new(1.0, 1.0), "start <here>", "black", 10.0);
    let s = svg.finish();
    assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
    // One polygon per obstacle, room and object.
    let polys = s.matches("<polygon").count();
    assert_eq!(polys, w.obstacles.len() + w.rooms.len() + w.objects.len());
    assert!(s.contains("television"));
    assert!(s.contains("start &lt;here&gt;"));
    // Ellipse radii: 1σ of 0.09 and 0.01 m² = 0.3 and 0.1 m = 15 and 5 px at 50 px/m.
    assert!(
        s.contains(r#"rx="15.00" ry="5.00""#),
        "{}",
        s.lines().find(|l| l.contains("ellipse")).unwrap()
    );
    let dir = tempfile::tempdir().unwrap();
    svg.save(dir.path().join("w.svg")).unwrap();
    assert!(std::fs::metadata(dir.path().join("w.svg")).unwrap().len() > 1000);
}
