//! End-to-end tests of `nlslam world`.

use crate::common::*;

fn worlds() -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(repo_root().join("worlds"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    v.sort();
    v
}

#[test]
fn world_check_passes_on_every_shipped_world() {
    let d = tempfile::tempdir().unwrap();
    let ws = worlds();
    assert!(ws.len() >= 12);
    for w in ws {
        let out = ok(nlslam(d.path(), &["world", "check", w.to_str().unwrap()]));
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["format"], "nlslam-world/1");
        assert_eq!(v["components"], 1, "{}", w.display());
        assert!(v["navigable_area_m2"].as_f64().unwrap() > 20.0);
        assert!(v["objects"].as_u64().unwrap() >= 15);
        assert!(v["categories"].as_object().unwrap().len() >= 8);
    }
}

#[test]
fn world_render_writes_svg() {
    let d = tempfile::tempdir().unwrap();
    let w = repo_root().join("worlds/house_00.json");
    ok(nlslam(
        d.path(),
        &[
            "world",
            "render",
            w.to_str().unwrap(),
            "--out",
            "h.svg",
            "--set",
            "style.px_per_m=20",
        ],
    ));
    let s = std::fs::read_to_string(d.path().join("h.svg")).unwrap();
    assert!(s.starts_with("<svg") && s.contains("television"));
    let e = bad_input(nlslam(
        d.path(),
        &["world", "render", w.to_str().unwrap(), "--out", "h.bmp"],
    ));
    assert!(e.contains("--out"), "{e}");
    assert!(!d.path().join("h.bmp").exists());
}

#[test]
fn world_generate_is_deterministic_and_reproduces_shipped_worlds() {
    let d = tempfile::tempdir().unwrap();
    ok(nlslam(
        d.path(),
        &[
            "world",
            "generate",
            "--kind",
            "house",
            "--seed",
            "100",
            "--out",
            "house_00.json",
        ],
    ));
    ok(nlslam(
        d.path(),
        &[
            "world",
            "generate",
            "--kind",
            "house",
            "--seed",
            "100",
            "--out",
            "again.json",
            "--name",
            "house_00",
        ],
    ));
    let a = std::fs::read(d.path().join("house_00.json")).unwrap();
    assert_eq!(a, std::fs::read(d.path().join("again.json")).unwrap());
    assert_eq!(
        a,
        std::fs::read(repo_root().join("worlds/house_00.json")).unwrap()
    );
    ok(nlslam(
        d.path(),
        &[
            "world",
            "generate",
            "--kind",
            "office",
            "--seed",
            "203",
            "--out",
            "office_03.json",
        ],
    ));
    assert_eq!(
        std::fs::read(d.path().join("office_03.json")).unwrap(),
        std::fs::read(repo_root().join("worlds/office_03.json")).unwrap()
    );
    let e = bad_input(nlslam(
        d.path(),
        &[
            "world", "generate", "--kind", "castle", "--seed", "1", "--out", "c.json",
        ],
    ));
    assert!(e.contains("--kind"), "{e}");
    let e = bad_input(nlslam(
        d.path(),
        &[
            "world",
            "generate",
            "--seed",
            "1",
            "--out",
            "c.json",
            "--set",
            "generator.rooms_min=0",
        ],
    ));
    assert!(e.contains("rooms_min"), "{e}");
    let e = bad_input(nlslam(
        d.path(),
        &[
            "world",
            "generate",
            "--seed",
            "1",
            "--out",
            "c.json",
            "--set",
            "generator.bogus=1",
        ],
    ));
    assert!(e.contains("bogus"), "{e}");
    assert!(!d.path().join("c.json").exists());
}

#[test]
fn world_import_ros_then_check() {
    let d = tempfile::tempdir().unwrap();
    let y = shared_data().join("maps/aws_small_house/map.yaml");
    ok(nlslam(
        d.path(),
        &[
            "world",
            "import-ros",
            y.to_str().unwrap(),
            "--out",
            "house.json",
            "--seed",
            "3",
        ],
    ));
    let out = ok(nlslam(d.path(), &["world", "check", "house.json"]));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["generator"]["kind"], "ros_import");
    assert_eq!(v["generator"]["seed"], 3);
    assert!(v["objects"].as_u64().unwrap() > 10);
    assert!(v["largest_component_m2"].as_f64().unwrap() > 50.0);
}

#[test]
fn world_bad_inputs_exit_2_with_one_line() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("bad.json"),
        "{\"format\": \"nlslam-world/1\", ",
    )
    .unwrap();
    let e = bad_input(nlslam(d.path(), &["world", "check", "bad.json"]));
    assert!(
        e.contains("bad.json") && e.contains("malformed JSON"),
        "{e}"
    );
    let e = bad_input(nlslam(d.path(), &["world", "check", "nope.json"]));
    assert!(e.contains("nope.json"), "{e}");
    // An invalid field is named.
    let w = std::fs::read_to_string(repo_root().join("worlds/house_01.json")).unwrap();
    let w = w.replacen("\"category\": \"door\"", "\"category\": \"spaceship\"", 1);
    std::fs::write(d.path().join("w.json"), w).unwrap();
    let e = bad_input(nlslam(d.path(), &["world", "check", "w.json"]));
    assert!(e.contains("w.json: objects[0].category"), "{e}");
    // Unknown format version.
    let w = std::fs::read_to_string(repo_root().join("worlds/house_01.json"))
        .unwrap()
        .replace("nlslam-world/1", "nlslam-world/7");
    std::fs::write(d.path().join("v.json"), w).unwrap();
    let e = bad_input(nlslam(d.path(), &["world", "check", "v.json"]));
    assert!(e.contains("format: unknown format version"), "{e}");
    // A YAML whose image is missing: error names the field, no output file.
    std::fs::write(d.path().join("empty_room.yaml"), "image: empty.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n").unwrap();
    let e = bad_input(nlslam(
        d.path(),
        &["world", "import-ros", "empty_room.yaml", "--out", "o.json"],
    ));
    assert!(
        e.contains("empty_room.yaml: image") && e.contains("empty.pgm"),
        "{e}"
    );
    assert!(!d.path().join("o.json").exists());
    let e = bad_input(nlslam(
        d.path(),
        &["world", "render", "nope.json", "--out", "x.svg"],
    ));
    assert!(e.contains("nope.json"), "{e}");
    assert!(!d.path().join("x.svg").exists());
}

/// Regression (issue 11): `world import-ros` wrote the absolute path of the source map into the
/// world file. The source is now relative to the world file, and resolves to the map.
#[test]
fn issue_11_import_ros_records_no_absolute_path() {
    let d = tempfile::tempdir().unwrap();
    std::fs::create_dir(d.path().join("sub")).unwrap();
    let y = shared_data()
        .join("maps/aws_small_house/map.yaml")
        .canonicalize()
        .unwrap();
    ok(nlslam(
        d.path(),
        &[
            "world",
            "import-ros",
            y.to_str().unwrap(),
            "--out",
            "sub/house.json",
        ],
    ));
    let text = std::fs::read_to_string(d.path().join("sub/house.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let source = v["generator"]["source"].as_str().unwrap();
    assert!(!source.starts_with('/'), "{source}");
    assert!(
        !text.contains(&format!("\"{}", y.display())),
        "absolute path in the world file"
    );
    let resolved = d.path().join("sub").join(source).canonicalize().unwrap();
    assert_eq!(resolved, y, "{source}");
}
