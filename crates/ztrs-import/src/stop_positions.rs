//! Where recorded vehicles stop at red lights, measured against the map's lane-connector starts.
//!
//! This is evidence for placing stop lines, not part of the import: nothing here changes a recording or a
//! scene. [`stop_events`] reads one [`Recording`] and returns every **stop** of a vehicle at an
//! **approach** of a light-governed junction:
//! - An **approach** is a lane (not a connector) with at least one successor connector that has a light
//!   timeline in the recording. A **path** is an approach's centre line followed by one of those governed
//!   connectors' centre lines; arc length `s` along it is measured from the connector start (the last
//!   point of the approach centre line): `s < 0` before the connector, `s > 0` inside it.
//! - A **stop** is a maximal run of ticks where the object's |speed| is below
//!   [`StopSettings::max_speed_mps`], at least [`StopSettings::min_stop_s`] long, of an object of class
//!   [`AgentClass::Vehicle`].
//! - The stop is put on the path whose centre line its **front bumper** (box centre moved half a length
//!   along the heading) lies nearest at the first tick of the stop, within
//!   [`StopSettings::max_lateral_m`] and [`StopSettings::max_heading_error_rad`], and with `s` between
//!   `-max_before_m` and the connector's length. Among the paths that match, the one whose connector end
//!   the vehicle later reaches (its centre within `max_lateral_m` of the connector's last centre-line
//!   point) wins: that is the connector it takes and whose light it obeyed. A vehicle that never reaches
//!   one (its track ends while it waits) is put on the nearest matching path, preferring one whose light
//!   is red at the stop ([`StopEvent::connector_taken`] says which case it was).
//! - A stop is **at red** ([`StopEvent::at_red`]) when the path's connector light is red on at least
//!   `min_stop_s` worth of its ticks.
//! - Its **position** ([`StopEvent::position_m`]) is the largest `s` of the front bumper over the red ticks
//!   of the stop (over all its ticks when it is not at red). The largest, not the first: a creeping car
//!   makes every scene cut during its stop start where it has crept to, and a stop-line rule has to cover
//!   the furthest of those; [`StopEvent::rest_position_m`] keeps the position at the first tick.
//! - A stop more than [`StopSettings::inside_connector_m`] into its connector is **inside the connector**
//!   ([`StopEvent::inside_connector`]): a left-turner waiting in the middle of the junction, say, rather
//!   than a car at the connector start.
//! - For the question whether light timings are offset, each stop at red also records the first tick at
//!   or after the stop's first red tick where the light is no longer red ([`StopEvent::red_end_tick`]) and
//!   the first tick the vehicle is moving again ([`StopEvent::move_off_tick`], the end of the stop).
//!
//! [`ego_over_red_at_t0`] measures the symptom this evidence is for: whether a scene's ego box already
//! intersects a red on-route connector at t0, and how far its front bumper is past that connector's start.

use crate::error::{Error, Result};
use geo::{Intersects, LineString, Polygon};
use serde::Serialize;
use std::collections::HashMap;
use std::path::PathBuf;
use ztrs_scene::{
    AgentClass, LightState, LightTimeline, Map, Point, RecordedObject, Recording, Scene, TICK_S,
    TurnDirection, normalize_angle,
};

/// The thresholds of [`stop_events`] (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopSettings {
    /// A vehicle slower than this (m/s) is stopped.
    pub max_speed_mps: f64,
    /// A stop lasts at least this long (s); a stop at red has at least this much red.
    pub min_stop_s: f64,
    /// The front bumper lies at most this far (m) from the path's centre line.
    pub max_lateral_m: f64,
    /// The heading differs from the centre line's by at most this (rad).
    pub max_heading_error_rad: f64,
    /// Stops more than this far (m) before the connector start are not at the junction.
    pub max_before_m: f64,
    /// A stop more than this far (m) into its connector is inside the connector.
    pub inside_connector_m: f64,
}

impl StopSettings {
    /// The settings the SinD evidence in docs/scene-import.md was measured with.
    pub fn sind_evidence() -> Self {
        StopSettings {
            max_speed_mps: 0.3,
            min_stop_s: 1.0,
            max_lateral_m: 2.0,
            max_heading_error_rad: 0.6,
            max_before_m: 40.0,
            inside_connector_m: 3.0,
        }
    }

    /// Checks every value (finite, positive).
    ///
    /// # Errors
    /// [`Error::Config`] naming the field.
    pub fn validate(&self) -> Result<()> {
        for (field, value) in [
            ("max_speed_mps", self.max_speed_mps),
            ("min_stop_s", self.min_stop_s),
            ("max_lateral_m", self.max_lateral_m),
            ("max_heading_error_rad", self.max_heading_error_rad),
            ("max_before_m", self.max_before_m),
            ("inside_connector_m", self.inside_connector_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::Config {
                    path: PathBuf::from("stop settings"),
                    field: field.into(),
                    reason: "expected a finite number > 0".into(),
                });
            }
        }
        Ok(())
    }

    fn min_ticks(&self) -> usize {
        (self.min_stop_s / TICK_S).round().max(1.0) as usize
    }
}

/// One stop of a vehicle at an approach (module doc).
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopEvent {
    /// The recording's source file.
    pub file: String,
    /// The map name.
    pub map: String,
    /// The object id.
    pub object_id: String,
    /// The first tick of the stop.
    pub tick: i64,
    /// The last tick of the stop.
    pub end_tick: i64,
    /// The approach lane.
    pub approach_lane_id: String,
    /// The connector of the path.
    pub connector_id: String,
    /// Its turn.
    pub turn: TurnDirection,
    /// Whether the vehicle later reaches the connector's end (else the connector was inferred).
    pub connector_taken: bool,
    /// Whether the connector's light is red for at least `min_stop_s` of the stop.
    pub at_red: bool,
    /// The light at the first tick of the stop.
    pub light_at_rest: LightState,
    /// The largest front-bumper arc length (m) relative to the connector start over the red ticks
    /// (all ticks when not at red); negative before the connector.
    pub position_m: f64,
    /// The front-bumper arc length (m) at the first tick of the stop.
    pub rest_position_m: f64,
    /// `position_m > inside_connector_m`.
    pub inside_connector: bool,
    /// At red: the first tick from the first red tick of the stop on where the light is not red (`None`
    /// when it stays red while the recording lasts).
    pub red_end_tick: Option<i64>,
    /// The first tick after the stop (`None` when the track ends stopped).
    pub move_off_tick: Option<i64>,
    /// Whether the vehicle is seen moving before the stop (the stop does not start at its first tick).
    /// A vehicle stopped over its whole track (`!arrived && move_off_tick.is_none()`) shows no stopping
    /// behaviour: in SinD's short clips that is mostly the same standing vehicle in every clip.
    pub arrived: bool,
    /// For a stop past the connector start: the first tick of the run of ticks before the stop in which
    /// the front bumper is past the start (when it crossed it; `None` when the track starts past it or the
    /// stop is before the start).
    pub entry_tick: Option<i64>,
    /// The light at `entry_tick`: red there means it entered on red.
    pub light_at_entry: Option<LightState>,
}

impl StopEvent {
    /// `true` when the vehicle is stopped over its whole track (it neither arrives nor leaves in view):
    /// such a stop shows no stopping behaviour, and the evidence leaves it out.
    pub fn stationary_whole_track(&self) -> bool {
        !self.arrived && self.move_off_tick.is_none()
    }
}

/// An approach lane followed by one governed connector.
struct Path {
    approach: usize,
    connector: usize,
    light: usize,
    /// Points and cumulative arc length, shifted so that the connector start is at 0.
    points: Vec<Point>,
    s: Vec<f64>,
    connector_length: f64,
    connector_end: Point,
    bbox: [f64; 4],
}

/// Where a point projects onto a polyline.
#[derive(Clone, Copy, Debug)]
struct Projection {
    /// Arc length of the foot point (extended before the first / after the last point along the end
    /// segments).
    s: f64,
    /// Distance from the polyline (perpendicular for the extensions).
    lateral: f64,
    /// Direction of the segment of the foot point.
    heading: f64,
}

fn project(points: &[Point], s: &[f64], p: Point) -> Option<Projection> {
    let n = points.len();
    if n < 2 {
        return None;
    }
    let mut best: Option<Projection> = None;
    for i in 0..n - 1 {
        let (a, b) = (points[i], points[i + 1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        if len2 <= 1e-12 {
            continue;
        }
        let len = len2.sqrt();
        let mut t = ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2;
        // The first and last segments extend beyond the ends, so a bumper just outside the path still
        // gets a signed position.
        if i > 0 {
            t = t.max(0.0);
        }
        if i + 2 < n {
            t = t.min(1.0);
        }
        let foot = [a[0] + t * dx, a[1] + t * dy];
        let lateral = (p[0] - foot[0]).hypot(p[1] - foot[1]);
        if best.is_none_or(|b| lateral < b.lateral) {
            best = Some(Projection {
                s: s[i] + t * len,
                lateral,
                heading: dy.atan2(dx),
            });
        }
    }
    best
}

fn cumulative(points: &[Point]) -> Vec<f64> {
    let mut s = Vec::with_capacity(points.len());
    let mut total = 0.0;
    for (i, p) in points.iter().enumerate() {
        if i > 0 {
            total += (p[0] - points[i - 1][0]).hypot(p[1] - points[i - 1][1]);
        }
        s.push(total);
    }
    s
}

/// The governed approach lanes of a map: lanes (not connectors) with a successor connector that has a light
/// timeline in `lights`, in map order.
pub fn approach_lanes(map: &Map, lights: &[LightTimeline]) -> Vec<String> {
    let mut seen = std::collections::BTreeSet::new();
    paths(map, lights)
        .into_iter()
        .map(|p| map.lanes[p.approach].id.clone())
        .filter(|id| seen.insert(id.clone()))
        .collect()
}

fn paths(map: &Map, lights: &[LightTimeline]) -> Vec<Path> {
    let lane_index: HashMap<&str, usize> = map
        .lanes
        .iter()
        .enumerate()
        .map(|(i, l)| (l.id.as_str(), i))
        .collect();
    let light_index: HashMap<&str, usize> = lights
        .iter()
        .enumerate()
        .map(|(i, l)| (l.lane_connector_id.as_str(), i))
        .collect();
    let mut out = Vec::new();
    for (a, approach) in map.lanes.iter().enumerate() {
        if approach.is_connector || approach.centerline.len() < 2 {
            continue;
        }
        for successor in &approach.successors {
            let (Some(&c), Some(&light)) = (
                lane_index.get(successor.as_str()),
                light_index.get(successor.as_str()),
            ) else {
                continue;
            };
            let connector = &map.lanes[c];
            if !connector.is_connector || connector.centerline.len() < 2 {
                continue;
            }
            let mut points = approach.centerline.clone();
            let start_s = *cumulative(&points).last().unwrap_or(&0.0);
            for p in &connector.centerline {
                if points
                    .last()
                    .is_none_or(|q| (q[0] - p[0]).hypot(q[1] - p[1]) > 1e-6)
                {
                    points.push(*p);
                }
            }
            let s: Vec<f64> = cumulative(&points).iter().map(|v| v - start_s).collect();
            let connector_length = s.last().copied().unwrap_or(0.0);
            let mut bbox = [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ];
            for p in &points {
                bbox = [
                    bbox[0].min(p[0]),
                    bbox[1].min(p[1]),
                    bbox[2].max(p[0]),
                    bbox[3].max(p[1]),
                ];
            }
            out.push(Path {
                approach: a,
                connector: c,
                light,
                connector_end: *connector.centerline.last().unwrap_or(&[0.0, 0.0]),
                points,
                s,
                connector_length,
                bbox,
            });
        }
    }
    out
}

fn front_bumper(object: &RecordedObject, tick: i64) -> Option<(Point, f64)> {
    let s = object.at(tick)?;
    let half = object.length / 2.0;
    Some((
        [s.x + half * s.heading.cos(), s.y + half * s.heading.sin()],
        s.heading,
    ))
}

/// Runs of at least `min_ticks` ticks with |speed| below `max_speed`, as (first, last) ticks.
fn stop_runs(object: &RecordedObject, max_speed: f64, min_ticks: usize) -> Vec<(i64, i64)> {
    let mut runs = Vec::new();
    let mut start: Option<i64> = None;
    let last = object.last_tick();
    for (i, state) in object.states.iter().enumerate() {
        let tick = object.first_tick + i as i64;
        let stopped = state.speed.abs() < max_speed;
        match (stopped, start) {
            (true, None) => start = Some(tick),
            (false, Some(a)) => {
                if (tick - a) as usize >= min_ticks {
                    runs.push((a, tick - 1));
                }
                start = None;
            }
            _ => {}
        }
    }
    if let Some(a) = start
        && (last - a + 1) as usize >= min_ticks
    {
        runs.push((a, last));
    }
    runs
}

/// Every stop of a vehicle at an approach of `recording` (module doc), in object then tick order.
///
/// # Errors
/// [`Error::Config`] when the settings are invalid.
pub fn stop_events(recording: &Recording, settings: &StopSettings) -> Result<Vec<StopEvent>> {
    settings.validate()?;
    let map = &recording.map;
    let paths = paths(map, &recording.lights);
    let min_ticks = settings.min_ticks();
    let mut events = Vec::new();
    if paths.is_empty() {
        return Ok(events);
    }
    for object in &recording.objects {
        if object.class != AgentClass::Vehicle {
            continue;
        }
        for (first, last) in stop_runs(object, settings.max_speed_mps, min_ticks) {
            let Some((bumper, heading)) = front_bumper(object, first) else {
                continue;
            };
            let margin = settings.max_lateral_m;
            // (path, projection) of every matching path.
            let matches: Vec<(usize, Projection)> = paths
                .iter()
                .enumerate()
                .filter(|(_, p)| {
                    bumper[0] >= p.bbox[0] - margin - settings.max_before_m
                        && bumper[0] <= p.bbox[2] + margin
                        && bumper[1] >= p.bbox[1] - margin - settings.max_before_m
                        && bumper[1] <= p.bbox[3] + margin
                })
                .filter_map(|(i, p)| {
                    let proj = project(&p.points, &p.s, bumper)?;
                    let ok = proj.lateral <= settings.max_lateral_m
                        && normalize_angle(heading - proj.heading).abs()
                            <= settings.max_heading_error_rad
                        && proj.s >= -settings.max_before_m
                        && proj.s <= p.connector_length;
                    ok.then_some((i, proj))
                })
                .collect();
            if matches.is_empty() {
                continue;
            }
            // The connector taken: the first matching path whose connector end the centre reaches.
            let reached = |path: &Path| -> Option<i64> {
                (last + 1..=object.last_tick()).find(|&t| {
                    object.at(t).is_some_and(|s| {
                        (s.x - path.connector_end[0]).hypot(s.y - path.connector_end[1])
                            <= settings.max_lateral_m
                    })
                })
            };
            let taken = matches
                .iter()
                .filter_map(|&(i, proj)| reached(&paths[i]).map(|t| (t, proj.lateral, i)))
                .min_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
            let (index, connector_taken) = match taken {
                Some((_, _, i)) => (i, true),
                None => {
                    let not_red =
                        |i: usize| !recording.lights[paths[i].light].state_at(first).is_red();
                    let Some(&(i, _)) = matches.iter().min_by(|a, b| {
                        not_red(a.0)
                            .cmp(&not_red(b.0))
                            .then(a.1.lateral.total_cmp(&b.1.lateral))
                    }) else {
                        continue;
                    };
                    (i, false)
                }
            };
            let path = &paths[index];
            let light = &recording.lights[path.light];
            let position = |t: i64| -> Option<f64> {
                let (b, _) = front_bumper(object, t)?;
                project(&path.points, &path.s, b).map(|p| p.s)
            };
            let red_ticks: Vec<i64> = (first..=last)
                .filter(|&t| light.state_at(t).is_red())
                .collect();
            let at_red = red_ticks.len() >= min_ticks;
            let measured: Vec<f64> = if at_red {
                red_ticks.iter().filter_map(|&t| position(t)).collect()
            } else {
                (first..=last).filter_map(position).collect()
            };
            let Some(position_m) = measured.iter().copied().reduce(f64::max) else {
                continue;
            };
            let rest_position_m = position(first).unwrap_or(position_m);
            let red_end_tick = match red_ticks.first() {
                Some(&r) if at_red => light
                    .changes
                    .iter()
                    .find(|&&(t, state)| t > r && !state.is_red())
                    .map(|&(t, _)| t),
                _ => None,
            };
            let entry_tick = if rest_position_m > 0.0 {
                let mut t = first;
                while t > object.first_tick && position(t - 1).is_some_and(|s| s > 0.0) {
                    t -= 1;
                }
                (t > object.first_tick).then_some(t)
            } else {
                None
            };
            let connector = &map.lanes[path.connector];
            events.push(StopEvent {
                file: recording.source.file.clone(),
                map: map.name.clone(),
                object_id: object.id.clone(),
                tick: first,
                end_tick: last,
                approach_lane_id: map.lanes[path.approach].id.clone(),
                connector_id: connector.id.clone(),
                turn: connector.turn,
                connector_taken,
                at_red,
                light_at_rest: light.state_at(first),
                position_m,
                rest_position_m,
                inside_connector: position_m > settings.inside_connector_m,
                red_end_tick,
                move_off_tick: (last < object.last_tick()).then_some(last + 1),
                arrived: first > object.first_tick,
                entry_tick,
                light_at_entry: entry_tick.map(|t| light.state_at(t)),
            });
        }
    }
    Ok(events)
}

/// A red on-route connector that a scene's ego box overlaps at t0.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RedOverlap {
    /// The connector.
    pub connector_id: String,
    /// Its turn.
    pub turn: TurnDirection,
    /// The first frame (0..=40) at which its light is red: at 0 every trajectory fails TLC at t = 0; later
    /// ones fail every trajectory that is still over the connector then (standing still included).
    pub first_red_frame: usize,
    /// The ego's front-bumper midpoint projected onto the connector's centre line, as arc length (m) from
    /// the connector start (negative before it, along the first segment extended).
    pub front_bumper_past_start_m: f64,
}

fn polygon(ring: &[Point]) -> Polygon<f64> {
    Polygon::new(
        LineString::from(ring.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>()),
        vec![],
    )
}

/// The on-route connectors, red at some frame of the horizon, whose polygon the ego box at t0 intersects
/// (red at frame 0: what makes TLC 0 for every trajectory, standing still included), ordered by first red
/// frame, then with the front bumper farthest past its start first. Ignores `lights_scorable` (the caller decides) and connectors without a polygon or centre line.
pub fn ego_over_red_at_t0(scene: &Scene) -> Vec<RedOverlap> {
    let pose = &scene.ego.current.pose;
    let corners = scene.ego.vehicle.corners(pose);
    let ego = polygon(&corners);
    let bumper = [
        (corners[0][0] + corners[3][0]) / 2.0,
        (corners[0][1] + corners[3][1]) / 2.0,
    ];
    let mut out = Vec::new();
    for light in &scene.traffic_lights {
        let id = light.lane_connector_id.as_str();
        let Some(first_red_frame) = light.states.iter().position(|s| s.is_red()) else {
            continue;
        };
        if !scene.route.lane_ids.iter().any(|l| l == id) {
            continue;
        }
        let Some(area) = scene.map.polygon(id) else {
            continue;
        };
        if area.exterior.len() < 3 || !polygon(&area.exterior).intersects(&ego) {
            continue;
        }
        let Some(lane) = scene.map.lane(id) else {
            continue;
        };
        let s = cumulative(&lane.centerline);
        let Some(proj) = project(&lane.centerline, &s, bumper) else {
            continue;
        };
        out.push(RedOverlap {
            connector_id: id.to_string(),
            turn: lane.turn,
            first_red_frame,
            front_bumper_past_start_m: proj.s,
        });
    }
    out.sort_by(|a, b| {
        a.first_red_frame.cmp(&b.first_red_frame).then(
            b.front_bumper_past_start_m
                .total_cmp(&a.front_bumper_past_start_m),
        )
    });
    out
}

#[cfg(test)]
#[path = "stop_positions_tests.rs"]
mod tests;
