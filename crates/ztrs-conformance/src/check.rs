//! A metric checked against the suite (README section 6): our outputs of a case ([`crate::outputs`])
//! compared with its expected outputs quantity by quantity under [`Quantity::tolerance`], tallied per
//! quantity ([`Summary`], the JSON of `cargo xtask conformance --json`), with a [`Mismatch`] line for
//! each value outside its tolerance; and the suite run ([`run`]: list, read, compute, compare, in file
//! order).
//!
//! The rules, per quantity: discrete values (sub-scores, time indices, HC checks, EC verdicts) are
//! exact unless the proposal lists the quantity as boundary-sensitive (then they are tallied, never
//! mismatched); a tallied maximum error is the largest `|ours − expected|` (a NaN error counts as
//! infinite where it breaks the tolerance); simulated states are compared as one quantity per
//! trajectory, by their largest component error.

use crate::case::{EcCase, ExpectedSubScores, SceneCase, StateRow};
use crate::error::invalid;
use crate::outputs::{EcOutputs, Metric, SceneOutputs};
use crate::suite::{Case, list_cases, read_case};
use crate::{Error, Quantity, Result, Tolerance};
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use ztrs_scene::Progress;

/// The comparisons of one quantity.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Tally {
    /// Values compared.
    pub compared: usize,
    /// Values outside their tolerance.
    pub mismatched: usize,
    /// The largest absolute error seen (written as `null` when infinite, as JSON has no infinity).
    #[serde(deserialize_with = "infinite_if_null")]
    pub max_abs_err: f64,
}

/// serde_json writes a non-finite number as `null`; a tally's maximum error is never NaN (`f64::max`
/// passes over NaN), so `null` reads back as the infinity it was.
fn infinite_if_null<'de, D: Deserializer<'de>>(
    deserializer: D,
) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(deserializer)?.unwrap_or(f64::INFINITY))
}

/// What a suite run compared: the JSON summary of `cargo xtask conformance --json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Cases checked.
    pub cases: usize,
    /// Proposals checked (scene and EC cases).
    pub proposals: usize,
    /// One tally per quantity, by name (`nc`, `ep_eval`, `simulated_states`, `ec_rms_jerk`, ...).
    pub metrics: BTreeMap<String, Tally>,
}

impl Summary {
    /// Values outside their tolerance, over every quantity.
    pub fn mismatches(&self) -> usize {
        self.metrics.values().map(|t| t.mismatched).sum()
    }
}

/// One value outside its tolerance.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mismatch {
    /// The case id.
    pub case: String,
    /// The proposal's label, or `reference`, `history`, `previous`.
    pub proposal: String,
    /// The quantity.
    pub quantity: String,
    /// Our value, as printed.
    pub ours: String,
    /// The expected value (with the tolerance where there is one), as printed.
    pub expected: String,
}

impl fmt::Display for Mismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "MISMATCH {} {} {}: ours {} expected {}",
            self.case, self.proposal, self.quantity, self.ours, self.expected
        )
    }
}

/// The outcome of a suite run: the summary and the first mismatch lines.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// The tallies.
    pub summary: Summary,
    /// The first mismatches (at most the run's `max_lines`; all are counted in the summary).
    pub lines: Vec<Mismatch>,
}

impl Report {
    /// Values outside their tolerance (all of them, not only the lines kept).
    pub fn mismatches(&self) -> usize {
        self.summary.mismatches()
    }
}

/// The mismatch lines, then one row per quantity (compared, mismatched, largest error) and the
/// totals.
impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for line in &self.lines {
            writeln!(f, "{line}")?;
        }
        writeln!(
            f,
            "{:<34} {:>9} {:>10} {:>12}",
            "quantity", "compared", "mismatched", "max_abs_err"
        )?;
        for (q, t) in &self.summary.metrics {
            writeln!(
                f,
                "{q:<34} {:>9} {:>10} {:>12.3e}",
                t.compared, t.mismatched, t.max_abs_err
            )?;
        }
        writeln!(
            f,
            "cases: {}  proposals: {}  mismatches: {}",
            self.summary.cases,
            self.summary.proposals,
            self.mismatches()
        )
    }
}

/// The comparison of cases with our outputs, case by case, into one [`Report`].
#[derive(Clone, Debug)]
pub struct Comparison {
    report: Report,
    max_lines: usize,
}

/// The expected value of the sub-score `key`.
fn expected_sub_score(path: &Path, expected: &ExpectedSubScores, key: &str) -> Result<f64> {
    expected.get(key).ok_or_else(|| {
        invalid(
            path,
            "expected",
            key,
            "not a discrete sub-score of the case",
        )
    })
}

impl Comparison {
    /// An empty comparison that keeps the first `max_lines` mismatch lines.
    pub fn new(max_lines: usize) -> Self {
        Comparison {
            report: Report::default(),
            max_lines,
        }
    }

    /// The report so far.
    pub fn into_report(self) -> Report {
        self.report
    }

    fn tally(&mut self, quantity: &str) -> &mut Tally {
        self.report
            .summary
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
        if self.report.lines.len() < self.max_lines {
            self.report.lines.push(Mismatch {
                case: case.into(),
                proposal: proposal.into(),
                quantity: quantity.into(),
                ours,
                expected,
            });
        }
    }

    /// A discrete value: exact unless the quantity is listed as boundary-sensitive.
    fn exact(
        &mut self,
        case: &str,
        proposal: &str,
        quantity: &str,
        (ours, expected): (f64, f64),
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
        (ours, expected): (f64, f64),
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
        (ours, expected): (Option<usize>, Option<usize>),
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

    /// One trajectory's states, by the largest component error.
    fn states(
        &mut self,
        path: &Path,
        case: &str,
        proposal: &str,
        quantity: &str,
        (ours, expected): (&[StateRow], &[StateRow]),
        tolerance: Tolerance,
    ) -> Result<()> {
        self.tally(quantity).compared += 1;
        if expected.len() > ours.len() {
            return Err(invalid(
                path,
                format!("{proposal} {quantity}"),
                "rows",
                format!(
                    "{} expected states, {} simulated",
                    expected.len(),
                    ours.len()
                ),
            ));
        }
        let mut worst = 0.0f64;
        for (ours, row) in ours.iter().zip(expected) {
            for (a, e) in ours.iter().zip(row) {
                worst = worst.max((a - e).abs());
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

    /// Compares a scene case (read from `path`) with our outputs: the reference plan, the HC history
    /// states, every proposal, and the simulated states the case lists.
    ///
    /// # Errors
    /// [`Error::Invalid`] when our outputs and the case do not line up (a proposal without expected
    /// outputs, more expected states than simulated).
    pub fn scene_case(&mut self, path: &Path, case: &SceneCase, ours: &SceneOutputs) -> Result<()> {
        let expected = &case.expected;
        let c = case.case_id.as_str();

        // The reference plan, scored as proposal 0.
        let er = &expected.reference_plan;
        let sensitive = er.boundary_sensitive.as_slice();
        let r = &ours.reference;
        let expected_scores = er.sub_scores();
        for &(key, value) in &r.sub_scores {
            let want = expected_sub_score(path, &expected_scores, key)?;
            self.exact(c, "reference", key, (value, want), sensitive);
        }
        let ref_sens = er.sim_sensitivity;
        for (quantity, kind, values) in [
            (
                "progress_raw",
                Quantity::ProgressRaw,
                (r.progress_raw, er.progress_raw),
            ),
            (
                "masked_progress",
                Quantity::MaskedProgress,
                (r.masked_progress, er.masked_progress),
            ),
            (
                "multiplier",
                Quantity::Multiplier,
                (r.multiplier, er.multiplier),
            ),
            ("ep_gen_gt", Quantity::Ep, (r.ep_gen_gt, er.ep_gen_gt)),
            (
                "pdm_score_gen_gt",
                Quantity::PdmScore,
                (r.pdm_score_gen_gt, er.pdm_score_gen_gt),
            ),
        ] {
            self.close(c, "reference", quantity, values, kind.tolerance(ref_sens));
        }
        for (ours, want) in r.hc_checks.iter().zip(&er.hc_checks) {
            let values = (f64::from(u8::from(*ours)), f64::from(u8::from(*want)));
            self.exact(c, "reference", "hc_checks", values, sensitive);
        }
        self.states(
            path,
            c,
            "reference",
            "simulated_states",
            (&r.simulated_states, &er.simulated_states),
            Quantity::SimulatedState.tolerance(ref_sens),
        )?;

        // History states for HC.
        let history = &ours.hc_history_states;
        let expected_history = &expected.hc_history_states;
        let mut worst = if history.len() == expected_history.len() {
            0.0f64
        } else {
            f64::INFINITY
        };
        for (s, row) in history.iter().zip(expected_history) {
            for (a, e) in s.iter().zip(row) {
                worst = worst.max((a - e).abs());
            }
        }
        let tolerance = Quantity::HcHistoryState.tolerance(0.0);
        self.close(c, "history", "hc_history_states", (worst, 0.0), tolerance);

        // Proposals.
        for (i, p) in ours.proposals.iter().enumerate() {
            let name = p.label.as_str();
            let e = expected.proposals.get(i).ok_or_else(|| {
                invalid(
                    path,
                    "expected.proposals",
                    format!("[{i}]"),
                    "no expected outputs",
                )
            })?;
            let sensitive = e.boundary_sensitive;
            let sens = e.sim_sensitivity;
            for &(key, value) in &p.sub_scores {
                let want = expected_sub_score(path, &e.sub_scores, key)?;
                self.exact(c, name, key, (value, want), sensitive);
            }
            for (quantity, kind, values) in [
                ("ep_eval", Quantity::Ep, (p.ep_eval, e.ep_eval)),
                ("ep_gen_gt", Quantity::Ep, (p.ep_gen_gt, e.ep_gen_gt)),
                (
                    "pdm_score_eval",
                    Quantity::PdmScore,
                    (p.pdm_score_eval, e.pdm_score_eval),
                ),
                (
                    "pdm_score_gen_gt",
                    Quantity::PdmScore,
                    (p.pdm_score_gen_gt, e.pdm_score_gen_gt),
                ),
                (
                    "multiplier",
                    Quantity::Multiplier,
                    (p.multiplier, e.multiplier),
                ),
                (
                    "progress_raw",
                    Quantity::ProgressRaw,
                    (p.progress_raw, e.progress_raw),
                ),
            ] {
                self.close(c, name, quantity, values, kind.tolerance(sens));
            }
            let indices = [
                (
                    "collision_time_idx",
                    (p.collision_time_idx, e.collision_time_idx),
                ),
                ("ttc_time_idx", (p.ttc_time_idx, e.ttc_time_idx)),
            ];
            for (quantity, values) in indices {
                self.optional_index(c, name, quantity, values, sensitive);
            }
            for (ours, want) in p.hc_checks.iter().zip(&e.hc_checks) {
                let values = (f64::from(u8::from(*ours)), f64::from(u8::from(*want)));
                self.exact(c, name, "hc_checks", values, sensitive);
            }
            if let Some(margins) = e.hc_margins {
                for (ours, want) in p.hc_margins.iter().zip(&margins) {
                    let tolerance = Quantity::HcMargin.tolerance(sens);
                    self.close(c, name, "hc_margins", (*ours, *want), tolerance);
                }
            }
        }
        for (i, states) in expected.simulated_states.iter() {
            let missing = || {
                invalid(
                    path,
                    "expected.simulated_states",
                    "proposal_indices",
                    format!("{i}"),
                )
            };
            let sens = expected
                .proposals
                .sim_sensitivity
                .get(i)
                .ok_or_else(missing)?;
            let p = ours.proposals.get(i).ok_or_else(missing)?;
            self.states(
                path,
                c,
                &p.label,
                "simulated_states",
                (&p.simulated_states, states),
                Quantity::SimulatedState.tolerance(*sens),
            )?;
        }
        self.report.summary.proposals += ours.proposals.len();
        self.report.summary.cases += 1;
        Ok(())
    }

    /// Compares an EC case (read from `path`) with our outputs: the previous plan simulated again,
    /// then per current proposal its states and both EC variants.
    ///
    /// # Errors
    /// [`Error::Invalid`] when our outputs and the case do not line up.
    pub fn ec_case(&mut self, path: &Path, case: &EcCase, ours: &EcOutputs) -> Result<()> {
        let c = case.case_id.as_str();
        let state_tolerance = Quantity::SimulatedState.tolerance(0.0);
        self.states(
            path,
            c,
            "previous",
            "ec_simulated_states",
            (
                &ours.previous_simulated_states,
                &case.previous.simulated_states,
            ),
            state_tolerance,
        )?;
        let expected = &case.expected;
        for (i, p) in ours.proposals.iter().enumerate() {
            let missing = |what: &str| invalid(path, "expected", what, format!("no value {i}"));
            let want_states = expected
                .current_simulated_states
                .get(i)
                .ok_or_else(|| missing("current_simulated_states"))?;
            let name = p.label.as_str();
            self.states(
                path,
                c,
                name,
                "ec_simulated_states",
                (&p.simulated_states, want_states),
                state_tolerance,
            )?;
            let aggregator = expected.aggregator(i).ok_or_else(|| missing("ec"))?;
            let ztrs = expected.ztrs(i).ok_or_else(|| missing("ztrs_variant"))?;
            for (variant, result, want) in [
                ("ec", &p.aggregator, aggregator),
                ("ec_ztrs", &p.ztrs, ztrs),
            ] {
                self.exact(c, name, variant, (result.ec, want.ec), &[]);
                for ((q, ours), (_, e)) in result.rms().into_iter().zip(want.rms()) {
                    let tolerance = Quantity::EcRms.tolerance(0.0);
                    self.close(c, name, &format!("{variant}_{q}"), (ours, e), tolerance);
                }
            }
            self.report.summary.proposals += 1;
        }
        self.report.summary.cases += 1;
        Ok(())
    }
}

/// What a suite run checks.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Options {
    /// Case files, or folders searched recursively for them ([`list_cases`]).
    pub cases: Vec<PathBuf>,
    /// Mismatch lines kept in the report (all are counted).
    pub max_lines: usize,
}

/// Checks `metric` against every case under `options.cases`, in file order: each case is read, its
/// outputs computed by the metric and compared. Progress is one task, `conformance`, advanced per file.
///
/// # Errors
/// [`Error::NoCases`] when the inputs hold no case; any error of [`list_cases`], [`read_case`] or
/// [`SceneCase::to_scene`]; [`Error::Metric`] when the metric refuses a case; [`Error::Invalid`] when
/// its outputs do not line up with the case.
pub fn run<M: Metric>(options: &Options, metric: &M, progress: &dyn Progress) -> Result<Report> {
    let files = list_cases(&options.cases)?;
    if files.is_empty() {
        return Err(Error::NoCases {
            inputs: options.cases.clone(),
        });
    }
    let refused = |path: &Path, e: M::Error| Error::Metric {
        path: path.to_path_buf(),
        source: Box::new(e),
    };
    let mut comparison = Comparison::new(options.max_lines);
    let task = progress.task("conformance", files.len() as u64);
    for path in &files {
        match read_case(path)? {
            Case::Scene(case) => {
                let scene = case.to_scene(path)?;
                let ours = metric
                    .scene_outputs(&case, &scene)
                    .map_err(|e| refused(path, e))?;
                comparison.scene_case(path, &case, &ours)?;
            }
            Case::Ec(case) => {
                let ours = metric.ec_outputs(&case).map_err(|e| refused(path, e))?;
                comparison.ec_case(path, &case, &ours)?;
            }
        }
        task.advance(1);
    }
    task.finish();
    Ok(comparison.into_report())
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::outputs::{EcProposalOutputs, ProposalOutputs, ReferenceOutputs};
    use crate::read_scene_case;
    use ztrs_scene::{Scene, Silent};

    const KEYS: [&str; 7] = ["nc", "dac", "ddc", "tlc", "ttc", "lk", "hc"];

    fn suite() -> PathBuf {
        ztrs_testkit::fixture("conformance")
    }

    fn scene_case_path() -> PathBuf {
        suite().join("epdms/v_intersection_red_1088.json.gz")
    }

    /// A "metric" that answers every case with the reference's own expected outputs.
    struct Echo;

    impl Echo {
        fn scene(case: &SceneCase) -> SceneOutputs {
            let er = &case.expected.reference_plan;
            let scores = er.sub_scores();
            let reference = ReferenceOutputs {
                sub_scores: KEYS.map(|k| (k, scores.get(k).unwrap())).to_vec(),
                progress_raw: er.progress_raw,
                masked_progress: er.masked_progress,
                multiplier: er.multiplier,
                ep_gen_gt: er.ep_gen_gt,
                pdm_score_gen_gt: er.pdm_score_gen_gt,
                hc_checks: er.hc_checks,
                simulated_states: er.simulated_states.clone(),
            };
            let listed: BTreeMap<usize, &[StateRow]> =
                case.expected.simulated_states.iter().collect();
            let proposals = (0..case.proposals.len())
                .map(|i| {
                    let (proposal, e) = case.proposal(i).unwrap();
                    ProposalOutputs {
                        label: proposal.label(),
                        sub_scores: KEYS.map(|k| (k, e.sub_scores.get(k).unwrap())).to_vec(),
                        ep_eval: e.ep_eval,
                        ep_gen_gt: e.ep_gen_gt,
                        pdm_score_eval: e.pdm_score_eval,
                        pdm_score_gen_gt: e.pdm_score_gen_gt,
                        multiplier: e.multiplier,
                        progress_raw: e.progress_raw,
                        collision_time_idx: e.collision_time_idx,
                        ttc_time_idx: e.ttc_time_idx,
                        hc_checks: e.hc_checks,
                        hc_margins: e.hc_margins.unwrap_or([0.0; 6]),
                        simulated_states: listed.get(&i).map_or_else(Vec::new, |s| s.to_vec()),
                    }
                })
                .collect();
            SceneOutputs {
                reference,
                hc_history_states: case.expected.hc_history_states.clone(),
                proposals,
            }
        }
    }

    impl Metric for Echo {
        type Error = std::io::Error;

        fn scene_outputs(
            &self,
            case: &SceneCase,
            _scene: &Scene,
        ) -> std::result::Result<SceneOutputs, std::io::Error> {
            Ok(Echo::scene(case))
        }

        fn ec_outputs(&self, case: &EcCase) -> std::result::Result<EcOutputs, std::io::Error> {
            let e = &case.expected;
            let proposals = case
                .current
                .proposals
                .iter()
                .enumerate()
                .map(|(i, p)| EcProposalOutputs {
                    label: p.label(),
                    simulated_states: e.current_simulated_states[i].clone(),
                    aggregator: e.aggregator(i).unwrap(),
                    ztrs: e.ztrs(i).unwrap(),
                })
                .collect();
            Ok(EcOutputs {
                previous_simulated_states: case.previous.simulated_states.clone(),
                proposals,
            })
        }
    }

    /// A metric that refuses everything.
    struct Refuses;

    impl Metric for Refuses {
        type Error = std::io::Error;

        fn scene_outputs(
            &self,
            _case: &SceneCase,
            _scene: &Scene,
        ) -> std::result::Result<SceneOutputs, std::io::Error> {
            Err(std::io::Error::other("no scorer here"))
        }

        fn ec_outputs(&self, _case: &EcCase) -> std::result::Result<EcOutputs, std::io::Error> {
            Err(std::io::Error::other("no scorer here"))
        }
    }

    #[test]
    fn the_expected_outputs_match_themselves_on_the_whole_suite() {
        let options = Options {
            cases: vec![suite()],
            max_lines: 200,
        };
        let report = run(&options, &Echo, &Silent).unwrap();
        assert_eq!(report.mismatches(), 0, "{report}");
        assert!(report.lines.is_empty());
        let summary = &report.summary;
        assert_eq!(summary.cases, list_cases(&[suite()]).unwrap().len());
        assert!(summary.proposals > summary.cases);
        for (quantity, t) in &summary.metrics {
            assert!(t.compared > 0, "{quantity}");
            assert_eq!(t.max_abs_err, 0.0, "{quantity}");
        }
        for quantity in [
            "nc",
            "ep_eval",
            "simulated_states",
            "hc_history_states",
            "ec_ztrs_rms_jerk",
        ] {
            assert!(summary.metrics.contains_key(quantity), "{quantity}");
        }
        assert!(report.to_string().ends_with(&format!(
            "cases: {}  proposals: {}  mismatches: 0\n",
            summary.cases, summary.proposals
        )));
    }

    #[test]
    fn values_outside_their_tolerance_are_counted_and_the_lines_capped() {
        let path = scene_case_path();
        let case = read_scene_case(&path).unwrap();
        let mut ours = Echo::scene(&case);
        let label = ours.proposals[0].label.clone();
        let expected = case.expected.proposals.get(0).unwrap();
        ours.proposals[0].pdm_score_eval += 1e-3;
        ours.proposals[0].sub_scores[0].1 = 1.0 - expected.sub_scores.nc;
        ours.reference.simulated_states[40][0] += 1.0;
        // Within the tolerance: tallied, not mismatched.
        ours.proposals[1].ep_gen_gt += 1e-7;

        let mut comparison = Comparison::new(2);
        comparison.scene_case(&path, &case, &ours).unwrap();
        let report = comparison.into_report();
        assert_eq!(report.mismatches(), 3);
        assert_eq!(report.lines.len(), 2, "capped at max_lines");
        let c = case.case_id.as_str();
        assert_eq!(
            report.lines[0].to_string(),
            "MISMATCH {c} reference simulated_states: ours max error 1e0 expected tolerance 1e-6"
                .replace("{c}", c)
        );
        assert_eq!(report.lines[1].proposal, label);
        assert_eq!(report.lines[1].quantity, "nc");
        let metrics = &report.summary.metrics;
        assert_eq!(metrics["pdm_score_eval"].mismatched, 1);
        assert!((metrics["pdm_score_eval"].max_abs_err - 1e-3).abs() < 1e-9);
        assert_eq!(metrics["ep_gen_gt"].mismatched, 0);
        assert!(metrics["ep_gen_gt"].max_abs_err > 0.0);
        assert_eq!(report.summary.cases, 1);
        assert_eq!(report.summary.proposals, case.proposals.len());
    }

    #[test]
    fn a_boundary_sensitive_quantity_is_tallied_but_never_mismatched() {
        let path = scene_case_path();
        let mut case = read_scene_case(&path).unwrap();
        let mut ours = Echo::scene(&case);
        ours.proposals[0].sub_scores[0].1 += 0.5;
        case.expected.proposals.boundary_sensitive[0] = vec!["nc".into()];
        let mut comparison = Comparison::new(10);
        comparison.scene_case(&path, &case, &ours).unwrap();
        let report = comparison.into_report();
        assert_eq!(report.mismatches(), 0);
        assert_eq!(report.summary.metrics["nc"].max_abs_err, 0.5);
    }

    #[test]
    fn a_nan_error_is_an_infinite_one_and_the_summary_reads_back() {
        let path = scene_case_path();
        let case = read_scene_case(&path).unwrap();
        let mut ours = Echo::scene(&case);
        ours.proposals[0].progress_raw = f64::NAN;
        let mut comparison = Comparison::new(10);
        comparison.scene_case(&path, &case, &ours).unwrap();
        let summary = comparison.into_report().summary;
        assert_eq!(summary.metrics["progress_raw"].max_abs_err, f64::INFINITY);
        let text = serde_json::to_string_pretty(&summary).unwrap();
        assert!(text.contains("\"max_abs_err\": null"), "{text}");
        let back: Summary = serde_json::from_str(&text).unwrap();
        assert_eq!(back, summary);
        let missing = text.replacen("\"mismatched\"", "\"mismatches\"", 1);
        assert!(serde_json::from_str::<Summary>(&missing).is_err());
    }

    #[test]
    fn the_report_prints_lines_then_the_table() {
        let mut summary = Summary {
            cases: 2,
            proposals: 5,
            metrics: BTreeMap::new(),
        };
        let tally = Tally {
            compared: 5,
            mismatched: 1,
            max_abs_err: 0.25,
        };
        let _ = summary.metrics.insert("nc".into(), tally);
        let report = Report {
            summary,
            lines: vec![Mismatch {
                case: "c1".into(),
                proposal: "vocab#3".into(),
                quantity: "nc".into(),
                ours: "1".into(),
                expected: "0".into(),
            }],
        };
        let text = report.to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4, "{text}");
        assert_eq!(lines[0], "MISMATCH c1 vocab#3 nc: ours 1 expected 0");
        assert_eq!(
            lines[1].split_whitespace().collect::<Vec<_>>(),
            ["quantity", "compared", "mismatched", "max_abs_err"]
        );
        assert_eq!(lines[1].len(), 34 + 10 + 11 + 13);
        assert_eq!(
            lines[2],
            format!("nc{}{:>10}{:>11}{:>13}", " ".repeat(32), 5, 1, "2.500e-1")
        );
        assert_eq!(lines[3], "cases: 2  proposals: 5  mismatches: 1");
        assert!(text.ends_with('\n'));
    }

    #[test]
    fn a_run_needs_cases_and_names_the_file_the_metric_refused() {
        let empty =
            std::env::temp_dir().join(format!("ztrs-conformance-empty-{}", std::process::id()));
        std::fs::create_dir_all(&empty).unwrap();
        let options = Options {
            cases: vec![empty.clone()],
            max_lines: 1,
        };
        assert!(matches!(
            run(&options, &Echo, &Silent),
            Err(Error::NoCases { .. })
        ));
        std::fs::remove_dir_all(&empty).unwrap();

        let options = Options {
            cases: vec![scene_case_path()],
            max_lines: 1,
        };
        let error = run(&options, &Refuses, &Silent).unwrap_err();
        assert!(matches!(error, Error::Metric { .. }));
        let text = error.to_string();
        assert!(
            text.contains("v_intersection_red_1088") && text.contains("no scorer here"),
            "{text}"
        );
    }
}
