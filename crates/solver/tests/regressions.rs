//! Regression tests for bugs the fuzzers found (inputs in `fuzz/regressions/`).

use nlslam_solver::io::{Format, parse};
use nlslam_solver::{LevenbergMarquardt, LevenbergMarquardtParams};

/// fuzz/regressions/pose_graph/isam_pose_only_seen_through_known_landmark: pose 7 appears only
/// in a `LANDMARK` line whose landmark was initialised by an earlier pose, and was left
/// without an initial value (the optimiser then refused the dataset).
#[test]
fn pose_seen_only_through_an_initialised_landmark_gets_an_initial_value() {
    let text = "EDGE2 0 1 1 0 0 1 0 0 1 0 1\nLANDMARK 1 5 2 1 1 0 1\nLANDMARK 7 5 3 1 1 0 1\n";
    let mut ds = parse(text, Format::IsamText, "regression").unwrap();
    for f in ds.graph.factors() {
        for k in f.keys() {
            assert!(ds.initial.get(*k).is_some(), "{k:?} has no initial value");
        }
    }
    assert_eq!(ds.num_poses, 3);
    ds.anchor_first_pose([1e-3, 1e-3, 1e-4]).unwrap();
    LevenbergMarquardt::new(LevenbergMarquardtParams::default())
        .optimize(&ds.graph, &ds.initial)
        .unwrap();
}
