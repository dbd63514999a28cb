//! [`PastAgents`]: agent boxes before t0, for the sensors' motion (the BEV's past channels, the scene
//! tokens' agent histories). A [`crate::Scene`] holds its agents from t0 on only, so the past comes from
//! the recording the scene was cut from (or from the scene's previous frame, whose frame 0 is
//! t0 − 0.5 s).

use crate::{
    AgentClass, Dataset, EntryOrigin, PREVIOUS_TICKS, Point, Recording, RecordingEdit, Scene,
    TICK_S, box_corners,
};

/// One agent box before t0.
#[derive(Clone, Debug, PartialEq)]
pub struct PastBox {
    /// The agent id.
    pub id: String,
    /// Its class.
    pub class: AgentClass,
    /// The corners (FL, RL, RR, FR), world frame.
    pub corners: [Point; 4],
}

/// The boxes of a scene's agents some time before t0.
#[derive(Clone, Debug, PartialEq)]
pub struct PastAgents {
    /// How long before t0, seconds (> 0).
    pub seconds_before_t0: f64,
    /// The boxes of the scene's agents present then.
    pub boxes: Vec<PastBox>,
}

impl PastAgents {
    /// The agent boxes 0.5 s and 1.0 s before t0 of entry `index` of `dataset`, from the recording it
    /// was cut from (none for standalone scenes, such as conformance cases).
    #[must_use]
    pub fn of_entry(dataset: &Dataset, index: usize) -> Vec<PastAgents> {
        Self::of_cut(dataset, index, false)
    }

    /// The agent boxes 0.5 s and 1.0 s before t0 of entry `index`'s previous frame (the sample
    /// [`crate::PREVIOUS_TICKS`] before it), from the recording (none for standalone scenes or an entry
    /// without a previous frame).
    #[must_use]
    pub fn of_previous(dataset: &Dataset, index: usize) -> Vec<PastAgents> {
        Self::of_cut(dataset, index, true)
    }

    fn of_cut(dataset: &Dataset, index: usize, previous: bool) -> Vec<PastAgents> {
        let Some(EntryOrigin::Recording {
            recording,
            key,
            edit,
        }) = dataset.origin(index)
        else {
            return Vec::new();
        };
        let (Some(recording), Some(entry)) = (
            dataset.recordings().get(*recording),
            dataset.entries().get(index),
        ) else {
            return Vec::new();
        };
        let (scene, t0_tick) = if previous {
            match &entry.previous {
                Some(p) => (p, key.scene.t0_tick - PREVIOUS_TICKS),
                None => return Vec::new(),
            }
        } else {
            (&entry.scene, key.scene.t0_tick)
        };
        [0.5, 1.0]
            .into_iter()
            .map(|s| PastAgents::from_recording(recording, edit.as_deref(), t0_tick, scene, s))
            .collect()
    }

    /// The boxes of `scene`'s agents `seconds_before_t0` before its t0 (rounded to a tick), read from the
    /// recording it was cut from at `t0_tick` (the key's `scene.t0_tick`). Only agents of the scene are
    /// taken (the ego is none of them); an agent absent then, or in a gap, has no box.
    /// `edit` is the one the scene was cut with (its added objects are looked up too).
    pub fn from_recording(
        recording: &Recording,
        edit: Option<&RecordingEdit>,
        t0_tick: i64,
        scene: &Scene,
        seconds_before_t0: f64,
    ) -> PastAgents {
        let tick = t0_tick - (seconds_before_t0 / TICK_S).round() as i64;
        let wanted: std::collections::HashSet<&str> =
            scene.agents.iter().map(|a| a.id.as_str()).collect();
        let boxes = recording
            .objects_with(edit)
            .map(|(_, o)| o)
            .filter(|o| wanted.contains(o.id.as_str()))
            .filter(|o| o.covers_without_gap(tick, tick))
            .filter_map(|o| {
                let s = o.at(tick)?;
                (s.x.is_finite() && s.y.is_finite() && s.heading.is_finite()).then(|| PastBox {
                    id: o.id.clone(),
                    class: o.class,
                    corners: box_corners(s.x, s.y, s.heading, o.length, o.width),
                })
            })
            .collect();
        PastAgents {
            seconds_before_t0,
            boxes,
        }
    }

    /// The boxes at frame 0 of `previous` (the same ego's sample 0.5 s before), for the agents of `scene`.
    pub fn from_previous_frame(previous: &Scene, scene: &Scene) -> PastAgents {
        let wanted: std::collections::HashSet<&str> =
            scene.agents.iter().map(|a| a.id.as_str()).collect();
        let boxes = previous
            .agents
            .iter()
            .filter(|a| wanted.contains(a.id.as_str()))
            .filter_map(|a| {
                Some(PastBox {
                    id: a.id.clone(),
                    class: a.class,
                    corners: a.corners(0)?,
                })
            })
            .collect();
        PastAgents {
            seconds_before_t0: 0.5,
            boxes,
        }
    }
}

/// How far a history state or a [`PastAgents`] entry may be from the time asked and still be taken, s.
const BEFORE_TOLERANCE_S: f64 = 0.05;

/// `scene` as it was `seconds` before its t0, for a sensor that stacks the earlier view: the ego at its
/// history state then (`None` when the history has none within 0.05 s), every agent seen then at its
/// box from `past` (centre and heading from the corners, no velocity), the others absent; map, route
/// and lights as at t0 (a scene holds no earlier light states). Nothing after t0 is read: the
/// result's frames after 0 are empty, and it has no recorded future and no reference plan.
#[must_use]
pub fn scene_before(scene: &Scene, past: &[PastAgents], seconds: f64) -> Option<Scene> {
    let then = scene
        .ego
        .history
        .iter()
        .find(|h| (h.t + seconds).abs() <= BEFORE_TOLERANCE_S)?;
    let boxes = past
        .iter()
        .find(|p| (p.seconds_before_t0 - seconds).abs() <= BEFORE_TOLERANCE_S);
    let mut out = scene.clone();
    out.ego.current = then.state;
    out.ego.history.retain(|h| h.t < then.t);
    out.ego.recorded_future = None;
    out.reference_plan = None;
    for agent in &mut out.agents {
        let state = boxes
            .and_then(|p| p.boxes.iter().find(|b| b.id == agent.id))
            .map(|b| {
                let [x, y] = crate::box_centre(&b.corners);
                crate::AgentState {
                    x,
                    y,
                    heading: crate::box_heading(&b.corners),
                    vx: 0.0,
                    vy: 0.0,
                }
            });
        for frame in &mut agent.frames {
            *frame = None;
        }
        if let Some(first) = agent.frames.first_mut() {
            *first = state;
        }
    }
    Some(out)
}
