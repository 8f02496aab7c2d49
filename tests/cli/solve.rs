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

/// A copy of intel.g2o with `n` gross wrong loop closures appended; returns (path, index of
/// the first wrong closure in the solved graph, which has the prior last).
fn intel_with_wrong_closures(dir: &std::path::Path, n: usize) -> (std::path::PathBuf, usize) {
    let text = std::fs::read_to_string(shared_data().join("posegraphs/intel.g2o")).unwrap();
    let edges = text.lines().filter(|l| l.starts_with("EDGE_SE2")).count();
    let mut out = text.clone();
    for i in 0..n {
        let (a, b) = (10 + 97 * i, 600 + 53 * i);
        out.push_str(&format!(
            "EDGE_SE2 {a} {b} {} -3.0 2.0 20 0 0 20 0 100\n",
            4.0 + i as f64
        ));
    }
    let path = dir.join("intel_wrong.g2o");
    std::fs::write(&path, out).unwrap();
    (path, edges)
}

#[test]
fn solve_robust_kernels_and_gnc_reject_wrong_closures() {
    let dir = tempfile::tempdir().unwrap();
    let (path, first_wrong) = intel_with_wrong_closures(dir.path(), 8);
    let p = path.to_str().unwrap();
    let clean = solve_json(
        "intel.g2o",
        &["--out", dir.path().join("clean.g2o").to_str().unwrap()],
    );
    let poses = |file: &std::path::Path| -> Vec<(f64, f64)> {
        std::fs::read_to_string(file)
            .unwrap()
            .lines()
            .filter(|l| l.starts_with("VERTEX_SE2"))
            .map(|l| {
                let v: Vec<f64> = l
                    .split_whitespace()
                    .skip(2)
                    .map(|x| x.parse().unwrap())
                    .collect();
                (v[0], v[1])
            })
            .collect()
    };
    assert!(clean["final_error"].as_f64().unwrap() > 0.0);
    let reference = poses(&dir.path().join("clean.g2o"));
    let rmse = |file: &std::path::Path| {
        let q = poses(file);
        assert_eq!(q.len(), reference.len());
        let s: f64 = q
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a.0 - b.0).powi(2) + (a.1 - b.1).powi(2))
            .sum();
        (s / q.len() as f64).sqrt()
    };
    let run = |robust: &str, extra: &[&str]| -> (Value, f64) {
        let out = dir.path().join(format!("{robust}.g2o"));
        let mut args = vec![
            "solve",
            p,
            "--json",
            "--robust",
            robust,
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let j: Value = serde_json::from_str(ok(nlslam(dir.path(), &args)).trim()).unwrap();
        assert_eq!(j["robust"], robust, "{j}");
        (j, rmse(&out))
    };
    let (_, ls) = run("none", &[]);
    assert!(ls > 0.5, "least squares should be pulled off: {ls} m");
    for (robust, k) in [
        ("huber", 1.345),
        ("cauchy", 0.1),
        ("gm", 1.0),
        ("tukey", 4.6851),
        ("welsch", 2.9846),
    ] {
        // from INTEL's poor initial guess a kernel alone can settle in another local minimum
        // (the outlier benchmark in results/solver.md measures them); here: they run, report
        // their kernel and write the poses
        let (j, e) = run(robust, &[]);
        assert_eq!(j["robust_k"].as_f64().unwrap(), k);
        assert!(e.is_finite() && j["final_error"].as_f64().unwrap().is_finite());
    }
    let (j, _) = run("tukey", &["--robust-k", "2.5"]);
    assert_eq!(j["robust_k"].as_f64().unwrap(), 2.5);
    for gnc in ["gnc", "gnc-gm"] {
        let (j, e) = run(gnc, &[]);
        assert!(e < 0.01, "{gnc}: {e} m from the clean optimum");
        let rejected: Vec<u64> = j["rejected"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        let wrong: Vec<u64> = (first_wrong as u64..first_wrong as u64 + 8).collect();
        assert!(
            wrong.iter().all(|w| rejected.contains(w)),
            "{gnc}: {rejected:?}"
        );
        assert!(j["termination"].is_string() && j["inner_iterations"].as_u64().unwrap() > 0);
    }
    // --set reaches GNC's parameters
    let (j, _) = run("gnc", &["--set", "max_iterations=1"]);
    assert_eq!(j["iterations"].as_u64().unwrap(), 1, "{j}");
    // kernels work in the incremental replay too
    let j: Value = serde_json::from_str(
        ok(nlslam(
            dir.path(),
            &["solve", p, "--json", "--incremental", "--robust", "huber"],
        ))
        .trim(),
    )
    .unwrap();
    assert!(j["final_error"].as_f64().unwrap().is_finite());
}

#[test]
fn solve_robust_bad_values_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let path = shared_data().join("posegraphs/intel943.g2o");
    let p = path.to_str().unwrap();
    for (args, needle) in [
        (vec!["--robust", "huber", "--robust-k=-1"], "--robust-k"),
        (vec!["--robust", "huber", "--robust-k", "nan"], "--robust-k"),
        (vec!["--robust", "tukey", "--robust-k", "0"], "--robust-k"),
        (vec!["--robust-k", "2"], "needs a kernel"),
        (vec!["--robust", "gnc", "--robust-k", "2"], "--robust-k"),
        (vec!["--robust", "gnc", "--method", "gn"], "gnc"),
        (vec!["--robust", "gnc", "--incremental"], "batch only"),
        (vec!["--robust", "gnc", "--set", "mu_step=0.5"], "mu_step"),
        (vec!["--robust", "gnc", "--set", "muu_step=2"], "muu_step"),
    ] {
        let mut a = vec!["solve", p];
        a.extend_from_slice(&args);
        let err = bad_input(nlslam(d, &a));
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    // an unknown kernel is a usage error (exit 2, names the value)
    let out = nlslam(d, &["solve", p, "--robust", "bogus"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bogus"));
}
