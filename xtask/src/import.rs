//! `cargo xtask import`: CommonRoad files and conformance cases into one dataset file.

use crate::util::{commonroad_files, prepare_outputs, progress, with_suffix, write_json};
use anyhow::{Context, Result};
use rayon::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_import::ImportReport;
use ztrs_import::commonroad::{self, CommonRoadConfig};
use ztrs_scene::{Dataset, DatasetEntry};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// CommonRoad files or folders (`*.xml`, `*.xml.gz`; `*.solution.xml*` are ignored).
    #[arg(long, num_args = 1..)]
    commonroad: Vec<PathBuf>,
    /// Conformance-suite folders or files (`epdms-case-v1` JSON).
    #[arg(long, num_args = 1..)]
    conformance: Vec<PathBuf>,
    /// The dataset file to write.
    #[arg(long)]
    out: PathBuf,
    /// Import settings (TOML with a `[commonroad]` table).
    #[arg(long, default_value = "xtask/configs/import.toml")]
    config: PathBuf,
    /// Where to write the machine-readable report (default: `<out>.import.json`).
    #[arg(long)]
    report: Option<PathBuf>,
    /// Count files that cannot be read as skips instead of failing the import.
    #[arg(long)]
    skip_bad_files: bool,
}

/// What the import saw, for the JSON report.
#[derive(Serialize)]
pub(crate) struct Summary {
    pub(crate) files: usize,
    pub(crate) scenes: usize,
    pub(crate) egos: usize,
    pub(crate) skipped: BTreeMap<String, usize>,
    pub(crate) by_group: BTreeMap<String, GroupCounts>,
    pub(crate) dataset_hash: String,
    pub(crate) seconds: f64,
    pub(crate) skips: Vec<ztrs_import::Skip>,
}

#[derive(Serialize, Default)]
pub(crate) struct GroupCounts {
    pub(crate) files: usize,
    pub(crate) scenes: usize,
    pub(crate) egos: usize,
}

pub(crate) fn run(args: Args) -> Result<()> {
    let report = args
        .report
        .clone()
        .unwrap_or_else(|| with_suffix(&args.out, ".import.json"));
    let mut inputs: Vec<(&str, &Path)> = vec![("--config", &args.config)];
    // Listed once: checked against the outputs here, then imported.
    let listed = commonroad_files(&args.commonroad)?;
    inputs.extend(listed.iter().map(|p| ("--commonroad", p.as_path())));
    inputs.extend(
        args.conformance
            .iter()
            .map(|p| ("--conformance", p.as_path())),
    );
    prepare_outputs(&inputs, &[("--out", &args.out), ("--report", &report)])?;
    let config = CommonRoadConfig::from_toml_file(&args.config)?;
    let (dataset, summary) = import(&listed, &args.conformance, &config, args.skip_bad_files)?;
    print_summary(&summary);
    if dataset.is_empty() {
        anyhow::bail!(
            "no scene was imported from {} file(s) (the skip reasons are above); nothing written to {}",
            summary.files,
            args.out.display()
        );
    }
    dataset.save(&args.out)?;
    write_json(&report, &summary)?;
    println!(
        "wrote {} ({} scenes) and {}",
        args.out.display(),
        dataset.len(),
        report.display()
    );
    Ok(())
}

/// Imports everything and returns the dataset and its summary.
pub(crate) fn import(
    commonroad_inputs: &[PathBuf],
    conformance_inputs: &[PathBuf],
    config: &CommonRoadConfig,
    skip_bad_files: bool,
) -> Result<(Dataset, Summary)> {
    let start = Instant::now();
    let files = commonroad_files(commonroad_inputs)?;
    let bar = progress(files.len() as u64, "import");
    let results: Vec<_> = files
        .par_iter()
        .map(|path| {
            let result = commonroad::import_file(path, config);
            bar.inc(1);
            result
        })
        .collect();
    bar.finish_and_clear();

    let mut dataset = Dataset::new();
    let mut report = ImportReport::default();
    let mut by_group: BTreeMap<String, GroupCounts> = BTreeMap::new();
    let mut failures = Vec::new();
    for (path, result) in files.iter().zip(results) {
        match result {
            Ok(file) => {
                let counts = by_group.entry(file.group.clone()).or_default();
                counts.files += 1;
                counts.scenes += file.report.scenes;
                counts.egos += file.report.egos;
                report.merge(file.report);
                dataset
                    .push_cut(file.cut)
                    .with_context(|| format!("{}", path.display()))?;
            }
            Err(error) if skip_bad_files => {
                report.files += 1;
                report.skip(
                    &path.display().to_string(),
                    "file".into(),
                    "file-error",
                    error.to_string(),
                );
            }
            Err(error) => failures.push(error.to_string()),
        }
    }
    if !failures.is_empty() {
        for failure in &failures {
            eprintln!("error: {failure}");
        }
        anyhow::bail!(
            "{} of {} files could not be imported (use --skip-bad-files to count them as skips)",
            failures.len(),
            files.len()
        );
    }

    let case_files = ztrs_conformance::list_cases(conformance_inputs)?;
    for path in &case_files {
        match ztrs_conformance::read_case_scene(path) {
            Ok(scene) => {
                let counts = by_group.entry("conformance".into()).or_default();
                counts.files += 1;
                counts.scenes += 1;
                counts.egos += 1;
                report.files += 1;
                report.scenes += 1;
                report.egos += 1;
                dataset.push(DatasetEntry {
                    scene,
                    previous: None,
                })?;
            }
            Err(ztrs_conformance::Error::Invalid { field, reason, .. }) if field == "format" => {
                report.files += 1;
                report.skip(
                    &path.display().to_string(),
                    "case".into(),
                    "not-a-scene-case",
                    reason,
                );
            }
            Err(error) => return Err(error.into()),
        }
    }
    let summary = Summary {
        files: report.files,
        scenes: report.scenes,
        egos: report.egos,
        skipped: report.skipped,
        by_group,
        dataset_hash: dataset.content_hash()?,
        seconds: start.elapsed().as_secs_f64(),
        skips: report.skips,
    };
    Ok((dataset, summary))
}

pub(crate) fn print_summary(summary: &Summary) {
    println!(
        "files: {}  scenes: {}  egos: {}  ({:.1} s)",
        summary.files, summary.scenes, summary.egos, summary.seconds
    );
    for (group, counts) in &summary.by_group {
        println!(
            "  {group:<12} files {:>4}  scenes {:>6}  egos {:>5}",
            counts.files, counts.scenes, counts.egos
        );
    }
    if !summary.skipped.is_empty() {
        println!("skipped:");
        for (reason, n) in &summary.skipped {
            println!("  {reason:<26} {n}");
        }
    }
}

#[cfg(test)]
mod refusal_tests {
    use clap::Parser as _;

    fn run(argv: &[&str]) -> anyhow::Result<()> {
        let cli = crate::Cli::try_parse_from(std::iter::once("xtask").chain(argv.iter().copied()))?;
        let crate::Command::Import(args) = cli.command else {
            anyhow::bail!("not import");
        };
        super::run(args)
    }

    /// An import that finds no scene writes nothing and says so; an output that is an input is refused
    /// before the import runs.
    #[test]
    fn empty_imports_and_inputs_as_outputs_are_refused() -> anyhow::Result<()> {
        let root = crate::util::testing::root();
        let dir = std::env::temp_dir().join(format!("ztrs-import-refusals-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("empty"))?;
        let config = root.join("xtask/configs/import.toml");
        let config = config.to_string_lossy();
        let out = dir.join("out/d.ztrs");
        let empty = dir.join("empty");
        let err = run(&[
            "import",
            "--commonroad",
            &empty.to_string_lossy(),
            "--out",
            &out.to_string_lossy(),
            "--config",
            &config,
        ])
        .expect_err("an empty import");
        assert!(err.to_string().contains("no scene was imported"), "{err}");
        assert!(!out.exists(), "nothing written");
        let xml = dir.join("copy.xml.gz");
        std::fs::copy(
            root.join("data-fixtures/commonroad/ngsim/USA_Peach-4_4_T-1.xml.gz"),
            &xml,
        )?;
        let before = std::fs::read(&xml)?;
        let err = run(&[
            "import",
            "--commonroad",
            &xml.to_string_lossy(),
            "--out",
            &xml.to_string_lossy(),
            "--config",
            &config,
        ])
        .expect_err("the input as output");
        assert!(err.to_string().contains("would destroy the input"), "{err}");
        assert_eq!(std::fs::read(&xml)?, before);
        let _ = std::fs::remove_dir_all(&dir);
        Ok(())
    }
}
