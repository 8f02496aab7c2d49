//! End-to-end tests of `nlslam run`.

use crate::common::{bad_input, nlslam, ok, repo_root};
use std::path::Path;

/// Generates a small episode file over the repository's worlds in `dir`.
fn episodes(dir: &Path) -> String {
    let worlds = repo_root().join("worlds");
    let out = dir.join("eps.jsonl");
    ok(nlslam(
        dir,
        &[
            "generate",
            "--worlds",
            worlds.to_str().unwrap(),
            "--episodes",
            "2",
            "--seed",
            "5",
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    let first = std::fs::read_to_string(&out).unwrap();
    let line = first.lines().next().unwrap();
    let v: serde_json::Value = serde_json::from_str(line).unwrap();
    format!("{}:{}", out.display(), v["id"].as_str().unwrap())
}

#[test]
fn run_prints_metrics_latency_and_writes_a_trace() {
    let dir = tempfile::tempdir().unwrap();
    let ep = episodes(dir.path());
    let worlds = repo_root().join("worlds");
    let trace = dir.path().join("trace.json");
    let args = [
        "run",
        "--episode",
        &ep,
        "--worlds",
        worlds.to_str().unwrap(),
        "--seed",
        "3",
        "--set",
        "detector=oracle",
        "--trace",
        trace.to_str().unwrap(),
    ];
    let out = ok(nlslam(dir.path(), &args));
    assert!(
        out.contains("SR ") && out.contains("SPL ") && out.contains("nDTW "),
        "{out}"
    );
    assert!(out.contains("agent step latency: p50"), "{out}");
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&trace).unwrap()).unwrap();
    assert_eq!(doc["format"], "nlslam-trace/1");
    let steps = doc["steps"].as_array().unwrap();
    assert!(!steps.is_empty());
    assert!(steps[0]["waypoints"].as_array().unwrap().len() >= 2);
    // One trace record per agent step; the path has the start plus one pose per action.
    let path_len = doc["path"].as_array().unwrap().len();
    assert!(
        path_len == steps.len() || path_len == steps.len() + 1,
        "{path_len} vs {}",
        steps.len()
    );
    // Same seed: same outcome line and metrics (latencies differ).
    let again = ok(nlslam(dir.path(), &args));
    let metric_lines = |s: &str| {
        s.lines()
            .filter(|l| !l.contains("latency"))
            .map(String::from)
            .collect::<Vec<_>>()
    };
    assert_eq!(metric_lines(&out), metric_lines(&again));
}

#[test]
fn run_rejects_bad_input_on_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let ep = episodes(dir.path());
    let worlds = repo_root().join("worlds");
    let w = worlds.to_str().unwrap();
    let err = bad_input(nlslam(
        dir.path(),
        &["run", "--episode", "nocolon", "--worlds", w],
    ));
    assert!(err.contains("FILE:ID"), "{err}");
    let missing = format!("{}:no-such-id", ep.rsplit_once(':').unwrap().0);
    let err = bad_input(nlslam(
        dir.path(),
        &["run", "--episode", &missing, "--worlds", w],
    ));
    assert!(err.contains("no-such-id"), "{err}");
    let err = bad_input(nlslam(
        dir.path(),
        &[
            "run",
            "--episode",
            &ep,
            "--worlds",
            w,
            "--set",
            "agent.alfa=1",
        ],
    ));
    assert!(err.contains("alfa"), "{err}");
    let err = bad_input(nlslam(
        dir.path(),
        &["run", "--episode", &ep, "--worlds", w, "--set", "alpha=-1"],
    ));
    assert!(err.contains("alpha"), "{err}");
    // A failed run leaves no trace file behind.
    let trace = dir.path().join("t.json");
    let _ = bad_input(nlslam(
        dir.path(),
        &[
            "run",
            "--episode",
            &missing,
            "--worlds",
            w,
            "--trace",
            trace.to_str().unwrap(),
        ],
    ));
    assert!(!trace.exists());
}
