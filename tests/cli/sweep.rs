//! End-to-end tests of `nlslam sweep` on synthetic room episodes (worlds `room:WxH`, no world
//! file needed).

use crate::common::{bad_input, nlslam, ok};
use std::path::Path;

fn episodes(dir: &Path, n: usize) -> String {
    let p = dir.join("eps.jsonl");
    nlslam_episodes::write_jsonl(&p, &nlslam_eval::fixture::room_episodes(9.0, 7.0, n, 5)).unwrap();
    "eps.jsonl".into()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}

#[test]
fn sweep_writes_a_well_formed_csv_and_plots_and_resumes() {
    let t = tempfile::tempdir().unwrap();
    let eps = episodes(t.path(), 4);
    let args = [
        "sweep",
        "--episodes",
        &eps,
        "--method",
        "oracle",
        "--grid",
        "success_distance=0.05,3",
        "--seeds",
        "2",
        "--seed",
        "7",
        "--threads",
        "2",
        "--out",
        "sw",
    ];
    let out = ok(nlslam(t.path(), &args));
    assert!(
        out.contains("4 cells (4 run now, 0 already complete)"),
        "{out}"
    );
    let csv = read(&t.path().join("sw/sweep.csv"));
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "success_distance,seed,episodes,SR,SR_lo,SR_hi,SPL,SPL_lo,SPL_hi,OSR,OSR_lo,OSR_hi,nDTW,nDTW_lo,nDTW_hi,dir"
    );
    assert_eq!(lines.len(), 5, "{csv}");
    let width = lines[0].split(',').count();
    let rows: Vec<Vec<&str>> = lines[1..].iter().map(|l| l.split(',').collect()).collect();
    for r in &rows {
        assert_eq!(r.len(), width, "{csv}");
        assert_eq!(r[2], "4");
        for v in &r[3..15] {
            let x: f64 = v.parse().unwrap();
            assert!((0.0..=1.0).contains(&x), "{csv}");
        }
        // mean inside its interval
        for m in 0..4 {
            let (mean, lo, hi): (f64, f64, f64) = (
                r[3 + 3 * m].parse().unwrap(),
                r[4 + 3 * m].parse().unwrap(),
                r[5 + 3 * m].parse().unwrap(),
            );
            assert!(lo <= mean + 1e-9 && mean <= hi + 1e-9, "{csv}");
        }
        assert!(
            t.path()
                .join("sw")
                .join(r[15])
                .join("metrics.json")
                .exists()
        );
    }
    assert_eq!(
        rows.iter().map(|r| (r[0], r[1])).collect::<Vec<_>>(),
        [("0.05", "7"), ("0.05", "8"), ("3", "7"), ("3", "8")]
    );
    // The oracle succeeds at 3 m but not at 5 cm.
    assert_eq!(rows[2][3], "1.000000");
    assert!(rows[0][3].parse::<f64>().unwrap() < 1.0, "{csv}");
    let by = read(&t.path().join("sw/sweep_by_success_distance.csv"));
    assert_eq!(by.lines().count(), 3, "{by}");
    assert!(
        by.lines().nth(2).unwrap().starts_with("3,2,8,1.000000"),
        "{by}"
    );
    let svg = read(&t.path().join("sw/sweep_success_distance.svg"));
    assert!(svg.starts_with("<svg") && svg.contains("nDTW"));
    // Same seeds, same files: re-running skips every cell and rewrites the same CSV.
    let again = ok(nlslam(t.path(), &args));
    assert!(again.contains("(0 run now, 4 already complete)"), "{again}");
    assert_eq!(read(&t.path().join("sw/sweep.csv")), csv);
}

#[test]
fn sweep_rejects_bad_grids_and_keys() {
    let t = tempfile::tempdir().unwrap();
    let eps = episodes(t.path(), 2);
    let base = ["sweep", "--episodes", &eps, "--out", "sw"];
    let base = [&base[..], &["--method", "oracle"]].concat();
    let e = bad_input(nlslam(
        t.path(),
        &[&base[..], &["--grid", "alpha"]].concat(),
    ));
    assert!(e.contains("--grid `alpha`"), "{e}");
    let e = bad_input(nlslam(
        t.path(),
        &[&base[..], &["--grid", "no.such.key=1,2"]].concat(),
    ));
    assert!(e.contains("no.such.key"), "{e}");
    assert!(
        !t.path().join("sw/cells").exists(),
        "nothing may run before every cell validates"
    );
    let e = bad_input(nlslam(
        t.path(),
        &[&base[..], &["--grid", "max_steps=10", "--seeds", "0"]].concat(),
    ));
    assert!(e.contains("--seeds"), "{e}");
    let e = bad_input(nlslam(
        t.path(),
        &[
            "sweep",
            "--episodes",
            &eps,
            "--out",
            "sw",
            "--method",
            "nope",
            "--grid",
            "max_steps=10",
        ],
    ));
    assert!(e.contains("nope"), "{e}");
}
