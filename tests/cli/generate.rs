//! End-to-end tests of `nlslam generate`.

use crate::common::{bad_input, nlslam, ok, repo_root};
use std::path::Path;

/// A temp folder with two of the repository's worlds.
fn two_worlds(dir: &Path) -> std::path::PathBuf {
    let w = dir.join("worlds");
    std::fs::create_dir_all(&w).unwrap();
    for name in ["house_00.json", "office_00.json"] {
        std::fs::copy(repo_root().join("worlds").join(name), w.join(name)).unwrap();
    }
    w
}

fn generate(dir: &Path, seed: &str, out: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "generate",
        "--worlds",
        "worlds",
        "--episodes",
        "6",
        "--seed",
        seed,
        "--out",
        out,
    ];
    args.extend_from_slice(extra);
    nlslam(dir, &args)
}

#[test]
fn generate_writes_episodes_and_prints_table_one() {
    let dir = tempfile::tempdir().unwrap();
    two_worlds(dir.path());
    let stdout = ok(generate(
        dir.path(),
        "3",
        "eps.jsonl",
        &["--stats-md", "stats.md"],
    ));
    for must in [
        "wrote 6 episodes",
        "| Dataset |",
        "OC-VLN (paper)",
        "| 7.3 | 44 | 29 | 8 |",
        "oc2d (ours, seed 3)",
    ] {
        assert!(stdout.contains(must), "missing {must:?} in\n{stdout}");
    }
    let text = std::fs::read_to_string(dir.path().join("eps.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 6);
    for (i, e) in lines.iter().enumerate() {
        assert_eq!(e["id"], format!("oc2d-{i:05}"));
        // Round robin over the worlds in file-name order.
        assert_eq!(e["world"], ["house_00.json", "office_00.json"][i % 2]);
        for key in [
            "start",
            "goal_object",
            "goal",
            "reference_path",
            "instruction",
            "gold",
        ] {
            assert!(e.get(key).is_some(), "{key} missing: {e}");
        }
    }
    assert!(
        std::fs::read_to_string(dir.path().join("stats.md"))
            .unwrap()
            .contains("| Dataset |")
    );
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let dir = tempfile::tempdir().unwrap();
    two_worlds(dir.path());
    ok(generate(dir.path(), "9", "a.jsonl", &[]));
    ok(generate(dir.path(), "9", "b.jsonl", &[]));
    ok(generate(dir.path(), "10", "c.jsonl", &[]));
    let read = |f: &str| std::fs::read(dir.path().join(f)).unwrap();
    assert_eq!(read("a.jsonl"), read("b.jsonl"));
    assert_ne!(read("a.jsonl"), read("c.jsonl"));
}

#[test]
fn set_overrides_the_config() {
    let dir = tempfile::tempdir().unwrap();
    two_worlds(dir.path());
    ok(generate(
        dir.path(),
        "1",
        "short.jsonl",
        &["--set", "max_path_m=6", "--set", "min_path_m=5"],
    ));
    for line in std::fs::read_to_string(dir.path().join("short.jsonl"))
        .unwrap()
        .lines()
    {
        let e: serde_json::Value = serde_json::from_str(line).unwrap();
        let p = e["reference_path"].as_array().unwrap();
        let len: f64 = p
            .windows(2)
            .map(|w| {
                let (a, b) = (&w[0], &w[1]);
                let dx = a[0].as_f64().unwrap() - b[0].as_f64().unwrap();
                let dy = a[1].as_f64().unwrap() - b[1].as_f64().unwrap();
                dx.hypot(dy)
            })
            .sum();
        // Geodesic in [5, 6] m; the string-pulled path may only be shorter than the grid path.
        assert!(len > 4.5 && len < 6.3, "{len}");
    }
}

#[test]
fn bad_input_is_one_line_exit_2_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    two_worlds(dir.path());
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--set", "no_such_key=1"], "no_such_key"),
        (vec!["--set", "max_path_m=2"], "max_path_m"),
        (
            vec!["--set", "reference.ambiguous_share=1.5"],
            "ambiguous_share",
        ),
    ];
    for (extra, needle) in cases {
        let err = bad_input(generate(dir.path(), "1", "x.jsonl", &extra));
        assert!(err.contains(needle), "{err}");
        assert!(!dir.path().join("x.jsonl").exists());
    }
    // Missing folder.
    let err = bad_input(nlslam(
        dir.path(),
        &[
            "generate",
            "--worlds",
            "nope",
            "--episodes",
            "2",
            "--seed",
            "1",
            "--out",
            "x.jsonl",
        ],
    ));
    assert!(err.contains("nope"), "{err}");
    // Zero episodes.
    let err = bad_input(nlslam(
        dir.path(),
        &[
            "generate",
            "--worlds",
            "worlds",
            "--episodes",
            "0",
            "--seed",
            "1",
            "--out",
            "x.jsonl",
        ],
    ));
    assert!(err.contains("--episodes"), "{err}");
    // A malformed world file is named.
    std::fs::write(
        dir.path().join("worlds/broken.json"),
        "{\"format\": \"nlslam-world/1\",",
    )
    .unwrap();
    let err = bad_input(generate(dir.path(), "1", "x.jsonl", &[]));
    assert!(err.contains("broken.json"), "{err}");
    assert!(!dir.path().join("x.jsonl").exists());
    // Only leftover: none (no temp files beside the output).
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["worlds"], "{names:?}");
}

/// `--split NAME` reads `WORLDS/NAME/` and names the worlds `NAME/FILE` in the episodes, so
/// that they resolve under `WORLDS` like every episode; a split must be a folder name.
#[test]
fn split_worlds_are_named_by_split() {
    let dir = tempfile::tempdir().unwrap();
    let w = dir.path().join("worlds/val_unseen");
    std::fs::create_dir_all(&w).unwrap();
    std::fs::copy(
        repo_root().join("worlds/val_unseen/house_30.json"),
        w.join("house_30.json"),
    )
    .unwrap();
    let stdout = ok(generate(
        dir.path(),
        "4",
        "v.jsonl",
        &["--split", "val_unseen"],
    ));
    assert!(stdout.contains("key objects"), "{stdout}");
    let text = std::fs::read_to_string(dir.path().join("v.jsonl")).unwrap();
    for l in text.lines() {
        let e: serde_json::Value = serde_json::from_str(l).unwrap();
        assert_eq!(e["world"], "val_unseen/house_30.json");
    }
    let e = bad_input(generate(dir.path(), "4", "x.jsonl", &["--split", "../x"]));
    assert!(e.contains("--split"), "{e}");
}
