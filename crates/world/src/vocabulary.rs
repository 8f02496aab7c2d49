//! The object vocabulary: the indoor categories that worlds contain and instructions name.
//!
//! The built-in table lives in `crates/world/data/vocabulary.json` and is compiled into the
//! crate ([`Vocabulary::builtin`]). The language crate's parser and text-embedding table cover
//! exactly these words, so the table only ever grows (additive changes only).
//!
//! Each [`Category`] records its typical footprint (width × depth in metres, in the object's own
//! frame: width along the object's x axis), the room kinds it appears in, whether it blocks
//! motion (rugs and wall pictures do not), where it is mounted, the attribute values it may
//! carry, and its look-alike categories (the detector's confusion pairs, e.g. television ↔
//! fireplace). Look-alike relations are symmetric.

use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::sync::OnceLock;

/// Where an object of a category stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mount {
    /// On the floor, anywhere in a room (possibly against a wall).
    Floor,
    /// Flat against a wall (pictures, mirrors, whiteboards): a thin footprint at the wall.
    Wall,
    /// In a doorway (doors).
    Doorway,
}

/// The kind of an attribute word.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AttributeKind {
    /// A colour ("blue").
    Colour,
    /// A material ("wooden").
    Material,
    /// A size word ("large").
    Size,
}

/// One object category of the vocabulary.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Category {
    /// Singular lower-case name, possibly a compound noun ("coffee table").
    pub name: String,
    /// Smallest typical footprint `[width, depth]`, metres.
    pub size_min_m: [f64; 2],
    /// Largest typical footprint `[width, depth]`, metres.
    pub size_max_m: [f64; 2],
    /// Room kinds (see [`Vocabulary::room_kinds`]) the category appears in.
    pub rooms: Vec<String>,
    /// Whether the object blocks motion and line of sight (false for rugs, doors, wall pictures).
    pub blocking: bool,
    /// Where objects of this category stand.
    pub mount: Mount,
    /// Allowed colour words (subset of [`Vocabulary::colours`]).
    pub colours: Vec<String>,
    /// Allowed material words (subset of [`Vocabulary::materials`]).
    pub materials: Vec<String>,
    /// Allowed size words (subset of [`Vocabulary::sizes`]).
    pub sizes: Vec<String>,
    /// Categories easily mistaken for this one (symmetric relation).
    pub look_alikes: Vec<String>,
}

impl Category {
    /// Whether `word` is an attribute this category may carry.
    pub fn allows_attribute(&self, word: &str) -> bool {
        self.colours
            .iter()
            .chain(&self.materials)
            .chain(&self.sizes)
            .any(|a| a == word)
    }
}

/// The vocabulary: categories, room kinds and attribute words.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vocabulary {
    /// Format tag, `"nlslam-vocabulary/1"`.
    pub format: String,
    /// Version of the table; bumped on every (additive) change.
    pub version: u32,
    /// Room kinds ("living room", "kitchen", ...).
    pub room_kinds: Vec<String>,
    /// Colour words.
    pub colours: Vec<String>,
    /// Material words.
    pub materials: Vec<String>,
    /// Size words.
    pub sizes: Vec<String>,
    /// Object categories.
    pub categories: Vec<Category>,
}

/// A problem found in a vocabulary table.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VocabularyError {
    /// The JSON could not be parsed.
    #[error("vocabulary: {0}")]
    Parse(String),
    /// A field holds a value that is not allowed.
    #[error("vocabulary: {field}: {problem}")]
    Invalid {
        /// Path of the field, e.g. `categories[3].look_alikes`.
        field: String,
        /// What is wrong.
        problem: String,
    },
}

const BUILTIN_JSON: &str = include_str!("../data/vocabulary.json");

impl Vocabulary {
    /// The built-in vocabulary (parsed and validated once).
    pub fn builtin() -> &'static Vocabulary {
        static V: OnceLock<Vocabulary> = OnceLock::new();
        V.get_or_init(|| {
            Vocabulary::from_json_str(BUILTIN_JSON)
                .expect("built-in vocabulary.json is valid (tested)")
        })
    }

    /// Parse and validate a vocabulary table.
    pub fn from_json_str(s: &str) -> Result<Vocabulary, VocabularyError> {
        let v: Vocabulary =
            serde_json::from_str(s).map_err(|e| VocabularyError::Parse(e.to_string()))?;
        v.validate()?;
        Ok(v)
    }

    /// Check names are unique, attribute words and room kinds are known, sizes are positive and
    /// ordered, and look-alikes exist and are symmetric.
    pub fn validate(&self) -> Result<(), VocabularyError> {
        let bad = |field: String, problem: String| Err(VocabularyError::Invalid { field, problem });
        if self.format != "nlslam-vocabulary/1" {
            return bad("format".into(), format!("unknown format {:?}", self.format));
        }
        let mut names = BTreeSet::new();
        for (i, c) in self.categories.iter().enumerate() {
            if c.name.is_empty() || c.name != c.name.to_lowercase() {
                return bad(
                    format!("categories[{i}].name"),
                    format!("{:?} is not lower case", c.name),
                );
            }
            if !names.insert(c.name.as_str()) {
                return bad(
                    format!("categories[{i}].name"),
                    format!("duplicate {:?}", c.name),
                );
            }
            for k in 0..2 {
                let (lo, hi) = (c.size_min_m[k], c.size_max_m[k]);
                if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
                    return bad(
                        format!("categories[{i}].size_min_m"),
                        format!("bad size range {lo}..{hi}"),
                    );
                }
            }
            for (list, field, all) in [
                (&c.colours, "colours", &self.colours),
                (&c.materials, "materials", &self.materials),
                (&c.sizes, "sizes", &self.sizes),
                (&c.rooms, "rooms", &self.room_kinds),
            ] {
                if let Some(w) = list.iter().find(|w| !all.contains(w)) {
                    return bad(
                        format!("categories[{i}].{field}"),
                        format!("unknown word {w:?}"),
                    );
                }
            }
        }
        for (i, c) in self.categories.iter().enumerate() {
            for l in &c.look_alikes {
                match self.category(l) {
                    None => {
                        return bad(
                            format!("categories[{i}].look_alikes"),
                            format!("unknown category {l:?}"),
                        );
                    }
                    Some(o) if !o.look_alikes.contains(&c.name) => {
                        return bad(
                            format!("categories[{i}].look_alikes"),
                            format!("{l:?} does not list {:?} back", c.name),
                        );
                    }
                    _ => {}
                }
            }
        }
        Ok(())
    }

    /// The category named `name`, if any.
    pub fn category(&self, name: &str) -> Option<&Category> {
        self.categories.iter().find(|c| c.name == name)
    }

    /// Index of the category named `name` in [`Vocabulary::categories`].
    pub fn category_index(&self, name: &str) -> Option<usize> {
        self.categories.iter().position(|c| c.name == name)
    }

    /// Look-alike categories of `name` (empty for unknown names).
    pub fn look_alikes(&self, name: &str) -> &[String] {
        self.category(name)
            .map(|c| c.look_alikes.as_slice())
            .unwrap_or(&[])
    }

    /// Whether `a` and `b` are look-alike categories.
    pub fn are_look_alikes(&self, a: &str, b: &str) -> bool {
        self.look_alikes(a).iter().any(|x| x == b)
    }

    /// The kind of an attribute word, if it is one.
    pub fn attribute_kind(&self, word: &str) -> Option<AttributeKind> {
        if self.colours.iter().any(|w| w == word) {
            Some(AttributeKind::Colour)
        } else if self.materials.iter().any(|w| w == word) {
            Some(AttributeKind::Material)
        } else if self.sizes.iter().any(|w| w == word) {
            Some(AttributeKind::Size)
        } else {
            None
        }
    }

    /// Category names in table order.
    pub fn category_names(&self) -> impl Iterator<Item = &str> {
        self.categories.iter().map(|c| c.name.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_is_valid_and_large_enough() {
        let v = Vocabulary::builtin();
        assert!(v.categories.len() >= 45, "{}", v.categories.len());
        for must in [
            "door",
            "chair",
            "table",
            "sofa",
            "bed",
            "television",
            "fireplace",
            "refrigerator",
            "sink",
            "toilet",
            "bathtub",
            "shelf",
            "lamp",
            "plant",
            "picture",
            "mirror",
            "rug",
            "desk",
            "cabinet",
            "piano",
            "coffee table",
            "potted plant",
            "armchair",
            "dresser",
        ] {
            assert!(v.category(must).is_some(), "missing {must}");
        }
    }

    #[test]
    fn required_look_alike_pairs() {
        let v = Vocabulary::builtin();
        for (a, b) in [
            ("television", "fireplace"),
            ("sofa", "armchair"),
            ("table", "desk"),
            ("cabinet", "dresser"),
            ("rug", "carpet"),
        ] {
            assert!(
                v.are_look_alikes(a, b) && v.are_look_alikes(b, a),
                "{a} / {b}"
            );
        }
    }

    #[test]
    fn rugs_do_not_block() {
        let v = Vocabulary::builtin();
        assert!(!v.category("rug").unwrap().blocking);
        assert!(!v.category("door").unwrap().blocking);
        assert!(v.category("sofa").unwrap().blocking);
    }

    #[test]
    fn attribute_kinds() {
        let v = Vocabulary::builtin();
        assert_eq!(v.attribute_kind("blue"), Some(AttributeKind::Colour));
        assert_eq!(v.attribute_kind("wooden"), Some(AttributeKind::Material));
        assert_eq!(v.attribute_kind("large"), Some(AttributeKind::Size));
        assert_eq!(v.attribute_kind("chair"), None);
    }

    #[test]
    fn asymmetric_look_alike_is_rejected() {
        let mut v = Vocabulary::builtin().clone();
        let i = v.category_index("sofa").unwrap();
        v.categories[i].look_alikes.push("piano".into());
        let e = v.validate().unwrap_err().to_string();
        assert!(e.contains(&format!("categories[{i}].look_alikes")), "{e}");
    }
}
