//! `cargo xtask conformance`: scores every case of the EPDMS conformance suite and compares with the
//! reference's outputs under the tolerance rules of shared/conformance/README.md section 6.

use crate::util::{collect_files, progress, write_json};
use anyhow::{Context, Result, bail};
use serde::Serialize;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use ztrs_epdms::comfort::{extended_comfort, extended_comfort_ztrs};
use ztrs_epdms::score::{HumanFilter, ProgressMode, ScoreConfig, Scorer, ego_progress};
use ztrs_epdms::simulation::{compose_plan, simulate};
use ztrs_epdms::{SimulatedStates, State};
use ztrs_scene::{EgoState, Pose};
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
        if err != 0.0 && !sensitive.iter().any(|s| s == quantity) {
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
        tolerance: f64,
    ) {
        let t = self.tally(quantity);
        t.compared += 1;
        let err = (ours - expected).abs();
        if err.is_nan() || err > tolerance {
            t.mismatched += 1;
            t.max_abs_err = t
                .max_abs_err
                .max(if err.is_nan() { f64::INFINITY } else { err });
            self.mismatch(
                case,
                proposal,
                quantity,
                format!("{ours:.12}"),
                format!("{expected:.12} (tol {tolerance:e})"),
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
        expected: &Value,
        sensitive: &[String],
    ) {
        let expected = expected.as_u64().map(|v| v as usize);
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
        expected: &Value,
        tolerance: f64,
    ) -> Result<()> {
        let rows = expected
            .as_array()
            .context("simulated states: expected an array")?;
        let t = self.tally(quantity);
        t.compared += 1;
        let mut worst = 0.0f64;
        for (k, row) in rows.iter().enumerate() {
            let ours = ours
                .get(k)
                .context("simulated states: more than 41 rows")?
                .to_array();
            for (c, v) in row.as_array().context("state row")?.iter().enumerate() {
                let e = v.as_f64().context("state value")?;
                worst = worst.max((ours[c] - e).abs());
            }
        }
        let t = self.tally(quantity);
        t.max_abs_err = t.max_abs_err.max(worst);
        if worst > tolerance || worst.is_nan() {
            t.mismatched += 1;
            self.mismatch(
                case,
                proposal,
                quantity,
                format!("max error {worst:e}"),
                format!("tolerance {tolerance:e}"),
            );
        }
        Ok(())
    }
}

fn f(v: &Value, what: &str) -> Result<f64> {
    v.as_f64()
        .with_context(|| format!("{what}: expected a number, found {v}"))
}

fn at<'a>(v: &'a Value, key: &str) -> Result<&'a Value> {
    v.get(key).with_context(|| format!("missing key `{key}`"))
}

fn strings(v: &Value) -> Vec<String> {
    v.as_array()
        .map(|a| {
            a.iter()
                .filter_map(|s| s.as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default()
}

fn ego_state(v: &Value) -> Result<EgoState> {
    Ok(EgoState {
        pose: Pose::new(
            f(at(v, "x")?, "x")?,
            f(at(v, "y")?, "y")?,
            f(at(v, "heading")?, "heading")?,
        ),
        vx: f(at(v, "vx")?, "vx")?,
        vy: f(at(v, "vy")?, "vy")?,
        ax: f(at(v, "ax")?, "ax")?,
        ay: f(at(v, "ay")?, "ay")?,
    })
}

fn plan_poses(proposal: &Value, vocab: &Vocabulary) -> Result<(String, Vec<Pose>)> {
    if let Some(index) = proposal.get("vocab_index").and_then(Value::as_u64) {
        let poses = vocab
            .poses(index as usize)
            .with_context(|| format!("vocab_index {index} out of range"))?;
        return Ok((format!("vocab#{index}"), poses.to_vec()));
    }
    let id = proposal
        .get("id")
        .and_then(Value::as_str)
        .unwrap_or("?")
        .to_string();
    let poses = at(proposal, "poses")?
        .as_array()
        .context("poses")?
        .iter()
        .map(|p| {
            Ok(Pose::new(
                f(&p[0], "pose x")?,
                f(&p[1], "pose y")?,
                f(&p[2], "pose heading")?,
            ))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((id, poses))
}

fn state_tolerance(sim_sensitivity: f64) -> f64 {
    if sim_sensitivity > 1e-6 {
        (100.0 * sim_sensitivity).max(1e-6)
    } else {
        1e-6
    }
}

fn check_scene_case(
    path: &Path,
    case: &Value,
    vocab: &Vocabulary,
    checker: &mut Checker,
) -> Result<()> {
    let case_id = at(case, "case_id")?.as_str().unwrap_or("?").to_string();
    let scene = ztrs_import::conformance::read_case_scene(path)?;
    let plans: Vec<(String, Vec<Pose>)> = at(case, "proposals")?
        .as_array()
        .context("proposals")?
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
    let expected = at(case, "expected")?;
    let c = case_id.as_str();

    // The reference plan, scored as proposal 0.
    let er = at(expected, "reference_plan")?;
    let sensitive = strings(at(er, "boundary_sensitive")?);
    let r = &batch.reference;
    for (q, ours) in [
        ("nc", r.nc),
        ("dac", r.dac),
        ("ddc", r.ddc),
        ("tlc", r.tlc),
        ("ttc", r.ttc),
        ("lk", r.lk),
        ("hc", r.hc),
    ] {
        checker.exact(c, "reference", q, ours, f(at(er, q)?, q)?, &sensitive);
    }
    let ref_sens = f(at(er, "sim_sensitivity")?, "sim_sensitivity")?;
    let loose = if ref_sens > 1e-6 {
        1e-6 + 100.0 * ref_sens
    } else {
        0.0
    };
    let masked_0 = r.progress_raw * r.multiplier;
    checker.close(
        c,
        "reference",
        "progress_raw",
        r.progress_raw,
        f(at(er, "progress_raw")?, "")?,
        1e-5 + loose,
    );
    checker.close(
        c,
        "reference",
        "masked_progress",
        masked_0,
        f(at(er, "masked_progress")?, "")?,
        1e-5 + loose,
    );
    checker.close(
        c,
        "reference",
        "multiplier",
        r.multiplier,
        f(at(er, "multiplier")?, "")?,
        1e-6,
    );
    checker.close(
        c,
        "reference",
        "ep_gen_gt",
        r.ep,
        f(at(er, "ep_gen_gt")?, "")?,
        1e-6 + loose,
    );
    checker.close(
        c,
        "reference",
        "pdm_score_gen_gt",
        r.pdm_score,
        f(at(er, "pdm_score_gen_gt")?, "")?,
        1e-6 + loose,
    );
    for (k, ok) in at(er, "hc_checks")?
        .as_array()
        .context("hc_checks")?
        .iter()
        .enumerate()
    {
        let ours = f64::from(u8::from(r.history_comfort.checks[k]));
        checker.exact(
            c,
            "reference",
            "hc_checks",
            ours,
            f64::from(u8::from(ok.as_bool().unwrap_or(false))),
            &sensitive,
        );
    }
    if let Some(states) = &batch.reference_states {
        checker.states(
            c,
            "reference",
            "simulated_states",
            states,
            at(er, "simulated_states")?,
            state_tolerance(ref_sens),
        )?;
    }

    // History states for HC.
    let history = ztrs_epdms::comfort::history_states(&scene.ego.history);
    let expected_history = at(expected, "hc_history_states")?
        .as_array()
        .context("hc_history_states")?;
    let mut worst = if history.len() == expected_history.len() {
        0.0f64
    } else {
        f64::INFINITY
    };
    for (s, row) in history.iter().zip(expected_history) {
        for (a, e) in s
            .to_array()
            .iter()
            .zip(row.as_array().context("history row")?)
        {
            worst = worst.max((a - f(e, "history value")?).abs());
        }
    }
    checker.close(c, "history", "hc_history_states", worst, 0.0, 1e-9);

    // Proposals.
    let ep = at(expected, "proposals")?;
    let column = |key: &str| -> Result<&Vec<Value>> {
        at(ep, key)?
            .as_array()
            .with_context(|| format!("{key}: expected an array"))
    };
    let (nc, dac, ddc, tlc, ttc, lk, hc) = (
        column("nc")?,
        column("dac")?,
        column("ddc")?,
        column("tlc")?,
        column("ttc")?,
        column("lk")?,
        column("hc")?,
    );
    let (ep_eval, ep_gen, pdm_eval, pdm_gen) = (
        column("ep_eval")?,
        column("ep_gen_gt")?,
        column("pdm_score_eval")?,
        column("pdm_score_gen_gt")?,
    );
    let (progress, multiplier, collision, ttc_idx) = (
        column("progress_raw")?,
        column("multiplier")?,
        column("collision_time_idx")?,
        column("ttc_time_idx")?,
    );
    let (hc_checks, boundary, sim_sens) = (
        column("hc_checks")?,
        column("boundary_sensitive")?,
        column("sim_sensitivity")?,
    );
    let hc_margins = ep.get("hc_margins").and_then(Value::as_array);
    for (i, score) in batch.proposals.iter().enumerate() {
        let name = plans[i].0.as_str();
        let sensitive = strings(&boundary[i]);
        let sens = f(&sim_sens[i], "sim_sensitivity")?;
        let loose = if sens > 1e-6 {
            1e-6 + 100.0 * sens
        } else {
            0.0
        };
        for (q, ours, e) in [
            ("nc", score.nc, &nc[i]),
            ("dac", score.dac, &dac[i]),
            ("ddc", score.ddc, &ddc[i]),
            ("tlc", score.tlc, &tlc[i]),
            ("ttc", score.ttc, &ttc[i]),
            ("lk", score.lk, &lk[i]),
            ("hc", score.hc, &hc[i]),
        ] {
            checker.exact(c, name, q, ours, f(e, q)?, &sensitive);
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
        checker.close(c, name, "ep_eval", eval, f(&ep_eval[i], "")?, 1e-6 + loose);
        checker.close(
            c,
            name,
            "ep_gen_gt",
            score.ep,
            f(&ep_gen[i], "")?,
            1e-6 + loose,
        );
        checker.close(
            c,
            name,
            "pdm_score_eval",
            pdm_score_eval,
            f(&pdm_eval[i], "")?,
            1e-6 + loose,
        );
        checker.close(
            c,
            name,
            "pdm_score_gen_gt",
            score.pdm_score,
            f(&pdm_gen[i], "")?,
            1e-6 + loose,
        );
        checker.close(
            c,
            name,
            "multiplier",
            score.multiplier,
            f(&multiplier[i], "")?,
            1e-6,
        );
        checker.close(
            c,
            name,
            "progress_raw",
            score.progress_raw,
            f(&progress[i], "")?,
            1e-5 + loose,
        );
        checker.optional_index(
            c,
            name,
            "collision_time_idx",
            score.collision_time_idx,
            &collision[i],
            &sensitive,
        );
        checker.optional_index(
            c,
            name,
            "ttc_time_idx",
            score.ttc_time_idx,
            &ttc_idx[i],
            &sensitive,
        );
        for (k, ok) in hc_checks[i]
            .as_array()
            .context("hc_checks")?
            .iter()
            .enumerate()
        {
            let ours = f64::from(u8::from(score.history_comfort.checks[k]));
            checker.exact(
                c,
                name,
                "hc_checks",
                ours,
                f64::from(u8::from(ok.as_bool().unwrap_or(false))),
                &sensitive,
            );
        }
        if let Some(margins) = hc_margins {
            for (k, m) in margins[i]
                .as_array()
                .context("hc_margins")?
                .iter()
                .enumerate()
            {
                checker.close(
                    c,
                    name,
                    "hc_margins",
                    score.history_comfort.margins[k],
                    f(m, "hc_margin")?,
                    1e-6,
                );
            }
        }
    }
    let listed = at(at(expected, "simulated_states")?, "proposal_indices")?
        .as_array()
        .context("proposal_indices")?;
    let listed_states = at(at(expected, "simulated_states")?, "states")?
        .as_array()
        .context("states")?;
    if let Some(all) = &batch.proposal_states {
        for (index, states) in listed.iter().zip(listed_states) {
            let i = index.as_u64().context("proposal index")? as usize;
            let tolerance = state_tolerance(f(&sim_sens[i], "sim_sensitivity")?);
            checker.states(
                c,
                &plans[i].0,
                "simulated_states",
                &all[i],
                states,
                tolerance,
            )?;
        }
    }
    checker.summary.proposals += batch.proposals.len();
    Ok(())
}

fn check_ec_case(case: &Value, vocab: &Vocabulary, checker: &mut Checker) -> Result<()> {
    let case_id = at(case, "case_id")?.as_str().unwrap_or("?").to_string();
    let c = case_id.as_str();
    let previous = at(case, "previous")?;
    let read_states = |v: &Value| -> Result<SimulatedStates> {
        let rows = v.as_array().context("states")?;
        let mut out = [State::default(); 41];
        for (k, row) in rows.iter().enumerate().take(41) {
            let mut a = [0.0; 11];
            for (j, x) in row
                .as_array()
                .context("state row")?
                .iter()
                .enumerate()
                .take(11)
            {
                a[j] = f(x, "state value")?;
            }
            out[k] = State::from_array(a);
        }
        Ok(out)
    };
    let previous_states = read_states(at(previous, "simulated_states")?)?;
    // Re-check the simulator on the previous frame.
    let previous_ego = ego_state(at(previous, "ego")?)?;
    let (_, previous_plan) = plan_poses(at(previous, "plan")?, vocab)?;
    let resimulated = simulate(
        &State::from_ego(&previous_ego),
        &compose_plan(&previous_ego.pose, &previous_plan, 0.1),
    );
    checker.states(
        c,
        "previous",
        "ec_simulated_states",
        &resimulated,
        at(previous, "simulated_states")?,
        1e-6,
    )?;

    let current = at(case, "current")?;
    let current_ego = ego_state(at(current, "ego")?)?;
    let expected = at(case, "expected")?;
    let expected_states = at(expected, "current_simulated_states")?
        .as_array()
        .context("current_simulated_states")?;
    let column = |v: &Value, key: &str| -> Result<Vec<f64>> {
        at(v, key)?
            .as_array()
            .with_context(|| key.to_string())?
            .iter()
            .map(|x| f(x, key))
            .collect()
    };
    let ztrs = at(expected, "ztrs_variant")?;
    let proposals = at(current, "proposals")?.as_array().context("proposals")?;
    for (i, proposal) in proposals.iter().enumerate() {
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
            &expected_states[i],
            1e-6,
        )?;
        for (variant, result, source) in [
            ("ec", extended_comfort(&previous_states, &states), expected),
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
                column(source, "ec")?[i],
                &[],
            );
            for (q, ours) in [
                ("rms_acceleration", result.rms_acceleration),
                ("rms_jerk", result.rms_jerk),
                ("rms_yaw_rate", result.rms_yaw_rate),
                ("rms_yaw_accel", result.rms_yaw_accel),
            ] {
                checker.close(
                    c,
                    &name,
                    &format!("{variant}_{q}"),
                    ours,
                    column(source, q)?[i],
                    1e-6,
                );
            }
        }
        checker.summary.proposals += 1;
    }
    Ok(())
}

pub(crate) fn run(args: Args) -> Result<()> {
    let vocab = Vocabulary::load_npy(&args.vocab)?;
    let files = collect_files(&args.cases, &|name: &str| {
        name.ends_with(".json") || name.ends_with(".json.gz")
    })?;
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
        let text = ztrs_import::read_text(path)?;
        let case: Value =
            serde_json::from_str(&text).with_context(|| format!("{}", path.display()))?;
        match case.get("format").and_then(Value::as_str) {
            Some("epdms-case-v1") => check_scene_case(path, &case, &vocab, &mut checker),
            Some("epdms-ec-case-v1") => check_ec_case(&case, &vocab, &mut checker),
            other => bail!("{}: unknown case format {other:?}", path.display()),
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
