//! End-to-end tests of `nlslam eval` and `nlslam merge` on synthetic room episodes (worlds
//! named `room:WxH`, so no world file is needed) with the oracle method.

use crate::common::{bad_input, nlslam, ok};
use std::path::Path;

fn episodes(dir: &Path, n: usize) -> String {
    let p = dir.join("eps.jsonl");
    nlslam_episodes::write_jsonl(&p, &nlslam_eval::fixture::room_episodes(9.0, 7.0, n, 11))
        .unwrap();
    "eps.jsonl".into()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

#[test]
fn eval_oracle_prints_the_table_and_is_thread_independent() {
    let t = tempfile::tempdir().unwrap();
    let eps = episodes(t.path(), 12);
    let base = [
        "eval",
        "--episodes",
        &eps,
        "--method",
        "oracle",
        "--seed",
        "2",
    ];
    let out1 = ok(nlslam(
        t.path(),
        &[&base[..], &["--threads", "1", "--out", "r1"]].concat(),
    ));
    assert!(out1.contains("| oracle | 12 | 1.00 [1.00, 1.00]"), "{out1}");
    assert!(out1.contains("12 episodes run, 0 already done"), "{out1}");
    ok(nlslam(
        t.path(),
        &[&base[..], &["--threads", "2", "--out", "r2"]].concat(),
    ));
    assert_eq!(
        read(&t.path().join("r1/episodes.jsonl")),
        read(&t.path().join("r2/episodes.jsonl"))
    );
    let m: serde_json::Value =
        serde_json::from_str(&read(&t.path().join("r1/metrics.json"))).unwrap();
    for k in [
        "episodes",
        "SR",
        "SPL",
        "OSR",
        "nDTW",
        "SDTW",
        "NE",
        "TL",
        "steps",
        "ci95",
        "step_latency_us",
        "episodes_per_s",
        "threads",
        "config",
    ] {
        assert!(m.get(k).is_some(), "metrics.json lacks {k}");
    }
    for k in ["p50", "p90", "p99", "max"] {
        assert!(m["step_latency_us"].get(k).is_some());
    }
    let line: serde_json::Value = serde_json::from_str(
        read(&t.path().join("r1/episodes.jsonl"))
            .lines()
            .next()
            .unwrap(),
    )
    .unwrap();
    for k in [
        "id",
        "success",
        "oracle_success",
        "spl",
        "ndtw",
        "sdtw",
        "ne",
        "tl",
        "steps",
        "shortest_path_length",
        "path",
        "reference_path",
        "goal",
        "failure",
    ] {
        assert!(line.get(k).is_some(), "episodes.jsonl lacks {k}");
    }
    // Rerun: everything skipped.
    let again = ok(nlslam(
        t.path(),
        &[&base[..], &["--threads", "2", "--out", "r1"]].concat(),
    ));
    assert!(again.contains("0 episodes run, 12 already done"), "{again}");
}

#[test]
fn shards_merge_like_an_unsharded_run() {
    let t = tempfile::tempdir().unwrap();
    let eps = episodes(t.path(), 9);
    let base = [
        "eval",
        "--episodes",
        &eps,
        "--method",
        "oracle",
        "--threads",
        "1",
    ];
    ok(nlslam(t.path(), &[&base[..], &["--out", "whole"]].concat()));
    for k in 0..2 {
        let shard = format!("{k}/2");
        let out = format!("s{k}");
        ok(nlslam(
            t.path(),
            &[&base[..], &["--shard", &shard, "--out", &out]].concat(),
        ));
    }
    let merged = ok(nlslam(t.path(), &["merge", "s0", "s1", "--out", "merged"]));
    assert!(merged.contains("9 episodes"), "{merged}");
    for f in ["episodes.jsonl", "run.json"] {
        assert_eq!(
            read(&t.path().join("whole").join(f)),
            read(&t.path().join("merged").join(f)),
            "{f}"
        );
    }
    let e = bad_input(nlslam(t.path(), &["merge", "s0", "--out", "m2"]));
    assert!(e.contains("shard 1/2 is missing"), "{e}");
}

#[test]
fn bad_inputs_fail_on_one_line() {
    let t = tempfile::tempdir().unwrap();
    let eps = episodes(t.path(), 3);
    let run = |extra: &[&str]| {
        nlslam(
            t.path(),
            &[&["eval", "--episodes", &eps, "--out", "o"][..], extra].concat(),
        )
    };
    let e = bad_input(run(&["--method", "magic"]));
    assert!(
        e.contains("unknown method `magic`") && e.contains("oracle"),
        "{e}"
    );
    let e = bad_input(run(&["--method", "oracle", "--set", "sim.detector.fovv=3"]));
    assert!(e.contains("sim.detector.fovv"), "{e}");
    let e = bad_input(run(&["--method", "oracle", "--shard", "2/2"]));
    assert!(e.contains("--shard"), "{e}");
    std::fs::write(t.path().join("bad.jsonl"), "{\"id\": 1}\n").unwrap();
    let e = bad_input(nlslam(
        t.path(),
        &[
            "eval",
            "--episodes",
            "bad.jsonl",
            "--method",
            "oracle",
            "--out",
            "o",
        ],
    ));
    assert!(e.contains("bad.jsonl:1"), "{e}");
    // A config change against an existing directory is refused.
    ok(run(&["--method", "oracle"]));
    let e = bad_input(run(&["--method", "oracle", "--set", "fov=60"]));
    assert!(
        e.contains("config fingerprint") && e.contains("--out"),
        "{e}"
    );
    assert!(!t.path().join("o/.metrics.json.tmp").exists());
}

#[test]
fn report_writes_a_table_and_a_plot() {
    let t = tempfile::tempdir().unwrap();
    let eps = episodes(t.path(), 4);
    for (out, steps) in [("a", "500"), ("b", "20")] {
        ok(nlslam(
            t.path(),
            &[
                "eval",
                "--episodes",
                &eps,
                "--method",
                "oracle",
                "--threads",
                "1",
                "--out",
                out,
                "--set",
                &format!("max_steps={steps}"),
            ],
        ));
    }
    let out = ok(nlslam(t.path(), &["report", "a", "b", "--out", "rep"]));
    assert!(
        out.contains("| oracle (a) | 4 |") && out.contains("| oracle (b) | 4 |"),
        "{out}"
    );
    let md = read(&t.path().join("rep/README.md"));
    assert!(md.contains("nlslam report a b --out rep") && md.contains("![metrics](metrics.svg)"));
    let svg = read(&t.path().join("rep/metrics.svg"));
    assert!(
        svg.starts_with("<svg") && svg.contains("<rect") && svg.contains("nDTW"),
        "{svg:.200}"
    );
    let e = bad_input(nlslam(t.path(), &["report", "nope", "--out", "rep2"]));
    assert!(e.contains("nope"), "{e}");
}

#[test]
fn render_draws_an_episode_of_a_real_world() {
    let t = tempfile::tempdir().unwrap();
    let worlds = crate::common::repo_root().join("worlds");
    let w = worlds.to_str().unwrap();
    ok(nlslam(
        t.path(),
        &[
            "generate",
            "--worlds",
            w,
            "--episodes",
            "2",
            "--seed",
            "3",
            "--out",
            "e.jsonl",
        ],
    ));
    ok(nlslam(
        t.path(),
        &[
            "eval",
            "--episodes",
            "e.jsonl",
            "--method",
            "oracle",
            "--worlds",
            w,
            "--threads",
            "1",
            "--out",
            "r",
        ],
    ));
    let id = read(&t.path().join("e.jsonl"))
        .lines()
        .next()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["id"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .unwrap();
    let m: serde_json::Value =
        serde_json::from_str(&read(&t.path().join("r/metrics.json"))).unwrap();
    assert_eq!(m["SR"], 1.0, "oracle on real worlds");
    ok(nlslam(
        t.path(),
        &[
            "render", "--run", "r", "--id", &id, "--worlds", w, "--out", "p.svg",
        ],
    ));
    let svg = read(&t.path().join("p.svg"));
    assert!(svg.contains("<svg") && svg.contains("#1f77b4") && svg.contains("#2ca02c"));
    let e = bad_input(nlslam(
        t.path(),
        &[
            "render", "--run", "r", "--id", "nope", "--worlds", w, "--out", "p.svg",
        ],
    ));
    assert!(e.contains("no episode `nope`"), "{e}");
}
