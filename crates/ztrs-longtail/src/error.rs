//! The long-tail generator's error type.

use std::path::PathBuf;

/// What can go wrong making or reading long-tail scenes.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The configuration file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The configuration is not valid TOML for it, or a value is out of range.
    #[error("{path}: {field}: {reason}")]
    Config {
        /// The file (`<memory>` for a string).
        path: PathBuf,
        /// The field.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// A scene could not be cut or stored.
    #[error(transparent)]
    Scene(#[from] ztrs_scene::Error),
    /// An entry's long-tail record does not parse or names scenes that are not in the dataset.
    #[error("long-tail record of {scene_id}: {reason}")]
    Record {
        /// The entry.
        scene_id: String,
        /// What is wrong.
        reason: String,
    },
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;
