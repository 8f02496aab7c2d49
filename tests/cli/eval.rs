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
    assert!(out1.contains("intervals resampling worlds"), "{out1}");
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
    for k in ["p50", "p90", "p99", "max", "mean"] {
        assert!(m["step_latency_us"][k].is_f64(), "step_latency_us.{k}");
    }
    // The oracle reports no stages of its own: the profile has the runner's rows, `agent`,
    // and the unattributed rest, whose shares sum to 1.
    let p = &m["stage_profile"];
    assert_eq!(p["episodes"], 12);
    let stages: Vec<&str> = p["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["stage"].as_str().unwrap())
        .collect();
    assert_eq!(
        stages,
        ["setup", "simulator", "agent", "metrics", "unattributed"]
    );
    let share: f64 = p["stages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["share"].as_f64().unwrap())
        .sum();
    assert!((share - 1.0).abs() < 1e-9, "{share}");
    assert!(out1.contains("| simulator |"), "{out1}");
    let timing: serde_json::Value = serde_json::from_str(
        read(&t.path().join("r1/timings.jsonl"))
            .lines()
            .next()
            .unwrap(),
    )
    .unwrap();
    assert!(timing["step_ns"].is_array() && timing["stages_ns"].is_array());
    assert!(timing.get("step_us").is_none());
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
    // Every run states its map, localisation and source commit (issue 12: every table in
    // results/ says what it was made with).
    assert!(
        md.contains("| map | localisation | text encoder | source commit | config fingerprint |")
            && md.contains("| true | true pose (true map) | none | `"),
        "{md}"
    );
    let svg = read(&t.path().join("rep/metrics.svg"));
    assert!(
        svg.starts_with("<svg") && svg.contains("<rect") && svg.contains("nDTW"),
        "{svg:.200}"
    );
    let e = bad_input(nlslam(t.path(), &["report", "nope", "--out", "rep2"]));
    assert!(e.contains("nope"), "{e}");
    // With the episode file: world-cluster intervals and paired differences (issue 13).
    let out = ok(nlslam(
        t.path(),
        &["report", "a", "b", "--out", "rep3", "--episodes", &eps],
    ));
    assert!(
        out.contains("## World-cluster intervals") && out.contains("Paired differences against"),
        "{out}"
    );
    assert!(read(&t.path().join("rep3/README.md")).contains("| ΔSR |"));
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
    // PNG: the same picture frame as the SVG (its width × height), and it decodes.
    ok(nlslam(
        t.path(),
        &[
            "render", "--run", "r", "--id", &id, "--worlds", w, "--out", "p.png",
        ],
    ));
    let attr = |name: &str| -> u32 {
        let k = svg.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
        svg[k..k + svg[k..].find('"').unwrap()].parse().unwrap()
    };
    let img = image::open(t.path().join("p.png")).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (attr("width"), attr("height")));
    let agent_blue = image::Rgb([0x1f, 0x77, 0xb4]);
    assert!(img.pixels().any(|p| *p == agent_blue), "agent path drawn");
    let e = bad_input(nlslam(
        t.path(),
        &[
            "render", "--run", "r", "--id", &id, "--worlds", w, "--out", "p.gif",
        ],
    ));
    assert!(e.contains(".svg or .png"), "{e}");
}

#[test]
fn timings_of_the_microsecond_format_still_resume() {
    let t = tempfile::tempdir().unwrap();
    let eps = episodes(t.path(), 4);
    let args = [
        "eval",
        "--episodes",
        &eps,
        "--method",
        "oracle",
        "--threads",
        "1",
        "--out",
        "r",
    ];
    ok(nlslam(t.path(), &args));
    // Rewrite the timings as a run made before nanoseconds would have, and drop the last
    // episode so that the rerun has one to do.
    let tm = t.path().join("r/timings.jsonl");
    let ep = t.path().join("r/episodes.jsonl");
    let keep = |text: String| -> Vec<String> { text.lines().take(3).map(String::from).collect() };
    let old: Vec<String> = keep(read(&tm))
        .iter()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            format!(
                "{{\"index\":{},\"id\":{},\"episode_us\":50,\"step_us\":[1,2,3]}}",
                v["index"], v["id"]
            )
        })
        .collect();
    std::fs::write(&tm, old.join("\n") + "\n").unwrap();
    std::fs::write(&ep, keep(read(&ep)).join("\n") + "\n").unwrap();
    let again = ok(nlslam(t.path(), &args));
    assert!(again.contains("1 episodes run, 3 already done"), "{again}");
    let m: serde_json::Value =
        serde_json::from_str(&read(&t.path().join("r/metrics.json"))).unwrap();
    assert_eq!(m["episodes"], 4);
    assert_eq!(
        m["stage_profile"]["episodes"], 1,
        "only the new line has stages"
    );
    assert!(m["step_latency_us"]["max"].as_f64().unwrap() >= 3.0);
}

/// The sensed map is built from seeded scans at each method's own pose estimate: every method
/// that maps (nlslam, objectnav, planner) gives byte-identical episodes on 1 and 2 threads, and
/// run.json records the map setting (`navigation.map = sensed`, the default).
#[test]
fn sensed_map_runs_are_thread_independent_for_every_mapping_method() {
    let t = tempfile::tempdir().unwrap();
    let root = crate::common::repo_root();
    let eps = root.join("instructions/oc2d.jsonl");
    let worlds = root.join("worlds");
    for method in ["nlslam", "objectnav", "planner"] {
        let base = [
            "eval",
            "--episodes",
            eps.to_str().unwrap(),
            "--worlds",
            worlds.to_str().unwrap(),
            "--method",
            method,
            "--limit",
            "4",
            "--set",
            "max_steps=120",
        ];
        let (a, b) = (format!("{method}-1"), format!("{method}-2"));
        ok(nlslam(
            t.path(),
            &[&base[..], &["--threads", "1", "--out", &a]].concat(),
        ));
        ok(nlslam(
            t.path(),
            &[&base[..], &["--threads", "2", "--out", &b]].concat(),
        ));
        assert_eq!(
            read(&t.path().join(&a).join("episodes.jsonl")),
            read(&t.path().join(&b).join("episodes.jsonl")),
            "{method}: threads 1 vs 2"
        );
        let run: serde_json::Value =
            serde_json::from_str(&read(&t.path().join(&a).join("run.json"))).unwrap();
        assert_eq!(run["config"]["navigation"]["map"], "sensed", "{method}");
    }
}
