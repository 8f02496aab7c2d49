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
//!
//! # Modules (private)
//! `tokens` (step 1), `clauses` (step 2), `analysis` and `noun_phrase` (steps 2–3), `graph`
//! (step 4), over the closed word classes of `words`, `verbs` and `prepositions`; `config`
//! holds [`ParserConfig`].

mod analysis;
mod clauses;
mod config;
mod graph;
mod noun_phrase;
mod prepositions;
mod tokens;
mod verbs;
mod words;

pub use config::ParserConfig;

use crate::embeddings::TextEmbeddings;
use crate::grounding::{default_labels, effective_labels};
use crate::lexicon::Lexicon;
use crate::spec::InferredGraph;
use analysis::{Clause, analyse, reorder_conditions};
use clauses::split_sentence;
use graph::Builder;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use tokens::tokenize;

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
