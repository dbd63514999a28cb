//! Unit tests of the comfort metrics, and the conformance checks of HC, the HC history and EC against the
//! whole suite in `data-fixtures/conformance/` (scene cases `epdms/`, EC cases `epdms-ec/`).

use super::*;
use crate::SubScore;
use expect_test::expect;
use std::path::{Path, PathBuf};
use ztrs_conformance::{Quantity, SceneCase, StateRow};
use ztrs_scene::{EgoState, Pose};

// ---------------------------------------------------------------------------------------------------
// Savitzky–Golay filter

fn assert_close(got: &[f64], expected: &[f64], tolerance: f64, what: &str) {
    assert_eq!(got.len(), expected.len(), "{what}: length");
    for (i, (a, b)) in got.iter().zip(expected).enumerate() {
        assert!(
            (a - b).abs() <= tolerance * b.abs().max(1.0),
            "{what}[{i}]: {a} vs {b}"
        );
    }
}

#[test]
fn smoothing_reproduces_polynomials_of_degree_up_to_the_order() {
    // Odd windows evaluate at the sample itself, everywhere (interior and both edges).
    for (window, order) in [(5, 2), (5, 3), (7, 2), (15, 2), (9, 4)] {
        for degree in 0..=order {
            let poly = |t: f64| {
                (0..=degree)
                    .map(|k| (0.3 + k as f64) * (t / 10.0).powi(k as i32))
                    .sum()
            };
            let x: Vec<f64> = (0..30).map(|i| poly(i as f64)).collect();
            let y = savgol_filter(&x, window, order, 0, 1.0).unwrap();
            assert_close(
                &y,
                &x,
                1e-12,
                &format!("W{window} P{order} degree {degree}"),
            );
        }
    }
}

#[test]
fn even_window_interior_is_half_a_sample_late() {
    // A quadratic through W8 P2: the edges are the quadratic at the sample, the interior outputs
    // i in [4, n − 4) are the quadratic at i + 0.5.
    let q = |t: f64| 0.5 - 0.25 * t + 0.125 * t * t;
    let n = 20;
    let x: Vec<f64> = (0..n).map(|i| q(i as f64)).collect();
    let y = savgol_filter(&x, 8, 2, 0, 1.0).unwrap();
    let expected: Vec<f64> = (0..n)
        .map(|i| {
            if (4..n - 4).contains(&i) {
                q(i as f64 + 0.5)
            } else {
                q(i as f64)
            }
        })
        .collect();
    assert_close(&y, &expected, 1e-13, "W8 interior shift");
}

#[test]
fn derivatives_of_a_quadratic_are_exact() {
    let dt = 0.1;
    let q = |t: f64| 1.0 + 2.0 * t - 3.0 * t * t;
    let dq = |t: f64| 2.0 - 6.0 * t;
    let x: Vec<f64> = (0..41).map(|i| q(i as f64 * dt)).collect();
    for (window, order) in [(5, 2), (15, 2), (5, 3)] {
        let first = savgol_filter(&x, window, order, 1, dt).unwrap();
        let expected: Vec<f64> = (0..41).map(|i| dq(i as f64 * dt)).collect();
        assert_close(
            &first,
            &expected,
            1e-10,
            &format!("W{window} P{order} first derivative"),
        );
        let second = savgol_filter(&x, window, order, 2, dt).unwrap();
        assert_close(
            &second,
            &[-6.0; 41],
            1e-9,
            &format!("W{window} P{order} second derivative"),
        );
    }
}

#[test]
fn matches_scipy_on_reference_inputs() {
    // Values printed by scipy 1.17.1 (`savgol_filter`, mode "interp").
    let doc = [2.0, 2.0, 5.0, 2.0, 1.0, 0.0, 1.0, 4.0, 9.0];
    let expected = [
        1.6571428571428541,
        3.17142857142857,
        3.542857142857141,
        2.8571428571428554,
        0.6571428571428559,
        0.17142857142857038,
        0.999999999999998,
        3.9999999999999947,
        8.999999999999996,
    ];
    assert_close(
        &savgol_filter(&doc, 5, 2, 0, 1.0).unwrap(),
        &expected,
        1e-13,
        "scipy doc example",
    );

    let y = [
        0.3, -1.2, 2.5, 0.7, 0.1, -0.4, 1.9, 3.3, 2.2, -0.8, 0.5, 1.1,
    ];
    let w8 = [
        0.4166666666666665,
        0.18333333333333338,
        0.1357142857142858,
        0.27380952380952384,
        0.9343749999999993,
        1.2781249999999988,
        1.678124999999999,
        1.6843749999999993,
        1.6648809523809511,
        1.4267857142857125,
        0.9232142857142831,
        0.15416666666666368,
    ];
    let got = savgol_filter(&y, 8, 2, 0, 1.0).unwrap();
    assert_close(&got, &w8, 1e-13, "W8 P2");
    // The interior uses scipy's own coefficients and summation order: bit-identical.
    assert_eq!(&got[4..8], &w8[4..8]);

    let yaw_accel = [
        347.1428571428578,
        147.1428571428571,
        -52.857142857142904,
        -102.85714285714289,
        118.57142857142858,
        97.14285714285712,
        -30.00000000000007,
        -187.14285714285728,
        -30.000000000000064,
        110.0,
        170.0000000000007,
        230.00000000000136,
    ];
    let got = savgol_filter(&y, 5, 3, 2, 0.1).unwrap();
    assert_close(&got, &yaw_accel, 1e-13, "W5 P3 second derivative");
    assert_eq!(&got[2..10], &yaw_accel[2..10]);

    // n < window: the window becomes min(8, 6) = 6 (every output is an edge fit).
    let short = [
        -0.29285714285714337,
        0.5385714285714295,
        0.9342857142857162,
        0.8942857142857163,
        0.4185714285714306,
        -0.49285714285714133,
    ];
    assert_close(
        &savgol_filter(&y[..6], 8, 2, 0, 1.0).unwrap(),
        &short,
        1e-13,
        "n < window",
    );

    // A configuration without a scipy table (even window, derivative): exact weights.
    let w12 = [
        4.537462537462531,
        3.8421578421578366,
        3.146853146853142,
        2.4515484515484474,
        1.7562437562437527,
        1.0609390609390579,
        0.3656343656343636,
        -0.3296703296703313,
        -1.024975024975026,
        -1.7202797202797209,
        -2.4155844155844157,
        -3.1108891108891106,
    ];
    assert_close(
        &savgol_filter(&y, 15, 2, 1, 0.1).unwrap(),
        &w12,
        1e-12,
        "W15 → 12, first derivative",
    );
}

#[test]
fn round8_is_numpy_round() {
    // numpy 2.4: np.round([...], 8).
    let cases = [
        (0.123456785, 0.12345678),
        (0.123456775, 0.12345678),
        (-2.000000005, -2.0),
        (1.234567891234, 1.23456789),
        (2.5e-9, 0.0),
        (7.5e-9, 1e-8),
    ];
    for (x, expected) in cases {
        assert_eq!(round8(x), expected, "round8({x})");
    }
}

#[test]
fn unwrap_follows_nuplan() {
    // Values of numpy's `h - 2π·cumsum(round(diff(h) / 2π))`.
    let h = [3.0, 3.1, -3.1, -3.0, 3.1, 0.0, 3.13];
    let expected = [
        3.0,
        3.1,
        3.183185307179586,
        3.2831853071795862,
        3.1,
        0.0,
        3.13,
    ];
    let mut out = [0.0; 7];
    unwrap_headings(&h, &mut out);
    assert_eq!(out, expected);
    // A difference of exactly π is a tie (0.5 turns): numpy rounds it to even, i.e. no adjustment.
    let pi = std::f64::consts::PI;
    let mut out = [0.0; 3];
    unwrap_headings(&[0.0, pi, -pi], &mut out);
    assert_eq!(out, [0.0, pi, pi]);
}

#[test]
fn numpy_sum_order() {
    // np.add.reduce of the same arrays (pairwise summation with 8 accumulators).
    let mut a = vec![
        1e16,
        1.0,
        -1e16,
        1.0,
        3.0,
        1e-3,
        2.0,
        -5.0,
        1e10,
        7.0,
        -1e10,
        0.25,
        0.5,
        1.0 / 3.0,
        2.0 / 3.0,
    ];
    a.extend([0.1; 21]);
    assert_eq!(numpy_sum(&a), 12.800999999999998);
    assert_eq!(numpy_sum(&a[..15]), 8.750999450683594);
    assert_eq!(numpy_sum(&a[..5]), 4.0);
}

// ---------------------------------------------------------------------------------------------------
// History, HC and EC on hand-made inputs

fn timed(t: f64, x: f64, heading: f64, vx: f64) -> TimedEgoState {
    TimedEgoState {
        t,
        state: EgoState {
            pose: Pose::new(x, 0.0, heading),
            vx,
            vy: 0.0,
            ax: 0.0,
            ay: 0.0,
        },
    }
}

#[test]
fn history_samples_and_heading_wrap() {
    let history = [
        timed(-1.5, -12.0, 3.1, 8.0),
        timed(-1.0, -8.0, -3.1, 8.0),
        timed(-0.5, -4.0, -3.0, 8.0),
        timed(0.0, 0.0, -3.0, 8.0),
    ];
    let states = history_states(&history);
    assert_eq!(states.len(), 14);
    for (k, s) in states.iter().enumerate() {
        let t = -1.5 + 0.1 * k as f64;
        assert!((s.x - 8.0 * t).abs() < 1e-12, "x at {t}: {}", s.x);
        assert_eq!(
            (s.vx, s.steering_angle, s.yaw_rate, s.yaw_accel),
            (8.0, 0.0, 0.0, 0.0)
        );
        assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&s.heading));
    }
    // Between 3.1 and −3.1 the heading goes the short way through ±π.
    let mid = states[2].heading; // t = −1.3: 3.1 + 0.4·(2π − 6.2)
    let expected = principal_value(3.1 + 0.4 * (2.0 * std::f64::consts::PI - 6.2));
    assert!((mid - expected).abs() < 1e-12, "{mid} vs {expected}");
    assert!(history_states(&history[..1]).is_empty());
}

/// 41 states of constant speed `v` along heading `h` from the origin, shifted by `steps` steps.
fn cruise(v: f64, h: f64, steps: usize) -> SimulatedStates {
    std::array::from_fn(|k| {
        let s = (k + steps) as f64 * DT * v;
        State {
            x: s * h.cos(),
            y: s * h.sin(),
            heading: h,
            vx: v,
            ..State::default()
        }
    })
}

#[test]
fn hc_of_a_steady_cruise() {
    let history = history_states(&[
        timed(-1.5, -12.0, 0.0, 8.0),
        timed(-1.0, -8.0, 0.0, 8.0),
        timed(-0.5, -4.0, 0.0, 8.0),
        timed(0.0, 0.0, 0.0, 8.0),
    ]);
    let hc = history_comfort(&history, &cruise(8.0, 0.0, 0));
    assert!(hc.comfortable);
    assert_eq!(hc.checks, [true; 6]);
    let expected = [2.4, 4.89, 8.37, 4.13, 1.93, 0.95];
    assert_eq!(hc.margins, expected);

    let none = history_comfort(&[], &cruise(8.0, 0.0, 0));
    assert!(none.comfortable);
    assert_eq!(none.margins, [f64::INFINITY; 6]);

    // A hard brake in the simulated part breaks the lon-accel bound (margin negative).
    let mut braking = cruise(8.0, 0.0, 0);
    for s in braking.iter_mut().skip(10).take(10) {
        s.ax = -6.0;
    }
    let hc = history_comfort(&history, &braking);
    assert!(!hc.comfortable && !hc.checks[0] && hc.margins[0] < 0.0);
}

#[test]
fn ec_of_a_consistent_replan_is_zero() {
    // The current frame continues the previous one exactly (same cruise, 5 steps later).
    let previous = cruise(8.0, 0.7, 0);
    let current = cruise(8.0, 0.7, EC_OVERLAP);
    for ec in [
        extended_comfort(&previous, &current),
        extended_comfort_ztrs(&previous, &current),
    ] {
        assert!(ec.comfortable);
        assert!(ec.rms_acceleration == 0.0 && ec.rms_jerk == 0.0);
        assert!(ec.rms_yaw_rate < 1e-12 && ec.rms_yaw_accel < 1e-9, "{ec:?}");
    }
    // Braking in the current frame shows up in acceleration and jerk.
    let mut braking = current;
    for s in braking.iter_mut().skip(5) {
        s.ax = -3.0;
    }
    let ec = extended_comfort(&previous, &braking);
    assert!(!ec.comfortable && ec.rms_acceleration > 0.7, "{ec:?}");
}

// ---------------------------------------------------------------------------------------------------
// Conformance suite

fn fixture_files(folder: &str) -> Vec<PathBuf> {
    let dir = ztrs_testkit::fixture("conformance").join(folder);
    ztrs_conformance::list_cases(&[dir]).unwrap()
}

fn scene_case(path: &Path) -> SceneCase {
    ztrs_conformance::read_scene_case(path).unwrap()
}

fn states41(rows: &[StateRow]) -> SimulatedStates {
    let states: Vec<State> = rows.iter().map(|r| State::from_array(*r)).collect();
    states.try_into().unwrap()
}

fn case_history(case: &SceneCase) -> Vec<TimedEgoState> {
    case.history
        .iter()
        .map(|h| TimedEgoState {
            t: h.t,
            state: h.ego().state(),
        })
        .collect()
}

fn is_flagged(boundary_sensitive: &[String], metric: &str) -> bool {
    boundary_sensitive.iter().any(|m| m == metric)
}

#[test]
fn conformance_hc_history_states() {
    let files = fixture_files("epdms");
    expect!["148"].assert_eq(&files.len().to_string());
    let tolerance = Quantity::HcHistoryState.tolerance(0.0);
    let mut max_error = 0.0f64;
    let mut compared = 0;
    for path in &files {
        let case = scene_case(path);
        let got = history_states(&case_history(&case));
        let expected = &case.expected.hc_history_states;
        assert_eq!(got.len(), expected.len(), "{}", path.display());
        for (g, e) in got.iter().zip(expected) {
            for (a, b) in g.to_array().iter().zip(e) {
                assert!(tolerance.matches(*b, *a), "{}: {a} vs {b}", path.display());
                max_error = max_error.max((a - b).abs());
                compared += 1;
            }
        }
    }
    println!("hc_history_states: {compared} values, max error {max_error:e}");
}

#[test]
fn conformance_hc() {
    let margin_tolerance = Quantity::HcMargin.tolerance(0.0);
    let mut trajectories = 0;
    let mut margins_compared = 0;
    let mut mismatches = Vec::new();
    let mut max_margin_error = 0.0f64;
    for path in &fixture_files("epdms") {
        let case = scene_case(path);
        let id = case.case_id.as_str();
        let history = history_states(&case_history(&case));
        let expected = &case.expected;
        // (label, states, hc, hc_checks, hc_margins, boundary_sensitive)
        let mut runs = Vec::new();
        for (i, states) in expected.simulated_states.iter() {
            let (_, p) = case.proposal(i).unwrap();
            runs.push((
                format!("{id} proposal {i}"),
                states41(states),
                p.sub_scores.hc,
                p.hc_checks,
                p.hc_margins,
                p.boundary_sensitive,
            ));
        }
        let r = &expected.reference_plan;
        runs.push((
            format!("{id} reference plan"),
            states41(&r.simulated_states),
            r.hc,
            r.hc_checks,
            None,
            r.boundary_sensitive.as_slice(),
        ));
        for (label, states, hc, checks, margins, flags) in runs {
            trajectories += 1;
            let got = history_comfort(&history, &states);
            if !is_flagged(flags, SubScore::Hc.key())
                && ((hc == 1.0) != got.comfortable || checks != got.checks)
            {
                mismatches.push(format!("{label}: {got:?} vs hc {hc} checks {checks:?}"));
            }
            if let Some(margins) = margins {
                for (g, e) in got.margins.iter().zip(margins) {
                    if !margin_tolerance.matches(e, *g) {
                        mismatches.push(format!("{label}: margin {g} vs {e}"));
                    }
                    max_margin_error = max_margin_error.max((g - e).abs());
                    margins_compared += 1;
                }
            }
        }
    }
    println!(
        "hc: {trajectories} trajectories, {} mismatches, {margins_compared} margins, \
         max margin error {max_margin_error:e}",
        mismatches.len()
    );
    assert!(mismatches.is_empty(), "{mismatches:#?}");
}

#[test]
fn conformance_ec() {
    let files = fixture_files("epdms-ec");
    expect!["30"].assert_eq(&files.len().to_string());
    let rms_tolerance = Quantity::EcRms.tolerance(0.0);
    let mut pairs = 0;
    let mut mismatches = Vec::new();
    let mut max_error = [0.0f64; 2];
    for path in &files {
        let case = ztrs_conformance::read_ec_case(path).unwrap();
        let id = case.case_id.as_str();
        let previous = states41(&case.previous.simulated_states);
        let previous_series = comfort_series(&previous);
        let expected = &case.expected;
        for (i, current) in expected.current_simulated_states.iter().enumerate() {
            pairs += 1;
            let current = states41(current);
            let aggregator = extended_comfort(&previous, &current);
            let ztrs = extended_comfort_ztrs(&previous, &current);
            assert_eq!(
                ztrs,
                extended_comfort_from_series(&previous_series, &comfort_series(&current))
            );
            let wants = [expected.aggregator(i).unwrap(), expected.ztrs(i).unwrap()];
            for (variant, (got, want)) in [aggregator, ztrs].into_iter().zip(wants).enumerate() {
                let rms = [
                    got.rms_acceleration,
                    got.rms_jerk,
                    got.rms_yaw_rate,
                    got.rms_yaw_accel,
                ];
                for (value, (key, e)) in rms.iter().zip(want.rms()) {
                    if !rms_tolerance.matches(e, *value) {
                        mismatches.push(format!("{id} proposal {i} variant {variant}: {key}"));
                    }
                    max_error[variant] = max_error[variant].max((value - e).abs());
                }
                let flagged = want
                    .rms()
                    .iter()
                    .any(|(k, _)| expected.is_boundary_sensitive(i, k))
                    || expected.is_boundary_sensitive(i, SubScore::Ec.key());
                if !flagged && (want.ec == 1.0) != got.comfortable {
                    mismatches.push(format!("{id} proposal {i} variant {variant}: {got:?}"));
                }
            }
        }
    }
    println!(
        "ec: {pairs} pairs × 2 variants, {} mismatches, max RMS error aggregator {:e}, ztrs {:e}",
        mismatches.len(),
        max_error[0],
        max_error[1]
    );
    assert!(mismatches.is_empty(), "{mismatches:#?}");
}
