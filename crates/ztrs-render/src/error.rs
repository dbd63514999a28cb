//! Errors of the renderers.

use std::path::PathBuf;

/// What can go wrong when configuring or rendering a sensor.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration value is out of range.
    #[error("{path}: {field}: {reason}")]
    Config {
        /// The file (or `sensor config` when built in code).
        path: PathBuf,
        /// The field, e.g. `camera.pitch_deg`.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// The scene cannot be rendered (e.g. a NaN ego pose).
    #[error("scene {scene}: {field}: {reason}")]
    Scene {
        /// The scene id.
        scene: String,
        /// The field, e.g. `ego.current.pose`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A config file cannot be read or parsed (an unknown key, a missing field, a wrong type): the
    /// error of `ztrs_scene::files`, naming the file, the key, the line and the column.
    #[error(transparent)]
    File(#[from] ztrs_scene::Error),
    /// A file cannot be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A PNG cannot be encoded.
    #[error("{path}: PNG: {reason}")]
    Png {
        /// The file.
        path: PathBuf,
        /// The encoder's message.
        reason: String,
    },
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;
