//! The intelligent driver model as NAVSIM's `BatchIDMPolicy` integrates it: pure functions.

use crate::config::IdmParams;

/// The IDM acceleration of a follower at `speed` (m/s) with desired `target_speed` (m/s, > 0), a
/// bumper-to-bumper `gap` (m) to a leader moving at `lead_speed` (m/s, along the follower's path):
///
/// `s* = s0 + v·T + v·(v − v_lead) / (2·√(a·b))`, `s = max(gap, s0)`,
/// `a_idm = a·(1 − |v / v0|^δ − (s* / s)²)`, clipped to `[−b, a]`,
///
/// with `s0` = [`IdmParams::min_gap_m`], `T` = [`IdmParams::headway_s`], `a` =
/// [`IdmParams::accel_max_mps2`], `b` = [`IdmParams::decel_max_mps2`], `δ` = [`IdmParams::exponent`].
/// The floor `max(gap, s0)` is NAVSIM's (it avoids dividing by zero): a leader closer than the minimum
/// gap counts as exactly at it. NAVSIM writes `(v / v0)^10`; `|v / v0|^δ` is the same for δ = 10 and
/// defined for any δ. With no leader, pass `gap = f64::INFINITY` (free road).
pub fn idm_acceleration(
    params: &IdmParams,
    target_speed: f64,
    speed: f64,
    gap: f64,
    lead_speed: f64,
) -> f64 {
    let s_star = params.min_gap_m
        + speed * params.headway_s
        + speed * (speed - lead_speed)
            / (2.0 * (params.accel_max_mps2 * params.decel_max_mps2).sqrt());
    let s_alpha = gap.max(params.min_gap_m);
    let free = (speed / target_speed).abs().powf(params.exponent);
    let interaction = (s_star / s_alpha).powi(2);
    let accel = params.accel_max_mps2 * (1.0 - free - interaction);
    accel.clamp(-params.decel_max_mps2, params.accel_max_mps2)
}

/// One forward-Euler step of `dt` seconds from `(progress, speed)`, as NAVSIM's `propagate`:
/// `progress' = progress + dt·speed`, `speed' = speed + dt·accel` with `accel` from
/// [`idm_acceleration`]. Like NAVSIM, the speed is not clamped at 0: a stop that overshoots leaves it
/// slightly negative for a step (millimetres of reversing), and the reference plans keep that.
pub fn idm_step(
    params: &IdmParams,
    target_speed: f64,
    progress: f64,
    speed: f64,
    gap: f64,
    lead_speed: f64,
    dt: f64,
) -> (f64, f64) {
    let accel = idm_acceleration(params, target_speed, speed, gap, lead_speed);
    (progress + dt * speed, speed + dt * accel)
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: IdmParams = IdmParams {
        min_gap_m: 1.0,
        headway_s: 1.5,
        accel_max_mps2: 1.5,
        decel_max_mps2: 3.0,
        exponent: 10.0,
    };

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn free_road_accelerates_and_holds_the_target() {
        // At rest on a free road: full acceleration.
        assert!(close(
            idm_acceleration(&P, 10.0, 0.0, f64::INFINITY, 0.0),
            1.5
        ));
        // At the target: zero.
        assert!(close(
            idm_acceleration(&P, 10.0, 10.0, f64::INFINITY, 0.0),
            0.0
        ));
        // Half the target: 1.5 · (1 − 0.5^10).
        assert!(close(
            idm_acceleration(&P, 10.0, 5.0, f64::INFINITY, 0.0),
            1.5 * (1.0 - 0.5f64.powi(10))
        ));
        // Above the target it brakes, at most by decel_max.
        assert!(idm_acceleration(&P, 10.0, 11.0, f64::INFINITY, 0.0) < 0.0);
        assert!(close(
            idm_acceleration(&P, 10.0, 20.0, f64::INFINITY, 0.0),
            -3.0
        ));
    }

    #[test]
    fn a_stopped_leader_at_the_minimum_gap_is_an_equilibrium() {
        // v = 0, gap = s0: s* = s0, so 1 − 0 − 1 = 0.
        assert!(close(idm_acceleration(&P, 10.0, 0.0, 1.0, 0.0), 0.0));
        // Closer than s0 counts as s0 (no reversing from rest).
        assert!(close(idm_acceleration(&P, 10.0, 0.0, 0.2, 0.0), 0.0));
        assert!(close(idm_acceleration(&P, 10.0, 0.0, -3.0, 0.0), 0.0));
        // Farther: creeps forward with 1.5 · (1 − (1/2)²).
        assert!(close(idm_acceleration(&P, 10.0, 0.0, 2.0, 0.0), 1.5 * 0.75));
    }

    #[test]
    fn the_interaction_term_matches_the_formula() {
        let (v, vl, gap) = (8.0, 2.0, 30.0);
        let s_star = 1.0 + v * 1.5 + v * (v - vl) / (2.0 * (1.5f64 * 3.0).sqrt());
        let expected = 1.5 * (1.0 - (v / 12.0f64).powi(10) - (s_star / gap).powi(2));
        assert!(close(idm_acceleration(&P, 12.0, v, gap, vl), expected));
        // A fast approach to a close leader is clipped at decel_max.
        assert!(close(idm_acceleration(&P, 12.0, 10.0, 5.0, 0.0), -3.0));
        // A leader pulling away helps.
        assert!(
            idm_acceleration(&P, 12.0, 8.0, 20.0, 12.0)
                > idm_acceleration(&P, 12.0, 8.0, 20.0, 8.0)
        );
    }

    #[test]
    fn a_step_is_forward_euler() {
        let (s, v) = idm_step(&P, 10.0, 3.0, 4.0, f64::INFINITY, 0.0, 0.1);
        assert!(close(s, 3.4));
        assert!(close(
            v,
            4.0 + 0.1 * idm_acceleration(&P, 10.0, 4.0, f64::INFINITY, 0.0)
        ));
        // Close behind a leader: speed + dt · accel, unclamped.
        let (_, v) = idm_step(&P, 10.0, 0.0, 0.2, 0.5, 0.0, 0.1);
        assert!(close(
            v,
            0.2 + 0.1 * idm_acceleration(&P, 10.0, 0.2, 0.5, 0.0)
        ));
    }

    #[test]
    fn unrolled_behind_a_stopped_leader_it_stops_at_the_minimum_gap() {
        let (mut s, mut v) = (0.0, 10.0);
        let lead = 60.0;
        let mut min_gap = f64::INFINITY;
        for _ in 0..600 {
            (s, v) = idm_step(&P, 15.0, s, v, lead - s, 0.0, 0.1);
            min_gap = min_gap.min(lead - s);
        }
        assert!(v < 1e-3, "v = {v}");
        assert!((lead - s - 1.0).abs() < 0.05, "gap {}", lead - s);
        assert!(min_gap > 0.99, "min gap {min_gap}");
    }
}
