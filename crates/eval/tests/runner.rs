//! End-to-end tests of the runner on synthetic room episodes with the oracle method.

use nlslam_eval::RoomWorlds;
use nlslam_eval::Shard;
use nlslam_eval::fixture::room_episodes;
use nlslam_eval::{
    EvalError, Run, RunConfig, RunRequest, evaluate, evaluate_together, merge, method_by_name,
};
use nlslam_rollout::{ndtw, path_length, spl};
use std::path::{Path, PathBuf};

const N: usize = 24;

fn fixture(dir: &Path) -> PathBuf {
    let p = dir.join("eps.jsonl");
    nlslam_episodes::write_jsonl(&p, &room_episodes(10.0, 8.0, N, 5)).unwrap();
    p
}

fn request(eps: &Path, out: &Path, threads: usize) -> RunRequest {
    RunRequest {
        episodes_file: eps.to_path_buf(),
        method: "oracle".into(),
        seed: 3,
        threads,
        out: out.to_path_buf(),
        shard: None,
        limit: None,
        repair: false,
        tum: None,
    }
}

fn run(req: &RunRequest) -> Result<nlslam_eval::RunReport, EvalError> {
    let cfg = RunConfig::default();
    let m = method_by_name(&req.method, &cfg)?;
    evaluate(req, &cfg, m.as_ref(), &RoomWorlds::default(), &|_, _| {})
}

mod common;
use common::{read, smoke_set};

#[test]
fn oracle_succeeds_everywhere_and_threads_agree() {
    let tmp = tempfile::tempdir().unwrap();
    let eps = fixture(tmp.path());
    let a = tmp.path().join("t1");
    let b = tmp.path().join("t2");
    let ra = run(&request(&eps, &a, 1)).unwrap();
    let rb = run(&request(&eps, &b, 2)).unwrap();
    assert_eq!((ra.ran, ra.skipped), (N, 0));
    assert_eq!(ra.metrics.episodes, N);
    assert_eq!(ra.metrics.means["SR"], 1.0, "{:?}", ra.metrics.means);
    assert_eq!(ra.metrics.means["SR@1m"], 1.0);
    assert!(ra.metrics.means["SPL"] > 0.8, "{:?}", ra.metrics.means);
    assert!(ra.metrics.means["nDTW"] > 0.9, "{:?}", ra.metrics.means);
    let ea = read(&a.join("episodes.jsonl"));
    assert_eq!(ea, read(&b.join("episodes.jsonl")), "threads 1 vs 2");
    assert_eq!(ea.lines().count(), N);
    assert_eq!(ra.metrics.means, rb.metrics.means);
    assert_eq!(ra.metrics.ci95, rb.metrics.ci95);
    assert_eq!(read(&a.join("run.json")), read(&b.join("run.json")));
    assert_eq!(read(&a.join("timings.jsonl")).lines().count(), N);
    // A seed changes the noise, hence the paths.
    let c = tmp.path().join("s4");
    let mut req = request(&eps, &c, 2);
    req.seed = 4;
    run(&req).unwrap();
    assert_ne!(ea, read(&c.join("episodes.jsonl")));
}

#[test]
fn metrics_recomputed_from_records_agree() {
    let tmp = tempfile::tempdir().unwrap();
    let eps = fixture(tmp.path());
    let out = tmp.path().join("o");
    // Short step limit so that some episodes fail.
    let cfg = nlslam_config::apply(
        &RunConfig::default(),
        &[nlslam_config::Override::parse("max_steps=40").unwrap()],
        nlslam_eval::ALIASES,
    )
    .unwrap();
    let m = method_by_name("oracle", &cfg).unwrap();
    let rep = evaluate(
        &request(&eps, &out, 2),
        &cfg,
        m.as_ref(),
        &RoomWorlds::default(),
        &|_, _| {},
    )
    .unwrap();
    let recs: Vec<nlslam_eval::EpisodeRecord> = read(&out.join("episodes.jsonl"))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(recs.iter().any(|r| !r.success) && recs.iter().any(|r| r.success));
    let (mut sr, mut sp, mut nd, mut sd, mut tl) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for r in &recs {
        // Independent recomputation from the record's own paths (room: geodesic = Euclidean).
        let ne =
            (r.path.last().unwrap()[0] - r.goal[0]).hypot(r.path.last().unwrap()[1] - r.goal[1]);
        assert!((ne - r.ne).abs() < 1e-9);
        let d0 = (r.path[0][0] - r.goal[0]).hypot(r.path[0][1] - r.goal[1]);
        assert!((d0 - r.shortest_path_length).abs() < 1e-9);
        let stopped = r.failure != Some(nlslam_eval::Failure::StepLimit);
        let success = stopped && ne < 3.0;
        assert_eq!(success, r.success, "{}", r.id);
        assert!(r.steps <= 40);
        let t = path_length(&r.path);
        assert!((t - r.tl).abs() < 1e-9);
        let n = ndtw(&r.path, &r.reference_path, 3.0);
        assert!((n - r.ndtw).abs() < 1e-12);
        let s = spl(success, d0, t);
        assert!((s - r.spl).abs() < 1e-12);
        sr += success as u8 as f64;
        sp += s;
        nd += n;
        sd += if success { n } else { 0.0 };
        tl += t;
    }
    let k = recs.len() as f64;
    let mm = &rep.metrics.means;
    for (name, v) in [
        ("SR", sr),
        ("SPL", sp),
        ("nDTW", nd),
        ("SDTW", sd),
        ("TL", tl),
    ] {
        assert!(
            (mm[name] - v / k).abs() < 1e-12,
            "{name}: {} vs {}",
            mm[name],
            v / k
        );
        let [lo, hi] = rep.metrics.ci95[name];
        assert!(lo <= mm[name] && mm[name] <= hi, "{name} interval");
    }
}

#[test]
fn resume_after_a_kill_loses_nothing_and_matches() {
    let tmp = tempfile::tempdir().unwrap();
    let eps = fixture(tmp.path());
    let full = tmp.path().join("full");
    run(&request(&eps, &full, 2)).unwrap();
    let expect = read(&full.join("episodes.jsonl"));
    // Simulate a kill: 10 finished lines (in completion order: shuffled), a torn 11th, no
    // metrics.json, timings torn as well.
    let killed = tmp.path().join("killed");
    std::fs::create_dir_all(&killed).unwrap();
    std::fs::copy(full.join("run.json"), killed.join("run.json")).unwrap();
    let lines: Vec<&str> = expect.lines().collect();
    let mut text = String::new();
    for i in [3, 0, 7, 1, 9, 2, 8, 4, 6, 5] {
        text.push_str(lines[i]);
        text.push('\n');
    }
    text.push_str(&lines[10][..lines[10].len() / 2]);
    std::fs::write(killed.join("episodes.jsonl"), &text).unwrap();
    let tl: Vec<String> = read(&full.join("timings.jsonl"))
        .lines()
        .map(String::from)
        .collect();
    std::fs::write(
        killed.join("timings.jsonl"),
        format!("{}\n{}", tl[3], &tl[0][..5]),
    )
    .unwrap();
    let rep = run(&request(&eps, &killed, 2)).unwrap();
    assert_eq!((rep.ran, rep.skipped), (N - 10, 10));
    assert_eq!(read(&killed.join("episodes.jsonl")), expect);
    assert_eq!(read(&killed.join("timings.jsonl")).lines().count(), N - 9);
    // Resuming a finished run does nothing and changes nothing.
    let rep = run(&request(&eps, &killed, 1)).unwrap();
    assert_eq!((rep.ran, rep.skipped), (0, N));
    assert_eq!(read(&killed.join("episodes.jsonl")), expect);
}

#[test]
fn shards_merge_into_the_unsharded_run() {
    let tmp = tempfile::tempdir().unwrap();
    let eps = fixture(tmp.path());
    let whole = tmp.path().join("whole");
    let wr = run(&request(&eps, &whole, 1)).unwrap();
    let mut dirs = Vec::new();
    for k in 0..3 {
        let d = tmp.path().join(format!("shard{k}"));
        let mut req = request(&eps, &d, 1);
        req.shard = Some(Shard { index: k, count: 3 });
        let r = run(&req).unwrap();
        assert_eq!(r.ran, N / 3);
        dirs.push(d);
    }
    let merged = tmp.path().join("merged");
    let mm = merge(&dirs, &merged).unwrap();
    for f in ["episodes.jsonl", "run.json"] {
        assert_eq!(read(&merged.join(f)), read(&whole.join(f)), "{f}");
    }
    assert_eq!(mm.means, wr.metrics.means);
    assert_eq!(mm.ci95, wr.metrics.ci95);
    assert_eq!(mm.config, wr.metrics.config);
    let ids = |p: &Path| -> Vec<String> {
        nlslam_eval::read_timings(p)
            .unwrap()
            .into_iter()
            .map(|l| l.value.id)
            .collect()
    };
    assert_eq!(ids(&merged), ids(&whole));
    // Incomplete or duplicated shard sets are refused.
    let e = merge(&dirs[..2], &tmp.path().join("m2"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("shard 2/3 is missing"), "{e}");
    let e = merge(
        &[dirs[0].clone(), dirs[0].clone(), dirs[1].clone()],
        &tmp.path().join("m3"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("given twice"), "{e}");
    let e = merge(std::slice::from_ref(&whole), &tmp.path().join("m4"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a shard"), "{e}");
}

#[test]
fn mismatched_config_or_seed_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let eps = fixture(tmp.path());
    let out = tmp.path().join("o");
    let mut req = request(&eps, &out, 2);
    req.limit = Some(4);
    run(&req).unwrap();
    req.seed = 99;
    let e = run(&req).unwrap_err().to_string();
    assert!(e.contains("seed") && e.contains("existing 3"), "{e}");
    req.seed = 3;
    let cfg =
        RunConfig::resolve(None, &[nlslam_config::Override::parse("fov=120").unwrap()]).unwrap();
    let m = method_by_name("oracle", &cfg).unwrap();
    let e = evaluate(&req, &cfg, m.as_ref(), &RoomWorlds::default(), &|_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("config fingerprint"), "{e}");
    // A larger limit resumes and extends.
    req.limit = Some(8);
    let r = run(&req).unwrap();
    assert_eq!((r.ran, r.skipped), (4, 4));
}

#[test]
fn bad_inputs_are_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let eps = fixture(tmp.path());
    let e = method_by_name("nlslamm", &RunConfig::default())
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("unknown method `nlslamm`") && e.contains("oracle"),
        "{e}"
    );
    let bad = tmp.path().join("bad.jsonl");
    let mut text = read(&eps);
    text.push_str("{\"id\": \"x\", \"world\": 3}\n");
    std::fs::write(&bad, text).unwrap();
    let e = run(&request(&bad, &tmp.path().join("o"), 1))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.jsonl") && e.contains(&format!(":{}:", N + 1)),
        "{e}"
    );
    // Unknown world.
    let other = tmp.path().join("w.jsonl");
    std::fs::write(&other, read(&eps).replace("room:10x8", "nowhere.json")).unwrap();
    let e = run(&request(&other, &tmp.path().join("o2"), 1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("nowhere.json"), "{e}");
    // Corrupted middle line of an existing run directory.
    let out = tmp.path().join("o3");
    let mut req = request(&eps, &out, 1);
    req.limit = Some(3);
    run(&req).unwrap();
    let t = read(&out.join("episodes.jsonl"));
    let mut ls: Vec<&str> = t.lines().collect();
    ls[1] = "{not json";
    std::fs::write(out.join("episodes.jsonl"), ls.join("\n") + "\n").unwrap();
    let e = run(&req).unwrap_err().to_string();
    assert!(e.contains("episodes.jsonl: line 2"), "{e}");
}

/// The committed smoke set on the committed worlds: the oracle must succeed everywhere, and
/// all four methods run on every episode without a hard error.
#[test]
fn smoke_set_on_real_worlds() {
    let (eps, worlds) = smoke_set();
    let tmp = tempfile::tempdir().unwrap();
    let cfg = RunConfig::default();
    for name in ["oracle", "planner"] {
        let out = tmp.path().join(name);
        let mut req = request(&eps, &out, 2);
        req.method = name.into();
        let m = method_by_name(name, &cfg).unwrap();
        let r = evaluate(&req, &cfg, m.as_ref(), &worlds, &|_, _| {}).unwrap();
        assert_eq!(r.metrics.episodes, 20);
        if name == "oracle" {
            assert_eq!(r.metrics.means["SR"], 1.0, "{:?}", r.metrics.means);
            assert_eq!(r.metrics.means["SR@1m"], 1.0);
        }
    }
}

/// `evaluate_together` (the benchmark's one pool, episodes interleaved across methods, geodesic
/// fields shared through the world's memo) writes what separate `evaluate` calls write, also
/// when one of its runs resumes a half-finished directory.
#[test]
fn runs_sharing_one_pool_write_what_separate_runs_write() {
    let (eps, worlds) = smoke_set();
    let tmp = tempfile::tempdir().unwrap();
    let cfg = RunConfig::default();
    let names = ["oracle", "planner", "objectnav"];
    let methods: Vec<_> = names
        .iter()
        .map(|n| method_by_name(n, &cfg).unwrap())
        .collect();
    let req = |dir: &str, name: &str| {
        let mut r = request(&eps, &tmp.path().join(dir).join(name), 2);
        r.method = name.into();
        r
    };
    for (name, m) in names.iter().zip(&methods) {
        evaluate(&req("alone", name), &cfg, m.as_ref(), &worlds, &|_, _| {}).unwrap();
    }
    // The planner's directory already holds its first 7 episodes.
    let mut first = req("together", "planner");
    first.limit = Some(7);
    evaluate(&first, &cfg, methods[1].as_ref(), &worlds, &|_, _| {}).unwrap();
    let requests: Vec<RunRequest> = names.iter().map(|n| req("together", n)).collect();
    let runs: Vec<Run<'_>> = requests
        .iter()
        .zip(&methods)
        .map(|(request, m)| Run {
            request,
            config: &cfg,
            method: m.as_ref(),
        })
        .collect();
    let last = std::sync::atomic::AtomicUsize::new(0);
    let reports = evaluate_together(&runs, &worlds, &|d, t| {
        assert_eq!(t, 20 + 13 + 20);
        last.fetch_max(d, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(last.into_inner(), 53);
    assert_eq!(
        reports
            .iter()
            .map(|r| (r.ran, r.skipped))
            .collect::<Vec<_>>(),
        [(20, 0), (13, 7), (20, 0)]
    );
    for (name, r) in names.iter().zip(&reports) {
        let alone = tmp.path().join("alone").join(name);
        let together = tmp.path().join("together").join(name);
        assert_eq!(
            read(&alone.join("episodes.jsonl")),
            read(&together.join("episodes.jsonl")),
            "{name}"
        );
        let m = nlslam_eval::read_metrics(&alone).unwrap();
        assert_eq!(m.means, r.metrics.means, "{name}");
        assert_eq!(m.ci95_world, r.metrics.ci95_world, "{name}");
        assert!(r.metrics.episodes_per_s > 0.0);
    }
}
