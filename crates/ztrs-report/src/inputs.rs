//! The files a document reads besides its spec, each through a typed value: `eval-planner` reports
//! ([`ztrs_eval::Report`], and [`TwoStageEvalReport`] for `--two-stage` ones), `closed-loop` reports
//! ([`ztrs_closedloop::RunReport`]), the per-scene CSV beside an `eval-planner` JSON
//! ([`scene_scores`]) and a training run folder ([`Run`]: `summary.json` and `log.jsonl`).
//!
//! A missing field is an error. The training run's types are read here because their producers cannot
//! be linked: `summary.json` is written by `cargo xtask train` (a struct of the driver, Serialize
//! only) and `log.jsonl`'s rows are `ztrs_epo::LogRow`, in a crate that links candle; [`LogRow`] reads
//! the same rows, field for field.

use crate::{Error, Result};
use serde::{Deserialize, Deserializer};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use ztrs_eval::{Report, TwoStageReport};

/// An `eval-planner --two-stage` JSON: the one-stage report of the stage-1 rows, the traffic the
/// planner drove among, and the two-stage report.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct TwoStageEvalReport {
    /// The one-stage report (stage-1 rows).
    #[serde(flatten)]
    pub report: Report,
    /// `log-replay` or `idm`.
    pub agents: String,
    /// Means overall and per kind.
    pub two_stage: TwoStageReport,
}

/// What a run folder's `summary.json` says (the fields a document shows).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct RunSummary {
    /// The training config's path, as given to `train`.
    pub config: String,
    /// What the run did.
    pub outcome: RunOutcome,
}

/// The `outcome` of a run's `summary.json` (`ztrs_epo::train::Outcome`, the fields a document shows).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct RunOutcome {
    /// Steps of the whole run.
    pub total_steps: usize,
    /// The first step its last invocation ran (1 unless resumed).
    pub first_step: usize,
    /// Scenes trained on.
    pub train_scenes: usize,
    /// The training-signal census. Runs trained before the census existed have none (the field is
    /// absent from their summary), and the document's census table leaves them out.
    #[serde(default)]
    pub signal: Option<SignalCensus>,
    /// The best validation: (step, val_epdms); `null` without a validation (the field is required).
    #[serde(deserialize_with = "required_option")]
    pub best: Option<(usize, f64)>,
    /// Wall seconds of the last invocation.
    pub seconds: f64,
}

/// How much of a run's training split carries no signal (`ztrs_epo::data::SignalCensus`).
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
pub struct SignalCensus {
    /// Scenes counted.
    pub scenes: usize,
    /// Of them, with the same reward for every entry.
    pub constant_reward: usize,
    /// Of them, with EP 1 for every entry.
    pub ep_all_one: usize,
}

impl SignalCensus {
    /// A share of [`SignalCensus::scenes`] (0 without scenes).
    #[must_use]
    pub fn share(&self, count: usize) -> f64 {
        if self.scenes == 0 {
            0.0
        } else {
            count as f64 / self.scenes as f64
        }
    }
}

/// One `log.jsonl` row, as `ztrs_epo::LogRow` writes it.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum LogRow {
    /// Means over a logging interval.
    Train(TrainRow),
    /// A validation.
    Validation(ValidationRow),
}

/// Means over the steps of one logging interval, ending at `step` (`ztrs_epo::train::TrainRow`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainRow {
    /// The last step of the interval.
    pub step: usize,
    /// Passes over the training scenes so far.
    pub epoch: f64,
    /// The objective.
    pub loss: f64,
    /// The method's policy loss.
    pub policy_loss: f64,
    /// The heads' weighted BCE.
    pub head_loss: f64,
    /// Mean table reward of the chosen entries.
    pub reward_chosen: f64,
    /// Gradient norm.
    pub grad_norm: f64,
    /// Training samples per second of wall time.
    pub samples_per_s: f64,
}

/// A validation after `step` (`ztrs_epo::train::ValidationRow`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct ValidationRow {
    /// The step (0: the initial weights).
    pub step: usize,
    /// Passes over the training scenes so far.
    pub epoch: f64,
    /// Mean EPDMS of the chosen trajectories.
    pub val_epdms: f64,
    /// Scenes scored.
    pub val_scenes: usize,
    /// `val_<sub-score>` means (`val_ec` only where EC was scored).
    #[serde(flatten)]
    pub sub_scores: BTreeMap<String, f64>,
}

/// A training run folder: its summary and every row of its log.
#[derive(Clone, Debug, PartialEq)]
pub struct Run {
    /// `summary.json`.
    pub summary: RunSummary,
    /// `log.jsonl`, in order.
    pub rows: Vec<LogRow>,
}

impl Run {
    /// Reads `dir/summary.json` and `dir/log.jsonl`.
    ///
    /// # Errors
    /// [`Error::File`] for a summary that cannot be read or lacks a field, [`Error::Line`] for a log
    /// row that does not read.
    pub fn read(dir: &Path) -> Result<Run> {
        Ok(Run {
            summary: ztrs_scene::files::read_json(&dir.join("summary.json"))?,
            rows: read_log(&dir.join("log.jsonl"))?,
        })
    }

    /// The validation rows, in order.
    pub fn validations(&self) -> impl Iterator<Item = &ValidationRow> {
        self.rows.iter().filter_map(|r| match r {
            LogRow::Validation(v) => Some(v),
            LogRow::Train(_) => None,
        })
    }

    /// The training rows, in order.
    pub fn train_rows(&self) -> impl Iterator<Item = &TrainRow> {
        self.rows.iter().filter_map(|r| match r {
            LogRow::Train(t) => Some(t),
            LogRow::Validation(_) => None,
        })
    }
}

/// Every row of a `log.jsonl` (blank lines skipped).
///
/// # Errors
/// [`Error::File`] when it cannot be read, [`Error::Line`] naming the line that does not read.
pub fn read_log(path: &Path) -> Result<Vec<LogRow>> {
    let text = ztrs_scene::files::read_text(path)?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, line)| {
            serde_json::from_str(line).map_err(|e| Error::Line {
                path: path.to_path_buf(),
                line: i + 1,
                reason: e.to_string(),
            })
        })
        .collect()
}

/// The `(scene id, EPDMS)` rows of the per-scene CSV that `eval-planner` writes beside `json`
/// (`ztrs_eval::rows_csv`: a header naming the columns, one line per scene).
///
/// # Errors
/// [`Error::File`] when the CSV cannot be read; [`Error::Line`] for a header without `id` or `epdms`,
/// a line with another number of fields than the header, or an EPDMS that is not a number.
pub fn scene_scores(json: &Path) -> Result<Vec<(String, f64)>> {
    let path: PathBuf = json.with_extension("csv");
    let text = ztrs_scene::files::read_text(&path)?;
    let at = |line: usize, reason: String| Error::Line {
        path: path.clone(),
        line,
        reason,
    };
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| at(1, format!("no column {name:?} in the header")))
    };
    let (id, epdms) = (column("id")?, column("epdms")?);
    lines
        .enumerate()
        .map(|(i, line)| {
            let fields: Vec<&str> = line.split(',').collect();
            if fields.len() != header.len() {
                return Err(at(
                    i + 2,
                    format!("{} fields, the header has {}", fields.len(), header.len()),
                ));
            }
            let value: f64 = fields[epdms]
                .parse()
                .map_err(|_| at(i + 2, format!("epdms {:?} is not a number", fields[epdms])))?;
            Ok((fields[id].to_string(), value))
        })
        .collect()
}

/// An `Option` field that must be present (`null` for `None`): serde would take a missing `Option`
/// field for `None`.
fn required_option<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> std::result::Result<Option<T>, D::Error> {
    Option::<T>::deserialize(d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_summary_without_best_is_refused_and_one_without_a_census_is_read() {
        let outcome = |best: &str| {
            format!(
                r#"{{"config":"c.toml","outcome":{{"total_steps":2,"first_step":1,"train_scenes":3,{best}"seconds":1.0}}}}"#
            )
        };
        let old: RunSummary =
            serde_json::from_str(&outcome(r#""best":null,"#)).expect("a summary before the census");
        assert_eq!((old.outcome.signal, old.outcome.best), (None, None));
        let e = serde_json::from_str::<RunSummary>(&outcome("")).expect_err("no best");
        assert!(e.to_string().contains("missing field `best`"), "{e}");
    }

    #[test]
    fn a_log_row_that_does_not_read_is_named_by_its_line() {
        let dir = std::env::temp_dir().join(format!("ztrs-report-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("log.jsonl");
        std::fs::write(
            &path,
            concat!(
                r#"{"kind":"validation","step":0,"epoch":0.0,"val_epdms":0.25,"val_scenes":2,"val_ec":0.1}"#,
                "\n\n",
                r#"{"kind":"train","step":10,"epoch":1.0,"loss":1.0}"#,
                "\n"
            ),
        )
        .expect("write");
        let e = read_log(&path)
            .expect_err("a train row without its means")
            .to_string();
        assert!(
            e.contains("log.jsonl: line 3") && e.contains("policy_loss"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
