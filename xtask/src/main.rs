//! The ztrs driver: `cargo xtask <command>`. Each command lives in its own module, loads its
//! configuration, calls the library crates and reports progress; no algorithm lives here.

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
    /// Run the whole pipeline on the embedded default data (data-fixtures/) and write a summary.
    Pipeline(pipeline::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Import(args) => import::run(args),
        Command::ShowScene(args) => show_scene::run(args),
        Command::Pipeline(args) => pipeline::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
