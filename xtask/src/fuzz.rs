//! `cargo xtask fuzz --minutes N`: the `ztrs-fuzz` harness run for a while in worker processes, each
//! under an address-space limit (`ztrs_fuzz::supervise`, whose module doc has the rules); the workers
//! are this executable again with the hidden `--worker-*` flags (`ztrs_fuzz::work`). The summary goes
//! to `--json` and the console; the command fails when anything was found.

use anyhow::{Context, Result, bail};
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use ztrs_fuzz::{Fixtures, FuzzOptions, WorkerStart, supervise, work};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// How long to fuzz (minutes, wall clock).
    #[arg(long, default_value_t = 1.0)]
    minutes: f64,
    /// The seed of the input stream (the same seed gives the same inputs on any machine).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker processes (default: one per core).
    #[arg(long, value_parser = crate::util::parse_threads)]
    workers: Option<usize>,
    /// The time one input may take, seconds.
    #[arg(long, default_value_t = 20.0)]
    limit_s: f64,
    /// Address space per worker, MiB.
    #[arg(long, default_value_t = 4096)]
    memory_mib: u64,
    /// The summary.
    #[arg(long, default_value = "out/fuzz/summary.json")]
    json: PathBuf,
    /// Internal: run as a worker from this input index.
    #[arg(long, hide = true)]
    worker_from: Option<u64>,
    /// Internal: a worker's stride.
    #[arg(long, hide = true, default_value_t = 1)]
    worker_stride: u64,
    /// Internal: a worker stops at this index.
    #[arg(long, hide = true)]
    worker_until: Option<u64>,
}

/// `cargo xtask fuzz`.
pub(crate) fn run(args: Args) -> Result<()> {
    if let Some(from) = args.worker_from {
        return worker(&args, from);
    }
    let options = FuzzOptions {
        seed: args.seed,
        minutes: args.minutes,
        workers: args.workers,
        limit_s: args.limit_s,
        memory_mib: args.memory_mib,
    };
    options.check()?;
    crate::util::prepare_outputs(&[], &[("--json", &args.json)])?;
    let exe = std::env::current_exe().context("the xtask executable")?;
    let command = |start: &WorkerStart| -> Vec<OsString> {
        let mut argv: Vec<OsString> = vec![exe.clone().into(), "fuzz".into()];
        for (flag, value) in [
            ("--seed", start.seed.to_string()),
            ("--limit-s", start.limit_s.to_string()),
            ("--worker-from", start.from.to_string()),
            ("--worker-stride", start.stride.to_string()),
        ] {
            argv.extend([flag.into(), value.into()]);
        }
        argv
    };
    let summary = supervise(&options, &command, &crate::util::Bars)?;
    ztrs_scene::files::write_json(&args.json, &summary)?;
    println!("{summary}");
    println!("wrote {}", args.json.display());
    if !summary.findings.is_empty() {
        bail!("{} finding(s)", summary.findings.len());
    }
    Ok(())
}

/// A worker process: loads the fixtures and runs its inputs until killed (or `--worker-until`).
fn worker(args: &Args, from: u64) -> Result<()> {
    let scratch = std::env::temp_dir().join(format!("ztrs-fuzz-{}", std::process::id()));
    let fixtures = Fixtures::load(Path::new("."), &scratch)?;
    // Panics are findings, reported on stdout: the default hook's stderr report is noise here.
    std::panic::set_hook(Box::new(|_| {}));
    let start = WorkerStart {
        seed: args.seed,
        limit_s: args.limit_s,
        from,
        stride: args.worker_stride,
    };
    work(
        &fixtures,
        &start,
        args.worker_until,
        &mut std::io::stdout().lock(),
    )?;
    let _ = std::fs::remove_dir_all(&scratch);
    Ok(())
}
