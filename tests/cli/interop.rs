//! Files other tools read, checked with the real tools: `evo_ape` (evo) on the TUM trajectories
//! of `nlslam run --tum`, GTSAM's `readG2o` on `nlslam solve --out` (`tools/gtsam_check.py`),
//! and the CSV of `nlslam report`. The Python tools come from `tools/fetch-pytools.sh` (a venv
//! at `$NLSLAM_PYTOOLS`, default `~/.cache/nlslam/pytools`): without it these tests skip and
//! say so; with `CI=true` they fail.

use crate::common::{nlslam, ok, repo_root, shared_data};
use std::path::PathBuf;
use std::process::Command;

/// The venv of `tools/fetch-pytools.sh`, or `None` (skip) when it is missing; a panic under
/// `CI=true`.
fn pytools() -> Option<PathBuf> {
    let dir = std::env::var_os("NLSLAM_PYTOOLS")
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/nlslam/pytools"))
        })?;
    if dir.join("bin/evo_ape").exists() && dir.join("bin/python").exists() {
        return Some(dir);
    }
    let msg = format!(
        "no Python tools at {} (run tools/fetch-pytools.sh)",
        dir.display()
    );
    if std::env::var("CI").as_deref() == Ok("true") {
        panic!("{msg}");
    }
    eprintln!("skipped: {msg}");
    None
}

fn episodes() -> String {
    repo_root()
        .join("instructions/oc2d.jsonl")
        .display()
        .to_string()
}

#[test]
fn evo_ape_rmse_equals_our_ate_on_the_tum_files_of_run() {
    let Some(tools) = pytools() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("tum");
    let id = "oc2d-00001";
    let out = ok(nlslam(
        tmp.path(),
        &[
            "run",
            "--episode",
            &format!("{}:{id}", episodes()),
            "--seed",
            "0",
            "--set",
            "text.encoder=table",
            "--tum",
            dir.to_str().unwrap(),
        ],
    ));
    let ours: f64 = out
        .lines()
        .find_map(|l| l.strip_prefix("ATE (RMSE of the SLAM position estimate, no alignment): "))
        .and_then(|l| l.split(' ').next())
        .expect("run prints the ATE")
        .parse()
        .unwrap();
    let truth = dir.join(format!("{id}.true.tum"));
    let est = dir.join(format!("{id}.est.tum"));
    let lines = |p: &PathBuf| std::fs::read_to_string(p).unwrap().lines().count();
    assert_eq!(lines(&truth), lines(&est));
    assert!(lines(&truth) > 10);
    // No alignment: both trajectories are in the world frame from the same start.
    let evo = Command::new(tools.join("bin/evo_ape"))
        .args(["tum", truth.to_str().unwrap(), est.to_str().unwrap()])
        .env("HOME", tmp.path())
        .output()
        .expect("spawn evo_ape");
    let text = String::from_utf8_lossy(&evo.stdout).to_string();
    assert!(
        evo.status.success(),
        "evo_ape failed: {text}{}",
        String::from_utf8_lossy(&evo.stderr)
    );
    assert!(text.contains("not aligned"), "{text}");
    let rmse: f64 = text
        .lines()
        .find_map(|l| l.trim().strip_prefix("rmse"))
        .expect("evo prints rmse")
        .trim()
        .parse()
        .unwrap();
    println!("evo_ape rmse {rmse}, nlslam ATE {ours}");
    // evo prints six decimals.
    assert!(
        (rmse - ours).abs() <= 5e-7 + 1e-12,
        "evo {rmse} vs ours {ours}"
    );
}

#[test]
fn eval_tum_writes_both_trajectories_of_every_episode_and_report_writes_the_csv() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    let tum = tmp.path().join("tum");
    ok(nlslam(
        tmp.path(),
        &[
            "eval",
            "--episodes",
            &episodes(),
            "--method",
            "objectnav",
            "--limit",
            "3",
            "--threads",
            "2",
            "--set",
            "text.encoder=table",
            "--out",
            run.to_str().unwrap(),
            "--tum",
            tum.to_str().unwrap(),
        ],
    ));
    for id in ["oc2d-00000", "oc2d-00001", "oc2d-00002"] {
        let t = std::fs::read_to_string(tum.join(format!("{id}.true.tum"))).unwrap();
        let e = std::fs::read_to_string(tum.join(format!("{id}.est.tum"))).unwrap();
        assert_eq!(t.lines().count(), e.lines().count(), "{id}");
        // Same start, same timestamps.
        assert_eq!(t.lines().next(), e.lines().next(), "{id}");
        for l in t.lines() {
            assert_eq!(l.split(' ').count(), 8, "{l}");
        }
    }
    let report = tmp.path().join("report");
    ok(nlslam(
        tmp.path(),
        &[
            "report",
            run.to_str().unwrap(),
            "--out",
            report.to_str().unwrap(),
        ],
    ));
    let csv = std::fs::read_to_string(report.join("episodes.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some(
            "run,method,seed,episode,distance_to_goal,success,spl,ndtw,sdtw,path_length,oracle_success,steps_taken"
        )
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 3);
    assert!(rows[0].contains(",objectnav,0,oc2d-00000,"), "{}", rows[0]);
}

#[test]
fn gtsam_reads_solve_out_and_computes_our_error() {
    let Some(tools) = pytools() else { return };
    let file = shared_data().join("posegraphs/intel.g2o");
    let out = Command::new(tools.join("bin/python"))
        .arg(repo_root().join("tools/gtsam_check.py"))
        .args(["--nlslam", crate::common::bin().to_str().unwrap()])
        .arg(&file)
        .output()
        .expect("spawn python");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    println!("{text}");
    assert!(
        out.status.success(),
        "gtsam_check failed: {text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains(") ok;"), "{text}");
}
