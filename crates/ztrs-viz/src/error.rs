//! The typed error of the renderer.

use std::path::PathBuf;

/// What can go wrong when a picture is rendered or saved.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The [`crate::BevOptions`] cannot describe a picture (zero or huge size, non-finite or
    /// non-positive scale).
    #[error("invalid BEV options: {0}")]
    InvalidOptions(String),
    /// A point or pose that would be drawn is not finite (NaN or infinite).
    #[error("non-finite geometry in {what}")]
    NonFiniteGeometry {
        /// The element of the scene or overlay, e.g. `map.lanes[l1].centerline`.
        what: String,
    },
    /// A trajectory of the [`crate::Overlay`] has a score that is not a finite number.
    #[error("overlay.trajectories[{index}]: score {score} is not a finite number")]
    InvalidScore {
        /// The index of the trajectory in [`crate::Overlay::trajectories`].
        index: usize,
        /// The score.
        score: f32,
    },
    /// The PNG encoder failed.
    #[error("{path}: PNG encoding failed: {detail}")]
    PngEncode {
        /// The file that was to be written.
        path: PathBuf,
        /// The encoder's message.
        detail: String,
    },
    /// An operating-system error on a file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// The result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;
