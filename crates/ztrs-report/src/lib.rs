//! Results tables and report documents made from the commands' typed reports: `eval-planner` reports
//! side by side ([`reports_markdown`], `cargo xtask compare-planners a.json b.json`), and the document
//! of a results spec ([`Spec`], [`document`]: docs/results.md, docs/results-longtail.md,
//! docs/results-closed-loop.md and the pipeline's report, `compare-planners --spec`) with its main
//! table and per-group tables, extra tables by label, paired differences on the same scenes, two-stage
//! and closed-loop tables, the training-signal census, learning-curve PNGs and included Markdown.
//!
//! Every input is read through its producer's type ([`inputs`]): [`ztrs_eval::ReportFile`] (a
//! two-stage table requires its two-stage part), [`ztrs_closedloop::RunReport`], a run folder's
//! [`ztrs_eval::RunSummary`] and [`ztrs_eval::LogRow`]s ([`Run`]), the per-scene CSV
//! ([`scene_scores`], through [`ztrs_eval::parse_rows_csv`]); a missing field is an error naming the
//! file.
//!
//! What it does not do: compute any score (the reports carry them; the paired bootstrap is
//! `ztrs_eval::PairedDifference`), evaluate planners, train, or parse command lines (that is
//! `cargo xtask compare-planners`).

mod compare;
mod document;
mod error;
pub mod inputs;
pub mod spec;

pub use compare::{CompareOptions, Comparison, compare, reports_markdown};
pub use document::{document, relative};
pub use error::{Error, Result};
pub use inputs::{Run, read_log, scene_scores};
pub use spec::{ClosedLoopSpec, CurvesSpec, PairedSpec, ReportSpec, Spec, TableSpec};

#[cfg(test)]
mod tests;
