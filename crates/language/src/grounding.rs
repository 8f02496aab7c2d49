//! Grounding the nouns of an instruction to the detector's vocabulary by text similarity.
//!
//! People name things with their own words ("tv", "fridge", "couch", "closet", "garbage can");
//! the detector reports its own labels ("television", "refrigerator", "sofa", "wardrobe",
//! "trash can"). A landmark noun that is not a label is mapped to the label nearest to it in
//! the sentence encoder's space ([`TextEmbeddings::similarity`], cosine), when that label is
//! both close enough and clearly closer than the next one:
//!
//! * `similarity(noun, best) ≥ min_similarity` (default 0.6) **and**
//! * `similarity(noun, best) − similarity(noun, second) ≥ min_margin` (default 0.05).
//!
//! The defaults were set on the paraphrase dev half and the nouns of the real R2R instructions,
//! with the compiled-in MiniLM table: 0.6 grounds closet → wardrobe (0.64, lead 0.051),
//! bookshelf → bookcase (0.71), bedside table → nightstand (0.68), cupboard → cabinet (0.74),
//! tv → television (0.96) and keeps pillow (bed 0.54), window (door 0.53) and television stand
//! (television 0.59) as they are.
//!
//! The margin is what matters: all-MiniLM-L6-v2 gives closet ~ wardrobe 0.64 and houseplant ~
//! plant 0.48, below any absolute cut that would keep "closet" away from "chair" (0.31), but the
//! nearest label stands out. Near-ties between labels that are themselves alike ("houseplant":
//! plant vs potted plant) are not decided here.
//!
//! **Fallbacks, in order.** A noun with no encoder vector (outside the compiled-in table, where
//! [`TextEmbeddings::embed`] falls back to character trigrams: a lexical, edit-distance-like
//! space, never used for grounding) is grounded through its head word: the head's own vector
//! by the same rule, else the one label with the same head ("garbage can" → "trash can", the
//! only label ending in "can"). Otherwise the noun is kept as written, with a warning, and the
//! agent's association compares it to every detection by text similarity at run time, as
//! before. The phrase as written stays in [`crate::LandmarkSpec::phrase`]; only `category`
//! changes.
//!
//! With the real encoder behind [`TextEmbeddings`] (issue 14 part A) every phrase has a vector,
//! so the head-word fallback is then rarely reached.

use crate::embeddings::{TextEmbeddings, VectorSource};
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// The compiled-in label list (`data/grounding_vocabulary.txt`).
pub const DEFAULT_GROUNDING_VOCABULARY: &str = include_str!("../data/grounding_vocabulary.txt");

/// The default labels: the world vocabulary's categories, in file order.
pub fn default_labels() -> &'static [String] {
    static LABELS: OnceLock<Vec<String>> = OnceLock::new();
    LABELS.get_or_init(|| {
        DEFAULT_GROUNDING_VOCABULARY
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .map(str::to_string)
            .collect()
    })
}

/// Grounding settings (`ParserConfig::grounding`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundingConfig {
    /// Ground landmark nouns to the labels at all (off: categories stay as written).
    pub enabled: bool,
    /// Least cosine similarity between a noun and its label. Default 0.5.
    pub min_similarity: f64,
    /// Least lead of the nearest label over the second nearest (cosine). Default 0.05.
    pub min_margin: f64,
    /// The labels nouns are grounded to; empty = the compiled-in world vocabulary.
    pub labels: Vec<String>,
}

impl Default for GroundingConfig {
    fn default() -> Self {
        GroundingConfig {
            enabled: true,
            min_similarity: 0.6,
            min_margin: 0.05,
            labels: Vec::new(),
        }
    }
}

/// How a noun was grounded.
#[derive(Debug, Clone, PartialEq)]
pub enum Grounding {
    /// The noun is a label.
    Label,
    /// Mapped by similarity: the label, its cosine and the lead over the second label.
    Nearest {
        /// The chosen label.
        label: String,
        /// Cosine similarity to it.
        similarity: f64,
        /// Lead over the second nearest label.
        margin: f64,
        /// Whether it went through the head word (the whole noun had no encoder vector).
        via_head: bool,
    },
    /// The noun is a label the detector writes with underscores ("tv monitor" → `tv_monitor`).
    Written {
        /// The label.
        label: String,
    },
    /// The only label with the same head word ("garbage can" → "trash can").
    SameHead {
        /// The label.
        label: String,
    },
    /// Not grounded: kept as written (why).
    Kept {
        /// The nearest label and its cosine and margin when there was a vector, else `None`.
        nearest: Option<(String, f64, f64)>,
    },
}

impl Grounding {
    /// The category to use for `noun`.
    pub fn category<'a>(&'a self, noun: &'a str) -> &'a str {
        match self {
            Grounding::Nearest { label, .. }
            | Grounding::SameHead { label }
            | Grounding::Written { label } => label,
            Grounding::Label | Grounding::Kept { .. } => noun,
        }
    }
}

/// The labels `cfg` grounds to: its own list when it has one, else `detector` (the run's
/// detector label set; [`default_labels`] where there is no run).
pub fn effective_labels<'a>(cfg: &'a GroundingConfig, detector: &'a [String]) -> &'a [String] {
    if cfg.labels.is_empty() {
        detector
    } else {
        &cfg.labels
    }
}

/// A label as words: `tv_monitor` → `tv monitor` (detector label sets write multi-word
/// labels with underscores; nouns come from text).
fn words(label: &str) -> std::borrow::Cow<'_, str> {
    if label.contains('_') {
        label.replace('_', " ").into()
    } else {
        label.into()
    }
}

/// Ground `noun` (lower case, singular) to `labels` (as the detector writes them: the
/// grounded category is the label itself, `tv_monitor`, compared with the noun as words).
pub fn ground(
    noun: &str,
    cfg: &GroundingConfig,
    labels: &[String],
    emb: &TextEmbeddings,
) -> Grounding {
    if labels.iter().any(|l| l == noun) {
        return Grounding::Label;
    }
    if let Some(l) = labels.iter().find(|l| words(l) == noun) {
        return Grounding::Written { label: l.clone() };
    }
    if let Some(g) = nearest(noun, labels, cfg, emb, false) {
        return g;
    }
    // no encoder vector for the whole noun: its head word
    if let Some((_, head)) = noun.rsplit_once(' ') {
        if let Some(l) = labels.iter().find(|l| words(l) == head) {
            return Grounding::SameHead { label: l.clone() };
        }
        if let Some(g) = nearest(head, labels, cfg, emb, true) {
            return g;
        }
        let mut same = labels
            .iter()
            .filter(|l| words(l).rsplit(' ').next() == Some(head));
        if let (Some(l), None) = (same.next(), same.next()) {
            return Grounding::SameHead { label: l.clone() };
        }
    }
    Grounding::Kept {
        nearest: ranked(noun, labels, emb).map(|(l, s, m)| (l.to_string(), s, m)),
    }
}

/// The nearest label, its cosine and its lead over the second, if `word` has an encoder vector.
fn ranked<'l>(
    word: &str,
    labels: &'l [String],
    emb: &TextEmbeddings,
) -> Option<(&'l str, f64, f64)> {
    if emb.embed(word).source == VectorSource::Trigram {
        return None;
    }
    let (mut best, mut second): (Option<(&str, f64)>, f64) = (None, f64::NEG_INFINITY);
    for l in labels {
        let s = emb.similarity(word, &words(l));
        match best {
            Some((_, b)) if s <= b => second = second.max(s),
            _ => {
                if let Some((_, b)) = best {
                    second = second.max(b);
                }
                best = Some((l, s));
            }
        }
    }
    let (l, s) = best?;
    let margin = if second.is_finite() { s - second } else { s };
    Some((l, s, margin))
}

fn nearest(
    word: &str,
    labels: &[String],
    cfg: &GroundingConfig,
    emb: &TextEmbeddings,
    via_head: bool,
) -> Option<Grounding> {
    let (label, similarity, margin) = ranked(word, labels, emb)?;
    if similarity >= cfg.min_similarity && margin >= cfg.min_margin {
        Some(Grounding::Nearest {
            label: label.to_string(),
            similarity,
            margin,
            via_head,
        })
    } else if via_head {
        None
    } else {
        Some(Grounding::Kept {
            nearest: Some((label.to_string(), similarity, margin)),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(noun: &str) -> Grounding {
        ground(
            noun,
            &GroundingConfig::default(),
            default_labels(),
            TextEmbeddings::builtin(),
        )
    }

    fn category(noun: &str) -> String {
        g(noun).category(noun).to_string()
    }

    #[test]
    fn everyday_names_ground_to_the_detector_labels() {
        for (said, label) in [
            ("tv", "television"),
            ("fridge", "refrigerator"),
            ("couch", "sofa"),
            ("closet", "wardrobe"),
            ("bookshelf", "bookcase"),
            ("trashcan", "trash can"),
            ("doorway", "door"),
            ("cupboard", "cabinet"),
            ("bedside table", "nightstand"),
            ("photo", "picture"),
            ("tub", "bathtub"),
        ] {
            assert_eq!(category(said), label, "{said}: {:?}", g(said));
        }
        assert_eq!(g("chair"), Grounding::Label);
    }

    #[test]
    fn unrelated_or_tied_nouns_are_kept() {
        // nearest label below the threshold
        for n in ["pillow", "window", "television stand", "stairs"] {
            assert!(matches!(g(n), Grounding::Kept { .. }), "{n}: {:?}", g(n));
            assert_eq!(category(n), n);
        }
        // no encoder vector at all: kept, never matched by spelling
        assert_eq!(g("destination"), Grounding::Kept { nearest: None });
    }

    #[test]
    fn a_noun_without_a_vector_is_grounded_through_its_head() {
        // "garbage can" is outside the compiled-in table; "trash can" is the only label on "can"
        assert_eq!(
            g("garbage can"),
            Grounding::SameHead {
                label: "trash can".into()
            }
        );
        // "house plant": its head is a label
        assert_eq!(category("house plant"), "plant");
    }

    #[test]
    fn thresholds_and_labels_are_settings() {
        let strict = GroundingConfig {
            min_similarity: 0.99,
            ..Default::default()
        };
        assert!(matches!(
            ground(
                "couch",
                &strict,
                default_labels(),
                TextEmbeddings::builtin()
            ),
            Grounding::Kept { .. }
        ));
        let labels = GroundingConfig {
            labels: vec!["couch".into(), "bed".into()],
            ..Default::default()
        };
        assert_eq!(
            ground(
                "sofa",
                &labels,
                effective_labels(&labels, default_labels()),
                TextEmbeddings::builtin()
            )
            .category("sofa"),
            "couch"
        );
        assert_eq!(default_labels().len(), 55);
    }

    #[test]
    fn labels_written_with_underscores_are_compared_as_words() {
        // an HM3D-style label set: the category is the label as the detector writes it
        let labels: Vec<String> = ["tv_monitor", "chest_of_drawers", "couch", "trash can"]
            .map(String::from)
            .to_vec();
        let cfg = GroundingConfig::default();
        let emb = TextEmbeddings::builtin();
        assert_eq!(
            ground("tv monitor", &cfg, &labels, emb),
            Grounding::Written {
                label: "tv_monitor".into()
            }
        );
        assert_eq!(ground("couch", &cfg, &labels, emb), Grounding::Label);
        assert_eq!(ground("sofa", &cfg, &labels, emb).category("sofa"), "couch");
        // the head-word fallback sees `chest_of_drawers` as words too
        assert_eq!(
            ground("oak drawers", &cfg, &labels, emb).category("oak drawers"),
            "chest_of_drawers"
        );
    }
}
