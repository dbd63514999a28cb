//! Reads one case of the EPDMS conformance suite (data-fixtures/conformance: an intersection with a red
//! light), builds its scene, and prints its kind, its proposals and the sub-scores the NAVSIM reference
//! expects for the hand-made ones and for the reference plan, with the tolerance a scorer must meet.
//!
//! Run it with `cargo run -p ztrs-conformance --example read_case`.

use std::path::{Path, PathBuf};
use ztrs_conformance::{
    Case, ExpectedSubScores, Proposal, Quantity, Tolerance, list_cases, read_case,
};
use ztrs_scene::Pose;

/// The first folder at or above this crate that holds `data-fixtures` (the repository root).
fn repository_root() -> Result<PathBuf, Box<dyn std::error::Error>> {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|dir| dir.join("data-fixtures").is_dir())
        .map(Path::to_path_buf)
        .ok_or_else(|| "no data-fixtures folder above this crate".into())
}

/// The seven discrete sub-scores in one line.
fn sub_scores(s: &ExpectedSubScores) -> String {
    format!(
        "NC {} DAC {} DDC {} TLC {} TTC {} LK {} HC {}",
        s.nc, s.dac, s.ddc, s.tlc, s.ttc, s.lk, s.hc
    )
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let suite = repository_root()?.join("data-fixtures/conformance");
    let cases = list_cases(&[suite.join("epdms"), suite.join("epdms-ec")])?;
    println!("suite: {} case files", cases.len());

    let path = suite.join("epdms/v_intersection_red_1088.json.gz");
    assert!(
        cases.contains(&path),
        "the listing lacks {}",
        path.display()
    );
    let case = match read_case(&path)? {
        Case::Scene(case) => case,
        Case::Ec(other) => return Err(format!("{} holds no scene", other.case_id).into()),
    };
    let scene = case.to_scene(&path)?;
    let red_at_t0 = scene
        .traffic_lights
        .iter()
        .filter(|light| light.states.first().is_some_and(|s| s.is_red()))
        .count();
    println!(
        "case {} ({}): kind {}, tags [{}]",
        case.case_id,
        case.format,
        case.kind,
        case.tags.join(", ")
    );
    println!(
        "scene: {} map polygons, {} agents, {} of {} lights red at t0",
        scene.map.polygons.len(),
        scene.agents.len(),
        red_at_t0,
        scene.traffic_lights.len()
    );
    // An intersection with a red light: the case says so, and its scene shows red at t0.
    assert_eq!(case.kind, "intersection");
    assert!(case.tags.iter().any(|tag| tag == "light=red"));
    assert!(red_at_t0 > 0, "no light red at t0");

    // Vocabulary proposals name an entry of the 8192-entry vocabulary (not read here); hand-made ones
    // carry their 40 poses in the ego's rear-axle frame at t0.
    let no_vocabulary = |_: usize| None::<Vec<Pose>>;
    let vocabulary = case
        .proposals
        .iter()
        .filter(|p| matches!(p, Proposal::Vocabulary { .. }))
        .count();
    println!(
        "{} proposals: {vocabulary} vocabulary entries, {} hand-made",
        case.proposals.len(),
        case.proposals.len() - vocabulary
    );
    // Every proposal has its expected outputs; every hand-made one its 40 poses, and the red light
    // shows in them: at least one hand-made plan is expected to run it (TLC 0), one to keep to it.
    assert_eq!(case.expected.proposals.len(), case.proposals.len());
    let (mut shown, mut tlc) = (0, Vec::new());
    for (i, proposal) in case.proposals.iter().enumerate() {
        let (Some(poses), Some(expected)) = (
            proposal.poses(no_vocabulary),
            case.expected.proposals.get(i),
        ) else {
            continue;
        };
        assert_eq!(poses.len(), 40, "proposal #{i}");
        let end = poses.last().ok_or("a plan without poses")?;
        shown += 1;
        tlc.push(expected.sub_scores.tlc);
        println!(
            "  #{i:<2} {:<14} ends at ({:5.1}, {:5.1}) m: {}, pdm_score {:.3}",
            proposal.label(),
            end.x,
            end.y,
            sub_scores(&expected.sub_scores),
            expected.pdm_score_eval
        );
    }
    assert_eq!(
        shown,
        case.proposals.len() - vocabulary,
        "hand-made plans shown"
    );
    assert!(
        tlc.contains(&0.0) && tlc.contains(&1.0),
        "expected TLC {tlc:?}"
    );

    let reference = &case.expected.reference_plan;
    println!(
        "reference plan: {}, progress {:.3} m, pdm_score (reward mode) {:.3}",
        sub_scores(&reference.sub_scores()),
        reference.progress_raw,
        reference.pdm_score_gen_gt
    );
    println!(
        "tolerances: sub-scores {:?}, pdm_score within {:.1e}, progress within {:.1e} m",
        Quantity::SubScore.tolerance(reference.sim_sensitivity),
        Quantity::PdmScore
            .tolerance(reference.sim_sensitivity)
            .bound(),
        Quantity::ProgressRaw
            .tolerance(reference.sim_sensitivity)
            .bound()
    );
    // Discrete sub-scores must match exactly.
    assert!(matches!(
        Quantity::SubScore.tolerance(reference.sim_sensitivity),
        Tolerance::Exact
    ));
    Ok(())
}
