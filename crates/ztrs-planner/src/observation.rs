//! What PDM-Closed sees: the objects and red lights at t0, forecast at constant velocity (NAVSIM's
//! `PDMObservation` and `PDMObjectManager`).
//!
//! - **Objects.** Every agent present at frame 0 whose box centre lies within
//!   [`crate::PdmClosedConfig::map_radius_m`] of the ego's box centre. Vehicles, pedestrians and bicycles are
//!   dynamic; every other class is static. Per class only the nearest are kept (by centre distance,
//!   ties by scene order): 50 vehicles, 25 pedestrians, 10 bicycles, 50 static objects.
//! - **Forecast.** A dynamic object's box translates without turning along its heading (flipped by π
//!   when its velocity points backwards, |heading − velocity angle| ≥ π/2) at its speed `|v|`. The
//!   forecast is sampled every [`crate::PdmClosedConfig::observation_sample_steps`] steps and held in
//!   between: step `k` shows the boxes at `⌊k / r⌋ · r · 0.1` s.
//! - **Red lights.** Every traffic light that is red at frame 0 on a lane connector of the route adds the
//!   connector's whole polygon, at every step (the planner does not know the light's future). A scene
//!   whose lights are not scorable (`source.lights_scorable = false`: NGSIM's synthetic signal cycles)
//!   gives none. The metric ignores such lights (TLC sees no red there), and a synthetic cycle is not
//!   what the recorded drivers saw: stopping for it would make the reference plan, hence the EP
//!   normaliser of every trajectory in the scene, brake for a signal that the recorded traffic around
//!   it never followed. So the planner sees the same lights as the metric that scores it.
//! - **Collided at t0.** Objects whose box touches the ego's box at t0, and red-light polygons that
//!   contain the whole ego box, are remembered: the leading-object search ignores them.
//!
//! [`Observation::forecast_scene`] turns the same forecast into a [`Scene`] for the metric, so that the
//! proposals are scored against what the planner predicted, not against the recorded future.

use crate::geometry;
use std::collections::HashSet;
use ztrs_scene::{
    Agent, AgentClass, AgentState, LightState, Point, Scene, TrafficLight, box_corners,
};

const MAX_VEHICLES: usize = 50;
const MAX_PEDESTRIANS: usize = 25;
const MAX_BICYCLES: usize = 10;
const MAX_STATIC: usize = 50;

/// One object the planner sees.
#[derive(Clone, Debug, PartialEq)]
pub struct SeenObject {
    /// The agent's index in the scene.
    pub agent: usize,
    /// Box centre at t0.
    pub centre: Point,
    /// Box heading at t0.
    pub heading: f64,
    /// Forecast velocity (global), zero for static objects.
    pub velocity: Point,
    /// Speed at t0 (|v|; 0 for static objects).
    pub speed: f64,
    /// Whether the object moves (vehicle, pedestrian, bicycle).
    pub dynamic: bool,
    length: f64,
    width: f64,
}

impl SeenObject {
    /// Box corners at `t` seconds after t0 (FL, RL, RR, FR).
    pub fn corners_at(&self, t: f64) -> [Point; 4] {
        box_corners(
            self.centre[0] + t * self.velocity[0],
            self.centre[1] + t * self.velocity[1],
            self.heading,
            self.length,
            self.width,
        )
    }
}

/// The planner's observation of one scene.
#[derive(Clone, Debug)]
pub struct Observation {
    /// The objects, vehicles first, then pedestrians, bicycles and static objects, each nearest first.
    pub objects: Vec<SeenObject>,
    /// Red on-route lane-connector polygons (exterior rings) with their connector ids.
    pub red_lights: Vec<(String, Vec<Point>)>,
    /// Indexes into `objects` of the objects touching the ego at t0.
    pub collided_objects: HashSet<usize>,
    /// Indexes into `red_lights` of the red polygons that contain the ego at t0.
    pub collided_lights: HashSet<usize>,
    sample_steps: usize,
}

impl Observation {
    /// Builds the observation of `scene` with the given map radius and forecast sampling.
    pub fn new(scene: &Scene, map_radius_m: f64, sample_steps: usize) -> Observation {
        let vehicle = &scene.ego.vehicle;
        let ego_pose = scene.ego.current.pose;
        let ego_centre = ego_pose.offset(vehicle.rear_axle_to_center(), 0.0);
        let ego_corners = vehicle.corners(&ego_pose);

        let mut groups: [Vec<(f64, usize, SeenObject)>; 4] = Default::default();
        for (i, agent) in scene.agents.iter().enumerate() {
            let Some(Some(s)) = agent.frames.first() else {
                continue;
            };
            let distance = (s.x - ego_centre[0]).hypot(s.y - ego_centre[1]);
            if distance.is_nan() || distance > map_radius_m {
                continue;
            }
            let group = match agent.class {
                AgentClass::Vehicle => 0,
                AgentClass::Pedestrian => 1,
                AgentClass::Bicycle => 2,
                _ => 3,
            };
            groups[group].push((distance, i, seen(i, agent, s)));
        }
        let caps = [MAX_VEHICLES, MAX_PEDESTRIANS, MAX_BICYCLES, MAX_STATIC];
        let mut objects = Vec::new();
        for (mut group, cap) in groups.into_iter().zip(caps) {
            group.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            objects.extend(group.into_iter().take(cap).map(|(_, _, o)| o));
        }

        let route: HashSet<&str> = scene.route.lane_ids.iter().map(String::as_str).collect();
        let mut red_lights = Vec::new();
        let lights: &[TrafficLight] = if scene.source.lights_scorable {
            &scene.traffic_lights
        } else {
            &[]
        };
        for light in lights {
            let id = light.lane_connector_id.as_str();
            let red = light.states.first().copied() == Some(LightState::Red);
            if !red || !route.contains(id) {
                continue;
            }
            if let Some(polygon) = scene.map.polygon(id)
                && polygon.exterior.len() >= 3
            {
                red_lights.push((id.to_string(), polygon.exterior.clone()));
            }
        }

        let collided_objects = objects
            .iter()
            .enumerate()
            .filter(|(_, o)| geometry::polygon_distance(&o.corners_at(0.0), &ego_corners) == 0.0)
            .map(|(i, _)| i)
            .collect();
        let collided_lights = red_lights
            .iter()
            .enumerate()
            .filter(|(_, (_, ring))| {
                ego_corners
                    .iter()
                    .all(|&c| geometry::point_in_ring(c, ring))
            })
            .map(|(i, _)| i)
            .collect();
        Observation {
            objects,
            red_lights,
            collided_objects,
            collided_lights,
            sample_steps: sample_steps.max(1),
        }
    }

    /// The forecast time (seconds after t0) that step `k` (0.1 s each) shows.
    pub fn sample_time(&self, k: usize) -> f64 {
        ((k / self.sample_steps) * self.sample_steps) as f64 * 0.1
    }

    /// A copy of `scene` whose agents are the seen objects moving as forecast over the 41 frames, whose
    /// lights keep their t0 state, and without recorded future or reference plan: what the planner's
    /// own scorer sees.
    pub fn forecast_scene(&self, scene: &Scene) -> Scene {
        let agents = self
            .objects
            .iter()
            .map(|o| {
                let source = &scene.agents[o.agent];
                Agent {
                    id: source.id.clone(),
                    class: source.class,
                    length: source.length,
                    width: source.width,
                    frames: (0..ztrs_epdms::NUM_STATES)
                        .map(|k| {
                            let t = self.sample_time(k);
                            Some(AgentState {
                                x: o.centre[0] + t * o.velocity[0],
                                y: o.centre[1] + t * o.velocity[1],
                                heading: o.heading,
                                vx: o.velocity[0],
                                vy: o.velocity[1],
                            })
                        })
                        .collect(),
                }
            })
            .collect();
        let mut lights = scene.traffic_lights.clone();
        for light in &mut lights {
            let first = light.states.first().copied().unwrap_or(LightState::Unknown);
            light.states = vec![first; ztrs_epdms::NUM_STATES];
        }
        Scene {
            agents,
            traffic_lights: lights,
            reference_plan: None,
            ego: ztrs_scene::Ego {
                recorded_future: None,
                ..scene.ego.clone()
            },
            ..scene.clone()
        }
    }
}

fn seen(index: usize, agent: &Agent, s: &AgentState) -> SeenObject {
    let dynamic = !agent.class.is_static();
    let speed = if dynamic { s.vx.hypot(s.vy) } else { 0.0 };
    let velocity = if dynamic {
        let velocity_angle = s.vy.atan2(s.vx);
        let forward = ztrs_scene::normalize_angle(s.heading - velocity_angle).abs()
            < std::f64::consts::FRAC_PI_2;
        let track = if forward {
            s.heading
        } else {
            s.heading + std::f64::consts::PI
        };
        [speed * track.cos(), speed * track.sin()]
    } else {
        [0.0, 0.0]
    };
    SeenObject {
        agent: index,
        centre: [s.x, s.y],
        heading: s.heading,
        velocity,
        speed,
        dynamic,
        length: agent.length,
        width: agent.width,
    }
}
