//! # nlslam-shared-data: where the shared data sets live
//!
//! The real data the tests, benches and examples read (pose graphs, ROS maps, real
//! instructions, category lists) is not in the repository: it lies in `../shared/data` beside
//! it (CI checks it out there, `.ci/run`). This crate writes that path once; every other crate
//! takes it as a dev-dependency.
#![warn(missing_docs)]

use std::path::PathBuf;

/// `../shared/data` beside the repository (absolute, from this crate's location at build time).
pub fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data")
}

/// `rel` inside [`dir`], e.g. `path("posegraphs")` or `path("maps/aws_small_house/map.yaml")`.
pub fn path(rel: &str) -> PathBuf {
    dir().join(rel)
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    #[test]
    fn the_shared_data_is_beside_the_repository() {
        let d = super::dir();
        assert!(d.ends_with("shared/data"), "{}", d.display());
        // the repository is the folder two levels above this crate
        let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
        assert!(repo.join("Cargo.toml").is_file());
        assert_eq!(super::path("posegraphs"), d.join("posegraphs"));
    }
}
