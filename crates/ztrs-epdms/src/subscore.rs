//! The EPDMS sub-metrics by name: one list that reports, tables, tests and the conformance reader share.

use crate::score::TrajectoryScore;

/// One EPDMS sub-metric.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SubScore {
    /// No at-fault collision {0, 0.5, 1} (multiplier).
    Nc,
    /// Drivable area compliance {0, 1} (multiplier).
    Dac,
    /// Driving direction compliance {0, 0.5, 1} (multiplier).
    Ddc,
    /// Traffic light compliance {0, 1} (multiplier).
    Tlc,
    /// Ego progress [0, 1] (weight 5).
    Ep,
    /// Time to collision within bound {0, 1} (weight 5).
    Ttc,
    /// Lane keeping {0, 1} (weight 2).
    Lk,
    /// History comfort {0, 1} (weight 2).
    Hc,
    /// Extended (two-frame) comfort {0, 1} (weight 2); needs the previous frame.
    Ec,
}

impl SubScore {
    /// Every sub-metric, in NAVSIM's order.
    pub const ALL: [SubScore; 9] = [
        SubScore::Nc,
        SubScore::Dac,
        SubScore::Ddc,
        SubScore::Tlc,
        SubScore::Ep,
        SubScore::Ttc,
        SubScore::Lk,
        SubScore::Hc,
        SubScore::Ec,
    ];

    /// The eight that one frame determines (EC excluded): the columns of a reward table and the
    /// scoring heads of the model.
    pub const SINGLE_FRAME: [SubScore; 8] = [
        SubScore::Nc,
        SubScore::Dac,
        SubScore::Ddc,
        SubScore::Tlc,
        SubScore::Ep,
        SubScore::Ttc,
        SubScore::Lk,
        SubScore::Hc,
    ];

    /// The short lower-case key used in reports and on the command line (`nc`, `dac`, ...).
    pub fn key(self) -> &'static str {
        match self {
            SubScore::Nc => "nc",
            SubScore::Dac => "dac",
            SubScore::Ddc => "ddc",
            SubScore::Tlc => "tlc",
            SubScore::Ep => "ep",
            SubScore::Ttc => "ttc",
            SubScore::Lk => "lk",
            SubScore::Hc => "hc",
            SubScore::Ec => "ec",
        }
    }

    /// NAVSIM's column name (`no_at_fault_collisions`, ...).
    pub fn navsim_name(self) -> &'static str {
        match self {
            SubScore::Nc => "no_at_fault_collisions",
            SubScore::Dac => "drivable_area_compliance",
            SubScore::Ddc => "driving_direction_compliance",
            SubScore::Tlc => "traffic_light_compliance",
            SubScore::Ep => "ego_progress",
            SubScore::Ttc => "time_to_collision_within_bound",
            SubScore::Lk => "lane_keeping",
            SubScore::Hc => "history_comfort",
            SubScore::Ec => "two_frame_extended_comfort",
        }
    }

    /// The sub-metric with this key or NAVSIM name.
    pub fn parse(name: &str) -> Option<SubScore> {
        SubScore::ALL
            .into_iter()
            .find(|s| s.key() == name || s.navsim_name() == name)
    }

    /// `true` for the four multipliers (NC, DAC, DDC, TLC).
    pub fn is_multiplier(self) -> bool {
        matches!(
            self,
            SubScore::Nc | SubScore::Dac | SubScore::Ddc | SubScore::Tlc
        )
    }

    /// The weight in the weighted average (EP and TTC 5, LK, HC and EC 2), `None` for a multiplier.
    pub fn weight(self) -> Option<f64> {
        match self {
            SubScore::Ep | SubScore::Ttc => Some(5.0),
            SubScore::Lk | SubScore::Hc | SubScore::Ec => Some(2.0),
            _ => None,
        }
    }

    /// This sub-metric's value in a trajectory's scores; `None` for EC, which needs two frames.
    pub fn of(self, score: &TrajectoryScore) -> Option<f64> {
        Some(match self {
            SubScore::Nc => score.nc,
            SubScore::Dac => score.dac,
            SubScore::Ddc => score.ddc,
            SubScore::Tlc => score.tlc,
            SubScore::Ep => score.ep,
            SubScore::Ttc => score.ttc,
            SubScore::Lk => score.lk,
            SubScore::Hc => score.hc,
            SubScore::Ec => return None,
        })
    }
}

impl std::fmt::Display for SubScore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.key())
    }
}

#[cfg(test)]
mod tests {
    use super::SubScore;

    #[test]
    fn names_round_trip_and_weights_sum_to_sixteen() {
        for s in SubScore::ALL {
            assert_eq!(SubScore::parse(s.key()), Some(s));
            assert_eq!(SubScore::parse(s.navsim_name()), Some(s));
            assert_eq!(s.is_multiplier(), s.weight().is_none());
        }
        assert_eq!(SubScore::parse("pdm_score"), None);
        let total: f64 = SubScore::ALL.iter().filter_map(|s| s.weight()).sum();
        assert_eq!(total, 16.0);
        assert_eq!(&SubScore::ALL[..8], &SubScore::SINGLE_FRAME);
    }
}
