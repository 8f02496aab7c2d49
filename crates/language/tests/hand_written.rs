//! The parser on hand-written instructions of varied styles, against expected graphs
//! (`tests/data/hand_written.toml`).

use nlslam_language::{InferredGraph, parse};
use serde::Deserialize;

#[derive(Deserialize)]
struct File {
    case: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    text: String,
    landmarks: Vec<String>,
    actions: Vec<String>,
    relations: Vec<String>,
    #[serde(default)]
    warnings: Option<Vec<String>>,
}

fn landmark_str(g: &InferredGraph) -> Vec<String> {
    g.landmarks
        .iter()
        .map(|l| {
            let mut s = l.category.clone();
            if !l.attributes.is_empty() {
                s.push_str(&format!(" [{}]", l.attributes.join(", ")));
            }
            if let Some(o) = l.ordinal {
                s.push_str(&format!(" #{o}"));
            }
            s
        })
        .collect()
}

#[test]
fn hand_written_instructions_give_the_expected_graphs() {
    let file: File = toml::from_str(include_str!("data/hand_written.toml")).unwrap();
    assert!(file.case.len() >= 60, "only {} cases", file.case.len());
    let mut failures = Vec::new();
    for c in &file.case {
        let out = parse(&c.text).unwrap_or_else(|e| panic!("{:?}: {e}", c.text));
        let g = &out.graph;
        g.validate().unwrap();
        let landmarks = landmark_str(g);
        let actions: Vec<String> = g.transitions.iter().map(|t| t.action.to_string()).collect();
        let relations: Vec<String> = g
            .relations
            .iter()
            .map(|r| {
                let mut s = format!("{} {} {}", r.waypoint, r.landmark, r.relation);
                if let Some(o) = &r.other {
                    s.push_str(&format!(" {o}"));
                }
                s
            })
            .collect();
        let mut diff = Vec::new();
        if landmarks != c.landmarks {
            diff.push(format!(
                "  landmarks: got {landmarks:?}, want {:?}",
                c.landmarks
            ));
        }
        if actions != c.actions {
            diff.push(format!(
                "  actions:   got {actions:?}, want {:?}",
                c.actions
            ));
        }
        if relations != c.relations {
            diff.push(format!(
                "  relations: got {relations:?}, want {:?}",
                c.relations
            ));
        }
        if let Some(w) = &c.warnings
            && &out.warnings != w
        {
            diff.push(format!("  warnings:  got {:?}, want {w:?}", out.warnings));
        }
        // waypoints are w0..wn, one more than the transitions
        assert_eq!(g.waypoints.len(), g.transitions.len() + 1, "{}", c.text);
        if !diff.is_empty() {
            failures.push(format!("{:?}\n{}", c.text, diff.join("\n")));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases differ:\n{}",
        failures.len(),
        file.case.len(),
        failures.join("\n")
    );
}
