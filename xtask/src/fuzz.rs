//! `cargo xtask fuzz --minutes N`: the `ztrs-fuzz` harness run for a while, in child processes that
//! each hold an address-space limit (`ulimit -v`), so that an input that would allocate without bound
//! fails there instead of taking the machine down.
//!
//! Each worker (one per core by default) runs the inputs `w, w + workers, w + 2·workers, …` of the
//! seed's stream (`ztrs_fuzz::Input::generate`), printing a line per input. The parent reads the lines;
//! a worker that prints nothing for longer than the time limit is killed and its input reported as a
//! hang; one that dies (a failed allocation aborts it) is reported with its exit status; either way it
//! is restarted after that input. The summary (inputs tried per target, accepted, refused, findings)
//! goes to `--json` and the console; the command fails when anything was found.

use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::{BufRead as _, BufReader, Write as _};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use ztrs_fuzz::{Fixtures, Input, Verdict, check};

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

#[derive(Default, Serialize)]
struct Tally {
    inputs: usize,
    accepted: usize,
    refused: usize,
    /// Scenes of accepted inputs that were planned and scored (every score in [0, 1]).
    scenes_scored: usize,
}

#[derive(Serialize)]
struct Summary {
    seed: u64,
    minutes: f64,
    workers: usize,
    limit_s: f64,
    memory_mib: u64,
    inputs: usize,
    by_target: BTreeMap<String, Tally>,
    findings: Vec<String>,
    seconds: f64,
}

pub(crate) fn run(args: Args) -> Result<()> {
    if let Some(from) = args.worker_from {
        return worker(&args, from);
    }
    if !(args.minutes.is_finite() && args.minutes > 0.0 && args.minutes <= 24.0 * 60.0) {
        bail!(
            "--minutes {}: expected more than 0 and at most a day",
            args.minutes
        );
    }
    if !(args.limit_s.is_finite() && args.limit_s > 0.0) {
        bail!("--limit-s {}: expected a positive number", args.limit_s);
    }
    crate::util::prepare_outputs(&[], &[("--json", &args.json)])?;
    let workers = args.workers.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let deadline = Instant::now() + Duration::from_secs_f64(args.minutes * 60.0);
    let started = Instant::now();
    let bar = crate::util::progress((args.minutes * 60.0) as u64, "seconds fuzzed");
    let (sender, receiver) = mpsc::channel::<Event>();
    let handles: Vec<_> = (0..workers)
        .map(|w| {
            let sender = sender.clone();
            let args = WorkerArgs::of(&args, w as u64, workers as u64);
            std::thread::spawn(move || supervise(&args, deadline, &sender))
        })
        .collect();
    drop(sender);
    let mut summary = Summary {
        seed: args.seed,
        minutes: args.minutes,
        workers,
        limit_s: args.limit_s,
        memory_mib: args.memory_mib,
        inputs: 0,
        by_target: BTreeMap::new(),
        findings: Vec::new(),
        seconds: 0.0,
    };
    while let Ok(event) = receiver.recv() {
        bar.set_position(started.elapsed().as_secs());
        match event {
            Event::Done {
                target,
                accepted,
                scored,
            } => {
                summary.inputs += 1;
                let t = summary.by_target.entry(target).or_default();
                t.inputs += 1;
                t.scenes_scored += scored;
                if accepted {
                    t.accepted += 1;
                } else {
                    t.refused += 1;
                }
                bar.set_message(format!(
                    "{} inputs, {} findings",
                    summary.inputs,
                    summary.findings.len()
                ));
            }
            Event::Finding(text) => {
                bar.println(format!("finding: {text}"));
                summary.inputs += 1;
                summary.findings.push(text);
            }
        }
    }
    for h in handles {
        h.join()
            .map_err(|_| anyhow::anyhow!("a supervisor thread panicked"))??;
    }
    bar.finish_and_clear();
    summary.seconds = started.elapsed().as_secs_f64();
    crate::util::write_json(&args.json, &summary)?;
    println!(
        "fuzzed {:.1} min with {workers} workers (seed {}): {} inputs, {} findings",
        summary.seconds / 60.0,
        args.seed,
        summary.inputs,
        summary.findings.len()
    );
    for (target, t) in &summary.by_target {
        println!(
            "  {target:12} {:6} inputs: {:6} accepted ({} scenes scored), {:6} refused with an error",
            t.inputs, t.accepted, t.scenes_scored, t.refused
        );
    }
    for f in &summary.findings {
        println!("  finding: {f}");
    }
    println!("wrote {}", args.json.display());
    if !summary.findings.is_empty() {
        bail!("{} finding(s)", summary.findings.len());
    }
    Ok(())
}

/// What a worker reported.
enum Event {
    Done {
        target: String,
        accepted: bool,
        scored: usize,
    },
    Finding(String),
}

/// The settings a supervisor passes to its worker processes.
#[derive(Clone)]
struct WorkerArgs {
    seed: u64,
    first: u64,
    stride: u64,
    limit_s: f64,
    memory_mib: u64,
}

impl WorkerArgs {
    fn of(args: &Args, first: u64, stride: u64) -> Self {
        WorkerArgs {
            seed: args.seed,
            first,
            stride,
            limit_s: args.limit_s,
            memory_mib: args.memory_mib,
        }
    }
}

/// Runs worker processes for one stride of the stream until the deadline, restarting after an input
/// that hung or killed the worker.
fn supervise(args: &WorkerArgs, deadline: Instant, events: &mpsc::Sender<Event>) -> Result<()> {
    let exe = std::env::current_exe().context("the xtask executable")?;
    let mut next = args.first;
    while Instant::now() < deadline {
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(format!(
                "ulimit -v {} && exec \"$0\" \"$@\"",
                args.memory_mib * 1024
            ))
            .arg(&exe)
            .args(["fuzz", "--seed", &args.seed.to_string()])
            .args(["--limit-s", &args.limit_s.to_string()])
            .args(["--worker-from", &next.to_string()])
            .args(["--worker-stride", &args.stride.to_string()])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .context("starting a fuzz worker")?;
        let stdout = child.stdout.take().context("the worker's output")?;
        let (lines_tx, lines) = mpsc::channel::<String>();
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(stdout)
                .lines()
                .map_while(std::result::Result::ok)
            {
                if lines_tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut current: Option<u64> = None;
        let patience = Duration::from_secs_f64(args.limit_s + 30.0);
        let mut stopped_early = false;
        loop {
            if Instant::now() >= deadline {
                stopped_early = true;
                break;
            }
            match lines
                .recv_timeout(patience.min(deadline.saturating_duration_since(Instant::now())))
            {
                Ok(line) => {
                    let mut words = line.splitn(3, ' ');
                    let (kind, index, rest) =
                        (words.next(), words.next(), words.next().unwrap_or(""));
                    let index: Option<u64> = index.and_then(|i| i.parse().ok());
                    match (kind, index) {
                        (Some("start"), Some(i)) => current = Some(i),
                        (Some("accepted" | "refused"), Some(i)) => {
                            let mut rest = rest.split_whitespace();
                            let _ = events.send(Event::Done {
                                target: rest.next().unwrap_or("").to_string(),
                                accepted: kind == Some("accepted"),
                                scored: rest.next().and_then(|n| n.parse().ok()).unwrap_or(0),
                            });
                            next = i + args.stride;
                            current = None;
                        }
                        (Some("finding"), Some(i)) => {
                            let _ = events.send(Event::Finding(format!("input {i}: {rest}")));
                            next = i + args.stride;
                            current = None;
                        }
                        _ => {}
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if Instant::now() >= deadline {
                        stopped_early = true;
                        break;
                    }
                    if let Some(i) = current {
                        let _ = events.send(Event::Finding(format!(
                            "input {i}: {:?}: no answer in {:.0} s (a hang)",
                            Input::generate(args.seed, i),
                            patience.as_secs_f64()
                        )));
                        next = i + args.stride;
                    }
                    break;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        let _ = child.kill();
        let status = child.wait().context("waiting for a fuzz worker")?;
        let _ = reader.join();
        if !stopped_early && let Some(i) = current {
            // The worker died inside input i (an abort: a failed allocation under the memory limit).
            let _ = events.send(Event::Finding(format!(
                "input {i}: {:?}: the worker died ({status}; over {} MiB?)",
                Input::generate(args.seed, i),
                args.memory_mib
            )));
            next = i + args.stride;
        }
    }
    Ok(())
}

/// The worker: loads the fixtures and runs its inputs, one line each, until killed.
fn worker(args: &Args, from: u64) -> Result<()> {
    let scratch = std::env::temp_dir().join(format!("ztrs-fuzz-{}", std::process::id()));
    let fixtures = Fixtures::load(Path::new("."), &scratch)?;
    // Panics are findings, reported on stdout: the default hook's stderr report is noise here.
    std::panic::set_hook(Box::new(|_| {}));
    let limit = Duration::from_secs_f64(args.limit_s);
    let mut out = std::io::stdout().lock();
    let mut index = from;
    while args.worker_until.is_none_or(|u| index < u) {
        let input = Input::generate(args.seed, index);
        writeln!(out, "start {index}")?;
        out.flush()?;
        let line = match check(&fixtures, &input, limit) {
            Ok(Verdict::Accepted(scored)) => {
                format!("accepted {index} {:?} {scored}", input.target)
            }
            Ok(Verdict::Refused(_)) => format!("refused {index} {:?}", input.target),
            Err(finding) => format!("finding {index} {finding}"),
        };
        writeln!(out, "{line}")?;
        out.flush()?;
        index += args.worker_stride;
    }
    let _ = std::fs::remove_dir_all(&scratch);
    Ok(())
}
