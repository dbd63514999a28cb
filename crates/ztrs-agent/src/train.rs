//! `train`: the scorer trained by one of the methods of `ztrs-epo` (the loop, checkpoints and log are
//! `ztrs_epo::train`'s; module doc there) from the inputs a training config names, the sensor at the
//! model's input size as the frame source, progress through `ztrs_scene::Progress`, and at the end
//! `summary.json` ([`ztrs_epo::RunSummary`]), `summary.md` and `curves.png` (loss, reward of the chosen
//! entry, validation EPDMS) in the run folder.
//!
//! The inputs must exist: building the fixture inputs of `prepare = "fixtures"` is the driver's (it
//! runs the same commands as the main job's first stages).

use crate::{Result, SensorFrames};
use std::fmt::{self, Write as _};
use std::path::{Path, PathBuf};
use ztrs_epo::step::StepReport;
use ztrs_epo::train::{LogRow, Outcome};
use ztrs_epo::{Observer, RunSummary, TrainConfig};
use ztrs_model::ModelConfig;
use ztrs_rewards::{RewardTable, Verify};
use ztrs_scene::{Dataset, Progress, Task};
use ztrs_vocab::Vocabulary;

/// What `train` is asked (with the `cli` feature, its flags). `threads` is for the driver, which
/// sets it before the run starts (rayon's pool and candle read it once); `train` does not read it.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct TrainOptions {
    /// The training config (xtask/configs/train/*.toml).
    #[cfg_attr(feature = "cli", arg(long))]
    pub config: PathBuf,
    /// The run folder (log.jsonl, checkpoints/, best.safetensors, summary.md, curves.png).
    #[cfg_attr(feature = "cli", arg(long))]
    pub out: PathBuf,
    /// Continue the run in --out from its last checkpoint.
    #[cfg_attr(feature = "cli", arg(long))]
    pub resume: bool,
    /// Worker threads (rayon and candle; default: one per core). The weights do not depend on it; two
    /// runs side by side with `--threads 1` each train 1.7x as many samples per second on 2 cores as
    /// one run with both (docs/training.md).
    #[cfg_attr(feature = "cli", arg(long, value_parser = clap::value_parser!(u16).range(1..)))]
    pub threads: Option<u16>,
}

/// What `train` did; its `Display` is what the command prints at the end.
#[derive(Clone, Debug)]
pub struct TrainReport {
    /// The run's outcome.
    pub outcome: Outcome,
    /// The run folder.
    pub out: PathBuf,
}

impl fmt::Display for TrainReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let o = &self.outcome;
        writeln!(
            f,
            "{} steps ({} this run) in {:.1} s: {:.1} samples/s (the loader alone renders {:.0} samples/s); {} training and {} validation scenes",
            o.total_steps,
            o.total_steps + 1 - o.first_step.min(o.total_steps + 1),
            o.seconds,
            o.samples_per_s,
            o.loader_samples_per_s,
            o.train_scenes,
            o.validation_scenes
        )?;
        if let Some((step, val)) = o.best {
            writeln!(f, "best val_epdms {val:.4} at step {step}")?;
        }
        if let Some(fit) = o.fit {
            writeln!(
                f,
                "final weights (step {}) on {} training scenes: EPDMS {:.4}",
                fit.step, fit.scenes, fit.epdms
            )?;
        }
        write!(
            f,
            "wrote {0}/log.jsonl, {0}/summary.md, {0}/curves.png",
            self.out.display()
        )
    }
}

/// The trainer's observer over a progress task: the step, the loss, the rate and the last validation.
struct Steps<'a> {
    progress: &'a dyn Progress,
    task: Option<Box<dyn Task>>,
    last_val: Option<f64>,
    /// Samples trained by this invocation and when it started.
    samples: usize,
    position: usize,
    started: std::time::Instant,
}

impl Observer for Steps<'_> {
    fn start(&mut self, first: usize, total: usize) {
        let task = self
            .task
            .get_or_insert_with(|| self.progress.task("train", 0));
        self.position = first.saturating_sub(1);
        task.restart(total as u64, self.position as u64);
    }

    fn step(&mut self, step: usize, report: &StepReport) {
        self.samples += report.chosen.len();
        let rate = self.samples as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
        let val = self
            .last_val
            .map_or_else(String::new, |v| format!("  val_epdms {v:.4}"));
        if let Some(task) = &self.task {
            task.advance(step.saturating_sub(self.position) as u64);
            task.message(&format!(
                "loss {:.4}  reward_chosen {:.3}  {rate:.1} samples/s{val}",
                report.loss, report.reward_chosen
            ));
        }
        self.position = self.position.max(step);
    }

    fn row(&mut self, row: &LogRow) {
        if let LogRow::Validation(v) = row {
            self.last_val = Some(v.val_epdms);
            if let Some(task) = &self.task {
                task.note(&format!(
                    "step {:>6}: val_epdms {:.4} on {} scenes",
                    v.step, v.val_epdms, v.val_scenes
                ));
            }
        }
    }

    fn validating(&mut self, step: usize, scenes: usize) {
        if let Some(task) = &self.task {
            task.message(&format!("validating step {step} on {scenes} scenes"));
        }
    }

    fn checkpoint(&mut self, path: &Path) {
        if let Some(task) = &self.task {
            task.note(&format!("checkpoint {}", path.display()));
        }
    }
}

/// Trains under the config at `options.config` into `options.out` and writes the summaries (module
/// doc).
///
/// # Errors
/// The config's, the inputs' and the trainer's errors.
pub fn train(options: &TrainOptions, progress: &dyn Progress) -> Result<TrainReport> {
    let config_path = options.config.as_path();
    let config = TrainConfig::from_toml_file(config_path)?;
    let out = options.out.as_path();
    let data = &config.data;
    let dataset = Dataset::load(&data.dataset)?;
    let vocabulary = Vocabulary::load_npy(&data.vocabulary)?;
    let table = RewardTable::open(&data.rewards, Verify::Full)?;
    progress.note(&format!(
        "reward table {}: {} targets",
        data.rewards.display(),
        match table.targets() {
            Some(ztrs_rewards::Targets::Unfiltered) => "unfiltered",
            Some(ztrs_rewards::Targets::HumanFiltered) =>
                "human-filtered (ZTRS's filter; every table built before issue 31 is)",
            None => "unknown (another metric build)",
        }
    ));
    let mut model = ModelConfig::from_toml_file(&data.model)?;
    if model.vocab_size != vocabulary.len() {
        progress.note(&format!(
            "model {}: vocab_size {} -> {} (the vocabulary's length)",
            data.model.display(),
            model.vocab_size,
            vocabulary.len()
        ));
        model.vocab_size = vocabulary.len();
    }
    let reference = crate::planners::pdm_config(&data.planner)?;
    let frames = SensorFrames::for_model(&data.sensor, &model)?.with_past_of(&dataset);
    let dataset_name = data.dataset.display().to_string();
    let inputs = ztrs_epo::Inputs {
        dataset: &dataset,
        dataset_name: &dataset_name,
        table: &table,
        vocabulary: &vocabulary,
        model: &model,
        frames: &frames,
        reference: &reference,
    };
    progress.note(&format!(
        "train {} ({}): {} scenes, N = {}, {} -> {}",
        config.method.name(),
        config_path.display(),
        dataset.len(),
        vocabulary.len(),
        data.dataset.display(),
        out.display()
    ));
    let mut steps = Steps {
        progress,
        task: None,
        last_val: None,
        samples: 0,
        position: 0,
        started: std::time::Instant::now(),
    };
    let result = ztrs_epo::train(
        config_path,
        &config,
        &inputs,
        out,
        options.resume,
        &mut steps,
    );
    if let Some(task) = &steps.task {
        task.finish();
    }
    let outcome = result?;
    let last_validation = outcome.rows.iter().rev().find_map(|r| match r {
        LogRow::Validation(v) => Some(v.clone()),
        LogRow::Train(_) => None,
    });
    let summary = RunSummary {
        config: config_path.display().to_string(),
        method: config.method.clone(),
        model: data.model.display().to_string(),
        vocabulary_len: vocabulary.len(),
        dataset: dataset_name.clone(),
        baselines: ztrs_epo::baselines(&dataset, &config, &reference, &dataset_name)?,
        outcome,
        last_validation,
    };
    ztrs_scene::files::write_json(&out.join("summary.json"), &summary)?;
    ztrs_scene::write_atomically(
        &out.join("summary.md"),
        markdown(config_path, &config, &summary).as_bytes(),
    )?;
    let pixmap = ztrs_viz::render_panels(&panels(&summary.outcome.rows), 960, 300)?;
    ztrs_viz::save_png(&pixmap, &out.join("curves.png"))?;
    Ok(TrainReport {
        outcome: summary.outcome,
        out: out.to_path_buf(),
    })
}

/// The curves of a log: loss (and its parts), the chosen entry's reward, validation EPDMS.
#[must_use]
pub fn panels(rows: &[LogRow]) -> Vec<ztrs_viz::Panel> {
    let train = |f: fn(&ztrs_epo::train::TrainRow) -> f64| -> Vec<(f64, f64)> {
        rows.iter()
            .filter_map(|r| match r {
                LogRow::Train(t) => Some((t.step as f64, f(t))),
                LogRow::Validation(_) => None,
            })
            .collect()
    };
    let line = |label: &str, rgb, points| ztrs_viz::Line {
        label: label.into(),
        rgb,
        points,
    };
    let val: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| match r {
            LogRow::Validation(v) => Some((v.step as f64, v.val_epdms)),
            LogRow::Train(_) => None,
        })
        .collect();
    vec![
        ztrs_viz::Panel {
            title: "training loss (interval means)".into(),
            x_label: "step".into(),
            lines: vec![
                line("loss", [0x1f, 0x4e, 0xc8], train(|t| t.loss)),
                line("policy loss", [0xd0, 0x60, 0x10], train(|t| t.policy_loss)),
                line(
                    "head loss (weighted BCE)",
                    [0x30, 0x90, 0x40],
                    train(|t| t.head_loss),
                ),
            ],
        },
        ztrs_viz::Panel {
            title: "table reward of the chosen entry (training batches)".into(),
            x_label: "step".into(),
            lines: vec![line(
                "reward_chosen",
                [0x80, 0x30, 0xa0],
                train(|t| t.reward_chosen),
            )],
        },
        ztrs_viz::Panel {
            title: "validation EPDMS of the chosen trajectory".into(),
            x_label: "step".into(),
            lines: vec![line("val_epdms", [0xc0, 0x20, 0x30], val)],
        },
    ]
}

/// `summary.md` of a run folder: the inputs, the training signal, this invocation, the best
/// validation, the baselines and the validation and training rows.
#[must_use]
pub fn markdown(config_path: &Path, config: &TrainConfig, summary: &RunSummary) -> String {
    let o = &summary.outcome;
    let mut md = format!(
        "# Training run: {} ({})\n\n",
        config.method.name(),
        config_path.display()
    );
    let _ = writeln!(
        md,
        "Dataset `{}` ({} training, {} validation scenes, split by {}), vocabulary of {}, model `{}`, \
         seed {}, batch {}, {} steps, Adam lr {}.\n",
        summary.dataset,
        o.train_scenes,
        o.validation_scenes,
        format!("{:?}", config.validation.by).to_lowercase(),
        summary.vocabulary_len,
        summary.model,
        config.schedule.seed,
        config.schedule.batch_size,
        o.total_steps,
        config.optimizer.lr
    );
    // The trainer always counts the census; only summaries older than it lack one.
    if let Some(c) = &o.signal {
        let _ = writeln!(
            md,
            "Training signal: of {} training scenes, {} ({:.1} %) have the same reward for every entry and \
             {} ({:.1} %) EP 1 for every entry{}.\n",
            c.scenes,
            c.constant_reward,
            100.0 * c.share(c.constant_reward),
            c.ep_all_one,
            100.0 * c.share(c.ep_all_one),
            if config.data.informative_only {
                "; `informative_only`: the constant-reward ones were left out"
            } else {
                ""
            }
        );
    }
    if o.first_step > o.total_steps {
        let _ = writeln!(
            md,
            "This invocation: nothing left to run (the run had reached step {}); the summaries were rewritten.\n",
            o.total_steps
        );
    } else {
        let _ = writeln!(
            md,
            "This invocation: steps {}..={} in {:.1} s, {:.1} samples/s; the loader alone renders {:.0} samples/s.\n",
            o.first_step, o.total_steps, o.seconds, o.samples_per_s, o.loader_samples_per_s
        );
    }
    if let Some((step, val)) = o.best {
        let chosen_on = match &config.validation.split {
            Some(split) => format!(
                "the `select` part of `{}`, never the `test` part",
                split.display()
            ),
            None => "the `[validation]` scenes of the config".to_string(),
        };
        let _ = writeln!(
            md,
            "Best `val_epdms` {val:.4} at step {step} (`best.safetensors`, chosen on {chosen_on}); \
             the final weights are the last checkpoint in `checkpoints/`.\n"
        );
    }
    if let Some(fit) = o.fit {
        let last = summary
            .last_validation
            .as_ref()
            .map_or_else(|| "-".to_string(), |v| format!("{:.4}", v.val_epdms));
        let _ = writeln!(
            md,
            "Fit check: the final weights (step {}) score EPDMS {:.4} on {} training scenes (spread over \
             the training split) and {last} on the validation scenes: a large gap is over-fitting, two \
             low scores under-fitting.\n",
            fit.step, fit.epdms, fit.scenes
        );
    }
    if !summary.baselines.is_empty() {
        md.push_str("Rule-based planners on the same validation scenes:");
        for b in &summary.baselines {
            let _ = write!(md, " {} {:.4} ({} scenes);", b.planner, b.epdms, b.scenes);
        }
        md.pop();
        md.push_str(".\n\n");
    }
    md.push_str(
        "| step | epoch | val_epdms | scenes | NC | DAC | DDC | TLC | EP | TTC | LK | HC | EC |\n",
    );
    md.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for row in &o.rows {
        if let LogRow::Validation(v) = row {
            let _ = write!(
                md,
                "| {} | {:.2} | {:.4} | {} |",
                v.step, v.epoch, v.val_epdms, v.val_scenes
            );
            for key in ["nc", "dac", "ddc", "tlc", "ep", "ttc", "lk", "hc", "ec"] {
                match v.sub_scores.get(&format!("val_{key}")) {
                    Some(x) => {
                        let _ = write!(md, " {x:.3} |");
                    }
                    None => md.push_str(" - |"),
                }
            }
            md.push('\n');
        }
    }
    md.push_str("\n| step | loss | policy | heads | reward_chosen | grad_norm | samples/s |\n");
    md.push_str("|---|---|---|---|---|---|---|\n");
    for row in &o.rows {
        if let LogRow::Train(t) = row {
            let _ = writeln!(
                md,
                "| {} | {:.4} | {:.4} | {:.4} | {:.3} | {:.3} | {:.1} |",
                t.step,
                t.loss,
                t.policy_loss,
                t.head_loss,
                t.reward_chosen,
                t.grad_norm,
                t.samples_per_s
            );
        }
    }
    md.push_str("\n![curves](curves.png)\n");
    md
}
