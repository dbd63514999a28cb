//! `cargo xtask conformance`: scores every case of the EPDMS conformance suite and compares with the
//! reference's outputs under the tolerance rules of shared/conformance/README.md section 6.

use crate::util::{prepare_outputs, progress, write_json};
use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use ztrs_conformance::{
    Case, EcCase, ExpectedSubScores, Proposal, Quantity, SceneCase, StateRow, Tolerance,
};
use ztrs_epdms::comfort::{extended_comfort, extended_comfort_ztrs};
use ztrs_epdms::score::{HumanFilter, ProgressMode, ScoreConfig, Scorer, ego_progress};
use ztrs_epdms::simulation::{compose_plan, simulate};
use ztrs_epdms::{SimulatedStates, State, SubScore};
use ztrs_scene::Pose;
use ztrs_vocab::Vocabulary;

#[derive(clap::Args)]
pub(crate) struct Args {
    /// A folder (searched recursively) or files of conformance cases (`.json` or `.json.gz`).
    #[arg(long, num_args = 1.., default_value = "data-fixtures/conformance")]
    cases: Vec<PathBuf>,
    /// The vocabulary that `vocab_index` proposals refer to.
    #[arg(long, default_value = "data-fixtures/vocab/navsim_8192.npy")]
    vocab: PathBuf,
    /// Write the summary as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Print at most this many mismatch lines (all are counted).
    #[arg(long, default_value_t = 200)]
    max_lines: usize,
}

#[derive(Serialize, Default, Clone)]
struct Tally {
    compared: usize,
    mismatched: usize,
    max_abs_err: f64,
}

#[derive(Serialize, Default)]
struct Summary {
    cases: usize,
    proposals: usize,
    metrics: BTreeMap<String, Tally>,
}

struct Checker {
    summary: Summary,
    printed: usize,
    max_lines: usize,
}

impl Checker {
    fn tally(&mut self, quantity: &str) -> &mut Tally {
        self.summary
            .metrics
            .entry(quantity.to_string())
            .or_default()
    }

    fn mismatch(
        &mut self,
        case: &str,
        proposal: &str,
        quantity: &str,
        ours: String,
        expected: String,
    ) {
        if self.printed < self.max_lines {
            println!("MISMATCH {case} {proposal} {quantity}: ours {ours} expected {expected}");
        }
        self.printed += 1;
    }

    /// A discrete value: exact unless the quantity is listed as boundary-sensitive.
    fn exact(
        &mut self,
        case: &str,
        proposal: &str,
        quantity: &str,
        ours: f64,
        expected: f64,
        sensitive: &[String],
    ) {
        let t = self.tally(quantity);
        t.compared += 1;
        let err = (ours - expected).abs();
        t.max_abs_err = t.max_abs_err.max(err);
        if !Tolerance::Exact.matches(expected, ours) && !sensitive.iter().any(|s| s == quantity) {
            t.mismatched += 1;
            self.mismatch(
                case,
                proposal,
                quantity,
                ours.to_string(),
                expected.to_string(),
            );
        }
    }

    fn close(
        &mut self,
        case: &str,
        proposal: &str,
        quantity: &str,
        ours: f64,
        expected: f64,
        tolerance: Tolerance,
    ) {
        let t = self.tally(quantity);
        t.compared += 1;
        let err = (ours - expected).abs();
        if !tolerance.matches(expected, ours) {
            t.mismatched += 1;
            t.max_abs_err = t
                .max_abs_err
                .max(if err.is_nan() { f64::INFINITY } else { err });
            self.mismatch(
                case,
                proposal,
                quantity,
                format!("{ours:.12}"),
                format!("{expected:.12} (tol {:e})", tolerance.bound()),
            );
        } else {
            t.max_abs_err = t.max_abs_err.max(err);
        }
    }

    fn optional_index(
        &mut self,
        case: &str,
        proposal: &str,
        quantity: &str,
        ours: Option<usize>,
        expected: Option<usize>,
        sensitive: &[String],
    ) {
        let t = self.tally(quantity);
        t.compared += 1;
        if ours != expected && !sensitive.iter().any(|s| s == quantity) {
            t.mismatched += 1;
            self.mismatch(
                case,
                proposal,
                quantity,
                format!("{ours:?}"),
                format!("{expected:?}"),
            );
        }
    }

    fn states(
        &mut self,
        case: &str,
        proposal: &str,
        quantity: &str,
        ours: &SimulatedStates,
        expected: &[StateRow],
        tolerance: Tolerance,
    ) -> Result<()> {
        let t = self.tally(quantity);
        t.compared += 1;
        let mut worst = 0.0f64;
        for (k, row) in expected.iter().enumerate() {
            let ours = ours
                .get(k)
                .context("simulated states: more than 41 rows")?
                .to_array();
            for (c, e) in row.iter().enumerate() {
                worst = worst.max((ours[c] - e).abs());
            }
        }
        let t = self.tally(quantity);
        t.max_abs_err = t.max_abs_err.max(worst);
        if !tolerance.matches(0.0, worst) {
            t.mismatched += 1;
            self.mismatch(
                case,
                proposal,
                quantity,
                format!("max error {worst:e}"),
                format!("tolerance {:e}", tolerance.bound()),
            );
        }
        Ok(())
    }
}

/// The 40 local poses of a proposal, with its label.
fn plan_poses(proposal: &Proposal, vocab: &Vocabulary) -> Result<(String, Vec<Pose>)> {
    let poses = proposal
        .poses(|i| vocab.poses(i))
        .with_context(|| format!("{} out of range", proposal.label()))?;
    Ok((proposal.label(), poses))
}

/// The discrete sub-scores compared per trajectory: every single-frame sub-metric but EP (which has two
/// modes and is compared as `ep_eval` / `ep_gen_gt`).
fn discrete_sub_scores() -> impl Iterator<Item = SubScore> {
    SubScore::SINGLE_FRAME
        .into_iter()
        .filter(|s| *s != SubScore::Ep)
}

fn expected_sub_score(expected: &ExpectedSubScores, s: SubScore) -> Result<f64> {
    expected
        .get(s.key())
        .with_context(|| format!("no expected value for {s}"))
}

fn check_scene_case(
    path: &Path,
    case: &SceneCase,
    vocab: &Vocabulary,
    checker: &mut Checker,
) -> Result<()> {
    let scene = case.to_scene(path)?;
    let plans: Vec<(String, Vec<Pose>)> = case
        .proposals
        .iter()
        .map(|p| plan_poses(p, vocab))
        .collect::<Result<_>>()?;
    let scorer = Scorer::new(&scene)?;
    let config = ScoreConfig {
        progress_mode: ProgressMode::RewardGeneration,
        human_filter: HumanFilter::Off,
        keep_states: true,
        keep_comfort_series: false,
    };
    let refs: Vec<&[Pose]> = plans.iter().map(|(_, p)| p.as_slice()).collect();
    // The case's reference plan (NAVSIM's PDM-Closed) is the EP normaliser.
    let batch = scorer.score_batch_with_scene_reference(&refs, &config)?;
    let expected = &case.expected;
    let c = case.case_id.as_str();

    // The reference plan, scored as proposal 0.
    let er = &expected.reference_plan;
    let sensitive = er.boundary_sensitive.as_slice();
    let r = &batch.reference;
    let expected_scores = er.sub_scores();
    for s in discrete_sub_scores() {
        let ours = s.of(r).context("a single-frame sub-score")?;
        checker.exact(
            c,
            "reference",
            s.key(),
            ours,
            expected_sub_score(&expected_scores, s)?,
            sensitive,
        );
    }
    let ref_sens = er.sim_sensitivity;
    let masked_0 = r.progress_raw * r.multiplier;
    for (quantity, kind, ours, want) in [
        (
            "progress_raw",
            Quantity::ProgressRaw,
            r.progress_raw,
            er.progress_raw,
        ),
        (
            "masked_progress",
            Quantity::MaskedProgress,
            masked_0,
            er.masked_progress,
        ),
        (
            "multiplier",
            Quantity::Multiplier,
            r.multiplier,
            er.multiplier,
        ),
        ("ep_gen_gt", Quantity::Ep, r.ep, er.ep_gen_gt),
        (
            "pdm_score_gen_gt",
            Quantity::PdmScore,
            r.pdm_score,
            er.pdm_score_gen_gt,
        ),
    ] {
        checker.close(
            c,
            "reference",
            quantity,
            ours,
            want,
            kind.tolerance(ref_sens),
        );
    }
    for (k, ok) in er.hc_checks.iter().enumerate() {
        let ours = f64::from(u8::from(r.history_comfort.checks[k]));
        checker.exact(
            c,
            "reference",
            "hc_checks",
            ours,
            f64::from(u8::from(*ok)),
            sensitive,
        );
    }
    if let Some(states) = &batch.reference_states {
        checker.states(
            c,
            "reference",
            "simulated_states",
            states,
            &er.simulated_states,
            Quantity::SimulatedState.tolerance(ref_sens),
        )?;
    }

    // History states for HC.
    let history = ztrs_epdms::comfort::history_states(&scene.ego.history);
    let expected_history = &expected.hc_history_states;
    let mut worst = if history.len() == expected_history.len() {
        0.0f64
    } else {
        f64::INFINITY
    };
    for (s, row) in history.iter().zip(expected_history) {
        for (a, e) in s.to_array().iter().zip(row) {
            worst = worst.max((a - e).abs());
        }
    }
    checker.close(
        c,
        "history",
        "hc_history_states",
        worst,
        0.0,
        Quantity::HcHistoryState.tolerance(0.0),
    );

    // Proposals.
    for (i, score) in batch.proposals.iter().enumerate() {
        let name = plans[i].0.as_str();
        let e = case
            .expected
            .proposals
            .get(i)
            .with_context(|| format!("no expected outputs for proposal {i}"))?;
        let sensitive = e.boundary_sensitive;
        let sens = e.sim_sensitivity;
        for s in discrete_sub_scores() {
            let ours = s.of(score).context("a single-frame sub-score")?;
            checker.exact(
                c,
                name,
                s.key(),
                ours,
                expected_sub_score(&e.sub_scores, s)?,
                sensitive,
            );
        }
        let eval = ego_progress(
            ProgressMode::Evaluation,
            score.progress_raw,
            score.multiplier,
            masked_0,
        );
        let pdm_score_eval = score.multiplier
            * (5.0 * eval + 5.0 * score.ttc + 2.0 * score.lk + 2.0 * score.hc)
            / 14.0;
        for (quantity, kind, ours, want) in [
            ("ep_eval", Quantity::Ep, eval, e.ep_eval),
            ("ep_gen_gt", Quantity::Ep, score.ep, e.ep_gen_gt),
            (
                "pdm_score_eval",
                Quantity::PdmScore,
                pdm_score_eval,
                e.pdm_score_eval,
            ),
            (
                "pdm_score_gen_gt",
                Quantity::PdmScore,
                score.pdm_score,
                e.pdm_score_gen_gt,
            ),
            (
                "multiplier",
                Quantity::Multiplier,
                score.multiplier,
                e.multiplier,
            ),
            (
                "progress_raw",
                Quantity::ProgressRaw,
                score.progress_raw,
                e.progress_raw,
            ),
        ] {
            checker.close(c, name, quantity, ours, want, kind.tolerance(sens));
        }
        checker.optional_index(
            c,
            name,
            "collision_time_idx",
            score.collision_time_idx,
            e.collision_time_idx,
            sensitive,
        );
        checker.optional_index(
            c,
            name,
            "ttc_time_idx",
            score.ttc_time_idx,
            e.ttc_time_idx,
            sensitive,
        );
        for (k, ok) in e.hc_checks.iter().enumerate() {
            let ours = f64::from(u8::from(score.history_comfort.checks[k]));
            checker.exact(
                c,
                name,
                "hc_checks",
                ours,
                f64::from(u8::from(*ok)),
                sensitive,
            );
        }
        if let Some(margins) = e.hc_margins {
            for (k, m) in margins.iter().enumerate() {
                checker.close(
                    c,
                    name,
                    "hc_margins",
                    score.history_comfort.margins[k],
                    *m,
                    Quantity::HcMargin.tolerance(sens),
                );
            }
        }
    }
    if let Some(all) = &batch.proposal_states {
        for (i, states) in expected.simulated_states.iter() {
            let sens = case
                .expected
                .proposals
                .sim_sensitivity
                .get(i)
                .context("sim_sensitivity")?;
            checker.states(
                c,
                &plans[i].0,
                "simulated_states",
                &all[i],
                states,
                Quantity::SimulatedState.tolerance(*sens),
            )?;
        }
    }
    checker.summary.proposals += batch.proposals.len();
    Ok(())
}

/// 41 expected state rows as simulated states.
fn simulated_states(rows: &[StateRow]) -> SimulatedStates {
    let mut out = [State::default(); 41];
    for (k, row) in rows.iter().enumerate().take(41) {
        out[k] = State::from_array(*row);
    }
    out
}

fn check_ec_case(case: &EcCase, vocab: &Vocabulary, checker: &mut Checker) -> Result<()> {
    let c = case.case_id.as_str();
    let previous = &case.previous;
    let previous_states = simulated_states(&previous.simulated_states);
    // Re-check the simulator on the previous frame.
    let previous_ego = previous.ego.state();
    let (_, previous_plan) = plan_poses(&previous.plan, vocab)?;
    let resimulated = simulate(
        &State::from_ego(&previous_ego),
        &compose_plan(&previous_ego.pose, &previous_plan, 0.1),
    );
    let state_tolerance = Quantity::SimulatedState.tolerance(0.0);
    checker.states(
        c,
        "previous",
        "ec_simulated_states",
        &resimulated,
        &previous.simulated_states,
        state_tolerance,
    )?;

    let current_ego = case.current.ego.state();
    let expected = &case.expected;
    for (i, proposal) in case.current.proposals.iter().enumerate() {
        let (name, plan) = plan_poses(proposal, vocab)?;
        let states = simulate(
            &State::from_ego(&current_ego),
            &compose_plan(&current_ego.pose, &plan, 0.1),
        );
        checker.states(
            c,
            &name,
            "ec_simulated_states",
            &states,
            &expected.current_simulated_states[i],
            state_tolerance,
        )?;
        let aggregator = expected.aggregator(i).context("expected EC values")?;
        let ztrs = expected.ztrs(i).context("expected ZTRS EC values")?;
        for (variant, result, want) in [
            (
                "ec",
                extended_comfort(&previous_states, &states),
                aggregator,
            ),
            (
                "ec_ztrs",
                extended_comfort_ztrs(&previous_states, &states),
                ztrs,
            ),
        ] {
            checker.exact(
                c,
                &name,
                variant,
                f64::from(u8::from(result.comfortable)),
                want.ec,
                &[],
            );
            for ((q, ours), (_, e)) in [
                ("rms_acceleration", result.rms_acceleration),
                ("rms_jerk", result.rms_jerk),
                ("rms_yaw_rate", result.rms_yaw_rate),
                ("rms_yaw_accel", result.rms_yaw_accel),
            ]
            .into_iter()
            .zip(want.rms())
            {
                checker.close(
                    c,
                    &name,
                    &format!("{variant}_{q}"),
                    ours,
                    e,
                    Quantity::EcRms.tolerance(0.0),
                );
            }
        }
        checker.summary.proposals += 1;
    }
    Ok(())
}

pub(crate) fn run(args: Args) -> Result<()> {
    if let Some(json) = &args.json {
        prepare_outputs(&[("--vocab", &args.vocab)], &[("--json", json)])?;
    }
    let vocab = Vocabulary::load_npy(&args.vocab)?;
    let files = ztrs_conformance::list_cases(&args.cases)?;
    if files.is_empty() {
        bail!("no conformance cases under {:?}", args.cases);
    }
    let mut checker = Checker {
        summary: Summary::default(),
        printed: 0,
        max_lines: args.max_lines,
    };
    let bar = progress(files.len() as u64, "conformance");
    for path in &files {
        match ztrs_conformance::read_case(path)? {
            Case::Scene(case) => check_scene_case(path, &case, &vocab, &mut checker),
            Case::Ec(case) => check_ec_case(&case, &vocab, &mut checker),
        }
        .with_context(|| format!("{}", path.display()))?;
        checker.summary.cases += 1;
        bar.inc(1);
    }
    bar.finish_and_clear();
    let summary = &checker.summary;
    let mismatched: usize = summary.metrics.values().map(|t| t.mismatched).sum();
    println!(
        "{:<34} {:>9} {:>10} {:>12}",
        "quantity", "compared", "mismatched", "max_abs_err"
    );
    for (q, t) in &summary.metrics {
        println!(
            "{q:<34} {:>9} {:>10} {:>12.3e}",
            t.compared, t.mismatched, t.max_abs_err
        );
    }
    println!(
        "cases: {}  proposals: {}  mismatches: {mismatched}",
        summary.cases, summary.proposals
    );
    if let Some(json) = &args.json {
        write_json(json, summary)?;
    }
    if mismatched > 0 {
        bail!("{mismatched} mismatches against the reference");
    }
    Ok(())
}
