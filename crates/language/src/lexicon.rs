//! The parser's noun and attribute lexicon (`data/lexicon.toml`, compiled in).
//!
//! Landmark nouns (singular, lower case, possibly multi-word), region nouns (rooms and areas),
//! location words ("end", "side"), words that never start a noun, and attribute words by class.

use serde::Deserialize;
use std::collections::{HashMap, HashSet};
use std::sync::OnceLock;

/// The compiled-in lexicon file.
pub const DEFAULT_LEXICON_TOML: &str = include_str!("../data/lexicon.toml");

/// English words one edit from a lexicon noun (`data/dictionary_words.txt`, generated from
/// Debian's `wamerican` list by `tools/dictionary_words.py`): never spelling-corrected.
pub const DICTIONARY_WORDS: &str = include_str!("../data/dictionary_words.txt");

/// Whether `word` (lower case) is a listed English word that spelling correction leaves alone.
pub fn is_dictionary_word(word: &str) -> bool {
    static WORDS: OnceLock<HashSet<&'static str>> = OnceLock::new();
    WORDS
        .get_or_init(|| {
            DICTIONARY_WORDS
                .lines()
                .map(str::trim)
                .filter(|l| !l.is_empty() && !l.starts_with('#'))
                .collect()
        })
        .contains(word)
}

/// Class of an attribute word.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum AttributeClass {
    /// Size words (`small`, `tall`).
    Size,
    /// Colour words (`blue`), including patterns (`striped`).
    Colour,
    /// Material words (`wooden`).
    Material,
    /// Shape words (`round`).
    Shape,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LexiconFile {
    landmarks: Vec<String>,
    regions: Vec<String>,
    locations: Vec<String>,
    non_nouns: Vec<String>,
    attributes: AttributesFile,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct AttributesFile {
    sizes: Vec<String>,
    colours: Vec<String>,
    materials: Vec<String>,
    shapes: Vec<String>,
}

/// What a (possibly multi-word) noun is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NounKind {
    /// A landmark category.
    Landmark,
    /// A room or area.
    Region,
    /// A location word (part of something: "end", "side").
    Location,
}

/// The lexicon, indexed for lookups (hash maps are only looked up, never iterated into output).
#[derive(Debug, Clone)]
pub struct Lexicon {
    nouns: HashMap<String, NounKind>,
    /// Landmark categories in file order.
    landmarks: Vec<String>,
    regions: Vec<String>,
    non_nouns: HashSet<String>,
    attributes: HashMap<String, AttributeClass>,
    attribute_list: Vec<(String, AttributeClass)>,
    /// Longest noun, in words.
    max_words: usize,
    /// Single-word landmark and region nouns by length, for typo correction.
    by_len: HashMap<usize, Vec<String>>,
}

/// Errors loading a lexicon.
#[derive(Debug, thiserror::Error)]
#[error("lexicon: {0}")]
pub struct LexiconError(pub String);

impl Lexicon {
    /// The compiled-in lexicon, parsed once.
    pub fn builtin() -> &'static Lexicon {
        static LEX: OnceLock<Lexicon> = OnceLock::new();
        LEX.get_or_init(|| {
            Lexicon::from_toml_str(DEFAULT_LEXICON_TOML)
                .expect("the compiled-in lexicon is valid (unit-tested)")
        })
    }

    /// Parse a lexicon file.
    pub fn from_toml_str(text: &str) -> Result<Self, LexiconError> {
        let f: LexiconFile = toml::from_str(text).map_err(|e| LexiconError(e.to_string()))?;
        let mut nouns = HashMap::new();
        // Locations first so that a word listed as both landmark and location is a landmark.
        for (list, kind) in [
            (&f.locations, NounKind::Location),
            (&f.regions, NounKind::Region),
            (&f.landmarks, NounKind::Landmark),
        ] {
            for w in list {
                let w = w.trim().to_lowercase();
                if w.is_empty() {
                    return Err(LexiconError("empty noun".into()));
                }
                nouns.insert(w, kind);
            }
        }
        let mut attributes = HashMap::new();
        let mut attribute_list = Vec::new();
        for (list, class) in [
            (&f.attributes.sizes, AttributeClass::Size),
            (&f.attributes.colours, AttributeClass::Colour),
            (&f.attributes.materials, AttributeClass::Material),
            (&f.attributes.shapes, AttributeClass::Shape),
        ] {
            for w in list {
                attributes.entry(w.clone()).or_insert(class);
                attribute_list.push((w.clone(), class));
            }
        }
        let max_words = nouns
            .keys()
            .map(|k| k.split(' ').count())
            .max()
            .unwrap_or(1);
        let mut by_len: HashMap<usize, Vec<String>> = HashMap::new();
        for w in f.landmarks.iter().chain(&f.regions) {
            if !w.contains(' ') && w.len() >= 4 {
                by_len.entry(w.len()).or_default().push(w.clone());
            }
        }
        Ok(Lexicon {
            nouns,
            landmarks: f.landmarks,
            regions: f.regions,
            non_nouns: f.non_nouns.into_iter().collect(),
            attributes,
            attribute_list,
            max_words,
            by_len,
        })
    }

    /// The kind of a noun (exact, singular form).
    pub fn noun(&self, words: &str) -> Option<NounKind> {
        self.nouns.get(words).copied()
    }

    /// Look a noun up, trying singular forms of the last word: returns (singular noun, kind).
    pub fn noun_or_plural(&self, words: &str) -> Option<(String, NounKind)> {
        if let Some(k) = self.noun(words) {
            return Some((words.to_string(), k));
        }
        let (stem, last) = match words.rsplit_once(' ') {
            Some((s, l)) => (Some(s), l),
            None => (None, words),
        };
        for s in singular_candidates(last) {
            let cand = match stem {
                Some(st) => format!("{st} {s}"),
                None => s,
            };
            if let Some(k) = self.noun(&cand) {
                return Some((cand, k));
            }
        }
        None
    }

    /// Class of an attribute word.
    pub fn attribute(&self, word: &str) -> Option<AttributeClass> {
        self.attributes.get(word).copied()
    }

    /// Whether the word never starts a noun.
    pub fn is_non_noun(&self, word: &str) -> bool {
        self.non_nouns.contains(word)
    }

    /// Landmark categories, in file order.
    pub fn landmarks(&self) -> &[String] {
        &self.landmarks
    }

    /// Region nouns, in file order.
    pub fn regions(&self) -> &[String] {
        &self.regions
    }

    /// Attribute words with their classes, in file order.
    pub fn attributes(&self) -> &[(String, AttributeClass)] {
        &self.attribute_list
    }

    /// Longest noun in words.
    pub fn max_words(&self) -> usize {
        self.max_words
    }

    /// The unique single-word landmark or region noun at Damerau-Levenshtein distance 1 from a
    /// word of at least 5 letters, if there is exactly one and the word is not an English word
    /// ([`is_dictionary_word`]: "garbage" stays "garbage", never "garage").
    pub fn correct_typo(&self, word: &str) -> Option<&str> {
        let n = word.len();
        if n < 5 || !word.is_ascii() || is_dictionary_word(word) {
            return None;
        }
        let mut found: Option<&str> = None;
        for len in [n - 1, n, n + 1] {
            for cand in self.by_len.get(&len).into_iter().flatten() {
                if edit_distance_is_one(word.as_bytes(), cand.as_bytes()) {
                    if found.is_some_and(|f| f != cand) {
                        return None;
                    }
                    found = Some(cand);
                }
            }
        }
        found
    }
}

/// Singular candidates of an English plural, most likely first (may be empty).
pub fn singular_candidates(word: &str) -> Vec<String> {
    let mut out = Vec::new();
    let irregular = [
        ("shelves", "shelf"),
        ("knives", "knife"),
        ("leaves", "leaf"),
        ("people", "person"),
        ("children", "child"),
        ("feet", "foot"),
    ];
    if let Some((_, s)) = irregular.iter().find(|(p, _)| *p == word) {
        out.push(s.to_string());
    }
    if let Some(s) = word.strip_suffix("ies") {
        out.push(format!("{s}y"));
    }
    if let Some(s) = word.strip_suffix("ves") {
        out.push(format!("{s}f"));
        out.push(format!("{s}fe"));
    }
    if let Some(s) = word.strip_suffix("es") {
        out.push(s.to_string());
    }
    if let Some(s) = word.strip_suffix('s')
        && !s.ends_with('s')
        && !s.is_empty()
    {
        out.push(s.to_string());
    }
    out
}

/// Whether two byte strings are at Damerau-Levenshtein distance exactly 1 (one insertion,
/// deletion, substitution or adjacent transposition).
pub fn edit_distance_is_one(a: &[u8], b: &[u8]) -> bool {
    if a == b {
        return false;
    }
    let (la, lb) = (a.len(), b.len());
    if la.abs_diff(lb) > 1 {
        return false;
    }
    let p = a.iter().zip(b).take_while(|(x, y)| x == y).count();
    if la == lb {
        // substitution or transposition
        if a[p + 1..] == b[p + 1..] {
            return true;
        }
        p + 1 < la && a[p] == b[p + 1] && a[p + 1] == b[p] && a[p + 2..] == b[p + 2..]
    } else if la > lb {
        a[p + 1..] == b[p..]
    } else {
        a[p..] == b[p + 1..]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_lexicon_loads() {
        let l = Lexicon::builtin();
        assert_eq!(l.noun("coffee table"), Some(NounKind::Landmark));
        assert_eq!(l.noun("kitchen"), Some(NounKind::Region));
        assert_eq!(l.noun("end"), Some(NounKind::Location));
        assert_eq!(l.noun_or_plural("shelves").unwrap().0, "shelf");
        assert_eq!(l.noun_or_plural("coffee tables").unwrap().0, "coffee table");
        assert_eq!(l.noun_or_plural("benches").unwrap().0, "bench");
        assert_eq!(l.noun_or_plural("stairs").unwrap().0, "stairs");
        assert_eq!(l.attribute("wooden"), Some(AttributeClass::Material));
        assert!(l.max_words() >= 3);
    }

    #[test]
    fn typo_correction() {
        let l = Lexicon::builtin();
        assert_eq!(l.correct_typo("fireplce"), Some("fireplace"));
        assert_eq!(l.correct_typo("hallwya"), Some("hallway"));
        assert_eq!(l.correct_typo("sofaa"), Some("sofa"));
        assert_eq!(l.correct_typo("xyzzyq"), None);
        assert!(edit_distance_is_one(b"chiar", b"chair"));
        assert!(!edit_distance_is_one(b"chair", b"chair"));
        assert!(!edit_distance_is_one(b"cat", b"dog"));
    }
}
