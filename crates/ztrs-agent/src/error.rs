//! The typed error of the agent layer: the errors of the crates it composes, kept whole, and what it
//! refuses itself (a sensor that does not fit the model, a table of another vocabulary, a scene that is
//! not in the dataset, a planner without the files it needs).

use std::path::PathBuf;

/// What loading, running or drawing a planner refuses.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read, written or listed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The sensor settings do not give what the model takes.
    #[error("{origin}: {reason}")]
    Sensor {
        /// Where the settings come from (a file, or a checkpoint's metadata key).
        origin: String,
        /// What does not fit.
        reason: String,
    },
    /// A reward table of another vocabulary than the checkpoint's.
    #[error(
        "{}: scored with vocabulary {found}, but {} carries vocabulary {expected}; give the table of the checkpoint's vocabulary",
        table.display(),
        checkpoint.display()
    )]
    TableVocabulary {
        /// The table.
        table: PathBuf,
        /// The table's vocabulary hash.
        found: String,
        /// The checkpoint.
        checkpoint: PathBuf,
        /// The checkpoint's vocabulary hash.
        expected: String,
    },
    /// A scene id that the dataset or the table does not have.
    #[error("{}: {what}", path.display())]
    NoScene {
        /// The dataset or table.
        path: PathBuf,
        /// Which scene, and how to list them.
        what: String,
    },
    /// Options that do not go together, or a planner without the file it needs.
    #[error("{0}")]
    Usage(String),
    /// A PDM-Closed config file holds a value out of range.
    #[error("{}: {source}", path.display())]
    PlannerConfig {
        /// The file.
        path: PathBuf,
        /// The planner's error, naming the field.
        source: ztrs_planner::Error,
    },
    /// The scene layer (datasets, files).
    #[error(transparent)]
    Scene(#[from] ztrs_scene::Error),
    /// The sensors.
    #[error(transparent)]
    Render(#[from] ztrs_render::Error),
    /// The model.
    #[error(transparent)]
    Model(#[from] ztrs_model::Error),
    /// The trainer and the learned planner.
    #[error(transparent)]
    Epo(#[from] ztrs_epo::Error),
    /// The evaluation protocol.
    #[error(transparent)]
    Eval(#[from] ztrs_eval::Error),
    /// PDM-Closed.
    #[error(transparent)]
    Planner(#[from] ztrs_planner::Error),
    /// The reward table.
    #[error(transparent)]
    Rewards(#[from] ztrs_rewards::Error),
    /// The vocabulary.
    #[error(transparent)]
    Vocab(#[from] ztrs_vocab::Error),
    /// The pictures.
    #[error(transparent)]
    Viz(#[from] ztrs_viz::Error),
    /// The long-tail groups of a two-stage evaluation.
    #[error(transparent)]
    Longtail(#[from] ztrs_longtail::Error),
    /// Closed-loop driving.
    #[error(transparent)]
    ClosedLoop(#[from] ztrs_closedloop::Error),
    /// The tensor library.
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
}

/// The result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;
