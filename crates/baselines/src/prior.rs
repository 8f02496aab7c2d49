//! A co-occurrence prior of object categories and room kinds, estimated from the **train** worlds
//! only, for the VLFM-like search ([`crate::objectnav`]).
//!
//! VLFM scores what the robot sees by the image–text similarity of the view and the target
//! ("seems like there is a bed ahead"), which carries a semantic prior: a view of a bedroom
//! scores high for a bed before the bed is in sight. Our robot sees object labels, not images,
//! and has no room classifier; the rooms it stands in are known to it only through the objects
//! it detects there. So the prior is over categories *through* room kinds: having seen a `c`,
//! how likely is the target `t` in the same room,
//!
//! ```text
//! P(t here | c seen) = Σ_k P(k | c) · P(t in a room | k)
//! P(k | c)          = (N(c, k) + a) / (Σ_k' N(c, k') + a·K)
//! P(t in a room | k) = (N(t, k) + a) / (N(k) + 2a)
//! ```
//!
//! where `N(k)` counts rooms of kind `k`, `N(c, k)` the rooms of kind `k` holding at least one
//! object of category `c`, `K` the number of room kinds and `a` = [`SMOOTHING`] (Jeffreys). The
//! counts come from worlds named in the prior's `source`: `nlslam prior` builds them from the
//! train split's worlds (never from the episode's own world, nor from a val_unseen/test world);
//! the compiled-in table is `data/cooccurrence_train.json`, checked against the worlds in the
//! CLI's tests.

use nlslam_world::World;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Format tag of the prior file.
pub const PRIOR_FORMAT: &str = "nlslam-cooccurrence/1";

/// Additive smoothing of both conditionals (Jeffreys: ½ a count).
pub const SMOOTHING: f64 = 0.5;

/// The compiled-in prior (counts over the train worlds).
pub const TRAIN_PRIOR_JSON: &str = include_str!("../data/cooccurrence_train.json");

/// Room and category counts, and the probabilities they give (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CooccurrencePrior {
    /// Always [`PRIOR_FORMAT`].
    pub format: String,
    /// Where the counts come from: the split and the names of its worlds.
    pub source: PriorSource,
    /// Number of rooms of each kind.
    pub rooms_of_kind: BTreeMap<String, u32>,
    /// Per category, per room kind: rooms of that kind holding at least one such object.
    pub rooms_with: BTreeMap<String, BTreeMap<String, u32>>,
}

/// Provenance of a [`CooccurrencePrior`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PriorSource {
    /// The split whose worlds were counted (`train`).
    pub split: String,
    /// The world names, sorted.
    pub worlds: Vec<String>,
}

/// A prior file that cannot be used, naming the field.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PriorError {
    /// Not JSON of the prior's shape.
    #[error("co-occurrence prior: {0}")]
    Parse(String),
    /// A field is out of range.
    #[error("co-occurrence prior: {field}: {reason}")]
    Field {
        /// The offending field.
        field: String,
        /// Why.
        reason: String,
    },
}

impl CooccurrencePrior {
    /// The compiled-in prior of the train worlds.
    pub fn train() -> &'static CooccurrencePrior {
        static PRIOR: std::sync::OnceLock<CooccurrencePrior> = std::sync::OnceLock::new();
        PRIOR.get_or_init(|| {
            CooccurrencePrior::from_json_str(TRAIN_PRIOR_JSON)
                .expect("the compiled-in prior is valid (unit-tested)")
        })
    }

    /// Counts over `worlds` (the rooms each object is in, by its `room` field), labelled as
    /// coming from `split`.
    pub fn from_worlds(split: &str, worlds: &[World]) -> CooccurrencePrior {
        let mut rooms_of_kind: BTreeMap<String, u32> = BTreeMap::new();
        let mut rooms_with: BTreeMap<String, BTreeMap<String, u32>> = BTreeMap::new();
        let mut names: Vec<String> = worlds.iter().map(|w| w.name.clone()).collect();
        names.sort();
        for w in worlds {
            for room in &w.rooms {
                *rooms_of_kind.entry(room.kind.clone()).or_default() += 1;
                let mut here: Vec<&str> = w
                    .objects
                    .iter()
                    .filter(|o| o.room == room.name)
                    .map(|o| o.category.as_str())
                    .collect();
                here.sort_unstable();
                here.dedup();
                for c in here {
                    *rooms_with
                        .entry(c.to_string())
                        .or_default()
                        .entry(room.kind.clone())
                        .or_default() += 1;
                }
            }
        }
        CooccurrencePrior {
            format: PRIOR_FORMAT.to_string(),
            source: PriorSource {
                split: split.to_string(),
                worlds: names,
            },
            rooms_of_kind,
            rooms_with,
        }
    }

    /// Parse and validate a prior file's text.
    pub fn from_json_str(text: &str) -> Result<CooccurrencePrior, PriorError> {
        let p: CooccurrencePrior =
            serde_json::from_str(text).map_err(|e| PriorError::Parse(e.to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// Check the counts are consistent: a known format, at least one room, every count of a
    /// category at most the rooms of that kind.
    pub fn validate(&self) -> Result<(), PriorError> {
        let field = |f: String, r: &str| PriorError::Field {
            field: f,
            reason: r.to_string(),
        };
        if self.format != PRIOR_FORMAT {
            return Err(field("format".into(), "expected nlslam-cooccurrence/1"));
        }
        if self.rooms_of_kind.values().all(|&n| n == 0) {
            return Err(field("rooms_of_kind".into(), "no rooms counted"));
        }
        for (c, by_kind) in &self.rooms_with {
            for (k, &n) in by_kind {
                let rooms = self.rooms_of_kind.get(k).copied().unwrap_or(0);
                if n > rooms {
                    return Err(field(
                        format!("rooms_with.{c}.{k}"),
                        "more rooms than rooms_of_kind counts",
                    ));
                }
            }
        }
        Ok(())
    }

    /// The pretty-printed JSON of the prior (what `nlslam prior` writes), newline-terminated.
    pub fn to_json_pretty(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("a prior serialises");
        s.push('\n');
        s
    }

    /// Whether the prior counted this category.
    pub fn knows(&self, category: &str) -> bool {
        self.rooms_with.contains_key(category)
    }

    /// The categories counted, sorted.
    pub fn categories(&self) -> impl Iterator<Item = &str> {
        self.rooms_with.keys().map(String::as_str)
    }

    /// `P(target in the same room | seen category seen)` (see the module docs); `None` when
    /// either category was never counted.
    pub fn same_room(&self, target: &str, seen: &str) -> Option<f64> {
        let t = self.rooms_with.get(target)?;
        let c = self.rooms_with.get(seen)?;
        let a = SMOOTHING;
        let kinds = self.rooms_of_kind.len() as f64;
        let c_total: f64 = c.values().map(|&n| f64::from(n)).sum();
        let mut p = 0.0;
        for (k, &rooms) in &self.rooms_of_kind {
            let p_kind = (f64::from(c.get(k).copied().unwrap_or(0)) + a) / (c_total + a * kinds);
            let p_t =
                (f64::from(t.get(k).copied().unwrap_or(0)) + a) / (f64::from(rooms) + 2.0 * a);
            p += p_kind * p_t;
        }
        Some(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prior() -> CooccurrencePrior {
        let rooms_of_kind = BTreeMap::from([("bedroom".into(), 4), ("kitchen".into(), 2)]);
        let rooms_with = BTreeMap::from([
            ("bed".into(), BTreeMap::from([("bedroom".into(), 4)])),
            ("nightstand".into(), BTreeMap::from([("bedroom".into(), 3)])),
            ("fridge".into(), BTreeMap::from([("kitchen".into(), 2)])),
        ]);
        CooccurrencePrior {
            format: PRIOR_FORMAT.into(),
            source: PriorSource {
                split: "train".into(),
                worlds: vec!["w".into()],
            },
            rooms_of_kind,
            rooms_with,
        }
    }

    #[test]
    fn a_nightstand_makes_a_bed_likely_and_a_fridge_unlikely() {
        let p = prior();
        let bed = p.same_room("bed", "nightstand").unwrap();
        let fridge = p.same_room("fridge", "nightstand").unwrap();
        // Hand computation: P(bedroom | nightstand) = 3.5 / 4, P(kitchen | ·) = 0.5 / 4;
        // P(bed | bedroom) = 4.5 / 5, P(bed | kitchen) = 0.5 / 3.
        let want = 3.5 / 4.0 * 4.5 / 5.0 + 0.5 / 4.0 * 0.5 / 3.0;
        assert!((bed - want).abs() < 1e-12, "{bed} vs {want}");
        assert!(bed > 0.7 && fridge < 0.2, "{bed} {fridge}");
        assert_eq!(p.same_room("piano", "nightstand"), None);
    }

    #[test]
    fn the_compiled_in_prior_is_valid_and_from_train_worlds_only() {
        let p = CooccurrencePrior::train();
        assert_eq!(p.source.split, "train");
        assert!(p.source.worlds.len() >= 10, "{:?}", p.source.worlds);
        assert!(
            p.knows("bed") && p.knows("toilet"),
            "{:?}",
            p.categories().collect::<Vec<_>>()
        );
        let bed = p.same_room("bed", "nightstand").unwrap_or(0.0);
        let toilet = p.same_room("toilet", "nightstand").unwrap_or(1.0);
        assert!(bed > toilet, "bed {bed} vs toilet {toilet}");
    }

    #[test]
    fn bad_prior_files_name_the_field() {
        let mut p = prior();
        p.rooms_with
            .get_mut("bed")
            .unwrap()
            .insert("kitchen".into(), 9);
        let e = CooccurrencePrior::from_json_str(&p.to_json_pretty()).unwrap_err();
        assert!(e.to_string().contains("rooms_with.bed.kitchen"), "{e}");
        let e = CooccurrencePrior::from_json_str("{\"format\": 1}").unwrap_err();
        assert!(matches!(e, PriorError::Parse(_)), "{e}");
    }
}
