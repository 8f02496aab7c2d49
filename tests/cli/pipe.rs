//! A closed standard output (`nlslam ... | head`) ends a command quietly: exit 0, no panic
//! message (regression: `println!` panicked on the broken pipe).

use crate::common::bin;
use std::path::Path;
use std::process::{Command, Stdio};

/// Run `nlslam ARGS` in `dir` with stdout a pipe whose reading end is closed at once; return
/// the exit code and stderr.
fn with_closed_stdout(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let mut child = Command::new(bin())
        .current_dir(dir)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn nlslam");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("wait for nlslam");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn closed_stdout_is_not_a_panic() {
    let t = tempfile::tempdir().unwrap();
    nlslam_episodes::write_jsonl(
        t.path().join("eps.jsonl"),
        &nlslam_eval::fixture::room_episodes(9.0, 7.0, 3, 11),
    )
    .unwrap();
    let eval = [
        "eval",
        "--episodes",
        "eps.jsonl",
        "--method",
        "oracle",
        "--threads",
        "1",
        "--out",
        "r",
    ];
    let cases: [&[&str]; 5] = [
        &["parse", "Go forward to the piano. Stop at the table."],
        &eval,
        &["merge", "r", "--out", "m"], // not a shard: an error, still on stderr only
        &["report", "r", "--out", "rep"],
        &["--help"],
    ];
    for args in cases {
        let (code, err) = with_closed_stdout(t.path(), args);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!err.contains("Broken pipe"), "{args:?}: {err}");
        if args[0] != "merge" {
            assert_eq!(code, Some(0), "{args:?}: {err}");
        }
    }
}
