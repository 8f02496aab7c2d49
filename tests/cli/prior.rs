//! `nlslam prior`: the committed co-occurrence prior is what the command counts over the train
//! split's worlds, and it holds no world of val_unseen or test.

use crate::common::{bad_input, nlslam, ok, repo_root};

#[test]
fn the_compiled_in_prior_is_the_train_worlds_count() {
    let root = repo_root();
    let out = ok(nlslam(&root, &["prior"]));
    let committed =
        std::fs::read_to_string(root.join("crates/baselines/data/cooccurrence_train.json"))
            .unwrap();
    assert_eq!(
        out, committed,
        "regenerate with `nlslam prior --out crates/baselines/data/cooccurrence_train.json`"
    );
    let prior: serde_json::Value = serde_json::from_str(&committed).unwrap();
    let worlds: Vec<&str> = prior["source"]["worlds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w.as_str().unwrap())
        .collect();
    for split in ["val_unseen", "test"] {
        for entry in std::fs::read_dir(root.join("worlds").join(split)).unwrap() {
            let path = entry.unwrap().path();
            let world: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            let name = world["name"].as_str().unwrap();
            assert!(!worlds.contains(&name), "{split} world {name} in the prior");
        }
    }
    assert_eq!(prior["source"]["split"], "train");
}

#[test]
fn prior_with_a_missing_episode_file_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let err = bad_input(nlslam(dir.path(), &["prior", "--episodes", "nope.jsonl"]));
    assert!(err.contains("nope.jsonl"), "{err}");
}
