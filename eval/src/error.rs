//! The error type of the evaluation crate.

use std::path::{Path, PathBuf};

/// What can go wrong when running, resuming, merging or summarising an experiment. Every
/// message is one line and names the file or the option it is about.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// A file could not be read, written or created.
    #[error("{}: {message}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A `trials.jsonl` or `manifest.json` is malformed, or run folders do not belong to one
    /// run (wrong experiment, seed, shard, configuration, missing heaps).
    #[error("{0}")]
    Records(String),
    /// An argument of the run is invalid (trials, shard, configuration selection, resolution).
    #[error("{0}")]
    InvalidArgument(String),
    /// A policy could not be built for a heap (the factory's error).
    #[error("{0}")]
    Policy(String),
    /// A heap could not be run.
    #[error("{0}")]
    Run(String),
    /// A plot could not be drawn.
    #[error("{0}")]
    Plot(String),
}

impl EvalError {
    /// An I/O error on `path`.
    pub fn io(path: impl AsRef<Path>, e: impl std::fmt::Display) -> Self {
        EvalError::Io {
            path: path.as_ref().to_path_buf(),
            message: e.to_string(),
        }
    }
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, EvalError>;
