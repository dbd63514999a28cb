//! The long-tail generator's error type.

use std::collections::BTreeMap;
use std::path::PathBuf;

/// What can go wrong making or reading long-tail scenes.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration value is out of range.
    #[error("{path}: {field}: {reason}")]
    Config {
        /// The file (`<memory>` for a string).
        path: PathBuf,
        /// The field.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// A scene could not be cut or stored, or the configuration file could not be read or is not TOML
    /// of known keys (the error of `ztrs_scene::files`, naming the file, the key, the line and the
    /// column).
    #[error(transparent)]
    Scene(#[from] ztrs_scene::Error),
    /// No long-tail scene could be made from the base scenes.
    #[error("no long-tail scene could be made from {base_scenes} base scenes: {skipped:?}")]
    Empty {
        /// The base scenes selected.
        base_scenes: usize,
        /// Skips per kind, then per reason.
        skipped: BTreeMap<String, BTreeMap<String, usize>>,
    },
    /// The output's folder could not be made.
    #[error("{path}: cannot create folder: {source}")]
    Folder {
        /// The folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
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
