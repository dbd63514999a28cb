//! Errors of the model crate.

use std::path::PathBuf;

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration value is out of range.
    #[error("{path}: {field}: {reason}")]
    Config {
        /// The file (or `model config` when built in code).
        path: PathBuf,
        /// The field, e.g. `model.d_model`.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// A config file cannot be read or parsed (an unknown key, a missing field, a wrong type): the
    /// error of `ztrs_scene::files`, naming the file, the key, the line and the column.
    #[error(transparent)]
    File(#[from] ztrs_scene::Error),
    /// A file cannot be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A checkpoint cannot be read, or does not fit the model (the tensor and both shapes).
    #[error("{path}: {reason}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A tensor operation failed (shapes, devices).
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
    /// Inputs of the wrong size or with non-finite values.
    #[error("{what}: {reason}")]
    Input {
        /// The input, e.g. `policy logits`.
        what: String,
        /// What was expected.
        reason: String,
    },
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;
