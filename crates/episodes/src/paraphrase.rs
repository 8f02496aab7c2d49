//! The generator's paraphrase mode (`EpisodeGeneratorConfig::paraphrase_prob`, off by default): the
//! rendered instruction is reworded the way people write, from a lexicon of its own
//! (`data/paraphrase_lexicon.toml`) that the parser never reads, so that a split made with it is
//! not written in the parser's words.
//!
//! With probability `p = paraphrase_prob`, each of these happens independently:
//! * **everyday nouns**: per category named, one everyday name for the whole episode
//!   ("refrigerator" → "fridge"); the gold landmark keeps its category and takes the new phrase;
//! * **synonyms**: each occurrence of a template phrase becomes one of its alternatives ("turn
//!   left" → "hang a left", "walk past the" → "walk by the", "stop at the" → "come to a stop at
//!   the");
//! * **free word order**: a turn at a landmark is fronted ("turn left at the sofa" → "at the
//!   sofa, turn left");
//! * **optional articles** (probability `p / 4` per "the"): dropped ("go through door");
//! * **casual casing** (probability `p / 4` per episode): all lower case, no final full stop.
//!
//! The gold graph's waypoints, transitions, relations and categories are those of the
//! templated instruction: only words change. The draws come from the episode's own stream
//! `Stream::new(seed, id, Purpose::Other("paraphrase"))`, so the routes, landmarks and templates
//! are those of the same episode without paraphrases, and none is made when `p = 0`.

use nlslam_language::InferredGraph;
use nlslam_seed::Rng;
use rand::RngExt;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::sync::OnceLock;

/// The compiled-in paraphrase lexicon.
pub const PARAPHRASE_LEXICON_TOML: &str = include_str!("../data/paraphrase_lexicon.toml");

/// Template phrases and category names with the ways people say them.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParaphraseLexicon {
    /// Template phrase → alternatives.
    pub phrases: BTreeMap<String, Vec<String>>,
    /// Category → everyday names.
    pub nouns: BTreeMap<String, Vec<String>>,
}

impl ParaphraseLexicon {
    /// The compiled-in lexicon, parsed once.
    pub fn builtin() -> &'static ParaphraseLexicon {
        static L: OnceLock<ParaphraseLexicon> = OnceLock::new();
        L.get_or_init(|| {
            toml::from_str(PARAPHRASE_LEXICON_TOML)
                .expect("the compiled-in paraphrase lexicon is valid (unit-tested)")
        })
    }
}

fn is_word_char(c: Option<char>) -> bool {
    c.is_some_and(|c| c.is_alphanumeric() || c == '-')
}

/// Whether `key` occurs in `text` at byte `i` as whole words.
fn word_match(text: &str, i: usize, key: &str) -> bool {
    text[i..].starts_with(key)
        && !is_word_char(text[..i].chars().next_back())
        && !is_word_char(text[i + key.len()..].chars().next())
}

/// Replace whole-word occurrences of `from` by `to`.
fn replace_words(text: &str, from: &str, to: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < text.len() {
        if word_match(text, i, from) {
            out.push_str(to);
            i += from.len();
        } else {
            let c = text[i..].chars().next().unwrap_or(' ');
            out.push(c);
            i += c.len_utf8();
        }
    }
    out
}

fn pick<'a>(rng: &mut Rng, v: &'a [String]) -> &'a str {
    &v[rng.random_range(0..v.len())]
}

/// Reword `text` (and the phrases of `gold`'s landmarks) with probability `p` per change.
pub fn paraphrase(text: &str, gold: &mut InferredGraph, p: f64, rng: &mut Rng) -> String {
    let lex = ParaphraseLexicon::builtin();
    let mut t = text.to_lowercase();
    // everyday nouns, one per category per episode; longer phrases first so that "floor lamp"
    // is replaced before "lamp" could be
    let mut chosen: BTreeMap<String, Option<String>> = BTreeMap::new();
    let mut order: Vec<usize> = (0..gold.landmarks.len()).collect();
    order.sort_by_key(|&i| std::cmp::Reverse(gold.landmarks[i].phrase.len()));
    for i in order {
        let (category, phrase) = (
            gold.landmarks[i].category.clone(),
            gold.landmarks[i].phrase.clone(),
        );
        let Some(names) = lex.nouns.get(&category) else {
            continue;
        };
        let name = chosen
            .entry(category.clone())
            .or_insert_with(|| (rng.random::<f64>() < p).then(|| pick(rng, names).to_string()))
            .clone();
        let (Some(name), Some(stem)) = (name, phrase.strip_suffix(category.as_str())) else {
            continue;
        };
        let new_phrase = format!("{stem}{name}");
        t = replace_words(&t, &format!("the {phrase}"), &format!("the {new_phrase}"));
        for l in gold.landmarks.iter_mut().filter(|l| l.phrase == phrase) {
            l.phrase = new_phrase.clone();
        }
    }
    // synonyms: one left-to-right pass, longest template phrase first at each position
    let mut keys: Vec<(&String, &Vec<String>)> = lex.phrases.iter().collect();
    keys.sort_by_key(|(k, _)| std::cmp::Reverse(k.len()));
    let mut out = String::with_capacity(t.len() + 16);
    let mut i = 0;
    while i < t.len() {
        if let Some((k, alts)) = keys.iter().find(|(k, _)| word_match(&t, i, k))
            && rng.random::<f64>() < p
        {
            out.push_str(pick(rng, alts));
            i += k.len();
            continue;
        }
        let c = t[i..].chars().next().unwrap_or(' ');
        out.push(c);
        i += c.len_utf8();
    }
    // free word order: "<turn> at the X" → "at the X, <turn>", within a segment
    let mut segments: Vec<String> = Vec::new();
    for sentence in out.split(". ") {
        let parts: Vec<String> = sentence
            .split(", ")
            .map(|seg| {
                let (body, dot) = match seg.strip_suffix('.') {
                    Some(b) => (b, "."),
                    None => (seg, ""),
                };
                if let Some((turn, place)) = body.split_once(" at the ")
                    && [" left", " right", " around"]
                        .iter()
                        .any(|d| turn.ends_with(d))
                    && !place.contains(" and ")
                    && !place.contains(" then ")
                    && rng.random::<f64>() < p
                {
                    return format!("at the {place}, {turn}{dot}");
                }
                seg.to_string()
            })
            .collect();
        segments.push(parts.join(", "));
    }
    let mut t = segments.join(". ");
    // optional articles
    let mut out = String::with_capacity(t.len());
    let mut i = 0;
    while i < t.len() {
        if word_match(&t, i, "the") && t[i + 3..].starts_with(' ') && rng.random::<f64>() < p / 4.0
        {
            i += 4;
            continue;
        }
        let c = t[i..].chars().next().unwrap_or(' ');
        out.push(c);
        i += c.len_utf8();
    }
    t = out;
    // casing: sentences capitalised, or all lower case without the final stop
    if rng.random::<f64>() < p / 4.0 {
        return t.trim_end_matches('.').to_string();
    }
    t.split(". ").map(capitalise).collect::<Vec<_>>().join(". ")
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nlslam_seed::{Purpose, Stream};

    fn gold() -> InferredGraph {
        nlslam_language::parse(
            "Turn left at the gray refrigerator. Walk past the sofa, then stop at the television.",
        )
        .unwrap()
        .graph
    }

    #[test]
    fn lexicon_loads_and_differs_from_the_template_words() {
        let l = ParaphraseLexicon::builtin();
        assert!(l.phrases.len() >= 20 && l.nouns.len() >= 10);
        for (k, v) in &l.phrases {
            assert!(!v.is_empty() && v.iter().all(|a| a != k), "{k}");
        }
    }

    #[test]
    fn zero_probability_changes_nothing_but_keeps_the_text() {
        let text =
            "Turn left at the gray refrigerator. Walk past the sofa, then stop at the television.";
        let mut g = gold();
        let before = g.clone();
        let mut rng = Stream::new(1, "p", Purpose::EpisodeGen);
        assert_eq!(paraphrase(text, &mut g, 0.0, &mut rng), text);
        assert_eq!(g, before);
    }

    #[test]
    fn full_probability_rewords_and_keeps_the_graph_structure() {
        let text =
            "Turn left at the gray refrigerator. Walk past the sofa, then stop at the television.";
        let mut seen_fridge = false;
        for seed in 0..20 {
            let mut g = gold();
            let before = g.clone();
            let mut rng = Stream::new(seed, "p", Purpose::EpisodeGen);
            let out = paraphrase(text, &mut g, 1.0, &mut rng);
            assert_ne!(out.to_lowercase(), text.to_lowercase());
            assert!(
                !out.contains("refrigerator") && !out.contains("sofa"),
                "{out}"
            );
            seen_fridge |= out.contains("fridge");
            // same structure and categories; phrases follow the text
            assert_eq!(g.transitions, before.transitions);
            assert_eq!(g.relations, before.relations);
            for (a, b) in g.landmarks.iter().zip(&before.landmarks) {
                assert_eq!(a.category, b.category);
                assert!(
                    out.to_lowercase().contains(&a.phrase),
                    "{out} / {}",
                    a.phrase
                );
            }
        }
        assert!(seen_fridge);
    }
}
