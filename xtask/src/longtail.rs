//! `cargo xtask make-longtail`: long-tail scenes made from a dataset of recorded ones (ztrs-longtail),
//! with every frame's PDM-Closed reference plan, and their summary (JSON and Markdown).

use crate::planner::{load_config, plan_dataset, print_plan_summary, selected_entries};
use crate::util::{prepare_outputs, progress, write_json};
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::PathBuf;
use ztrs_longtail::{LongtailConfig, LongtailSummary};
use ztrs_scene::Dataset;

#[derive(clap::Args)]
pub(crate) struct Args {
    /// The dataset of recorded scenes to start from (`cargo xtask import`).
    #[arg(long)]
    dataset: PathBuf,
    /// The long-tail dataset to write; its summary goes beside it (`.summary.json`, `.summary.md`).
    #[arg(long)]
    out: PathBuf,
    /// The seed of every draw (kinds, distances, speeds).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The generator's settings (the mix of kinds, the follow-up perturbations).
    #[arg(long, default_value = "xtask/configs/longtail.toml")]
    config: PathBuf,
    /// Only the validation scenes of this training config (its `[validation]` split of the dataset).
    #[arg(long)]
    validation_of: Option<PathBuf>,
    /// Only scenes of this data group (`sind`, `ngsim`, ...).
    #[arg(long)]
    group: Option<String>,
    /// PDM-Closed settings for the reference plans.
    #[arg(long, default_value = "xtask/configs/pdm-closed.toml")]
    planner: PathBuf,
}

fn summary_markdown(summary: &LongtailSummary, args: &Args) -> String {
    let mut md = format!(
        "# Long-tail scenes\n\n`cargo xtask make-longtail --dataset {} --out {} --seed {} --config {}`: \
         {} base scenes tried.\n\n| kind | stage-1 scenes | stage-2 scenes | hidden objects |\n|---|---|---|---|\n",
        args.dataset.display(),
        args.out.display(),
        args.seed,
        args.config.display(),
        summary.tried
    );
    for (kind, n) in &summary.made {
        let _ = writeln!(
            md,
            "| {kind} | {n} | {} | {} |",
            summary.stage2.get(kind).unwrap_or(&0),
            summary.hidden.get(kind).unwrap_or(&0)
        );
    }
    let _ = writeln!(
        md,
        "\nFollow-up starts dropped (not free): {}.\n\n| kind | skipped because | scenes |\n|---|---|---|",
        summary.stage2_dropped
    );
    for (kind, reasons) in &summary.skipped {
        for (reason, n) in reasons {
            let _ = writeln!(md, "| {kind} | {reason} | {n} |");
        }
    }
    md
}

pub(crate) fn run(args: Args) -> Result<()> {
    let mut inputs: Vec<(&str, &std::path::Path)> = vec![
        ("--dataset", &args.dataset),
        ("--config", &args.config),
        ("--planner", &args.planner),
    ];
    inputs.extend(crate::util::given(&[(
        "--validation-of",
        &args.validation_of,
    )]));
    prepare_outputs(
        &inputs,
        &[
            ("--out", &args.out),
            ("--out (summary)", &args.out.with_extension("summary.json")),
            ("--out (summary)", &args.out.with_extension("summary.md")),
        ],
    )?;
    let config = LongtailConfig::load(&args.config)?;
    let planner = load_config(&args.planner)?;
    let base = Dataset::load(&args.dataset)?;
    let indices = selected_entries(&base, args.group.as_deref(), args.validation_of.as_deref())?;
    let bar = progress(indices.len() as u64, "long-tail scenes");
    let started = std::time::Instant::now();
    let generated =
        ztrs_longtail::generate(&base, &indices, &config, &planner, args.seed, &|| {
            bar.inc(1)
        })?;
    bar.finish_and_clear();
    let mut dataset = generated.dataset;
    if dataset.is_empty() {
        anyhow::bail!(
            "no long-tail scene could be made from {} base scenes: {:?}",
            indices.len(),
            generated.summary.skipped
        );
    }
    let (plans, first_failure) = plan_dataset(&mut dataset, &planner, false)?;
    print_plan_summary(&plans, first_failure.as_deref());
    if let Some(parent) = args.out.parent() {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("{}: cannot create folder", parent.display()))?;
    }
    dataset.save(&args.out)?;
    let summary = &generated.summary;
    write_json(&args.out.with_extension("summary.json"), summary)?;
    let md = summary_markdown(summary, &args);
    ztrs_scene::write_atomically(&args.out.with_extension("summary.md"), md.as_bytes())?;
    print!("{md}");
    println!(
        "wrote {} ({} entries) in {:.1} s",
        args.out.display(),
        dataset.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
