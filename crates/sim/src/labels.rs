//! The detector's label set (`sim.detector.labels`): the names detections are reported under.
//!
//! * `world` (default): the world's own category names, the same words the instructions and
//!   the parser use (one closed vocabulary).
//! * `hm3d`: the names of an HM3D/Matterport3D-trained detector (`data/detector_labels_hm3d.toml`,
//!   from `../shared/data/categories/`: "couch", "tv_monitor", "chest_of_drawers", "trashcan").
//!   The instruction keeps the world's words, so association must bridge two vocabularies by
//!   text features, as the paper's open-vocabulary detector and CLIP features do. A category
//!   the table does not list (a user world's own vocabulary) keeps its name.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// Which names the detector reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LabelSet {
    /// The world's category names.
    #[default]
    World,
    /// The HM3D/Matterport3D names of `data/detector_labels_hm3d.toml`.
    Hm3d,
}

/// The compiled-in HM3D label table.
pub const HM3D_LABELS: &str = include_str!("../data/detector_labels_hm3d.toml");

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LabelFile {
    labels: BTreeMap<String, String>,
}

/// World category → HM3D label (parsed once).
pub fn hm3d_labels() -> &'static BTreeMap<String, String> {
    static TABLE: OnceLock<BTreeMap<String, String>> = OnceLock::new();
    TABLE.get_or_init(|| {
        toml::from_str::<LabelFile>(HM3D_LABELS)
            .map(|f| f.labels)
            .expect("data/detector_labels_hm3d.toml is valid (unit-tested)")
    })
}

impl LabelSet {
    /// The label a detection of a `category` object carries.
    pub fn label<'a>(&self, category: &'a str) -> &'a str {
        match self {
            LabelSet::World => category,
            LabelSet::Hm3d => hm3d_labels().get(category).map_or(category, String::as_str),
        }
    }

    /// Every label this set can report for `categories` (sorted, unique).
    pub fn labels<'a>(&self, categories: impl IntoIterator<Item = &'a str>) -> Vec<String> {
        let mut v: Vec<String> = categories
            .into_iter()
            .map(|c| self.label(c).to_string())
            .collect();
        v.sort();
        v.dedup();
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_world_category_has_an_hm3d_label_from_the_shared_lists() {
        let t = hm3d_labels();
        let vocab = nlslam_world::Vocabulary::builtin();
        for c in &vocab.categories {
            assert!(t.contains_key(&c.name), "{} has no HM3D label", c.name);
        }
        assert_eq!(
            t.len(),
            vocab.categories.len(),
            "labels for unknown categories"
        );
        assert_eq!(LabelSet::Hm3d.label("sofa"), "couch");
        assert_eq!(LabelSet::Hm3d.label("television"), "tv_monitor");
        assert_eq!(LabelSet::Hm3d.label("my own thing"), "my own thing");
        assert_eq!(LabelSet::World.label("sofa"), "sofa");
        // Two vocabularies, not one: 23 of the 55 labels are other words (the rest are the
        // same word in HM3D: chair, bed, ...; the table's rule keeps those unchanged).
        let differ = t.iter().filter(|(k, v)| k != v).count();
        assert!(differ >= 20, "{differ}");
    }
}
