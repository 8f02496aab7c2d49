//! Noun phrases: determiners, ordinals, attributes and the longest lexicon noun, with typo
//! correction and guessed unknown nouns (the pipeline's step 3, [`super`]).

use super::ParserConfig;
use super::words::{DETERMINERS, ORDINALS, PRONOUNS, Side, is_function_word, side_word};
use crate::lexicon::{Lexicon, NounKind};

/// A noun phrase that names a landmark or region.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Np {
    pub(super) phrase: String,
    pub(super) category: String,
    pub(super) attributes: Vec<String>,
    pub(super) ordinal: Option<u32>,
    pub(super) kind: NounKind,
    /// "it" / "them": the most recent landmark.
    pub(super) pronoun: bool,
}

/// "the left door": a side word inside the noun phrase span.
pub(super) fn np_side(w: &[&str], start: usize, end: usize) -> Option<Option<Side>> {
    Some(w[start..end].iter().find_map(|x| side_word(x)))
}

/// Parse a noun phrase at `start`; returns the phrase and the index after it.
pub(super) fn parse_np(
    w: &[&str],
    start: usize,
    lex: &Lexicon,
    cfg: &ParserConfig,
    warnings: &mut Vec<String>,
) -> Option<(Np, usize)> {
    let mut j = start;
    let mut had_det = false;
    let mut ordinal = None;
    if let Some(p) = w.get(j).filter(|x| PRONOUNS.contains(x)) {
        let _ = p;
        return Some((
            Np {
                phrase: String::new(),
                category: String::new(),
                attributes: vec![],
                ordinal: None,
                kind: NounKind::Landmark,
                pronoun: true,
            },
            j + 1,
        ));
    }
    while j < w.len() && DETERMINERS.contains(&w[j]) {
        had_det = true;
        j += 1;
    }
    if let Some((_, n)) = w.get(j).and_then(|x| ORDINALS.iter().find(|(o, _)| o == x)) {
        ordinal = Some(*n);
        had_det = true;
        j += 1;
    }
    // content words
    #[derive(Debug)]
    enum Item {
        Attr(String),
        Noun(String, NounKind),
        Unknown(String),
        Skip,
    }
    let mut items: Vec<(Item, usize, usize)> = Vec::new();
    let content_start = j;
    while j < w.len() {
        let word = w[j];
        if word == "last" || side_word(word).is_some() && j == content_start {
            items.push((Item::Skip, j, j + 1));
            j += 1;
            continue;
        }
        // longest noun match
        let mut matched = None;
        for k in (1..=lex.max_words().min(w.len() - j)).rev() {
            let cand = w[j..j + k].join(" ");
            if let Some((sing, kind)) = lex.noun_or_plural(&cand) {
                matched = Some((k, sing, kind));
                break;
            }
        }
        let attr = lex.attribute(word);
        if let Some((k, sing, kind)) = matched {
            // an attribute that is also a noun ("light", "glass", "orange") is an attribute when
            // more content follows
            let next_is_content = w.get(j + k).is_some_and(|n| {
                lex.attribute(n).is_some()
                    || (1..=lex.max_words()).any(|m| {
                        j + k + m <= w.len()
                            && lex.noun_or_plural(&w[j + k..j + k + m].join(" ")).is_some()
                    })
            });
            if k == 1 && attr.is_some() && next_is_content {
                items.push((Item::Attr(word.to_string()), j, j + 1));
                j += 1;
                continue;
            }
            if kind == NounKind::Location && ORDINALS.iter().any(|(o, _)| *o == word) {
                break;
            }
            items.push((Item::Noun(sing, kind), j, j + k));
            j += k;
            continue;
        }
        if attr.is_some() {
            items.push((Item::Attr(word.to_string()), j, j + 1));
            j += 1;
            continue;
        }
        if is_function_word(word)
            || DETERMINERS.contains(&word)
            || lex.is_non_noun(word) && !items.is_empty()
        {
            break;
        }
        if lex.is_non_noun(word) {
            items.push((Item::Skip, j, j + 1));
            j += 1;
            continue;
        }
        if !word.chars().all(char::is_alphabetic) {
            break;
        }
        if cfg.correct_typos
            && let Some(fixed) = lex.correct_typo(word)
        {
            let kind = lex.noun(fixed).unwrap_or(NounKind::Landmark);
            warnings.push(format!("typo \"{word}\" read as \"{fixed}\""));
            items.push((Item::Noun(fixed.to_string(), kind), j, j + 1));
            j += 1;
            continue;
        }
        items.push((Item::Unknown(word.to_string()), j, j + 1));
        j += 1;
    }
    let end = j;
    // the head: the last noun
    let mut head_pos = items
        .iter()
        .rposition(|(it, _, _)| matches!(it, Item::Noun(..)));
    // "the table top": a location after a real noun, with no "of" complement, defers to it
    if let Some(h) = head_pos
        && matches!(items[h].0, Item::Noun(_, NounKind::Location))
        && w.get(end) != Some(&"of")
        && let Some(e) = items[..h].iter().rposition(|(it, _, _)| {
            matches!(it, Item::Noun(_, NounKind::Landmark | NounKind::Region))
        })
    {
        head_pos = Some(e);
    }
    let (category, kind, head_end) = match head_pos {
        Some(h) => match &items[h].0 {
            Item::Noun(sing, kind) => (sing.clone(), *kind, items[h].2),
            _ => unreachable_np(),
        },
        None => {
            // guess an unknown noun after a determiner
            let u = items
                .iter()
                .rposition(|(it, _, _)| matches!(it, Item::Unknown(_)));
            match u {
                Some(u) if had_det && cfg.guess_unknown_nouns && items[u].2 == end => {
                    let Item::Unknown(word) = &items[u].0 else {
                        unreachable_np()
                    };
                    let sing = crate::lexicon::singular_candidates(word)
                        .into_iter()
                        .find(|s| s.len() >= 3 && word.ends_with('s') && !word.ends_with("ss"))
                        .unwrap_or_else(|| word.clone());
                    warnings.push(format!(
                        "unknown noun \"{word}\" taken as landmark \"{sing}\""
                    ));
                    (sing, NounKind::Landmark, items[u].2)
                }
                _ => {
                    return if end > start
                        && items.iter().any(|(it, _, _)| !matches!(it, Item::Skip))
                    {
                        None.or(Some(skip_np(end)))
                    } else {
                        None
                    };
                }
            }
        }
    };
    let attributes: Vec<String> = {
        let mut a: Vec<String> = Vec::new();
        for (it, _, e) in &items {
            if *e > head_end {
                break;
            }
            if let Item::Attr(x) = it
                && !a.contains(x)
            {
                a.push(x.clone());
            }
        }
        a
    };
    let first = items
        .iter()
        .find(|(it, _, _)| !matches!(it, Item::Skip))
        .map_or(content_start, |x| x.1);
    let phrase = w[first.min(head_end)..head_end].join(" ");
    let mut np = Np {
        phrase,
        category,
        attributes,
        ordinal,
        kind,
        pronoun: false,
    };
    let mut end = head_end;
    // "the end of the hallway", "the top of the stairs": the complement is the referent;
    // "the picture of the bicycle": the complement is dropped.
    if w.get(end) == Some(&"of") {
        if let Some((inner, e)) = parse_np(w, end + 1, lex, cfg, warnings) {
            if kind == NounKind::Location {
                np = inner;
            }
            end = e;
        }
    } else if kind == NounKind::Location {
        np.kind = NounKind::Location;
    }
    Some((np, end))
}

fn unreachable_np() -> ! {
    unreachable!("items[h] is a noun by construction")
}

/// A span that is not a landmark (e.g. "the blue one"): consumed, yields a location.
fn skip_np(end: usize) -> (Np, usize) {
    (
        Np {
            phrase: String::new(),
            category: String::new(),
            attributes: vec![],
            ordinal: None,
            kind: NounKind::Location,
            pronoun: false,
        },
        end,
    )
}
