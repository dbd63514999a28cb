//! The long fuzz run (`cargo xtask fuzz --minutes N`): [`supervise`] runs the harness in child
//! processes that each hold an address-space limit (`ulimit -v`), so that an input that would allocate
//! without bound fails there instead of taking the machine down; [`work`] is what each child runs.
//!
//! Each worker (one per core by default) runs the inputs `w, w + workers, w + 2·workers, …` of the
//! seed's stream ([`Input::generate`]), printing a line per input (the protocol below). The supervisor
//! reads the lines; a worker that prints nothing for longer than the time limit (plus 30 s of slack) is
//! killed and its input reported as a hang; one that dies (a failed allocation aborts it) is reported
//! with its exit status; either way it is restarted after that input. The [`Summary`] counts inputs
//! tried per target, accepted, refused, and lists the findings.
//!
//! The caller says how to start a worker ([`WorkerStart`] → its argument vector): the supervisor does
//! not know its own executable. Protocol, one line per event on the worker's stdout:
//! `start <index>`, then `accepted <index> <target> <scenes scored>`, `refused <index> <target>` or
//! `finding <index> <what>`.

use crate::{Error, Fixtures, Input, Verdict, check};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::fmt;
use std::io::{BufRead as _, BufReader, Write};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// How long, how many workers, and the bounds on each input.
#[derive(Clone, Debug, PartialEq)]
pub struct FuzzOptions {
    /// The seed of the input stream.
    pub seed: u64,
    /// How long to fuzz, minutes of wall clock (more than 0, at most a day).
    pub minutes: f64,
    /// Worker processes (`None`: one per core).
    pub workers: Option<usize>,
    /// The time one input may take, seconds (positive).
    pub limit_s: f64,
    /// Address space per worker, MiB.
    pub memory_mib: u64,
}

impl FuzzOptions {
    /// Checks the options (the errors name the flags of `cargo xtask fuzz`).
    ///
    /// # Errors
    /// [`Error::Argument`] for minutes outside (0, one day] or a limit that is not a positive number.
    pub fn check(&self) -> Result<(), Error> {
        if !(self.minutes.is_finite() && self.minutes > 0.0 && self.minutes <= 24.0 * 60.0) {
            return Err(Error::Argument {
                field: "--minutes".into(),
                value: self.minutes.to_string(),
                reason: "expected more than 0 and at most a day".into(),
            });
        }
        if !(self.limit_s.is_finite() && self.limit_s > 0.0) {
            return Err(Error::Argument {
                field: "--limit-s".into(),
                value: self.limit_s.to_string(),
                reason: "expected a positive number".into(),
            });
        }
        Ok(())
    }
}

/// Where a worker process starts: its inputs are `from, from + stride, …` of `seed`'s stream, each
/// with `limit_s` seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorkerStart {
    /// The seed of the stream.
    pub seed: u64,
    /// Seconds one input may take.
    pub limit_s: f64,
    /// The first input index.
    pub from: u64,
    /// The step between its inputs (the number of workers).
    pub stride: u64,
}

/// The argument vector (program first) that starts a worker process running [`work`] from a
/// [`WorkerStart`]; the supervisor runs it under `sh -c 'ulimit -v …'`.
pub type WorkerCommand<'a> = dyn Fn(&WorkerStart) -> Vec<OsString> + Sync + 'a;

/// The inputs of one target.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tally {
    /// Inputs that ended (accepted or refused).
    pub inputs: usize,
    /// Read into valid output.
    pub accepted: usize,
    /// Refused with an error.
    pub refused: usize,
    /// Scenes of accepted inputs that were planned and scored (every score in [0, 1]).
    pub scenes_scored: usize,
}

/// The summary of a run (`--json`); `Display` gives the lines the command prints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Summary {
    /// The seed of the stream.
    pub seed: u64,
    /// Minutes asked for.
    pub minutes: f64,
    /// Worker processes.
    pub workers: usize,
    /// Seconds one input could take.
    pub limit_s: f64,
    /// Address space per worker, MiB.
    pub memory_mib: u64,
    /// Inputs tried (ended or found).
    pub inputs: usize,
    /// The inputs that ended, per target.
    pub by_target: BTreeMap<String, Tally>,
    /// `input <index>: <what>`, in the order they came.
    pub findings: Vec<String>,
    /// Wall-clock seconds.
    pub seconds: f64,
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "fuzzed {:.1} min with {} workers (seed {}): {} inputs, {} findings",
            self.seconds / 60.0,
            self.workers,
            self.seed,
            self.inputs,
            self.findings.len()
        )?;
        for (target, t) in &self.by_target {
            write!(
                f,
                "\n  {target:12} {:6} inputs: {:6} accepted ({} scenes scored), {:6} refused with an error",
                t.inputs, t.accepted, t.scenes_scored, t.refused
            )?;
        }
        for finding in &self.findings {
            write!(f, "\n  finding: {finding}")?;
        }
        Ok(())
    }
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

/// Runs worker processes until `options.minutes` have passed and tallies what they report; progress
/// is the seconds fuzzed, with the running counts as its message.
///
/// # Errors
/// As [`FuzzOptions::check`]; [`Error::Worker`] when a worker cannot be started or waited for.
pub fn supervise(
    options: &FuzzOptions,
    worker: &WorkerCommand<'_>,
    progress: &dyn ztrs_scene::Progress,
) -> Result<Summary, Error> {
    options.check()?;
    let workers = options.workers.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(std::num::NonZeroUsize::get)
            .unwrap_or(1)
    });
    let started = Instant::now();
    let deadline = started + Duration::from_secs_f64(options.minutes * 60.0);
    let task = progress.task("seconds fuzzed", (options.minutes * 60.0) as u64);
    let mut summary = Summary {
        seed: options.seed,
        minutes: options.minutes,
        workers,
        limit_s: options.limit_s,
        memory_mib: options.memory_mib,
        inputs: 0,
        by_target: BTreeMap::new(),
        findings: Vec::new(),
        seconds: 0.0,
    };
    let (sender, receiver) = mpsc::channel::<Event>();
    let results = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                let sender = sender.clone();
                let start = WorkerStart {
                    seed: options.seed,
                    limit_s: options.limit_s,
                    from: w as u64,
                    stride: workers as u64,
                };
                let memory_mib = options.memory_mib;
                scope.spawn(move || run_stride(start, memory_mib, worker, deadline, &sender))
            })
            .collect();
        drop(sender);
        let mut shown = 0;
        while let Ok(event) = receiver.recv() {
            let elapsed = started.elapsed().as_secs();
            task.advance(elapsed.saturating_sub(shown));
            shown = shown.max(elapsed);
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
                    task.message(&format!(
                        "{} inputs, {} findings",
                        summary.inputs,
                        summary.findings.len()
                    ));
                }
                Event::Finding(text) => {
                    task.message(&format!("finding: {text}"));
                    summary.inputs += 1;
                    summary.findings.push(text);
                }
            }
        }
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(Error::Worker {
                        what: "a supervisor thread".into(),
                        source: std::io::Error::other("it panicked"),
                    })
                })
            })
            .collect::<Vec<_>>()
    });
    task.finish();
    for result in results {
        result?;
    }
    summary.seconds = started.elapsed().as_secs_f64();
    Ok(summary)
}

fn worker_error(what: &str) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Worker {
        what: what.into(),
        source,
    }
}

/// Runs worker processes for one stride of the stream until the deadline, restarting after an input
/// that hung or killed the worker.
fn run_stride(
    start: WorkerStart,
    memory_mib: u64,
    worker: &WorkerCommand<'_>,
    deadline: Instant,
    events: &mpsc::Sender<Event>,
) -> Result<(), Error> {
    let mut next = start.from;
    while Instant::now() < deadline {
        let argv = worker(&WorkerStart {
            from: next,
            ..start
        });
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(format!(
                "ulimit -v {} && exec \"$0\" \"$@\"",
                memory_mib * 1024
            ))
            .args(&argv)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .map_err(worker_error("starting a fuzz worker"))?;
        let stdout = child.stdout.take().ok_or_else(|| Error::Worker {
            what: "the worker's output".into(),
            source: std::io::Error::other("not captured"),
        })?;
        let (lines_tx, lines) = mpsc::channel::<String>();
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if lines_tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut current: Option<u64> = None;
        let patience = Duration::from_secs_f64(start.limit_s + 30.0);
        let mut stopped_early = false;
        loop {
            if Instant::now() >= deadline {
                stopped_early = true;
                break;
            }
            match lines
                .recv_timeout(patience.min(deadline.saturating_duration_since(Instant::now())))
            {
                Ok(line) => match parse_line(&line) {
                    Some(Line::Start(i)) => current = Some(i),
                    Some(Line::Ended(i, event)) => {
                        let _ = events.send(event);
                        next = i + start.stride;
                        current = None;
                    }
                    None => {}
                },
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if Instant::now() >= deadline {
                        stopped_early = true;
                        break;
                    }
                    if let Some(i) = current {
                        let _ = events.send(Event::Finding(format!(
                            "input {i}: {:?}: no answer in {:.0} s (a hang)",
                            Input::generate(start.seed, i),
                            patience.as_secs_f64()
                        )));
                        next = i + start.stride;
                    }
                    break;
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
        let _ = child.kill();
        let status = child
            .wait()
            .map_err(worker_error("waiting for a fuzz worker"))?;
        let _ = reader.join();
        if !stopped_early && let Some(i) = current {
            // The worker died inside input i (an abort: a failed allocation under the memory limit).
            let _ = events.send(Event::Finding(format!(
                "input {i}: {:?}: the worker died ({status}; over {memory_mib} MiB?)",
                Input::generate(start.seed, i),
            )));
            next = i + start.stride;
        }
    }
    Ok(())
}

/// One line of the protocol.
enum Line {
    Start(u64),
    Ended(u64, Event),
}

fn parse_line(line: &str) -> Option<Line> {
    let mut words = line.splitn(3, ' ');
    let (kind, index, rest) = (words.next()?, words.next()?, words.next().unwrap_or(""));
    let index: u64 = index.parse().ok()?;
    match kind {
        "start" => Some(Line::Start(index)),
        "accepted" | "refused" => {
            let mut rest = rest.split_whitespace();
            Some(Line::Ended(
                index,
                Event::Done {
                    target: rest.next().unwrap_or("").to_string(),
                    accepted: kind == "accepted",
                    scored: rest.next().and_then(|n| n.parse().ok()).unwrap_or(0),
                },
            ))
        }
        "finding" => Some(Line::Ended(
            index,
            Event::Finding(format!("input {index}: {rest}")),
        )),
        _ => None,
    }
}

/// The worker: runs the inputs `start.from, start.from + start.stride, …` (up to `until`, or until
/// killed), one protocol line each to `out`, flushed. A panic is a finding; a process running this
/// should silence the default panic hook, whose report to stderr is noise here.
///
/// # Errors
/// An error writing to `out`.
pub fn work(
    fixtures: &Fixtures,
    start: &WorkerStart,
    until: Option<u64>,
    out: &mut dyn Write,
) -> std::io::Result<()> {
    let limit = Duration::from_secs_f64(start.limit_s);
    let mut index = start.from;
    while until.is_none_or(|u| index < u) {
        let input = Input::generate(start.seed, index);
        writeln!(out, "start {index}")?;
        out.flush()?;
        let line = match check(fixtures, &input, limit) {
            Ok(Verdict::Accepted(scored)) => {
                format!("accepted {index} {:?} {scored}", input.target)
            }
            Ok(Verdict::Refused(_)) => format!("refused {index} {:?}", input.target),
            Err(finding) => format!("finding {index} {finding}"),
        };
        writeln!(out, "{line}")?;
        out.flush()?;
        index += start.stride;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(minutes: f64, workers: usize) -> FuzzOptions {
        FuzzOptions {
            seed: 3,
            minutes,
            workers: Some(workers),
            limit_s: 5.0,
            memory_mib: 4096,
        }
    }

    #[test]
    fn options_out_of_range_are_refused_naming_the_flag() {
        let text = options(0.0, 1)
            .check()
            .expect_err("zero minutes")
            .to_string();
        assert_eq!(text, "--minutes 0: expected more than 0 and at most a day");
        let mut o = options(1.0, 1);
        o.limit_s = f64::NAN;
        let text = o.check().expect_err("NaN limit").to_string();
        assert_eq!(text, "--limit-s NaN: expected a positive number");
        assert!(options(24.0 * 60.0, 1).check().is_ok());
    }

    #[test]
    fn protocol_lines_parse() {
        assert!(matches!(parse_line("start 7"), Some(Line::Start(7))));
        let Some(Line::Ended(
            9,
            Event::Done {
                target,
                accepted: true,
                scored: 2,
            },
        )) = parse_line("accepted 9 Table 2")
        else {
            panic!("an accepted line");
        };
        assert_eq!(target, "Table");
        assert!(matches!(
            parse_line("refused 4 Vocabulary"),
            Some(Line::Ended(
                4,
                Event::Done {
                    accepted: false,
                    scored: 0,
                    ..
                }
            ))
        ));
        let Some(Line::Ended(5, Event::Finding(text))) = parse_line("finding 5 panic: boom") else {
            panic!("a finding line");
        };
        assert_eq!(text, "input 5: panic: boom");
        assert!(parse_line("noise").is_none());
        assert!(parse_line("start x").is_none());
    }

    /// Fake workers (shell scripts): each answers its first input, then dies inside the next one.
    #[test]
    fn workers_are_tallied_and_a_dead_worker_is_a_finding_and_restarted() {
        let script = |start: &WorkerStart| -> Vec<OsString> {
            let (i, j) = (start.from, start.from + start.stride);
            let kind = if i % 2 == 0 { "accepted" } else { "refused" };
            vec![
                "sh".into(),
                "-c".into(),
                format!(
                    "echo start {i}; echo {kind} {i} Table 1; echo start {j}; sleep 0.2; exit 3"
                )
                .into(),
            ]
        };
        let summary =
            supervise(&options(0.02, 2), &script, &ztrs_scene::Silent).expect("a summary");
        assert_eq!(summary.workers, 2);
        let table = summary.by_target.get("Table").expect("the Table tally");
        assert_eq!(table.inputs, table.accepted + table.refused);
        assert!(table.accepted > 0 && table.refused > 0, "{summary:?}");
        assert_eq!(summary.inputs, table.inputs + summary.findings.len());
        assert!(!summary.findings.is_empty());
        assert!(
            summary
                .findings
                .iter()
                .all(|f| f.contains("the worker died") && f.contains("over 4096 MiB?")),
            "{summary:?}"
        );
        // Each restart begins after the input that killed the worker: no index is answered twice.
        let mut indices: Vec<&str> = summary
            .findings
            .iter()
            .filter_map(|f| f.split(':').next())
            .collect();
        let n = indices.len();
        indices.sort_unstable();
        indices.dedup();
        assert_eq!(indices.len(), n, "{summary:?}");
        let text = summary.to_string();
        assert!(
            text.starts_with("fuzzed 0.0 min with 2 workers (seed 3): "),
            "{text}"
        );
        assert!(text.contains("\n  Table        "), "{text}");
        let back: Summary =
            serde_json::from_str(&serde_json::to_string(&summary).expect("json")).expect("read");
        assert_eq!(back, summary);
    }
}
