//! Helpers shared by the end-to-end tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Path of the `nlslam` binary built for this test run.
pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_nlslam"))
}

/// Repository root (where `worlds/`, `instructions/` live).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

/// `../shared/data` beside the repository (CI has it there).
pub fn shared_data() -> PathBuf {
    nlslam_shared_data::dir()
}

/// Run `nlslam ARGS` in `dir` and return its output.
pub fn nlslam(dir: &Path, args: &[&str]) -> Output {
    Command::new(bin())
        .current_dir(dir)
        .args(args)
        .output()
        .expect("spawn nlslam")
}

/// Assert success and return stdout as a string, printing stderr on failure.
pub fn ok(out: Output) -> String {
    assert!(
        out.status.success(),
        "nlslam failed ({:?}):\nstderr:\n{}\nstdout:\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8(out.stdout).expect("utf-8 stdout")
}

/// Assert failure with exit code 2 and a one-line error; return stderr. The note naming the
/// run's text encoder (`text encoder: ...`, or the warning that the compiled-in table stands in
/// for a missing model), which `eval`/`benchmark` print once the model is loaded, is not part
/// of the error and is not counted.
pub fn bad_input(out: Output) -> String {
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "expected exit 2, stderr: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    let error_lines = err
        .trim_end()
        .lines()
        .filter(|l| {
            !l.starts_with("text encoder: ") && !l.starts_with("warning: no text encoder at ")
        })
        .count();
    assert_eq!(error_lines, 1, "expected one line: {err}");
    err
}
