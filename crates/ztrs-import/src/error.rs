//! The typed error of the importers: every variant names the file, and where it can, the line, the
//! element and the field.

use std::path::PathBuf;

/// An import failure.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not valid UTF-8 text (or its gzip stream is broken).
    #[error("{path}: {reason}")]
    Encoding {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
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
}

/// The result type of this crate.
pub type Result<T> = std::result::Result<T, Error>;
