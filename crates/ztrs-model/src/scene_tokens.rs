//! The `scene` input (`input.kind = "scene"`): a scene at t0 as a set of tokens, what a perception stack
//! and an HD map hand a planner, instead of the picture rendered from them.
//!
//! Everything is in the ego frame (the rear axle at t0: x forward, y left), so a rigid motion of the
//! whole scene changes no token. Only t0 and the past are read: the agents' boxes and velocities at
//! frame 0, their boxes 0.5 s and 1.0 s before t0 (the caller's [`PastAgents`], from the recording), the
//! map, the route, and the lights' states at frame 0; never frames 1..=40, the recorded future or the
//! reference plan.
//!
//! Tokens, each a row of [`SceneLayout::features`] values and a last value that is 1 for a token and 0
//! for padding:
//! - **agents** (up to K = `agents`): the nearest road users and static objects within `agent_range_m`,
//!   nearest first (by the distance to the millimetre, ties by id): position, heading (cos, sin), velocity, length, width, pedestrian and
//!   bicycle flags (a vehicle has neither), and for 0.5 s and 1.0 s back the displacement since then per
//!   second (a velocity estimate) with a flag saying whether the agent was seen then;
//! - **map** (up to M = `map_chunks`): lane centre lines, lane boundaries (when `boundaries`; a boundary
//!   shared with the left neighbour once, as that lane's right boundary) and stop lines cut into chunks of P = `chunk_points` points `chunk_spacing_m` apart along the line (the
//!   last chunk of a line is shorter), nearest first by their nearest point, within `map_range_m`:
//!   the points, whether the lane is on the route, whether it is a connector, the state of the light
//!   that governs it (red, yellow or red-yellow, green, or unknown; none without a light, and unknown
//!   for every light when the scene's lights are not scorable, as the metric takes them), and its speed
//!   limit.
//!
//! The real tokens come first (agents, then map), the padding after them: the model reads the number
//! of real tokens per sample from the last column and masks the rest
//! ([`crate::ops::attention_masked`]). The ego is not a token here: the model embeds the ego status
//! ([`crate::ego_status_with`]) as one more.
//!
//! Positions are divided by `position_scale_m`, velocities by `speed_scale_mps`, sizes by
//! `size_scale_m` ([`crate::SceneInputConfig`]).

use crate::config::SceneInputConfig;
use ztrs_scene::{
    AgentClass, LightState, PastAgents, Point, PolylineFrame, Pose, Scene, normalize_angle,
};

/// Token types, as the first values of a row (one-hot).
pub const TYPES: usize = 5;
/// Values of an agent token after its type.
pub const AGENT_VALUES: usize = 16;
/// Values of a map token after its type and its 2 P point coordinates.
pub const MAP_EXTRA_VALUES: usize = 7;
/// How far a [`PastAgents`] entry may be from 0.5 s / 1.0 s and still be taken (s).
const PAST_TOLERANCE_S: f64 = 0.05;

/// The layout of the token rows of one config.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SceneLayout {
    /// K.
    pub agents: usize,
    /// M.
    pub map_chunks: usize,
    /// P.
    pub chunk_points: usize,
}

impl SceneLayout {
    /// The layout of `config`.
    pub fn new(config: &SceneInputConfig) -> Self {
        SceneLayout {
            agents: config.agents,
            map_chunks: config.map_chunks,
            chunk_points: config.chunk_points,
        }
    }

    /// Token rows per sample (K + M).
    pub fn tokens(&self) -> usize {
        self.agents + self.map_chunks
    }

    /// Feature values per token (the type, then the larger of the two payloads).
    pub fn features(&self) -> usize {
        TYPES + AGENT_VALUES.max(2 * self.chunk_points + MAP_EXTRA_VALUES)
    }

    /// Values per row: the features and the validity flag.
    pub fn row_width(&self) -> usize {
        self.features() + 1
    }
}

/// What a token is (its type one-hot is this order).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TokenKind {
    /// A road user (vehicle, pedestrian, bicycle).
    Agent,
    /// A static object.
    Static,
    /// A chunk of a lane centre line.
    Centreline,
    /// A chunk of a lane boundary.
    Boundary,
    /// A stop line.
    StopLine,
}

impl TokenKind {
    fn index(self) -> usize {
        match self {
            TokenKind::Agent => 0,
            TokenKind::Static => 1,
            TokenKind::Centreline => 2,
            TokenKind::Boundary => 3,
            TokenKind::StopLine => 4,
        }
    }
}

/// One token before it is flattened, in the ego frame (metres, radians): what `show-sensor --sensor
/// scene` draws.
#[derive(Clone, Debug, PartialEq)]
pub struct Token {
    /// The type.
    pub kind: TokenKind,
    /// An agent's box corners (FL, RL, RR, FR), or a chunk's points.
    pub points: Vec<Point>,
    /// The values after the type one-hot (scaled), as the row holds them.
    pub values: Vec<f32>,
    /// A map chunk's light (`None`: no light governs it, or not a map chunk).
    pub light: Option<LightState>,
    /// A map chunk on the route.
    pub on_route: bool,
}

/// The tokens of `scene` under `config`, real ones only, in row order (agents nearest first, then map
/// chunks nearest first).
pub fn scene_tokens(scene: &Scene, past: &[PastAgents], config: &SceneInputConfig) -> Vec<Token> {
    let ego = scene.ego.current.pose;
    let mut tokens = agent_tokens(scene, past, config, &ego);
    tokens.extend(map_tokens(scene, config, &ego));
    tokens
}

/// [`scene_tokens`] as K + M rows of [`SceneLayout::row_width`] values appended to `out`, the real
/// tokens first, each ending in 1, then padding rows of zeros.
pub fn write_scene_tokens(
    scene: &Scene,
    past: &[PastAgents],
    config: &SceneInputConfig,
    out: &mut Vec<f32>,
) {
    let layout = SceneLayout::new(config);
    let tokens = scene_tokens(scene, past, config);
    let width = layout.row_width();
    for token in &tokens {
        let start = out.len();
        out.resize(start + width, 0.0);
        let row = &mut out[start..];
        row[token.kind.index()] = 1.0;
        for (slot, &v) in row[TYPES..width - 1].iter_mut().zip(&token.values) {
            *slot = v;
        }
        row[width - 1] = 1.0;
    }
    out.resize(out.len() + (layout.tokens() - tokens.len()) * width, 0.0);
}

fn millimetres(d: f64) -> f64 {
    (d * 1000.0).round()
}

fn distance(a: Point, b: Point) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn scaled(v: f64, scale: f64) -> f32 {
    (v / scale) as f32
}

/// A vector of the world frame turned into the ego frame (rotation only).
fn rotate_into(ego: &Pose, x: f64, y: f64) -> (f64, f64) {
    let (s, c) = ego.heading.sin_cos();
    (c * x + s * y, -s * x + c * y)
}

fn agent_tokens(
    scene: &Scene,
    past: &[PastAgents],
    config: &SceneInputConfig,
    ego: &Pose,
) -> Vec<Token> {
    let origin = [ego.x, ego.y];
    let mut near: Vec<(f64, &ztrs_scene::Agent, ztrs_scene::AgentState)> = scene
        .agents
        .iter()
        .filter_map(|a| {
            let s = (*a.frames.first()?)?;
            let finite = [s.x, s.y, s.heading, s.vx, s.vy, a.length, a.width]
                .iter()
                .all(|v| v.is_finite());
            let d = distance([s.x, s.y], origin);
            (finite && d <= config.agent_range_m).then_some((d, a, s))
        })
        .collect();
    near.sort_by(|a, b| {
        millimetres(a.0)
            .total_cmp(&millimetres(b.0))
            .then_with(|| a.1.id.cmp(&b.1.id))
    });
    near.truncate(config.agents);
    let back = |seconds: f64| {
        past.iter()
            .find(|p| (p.seconds_before_t0 - seconds).abs() <= PAST_TOLERANCE_S)
    };
    let history = [back(0.5), back(1.0)];
    near.into_iter()
        .map(|(_, a, s)| {
            let centre = ego.to_local([s.x, s.y]);
            let heading = normalize_angle(s.heading - ego.heading);
            let (vx, vy) = rotate_into(ego, s.vx, s.vy);
            let mut values = vec![
                scaled(centre[0], config.position_scale_m),
                scaled(centre[1], config.position_scale_m),
                heading.cos() as f32,
                heading.sin() as f32,
                scaled(vx, config.speed_scale_mps),
                scaled(vy, config.speed_scale_mps),
                scaled(a.length, config.size_scale_m),
                scaled(a.width, config.size_scale_m),
                f32::from(u8::from(a.class == AgentClass::Pedestrian)),
                f32::from(u8::from(a.class == AgentClass::Bicycle)),
            ];
            for (seconds, entry) in [0.5, 1.0].into_iter().zip(history) {
                let then = entry
                    .and_then(|p| p.boxes.iter().find(|b| b.id == a.id))
                    .map(|b| {
                        let [x, y] = ztrs_scene::box_centre(&b.corners);
                        rotate_into(ego, (s.x - x) / seconds, (s.y - y) / seconds)
                    })
                    .filter(|(x, y)| x.is_finite() && y.is_finite());
                match then {
                    Some((dx, dy)) => values.extend([
                        scaled(dx, config.speed_scale_mps),
                        scaled(dy, config.speed_scale_mps),
                        1.0,
                    ]),
                    None => values.extend([0.0, 0.0, 0.0]),
                }
            }
            let corners = ztrs_scene::box_corners(s.x, s.y, s.heading, a.length, a.width)
                .map(|p| ego.to_local(p));
            Token {
                kind: if a.class.is_static() {
                    TokenKind::Static
                } else {
                    TokenKind::Agent
                },
                points: corners.to_vec(),
                values,
                light: None,
                on_route: false,
            }
        })
        .collect()
}

/// One candidate map chunk before the nearest are kept.
struct Chunk {
    distance: f64,
    kind: TokenKind,
    /// Which line (its order in the map) and which chunk of it, for a deterministic order on ties.
    line: usize,
    part: usize,
    points: Vec<Point>,
    lane: Option<usize>,
}

/// The chunks of one polyline (world frame), each of `p` points `spacing` apart (the last shorter).
fn chunks_of(line: &[Point], p: usize, spacing: f64) -> Vec<Vec<Point>> {
    let Some(frame) = PolylineFrame::new(line) else {
        return Vec::new();
    };
    let length = frame.length();
    let span = spacing * (p - 1) as f64;
    let count = ((length / span).ceil() as usize).max(1);
    (0..count)
        .map(|j| {
            let (a, b) = (j as f64 * span, ((j + 1) as f64 * span).min(length));
            (0..p)
                .map(|i| frame.point(a + (b - a) * i as f64 / (p - 1) as f64))
                .collect()
        })
        .collect()
}

fn map_tokens(scene: &Scene, config: &SceneInputConfig, ego: &Pose) -> Vec<Token> {
    let origin = [ego.x, ego.y];
    let map = &scene.map;
    let (p, spacing) = (config.chunk_points, config.chunk_spacing_m);
    // A line is worth cutting only if some point of it can be within range: its vertices' nearest
    // distance minus the longest gap between them bounds that from below.
    let reachable = |line: &[Point]| {
        let near = line
            .iter()
            .map(|&q| distance(q, origin))
            .fold(f64::INFINITY, f64::min);
        let gap = line
            .windows(2)
            .map(|w| distance(w[0], w[1]))
            .fold(0.0, f64::max);
        near - gap <= config.map_range_m
    };
    let stops: Vec<[Point; 2]> = map.stop_lines.iter().map(|s| [s.start, s.end]).collect();
    let mut lines: Vec<(TokenKind, Option<usize>, &[Point])> = Vec::new();
    for (i, lane) in map.lanes.iter().enumerate() {
        lines.push((TokenKind::Centreline, Some(i), &lane.centerline));
        if config.boundaries {
            // A boundary shared with the lane to the left is that lane's right boundary: taken once.
            if lane.left_neighbour.is_none() {
                lines.push((TokenKind::Boundary, Some(i), &lane.left_boundary));
            }
            lines.push((TokenKind::Boundary, Some(i), &lane.right_boundary));
        }
    }
    for (stop, points) in map.stop_lines.iter().zip(&stops) {
        let lane = map.lanes.iter().position(|l| l.id == stop.lane_id);
        lines.push((TokenKind::StopLine, lane, points));
    }
    let mut chunks: Vec<Chunk> = Vec::new();
    for (line, (kind, lane, points)) in lines.iter().enumerate() {
        if points.len() < 2 || !points.iter().flatten().all(|v| v.is_finite()) {
            continue;
        }
        if !reachable(points) {
            continue;
        }
        for (part, chunk) in chunks_of(points, p, spacing).into_iter().enumerate() {
            let distance = chunk
                .iter()
                .map(|&q| distance(q, origin))
                .fold(f64::INFINITY, f64::min);
            if distance <= config.map_range_m {
                chunks.push(Chunk {
                    distance,
                    kind: *kind,
                    line,
                    part,
                    points: chunk,
                    lane: *lane,
                });
            }
        }
    }
    // Nearest first by the distance to the millimetre, so that chunks equally far (a lane's two
    // boundaries around the ego) keep their map order under any rigid motion.
    chunks.sort_by(|a, b| {
        millimetres(a.distance)
            .total_cmp(&millimetres(b.distance))
            .then(a.line.cmp(&b.line))
            .then(a.part.cmp(&b.part))
    });
    chunks.truncate(config.map_chunks);
    chunks
        .into_iter()
        .map(|c| {
            let lane = c.lane.and_then(|i| map.lanes.get(i));
            let on_route = lane.is_some_and(|l| scene.route.lane_ids.contains(&l.id));
            let light = lane.and_then(|l| {
                let light = scene
                    .traffic_lights
                    .iter()
                    .find(|t| t.lane_connector_id == l.id)?;
                Some(if scene.source.lights_scorable {
                    light.states.first().copied().unwrap_or(LightState::Unknown)
                } else {
                    LightState::Unknown
                })
            });
            let local: Vec<Point> = c.points.iter().map(|&q| ego.to_local(q)).collect();
            let mut values: Vec<f32> = local
                .iter()
                .flat_map(|q| {
                    [
                        scaled(q[0], config.position_scale_m),
                        scaled(q[1], config.position_scale_m),
                    ]
                })
                .collect();
            let flag = |b: bool| f32::from(u8::from(b));
            values.extend([
                flag(on_route),
                flag(lane.is_some_and(|l| l.is_connector)),
                flag(light == Some(LightState::Red)),
                flag(matches!(
                    light,
                    Some(LightState::Yellow | LightState::RedYellow)
                )),
                flag(light == Some(LightState::Green)),
                flag(light == Some(LightState::Unknown)),
                lane.and_then(|l| l.speed_limit_mps)
                    .filter(|v| v.is_finite())
                    .map_or(0.0, |v| scaled(v, config.speed_scale_mps)),
            ]);
            Token {
                kind: c.kind,
                points: local,
                values,
                light,
                on_route,
            }
        })
        .collect()
}

#[cfg(test)]
#[path = "scene_tokens_tests.rs"]
mod tests;
