//! The tolerance rules of README section 6.1 as code: which [`Quantity`] is matched how closely, and
//! [`Tolerance::matches`].
//!
//! - Discrete values (sub-scores, time indices, HC checks, EC verdicts) are exact, except where the
//!   proposal lists the quantity in `boundary_sensitive` (the caller checks that list).
//! - EP, pdm_score: 1e−6; progress and the reference's masked progress: 1e−5 m; for a proposal whose
//!   `sim_sensitivity` exceeds 1e−6 (flagged `ill_conditioned_simulation`) both are widened by
//!   1e−6 + 100·`sim_sensitivity`.
//! - The multiplier: 1e−6. HC margins and EC RMS values: 1e−6. HC history states: 1e−9.
//! - Simulated states: 1e−6, or max(1e−6, 100·`sim_sensitivity`) where `sim_sensitivity` > 1e−6.

/// How closely an actual value must match the expected one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Tolerance {
    /// Equal (NaN never matches).
    Exact,
    /// `|actual − expected| ≤ bound` (NaN never matches).
    Absolute(f64),
}

impl Tolerance {
    /// `true` if `actual` matches `expected`.
    pub fn matches(self, expected: f64, actual: f64) -> bool {
        match self {
            Tolerance::Exact => actual == expected,
            Tolerance::Absolute(bound) => (actual - expected).abs() <= bound,
        }
    }

    /// The largest allowed absolute error (0 for [`Tolerance::Exact`]).
    pub fn bound(self) -> f64 {
        match self {
            Tolerance::Exact => 0.0,
            Tolerance::Absolute(bound) => bound,
        }
    }
}

/// Where `sim_sensitivity` starts to widen the tolerances (README 6.1, 6.2).
pub const ILL_CONDITIONED: f64 = 1e-6;

/// What the EP, pdm_score and progress tolerances are widened by for a proposal with this
/// `sim_sensitivity`: 1e−6 + 100·`sim_sensitivity` when it exceeds [`ILL_CONDITIONED`], else 0.
pub fn ill_conditioned_allowance(sim_sensitivity: f64) -> f64 {
    if sim_sensitivity > ILL_CONDITIONED {
        1e-6 + 100.0 * sim_sensitivity
    } else {
        0.0
    }
}

/// A compared quantity of README 6.1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// NC, DAC, DDC, TLC, TTC, LK, HC.
    SubScore,
    /// `collision_time_idx`, `ttc_time_idx`.
    TimeIndex,
    /// One of the six `hc_checks`.
    HcCheck,
    /// An EC verdict (either variant).
    Ec,
    /// `ep_eval`, `ep_gen_gt`.
    Ep,
    /// `pdm_score_eval`, `pdm_score_gen_gt`.
    PdmScore,
    /// `multiplier`.
    Multiplier,
    /// `progress_raw`.
    ProgressRaw,
    /// The reference plan's `masked_progress`.
    MaskedProgress,
    /// Any component of a simulated state (scene and EC cases).
    SimulatedState,
    /// One of the six `hc_margins`.
    HcMargin,
    /// An EC RMS value (either variant).
    EcRms,
    /// A component of an HC history state.
    HcHistoryState,
}

impl Quantity {
    /// The tolerance for a trajectory with this `sim_sensitivity` (0 where the case gives none, e.g. EC
    /// cases and the HC history).
    pub fn tolerance(self, sim_sensitivity: f64) -> Tolerance {
        match self {
            Quantity::SubScore | Quantity::TimeIndex | Quantity::HcCheck | Quantity::Ec => {
                Tolerance::Exact
            }
            Quantity::Ep | Quantity::PdmScore => {
                Tolerance::Absolute(1e-6 + ill_conditioned_allowance(sim_sensitivity))
            }
            Quantity::ProgressRaw | Quantity::MaskedProgress => {
                Tolerance::Absolute(1e-5 + ill_conditioned_allowance(sim_sensitivity))
            }
            Quantity::Multiplier | Quantity::HcMargin | Quantity::EcRms => {
                Tolerance::Absolute(1e-6)
            }
            Quantity::SimulatedState => Tolerance::Absolute(if sim_sensitivity > ILL_CONDITIONED {
                (100.0 * sim_sensitivity).max(1e-6)
            } else {
                1e-6
            }),
            Quantity::HcHistoryState => Tolerance::Absolute(1e-9),
        }
    }

    /// `true` for the quantities that are exact (boundary-sensitive exemptions aside).
    pub fn is_discrete(self) -> bool {
        self.tolerance(0.0) == Tolerance::Exact
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_quantities_are_exact() {
        for q in [
            Quantity::SubScore,
            Quantity::TimeIndex,
            Quantity::HcCheck,
            Quantity::Ec,
        ] {
            assert!(q.is_discrete());
            assert_eq!(q.tolerance(1.0), Tolerance::Exact);
        }
        assert!(Tolerance::Exact.matches(0.5, 0.5));
        assert!(!Tolerance::Exact.matches(0.5, 0.5 + f64::EPSILON));
        assert!(!Tolerance::Exact.matches(f64::NAN, f64::NAN));
        assert_eq!(Tolerance::Exact.bound(), 0.0);
    }

    #[test]
    fn continuous_bounds_follow_the_table() {
        assert_eq!(Quantity::Ep.tolerance(0.0), Tolerance::Absolute(1e-6));
        assert_eq!(
            Quantity::PdmScore.tolerance(1e-6),
            Tolerance::Absolute(1e-6)
        );
        assert_eq!(
            Quantity::ProgressRaw.tolerance(0.0),
            Tolerance::Absolute(1e-5)
        );
        assert_eq!(
            Quantity::Multiplier.tolerance(1.0),
            Tolerance::Absolute(1e-6)
        );
        assert_eq!(Quantity::HcMargin.tolerance(0.0), Tolerance::Absolute(1e-6));
        assert_eq!(Quantity::EcRms.tolerance(0.0), Tolerance::Absolute(1e-6));
        assert_eq!(
            Quantity::HcHistoryState.tolerance(0.0),
            Tolerance::Absolute(1e-9)
        );
        assert_eq!(
            Quantity::SimulatedState.tolerance(0.0),
            Tolerance::Absolute(1e-6)
        );
        assert!(!Quantity::Ep.is_discrete());

        let t = Quantity::Ep.tolerance(0.0);
        assert!(t.matches(0.25, 0.25 + 0.9e-6));
        assert!(!t.matches(0.25, 0.25 + 1.1e-6));
        assert!(!t.matches(0.25, f64::NAN));
    }

    #[test]
    fn ill_conditioned_proposals_widen_ep_progress_and_states() {
        let s = 1e-4;
        assert_eq!(ill_conditioned_allowance(1e-6), 0.0);
        assert_eq!(ill_conditioned_allowance(s), 1e-6 + 100.0 * s);
        assert_eq!(
            Quantity::Ep.tolerance(s),
            Tolerance::Absolute(1e-6 + (1e-6 + 100.0 * s))
        );
        assert_eq!(
            Quantity::MaskedProgress.tolerance(s),
            Tolerance::Absolute(1e-5 + (1e-6 + 100.0 * s))
        );
        assert_eq!(
            Quantity::SimulatedState.tolerance(s),
            Tolerance::Absolute(100.0 * s)
        );
        assert_eq!(
            Quantity::SimulatedState.tolerance(2e-6),
            Tolerance::Absolute(100.0 * 2e-6)
        );
        assert_eq!(
            Quantity::SimulatedState.tolerance(1e-9),
            Tolerance::Absolute(1e-6)
        );
        // The multiplier is never widened.
        assert_eq!(Quantity::Multiplier.tolerance(s), Tolerance::Absolute(1e-6));
    }
}
