//! `nlslam benchmark`: splits, the test-run log and the committed default fingerprint.

use crate::common::{nlslam, ok, repo_root};

/// The defaults' fingerprint is committed: a default that changes without
/// `results/defaults.fingerprint` being updated on purpose fails here (research protocol: the
/// test split is run with frozen defaults).
#[test]
fn defaults_fingerprint_matches_the_committed_one() {
    let committed = std::fs::read_to_string(repo_root().join("results/defaults.fingerprint"))
        .expect("results/defaults.fingerprint");
    let committed = committed
        .lines()
        .find(|l| !l.starts_with('#') && !l.trim().is_empty())
        .expect("a fingerprint line")
        .trim();
    let now = nlslam_eval::RunConfig::resolve(None, &[])
        .unwrap()
        .fingerprint();
    assert_eq!(
        now, committed,
        "a default changed: choose it on train/val_unseen, then update \
         results/defaults.fingerprint and rerun the test split"
    );
}

/// A repository-shaped temporary directory for `--split test`: the first `n` test episodes,
/// the worlds (linked) and the committed defaults' fingerprint.
fn test_split_dir(n: usize) -> tempfile::TempDir {
    let t = tempfile::tempdir().unwrap();
    let root = repo_root();
    std::fs::create_dir_all(t.path().join("instructions")).unwrap();
    let first: String = std::fs::read_to_string(root.join("instructions/test.jsonl"))
        .unwrap()
        .lines()
        .take(n)
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(t.path().join("instructions/test.jsonl"), first).unwrap();
    std::os::unix::fs::symlink(root.join("worlds"), t.path().join("worlds")).unwrap();
    std::fs::create_dir_all(t.path().join("results")).unwrap();
    std::fs::copy(
        root.join("results/defaults.fingerprint"),
        t.path().join("results/defaults.fingerprint"),
    )
    .unwrap();
    t
}

/// The oracle alone on the test split, one thread: the cheapest logged run.
const TEST_ORACLE: [&str; 7] = [
    "benchmark",
    "--split",
    "test",
    "--methods",
    "oracle",
    "--threads",
    "1",
];

/// `--split test` appends one record per run to `results/test_runs.jsonl` (never rewrites it),
/// with the config fingerprint, whether it is the committed default, and the metrics.
#[test]
fn test_split_runs_are_appended_to_the_log() {
    let t = test_split_dir(2);
    let args = TEST_ORACLE;
    let out = ok(nlslam(t.path(), &args));
    assert!(
        out.contains("test benchmark: instructions/test.jsonl"),
        "{out}"
    );
    assert!(out.contains("map sensed"), "{out}");
    let log = t.path().join("results/test_runs.jsonl");
    let lines: Vec<serde_json::Value> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 1);
    let r = &lines[0];
    assert_eq!(r["committed_defaults"], true, "{r}");
    assert_eq!(r["map"], "sensed");
    assert_eq!(r["methods"]["oracle"]["episodes"], 2);
    assert!(r["date_utc"].as_str().unwrap().ends_with('Z'));
    assert!(r["config_fingerprint"].is_string());
    // A second run (resumed: nothing new to run) is logged too, after the first.
    ok(nlslam(t.path(), &args));
    let n = std::fs::read_to_string(&log).unwrap().lines().count();
    assert_eq!(n, 2);
    // Another split is not logged.
    std::fs::copy(
        t.path().join("instructions/test.jsonl"),
        t.path().join("instructions/val_unseen.jsonl"),
    )
    .unwrap();
    ok(nlslam(
        t.path(),
        &["benchmark", "--methods", "oracle", "--threads", "1"],
    ));
    assert_eq!(std::fs::read_to_string(&log).unwrap().lines().count(), 2);
}

/// Regression: every test-run record said `"dirty": true`, because the tree was read after the
/// run had rewritten its tracked report and appended to the tracked log. The tree is now read
/// before the run writes anything: a clean checkout logs `false`, an edited one `true`.
#[test]
fn the_test_log_reads_the_tree_before_the_run_writes_to_it() {
    let t = test_split_dir(1);
    let dir = t.path();
    std::fs::create_dir_all(dir.join("results/benchmark/test")).unwrap();
    std::fs::write(dir.join("results/test_runs.jsonl"), "").unwrap();
    std::fs::write(dir.join("results/benchmark/test/README.md"), "old report\n").unwrap();
    let git = |args: &[&str]| {
        let s = std::process::Command::new("git")
            .current_dir(dir)
            .args(["-c", "user.name=t", "-c", "user.email=t@t"])
            .args(args)
            .output()
            .expect("git");
        assert!(s.status.success(), "git {args:?}: {s:?}");
    };
    git(&["init", "-q"]);
    git(&["add", "instructions", "results"]);
    git(&["commit", "-q", "-m", "tracked report and log"]);
    let args = TEST_ORACLE;
    let dirty_of_last = || -> serde_json::Value {
        let log = std::fs::read_to_string(dir.join("results/test_runs.jsonl")).unwrap();
        let last: serde_json::Value = serde_json::from_str(log.lines().last().unwrap()).unwrap();
        last["dirty"].clone()
    };
    ok(nlslam(dir, &args));
    assert_eq!(dirty_of_last(), false, "a clean tree");
    // the run itself changed the tracked report and log; commit them, then edit a tracked file
    git(&["commit", "-q", "-am", "the run's outputs"]);
    let fp = dir.join("results/defaults.fingerprint");
    let edited = format!("{}\n", std::fs::read_to_string(&fp).unwrap());
    std::fs::write(&fp, edited).unwrap();
    ok(nlslam(dir, &args));
    assert_eq!(dirty_of_last(), true, "an edited tree");
}
