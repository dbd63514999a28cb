//! Shared helpers of the driver: progress bars (`Bars`, the indicatif `ztrs_scene::Progress`), the
//! refusal of outputs that are inputs (`prepare_outputs`), the bounded number parsers of the flags,
//! and the error chain `main` prints.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

/// A progress bar with a count, a rate and an ETA (drawn only on a terminal).
pub(crate) fn progress(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    let style = ProgressStyle::with_template(&format!(
        "{{spinner}} {what} [{{bar:40}}] {{pos}}/{{len}} ({{per_sec}}, eta {{eta}}) {{msg}}"
    ))
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .progress_chars("=> ");
    bar.set_style(style);
    bar
}

/// Progress as bars on the terminal: the driver's [`ztrs_scene::Progress`] (one bar per task, drawn
/// only on a terminal, as [`progress`] draws them).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Bars;

struct Bar(ProgressBar);

impl ztrs_scene::Progress for Bars {
    fn task(&self, what: &str, len: u64) -> Box<dyn ztrs_scene::Task> {
        Box::new(Bar(progress(len, what)))
    }

    fn note(&self, line: &str) {
        println!("{line}");
    }
}

impl ztrs_scene::Task for Bar {
    fn advance(&self, n: u64) {
        self.0.inc(n);
    }
    fn message(&self, text: &str) {
        self.0.set_message(text.to_string());
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
    fn restart(&self, len: u64, done: u64) {
        self.0.set_length(len);
        self.0.set_position(done);
        self.0.reset_eta();
    }
    fn note(&self, line: &str) {
        self.0.println(line);
    }
}

/// The (flag, path) pairs of the optional inputs or outputs that were given, for [`prepare_outputs`].
pub(crate) fn given<'a>(optional: &[(&'a str, &'a Option<PathBuf>)]) -> Vec<(&'a str, &'a Path)> {
    optional
        .iter()
        .filter_map(|&(flag, p)| p.as_deref().map(|p| (flag, p)))
        .collect()
}

/// Before any work: refuses an output that would replace one of the command's inputs (the same path,
/// or a link — symbolic or hard — to the same file), and creates the folder each output goes into.
/// `inputs` and `outputs` are (flag, path) pairs, named in the error; inputs that do not exist are
/// skipped here (reading them fails with its own message).
pub(crate) fn prepare_outputs(inputs: &[(&str, &Path)], outputs: &[(&str, &Path)]) -> Result<()> {
    use std::os::unix::fs::MetadataExt;
    let identity = |p: &Path| std::fs::metadata(p).ok().map(|m| (m.dev(), m.ino()));
    let known: Vec<(&str, &Path, (u64, u64))> = inputs
        .iter()
        .filter_map(|&(flag, p)| identity(p).map(|id| (flag, p, id)))
        .collect();
    for &(flag, out) in outputs {
        if let Some(id) = identity(out)
            && let Some((input_flag, input, _)) = known.iter().find(|k| k.2 == id)
        {
            anyhow::bail!(
                "{flag} {} is the input {input_flag} {}: writing it would destroy the input (choose \
                 another output path)",
                out.display(),
                input.display()
            );
        }
        if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty())
            && !parent.is_dir()
        {
            std::fs::create_dir_all(parent).with_context(|| {
                format!(
                    "{flag} {}: cannot create the folder {}",
                    out.display(),
                    parent.display()
                )
            })?;
        }
    }
    Ok(())
}

/// An error and its causes, each said once (`ztrs_scene::error_chain`).
pub(crate) fn error_chain(error: &anyhow::Error) -> String {
    ztrs_scene::error_chain(error.as_ref())
}

/// The most worker threads a command accepts (more would only spawn threads that wait).
pub(crate) const MAX_THREADS: usize = 1024;

/// `--threads`: 1 … [`MAX_THREADS`], refused before any work.
pub(crate) fn parse_threads(text: &str) -> std::result::Result<usize, String> {
    parse_bounded(text, 1, MAX_THREADS)
}

/// `--repeats`: 1 … 1000.
pub(crate) fn parse_repeats(text: &str) -> std::result::Result<usize, String> {
    parse_bounded(text, 1, 1000)
}

/// A whole number in `lo ..= hi`.
pub(crate) fn parse_bounded(
    text: &str,
    lo: usize,
    hi: usize,
) -> std::result::Result<usize, String> {
    let n: usize = text
        .trim()
        .parse()
        .map_err(|_| format!("`{text}` is not a whole number ({lo} to {hi})"))?;
    if (lo..=hi).contains(&n) {
        Ok(n)
    } else {
        Err(format!("{n} is outside {lo} to {hi}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_that_is_an_input_is_refused_and_folders_are_made() -> Result<()> {
        let dir = std::env::temp_dir().join(format!("ztrs-outputs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir)?;
        let input = dir.join("d.ztrs");
        std::fs::write(&input, b"dataset")?;
        let symlink = dir.join("link.ztrs");
        std::os::unix::fs::symlink(&input, &symlink)?;
        let hard = dir.join("hard.ztrs");
        std::fs::hard_link(&input, &hard)?;
        let dotted = dir.join(".").join("d.ztrs");
        for out in [&input, &symlink, &hard, &dotted] {
            let err = prepare_outputs(&[("--dataset", &input)], &[("--out", out)])
                .expect_err("an input as output")
                .to_string();
            assert!(err.contains("--out") && err.contains("--dataset"), "{err}");
        }
        assert_eq!(std::fs::read(&input)?, b"dataset", "the input is untouched");
        let nested = dir.join("a/b/out.rwd");
        prepare_outputs(&[("--dataset", &input)], &[("--out", &nested)])?;
        assert!(dir.join("a/b").is_dir(), "the output's folder is made");
        // A missing input is left to the reader's own error.
        prepare_outputs(
            &[("--dataset", &dir.join("missing"))],
            &[("--out", &nested)],
        )?;
        let _ = std::fs::remove_dir_all(&dir);
        Ok(())
    }

    #[test]
    fn an_os_error_is_printed_once() {
        let missing = Path::new("/nonexistent/ztrs/d.ztrs");
        let error = anyhow::Error::from(ztrs_scene::Dataset::load(missing).unwrap_err())
            .context("loading the dataset");
        let text = error_chain(&error);
        assert_eq!(text.matches("os error 2").count(), 1, "{text}");
        assert!(
            text.starts_with("loading the dataset: ") && text.contains("d.ztrs"),
            "{text}"
        );
    }

    #[test]
    fn thread_and_repeat_counts_are_bounded() {
        assert_eq!(parse_threads("2"), Ok(2));
        for bad in ["0", "100000", "-1", "two", ""] {
            assert!(parse_threads(bad).is_err(), "{bad}");
        }
        assert!(parse_repeats("0").is_err());
        assert_eq!(parse_repeats("5"), Ok(5));
    }
}
