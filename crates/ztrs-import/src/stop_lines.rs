//! Stop lines where the recordings say drivers stop: a bounded shift of the lane-connector starts per
//! approach lane, measured once over every recording of a map and checked in as a table.
//!
//! The CommonRoad SinD map puts its connector starts (the stop lines) up to 2.8 m behind where recorded
//! drivers stop at red (docs/scene-import.md, "SinD stop lines"). A **rule** ([`StopLineRule`]) turns the
//! stops of [`crate::stop_positions::stop_events`] into one shift per approach lane:
//! - The sample of an approach is the furthest front-bumper position of each of its stops **at red at
//!   the connector start** (not more than [`StopSettings::inside_connector_m`] into the connector), of
//!   vehicles that arrive or leave in view (one standing still over its whole track shows no stopping),
//!   over every recording whose map has the same lane geometry ([`geometry_digest`]) and whose lights are
//!   recorded (`lights_scorable`).
//! - shift = clamp(percentile + margin, 0, max_shift_m), rounded to the centimetre, from the approach's own
//!   stops where it has at least `min_stops_per_approach`, else from the stops of the whole map (the
//!   **pooled** value); a map with fewer than `min_stops_per_map` red stops gets no table entry at all (no
//!   evidence, no change: SUMO's simulated drivers, NGSIM's synthetic light cycles).
//! - Every governed approach lane of a map in the table gets its shift, including approaches without
//!   stops (pooled value). A line never moves backwards.
//!
//! The table ([`StopLineTable`], `xtask/configs/stop-lines.toml`, written by `cargo xtask stop-lines`)
//! records the rule and the evidence it was made from. The CommonRoad importer applies it to every file
//! whose map digest is in it (the geometry change itself is described in the `commonroad` module).
//!
//! [`measure`] makes the table from the recordings under some inputs, as `cargo xtask stop-lines` runs
//! it: the rule read from its file ([`StopLineRule::from_toml_file`]), every file imported without
//! shifts and measured in parallel, the table built, written as TOML with a header saying how it was
//! made; [`MeasuredTable::check`] compares it with a checked-in table, and its `Display` is the
//! per-map summary the command prints.
//!
//! What this module does not do: decide which files are measured (the caller names them) or write the
//! table (the caller does, atomically); it changes no map itself.

use crate::commonroad::{self, CommonRoadConfig};
use crate::error::{Error, Result};
use crate::stop_positions::{StopSettings, approach_lanes, stop_events};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use ztrs_scene::stats::percentile;
use ztrs_scene::{Lane, Progress, Recording};

/// How stop positions become shifts (module doc).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopLineRule {
    /// The quantile of the stop positions that the line must cover, in (0, 1] (0.95 = p95).
    pub percentile: f64,
    /// Metres added to the quantile.
    pub margin_m: f64,
    /// The most a line moves (m).
    pub max_shift_m: f64,
    /// An approach with at least this many red stops gets its own shift; others the map's pooled one.
    pub min_stops_per_approach: usize,
    /// A map with fewer red stops than this is left as it is.
    pub min_stops_per_map: usize,
    /// What a stop is.
    pub stops: StopSettings,
}

impl StopLineRule {
    /// Checks every value; `path` names the file in errors.
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let fail = |field: &str, reason: &str| {
            Err(Error::Config {
                path: path.to_path_buf(),
                field: format!("rule.{field}"),
                reason: reason.into(),
            })
        };
        if !(self.percentile > 0.0 && self.percentile <= 1.0) {
            return fail("percentile", "expected a number in (0, 1]");
        }
        if !(self.margin_m.is_finite() && self.margin_m.abs() <= 10.0) {
            return fail(
                "margin_m",
                "expected a finite number of metres in [-10, 10]",
            );
        }
        if !(self.max_shift_m.is_finite() && (0.0..=10.0).contains(&self.max_shift_m)) {
            return fail("max_shift_m", "expected metres in [0, 10]");
        }
        if self.min_stops_per_approach == 0 {
            return fail("min_stops_per_approach", "expected at least 1");
        }
        if self.min_stops_per_map == 0 {
            return fail("min_stops_per_map", "expected at least 1");
        }
        self.stops.validate().map_err(|e| match e {
            Error::Config { field, reason, .. } => Error::Config {
                path: path.to_path_buf(),
                field: format!("rule.stops.{field}"),
                reason,
            },
            other => other,
        })
    }

    /// The shift for a sample of stop positions (sorted ascending, not empty).
    fn shift(&self, sorted: &[f64]) -> Option<f64> {
        let p = percentile(sorted, self.percentile)?;
        Some(round_cm((p + self.margin_m).clamp(0.0, self.max_shift_m)))
    }
}

/// Which stops a shift comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShiftSource {
    /// The approach's own stops.
    Approach,
    /// The whole map's (the approach has too few).
    Map,
}

/// The shift of one approach lane.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ApproachStopLine {
    /// The approach lane (its connectors start `shift_m` later).
    pub lane: String,
    /// Its red stops at the connector start.
    pub red_stops: usize,
    /// The rule's quantile of their positions (m, to the millimetre); absent without stops.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub percentile_m: Option<f64>,
    /// Metres by which the connector starts move forward.
    pub shift_m: f64,
    /// Whose stops gave the shift.
    pub source: ShiftSource,
}

/// The shifts of one map (one lane geometry).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapStopLines {
    /// The map name of the first file (for people).
    pub name: String,
    /// [`geometry_digest`] of the map as the file gives it.
    pub geometry: String,
    /// Recordings measured.
    pub files: usize,
    /// Red stops at the connector start, all approaches.
    pub red_stops: usize,
    /// The rule's quantile over all of them (m, to the millimetre).
    pub pooled_percentile_m: f64,
    /// The shift of approaches with too few stops.
    pub pooled_shift_m: f64,
    /// Every governed approach lane, by id.
    pub approaches: Vec<ApproachStopLine>,
}

impl MapStopLines {
    /// The shift of an approach lane, if the table has it.
    pub fn shift_m(&self, lane: &str) -> Option<f64> {
        self.approaches
            .iter()
            .find(|a| a.lane == lane)
            .map(|a| a.shift_m)
    }
}

/// The checked-in stop-line table (module doc).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopLineTable {
    /// The rule the shifts were computed with.
    pub rule: StopLineRule,
    /// One entry per lane geometry with enough evidence, by digest.
    #[serde(default)]
    pub maps: Vec<MapStopLines>,
}

/// What one recording contributes to a table.
#[derive(Clone, Debug, PartialEq)]
pub struct FileEvidence {
    /// The recording's source file.
    pub file: String,
    /// Its map name.
    pub map_name: String,
    /// [`geometry_digest`] of its map.
    pub geometry: String,
    /// Its governed approach lanes.
    pub approaches: Vec<String>,
    /// (approach lane, position in m) of every red stop at a connector start (module doc).
    pub red_stops: Vec<(String, f64)>,
}

/// Measures one recording (which must be imported without stop-line shifts). A recording whose lights
/// are not recorded contributes nothing but its map.
///
/// # Errors
/// [`Error::Config`] when the rule's stop settings are invalid.
pub fn file_evidence(recording: &Recording, rule: &StopLineRule) -> Result<FileEvidence> {
    let map = &recording.map;
    let mut evidence = FileEvidence {
        file: recording.source.file.clone(),
        map_name: map.name.clone(),
        geometry: geometry_digest(&map.lanes),
        approaches: approach_lanes(map, &recording.lights),
        red_stops: Vec::new(),
    };
    if !recording.source.lights_scorable {
        return Ok(evidence);
    }
    evidence.red_stops = stop_events(recording, &rule.stops)?
        .into_iter()
        .filter(|e| !e.stationary_whole_track() && e.at_red && !e.inside_connector)
        .map(|e| (e.approach_lane_id, e.position_m))
        .collect();
    Ok(evidence)
}

impl StopLineTable {
    /// The table `rule` gives for the recordings measured in `evidence` (any order: maps are sorted by
    /// digest, approaches by lane id, stops by value).
    pub fn build(rule: &StopLineRule, evidence: &[FileEvidence]) -> StopLineTable {
        let mut by_map: BTreeMap<&str, Vec<&FileEvidence>> = BTreeMap::new();
        for e in evidence {
            by_map.entry(e.geometry.as_str()).or_default().push(e);
        }
        let mut maps = Vec::new();
        for (geometry, mut files) in by_map {
            files.sort_by(|a, b| a.file.cmp(&b.file));
            let mut all: Vec<f64> = Vec::new();
            let mut per_approach: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
            for f in &files {
                for lane in &f.approaches {
                    let _ = per_approach.entry(lane.as_str()).or_default();
                }
                for (lane, position) in &f.red_stops {
                    if position.is_finite() {
                        per_approach
                            .entry(lane.as_str())
                            .or_default()
                            .push(*position);
                        all.push(*position);
                    }
                }
            }
            if all.len() < rule.min_stops_per_map {
                continue;
            }
            all.sort_by(f64::total_cmp);
            let (Some(pooled_percentile), Some(pooled_shift_m)) =
                (percentile(&all, rule.percentile), rule.shift(&all))
            else {
                continue;
            };
            let approaches = per_approach
                .into_iter()
                .map(|(lane, mut stops)| {
                    stops.sort_by(f64::total_cmp);
                    let own = stops.len() >= rule.min_stops_per_approach;
                    ApproachStopLine {
                        lane: lane.to_string(),
                        red_stops: stops.len(),
                        percentile_m: percentile(&stops, rule.percentile).map(round_mm),
                        shift_m: if own {
                            rule.shift(&stops).unwrap_or(pooled_shift_m)
                        } else {
                            pooled_shift_m
                        },
                        source: if own {
                            ShiftSource::Approach
                        } else {
                            ShiftSource::Map
                        },
                    }
                })
                .collect();
            maps.push(MapStopLines {
                name: files[0].map_name.clone(),
                geometry: geometry.to_string(),
                files: files.len(),
                red_stops: all.len(),
                pooled_percentile_m: round_mm(pooled_percentile),
                pooled_shift_m,
                approaches,
            });
        }
        StopLineTable {
            rule: rule.clone(),
            maps,
        }
    }

    /// The entry of a map, by [`geometry_digest`].
    pub fn map(&self, geometry: &str) -> Option<&MapStopLines> {
        self.maps.iter().find(|m| m.geometry == geometry)
    }

    /// Reads and validates a table file.
    ///
    /// # Errors
    /// [`Error::File`] when the file cannot be read or is not a table of known keys (key, line and
    /// column); [`Error::Config`] naming the file and the field of a bad value.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        ztrs_scene::files::read_config(path)
    }

    /// Parses and validates table text; `path` names it in errors.
    ///
    /// # Errors
    /// [`Error::File`] when the text is not a table of known keys; [`Error::Config`] naming the field
    /// of a bad value.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self> {
        ztrs_scene::files::parse_config(text, path)
    }

    /// Checks the rule, that digests are unique, lanes unique within a map and shifts within
    /// [0, `max_shift_m`].
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn validate(&self, path: &Path) -> Result<()> {
        self.rule.validate(path)?;
        let fail = |field: String, reason: &str| {
            Err(Error::Config {
                path: path.to_path_buf(),
                field,
                reason: reason.into(),
            })
        };
        let in_range = |v: f64| v.is_finite() && (0.0..=self.rule.max_shift_m + 1e-9).contains(&v);
        for (i, map) in self.maps.iter().enumerate() {
            if self.maps[..i].iter().any(|m| m.geometry == map.geometry) {
                return fail(format!("maps[{i}].geometry"), "a map digest appears twice");
            }
            if !in_range(map.pooled_shift_m) {
                return fail(
                    format!("maps[{i}].pooled_shift_m"),
                    "expected metres in [0, rule.max_shift_m]",
                );
            }
            for (j, approach) in map.approaches.iter().enumerate() {
                if map.approaches[..j].iter().any(|a| a.lane == approach.lane) {
                    return fail(
                        format!("maps[{i}].approaches[{j}].lane"),
                        "a lane appears twice in one map",
                    );
                }
                if !in_range(approach.shift_m) {
                    return fail(
                        format!("maps[{i}].approaches[{j}].shift_m"),
                        "expected metres in [0, rule.max_shift_m]",
                    );
                }
            }
        }
        Ok(())
    }

    /// The table as TOML, after a comment saying how it was made.
    ///
    /// # Errors
    /// [`Error::Config`] if it cannot be written as TOML (not expected).
    pub fn to_toml_string(&self, header: &str) -> Result<String> {
        let body = toml::to_string(self).map_err(|e| Error::Config {
            path: "stop-line table".into(),
            field: "stop-line table".into(),
            reason: e.to_string(),
        })?;
        let mut out = String::new();
        for line in header.lines() {
            out.push_str("# ");
            out.push_str(line);
            out.push('\n');
        }
        out.push('\n');
        out.push_str(&body);
        Ok(out)
    }
}

impl ztrs_scene::files::Config for StopLineTable {
    type Error = Error;
    fn validate(&self, path: &Path) -> Result<()> {
        StopLineTable::validate(self, path)
    }
}

/// The rule file of [`measure`] (`xtask/configs/stop-line-rule.toml`): one `[rule]` table.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RuleFile {
    rule: StopLineRule,
}

impl ztrs_scene::files::Config for RuleFile {
    type Error = Error;
    fn validate(&self, path: &Path) -> Result<()> {
        self.rule.validate(path)
    }
}

impl StopLineRule {
    /// Reads the `[rule]` table of a TOML file (`ztrs_scene::files::read_config`) and validates it.
    ///
    /// # Errors
    /// [`Error::File`] when the file cannot be read or is not one `[rule]` table of known keys;
    /// [`Error::Config`] naming the field of a bad value.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        Ok(ztrs_scene::files::read_config::<RuleFile>(path)?.rule)
    }
}

/// What [`measure`] measures.
#[derive(Clone, Debug)]
pub struct MeasureOptions {
    /// CommonRoad files or folders ([`crate::commonroad_files`]).
    pub commonroad: Vec<PathBuf>,
    /// The rule file (TOML with a `[rule]` table); its name goes into the table's header.
    pub rule: PathBuf,
    /// The import settings (a `[commonroad]` table); their own stop-line table is not applied while
    /// measuring.
    pub config: PathBuf,
}

/// The table the rule gives on the files measured, and its TOML text.
#[derive(Clone, Debug, PartialEq)]
pub struct MeasuredTable {
    /// The CommonRoad files measured.
    pub files: usize,
    /// The table.
    pub table: StopLineTable,
    /// The table as the checked-in file holds it: a header saying how it was made, then the TOML.
    pub toml: String,
}

/// Measures the red stops of every CommonRoad file under `options.commonroad` (imported without
/// shifts, in parallel) and builds the table of the rule in `options.rule` (module doc).
///
/// # Errors
/// [`Error::File`] / [`Error::Config`] for the rule or the import settings; [`Error::NoFiles`] when no
/// CommonRoad file is under the inputs; the first error of a file that cannot be imported or measured.
pub fn measure(options: &MeasureOptions, progress: &dyn Progress) -> Result<MeasuredTable> {
    let rule = StopLineRule::from_toml_file(&options.rule)?;
    let config = CommonRoadConfig::from_toml_file_without_stop_lines(&options.config)?;
    let files = crate::commonroad_files(&options.commonroad)?;
    if files.is_empty() {
        return Err(Error::NoFiles {
            inputs: options.commonroad.clone(),
        });
    }
    let task = progress.task("stop lines", files.len() as u64);
    let evidence: Vec<FileEvidence> = files
        .par_iter()
        .map(|path| {
            let import = commonroad::import_file(path, &config)?;
            let e = file_evidence(import.recording(), &rule)?;
            task.advance(1);
            Ok(e)
        })
        .collect::<Result<_>>()?;
    task.finish();
    let table = StopLineTable::build(&rule, &evidence);
    let header = format!(
        "Stop-line table: one shift (m) of the connector starts per governed approach lane, per map\n\
         (ztrs_import::stop_lines). Generated by `cargo xtask stop-lines` from {} CommonRoad files; do not edit:\n\
         change the rule in {} and regenerate. Maps with fewer than {} red stops are not listed.",
        files.len(),
        options
            .rule
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
        rule.min_stops_per_map,
    );
    let toml = table.to_toml_string(&header)?;
    Ok(MeasuredTable {
        files: files.len(),
        table,
        toml,
    })
}

impl MeasuredTable {
    /// Checks that the table file at `path` is exactly what the rule gives on these files.
    ///
    /// # Errors
    /// [`Error::File`] when it cannot be read; [`Error::Stale`] when it differs.
    pub fn check(&self, path: &Path) -> Result<()> {
        if ztrs_scene::files::read_text(path)? != self.toml {
            return Err(Error::Stale {
                path: path.to_path_buf(),
            });
        }
        Ok(())
    }
}

/// Per map: its red stops, pooled quantile and shift, then a Markdown table of its approaches.
impl fmt::Display for MeasuredTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for map in &self.table.maps {
            writeln!(
                f,
                "map {} ({}, {} files): {} red stops, pooled quantile {:.2} m -> shift {:.2} m\n",
                map.geometry,
                map.name,
                map.files,
                map.red_stops,
                map.pooled_percentile_m,
                map.pooled_shift_m
            )?;
            writeln!(
                f,
                "| approach | red stops | quantile (m) | shift (m) | from |"
            )?;
            writeln!(f, "|---|---|---|---|---|")?;
            for a in &map.approaches {
                writeln!(
                    f,
                    "| {} | {} | {} | {:.2} | {} |",
                    a.lane,
                    a.red_stops,
                    a.percentile_m
                        .map_or_else(|| "-".into(), |p| format!("{p:.2}")),
                    a.shift_m,
                    match a.source {
                        ShiftSource::Approach => "approach",
                        ShiftSource::Map => "map",
                    }
                )?;
            }
            writeln!(f)?;
        }
        if self.table.maps.is_empty() {
            writeln!(f, "no map has enough red stops: the table is empty")?;
        }
        Ok(())
    }
}

/// A digest of a map's lane geometry: lane ids and centre lines to the centimetre, lanes in id order
/// (FNV-1a, 16 hex digits). Files of the same intersection share it.
pub fn geometry_digest(lanes: &[Lane]) -> String {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            hash ^= u64::from(*b);
            hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
    };
    let mut sorted: Vec<&Lane> = lanes.iter().collect();
    sorted.sort_by(|a, b| a.id.cmp(&b.id));
    for lane in sorted {
        eat(lane.id.as_bytes());
        for p in &lane.centerline {
            eat(&((p[0] * 100.0).round() as i64).to_le_bytes());
            eat(&((p[1] * 100.0).round() as i64).to_le_bytes());
        }
    }
    format!("{hash:016x}")
}

fn round_cm(v: f64) -> f64 {
    (v * 100.0).round() / 100.0
}

fn round_mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

#[cfg(test)]
#[path = "stop_lines_tests.rs"]
mod tests;
