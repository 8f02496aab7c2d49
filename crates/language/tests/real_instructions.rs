//! Every real R2R / REVERIE instruction (`../shared/data/instructions_real/`) parses without
//! error into a valid graph; most yield a landmark and an action.

use nlslam_language::parse;
use std::path::PathBuf;

fn data_dir() -> PathBuf {
    nlslam_shared_data::path("instructions_real")
}

/// (lines, with >= 1 landmark, with >= 1 action, with both)
fn run(file: &str) -> (usize, usize, usize, usize) {
    let path = data_dir().join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let (mut n, mut lm, mut act, mut both) = (0, 0, 0, 0);
    for line in text.lines() {
        let out = parse(line).unwrap_or_else(|e| panic!("{line:?}: {e}"));
        out.graph
            .validate()
            .unwrap_or_else(|e| panic!("{line:?}: {e}"));
        // deterministic: the same text gives the same graph
        assert_eq!(parse(line).unwrap(), out);
        let (l, a) = (
            !out.graph.landmarks.is_empty(),
            !out.graph.transitions.is_empty(),
        );
        n += 1;
        lm += usize::from(l);
        act += usize::from(a);
        both += usize::from(l && a);
    }
    eprintln!("{file}: {n} lines, {lm} with a landmark, {act} with an action, {both} with both");
    (n, lm, act, both)
}

#[test]
fn r2r_val_seen_parses() {
    let (n, lm, act, both) = run("R2R_val_seen.txt");
    assert_eq!(n, 1021);
    assert!(lm * 100 >= n * 95, "{lm}/{n} with a landmark");
    assert!(act == n, "{act}/{n} with an action");
    assert!(both * 100 >= n * 95);
}

#[test]
fn reverie_val_seen_parses() {
    let (n, lm, act, both) = run("REVERIE_val_seen.txt");
    assert_eq!(n, 1360);
    assert!(lm * 100 >= n * 98, "{lm}/{n} with a landmark");
    assert!(act * 100 >= n * 99, "{act}/{n} with an action");
    assert!(both * 100 >= n * 97);
}
