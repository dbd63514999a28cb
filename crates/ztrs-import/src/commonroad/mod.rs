//! CommonRoad XML (2018b and 2020a, plain or gzipped) into scenes.
//!
//! One file yields many samples: every recorded `car` that is present without gaps over
//! [t0 − 2.0 s, t0 + 4.0 s] can be an ego (1.5 s of history for the sample and 0.5 s more for its
//! previous frame), at t0 = first appearance + 2.0 s, then every `t0_spacing_s`. The ego is removed from
//! the agents. Rules and their reasons:
//! - **Time step.** The effective step is measured: the median of (displacement per step) / (speed ×
//!   header step) over moving samples. SinD files say 0.1 s but are sampled at 0.5 s (ratio 5); such a
//!   file is read at the header step times the rounded ratio. Agents are resampled to 10 Hz, linearly in
//!   position and speed, along the shortest arc in heading.
//! - **Ego pose.** CommonRoad positions are box centres; NAVSIM's ego is the Pacifica box (5.176 m,
//!   longer than most recorded cars). With `ego_alignment = "front-bumper"` the Pacifica's front bumper is
//!   put on the recorded car's, so a car waiting at a stop line does not cross it; `"center"` centres the
//!   boxes. Body velocity: vx = the recorded signed speed, vy = 0; ax = recorded acceleration, or the
//!   central difference of the speed where the file has none (SinD); ay = vx × yaw rate (central
//!   difference of the heading).
//! - **Parked cars.** A car that never moves more than `parked_max_displacement_m` and whose recorded
//!   box, or the ego box put on it, is not wholly inside the car lanes at its first t0 is parked at the
//!   kerb, not an ego (SinD has about 80 such cars; cars queueing in a lane stay egos). Any sample whose ego centre is not on a car
//!   lane at t0 is skipped.
//! - **Route.** The lanes the ego centre follows from t0 on (at each tick the containing lane with the
//!   smallest heading error), expanded to their roadblocks (inside intersections: only the connector group
//!   the ego follows), then the lane graph is followed from the t0 lane along successors (preferring
//!   lanes the ego used, then the straightest) for `route_extension_m` beyond the recorded end. The
//!   centre line is the chain's joined lane centre lines. The driving command compares the ego heading
//!   with the centre line's heading 50 m ahead (±0.5 rad).
//! - **Agents.** Every other obstacle that comes within `agent_radius_m` of the ego's t0 position
//!   during the horizon, with its 41 frames (absent frames are `None`).
//! - **Lights.** A light referenced by an incoming lane (or its stop line) governs that lane's connector
//!   successors whose turn its `direction` allows. A connector's turn is the one the file's intersection
//!   lists it under; listed under several (SinD's connector 29, a −92° right turn, is both a left and a
//!   right successor), the turn of its centre line decides (more than 45° either way is a turn) if it is
//!   one of those listed, else the turn is unknown. Colours map to red / red-yellow / yellow / green /
//!   unknown; only red is red (NAVSIM). Groups listed in `ignore_lights_on_right_turns` (SinD, where the
//!   signal does not govern right turns) leave right-turn connectors ungoverned. NGSIM's cycles are
//!   synthetic: its scenes are flagged `lights_scorable = false`.
//! - **Map.** See the `map` module: lanes, connectors, roadblock and intersection unions, stop lines, and
//!   dead ends extended straight by `extend_dead_ends_m` (the maps are cropped just past the recorded area),
//!   and slits in the drivable area narrower than `fill_gaps_narrower_than_m` filled with extra roadblock
//!   pieces (`gap-fill#k`).
//! - **Stop lines.** With a stop-line table (`stop_line_table`, see [`crate::stop_lines`]) a file whose map
//!   digest is in the table gets the connector starts of each listed approach lane moved forward by the
//!   lane's shift: each connector leaving the lane loses its first `shift` metres (so does its red-light
//!   polygon, which TLC and PDM-Closed use) and the lane is extended by the same metres of its
//!   straightest connector; a stop line of the lane moves to the lane's new end. The intersection polygon
//!   is made from the connectors as the file gives them, so the drivable area stays what it was.
//!   Connectors of the same lane that turn start up to a few centimetres beside the lane's new end (a left
//!   turn of radius R is off the straight by shift² / 2R). Approaches whose connectors also leave another
//!   lane, or are shorter than twice the shift, are skipped (`stop-line-not-moved`).

mod map;
mod samples;
mod track;
mod xml;

use crate::error::{Error, Result};
use crate::report::ImportReport;
use crate::stop_lines::StopLineTable;
use serde::Deserialize;
use std::path::Path;
use std::sync::Arc;
use ztrs_scene::{CutRecording, DatasetEntry, Recording};

pub use ztrs_scene::EgoAlignment;

/// Settings of the CommonRoad importer (see `xtask/configs/import.toml`). Values are validated by
/// [`CommonRoadConfig::validate`]; there is no `Default`: experiments state their settings.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CommonRoadConfig {
    /// Seconds between two t0 values of one ego (a positive multiple of 0.1 s).
    pub t0_spacing_s: f64,
    /// Where the ego box sits on the recorded car.
    pub ego_alignment: EgoAlignment,
    /// A car whose samples never leave a circle of this radius (m) around its first one, and whose box is
    /// not wholly inside the car lanes, is parked.
    pub parked_max_displacement_m: f64,
    /// Length (m) by which lanes ending at the map edge are extended straight on (0 = off).
    pub extend_dead_ends_m: f64,
    /// Gaps in the drivable area narrower than this (m) are filled (0 = off): NGSIM's lanelets leave
    /// slits of 2 cm to 2 m between road pieces, which would make a car straddling them off-road.
    pub fill_gaps_narrower_than_m: f64,
    /// Agents that never come closer than this (m) to the ego's position at t0 during the horizon are
    /// left out (NAVSIM sees what its sensors see; its map radius is 100 m).
    pub agent_radius_m: f64,
    /// How far (m) the route continues along the lane graph beyond the recorded future.
    pub route_extension_m: f64,
    /// Data groups (`sind`, `ngsim`, `sumo`, `commonroad`) whose lights do not govern right turns.
    pub ignore_lights_on_right_turns: Vec<String>,
    /// The stop-line table (`crate::stop_lines`), relative to the configuration file; empty: none.
    pub stop_line_table: String,
    /// The physical range every number of a file must lie in (`[commonroad.envelope]`).
    pub envelope: Envelope,
    /// The table itself, read by [`CommonRoadConfig::from_toml_file`] / [`CommonRoadConfig::from_toml_str`]
    /// from `stop_line_table` (or set in code); `None` imports the maps as the files give them.
    #[serde(skip)]
    pub stop_lines: Option<Arc<StopLineTable>>,
}

/// The physical range of every number a CommonRoad file gives (`[commonroad.envelope]`). A value
/// outside is refused where it is read, naming the file, line, element and field: a map point or a
/// file header outside fails the file (with `--skip-bad-files`, a counted skip), an obstacle state or
/// size outside skips that obstacle (`obstacle-bad-state`, `obstacle-bad-shape`). Finite but absurd
/// numbers (a coordinate of 1e200, a time step of 1e9) would otherwise reach the geometry and the
/// planner, where they overflow, allocate without bound or silently score 0.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Envelope {
    /// |x|, |y| of every point and state, m (UTM northings reach 1e7).
    pub max_abs_coordinate_m: f64,
    /// |orientation| of every state, rad (files give headings within a few turns).
    pub max_abs_orientation_rad: f64,
    /// The largest time step of a state or a light cycle (time steps start at 0).
    pub max_time_step: f64,
    /// `timeStepSize`, s.
    pub max_time_step_size_s: f64,
    /// |velocity| of a state and a speed limit, m/s.
    pub max_speed_mps: f64,
    /// |acceleration| of a state, m/s².
    pub max_abs_acceleration_mps2: f64,
    /// Length and width of an obstacle, m.
    pub max_object_size_m: f64,
}

impl Envelope {
    fn validate(&self, path: &Path) -> Result<()> {
        for (field, value) in [
            ("max_abs_coordinate_m", self.max_abs_coordinate_m),
            ("max_abs_orientation_rad", self.max_abs_orientation_rad),
            ("max_time_step", self.max_time_step),
            ("max_time_step_size_s", self.max_time_step_size_s),
            ("max_speed_mps", self.max_speed_mps),
            ("max_abs_acceleration_mps2", self.max_abs_acceleration_mps2),
            ("max_object_size_m", self.max_object_size_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::Config {
                    path: path.to_path_buf(),
                    field: format!("commonroad.envelope.{field}"),
                    reason: "expected a finite number > 0".into(),
                });
            }
        }
        Ok(())
    }
}

/// The part of an import configuration file this importer reads.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    commonroad: CommonRoadConfig,
}

impl ztrs_scene::files::Config for ConfigFile {
    type Error = Error;
    fn validate(&self, path: &Path) -> Result<()> {
        self.commonroad.validate(path)
    }
}

impl CommonRoadConfig {
    /// Reads `[commonroad]` from a TOML file and validates it, with its stop-line table.
    ///
    /// # Errors
    /// [`Error::File`] when the file cannot be read or is not one `[commonroad]` table of known keys
    /// (key, line and column); [`Error::Config`] naming the field of a bad value; both naming the
    /// table file for the stop-line table.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        Self::from_toml_file_without_stop_lines(path)?.with_stop_lines(path)
    }

    /// Reads `[commonroad]` from a TOML file and validates it, leaving its stop-line table unread
    /// (`stop_lines` is `None`): the maps as the files give them, for measuring a new table.
    ///
    /// # Errors
    /// [`Error::File`], [`Error::Config`] naming the field.
    pub fn from_toml_file_without_stop_lines(path: &Path) -> Result<Self> {
        Ok(ztrs_scene::files::read_config::<ConfigFile>(path)?.commonroad)
    }

    /// Parses `[commonroad]` from TOML text and reads its stop-line table (relative to `path`'s folder);
    /// `path` names it in errors.
    ///
    /// # Errors
    /// [`Error::File`] / [`Error::Config`] as [`CommonRoadConfig::from_toml_file`].
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self> {
        ztrs_scene::files::parse_config::<ConfigFile>(text, path)?
            .commonroad
            .with_stop_lines(path)
    }

    /// The config with its stop-line table read (relative to the folder of `path`, the config file),
    /// unless it names none.
    fn with_stop_lines(mut self, path: &Path) -> Result<Self> {
        if !self.stop_line_table.is_empty() {
            let table = path
                .parent()
                .unwrap_or_else(|| Path::new("."))
                .join(&self.stop_line_table);
            self.stop_lines = Some(Arc::new(StopLineTable::from_toml_file(&table)?));
        }
        Ok(self)
    }

    /// Checks every value.
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let fail = |field: &str, reason: &str| {
            Err(Error::Config {
                path: path.to_path_buf(),
                field: format!("commonroad.{field}"),
                reason: reason.into(),
            })
        };
        let ticks = self.t0_spacing_s * 10.0;
        if !(ticks.is_finite() && ticks >= 1.0 && (ticks - ticks.round()).abs() < 1e-9) {
            return fail("t0_spacing_s", "expected a positive multiple of 0.1 s");
        }
        for (field, value) in [
            ("parked_max_displacement_m", self.parked_max_displacement_m),
            ("extend_dead_ends_m", self.extend_dead_ends_m),
            ("route_extension_m", self.route_extension_m),
            ("agent_radius_m", self.agent_radius_m),
            ("fill_gaps_narrower_than_m", self.fill_gaps_narrower_than_m),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return fail(field, "expected a finite number >= 0");
            }
        }
        self.envelope.validate(path)?;
        for group in &self.ignore_lights_on_right_turns {
            if !["sind", "ngsim", "sumo", "commonroad"].contains(&group.as_str()) {
                return fail(
                    "ignore_lights_on_right_turns",
                    "groups are sind, ngsim, sumo, commonroad",
                );
            }
        }
        Ok(())
    }
}

/// The recording of one file, its samples and what the import saw.
pub struct FileImport {
    /// The file as a whole (map, 10 Hz tracks, light timelines), one key per sample (ego, t0, route,
    /// with its previous frame) and the samples cut by the keys; add it to a dataset with
    /// `Dataset::push_cut`.
    pub cut: CutRecording,
    /// Counts and skips.
    pub report: ImportReport,
    /// The data group the file was recognised as (`sind`, `ngsim`, `sumo`, `commonroad`).
    pub group: String,
    /// The time step used, seconds.
    pub dt_s: f64,
    /// The format version of the file.
    pub format_version: String,
}

impl FileImport {
    /// The recording.
    pub fn recording(&self) -> &Arc<Recording> {
        self.cut.recording()
    }

    /// The samples, in order.
    pub fn entries(&self) -> &[DatasetEntry] {
        self.cut.entries()
    }
}

/// Imports one CommonRoad file (`.xml` or `.xml.gz`).
///
/// # Errors
/// [`Error::File`], [`Error::Xml`] (with line and column) or [`Error::Invalid`] (with
/// the line, element and field) when the file cannot be used at all; items that cannot be used are
/// counted as skips in the report instead.
pub fn import_file(path: &Path, config: &CommonRoadConfig) -> Result<FileImport> {
    let text = ztrs_scene::files::read_text(path)?;
    import_str(&text, path, config)
}

/// Imports CommonRoad XML text; `path` names the source in ids and errors.
///
/// # Errors
/// As [`import_file`].
pub fn import_str(text: &str, path: &Path, config: &CommonRoadConfig) -> Result<FileImport> {
    let mut report = ImportReport {
        files: 1,
        ..ImportReport::default()
    };
    let raw = xml::parse(text, path, &config.envelope, &mut report)?;
    samples::build(&raw, path, config, report)
}

#[cfg(test)]
mod tests;
