//! The conformance suite (`data-fixtures/conformance/epdms`, README shared/conformance) on the simulated
//! states the cases provide: the reference plan's and those of the listed proposals. This checks the
//! metrics on their own, independently of the simulator.

use super::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The folder of the scene cases, relative to this crate.
fn cases_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data-fixtures/conformance/epdms")
}

/// The case files in name order.
fn case_files() -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(cases_dir())
        .expect("the conformance fixtures are checked in")
        .map(|e| e.expect("readable folder").path())
        .filter(|p| {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            name.ends_with(".json") || name.ends_with(".json.gz")
        })
        .collect();
    files.sort();
    files
}

/// 41 × 11 numbers as states.
pub(super) fn states_from(v: &Value) -> SimulatedStates {
    let rows = v.as_array().expect("41 states");
    assert_eq!(rows.len(), NUM_STATES);
    std::array::from_fn(|t| {
        let row = rows[t].as_array().expect("11 values");
        State::from_array(std::array::from_fn(|k| row[k].as_f64().expect("a number")))
    })
}

/// One trajectory to check: its states, the expected value of every metric of [`METRICS`] (same order),
/// the names listed as boundary-sensitive and whether the time indices are given.
struct Run {
    label: String,
    states: SimulatedStates,
    expected: Vec<Value>,
    boundary: Vec<String>,
    with_times: bool,
}

/// Per-metric counts.
#[derive(Default)]
struct Tally {
    compared: usize,
    exempt: usize,
    mismatched: usize,
}

const METRICS: [&str; 9] = [
    "nc",
    "dac",
    "ddc",
    "tlc",
    "ttc",
    "lk",
    "progress_raw",
    "collision_time_idx",
    "ttc_time_idx",
];

fn got_value(g: &GeometricScores, metric: &str) -> Value {
    let index = |i: Option<usize>| i.map_or(Value::Null, |i| Value::from(i as u64));
    match metric {
        "nc" => g.nc.into(),
        "dac" => g.dac.into(),
        "ddc" => g.ddc.into(),
        "tlc" => g.tlc.into(),
        "ttc" => g.ttc.into(),
        "lk" => g.lk.into(),
        "progress_raw" => g.progress_raw.into(),
        "collision_time_idx" => index(g.collision_time_idx),
        "ttc_time_idx" => index(g.ttc_time_idx),
        _ => unreachable!(),
    }
}

fn matches(metric: &str, got: &Value, expected: &Value) -> bool {
    match metric {
        "progress_raw" => {
            (got.as_f64().expect("number") - expected.as_f64().expect("number")).abs() <= 1e-5
        }
        "collision_time_idx" | "ttc_time_idx" => got.as_u64() == expected.as_u64(),
        _ => got.as_f64() == expected.as_f64(),
    }
}

#[test]
fn conformance_cases_on_provided_states() {
    let files = case_files();
    assert_eq!(
        files.len(),
        148,
        "147 scene cases + the full-vocabulary case"
    );
    let mut tallies: Vec<Tally> = METRICS.iter().map(|_| Tally::default()).collect();
    let mut failures: Vec<String> = Vec::new();
    let mut trajectories = 0;
    for file in &files {
        let scene = ztrs_import::conformance::read_case_scene(file).expect("a valid case");
        let text = ztrs_import::read_text(file).expect("readable");
        let case: Value = serde_json::from_str(&text).expect("JSON");
        let prepared = PreparedScene::new(&scene).expect("preparable scene");
        let expected = &case["expected"];

        let sensitive = |v: &Value| -> Vec<String> {
            v.as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|s| s.as_str().map(String::from))
                        .collect()
                })
                .unwrap_or_default()
        };
        let reference = &expected["reference_plan"];
        let mut runs = vec![Run {
            label: "reference".into(),
            states: states_from(&reference["simulated_states"]),
            expected: METRICS.iter().map(|m| reference[*m].clone()).collect(),
            boundary: sensitive(&reference["boundary_sensitive"]),
            with_times: false,
        }];
        let sim = &expected["simulated_states"];
        let proposals = &expected["proposals"];
        let indices = sim["proposal_indices"].as_array().expect("indices");
        for (j, index) in indices.iter().enumerate() {
            let i = index.as_u64().expect("index") as usize;
            runs.push(Run {
                label: format!("proposal {i}"),
                states: states_from(&sim["states"][j]),
                expected: METRICS.iter().map(|m| proposals[*m][i].clone()).collect(),
                boundary: sensitive(&proposals["boundary_sensitive"][i]),
                with_times: true,
            });
        }

        for run in runs {
            trajectories += 1;
            let got = prepared.score(&run.states, &scene.ego.vehicle);
            for (m, metric) in METRICS.iter().enumerate() {
                let is_time = metric.ends_with("_time_idx");
                if is_time && !run.with_times {
                    continue;
                }
                let want = &run.expected[m];
                let have = got_value(&got, metric);
                let tally = &mut tallies[m];
                let base = metric.trim_end_matches("_time_idx");
                let base = if base == "collision" { "nc" } else { base };
                if run.boundary.iter().any(|b| b == metric || b == base) {
                    tally.exempt += 1;
                    continue;
                }
                tally.compared += 1;
                if !matches(metric, &have, want) {
                    tally.mismatched += 1;
                    failures.push(format!(
                        "{}: {}: {metric} = {have}, expected {want}",
                        file.file_name().and_then(|n| n.to_str()).unwrap_or("?"),
                        run.label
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
    for (metric, t) in METRICS.iter().zip(&tallies) {
        println!(
            "{metric:<20} {:>9} {:>7} {:>11}",
            t.compared, t.exempt, t.mismatched
        );
    }
    for f in failures.iter().take(40) {
        println!("MISMATCH {f}");
    }
    assert!(failures.is_empty(), "{} mismatches", failures.len());
}
