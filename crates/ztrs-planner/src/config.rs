//! The planner's settings: NAVSIM's metric-caching PDM-Closed ([`PdmClosedConfig::navsim`]), validated.

use crate::error::{Error, Result};

/// The intelligent driver model's parameters, shared by every longitudinal policy (NAVSIM's
/// `BatchIDMPolicy`; only the target speed differs between policies).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdmParams {
    /// Minimum gap to the leading object, metres (`min_gap_to_lead_agent`; also the floor of the gap
    /// in the interaction term, so it must be positive).
    pub min_gap_m: f64,
    /// Desired time headway, seconds (`headway_time`).
    pub headway_s: f64,
    /// Maximum acceleration, m/s² (`accel_max`).
    pub accel_max_mps2: f64,
    /// Maximum deceleration, a positive value, m/s² (`decel_max`).
    pub decel_max_mps2: f64,
    /// The free-road exponent δ of `(v / v0)^δ` (NAVSIM hard-codes 10).
    pub exponent: f64,
}

/// PDM-Closed's settings. There is no `Default`: [`PdmClosedConfig::navsim`] is the reference setting,
/// and experiments that change it say so.
///
/// Proposal `i` of a plan follows lateral path `i / n` with speed fraction `i % n`, where
/// `n = speed_limit_fractions.len()`; lateral path 0 is the route centre line and path `1 + j` is the
/// centre line offset by `lateral_offsets_m[j]` (positive = left). With [`PdmClosedConfig::navsim`]
/// that is 15 proposals: 0–4 on the centre line, 5–9 one metre to the right, 10–14 one metre to the left,
/// each group at 0.2, 0.4, 0.6, 0.8 and 1.0 of the speed limit.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdmClosedConfig {
    /// Target speeds as fractions of the starting lane's speed limit, one IDM policy each.
    pub speed_limit_fractions: Vec<f64>,
    /// The speed the fractions apply to when the starting lane has no speed limit, m/s.
    pub fallback_target_speed_mps: f64,
    /// The IDM parameters.
    pub idm: IdmParams,
    /// Lateral offsets of the extra paths from the centre line, metres, positive to the left.
    pub lateral_offsets_m: Vec<f64>,
    /// Output length in 0.1 s steps after t0 (NAVSIM's metric cache: 50, i.e. 5 s). Proposals are
    /// scored over the metric's 40 steps and the winner is unrolled to this length; at least 40.
    pub trajectory_steps: usize,
    /// The leading object is looked up at every step that is a multiple of this (NAVSIM's
    /// `leading_agent_update_rate`) and held in between. As in NAVSIM, step 1 holds the zero-initialised
    /// entry of step 0 when this is > 1 (see the crate documentation: the first 0.1 s brakes).
    pub leading_agent_update_steps: usize,
    /// NAVSIM's generator does not look up the leader at step 1 when `leading_agent_update_steps > 1`:
    /// it holds the zero-initialised record of step 0, an obstacle at the minimum gap, so a moving ego
    /// brakes at `decel_max` for the first 0.1 s. `true` reproduces that (the reference plans contain
    /// it); `false` looks the leader up at step 1 as well.
    pub stale_first_leader: bool,
    /// The constant-velocity forecast is sampled every this many 0.1 s steps and held in between
    /// (NAVSIM's `observation_sample_res`).
    pub observation_sample_steps: usize,
    /// Objects whose centre is farther than this from the ego's box centre at t0 are not seen, metres.
    pub map_radius_m: f64,
}

impl PdmClosedConfig {
    /// The setting NAVSIM's metric caching uses for the EP reference (shared/specs/epdms.md 1.4):
    /// fractions 0.2 / 0.4 / 0.6 / 0.8 / 1.0, fallback 15 m/s, minimum gap 1.0 m, headway 1.5 s, accel
    /// max 1.5 m/s², decel max 3.0 m/s², exponent 10, offsets −1.0 / +1.0 m, 50 output steps, leading
    /// object and forecast every 2 steps, map radius 100 m.
    pub fn navsim() -> Self {
        PdmClosedConfig {
            speed_limit_fractions: vec![0.2, 0.4, 0.6, 0.8, 1.0],
            fallback_target_speed_mps: 15.0,
            idm: IdmParams {
                min_gap_m: 1.0,
                headway_s: 1.5,
                accel_max_mps2: 1.5,
                decel_max_mps2: 3.0,
                exponent: 10.0,
            },
            lateral_offsets_m: vec![-1.0, 1.0],
            trajectory_steps: 50,
            leading_agent_update_steps: 2,
            stale_first_leader: true,
            observation_sample_steps: 2,
            map_radius_m: 100.0,
        }
    }

    /// The number of proposals: paths × speed fractions.
    pub fn num_proposals(&self) -> usize {
        (1 + self.lateral_offsets_m.len()) * self.speed_limit_fractions.len()
    }

    /// The lateral offset (metres, 0 for the centre line) of proposal `index`, if it exists.
    pub fn lateral_offset_of(&self, index: usize) -> Option<f64> {
        if index >= self.num_proposals() {
            return None;
        }
        match index / self.speed_limit_fractions.len() {
            0 => Some(0.0),
            j => self.lateral_offsets_m.get(j - 1).copied(),
        }
    }

    /// The speed-limit fraction of proposal `index`, if it exists.
    pub fn speed_fraction_of(&self, index: usize) -> Option<f64> {
        if index >= self.num_proposals() {
            return None;
        }
        self.speed_limit_fractions
            .get(index % self.speed_limit_fractions.len())
            .copied()
    }

    /// Checks every value.
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        let fail = |field: &'static str, reason: &str| {
            Err(Error::InvalidConfig {
                field,
                reason: reason.to_string(),
            })
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if self.speed_limit_fractions.is_empty() {
            return fail("speed_limit_fractions", "empty");
        }
        if !self.speed_limit_fractions.iter().all(|&f| positive(f)) {
            return fail(
                "speed_limit_fractions",
                "every fraction must be finite and > 0",
            );
        }
        if !positive(self.fallback_target_speed_mps) {
            return fail("fallback_target_speed_mps", "must be finite and > 0");
        }
        let idm = &self.idm;
        if !positive(idm.min_gap_m) {
            return fail("idm.min_gap_m", "must be finite and > 0");
        }
        if !(idm.headway_s.is_finite() && idm.headway_s >= 0.0) {
            return fail("idm.headway_s", "must be finite and >= 0");
        }
        if !positive(idm.accel_max_mps2) {
            return fail("idm.accel_max_mps2", "must be finite and > 0");
        }
        if !positive(idm.decel_max_mps2) {
            return fail("idm.decel_max_mps2", "must be finite and > 0 (a magnitude)");
        }
        if !positive(idm.exponent) {
            return fail("idm.exponent", "must be finite and > 0");
        }
        if !self
            .lateral_offsets_m
            .iter()
            .all(|o| o.is_finite() && o.abs() <= MAX_LATERAL_OFFSET_M)
        {
            return fail(
                "lateral_offsets_m",
                "every offset must be finite and within ±5 m",
            );
        }
        if !(ztrs_epdms::NUM_STATES - 1..=MAX_TRAJECTORY_STEPS).contains(&self.trajectory_steps) {
            return fail("trajectory_steps", "must be in 40..=200");
        }
        if self.leading_agent_update_steps == 0 {
            return fail("leading_agent_update_steps", "must be >= 1");
        }
        if self.observation_sample_steps == 0 {
            return fail("observation_sample_steps", "must be >= 1");
        }
        if !positive(self.map_radius_m) {
            return fail("map_radius_m", "must be finite and > 0");
        }
        Ok(())
    }
}

/// The largest accepted lateral offset, metres (a lane and a half; more folds paths in curves).
pub const MAX_LATERAL_OFFSET_M: f64 = 5.0;
/// The longest accepted output, 0.1 s steps (20 s).
pub const MAX_TRAJECTORY_STEPS: usize = 200;
