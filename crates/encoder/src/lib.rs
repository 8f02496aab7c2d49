//! A real sentence encoder at run time, in pure Rust: all-MiniLM-L6-v2 (or another BERT-family
//! sentence encoder) with candle and a WordPiece tokenizer read from `tokenizer.json`, behind
//! `nlslam-language`'s [`PhraseEncoder`](nlslam_language::PhraseEncoder).
//!
//! * [`BertEncoder`]: load a model folder, encode phrases (mean pooling over the attention
//!   mask, L2 norm), bit-identical alone or in a padded batch.
//! * [`TextConfig`]: the run's `text` section (`text.encoder = auto | model | table`,
//!   `text.model`, `text.batch`) and [`TextConfig::load`], which yields the run's
//!   [`TextEmbeddings`](nlslam_language::TextEmbeddings).
//! * [`checksum`]: which files are hashed and how.
//! * [`cache`]: the on-disk vector cache (`text.cache_dir`), checked against the model.
//! * [`transformer`]: the BERT encoder itself, on candle-nn's layers.
#![warn(missing_docs)]

pub mod bert;
pub mod cache;
pub mod checksum;
pub mod config;
pub mod error;
pub mod transformer;

pub use bert::{BertEncoder, DEFAULT_BATCH};
pub use cache::CachedEncoder;
pub use config::{
    DEFAULT_CACHE_DIR, DEFAULT_MODEL, EncoderChoice, LoadedText, TextConfig, expand_home,
};
pub use error::EncoderError;

/// The model folder the tests use: `$NLSLAM_MODEL_DIR`, else [`DEFAULT_MODEL`] expanded. With
/// `require` (CI sets `CI=true`), a missing folder is a panic naming the setup step; otherwise
/// `None` and a printed reason, so that local runs without the model skip.
pub fn test_model_dir(require: bool) -> Option<std::path::PathBuf> {
    let dir = std::env::var_os("NLSLAM_MODEL_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| expand_home(DEFAULT_MODEL));
    if dir.join("model.safetensors").is_file() {
        return Some(dir);
    }
    assert!(
        !require,
        "the text encoder is missing at {} and CI=true: run tools/fetch-model.sh first",
        dir.display()
    );
    eprintln!(
        "skipped: no text encoder at {} (run tools/fetch-model.sh)",
        dir.display()
    );
    None
}

/// The bit patterns of vectors, for tests that compare vectors bit for bit.
pub fn vector_bits(v: &[Vec<f32>]) -> Vec<Vec<u32>> {
    v.iter()
        .map(|x| x.iter().map(|f| f.to_bits()).collect())
        .collect()
}

/// Whether tests must find the model (`CI` is `true` or `1`).
pub fn ci() -> bool {
    matches!(std::env::var("CI").as_deref(), Ok("true") | Ok("1"))
}
