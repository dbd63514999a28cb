//! The ztrs driver: `cargo xtask <command>`. Each command lives in its own module, loads its
//! configuration, calls the library crates and reports progress; no algorithm lives here.

mod bench;
mod conformance;
mod import;
mod pipeline;
mod show_scene;
mod util;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "cargo xtask",
    about = "ztrs: rewards without demonstrations",
    version
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Import CommonRoad XML files and/or conformance cases into a dataset file.
    Import(import::Args),
    /// Draw a bird's-eye-view picture of one scene.
    ShowScene(show_scene::Args),
    /// Measure throughput (`cargo xtask bench epdms --threads 1`).
    Bench(bench::Args),
    /// Score the EPDMS conformance suite and compare with the reference's outputs.
    Conformance(conformance::Args),
    /// Run the whole pipeline on the embedded default data (data-fixtures/) and write a summary.
    Pipeline(pipeline::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Import(args) => import::run(args),
        Command::ShowScene(args) => show_scene::run(args),
        Command::Pipeline(args) => pipeline::run(args),
        Command::Conformance(args) => conformance::run(args),
        Command::Bench(args) => bench::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
