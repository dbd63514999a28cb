//! The typed error of the reward table: every variant names the file (or scene) and the field.

use std::path::PathBuf;

/// What can go wrong building, merging or opening a reward table.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An operating-system error on a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not a reward table (magic bytes), or of another format version.
    #[error("{path}: {field}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// The header field.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// The file is truncated or a checksum does not match.
    #[error("{path}: corrupted or truncated: {field}: {reason}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// The part of the file (`header`, `block 17 (scene id)`, ...).
        field: String,
        /// What did not match.
        reason: String,
    },
    /// The table was built from other inputs than the caller expects.
    #[error("{path}: built with {field} {found}, expected {expected}: {hint}")]
    Mismatch {
        /// The file.
        path: PathBuf,
        /// `vocabulary hash`, `metric config hash`, `dataset hash`, ...
        field: String,
        /// The value in the file.
        found: String,
        /// The value the caller has.
        expected: String,
        /// What to do about it.
        hint: String,
    },
    /// A scene cannot be scored (no reference plan, invalid data) or gave a value the table cannot encode.
    #[error("scene {scene_id}: {field}: {reason}")]
    Scene {
        /// The scene.
        scene_id: String,
        /// The field.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// Invalid arguments (shard spec, thread count, empty inputs).
    #[error("{field}: {reason}")]
    Argument {
        /// The argument.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A settings file (`xtask/configs/rewards.toml`) holds a value out of range.
    #[error("{path}: {field}: {reason}")]
    Config {
        /// The file.
        path: PathBuf,
        /// The key.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// A dataset, settings or summary file could not be read or written (ztrs-scene's error names the
    /// file and the field).
    #[error(transparent)]
    Files(#[from] ztrs_scene::Error),
    /// A vocabulary could not be read (its error names the file).
    #[error(transparent)]
    Vocabulary(#[from] ztrs_vocab::Error),
    /// An index out of the table's range.
    #[error("{what} {index} is out of range (0..{len})")]
    OutOfRange {
        /// Scene or entry.
        what: &'static str,
        /// The index asked for.
        index: usize,
        /// The number available.
        len: usize,
    },
}

/// The result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;

/// An [`Error::Io`] for `path`.
pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.to_path_buf(),
        source,
    }
}
