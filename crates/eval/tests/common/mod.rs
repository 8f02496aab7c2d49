//! Helpers shared by the eval integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The committed smoke episodes and the worlds they name.
pub fn smoke_set() -> (PathBuf, nlslam_eval::FileWorlds) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let worlds = nlslam_eval::FileWorlds {
        dir: root.join("worlds"),
        grid: nlslam_world::GridConfig::default(),
    };
    (root.join("instructions/smoke.jsonl"), worlds)
}

/// A file's text (the test fails when it cannot be read).
pub fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap()
}
