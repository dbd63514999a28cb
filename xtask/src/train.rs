//! `cargo xtask train --config <toml> --out <dir> [--resume]`: trains the scorer with one of the
//! methods of `ztrs-epo` (the loop, checkpoints and log are `ztrs_epo::train`'s; module doc there).
//!
//! Here: the config file, the inputs it names (opened and handed over; with `prepare = "fixtures"` the
//! missing ones are first built from data-fixtures/ as `cargo xtask pipeline` builds them), the camera
//! at the model's input size as the frame source, a progress bar, and at the end `summary.json`,
//! `summary.md` and `curves.png` (loss, reward of the chosen entry, validation EPDMS) in the run folder.

use crate::import::import;
use crate::planner::{load_config, plan_dataset};
use crate::rewards::{PrecomputeSettings, write_table};
use crate::util::write_json;
use crate::vocab::{BuildSettings, build_vocabulary};
use anyhow::{Context, Result};
use indicatif::ProgressBar;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use ztrs_epo::config::{DataConfig, Prepare};
use ztrs_epo::step::StepReport;
use ztrs_epo::train::{LogRow, Outcome};
use ztrs_epo::{Observer, TrainConfig};
use ztrs_model::ModelConfig;
use ztrs_rewards::{RewardTable, Verify};
use ztrs_scene::Dataset;
use ztrs_vocab::Vocabulary;

#[derive(clap::Args)]
pub(crate) struct Args {
    /// The training config (xtask/configs/train/*.toml).
    #[arg(long)]
    config: PathBuf,
    /// The run folder (log.jsonl, checkpoints/, best.safetensors, summary.md, curves.png).
    #[arg(long)]
    out: PathBuf,
    /// Continue the run in --out from its last checkpoint.
    #[arg(long)]
    resume: bool,
    /// Worker threads (rayon and candle; default: one per core). The weights do not depend on it; two
    /// runs side by side with `--threads 1` each train 1.7x as many samples per second on 2 cores as
    /// one run with both (docs/training.md).
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
    pub(crate) threads: Option<u16>,
}

/// The vocabulary size of the fixture vocabulary (`prepare = "fixtures"` and `cargo xtask pipeline`).
pub(crate) const FIXTURE_VOCAB_K: usize = 256;

/// Builds what `prepare = "fixtures"` names and is missing: the dataset (import of data-fixtures/ and
/// PDM-Closed reference plans), the vocabulary (k-means, k = [`FIXTURE_VOCAB_K`]) and the reward table.
fn prepare_fixtures(data: &DataConfig) -> Result<()> {
    if data.dataset.exists() && data.vocabulary.exists() && data.rewards.exists() {
        return Ok(());
    }
    println!(
        "preparing the fixture inputs from data-fixtures/ (missing ones only): {}, {}, {}",
        data.dataset.display(),
        data.vocabulary.display(),
        data.rewards.display()
    );
    for path in [&data.dataset, &data.vocabulary, &data.rewards] {
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("{}: cannot create folder", parent.display()))?;
        }
    }
    let dataset = if data.dataset.exists() {
        Dataset::load(&data.dataset)?
    } else {
        let config = ztrs_import::commonroad::CommonRoadConfig::from_toml_file(Path::new(
            crate::pipeline::IMPORT_CONFIG,
        ))?;
        let (mut dataset, _) = import(
            &[PathBuf::from(crate::pipeline::FIXTURE_COMMONROAD)],
            &[PathBuf::from(crate::pipeline::FIXTURE_CONFORMANCE)],
            &config,
            false,
        )?;
        let _ = plan_dataset(&mut dataset, &load_config(&data.planner)?, false)?;
        dataset.save(&data.dataset)?;
        dataset
    };
    let vocabulary = if data.vocabulary.exists() {
        Vocabulary::load_npy(&data.vocabulary)?
    } else {
        let settings = BuildSettings {
            k: FIXTURE_VOCAB_K,
            ..BuildSettings::DEFAULT
        };
        build_vocabulary(&dataset, &data.dataset, &settings, &data.vocabulary)?
    };
    if !data.rewards.exists() {
        write_table(
            &dataset,
            &vocabulary,
            &PrecomputeSettings::default().options()?,
            &data.rewards,
        )?;
    }
    Ok(())
}

/// A progress bar over the steps.
struct Progress {
    bar: ProgressBar,
    last_val: Option<f64>,
    /// Samples trained by this invocation and when it started.
    samples: usize,
    started: std::time::Instant,
}

impl Observer for Progress {
    fn start(&mut self, first: usize, total: usize) {
        self.bar.set_length(total as u64);
        self.bar.set_position(first.saturating_sub(1) as u64);
        self.bar.reset_eta();
    }

    fn step(&mut self, step: usize, report: &StepReport) {
        self.bar.set_position(step as u64);
        self.samples += report.chosen.len();
        let rate = self.samples as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
        let val = self
            .last_val
            .map_or_else(String::new, |v| format!("  val_epdms {v:.4}"));
        self.bar.set_message(format!(
            "loss {:.4}  reward_chosen {:.3}  {rate:.1} samples/s{val}",
            report.loss, report.reward_chosen
        ));
    }

    fn row(&mut self, row: &LogRow) {
        if let LogRow::Validation(v) = row {
            self.last_val = Some(v.val_epdms);
            self.bar.println(format!(
                "step {:>6}: val_epdms {:.4} on {} scenes",
                v.step, v.val_epdms, v.val_scenes
            ));
        }
    }

    fn validating(&mut self, step: usize, scenes: usize) {
        self.bar
            .set_message(format!("validating step {step} on {scenes} scenes"));
    }

    fn checkpoint(&mut self, path: &Path) {
        self.bar.println(format!("checkpoint {}", path.display()));
    }
}

#[derive(Serialize)]
struct Summary<'a> {
    config: String,
    method: &'a ztrs_epo::Method,
    model: String,
    vocabulary_len: usize,
    dataset: String,
    outcome: &'a Outcome,
    last_validation: Option<&'a ztrs_epo::train::ValidationRow>,
    /// The rule-based planners on the same validation scenes, for scale.
    baselines: Vec<Baseline>,
}

#[derive(Serialize)]
struct Baseline {
    planner: String,
    scenes: usize,
    epdms: f64,
}

/// PDM-Closed, the recorded human and constant velocity on the run's validation scenes (the human
/// only where a recorded future exists).
fn baselines(
    dataset: &Dataset,
    config: &TrainConfig,
    reference: &ztrs_planner::PdmClosedConfig,
    dataset_name: &str,
) -> Result<Vec<Baseline>> {
    let split = ztrs_epo::data::split(dataset, &config.validation);
    let entries: Vec<_> = split
        .validation
        .iter()
        .map(|&i| &dataset.entries()[i])
        .collect();
    let options = ztrs_eval::EvalOptions {
        reference_config: reference,
        group: None,
        traffic: ztrs_eval::Traffic::LogReplay,
    };
    let mut out = Vec::new();
    for name in ztrs_eval::PLANNER_NAMES {
        let planner = ztrs_eval::planner_by_name(name, reference)?;
        let report = ztrs_eval::evaluate_entries(
            planner.as_ref(),
            &entries,
            dataset_name,
            &options,
            &|| {},
        )?
        .report;
        out.push(Baseline {
            planner: name.to_string(),
            scenes: report.scenes,
            epdms: report.epdms,
        });
    }
    Ok(out)
}

pub(crate) fn run(args: Args) -> Result<()> {
    let config = TrainConfig::from_toml_file(&args.config)?;
    let outcome = train_with(&args.config, &config, &args.out, args.resume)?;
    if let Some((step, val)) = outcome.best {
        println!("best val_epdms {val:.4} at step {step}");
    }
    println!(
        "wrote {0}/log.jsonl, {0}/summary.md, {0}/curves.png",
        args.out.display()
    );
    Ok(())
}

/// Trains under `config` into `out` and writes the summaries (module doc).
pub(crate) fn train_with(
    config_path: &Path,
    config: &TrainConfig,
    out: &Path,
    resume: bool,
) -> Result<Outcome> {
    let data = &config.data;
    if data.prepare == Some(Prepare::Fixtures) {
        prepare_fixtures(data)?;
    }
    let dataset = Dataset::load(&data.dataset)?;
    let vocabulary = Vocabulary::load_npy(&data.vocabulary)?;
    let table = RewardTable::open(&data.rewards, Verify::Full)?;
    let mut model = ModelConfig::from_toml_file(&data.model)?;
    if model.vocab_size != vocabulary.len() {
        println!(
            "model {}: vocab_size {} -> {} (the vocabulary's length)",
            data.model.display(),
            model.vocab_size,
            vocabulary.len()
        );
        model.vocab_size = vocabulary.len();
    }
    let reference = load_config(&data.planner)?;
    let frames = crate::sensor::SensorFrames::for_model(&data.sensor, &model)?;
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
    println!(
        "train {} ({}): {} scenes, N = {}, {} -> {}",
        config.method.name(),
        config_path.display(),
        dataset.len(),
        vocabulary.len(),
        data.dataset.display(),
        out.display()
    );
    let mut progress = Progress {
        bar: crate::util::progress(0, "train"),
        last_val: None,
        samples: 0,
        started: std::time::Instant::now(),
    };
    let result = ztrs_epo::train(config_path, config, &inputs, out, resume, &mut progress);
    progress.bar.finish_and_clear();
    let outcome = result?;
    println!(
        "{} steps ({} this run) in {:.1} s: {:.1} samples/s (the loader alone renders {:.0} samples/s); {} training and {} validation scenes",
        outcome.total_steps,
        outcome.total_steps + 1 - outcome.first_step.min(outcome.total_steps + 1),
        outcome.seconds,
        outcome.samples_per_s,
        outcome.loader_samples_per_s,
        outcome.train_scenes,
        outcome.validation_scenes
    );
    let last_validation = outcome.rows.iter().rev().find_map(|r| match r {
        LogRow::Validation(v) => Some(v),
        LogRow::Train(_) => None,
    });
    let summary = Summary {
        config: config_path.display().to_string(),
        method: &config.method,
        model: data.model.display().to_string(),
        vocabulary_len: vocabulary.len(),
        dataset: dataset_name.clone(),
        outcome: &outcome,
        last_validation,
        baselines: baselines(&dataset, config, &reference, &dataset_name)?,
    };
    write_json(&out.join("summary.json"), &summary)?;
    ztrs_scene::write_atomically(
        &out.join("summary.md"),
        markdown(config_path, config, &summary).as_bytes(),
    )?;
    let pixmap = ztrs_viz::render_panels(&panels(&outcome.rows), 960, 300)?;
    ztrs_viz::save_png(&pixmap, &out.join("curves.png"))?;
    Ok(outcome)
}

/// The curves of a log: loss (and its parts), the chosen entry's reward, validation EPDMS.
fn panels(rows: &[LogRow]) -> Vec<ztrs_viz::Panel> {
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

fn markdown(config_path: &Path, config: &TrainConfig, summary: &Summary<'_>) -> String {
    let o = summary.outcome;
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
    let c = &o.signal;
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
        let _ = writeln!(
            md,
            "Best `val_epdms` {val:.4} at step {step} (`best.safetensors`).\n"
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
