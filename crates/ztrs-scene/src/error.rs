//! The typed error of the scene layer.

use std::path::PathBuf;

/// What can go wrong when a dataset file is written, read or validated.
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
    /// The file does not start with the dataset magic bytes.
    #[error("{path}: not a ztrs dataset file (bad magic bytes)")]
    BadMagic {
        /// The file.
        path: PathBuf,
    },
    /// The file was written by another format version.
    #[error("{path}: dataset format version {found}, this build reads version {expected}")]
    Version {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
        /// The version this build reads.
        expected: u32,
    },
    /// The payload does not match the checksum in the header (truncated or corrupted file).
    #[error("{path}: dataset payload is corrupted or truncated ({detail})")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What did not match.
        detail: String,
    },
    /// The payload could not be encoded or decoded.
    #[error("{path}: {detail}")]
    Codec {
        /// The file.
        path: PathBuf,
        /// The codec's message.
        detail: String,
    },
    /// A scene breaks an invariant of the scene model.
    #[error("scene {scene_id}: field `{field}`: {reason}")]
    InvalidScene {
        /// The id of the scene.
        scene_id: String,
        /// The field that is wrong.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A recording breaks an invariant that cutting scenes relies on.
    #[error("recording {recording}: field `{field}`: {reason}")]
    InvalidRecording {
        /// The name of the recording.
        recording: String,
        /// The field that is wrong.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Two scenes share an id.
    #[error("duplicate scene id {0}")]
    DuplicateId(String),
}

/// The result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;
