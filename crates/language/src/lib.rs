//! From instructions to language-inferred graphs (the first step of NL-SLAM).
//!
//! * [`spec`]: the [`InferredGraph`] (waypoints, landmarks, transitions, relations), its JSON form
//!   and validation ([`InferredGraph::from_json_str`] names the first offending field).
//! * [`factors`]: the [`FactorTable`], one Gaussian per action (SE(2)) and relation (R²).
//! * [`parser`]: the offline rule-based parser, [`parse`] → [`ParseOutput`].
//! * [`llm`]: the paper's prompt, import of an LLM's JSON answer, and (feature `llm-http`) an
//!   OpenAI-compatible chat-completions client.
//! * [`embeddings`]: [`TextEmbeddings`], all-MiniLM-L6-v2 phrase vectors for data association.
//! * [`lexicon`]: the parser's nouns and attributes.
//! * [`phrases`]: how people say turns, passes, approaches and stops (mined from R2R / REVERIE).
//! * [`grounding`]: instruction nouns → the detector's labels by text similarity.
#![warn(missing_docs)]

pub mod embeddings;
pub mod factors;
pub mod grounding;
pub mod lexicon;
pub mod llm;
pub mod parser;
pub mod phrases;
pub mod spec;

pub use embeddings::{
    EncoderInfo, EncoderStats, PhraseEncoder, PhraseVector, TextEmbeddings, VectorSource,
};
pub use factors::{FactorTable, R2Gaussian, Se2Gaussian};
pub use llm::{
    LlmAnswers, LlmAnswersError, LlmClientConfig, LlmError, LlmLookup, import_llm_answer,
    render_prompt,
};
pub use parser::{
    ParseError, ParseOutput, Parser, ParserConfig, parse, parse_grounded, parse_with,
};
pub use spec::{
    ActionKind, IndexedRelation, IndexedTransition, InferredGraph, LandmarkSpec, Relation,
    RelationKind, SpecError, Transition, ValidGraph,
};
