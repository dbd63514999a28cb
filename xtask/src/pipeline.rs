//! `cargo xtask pipeline`: the main job on the embedded default data (data-fixtures/), as far as the
//! pipeline exists: import -> reference plans (PDM-Closed) -> planner evaluation (PDM-Closed, the
//! recorded human, constant velocity) -> vocabulary (k-means over the fixtures' vehicle windows, and its
//! quality next to the reference vocabulary) -> reward table -> training (EPO and IL on
//! `xtask/configs/train/tiny.toml`, run folders `<out>/checkpoints/{epo,il}/`) -> evaluation of the
//! trained checkpoints next to the rule-based planners, with the vocabulary's oracle and random-entry
//! rows -> pictures -> summary.
//!
//! Every stage works on the dataset in memory (saved once, after the reference plans): the vocabulary
//! stage calls `vocab::build_vocabulary` and `vocab::measure_quality`, the reward stage
//! `rewards::write_table`, the typed functions behind `build-vocab`, `vocab-quality` and
//! `precompute-rewards`, so that the files and summaries are those the commands write. Each stage row
//! of the summary shows the equivalent command line, formatted from the stage's typed settings, to
//! rerun the stage by hand.

use crate::import::{Summary, import, print_summary};
use crate::planner::{PlanSummary, load_config, plan_dataset, print_plan_summary};
use crate::rewards::{PrecomputeSettings, write_table};
use crate::show_scene::save_scene_png;
use crate::util::write_json;
use crate::vocab::{BuildSettings, QualitySettings, build_vocabulary, measure_quality};
use anyhow::{Context, Result};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;
use ztrs_epdms::SubScore;
use ztrs_eval::{EvalOptions, PLANNER_NAMES, Report};
use ztrs_import::commonroad::CommonRoadConfig;
use ztrs_scene::Scene;
use ztrs_vocab::Vocabulary;

/// The embedded CommonRoad recordings.
pub(crate) const FIXTURE_COMMONROAD: &str = "data-fixtures/commonroad";
/// The embedded conformance cases.
pub(crate) const FIXTURE_CONFORMANCE: &str = "data-fixtures/conformance";
/// The import settings.
pub(crate) const IMPORT_CONFIG: &str = "xtask/configs/import.toml";

#[derive(clap::Args)]
pub(crate) struct Args {
    /// Output folder.
    #[arg(long, default_value = "out/pipeline")]
    out: PathBuf,
    /// CommonRoad input (files or folders).
    #[arg(long, default_value = FIXTURE_COMMONROAD)]
    commonroad: Vec<PathBuf>,
    /// Conformance cases.
    #[arg(long, default_value = FIXTURE_CONFORMANCE)]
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
}

#[derive(Serialize)]
struct StageReport {
    stage: &'static str,
    status: &'static str,
    detail: String,
}

#[derive(Serialize)]
struct PipelineSummary {
    dataset: String,
    import: Summary,
    reference_plans: PlanSummary,
    /// Planner evaluations (the `eval-planner` report of each, `ztrs_eval::Report`).
    planners: Vec<Report>,
    scene_stats: SceneStats,
    pictures: Vec<String>,
    /// The training runs (method, run folder, first and best validation EPDMS).
    training: Vec<TrainingRun>,
    stages: Vec<StageReport>,
}

#[derive(Serialize)]
struct TrainingRun {
    method: String,
    folder: String,
    steps: usize,
    seconds: f64,
    val_epdms_start: Option<f64>,
    val_epdms_last: Option<f64>,
    best: Option<(usize, f64)>,
}

#[derive(Serialize, Default)]
struct SceneStats {
    agents_mean: f64,
    lights_mean: f64,
    route_lanes_mean: f64,
    ego_speed_mean_mps: f64,
    commands: std::collections::BTreeMap<String, usize>,
}

fn stats<'a>(scenes: impl ExactSizeIterator<Item = &'a Scene>) -> SceneStats {
    let n = scenes.len().max(1) as f64;
    let mut s = SceneStats::default();
    for scene in scenes {
        s.agents_mean += scene.agents.len() as f64 / n;
        s.lights_mean += scene.traffic_lights.len() as f64 / n;
        s.route_lanes_mean += scene.route.lane_ids.len() as f64 / n;
        s.ego_speed_mean_mps += scene.ego.current.vx.hypot(scene.ego.current.vy) / n;
        *s.commands
            .entry(format!("{:?}", scene.ego.command))
            .or_insert(0) += 1;
    }
    s
}

pub(crate) fn run(args: Args) -> Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create folder", args.out.display()))?;
    let config = CommonRoadConfig::from_toml_file(&args.config)?;
    let planner_config = load_config(&args.planner_config)?;
    println!("[1/9] import");
    let (mut dataset, import_summary) =
        import(&args.commonroad, &args.conformance, &config, false)?;
    print_summary(&import_summary);

    println!("[2/9] reference plans (PDM-Closed)");
    // The conformance cases carry the reference's own PDM-Closed plans; they are kept.
    let (plan_summary, first_failure) = plan_dataset(&mut dataset, &planner_config, false)?;
    print_plan_summary(&plan_summary, first_failure.as_deref());
    let dataset_path = args.out.join("dataset.ztrs");
    dataset.save(&dataset_path)?;

    println!("[3/9] planners");
    let mut planners = Vec::new();
    let options = EvalOptions {
        reference_config: &planner_config,
        group: None,
        traffic: ztrs_eval::Traffic::LogReplay,
    };
    for name in PLANNER_NAMES {
        let planner = ztrs_eval::planner_by_name(name, &planner_config)?;
        let report = ztrs_eval::evaluate(
            planner.as_ref(),
            &dataset,
            &dataset_path.display().to_string(),
            &options,
        )?
        .report;
        println!(
            "  {name:<18} EPDMS {:.4} over {} scenes",
            report.epdms, report.scenes
        );
        planners.push(report);
    }

    println!("[4/9] vocabulary");
    let vocab_path = args.out.join("vocab.npy");
    let build_settings = BuildSettings {
        k: args.vocab_k,
        ..BuildSettings::DEFAULT
    };
    let vocabulary = build_vocabulary(&dataset, &dataset_path, &build_settings, &vocab_path)?;
    let reference_vocabulary = Vocabulary::load_npy(&args.reference_vocab)?;
    let quality_settings = QualitySettings::DEFAULT;
    let quality_path = args.out.join("vocab-quality.json");
    measure_quality(
        &dataset,
        &dataset_path,
        &[
            (&vocab_path, &vocabulary),
            (&args.reference_vocab, &reference_vocabulary),
        ],
        &quality_settings,
        Some(&quality_path),
    )?;

    println!("[5/9] rewards");
    let reward_settings = PrecomputeSettings::default();
    let table_path = args.out.join("rewards.rwd");
    write_table(
        &dataset,
        &vocabulary,
        &reward_settings.options()?,
        &table_path,
    )?;

    println!(
        "[6/9] training (EPO and IL, {})",
        args.train_config.display()
    );
    let mut training = Vec::new();
    let mut train_config = ztrs_epo::TrainConfig::from_toml_file(&args.train_config)?;
    train_config.data.dataset = dataset_path.clone();
    train_config.data.vocabulary = vocab_path.clone();
    train_config.data.rewards = table_path.clone();
    train_config.data.prepare = None;
    for method in [train_config.method.clone(), ztrs_epo::Method::Il] {
        let mut config = train_config.clone();
        config.method = method;
        let folder = args.out.join("checkpoints").join(config.method.name());
        if folder.exists() {
            std::fs::remove_dir_all(&folder)
                .with_context(|| format!("{}: cannot clear the old run", folder.display()))?;
        }
        let outcome = crate::train::train_with(&args.train_config, &config, &folder, false)?;
        let validations: Vec<f64> = outcome
            .rows
            .iter()
            .filter_map(|r| match r {
                ztrs_epo::LogRow::Validation(v) => Some(v.val_epdms),
                ztrs_epo::LogRow::Train(_) => None,
            })
            .collect();
        println!(
            "  {:<10} val_epdms {} -> {} ({} steps, {:.1} s) in {}",
            config.method.name(),
            validations
                .first()
                .map_or("-".into(), |v| format!("{v:.4}")),
            validations.last().map_or("-".into(), |v| format!("{v:.4}")),
            outcome.total_steps,
            outcome.seconds,
            folder.display()
        );
        training.push(TrainingRun {
            method: config.method.name().to_string(),
            folder: folder.display().to_string(),
            steps: outcome.total_steps,
            seconds: outcome.seconds,
            val_epdms_start: validations.first().copied(),
            val_epdms_last: validations.last().copied(),
            best: outcome.best,
        });
    }

    // The learned planners and the vocabulary's bounds, in the same protocol as the rule-based ones.
    println!("[7/9] learned planners, the vocabulary's oracle and random entry");
    let table = ztrs_rewards::RewardTable::open(&table_path, ztrs_rewards::Verify::Header)?;
    let dataset_name = dataset_path.display().to_string();
    let frames_to_plan = ztrs_epo::frames::planned_frames(dataset.entries());
    for run in &training {
        let checkpoint = PathBuf::from(&run.folder).join("best.safetensors");
        let model = ztrs_model::Model::load(
            &checkpoint,
            ztrs_model::Weights::Constant,
            &candle_core::Device::Cpu,
        )?;
        let frames =
            crate::sensor::SensorFrames::for_checkpoint(None, &checkpoint, model.config())?;
        let planner =
            ztrs_epo::LearnedPlanner::new(&format!("{} (tiny)", run.method), &model, &frames)?;
        planner.precompute(&frames_to_plan, 16, &|_| {})?;
        let report = ztrs_eval::evaluate(&planner, &dataset, &dataset_name, &options)?.report;
        println!(
            "  {:<18} EPDMS {:.4} over {} scenes ({})",
            report.planner,
            report.epdms,
            report.scenes,
            checkpoint.display()
        );
        planners.push(report);
    }
    let oracle = ztrs_eval::Oracle::new(&table, &vocabulary)?;
    let random = ztrs_eval::RandomEntry::new(&vocabulary, 0);
    for planner in [&oracle as &dyn ztrs_eval::Planner, &random] {
        let report = ztrs_eval::evaluate(planner, &dataset, &dataset_name, &options)?.report;
        println!(
            "  {:<18} EPDMS {:.4} over {} scenes (vocab.npy)",
            report.planner, report.epdms, report.scenes
        );
        planners.push(report);
    }

    println!("[8/9] pictures");
    let mut pictures = Vec::new();
    let mut seen_groups = Vec::new();
    for scene in dataset.scenes() {
        if seen_groups.contains(&scene.source.group) {
            continue;
        }
        seen_groups.push(scene.source.group.clone());
        let path = args.out.join(format!("scene-{}.png", scene.source.group));
        let options = if scene.source.group == "conformance" {
            ztrs_viz::BevOptions::fit(1000, 1000)
        } else {
            ztrs_viz::BevOptions::ego_view(1000, 1000, 0.1)
        };
        save_scene_png(scene, &options, &path)?;
        println!("  {} -> {}", scene.id, path.display());
        pictures.push(path.display().to_string());
    }

    println!("[9/9] summary");
    let stages = vec![
        StageReport {
            stage: "import",
            status: "done",
            detail: format!("{} scenes", dataset.len()),
        },
        StageReport {
            stage: "reference plans (PDM-Closed)",
            status: "done",
            detail: format!(
                "{} frames planned, {} kept, {} failed",
                plan_summary.planned,
                plan_summary.kept,
                plan_summary.failed.values().sum::<usize>()
            ),
        },
        StageReport {
            stage: "planner evaluation (rule-based, learned, the vocabulary's oracle and random entry)",
            status: "done",
            detail: planners
                .iter()
                .map(|r| format!("{} {:.4}", r.planner, r.epdms))
                .collect::<Vec<_>>()
                .join(", "),
        },
        StageReport {
            stage: "vocabulary",
            status: "done",
            detail: format!(
                "{} (summary vocab.npy.json); {} (vocab-quality.json)",
                build_settings.command_line(&dataset_path, &vocab_path),
                quality_settings.command_line(
                    &dataset_path,
                    &[&vocab_path, &args.reference_vocab],
                    Some(&quality_path)
                )
            ),
        },
        StageReport {
            stage: "rewards",
            status: "done",
            detail: format!(
                "{} (summary rewards.summary.md)",
                reward_settings.command_line(&dataset_path, &vocab_path, &table_path)
            ),
        },
        StageReport {
            stage: "training",
            status: "done",
            detail: training
                .iter()
                .map(|t| {
                    format!(
                        "{}: val_epdms {} -> {} in {} steps (train --config {} --out {})",
                        t.method,
                        t.val_epdms_start.map_or("-".into(), |v| format!("{v:.4}")),
                        t.val_epdms_last.map_or("-".into(), |v| format!("{v:.4}")),
                        t.steps,
                        args.train_config.display(),
                        t.folder
                    )
                })
                .collect::<Vec<_>>()
                .join("; "),
        },
    ];
    let summary = PipelineSummary {
        dataset: dataset_path.display().to_string(),
        scene_stats: stats(dataset.scenes()),
        import: import_summary,
        reference_plans: plan_summary,
        planners,
        pictures,
        training,
        stages,
    };
    write_json(&args.out.join("summary.json"), &summary)?;
    let markdown = markdown(&summary);
    ztrs_scene::write_atomically(&args.out.join("summary.md"), markdown.as_bytes())?;
    println!("wrote {}/summary.json and summary.md", args.out.display());
    Ok(())
}

fn markdown(summary: &PipelineSummary) -> String {
    let mut md = String::from("# ztrs pipeline summary\n\n");
    let i = &summary.import;
    let _ = writeln!(
        md,
        "Dataset `{}`: {} files, {} scenes, {} egos (hash `{}`).\n",
        summary.dataset,
        i.files,
        i.scenes,
        i.egos,
        &i.dataset_hash[..16]
    );
    md.push_str("| group | files | scenes | egos |\n|---|---|---|---|\n");
    for (group, c) in &i.by_group {
        let _ = writeln!(md, "| {group} | {} | {} | {} |", c.files, c.scenes, c.egos);
    }
    md.push_str("\n| skipped because | count |\n|---|---|\n");
    for (reason, n) in &i.skipped {
        let _ = writeln!(md, "| {reason} | {n} |");
    }
    let s = &summary.scene_stats;
    let _ = writeln!(
        md,
        "\nPer scene: {:.1} agents, {:.1} lights, {:.1} route lanes, ego speed {:.2} m/s; commands {:?}.\n",
        s.agents_mean, s.lights_mean, s.route_lanes_mean, s.ego_speed_mean_mps, s.commands
    );
    md.push_str("| planner | scenes | EPDMS |");
    for m in SubScore::ALL {
        let _ = write!(md, " {} |", m.key().to_uppercase());
    }
    md.push_str("\n|---|---|---|");
    for _ in SubScore::ALL {
        md.push_str("---|");
    }
    md.push('\n');
    for r in &summary.planners {
        let _ = write!(md, "| {} | {} | {:.4} |", r.planner, r.scenes, r.epdms);
        for m in SubScore::ALL {
            let _ = write!(
                md,
                " {:.3} |",
                r.metrics.get(m.key()).copied().unwrap_or(f64::NAN)
            );
        }
        md.push('\n');
    }
    md.push('\n');
    md.push_str("| stage | status | detail |\n|---|---|---|\n");
    for stage in &summary.stages {
        let _ = writeln!(
            md,
            "| {} | {} | {} |",
            stage.stage, stage.status, stage.detail
        );
    }
    for picture in &summary.pictures {
        let _ = writeln!(
            md,
            "\n![{picture}]({})",
            std::path::Path::new(picture)
                .file_name()
                .map(|n| n.to_string_lossy())
                .unwrap_or_default()
        );
    }
    md
}
