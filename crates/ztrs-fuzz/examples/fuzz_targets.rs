//! Builds the fuzz fixtures from the repository's data-fixtures/ (the CommonRoad recordings, a small
//! dataset, vocabulary and reward table made from them, conformance cases), takes the first input of
//! each target from the fixed-seed stream of `Input::generate`, runs `check` on it and prints the
//! outcome per target: accepted (valid output), refused (a clear error), or a finding (the property
//! failed: a panic, a hang, a score outside [0, 1]). It returns an error on a finding, or when a
//! target has no input in the stream's first 1000.
//!
//! The fixtures' scratch files go to a folder of this process under the system's temporary folder,
//! removed at the end. Run it with `cargo run -p ztrs-fuzz --example fuzz_targets`.

use std::path::{Path, PathBuf};
use std::time::Duration;
use ztrs_fuzz::{Fixtures, Input, TARGETS, Verdict, check};

/// The stream of inputs to draw from.
const SEED: u64 = 0;
/// Generous, as the tests' limit: a debug build is slower than a release one.
const LIMIT: Duration = Duration::from_secs(30);

/// The first ancestor of this crate's folder that holds `data-fixtures/`.
fn repository_root() -> Result<PathBuf, Box<dyn std::error::Error>> {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|dir| dir.join("data-fixtures").is_dir())
        .map(Path::to_path_buf)
        .ok_or_else(|| "no data-fixtures folder above this crate".into())
}

/// Runs one input per target; the number of findings.
fn run(root: &Path, scratch: &Path) -> Result<usize, Box<dyn std::error::Error>> {
    let fixtures = Fixtures::load(root, scratch)?;
    let mut findings = 0;
    for target in TARGETS {
        // The first input of the stream that goes to this target.
        let Some((index, input)) = (0..1000)
            .map(|i| (i, Input::generate(SEED, i)))
            .find(|(_, input)| input.target == target)
        else {
            // Every target gets an input: the stream spreads them over the targets.
            return Err(format!("{target:?}: no input in the first 1000 of seed {SEED}").into());
        };
        let (bytes, extension) = fixtures.mutated(&input);
        println!(
            "{target:?}: input {index} of seed {SEED}, fixture file {}, {} mutation(s), {} bytes of .{extension}",
            input.file,
            input.mutations.len(),
            bytes.len()
        );
        match check(&fixtures, &input, LIMIT) {
            Ok(Verdict::Accepted(scored)) => {
                println!("  accepted: a valid output, {scored} scene(s) planned and scored");
            }
            Ok(Verdict::Refused(error)) => {
                // The scratch folder's name holds the process id: left out, so the output repeats.
                let error = error.replace(&scratch.display().to_string(), "<scratch>");
                let mut short: String = error.chars().take(160).collect();
                if short.len() < error.len() {
                    short.push_str(" ...");
                }
                println!("  refused with an error: {short}");
            }
            Err(finding) => {
                println!("  FINDING: {}", finding.what);
                findings += 1;
            }
        }
    }
    Ok(findings)
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = repository_root()?;
    let scratch = std::env::temp_dir().join(format!("ztrs-fuzz-example-{}", std::process::id()));
    let outcome = run(&root, &scratch);
    let _ = std::fs::remove_dir_all(&scratch);
    let findings = outcome?;
    if findings > 0 {
        return Err(format!("{findings} input(s) broke the property").into());
    }
    println!("every input gave a clear error or a valid output");
    Ok(())
}
