//! The parser's settings.

use crate::grounding::GroundingConfig;
use serde::{Deserialize, Serialize};

/// Parser settings (all overridable with `--set parser.KEY=VALUE` where the CLI runs the parser).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ParserConfig {
    /// Longest accepted instruction, bytes (the longest real R2R/REVERIE line is 478 bytes;
    /// 4096 leaves room for long generated instructions and rejects pasted documents).
    pub max_input_bytes: usize,
    /// Make landmarks of rooms and areas ("the kitchen") too. Off: the detector reports objects,
    /// not rooms, and a "bedroom" landmark would be matched to a bed.
    pub regions_as_landmarks: bool,
    /// Take an unknown word after a determiner ("the divider") as a landmark noun, with a warning.
    pub guess_unknown_nouns: bool,
    /// Correct words at edit distance 1 from a lexicon noun ("fireplce" → "fireplace"), never
    /// an English word of the `wamerican` list (`data/dictionary_words.txt`).
    pub correct_typos: bool,
    /// Ground landmark nouns to the detector's labels by text similarity ("tv" → "television";
    /// [`crate::grounding`]: nearest label with cosine ≥ 0.6 and a lead ≥ 0.05 over the next).
    pub grounding: GroundingConfig,
}

impl Default for ParserConfig {
    fn default() -> Self {
        Self {
            max_input_bytes: 4096,
            regions_as_landmarks: false,
            guess_unknown_nouns: true,
            correct_typos: true,
            grounding: GroundingConfig::default(),
        }
    }
}

impl ParserConfig {
    /// Check the settings: `Err((key, problem))` with the key relative to the parser section
    /// (`grounding.min_similarity`).
    pub fn validate(&self) -> Result<(), (String, String)> {
        if self.max_input_bytes == 0 {
            return Err(("max_input_bytes".into(), "must be at least 1".into()));
        }
        let g = &self.grounding;
        if !(g.min_similarity.is_finite() && (-1.0..=1.0).contains(&g.min_similarity)) {
            return Err((
                "grounding.min_similarity".into(),
                "must be a cosine in [-1, 1]".into(),
            ));
        }
        if !(g.min_margin.is_finite() && (0.0..=2.0).contains(&g.min_margin)) {
            return Err((
                "grounding.min_margin".into(),
                "must be a cosine difference in [0, 2]".into(),
            ));
        }
        if let Some(l) = g.labels.iter().find(|l| l.trim().is_empty()) {
            return Err((
                "grounding.labels".into(),
                format!("has an empty label {l:?}"),
            ));
        }
        Ok(())
    }
}
