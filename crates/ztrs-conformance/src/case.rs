//! The typed case files (contract: `shared/conformance/README.md`): scene cases (`epdms-case-v1`,
//! sections 2 and 3) and extended-comfort cases (`epdms-ec-case-v1`, section 4), with their expected
//! outputs.
//!
//! Every struct mirrors one JSON object of the README field for field and refuses unknown keys; numbers are
//! parsed bit-exactly (serde_json with `float_roundtrip`). Shapes the JSON types cannot express are checked
//! by [`SceneCase::validate`] and [`EcCase::validate`] (the readers of [`crate::suite`] call them): 41
//! states per simulated trajectory, 40 poses per hand-made plan, 14 HC history states, one expected value
//! per proposal, listed proposal indices in range.

use crate::Result;
use crate::error::invalid;
use serde::Deserialize;
use std::path::Path;
use ztrs_scene::{EgoState, NUM_FRAMES, Pose};

/// The `format` string of a scene case.
pub const SCENE_CASE_FORMAT: &str = "epdms-case-v1";
/// The `format` string of an extended-comfort case.
pub const EC_CASE_FORMAT: &str = "epdms-ec-case-v1";
/// Poses of a plan (t = 0.1 … 4.0 s).
pub const PLAN_POSES: usize = NUM_FRAMES - 1;
/// HC history states (t = −1.5 … −0.2 s, README 2.2).
pub const HC_HISTORY_STATES: usize = 14;
/// HC sub-checks (README 3.1 `hc_checks`).
pub const HC_CHECKS: usize = 6;

/// One simulated state: `[x, y, heading, vx, vy, ax, ay, steering_angle, steering_rate, yaw_rate,
/// yaw_accel]` at the rear axle (README 3.3).
pub type StateRow = [f64; 11];

// ---------------------------------------------------------------------------------------------------------
// Inputs shared by both formats.

/// `vehicle`: the ego's dimensions (README 1); `length` and `rear_axle_to_center` are redundant.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleRecord {
    /// Width, m.
    pub width: f64,
    /// Rear axle to front bumper, m.
    pub front_length: f64,
    /// Rear axle to rear bumper, m.
    pub rear_length: f64,
    /// Wheel base, m.
    pub wheel_base: f64,
    /// Total length, m (checked against front + rear length).
    pub length: Option<f64>,
    /// Rear axle to box centre, m (checked).
    pub rear_axle_to_center: Option<f64>,
}

/// `ego`: rear-axle pose, body-frame velocity and acceleration (README 2.1).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EgoRecord {
    /// Global x, m.
    pub x: f64,
    /// Global y, m.
    pub y: f64,
    /// Heading, rad.
    pub heading: f64,
    /// Forward velocity, m/s.
    pub vx: f64,
    /// Leftward velocity, m/s.
    pub vy: f64,
    /// Forward acceleration, m/s².
    pub ax: f64,
    /// Leftward acceleration, m/s².
    pub ay: f64,
}

impl EgoRecord {
    /// As a scene ego state (values as stored).
    pub fn state(&self) -> EgoState {
        EgoState {
            pose: Pose::new(self.x, self.y, self.heading),
            vx: self.vx,
            vy: self.vy,
            ax: self.ax,
            ay: self.ay,
        }
    }
}

/// A `proposals` entry (README 2.8): a vocabulary entry or a hand-made plan of 40 local poses.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(try_from = "RawProposal")]
pub enum Proposal {
    /// `{"vocab_index": i}`.
    Vocabulary {
        /// Entry of the 8192-entry vocabulary.
        index: usize,
    },
    /// `{"id": name, "poses": [40 × [x, y, heading]]}` (the count is checked by the `validate` methods).
    HandMade {
        /// Its name (`follow_v`, `swerve`, ...).
        id: String,
        /// 40 poses at t = 0.1 … 4.0 s in the frame of the ego rear axle at t = 0.
        poses: Vec<Pose>,
    },
}

impl Proposal {
    /// `vocab#<i>` or the hand-made plan's id (the label of reports).
    pub fn label(&self) -> String {
        match self {
            Proposal::Vocabulary { index } => format!("vocab#{index}"),
            Proposal::HandMade { id, .. } => id.clone(),
        }
    }

    /// The 40 local poses; `vocabulary(i)` gives entry i of the vocabulary. `None` if the entry does not
    /// exist.
    pub fn poses<P: Into<Vec<Pose>>>(
        &self,
        vocabulary: impl FnOnce(usize) -> Option<P>,
    ) -> Option<Vec<Pose>> {
        match self {
            Proposal::Vocabulary { index } => vocabulary(*index).map(Into::into),
            Proposal::HandMade { poses, .. } => Some(poses.clone()),
        }
    }
}

/// The JSON object of a proposal before the one-of check.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProposal {
    vocab_index: Option<usize>,
    id: Option<String>,
    poses: Option<Vec<[f64; 3]>>,
}

impl TryFrom<RawProposal> for Proposal {
    type Error = String;
    fn try_from(raw: RawProposal) -> std::result::Result<Self, String> {
        match raw {
            RawProposal {
                vocab_index: Some(index),
                id: None,
                poses: None,
            } => Ok(Proposal::Vocabulary { index }),
            RawProposal {
                vocab_index: None,
                id: Some(id),
                poses: Some(poses),
            } => Ok(Proposal::HandMade {
                id,
                poses: poses.iter().map(|p| Pose::new(p[0], p[1], p[2])).collect(),
            }),
            _ => Err(
                "a proposal is either {\"vocab_index\": i} or {\"id\": name, \"poses\": [...]}"
                    .into(),
            ),
        }
    }
}

// ---------------------------------------------------------------------------------------------------------
// Scene cases.

/// A scene case (`"format": "epdms-case-v1"`, README section 2).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneCase {
    /// [`SCENE_CASE_FORMAT`].
    pub format: String,
    /// Unique name (the file name without `.json`).
    pub case_id: String,
    /// Scene family (`straight`, `curve`, `intersection`, `carpark`, `edge`).
    pub kind: String,
    /// Generator seed (information only).
    pub seed: u64,
    /// Free-text description (never needed for scoring).
    pub tags: Vec<String>,
    /// Sampling.
    pub time: SceneTime,
    /// Ego dimensions.
    pub vehicle: VehicleRecord,
    /// Ego state at t = 0.
    pub ego: EgoRecord,
    /// Past ego states for HC (4 entries at t = −1.5, −1.0, −0.5, 0.0 s).
    pub history: Vec<HistoryRecord>,
    /// The map polygons.
    pub map: MapRecord,
    /// On-route LANE / LANE_CONNECTOR polygon ids.
    pub route_lane_ids: Vec<String>,
    /// Route centre line, `[x, y]` points.
    pub centerline: Vec<[f64; 2]>,
    /// Red/green state per lane connector and frame.
    pub traffic_lights: Vec<LightRecord>,
    /// Other traffic and static objects.
    pub agents: Vec<AgentRecord>,
    /// The PDM-Closed trajectory (the EP normaliser, scored as proposal 0).
    pub reference_plan: ReferencePlanRecord,
    /// The plans to score.
    pub proposals: Vec<Proposal>,
    /// The reference's outputs (README section 3).
    pub expected: SceneExpected,
}

/// `time` of a scene case.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneTime {
    /// The current time, µs.
    pub t0_us: i64,
    /// Step, s.
    pub dt_s: f64,
    /// Future poses (40).
    pub num_poses: usize,
}

/// One `history` entry: an ego state with its time.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HistoryRecord {
    /// Time relative to t0, s.
    pub t: f64,
    /// Global x, m.
    pub x: f64,
    /// Global y, m.
    pub y: f64,
    /// Heading, rad.
    pub heading: f64,
    /// Forward velocity, m/s.
    pub vx: f64,
    /// Leftward velocity, m/s.
    pub vy: f64,
    /// Forward acceleration, m/s².
    pub ax: f64,
    /// Leftward acceleration, m/s².
    pub ay: f64,
}

impl HistoryRecord {
    /// The state without its time.
    pub fn ego(&self) -> EgoRecord {
        EgoRecord {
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
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapRecord {
    /// Every polygon.
    pub polygons: Vec<PolygonRecord>,
}

/// One `map.polygons` entry.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolygonRecord {
    /// Unique id.
    pub id: String,
    /// `ROADBLOCK`, `LANE`, `LANE_CONNECTOR`, `INTERSECTION` or `CARPARK_AREA`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Exterior ring, not closed.
    pub ring: Vec<[f64; 2]>,
    /// Holes (optional in the file).
    #[serde(default)]
    pub holes: Vec<Vec<[f64; 2]>>,
}

/// One `traffic_lights` entry.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightRecord {
    /// The lane connector the light controls.
    pub lane_connector_id: String,
    /// 41 states, `true` = red.
    pub red: Vec<bool>,
}

/// One `agents` entry; a frame is `[x, y, heading, vx, vy]` or `null` (absent).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentRecord {
    /// Unique id.
    pub id: String,
    /// NAVSIM type (`VEHICLE`, `PEDESTRIAN`, ..., `GENERIC_OBJECT`).
    #[serde(rename = "type")]
    pub kind: String,
    /// Box length, m.
    pub length: f64,
    /// Box width, m.
    pub width: f64,
    /// 41 frames.
    pub frames: Vec<Option<[f64; 5]>>,
}

/// `reference_plan`: 41 global rear-axle poses.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferencePlanRecord {
    /// `[x, y, heading]` at t = 0 … 4 s.
    pub poses: Vec<[f64; 3]>,
}

/// `expected` of a scene case (README section 3).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneExpected {
    /// Per-proposal outputs (3.1).
    pub proposals: ExpectedProposals,
    /// The reference plan scored as proposal 0 (3.2).
    pub reference_plan: ExpectedReference,
    /// Simulated states of some proposals (3.3).
    pub simulated_states: ListedStates,
    /// The 14 interpolated HC history states (3.4).
    pub hc_history_states: Vec<StateRow>,
}

/// The seven discrete sub-scores of one trajectory as the reference gave them (EP, which has two modes,
/// and EC, which needs two frames, are elsewhere).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpectedSubScores {
    /// No at-fault collision {0, 0.5, 1}.
    pub nc: f64,
    /// Drivable area compliance {0, 1}.
    pub dac: f64,
    /// Driving direction compliance {0, 0.5, 1}.
    pub ddc: f64,
    /// Traffic light compliance {0, 1}.
    pub tlc: f64,
    /// Time to collision within bound {0, 1}.
    pub ttc: f64,
    /// Lane keeping {0, 1}.
    pub lk: f64,
    /// History comfort {0, 1}.
    pub hc: f64,
}

impl ExpectedSubScores {
    /// The sub-score with this short key (`nc`, ...) or NAVSIM name (`no_at_fault_collisions`, ...), as
    /// `ztrs_epdms::SubScore` spells them; `None` for EP, EC and unknown names.
    pub fn get(&self, name: &str) -> Option<f64> {
        Some(match name {
            "nc" | "no_at_fault_collisions" => self.nc,
            "dac" | "drivable_area_compliance" => self.dac,
            "ddc" | "driving_direction_compliance" => self.ddc,
            "tlc" | "traffic_light_compliance" => self.tlc,
            "ttc" | "time_to_collision_within_bound" => self.ttc,
            "lk" | "lane_keeping" => self.lk,
            "hc" | "history_comfort" => self.hc,
            _ => return None,
        })
    }
}

/// `expected.proposals`: one array per quantity, aligned with `proposals` (README 3.1).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpectedProposals {
    /// NC.
    pub nc: Vec<f64>,
    /// DAC.
    pub dac: Vec<f64>,
    /// DDC.
    pub ddc: Vec<f64>,
    /// TLC.
    pub tlc: Vec<f64>,
    /// TTC.
    pub ttc: Vec<f64>,
    /// LK.
    pub lk: Vec<f64>,
    /// HC.
    pub hc: Vec<f64>,
    /// EP, evaluation mode.
    pub ep_eval: Vec<f64>,
    /// EP, reward mode (`gen_gt`).
    pub ep_gen_gt: Vec<f64>,
    /// pdm_score with `ep_eval`.
    pub pdm_score_eval: Vec<f64>,
    /// pdm_score with `ep_gen_gt`.
    pub pdm_score_gen_gt: Vec<f64>,
    /// Raw progress, m.
    pub progress_raw: Vec<f64>,
    /// NC·DAC·DDC·TLC.
    pub multiplier: Vec<f64>,
    /// Step of the first at-fault collision.
    pub collision_time_idx: Vec<Option<usize>>,
    /// First step with a TTC violation.
    pub ttc_time_idx: Vec<Option<usize>>,
    /// HC sub-checks (lon accel, lat accel, jerk magnitude, lon jerk, yaw accel, yaw rate).
    pub hc_checks: Vec<[bool; HC_CHECKS]>,
    /// HC margins per check (absent in the full-vocabulary case).
    #[serde(default)]
    pub hc_margins: Option<Vec<[f64; HC_CHECKS]>>,
    /// What is fragile under tiny perturbations (README 6.2).
    pub boundary_sensitive: Vec<Vec<String>>,
    /// Largest simulated-pose change under rounding-level reference perturbations.
    pub sim_sensitivity: Vec<f64>,
}

/// The expected outputs of one proposal, gathered from the columns of [`ExpectedProposals`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpectedProposal<'a> {
    /// The seven discrete sub-scores.
    pub sub_scores: ExpectedSubScores,
    /// EP, evaluation mode.
    pub ep_eval: f64,
    /// EP, reward mode.
    pub ep_gen_gt: f64,
    /// pdm_score, evaluation mode.
    pub pdm_score_eval: f64,
    /// pdm_score, reward mode.
    pub pdm_score_gen_gt: f64,
    /// Raw progress, m.
    pub progress_raw: f64,
    /// NC·DAC·DDC·TLC.
    pub multiplier: f64,
    /// Step of the first at-fault collision.
    pub collision_time_idx: Option<usize>,
    /// First step with a TTC violation.
    pub ttc_time_idx: Option<usize>,
    /// HC sub-checks.
    pub hc_checks: [bool; HC_CHECKS],
    /// HC margins, if the case has them.
    pub hc_margins: Option<[f64; HC_CHECKS]>,
    /// Boundary-sensitive names.
    pub boundary_sensitive: &'a [String],
    /// Simulation sensitivity.
    pub sim_sensitivity: f64,
}

impl ExpectedProposals {
    /// The number of proposals (the length of `nc`; [`SceneCase::validate`] checks the others).
    pub fn len(&self) -> usize {
        self.nc.len()
    }

    /// `true` if there is no proposal.
    pub fn is_empty(&self) -> bool {
        self.nc.is_empty()
    }

    /// Proposal `i`'s outputs; `None` if `i` is out of range of any column.
    pub fn get(&self, i: usize) -> Option<ExpectedProposal<'_>> {
        Some(ExpectedProposal {
            sub_scores: ExpectedSubScores {
                nc: *self.nc.get(i)?,
                dac: *self.dac.get(i)?,
                ddc: *self.ddc.get(i)?,
                tlc: *self.tlc.get(i)?,
                ttc: *self.ttc.get(i)?,
                lk: *self.lk.get(i)?,
                hc: *self.hc.get(i)?,
            },
            ep_eval: *self.ep_eval.get(i)?,
            ep_gen_gt: *self.ep_gen_gt.get(i)?,
            pdm_score_eval: *self.pdm_score_eval.get(i)?,
            pdm_score_gen_gt: *self.pdm_score_gen_gt.get(i)?,
            progress_raw: *self.progress_raw.get(i)?,
            multiplier: *self.multiplier.get(i)?,
            collision_time_idx: *self.collision_time_idx.get(i)?,
            ttc_time_idx: *self.ttc_time_idx.get(i)?,
            hc_checks: *self.hc_checks.get(i)?,
            hc_margins: match &self.hc_margins {
                Some(m) => Some(*m.get(i)?),
                None => None,
            },
            boundary_sensitive: self.boundary_sensitive.get(i)?,
            sim_sensitivity: *self.sim_sensitivity.get(i)?,
        })
    }

    /// Every column with its key and length, for the alignment check.
    fn lengths(&self) -> Vec<(&'static str, usize)> {
        let mut out = vec![
            ("nc", self.nc.len()),
            ("dac", self.dac.len()),
            ("ddc", self.ddc.len()),
            ("tlc", self.tlc.len()),
            ("ttc", self.ttc.len()),
            ("lk", self.lk.len()),
            ("hc", self.hc.len()),
            ("ep_eval", self.ep_eval.len()),
            ("ep_gen_gt", self.ep_gen_gt.len()),
            ("pdm_score_eval", self.pdm_score_eval.len()),
            ("pdm_score_gen_gt", self.pdm_score_gen_gt.len()),
            ("progress_raw", self.progress_raw.len()),
            ("multiplier", self.multiplier.len()),
            ("collision_time_idx", self.collision_time_idx.len()),
            ("ttc_time_idx", self.ttc_time_idx.len()),
            ("hc_checks", self.hc_checks.len()),
            ("boundary_sensitive", self.boundary_sensitive.len()),
            ("sim_sensitivity", self.sim_sensitivity.len()),
        ];
        if let Some(m) = &self.hc_margins {
            out.push(("hc_margins", m.len()));
        }
        out
    }
}

impl ExpectedProposal<'_> {
    /// `true` if `name` is listed in this proposal's `boundary_sensitive`.
    pub fn is_boundary_sensitive(&self, name: &str) -> bool {
        self.boundary_sensitive.iter().any(|s| s == name)
    }
}

/// `expected.reference_plan`: the reference plan scored as proposal 0 (README 3.2).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpectedReference {
    /// NC.
    pub nc: f64,
    /// DAC.
    pub dac: f64,
    /// DDC.
    pub ddc: f64,
    /// TLC.
    pub tlc: f64,
    /// TTC.
    pub ttc: f64,
    /// LK.
    pub lk: f64,
    /// HC.
    pub hc: f64,
    /// Raw progress, m.
    pub progress_raw: f64,
    /// NC·DAC·DDC·TLC.
    pub multiplier: f64,
    /// progress_raw · multiplier: the EP normaliser masked_0.
    pub masked_progress: f64,
    /// EP, reward mode.
    pub ep_gen_gt: f64,
    /// pdm_score, reward mode.
    pub pdm_score_gen_gt: f64,
    /// HC sub-checks.
    pub hc_checks: [bool; HC_CHECKS],
    /// Boundary-sensitive names.
    pub boundary_sensitive: Vec<String>,
    /// Simulation sensitivity.
    pub sim_sensitivity: f64,
    /// 41 simulated states.
    pub simulated_states: Vec<StateRow>,
}

impl ExpectedReference {
    /// The seven discrete sub-scores.
    pub fn sub_scores(&self) -> ExpectedSubScores {
        ExpectedSubScores {
            nc: self.nc,
            dac: self.dac,
            ddc: self.ddc,
            tlc: self.tlc,
            ttc: self.ttc,
            lk: self.lk,
            hc: self.hc,
        }
    }

    /// `true` if `name` is listed in `boundary_sensitive`.
    pub fn is_boundary_sensitive(&self, name: &str) -> bool {
        self.boundary_sensitive.iter().any(|s| s == name)
    }
}

/// `expected.simulated_states`: the simulated states of some proposals (README 3.3).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ListedStates {
    /// Indices into `proposals`.
    pub proposal_indices: Vec<usize>,
    /// 41 states per listed proposal.
    pub states: Vec<Vec<StateRow>>,
}

impl ListedStates {
    /// `(proposal index, its 41 states)` pairs.
    pub fn iter(&self) -> impl Iterator<Item = (usize, &[StateRow])> {
        self.proposal_indices
            .iter()
            .copied()
            .zip(self.states.iter().map(Vec::as_slice))
    }
}

/// Checks a list length.
pub(crate) fn check_len(
    path: &Path,
    element: &str,
    field: &str,
    found: usize,
    expected: usize,
) -> Result<()> {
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

/// Checks that the list is not empty and every hand-made plan has [`PLAN_POSES`] poses; `element` names
/// the list (`proposals`).
fn check_plans<'a>(
    path: &Path,
    element: &str,
    plans: impl IntoIterator<Item = &'a Proposal>,
) -> Result<()> {
    let mut count = 0;
    for (i, plan) in plans.into_iter().enumerate() {
        count += 1;
        if let Proposal::HandMade { id, poses } = plan {
            check_len(
                path,
                &format!("{element}[{i}] ({id})"),
                "poses",
                poses.len(),
                PLAN_POSES,
            )?;
        }
    }
    if count == 0 {
        // A case checks what the metric says about its proposals: without one there is nothing to
        // compare, which is a broken case, not a passed one.
        return Err(invalid(
            path,
            "case file",
            element,
            "an empty list (a case scores at least one proposal)",
        ));
    }
    Ok(())
}

/// Checks the format string.
pub(crate) fn check_format(path: &Path, found: &str, expected: &str) -> Result<()> {
    if found == expected {
        Ok(())
    } else {
        Err(invalid(
            path,
            "case file",
            "format",
            format!("found {found:?}, expected {expected:?}"),
        ))
    }
}

impl SceneCase {
    /// Checks what the JSON types cannot: the format, one expected value per proposal, 41 states per
    /// simulated trajectory, 14 HC history states, listed indices in range. The scene inputs are checked
    /// by [`SceneCase::to_scene`].
    ///
    /// # Errors
    /// [`Error::Invalid`](crate::Error::Invalid) naming `path`, the element and the field.
    pub fn validate(&self, path: &Path) -> Result<()> {
        check_format(path, &self.format, SCENE_CASE_FORMAT)?;
        check_plans(path, "proposals", &self.proposals)?;
        let n = self.proposals.len();
        for (field, len) in self.expected.proposals.lengths() {
            check_len(path, "expected.proposals", field, len, n)?;
        }
        let reference = &self.expected.reference_plan;
        check_len(
            path,
            "expected.reference_plan",
            "simulated_states",
            reference.simulated_states.len(),
            NUM_FRAMES,
        )?;
        check_len(
            path,
            "expected",
            "hc_history_states",
            self.expected.hc_history_states.len(),
            HC_HISTORY_STATES,
        )?;
        let listed = &self.expected.simulated_states;
        check_len(
            path,
            "expected.simulated_states",
            "states",
            listed.states.len(),
            listed.proposal_indices.len(),
        )?;
        for (j, (index, states)) in listed.iter().enumerate() {
            if index >= n {
                return Err(invalid(
                    path,
                    "expected.simulated_states",
                    format!("proposal_indices[{j}]"),
                    format!("{index} is not a proposal index (there are {n})"),
                ));
            }
            check_len(
                path,
                "expected.simulated_states",
                &format!("states[{j}]"),
                states.len(),
                NUM_FRAMES,
            )?;
        }
        Ok(())
    }

    /// Proposal `i` and its expected outputs.
    pub fn proposal(&self, i: usize) -> Option<(&Proposal, ExpectedProposal<'_>)> {
        Some((self.proposals.get(i)?, self.expected.proposals.get(i)?))
    }
}

// ---------------------------------------------------------------------------------------------------------
// Extended-comfort cases.

/// An extended-comfort case (`"format": "epdms-ec-case-v1"`, README section 4).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EcCase {
    /// [`EC_CASE_FORMAT`].
    pub format: String,
    /// Unique name.
    pub case_id: String,
    /// Generator seed.
    pub seed: u64,
    /// Free-text description.
    pub tags: Vec<String>,
    /// The two frames' sampling.
    pub time: EcTime,
    /// Ego dimensions.
    pub vehicle: VehicleRecord,
    /// The previous frame (0.5 s earlier).
    pub previous: EcPrevious,
    /// The current frame.
    pub current: EcCurrent,
    /// The reference's outputs.
    pub expected: EcExpected,
}

/// `time` of an EC case.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EcTime {
    /// Start of the previous frame, µs.
    pub t0_us_previous: i64,
    /// Start of the current frame, µs.
    pub t0_us_current: i64,
    /// Step, s.
    pub dt_s: f64,
    /// Future poses (40).
    pub num_poses: usize,
}

/// `previous`: the previous frame's ego, plan and its simulation (the EC input).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EcPrevious {
    /// Ego state.
    pub ego: EgoRecord,
    /// Plan.
    pub plan: Proposal,
    /// 41 states of the plan simulated from `ego`.
    pub simulated_states: Vec<StateRow>,
}

/// `current`: the current frame's ego and its proposals.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EcCurrent {
    /// Ego state.
    pub ego: EgoRecord,
    /// Plans (16 in the suite).
    pub proposals: Vec<Proposal>,
}

/// One EC variant's five arrays (`ec` and the four RMS differences), aligned with the current proposals.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EcVerdicts {
    /// 1.0 comfortable, 0.0 not.
    pub ec: Vec<f64>,
    /// RMS difference of the acceleration.
    pub rms_acceleration: Vec<f64>,
    /// RMS difference of the jerk.
    pub rms_jerk: Vec<f64>,
    /// RMS difference of the yaw rate.
    pub rms_yaw_rate: Vec<f64>,
    /// RMS difference of the yaw acceleration.
    pub rms_yaw_accel: Vec<f64>,
}

/// One proposal's EC verdict and RMS values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EcValues {
    /// 1.0 comfortable, 0.0 not.
    pub ec: f64,
    /// RMS difference of the acceleration.
    pub rms_acceleration: f64,
    /// RMS difference of the jerk.
    pub rms_jerk: f64,
    /// RMS difference of the yaw rate.
    pub rms_yaw_rate: f64,
    /// RMS difference of the yaw acceleration.
    pub rms_yaw_accel: f64,
}

impl EcValues {
    /// The four RMS values with their keys (`rms_acceleration`, `rms_jerk`, `rms_yaw_rate`,
    /// `rms_yaw_accel`), in that order.
    pub fn rms(&self) -> [(&'static str, f64); 4] {
        [
            ("rms_acceleration", self.rms_acceleration),
            ("rms_jerk", self.rms_jerk),
            ("rms_yaw_rate", self.rms_yaw_rate),
            ("rms_yaw_accel", self.rms_yaw_accel),
        ]
    }
}

impl EcVerdicts {
    /// Proposal `i`'s values.
    pub fn get(&self, i: usize) -> Option<EcValues> {
        Some(EcValues {
            ec: *self.ec.get(i)?,
            rms_acceleration: *self.rms_acceleration.get(i)?,
            rms_jerk: *self.rms_jerk.get(i)?,
            rms_yaw_rate: *self.rms_yaw_rate.get(i)?,
            rms_yaw_accel: *self.rms_yaw_accel.get(i)?,
        })
    }

    fn lengths(&self) -> [(&'static str, usize); 5] {
        [
            ("ec", self.ec.len()),
            ("rms_acceleration", self.rms_acceleration.len()),
            ("rms_jerk", self.rms_jerk.len()),
            ("rms_yaw_rate", self.rms_yaw_rate.len()),
            ("rms_yaw_accel", self.rms_yaw_accel.len()),
        ]
    }
}

/// `expected` of an EC case: the aggregator variant's arrays at top level, the ZTRS variant nested.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EcExpected {
    /// Per proposal, 41 states simulated from the current ego.
    pub current_simulated_states: Vec<Vec<StateRow>>,
    /// Aggregator EC verdicts.
    pub ec: Vec<f64>,
    /// Aggregator RMS acceleration differences.
    pub rms_acceleration: Vec<f64>,
    /// Aggregator RMS jerk differences.
    pub rms_jerk: Vec<f64>,
    /// Aggregator RMS yaw-rate differences.
    pub rms_yaw_rate: Vec<f64>,
    /// Aggregator RMS yaw-acceleration differences.
    pub rms_yaw_accel: Vec<f64>,
    /// The ZTRS training variant's five arrays.
    pub ztrs_variant: EcVerdicts,
    /// Per proposal, RMS names within 1e−6 of their threshold.
    pub boundary_sensitive: Vec<Vec<String>>,
}

impl EcExpected {
    /// The aggregator (official EPDMS) values of proposal `i`.
    pub fn aggregator(&self, i: usize) -> Option<EcValues> {
        Some(EcValues {
            ec: *self.ec.get(i)?,
            rms_acceleration: *self.rms_acceleration.get(i)?,
            rms_jerk: *self.rms_jerk.get(i)?,
            rms_yaw_rate: *self.rms_yaw_rate.get(i)?,
            rms_yaw_accel: *self.rms_yaw_accel.get(i)?,
        })
    }

    /// The ZTRS-variant values of proposal `i`.
    pub fn ztrs(&self, i: usize) -> Option<EcValues> {
        self.ztrs_variant.get(i)
    }

    /// `true` if `name` is listed in proposal `i`'s `boundary_sensitive`.
    pub fn is_boundary_sensitive(&self, i: usize, name: &str) -> bool {
        self.boundary_sensitive
            .get(i)
            .is_some_and(|list| list.iter().any(|s| s == name))
    }
}

impl EcCase {
    /// Checks what the JSON types cannot: the format, 41 previous and current simulated states, one
    /// expected value per current proposal, 40 poses per hand-made plan.
    ///
    /// # Errors
    /// [`Error::Invalid`](crate::Error::Invalid) naming `path`, the element and the field.
    pub fn validate(&self, path: &Path) -> Result<()> {
        check_format(path, &self.format, EC_CASE_FORMAT)?;
        check_plans(path, "previous.plan", [&self.previous.plan])?;
        check_plans(path, "current.proposals", &self.current.proposals)?;
        check_len(
            path,
            "previous",
            "simulated_states",
            self.previous.simulated_states.len(),
            NUM_FRAMES,
        )?;
        let n = self.current.proposals.len();
        let e = &self.expected;
        check_len(
            path,
            "expected",
            "current_simulated_states",
            e.current_simulated_states.len(),
            n,
        )?;
        for (i, states) in e.current_simulated_states.iter().enumerate() {
            check_len(
                path,
                "expected",
                &format!("current_simulated_states[{i}]"),
                states.len(),
                NUM_FRAMES,
            )?;
        }
        for (field, len) in [
            ("ec", e.ec.len()),
            ("rms_acceleration", e.rms_acceleration.len()),
            ("rms_jerk", e.rms_jerk.len()),
            ("rms_yaw_rate", e.rms_yaw_rate.len()),
            ("rms_yaw_accel", e.rms_yaw_accel.len()),
            ("boundary_sensitive", e.boundary_sensitive.len()),
        ] {
            check_len(path, "expected", field, len, n)?;
        }
        for (field, len) in e.ztrs_variant.lengths() {
            check_len(path, "expected.ztrs_variant", field, len, n)?;
        }
        Ok(())
    }
}
