//! Real datasets reach GTSAM 4.3's LM minimum (fast ones only; all of them via
//! `benches/compare_gtsam.py`). Data: `../shared/data/posegraphs` beside the repository.

use nlslam_solver::io::{self, Format};
use nlslam_solver::{GaussNewton, LevenbergMarquardt, Termination};
use serde_json::Value;
use std::path::PathBuf;

fn data() -> PathBuf {
    nlslam_shared_data::path("posegraphs")
}

fn reference(name: &str) -> Value {
    let v: Value = serde_json::from_str(
        &std::fs::read_to_string(data().join("gtsam_reference.json")).unwrap(),
    )
    .unwrap();
    v["datasets"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["name"] == name)
        .cloned()
        .unwrap()
}

fn check(name: &str, file: &str, format: Option<Format>) {
    let r = reference(name);
    let mut ds = io::read(&data().join(file), format).unwrap();
    assert_eq!(
        ds.num_poses as u64,
        r["num_poses"].as_u64().unwrap(),
        "{file}"
    );
    assert_eq!(
        ds.num_landmarks as u64,
        r["num_landmarks"].as_u64().unwrap(),
        "{file}"
    );
    assert_eq!(
        ds.graph.len() as u64,
        r["num_factors_in_file"].as_u64().unwrap(),
        "{file}"
    );
    ds.anchor_first_pose([1e-3, 1e-3, 1e-4]).unwrap();
    let res = LevenbergMarquardt::default()
        .optimize(&ds.graph, &ds.initial)
        .unwrap();
    let g_init = r["initial_error"].as_f64().unwrap();
    assert!(
        (res.initial_error - g_init).abs() <= 1e-9 * g_init,
        "{file}: initial {} vs {g_init}",
        res.initial_error
    );
    let g_final = r["LM"]["final_error"].as_f64().unwrap();
    assert!(
        res.final_error <= g_final * (1.0 + 1e-6),
        "{file}: {} vs GTSAM {g_final}",
        res.final_error
    );
    assert_eq!(res.termination, Termination::Converged);
    // sample poses agree with GTSAM's optimum
    for (id, p) in r["LM"]["result_poses"].as_object().unwrap() {
        let ours = res
            .values
            .pose(nlslam_solver::Key::pose(id.parse().unwrap()))
            .unwrap();
        let g: Vec<f64> = p
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!(
            (ours.x - g[0]).abs() < 1e-3 && (ours.y - g[1]).abs() < 1e-3,
            "{file} pose {id}: {ours:?} vs {g:?}"
        );
    }
}

#[test]
fn intel_lm() {
    check("INTEL", "intel.g2o", None);
}

#[test]
fn intel943_lm() {
    check("INTEL943", "intel943.g2o", None);
}

#[test]
fn csail_g2o_and_toro_lm() {
    check("CSAIL", "csail.g2o", None);
    check("CSAIL_toro", "csail.toro", Some(Format::Toro));
}

#[test]
fn fr079_lm() {
    check("FR079", "FR079.g2o", None);
}

#[test]
fn mitb_lm_where_gtsam_gn_fails() {
    check("MITb", "MITb.g2o", None);
}

#[test]
fn example_graph_bearing_range_lm() {
    check("example_graph_BR", "example.graph", None);
}

#[test]
fn m3500_lm_and_gn() {
    check("M3500", "M3500.g2o", None);
    let mut ds = io::read(&data().join("M3500.g2o"), None).unwrap();
    ds.anchor_first_pose([1e-3, 1e-3, 1e-4]).unwrap();
    let gn = GaussNewton::default()
        .optimize(&ds.graph, &ds.initial)
        .unwrap();
    let g = reference("M3500")["GN"]["final_error"].as_f64().unwrap();
    assert!(
        gn.final_error <= g * (1.0 + 1e-6),
        "{} vs {g}",
        gn.final_error
    );
}

#[test]
fn format_detection() {
    for (file, f) in [
        ("M3500.g2o", Format::G2o),
        ("csail.toro", Format::Toro),
        ("example.graph", Format::GtsamText),
        ("victoria_park.txt", Format::GtsamText),
        ("cityTrees10000.txt", Format::IsamText),
    ] {
        let p = data().join(file);
        let text = std::fs::read_to_string(&p).unwrap();
        assert_eq!(io::detect_format(&p, &text), f, "{file}");
    }
}

#[test]
fn g2o_writer_round_trips_poses_landmarks_and_noise() {
    // cityTrees: between factors with sqrt-information and relative-position landmarks
    let ds = io::read(&data().join("cityTrees10000.txt"), None).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("city_trees.g2o");
    let skipped = io::write_g2o(&out, &ds.graph, &ds.initial).unwrap();
    assert_eq!(skipped, 0);
    let back = io::read(&out, None).unwrap();
    assert_eq!(back.graph.len(), ds.graph.len());
    assert_eq!(back.num_poses, ds.num_poses);
    assert_eq!(back.num_landmarks, ds.num_landmarks);
    let e0 = ds.graph.error(&ds.initial).unwrap();
    let e1 = back.graph.error(&back.initial).unwrap();
    assert!((e0 - e1).abs() <= 1e-9 * e0, "{e0} vs {e1}");
    // no temporary file left behind
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn parse_errors_name_file_and_line() {
    let e = io::parse(
        "VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0\n",
        Format::G2o,
        "f.g2o",
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("f.g2o:2:"), "{e}");
    let e = io::parse(
        "ODOMETRY 0 1 1 0 0 1 2 3 4 5 6\n",
        Format::GtsamText,
        "v.txt",
    )
    .unwrap_err();
    assert!(e.to_string().contains("covariance layout"), "{e}");
    let e = io::parse("LANDMARK 0 1 1 0 0 0 1\n", Format::IsamText, "c.txt").unwrap_err();
    assert!(e.to_string().contains("c.txt:1"), "{e}");
}
