//! Errors of the EPO crate.

use std::path::PathBuf;

/// What can go wrong.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A method setting is out of range.
    #[error("method: {field}: {reason}")]
    Method {
        /// The field, e.g. `grpo.samples`.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// A training setting is out of range, or its `base` is not a config to start from.
    #[error("{field}: {reason}")]
    Config {
        /// The file and field, e.g. `tiny.toml: schedule.batch_size`.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// The reward table, vocabulary, dataset and model of a run do not belong together.
    #[error("{0}")]
    Mismatch(Box<Mismatch>),
    /// Inputs of the wrong shape or with non-finite values.
    #[error("{what}: {reason}")]
    Input {
        /// The input, e.g. `reward`.
        what: String,
        /// What was expected.
        reason: String,
    },
    /// A step's loss or gradient is not finite (nothing was updated).
    #[error("non-finite {what} ({value})")]
    NonFinite {
        /// `loss` or `gradient norm`.
        what: String,
        /// The value.
        value: f64,
    },
    /// Training stopped on a non-finite step; nothing already written was changed.
    #[error(
        "training stopped at step {step}: {reason}; the batch's scenes: {}; last good checkpoint: {}",
        scenes.join(", "),
        last_checkpoint.as_ref().map_or_else(|| "none (no checkpoint written yet)".to_string(), |p| format!("{} (continue with --resume)", p.display()))
    )]
    Stopped {
        /// The step that failed.
        step: usize,
        /// What was not finite.
        reason: String,
        /// The ids of the batch's scenes.
        scenes: Vec<String>,
        /// The last complete checkpoint.
        last_checkpoint: Option<PathBuf>,
    },
    /// The renderer failed on a scene.
    #[error("scene {scene}: frame: {source}")]
    Frames {
        /// The scene id.
        scene: String,
        /// The renderer's error.
        source: crate::frames::FrameError,
    },
    /// The renderer gave a frame of the wrong size.
    #[error("scene {scene}: frame: {values} values; expected {expected}")]
    FrameSize {
        /// The scene id.
        scene: String,
        /// Values rendered.
        values: usize,
        /// The shape expected, `c x h x w`.
        expected: String,
    },
    /// A checkpoint or optimiser file is unusable.
    #[error("{}: {reason}", path.display())]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A `log.jsonl` line is unreadable.
    #[error("{}: line {line}: {reason}", path.display())]
    Log {
        /// The file.
        path: PathBuf,
        /// The line (from 1).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A file cannot be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A tensor operation failed.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
    /// The reward table cannot be read (boxed: it is large).
    #[error(transparent)]
    Rewards(Box<ztrs_rewards::Error>),
    /// The model crate failed.
    #[error(transparent)]
    Model(#[from] ztrs_model::Error),
    /// The dataset could not be hashed, or a config file could not be read or is not TOML of known
    /// keys (the error of `ztrs_scene::files`, naming the file, the key, and the line where the text
    /// has one).
    #[error(transparent)]
    Scene(#[from] ztrs_scene::Error),
    /// The evaluation protocol failed on a validation scene (boxed: it is large).
    #[error("validation: {0}")]
    Eval(Box<ztrs_eval::Error>),
}

impl From<ztrs_rewards::Error> for Error {
    fn from(e: ztrs_rewards::Error) -> Self {
        Error::Rewards(Box::new(e))
    }
}

impl From<ztrs_eval::Error> for Error {
    fn from(e: ztrs_eval::Error) -> Self {
        Error::Eval(Box::new(e))
    }
}

/// What differs between a run's inputs (boxed in [`Error::Mismatch`]).
#[derive(Debug)]
pub struct Mismatch {
    /// The training config.
    pub config: PathBuf,
    /// The reward table.
    pub table: PathBuf,
    /// What differs.
    pub field: String,
    /// The table's (or the first input's) value.
    pub found: String,
    /// This run's value.
    pub expected: String,
    /// What to do.
    pub hint: String,
}

impl std::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {}: {} was made from {}, this run has {}; {}",
            self.config.display(),
            self.field,
            self.table.display(),
            self.found,
            self.expected,
            self.hint
        )
    }
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;
