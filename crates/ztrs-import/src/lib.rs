//! Importers from real-data formats into [`ztrs_scene`] scenes.
//!
//! - [`commonroad`]: CommonRoad XML (2018b and 2020a, plain or gzipped): lanelets become lane, lane
//!   connector, roadblock and intersection polygons with their graph; every recorded car that is present
//!   long enough becomes an ego at deterministic t0 values ([`commonroad::CommonRoadConfig`]); agents are
//!   resampled to 10 Hz; traffic-light cycles become per-frame states of the lane connectors.
//! - [`stop_positions`]: evidence for stop lines, not part of the import: where recorded vehicles stop at
//!   red relative to the connector starts, and whether a scene's ego starts over a red connector.
//! - [`stop_lines`]: the rule that turns that evidence into a per-approach shift of the connector starts,
//!   and the checked-in table of those shifts that the CommonRoad importer applies; [`stop_lines::measure`]
//!   makes the table from the recordings (`cargo xtask stop-lines`, with its `--check`).
//! - [`stop_report`]: the statistics of that evidence over many recordings (percentiles per approach
//!   and per map, the egos that start over a red connector) as a typed report with its Markdown and the
//!   series of its two histograms (`cargo xtask stop-positions`).
//! - [`import`]: a whole import into one dataset (`cargo xtask import`): the CommonRoad files under the
//!   inputs ([`commonroad_files`], a sorted walk) imported in parallel and merged in file order, whole
//!   scenes read elsewhere ([`Snapshot`]: the conformance cases) after them, and the [`ImportSummary`];
//!   [`command`] is `cargo xtask import` as a function: the conformance cases read through
//!   `ztrs-conformance` into snapshots ([`command::conformance_snapshots`]), the dataset and its
//!   summary written.
//!
//! Bad input gives an [`Error`] naming the file, the line, the element and the field, or a counted
//! [`Skip`] with its reason; never a panic and never a silently wrong scene.
//!
//! Long jobs report progress through `ztrs_scene::Progress`; files are found with
//! `ztrs_scene::files::collect_files` and read with `ztrs_scene::files::read_text` (plain or gzipped).
//!
//! What this crate does not do: parse the EPDMS conformance cases (that is `ztrs-conformance`, which
//! also gives their scenes); score, plan or draw (the histograms of [`stop_report`] are drawn by the
//! caller); draw progress bars (that is the `xtask` driver).

pub mod command;
pub mod commonroad;
mod dataset;
mod error;
mod report;
pub mod stop_lines;
pub mod stop_positions;
pub mod stop_report;

pub use command::{ImportCommand, Imported};
pub use dataset::{GroupCounts, ImportOptions, ImportSummary, Snapshot, commonroad_files, import};
pub use error::{Error, Result};
pub use report::{ImportReport, Skip};
