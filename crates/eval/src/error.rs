//! Typed errors of the evaluation crate; each names the file, episode or key at fault.

use std::path::PathBuf;

/// Everything that can go wrong in an evaluation.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A file of the run directory is malformed.
    #[error("{}{}: {message}", path.display(), line_part(*line))]
    Malformed {
        /// The file.
        path: PathBuf,
        /// 1-based line number (0 for the whole file).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The episode file could not be read.
    #[error(transparent)]
    Episodes(#[from] nlslam_episodes::EpisodeError),
    /// A configuration problem.
    #[error(transparent)]
    Config(#[from] nlslam_config::ConfigError),
    /// `--method` names no known method.
    #[error("unknown method `{name}` (known: {known})")]
    UnknownMethod {
        /// The name given.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// A world could not be loaded.
    #[error("world `{world}`: {message}")]
    World {
        /// The world name.
        world: String,
        /// What went wrong.
        message: String,
    },
    /// One episode could not be run (bad start pose, unreachable goal, ...).
    #[error("episode `{episode}`: {message}")]
    Episode {
        /// Episode id.
        episode: String,
        /// What went wrong.
        message: String,
    },
    /// The run directory is owned by another process.
    #[error("{}: in use by {holder}; wait for it to finish or use another --out", dir.display())]
    Busy {
        /// The run directory.
        dir: PathBuf,
        /// Who holds it (`pid P on host H`, as its lock file says).
        holder: String,
    },
    /// An existing run directory was made with another configuration.
    #[error(
        "{}: made by a different run ({field}: existing {existing}, requested {requested}); use another --out",
        dir.display()
    )]
    RunMismatch {
        /// The run directory.
        dir: PathBuf,
        /// Which identity field differs.
        field: String,
        /// Its value in the directory.
        existing: String,
        /// Its value now.
        requested: String,
    },
    /// `--shard` is not `K/N` with `0 ≤ K < N`.
    #[error("--shard `{0}`: expected K/N with 0 <= K < N (K is 0-based)")]
    BadShard(String),
    /// Shard directories do not form one complete sharded run.
    #[error("merge: {0}")]
    Merge(String),
    /// The thread pool could not be built.
    #[error("thread pool: {0}")]
    ThreadPool(String),
    /// The run's text encoder failed on the run's phrases.
    #[error("text encoder: {0}")]
    Text(String),
    /// The run's text encoder could not be loaded (`text.encoder`, `text.model`); boxed, so
    /// that every `Result<_, EvalError>` stays small.
    #[error(transparent)]
    Encoder(Box<nlslam_encoder::EncoderError>),
}

impl From<nlslam_encoder::EncoderError> for EvalError {
    fn from(e: nlslam_encoder::EncoderError) -> Self {
        EvalError::Encoder(Box::new(e))
    }
}

/// `: line N` for a line number, nothing for a whole-file problem (`line == 0`).
fn line_part(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(": line {line}")
    }
}

impl From<nlslam_rollout::WorldError> for EvalError {
    fn from(e: nlslam_rollout::WorldError) -> Self {
        EvalError::World {
            world: e.world,
            message: e.message,
        }
    }
}

impl EvalError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        EvalError::Io {
            path: path.into(),
            source,
        }
    }
}
