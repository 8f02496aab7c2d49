//! End-to-end tests of `nlslam solve`.

use crate::common::{bad_input, nlslam, ok, shared_data};
use serde_json::Value;

fn reference(name: &str) -> Value {
    let text =
        std::fs::read_to_string(shared_data().join("posegraphs/gtsam_reference.json")).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    v["datasets"]
        .as_array()
        .unwrap()
        .iter()
        .find(|d| d["name"] == name)
        .cloned()
        .unwrap()
}

fn solve_json(file: &str, extra: &[&str]) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let path = shared_data().join("posegraphs").join(file);
    let mut args = vec!["solve", path.to_str().unwrap(), "--json"];
    args.extend_from_slice(extra);
    let out = ok(nlslam(dir.path(), &args));
    serde_json::from_str(out.trim()).unwrap()
}

#[test]
fn solve_json_reaches_gtsam_minimum_on_fast_datasets() {
    for (name, file) in [
        ("INTEL", "intel.g2o"),
        ("CSAIL_toro", "csail.toro"),
        ("example_graph_BR", "example.graph"),
        ("MITb", "MITb.g2o"),
    ] {
        let r = reference(name);
        let j = solve_json(file, &[]);
        for key in [
            "poses",
            "landmarks",
            "edges",
            "initial_error",
            "final_error",
            "iterations",
            "solve_ms",
        ] {
            assert!(j.get(key).is_some(), "{file}: missing {key}: {j}");
        }
        let ours = j["final_error"].as_f64().unwrap();
        let theirs = r["LM"]["final_error"].as_f64().unwrap();
        assert!(
            ours <= theirs * (1.0 + 1e-6),
            "{file}: {ours} vs GTSAM {theirs}"
        );
        let init = j["initial_error"].as_f64().unwrap();
        let ginit = r["initial_error"].as_f64().unwrap();
        assert!(
            (init - ginit).abs() <= 1e-9 * ginit,
            "{file}: initial {init} vs {ginit}"
        );
        assert_eq!(
            j["poses"].as_u64().unwrap(),
            r["num_poses"].as_u64().unwrap()
        );
        assert_eq!(
            j["landmarks"].as_u64().unwrap(),
            r["num_landmarks"].as_u64().unwrap()
        );
        assert_eq!(
            j["edges"].as_u64().unwrap(),
            r["num_factors_in_file"].as_u64().unwrap()
        );
    }
}

#[test]
fn solve_gn_and_out_g2o_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = shared_data().join("posegraphs/intel943.g2o");
    let out_file = dir.path().join("opt.g2o");
    let out = ok(nlslam(
        dir.path(),
        &[
            "solve",
            path.to_str().unwrap(),
            "--method",
            "gn",
            "--json",
            "--out",
            out_file.to_str().unwrap(),
        ],
    ));
    let j: Value = serde_json::from_str(out.trim()).unwrap();
    let fin = j["final_error"].as_f64().unwrap();
    assert!(fin <= reference("INTEL943")["GN"]["final_error"].as_f64().unwrap() * (1.0 + 1e-6));
    // re-solving the written optimum converges at once to the same error
    let again = ok(nlslam(
        dir.path(),
        &["solve", out_file.to_str().unwrap(), "--json"],
    ));
    let j2: Value = serde_json::from_str(again.trim()).unwrap();
    let init2 = j2["initial_error"].as_f64().unwrap();
    assert!((init2 - fin).abs() <= 1e-6 * fin, "{init2} vs {fin}");
    // text mode prints one summary line
    let txt = ok(nlslam(dir.path(), &["solve", path.to_str().unwrap()]));
    assert_eq!(txt.trim().lines().count(), 1);
}

#[test]
fn solve_bad_inputs_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let err = bad_input(nlslam(d, &["solve", "does-not-exist.g2o"]));
    assert!(err.contains("does-not-exist.g2o"), "{err}");
    let cases = [
        (
            "nan.g2o",
            "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 nan 0 0 1 0 0 1 0 1\n",
            "not finite",
        ),
        (
            "short.g2o",
            "VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1 1 0\n",
            "expected 11 numbers",
        ),
        ("word.g2o", "VERTEX_SE2 0 zero 0 0\n", "not a number"),
        ("tag.g2o", "VERTEX_SE3 0 0 0 0\n", "unknown tag"),
        (
            "singular.g2o",
            "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 0 0 1\n",
            "positive definite",
        ),
        (
            "dup.g2o",
            "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 0 1 0 0\n",
            "duplicate",
        ),
    ];
    for (name, text, needle) in cases {
        std::fs::write(d.join(name), text).unwrap();
        let err = bad_input(nlslam(d, &["solve", name]));
        assert!(err.contains(name) && err.contains(needle), "{name}: {err}");
    }
    let out = d.join("never.g2o");
    bad_input(nlslam(
        d,
        &["solve", "nan.g2o", "--out", out.to_str().unwrap()],
    ));
    assert!(!out.exists());
    let err = bad_input(nlslam(d, &["solve", "short.g2o", "--set", "nope=1"]));
    assert!(!err.is_empty());
}
