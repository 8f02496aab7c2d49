//! Clause analysis: a raw clause → its subordinator, verb, turn, direction and the landmark
//! mentions with their prepositions and sides (the pipeline's steps 2–3, [`super`]).

use super::ParserConfig;
use super::clauses::{RawClause, starts_clause};
use super::noun_phrase::{Np, np_side, parse_np};
use super::prepositions::{Prep, match_prep};
use super::verbs::{Verb, verb_class};
use super::words::{Side, side_word};
use crate::lexicon::{Lexicon, NounKind};

#[derive(Debug, Clone, PartialEq)]
pub(super) struct Mention {
    pub(super) prep: Prep,
    pub(super) np: Np,
    pub(super) other: Option<Np>,
    pub(super) side: Option<Side>,
    /// "with X behind you" / "with your back to X".
    pub(super) behind: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Sub {
    None,
    Until,
    When,
    After,
    Before,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Turn {
    Left,
    Right,
    Around,
}

#[derive(Debug, Clone)]
pub(super) struct Clause {
    pub(super) sub: Sub,
    pub(super) verb: Option<Verb>,
    /// Verb of a subordinate clause ("until you *see*").
    pub(super) turn: Option<Turn>,
    pub(super) forward: bool,
    pub(super) back: bool,
    pub(super) mentions: Vec<Mention>,
    /// Ends its sentence (for reordering).
    pub(super) last_in_sentence: bool,
}

pub(super) fn analyse(
    raw: &RawClause,
    lex: &Lexicon,
    cfg: &ParserConfig,
    warnings: &mut Vec<String>,
) -> Clause {
    let w: Vec<&str> = raw.words.iter().map(String::as_str).collect();
    let mut c = Clause {
        sub: Sub::None,
        verb: None,
        turn: None,
        forward: false,
        back: false,
        mentions: vec![],
        last_in_sentence: false,
    };
    let mut i = 0;
    if let Some(first) = w.first() {
        c.sub = match *first {
            "until" | "till" | "til" | "untill" => Sub::Until,
            "once" | "when" | "whenever" | "upon" => Sub::When,
            "as" => Sub::When,
            "after" => Sub::After,
            "before" => Sub::Before,
            _ => Sub::None,
        };
        if c.sub != Sub::None {
            i = 1;
            if *first == "as" {
                i += usize::from(w.get(1) == Some(&"soon")) + usize::from(w.get(2) == Some(&"as"));
            }
        }
    }
    let mut prep: Option<Prep> = if matches!(c.sub, Sub::After | Sub::Before) {
        Some(Prep::Direct)
    } else {
        None
    };
    let mut pending_side: Option<Side> = None;
    let mut back_to = false;
    while i < w.len() {
        let word = w[i];
        // side phrases: "on your left", "to the right", "on the left hand side", "at your left"
        if matches!(word, "on" | "to" | "at") && i + 1 < w.len() {
            let mut j = i + 1;
            if matches!(w[j], "your" | "the" | "my") {
                j += 1;
            }
            if let Some(s) = w.get(j).and_then(|x| side_word(x)) {
                let mut end = j + 1;
                while end < w.len() && matches!(w[end], "hand" | "side" | "handside") {
                    end += 1;
                }
                if w.get(end) != Some(&"of") {
                    let prev_is_np = c.mentions.last().is_some_and(|m| {
                        m.side.is_none() && !m.behind && m.np.kind != NounKind::Location
                    });
                    if c.verb == Some(Verb::Turn) && c.turn.is_none() {
                        // "turn ninety degrees to the right", "turn to your left"
                        c.turn = Some(if s == Side::Left {
                            Turn::Left
                        } else {
                            Turn::Right
                        });
                    } else if prev_is_np {
                        if let Some(m) = c.mentions.last_mut() {
                            m.side = Some(s);
                        }
                    } else if word == "to" && c.mentions.is_empty() && c.turn.is_none() {
                        c.turn = Some(if s == Side::Left {
                            Turn::Left
                        } else {
                            Turn::Right
                        });
                    } else {
                        pending_side = Some(s);
                    }
                    i = end;
                    continue;
                }
            }
        }
        // "First, turn left", "next go straight": discourse adverbs before a verb
        if matches!(word, "first" | "next" | "finally" | "lastly" | "now")
            && w.get(i + 1).is_some_and(|n| verb_class(n).is_some())
        {
            i += 1;
            continue;
        }
        // "turn around", "turn back": before "around" is read as a preposition
        if c.verb == Some(Verb::Turn) && c.turn.is_none() && matches!(word, "around" | "back") {
            c.turn = Some(Turn::Around);
            i += 1;
            continue;
        }
        // "with the piano behind you", "with your back to the door"
        if word == "behind" && matches!(w.get(i + 1), Some(&"you") | Some(&"yourself")) {
            if let Some(m) = c.mentions.last_mut() {
                m.behind = true;
            }
            i += 2;
            continue;
        }
        if word == "your" && w.get(i + 1) == Some(&"back") && w.get(i + 2) == Some(&"to") {
            prep = Some(Prep::Behind);
            back_to = true;
            i += 3;
            continue;
        }
        // multi-word prepositions
        if let Some((len, p)) = match_prep(&w[i..]) {
            // "walk by the sofa" is a pass
            let after_motion = i > 0 && verb_class(w[i - 1]).is_some_and(|v| v == Verb::Motion);
            prep = Some(if p == Prep::Near && word == "by" && after_motion {
                Prep::Past
            } else {
                p
            });
            i += len;
            continue;
        }
        // verbs
        if let Some(v) = verb_class(word) {
            let v = refine_verb(v, &w, i, &mut c);
            if c.verb.is_none()
                || c.verb == Some(Verb::Motion)
                    && matches!(v, Verb::Turn | Verb::Pass | Verb::Enter | Verb::Exit)
            {
                c.verb = Some(v);
            }
            if v == Verb::Pass
                || v == Verb::Enter
                || v == Verb::Exit
                || v == Verb::Reach
                || v == Verb::See
                || v == Verb::Task
                || v == Verb::Motion
            {
                prep = Some(Prep::Direct);
            }
            i += 1;
            continue;
        }
        // directions
        match word {
            "left" | "right" if c.turn.is_none() || c.verb == Some(Verb::Turn) => {
                c.turn = Some(if word == "left" {
                    Turn::Left
                } else {
                    Turn::Right
                });
                i += 1;
                continue;
            }
            "around" if c.verb == Some(Verb::Turn) && c.turn.is_none() => {
                c.turn = Some(Turn::Around);
                i += 1;
                continue;
            }
            "u-turn" | "uturn" => {
                c.turn = Some(Turn::Around);
                i += 1;
                continue;
            }
            "back" => {
                if c.verb == Some(Verb::Turn) {
                    c.turn = Some(Turn::Around);
                } else if c.verb == Some(Verb::Motion) && c.mentions.is_empty() {
                    c.back = true;
                }
                i += 1;
                continue;
            }
            "straight" | "forward" | "forwards" | "ahead" | "onward" | "onwards" => {
                c.forward = true;
                i += 1;
                continue;
            }
            _ => {}
        }
        // noun phrases
        if let Some((np, end)) = parse_np(&w, i, lex, cfg, warnings) {
            let mut side = pending_side.take();
            let mut other = None;
            let mut end = end;
            let p = prep.unwrap_or(Prep::Direct);
            if p == Prep::Between
                && w.get(end) == Some(&"and")
                && let Some((np2, e2)) = parse_np(&w, end + 1, lex, cfg, warnings)
            {
                other = Some(np2);
                end = e2;
            }
            if let Some(Some(s)) = np_side(&w, i, end) {
                side = side.or(Some(s));
            }
            c.mentions.push(Mention {
                prep: p,
                np,
                other,
                side,
                behind: std::mem::take(&mut back_to),
            });
            // "the table and (the) chairs": keep the preposition for a conjoined noun phrase
            if matches!(w.get(end), Some(&"and") | Some(&"or"))
                && w.get(end + 1).is_some_and(|n| !starts_clause(n, None))
            {
                i = end + 1;
                continue;
            }
            i = end;
            continue;
        }
        i += 1;
    }
    c
}

fn refine_verb(v: Verb, w: &[&str], i: usize, c: &mut Clause) -> Verb {
    let next = w.get(i + 1).copied();
    match v {
        // "turn on the light" is a task, not a turn
        Verb::Turn
            if matches!(next, Some("on") | Some("off"))
                && w.get(i + 2)
                    .is_some_and(|n| matches!(*n, "the" | "a" | "all")) =>
        {
            Verb::Task
        }
        // "make / take / hang a left"
        Verb::Motion if matches!(w[i], "make" | "take" | "taking" | "hang") => {
            let mut j = i + 1;
            while j < w.len() && j <= i + 4 {
                match w[j] {
                    "a" | "an" | "the" | "slight" | "sharp" | "hard" | "quick" | "immediate"
                    | "first" | "second" | "third" | "next" => j += 1,
                    "left" | "right" => {
                        c.turn = Some(if w[j] == "left" {
                            Turn::Left
                        } else {
                            Turn::Right
                        });
                        return Verb::Turn;
                    }
                    "u-turn" | "uturn" => {
                        c.turn = Some(Turn::Around);
                        return Verb::Turn;
                    }
                    _ => break,
                }
            }
            Verb::Motion
        }
        Verb::Motion
            if matches!(w[i], "go" | "walk" | "head" | "come" | "step")
                && matches!(next, Some("in") | Some("inside")) =>
        {
            Verb::Enter
        }
        Verb::Motion
            if matches!(w[i], "go" | "walk" | "head" | "step" | "get") && next == Some("out") =>
        {
            Verb::Exit
        }
        _ => v,
    }
}

/// Move a condition clause that ends a sentence before the main clause it follows:
/// "turn left when you reach the door." → "when you reach the door, turn left".
pub(super) fn reorder_conditions(clauses: &mut [Clause]) {
    if let Some(last) = clauses.last_mut() {
        last.last_in_sentence = true;
    }
    let n = clauses.len();
    if n >= 2 {
        let k = n - 1;
        if matches!(clauses[k].sub, Sub::When | Sub::After | Sub::Before)
            && clauses[k - 1].sub == Sub::None
        {
            clauses.swap(k - 1, k);
        }
    }
}
