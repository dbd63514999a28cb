//! The typed error of the conformance reader and the suite run: every variant names the file, and where it can, the element
//! and the field.

use std::path::PathBuf;

/// A failure to read a conformance case, or to check a suite against the metric.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file or folder could not be read (it does not exist, cannot be listed, its gzip stream is
    /// broken or its text is not UTF-8): the error of `ztrs_scene::files`, which names the path.
    #[error(transparent)]
    File(ztrs_scene::Error),
    /// The file is not well-formed JSON, or a value has the wrong JSON shape (missing key, unknown key,
    /// wrong type, wrong fixed length).
    #[error("{path}:{line}:{column}: {field}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Where in the document, as a JSON path (`$.expected.proposals.nc[3]`); for a missing key, the
        /// object that lacks it.
        field: String,
        /// The parser's message.
        message: String,
    },
    /// A value has the right JSON shape but breaks the contract (wrong count, unknown type, dangling id,
    /// non-finite number, wrong format string).
    #[error("{path}:{line}: {element}: {field}: {reason}")]
    Invalid {
        /// The file.
        path: PathBuf,
        /// 1-based line of the element; 0 (always, today) when unknown.
        line: u32,
        /// The element, e.g. `agent ped_1` or `expected.proposals`.
        element: String,
        /// The field.
        field: String,
        /// What was expected.
        reason: String,
    },
    /// No case file under the inputs of a suite run.
    #[error("no conformance cases under {inputs:?}")]
    NoCases {
        /// The inputs searched.
        inputs: Vec<PathBuf>,
    },
    /// The metric refused a case (an out-of-range vocabulary index, a scene it cannot score): the
    /// metric's own error, with the case file.
    #[error("{path}: {source}")]
    Metric {
        /// The case file.
        path: PathBuf,
        /// The metric's error.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A built scene broke an invariant of the scene model (a bug in the conversion, reported with the
    /// file so that it can be reproduced).
    #[error("{path}: {source}")]
    Scene {
        /// The file.
        path: PathBuf,
        /// The scene-layer error.
        source: ztrs_scene::Error,
    },
}

/// The result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;

/// An [`Error::Invalid`] with line 0.
pub(crate) fn invalid(
    path: &std::path::Path,
    element: impl Into<String>,
    field: impl Into<String>,
    reason: impl Into<String>,
) -> Error {
    Error::Invalid {
        path: path.to_path_buf(),
        line: 0,
        element: element.into(),
        field: field.into(),
        reason: reason.into(),
    }
}
