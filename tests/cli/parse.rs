//! End-to-end tests of `nlslam parse`.

use crate::common::{bad_input, nlslam, ok, shared_data};

fn graph(s: &str) -> serde_json::Value {
    serde_json::from_str(s).unwrap_or_else(|e| panic!("{e}: {s}"))
}

#[test]
fn parse_text_prints_the_graph_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = ok(nlslam(
        dir.path(),
        &[
            "parse",
            "Go forward to the piano. Turn right. Stop at the table.",
        ],
    ));
    let g = graph(&out);
    assert_eq!(g.as_object().unwrap().len(), 4);
    // keys in spec order
    let pos: Vec<usize> = [
        "\"waypoints\"",
        "\"landmarks\"",
        "\"transitions\"",
        "\"relations\"",
    ]
    .iter()
    .map(|k| out.find(k).unwrap())
    .collect();
    assert!(pos.windows(2).all(|p| p[0] < p[1]), "{out}");
    assert_eq!(g["waypoints"].as_array().unwrap().len(), 4);
    assert_eq!(g["landmarks"][0]["category"], "piano");
    assert_eq!(g["transitions"][1]["action"], "turn_right");
}

#[test]
fn parse_file_writes_json_lines_in_order() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("in.txt");
    std::fs::write(&f, "walk to the sofa\n\nTurn left at the door.\r\n").unwrap();
    let o = nlslam(dir.path(), &["parse", "--file", "in.txt"]);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    let out = ok(o);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 3);
    assert_eq!(graph(lines[0])["landmarks"][0]["category"], "sofa");
    assert_eq!(graph(lines[1])["waypoints"].as_array().unwrap().len(), 0);
    assert!(err.contains("line 2: empty instruction"), "{err}");
    assert_eq!(graph(lines[2])["transitions"][1]["action"], "turn_left");
    // --out: same content, written atomically
    ok(nlslam(
        dir.path(),
        &["parse", "--file", "in.txt", "--out", "o.jsonl"],
    ));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("o.jsonl")).unwrap(),
        out
    );
}

#[test]
fn parse_every_real_instruction_file() {
    let dir = tempfile::tempdir().unwrap();
    for f in ["R2R_val_seen.txt", "REVERIE_val_seen.txt"] {
        let p = shared_data().join("instructions_real").join(f);
        let out = ok(nlslam(
            dir.path(),
            &["parse", "--file", p.to_str().unwrap()],
        ));
        let n_in = std::fs::read_to_string(&p).unwrap().lines().count();
        assert_eq!(out.lines().count(), n_in, "{f}");
    }
}

#[test]
fn bad_input_is_one_line_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    assert!(bad_input(nlslam(dir.path(), &["parse", ""])).contains("empty instruction"));
    assert!(bad_input(nlslam(dir.path(), &["parse", "?!..,;"])).contains("empty instruction"));
    let big = "walk to the chair ".repeat(6000);
    assert!(bad_input(nlslam(dir.path(), &["parse", &big])).contains("max_input_bytes"));
    std::fs::write(
        dir.path().join("bin.txt"),
        b"walk to the sofa\nturn \xff\xfe left\n",
    )
    .unwrap();
    assert!(
        bad_input(nlslam(dir.path(), &["parse", "--file", "bin.txt"]))
            .contains("bin.txt: line 2: invalid UTF-8")
    );
    assert!(
        bad_input(nlslam(dir.path(), &["parse", "--file", "missing.txt"])).contains("missing.txt")
    );
    assert!(bad_input(nlslam(dir.path(), &["parse", "x", "--set", "nope=1"])).contains("nope"));
    assert!(bad_input(nlslam(dir.path(), &["parse"])).contains("TEXT"));
    // no landmark: a graph and a warning, exit 0
    let o = nlslam(dir.path(), &["parse", "turn left"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("warning: no landmark recognised"));
    assert_eq!(graph(&ok(o))["transitions"][0]["action"], "turn_left");
    // a raised limit accepts the long text
    let o = nlslam(
        dir.path(),
        &["parse", &big, "--set", "max_input_bytes=200000"],
    );
    assert!(!graph(&ok(o))["landmarks"].as_array().unwrap().is_empty());
}

#[test]
fn llm_answer_is_validated_and_imported() {
    let dir = tempfile::tempdir().unwrap();
    let good = r#"Here you go:
```json
{"waypoints":["w0","w1"],"landmarks":[{"id":"l0","phrase":"red sofa","category":"sofa","attributes":["red"]}],
 "transitions":[{"from":"w0","to":"w1","action":"go_to"}],"relations":[{"waypoint":"w1","landmark":"l0","relation":"at"}]}
```"#;
    std::fs::write(dir.path().join("good.txt"), good).unwrap();
    let g = graph(&ok(nlslam(
        dir.path(),
        &["parse", "--llm-answer", "good.txt"],
    )));
    assert_eq!(g["landmarks"][0]["attributes"][0], "red");
    std::fs::write(
        dir.path().join("bad.txt"),
        good.replace("\"to\":\"w1\"", "\"to\":\"w5\""),
    )
    .unwrap();
    let e = bad_input(nlslam(dir.path(), &["parse", "--llm-answer", "bad.txt"]));
    assert!(
        e.contains("bad.txt") && e.contains("transitions[0].to: unknown waypoint \"w5\""),
        "{e}"
    );
    std::fs::write(dir.path().join("prose.txt"), "I am sorry, I cannot help.").unwrap();
    assert!(
        bad_input(nlslam(dir.path(), &["parse", "--llm-answer", "prose.txt"]))
            .contains("no JSON object")
    );
    std::fs::write(dir.path().join("trunc.txt"), "{\"waypoints\": [\"w0\"").unwrap();
    assert!(
        bad_input(nlslam(dir.path(), &["parse", "--llm-answer", "trunc.txt"]))
            .contains("trunc.txt")
    );
}

#[test]
fn with_warnings_adds_the_list() {
    let dir = tempfile::tempdir().unwrap();
    let g = graph(&ok(nlslam(
        dir.path(),
        &["parse", "Walk to the fireplce.", "--with-warnings"],
    )));
    assert_eq!(g["warnings"][0], "typo \"fireplce\" read as \"fireplace\"");
}
