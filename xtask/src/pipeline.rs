//! `cargo xtask pipeline`: the main job on the embedded default data (data-fixtures/), from the
//! recordings to one report a newcomer can read:
//!
//! import -> reference plans (PDM-Closed) -> vocabulary (k-means, and its quality next to the reference
//! vocabulary) -> reward table -> training (EPO and IL on `xtask/configs/train/tiny.toml`) -> open-loop
//! evaluation -> long-tail scenes in two stages -> closed-loop episodes -> pictures -> the report
//! (`<out>/report.md`, made by `compare-planners --spec <out>/report.toml`).
//!
//! Every stage is a list of ordinary `cargo xtask` command lines, run in this process
//! ([`crate::run_command`]) and printed before they run, so that the report shows exactly what ran and
//! each stage can be rerun by hand. The planners evaluated are PDM-Closed, constant velocity, the
//! recorded human, the two checkpoints trained here and the two shipped models of
//! `data-fixtures/models/` (and in open loop the vocabulary's oracle and random entry, the bounds of any
//! scorer over it). A failing stage names itself, the report says which stages ran, and the job exits
//! non-zero. `<out>/summary.json` has the stages (commands, seconds, status) and the headline figures.

use crate::results::read_json;
use crate::util::write_json;
use anyhow::{Context, Result};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_eval::{Column, Report};

/// The embedded CommonRoad recordings.
pub(crate) const FIXTURE_COMMONROAD: &str = "data-fixtures/commonroad";
/// The embedded conformance cases.
pub(crate) const FIXTURE_CONFORMANCE: &str = "data-fixtures/conformance";
/// The import settings.
pub(crate) const IMPORT_CONFIG: &str = "xtask/configs/import.toml";

/// The shipped models: (report key, label, checkpoint).
const SHIPPED: [(&str, &str, &str); 2] = [
    (
        "epo-shipped",
        "EPO λ 0.2 (shipped)",
        "data-fixtures/models/ztrs-cpu-epo.safetensors",
    ),
    (
        "il-shipped",
        "IL (shipped)",
        "data-fixtures/models/ztrs-cpu-il.safetensors",
    ),
];

/// The stages, in order (the report lists those that did not run as well).
const STAGES: [&str; 10] = [
    "import",
    "reference plans",
    "vocabulary",
    "reward table",
    "training",
    "open-loop evaluation",
    "long-tail evaluation",
    "closed-loop evaluation",
    "pictures",
    "report",
];

#[derive(clap::Args)]
pub(crate) struct Args {
    /// Output folder.
    #[arg(long, default_value = "out/pipeline")]
    out: PathBuf,
    /// CommonRoad input (files or folders).
    #[arg(long, num_args = 1.., default_value = FIXTURE_COMMONROAD)]
    commonroad: Vec<PathBuf>,
    /// Conformance cases.
    #[arg(long, num_args = 1.., default_value = FIXTURE_CONFORMANCE)]
    conformance: Vec<PathBuf>,
    /// Import settings.
    #[arg(long, default_value = IMPORT_CONFIG)]
    config: PathBuf,
    /// PDM-Closed settings.
    #[arg(long, default_value = "xtask/configs/pdm-closed.toml")]
    planner_config: PathBuf,
    /// Vocabulary size of the k-means stage (the fixtures are small: the default is a toy size).
    #[arg(long, default_value_t = crate::train::FIXTURE_VOCAB_K)]
    vocab_k: usize,
    /// The training config of the training stage (EPO as written, then the same with `il`).
    #[arg(long, default_value = "xtask/configs/train/tiny.toml")]
    train_config: PathBuf,
    /// The reference vocabulary the k-means one is compared with.
    #[arg(long, default_value = "data-fixtures/vocab/navsim_8192.npy")]
    reference_vocab: PathBuf,
    /// Closed-loop episodes per planner.
    #[arg(long, default_value_t = 12, value_parser = clap::value_parser!(u16).range(1..=1000))]
    episodes: u16,
}

#[derive(Serialize, Clone)]
struct StageRecord {
    stage: &'static str,
    /// `done`, `failed` or `not run`.
    status: &'static str,
    seconds: f64,
    commands: Vec<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
}

/// One planner of the evaluation tables.
struct Planner {
    key: &'static str,
    label: String,
    /// The `eval-planner` / `closed-loop` arguments naming it (`model --checkpoint x`, ...).
    args: Vec<String>,
    /// Trained here: its run folder.
    run: Option<PathBuf>,
    /// Also in the long-tail and closed-loop tables (the oracle and random entry are open-loop only).
    everywhere: bool,
}

impl Planner {
    /// `<command> <the planner's arguments> <rest>`, as words.
    fn line(&self, command: &str, rest: &str) -> Vec<String> {
        let mut line = vec![command.to_string()];
        line.extend(self.args.iter().cloned());
        line.extend(words(rest));
        line
    }
}

fn words(text: &str) -> Vec<String> {
    text.split_whitespace().map(str::to_string).collect()
}

fn path(p: &Path) -> String {
    p.display().to_string()
}

/// The pipeline's files, all under `out`.
struct Files {
    out: PathBuf,
}

impl Files {
    fn at(&self, name: &str) -> PathBuf {
        self.out.join(name)
    }
    fn s(&self, name: &str) -> String {
        path(&self.at(name))
    }
    /// A link from `<out>/report.md` to a file of the repository (relative to the working folder).
    fn link_to_repo(&self, target: &str) -> String {
        let target = if self.out.is_absolute() {
            std::env::current_dir()
                .map(|d| d.join(target))
                .unwrap_or_else(|_| PathBuf::from(target))
        } else {
            PathBuf::from(target)
        };
        crate::results::relative(&target, &self.at("report.md"))
    }
    /// A link from `<out>/report.md` to a file under `out`.
    fn link(&self, target: &Path) -> String {
        crate::results::relative(target, &self.at("report.md"))
    }
}

/// Runs the stages one by one, recording what each ran and how long it took.
struct Runner {
    records: Vec<StageRecord>,
}

impl Runner {
    fn stage(&mut self, f: impl FnOnce(&mut Vec<String>) -> Result<()>) -> Result<()> {
        let index = self.records.len();
        let name = STAGES[index];
        println!("[{}/{}] {name}", index + 1, STAGES.len());
        let started = Instant::now();
        let mut commands = Vec::new();
        let result = f(&mut commands);
        let seconds = started.elapsed().as_secs_f64();
        let error = result
            .as_ref()
            .err()
            .map(|e| crate::util::error_chain(e).to_string());
        self.records.push(StageRecord {
            stage: name,
            status: if error.is_some() { "failed" } else { "done" },
            seconds,
            commands,
            error,
        });
        result.with_context(|| {
            format!(
                "pipeline stage {}/{} ({name}) failed after {seconds:.1} s",
                index + 1,
                STAGES.len()
            )
        })
    }

    /// Every stage, those that did not run marked so.
    fn all(&self) -> Vec<StageRecord> {
        let mut all = self.records.clone();
        for name in &STAGES[all.len()..] {
            all.push(StageRecord {
                stage: name,
                status: "not run",
                seconds: 0.0,
                commands: Vec::new(),
                error: None,
            });
        }
        all
    }
}

/// Prints and runs `cargo xtask <line>`, and records it in `commands`.
fn xtask(commands: &mut Vec<String>, args: Vec<String>) -> Result<()> {
    let line = format!("cargo xtask {}", args.join(" "));
    println!("$ {line}");
    commands.push(line);
    crate::run_command(&args)
}

#[derive(Serialize, Clone)]
struct Headline {
    planner: String,
    open_loop_epdms: Option<f64>,
    two_stage_epdms: Option<f64>,
    hd_score: Option<f64>,
}

#[derive(Serialize)]
struct PipelineSummary {
    out: String,
    report: Option<String>,
    ok: bool,
    seconds: f64,
    stages: Vec<StageRecord>,
    headline: Vec<Headline>,
}

pub(crate) fn run(args: Args) -> Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create folder", args.out.display()))?;
    let started = Instant::now();
    let files = Files {
        out: args.out.clone(),
    };
    let mut runner = Runner {
        records: Vec::new(),
    };
    let result = stages(&args, &files, &mut runner);
    let seconds = started.elapsed().as_secs_f64();
    let stages = runner.all();
    let summary = PipelineSummary {
        out: path(&args.out),
        report: result.is_ok().then(|| files.s("report.md")),
        ok: result.is_ok(),
        seconds,
        headline: result.as_ref().map_or_else(|_| Vec::new(), |h| h.clone()),
        stages,
    };
    write_json(&files.at("summary.json"), &summary)?;
    match result {
        Ok(_) => {
            println!(
                "pipeline done in {seconds:.0} s: {} (and {})",
                files.s("report.md"),
                files.s("summary.json")
            );
            Ok(())
        }
        Err(error) => {
            // The report of a failed run: which stages ran, and the error.
            let md = failed_report(&summary.stages, &error);
            ztrs_scene::write_atomically(&files.at("report.md"), md.as_bytes())?;
            eprintln!(
                "the pipeline stopped; {} says which stages ran",
                files.s("report.md")
            );
            Err(error)
        }
    }
}

/// Runs every stage; the headline figures of the evaluations.
fn stages(args: &Args, files: &Files, runner: &mut Runner) -> Result<Vec<Headline>> {
    let mut planners = Vec::new();
    let dataset = files.s("dataset.ztrs");
    let vocab = files.s("vocab.npy");
    let table = files.s("rewards.rwd");
    let planner_config = path(&args.planner_config);
    runner.stage(|c| {
        let mut line = vec!["import".to_string(), "--commonroad".into()];
        line.extend(args.commonroad.iter().map(|p| path(p)));
        line.push("--conformance".into());
        line.extend(args.conformance.iter().map(|p| path(p)));
        line.extend(words(&format!(
            "--out {dataset} --config {}",
            args.config.display()
        )));
        xtask(c, line)
    })?;
    runner.stage(|c| {
        xtask(
            c,
            words(&format!(
                "plan-reference --dataset {dataset} --out {dataset} --config {planner_config}"
            )),
        )
    })?;
    runner.stage(|c| {
        xtask(
            c,
            words(&format!(
                "build-vocab --dataset {dataset} --k {} --seed 0 --out {vocab}",
                args.vocab_k
            )),
        )?;
        xtask(
            c,
            words(&format!(
                "vocab-quality --dataset {dataset} --vocab {vocab} {} --json {}",
                args.reference_vocab.display(),
                files.s("vocab-quality.json")
            )),
        )
    })?;
    runner.stage(|c| {
        xtask(
            c,
            words(&format!(
                "precompute-rewards --dataset {dataset} --vocab {vocab} --out {table}"
            )),
        )
    })?;
    // Training: the tiny config on this run's files, once as written (EPO) and once as imitation.
    let train_configs = [
        ("epo", "EPO (tiny, trained here)"),
        ("il", "IL (tiny, trained here)"),
    ];
    runner.stage(|c| {
        let base = std::fs::canonicalize(&args.train_config)
            .with_context(|| format!("{}: cannot read", args.train_config.display()))?;
        let base_config = ztrs_epo::TrainConfig::from_toml_file(&args.train_config)?;
        for (method, _) in train_configs {
            let config_path = files.at(&format!("train-{method}.toml"));
            let method_table = if method == "il" {
                "[method]\nname = \"il\"\n".to_string()
            } else {
                String::new()
            };
            let text = format!(
                "# Written by `cargo xtask pipeline`: {} on this run's dataset, vocabulary and table{}.\n\
                 base = {:?}\n\n[data]\ndataset = {dataset:?}\nvocabulary = {vocab:?}\nrewards = {table:?}\n\n{method_table}",
                args.train_config.display(),
                if method == "il" {
                    ", trained by imitation of the recorded human"
                } else {
                    ""
                },
                path(&base),
            );
            ztrs_scene::write_atomically(&config_path, text.as_bytes())?;
            // The written config must be what it says: the base's settings on these files.
            let written = ztrs_epo::TrainConfig::from_toml_file(&config_path)?;
            anyhow::ensure!(
                written.schedule == base_config.schedule,
                "{}: its schedule differs from {}",
                config_path.display(),
                args.train_config.display()
            );
            let folder = files.at(&format!("checkpoints/{method}"));
            if folder.exists() {
                std::fs::remove_dir_all(&folder)
                    .with_context(|| format!("{}: cannot clear the old run", folder.display()))?;
            }
            xtask(
                c,
                words(&format!(
                    "train --config {} --out {}",
                    config_path.display(),
                    folder.display()
                )),
            )?;
        }
        Ok(())
    })?;
    planners.extend(
        [
            ("pdm-closed", "PDM-Closed", "pdm-closed"),
            (
                "constant-velocity",
                "constant velocity",
                "constant-velocity",
            ),
            ("human", "human (recorded)", "human"),
        ]
        .map(|(key, label, args)| Planner {
            key,
            label: label.to_string(),
            args: words(args),
            run: None,
            everywhere: true,
        }),
    );
    for (method, label) in train_configs {
        let folder = files.at(&format!("checkpoints/{method}"));
        planners.push(Planner {
            key: if method == "epo" {
                "epo-tiny"
            } else {
                "il-tiny"
            },
            label: label.to_string(),
            args: words(&format!(
                "model --checkpoint {}",
                folder.join("best.safetensors").display()
            )),
            run: Some(folder),
            everywhere: true,
        });
    }
    for (key, label, checkpoint) in SHIPPED {
        planners.push(Planner {
            key,
            label: label.to_string(),
            args: words(&format!("model --checkpoint {checkpoint}")),
            run: None,
            everywhere: true,
        });
    }
    planners.push(Planner {
        key: "oracle",
        label: "oracle (best vocabulary entry)".into(),
        args: words(&format!("oracle --table {table} --vocab {vocab}")),
        run: None,
        everywhere: false,
    });
    planners.push(Planner {
        key: "random-entry",
        label: "random vocabulary entry".into(),
        args: words(&format!("random-entry --vocab {vocab} --seed 0")),
        run: None,
        everywhere: false,
    });
    let validation_of = files.s("train-epo.toml");
    runner.stage(|c| {
        for p in planners.iter() {
            let rest = format!(
                "--dataset {dataset} --validation-of {validation_of} --config {planner_config} --json {}",
                files.s(&format!("open-loop/{}.json", p.key))
            );
            xtask(c, p.line("eval-planner", &rest))?;
        }
        Ok(())
    })?;
    let longtail = files.s("longtail.ztrs");
    runner.stage(|c| {
        xtask(
            c,
            words(&format!(
                "make-longtail --dataset {dataset} --out {longtail} --seed 0 --planner {planner_config}"
            )),
        )?;
        for p in planners.iter().filter(|p| p.everywhere) {
            let rest = format!(
                "--dataset {longtail} --two-stage --agents idm --config {planner_config} --json {}",
                files.s(&format!("long-tail/{}.json", p.key))
            );
            xtask(c, p.line("eval-planner", &rest))?;
        }
        Ok(())
    })?;
    let strip_dir = files.at("closed-loop/pictures");
    runner.stage(|c| {
        if strip_dir.exists() {
            std::fs::remove_dir_all(&strip_dir)
                .with_context(|| format!("{}: cannot clear", strip_dir.display()))?;
        }
        for p in planners.iter().filter(|p| p.everywhere) {
            let mut rest = format!(
                "--dataset {dataset} --episodes {} --agents idm --config {planner_config} --json {}",
                args.episodes,
                files.s(&format!("closed-loop/{}.json", p.key))
            );
            if p.key == "epo-shipped" {
                let _ = write!(rest, " --picture first --pictures {}", strip_dir.display());
            }
            xtask(c, p.line("closed-loop", &rest))?;
        }
        Ok(())
    })?;
    let mut plan_pictures = Vec::new();
    let mut scene_pictures = Vec::new();
    runner.stage(|c| {
        // One bird's-eye view per data group: the first scene of each.
        let loaded = ztrs_scene::Dataset::load(Path::new(&dataset))?;
        let mut groups: Vec<(String, String)> = Vec::new();
        for scene in loaded.scenes() {
            if !groups.iter().any(|(g, _)| *g == scene.source.group) {
                groups.push((scene.source.group.clone(), scene.id.clone()));
            }
        }
        for (group, id) in groups {
            let out = files.at(&format!("pictures/scene-{group}.png"));
            let mut line = words(&format!("show-scene --dataset {dataset} --id"));
            line.push(id.clone());
            line.extend(words(&format!("--out {}", out.display())));
            if group == "conformance" {
                line.push("--fit".into());
            }
            xtask(c, line)?;
            scene_pictures.push((group, id, out));
        }
        // What the EPO models think of their best and worst held-out scenes.
        for (key, checkpoint, with_table) in [
            (
                "epo-tiny",
                path(&files.at("checkpoints/epo/best.safetensors")),
                true,
            ),
            ("epo-shipped", SHIPPED[0].2.to_string(), false),
        ] {
            let scores = crate::results::scene_scores(&files.at(&format!("open-loop/{key}.json")))?;
            // Real scenes when there are any: a conformance case is a synthetic test of the metric.
            let real: Vec<(String, f64)> = scores
                .iter()
                .filter(|(id, _)| {
                    loaded
                        .position(id)
                        .is_some_and(|i| loaded.entries()[i].scene.source.group != "conformance")
                })
                .cloned()
                .collect();
            let scores = if real.is_empty() { scores } else { real };
            let (best, worst) = best_and_worst(&scores)
                .with_context(|| format!("open-loop/{key}.csv: no scene to draw"))?;
            for (which, (id, epdms)) in [("best", best), ("worst", worst)] {
                let out = files.at(&format!("pictures/plan-{key}-{which}.png"));
                let mut line = words(&format!(
                    "show-plan --checkpoint {checkpoint} --dataset {dataset} --id"
                ));
                line.push(id.clone());
                line.extend(words(&format!("--out {}", out.display())));
                if with_table {
                    line.extend(words(&format!("--table {table}")));
                }
                xtask(c, line)?;
                plan_pictures.push((key, which, id, epdms, out));
            }
        }
        Ok(())
    })?;
    let mut headlines = Vec::new();
    runner.stage(|c| {
        let spec = files.at("report.toml");
        let prose = Prose::read(files, &planners)?;
        headlines = headline(&prose, &planners);
        write_spec(files, &planners, &prose, &spec)?;
        let intro = intro(args, files, &prose, &scene_pictures)?;
        ztrs_scene::write_atomically(&files.at("report-intro.md"), intro.as_bytes())?;
        let notes = notes(files, &plan_pictures);
        ztrs_scene::write_atomically(&files.at("report-notes.md"), notes.as_bytes())?;
        xtask(
            c,
            words(&format!(
                "compare-planners --spec {} --out {}",
                spec.display(),
                files.s("report.md")
            )),
        )
    })?;
    // The stage table goes in last: it holds every stage's time, the report's own included. It goes
    // into the intro too, so that the spec makes this same report again.
    let stages_md = stages_markdown(&runner.all());
    for name in ["report-intro.md", "report.md"] {
        let path = files.at(name);
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        ztrs_scene::write_atomically(
            &path,
            text.replacen(STAGES_MARKER, &stages_md, 1).as_bytes(),
        )?;
    }
    Ok(headlines)
}

/// Where the stage table goes in the generated intro (filled once every stage has run).
const STAGES_MARKER: &str = "<!-- stages -->";

/// The scene with the highest EPDMS and the one with the lowest (the first in file order on ties).
fn best_and_worst(scores: &[(String, f64)]) -> Option<((String, f64), (String, f64))> {
    let mut best = scores.first()?;
    let mut worst = best;
    for s in scores {
        if s.1 > best.1 {
            best = s;
        }
        if s.1 < worst.1 {
            worst = s;
        }
    }
    Some((best.clone(), worst.clone()))
}

/// The reports the evaluation stages wrote, read back for the report's paragraphs.
struct Prose {
    open: Vec<(String, Report)>,
    longtail: Vec<(String, Option<ztrs_eval::TwoStageReport>)>,
    closed: Vec<(String, ztrs_closedloop::ClosedLoopReport)>,
    runs: Vec<RunFigures>,
    train: ztrs_epo::TrainConfig,
    made: serde_json::Value,
    links: Links,
}

/// Links from the report to the docs its paragraphs point to.
struct Links {
    results: String,
    longtail: String,
    closed_loop: String,
    training: String,
}

/// A training run's validation EPDMS at its first and last validation, and its best step.
struct RunFigures {
    key: String,
    first: Option<f64>,
    last: Option<f64>,
    best: Option<usize>,
}

impl Prose {
    fn read(files: &Files, planners: &[Planner]) -> Result<Prose> {
        let mut prose = Prose {
            open: Vec::new(),
            longtail: Vec::new(),
            closed: Vec::new(),
            runs: Vec::new(),
            train: ztrs_epo::TrainConfig::from_toml_file(&files.at("train-epo.toml"))?,
            made: read_json(
                &files.at("longtail.summary.json"),
                "a make-longtail summary",
            )?,
            links: Links {
                results: files.link_to_repo("docs/results.md"),
                longtail: files.link_to_repo("docs/results-longtail.md"),
                closed_loop: files.link_to_repo("docs/closed-loop.md"),
                training: files.link_to_repo("docs/training.md"),
            },
        };
        for p in planners {
            let json = |dir: &str| files.at(&format!("{dir}/{}.json", p.key));
            prose.open.push((
                p.key.to_string(),
                read_json(&json("open-loop"), "an eval-planner report")?,
            ));
            if p.everywhere {
                let two: crate::results::TwoStagePart =
                    read_json(&json("long-tail"), "an eval-planner report")?;
                prose.longtail.push((p.key.to_string(), two.two_stage));
                prose.closed.push((
                    p.key.to_string(),
                    read_json(&json("closed-loop"), "a closed-loop report")?,
                ));
            }
            if let Some(run) = &p.run {
                let rows = ztrs_epo::train::read_log(&run.join("log.jsonl"))?;
                let val: Vec<f64> = rows
                    .iter()
                    .filter_map(|r| match r {
                        ztrs_epo::LogRow::Validation(v) => Some(v.val_epdms),
                        ztrs_epo::LogRow::Train(_) => None,
                    })
                    .collect();
                let summary: serde_json::Value =
                    read_json(&run.join("summary.json"), "a training summary")?;
                let best = summary["outcome"]["best"][0].as_u64().map(|s| s as usize);
                prose.runs.push(RunFigures {
                    key: p.key.to_string(),
                    first: val.first().copied(),
                    last: val.last().copied(),
                    best,
                });
            }
        }
        Ok(prose)
    }

    fn open(&self, key: &str) -> Option<&Report> {
        self.open.iter().find(|(k, _)| k == key).map(|(_, r)| r)
    }

    fn epdms(&self, key: &str) -> String {
        self.open(key).map_or("-".into(), |r| f3(r.epdms))
    }

    fn two_stage(&self, key: &str) -> Option<&ztrs_eval::TwoStageReport> {
        self.longtail
            .iter()
            .find(|(k, _)| k == key)
            .and_then(|(_, r)| r.as_ref())
    }

    fn hd(&self, key: &str) -> Option<&ztrs_closedloop::ClosedLoopSummary> {
        self.closed
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, r)| &r.overall)
    }

    /// The open-loop paragraph.
    fn open_loop(&self, planners: &[Planner]) -> String {
        let Some(pdm) = self.open("pdm-closed") else {
            return String::new();
        };
        let groups = pdm
            .groups
            .iter()
            .map(|(g, s)| format!("{} {g}", s.scenes))
            .collect::<Vec<_>>()
            .join(", ");
        let gap = |key: &str| -> String {
            match (
                self.open(key),
                self.open("oracle"),
                self.open("random-entry"),
            ) {
                (Some(m), Some(o), Some(r)) if o.epdms > r.epdms => {
                    format!("{:.0} %", 100.0 * (m.epdms - r.epdms) / (o.epdms - r.epdms))
                }
                _ => "-".into(),
            }
        };
        let weakest = |key: &str| -> String {
            let Some(r) = self.open(key) else {
                return "-".into();
            };
            let s = r.overall();
            Column::ALL
                .iter()
                // EC only exists where a scene has a previous frame: left out here.
                .filter(|c| matches!(c, Column::Sub(s) if *s != ztrs_epdms::SubScore::Ec))
                .filter_map(|c| s.mean(*c).map(|v| (c.key(), v)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map_or("-".into(), |(k, v)| {
                    format!("{} ({})", k.to_uppercase(), f3(v))
                })
        };
        let label = |key: &str| {
            planners
                .iter()
                .find(|p| p.key == key)
                .map_or(key.to_string(), |p| p.label.clone())
        };
        let human_scenes = self.open("human").map_or(0, |r| r.scenes);
        let human_note = if human_scenes < pdm.scenes {
            format!(
                " (on {human_scenes} scenes: the conformance cases have no recorded future to replay)"
            )
        } else {
            String::new()
        };
        let steps = self.train.schedule.steps.unwrap_or(0);
        format!(
            "**What it shows.** Each planner makes one 4 s plan per scene; EPDMS scores it against the \
             recorded traffic, which replays as recorded. EPDMS multiplies the hard rules (NC: no \
             collision, DAC: drivable area, DDC: driving direction, TLC: traffic lights) with a weighted \
             mean of the soft ones (EP: progress against PDM-Closed's, TTC: time to collision, LK: lane \
             keeping, HC and EC: comfort, EC only where the scene has a previous frame); 1 is best in \
             every column. These are the {n} scenes that the two training runs held out ({groups}), \
             scene by scene, so they come from the same recordings as the training scenes; the \
             conformance scenes are synthetic test cases of the metric, the others are cut from real \
             recordings.\n\n**What it says.** The rule-based PDM-Closed scores {pdm}, the \
             recorded human {human}{human_note} and constant velocity {cv}. The vocabulary bounds any \
             scorer that picks one of its entries: its best entry per scene (the oracle) scores \
             {oracle}, a random entry {random}. The tiny networks trained here for {steps} steps reach \
             {epo} ({epo_label}, from rewards alone) and {il} ({il_label}, by imitation of the human): \
             {epo_gap} and {il_gap} of the way from the random entry to the oracle. Their weakest \
             sub-scores are {epo_weak} and {il_weak} (PDM-Closed's: {pdm_weak}). The shipped models are \
             the `cpu` network trained for 3,000 steps on real SinD, NGSIM and SUMO recordings; all but \
             one fixture recording (US-101) were among their training data, so their rows check that \
             they load and plan here, while their held-out figures are in [docs/results.md]({results}).",
            n = pdm.scenes,
            pdm = f3(pdm.epdms),
            human = self.epdms("human"),
            cv = self.epdms("constant-velocity"),
            oracle = self.epdms("oracle"),
            random = self.epdms("random-entry"),
            epo = self.epdms("epo-tiny"),
            il = self.epdms("il-tiny"),
            epo_label = label("epo-tiny"),
            il_label = label("il-tiny"),
            epo_gap = gap("epo-tiny"),
            il_gap = gap("il-tiny"),
            epo_weak = weakest("epo-tiny"),
            il_weak = weakest("il-tiny"),
            pdm_weak = weakest("pdm-closed"),
            results = self.links.results,
        )
    }

    /// The long-tail paragraph.
    fn long_tail(&self, planners: &[Planner]) -> String {
        let kinds = self.made["made"]
            .as_object()
            .map(|m| {
                m.iter()
                    .map(|(k, v)| format!("{} {k}", v.as_u64().unwrap_or(0)))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default();
        let groups: u64 = self.made["made"]
            .as_object()
            .map(|m| m.values().filter_map(serde_json::Value::as_u64).sum())
            .unwrap_or(0);
        let two = |key: &str| {
            self.two_stage(key)
                .and_then(|t| t.overall.epdms)
                .map_or("-".into(), f3)
        };
        let stage1 = |key: &str| {
            self.two_stage(key)
                .map_or("-".into(), |t| f3(t.overall.stage1.epdms))
        };
        let learned = planners
            .iter()
            .filter(|p| p.args.first().is_some_and(|a| a == "model"))
            .filter_map(|p| {
                self.two_stage(p.key)
                    .and_then(|t| t.overall.epdms)
                    .map(|v| (p.label.as_str(), v))
            })
            .max_by(|a, b| a.1.total_cmp(&b.1));
        format!(
            "**What it shows.** A long-tail group is a recorded scene with one hazard inserted, where \
             the recording had none; {groups} groups were made from the {tried} fixture scenes \
             ({kinds}). As in NAVSIM's navhard, stage 1 scores the plan at the hazard and stage 2 about \
             a dozen follow-up scenes 4 s later from perturbed starts, each weighted by how close the \
             stage-1 plan ends to its start; the two-stage EPDMS combines the two. The other traffic \
             reacts (IDM).\n\n**What it says.** PDM-Closed scores {pdm} in two stages ({pdm1} in stage 1). The recorded human drives as if the hazard \
             were not there ({human1} in stage 1; it has no stage 2), constant velocity reaches {cv}. \
             No model was trained on a hazard; the best of them here is {learned}. So few groups make \
             these figures rough; [docs/results-longtail.md]({longtail}) has the same evaluation on 355 \
             groups from held-out recordings.",
            tried = self.made["tried"].as_u64().unwrap_or(0),
            pdm = two("pdm-closed"),
            pdm1 = stage1("pdm-closed"),
            human1 = stage1("human"),
            cv = two("constant-velocity"),
            learned = learned.map_or("-".into(), |(l, v)| format!("{l} with {}", f3(v))),
            longtail = self.links.longtail,
        )
    }

    /// The closed-loop paragraph.
    fn closed_loop(&self, planners: &[Planner]) -> String {
        // The episodes the reports have (every planner drives the same ones).
        let episodes = self.closed.first().map_or(0, |(_, r)| r.overall.episodes);
        let mut ranked: Vec<(&str, f64, f64)> = planners
            .iter()
            .filter_map(|p| {
                self.hd(p.key)
                    .map(|s| (p.label.as_str(), s.hd_score, s.collision_rate))
            })
            .collect();
        ranked.sort_by(|a, b| b.1.total_cmp(&a.1));
        let ranking = ranked
            .iter()
            .map(|(l, hd, c)| format!("{l} {} ({:.0} % at-fault collisions)", f3(*hd), 100.0 * c))
            .collect::<Vec<_>>()
            .join(", ");
        format!(
            "**What it shows.** Each planner drives the same {episodes} episodes of 15 s that start \
             in the fixture recordings. It plans every 0.5 s; the metric's LQR tracker and bicycle model \
             follow the plan, and the other traffic reacts to the ego (IDM). HUGSIM's HD-Score \
             ([docs/closed-loop.md]({doc})) is route completion times the mean score of the plans, \
             NC × DAC × (5 TTC + 2 C) / 7 each; an episode ends early at a collision or more than 5 m \
             off the drivable area, so one collision weighs more than a slow drive.\n\n**What it says.** From the highest HD-Score down: {ranking}. The recorded \
             human replays its recording, so the traffic that reacts to it can still run into it; with \
             {episodes} episodes, one collision moves a planner's HD-Score by several points.",
            doc = self.links.closed_loop,
        )
    }

    /// The training paragraph (under the curves).
    fn training(&self) -> String {
        let run = |key: &str| {
            self.runs
                .iter()
                .find(|r| r.key == key)
                .map_or("-".into(), |r| {
                    format!(
                        "from {} to {} (best at step {})",
                        r.first.map_or("-".into(), f3),
                        r.last.map_or("-".into(), f3),
                        r.best.map_or("-".into(), |s| s.to_string())
                    )
                })
        };
        let schedule = &self.train.schedule;
        format!(
            "**What it shows.** Both runs train the tiny network (`{model}`) for {steps} steps of {batch} \
             scenes, with the same seed, data and schedule; EPO learns from the reward table alone, IL \
             from the recorded human's trajectory.\n\n**What it says.** The EPDMS of the chosen \
             trajectory on the held-out scenes (top panel) went {epo} for EPO and {il} for IL. This shows the trainer \
             working end to end in seconds, not a trained planner: the shipped models took 3,000 steps \
             of a larger network ([docs/training.md]({doc})). Each run folder also has its own \
             `curves.png` (losses, reward of the chosen entry) and `log.jsonl`.",
            model = self.train.data.model.display(),
            steps = schedule.steps.unwrap_or(0),
            batch = schedule.batch_size,
            epo = run("epo-tiny"),
            il = run("il-tiny"),
            doc = self.links.training,
        )
    }
}

fn f3(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.3}")
    } else {
        "-".into()
    }
}

/// The compare-planners spec of the report.
fn write_spec(files: &Files, planners: &[Planner], prose: &Prose, spec_path: &Path) -> Result<()> {
    use crate::results::{ClosedLoopSpec, CurvesSpec, ReportSpec, Spec, TableSpec};
    let json = |dir: &str, p: &Planner| files.s(&format!("{dir}/{}.json", p.key));
    let everywhere: Vec<&Planner> = planners.iter().filter(|p| p.everywhere).collect();
    let strip = std::fs::read_dir(files.at("closed-loop/pictures"))
        .ok()
        .and_then(|d| {
            let mut pngs: Vec<PathBuf> = d
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "png"))
                .collect();
            pngs.sort();
            pngs.into_iter().next()
        });
    let mut closed_note = prose.closed_loop(planners);
    if let Some(strip) = &strip {
        let _ = write!(
            closed_note,
            "\n\n![The shipped EPO model driving its first closed-loop episode, one panel per second]({})\n\n\
             *The shipped EPO model in its first episode, one bird's-eye view per second from left to \
             right: the ego in magenta, the path it has driven in yellow, its plan at that moment in \
             green, the other agents in blue; the words under the strip say how the episode ended.*",
            files.link(strip)
        );
    }
    let spec = Spec {
        title: "ztrs pipeline report: from recordings to a trained planner, on data-fixtures/"
            .into(),
        intro: Some(files.at("report-intro.md")),
        notes: Some(files.at("report-notes.md")),
        report: planners
            .iter()
            .map(|p| ReportSpec {
                label: p.label.clone(),
                json: PathBuf::from(json("open-loop", p)),
                run: p.run.clone(),
            })
            .collect(),
        scenes_title: Some("Open loop: the held-out fixture scenes".into()),
        scenes_note: Some(prose.open_loop(planners)),
        two_stage: vec![TableSpec {
            title: "Long-tail scenes in two stages".into(),
            reports: everywhere
                .iter()
                .map(|p| [p.label.clone(), json("long-tail", p)])
                .collect(),
            note: Some(prose.long_tail(planners)),
            ..TableSpec::default()
        }],
        closed_loop: vec![ClosedLoopSpec {
            title: "Closed loop: driving with reactive traffic".into(),
            note: Some(closed_note),
            rows: everywhere
                .iter()
                .map(|p| [p.label.clone(), json("closed-loop", p)])
                .collect(),
        }],
        curves: vec![CurvesSpec {
            title: "Tiny runs".into(),
            png: files.at("pictures/training.png"),
            runs: planners
                .iter()
                .filter(|p| p.run.is_some())
                .map(|p| p.label.clone())
                .collect(),
            note: Some(prose.training()),
        }],
        ..Spec::default()
    };
    let text = format!(
        "# The spec of report.md, written by `cargo xtask pipeline`; `cargo xtask compare-planners --spec {} --out {}` makes the report again.\n{}",
        spec_path.display(),
        files.s("report.md"),
        toml::to_string(&spec).context("the report spec")?
    );
    ztrs_scene::write_atomically(spec_path, text.as_bytes())?;
    Ok(())
}

/// The report's first part: what ran, on what data.
fn intro(
    args: &Args,
    files: &Files,
    prose: &Prose,
    scene_pictures: &[(String, String, PathBuf)],
) -> Result<String> {
    let import: serde_json::Value =
        read_json(&files.at("dataset.ztrs.import.json"), "an import summary")?;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "This report was written by `cargo xtask pipeline`, the main job of ztrs, on the small data that \
         ships with the repository. ztrs learns to drive without demonstrations: a fixed vocabulary of \
         4 s trajectories is scored from a front camera image and the ego's state, and the scorer is \
         trained on rewards that the rule-based EPDMS metric gives every vocabulary entry in every \
         training scene. The job imports real recorded traffic, gives every scene the rule-based \
         PDM-Closed plan, builds a vocabulary by k-means, precomputes the reward table, trains two tiny \
         scorers (EPO, from rewards alone, and imitation learning as the baseline), and evaluates them \
         in open loop, on long-tail scenes and in closed loop next to PDM-Closed, constant velocity, the \
         recorded human and the two models shipped in [data-fixtures/models/]({models}).\n",
        models = files.link_to_repo("data-fixtures/models/README.md")
    );
    md.push_str("## What was run\n\n");
    md.push_str(STAGES_MARKER);
    md.push_str("\n\n");
    let _ = writeln!(
        md,
        "Settings: [`{import}`]({import_link}) (import), [`{pdm}`]({pdm_link}) (PDM-Closed), the \
         defaults of `precompute-rewards` (`xtask/configs/rewards.toml`), `{train_epo}` and \
         `{train_il}` ([`{tiny}`]({tiny_link}) on this run's files; network `{model}`, camera \
         `{sensor}`), `xtask/configs/longtail.toml` (the hazards). The spec of this document is \
         `{spec}`.\n",
        import = args.config.display(),
        import_link = files.link_to_repo(&path(&args.config)),
        pdm = args.planner_config.display(),
        pdm_link = files.link_to_repo(&path(&args.planner_config)),
        train_epo = files.s("train-epo.toml"),
        train_il = files.s("train-il.toml"),
        tiny = args.train_config.display(),
        tiny_link = files.link_to_repo(&path(&args.train_config)),
        model = prose.train.data.model.display(),
        sensor = prose.train.data.sensor.display(),
        spec = files.s("report.toml"),
    );
    md.push_str("## The data\n\n");
    let _ = writeln!(
        md,
        "{} scenes from {} files ([data-fixtures/]({}): origins and licences); a scene is 2 s of history \
         and 4 s of future of one ego vehicle, cut from a recording every 0.5 s or given by a \
         conformance case.\n",
        import["scenes"],
        import["files"],
        files.link_to_repo("data-fixtures/README.md")
    );
    md.push_str("| group | what | files | scenes | ego vehicles |\n|---|---|---|---|---|\n");
    if let Some(groups) = import["by_group"].as_object() {
        for (group, c) in groups {
            let what = match group.as_str() {
                "sind" => "drone recording of a signalised intersection (Tianjin)",
                "ngsim" => "US highway and urban arterial recordings (NGSIM)",
                "sumo" => "SUMO traffic on a real road map",
                "conformance" => "synthetic test cases of the EPDMS metric",
                _ => "",
            };
            let _ = writeln!(
                md,
                "| {group} | {what} | {} | {} | {} |",
                c["files"], c["scenes"], c["egos"]
            );
        }
    }
    if let Some(skipped) = import["skipped"].as_object().filter(|s| !s.is_empty()) {
        let _ = writeln!(
            md,
            "\nLeft out at import (reason: count): {}.",
            skipped
                .iter()
                .map(|(k, v)| format!("{k}: {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    md.push_str(
        "\nThe first scene of each group, from above: lanes and the drivable area in grey, the ego's route \
         in blue, the ego in magenta with its recorded past and future, the other agents with their 4 s \
         futures; the legend in each picture names every colour.\n\n",
    );
    for (group, id, png) in scene_pictures {
        let _ = write!(md, "![{group}: {id}]({}) ", files.link(png));
    }
    md.push_str("\n\n");
    vocabulary_and_rewards(files, &mut md)?;
    Ok(md)
}

/// What the vocabulary and reward stages made, from their summaries.
fn vocabulary_and_rewards(files: &Files, md: &mut String) -> Result<()> {
    let quality: serde_json::Value =
        read_json(&files.at("vocab-quality.json"), "a vocab-quality summary")?;
    let rewards: serde_json::Value = read_json(
        &files.at("rewards.summary.json"),
        "a precompute-rewards summary",
    )?;
    let rows = quality["rows"].as_array().cloned().unwrap_or_default();
    let row = |i: usize, key: &str| {
        rows.get(i)
            .and_then(|r| r[key].as_f64())
            .unwrap_or(f64::NAN)
    };
    let number = |v: &serde_json::Value| v.as_f64().unwrap_or(f64::NAN);
    md.push_str(
        "## The vocabulary and the reward table

",
    );
    let _ = writeln!(
        md,
        "The vocabulary is {k} trajectories of 4 s, the k-means centres of the vehicles' recorded \
         4 s paths (in each one's own frame) outside the held-out files. On the {n} held-out paths \
         ({held}) the nearest entry is {ade} m away on average (mean min-ADE; {ref_ade} m for the reference's \
         8,192-entry vocabulary), {fde} m at the end point ({ref_fde} m). The reward table holds \
         every sub-score of every entry in every scene, their single-frame EPDMS and what EC needs \
         against a previous plan: {trajectories} trajectories \
         simulated and scored in {seconds:.1} s on {threads} threads ({per_core:.0} per second per \
         core), {mib:.1} MiB. The mean reward of an entry is {mean:.3}; in {constant} of {scenes} \
         scenes every entry gets the same reward, and those teach EPO nothing. This table is all EPO \
         learns from: no demonstration is involved.\n",
        k = rows
            .first()
            .map_or(0, |r| r["entries"].as_u64().unwrap_or(0)),
        n = quality["corpus"]["windows"],
        held = quality["corpus"]["by_group"]
            .as_object()
            .map(|g| {
                g.iter()
                    .map(|(k, v)| format!("{v} {k}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            })
            .unwrap_or_default(),
        ade = f3(row(0, "mean_min_ade_m")),
        ref_ade = f3(row(1, "mean_min_ade_m")),
        fde = f3(row(0, "mean_fde_m")),
        ref_fde = f3(row(1, "mean_fde_m")),
        trajectories = rewards["trajectories"],
        seconds = number(&rewards["seconds"]),
        threads = rewards["threads"],
        per_core = number(&rewards["trajectories_per_s_per_core"]),
        mib = number(&rewards["table_bytes"]) / (1024.0 * 1024.0),
        mean = number(&rewards["mean_reward"]),
        constant = rewards["constant_reward_scenes"],
        scenes = rewards["scenes"],
    );
    Ok(())
}

/// The report's last part: what the EPO models think of their best and worst scenes.
fn notes(files: &Files, plan_pictures: &[(&str, &str, String, f64, PathBuf)]) -> String {
    let mut md = String::from(
        "## What the EPO models think\n\nEach picture is `cargo xtask show-plan` of one scene of the open-loop table (its best and its worst recorded scene by EPDMS): \
         the 64 candidates the model rates highest, coloured by its fused score (red 0 to green 1), the \
         one it chooses, PDM-Closed's plan and the human's recorded future. For the model trained here, \
         the panel on the right shows the same candidates by their true reward from the table; under \
         the pictures are the chosen trajectory's predicted and true sub-scores. The shipped model \
         scores another vocabulary than the table's, so its pictures have the left panel only.\n\n",
    );
    for (key, which, id, epdms, png) in plan_pictures {
        let who = if *key == "epo-tiny" {
            "EPO trained here"
        } else {
            "EPO shipped"
        };
        let _ = writeln!(
            md,
            "**{who}, its {which} recorded scene in the open-loop table**: `{id}`, EPDMS {}.\n\n![{who}: {which} scene {id}]({})\n",
            f3(*epdms),
            files.link(png)
        );
    }
    md
}

/// The stage table and the command lines, in order.
fn stages_markdown(stages: &[StageRecord]) -> String {
    let mut md = String::from(
        "Every stage is a list of ordinary `cargo xtask` commands, run in this order (each can be run \
         again by hand, from the repository's root):\n\n| # | stage | status | seconds | commands |\n|---|---|---|---|---|\n",
    );
    let total: f64 = stages.iter().map(|s| s.seconds).sum();
    for (i, s) in stages.iter().enumerate() {
        let seconds = if s.status == "not run" {
            "-".to_string()
        } else {
            format!("{:.1}", s.seconds)
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {seconds} | {} |",
            i + 1,
            s.stage,
            s.status,
            s.commands.len()
        );
    }
    let _ = writeln!(
        md,
        "| | all | | {total:.1} | {} |\n\n<details><summary>The commands</summary>\n\n```sh",
        stages.iter().map(|s| s.commands.len()).sum::<usize>()
    );
    for s in stages {
        let _ = writeln!(md, "# {}", s.stage);
        for c in &s.commands {
            let _ = writeln!(md, "{c}");
        }
    }
    md.push_str("```\n\n</details>");
    md
}

/// The report of a run that stopped: which stages ran, and why it stopped.
fn failed_report(stages: &[StageRecord], error: &anyhow::Error) -> String {
    let failed = stages
        .iter()
        .position(|s| s.status == "failed")
        .map_or("?".into(), |i| format!("{} ({})", i + 1, stages[i].stage));
    let mut md = format!(
        "# ztrs pipeline report: stopped\n\nThe pipeline stopped at stage {failed}:\n\n```text\n{}\n```\n\n## What was run\n\n",
        crate::util::error_chain(error)
    );
    md.push_str(&stages_markdown(stages));
    md.push('\n');
    md
}

/// The headline figures of summary.json: each planner's open-loop, two-stage and closed-loop score.
fn headline(prose: &Prose, planners: &[Planner]) -> Vec<Headline> {
    planners
        .iter()
        .map(|p| Headline {
            planner: p.label.clone(),
            open_loop_epdms: prose.open(p.key).map(|r| r.epdms),
            two_stage_epdms: prose.two_stage(p.key).and_then(|t| t.overall.epdms),
            hd_score: prose.hd(p.key).map(|s| s.hd_score),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use crate::util::testing::root;

    /// The `cargo xtask` lines of README.md's code blocks (`sh` ones, which CI runs as written, and
    /// `text` ones, which need ../shared), a line continued with `\` joined.
    fn readme_commands() -> Vec<(usize, String)> {
        let text = std::fs::read_to_string(root().join("README.md")).unwrap_or_default();
        let mut commands = Vec::new();
        let mut in_block = false;
        let mut pending: Option<(usize, String)> = None;
        for (i, line) in text.lines().enumerate() {
            if line.starts_with("```") {
                in_block = matches!(line, "```sh" | "```text");
                continue;
            }
            if !in_block {
                continue;
            }
            let (number, mut joined) = pending.take().unwrap_or((i + 1, String::new()));
            joined.push_str(line.trim_end_matches('\\').trim());
            joined.push(' ');
            if line.ends_with('\\') {
                pending = Some((number, joined));
            } else if joined.starts_with("cargo xtask ") {
                commands.push((number, joined.trim().to_string()));
            }
        }
        commands
    }

    #[test]
    fn every_command_the_readme_shows_parses() -> anyhow::Result<()> {
        use clap::Parser as _;
        let commands = readme_commands();
        assert!(commands.len() > 30, "{commands:?}");
        for (line, command) in commands {
            let words = command.split_whitespace().skip(1);
            if let Err(e) = crate::Cli::try_parse_from(words) {
                anyhow::bail!("README.md:{line}: `{command}` does not parse: {e}");
            }
        }
        Ok(())
    }

    #[test]
    fn a_failing_stage_names_itself_and_the_report_says_which_stages_ran() -> anyhow::Result<()> {
        use clap::Parser as _;
        let out = std::env::temp_dir().join(format!("ztrs-pipeline-fail-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let at = |p: &str| root().join(p).display().to_string();
        let argv = [
            "xtask".to_string(),
            "pipeline".into(),
            "--out".into(),
            out.display().to_string(),
            "--commonroad".into(),
            at("data-fixtures/commonroad/sumo"),
            "--conformance".into(),
            at("data-fixtures/conformance"),
            "--config".into(),
            at("xtask/configs/import.toml"),
            "--planner-config".into(),
            at("xtask/configs/no-such-planner.toml"),
        ];
        let crate::Command::Pipeline(args) = crate::Cli::try_parse_from(argv)?.command else {
            anyhow::bail!("not the pipeline command");
        };
        let error = format!("{:#}", super::run(args).unwrap_err());
        assert!(
            error.contains("pipeline stage 2/10 (reference plans) failed")
                && error.contains("no-such-planner.toml"),
            "{error}"
        );
        let report = std::fs::read_to_string(out.join("report.md"))?;
        assert!(
            report.contains("stopped at stage 2 (reference plans)")
                && report.contains("| 1 | import | done |")
                && report.contains("| 2 | reference plans | failed |")
                && report.contains("| 10 | report | not run |")
                && report.contains("cargo xtask import --commonroad"),
            "{report}"
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json"))?)?;
        assert_eq!(summary["ok"], false);
        assert_eq!(summary["stages"][1]["status"], "failed");
        std::fs::remove_dir_all(&out)?;
        Ok(())
    }
}
