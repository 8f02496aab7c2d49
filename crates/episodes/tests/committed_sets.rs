//! The committed episode files match the committed worlds and the generator.

use nlslam_episodes::{
    DatasetStats, EpisodeGeneratorConfig, NavWorld, PathCheck, WorldMap, generate_set, read_jsonl,
    validate_in_world_with, write_jsonl,
};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn worlds() -> Vec<WorldMap> {
    WorldMap::load_dir(&root().join("worlds"), &Default::default()).unwrap()
}

#[test]
fn smoke_set_is_reproduced_byte_for_byte() {
    let maps = worlds();
    let w: Vec<&dyn NavWorld> = maps.iter().map(|m| m as &dyn NavWorld).collect();
    let eps = generate_set(&w, 20, 7, "smoke", &EpisodeGeneratorConfig::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("smoke.jsonl");
    write_jsonl(&out, &eps).unwrap();
    let committed = std::fs::read(root().join("instructions/smoke.jsonl")).unwrap();
    assert!(
        std::fs::read(&out).unwrap() == committed,
        "instructions/smoke.jsonl is stale: regenerate it with the command in instructions/README.md"
    );
}

#[test]
fn committed_episodes_are_valid_in_their_worlds() {
    let maps = worlds();
    let by_name: BTreeMap<&str, &WorldMap> = maps.iter().map(|m| (m.name(), m)).collect();
    // oc2d.jsonl (train) predates the exact reference-path sweep; its starts are checked exactly.
    for (file, stride, check) in [
        ("smoke.jsonl", 1, PathCheck::Exact),
        ("oc2d.jsonl", 7, PathCheck::StartOnly),
    ] {
        let eps = read_jsonl(root().join("instructions").join(file)).unwrap();
        for e in eps.iter().step_by(stride) {
            let w = by_name
                .get(e.world.as_str())
                .unwrap_or_else(|| panic!("{}: no world {}", e.id, e.world));
            validate_in_world_with(e, *w, 0.3, check).unwrap_or_else(|err| panic!("{file}: {err}"));
        }
        if file == "oc2d.jsonl" {
            assert!(eps.len() >= 1000);
            let s = DatasetStats::compute(&eps, &Default::default());
            assert!(s.worlds >= 12, "{}", s.summary());
            // Close to the paper's OC-VLN statistics where 2D worlds allow.
            assert!((5.5..9.0).contains(&s.path_length_m), "{}", s.summary());
            assert!((24.0..36.0).contains(&s.words), "{}", s.summary());
        }
    }
}

/// The val_unseen and test splits: every 5th episode valid in its world (exact geometry), the
/// sizes issue 13 asks for, statistics within 10 % of OC-VLN's path length, actions, words and
/// objects (distinct gold landmarks), and worlds never shared with another split.
#[test]
fn split_episode_files_are_valid_and_paper_like() {
    let mut seen_worlds = std::collections::BTreeSet::new();
    for (split, file, min_eps, min_worlds) in [
        ("val_unseen", "val_unseen.jsonl", 300, 12),
        ("test", "test.jsonl", 1000, 20),
    ] {
        let maps =
            WorldMap::load_split(&root().join("worlds"), split, &Default::default()).unwrap();
        let by_name: BTreeMap<&str, &WorldMap> = maps.iter().map(|m| (m.name(), m)).collect();
        let eps = read_jsonl(root().join("instructions").join(file)).unwrap();
        assert!(eps.len() >= min_eps, "{file}: {}", eps.len());
        for e in eps.iter().step_by(5) {
            let w = by_name
                .get(e.world.as_str())
                .unwrap_or_else(|| panic!("{}: no world {} in worlds/{split}", e.id, e.world));
            validate_in_world_with(e, *w, 0.3, PathCheck::Exact)
                .unwrap_or_else(|err| panic!("{file}: {err}"));
        }
        let s = DatasetStats::compute(&eps, &Default::default());
        assert!(s.worlds >= min_worlds, "{}", s.summary());
        assert!((6.57..=8.03).contains(&s.path_length_m), "{}", s.summary());
        assert!((39.6..=48.4).contains(&s.actions), "{}", s.summary());
        assert!((26.1..=31.9).contains(&s.words), "{}", s.summary());
        assert!((7.2..=8.8).contains(&s.objects), "{}", s.summary());
        for m in &maps {
            assert!(seen_worlds.insert(m.name().to_string()), "{}", m.name());
        }
    }
}
