//! `cargo xtask import`: CommonRoad files and conformance cases into one dataset file
//! (`ztrs_import::import`; the cases are read by `ztrs-conformance` and handed over as snapshots).

use crate::util::prepare_outputs;
use ztrs_scene::files::{with_suffix, write_json};
use anyhow::Result;
use std::path::{Path, PathBuf};
use ztrs_import::commonroad::CommonRoadConfig;
use ztrs_import::{ImportOptions, Skip, Snapshot};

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

pub(crate) fn run(args: Args) -> Result<()> {
    let report = args
        .report
        .clone()
        .unwrap_or_else(|| with_suffix(&args.out, ".import.json"));
    let mut inputs: Vec<(&str, &Path)> = vec![("--config", &args.config)];
    // Listed once: checked against the outputs here, then imported.
    let listed = ztrs_import::commonroad_files(&args.commonroad)?;
    inputs.extend(listed.iter().map(|p| ("--commonroad", p.as_path())));
    inputs.extend(
        args.conformance
            .iter()
            .map(|p| ("--conformance", p.as_path())),
    );
    prepare_outputs(&inputs, &[("--out", &args.out), ("--report", &report)])?;
    let options = ImportOptions {
        commonroad: listed,
        config: CommonRoadConfig::from_toml_file(&args.config)?,
        snapshots: conformance_snapshots(&args.conformance)?,
        skip_bad_files: args.skip_bad_files,
    };
    let (dataset, summary) = ztrs_import::import(options, &crate::util::Bars)?;
    print!("{summary}");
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

/// The scene cases under `inputs` as snapshots for the dataset (`ztrs_conformance` reads them); a case
/// of another kind is a counted skip (`not-a-scene-case`).
pub(crate) fn conformance_snapshots(inputs: &[PathBuf]) -> Result<Vec<Snapshot>> {
    let mut snapshots = Vec::new();
    for path in ztrs_conformance::list_cases(inputs)? {
        snapshots.push(match ztrs_conformance::read_case_scene(&path) {
            Ok(scene) => Snapshot::Scene {
                path,
                group: "conformance".into(),
                scene: Box::new(scene),
            },
            Err(ztrs_conformance::Error::Invalid { field, reason, .. }) if field == "format" => {
                Snapshot::Skipped(Skip {
                    file: path.display().to_string(),
                    element: "case".into(),
                    reason: "not-a-scene-case".into(),
                    detail: reason,
                })
            }
            Err(error) => return Err(error.into()),
        });
    }
    Ok(snapshots)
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

    /// The fixture cases: scene cases become snapshots, the EC cases counted skips.
    #[test]
    fn conformance_cases_become_snapshots_or_skips() -> anyhow::Result<()> {
        let root = crate::util::testing::root();
        let snapshots = super::conformance_snapshots(&[root.join("data-fixtures/conformance")])?;
        let scenes = snapshots
            .iter()
            .filter(|s| matches!(s, ztrs_import::Snapshot::Scene { group, .. } if group == "conformance"))
            .count();
        let skips = snapshots.len() - scenes;
        assert!(scenes > 0, "scene cases");
        assert!(snapshots.iter().all(|s| match s {
            ztrs_import::Snapshot::Skipped(skip) => skip.reason == "not-a-scene-case",
            ztrs_import::Snapshot::Scene { .. } => true,
        }));
        println!("{scenes} scene cases, {skips} others");
        Ok(())
    }
}
