//! `cargo xtask stop-lines`: the stop-line table from the recordings (`ztrs_import::stop_lines::measure`:
//! every file imported without shifts, its red stops measured, the rule in `--rule` turned into one
//! shift per approach lane of each map). Writes the table (atomically) or, with `--check`, fails when the
//! checked-in one differs from what the data gives.

use anyhow::Result;
use std::path::PathBuf;
use ztrs_import::stop_lines::{MeasureOptions, measure};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// CommonRoad files or folders (`*.solution.xml*` are ignored).
    #[arg(long, num_args = 1.., required = true)]
    commonroad: Vec<PathBuf>,
    /// The rule (TOML with a `[rule]` table).
    #[arg(long, default_value = "xtask/configs/stop-line-rule.toml")]
    rule: PathBuf,
    /// Import settings (its own stop-line table is not applied while measuring).
    #[arg(long, default_value = "xtask/configs/import.toml")]
    config: PathBuf,
    /// The table to write.
    #[arg(long, default_value = "xtask/configs/stop-lines.toml")]
    out: PathBuf,
    /// Compare with the table at `--out` instead of writing it; fail if they differ.
    #[arg(long)]
    check: bool,
}

pub(crate) fn run(args: Args) -> Result<()> {
    let options = MeasureOptions {
        commonroad: args.commonroad,
        rule: args.rule,
        config: args.config,
    };
    let measured = measure(&options, &crate::util::Bars)?;
    print!("{measured}");
    if args.check {
        measured.check(&args.out)?;
        println!(
            "{} is what the rule gives on these files",
            args.out.display()
        );
    } else {
        ztrs_scene::write_atomically(&args.out, measured.toml.as_bytes())?;
        println!("wrote {}", args.out.display());
    }
    Ok(())
}
