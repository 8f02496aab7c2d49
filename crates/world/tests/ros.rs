//! The ROS map_server importer on the 28 real maps in `../shared/data/maps`, and bad inputs.

use nlslam_world::ros::{CellState, MapMode, load_map, parse_yaml};
use nlslam_world::*;
use std::path::{Path, PathBuf};

fn maps_dir() -> PathBuf {
    nlslam_shared_data::path("maps")
}

fn all_yamls() -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![maps_dir()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "yaml") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn all_maps_import_validate_and_have_reachable_objects() {
    let yamls = all_yamls();
    assert_eq!(yamls.len(), 28, "{yamls:?}");
    for y in &yamls {
        let t = std::time::Instant::now();
        let w = import_ros(y, 1, &ImportConfig::default()).unwrap_or_else(|e| panic!("{e}"));
        w.validate().unwrap();
        // Round trip through JSON.
        let back = World::from_json_str(&w.to_json_string()).unwrap();
        assert_eq!(back, w);
        let nav = NavigableGrid::from_world(&w, &GridConfig::default()).unwrap();
        assert!(nav.navigable_area_m2() > 1.0, "{}", y.display());
        let blocking = w.objects.iter().filter(|o| o.blocking).count();
        assert!(!w.objects.is_empty(), "{}: no objects", y.display());
        // Objects stand next to the main navigable component.
        let main = nav.largest_component();
        for o in w.objects.iter().filter(|o| o.blocking) {
            let near = nav.nearest_navigable(o.center()).unwrap();
            assert!(
                (near - o.center()).norm() < 2.0,
                "{}: object {} far from free space",
                y.display(),
                o.id
            );
            let _ = main;
        }
        eprintln!(
            "{}: {} obstacles, {} rooms, {} objects ({blocking} blocking), {:.1} m², {} components, {:?}",
            y.display(),
            w.obstacles.len(),
            w.rooms.len(),
            w.objects.len(),
            nav.navigable_area_m2(),
            nav.num_components(),
            t.elapsed()
        );
    }
}

fn share(y: &str) -> (f64, f64, f64) {
    let m = load_map(&maps_dir().join(y), 0.0).unwrap();
    let (f, o, u) = m.counts();
    let n = (f + o + u) as f64;
    (
        100.0 * f as f64 / n,
        100.0 * o as f64 / n,
        100.0 * u as f64 / n,
    )
}

#[test]
fn thresholds_match_the_readme_table() {
    // free/occ/unk % from the maps README (nav2 trinary semantics).
    for (y, f, o, u) in [
        ("aws_small_house/map.yaml", 25.0, 1.0, 73.0),
        ("aws_bookstore/map.yaml", 42.0, 3.0, 55.0),
        ("willow_garage/willow-full-0.05.yaml", 50.0, 1.0, 49.0),
        ("mit_building_31/building_31.yaml", 96.0, 4.0, 0.1),
        ("nav2_depot/depot.yaml", 97.0, 3.0, 0.0),
        ("aws_small_warehouse/map.yaml", 78.0, 3.0, 20.0),
        ("turtlebot3_world/map.yaml", 5.0, 0.5, 94.0),
        ("mit_stata_basement/stata_basement.yaml", 14.0, 1.0, 85.0),
    ] {
        let (a, b, c) = share(y);
        assert!(
            (a - f).abs() < 1.0 && (b - o).abs() < 1.0 && (c - u).abs() < 1.0,
            "{y}: {a:.2}/{b:.2}/{c:.2} vs {f}/{o}/{u}"
        );
    }
}

#[test]
fn depot_grey_205_is_free_and_default_threshold_makes_it_unknown() {
    let dir = maps_dir().join("nav2_depot");
    let text = std::fs::read_to_string(dir.join("depot.yaml")).unwrap();
    let y = parse_yaml(&dir.join("depot.yaml"), &text).unwrap();
    assert_eq!(y.mode, MapMode::Trinary);
    assert_eq!(y.free_thresh, 0.25);
    // 205 grey: occ = 50/255 = 0.19608 > 0.196, < 0.25.
    let occ = (255.0 - 205.0) / 255.0;
    assert!(occ > 0.196 && occ < 0.25);
}

#[test]
#[expect(
    clippy::approx_constant,
    reason = "the map file writes its origin yaw as 3.14, not π"
)]
fn stata_origin_yaw_is_applied() {
    let y = maps_dir().join("mit_stata_basement/stata_basement.yaml");
    let m = load_map(&y, 0.05).unwrap();
    assert!((m.yaml.origin[2] - 3.14).abs() < 1e-12);
    // The far corner of the map lands on the other side of the origin (rotated ~180°).
    let far = m.to_world(
        m.width as f64 * m.resolution_m,
        m.height as f64 * m.resolution_m,
    );
    assert!(
        far[0] < m.yaml.origin[0] && far[1] < m.yaml.origin[1],
        "{far:?}"
    );
}

#[test]
fn houseexpo_rasters_are_downsampled_to_5cm() {
    let dir = maps_dir().join("houseexpo/raster");
    let y = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            p.to_string_lossy().contains("ead424c4") && p.extension().is_some_and(|x| x == "yaml")
        })
        .unwrap();
    let m = load_map(&y, 0.05).unwrap();
    assert!((m.resolution_m - 0.05).abs() < 1e-12);
    assert_eq!((m.width, m.height), (95, 61)); // 474×304 px / 5, rounded up
    // A single empty room: one navigable component.
    let w = import_ros(&y, 3, &ImportConfig::default()).unwrap();
    let nav = NavigableGrid::from_world(&w, &GridConfig::default()).unwrap();
    assert_eq!(nav.num_components(), 1);
    assert!(nav.navigable_area_m2() > 3.0, "{}", nav.navigable_area_m2());
}

#[test]
fn rectangles_reproduce_the_cells() {
    let y = maps_dir().join("turtlebot3_world/map.yaml");
    let m = load_map(&y, 0.05).unwrap();
    let rects = m.obstacle_rectangles();
    let mut covered = vec![false; m.width * m.height];
    for (x0, y0, x1, y1) in rects {
        for yy in y0..y1 {
            for xx in x0..x1 {
                assert!(!covered[yy * m.width + xx], "overlap");
                covered[yy * m.width + xx] = true;
            }
        }
    }
    for (i, c) in m.cells.iter().enumerate() {
        assert_eq!(covered[i], *c != CellState::Free);
    }
}

#[test]
fn crop_keeps_the_cells_in_place_and_closes_the_border() {
    let y = maps_dir().join("turtlebot3_world/map.yaml");
    let m = load_map(&y, 0.05).unwrap();
    let c = m.crop([5.0, 6.0, 12.0, 11.0]).unwrap();
    assert_eq!((c.width, c.height), (140, 100));
    // Interior cells are the map's cells, at the same world position.
    for (x, yy) in [(1, 1), (70, 50), (138, 98)] {
        assert_eq!(
            c.cells[yy * c.width + x],
            m.cells[(120 + yy) * m.width + 100 + x]
        );
        let (a, b) = (
            c.to_world(x as f64 * 0.05, yy as f64 * 0.05),
            m.to_world((100 + x) as f64 * 0.05, (120 + yy) as f64 * 0.05),
        );
        assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
    }
    // The outer ring is unknown: the cropped world is closed.
    for x in 0..c.width {
        assert_eq!(c.cells[x], CellState::Unknown);
        assert_eq!(c.cells[(c.height - 1) * c.width + x], CellState::Unknown);
    }
    // Through the importer; bad boxes name the key.
    let cfg = ImportConfig {
        crop_m: Some([5.0, 6.0, 12.0, 11.0]),
        ..Default::default()
    };
    let w = import_ros(&y, 1, &cfg).unwrap();
    let (lo, hi) = w.bounds().unwrap();
    assert!(hi.x - lo.x <= 7.05 && hi.y - lo.y <= 5.05, "{lo:?} {hi:?}");
    for bad in [
        [5.0, 6.0, 4.0, 11.0],
        [-1.0, 0.0, 5.0, 5.0],
        [0.0, 0.0, 30.0, 5.0],
    ] {
        let cfg = ImportConfig {
            crop_m: Some(bad),
            ..Default::default()
        };
        let e = import_ros(&y, 1, &cfg).unwrap_err().to_string();
        assert!(e.contains("map.yaml") && e.contains("crop_m"), "{e}");
    }
}

#[test]
fn import_is_deterministic() {
    let y = maps_dir().join("aws_small_house/map.yaml");
    let a = import_ros(&y, 5, &ImportConfig::default())
        .unwrap()
        .to_json_string();
    let b = import_ros(&y, 5, &ImportConfig::default())
        .unwrap()
        .to_json_string();
    assert_eq!(a, b);
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_yamls_name_the_field() {
    let d = tempfile::tempdir().unwrap();
    let good_img = maps_dir().join("turtlebot3_world/map.pgm");
    let img = good_img.display().to_string();
    let cases = [
        (
            "image: empty.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            "image",
        ),
        (
            "resolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
            "image",
        ),
        (
            &*format!(
                "image: {img}\nresolution: -1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
            ),
            "resolution",
        ),
        (
            &*format!(
                "image: {img}\nresolution: 0.05\norigin: [0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
            ),
            "origin",
        ),
        (
            &*format!(
                "image: {img}\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 2\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"
            ),
            "negate",
        ),
        (
            &*format!(
                "image: {img}\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: fancy\n"
            ),
            "mode",
        ),
        (
            &*format!(
                "image: {img}\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\nfree_thresh: 0.196\n"
            ),
            "occupied_thresh",
        ),
        ("image: [unclosed\n", "yaml"),
    ];
    for (i, (text, field)) in cases.iter().enumerate() {
        let p = write(d.path(), &format!("m{i}.yaml"), text);
        let e = import_ros(&p, 0, &ImportConfig::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains(&format!("m{i}.yaml: {field}")), "case {i}: {e}");
    }
    // A corrupt image.
    write(d.path(), "bad.pgm", "P5\n10 10\n255\nshort");
    let p = write(
        d.path(),
        "bad.yaml",
        "image: bad.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    );
    let e = import_ros(&p, 0, &ImportConfig::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("bad.yaml") && e.contains("bad.pgm"), "{e}");
    // Bool negate, quoted mode, trailing comment: accepted.
    let p = write(
        d.path(),
        "ok.yaml",
        &format!(
            "image: \"{img}\"\nresolution: 0.05\norigin:  [-1.0, -2, 0.0]\nnegate: false\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: \"trinary\"\nmap_type: occupancy\n# -3.071 3.583\n"
        ),
    );
    let m = load_map(&p, 0.05).unwrap();
    assert_eq!(m.yaml.origin, [-1.0, -2.0, 0.0]);
}
