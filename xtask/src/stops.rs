//! `cargo xtask stop-positions`: where recorded vehicles stop at red, relative to the lane-connector
//! starts of the imported maps (`ztrs_import::stop_positions`), and how many scenes start with the ego
//! already over a red on-route connector. Evidence for the stop-line rule; changes no import output. By
//! default the maps are imported with the stop-line table of `--config` (positions relative to the moved
//! starts); `--unshifted` measures against the starts the files give.

use crate::util::with_suffix;
use crate::util::{commonroad_files, progress, write_json};
use anyhow::{Context, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use ztrs_import::commonroad::{self, CommonRoadConfig};
use ztrs_import::stop_lines::{geometry_digest, percentile};
use ztrs_import::stop_positions::{StopEvent, StopSettings, ego_over_red_at_t0, stop_events};
use ztrs_scene::{TICK_S, TurnDirection};
use ztrs_viz::{Histogram, Series, render_histogram, save_png};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// CommonRoad files or folders (`*.solution.xml*` are ignored).
    #[arg(long, num_args = 1..)]
    commonroad: Vec<PathBuf>,
    /// Import settings (TOML with a `[commonroad]` table).
    #[arg(long, default_value = "xtask/configs/import.toml")]
    config: PathBuf,
    /// The JSON report (the Markdown summary goes to `<json>.md`).
    #[arg(long)]
    json: PathBuf,
    /// Histogram of the stop positions at red (PNG).
    #[arg(long)]
    png: Option<PathBuf>,
    /// Histogram of how far the ego's front bumper is past a red connector it overlaps at t0 (PNG).
    #[arg(long)]
    ego_png: Option<PathBuf>,
    /// A vehicle slower than this (m/s) is stopped.
    #[arg(long, default_value_t = StopSettings::sind_evidence().max_speed_mps)]
    max_speed_mps: f64,
    /// A stop lasts at least this long (s).
    #[arg(long, default_value_t = StopSettings::sind_evidence().min_stop_s)]
    min_stop_s: f64,
    /// Measure against the connector starts as the files give them (without the stop-line table of
    /// `--config`): the evidence the table is made from.
    #[arg(long)]
    unshifted: bool,
}

/// Percentiles of a sample.
#[derive(Serialize, Default, Clone)]
struct Stats {
    count: usize,
    p5: Option<f64>,
    p50: Option<f64>,
    p95: Option<f64>,
    p99: Option<f64>,
    max: Option<f64>,
}

fn stats(values: impl IntoIterator<Item = f64>) -> Stats {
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

#[derive(Serialize)]
struct ApproachSummary {
    approach_lane_id: String,
    connectors: Vec<String>,
    /// Red stops at the connector start (not inside a connector): their positions.
    at_start: Stats,
    inside_connector: usize,
    /// Front-of-queue red stops: seconds from the end of red to moving off.
    move_off_after_red_end_s: Stats,
}

#[derive(Serialize)]
struct MapSummary {
    /// A digest of the lane geometry (lane ids and centre lines to the centimetre).
    geometry: String,
    files: Vec<String>,
    at_start: Stats,
    approaches: Vec<ApproachSummary>,
}

#[derive(Serialize)]
struct EgoOverRed {
    scene_id: String,
    file: String,
    connector_id: String,
    turn: TurnDirection,
    first_red_frame: usize,
    front_bumper_past_start_m: f64,
}

#[derive(Serialize)]
struct Report {
    settings: StopSettings,
    /// `as the files give them`, or `moved by the stop-line table`.
    connector_starts: &'static str,
    files: usize,
    /// Stops of vehicles stopped over their whole track (left out of everything below).
    stationary_whole_track: usize,
    /// Every other stop at an approach, by (at red, inside a connector).
    stops: BTreeMap<String, usize>,
    /// Red stops at the connector start, all maps.
    at_start: Stats,
    at_start_by_turn: BTreeMap<String, Stats>,
    /// Red stops at the connector start whose connector was inferred (the car never moves on in view).
    at_start_inferred_connector: usize,
    /// Stops more than `inside_connector_m` into a connector, by turn and light (red / not red).
    inside_connector: BTreeMap<String, usize>,
    /// Red stops inside a connector by the light when the vehicle crossed the connector start (`none`:
    /// already past it when its track starts).
    inside_connector_red_by_light_at_entry: BTreeMap<String, usize>,
    /// Front-of-queue red stops (position > -3 m): seconds from the end of red to moving off (negative:
    /// moved off before the light left red).
    move_off_after_red_end_s: Stats,
    moved_off_more_than_1s_before_red_end: usize,
    maps: Vec<MapSummary>,
    /// Scenes whose lights are scorable.
    scenes: usize,
    /// Scenes whose ego box at t0 intersects an on-route connector red at frame 0.
    scenes_ego_over_red: usize,
    ego_over_red_share: f64,
    /// ... of them with the front bumper at most `inside_connector_m` past the start (a stop-line matter).
    scenes_ego_over_red_at_start: usize,
    /// Scenes with the ego over a red connector at t0 whose front bumper is at most this far (m) past the
    /// connector start, for shifts of 0.5 to 4 m.
    scenes_ego_over_red_within: BTreeMap<String, usize>,
    /// Scenes whose ego box at t0 intersects an on-route connector red at a later frame only (standing
    /// still fails then too).
    scenes_ego_over_later_red: usize,
    ego_front_bumper_past_start: Stats,
    ego_over_red: Vec<EgoOverRed>,
    events: Vec<StopEvent>,
}

fn turn_name(turn: TurnDirection) -> &'static str {
    match turn {
        TurnDirection::Left => "left",
        TurnDirection::Straight => "straight",
        TurnDirection::Right => "right",
        TurnDirection::Unknown => "unknown",
    }
}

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

fn fmt(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.2}"))
}

fn stats_row(name: &str, s: &Stats) -> String {
    format!(
        "| {name} | {} | {} | {} | {} | {} | {} |\n",
        s.count,
        fmt(s.p5),
        fmt(s.p50),
        fmt(s.p95),
        fmt(s.p99),
        fmt(s.max)
    )
}

const STATS_HEADER: &str = "| | n | p5 | p50 | p95 | p99 | max |\n|---|---|---|---|---|---|---|\n";

fn markdown(report: &Report) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Stop positions at red\n");
    let _ = writeln!(
        md,
        "{} files, settings {:?}. Positions: front bumper, metres along the lane relative to the \
         connector start (negative = before it); connector starts: {}.\n",
        report.files, report.settings, report.connector_starts
    );
    let _ = writeln!(
        md,
        "Stops by (light, place): {:?}; left out: {} stops of vehicles stopped over their whole track.\n",
        report.stops, report.stationary_whole_track
    );
    let _ = writeln!(md, "## Red stops at the connector start\n");
    md.push_str(STATS_HEADER);
    md.push_str(&stats_row("all", &report.at_start));
    for (turn, s) in &report.at_start_by_turn {
        md.push_str(&stats_row(turn, s));
    }
    let _ = writeln!(
        md,
        "\n{} of them with an inferred connector (the car never moves on in view).\n",
        report.at_start_inferred_connector
    );
    let _ = writeln!(md, "## Per map and approach\n");
    for map in &report.maps {
        let _ = writeln!(md, "### map {} ({} files)\n", map.geometry, map.files.len());
        md.push_str(STATS_HEADER);
        md.push_str(&stats_row("all", &map.at_start));
        for a in &map.approaches {
            md.push_str(&stats_row(
                &format!(
                    "{} -> {} (inside: {}; move-off − end of red p50 {} s)",
                    a.approach_lane_id,
                    a.connectors.join(","),
                    a.inside_connector,
                    fmt(a.move_off_after_red_end_s.p50)
                ),
                &a.at_start,
            ));
        }
        md.push('\n');
    }
    let _ = writeln!(md, "## Stops inside a connector\n");
    let _ = writeln!(md, "{:?}\n", report.inside_connector);
    let _ = writeln!(
        md,
        "Red ones by the light when they crossed the connector start: {:?}\n",
        report.inside_connector_red_by_light_at_entry
    );
    let _ = writeln!(md, "## Light timing\n");
    md.push_str(STATS_HEADER);
    md.push_str(&stats_row(
        "move-off − end of red (s)",
        &report.move_off_after_red_end_s,
    ));
    let _ = writeln!(
        md,
        "\n{} front-of-queue stops moved off more than 1 s before the end of red.\n",
        report.moved_off_more_than_1s_before_red_end
    );
    let _ = writeln!(md, "## Ego over a red on-route connector at t0\n");
    let _ = writeln!(
        md,
        "Red at t0: {} of {} scenes with scorable lights ({:.2} %), {} of them with the front bumper \
         at most {} m past the connector start; red later in the horizon only: {} more.\n",
        report.scenes_ego_over_red,
        report.scenes,
        100.0 * report.ego_over_red_share,
        report.scenes_ego_over_red_at_start,
        report.settings.inside_connector_m,
        report.scenes_ego_over_later_red
    );
    let _ = writeln!(
        md,
        "Of them with the front bumper at most x m past the start: {:?}\n",
        report.scenes_ego_over_red_within
    );
    md.push_str(STATS_HEADER);
    md.push_str(&stats_row(
        "front bumper past start (m)",
        &report.ego_front_bumper_past_start,
    ));
    md
}

const TURN_COLOURS: [(TurnDirection, [u8; 3]); 4] = [
    (TurnDirection::Straight, [0x2f, 0x6f, 0xd0]),
    (TurnDirection::Left, [0xe0, 0x8a, 0x1e]),
    (TurnDirection::Right, [0x3a, 0xa6, 0x5a]),
    (TurnDirection::Unknown, [0x90, 0x90, 0x90]),
];

fn by_turn(values: &[(TurnDirection, f64)]) -> Vec<Series> {
    TURN_COLOURS
        .iter()
        .map(|&(turn, rgb)| Series {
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

pub(crate) fn run(args: Args) -> Result<()> {
    let mut config = CommonRoadConfig::from_toml_file(&args.config)?;
    if args.unshifted {
        config.stop_lines = None;
    }
    let settings = StopSettings {
        max_speed_mps: args.max_speed_mps,
        min_stop_s: args.min_stop_s,
        ..StopSettings::sind_evidence()
    };
    settings.validate()?;
    let files = commonroad_files(&args.commonroad)?;
    let bar = progress(files.len() as u64, "stop positions");
    let results: Vec<FileResult> = files
        .par_iter()
        .map(|path| {
            let r = measure(path, &config, &settings).with_context(|| path.display().to_string());
            bar.inc(1);
            r
        })
        .collect::<Result<_>>()?;
    bar.finish_and_clear();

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
    // `ztrs_import::stop_positions`): counted, then left out.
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
        let s = stats(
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

    // Per map geometry, per approach.
    let mut maps_files: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for (file, g) in &geometry_of {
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
                    at_start: stats(
                        es.iter()
                            .filter(|e| e.at_red && !e.inside_connector)
                            .map(|e| e.position_m),
                    ),
                    inside_connector: es.iter().filter(|e| e.inside_connector).count(),
                    move_off_after_red_end_s: stats(es.iter().filter_map(|e| move_off_offset(e))),
                }
            })
            .collect();
        maps.push(MapSummary {
            geometry,
            files: files_of_map,
            at_start: stats(
                of_map
                    .iter()
                    .filter(|e| e.at_red && !e.inside_connector)
                    .map(|e| e.position_m),
            ),
            approaches,
        });
    }

    let at_frame_0 = ego_over_red
        .iter()
        .filter(|e| e.first_red_frame == 0)
        .count();
    let report = Report {
        settings,
        connector_starts: if config.stop_lines.is_some() {
            "moved by the stop-line table"
        } else {
            "as the files give them"
        },
        files: files.len(),
        stationary_whole_track: stationary,
        stops,
        at_start: stats(red_at_start.iter().map(|e| e.position_m)),
        at_start_by_turn,
        at_start_inferred_connector: red_at_start.iter().filter(|e| !e.connector_taken).count(),
        inside_connector,
        inside_connector_red_by_light_at_entry: {
            let mut m: BTreeMap<String, usize> = BTreeMap::new();
            for e in events.iter().filter(|e| e.at_red && e.inside_connector) {
                let key = e
                    .light_at_entry
                    .map_or_else(|| "none".to_string(), |l| format!("{l:?}").to_lowercase());
                *m.entry(key).or_default() += 1;
            }
            m
        },
        moved_off_more_than_1s_before_red_end: offsets.iter().filter(|&&v| v < -1.0).count(),
        move_off_after_red_end_s: stats(offsets.iter().copied()),
        maps,
        scenes,
        scenes_ego_over_red: at_frame_0,
        ego_over_red_share: if scenes > 0 {
            at_frame_0 as f64 / scenes as f64
        } else {
            0.0
        },
        scenes_ego_over_red_at_start: ego_over_red
            .iter()
            .filter(|e| {
                e.first_red_frame == 0 && e.front_bumper_past_start_m <= settings.inside_connector_m
            })
            .count(),
        scenes_ego_over_red_within: (1..=8)
            .map(|k| {
                let shift = 0.5 * f64::from(k);
                let n = ego_over_red
                    .iter()
                    .filter(|e| e.first_red_frame == 0 && e.front_bumper_past_start_m <= shift)
                    .count();
                (format!("{shift:.1}"), n)
            })
            .collect(),
        scenes_ego_over_later_red: ego_over_red.len() - at_frame_0,
        ego_front_bumper_past_start: stats(
            ego_over_red
                .iter()
                .filter(|e| e.first_red_frame == 0)
                .map(|e| e.front_bumper_past_start_m),
        ),
        ego_over_red,
        events: events.into_iter().filter(|e| e.at_red).collect(),
    };
    if let Some(parent) = args.json.parent() {
        std::fs::create_dir_all(parent)?;
    }
    write_json(&args.json, &report)?;
    let md_path = with_suffix(&args.json, ".md");
    let md = markdown(&report);
    ztrs_scene::write_atomically(&md_path, md.as_bytes())?;
    print!("{md}");

    let starts = if config.stop_lines.is_some() {
        "moved stop lines"
    } else {
        "stop lines of the files"
    };
    if let Some(png) = &args.png {
        let values: Vec<(TurnDirection, f64)> = report
            .events
            .iter()
            .map(|e| (e.turn, e.position_m))
            .collect();
        let histogram = Histogram {
            title: format!(
                "SinD: vehicles stopping at red, {} stops (outside -12..+8 m in the edge bins), {}",
                values.len(),
                starts
            ),
            x_label: "front bumper relative to the connector start (m)".into(),
            y_label: "stops per 0.25 m".into(),
            x_min: -12.0,
            x_max: 8.0,
            bin_width: 0.25,
            series: by_turn(&values),
            markers: vec![(0.0, "connector start".into())],
        };
        save_png(&render_histogram(&histogram, 1200, 640)?, png)?;
        println!("wrote {}", png.display());
    }
    if let Some(png) = &args.ego_png {
        let values: Vec<(TurnDirection, f64)> = report
            .ego_over_red
            .iter()
            .filter(|e| e.first_red_frame == 0)
            .map(|e| (e.turn, e.front_bumper_past_start_m))
            .collect();
        let histogram = Histogram {
            title: format!(
                "SinD: ego box over a red route connector at t0: {} / {} scenes (>12 m: last bin), {}",
                report.scenes_ego_over_red, report.scenes, starts
            ),
            x_label: "ego front bumper past the connector start (m)".into(),
            y_label: "scenes per 0.25 m".into(),
            x_min: -2.0,
            x_max: 12.0,
            bin_width: 0.25,
            series: by_turn(&values),
            markers: vec![(0.0, "connector start".into())],
        };
        save_png(&render_histogram(&histogram, 1200, 640)?, png)?;
        println!("wrote {}", png.display());
    }
    println!("wrote {} and {}", args.json.display(), md_path.display());
    Ok(())
}
