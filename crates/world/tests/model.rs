//! The world format: round trip, validation errors naming the field, atomic save.

use nlslam_world::*;

fn world() -> World {
    let mut w = World::new(
        "w",
        Generator {
            kind: GeneratorKind::Manual,
            version: "t".into(),
            seed: Some(3),
            source: None,
        },
    );
    w.obstacles.push(Polygon::rect([0.0, 0.0], [1.0, 0.1]));
    w.rooms.push(Room {
        name: "r".into(),
        kind: "kitchen".into(),
        polygon: Polygon::rect([0.0, 0.0], [4.0, 4.0]),
    });
    w.objects.push(WorldObject {
        id: 7,
        category: "chair".into(),
        attributes: vec!["blue".into(), "wooden".into()],
        position: [1.0, 2.0],
        yaw_rad: 0.5,
        size_m: [0.5, 0.5],
        room: "r".into(),
        blocking: true,
    });
    w
}

#[test]
fn json_round_trip_is_exact() {
    let w = world();
    let s = w.to_json_string();
    let back = World::from_json_str(&s).unwrap();
    assert_eq!(back, w);
    assert_eq!(back.to_json_string(), s);
    assert!(s.contains("\"format\": \"nlslam-world/1\""));
    assert_eq!(w.objects[0].label(), "blue wooden chair");
}

#[test]
fn validation_names_the_field() {
    let mut w = world();
    w.objects[0].position[1] = f64::NAN;
    assert_eq!(
        w.validate().unwrap_err().to_string(),
        "objects[0].position: NaN"
    );

    let mut w = world();
    let mut o = w.objects[0].clone();
    o.position = [2.0, 2.0];
    w.objects.push(o);
    assert!(
        w.validate()
            .unwrap_err()
            .to_string()
            .starts_with("objects[1].id: duplicate id 7")
    );

    let mut w = world();
    w.objects[0].category = "spaceship".into();
    assert!(
        w.validate()
            .unwrap_err()
            .to_string()
            .starts_with("objects[0].category")
    );

    let mut w = world();
    w.objects[0].attributes.push("sparkly".into());
    assert!(
        w.validate()
            .unwrap_err()
            .to_string()
            .starts_with("objects[0].attributes[2]")
    );

    let mut w = world();
    w.objects[0].size_m = [0.0, 1.0];
    assert!(
        w.validate()
            .unwrap_err()
            .to_string()
            .starts_with("objects[0].size")
    );

    let mut w = world();
    w.obstacles.push(Polygon(vec![
        [0.0, 0.0],
        [2.0, 0.0],
        [1.0, 0.2],
        [2.0, 1.0],
        [0.0, 1.0],
    ]));
    assert!(
        w.validate()
            .unwrap_err()
            .to_string()
            .starts_with("obstacles[1]: not convex")
    );

    let mut w = world();
    w.doorways.push(Doorway {
        segment: [[0.0, 0.0], [1.0, 0.0]],
        rooms: ["r".into(), "nowhere".into()],
    });
    assert!(
        w.validate()
            .unwrap_err()
            .to_string()
            .starts_with("doorways[0].rooms[1]")
    );
}

#[test]
fn unknown_format_version_and_malformed_json() {
    let s = world()
        .to_json_string()
        .replace("nlslam-world/1", "nlslam-world/9");
    let e = World::from_json_str(&s).unwrap_err().to_string();
    assert!(e.starts_with("format: unknown format version"), "{e}");
    let e = World::from_json_str("{\"format\": ")
        .unwrap_err()
        .to_string();
    assert!(e.contains("malformed JSON"), "{e}");
    let s = world().to_json_string().replace("\"yaw_rad\"", "\"yaw\"");
    assert!(World::from_json_str(&s).is_err());
}

#[test]
fn save_is_atomic_and_load_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("w.json");
    world().save(&p).unwrap();
    assert_eq!(World::load(&p).unwrap(), world());
    // Only the target file is left.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    // Saving into a missing folder fails and leaves nothing.
    assert!(world().save(dir.path().join("missing/w.json")).is_err());
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\"format\": \"nlslam-world/1\", \"name\": 3}").unwrap();
    let e = World::load(&bad).unwrap_err().to_string();
    assert!(e.starts_with(&bad.display().to_string()), "{e}");
    let e = World::load(dir.path().join("nope.json"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("nope.json"), "{e}");
}
