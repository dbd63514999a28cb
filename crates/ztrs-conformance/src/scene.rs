//! A scene case as a [`ztrs_scene::Scene`] (README sections 1, 2 and 5), so that the metric runs on exactly
//! the inputs the NAVSIM reference saw.
//!
//! One case gives one scene: its map is the case's typed polygons (no lane graph, no stop lines), its route
//! the on-route lane ids and the centre line, its ego the vehicle, the state at t0 and the 4 history samples,
//! and it carries the 41 agent frames, the red/green light states and the reference (PDM-Closed) plan.
//! Values are taken as stored: no rounding, no heading wrapping, no log-replay removal (that is the
//! metric's job, README 2.6). The proposals and expected outputs are not part of the scene.
//!
//! Checked, each failure an [`Error`] naming the file, the element and the field: `time` (0.1 s, 40
//! poses), 41 frames per agent and light and 41 reference poses, 4 history samples at t = −1.5, −1.0, −0.5,
//! 0.0 s, known agent and polygon types, finite numbers, positive sizes, unique ids, route lanes and on-route
//! lights that name polygons of the right type, and a vehicle whose redundant `length` and
//! `rear_axle_to_center` agree with its other fields.

use crate::case::{AgentRecord, EgoRecord, PolygonRecord, SceneCase, VehicleRecord, check_len};
use crate::error::invalid;
use crate::{Error, Result};
use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::sync::Arc;
use ztrs_scene::{
    Agent, AgentClass, AgentState, DrivingCommand, Ego, EgoState, LightState, Map, MapLayer,
    MapPolygon, NUM_FRAMES, Point, Pose, Route, Scene, SceneSource, TimedEgoState, TrafficLight,
    VehicleParameters,
};

/// The [`SceneSource::group`] of every case scene.
pub const GROUP: &str = "conformance";

/// The history sample times the format prescribes, seconds.
const HISTORY_T: [f64; 4] = [-1.5, -1.0, -0.5, 0.0];
/// How far a redundant vehicle dimension may be from the value derived from the others (inputs are rounded
/// to 6 decimals).
const VEHICLE_TOLERANCE: f64 = 1e-6;

impl SceneCase {
    /// The validated scene of this case, read from `path`.
    ///
    /// The scene's id is the `case_id`; its source names `path` as given, group [`GROUP`], no ego object,
    /// t0 = 0 and scorable lights. The map is named after the case and holds only polygons; the ego has no
    /// recorded future and command [`DrivingCommand::Unknown`]; the reference plan is the case's 41 poses.
    ///
    /// # Errors
    /// [`Error::Invalid`] if a value breaks the contract (module documentation); [`Error::Scene`] if the
    /// built scene fails [`Scene::validate`].
    pub fn to_scene(&self, path: &Path) -> Result<Scene> {
        build_scene(self, path)
    }
}

/// `true` when `a` and `b` are within `tolerance` of each other (`false` if either is NaN).
fn close(a: f64, b: f64, tolerance: f64) -> bool {
    (a - b).abs() <= tolerance
}

/// Checks the finiteness of named values of one element.
fn check_finite(path: &Path, element: &str, values: &[(&str, f64)]) -> Result<()> {
    for (field, value) in values {
        if !value.is_finite() {
            return Err(invalid(
                path,
                element,
                *field,
                format!("not a finite number ({value})"),
            ));
        }
    }
    Ok(())
}

/// Checks that a list has the expected length.
/// A ring as scene points: finite, with a repeated closing point dropped, at least 3 points.
fn ring(path: &Path, element: &str, field: &str, points: &[[f64; 2]]) -> Result<Vec<Point>> {
    for (i, p) in points.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(invalid(
                path,
                element,
                format!("{field}[{i}]"),
                "not a finite point",
            ));
        }
    }
    let mut out: Vec<Point> = points.to_vec();
    if out.len() > 1 && out.first() == out.last() {
        let _ = out.pop();
    }
    if out.len() < 3 {
        return Err(invalid(
            path,
            element,
            field,
            format!("a ring needs 3 distinct points, found {}", out.len()),
        ));
    }
    Ok(out)
}

fn ego_state(path: &Path, element: &str, e: &EgoRecord) -> Result<EgoState> {
    check_finite(
        path,
        element,
        &[
            ("x", e.x),
            ("y", e.y),
            ("heading", e.heading),
            ("vx", e.vx),
            ("vy", e.vy),
            ("ax", e.ax),
            ("ay", e.ay),
        ],
    )?;
    Ok(EgoState {
        pose: Pose::new(e.x, e.y, e.heading),
        vx: e.vx,
        vy: e.vy,
        ax: e.ax,
        ay: e.ay,
    })
}

fn vehicle(path: &Path, v: &VehicleRecord) -> Result<VehicleParameters> {
    let element = "vehicle";
    let fields = [
        ("width", v.width),
        ("front_length", v.front_length),
        ("rear_length", v.rear_length),
        ("wheel_base", v.wheel_base),
    ];
    check_finite(path, element, &fields)?;
    for (field, value) in fields {
        if value <= 0.0 {
            return Err(invalid(
                path,
                element,
                field,
                format!("not a positive size ({value})"),
            ));
        }
    }
    let params = VehicleParameters {
        width: v.width,
        front_length: v.front_length,
        rear_length: v.rear_length,
        wheel_base: v.wheel_base,
    };
    let derived = [
        ("length", v.length, params.length()),
        (
            "rear_axle_to_center",
            v.rear_axle_to_center,
            params.rear_axle_to_center(),
        ),
    ];
    for (field, given, expected) in derived {
        if let Some(given) = given
            && !close(given, expected, VEHICLE_TOLERANCE)
        {
            return Err(invalid(
                path,
                element,
                field,
                format!(
                    "{given} disagrees with {expected} derived from front_length and rear_length"
                ),
            ));
        }
    }
    Ok(params)
}

fn polygon(path: &Path, p: &PolygonRecord) -> Result<MapPolygon> {
    let element = format!("polygon {}", p.id);
    let layer = MapLayer::from_navsim_name(&p.kind).ok_or_else(|| {
        invalid(
            path,
            &element,
            "type",
            format!(
                "unknown polygon type {:?}; expected ROADBLOCK, LANE, LANE_CONNECTOR, INTERSECTION or \
                 CARPARK_AREA",
                p.kind
            ),
        )
    })?;
    let exterior = ring(path, &element, "ring", &p.ring)?;
    let holes = p
        .holes
        .iter()
        .enumerate()
        .map(|(i, hole)| ring(path, &element, &format!("holes[{i}]"), hole))
        .collect::<Result<Vec<_>>>()?;
    Ok(MapPolygon {
        id: p.id.clone(),
        layer,
        exterior,
        holes,
    })
}

fn agent(path: &Path, a: &AgentRecord) -> Result<Agent> {
    let element = format!("agent {}", a.id);
    let class = AgentClass::from_navsim_name(&a.kind).ok_or_else(|| {
        invalid(
            path,
            &element,
            "type",
            format!(
                "unknown agent type {:?}; expected VEHICLE, PEDESTRIAN, BICYCLE, TRAFFIC_CONE, BARRIER, \
                 CZONE_SIGN or GENERIC_OBJECT",
                a.kind
            ),
        )
    })?;
    check_finite(path, &element, &[("length", a.length), ("width", a.width)])?;
    for (field, value) in [("length", a.length), ("width", a.width)] {
        if value <= 0.0 {
            return Err(invalid(
                path,
                &element,
                field,
                format!("not a positive size ({value})"),
            ));
        }
    }
    check_len(path, &element, "frames", a.frames.len(), NUM_FRAMES)?;
    let mut frames = Vec::with_capacity(NUM_FRAMES);
    for (k, frame) in a.frames.iter().enumerate() {
        frames.push(match frame {
            None => None,
            Some([x, y, heading, vx, vy]) => {
                if ![x, y, heading, vx, vy].iter().all(|v| v.is_finite()) {
                    return Err(invalid(
                        path,
                        &element,
                        format!("frames[{k}]"),
                        "not all values are finite",
                    ));
                }
                Some(AgentState {
                    x: *x,
                    y: *y,
                    heading: *heading,
                    vx: *vx,
                    vy: *vy,
                })
            }
        });
    }
    Ok(Agent {
        id: a.id.clone(),
        class,
        length: a.length,
        width: a.width,
        frames,
    })
}

/// Builds and validates the scene of a parsed case.
fn build_scene(raw: &SceneCase, path: &Path) -> Result<Scene> {
    let case = format!("case {}", raw.case_id);

    if !close(raw.time.dt_s, 0.1, 1e-12) || raw.time.num_poses != NUM_FRAMES - 1 {
        return Err(invalid(
            path,
            &case,
            "time",
            format!(
                "dt_s {} and num_poses {}, this importer reads dt_s 0.1 and num_poses {}",
                raw.time.dt_s,
                raw.time.num_poses,
                NUM_FRAMES - 1
            ),
        ));
    }

    let vehicle = vehicle(path, &raw.vehicle)?;
    let current = ego_state(path, "ego", &raw.ego)?;
    check_len(path, &case, "history", raw.history.len(), HISTORY_T.len())?;
    let mut history = Vec::with_capacity(HISTORY_T.len());
    for (i, (entry, t)) in raw.history.iter().zip(HISTORY_T).enumerate() {
        let element = format!("history[{i}]");
        if !close(entry.t, t, 1e-9) {
            return Err(invalid(
                path,
                &element,
                "t",
                format!("expected {t}, found {}", entry.t),
            ));
        }
        history.push(TimedEgoState {
            t: entry.t,
            state: ego_state(path, &element, &entry.ego())?,
        });
    }

    let mut polygons = Vec::with_capacity(raw.map.polygons.len());
    let mut layers: HashMap<&str, MapLayer> = HashMap::with_capacity(raw.map.polygons.len());
    for p in &raw.map.polygons {
        let built = polygon(path, p)?;
        if layers.insert(p.id.as_str(), built.layer).is_some() {
            return Err(invalid(
                path,
                format!("polygon {}", p.id),
                "id",
                "not unique among the map's polygons",
            ));
        }
        polygons.push(built);
    }

    for id in &raw.route_lane_ids {
        match layers.get(id.as_str()) {
            Some(MapLayer::Lane | MapLayer::LaneConnector) => {}
            Some(layer) => {
                return Err(invalid(
                    path,
                    &case,
                    "route_lane_ids",
                    format!(
                        "{id:?} is a {} polygon, expected LANE or LANE_CONNECTOR",
                        layer.navsim_name()
                    ),
                ));
            }
            None => {
                return Err(invalid(
                    path,
                    &case,
                    "route_lane_ids",
                    format!("{id:?} names no map polygon"),
                ));
            }
        }
    }
    let on_route: HashSet<&str> = raw.route_lane_ids.iter().map(String::as_str).collect();
    let centerline = raw
        .centerline
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if p[0].is_finite() && p[1].is_finite() {
                Ok(*p)
            } else {
                Err(invalid(
                    path,
                    &case,
                    format!("centerline[{i}]"),
                    "not a finite point",
                ))
            }
        })
        .collect::<Result<Vec<Point>>>()?;
    if centerline.len() < 2 {
        return Err(invalid(
            path,
            &case,
            "centerline",
            format!(
                "a polyline needs at least 2 points, found {}",
                centerline.len()
            ),
        ));
    }

    let mut lights = Vec::with_capacity(raw.traffic_lights.len());
    let mut light_ids: HashSet<&str> = HashSet::with_capacity(raw.traffic_lights.len());
    for light in &raw.traffic_lights {
        let id = light.lane_connector_id.as_str();
        let element = format!("traffic light {id}");
        if !light_ids.insert(id) {
            return Err(invalid(
                path,
                &element,
                "lane_connector_id",
                "more than one light for this connector",
            ));
        }
        if on_route.contains(id) && layers.get(id) != Some(&MapLayer::LaneConnector) {
            return Err(invalid(
                path,
                &element,
                "lane_connector_id",
                "an on-route light must name a LANE_CONNECTOR polygon",
            ));
        }
        check_len(path, &element, "red", light.red.len(), NUM_FRAMES)?;
        let states = light
            .red
            .iter()
            .map(|&red| {
                if red {
                    LightState::Red
                } else {
                    LightState::Green
                }
            })
            .collect();
        lights.push(TrafficLight {
            lane_connector_id: light.lane_connector_id.clone(),
            states,
        });
    }

    let mut agents = Vec::with_capacity(raw.agents.len());
    let mut agent_ids: HashSet<&str> = HashSet::with_capacity(raw.agents.len());
    for a in &raw.agents {
        if !agent_ids.insert(a.id.as_str()) {
            return Err(invalid(
                path,
                format!("agent {}", a.id),
                "id",
                "not unique among the agents",
            ));
        }
        agents.push(agent(path, a)?);
    }

    check_len(
        path,
        "reference_plan",
        "poses",
        raw.reference_plan.poses.len(),
        NUM_FRAMES,
    )?;
    let mut reference_plan = Vec::with_capacity(NUM_FRAMES);
    for (k, [x, y, heading]) in raw.reference_plan.poses.iter().enumerate() {
        let pose = Pose::new(*x, *y, *heading);
        if !pose.is_finite() {
            return Err(invalid(
                path,
                "reference_plan",
                format!("poses[{k}]"),
                "not all values are finite",
            ));
        }
        reference_plan.push(pose);
    }

    let scene = Scene {
        id: raw.case_id.clone(),
        source: SceneSource {
            file: path.display().to_string(),
            group: GROUP.to_string(),
            ego_object_id: None,
            t0_s: 0.0,
            lights_scorable: true,
        },
        map: Arc::new(Map {
            name: raw.case_id.clone(),
            polygons,
            lanes: Vec::new(),
            stop_lines: Vec::new(),
        }),
        route: Route {
            lane_ids: raw.route_lane_ids.clone(),
            centerline,
        },
        ego: Ego {
            vehicle,
            current,
            history,
            recorded_future: None,
            command: DrivingCommand::Unknown,
        },
        agents,
        traffic_lights: lights,
        reference_plan: Some(reference_plan),
    };
    scene.validate().map_err(|source| Error::Scene {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(scene)
}

#[cfg(test)]
mod tests;
