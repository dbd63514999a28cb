//! Traffic-agent policies: what the other road users do while a plan is scored.
//!
//! - [`Traffic::LogReplay`]: every agent follows its recorded frames (NAVSIM's non-reactive policy; the
//!   reward table and the one-stage evaluation use it).
//! - [`Traffic::Idm`]: reactive vehicles ([`IdmTraffic`]), the analogue of the reference's IDM traffic
//!   for navhard (shared/specs/epdms.md 1.3). The reference puts every vehicle on the rails of the
//!   nuPlan lane graph; our maps are rebuilt from recordings, so a vehicle here keeps **its own recorded
//!   path** and only its speed along it is re-simulated.
//!
//! Rules of [`IdmTraffic::react`], for the 41 frames of a scene and the simulated ego states of the plan
//! being scored:
//! - **Who reacts.** Agents of class vehicle that are present at frame 0 within `radius_m` of the ego's
//!   rear axle and not scripted (the caller names scripted agents: the long-tail generator's hazards keep
//!   their scripts). Every other agent keeps its frames.
//! - **Path.** The agent's recorded box centres from frame 0 on, joined into a polyline, extended
//!   straight along its last heading. Progress `s` is arc length along it; the log's progress at frame
//!   `k` is the arc length of its recorded centre.
//! - **Leaders.** The ego box (the simulated state of that step) and every agent that is off its log at
//!   that step. A leader counts when one of nine points of its box (centre, corners, edge midpoints) lies
//!   ahead on the path within `lookahead_m`, no farther from it than half the follower's width; the gap
//!   is the nearest such point's progress minus the follower's progress and half its length. Recorded
//!   agents that are on their log do not lead: the log already keeps them apart, and an IDM headway
//!   would pull a follower off a log that is not disturbed.
//! - **Speed.** IDM with the reference's constants (minimum gap 1.0 m, headway 1.5 s, maximum
//!   acceleration 1.0 m/s², maximum deceleration 2.0 m/s², acceleration clamped to those), desired speed
//!   the larger of `target_speed_mps` (10 m/s) and the fastest recorded speed of the agent over the
//!   horizon, forward Euler at 0.1 s.
//! - **The log caps it.** An agent on its log with no leader takes its next recorded frame as it is, so
//!   an agent that nothing disturbs replays its log exactly. Otherwise it takes an IDM step, and never
//!   gets ahead of its log: when the step would reach the log's progress of the next frame (within
//!   1 µm), it takes that recorded frame; one that was held back so rejoins its log once it has caught
//!   up. Off the log, the box sits on the path at its progress, heading along the path, velocity along
//!   the heading. An agent's track ends where its recording ends.
//!
//! What this module does not do: steer agents off their paths, change lanes, obey lights (the recorded
//! path already stops where the recording stopped, and the log cap keeps it there) or move the ego.

use std::collections::HashSet;
use ztrs_epdms::SimulatedStates;
use ztrs_scene::{
    Agent, AgentClass, AgentState, FRAME_DT_S, NUM_FRAMES, PolylineFrame, Scene, box_corners,
};

/// The traffic policy of an evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Traffic {
    /// Agents follow their recorded frames.
    #[default]
    LogReplay,
    /// Vehicles react to the ego by IDM along their recorded paths.
    Idm(IdmTraffic),
}

impl Traffic {
    /// The command-line names: `log-replay`, `idm`.
    pub const NAMES: [&'static str; 2] = ["log-replay", "idm"];

    /// The policy named `name` (see [`Traffic::NAMES`]), IDM with its default constants.
    pub fn by_name(name: &str) -> Option<Traffic> {
        match name {
            "log-replay" => Some(Traffic::LogReplay),
            "idm" => Some(Traffic::Idm(IdmTraffic::default())),
            _ => None,
        }
    }

    /// The command-line name.
    pub fn name(&self) -> &'static str {
        match self {
            Traffic::LogReplay => "log-replay",
            Traffic::Idm(_) => "idm",
        }
    }
}

/// Reactive vehicles (module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IdmTraffic {
    /// Desired speed when the agent's recorded speeds are all lower, m/s.
    pub target_speed_mps: f64,
    /// IDM minimum gap to the leader, m.
    pub min_gap_m: f64,
    /// IDM time headway, s.
    pub headway_s: f64,
    /// Largest acceleration, m/s².
    pub accel_max: f64,
    /// Largest deceleration (positive), m/s².
    pub decel_max: f64,
    /// Vehicles farther than this from the ego at t0 are replayed, m.
    pub radius_m: f64,
    /// How far ahead on its path a follower looks for a leader, m.
    pub lookahead_m: f64,
}

impl Default for IdmTraffic {
    /// The reference's constants (shared/specs/epdms.md 1.3), looking 60 m ahead.
    fn default() -> Self {
        IdmTraffic {
            target_speed_mps: 10.0,
            min_gap_m: 1.0,
            headway_s: 1.5,
            accel_max: 1.0,
            decel_max: 2.0,
            radius_m: 100.0,
            lookahead_m: 60.0,
        }
    }
}

/// Nine points of a box: centre, corners, edge midpoints.
fn box_points(x: f64, y: f64, heading: f64, length: f64, width: f64) -> [[f64; 2]; 9] {
    let c = box_corners(x, y, heading, length, width);
    let mid = |a: [f64; 2], b: [f64; 2]| [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    [
        [x, y],
        c[0],
        c[1],
        c[2],
        c[3],
        mid(c[0], c[1]),
        mid(c[1], c[2]),
        mid(c[2], c[3]),
        mid(c[3], c[0]),
    ]
}

/// A leader of one step: the follower it is (`None`: the ego), its nine box points, its speed and
/// heading.
type Leader = (Option<usize>, [[f64; 2]; 9], f64, f64);

/// One reacting agent.
struct Follower {
    index: usize,
    path: PolylineFrame,
    /// The log's progress per frame (`None` once the recording has ended).
    log: Vec<Option<f64>>,
    desired: f64,
    s: f64,
    v: f64,
    on_log: bool,
}

impl IdmTraffic {
    /// The agents of `scene` while the ego drives `ego` (module doc). `scripted` names agents that keep
    /// their frames. Deterministic; the agents come back in the scene's order.
    pub fn react(
        &self,
        scene: &Scene,
        ego: &SimulatedStates,
        scripted: &HashSet<String>,
    ) -> Vec<Agent> {
        let mut agents = scene.agents.clone();
        let axle = ego[0];
        let mut followers: Vec<Follower> = Vec::new();
        for (index, agent) in scene.agents.iter().enumerate() {
            let Some(Some(first)) = agent.frames.first() else {
                continue;
            };
            if agent.class != AgentClass::Vehicle
                || scripted.contains(&agent.id)
                || (first.x - axle.x).hypot(first.y - axle.y) > self.radius_m
            {
                continue;
            }
            let present: Vec<&AgentState> = agent.frames.iter().map_while(|f| f.as_ref()).collect();
            let points: Vec<[f64; 2]> = present.iter().map(|s| [s.x, s.y]).collect();
            let last = present[present.len() - 1];
            let path = PolylineFrame::extended(&points, last.heading, 200.0);
            let mut log = Vec::with_capacity(NUM_FRAMES);
            let mut s = 0.0;
            for k in 0..NUM_FRAMES {
                match agent.frames.get(k).and_then(Option::as_ref) {
                    Some(state) if k < present.len() => {
                        if k > 0 {
                            let p = present[k - 1];
                            s += (state.x - p.x).hypot(state.y - p.y);
                        }
                        log.push(Some(s));
                    }
                    _ => log.push(None),
                }
            }
            let fastest = present
                .iter()
                .map(|s| s.vx.hypot(s.vy))
                .fold(0.0_f64, f64::max);
            followers.push(Follower {
                index,
                path,
                log,
                desired: self.target_speed_mps.max(fastest),
                s: 0.0,
                v: first.vx.hypot(first.vy),
                on_log: true,
            });
        }
        if followers.is_empty() {
            return agents;
        }
        let vehicle = scene.ego.vehicle;
        let d = vehicle.rear_axle_to_center();
        let dt = FRAME_DT_S;
        for (k, e) in ego.iter().enumerate().take(NUM_FRAMES - 1) {
            // Leaders of this step: the ego, then every follower off its log (their frame k as set).
            let mut leaders: Vec<Leader> = vec![(
                None,
                box_points(
                    e.x + d * e.heading.cos(),
                    e.y + d * e.heading.sin(),
                    e.heading,
                    vehicle.length(),
                    vehicle.width,
                ),
                e.vx,
                e.heading,
            )];
            for (fi, f) in followers.iter().enumerate().filter(|(_, f)| !f.on_log) {
                let a = &agents[f.index];
                if let Some(Some(st)) = a.frames.get(k) {
                    leaders.push((
                        Some(fi),
                        box_points(st.x, st.y, st.heading, a.length, a.width),
                        st.vx.hypot(st.vy),
                        st.heading,
                    ));
                }
            }
            for (fi, f) in followers.iter_mut().enumerate() {
                let Some(next_log) = f.log[k + 1] else {
                    agents[f.index].frames[k + 1] = None;
                    continue;
                };
                let agent = &scene.agents[f.index];
                let half_width = agent.width / 2.0;
                let mut gap: Option<(f64, f64)> = None;
                for (owner, points, speed, heading) in &leaders {
                    // A follower off its log is a leader too; it does not lead itself.
                    if *owner == Some(fi) {
                        continue;
                    }
                    for p in points {
                        let Some((s, lateral)) =
                            f.path.project_within(*p, f.s, f.s + self.lookahead_m)
                        else {
                            continue;
                        };
                        if lateral > half_width || s <= f.s {
                            continue;
                        }
                        let g = s - f.s - agent.length / 2.0;
                        let path_heading = f.path.heading(s);
                        let along = speed * (heading - path_heading).cos();
                        if gap.is_none_or(|(best, _)| g < best) {
                            gap = Some((g, along));
                        }
                    }
                }
                if gap.is_none() && f.on_log {
                    // Nothing ahead: the recorded frame, as it is.
                    f.s = next_log;
                    let recorded = scene.agents[f.index].frames[k + 1];
                    f.v = recorded.map_or(f.v, |st| st.vx.hypot(st.vy));
                    agents[f.index].frames[k + 1] = recorded;
                    continue;
                }
                let free = 1.0 - (f.v / f.desired).powi(4);
                let interaction = gap.map_or(0.0, |(g, leader_v)| {
                    let dv = f.v - leader_v;
                    let wanted = self.min_gap_m
                        + (f.v * self.headway_s
                            + f.v * dv / (2.0 * (self.accel_max * self.decel_max).sqrt()))
                        .max(0.0);
                    (wanted / g.max(1e-3)).powi(2)
                });
                let a =
                    (self.accel_max * (free - interaction)).clamp(-self.decel_max, self.accel_max);
                let v_next = (f.v + a * dt).max(0.0);
                let s_idm = f.s + (f.v * dt + 0.5 * a * dt * dt).max(0.0);
                if s_idm >= next_log - 1e-6 {
                    f.s = next_log;
                    f.on_log = true;
                    let recorded = scene.agents[f.index].frames[k + 1];
                    f.v = recorded.map_or(v_next, |st| st.vx.hypot(st.vy));
                    agents[f.index].frames[k + 1] = recorded;
                } else {
                    f.s = s_idm;
                    f.v = v_next;
                    f.on_log = false;
                    let [x, y] = f.path.point(s_idm);
                    let heading = f.path.heading(s_idm);
                    agents[f.index].frames[k + 1] = Some(AgentState {
                        x,
                        y,
                        heading,
                        vx: v_next * heading.cos(),
                        vy: v_next * heading.sin(),
                    });
                }
            }
        }
        agents
    }
}
