//! The body of `cargo xtask make-longtail`: [`make`] runs [`generate`] with progress
//! reported through [`ztrs_scene::Progress`] and refuses an empty result; once the caller has filled the
//! missing reference plans, [`write()`] saves the dataset and its summary beside it (`<out>.summary.json`:
//! [`LongtailSummary`]; `<out>.summary.md`: [`summary_markdown`]) and returns the [`Written`] report
//! that the command prints.
//!
//! What this module does not do: select the base scenes or plan the follow-up frames (the caller does,
//! as for any dataset), or check that the outputs may be overwritten (the driver does).

use crate::error::{Error, Result};
use crate::{Generated, LongtailConfig, LongtailSummary, generate};
use std::fmt::{self, Write as _};
use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_planner::PdmClosedConfig;
use ztrs_scene::Dataset;

/// The command line of a run, as its summary shows it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Invocation {
    /// The dataset of recorded scenes (`--dataset`).
    pub dataset: PathBuf,
    /// The long-tail dataset written (`--out`).
    pub out: PathBuf,
    /// The seed of every draw (`--seed`).
    pub seed: u64,
    /// The generator's settings (`--config`).
    pub config: PathBuf,
}

impl Invocation {
    /// `<out>.summary.json` and `<out>.summary.md`.
    #[must_use]
    pub fn summary_paths(&self) -> (PathBuf, PathBuf) {
        (
            self.out.with_extension("summary.json"),
            self.out.with_extension("summary.md"),
        )
    }
}

/// The long-tail scenes of the entries of `base` at `indices` ([`generate`]), one
/// progress step per base entry tried.
///
/// # Errors
/// [`Error::Empty`] when no scene could be made (with the skips per kind and reason); as
/// [`generate`].
pub fn make(
    base: &Dataset,
    indices: &[usize],
    config: &LongtailConfig,
    planner: &PdmClosedConfig,
    seed: u64,
    progress: &dyn ztrs_scene::Progress,
) -> Result<Generated> {
    let task = progress.task("long-tail scenes", indices.len() as u64);
    let generated = generate(base, indices, config, planner, seed, &|| task.advance(1));
    task.finish();
    let generated = generated?;
    if generated.dataset.is_empty() {
        return Err(Error::Empty {
            base_scenes: indices.len(),
            skipped: generated.summary.skipped,
        });
    }
    Ok(generated)
}

/// `<out>.summary.md`: the command line, the scenes made per kind (stage 1, stage 2, hidden objects)
/// and the skips per kind and reason.
#[must_use]
pub fn summary_markdown(summary: &LongtailSummary, run: &Invocation) -> String {
    let mut md = format!(
        "# Long-tail scenes\n\n`cargo xtask make-longtail --dataset {} --out {} --seed {} --config {}`: \
         {} base scenes tried.\n\n| kind | stage-1 scenes | stage-2 scenes | hidden objects |\n|---|---|---|---|\n",
        run.dataset.display(),
        run.out.display(),
        run.seed,
        run.config.display(),
        summary.tried
    );
    for (kind, n) in &summary.made {
        let _ = writeln!(
            md,
            "| {kind} | {n} | {} | {} |",
            summary.stage2.get(kind).unwrap_or(&0),
            summary.hidden.get(kind).unwrap_or(&0)
        );
    }
    let _ = writeln!(
        md,
        "\nFollow-up starts dropped (not free): {}.\n\n| kind | skipped because | scenes |\n|---|---|---|",
        summary.stage2_dropped
    );
    for (kind, reasons) in &summary.skipped {
        for (reason, n) in reasons {
            let _ = writeln!(md, "| {kind} | {reason} | {n} |");
        }
    }
    md
}

/// What `make-longtail` wrote; its `Display` is what the command prints (the summary's Markdown, then
/// the file written).
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// `<out>.summary.md`'s text.
    pub markdown: String,
    /// The long-tail dataset.
    pub out: PathBuf,
    /// Its entries (stage-1 and stage-2 scenes).
    pub entries: usize,
    /// Wall-clock seconds since the run started.
    pub seconds: f64,
}

impl fmt::Display for Written {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}wrote {} ({} entries) in {:.1} s",
            self.markdown,
            self.out.display(),
            self.entries,
            self.seconds
        )
    }
}

/// Saves `dataset` to `run.out` (creating its folder) and `summary` beside it as JSON and Markdown;
/// `started` is when the run began (for the report's seconds).
///
/// # Errors
/// [`Error::Folder`] when the output's folder cannot be made; [`Error::Scene`] when the dataset or the
/// summary cannot be written.
pub fn write(
    dataset: &Dataset,
    summary: &LongtailSummary,
    run: &Invocation,
    started: Instant,
) -> Result<Written> {
    if let Some(parent) = run.out.parent() {
        create_folder(parent)?;
    }
    dataset.save(&run.out)?;
    let (json, md_path) = run.summary_paths();
    ztrs_scene::files::write_json(&json, summary)?;
    let markdown = summary_markdown(summary, run);
    ztrs_scene::write_atomically(&md_path, markdown.as_bytes())?;
    Ok(Written {
        markdown,
        out: run.out.clone(),
        entries: dataset.len(),
        seconds: started.elapsed().as_secs_f64(),
    })
}

fn create_folder(path: &Path) -> Result<()> {
    std::fs::create_dir_all(path).map_err(|source| Error::Folder {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;
    use std::sync::Arc;
    use ztrs_scene::synthetic::{road_key, road_recording};

    fn run(out: &Path) -> Invocation {
        Invocation {
            dataset: PathBuf::from("base.ztrs"),
            out: out.to_path_buf(),
            seed: 7,
            config: PathBuf::from("longtail.toml"),
        }
    }

    #[test]
    fn the_markdown_lists_kinds_and_skips() {
        let summary = LongtailSummary {
            tried: 5,
            made: BTreeMap::from([("debris".to_string(), 2)]),
            stage2: BTreeMap::from([("debris".to_string(), 9)]),
            stage2_dropped: 3,
            hidden: BTreeMap::new(),
            skipped: BTreeMap::from([(
                "cut-in".to_string(),
                BTreeMap::from([("ego too slow".to_string(), 3)]),
            )]),
        };
        let md = summary_markdown(&summary, &run(Path::new("o/lt.ztrs")));
        assert_eq!(
            md,
            "# Long-tail scenes\n\n`cargo xtask make-longtail --dataset base.ztrs --out o/lt.ztrs --seed 7 \
             --config longtail.toml`: 5 base scenes tried.\n\n\
             | kind | stage-1 scenes | stage-2 scenes | hidden objects |\n|---|---|---|---|\n\
             | debris | 2 | 9 | 0 |\n\nFollow-up starts dropped (not free): 3.\n\n\
             | kind | skipped because | scenes |\n|---|---|---|\n| cut-in | ego too slow | 3 |\n"
        );
    }

    #[test]
    fn an_empty_result_is_an_error_with_the_skips() {
        // Every base scene's ego is slower than 100 m/s: nothing can be made.
        let mut base = Dataset::new();
        base.push_recording(Arc::new(road_recording()), vec![road_key(50), road_key(60)])
            .expect("base");
        let config = LongtailConfig::from_toml(
            "[scenes]\nmin_ego_speed_mps = 100.0\nmax_hidden = 4\nstride = 1\nmax_scenes = 0\n\
             [mix]\ndebris = 1.0\n\
             [stage2]\nanchor = \"reference\"\nlateral_m = [0.0]\nheading_deg = [0.0]\n\
             speed_factor = [1.0]\n",
            Path::new("<test>"),
        )
        .expect("config");
        let error = make(
            &base,
            &[0, 1],
            &config,
            &PdmClosedConfig::navsim(),
            0,
            &ztrs_scene::Silent,
        )
        .err()
        .expect("nothing made");
        let text = error.to_string();
        assert!(
            text.starts_with("no long-tail scene could be made from 2 base scenes: ")
                && text.contains("debris"),
            "{text}"
        );
    }

    #[test]
    fn written_outputs_read_back() {
        let dir = std::env::temp_dir().join(format!("ztrs-longtail-cmd-{}", std::process::id()));
        let out = dir.join("nested/lt.ztrs");
        let mut dataset = Dataset::new();
        dataset
            .push_recording(Arc::new(road_recording()), vec![road_key(50)])
            .expect("dataset");
        let summary = LongtailSummary {
            tried: 1,
            ..LongtailSummary::default()
        };
        let written = write(&dataset, &summary, &run(&out), Instant::now()).expect("written");
        assert_eq!(written.entries, 1);
        let (json, md) = run(&out).summary_paths();
        let back: LongtailSummary = ztrs_scene::files::read_json(&json).expect("summary");
        assert_eq!(back, summary);
        assert_eq!(
            std::fs::read_to_string(&md).expect("markdown"),
            written.markdown
        );
        assert_eq!(Dataset::load(&out).expect("dataset").len(), 1);
        let text = written.to_string();
        assert!(
            text.starts_with("# Long-tail scenes\n")
                && text.contains(&format!("wrote {} (1 entries) in ", out.display())),
            "{text}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
