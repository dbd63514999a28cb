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
    /// The GIF encoder refused the frames (frames of two sizes, a side over 65535 px) or failed.
    #[error("{path}: GIF encoding failed: {detail}")]
    GifEncode {
        /// The file that was to be written.
        path: PathBuf,
        /// What went wrong.
        detail: String,
    },
    /// A picture made of others got none (a strip without panels, an animation without frames).
    #[error("{what}: nothing to draw")]
    NothingToDraw {
        /// The picture.
        what: String,
    },
    /// A key frame of an episode could not be drawn (`crate::EpisodeFilm`).
    #[error("episode {episode}: key frame {key_frame}: {reason}")]
    KeyFrame {
        /// The episode.
        episode: String,
        /// The key frame's index, from 0.
        key_frame: usize,
        /// Why (the drawing error).
        reason: String,
    },
    /// A dataset has no scene of this id (`crate::show_scene`).
    #[error("{path}: no scene `{id}` (use --list to see the {count} ids)")]
    NoScene {
        /// The dataset file.
        path: PathBuf,
        /// The id asked for.
        id: String,
        /// The scenes it has.
        count: usize,
    },
    /// The previous frame of a scene was asked for and it has none (`crate::show_scene`).
    #[error("scene `{id}` has no previous frame")]
    NoPreviousFrame {
        /// The scene.
        id: String,
    },
    /// Drawing a scene failed (`crate::save_scene_png`).
    #[error("scene {id}: {source}")]
    InScene {
        /// The scene.
        id: String,
        /// The drawing error.
        source: Box<Error>,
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
