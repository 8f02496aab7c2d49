//! Clauses: a sentence's segments split into raw clauses at `then`, `and` + verb, and
//! subordinators (the pipeline's step 2, [`super`]).

use super::verbs::{Verb, verb_class};
use super::words::{DETERMINERS, SUBORDINATORS, side_word};
use crate::lexicon::Lexicon;

/// A raw clause: its words and whether it starts with a subordinator.
#[derive(Debug, Clone)]
pub(super) struct RawClause {
    pub(super) words: Vec<String>,
}

pub(super) fn starts_clause(w: &str, next: Option<&str>) -> bool {
    verb_class(w).is_some()
        || side_word(w).is_some()
        || SUBORDINATORS.contains(&w)
        || matches!(w, "then" | "straight" | "forward" | "continue")
        || (w == "as" && matches!(next, Some("soon") | Some("you")))
}

fn is_subordinator_at(words: &[String], i: usize) -> bool {
    let w = words[i].as_str();
    SUBORDINATORS.contains(&w)
        || (w == "as"
            && matches!(
                words.get(i + 1).map(String::as_str),
                Some("soon") | Some("you")
            ))
}

/// "you [will|should|can|ll] VERB" starting at `i`.
fn you_verb(words: &[String], i: usize) -> bool {
    let mut j = i + 1;
    while words.get(j).is_some_and(|w| {
        matches!(
            w.as_str(),
            "will" | "should" | "can" | "ll" | "must" | "then" | "now"
        )
    }) {
        j += 1;
    }
    words.get(j).is_some_and(|w| verb_class(w).is_some())
}

/// Whether a multi-word noun starts at `i` ("water cooler": "water" is not the verb here).
fn starts_multiword_noun(words: &[String], i: usize) -> bool {
    let lex = Lexicon::builtin();
    (2..=lex.max_words())
        .any(|k| i + k <= words.len() && lex.noun_or_plural(&words[i..i + k].join(" ")).is_some())
}

pub(super) fn split_sentence(segments: &[Vec<String>]) -> Vec<RawClause> {
    let mut out: Vec<RawClause> = Vec::new();
    for seg in segments {
        if seg.is_empty() {
            continue;
        }
        // Merge a verbless, directionless segment into the previous clause ("…, the table and the lamp").
        // "…, then past the other microwave": a step of its own (but "…, then at the clock,
        // turn right" stays one with the next segment)
        let has_head = seg.first().is_some_and(|w| w == "then")
            && seg
                .get(1)
                .is_some_and(|w| matches!(w.as_str(), "past" | "through" | "into" | "around"))
            || seg.iter().enumerate().any(|(i, w)| {
                verb_class(w).is_some()
                    || side_word(w).is_some()
                    || is_subordinator_at(seg, i)
                    || matches!(w.as_str(), "straight" | "forward" | "ahead")
            });
        let mut current: Vec<String> = Vec::new();
        if !has_head && let Some(prev) = out.last_mut() {
            prev.words.push("and".into());
            prev.words.extend(seg.iter().cloned());
            continue;
        }
        let mut in_sub = false;
        let mut sub_verb_seen = false;
        let mut sub_np_seen = false;
        let mut i = 0;
        while i < seg.len() {
            let w = seg[i].as_str();
            let next = seg.get(i + 1).map(String::as_str);
            let mut split = false;
            let mut skip = 0;
            if w == "then"
                || (w == "but" && next.is_some_and(|n| starts_clause(n, None) || n == "then"))
            {
                split = true;
                skip = 1;
            } else if w == "and"
                && next.is_some_and(|n| starts_clause(n, seg.get(i + 2).map(String::as_str)))
            {
                split = true;
                skip = 1;
                if next == Some("then") {
                    skip = 2;
                }
            } else if w == "you"
                && !in_sub
                && current.iter().any(|c| verb_class(c).is_some())
                && you_verb(seg, i)
            {
                // "turn left you face a chandelier": a new clause with its own subject
                split = true;
            } else if is_subordinator_at(seg, i) && !current.is_empty() {
                split = true;
            } else if in_sub
                && sub_np_seen
                && !starts_multiword_noun(seg, i)
                && (verb_class(w).is_some_and(|v| v != Verb::See && v != Verb::Reach)
                    || (sub_verb_seen && verb_class(w).is_some()))
            {
                // "when you reach the door turn left": the main clause starts at the second verb.
                split = true;
            }
            if split {
                if !current.is_empty() {
                    out.push(RawClause {
                        words: std::mem::take(&mut current),
                    });
                }
                in_sub = false;
                sub_verb_seen = false;
                sub_np_seen = false;
                i += skip;
                continue;
            }
            if is_subordinator_at(seg, i) && current.is_empty() {
                in_sub = true;
            } else if in_sub {
                if verb_class(w).is_some() {
                    sub_verb_seen = true;
                } else if DETERMINERS.contains(&w) || Lexicon::builtin().noun_or_plural(w).is_some()
                {
                    sub_np_seen = true;
                }
            }
            current.push(seg[i].clone());
            i += 1;
        }
        if !current.is_empty() {
            out.push(RawClause { words: current });
        }
    }
    out
}
