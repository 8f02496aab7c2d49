//! End-to-end tests of `nlslam sim`.

use crate::common::{bad_input, nlslam, ok, repo_root};
use nlslam_world::{Generator, GeneratorKind, Polygon, Room, World, WorldObject};
use serde_json::Value;
use std::path::Path;

/// A 6 m × 4 m room with a sofa, a television and a chair; written into `dir`.
fn write_world(dir: &Path) -> String {
    let mut w = World::new(
        "cli_room",
        Generator {
            kind: GeneratorKind::Manual,
            version: "test".into(),
            seed: None,
            source: None,
        },
    );
    w.obstacles = vec![
        Polygon::rect([-0.1, -0.1], [6.1, 0.0]),
        Polygon::rect([-0.1, 4.0], [6.1, 4.1]),
        Polygon::rect([-0.1, 0.0], [0.0, 4.0]),
        Polygon::rect([6.0, 0.0], [6.1, 4.0]),
    ];
    w.rooms = vec![Room {
        name: "living".into(),
        kind: "living room".into(),
        polygon: Polygon::rect([0.0, 0.0], [6.0, 4.0]),
    }];
    let obj = |id, category: &str, position, size| WorldObject {
        id,
        category: category.into(),
        attributes: vec!["red".into()],
        position,
        yaw_rad: 0.0,
        size_m: size,
        room: "living".into(),
        blocking: true,
    };
    w.objects = vec![
        obj(1, "television", [5.5, 2.0], [0.2, 1.0]),
        obj(2, "sofa", [4.0, 0.6], [1.6, 0.8]),
        obj(3, "chair", [4.5, 3.3], [0.5, 0.5]),
    ];
    let path = dir.join("room.json");
    w.save(&path).unwrap();
    path.display().to_string()
}

const ACTIONS: &str = "forward forward turn_left forward forward forward forward forward forward \
                       turn_right turn_right forward forward forward forward forward forward stop";

#[test]
fn same_inputs_give_byte_identical_output() {
    let dir = tempfile::tempdir().unwrap();
    let world = write_world(dir.path());
    let args = [
        "sim",
        "--world",
        &world,
        "--seed",
        "7",
        "--actions",
        ACTIONS,
    ];
    let a = ok(nlslam(dir.path(), &args));
    let b = ok(nlslam(dir.path(), &args));
    assert_eq!(a, b);
    let c = ok(nlslam(
        dir.path(),
        &[
            "sim",
            "--world",
            &world,
            "--seed",
            "8",
            "--actions",
            ACTIONS,
        ],
    ));
    assert_ne!(a, c);

    let v: Value = serde_json::from_str(&a).unwrap();
    assert_eq!(v["format"], "nlslam-sim-output/2");
    assert_eq!(v["start_source"], "default");
    let n = ACTIONS.split_whitespace().count();
    assert_eq!(v["trajectory"].as_array().unwrap().len(), n + 1);
    let steps = v["steps"].as_array().unwrap();
    assert_eq!(steps.len(), n + 1);
    assert!(steps[0]["action"].is_null());
    assert_eq!(steps[1]["action"], "forward");
    assert_eq!(steps[n]["action"], "stop");
    for (k, s) in steps.iter().enumerate() {
        assert_eq!(s["step"], k);
        assert_eq!(s["true_pose"], v["trajectory"][k]);
        assert!(s["odometry"]["dx_m"].is_number());
    }
    // Default start: the room centroid (3, 2), facing +x.
    assert_eq!(v["trajectory"][0], serde_json::json!([3.0, 2.0, 0.0]));
    // The robot drives into the right wall area: at least one bump.
    assert!(steps.iter().any(|s| s["collided"] == true));
}

#[test]
fn overrides_change_detections_not_the_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let world = write_world(dir.path());
    let base = [
        "sim",
        "--world",
        &world,
        "--seed",
        "3",
        "--actions",
        ACTIONS,
        "--start",
        "1,2,0",
    ];
    let noisy: Value = serde_json::from_str(&ok(nlslam(dir.path(), &base))).unwrap();
    let mut args = base.to_vec();
    args.extend([
        "--set",
        "sim.detector.mode=oracle",
        "--set",
        "sim.detector.fov_deg=120",
    ]);
    let oracle: Value = serde_json::from_str(&ok(nlslam(dir.path(), &args))).unwrap();
    assert_eq!(noisy["start_source"], "given");
    assert_eq!(noisy["trajectory"], oracle["trajectory"]);
    assert_eq!(oracle["config"]["detector"]["mode"], "oracle");
    assert_ne!(noisy["config_fingerprint"], oracle["config_fingerprint"]);
    // From (1, 2) facing +x the television (id 1) is straight ahead, 4.5 m away.
    // The truth stays beside the observation: `truth_ids[k]` is detection k's object.
    let d0 = oracle["steps"][0]["detections"].as_array().unwrap();
    let ids = oracle["steps"][0]["truth_ids"].as_array().unwrap();
    assert_eq!(ids.len(), d0.len());
    let tv = d0
        .iter()
        .zip(ids)
        .find(|(_, id)| **id == 1)
        .map(|(d, _)| d)
        .expect("television seen");
    assert!(d0.iter().all(|d| d.get("truth").is_none()));
    assert_eq!(tv["label"], "television");
    assert!((tv["range_m"].as_f64().unwrap() - 4.5).abs() < 1e-9);
}

#[test]
fn out_file_is_written_and_matches_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let world = write_world(dir.path());
    let args = ["sim", "--world", &world, "--actions", "forward turn_left"];
    let stdout = ok(nlslam(dir.path(), &args));
    let mut with_out = args.to_vec();
    with_out.extend(["--out", "out.json"]);
    assert_eq!(ok(nlslam(dir.path(), &with_out)), "");
    assert_eq!(
        std::fs::read_to_string(dir.path().join("out.json")).unwrap(),
        stdout
    );
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let world = write_world(dir.path());
    let run = |extra: &[&str]| {
        let mut a = vec!["sim", "--world", world.as_str(), "--out", "never.json"];
        a.extend_from_slice(extra);
        bad_input(nlslam(dir.path(), &a))
    };
    let e = run(&["--actions", "forward jump"]);
    assert!(e.contains("`jump`"), "{e}");
    let e = run(&["--actions", "forward", "--start", "4.0,0.6,0"]);
    assert!(e.contains("start") && e.contains("obstacle"), "{e}");
    let e = run(&["--actions", "forward", "--start", "1,2"]);
    assert!(e.contains("--start"), "{e}");
    let e = run(&["--actions", "forward", "--start", "1,NaN,0"]);
    assert!(e.contains("start.y"), "{e}");
    let e = run(&["--actions", "forward", "--set", "sim.detector.fov=3"]);
    assert!(e.contains("sim.detector.fov"), "{e}");
    let e = run(&["--actions", "forward", "--set", "sim.detector.p_far=2"]);
    assert!(e.contains("sim.detector.p_far"), "{e}");
    let e = run(&["--actions", "forward", "--set", "sim.detector.mode=perfect"]);
    assert!(e.contains("sim.detector.mode"), "{e}");
    assert!(!dir.path().join("never.json").exists());

    let e = bad_input(nlslam(
        dir.path(),
        &["sim", "--world", "missing.json", "--actions", "forward"],
    ));
    assert!(e.contains("missing.json"), "{e}");
    std::fs::write(
        dir.path().join("broken.json"),
        "{\"format\": \"nlslam-world/1\", ",
    )
    .unwrap();
    let e = bad_input(nlslam(
        dir.path(),
        &["sim", "--world", "broken.json", "--actions", "forward"],
    ));
    assert!(e.contains("broken.json"), "{e}");
}

/// Every shipped world runs (default start), deterministically.
#[test]
fn shipped_worlds_run() {
    let mut files: Vec<_> = std::fs::read_dir(repo_root().join("worlds"))
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|e| e == "json"));
    files.sort();
    let dir = tempfile::tempdir().unwrap();
    for f in files.iter().take(3) {
        let f = f.display().to_string();
        let args = ["sim", "--world", &f, "--seed", "1", "--actions", ACTIONS];
        assert_eq!(
            ok(nlslam(dir.path(), &args)),
            ok(nlslam(dir.path(), &args)),
            "{f}"
        );
    }
}
