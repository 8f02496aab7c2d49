//! The run's `text` section: which encoder makes the phrase vectors, and where it is.

use crate::bert::{BertEncoder, DEFAULT_BATCH};
use crate::cache::CachedEncoder;
use crate::checksum::ModelFiles;
use crate::error::EncoderError;
use nlslam_language::TextEmbeddings;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The default `text.model`: the folder `tools/fetch-model.sh` fills (`~/` is the home
/// directory, `$HOME`).
pub const DEFAULT_MODEL: &str = "~/.cache/nlslam/models/all-minilm-l6-v2-0.1.2";

/// The default `text.cache_dir`.
pub const DEFAULT_CACHE_DIR: &str = "~/.cache/nlslam/vectors";

/// Which encoder makes the phrase vectors.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EncoderChoice {
    /// `text.model` when it exists (a model folder, or a table file), else the compiled-in
    /// table, with a warning printed and the table recorded as the run's encoder.
    #[default]
    Auto,
    /// `text.model`, which must exist (exit 2 otherwise).
    Model,
    /// The compiled-in table (all-MiniLM-L6-v2 vectors from the Python reference), whatever
    /// `text.model` says.
    Table,
}

/// The `text` section of a run's configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TextConfig {
    /// `auto` (default), `model` or `table` (see [`EncoderChoice`]).
    pub encoder: EncoderChoice,
    /// A BERT-family sentence-encoder folder (`model.safetensors`, `tokenizer.json`,
    /// `config.json`, `1_Pooling/config.json`; checked against its `SHA256SUMS`, and the default
    /// all-MiniLM-L6-v2 against the digests compiled in), or a `nlslam-embeddings/1` table file
    /// (e.g. CLIP text features exported from Python). Default [`DEFAULT_MODEL`].
    pub model: String,
    /// Phrases per forward pass of the model (at least 1). Default 64.
    pub batch: usize,
    /// Folder of the on-disk vector cache ([`crate::cache`]): the vectors a model computed in
    /// earlier runs, checked against the model at load and never changing a result. Empty: no
    /// cache. Default [`DEFAULT_CACHE_DIR`]. Unused for table files and the compiled-in table.
    pub cache_dir: String,
}

impl Default for TextConfig {
    fn default() -> Self {
        TextConfig {
            encoder: EncoderChoice::Auto,
            model: DEFAULT_MODEL.into(),
            batch: DEFAULT_BATCH,
            cache_dir: DEFAULT_CACHE_DIR.into(),
        }
    }
}

/// The phrase vectors of a run, and what the user should be told about them.
#[derive(Debug, Clone)]
pub struct LoadedText {
    /// The run's table (shared by every method; an encoder-backed one caches every phrase).
    pub embeddings: Arc<TextEmbeddings>,
    /// Set when `auto` fell back to the compiled-in table (print it).
    pub warning: Option<String>,
}

impl TextConfig {
    /// Check the ranges; the error names the dotted key (`text.batch`).
    pub fn validate(&self) -> Result<(), EncoderError> {
        if self.batch == 0 {
            return Err(EncoderError::Config {
                key: "text.batch".into(),
                problem: "must be at least 1".into(),
            });
        }
        if self.model.trim().is_empty() {
            return Err(EncoderError::Config {
                key: "text.model".into(),
                problem: "must name a model folder or a table file".into(),
            });
        }
        Ok(())
    }

    /// `text.model` as a path (`~/` expanded with `$HOME`).
    pub fn model_path(&self) -> PathBuf {
        expand_home(&self.model)
    }

    /// Load the run's phrase vectors as configured.
    pub fn load(&self) -> Result<LoadedText, EncoderError> {
        self.validate()?;
        let builtin = || Arc::new(TextEmbeddings::builtin().clone());
        if self.encoder == EncoderChoice::Table {
            return Ok(LoadedText {
                embeddings: builtin(),
                warning: None,
            });
        }
        let path = self.model_path();
        if !path.exists() {
            if self.encoder == EncoderChoice::Model {
                return Err(EncoderError::Missing { path });
            }
            return Ok(LoadedText {
                embeddings: builtin(),
                warning: Some(format!(
                    "warning: no text encoder at {} (text.model); the compiled-in all-MiniLM-L6-v2 table makes the phrase vectors (run tools/fetch-model.sh for the real encoder)",
                    path.display()
                )),
            });
        }
        let cache = (!self.cache_dir.trim().is_empty()).then(|| expand_home(&self.cache_dir));
        Ok(LoadedText {
            embeddings: Arc::new(load_path(
                &path,
                self.model == DEFAULT_MODEL,
                self.batch,
                cache.as_deref(),
            )?),
            warning: None,
        })
    }
}

/// A model folder or a table file at `path`; `default_model` demands the default model's
/// digests; a model runs behind the vector cache in `cache` when there is one.
fn load_path(
    path: &Path,
    default_model: bool,
    batch: usize,
    cache: Option<&Path>,
) -> Result<TextEmbeddings, EncoderError> {
    if path.is_file() {
        return TextEmbeddings::from_file(path).map_err(|e| EncoderError::Format {
            path: path.to_path_buf(),
            reason: e.to_string(),
        });
    }
    let files = ModelFiles::read(path)?;
    files.verify()?;
    if default_model {
        files.verify_minilm()?;
    }
    let encoder = BertEncoder::from_files(&files, path, batch)?;
    drop(files);
    Ok(match cache {
        Some(dir) => TextEmbeddings::from_encoder(Box::new(CachedEncoder::new(encoder, dir))),
        None => TextEmbeddings::from_encoder(Box::new(encoder)),
    })
}

/// `~/x` → `$HOME/x` (unchanged when `HOME` is unset or the path has no `~/`).
pub fn expand_home(path: &str) -> PathBuf {
    match (path.strip_prefix("~/"), std::env::var_os("HOME")) {
        (Some(rest), Some(home)) => PathBuf::from(home).join(rest),
        _ => PathBuf::from(path),
    }
}
