//! Replays every committed fuzz input through its target: the minimised corpora
//! (`fuzz/corpus/<target>/`) and the inputs that once crashed (`fuzz/regressions/<target>/`),
//! then the full-size real files of `../shared/data` that the corpora were cut from.

use nlslam_fuzz_targets::{TARGETS, ros_map_input, target};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_file())
            .collect(),
        Err(_) => Vec::new(),
    };
    v.sort();
    v
}

fn replay(kind: &str) -> usize {
    let mut n = 0;
    for (name, run) in TARGETS {
        for f in files(&repo().join("fuzz").join(kind).join(name)) {
            let data = std::fs::read(&f).unwrap();
            // A panic names the input that caused it.
            let r = std::panic::catch_unwind(|| run(&data));
            assert!(r.is_ok(), "{name}: {} panicked", f.display());
            n += 1;
        }
    }
    n
}

#[test]
fn every_corpus_input_replays_without_panic() {
    let n = replay("corpus");
    // Every target has a committed corpus.
    for (name, _) in TARGETS {
        let dir = repo().join("fuzz/corpus").join(name);
        assert!(
            !files(&dir).is_empty(),
            "no corpus for {name} in {}",
            dir.display()
        );
    }
    assert!(n >= TARGETS.len());
}

#[test]
fn every_regression_input_replays_without_panic() {
    replay("regressions");
}

#[test]
fn full_size_shared_data_parses_through_the_targets() {
    let data = nlslam_shared_data::dir();
    for f in files(&data.join("posegraphs")) {
        let sel = match f.extension().and_then(|e| e.to_str()) {
            Some("g2o") => 0,
            Some("toro") => 1,
            Some("graph") => 2,
            Some("txt") if f.ends_with("victoria_park.txt") => 2,
            Some("txt") => 3,
            _ => continue,
        };
        let mut input = vec![sel];
        input.extend(std::fs::read(&f).unwrap());
        target("pose_graph").unwrap()(&input);
    }
    let map_dirs = std::fs::read_dir(data.join("maps"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()));
    for dir in map_dirs.flat_map(|d| files(&d)) {
        if dir.extension().and_then(|e| e.to_str()) != Some("yaml") {
            continue;
        }
        let yaml = std::fs::read_to_string(&dir).unwrap();
        let image = yaml
            .lines()
            .find_map(|l| l.strip_prefix("image:"))
            .map(|s| dir.parent().unwrap().join(s.trim()))
            .unwrap();
        // The target's parse of the real file must succeed, not just not panic.
        let parsed = nlslam_world::ros::parse_yaml(&dir, &yaml).unwrap();
        let bytes = std::fs::read(&image).unwrap();
        nlslam_world::ros::decode_map(&dir, parsed, &bytes, 0.05).unwrap();
        target("ros_map").unwrap()(&ros_map_input(yaml.as_bytes(), &bytes));
    }
    for f in files(&repo().join("worlds")) {
        target("world_json").unwrap()(&std::fs::read(&f).unwrap());
    }
    for f in files(&repo().join("instructions")) {
        if f.extension().and_then(|e| e.to_str()) == Some("jsonl") {
            target("episodes_jsonl").unwrap()(&std::fs::read(&f).unwrap());
        }
    }
    let table = repo().join("crates/language/data/text_embeddings.bin");
    target("embeddings").unwrap()(&std::fs::read(table).unwrap());
}
