//! The phrase table (`data/phrases.toml`): how people say turns, passes, approaches and stops,
//! mined from the real R2R / REVERIE instructions by `tools/mine_phrases.py` (with the count of
//! clauses that start with each phrase), and the rewrite the parser applies with it.
//!
//! At the start of a clause (after "then", "first", ...), the longest phrase of the table is
//! replaced by its kind's canonical words, which the parser's closed word lists read:
//!
//! | kind | example | becomes |
//! |---|---|---|
//! | `turn` | "take a hard left", "go right", "veer left" | "turn left" / "turn right" |
//! | `turn_around` | "turn around" | "turn around" |
//! | `pass` | "walk past", "go by", "continue past" | "pass" |
//! | `approach` | "walk towards", "head to", "got to" | "go towards" / "go to" (the preposition kept) |
//! | `stop` | "wait by", "stop right at", "wait there next" | "stop by" / "stop at" / "stop next" |

use serde::Deserialize;
use std::sync::OnceLock;

/// The compiled-in phrase table.
pub const DEFAULT_PHRASES_TOML: &str = include_str!("../data/phrases.toml");

/// Kind of step a phrase says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhraseKind {
    /// A left or right turn (`{dir}` in the phrase).
    Turn,
    /// Turning around.
    TurnAround,
    /// Passing an object.
    Pass,
    /// Going to or towards an object.
    Approach,
    /// Stopping at an object.
    Stop,
}

/// One mined phrase.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Phrase {
    /// The words, lower case, `{dir}` for left/right in turns.
    pub words: String,
    /// What it says.
    pub kind: PhraseKind,
    /// Clauses of the real instructions that start with it.
    pub count: u32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PhraseFile {
    stop_verbs: Vec<String>,
    phrase: Vec<Phrase>,
}

/// The phrase table, longest phrases first.
#[derive(Debug, Clone)]
pub struct PhraseTable {
    phrases: Vec<(Vec<String>, PhraseKind)>,
    /// Every phrase as mined.
    pub entries: Vec<Phrase>,
    /// The data's stop verbs.
    pub stop_verbs: Vec<String>,
}

/// Error reading a phrase table.
#[derive(Debug, thiserror::Error)]
#[error("phrase table: {0}")]
pub struct PhraseError(pub String);

impl PhraseTable {
    /// The compiled-in table, parsed once.
    pub fn builtin() -> &'static PhraseTable {
        static T: OnceLock<PhraseTable> = OnceLock::new();
        T.get_or_init(|| {
            PhraseTable::from_toml_str(DEFAULT_PHRASES_TOML)
                .expect("the compiled-in phrase table is valid (unit-tested)")
        })
    }

    /// Parse a table.
    pub fn from_toml_str(text: &str) -> Result<Self, PhraseError> {
        let f: PhraseFile = toml::from_str(text).map_err(|e| PhraseError(e.to_string()))?;
        let mut phrases: Vec<(Vec<String>, PhraseKind)> = Vec::new();
        for p in &f.phrase {
            let words: Vec<String> = p.words.split_whitespace().map(str::to_string).collect();
            if words.is_empty() {
                return Err(PhraseError("empty phrase".into()));
            }
            if (p.kind == PhraseKind::Turn) != words.iter().any(|w| w == "{dir}") {
                return Err(PhraseError(format!(
                    "\"{}\": {{dir}} marks turns, and only turns",
                    p.words
                )));
            }
            phrases.push((words, p.kind));
        }
        // longest first; stable, so ties keep the file order (most frequent first)
        phrases.sort_by_key(|(w, _)| std::cmp::Reverse(w.len()));
        Ok(PhraseTable {
            phrases,
            entries: f.phrase,
            stop_verbs: f.stop_verbs,
        })
    }

    /// Rewrite the phrase at the start of `words` (from index `start`), if any, to its canonical
    /// words. Returns whether it rewrote.
    pub fn rewrite_clause_start(&self, words: &mut Vec<String>, start: usize) -> bool {
        for (pat, kind) in &self.phrases {
            if words.len() < start + pat.len() {
                continue;
            }
            let mut dir: Option<&str> = None;
            let ok = pat.iter().zip(&words[start..]).all(|(p, w)| {
                if p == "{dir}" {
                    if w == "left" || w == "right" {
                        dir = Some(if w == "left" { "left" } else { "right" });
                        true
                    } else {
                        false
                    }
                } else {
                    p == w
                }
            });
            // "go to the left" is a turn, never an approach
            let rest = &words[start + pat.len()..];
            let side_follows = rest
                .first()
                .is_some_and(|w| matches!(w.as_str(), "the" | "your"))
                && rest
                    .get(1)
                    .is_some_and(|w| matches!(w.as_str(), "left" | "right"));
            if !ok || *kind == PhraseKind::Approach && side_follows {
                continue;
            }
            let last = pat.last().map(String::as_str).unwrap_or("");
            let canonical: Vec<&str> = match kind {
                PhraseKind::Turn => vec!["turn", dir.unwrap_or("left")],
                PhraseKind::TurnAround => vec!["turn", "around"],
                PhraseKind::Pass => vec!["pass"],
                PhraseKind::Approach => vec!["go", last],
                PhraseKind::Stop => vec!["stop", last],
            };
            words.splice(
                start..start + pat.len(),
                canonical.into_iter().map(str::to_string),
            );
            return true;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rw(s: &str) -> String {
        let mut w: Vec<String> = s.split(' ').map(str::to_string).collect();
        PhraseTable::builtin().rewrite_clause_start(&mut w, 0);
        w.join(" ")
    }

    #[test]
    fn builtin_table_loads_with_counts() {
        let t = PhraseTable::builtin();
        assert!(t.entries.len() >= 30);
        assert!(t.stop_verbs.iter().any(|v| v == "stop"));
        let take = t
            .entries
            .iter()
            .find(|p| p.words == "take a {dir}")
            .unwrap();
        assert!(take.count >= 10 && take.kind == PhraseKind::Turn);
    }

    #[test]
    fn rewrites_to_canonical_words() {
        assert_eq!(rw("take a hard left at the sofa"), "turn left at the sofa");
        assert_eq!(rw("go right"), "turn right");
        assert_eq!(rw("walk past the lamp"), "pass the lamp");
        assert_eq!(rw("walk towards the lamp"), "go towards the lamp");
        assert_eq!(rw("wait there next to the bed"), "stop next to the bed");
        // not at a phrase: unchanged
        assert_eq!(rw("the chair by the door"), "the chair by the door");
        assert_eq!(rw("go straight"), "go straight");
        // a side after an approach phrase: not an approach
        assert_eq!(rw("go to the left"), "go to the left");
        assert_eq!(rw("turn to the right"), "turn to the right");
    }

    #[test]
    fn bad_tables_are_errors() {
        assert!(
            PhraseTable::from_toml_str(
                "stop_verbs = []\n[[phrase]]\nwords = \"go {dir}\"\nkind = \"pass\"\ncount = 1\n"
            )
            .is_err()
        );
        assert!(
            PhraseTable::from_toml_str(
                "stop_verbs = []\n[[phrase]]\nwords = \"go\"\nkind = \"jump\"\ncount = 1\n"
            )
            .is_err()
        );
        assert!(PhraseTable::from_toml_str("stop_verbs = []\nextra = 1\nphrase = []\n").is_err());
    }
}
