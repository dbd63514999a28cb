//! The one error type of the crate: every variant names the file (the spec, a report, a per-scene CSV,
//! a training log) and what in it is wrong.

use std::path::PathBuf;

/// What can go wrong while making a document.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file that cannot be read or written, or a JSON or TOML document that is not the typed value
    /// expected (a missing field is one): the spec, a report, a run's summary, an included file.
    #[error(transparent)]
    File(#[from] ztrs_scene::Error),
    /// Two `[[report]]`s of a spec share a label.
    #[error("{}: report label {label:?} twice", spec.display())]
    DuplicateLabel {
        /// The spec.
        spec: PathBuf,
        /// The label.
        label: String,
    },
    /// A table, pair or curve names a label no `[[report]]` has.
    #[error("{}: no report labelled {label:?}", spec.display())]
    UnknownLabel {
        /// The spec.
        spec: PathBuf,
        /// The label asked for.
        label: String,
    },
    /// A `[[curves]]` names a report without a run folder.
    #[error("{}: curves {title:?}: report {label:?} has no run folder", spec.display())]
    NoRun {
        /// The spec.
        spec: PathBuf,
        /// The curves' title.
        title: String,
        /// The report's label.
        label: String,
    },
    /// A `[[two_stage]]` table gives both `rows` and `reports`, or neither.
    #[error(
        "{}: two-stage table {title:?}: give `rows` (labels of reports) or `reports` ([label, path] pairs), one of the two",
        spec.display()
    )]
    TwoStageRows {
        /// The spec.
        spec: PathBuf,
        /// The table's title.
        title: String,
    },
    /// A report in a two-stage table is not an `eval-planner --two-stage` report: its
    /// `ztrs_eval::ReportFile` lacks a part that only two-stage scoring writes.
    #[error(
        "{}: report {label:?} ({}) has no {field} part (eval-planner --two-stage)",
        spec.display(),
        json.display()
    )]
    NotTwoStage {
        /// The spec.
        spec: PathBuf,
        /// The report's label.
        label: String,
        /// The report.
        json: PathBuf,
        /// The missing field (`two_stage`, `agents`).
        field: &'static str,
    },
    /// A line of a per-scene CSV (`eval-planner`'s rows beside its JSON) or of a training log
    /// (`log.jsonl`) that does not read: `ztrs_eval::Error::Line`, naming the file, the line and,
    /// in a CSV, the column.
    #[error(transparent)]
    Line(Box<ztrs_eval::Error>),
    /// Two reports of a `[[paired]]` table that cannot be paired (a scene twice, no scene).
    #[error("{}: paired {a:?} and {b:?}: {source}", spec.display())]
    Paired {
        /// The spec.
        spec: PathBuf,
        /// The first label.
        a: String,
        /// The second label.
        b: String,
        /// Why.
        source: Box<ztrs_eval::Error>,
    },
    /// A learning-curve picture that cannot be drawn or written.
    #[error(transparent)]
    Picture(#[from] ztrs_viz::Error),
    /// The folder of a picture cannot be created.
    #[error("{}: cannot create folder: {source}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
}

/// The crate's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;
