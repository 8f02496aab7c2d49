//! End-to-end tests of what `nlslam eval` does with its run directory and its configuration
//! when a user misuses it: out-of-range values, two runs on one directory, kills at random
//! points, damaged files, invalid episodes.

use crate::common::{bad_input, bin, nlslam, ok};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// `n` synthetic room episodes (`room:9x7`, no world file needed) in `dir/eps.jsonl`.
fn episodes(dir: &Path, n: usize) -> String {
    let p = dir.join("eps.jsonl");
    nlslam_episodes::write_jsonl(&p, &nlslam_eval::fixture::room_episodes(9.0, 7.0, n, 23))
        .unwrap();
    "eps.jsonl".into()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

fn eval_args<'a>(eps: &'a str, method: &'a str, out: &'a str) -> Vec<&'a str> {
    vec![
        "eval",
        "--episodes",
        eps,
        "--method",
        method,
        "--seed",
        "4",
        "--threads",
        "2",
        "--out",
        out,
    ]
}

/// `metrics.json` without its wall-clock fields.
fn deterministic_metrics(dir: &Path) -> serde_json::Value {
    let mut m: serde_json::Value = serde_json::from_str(&read(&dir.join("metrics.json"))).unwrap();
    let o = m.as_object_mut().unwrap();
    for k in [
        "step_latency_us",
        "stage_profile",
        "episodes_per_s",
        "threads",
    ] {
        o.remove(k);
    }
    m
}

#[test]
fn out_of_range_config_is_refused_before_a_run_directory_exists() {
    let t = tempfile::tempdir().unwrap();
    let eps = episodes(t.path(), 3);
    for (set, key) in [
        ("alpha=-1", "agent.alpha"),
        ("similarity_threshold=2", "agent.similarity_threshold"),
        ("sim.detector.p_near=3", "sim.detector.p_near"),
        ("max_steps=0", "eval.max_steps"),
    ] {
        let mut args = eval_args(&eps, "nlslam", "r");
        args.extend(["--set", set]);
        let err = bad_input(nlslam(t.path(), &args));
        assert!(err.contains(&format!("`{key}`")), "{set}: {err}");
        assert!(
            !t.path().join("r").exists(),
            "{set}: a run directory was made"
        );
    }
}

#[test]
fn run_accepts_every_config_file_eval_accepts() {
    let t = tempfile::tempdir().unwrap();
    // A file with every section `eval` takes, `baselines` included.
    std::fs::write(
        t.path().join("c.toml"),
        "[agent]\nalpha = 4.0\n[baselines.objectnav]\nreach_m = 1.0\n[eval]\nmax_steps = 60\n",
    )
    .unwrap();
    let eps = episodes(t.path(), 2);
    let mut args = eval_args(&eps, "nlslam", "r");
    args.extend(["--config", "c.toml"]);
    ok(nlslam(t.path(), &args));
    let m: serde_json::Value =
        serde_json::from_str(&read(&t.path().join("r/metrics.json"))).unwrap();
    assert_eq!(m["config"]["agent"]["alpha"], 4.0);
    assert_eq!(m["config"]["eval"]["max_steps"], 60);
    // Derived from eval.max_steps, since the file does not set it.
    assert_eq!(m["config"]["agent"]["max_steps"], 60);
}

#[test]
fn a_second_run_on_one_directory_is_refused_naming_the_holder() {
    let t = tempfile::tempdir().unwrap();
    let eps = episodes(t.path(), 40);
    ok(nlslam(t.path(), &eval_args(&eps, "nlslam", "reference")));
    // The first run is stopped (SIGSTOP) as soon as it owns the directory and continued
    // (SIGCONT) after the second has tried: it holds the lock whatever the machine's speed (a
    // warm vector cache makes these 40 episodes take well under a second).
    let mut first = Command::new(bin())
        .current_dir(t.path())
        .args(eval_args(&eps, "nlslam", "r"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the first run owns the directory.
    let lock = t.path().join("r/.lock");
    let t0 = Instant::now();
    while !read_or_empty(&lock).starts_with("pid ") {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "first run never took the lock"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    let signal = |sig: &str| {
        let ok = Command::new("kill")
            .args([sig, &first.id().to_string()])
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "kill {sig} {}", first.id());
    };
    signal("-STOP");
    let second = nlslam(t.path(), &eval_args(&eps, "nlslam", "r"));
    signal("-CONT");
    let status = first.wait().unwrap();
    assert!(status.success(), "the first run failed");
    // The second was refused at once, naming the first.
    let err = bad_input(second);
    assert!(
        err.contains("in use by pid") && err.contains("on host"),
        "{err}"
    );
    assert_eq!(
        read(&t.path().join("r/episodes.jsonl")),
        read(&t.path().join("reference/episodes.jsonl"))
    );
    // The lock dies with its holder: a resume on the finished directory runs at once.
    let out = ok(nlslam(t.path(), &eval_args(&eps, "nlslam", "r")));
    assert!(out.contains("0 episodes run, 40 already done"), "{out}");
}

fn read_or_empty(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_default()
}

#[test]
fn sigkill_at_random_points_then_resume_is_byte_identical() {
    let t = tempfile::tempdir().unwrap();
    let eps = episodes(t.path(), 40);
    let t0 = Instant::now();
    ok(nlslam(t.path(), &eval_args(&eps, "nlslam", "reference")));
    let full = t0.elapsed();
    // Kill times drawn from a fixed seed, spread over the length of an uninterrupted run.
    let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
    for _ in 0..5 {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let frac = 0.1 + 0.8 * ((state >> 11) as f64 / (1u64 << 53) as f64);
        let mut child = Command::new(bin())
            .current_dir(t.path())
            .args(eval_args(&eps, "nlslam", "r"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(full.mul_f64(frac));
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
    }
    ok(nlslam(t.path(), &eval_args(&eps, "nlslam", "r")));
    assert_eq!(
        read(&t.path().join("r/episodes.jsonl")),
        read(&t.path().join("reference/episodes.jsonl"))
    );
    assert_eq!(
        deterministic_metrics(&t.path().join("r")),
        deterministic_metrics(&t.path().join("reference"))
    );
}

#[test]
fn resume_drops_a_torn_last_line_and_an_exact_duplicate() {
    let t = tempfile::tempdir().unwrap();
    let eps = episodes(t.path(), 6);
    ok(nlslam(t.path(), &eval_args(&eps, "oracle", "reference")));
    let mut args = eval_args(&eps, "oracle", "r");
    args.extend(["--limit", "4"]);
    ok(nlslam(t.path(), &args));
    let p = t.path().join("r/episodes.jsonl");
    let text = read(&p);
    let first = text.lines().next().unwrap().to_string();
    // A requeued job's exact duplicate, then a record cut mid-write.
    std::fs::write(&p, format!("{text}{first}\n{}", &first[..first.len() / 2])).unwrap();
    let out = ok(nlslam(t.path(), &eval_args(&eps, "oracle", "r")));
    assert!(out.contains("2 episodes run, 4 already done"), "{out}");
    assert_eq!(read(&p), read(&t.path().join("reference/episodes.jsonl")));
}

#[test]
fn a_damaged_directory_names_its_line_and_repair_recovers_it() {
    let t = tempfile::tempdir().unwrap();
    let eps = episodes(t.path(), 6);
    ok(nlslam(t.path(), &eval_args(&eps, "oracle", "reference")));
    ok(nlslam(t.path(), &eval_args(&eps, "oracle", "r")));
    let p = t.path().join("r/episodes.jsonl");
    let mut lines: Vec<String> = read(&p).lines().map(String::from).collect();
    // Line 3 garbled, and a different record of episode index 0 appended (line 7).
    lines[2] = "{\"index\": 2, garbage".into();
    let other = lines[0].replace("\"success\":true", "\"success\":false");
    assert_ne!(other, lines[0]);
    lines.push(other);
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let err = bad_input(nlslam(t.path(), &eval_args(&eps, "oracle", "r")));
    assert!(err.contains("episodes.jsonl: line 3"), "{err}");
    // With the garbled line alone fixed, the conflicting duplicate is named with both lines.
    let mut fixed = lines.clone();
    fixed[2] = read(&t.path().join("reference/episodes.jsonl"))
        .lines()
        .nth(2)
        .unwrap()
        .to_string();
    std::fs::write(&p, fixed.join("\n") + "\n").unwrap();
    let err = bad_input(nlslam(t.path(), &eval_args(&eps, "oracle", "r")));
    assert!(
        err.contains("line 7") && err.contains("line 1") && err.contains("--repair"),
        "{err}"
    );
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let mut args = eval_args(&eps, "oracle", "r");
    args.push("--repair");
    let out = ok(nlslam(t.path(), &args));
    assert!(out.contains("dropped 1 malformed, 1 duplicate"), "{out}");
    assert!(out.contains("1 episodes run, 5 already done"), "{out}");
    assert_eq!(read(&p), read(&t.path().join("reference/episodes.jsonl")));
}

#[test]
fn an_invalid_episode_is_recorded_counted_and_fails_the_run_unless_allowed() {
    let t = tempfile::tempdir().unwrap();
    let mut eps = nlslam_eval::fixture::room_episodes(9.0, 7.0, 5, 23);
    // Episode 2, moved west as a whole so that its start is inside the room's west wall (a
    // well-formed record that cannot be run).
    let dx = -0.05 - eps[2].start.x_m;
    eps[2].start.x_m += dx;
    for p in &mut eps[2].reference_path {
        p[0] += dx;
    }
    eps[2].goal[0] += dx;
    nlslam_episodes::write_jsonl(t.path().join("eps.jsonl"), &eps).unwrap();
    let out = nlslam(t.path(), &eval_args("eps.jsonl", "oracle", "r"));
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    let last = err.trim_end().lines().last().unwrap();
    assert!(
        last.contains("1 invalid episode(s)") && last.contains("--allow-invalid"),
        "{err}"
    );
    assert!(err.contains("invalid episode room-0002"), "{err}");
    let m: serde_json::Value =
        serde_json::from_str(&read(&t.path().join("r/metrics.json"))).unwrap();
    assert_eq!(m["invalid_episodes"], 1);
    assert_eq!(m["episodes"], 4, "the invalid episode is not averaged");
    // World-cluster intervals beside the per-episode ones (one world here).
    assert_eq!(m["worlds"], 1);
    assert!(m["ci95_world"]["SR"].is_array(), "{}", m["ci95_world"]);
    assert_eq!(m["SR"], 1.0);
    let rec: serde_json::Value = serde_json::from_str(
        read(&t.path().join("r/episodes.jsonl"))
            .lines()
            .nth(2)
            .unwrap(),
    )
    .unwrap();
    assert_eq!(rec["failure"], "invalid_episode");
    assert!(
        rec["invalid_reason"].as_str().unwrap().contains("start"),
        "{rec}"
    );
    let mut args = eval_args("eps.jsonl", "oracle", "r");
    args.push("--allow-invalid");
    let out = nlslam(t.path(), &args);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("invalid episode room-0002"));
}
