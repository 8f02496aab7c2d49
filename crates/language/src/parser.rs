//! The offline rule-based instruction parser: text → [`InferredGraph`].
//!
//! Deterministic, no network, no allocation-heavy machinery: a tokenizer, a clause splitter
//! and a small interpreter over a closed list of verbs, prepositions and direction words, with
//! the noun and attribute lexicon of [`crate::lexicon`].
//!
//! # Pipeline
//! 1. **Tokens**: lower case; `. ; ! ? :` and line breaks end a sentence, `,` ends a segment;
//!    other punctuation is a space; apostrophes are dropped (`you're` → `youre`).
//! 2. **Clauses**: segments split at `then`, at `and` when a verb, direction or subordinator
//!    follows, and before the subordinators `until`, `till`, `once`, `when`, `after`, `before`,
//!    `as soon as`, `as you`; a subordinate clause ends where a second verb starts
//!    ("when you reach the door turn left"). A verbless segment ("…, the table and the lamp") is
//!    merged into the previous one. "Turn left when you reach the door." is reordered so the
//!    condition comes first.
//! 3. **Mentions**: noun phrases (determiners, ordinals, attributes, compound nouns, longest
//!    lexicon match, plurals singularised, typos at edit distance 1 corrected, unknown nouns after
//!    a determiner guessed) with the preposition that introduced them and a side ("on your left").
//!    Location heads take their `of` complement ("the end of the hallway", "the top of the stairs").
//! 4. **Graph**: each motion or turn clause adds a waypoint and a transition; landmarks become
//!    relations of that waypoint. `until …` and `when you reach …` attach to the last motion
//!    waypoint if it has no relation yet; `stop at X` attaches to the last waypoint the same way or
//!    adds a `go_to` waypoint; "turn right at the sofa" is a waypoint at the sofa, then the turn.

use crate::embeddings::TextEmbeddings;
use crate::grounding::{Grounding, GroundingConfig, default_labels, effective_labels, ground};
use crate::lexicon::{Lexicon, NounKind};
use crate::spec::{ActionKind, InferredGraph, LandmarkSpec, Relation, RelationKind, Transition};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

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

/// The parser's result: the graph and what it could not read cleanly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParseOutput {
    /// The language-inferred graph (valid by construction; checked in debug builds).
    pub graph: InferredGraph,
    /// Human-readable warnings (typos corrected, nouns guessed, no landmark, ...), in text order.
    pub warnings: Vec<String>,
}

/// Instructions the parser refuses.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParseError {
    /// No word at all (empty, white space or punctuation only).
    #[error("empty instruction: no words")]
    Empty,
    /// Longer than [`ParserConfig::max_input_bytes`].
    #[error(
        "instruction is {bytes} bytes, longer than the limit of {limit} (parser.max_input_bytes)"
    )]
    TooLong {
        /// Its length, bytes.
        bytes: usize,
        /// The limit, bytes.
        limit: usize,
    },
}

/// Parse an instruction with the default [`ParserConfig`], grounding nouns to the compiled-in
/// world vocabulary with the compiled-in phrase table ([`Parser::default`]).
///
/// ```
/// # use nlslam_language::{parse, ActionKind, RelationKind};
/// let out = parse("Go forward to the piano. Turn right. Stop at the table.").unwrap();
/// let g = &out.graph;
/// assert_eq!(g.waypoints, ["w0", "w1", "w2", "w3"]);
/// assert_eq!(g.landmarks[0].category, "piano");
/// assert_eq!(g.transitions[1].action, ActionKind::TurnRight);
/// assert_eq!(g.relations[1].relation, RelationKind::At);
/// ```
pub fn parse(text: &str) -> Result<ParseOutput, ParseError> {
    parse_with(text, &ParserConfig::default())
}

/// Parse an instruction with explicit settings (grounding as [`parse`] does).
pub fn parse_with(text: &str, config: &ParserConfig) -> Result<ParseOutput, ParseError> {
    parse_grounded(text, config, default_labels(), TextEmbeddings::builtin())
}

/// The rule parser as a run uses it: its settings, the detector's label set the landmark nouns
/// are grounded to, and the run's sentence encoder (the same vectors association compares).
/// Built once per run; [`Parser::parse`] is deterministic and thread-safe.
#[derive(Debug, Clone)]
pub struct Parser {
    config: ParserConfig,
    labels: Vec<String>,
    embeddings: Arc<TextEmbeddings>,
}

impl Default for Parser {
    /// The default settings, the compiled-in world vocabulary and the compiled-in table: what
    /// [`parse`] does.
    fn default() -> Self {
        Parser::new(
            ParserConfig::default(),
            default_labels().to_vec(),
            TextEmbeddings::builtin_shared(),
        )
    }
}

impl Parser {
    /// A parser with `config`, grounding nouns to `detector_labels` (unless
    /// `config.grounding.labels` names its own list) by the vectors of `embeddings`.
    pub fn new(
        config: ParserConfig,
        detector_labels: Vec<String>,
        embeddings: Arc<TextEmbeddings>,
    ) -> Self {
        let labels = effective_labels(&config.grounding, &detector_labels).to_vec();
        Parser {
            config,
            labels,
            embeddings,
        }
    }

    /// Its settings.
    pub fn config(&self) -> &ParserConfig {
        &self.config
    }

    /// The labels landmark nouns are grounded to.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// The vectors grounding compares.
    pub fn embeddings(&self) -> &TextEmbeddings {
        &self.embeddings
    }

    /// Parse `text`.
    pub fn parse(&self, text: &str) -> Result<ParseOutput, ParseError> {
        parse_grounded(text, &self.config, &self.labels, &self.embeddings)
    }
}

/// Parse with explicit settings, grounding landmark nouns to `labels` by the vectors of `emb`
/// (`config.grounding.labels`, when not empty, replaces `labels`).
pub fn parse_grounded(
    text: &str,
    config: &ParserConfig,
    labels: &[String],
    emb: &TextEmbeddings,
) -> Result<ParseOutput, ParseError> {
    let labels = effective_labels(&config.grounding, labels);
    if text.len() > config.max_input_bytes {
        return Err(ParseError::TooLong {
            bytes: text.len(),
            limit: config.max_input_bytes,
        });
    }
    let sentences = tokenize(text);
    if sentences.iter().all(|s| s.iter().all(|seg| seg.is_empty())) {
        return Err(ParseError::Empty);
    }
    let lex = Lexicon::builtin();
    let mut b = Builder::new(config, labels, emb);
    for sentence in &sentences {
        let mut clauses = split_sentence(sentence);
        for c in &mut clauses {
            // "then" / "first" / "and" ... before the step itself
            let start = c
                .words
                .iter()
                .take_while(|w| {
                    matches!(
                        w.as_str(),
                        "then" | "first" | "next" | "now" | "finally" | "lastly" | "and" | "please"
                    )
                })
                .count();
            crate::phrases::PhraseTable::builtin().rewrite_clause_start(&mut c.words, start);
        }
        let mut analysed: Vec<Clause> = clauses
            .iter()
            .map(|c| analyse(c, lex, config, &mut b.warnings))
            .collect();
        reorder_conditions(&mut analysed);
        for c in &analysed {
            b.clause(c);
        }
    }
    Ok(b.finish())
}

// ---------------------------------------------------------------------------------------------
// Word lists (closed classes; nouns and attributes are in data/lexicon.toml).

const DETERMINERS: &[&str] = &[
    "the", "a", "an", "your", "this", "that", "these", "those", "another", "some", "each", "any",
    "its", "their", "one", "two", "three", "four", "five", "six", "several", "both", "all", "my",
    "our",
];
const ORDINALS: &[(&str, u32)] = &[
    ("first", 1),
    ("1st", 1),
    ("second", 2),
    ("2nd", 2),
    ("third", 3),
    ("3rd", 3),
    ("fourth", 4),
    ("4th", 4),
    ("fifth", 5),
    ("5th", 5),
    ("sixth", 6),
    ("6th", 6),
    ("seventh", 7),
    ("7th", 7),
    ("eighth", 8),
    ("8th", 8),
    ("ninth", 9),
    ("9th", 9),
    ("tenth", 10),
    ("10th", 10),
];
const PRONOUNS: &[&str] = &["it", "them"];
const SUBORDINATORS: &[&str] = &[
    "until", "till", "til", "untill", "once", "when", "whenever", "after", "before", "upon",
];

/// Verb classes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Verb {
    Motion,
    Turn,
    Stop,
    Pass,
    Enter,
    Exit,
    See,
    Reach,
    /// A task verb of REVERIE-style goals ("clean the table"): the robot stops at the object.
    Task,
}

fn verb_class(w: &str) -> Option<Verb> {
    use Verb::*;
    Some(match w {
        "go" | "goes" | "going" | "went" | "walk" | "walks" | "walking" | "walked" | "move"
        | "moving" | "head" | "heading" | "proceed" | "proceeds" | "proceeding" | "continue"
        | "continues" | "continuing" | "keep" | "keeping" | "travel" | "traveling"
        | "travelling" | "come" | "coming" | "follow" | "following" | "navigate" | "get"
        | "getting" | "cross" | "crossing" | "climb" | "climbing" | "descend" | "descending"
        | "ascend" | "take" | "taking" | "use" | "using" | "run" | "make" | "hang" | "exiting_"
        | "advance" | "drive" | "roll" | "wander" => Motion,
        "turn" | "turns" | "turning" | "bear" | "veer" | "veering" | "swing" | "curve"
        | "rotate" | "spin" | "pivot" => Turn,
        "stop" | "stops" | "stopping" | "wait" | "waiting" | "stand" | "standing" | "halt"
        | "remain" | "stay" | "finish" | "pause" | "park" => Stop,
        "pass" | "passes" | "passing" | "passed" => Pass,
        "enter" | "entering" | "entered" => Enter,
        "exit" | "exits" | "exiting" | "exited" | "leave" | "leaving" => Exit,
        "see" | "seeing" | "find" | "notice" | "spot" | "look" | "face" | "view" => See,
        "reach" | "reaching" | "reached" | "arrive" | "arriving" | "approach" | "approaching"
        | "hit" => Reach,
        "clean" | "wipe" | "pick" | "bring" | "grab" | "dust" | "pull" | "push" | "fix"
        | "check" | "sit" | "remove" | "replace" | "open" | "close" | "water" | "wash"
        | "polish" | "adjust" | "put" | "flip" | "fluff" | "tidy" | "lift" | "fetch"
        | "straighten" | "rearrange" | "vacuum" | "sweep" | "mop" | "unplug" | "plug"
        | "switch" | "empty" | "set" | "place" | "hang_" | "collect" | "retrieve" | "organize"
        | "fold" | "make_" | "inspect" | "examine" | "scrub" | "lay" | "shut" | "flush" => Task,
        _ => return None,
    })
}

/// Prepositions (multi-word first, matched longest first).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Prep {
    Direct,
    To,
    Towards,
    At,
    Near,
    Past,
    Through,
    Into,
    OutOf,
    InFrontOf,
    Behind,
    Between,
    With,
    Along,
    UpDown,
    Across,
    Around,
    On,
    Facing,
    Beyond,
}

const PREPS: &[(&[&str], Prep)] = &[
    (&["all", "the", "way", "to"], Prep::To),
    (&["in", "front", "of"], Prep::InFrontOf),
    (&["on", "top", "of"], Prep::On),
    (&["in", "between"], Prep::Between),
    (&["across", "from"], Prep::Near),
    (&["next", "to"], Prep::Near),
    (&["close", "to"], Prep::Near),
    (&["closest", "to"], Prep::Near),
    (&["nearest", "to"], Prep::Near),
    (&["right", "by"], Prep::Near),
    (&["right", "next", "to"], Prep::Near),
    (&["out", "of"], Prep::OutOf),
    (&["out", "from"], Prep::OutOf),
    (&["up", "to"], Prep::To),
    (&["over", "to"], Prep::To),
    (&["down", "to"], Prep::To),
    (&["in", "to"], Prep::Into),
    (&["away", "from"], Prep::Beyond),
    (&["to", "the", "left", "of"], Prep::Near),
    (&["to", "the", "right", "of"], Prep::Near),
    (&["left", "of"], Prep::Near),
    (&["right", "of"], Prep::Near),
    (&["to"], Prep::To),
    (&["towards"], Prep::Towards),
    (&["toward"], Prep::Towards),
    (&["at"], Prep::At),
    (&["by"], Prep::Near),
    (&["near"], Prep::Near),
    (&["beside"], Prep::Near),
    (&["besides"], Prep::Near),
    (&["alongside"], Prep::Near),
    (&["opposite"], Prep::Near),
    (&["against"], Prep::Near),
    (&["under"], Prep::Near),
    (&["underneath"], Prep::Near),
    (&["beneath"], Prep::Near),
    (&["over"], Prep::Near),
    (&["above"], Prep::Near),
    (&["below"], Prep::Near),
    (&["past"], Prep::Past),
    (&["through"], Prep::Through),
    (&["thru"], Prep::Through),
    (&["via"], Prep::Through),
    (&["into"], Prep::Into),
    (&["inside"], Prep::Into),
    (&["in"], Prep::Into),
    (&["onto"], Prep::On),
    (&["on"], Prep::On),
    (&["behind"], Prep::Behind),
    (&["between"], Prep::Between),
    (&["with"], Prep::With),
    (&["along"], Prep::Along),
    (&["up"], Prep::UpDown),
    (&["down"], Prep::UpDown),
    (&["across"], Prep::Across),
    (&["around"], Prep::Around),
    (&["facing"], Prep::Facing),
    (&["beyond"], Prep::Beyond),
    (&["from"], Prep::Beyond),
    (&["of"], Prep::Near),
    (&["out"], Prep::OutOf),
];

/// Side of the robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

fn side_word(w: &str) -> Option<Side> {
    match w {
        "left" | "lefthand" | "left-hand" | "leftmost" => Some(Side::Left),
        "right" | "righthand" | "right-hand" | "rightmost" => Some(Side::Right),
        _ => None,
    }
}

/// Words that are never part of a noun phrase.
fn is_function_word(w: &str) -> bool {
    matches!(
        w,
        "and"
            | "or"
            | "then"
            | "but"
            | "so"
            | "you"
            | "youre"
            | "youll"
            | "youve"
            | "will"
            | "would"
            | "should"
            | "can"
            | "could"
            | "must"
            | "be"
            | "is"
            | "are"
            | "was"
            | "were"
            | "been"
            | "being"
            | "am"
            | "there"
            | "theres"
            | "here"
            | "which"
            | "who"
            | "where"
            | "whose"
            | "what"
            | "if"
            | "as"
            | "soon"
            | "just"
            | "slightly"
            | "slight"
            | "sharp"
            | "hard"
            | "immediately"
            | "directly"
            | "again"
            | "back"
            | "straight"
            | "forward"
            | "forwards"
            | "ahead"
            | "onward"
            | "onwards"
            | "left"
            | "right"
            | "around"
            | "not"
            | "dont"
            | "do"
            | "does"
            | "very"
            | "about"
            | "approximately"
            | "almost"
            | "also"
            | "now"
            | "please"
            | "carefully"
            | "quickly"
            | "slowly"
            | "away"
            | "up"
            | "down"
            | "out"
            | "off"
            | "over"
            | "it"
            | "them"
            | "they"
            | "we"
            | "i"
            | "me"
            | "us"
            | "he"
            | "she"
            | "has"
            | "have"
            | "had"
            | "until"
            | "till"
            | "once"
            | "when"
            | "after"
            | "before"
            | "to"
            | "at"
            | "by"
            | "in"
            | "on"
            | "of"
            | "into"
            | "with"
            | "from"
            | "for"
            | "past"
            | "through"
            | "near"
            | "between"
            | "behind"
            | "towards"
            | "toward"
            | "along"
            | "across"
            | "upon"
            | "facing"
            | "beside"
            | "way"
            | "yourself"
            | "located"
            | "situated"
            | "leading"
            | "leads"
            | "lead"
            | "via"
            | "like"
            | "than"
            | "too"
            | "until_"
            | "within"
            | "without"
            | "under"
            | "above"
            | "below"
            | "beyond"
            | "inside"
            | "outside"
            | "opposite"
            | "against"
            | "thru"
            | "til"
            | "untill"
            | "whenever"
            | "while"
            | "because"
            | "since"
            | "though"
            | "although"
            | "where_"
            | "ll"
            | "re"
            | "ve"
            | "s"
            | "d"
            | "t"
            | "m"
            | "x"
            | "its"
    ) || verb_class(w).is_some()
}

fn is_door_like(category: &str) -> bool {
    matches!(
        category,
        "door"
            | "doorway"
            | "double door"
            | "archway"
            | "arch"
            | "opening"
            | "entrance"
            | "gate"
            | "threshold"
            | "door way"
            | "entry"
    ) || category.ends_with(" door")
        || category.ends_with(" doors")
}

// ---------------------------------------------------------------------------------------------
// Tokens and clauses.

/// Sentences → segments (split at commas) → words.
fn tokenize(text: &str) -> Vec<Vec<Vec<String>>> {
    let mut sentences: Vec<Vec<Vec<String>>> = vec![vec![vec![]]];
    let mut word = String::new();
    let flush = |word: &mut String, sentences: &mut Vec<Vec<Vec<String>>>| {
        if !word.is_empty() {
            let w = std::mem::take(word);
            let seg = sentences.last_mut().and_then(|s| s.last_mut());
            if let Some(seg) = seg {
                // split hyphenated words unless the whole is meaningful
                if w.contains('-')
                    && !matches!(
                        w.as_str(),
                        "u-turn" | "l-shaped" | "u-shaped" | "left-hand" | "right-hand"
                    )
                {
                    seg.extend(w.split('-').filter(|p| !p.is_empty()).map(str::to_string));
                } else {
                    seg.push(w);
                }
            }
        }
    };
    for c in text.chars() {
        match c {
            '.' | ';' | '!' | '?' | ':' | '\n' | '\r' => {
                flush(&mut word, &mut sentences);
                sentences.push(vec![vec![]]);
            }
            ',' => {
                flush(&mut word, &mut sentences);
                if let Some(s) = sentences.last_mut() {
                    s.push(vec![]);
                }
            }
            '\'' | '\u{2019}' | '\u{2018}' | '`' => {}
            // letters without a lower-case form (e.g. mathematical capitals) are dropped
            c if c.is_alphanumeric() || c == '-' => {
                word.extend(c.to_lowercase().filter(|l| !l.is_uppercase()))
            }
            _ => flush(&mut word, &mut sentences),
        }
    }
    flush(&mut word, &mut sentences);
    sentences
}

/// A raw clause: its words and whether it starts with a subordinator.
#[derive(Debug, Clone)]
struct RawClause {
    words: Vec<String>,
}

fn starts_clause(w: &str, next: Option<&str>) -> bool {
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

fn split_sentence(segments: &[Vec<String>]) -> Vec<RawClause> {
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

// ---------------------------------------------------------------------------------------------
// Clause analysis.

/// A noun phrase that names a landmark or region.
#[derive(Debug, Clone, PartialEq)]
struct Np {
    phrase: String,
    category: String,
    attributes: Vec<String>,
    ordinal: Option<u32>,
    kind: NounKind,
    /// "it" / "them": the most recent landmark.
    pronoun: bool,
}

#[derive(Debug, Clone, PartialEq)]
struct Mention {
    prep: Prep,
    np: Np,
    other: Option<Np>,
    side: Option<Side>,
    /// "with X behind you" / "with your back to X".
    behind: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sub {
    None,
    Until,
    When,
    After,
    Before,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Turn {
    Left,
    Right,
    Around,
}

#[derive(Debug, Clone)]
struct Clause {
    sub: Sub,
    verb: Option<Verb>,
    /// Verb of a subordinate clause ("until you *see*").
    turn: Option<Turn>,
    forward: bool,
    back: bool,
    mentions: Vec<Mention>,
    /// Ends its sentence (for reordering).
    last_in_sentence: bool,
}

fn analyse(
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

/// "the left door": a side word inside the noun phrase span.
fn np_side(w: &[&str], start: usize, end: usize) -> Option<Option<Side>> {
    Some(w[start..end].iter().find_map(|x| side_word(x)))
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

fn match_prep(w: &[&str]) -> Option<(usize, Prep)> {
    for (words, p) in PREPS {
        if w.len() >= words.len() && w.iter().zip(words.iter()).all(|(a, b)| a == b) {
            // "left of" / "right of" must not swallow "to the left of" handled above
            return Some((words.len(), *p));
        }
    }
    None
}

/// Parse a noun phrase at `start`; returns the phrase and the index after it.
fn parse_np(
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

/// Move a condition clause that ends a sentence before the main clause it follows:
/// "turn left when you reach the door." → "when you reach the door, turn left".
fn reorder_conditions(clauses: &mut [Clause]) {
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

// ---------------------------------------------------------------------------------------------
// Graph building.

struct Builder<'a> {
    cfg: &'a ParserConfig,
    labels: &'a [String],
    emb: &'a TextEmbeddings,
    graph: InferredGraph,
    warnings: Vec<String>,
    last_landmark: Option<String>,
}

impl<'a> Builder<'a> {
    fn new(cfg: &'a ParserConfig, labels: &'a [String], emb: &'a TextEmbeddings) -> Self {
        Self {
            cfg,
            labels,
            emb,
            graph: InferredGraph {
                waypoints: vec!["w0".into()],
                ..Default::default()
            },
            warnings: Vec::new(),
            last_landmark: None,
        }
    }

    fn last_wp(&self) -> String {
        self.graph
            .waypoints
            .last()
            .cloned()
            .unwrap_or_else(|| "w0".into())
    }

    fn new_waypoint(&mut self, action: ActionKind) -> String {
        let from = self.last_wp();
        let id = format!("w{}", self.graph.waypoints.len());
        self.graph.waypoints.push(id.clone());
        self.graph.transitions.push(Transition {
            from,
            to: id.clone(),
            action,
        });
        id
    }

    fn incoming(&self, wp: &str) -> Option<ActionKind> {
        self.graph
            .transitions
            .iter()
            .find(|t| t.to == wp)
            .map(|t| t.action)
    }

    fn has_relations(&self, wp: &str) -> bool {
        self.graph.relations.iter().any(|r| r.waypoint == wp)
    }

    /// The last waypoint, if a condition or stop may attach to it: not the start, not reached
    /// by a turn, and with no relation yet.
    fn attach_target(&self) -> Option<String> {
        let wp = self.last_wp();
        if wp == "w0"
            || self.incoming(&wp).is_some_and(ActionKind::is_turn)
            || self.has_relations(&wp)
        {
            return None;
        }
        Some(wp)
    }

    fn is_landmark(&self, np: &Np) -> bool {
        np.pronoun && self.last_landmark.is_some()
            || !np.pronoun
                && !np.category.is_empty()
                && (np.kind == NounKind::Landmark
                    || np.kind == NounKind::Region && self.cfg.regions_as_landmarks)
    }

    fn landmark_id(&mut self, np: &Np) -> Option<String> {
        if np.pronoun {
            return self.last_landmark.clone();
        }
        if !self.is_landmark(np) {
            return None;
        }
        // Reuse the most recent landmark with the same phrase and ordinal when it is already
        // related to the current waypoint ("walk to the table and stop at the table"); otherwise
        // a repeated phrase is a new landmark ("with the painting on your left, walk to the painting").
        if let Some(last) = &self.last_landmark {
            let wp = self.last_wp();
            if let Some(l) = self.graph.landmark(last) {
                let related = self.graph.relations_of(&wp).any(|r| r.landmark == *last);
                if related && l.phrase == np.phrase && l.ordinal == np.ordinal {
                    return Some(last.clone());
                }
            }
        }
        let id = format!("l{}", self.graph.landmarks.len());
        let category = self.ground(&np.category);
        self.graph.landmarks.push(LandmarkSpec {
            id: id.clone(),
            phrase: np.phrase.clone(),
            category,
            attributes: np.attributes.clone(),
            ordinal: np.ordinal,
        });
        self.last_landmark = Some(id.clone());
        Some(id)
    }

    /// The detector label a landmark noun stands for (or the noun), with a warning saying how.
    fn ground(&mut self, noun: &str) -> String {
        if !self.cfg.grounding.enabled {
            return noun.to_string();
        }
        let g = ground(noun, &self.cfg.grounding, self.labels, self.emb);
        match &g {
            Grounding::Label | Grounding::Written { .. } => {}
            Grounding::Nearest {
                label,
                similarity,
                margin,
                via_head,
            } => self.warnings.push(format!(
                "\"{noun}\" grounded to \"{label}\" (cosine {similarity:.2}, lead {margin:.2}{})",
                if *via_head { ", by its head word" } else { "" }
            )),
            Grounding::SameHead { label } => self.warnings.push(format!(
                "\"{noun}\" grounded to \"{label}\" (the only label with its head word)"
            )),
            Grounding::Kept { nearest } => self.warnings.push(match nearest {
                Some((l, s, m)) => format!(
                    "\"{noun}\" not grounded: nearest label \"{l}\" (cosine {s:.2}, lead {m:.2}) below the threshold"
                ),
                None => format!("\"{noun}\" not grounded: no encoder vector"),
            }),
        }
        g.category(noun).to_string()
    }

    fn relate(&mut self, wp: &str, m: &Mention, relation: RelationKind) {
        let Some(l) = self.landmark_id(&m.np) else {
            return;
        };
        let (relation, other) = if relation == RelationKind::Between {
            match m.other.as_ref().and_then(|o| self.landmark_id(o)) {
                Some(o) if o != l => (RelationKind::Between, Some(o)),
                _ => (RelationKind::Near, None),
            }
        } else {
            (relation, None)
        };
        self.last_landmark = Some(l.clone());
        let r = Relation {
            waypoint: wp.to_string(),
            landmark: l,
            relation,
            other,
        };
        if !self.graph.relations.contains(&r) {
            self.graph.relations.push(r);
        }
    }

    fn landmark_mentions<'c>(&self, c: &'c Clause) -> Vec<&'c Mention> {
        c.mentions
            .iter()
            .filter(|m| self.is_landmark(&m.np))
            .collect()
    }

    fn clause(&mut self, c: &Clause) {
        match c.sub {
            Sub::None => self.main_clause(c),
            Sub::Until => {
                let lms = self.landmark_mentions(c);
                if lms.is_empty() {
                    return;
                }
                let wp = self
                    .attach_target()
                    .unwrap_or_else(|| self.new_waypoint(ActionKind::Forward));
                for m in lms {
                    let rel = relation_for(m, default_relation(c.verb));
                    self.relate(&wp, m, rel);
                }
            }
            Sub::When | Sub::After | Sub::Before => {
                let lms = self.landmark_mentions(c);
                if lms.is_empty() {
                    // "once you enter the kitchen": an entry with no object
                    if matches!(c.verb, Some(Verb::Enter) | Some(Verb::Exit)) {
                        self.new_waypoint(ActionKind::GoThrough);
                    }
                    return;
                }
                let (action, default) = match (c.sub, c.verb) {
                    (Sub::After, Some(Verb::Reach)) => (ActionKind::GoTo, RelationKind::At),
                    (Sub::After, _) | (_, Some(Verb::Pass)) => {
                        (ActionKind::Pass, RelationKind::Past)
                    }
                    (Sub::Before, _) => (ActionKind::Forward, RelationKind::InFrontOf),
                    (_, Some(Verb::See)) => (ActionKind::Forward, RelationKind::InFrontOf),
                    (_, Some(Verb::Enter) | Some(Verb::Exit)) => {
                        (ActionKind::GoThrough, RelationKind::At)
                    }
                    _ => (ActionKind::GoTo, RelationKind::At),
                };
                let wp = self
                    .attach_target()
                    .unwrap_or_else(|| self.new_waypoint(action));
                for m in lms {
                    let rel = relation_for(m, default);
                    self.relate(&wp, m, rel);
                }
            }
        }
    }

    fn main_clause(&mut self, c: &Clause) {
        let lms = self.landmark_mentions(c);
        let verb = c.verb;
        match verb {
            Some(Verb::Stop) | Some(Verb::Task) => {
                if lms.is_empty() {
                    return;
                }
                let wp = self
                    .stop_target(&lms)
                    .unwrap_or_else(|| self.new_waypoint(ActionKind::GoTo));
                for m in lms {
                    self.relate(&wp, m, relation_for(m, RelationKind::At));
                }
            }
            // "With the fireplace behind you, …", "Facing the TV, …", "the mirror will be on your
            // right": a description of where the robot already is
            None if !c.mentions.is_empty()
                && c.turn.is_none()
                && !c.forward
                && c.mentions.iter().all(|m| {
                    matches!(m.prep, Prep::With | Prep::Facing) || m.side.is_some() || m.behind
                }) =>
            {
                let wp = self.last_wp();
                for m in lms {
                    self.relate(&wp, m, relation_for(m, RelationKind::Near));
                }
            }
            Some(Verb::See) => {
                let wp = self.last_wp();
                for m in lms {
                    self.relate(&wp, m, relation_for(m, RelationKind::InFrontOf));
                }
            }
            Some(Verb::Turn) | None if c.turn.is_some() => self.turn_clause(c, &lms),
            None if lms.is_empty() => {
                if c.forward {
                    self.new_waypoint(ActionKind::Forward);
                }
                // any other verbless, landmark-less clause ("to the end of the hall") adds nothing
            }
            _ => {
                if c.turn.is_some() && c.verb != Some(Verb::Pass) {
                    self.turn_only(c);
                }
                if c.back && self.incoming(&self.last_wp()) != Some(ActionKind::TurnAround) {
                    self.new_waypoint(ActionKind::TurnAround);
                }
                self.motion(c, &lms);
            }
        }
    }

    fn stop_target(&self, lms: &[&Mention]) -> Option<String> {
        let wp = self.last_wp();
        if wp == "w0" || self.incoming(&wp).is_some_and(ActionKind::is_turn) {
            return None;
        }
        if !self.has_relations(&wp) {
            return Some(wp);
        }
        // attach to a waypoint already related to the same landmark ("… to the table, and stop at it")
        let same = lms.iter().any(|m| {
            m.np.pronoun
                || self.graph.relations_of(&wp).any(|r| {
                    self.graph
                        .landmark(&r.landmark)
                        .is_some_and(|l| l.phrase == m.np.phrase && l.ordinal == m.np.ordinal)
                })
        });
        same.then_some(wp)
    }

    fn turn_only(&mut self, c: &Clause) -> String {
        let action = match c.turn {
            Some(Turn::Left) => ActionKind::TurnLeft,
            Some(Turn::Right) => ActionKind::TurnRight,
            _ => ActionKind::TurnAround,
        };
        self.new_waypoint(action)
    }

    fn turn_clause(&mut self, c: &Clause, lms: &[&Mention]) {
        // before the turn: "turn right at the sofa", "turn left at the bed between the lamp and
        // the desk" (a `between` after an anchor describes the same place)
        let anchored = lms
            .iter()
            .any(|m| matches!(m.prep, Prep::At | Prep::Near | Prep::On));
        let pre: Vec<&Mention> = lms
            .iter()
            .copied()
            .filter(|m| {
                matches!(m.prep, Prep::At | Prep::Near | Prep::On)
                    || anchored && m.prep == Prep::Between
            })
            .collect();
        if !pre.is_empty() {
            let wp = self
                .attach_target()
                .unwrap_or_else(|| self.new_waypoint(ActionKind::Forward));
            for m in &pre {
                let rel = match m.prep {
                    Prep::At => RelationKind::At,
                    Prep::Between => RelationKind::Between,
                    _ => RelationKind::Near,
                };
                self.relate(&wp, m, rel);
            }
        }
        let turn_wp = self.turn_only(c);
        // facing after the turn: "turn left towards the window", "with the sofa on your left"
        for m in lms.iter().filter(|m| {
            matches!(
                m.prep,
                Prep::Towards
                    | Prep::Facing
                    | Prep::To
                    | Prep::With
                    | Prep::InFrontOf
                    | Prep::Direct
            )
        }) {
            let rel = match (m.prep, m.side) {
                (_, Some(Side::Left)) => RelationKind::LeftOf,
                (_, Some(Side::Right)) => RelationKind::RightOf,
                (Prep::With, None) => RelationKind::Near,
                _ => RelationKind::InFrontOf,
            };
            self.relate(&turn_wp, m, rel);
        }
        // after the turn: through a door, past a sofa, down the hall, into a room
        let post: Vec<&Mention> = c
            .mentions
            .iter()
            .filter(|m| {
                matches!(
                    m.prep,
                    Prep::Through
                        | Prep::Into
                        | Prep::OutOf
                        | Prep::Past
                        | Prep::Around
                        | Prep::UpDown
                        | Prep::Along
                        | Prep::Across
                        | Prep::Beyond
                ) || m.prep == Prep::Between && !anchored
            })
            .collect();
        if let Some(first) = post.first() {
            let action = match first.prep {
                Prep::Through | Prep::Into | Prep::OutOf => ActionKind::GoThrough,
                Prep::Past | Prep::Around => ActionKind::Pass,
                _ => ActionKind::Forward,
            };
            let wp = self.new_waypoint(action);
            for m in post {
                if self.is_landmark(&m.np) {
                    self.relate(&wp, m, relation_for(m, RelationKind::At));
                }
            }
        } else if c.forward {
            self.new_waypoint(ActionKind::Forward);
        }
    }

    fn motion(&mut self, c: &Clause, lms: &[&Mention]) {
        let door_through = c.mentions.iter().any(|m| {
            matches!(m.prep, Prep::Through) && m.np.kind != NounKind::Region
                || matches!(m.prep, Prep::Into | Prep::OutOf | Prep::Direct)
                    && (is_door_like(&m.np.category)
                        || m.np.kind == NounKind::Region && m.prep != Prep::Direct)
        });
        let action = if matches!(c.verb, Some(Verb::Enter) | Some(Verb::Exit)) || door_through {
            ActionKind::GoThrough
        } else if c.verb == Some(Verb::Pass)
            || c.mentions
                .iter()
                .any(|m| matches!(m.prep, Prep::Past | Prep::Around))
        {
            ActionKind::Pass
        } else if c.forward {
            ActionKind::Forward
        } else if lms.iter().any(|m| {
            matches!(
                m.prep,
                Prep::To
                    | Prep::Towards
                    | Prep::At
                    | Prep::Direct
                    | Prep::Near
                    | Prep::InFrontOf
                    | Prep::Between
            )
        }) {
            ActionKind::GoTo
        } else {
            ActionKind::Forward
        };
        let wp = self.new_waypoint(action);
        let default = match c.verb {
            Some(Verb::Pass) => RelationKind::Past,
            _ => RelationKind::At,
        };
        for m in lms {
            self.relate(&wp, m, relation_for(m, default));
        }
    }

    fn finish(mut self) -> ParseOutput {
        if self.graph.landmarks.is_empty() {
            self.warnings.push("no landmark recognised".into());
        }
        if self.graph.transitions.is_empty() {
            self.warnings.push("no action recognised".into());
        }
        debug_assert_eq!(
            self.graph.validate(),
            Ok(()),
            "parser produced an invalid graph"
        );
        ParseOutput {
            graph: self.graph,
            warnings: self.warnings,
        }
    }
}

fn default_relation(verb: Option<Verb>) -> RelationKind {
    match verb {
        Some(Verb::See) => RelationKind::InFrontOf,
        Some(Verb::Pass) => RelationKind::Past,
        _ => RelationKind::At,
    }
}

/// The relation a mention implies, `default` for a direct object.
fn relation_for(m: &Mention, default: RelationKind) -> RelationKind {
    let base = match m.prep {
        Prep::Direct => default,
        Prep::To
        | Prep::At
        | Prep::Through
        | Prep::Into
        | Prep::OutOf
        | Prep::UpDown
        | Prep::On => RelationKind::At,
        Prep::Towards | Prep::Facing | Prep::InFrontOf => RelationKind::InFrontOf,
        Prep::Near | Prep::Behind | Prep::Along | Prep::Across | Prep::Beyond => RelationKind::Near,
        Prep::Past | Prep::Around => RelationKind::Past,
        Prep::Between => RelationKind::Between,
        Prep::With => RelationKind::Near,
    };
    if m.behind {
        return RelationKind::Behind;
    }
    match (base, m.side) {
        (RelationKind::Near | RelationKind::InFrontOf, Some(Side::Left)) => RelationKind::LeftOf,
        (RelationKind::Near | RelationKind::InFrontOf, Some(Side::Right)) => RelationKind::RightOf,
        _ => base,
    }
}
