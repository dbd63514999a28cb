//! The typed error of the main job: a stage that failed (named, with its time and its cause), a
//! command line the caller could not run, and the errors of the files it reads and writes itself.

use std::path::PathBuf;

/// What a command line run by the caller reports when it fails: its own error, kept whole.
pub type CommandError = Box<dyn std::error::Error + Send + Sync>;

/// What the main job refuses or meets.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A stage failed; the run stopped there.
    #[error("pipeline stage {index}/{count} ({name}) failed after {seconds:.1} s")]
    Stage {
        /// The stage's number, from 1.
        index: usize,
        /// How many stages there are.
        count: usize,
        /// The stage's name.
        name: &'static str,
        /// Seconds it ran.
        seconds: f64,
        /// Why.
        source: Box<Error>,
    },
    /// A command line of a stage failed (the caller's error, kept whole).
    #[error(transparent)]
    Command(CommandError),
    /// A file or folder could not be read, written or made.
    #[error("{}: {reason}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done.
        reason: &'static str,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A file the job wrote or read does not say what it should.
    #[error("{}: {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// The scene layer (datasets, typed JSON and TOML files).
    #[error(transparent)]
    Scene(#[from] ztrs_scene::Error),
    /// A training config or log.
    #[error(transparent)]
    Epo(#[from] ztrs_epo::Error),
    /// The report document.
    #[error(transparent)]
    Report(#[from] ztrs_report::Error),
}

/// The result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;
