//! Bad episode files give typed errors naming the file, the line and the field.

use nlslam_episodes::synthetic::SyntheticWorld;
use nlslam_episodes::{
    Episode, EpisodeError, EpisodeGeneratorConfig, NavWorld, check_episode, generate_episode,
    read_jsonl, validate_in_world, write_jsonl,
};

fn one() -> Episode {
    let w = SyntheticWorld::two_rooms();
    let cfg = EpisodeGeneratorConfig {
        min_path_m: 3.0,
        max_path_m: 9.0,
        ..Default::default()
    };
    generate_episode(&w, "e-1", 1, &cfg).unwrap()
}

fn write_lines(lines: &[String]) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("eps.jsonl");
    std::fs::write(&p, lines.join("\n")).unwrap();
    (dir, p)
}

fn err_of(lines: &[String]) -> String {
    let (_d, p) = write_lines(lines);
    let e = read_jsonl(&p).unwrap_err();
    let s = e.to_string();
    assert!(s.contains("eps.jsonl"), "{s}");
    s
}

#[test]
fn round_trip_and_blank_lines() {
    let e = one();
    let good = serde_json::to_string(&e).unwrap();
    let (_d, p) = write_lines(&[good.clone(), String::new(), good.replace("e-1", "e-2")]);
    let eps = read_jsonl(&p).unwrap();
    assert_eq!(eps.len(), 2);
    assert_eq!(eps[0], e);
}

#[test]
fn malformed_json_names_line() {
    let good = serde_json::to_string(&one()).unwrap();
    let s = err_of(&[good, "{\"id\": ".into()]);
    assert!(s.contains(":2:"), "{s}");
}

#[test]
fn unknown_and_missing_fields_are_named() {
    let mut v: serde_json::Value = serde_json::to_value(one()).unwrap();
    v["colour"] = "blue".into();
    let s = err_of(&[v.to_string()]);
    assert!(s.contains(":1:") && s.contains("colour"), "{s}");
    let mut v: serde_json::Value = serde_json::to_value(one()).unwrap();
    v.as_object_mut().unwrap().remove("goal");
    let s = err_of(&[v.to_string()]);
    assert!(s.contains("goal"), "{s}");
    let mut v: serde_json::Value = serde_json::to_value(one()).unwrap();
    v["gold"]["transitions"][0]["action"] = "fly".into();
    let s = err_of(&[v.to_string()]);
    assert!(s.contains("fly"), "{s}");
}

#[test]
fn invalid_utf8_names_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("eps.jsonl");
    let mut bytes = serde_json::to_vec(&one()).unwrap();
    bytes.extend_from_slice(b"\n\xff\xfe\n");
    std::fs::write(&p, bytes).unwrap();
    let s = read_jsonl(&p).unwrap_err().to_string();
    assert!(s.contains(":2:") && s.contains("UTF-8"), "{s}");
}

#[test]
fn inconsistent_episodes_name_the_field() {
    let good = one();
    type Mutation = Box<dyn Fn(&mut Episode)>;
    let cases: Vec<(Mutation, &str)> = vec![
        (
            Box::new(|e| e.reference_path[0][0] += 0.5),
            "reference_path[0]",
        ),
        (Box::new(|e| e.goal[1] += 1.0), "reference_path["),
        (
            Box::new(|e| {
                e.reference_path.remove(2);
            }),
            "reference_path[2]",
        ),
        (
            Box::new(|e| e.gold.transitions[0].to = "w9".into()),
            "gold.transitions[0].to",
        ),
        (
            Box::new(|e| e.gold.relations[0].landmark = "l9".into()),
            "gold.relations[0].landmark",
        ),
        (
            Box::new(|e| {
                e.gold_waypoint_poses.pop();
            }),
            "gold_waypoint_poses",
        ),
        (Box::new(|e| e.start.theta_rad = f64::NAN), "start"),
        (Box::new(|e| e.id.clear()), "id"),
    ];
    for (mutate, field) in cases {
        let mut e = good.clone();
        mutate(&mut e);
        let s = check_episode(&e).unwrap_err().to_string();
        assert!(s.contains(field), "expected {field}: {s}");
    }
    // Through a file, the location is prefixed.
    let mut e = good.clone();
    e.gold.transitions[0].from = "w7".into();
    let s = err_of(&[
        serde_json::to_string(&good).unwrap().replace("e-1", "e-0"),
        serde_json::to_string(&e).unwrap(),
    ]);
    assert!(
        s.contains(":2: episode e-1: gold.transitions[0].from"),
        "{s}"
    );
}

#[test]
fn duplicate_ids_are_refused() {
    let good = serde_json::to_string(&one()).unwrap();
    let s = err_of(&[good.clone(), good]);
    assert!(s.contains(":2:") && s.contains("duplicate"), "{s}");
}

#[test]
fn world_checks() {
    let w = SyntheticWorld::two_rooms();
    let good = one();
    validate_in_world(&good, &w, 0.3).unwrap();
    let mut e = good.clone();
    e.goal_object = 999;
    assert!(
        validate_in_world(&e, &w, 0.3)
            .unwrap_err()
            .to_string()
            .contains("goal_object")
    );
    let mut e = good.clone();
    e.world = "other.json".into();
    assert!(
        validate_in_world(&e, &w, 0.3)
            .unwrap_err()
            .to_string()
            .contains("world")
    );
    // A start inside a wall.
    let mut e = good.clone();
    e.start.x_m = 4.0;
    e.start.y_m = 0.5;
    e.reference_path[0] = [4.0, 0.5];
    assert!(!w.is_navigable([4.0, 0.5]));
    let s = validate_in_world(&e, &w, 0.3).unwrap_err().to_string();
    assert!(s.contains("start") || s.contains("reference_path"), "{s}");
}

#[test]
fn write_is_atomic_and_reports_missing_folder() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("out.jsonl");
    write_jsonl(&p, &[one()]).unwrap();
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
    let e = write_jsonl(dir.path().join("no/such/dir/out.jsonl"), &[one()]).unwrap_err();
    assert!(matches!(e, EpisodeError::Io { .. }), "{e}");
    assert!(
        read_jsonl(dir.path().join("missing.jsonl"))
            .unwrap_err()
            .to_string()
            .contains("missing.jsonl")
    );
}
