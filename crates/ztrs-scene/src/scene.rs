//! The scene model: map, route, ego, agents and traffic lights at one decision time.

use crate::error::{Error, Result};
use crate::geometry::{Point, Pose, box_corners};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Frames per scene: t0 and the 40 steps of the 4 s horizon.
pub const NUM_FRAMES: usize = 41;
/// Time between two frames, seconds.
pub const FRAME_DT_S: f64 = 0.1;

/// Where a scene came from, for people and for splitting data. Scoring reads only `lights_scorable`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneSource {
    /// The file it was imported from, as given to the importer.
    pub file: String,
    /// The data group (`sind`, `ngsim`, `sumo`, `conformance`, ...).
    pub group: String,
    /// The id of the recorded object that is the ego, if the scene came from recorded traffic.
    pub ego_object_id: Option<String>,
    /// t0 in seconds since the start of the source recording.
    pub t0_s: f64,
    /// Whether the traffic lights are recorded (and may be scored) or synthetic (NGSIM's cycles). When
    /// false, the metric (TLC) and PDM-Closed take no red light from the scene.
    pub lights_scorable: bool,
}

/// The type of a map polygon. As in NAVSIM, only roadblocks, intersections and car parks are drivable;
/// lanes and lane connectors tile them and carry the direction of travel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum MapLayer {
    /// A group of same-direction lanes side by side.
    Roadblock,
    /// A lane outside intersections.
    Lane,
    /// A lane inside an intersection.
    LaneConnector,
    /// An intersection area.
    Intersection,
    /// A car park.
    Carpark,
}

impl MapLayer {
    /// `true` for the layers whose union is the drivable area (roadblock, intersection, car park).
    pub fn is_drivable(self) -> bool {
        matches!(
            self,
            MapLayer::Roadblock | MapLayer::Intersection | MapLayer::Carpark
        )
    }

    /// The NAVSIM name of the layer (`ROADBLOCK`, `LANE`, ...).
    pub fn navsim_name(self) -> &'static str {
        match self {
            MapLayer::Roadblock => "ROADBLOCK",
            MapLayer::Lane => "LANE",
            MapLayer::LaneConnector => "LANE_CONNECTOR",
            MapLayer::Intersection => "INTERSECTION",
            MapLayer::Carpark => "CARPARK_AREA",
        }
    }

    /// Parses a NAVSIM layer name.
    pub fn from_navsim_name(name: &str) -> Option<Self> {
        Some(match name {
            "ROADBLOCK" => MapLayer::Roadblock,
            "LANE" => MapLayer::Lane,
            "LANE_CONNECTOR" => MapLayer::LaneConnector,
            "INTERSECTION" => MapLayer::Intersection,
            "CARPARK_AREA" => MapLayer::Carpark,
            _ => return None,
        })
    }
}

/// A polygon of the map: an exterior ring (not closed: the first point is not repeated; any orientation)
/// and optional holes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapPolygon {
    /// Unique among the map's polygons.
    pub id: String,
    /// The layer.
    pub layer: MapLayer,
    /// The exterior ring.
    pub exterior: Vec<Point>,
    /// Interior rings.
    pub holes: Vec<Vec<Point>>,
}

/// A lane or lane connector with its geometry and graph. Its polygon is the map polygon with the same id.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lane {
    /// Unique among the map's lanes; equal to the id of its [`MapPolygon`].
    pub id: String,
    /// `true` for a lane connector (a lane inside an intersection).
    pub is_connector: bool,
    /// The id of the roadblock (or, for connectors, the connector group) the lane belongs to.
    pub roadblock_id: String,
    /// Centre line, in the driving direction.
    pub centerline: Vec<Point>,
    /// Left boundary, in the driving direction.
    pub left_boundary: Vec<Point>,
    /// Right boundary, in the driving direction.
    pub right_boundary: Vec<Point>,
    /// Lanes that continue this one.
    pub successors: Vec<String>,
    /// Lanes this one continues.
    pub predecessors: Vec<String>,
    /// The neighbour on the left with the same driving direction, if any.
    pub left_neighbour: Option<String>,
    /// The neighbour on the right with the same driving direction, if any.
    pub right_neighbour: Option<String>,
    /// Speed limit in m/s, if the map gives one.
    pub speed_limit_mps: Option<f64>,
    /// For a connector: which way it turns off its incoming lane, if the map says.
    pub turn: TurnDirection,
    /// `true` if the importer synthesised this lane (e.g. a road extended past the map edge).
    pub synthetic: bool,
}

/// The turn a lane connector makes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum TurnDirection {
    /// Left turn.
    Left,
    /// Straight on.
    Straight,
    /// Right turn.
    Right,
    /// Not known, or not a connector.
    Unknown,
}

/// A stop line: a segment across a lane.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StopLine {
    /// The lane it belongs to.
    pub lane_id: String,
    /// First end point.
    pub start: Point,
    /// Second end point.
    pub end: Point,
}

/// The map of a scene. It is shared (`Arc`) between the scenes of one source file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Map {
    /// A name for people (e.g. the benchmark id of the source file).
    pub name: String,
    /// Typed polygons.
    pub polygons: Vec<MapPolygon>,
    /// Lanes and lane connectors with their graph (empty when the source gives only polygons).
    pub lanes: Vec<Lane>,
    /// Stop lines.
    pub stop_lines: Vec<StopLine>,
}

impl Map {
    /// The lane with this id.
    pub fn lane(&self, id: &str) -> Option<&Lane> {
        self.lanes.iter().find(|lane| lane.id == id)
    }

    /// The polygon with this id.
    pub fn polygon(&self, id: &str) -> Option<&MapPolygon> {
        self.polygons.iter().find(|polygon| polygon.id == id)
    }
}

/// The state of a traffic light at one frame. NAVSIM's model is red / not red: only [`LightState::Red`]
/// counts as red.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum LightState {
    /// Red.
    Red,
    /// Red and yellow together (the German "get ready" phase).
    RedYellow,
    /// Yellow.
    Yellow,
    /// Green.
    Green,
    /// Off or unknown.
    Unknown,
}

impl LightState {
    /// `true` only for red (NAVSIM's `is_red`).
    pub fn is_red(self) -> bool {
        self == LightState::Red
    }
}

/// The light that governs one lane connector, per frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrafficLight {
    /// The lane connector it governs.
    pub lane_connector_id: String,
    /// State at frames 0..=40.
    pub states: Vec<LightState>,
}

/// The route: the lanes the ego is meant to drive on and a centre line along them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Route {
    /// Ids of every on-route lane and lane connector (NAVSIM's route lane dict). May be empty.
    pub lane_ids: Vec<String>,
    /// The route centre line, in the driving direction.
    pub centerline: Vec<Point>,
}

/// Ego vehicle dimensions, measured from the rear axle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct VehicleParameters {
    /// Width, metres.
    pub width: f64,
    /// Rear axle to front bumper, metres.
    pub front_length: f64,
    /// Rear axle to rear bumper, metres.
    pub rear_length: f64,
    /// Wheel base, metres.
    pub wheel_base: f64,
}

impl VehicleParameters {
    /// nuPlan's "Pacifica", the vehicle of NAVSIM and of every score in this project.
    pub fn pacifica() -> Self {
        VehicleParameters {
            width: 2.297,
            front_length: 4.049,
            rear_length: 1.127,
            wheel_base: 3.089,
        }
    }

    /// Bumper to bumper.
    pub fn length(&self) -> f64 {
        self.front_length + self.rear_length
    }

    /// Rear axle to box centre along the heading.
    pub fn rear_axle_to_center(&self) -> f64 {
        self.length() / 2.0 - self.rear_length
    }

    /// The box corners (FL, RL, RR, FR) at a rear-axle pose.
    pub fn corners(&self, rear_axle: &Pose) -> [Point; 4] {
        let c = rear_axle.offset(self.rear_axle_to_center(), 0.0);
        box_corners(c[0], c[1], rear_axle.heading, self.length(), self.width)
    }
}

/// Ego state: rear-axle pose plus body-frame velocity and acceleration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EgoState {
    /// Rear-axle pose, global frame.
    pub pose: Pose,
    /// Forward velocity, m/s.
    pub vx: f64,
    /// Leftward velocity, m/s.
    pub vy: f64,
    /// Forward acceleration, m/s².
    pub ax: f64,
    /// Leftward acceleration, m/s².
    pub ay: f64,
}

/// An ego state at a time relative to t0.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimedEgoState {
    /// Seconds relative to t0 (negative in the past).
    pub t: f64,
    /// The state.
    pub state: EgoState,
}

/// The high-level command a route planner would give.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DrivingCommand {
    /// Turn left ahead.
    Left,
    /// Go straight.
    Straight,
    /// Turn right ahead.
    Right,
    /// No command.
    Unknown,
}

/// The ego vehicle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Ego {
    /// Dimensions.
    pub vehicle: VehicleParameters,
    /// State at t0.
    pub current: EgoState,
    /// Past states at 2 Hz: t = −1.5, −1.0, −0.5, 0.0 s (the last equals `current`).
    pub history: Vec<TimedEgoState>,
    /// The recorded future at 10 Hz (t = 0.1 … 4.0 s), if one exists. Used only for comparison and the
    /// imitation baseline, never by ZTRS training.
    pub recorded_future: Option<Vec<TimedEgoState>>,
    /// The driving command.
    pub command: DrivingCommand,
}

impl Ego {
    /// The recorded future as poses in the rear-axle frame at t0 (x forward, y left, heading relative),
    /// what a planner's output looks like; `None` without a recorded future or with a non-finite pose.
    pub fn recorded_future_local(&self) -> Option<Vec<Pose>> {
        let future = self.recorded_future.as_ref()?;
        let ego = self.current.pose;
        let local: Vec<Pose> = future
            .iter()
            .map(|t| ego.to_local_pose(&t.state.pose))
            .collect();
        (!local.is_empty() && local.iter().all(Pose::is_finite)).then_some(local)
    }
}

/// The class of another road user or object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum AgentClass {
    /// Cars, trucks, buses, motorcycles.
    Vehicle,
    /// People on foot.
    Pedestrian,
    /// Bicycles.
    Bicycle,
    /// Traffic cone (static).
    TrafficCone,
    /// Barrier (static).
    Barrier,
    /// Construction-zone sign (static).
    CzoneSign,
    /// Any other static object.
    GenericObject,
}

impl AgentClass {
    /// `true` for static objects (NC scores a collision with them 0.5; they count as stopped).
    pub fn is_static(self) -> bool {
        !matches!(
            self,
            AgentClass::Vehicle | AgentClass::Pedestrian | AgentClass::Bicycle
        )
    }

    /// The NAVSIM name (`VEHICLE`, `TRAFFIC_CONE`, ...).
    pub fn navsim_name(self) -> &'static str {
        match self {
            AgentClass::Vehicle => "VEHICLE",
            AgentClass::Pedestrian => "PEDESTRIAN",
            AgentClass::Bicycle => "BICYCLE",
            AgentClass::TrafficCone => "TRAFFIC_CONE",
            AgentClass::Barrier => "BARRIER",
            AgentClass::CzoneSign => "CZONE_SIGN",
            AgentClass::GenericObject => "GENERIC_OBJECT",
        }
    }

    /// Parses a NAVSIM name.
    pub fn from_navsim_name(name: &str) -> Option<Self> {
        Some(match name {
            "VEHICLE" => AgentClass::Vehicle,
            "PEDESTRIAN" => AgentClass::Pedestrian,
            "BICYCLE" => AgentClass::Bicycle,
            "TRAFFIC_CONE" => AgentClass::TrafficCone,
            "BARRIER" => AgentClass::Barrier,
            "CZONE_SIGN" => AgentClass::CzoneSign,
            "GENERIC_OBJECT" => AgentClass::GenericObject,
            _ => return None,
        })
    }
}

/// An agent's box at one frame: centre, heading and global-frame velocity.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentState {
    /// Box centre x.
    pub x: f64,
    /// Box centre y.
    pub y: f64,
    /// Box heading.
    pub heading: f64,
    /// Global-frame velocity x.
    pub vx: f64,
    /// Global-frame velocity y.
    pub vy: f64,
}

/// Another road user or a static object over the 41 frames.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Agent {
    /// Id, unique in the scene.
    pub id: String,
    /// Class.
    pub class: AgentClass,
    /// Box length.
    pub length: f64,
    /// Box width.
    pub width: f64,
    /// State per frame (41 entries); `None` where the agent is absent.
    pub frames: Vec<Option<AgentState>>,
}

impl Agent {
    /// The box corners (FL, RL, RR, FR) at frame `k`, if the agent is present then.
    pub fn corners(&self, k: usize) -> Option<[Point; 4]> {
        let s = self.frames.get(k)?.as_ref()?;
        Some(box_corners(s.x, s.y, s.heading, self.length, self.width))
    }
}

/// One sample: everything needed to plan and score at t0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Stable id, unique in its dataset.
    pub id: String,
    /// Provenance.
    pub source: SceneSource,
    /// The map (shared between the scenes of one source). Not part of the scene's serde form: a
    /// [`crate::Dataset`] file stores each map once and re-links the scenes to it on load.
    #[serde(skip)]
    pub map: Arc<Map>,
    /// The route.
    pub route: Route,
    /// The ego.
    pub ego: Ego,
    /// Other road users and objects, the ego excluded.
    pub agents: Vec<Agent>,
    /// Traffic lights per lane connector.
    pub traffic_lights: Vec<TrafficLight>,
    /// The reference (PDM-Closed) plan as global rear-axle poses at 0.1 s from t0, if computed.
    pub reference_plan: Option<Vec<Pose>>,
}

/// The physical range of a scene's numbers ([`Scene::validate`]): positions, m. No map reaches it
/// (UTM coordinates stay below 1e7 m); beyond it f64 geometry loses the centimetre and the metric's
/// areas and progress overflow.
pub const MAX_ABS_POSITION_M: f64 = 1e8;
/// Headings, rad (a few turns at most in any file).
pub const MAX_ABS_ANGLE_RAD: f64 = 1e3;
/// Speeds (m/s) and accelerations (m/s²).
pub const MAX_ABS_RATE: f64 = 1e3;
/// Object sizes, m.
pub const MAX_SIZE_M: f64 = 1e3;
/// Times relative to t0 (history and recorded future), s: an hour either way (NAVSIM's history is 1.5 s;
/// the comfort metric resamples the history every 0.1 s, so this also bounds that work).
pub const MAX_ABS_TIME_S: f64 = 3600.0;

/// `v` is finite and |v| ≤ `limit`.
pub(crate) fn within(v: f64, limit: f64) -> bool {
    v.is_finite() && v.abs() <= limit
}

/// A pose within the physical range.
fn pose_ok(p: &Pose) -> bool {
    within(p.x, MAX_ABS_POSITION_M)
        && within(p.y, MAX_ABS_POSITION_M)
        && within(p.heading, MAX_ABS_ANGLE_RAD)
}

/// A point within the physical range.
fn point_ok(p: &Point) -> bool {
    within(p[0], MAX_ABS_POSITION_M) && within(p[1], MAX_ABS_POSITION_M)
}

/// What [`Scene::validate`] says of a number outside the range.
pub(crate) const OUT_OF_RANGE: &str = "non-finite, or beyond the physical range (|position| <= 1e8 m, |heading| \
     <= 1e3 rad, |speed|, |acceleration| <= 1e3, |time from t0| <= 3600 s)";

impl Scene {
    /// Checks the invariants of the model: frame counts, finite numbers within the physical range
    /// ([`MAX_ABS_POSITION_M`] and the others), ids that resolve.
    ///
    /// # Errors
    /// [`Error::InvalidScene`] naming the field.
    pub fn validate(&self) -> Result<()> {
        let fail = |field: String, reason: &str| Error::InvalidScene {
            scene_id: self.id.clone(),
            field,
            reason: reason.to_string(),
        };
        let ego_ok = |s: &EgoState| {
            pose_ok(&s.pose)
                && [s.vx, s.vy, s.ax, s.ay]
                    .iter()
                    .all(|&v| within(v, MAX_ABS_RATE))
        };
        if !ego_ok(&self.ego.current) {
            return Err(fail("ego.current".into(), OUT_OF_RANGE));
        }
        let v = &self.ego.vehicle;
        let sizes = [v.width, v.front_length, v.rear_length, v.wheel_base];
        if !sizes.iter().all(|&x| within(x, MAX_SIZE_M) && x > 0.0) {
            return Err(fail(
                "ego.vehicle".into(),
                "width, front and rear length and wheel base must be in (0, 1e3] m",
            ));
        }
        for (i, h) in self.ego.history.iter().enumerate() {
            if !ego_ok(&h.state) || !within(h.t, MAX_ABS_TIME_S) {
                return Err(fail(format!("ego.history[{i}]"), OUT_OF_RANGE));
            }
        }
        if let Some(future) = &self.ego.recorded_future {
            for (i, h) in future.iter().enumerate() {
                if !ego_ok(&h.state) || !within(h.t, MAX_ABS_TIME_S) {
                    return Err(fail(format!("ego.recorded_future[{i}]"), OUT_OF_RANGE));
                }
            }
        }
        for agent in &self.agents {
            if agent.frames.len() != NUM_FRAMES {
                return Err(fail(
                    format!("agents[{}].frames", agent.id),
                    "expected 41 frames",
                ));
            }
            if !(within(agent.length, MAX_SIZE_M) && within(agent.width, MAX_SIZE_M))
                || agent.length <= 0.0
                || agent.width <= 0.0
            {
                return Err(fail(
                    format!("agents[{}].length/width", agent.id),
                    "not a positive size of at most 1e3 m",
                ));
            }
            for (k, s) in agent.frames.iter().enumerate() {
                if let Some(s) = s {
                    let sane = within(s.x, MAX_ABS_POSITION_M)
                        && within(s.y, MAX_ABS_POSITION_M)
                        && within(s.heading, MAX_ABS_ANGLE_RAD)
                        && within(s.vx, MAX_ABS_RATE)
                        && within(s.vy, MAX_ABS_RATE);
                    if !sane {
                        return Err(fail(
                            format!("agents[{}].frames[{k}]", agent.id),
                            OUT_OF_RANGE,
                        ));
                    }
                }
            }
        }
        for light in &self.traffic_lights {
            if light.states.len() != NUM_FRAMES {
                return Err(fail(
                    format!("traffic_lights[{}].states", light.lane_connector_id),
                    "expected 41 states",
                ));
            }
        }
        for lane in &self.map.lanes {
            if let Some(v) = lane.speed_limit_mps
                && !(within(v, MAX_ABS_RATE) && v > 0.0)
            {
                return Err(fail(
                    format!("map.lanes[{}].speed_limit_mps", lane.id),
                    "not a speed in (0, 1e3] m/s",
                ));
            }
            if !lane.centerline.iter().all(point_ok) {
                return Err(fail(
                    format!("map.lanes[{}].centerline", lane.id),
                    OUT_OF_RANGE,
                ));
            }
        }
        for polygon in &self.map.polygons {
            if polygon.exterior.len() < 3 {
                return Err(fail(
                    format!("map.polygons[{}]", polygon.id),
                    "fewer than 3 points",
                ));
            }
            let sane = polygon
                .exterior
                .iter()
                .chain(polygon.holes.iter().flatten())
                .all(point_ok);
            if !sane {
                return Err(fail(format!("map.polygons[{}]", polygon.id), OUT_OF_RANGE));
            }
        }
        if !self.route.centerline.iter().all(point_ok) {
            return Err(fail("route.centerline".into(), OUT_OF_RANGE));
        }
        if let Some(plan) = &self.reference_plan
            && !plan.iter().all(pose_ok)
        {
            return Err(fail("reference_plan".into(), OUT_OF_RANGE));
        }
        Ok(())
    }
}
