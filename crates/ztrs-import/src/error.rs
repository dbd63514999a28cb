//! The typed error of the importers: every variant names the file, and where it can, the line, the
//! element and the field.

use std::path::PathBuf;

/// An import failure.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file or folder could not be read (it does not exist, cannot be listed, its gzip stream is
    /// broken or its text is not UTF-8; a JSON or TOML document of the wrong shape), or a dataset could
    /// not be hashed: the error of `ztrs_scene`, which names the path.
    #[error(transparent)]
    File(#[from] ztrs_scene::Error),
    /// The file is not well-formed XML.
    #[error("{path}:{line}:{column}: malformed XML: {message}")]
    Xml {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u32,
        /// 1-based column.
        column: u32,
        /// The parser's message.
        message: String,
    },
    /// An element or field has a value the importer cannot accept.
    #[error("{path}:{line}: {element}: {field}: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based line of the element (0 when unknown).
        line: u32,
        /// The element, e.g. `lanelet 12` or `dynamicObstacle 7`.
        element: String,
        /// The field or child element.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// The import configuration is invalid.
    #[error("{path}: {field}: {reason}")]
    Config {
        /// The configuration file (or `<memory>`).
        path: PathBuf,
        /// The field.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// A produced scene broke an invariant of the scene model (a bug in the importer, reported with the
    /// file so that it can be reproduced).
    #[error("{path}: {source}")]
    Scene {
        /// The file.
        path: PathBuf,
        /// The scene-layer error.
        source: ztrs_scene::Error,
    },
    /// CommonRoad files could not be imported (and were not to be counted as skips).
    #[error(
        "{} of {files} files could not be imported (use --skip-bad-files to count them as skips):{}",
        failures.len(),
        listed(failures)
    )]
    Failed {
        /// The files listed.
        files: usize,
        /// Why each failed file failed, in file order.
        failures: Vec<Error>,
    },
    /// Nothing was imported; nothing is written.
    #[error(
        "no scene was imported from {files} file(s) (the skip reasons are above); nothing written to {}",
        out.display()
    )]
    Empty {
        /// The summary of the import (what was skipped and why), as printed.
        summary: String,
        /// Files read.
        files: usize,
        /// The dataset that was not written.
        out: PathBuf,
    },
    /// A conformance case could not be read.
    #[error(transparent)]
    Conformance(#[from] ztrs_conformance::Error),
    /// No CommonRoad file under the inputs.
    #[error("no CommonRoad files under {inputs:?}")]
    NoFiles {
        /// The files and folders searched.
        inputs: Vec<PathBuf>,
    },
    /// A checked-in stop-line table is not what the rule gives on the files measured.
    #[error(
        "{path} differs from what the rule gives on these files; regenerate it with `cargo xtask \
         stop-lines` (without --check)"
    )]
    Stale {
        /// The table file.
        path: PathBuf,
    },
}

/// The failures of [`Error::Failed`], one a line.
fn listed(failures: &[Error]) -> String {
    failures.iter().map(|e| format!("\n  {e}")).collect()
}

/// The result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;
