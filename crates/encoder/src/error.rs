//! Typed errors of the encoder crate; each names the file or setting at fault.

use std::path::{Path, PathBuf};

/// What went wrong loading or running an encoder.
#[derive(Debug, thiserror::Error)]
pub enum EncoderError {
    /// A file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A file is not what the encoder expects.
    #[error("{}: {reason}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A model file's SHA-256 differs from the expected one.
    #[error("{}: sha256 {actual}, expected {expected} (re-run tools/fetch-model.sh)", file.display())]
    Checksum {
        /// The file.
        file: PathBuf,
        /// Expected digest (hex).
        expected: String,
        /// Actual digest (hex).
        actual: String,
    },
    /// `text.encoder = model` but the model is not there.
    #[error("text.model: {} does not exist (run tools/fetch-model.sh, or set text.encoder=table)", path.display())]
    Missing {
        /// The configured path.
        path: PathBuf,
    },
    /// A setting is out of range.
    #[error("{key}: {problem}")]
    Config {
        /// The dotted key.
        key: String,
        /// What is wrong.
        problem: String,
    },
    /// Tokenising or the forward pass failed.
    #[error("encoding: {0}")]
    Encode(String),
}

impl EncoderError {
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        EncoderError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
    pub(crate) fn format(path: PathBuf, reason: String) -> Self {
        EncoderError::Format { path, reason }
    }
}
