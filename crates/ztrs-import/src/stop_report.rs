//! The stop-position evidence over many recordings, as `cargo xtask stop-positions` reports it: where
//! recorded vehicles stop at red relative to the lane-connector starts ([`crate::stop_positions`]), in
//! percentiles ([`Stats`]) over all maps, per turn, per map and per approach lane; light timing (move-off
//! against the end of red); and how many scenes start with the ego already over a red on-route connector
//! ([`crate::stop_positions::ego_over_red_at_t0`]). [`run`] measures the files in parallel and returns
//! the typed [`StopReport`] (the JSON report); its `Display` is the Markdown summary, and
//! [`StopReport::stops_plot`] / [`StopReport::ego_plot`] are the series of its two histograms.
//!
//! Stops of vehicles stopped over their whole track are counted, then left out of every statistic (the
//! module doc of `stop_positions`). By default the maps are imported with the stop-line table of the
//! import settings (positions relative to the moved starts); [`StopReportOptions::unshifted`] measures
//! against the starts the files give.
//!
//! What this module does not do: draw (the caller turns a [`Plot`] into a picture) or write files.

use crate::commonroad::{self, CommonRoadConfig};
use crate::error::Result;
use crate::stop_lines::geometry_digest;
use crate::stop_positions::{StopEvent, StopSettings, ego_over_red_at_t0, stop_events};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use ztrs_scene::stats::percentile;
use ztrs_scene::{Progress, TICK_S, TurnDirection};

/// What [`run`] measures.
#[derive(Clone, Debug)]
pub struct StopReportOptions {
    /// CommonRoad files or folders ([`crate::commonroad_files`]).
    pub commonroad: Vec<PathBuf>,
    /// The import settings (TOML with a `[commonroad]` table).
    pub config: PathBuf,
    /// What a stop is.
    pub settings: StopSettings,
    /// Measure against the connector starts as the files give them (without the stop-line table of
    /// `config`): the evidence the table is made from.
    pub unshifted: bool,
}

/// Percentiles of a sample (its finite values).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stats {
    /// Finite values.
    pub count: usize,
    /// 5th percentile.
    pub p5: Option<f64>,
    /// Median.
    pub p50: Option<f64>,
    /// 95th percentile.
    pub p95: Option<f64>,
    /// 99th percentile.
    pub p99: Option<f64>,
    /// Largest value.
    pub max: Option<f64>,
}

impl Stats {
    /// The statistics of the finite values among `values` (`None` fields for none).
    pub fn of(values: impl IntoIterator<Item = f64>) -> Stats {
        let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        Stats {
            count: v.len(),
            p5: percentile(&v, 0.05),
            p50: percentile(&v, 0.5),
            p95: percentile(&v, 0.95),
            p99: percentile(&v, 0.99),
            max: v.last().copied(),
        }
    }
}

/// The stops of one approach lane.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ApproachSummary {
    /// The approach lane.
    pub approach_lane_id: String,
    /// The connectors its stops were put on, sorted.
    pub connectors: Vec<String>,
    /// Red stops at the connector start (not inside a connector): their positions.
    pub at_start: Stats,
    /// Stops inside a connector.
    pub inside_connector: usize,
    /// Front-of-queue red stops: seconds from the end of red to moving off.
    pub move_off_after_red_end_s: Stats,
}

/// The stops of one map (one lane geometry).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapSummary {
    /// A digest of the lane geometry (lane ids and centre lines to the centimetre).
    pub geometry: String,
    /// The recordings of this map.
    pub files: Vec<String>,
    /// Red stops at the connector start, all approaches.
    pub at_start: Stats,
    /// Per approach lane, by id.
    pub approaches: Vec<ApproachSummary>,
}

/// A scene whose ego box overlaps a red on-route connector (the first such connector).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EgoOverRed {
    /// The scene.
    pub scene_id: String,
    /// Its recording's source file.
    pub file: String,
    /// The connector.
    pub connector_id: String,
    /// Its turn.
    pub turn: TurnDirection,
    /// The first frame (0..=40) at which its light is red.
    pub first_red_frame: usize,
    /// How far (m) the ego's front bumper is past the connector start.
    pub front_bumper_past_start_m: f64,
}

/// [`StopReport::connector_starts`] with the stop-line table applied.
pub const MOVED_STARTS: &str = "moved by the stop-line table";
/// [`StopReport::connector_starts`] without it.
pub const FILE_STARTS: &str = "as the files give them";

/// The report of [`run`] (the JSON file; `Display` is its Markdown summary).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopReport {
    /// What a stop is.
    pub settings: StopSettings,
    /// [`FILE_STARTS`], or [`MOVED_STARTS`].
    pub connector_starts: String,
    /// Recordings measured.
    pub files: usize,
    /// Stops of vehicles stopped over their whole track (left out of everything below).
    pub stationary_whole_track: usize,
    /// Every other stop at an approach, by (at red, inside a connector).
    pub stops: BTreeMap<String, usize>,
    /// Red stops at the connector start, all maps.
    pub at_start: Stats,
    /// The same by turn.
    pub at_start_by_turn: BTreeMap<String, Stats>,
    /// Red stops at the connector start whose connector was inferred (the car never moves on in view).
    pub at_start_inferred_connector: usize,
    /// Stops more than `inside_connector_m` into a connector, by turn and light (red / not red).
    pub inside_connector: BTreeMap<String, usize>,
    /// Red stops inside a connector by the light when the vehicle crossed the connector start (`none`:
    /// already past it when its track starts).
    pub inside_connector_red_by_light_at_entry: BTreeMap<String, usize>,
    /// Front-of-queue red stops (position > -3 m): seconds from the end of red to moving off (negative:
    /// moved off before the light left red).
    pub move_off_after_red_end_s: Stats,
    /// Front-of-queue red stops that moved off more than 1 s before the end of red.
    pub moved_off_more_than_1s_before_red_end: usize,
    /// Per map geometry, by digest.
    pub maps: Vec<MapSummary>,
    /// Scenes whose lights are scorable.
    pub scenes: usize,
    /// Scenes whose ego box at t0 intersects an on-route connector red at frame 0.
    pub scenes_ego_over_red: usize,
    /// `scenes_ego_over_red / scenes` (0 without scenes).
    pub ego_over_red_share: f64,
    /// ... of them with the front bumper at most `inside_connector_m` past the start (a stop-line matter).
    pub scenes_ego_over_red_at_start: usize,
    /// Scenes with the ego over a red connector at t0 whose front bumper is at most this far (m) past the
    /// connector start, for shifts of 0.5 to 4 m.
    pub scenes_ego_over_red_within: BTreeMap<String, usize>,
    /// Scenes whose ego box at t0 intersects an on-route connector red at a later frame only (standing
    /// still fails then too).
    pub scenes_ego_over_later_red: usize,
    /// How far the front bumper is past the start, over the scenes red at frame 0.
    pub ego_front_bumper_past_start: Stats,
    /// Every scene with the ego over a red connector.
    pub ego_over_red: Vec<EgoOverRed>,
    /// Every stop at red.
    pub events: Vec<StopEvent>,
}

/// A histogram for the caller to draw (this crate draws nothing): the fields of `ztrs_viz::Histogram`.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// Drawn above the plot.
    pub title: String,
    /// Under the x axis.
    pub x_label: String,
    /// Above the y axis.
    pub y_label: String,
    /// Left edge of the first bin.
    pub x_min: f64,
    /// Right edge of the last bin.
    pub x_max: f64,
    /// Bin width.
    pub bin_width: f64,
    /// Stacked series, bottom first: one per turn with values, in [`TURN_COLOURS`] order.
    pub series: Vec<PlotSeries>,
    /// Vertical lines at these x values, with a label.
    pub markers: Vec<(f64, String)>,
}

/// One stacked series of a [`Plot`].
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSeries {
    /// The legend entry.
    pub label: String,
    /// Opaque RGB colour.
    pub rgb: [u8; 3],
    /// The values.
    pub values: Vec<f64>,
}

/// The turns in the order the plots stack them, with their colours.
pub const TURN_COLOURS: [(TurnDirection, [u8; 3]); 4] = [
    (TurnDirection::Straight, [0x2f, 0x6f, 0xd0]),
    (TurnDirection::Left, [0xe0, 0x8a, 0x1e]),
    (TurnDirection::Right, [0x3a, 0xa6, 0x5a]),
    (TurnDirection::Unknown, [0x90, 0x90, 0x90]),
];

fn turn_name(turn: TurnDirection) -> &'static str {
    match turn {
        TurnDirection::Left => "left",
        TurnDirection::Straight => "straight",
        TurnDirection::Right => "right",
        TurnDirection::Unknown => "unknown",
    }
}

/// What one recording gives.
struct FileResult {
    file: String,
    geometry: String,
    events: Vec<StopEvent>,
    scenes: usize,
    over_red: Vec<EgoOverRed>,
}

fn measure(path: &Path, config: &CommonRoadConfig, settings: &StopSettings) -> Result<FileResult> {
    let import = commonroad::import_file(path, config)?;
    let recording = import.recording();
    let events = stop_events(recording, settings)?;
    let mut scenes = 0;
    let mut over_red = Vec::new();
    for entry in import.entries() {
        let scene = &entry.scene;
        if !scene.source.lights_scorable {
            continue;
        }
        scenes += 1;
        if let Some(first) = ego_over_red_at_t0(scene).into_iter().next() {
            over_red.push(EgoOverRed {
                scene_id: scene.id.clone(),
                file: scene.source.file.clone(),
                connector_id: first.connector_id,
                turn: first.turn,
                first_red_frame: first.first_red_frame,
                front_bumper_past_start_m: first.front_bumper_past_start_m,
            });
        }
    }
    Ok(FileResult {
        file: recording.source.file.clone(),
        geometry: geometry_digest(&recording.map.lanes),
        events,
        scenes,
        over_red,
    })
}

/// A front-of-queue red stop at the connector start (front bumper past -3 m): seconds from the end of
/// red to moving off.
fn move_off_offset(e: &StopEvent) -> Option<f64> {
    if !e.at_red || e.inside_connector || e.position_m <= -3.0 {
        return None;
    }
    Some((e.move_off_tick? - e.red_end_tick?) as f64 * TICK_S)
}

/// Measures every CommonRoad file under `options.commonroad` (in parallel) and summarises (module doc).
///
/// # Errors
/// [`crate::Error::File`] / [`crate::Error::Config`] for the settings; the first error of a file that
/// cannot be imported.
pub fn run(options: &StopReportOptions, progress: &dyn Progress) -> Result<StopReport> {
    let mut config = CommonRoadConfig::from_toml_file(&options.config)?;
    if options.unshifted {
        config.stop_lines = None;
    }
    let settings = options.settings;
    settings.validate()?;
    let files = crate::commonroad_files(&options.commonroad)?;
    let task = progress.task("stop positions", files.len() as u64);
    let results: Vec<FileResult> = files
        .par_iter()
        .map(|path| {
            let r = measure(path, &config, &settings);
            task.advance(1);
            r
        })
        .collect::<Result<_>>()?;
    task.finish();
    let connector_starts = if config.stop_lines.is_some() {
        MOVED_STARTS
    } else {
        FILE_STARTS
    };
    Ok(summarise(settings, connector_starts, files.len(), results))
}

/// The per-map summaries of `events`, each recording's map given by `geometry_of` (file → digest).
fn map_summaries(events: &[StopEvent], geometry_of: &BTreeMap<String, String>) -> Vec<MapSummary> {
    let mut maps_files: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (file, g) in geometry_of {
        maps_files.entry(g.clone()).or_default().push(file.clone());
    }
    let mut maps = Vec::new();
    for (geometry, files_of_map) in maps_files {
        let of_map: Vec<&StopEvent> = events
            .iter()
            .filter(|e| geometry_of.get(&e.file) == Some(&geometry))
            .collect();
        let mut approaches: BTreeMap<String, Vec<&StopEvent>> = BTreeMap::new();
        for e in &of_map {
            approaches
                .entry(e.approach_lane_id.clone())
                .or_default()
                .push(e);
        }
        let approaches = approaches
            .into_iter()
            .map(|(id, es)| {
                let mut connectors: Vec<String> =
                    es.iter().map(|e| e.connector_id.clone()).collect();
                connectors.sort();
                connectors.dedup();
                ApproachSummary {
                    approach_lane_id: id,
                    connectors,
                    at_start: Stats::of(
                        es.iter()
                            .filter(|e| e.at_red && !e.inside_connector)
                            .map(|e| e.position_m),
                    ),
                    inside_connector: es.iter().filter(|e| e.inside_connector).count(),
                    move_off_after_red_end_s: Stats::of(
                        es.iter().filter_map(|e| move_off_offset(e)),
                    ),
                }
            })
            .collect();
        maps.push(MapSummary {
            geometry,
            files: files_of_map,
            at_start: Stats::of(
                of_map
                    .iter()
                    .filter(|e| e.at_red && !e.inside_connector)
                    .map(|e| e.position_m),
            ),
            approaches,
        });
    }
    maps
}

/// The report of the measured files (in file order).
fn summarise(
    settings: StopSettings,
    connector_starts: &str,
    files: usize,
    results: Vec<FileResult>,
) -> StopReport {
    let mut events: Vec<StopEvent> = Vec::new();
    let mut geometry_of: BTreeMap<String, String> = BTreeMap::new();
    let mut ego_over_red = Vec::new();
    let mut scenes = 0;
    for r in results {
        let _ = geometry_of.insert(r.file.clone(), r.geometry);
        events.extend(r.events);
        ego_over_red.extend(r.over_red);
        scenes += r.scenes;
    }
    // A vehicle stopped over its whole track shows no stopping behaviour (module doc of
    // `stop_positions`): counted, then left out.
    let stationary = events.iter().filter(|e| e.stationary_whole_track()).count();
    events.retain(|e| !e.stationary_whole_track());
    let mut stops: BTreeMap<String, usize> = BTreeMap::new();
    let mut inside_connector: BTreeMap<String, usize> = BTreeMap::new();
    for e in &events {
        let light = if e.at_red { "red" } else { "not-red" };
        let place = if e.inside_connector {
            "inside-connector"
        } else {
            "at-start"
        };
        *stops.entry(format!("{light}/{place}")).or_default() += 1;
        if e.inside_connector {
            *inside_connector
                .entry(format!("{}/{light}", turn_name(e.turn)))
                .or_default() += 1;
        }
    }
    let red_at_start: Vec<&StopEvent> = events
        .iter()
        .filter(|e| e.at_red && !e.inside_connector)
        .collect();
    let mut at_start_by_turn = BTreeMap::new();
    for (turn, _) in TURN_COLOURS {
        let s = Stats::of(
            red_at_start
                .iter()
                .filter(|e| e.turn == turn)
                .map(|e| e.position_m),
        );
        if s.count > 0 {
            let _ = at_start_by_turn.insert(turn_name(turn).to_string(), s);
        }
    }
    let offsets: Vec<f64> = red_at_start
        .iter()
        .filter_map(|e| move_off_offset(e))
        .collect();
    let maps = map_summaries(&events, &geometry_of);
    let mut by_light_at_entry: BTreeMap<String, usize> = BTreeMap::new();
    for e in events.iter().filter(|e| e.at_red && e.inside_connector) {
        let key = e
            .light_at_entry
            .map_or_else(|| "none".to_string(), |l| format!("{l:?}").to_lowercase());
        *by_light_at_entry.entry(key).or_default() += 1;
    }
    let at_frame_0: Vec<&EgoOverRed> = ego_over_red
        .iter()
        .filter(|e| e.first_red_frame == 0)
        .collect();
    let within = |shift: f64| {
        at_frame_0
            .iter()
            .filter(|e| e.front_bumper_past_start_m <= shift)
            .count()
    };
    StopReport {
        settings,
        connector_starts: connector_starts.to_string(),
        files,
        stationary_whole_track: stationary,
        stops,
        at_start: Stats::of(red_at_start.iter().map(|e| e.position_m)),
        at_start_by_turn,
        at_start_inferred_connector: red_at_start.iter().filter(|e| !e.connector_taken).count(),
        inside_connector,
        inside_connector_red_by_light_at_entry: by_light_at_entry,
        moved_off_more_than_1s_before_red_end: offsets.iter().filter(|&&v| v < -1.0).count(),
        move_off_after_red_end_s: Stats::of(offsets.iter().copied()),
        maps,
        scenes,
        scenes_ego_over_red: at_frame_0.len(),
        ego_over_red_share: if scenes > 0 {
            at_frame_0.len() as f64 / scenes as f64
        } else {
            0.0
        },
        scenes_ego_over_red_at_start: within(settings.inside_connector_m),
        scenes_ego_over_red_within: (1..=8)
            .map(|k| {
                let shift = 0.5 * f64::from(k);
                (format!("{shift:.1}"), within(shift))
            })
            .collect(),
        scenes_ego_over_later_red: ego_over_red.len() - at_frame_0.len(),
        ego_front_bumper_past_start: Stats::of(
            at_frame_0.iter().map(|e| e.front_bumper_past_start_m),
        ),
        ego_over_red,
        events: events.into_iter().filter(|e| e.at_red).collect(),
    }
}

fn by_turn(values: &[(TurnDirection, f64)]) -> Vec<PlotSeries> {
    TURN_COLOURS
        .iter()
        .map(|&(turn, rgb)| PlotSeries {
            label: format!("{} turn", turn_name(turn)),
            rgb,
            values: values
                .iter()
                .filter(|(t, _)| *t == turn)
                .map(|(_, v)| *v)
                .collect(),
        })
        .filter(|s| !s.values.is_empty())
        .collect()
}

impl StopReport {
    /// How the plot titles name the connector starts.
    fn starts(&self) -> &'static str {
        if self.connector_starts == MOVED_STARTS {
            "moved stop lines"
        } else {
            "stop lines of the files"
        }
    }

    /// The histogram of the stop positions at red, stacked by turn (1200 × 640 in the command).
    pub fn stops_plot(&self) -> Plot {
        let values: Vec<(TurnDirection, f64)> =
            self.events.iter().map(|e| (e.turn, e.position_m)).collect();
        Plot {
            title: format!(
                "SinD: vehicles stopping at red, {} stops (outside -12..+8 m in the edge bins), {}",
                values.len(),
                self.starts()
            ),
            x_label: "front bumper relative to the connector start (m)".into(),
            y_label: "stops per 0.25 m".into(),
            x_min: -12.0,
            x_max: 8.0,
            bin_width: 0.25,
            series: by_turn(&values),
            markers: vec![(0.0, "connector start".into())],
        }
    }

    /// The histogram of how far the ego's front bumper is past a red connector it overlaps at t0,
    /// stacked by turn.
    pub fn ego_plot(&self) -> Plot {
        let values: Vec<(TurnDirection, f64)> = self
            .ego_over_red
            .iter()
            .filter(|e| e.first_red_frame == 0)
            .map(|e| (e.turn, e.front_bumper_past_start_m))
            .collect();
        Plot {
            title: format!(
                "SinD: ego box over a red route connector at t0: {} / {} scenes (>12 m: last bin), {}",
                self.scenes_ego_over_red,
                self.scenes,
                self.starts()
            ),
            x_label: "ego front bumper past the connector start (m)".into(),
            y_label: "scenes per 0.25 m".into(),
            x_min: -2.0,
            x_max: 12.0,
            bin_width: 0.25,
            series: by_turn(&values),
            markers: vec![(0.0, "connector start".into())],
        }
    }
}

fn fmt_value(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.2}"))
}

fn stats_row(f: &mut fmt::Formatter<'_>, name: &str, s: &Stats) -> fmt::Result {
    writeln!(
        f,
        "| {name} | {} | {} | {} | {} | {} | {} |",
        s.count,
        fmt_value(s.p5),
        fmt_value(s.p50),
        fmt_value(s.p95),
        fmt_value(s.p99),
        fmt_value(s.max)
    )
}

const STATS_HEADER: &str = "| | n | p5 | p50 | p95 | p99 | max |\n|---|---|---|---|---|---|---|\n";

/// The Markdown summary (`<json>.md`, and what the command prints).
impl fmt::Display for StopReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "# Stop positions at red\n")?;
        writeln!(
            f,
            "{} files, settings {:?}. Positions: front bumper, metres along the lane relative to the \
             connector start (negative = before it); connector starts: {}.\n",
            self.files, self.settings, self.connector_starts
        )?;
        writeln!(
            f,
            "Stops by (light, place): {:?}; left out: {} stops of vehicles stopped over their whole track.\n",
            self.stops, self.stationary_whole_track
        )?;
        writeln!(f, "## Red stops at the connector start\n")?;
        f.write_str(STATS_HEADER)?;
        stats_row(f, "all", &self.at_start)?;
        for (turn, s) in &self.at_start_by_turn {
            stats_row(f, turn, s)?;
        }
        writeln!(
            f,
            "\n{} of them with an inferred connector (the car never moves on in view).\n",
            self.at_start_inferred_connector
        )?;
        writeln!(f, "## Per map and approach\n")?;
        for map in &self.maps {
            writeln!(f, "### map {} ({} files)\n", map.geometry, map.files.len())?;
            f.write_str(STATS_HEADER)?;
            stats_row(f, "all", &map.at_start)?;
            for a in &map.approaches {
                let name = format!(
                    "{} -> {} (inside: {}; move-off − end of red p50 {} s)",
                    a.approach_lane_id,
                    a.connectors.join(","),
                    a.inside_connector,
                    fmt_value(a.move_off_after_red_end_s.p50)
                );
                stats_row(f, &name, &a.at_start)?;
            }
            writeln!(f)?;
        }
        writeln!(f, "## Stops inside a connector\n")?;
        writeln!(f, "{:?}\n", self.inside_connector)?;
        writeln!(
            f,
            "Red ones by the light when they crossed the connector start: {:?}\n",
            self.inside_connector_red_by_light_at_entry
        )?;
        writeln!(f, "## Light timing\n")?;
        f.write_str(STATS_HEADER)?;
        stats_row(
            f,
            "move-off − end of red (s)",
            &self.move_off_after_red_end_s,
        )?;
        writeln!(
            f,
            "\n{} front-of-queue stops moved off more than 1 s before the end of red.\n",
            self.moved_off_more_than_1s_before_red_end
        )?;
        writeln!(f, "## Ego over a red on-route connector at t0\n")?;
        writeln!(
            f,
            "Red at t0: {} of {} scenes with scorable lights ({:.2} %), {} of them with the front bumper \
             at most {} m past the connector start; red later in the horizon only: {} more.\n",
            self.scenes_ego_over_red,
            self.scenes,
            100.0 * self.ego_over_red_share,
            self.scenes_ego_over_red_at_start,
            self.settings.inside_connector_m,
            self.scenes_ego_over_later_red
        )?;
        writeln!(
            f,
            "Of them with the front bumper at most x m past the start: {:?}\n",
            self.scenes_ego_over_red_within
        )?;
        f.write_str(STATS_HEADER)?;
        stats_row(
            f,
            "front bumper past start (m)",
            &self.ego_front_bumper_past_start,
        )
    }
}

#[cfg(test)]
#[path = "stop_report_tests.rs"]
mod tests;
