//! The phrases a run compares, for encoding up front ([`nlslam_language::TextEmbeddings::precompute`]).
//!
//! A run's methods compare an instruction phrase ("blue chair", the landmark's attributes then
//! its category) with a detection's text (some of its attributes, in the object's order, then
//! its label). Before the first episode the runner lists, for every episode of the run:
//! * each landmark of the parsed instruction (and of the gold graph): its phrase and category;
//! * each object of the episode's world, under the label the detector reports for its category
//!   and for each of its look-alikes (`sim.detector.labels`): the label alone and with every
//!   subset of the object's attributes (the detector drops attributes; association may keep
//!   only the named ones);
//! * each vocabulary category's label alone and with each single allowed attribute (false
//!   positives).
//!
//! Phrases met later (a false positive with two attributes, say) are encoded alone on first
//! use, inside the episode, and counted in the `text` stage of the profile; either way each
//! phrase is encoded once per run and its vector does not depend on when.

use crate::config::RunConfig;
use nlslam_episodes::Episode;
use nlslam_language::{LandmarkSpec, TextEmbeddings};
use nlslam_rollout::EnvWorld;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

/// Every subset of `attributes` (order kept) before `label`: `2^n` phrases (n ≤ 6 used; more
/// attributes are rare and left to the lazy path).
fn detection_phrases(label: &str, attributes: &[String], out: &mut BTreeSet<String>) {
    let n = attributes.len().min(6);
    for mask in 0u32..(1 << n) {
        let kept: Vec<String> = (0..n)
            .filter(|i| mask & (1 << i) != 0)
            .map(|i| attributes[i].clone())
            .collect();
        out.insert(TextEmbeddings::detection_phrase(label, &kept));
    }
}

fn landmark_phrases(landmarks: &[LandmarkSpec], out: &mut BTreeSet<String>) {
    for l in landmarks {
        out.insert(l.similarity_phrase());
        out.insert(l.category.clone());
    }
}

/// The phrases the parser's grounding compares for `episodes`: the detector's labels and each
/// landmark noun as written (the instructions parsed with grounding off), sorted and unique.
/// Encoded before [`run_phrases`], which parses with grounding on.
pub fn grounding_phrases(episodes: &[&Episode], config: &RunConfig) -> BTreeSet<String> {
    let labels = crate::method::detector_vocabulary(config);
    let mut out: BTreeSet<String> =
        nlslam_language::grounding::effective_labels(&config.language.grounding, &labels)
            .iter()
            .map(|l| l.replace('_', " "))
            .collect();
    if !config.language.grounding.enabled {
        return out;
    }
    let mut ungrounded = config.language.clone();
    ungrounded.grounding.enabled = false;
    for e in episodes {
        if let Ok(p) = nlslam_language::parse_with(&e.instruction, &ungrounded) {
            out.extend(p.graph.landmarks.iter().map(|l| l.category.clone()));
        }
    }
    out
}

/// The phrases `episodes` will compare (see the module docs), sorted and unique; instructions
/// are read by `config`'s parser with the vectors `text` ([`crate::run_parser`]).
pub fn run_phrases(
    episodes: &[&Episode],
    worlds: &BTreeMap<String, Arc<dyn EnvWorld>>,
    config: &RunConfig,
    text: &TextEmbeddings,
) -> BTreeSet<String> {
    let detector = &config.sim.detector;
    let labels = crate::method::detector_vocabulary(config);
    let mut out = BTreeSet::new();
    let mut seen_worlds = BTreeSet::new();
    for e in episodes {
        if let Ok(p) =
            nlslam_language::parse_grounded(&e.instruction, &config.language, &labels, text)
        {
            landmark_phrases(&p.graph.landmarks, &mut out);
        }
        landmark_phrases(&e.gold.landmarks, &mut out);
        if !seen_worlds.insert(e.world.as_str()) {
            continue;
        }
        let Some(world) = worlds.get(&e.world) else {
            continue;
        };
        let vocabulary = world.vocabulary();
        for object in world.landmarks() {
            let mut categories = vec![object.category.as_str()];
            categories.extend(
                vocabulary
                    .look_alikes(&object.category)
                    .iter()
                    .map(String::as_str),
            );
            for c in categories {
                detection_phrases(detector.labels.label(c), &object.attributes, &mut out);
            }
        }
        for c in &vocabulary.categories {
            let label = detector.labels.label(&c.name);
            out.insert(label.to_string());
            for a in c.colours.iter().chain(&c.materials).chain(&c.sizes) {
                out.insert(TextEmbeddings::detection_phrase(
                    label,
                    std::slice::from_ref(a),
                ));
            }
        }
    }
    out
}
