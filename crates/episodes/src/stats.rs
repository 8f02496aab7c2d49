//! Dataset statistics in the layout of the paper's Table I (path length, actions, instruction
//! length), plus objects per instruction and the shares of the failure-mode tags.

use crate::episode::Episode;
use crate::route::{ActionSpace, polyline_length, vlnce_action_count};
use std::collections::BTreeSet;

/// Averages over a set of episodes.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DatasetStats {
    /// Number of episodes.
    pub episodes: usize,
    /// Number of distinct worlds.
    pub worlds: usize,
    /// Mean reference path length, metres.
    pub path_length_m: f64,
    /// Mean shortest-path VLN-CE action count (see [`vlnce_action_count`]).
    pub actions: f64,
    /// Mean instruction length, words (whitespace separated).
    pub words: f64,
    /// Mean number of objects (gold landmarks) per instruction.
    pub objects: f64,
    /// Mean number of turn transitions per instruction.
    pub turns: f64,
    /// Share of episodes tagged `multi_instance`.
    pub multi_instance_share: f64,
    /// Share of episodes tagged `lookalike`.
    pub lookalike_share: f64,
    /// Share of episodes tagged `ambiguous`.
    pub ambiguous_share: f64,
    /// Distinct landmark categories named over the set.
    pub categories: usize,
}

impl DatasetStats {
    /// Compute the statistics of `episodes` with the action space `space`.
    pub fn compute(episodes: &[Episode], space: &ActionSpace) -> DatasetStats {
        let n = episodes.len().max(1) as f64;
        let mean = |f: &dyn Fn(&Episode) -> f64| episodes.iter().map(f).sum::<f64>() / n;
        let share = |tag: &str| mean(&|e| e.tags.iter().any(|t| t == tag) as u8 as f64);
        let worlds: BTreeSet<&str> = episodes.iter().map(|e| e.world.as_str()).collect();
        let cats: BTreeSet<&str> = episodes
            .iter()
            .flat_map(|e| e.gold.landmarks.iter().map(|l| l.category.as_str()))
            .collect();
        DatasetStats {
            episodes: episodes.len(),
            worlds: worlds.len(),
            path_length_m: mean(&|e| polyline_length(&e.reference_path)),
            actions: mean(&|e| vlnce_action_count(&e.reference_path, e.start[2], space) as f64),
            words: mean(&|e| e.instruction.split_whitespace().count() as f64),
            objects: mean(&|e| e.gold.landmarks.len() as f64),
            turns: mean(&|e| {
                e.gold
                    .transitions
                    .iter()
                    .filter(|t| {
                        use nlslam_language::ActionKind::*;
                        matches!(t.action, TurnLeft | TurnRight | TurnAround)
                    })
                    .count() as f64
            }),
            multi_instance_share: share("multi_instance"),
            lookalike_share: share("lookalike"),
            ambiguous_share: share("ambiguous"),
            categories: cats.len(),
        }
    }

    /// A markdown table in the layout of the paper's Table I, with the paper's rows for
    /// comparison and ours last (`name` names our row).
    pub fn table_markdown(&self, name: &str) -> String {
        let mut s = String::new();
        s.push_str("| Dataset | Environment | Action Space | Path Length (m) | Actions | Instr. Len (words) | Objects |\n");
        s.push_str("|---|---|---|---:|---:|---:|---:|\n");
        s.push_str("| R2R (paper) | Discrete | Graph-based | 10.0 | 5 | 29 | – |\n");
        s.push_str("| RxR (paper) | Discrete | Graph-based | 14.9 | 8 | 129 | – |\n");
        s.push_str("| VLN-CE (paper) | Continuous | 2DoF | 11.1 | 56 | 19 | – |\n");
        s.push_str("| OC-VLN (paper) | Continuous | 2DoF | 7.3 | 44 | 29 | 8 |\n");
        s.push_str(&format!(
            "| {name} | Continuous 2D | 2DoF | {:.1} | {:.0} | {:.0} | {:.1} |\n",
            self.path_length_m, self.actions, self.words, self.objects
        ));
        s
    }

    /// A one-screen plain-text summary (what `nlslam generate` prints).
    pub fn summary(&self) -> String {
        format!(
            "episodes {}  worlds {}  path length {:.2} m  actions {:.1}  words {:.1}  objects {:.2}  turns {:.2}\n\
             tags: multi_instance {:.0}%  lookalike {:.0}%  ambiguous {:.0}%  categories named {}",
            self.episodes,
            self.worlds,
            self.path_length_m,
            self.actions,
            self.words,
            self.objects,
            self.turns,
            100.0 * self.multi_instance_share,
            100.0 * self.lookalike_share,
            100.0 * self.ambiguous_share,
            self.categories
        )
    }
}
