//! `cargo xtask import`: CommonRoad files and conformance cases into one dataset file
//! (`ztrs_import::import`; the cases are read by `ztrs-conformance` and handed over as snapshots).

use crate::util::prepare_outputs;
use anyhow::Result;
use std::path::{Path, PathBuf};
use ztrs_scene::files::with_suffix;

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
    let options = ztrs_import::ImportCommand {
        commonroad: listed,
        conformance: args.conformance,
        out: args.out,
        config: args.config,
        report,
        skip_bad_files: args.skip_bad_files,
    };
    match ztrs_import::command::run(&options, &crate::util::Bars) {
        Ok(imported) => println!("{imported}"),
        Err(ztrs_import::Error::Empty {
            summary,
            files,
            out,
        }) => {
            print!("{summary}");
            anyhow::bail!(ztrs_import::Error::Empty {
                summary,
                files,
                out
            });
        }
        Err(error) => return Err(error.into()),
    }
    Ok(())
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
        let root = ztrs_testkit::repo_root();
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
