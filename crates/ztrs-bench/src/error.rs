//! The typed error of the benchmarks: the measured layers' own errors, passed through, and what the
//! benchmarks themselves refuse (an input they cannot measure on, the PyTorch script failing or
//! disagreeing with candle).

use std::path::PathBuf;

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file or folder of the benchmark cannot be read, written or removed.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// An input the benchmark cannot measure on: an empty set of scenes, a scene id not in its
    /// dataset, a vocabulary of the wrong size.
    #[error("{what}: {reason}")]
    Input {
        /// The input: its file, or the bench and its flag.
        what: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The PyTorch comparison script cannot be run, fails, or prints no usable figure.
    #[error("{script}: {reason}")]
    Script {
        /// The script, as run (relative to the repository root).
        script: String,
        /// What went wrong.
        reason: String,
    },
    /// The PyTorch twin does not compute what candle computes, so its timing would not be of the same
    /// model.
    #[error(
        "the PyTorch twin differs from candle (largest output difference {output:.3e}, gradient \
         difference {gradient:.3e} of the largest gradient; tolerance {tolerance:e}): its timing would \
         not be of the same model; the inputs are kept in {}",
        kept.display()
    )]
    TorchDiffers {
        /// The largest absolute difference of the logits and the loss.
        output: f64,
        /// The largest gradient difference, relative to the largest gradient.
        gradient: f64,
        /// The accepted difference.
        tolerance: f64,
        /// The check folder, left for inspection.
        kept: PathBuf,
    },
    /// The thread pool of a timed run cannot be built.
    #[error("thread pool: {0}")]
    Threads(#[from] rayon::ThreadPoolBuildError),
    /// A tensor operation of the model benchmark failed.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
    /// The scene model or the dataset file refused.
    #[error(transparent)]
    Scene(#[from] ztrs_scene::Error),
    /// A conformance case cannot be read.
    #[error(transparent)]
    Conformance(#[from] ztrs_conformance::Error),
    /// The vocabulary cannot be read or used.
    #[error(transparent)]
    Vocab(#[from] ztrs_vocab::Error),
    /// The metric refused a scene or a plan.
    #[error(transparent)]
    Epdms(#[from] ztrs_epdms::Error),
    /// PDM-Closed refused its config or a scene.
    #[error(transparent)]
    Planner(#[from] ztrs_planner::Error),
    /// A bird's-eye-view picture cannot be drawn.
    #[error(transparent)]
    Viz(#[from] ztrs_viz::Error),
    /// A sensor config or frame is refused.
    #[error(transparent)]
    Render(#[from] ztrs_render::Error),
    /// The model's config, checkpoint or computation is refused.
    #[error(transparent)]
    Model(#[from] ztrs_model::Error),
    /// A reward table cannot be opened or read.
    #[error(transparent)]
    Rewards(#[from] ztrs_rewards::Error),
    /// The trainer's a_{t−1} series cannot be simulated.
    #[error(transparent)]
    Epo(#[from] ztrs_epo::Error),
    /// The CommonRoad files of `render` or `model` cannot be imported.
    #[error(transparent)]
    Import(#[from] ztrs_import::Error),
    /// The model's sensor or the PDM-Closed settings are refused (boxed: it is large).
    #[error(transparent)]
    Agent(Box<ztrs_agent::Error>),
}

/// The crate's result type.
pub type Result<T> = std::result::Result<T, Error>;

impl From<ztrs_agent::Error> for Error {
    fn from(error: ztrs_agent::Error) -> Self {
        Error::Agent(Box::new(error))
    }
}

impl Error {
    /// An [`Error::Input`].
    pub(crate) fn input(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::Input {
            what: what.into(),
            reason: reason.into(),
        }
    }

    /// An [`Error::Io`] at `path`.
    pub(crate) fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}
