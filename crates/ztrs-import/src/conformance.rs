//! The EPDMS conformance-suite scene cases (`"format": "epdms-case-v1"`, contract in
//! `shared/conformance/README.md`, sections 1, 2 and 5) as [`ztrs_scene::Scene`]s, so that the metric can be
//! run on exactly the inputs the NAVSIM reference saw.
//!
//! One case file (plain or gzipped JSON) gives one scene: its map is the case's typed polygons (no lane graph,
//! no stop lines), its route the on-route lane ids and the centre line, its ego the vehicle, the state at t0
//! and the 4 history samples, and it carries the 41 agent frames, the red/green light states and the
//! reference (PDM-Closed) plan. Values are taken as stored: no rounding, no heading wrapping, no log-replay
//! removal (that is the metric's job, README 2.6).
//!
//! Checked on input, each failure an [`Error`] naming the file, the element and the field: the JSON shape
//! (with line and column), the format string, 41 frames per agent and light and 41 reference poses, 4 history
//! samples at t = −1.5, −1.0, −0.5, 0.0 s, known agent and polygon types, finite numbers, positive sizes,
//! unique ids, route lanes and on-route lights that name polygons of the right type, and a vehicle whose
//! redundant `length` and `rear_axle_to_center` agree with its other fields.
//!
//! What this module does not do: read the proposals or the expected outputs (the metric's parser will add
//! them to the same JSON structs), read the extended-comfort cases (`epdms-ec-case-v1`, refused by
//! [`read_case_scene`] and counted as skips by [`import_case_dir`]), or score anything.

use crate::{Error, ImportReport, Result, read_text};
use serde::Deserialize;
use serde::de::{self, IgnoredAny, MapAccess, Visitor};
use std::collections::{HashMap, HashSet};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use ztrs_scene::{
    Agent, AgentClass, AgentState, DrivingCommand, Ego, EgoState, LightState, Map, MapLayer,
    MapPolygon, NUM_FRAMES, Point, Pose, Route, Scene, SceneSource, TimedEgoState, TrafficLight,
    VehicleParameters,
};

/// The `format` string of a scene case.
pub const SCENE_CASE_FORMAT: &str = "epdms-case-v1";
/// The `format` string of an extended-comfort case (not a scene; see the module documentation).
pub const EC_CASE_FORMAT: &str = "epdms-ec-case-v1";
/// The [`SceneSource::group`] of every imported case.
pub const GROUP: &str = "conformance";
/// The skip reason [`import_case_dir`] records for a JSON file that is not a scene case.
pub const SKIP_NOT_A_SCENE_CASE: &str = "not-a-scene-case";

/// The history sample times the format prescribes, seconds.
const HISTORY_T: [f64; 4] = [-1.5, -1.0, -0.5, 0.0];
/// How far a redundant vehicle dimension may be from the value derived from the others (inputs are rounded
/// to 6 decimals).
const VEHICLE_TOLERANCE: f64 = 1e-6;

// ---------------------------------------------------------------------------------------------------------
// The JSON shape (README section 2). Keys that are information only (`kind`, `seed`, `tags`, `time.t0_us`)
// and the metric's `proposals` and `expected` are not read yet; unknown keys are ignored.

/// A whole scene case file.
#[derive(Deserialize)]
struct RawCase {
    case_id: String,
    time: RawTime,
    vehicle: RawVehicle,
    ego: RawEgo,
    history: Vec<RawHistoryEntry>,
    map: RawMap,
    route_lane_ids: Vec<String>,
    centerline: Vec<[f64; 2]>,
    traffic_lights: Vec<RawLight>,
    agents: Vec<RawAgent>,
    reference_plan: RawReferencePlan,
}

/// `time`: the sampling of the frames.
#[derive(Deserialize)]
struct RawTime {
    dt_s: f64,
    num_poses: usize,
}

/// `vehicle`: the ego's dimensions; `length` and `rear_axle_to_center` are redundant and only checked.
#[derive(Deserialize)]
struct RawVehicle {
    width: f64,
    front_length: f64,
    rear_length: f64,
    wheel_base: f64,
    length: Option<f64>,
    rear_axle_to_center: Option<f64>,
}

/// `ego`: rear-axle pose, body-frame velocity and acceleration.
#[derive(Clone, Copy, Deserialize)]
struct RawEgo {
    x: f64,
    y: f64,
    heading: f64,
    vx: f64,
    vy: f64,
    ax: f64,
    ay: f64,
}

/// One `history` entry: an `ego` object with its time.
#[derive(Deserialize)]
struct RawHistoryEntry {
    t: f64,
    x: f64,
    y: f64,
    heading: f64,
    vx: f64,
    vy: f64,
    ax: f64,
    ay: f64,
}

impl RawHistoryEntry {
    fn ego(&self) -> RawEgo {
        RawEgo {
            x: self.x,
            y: self.y,
            heading: self.heading,
            vx: self.vx,
            vy: self.vy,
            ax: self.ax,
            ay: self.ay,
        }
    }
}

/// `map`.
#[derive(Deserialize)]
struct RawMap {
    polygons: Vec<RawPolygon>,
}

/// One `map.polygons` entry.
#[derive(Deserialize)]
struct RawPolygon {
    id: String,
    #[serde(rename = "type")]
    kind: String,
    ring: Vec<[f64; 2]>,
    #[serde(default)]
    holes: Vec<Vec<[f64; 2]>>,
}

/// One `traffic_lights` entry.
#[derive(Deserialize)]
struct RawLight {
    lane_connector_id: String,
    red: Vec<bool>,
}

/// One `agents` entry; a frame is `[x, y, heading, vx, vy]` or `null`.
#[derive(Deserialize)]
struct RawAgent {
    id: String,
    #[serde(rename = "type")]
    kind: String,
    length: f64,
    width: f64,
    frames: Vec<Option<[f64; 5]>>,
}

/// `reference_plan`.
#[derive(Deserialize)]
struct RawReferencePlan {
    poses: Vec<[f64; 3]>,
}

/// The top-level `format` key of a JSON object, read without building the rest of the document.
struct FormatProbe(Option<String>);

impl<'de> Deserialize<'de> for FormatProbe {
    fn deserialize<D: de::Deserializer<'de>>(
        deserializer: D,
    ) -> std::result::Result<Self, D::Error> {
        struct ProbeVisitor;
        impl<'de> Visitor<'de> for ProbeVisitor {
            type Value = FormatProbe;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a JSON object (a conformance case)")
            }
            fn visit_map<A: MapAccess<'de>>(
                self,
                mut map: A,
            ) -> std::result::Result<FormatProbe, A::Error> {
                let mut format: Option<String> = None;
                while let Some(key) = map.next_key::<String>()? {
                    if key == "format" {
                        if format.is_some() {
                            return Err(de::Error::duplicate_field("format"));
                        }
                        format = Some(map.next_value()?);
                    } else {
                        let _: IgnoredAny = map.next_value()?;
                    }
                }
                Ok(FormatProbe(format))
            }
        }
        deserializer.deserialize_map(ProbeVisitor)
    }
}

// ---------------------------------------------------------------------------------------------------------
// Public API.

/// Reads one scene case file (`.json` or `.json.gz`) into a validated scene.
///
/// The scene's id is the `case_id`; its source names `path` as given, group [`GROUP`], no ego object, t0 = 0
/// and scorable lights. The map is named after the case and holds only polygons; the ego has no recorded
/// future and command [`DrivingCommand::Unknown`]; the reference plan is the case's 41 poses.
///
/// # Errors
/// [`Error::Io`] / [`Error::Encoding`] if the file cannot be read; [`Error::Json`] (with line and column) if it
/// is not JSON or lacks a key or has a value of the wrong JSON type; [`Error::Invalid`] if `format` is not
/// [`SCENE_CASE_FORMAT`] or a value breaks the contract (module documentation); [`Error::Scene`] if the
/// built scene fails [`Scene::validate`].
pub fn read_case_scene(path: &Path) -> Result<Scene> {
    let text = read_text(path)?;
    let format = probe_format(&text, path)?;
    check_scene_format(format.as_deref(), path)?;
    scene_from_text(&text, path)
}

/// Imports every `*.json` and `*.json.gz` file of `dir` (not recursive), in file-name order.
///
/// Files whose `format` is not [`SCENE_CASE_FORMAT`] (or that have none), such as extended-comfort cases, are
/// counted in the report as skips with reason [`SKIP_NOT_A_SCENE_CASE`]. The report's `files` counts every
/// file read, `scenes` and `egos` the scenes returned (every case has its own ego).
///
/// # Errors
/// [`Error::Io`] if the folder cannot be listed; any error of [`read_case_scene`] for a scene case; an
/// [`Error::Invalid`] if two files have the same `case_id`.
pub fn import_case_dir(dir: &Path) -> Result<(Vec<Scene>, ImportReport)> {
    let io = |source| Error::Io {
        path: dir.to_path_buf(),
        source,
    };
    let mut files: Vec<(std::ffi::OsString, PathBuf)> = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let entry = entry.map_err(io)?;
        let name = entry.file_name();
        let lossy = name.to_string_lossy();
        if !(lossy.ends_with(".json") || lossy.ends_with(".json.gz")) {
            continue;
        }
        let path = entry.path();
        if path.is_file() {
            files.push((name, path));
        }
    }
    files.sort();

    let mut report = ImportReport::default();
    let mut scenes: Vec<Scene> = Vec::with_capacity(files.len());
    let mut seen: HashMap<String, PathBuf> = HashMap::new();
    for (_, path) in files {
        let text = read_text(&path)?;
        report.files += 1;
        let format = probe_format(&text, &path)?;
        if format.as_deref() != Some(SCENE_CASE_FORMAT) {
            let detail = match &format {
                Some(found) => format!("format {found:?}, not {SCENE_CASE_FORMAT:?}"),
                None => format!("no `format` key, not {SCENE_CASE_FORMAT:?}"),
            };
            report.skip(
                &path.display().to_string(),
                "file".into(),
                SKIP_NOT_A_SCENE_CASE,
                detail,
            );
            continue;
        }
        let scene = scene_from_text(&text, &path)?;
        if let Some(other) = seen.get(&scene.id) {
            return Err(invalid(
                &path,
                format!("case {}", scene.id),
                "case_id",
                format!("also the case id of {}", other.display()),
            ));
        }
        let _ = seen.insert(scene.id.clone(), path);
        scenes.push(scene);
    }
    report.scenes = scenes.len();
    report.egos = scenes.len();
    Ok((scenes, report))
}

// ---------------------------------------------------------------------------------------------------------
// Parsing and conversion.

fn json_error(path: &Path, e: &serde_json::Error) -> Error {
    Error::Json {
        path: path.to_path_buf(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    }
}

fn invalid(
    path: &Path,
    element: impl Into<String>,
    field: impl Into<String>,
    reason: impl Into<String>,
) -> Error {
    Error::Invalid {
        path: path.to_path_buf(),
        line: 0,
        element: element.into(),
        field: field.into(),
        reason: reason.into(),
    }
}

/// The top-level `format` of a JSON document, `None` if it has no such key.
fn probe_format(text: &str, path: &Path) -> Result<Option<String>> {
    serde_json::from_str::<FormatProbe>(text)
        .map(|probe| probe.0)
        .map_err(|e| json_error(path, &e))
}

fn check_scene_format(format: Option<&str>, path: &Path) -> Result<()> {
    match format {
        Some(SCENE_CASE_FORMAT) => Ok(()),
        Some(EC_CASE_FORMAT) => Err(invalid(
            path,
            "case file",
            "format",
            format!(
                "found {EC_CASE_FORMAT:?} (an extended-comfort case, which holds no scene), expected \
                 {SCENE_CASE_FORMAT:?}"
            ),
        )),
        Some(other) => Err(invalid(
            path,
            "case file",
            "format",
            format!("found {other:?}, expected {SCENE_CASE_FORMAT:?}"),
        )),
        None => Err(invalid(
            path,
            "case file",
            "format",
            format!("missing, expected {SCENE_CASE_FORMAT:?}"),
        )),
    }
}

/// Parses a document already known to be a scene case and builds its scene.
fn scene_from_text(text: &str, path: &Path) -> Result<Scene> {
    let raw: RawCase = serde_json::from_str(text).map_err(|e| json_error(path, &e))?;
    build_scene(raw, path)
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
fn check_len(path: &Path, element: &str, field: &str, found: usize, expected: usize) -> Result<()> {
    if found == expected {
        Ok(())
    } else {
        Err(invalid(
            path,
            element,
            field,
            format!("expected {expected} entries, found {found}"),
        ))
    }
}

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

fn ego_state(path: &Path, element: &str, e: &RawEgo) -> Result<EgoState> {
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

fn vehicle(path: &Path, v: &RawVehicle) -> Result<VehicleParameters> {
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

fn polygon(path: &Path, p: &RawPolygon) -> Result<MapPolygon> {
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

fn agent(path: &Path, a: &RawAgent) -> Result<Agent> {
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
fn build_scene(raw: RawCase, path: &Path) -> Result<Scene> {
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
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use serde_json::Value;
    use std::io::Read;

    const FIXTURES: &str = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data-fixtures/conformance/epdms"
    );

    fn fixture(name: &str) -> PathBuf {
        Path::new(FIXTURES).join(format!("{name}.json.gz"))
    }

    fn fixture_json(name: &str) -> Value {
        let mut text = String::new();
        let file = std::fs::File::open(fixture(name)).unwrap();
        let _ = flate2::read::GzDecoder::new(file)
            .read_to_string(&mut text)
            .unwrap();
        serde_json::from_str(&text).unwrap()
    }

    fn fixture_text(name: &str) -> String {
        read_text(&fixture(name)).unwrap()
    }

    /// A fresh temporary folder for one test.
    fn temp_dir(test: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!(
            "ztrs-import-conformance-{test}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn len(v: &Value) -> usize {
        v.as_array().unwrap().len()
    }

    fn assert_counts_match(scene: &Scene, json: &Value) {
        assert_eq!(scene.id, json["case_id"].as_str().unwrap());
        assert_eq!(scene.map.polygons.len(), len(&json["map"]["polygons"]));
        assert_eq!(scene.agents.len(), len(&json["agents"]));
        assert_eq!(scene.traffic_lights.len(), len(&json["traffic_lights"]));
        assert_eq!(scene.route.lane_ids.len(), len(&json["route_lane_ids"]));
        assert_eq!(scene.route.centerline.len(), len(&json["centerline"]));
        assert_eq!(scene.ego.history.len(), 4);
        assert_eq!(
            scene.reference_plan.as_ref().map(Vec::len),
            Some(NUM_FRAMES)
        );
        for (agent, raw) in scene.agents.iter().zip(json["agents"].as_array().unwrap()) {
            assert_eq!(agent.id, raw["id"].as_str().unwrap());
            assert_eq!(agent.class.navsim_name(), raw["type"].as_str().unwrap());
            let present = raw["frames"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|f| !f.is_null())
                .count();
            assert_eq!(agent.frames.iter().flatten().count(), present);
        }
        for (polygon, raw) in scene
            .map
            .polygons
            .iter()
            .zip(json["map"]["polygons"].as_array().unwrap())
        {
            assert_eq!(polygon.id, raw["id"].as_str().unwrap());
            assert_eq!(polygon.layer.navsim_name(), raw["type"].as_str().unwrap());
            assert_eq!(polygon.exterior.len(), len(&raw["ring"]));
            assert_eq!(polygon.holes.len(), raw.get("holes").map_or(0, len));
        }
    }

    #[test]
    fn carpark_case_imports_with_its_hole() {
        let path = fixture("v_carpark_hole_1109");
        let scene = read_case_scene(&path).unwrap();
        assert_counts_match(&scene, &fixture_json("v_carpark_hole_1109"));

        assert_eq!(scene.id, "v_carpark_hole_1109");
        assert_eq!(scene.map.name, "v_carpark_hole_1109");
        assert_eq!(scene.source.file, path.display().to_string());
        assert_eq!(scene.source.group, "conformance");
        assert_eq!(scene.source.ego_object_id, None);
        assert!(scene.source.lights_scorable);
        assert!(scene.map.lanes.is_empty() && scene.map.stop_lines.is_empty());
        assert_eq!(scene.ego.vehicle, VehicleParameters::pacifica());
        assert_eq!(scene.ego.command, DrivingCommand::Unknown);
        assert_eq!(scene.ego.recorded_future, None);

        // Values checked by hand against the JSON.
        let carpark = scene.map.polygon("CP0").unwrap();
        assert_eq!(carpark.layer, MapLayer::Carpark);
        assert_eq!(carpark.exterior.len(), 4);
        assert_eq!(carpark.holes.len(), 1);
        assert_eq!(carpark.holes[0].len(), 4);
        assert_eq!(scene.route.lane_ids, ["E0L0"]);
        let lead = &scene.agents[0];
        assert_eq!(
            (lead.id.as_str(), lead.class),
            ("lead_stopped_1", AgentClass::Vehicle)
        );
        let s = lead.frames[0].unwrap();
        assert_eq!(
            [s.x, s.y, s.heading, s.vx, s.vy],
            [669884.414054, 4100173.076289, -0.611348, 0.0, 0.0]
        );
        let ego = scene.ego.current;
        assert_eq!(
            [ego.pose.x, ego.pose.y, ego.pose.heading],
            [669867.161709, 4100185.499418, -0.611348]
        );
        assert_eq!([ego.vx, ego.vy, ego.ax, ego.ay], [5.165003, 0.0, 0.0, 0.0]);
        let times: Vec<f64> = scene.ego.history.iter().map(|h| h.t).collect();
        assert_eq!(times, [-1.5, -1.0, -0.5, 0.0]);
        assert_eq!(scene.ego.history[3].state, ego);
        assert_eq!(scene.ego.history[0].state.pose.x, 669860.817471);
        let plan = scene.reference_plan.as_ref().unwrap();
        assert_eq!(plan[0], ego.pose);
        assert_eq!(plan[40], Pose::new(669895.446633, 4100168.066511, -0.50027));
    }

    #[test]
    fn red_lights_map_to_red_and_green() {
        let scene = read_case_scene(&fixture("v_intersection_red_1091")).unwrap();
        let json = fixture_json("v_intersection_red_1091");
        assert_counts_match(&scene, &json);
        for (light, raw) in scene
            .traffic_lights
            .iter()
            .zip(json["traffic_lights"].as_array().unwrap())
        {
            assert_eq!(
                light.lane_connector_id,
                raw["lane_connector_id"].as_str().unwrap()
            );
            let red: Vec<bool> = raw["red"]
                .as_array()
                .unwrap()
                .iter()
                .map(|b| b.as_bool().unwrap())
                .collect();
            let states: Vec<LightState> = red
                .iter()
                .map(|&r| {
                    if r {
                        LightState::Red
                    } else {
                        LightState::Green
                    }
                })
                .collect();
            assert_eq!(light.states, states);
        }
        // By hand: the ego's own connector is red throughout; the south approach is green.
        assert_eq!(scene.route.lane_ids, ["W_in0", "W_Cstraight0", "E_out0"]);
        let light = |id: &str| {
            scene
                .traffic_lights
                .iter()
                .find(|l| l.lane_connector_id == id)
                .unwrap()
        };
        assert!(light("W_Cstraight0").states.iter().all(|s| s.is_red()));
        assert!(
            light("S_Cstraight0")
                .states
                .iter()
                .all(|&s| s == LightState::Green)
        );
        assert_eq!(
            scene.map.polygon("W_Cstraight0").unwrap().layer,
            MapLayer::LaneConnector
        );
        let ped = &scene.agents[0];
        assert_eq!(
            (ped.id.as_str(), ped.class),
            ("ped_1", AgentClass::Pedestrian)
        );
        assert_eq!(ped.frames[0].unwrap().x, 9.270373);
    }

    #[test]
    fn directory_import_counts_and_skips() {
        let dir = temp_dir("dir");
        for name in ["v_carpark_hole_1109", "v_intersection_red_1091"] {
            let _ = std::fs::copy(fixture(name), dir.join(format!("{name}.json.gz"))).unwrap();
        }
        std::fs::write(
            dir.join("a_ec.json"),
            r#"{"case_id": "v_ec_1", "format": "epdms-ec-case-v1"}"#,
        )
        .unwrap();
        std::fs::write(dir.join("notes.txt"), "not a case").unwrap();
        let (scenes, report) = import_case_dir(&dir).unwrap();
        let ids: Vec<&str> = scenes.iter().map(|s| s.id.as_str()).collect();
        assert_eq!(ids, ["v_carpark_hole_1109", "v_intersection_red_1091"]);
        assert_eq!((report.files, report.scenes, report.egos), (3, 2, 2));
        assert_eq!(report.skipped.get(SKIP_NOT_A_SCENE_CASE), Some(&1));
        assert!(
            report.skips[0].detail.contains("epdms-ec-case-v1"),
            "{:?}",
            report.skips
        );

        // The same case twice (once plain, once gzipped) is refused.
        std::fs::write(dir.join("z.json"), fixture_text("v_carpark_hole_1109")).unwrap();
        let err = import_case_dir(&dir).unwrap_err();
        assert!(
            matches!(&err, Error::Invalid { field, .. } if field == "case_id"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn malformed_json_reports_the_line() {
        let dir = temp_dir("malformed");
        let path = dir.join("bad.json");
        std::fs::write(
            &path,
            "{\n  \"format\": \"epdms-case-v1\",\n  \"case_id\": \"x\",,\n}\n",
        )
        .unwrap();
        let err = read_case_scene(&path).unwrap_err();
        assert!(matches!(err, Error::Json { line: 3, .. }), "{err}");
        assert!(err.to_string().contains("bad.json:3:"), "{err}");

        // Valid JSON with a key missing: a shape error, also with a position.
        let mut json = fixture_json("v_carpark_hole_1109");
        let _ = json.as_object_mut().unwrap().remove("ego");
        std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap()).unwrap();
        let err = read_case_scene(&path).unwrap_err();
        assert!(
            matches!(&err, Error::Json { line, message, .. } if *line > 1 && message.contains("`ego`")),
            "{err}"
        );

        // A top-level array is not a case.
        std::fs::write(&path, "[1, 2]").unwrap();
        assert!(matches!(
            read_case_scene(&path).unwrap_err(),
            Error::Json { line: 1, .. }
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn write_modified(test: &str, edit: impl FnOnce(&mut Value)) -> (PathBuf, Result<Scene>) {
        let dir = temp_dir(test);
        let path = dir.join("case.json");
        let mut json = fixture_json("v_intersection_red_1091");
        edit(&mut json);
        std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
        let result = read_case_scene(&path);
        std::fs::remove_dir_all(&dir).unwrap();
        (path, result)
    }

    fn expect_invalid(result: Result<Scene>, want_element: &str, want_field: &str) -> String {
        match result {
            Err(err @ Error::Invalid { .. }) => {
                let Error::Invalid { element, field, .. } = &err else {
                    unreachable!()
                };
                assert_eq!(
                    (element.as_str(), field.as_str()),
                    (want_element, want_field),
                    "{err}"
                );
                err.to_string()
            }
            other => panic!("expected Error::Invalid, got {other:?}"),
        }
    }

    #[test]
    fn wrong_frame_count_names_the_agent_and_field() {
        let (_, result) = write_modified("frames", |json| {
            let _ = json["agents"][0]["frames"].as_array_mut().unwrap().pop();
        });
        let message = expect_invalid(result, "agent ped_1", "frames");
        assert!(
            message.contains("expected 41 entries, found 40"),
            "{message}"
        );

        let (_, result) = write_modified("red", |json| {
            json["traffic_lights"][2]["red"]
                .as_array_mut()
                .unwrap()
                .push(Value::Bool(true));
        });
        let _ = expect_invalid(result, "traffic light W_Cright0", "red");

        let (_, result) = write_modified("plan", |json| {
            let _ = json["reference_plan"]["poses"]
                .as_array_mut()
                .unwrap()
                .pop();
        });
        let _ = expect_invalid(result, "reference_plan", "poses");
    }

    #[test]
    fn unknown_types_and_dangling_ids_are_refused() {
        let (_, result) = write_modified("agent-type", |json| {
            json["agents"][0]["type"] = "UNICORN".into()
        });
        let message = expect_invalid(result, "agent ped_1", "type");
        assert!(message.contains("\"UNICORN\""), "{message}");

        let (_, result) = write_modified("polygon-type", |json| {
            json["map"]["polygons"][0]["type"] = "LAWN".into()
        });
        let id = fixture_json("v_intersection_red_1091")["map"]["polygons"][0]["id"]
            .as_str()
            .unwrap()
            .to_string();
        let _ = expect_invalid(result, &format!("polygon {id}"), "type");

        let (_, result) = write_modified("route", |json| {
            json["route_lane_ids"]
                .as_array_mut()
                .unwrap()
                .push("nowhere".into());
        });
        let _ = expect_invalid(result, "case v_intersection_red_1091", "route_lane_ids");

        let (_, result) = write_modified("vehicle", |json| json["vehicle"]["length"] = 5.0.into());
        let _ = expect_invalid(result, "vehicle", "length");

        let (_, result) = write_modified("history", |json| json["history"][1]["t"] = (-0.9).into());
        let _ = expect_invalid(result, "history[1]", "t");
    }

    #[test]
    fn non_finite_values_are_refused() {
        // JSON cannot spell NaN, so the parsed case is edited before the scene is built.
        let path = fixture("v_intersection_red_1091");
        let parse =
            || serde_json::from_str::<RawCase>(&fixture_text("v_intersection_red_1091")).unwrap();
        let mut raw = parse();
        if let Some(Some(frame)) = raw.agents[0].frames.get_mut(7) {
            frame[0] = f64::NAN;
        }
        let _ = expect_invalid(build_scene(raw, &path), "agent ped_1", "frames[7]");
        let mut raw = parse();
        raw.ego.vx = f64::INFINITY;
        let _ = expect_invalid(build_scene(raw, &path), "ego", "vx");
        let mut raw = parse();
        raw.map.polygons[0].ring[1][1] = f64::NAN;
        let id = raw.map.polygons[0].id.clone();
        let _ = expect_invalid(build_scene(raw, &path), &format!("polygon {id}"), "ring[1]");
    }

    #[test]
    fn ec_and_unknown_formats_are_refused_clearly() {
        let dir = temp_dir("format");
        let path = dir.join("v_ec_100.json");
        std::fs::write(
            &path,
            r#"{"format": "epdms-ec-case-v1", "case_id": "v_ec_100", "previous": {}}"#,
        )
        .unwrap();
        let message = expect_invalid(read_case_scene(&path), "case file", "format");
        assert!(
            message.contains("\"epdms-ec-case-v1\"")
                && message.contains("expected \"epdms-case-v1\""),
            "{message}"
        );

        std::fs::write(&path, r#"{"format": "epdms-case-v9"}"#).unwrap();
        let message = expect_invalid(read_case_scene(&path), "case file", "format");
        assert!(message.contains("found \"epdms-case-v9\""), "{message}");

        std::fs::write(&path, r#"{"case_id": "x"}"#).unwrap();
        let _ = expect_invalid(read_case_scene(&path), "case file", "format");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
