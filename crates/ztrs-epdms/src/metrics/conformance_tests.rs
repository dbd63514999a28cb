//! The conformance suite (`data-fixtures/conformance/epdms`, README shared/conformance) on the simulated
//! states the cases provide: the reference plan's and those of the listed proposals. This checks the
//! metrics on their own, independently of the simulator. Cases are read by `ztrs-conformance`.

use super::*;
use crate::SubScore;
use expect_test::expect;
use std::path::PathBuf;
use ztrs_conformance::{ExpectedSubScores, Quantity, SceneCase, StateRow};

/// The folder of the scene cases.
fn cases_dir() -> PathBuf {
    ztrs_testkit::fixture("conformance/epdms")
}

/// 41 state rows as simulated states.
pub(super) fn states_from(rows: &[StateRow]) -> SimulatedStates {
    assert_eq!(rows.len(), NUM_STATES);
    std::array::from_fn(|t| State::from_array(rows[t]))
}

/// What is compared per trajectory.
#[derive(Clone, Copy)]
enum Check {
    /// A discrete sub-score the geometric metrics give.
    Sub(SubScore),
    /// `progress_raw`.
    ProgressRaw,
    /// `collision_time_idx` (proposals only).
    CollisionTime,
    /// `ttc_time_idx` (proposals only).
    TtcTime,
}

const CHECKS: [Check; 9] = [
    Check::Sub(SubScore::Nc),
    Check::Sub(SubScore::Dac),
    Check::Sub(SubScore::Ddc),
    Check::Sub(SubScore::Tlc),
    Check::Sub(SubScore::Ttc),
    Check::Sub(SubScore::Lk),
    Check::ProgressRaw,
    Check::CollisionTime,
    Check::TtcTime,
];

impl Check {
    fn name(self) -> &'static str {
        match self {
            Check::Sub(s) => s.key(),
            Check::ProgressRaw => "progress_raw",
            Check::CollisionTime => "collision_time_idx",
            Check::TtcTime => "ttc_time_idx",
        }
    }

    /// The name whose `boundary_sensitive` entry also exempts this check.
    fn base(self) -> &'static str {
        match self {
            Check::CollisionTime => SubScore::Nc.key(),
            Check::TtcTime => SubScore::Ttc.key(),
            other => other.name(),
        }
    }
}

/// A compared value.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Value {
    Number(f64),
    Index(Option<usize>),
}

fn got_value(g: &GeometricScores, check: Check) -> Value {
    match check {
        Check::Sub(s) => Value::Number(match s {
            SubScore::Nc => g.nc,
            SubScore::Dac => g.dac,
            SubScore::Ddc => g.ddc,
            SubScore::Tlc => g.tlc,
            SubScore::Ttc => g.ttc,
            SubScore::Lk => g.lk,
            other => unreachable!("{other} is not a geometric metric"),
        }),
        Check::ProgressRaw => Value::Number(g.progress_raw),
        Check::CollisionTime => Value::Index(g.collision_time_idx),
        Check::TtcTime => Value::Index(g.ttc_time_idx),
    }
}

fn matches(check: Check, got: Value, expected: Value) -> bool {
    match (check, got, expected) {
        (Check::ProgressRaw, Value::Number(g), Value::Number(e)) => {
            Quantity::ProgressRaw.tolerance(0.0).matches(e, g)
        }
        (Check::Sub(_), Value::Number(g), Value::Number(e)) => {
            Quantity::SubScore.tolerance(0.0).matches(e, g)
        }
        _ => got == expected,
    }
}

/// One trajectory to check: its states, the expected value of every check of [`CHECKS`] (same order; the
/// time indices `None` for the reference plan, which has none) and the names listed as boundary-sensitive.
struct Run {
    label: String,
    states: SimulatedStates,
    expected: Vec<Option<Value>>,
    boundary: Vec<String>,
}

fn expected_values(
    scores: &ExpectedSubScores,
    progress_raw: f64,
    times: Option<(Option<usize>, Option<usize>)>,
) -> Vec<Option<Value>> {
    CHECKS
        .iter()
        .map(|c| match c {
            Check::Sub(s) => Some(Value::Number(
                scores.get(s.key()).expect("a discrete sub-score"),
            )),
            Check::ProgressRaw => Some(Value::Number(progress_raw)),
            Check::CollisionTime => times.map(|t| Value::Index(t.0)),
            Check::TtcTime => times.map(|t| Value::Index(t.1)),
        })
        .collect()
}

/// Per-check counts.
#[derive(Default)]
struct Tally {
    compared: usize,
    exempt: usize,
    mismatched: usize,
}

fn runs(case: &SceneCase) -> Vec<Run> {
    let reference = &case.expected.reference_plan;
    let mut runs = vec![Run {
        label: "reference".into(),
        states: states_from(&reference.simulated_states),
        expected: expected_values(&reference.sub_scores(), reference.progress_raw, None),
        boundary: reference.boundary_sensitive.clone(),
    }];
    for (i, states) in case.expected.simulated_states.iter() {
        let (_, e) = case.proposal(i).expect("a listed proposal");
        runs.push(Run {
            label: format!("proposal {i}"),
            states: states_from(states),
            expected: expected_values(
                &e.sub_scores,
                e.progress_raw,
                Some((e.collision_time_idx, e.ttc_time_idx)),
            ),
            boundary: e.boundary_sensitive.to_vec(),
        });
    }
    runs
}

#[test]
fn conformance_cases_on_provided_states() {
    let files = ztrs_conformance::list_cases(&[cases_dir()]).expect("the fixtures are checked in");
    // 147 scene cases + the full-vocabulary case.
    expect!["148"].assert_eq(&files.len().to_string());
    let mut tallies: Vec<Tally> = CHECKS.iter().map(|_| Tally::default()).collect();
    let mut failures: Vec<String> = Vec::new();
    let mut trajectories = 0;
    for file in &files {
        let case = ztrs_conformance::read_scene_case(file).expect("a valid case");
        let scene = case.to_scene(file).expect("a valid scene");
        let prepared = PreparedScene::new(&scene).expect("preparable scene");
        for run in runs(&case) {
            trajectories += 1;
            let got = prepared.score(&run.states, &scene.ego.vehicle);
            for (m, check) in CHECKS.iter().enumerate() {
                let Some(want) = run.expected[m] else {
                    continue;
                };
                let have = got_value(&got, *check);
                let tally = &mut tallies[m];
                if run
                    .boundary
                    .iter()
                    .any(|b| b == check.name() || b == check.base())
                {
                    tally.exempt += 1;
                    continue;
                }
                tally.compared += 1;
                if !matches(*check, have, want) {
                    tally.mismatched += 1;
                    failures.push(format!(
                        "{}: {}: {} = {have:?}, expected {want:?}",
                        file.file_name().and_then(|n| n.to_str()).unwrap_or("?"),
                        run.label,
                        check.name()
                    ));
                }
            }
        }
    }
    println!(
        "conformance (provided simulated states): {} cases, {trajectories} trajectories",
        files.len()
    );
    println!(
        "{:<20} {:>9} {:>7} {:>11}",
        "metric", "compared", "exempt", "mismatched"
    );
    for (check, t) in CHECKS.iter().zip(&tallies) {
        println!(
            "{:<20} {:>9} {:>7} {:>11}",
            check.name(),
            t.compared,
            t.exempt,
            t.mismatched
        );
    }
    for f in failures.iter().take(40) {
        println!("MISMATCH {f}");
    }
    assert!(failures.is_empty(), "{} mismatches", failures.len());
}

/// The reader's sub-score lookup knows every discrete `SubScore` by both of its names, and nothing else.
#[test]
fn expected_sub_scores_resolve_every_sub_score_name() {
    let scores = ExpectedSubScores {
        nc: 1.0,
        dac: 2.0,
        ddc: 3.0,
        tlc: 4.0,
        ttc: 5.0,
        lk: 6.0,
        hc: 7.0,
    };
    for s in SubScore::ALL {
        let discrete = !matches!(s, SubScore::Ep | SubScore::Ec);
        assert_eq!(scores.get(s.key()).is_some(), discrete, "{s}");
        assert_eq!(scores.get(s.navsim_name()), scores.get(s.key()), "{s}");
    }
}
