//! From parsed records to a recording (10 Hz tracks, light timelines) and its sample keys: which cars
//! are egos at which t0, and the route each sample follows. Scenes are cut from the recording
//! (`ztrs_scene::Recording::cut`).

use super::map::{self, BuiltMap};
use super::track::Track;
use super::xml::RawScenario;
use super::{CommonRoadConfig, FileImport};
use crate::error::{Error, Result};
use crate::report::ImportReport;
use std::collections::BTreeSet;
use std::path::Path;
use std::sync::Arc;
use ztrs_scene::{
    AgentClass, CutRecording, CutSettings, DrivingCommand, FrameKey, HISTORY_TICKS, HORIZON_TICKS,
    LightTimeline, ObjectState, PREVIOUS_TICKS, Point, Pose, RecordedObject, Recording,
    RecordingSource, RouteKey, SceneKey, TICK_S, TurnDirection, VehicleParameters, normalize_angle,
};

fn group_of(source: &str) -> &'static str {
    let s = source.to_ascii_uppercase();
    if s.contains("SIND") {
        "sind"
    } else if s.contains("NGSIM") {
        "ngsim"
    } else if s.contains("SUMO") || s.contains("OTS") {
        "sumo"
    } else {
        "commonroad"
    }
}

fn class_of(kind: &str) -> Option<AgentClass> {
    Some(match kind {
        "car" | "truck" | "bus" | "motorcycle" | "priorityVehicle" | "taxi" | "parkedVehicle"
        | "train" => AgentClass::Vehicle,
        "bicycle" => AgentClass::Bicycle,
        "pedestrian" => AgentClass::Pedestrian,
        "constructionZone" | "roadBoundary" | "building" | "pillar" | "median_strip"
        | "unknown" => AgentClass::GenericObject,
        _ => return None,
    })
}

/// The effective time step: the header's, times the rounded median ratio of displacement per step to
/// speed × header step when that ratio is clearly an integer above 1 (SinD).
fn effective_dt(raw: &RawScenario) -> f64 {
    let mut ratios = Vec::new();
    for obstacle in &raw.obstacles {
        for w in obstacle.states.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            let (Some(va), Some(vb)) = (a.velocity, b.velocity) else {
                continue;
            };
            let v = 0.5 * (va.abs() + vb.abs());
            if b.step - a.step != 1 || v < 1.0 {
                continue;
            }
            ratios.push((b.x - a.x).hypot(b.y - a.y) / (v * raw.header_dt));
        }
    }
    if ratios.len() < 20 {
        return raw.header_dt;
    }
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    let rounded = median.round();
    if rounded >= 2.0 && (median - rounded).abs() < 0.1 * rounded {
        raw.header_dt * rounded
    } else {
        raw.header_dt
    }
}

fn point_in_ring(ring: &[Point], p: Point) -> bool {
    let mut inside = false;
    let n = ring.len();
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (ring[i], ring[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Distance from `p` to a polyline and the direction of its closest segment.
fn nearest_on_line(line: &[Point], p: Point) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0);
    for w in line.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        if len2 <= 0.0 {
            continue;
        }
        let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0);
        let d = (a[0] + t * dx - p[0]).hypot(a[1] + t * dy - p[1]);
        if d < best.0 {
            best = (d, dy.atan2(dx));
        }
    }
    best
}

/// Direction of the centre-line segment closest to `p`.
fn lane_heading_near(centerline: &[Point], p: Point) -> f64 {
    nearest_on_line(centerline, p).1
}

/// `true` when some car lane contains `p`.
fn in_any_lane(built: &BuiltMap, p: Point) -> bool {
    (0..built.lane_rings.len()).any(|i| lane_contains(built, i, p))
}

/// The car lane that contains `p` with the smallest heading error (below 90°), if any.
fn best_lane(built: &BuiltMap, p: Point, heading: f64) -> Option<usize> {
    let mut best: Option<(f64, usize)> = None;
    for i in (0..built.lane_rings.len()).filter(|&i| lane_contains(built, i, p)) {
        let error =
            normalize_angle(heading - lane_heading_near(&built.map.lanes[i].centerline, p)).abs();
        if error < std::f64::consts::FRAC_PI_2 && best.is_none_or(|(e, _)| error < e) {
            best = Some((error, i));
        }
    }
    best.map(|(_, i)| i)
}

fn lane_contains(built: &BuiltMap, i: usize, p: Point) -> bool {
    let b = &built.lane_boxes[i];
    let ring = &built.lane_rings[i];
    p[0] >= b[0]
        && p[0] <= b[2]
        && p[1] >= b[1]
        && p[1] <= b[3]
        && ring.len() >= 3
        && point_in_ring(ring, p)
}

fn heading_fits(built: &BuiltMap, i: usize, p: Point, heading: f64) -> bool {
    normalize_angle(heading - lane_heading_near(&built.map.lanes[i].centerline, p)).abs()
        < std::f64::consts::FRAC_PI_2
}

/// Every car lane that contains `p` with a heading error below 90°.
fn candidates_at(built: &BuiltMap, p: Point, heading: f64) -> Vec<usize> {
    (0..built.lane_rings.len())
        .filter(|&i| lane_contains(built, i, p) && heading_fits(built, i, p, heading))
        .collect()
}

/// Among `candidates`, the lane that keeps the ego (positions `future[k..]`, heading error below 90°)
/// for the most consecutive steps; ties go to the smaller heading error at `future[k]`, then the lower
/// index. Where lanes overlap (the connectors of a junction share their first metres), this is the
/// branch the ego actually takes, not the one that happens to point its way at the fork.
fn widest_follow(
    built: &BuiltMap,
    future: &[(Point, f64)],
    k: usize,
    candidates: &[usize],
) -> Option<usize> {
    let (p, heading) = *future.get(k)?;
    let mut best: Option<(usize, f64, usize)> = None;
    for &i in candidates {
        let kept = future[k..]
            .iter()
            .take_while(|(q, h)| lane_contains(built, i, *q) && heading_fits(built, i, *q, *h))
            .count();
        let error =
            normalize_angle(heading - lane_heading_near(&built.map.lanes[i].centerline, p)).abs();
        let better = match best {
            None => true,
            Some((bk, be, bi)) => {
                kept > bk || (kept == bk && (error < be || (error == be && i < bi)))
            }
        };
        if better {
            best = Some((kept, error, i));
        }
    }
    best.map(|(_, _, i)| i)
}

/// The lane the ego is in at `future[k]` after `current`: `current` while it still contains the
/// position; otherwise, among the successors of `current` (and their successors) that contain it with a
/// heading error below 90°, the one the ego stays in longest ([`widest_follow`]); only when none does,
/// any lane that way (a lane change, or a gap in the lane graph). Following the graph keeps turning
/// connectors that merge into the ego's exit (and their lights) off a straight route.
fn next_lane(built: &BuiltMap, future: &[(Point, f64)], k: usize, current: usize) -> Option<usize> {
    let (p, heading) = future[k];
    if lane_contains(built, current, p) {
        return Some(current);
    }
    let lanes = &built.map.lanes;
    let successors = |i: usize| {
        lanes[i]
            .successors
            .iter()
            .filter_map(|id| built.lane_index.get(id).copied())
            .collect::<Vec<usize>>()
    };
    let mut reachable = successors(current);
    for s in reachable.clone() {
        reachable.extend(successors(s));
    }
    reachable.sort_unstable();
    reachable.dedup();
    reachable.retain(|&i| lane_contains(built, i, p) && heading_fits(built, i, p, heading));
    if reachable.is_empty() {
        // Off the graph: a wide turn that sweeps a little outside its connector stays in it, so that
        // the crossing connectors it sweeps over (and their lights) stay off the route; farther away it
        // is a lane change or a gap, and any lane the ego is in counts.
        let near = nearest_on_line(&lanes[current].centerline, p).0;
        if lanes[current].is_connector && near <= STAY_IN_CONNECTOR_M {
            return Some(current);
        }
        reachable = candidates_at(built, p, heading);
    }
    widest_follow(built, future, k, &reachable)
}

/// How far (ego centre to the connector's centre line) a turning ego may sweep outside its connector
/// and still count as in it, metres: half a lane plus a metre.
const STAY_IN_CONNECTOR_M: f64 = 2.75;

fn lane_start_heading(line: &[Point]) -> f64 {
    (line[1][1] - line[0][1]).atan2(line[1][0] - line[0][0])
}

fn lane_end_heading(line: &[Point]) -> f64 {
    let n = line.len();
    (line[n - 1][1] - line[n - 2][1]).atan2(line[n - 1][0] - line[n - 2][0])
}

struct Ctx<'a> {
    built: &'a BuiltMap,
    config: &'a CommonRoadConfig,
    tracks: Vec<Track<'a>>,
    recording: Recording,
}

impl Ctx<'_> {
    /// The key of the sample of ego object `ego` at tick `t0`, or the reason it cannot be made.
    fn key(
        &self,
        ego: usize,
        t0: i64,
        id: String,
    ) -> std::result::Result<FrameKey, (&'static str, String)> {
        let object = &self.recording.objects[ego];
        let state = |tick: i64| self.recording.ego_state(object, tick);
        let covered = (0..4).all(|i| state(t0 - HISTORY_TICKS + 5 * i).is_some())
            && (1..=HORIZON_TICKS).all(|k| state(t0 + k).is_some());
        let (Some(current), Some(centre), true) = (state(t0), object.at(t0), covered) else {
            return Err((
                "ego-track-too-short",
                format!(
                    "no recorded state over the window of t0 = {:.1} s",
                    t0 as f64 * TICK_S
                ),
            ));
        };

        // Lanes the ego centre follows from t0 on.
        let centre_at = |tick: i64| object.at(tick).map(|s| ([s.x, s.y], s.heading));
        let (p0, h0) = ([centre.x, centre.y], centre.heading);
        let Some(start_lane) = best_lane(self.built, p0, h0) else {
            return Err((
                "ego-off-lanes",
                format!(
                    "ego centre ({:.2}, {:.2}) is on no car lane at t0",
                    p0[0], p0[1]
                ),
            ));
        };
        let path: Vec<(Point, f64)> = (t0..=t0 + HORIZON_TICKS).filter_map(centre_at).collect();
        let start_lane = widest_follow(self.built, &path, 0, &candidates_at(self.built, p0, h0))
            .unwrap_or(start_lane);
        let mut sequence = vec![start_lane];
        for k in 1..path.len() {
            let current = sequence[sequence.len() - 1];
            if let Some(lane) = next_lane(self.built, &path, k, current)
                && lane != current
            {
                sequence.push(lane);
            }
        }
        let route = self.route(start_lane, &sequence);
        let centerline = self
            .recording
            .route(&route, &id)
            .map_err(|e| ("route-invalid", e.to_string()))?
            .centerline;
        Ok(FrameKey {
            command: command_of(&centerline, &current.pose),
            id,
            t0_tick: t0,
            route,
        })
    }

    /// The route (lane chain and on-route lanes) from the lane sequence the ego follows.
    fn route(&self, start_lane: usize, sequence: &[usize]) -> RouteKey {
        let lanes = &self.built.map.lanes;
        let index = &self.built.lane_index;
        let used: BTreeSet<usize> = sequence.iter().copied().collect();
        let mut roadblocks: BTreeSet<&str> = sequence
            .iter()
            .map(|&i| lanes[i].roadblock_id.as_str())
            .collect();
        let last_used = sequence.last().copied().unwrap_or(start_lane);

        let mut chain = vec![start_lane];
        let mut visited: BTreeSet<usize> = chain.iter().copied().collect();
        let mut passed_end = start_lane == last_used;
        let mut beyond_end = 0.0;
        let mut current = start_lane;
        while chain.len() < 200 {
            if passed_end && beyond_end >= self.config.route_extension_m {
                break;
            }
            let successors: Vec<usize> = lanes[current]
                .successors
                .iter()
                .filter_map(|s| index.get(s).copied())
                .filter(|s| !visited.contains(s))
                .collect();
            let end_heading = lane_end_heading(&lanes[current].centerline);
            let straightest = |candidates: &mut dyn Iterator<Item = usize>| {
                candidates.min_by(|&a, &b| {
                    let ea =
                        normalize_angle(lane_start_heading(&lanes[a].centerline) - end_heading)
                            .abs();
                    let eb =
                        normalize_angle(lane_start_heading(&lanes[b].centerline) - end_heading)
                            .abs();
                    ea.total_cmp(&eb)
                        .then_with(|| lanes[a].id.cmp(&lanes[b].id))
                })
            };
            let next = straightest(&mut successors.iter().copied().filter(|s| used.contains(s)))
                .or_else(|| {
                    straightest(
                        &mut successors
                            .iter()
                            .copied()
                            .filter(|s| roadblocks.contains(lanes[*s].roadblock_id.as_str())),
                    )
                })
                .or_else(|| {
                    if passed_end {
                        straightest(&mut successors.iter().copied())
                    } else {
                        None
                    }
                });
            let Some(next) = next else { break };
            if passed_end {
                beyond_end += ztrs_scene::polyline_length(&lanes[next].centerline);
                let _ = roadblocks.insert(lanes[next].roadblock_id.as_str());
            }
            if next == last_used {
                passed_end = true;
            }
            let _ = visited.insert(next);
            chain.push(next);
            current = next;
            if !passed_end && !used.contains(&next) && chain.len() > sequence.len() + 10 {
                // The recorded path left this chain (e.g. a lane change into another branch).
                passed_end = true;
            }
        }
        let lanes_on_route = lanes
            .iter()
            .enumerate()
            .filter(|(_, l)| roadblocks.contains(l.roadblock_id.as_str()))
            .map(|(i, _)| i as u32)
            .collect();
        RouteKey {
            chain: chain.iter().map(|&i| i as u32).collect(),
            lanes: lanes_on_route,
        }
    }
}

/// Left / right when the route centre line 50 m ahead of the ego turns by more than 0.5 rad.
fn command_of(centerline: &[Point], ego: &Pose) -> DrivingCommand {
    if centerline.len() < 2 {
        return DrivingCommand::Unknown;
    }
    // Closest vertex to the ego, then walk 50 m along the line.
    let start = (0..centerline.len())
        .min_by(|&a, &b| {
            let da = (centerline[a][0] - ego.x).hypot(centerline[a][1] - ego.y);
            let db = (centerline[b][0] - ego.x).hypot(centerline[b][1] - ego.y);
            da.total_cmp(&db)
        })
        .unwrap_or(0);
    let mut walked = 0.0;
    let mut heading = None;
    for w in centerline[start..].windows(2) {
        let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        if len > 1e-6 {
            heading = Some((w[1][1] - w[0][1]).atan2(w[1][0] - w[0][0]));
        }
        walked += len;
        if walked >= 50.0 {
            break;
        }
    }
    match heading.map(|h| normalize_angle(h - ego.heading)) {
        Some(d) if d > 0.5 => DrivingCommand::Left,
        Some(d) if d < -0.5 => DrivingCommand::Right,
        Some(_) => DrivingCommand::Straight,
        None => DrivingCommand::Unknown,
    }
}

pub(super) fn build(
    raw: &RawScenario,
    path: &Path,
    config: &CommonRoadConfig,
    mut report: ImportReport,
) -> Result<FileImport> {
    let file = path.display().to_string();
    let group = group_of(&raw.source);
    let dt = effective_dt(raw);
    let ticks_per_step = dt / TICK_S;
    if (ticks_per_step - ticks_per_step.round()).abs() > 1e-6 || ticks_per_step.round() < 1.0 {
        return Err(Error::Invalid {
            path: path.to_path_buf(),
            line: 1,
            element: "commonRoad".into(),
            field: "timeStepSize".into(),
            reason: format!("time step {dt} s is not a whole number of 0.1 s ticks"),
        });
    }
    let ticks_per_step = ticks_per_step.round() as i64;
    let built = map::build(
        raw,
        config.extend_dead_ends_m,
        config.fill_gaps_narrower_than_m,
        config.stop_lines.as_deref(),
        &file,
        &mut report,
    );
    let map = Arc::new(built.map.clone());
    let mut tracks = Vec::new();
    for obstacle in &raw.obstacles {
        if class_of(&obstacle.kind).is_none() {
            report.skip(
                &file,
                format!("obstacle {} (line {})", obstacle.id, obstacle.line),
                "obstacle-unknown-type",
                format!(
                    "type `{}` is not a known CommonRoad obstacle type",
                    obstacle.kind
                ),
            );
            continue;
        }
        tracks.push(Track::new(obstacle, ticks_per_step, dt));
    }
    let recording = recording_of(
        raw,
        &built,
        map,
        &tracks,
        config,
        &file,
        group,
        ticks_per_step,
    );
    let ctx = Ctx {
        built: &built,
        config,
        tracks,
        recording,
    };

    let spacing = (config.t0_spacing_s / TICK_S).round() as i64;
    let before = HISTORY_TICKS + PREVIOUS_TICKS;
    let mut keys = Vec::new();
    for (ego, track) in ctx.tracks.iter().enumerate() {
        if track.obstacle.kind != "car" {
            continue;
        }
        let element = format!("obstacle {}", track.obstacle.id);
        let first_t0 = track.first_tick() + before;
        if first_t0 + HORIZON_TICKS > track.last_tick() {
            report.skip(
                &file,
                element,
                "ego-too-short",
                format!(
                    "present {:.1} s, an ego needs {:.1} s",
                    (track.last_tick() - track.first_tick()) as f64 * TICK_S,
                    (before + HORIZON_TICKS) as f64 * TICK_S
                ),
            );
            continue;
        }
        if track.max_displacement() <= config.parked_max_displacement_m {
            // Both the recorded box and the ego box that would be put on it must lie in the car lanes.
            let object = &ctx.recording.objects[ego];
            let recorded = object
                .at(first_t0)
                .map(|s| ztrs_scene::box_corners(s.x, s.y, s.heading, object.length, object.width));
            let ego_box = ctx
                .recording
                .ego_state(object, first_t0)
                .map(|e| ctx.recording.cut.vehicle.corners(&e.pose));
            let on_lanes = match (recorded, ego_box) {
                (Some(r), Some(e)) => r.iter().chain(e.iter()).all(|c| in_any_lane(&built, *c)),
                _ => false,
            };
            if !on_lanes {
                report.skip(
                    &file,
                    element,
                    "parked-off-lane",
                    "never moves and its box (or the ego box on it) is not inside the car lanes: parked at the kerb".into(),
                );
                continue;
            }
        }
        let mut produced = 0;
        let mut t0 = first_t0;
        while t0 + HORIZON_TICKS <= track.last_tick() {
            let id = format!(
                "{}/ego-{}/t{:.1}",
                raw.benchmark_id,
                track.obstacle.id,
                t0 as f64 * TICK_S
            );
            let sample = format!("{element} t0 {:.1} s", t0 as f64 * TICK_S);
            if !track.covers_without_gap(t0 - before, t0 + HORIZON_TICKS) {
                report.skip(
                    &file,
                    sample,
                    "ego-track-gap",
                    "the recorded track has a gap in the window".into(),
                );
                t0 += spacing;
                continue;
            }
            let scene = ctx.key(ego, t0, id.clone());
            let previous = ctx.key(ego, t0 - PREVIOUS_TICKS, format!("{id}/prev"));
            match (scene, previous) {
                (Ok(scene), Ok(previous)) => {
                    keys.push(SceneKey {
                        ego: ego as u32,
                        scene,
                        previous: Some(previous),
                    });
                    produced += 1;
                }
                (Err((reason, detail)), _) => report.skip(&file, sample, reason, detail),
                (_, Err((reason, detail))) => report.skip(
                    &file,
                    sample,
                    reason,
                    format!("previous frame (t0 − 0.5 s): {detail}"),
                ),
            }
            t0 += spacing;
        }
        if produced > 0 {
            report.egos += 1;
        }
    }
    report.scenes = keys.len();
    let cut = CutRecording::new(Arc::new(ctx.recording), keys).map_err(|source| Error::Scene {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(FileImport {
        cut,
        report,
        group: group.to_string(),
        dt_s: dt,
        format_version: raw.version.clone(),
    })
}

/// The recording of a file: every track on the tick grid (with the acceleration and yaw rate of
/// [`Track`]), and the light timeline of every governed connector.
#[expect(
    clippy::too_many_arguments,
    reason = "the parts of one file's import, named"
)]
fn recording_of(
    raw: &RawScenario,
    built: &BuiltMap,
    map: Arc<ztrs_scene::Map>,
    tracks: &[Track<'_>],
    config: &CommonRoadConfig,
    file: &str,
    group: &'static str,
    ticks_per_step: i64,
) -> Recording {
    let objects: Vec<RecordedObject> = tracks
        .iter()
        .map(|track| {
            let states = (track.first_tick()..=track.last_tick())
                .filter_map(|tick| {
                    let s = track.at(tick)?;
                    Some(ObjectState {
                        x: s.x,
                        y: s.y,
                        heading: s.heading,
                        speed: s.speed,
                        acceleration: track.acceleration(tick, TICK_S),
                        yaw_rate: track.yaw_rate(tick, TICK_S),
                    })
                })
                .collect();
            RecordedObject {
                id: track.obstacle.id.clone(),
                kind: track.obstacle.kind.clone(),
                class: class_of(&track.obstacle.kind).unwrap_or(AgentClass::GenericObject),
                length: track.obstacle.length,
                width: track.obstacle.width,
                first_tick: track.first_tick(),
                states,
                gaps: track.gaps(),
            }
        })
        .collect();
    let first = objects.iter().map(|o| o.first_tick).min().unwrap_or(0);
    let last = objects
        .iter()
        .map(RecordedObject::last_tick)
        .max()
        .unwrap_or(-1);

    let ignore_right = config
        .ignore_lights_on_right_turns
        .iter()
        .any(|g| g == group);
    let mut lights = Vec::new();
    for (connector, light_ids) in &built.connector_lights {
        let Some(&lane_idx) = built.lane_index.get(connector) else {
            continue;
        };
        if ignore_right && built.map.lanes[lane_idx].turn == TurnDirection::Right {
            continue;
        }
        let Some(light) = light_ids
            .first()
            .and_then(|id| raw.lights.iter().find(|l| &l.id == id))
        else {
            continue;
        };
        lights.push(LightTimeline::from_ticks(
            connector.clone(),
            first,
            (first..=last).map(|tick| light.state_at(tick.div_euclid(ticks_per_step))),
        ));
    }
    Recording {
        name: raw.benchmark_id.clone(),
        source: RecordingSource {
            file: file.to_string(),
            group: group.to_string(),
            lights_scorable: group != "ngsim",
        },
        map,
        cut: CutSettings {
            vehicle: VehicleParameters::pacifica(),
            ego_alignment: config.ego_alignment,
            agent_radius_m: config.agent_radius_m,
        },
        objects,
        lights,
    }
}
