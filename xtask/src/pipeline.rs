//! `cargo xtask pipeline`: the main job on the embedded default data (data-fixtures/), from the
//! recordings to one report a newcomer can read (`ztrs_pipeline`'s crate doc says what it runs). Here:
//! its flags, and the executor that runs each stage's command lines in this process
//! ([`crate::run_command`]).

use anyhow::Result;
use std::path::PathBuf;
use ztrs_pipeline::{FIXTURE_COMMONROAD, FIXTURE_CONFORMANCE, IMPORT_CONFIG};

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
    #[arg(long, default_value_t = ztrs_pipeline::FIXTURE_VOCAB_K)]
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

impl Args {
    fn options(self) -> ztrs_pipeline::PipelineOptions {
        ztrs_pipeline::PipelineOptions {
            out: self.out,
            commonroad: self.commonroad,
            conformance: self.conformance,
            config: self.config,
            planner_config: self.planner_config,
            vocab_k: self.vocab_k,
            train_config: self.train_config,
            reference_vocab: self.reference_vocab,
            episodes: self.episodes,
        }
    }
}

/// Runs `cargo xtask <args>` lines for `ztrs_pipeline`.
pub(crate) fn execute(args: &[String]) -> Result<(), ztrs_pipeline::CommandError> {
    crate::run_command(args).map_err(Into::into)
}

pub(crate) fn run(args: Args) -> Result<()> {
    let report = ztrs_pipeline::run(&args.options(), &mut execute, &crate::util::Bars)?;
    println!("{report}");
    Ok(())
}

#[cfg(test)]
mod tests {
    use ztrs_testkit::repo_root;

    /// The `cargo xtask` lines of README.md's code blocks (`sh` ones, which CI runs as written, and
    /// `text` ones, which need ../shared), a line continued with `\` joined.
    fn readme_commands() -> Vec<(usize, String)> {
        let text = std::fs::read_to_string(repo_root().join("README.md")).unwrap_or_default();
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
        let at = |p: &str| repo_root().join(p).display().to_string();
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
        let summary: ztrs_pipeline::PipelineSummary =
            ztrs_scene::files::read_json(&out.join("summary.json"))?;
        assert!(!summary.ok);
        assert_eq!(summary.stages[1].status, ztrs_pipeline::Status::Failed);
        std::fs::remove_dir_all(&out)?;
        Ok(())
    }
}
