//! Shared helpers of the driver: progress bars, file discovery, atomic JSON output, and the command
//! lines that summaries print for people to reproduce a step.

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::fmt::Display;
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

/// Files under `inputs` (files as given, folders walked recursively, sorted) whose name satisfies `keep`.
pub(crate) fn collect_files(
    inputs: &[PathBuf],
    keep: &dyn Fn(&str) -> bool,
) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for input in inputs {
        if input.is_dir() {
            walk(input, keep, &mut out)?;
        } else if input.is_file() {
            out.push(input.clone());
        } else {
            anyhow::bail!("{}: no such file or folder", input.display());
        }
    }
    Ok(out)
}

/// The CommonRoad scenario files under `inputs` (`*.xml`, `*.xml.gz`; `*.solution.*` files are left
/// out, also when named one by one).
pub(crate) fn commonroad_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let files = collect_files(inputs, &|name: &str| {
        (name.ends_with(".xml") || name.ends_with(".xml.gz")) && !name.contains(".solution.")
    })?;
    // Solution files named one by one (a shell glob) are left out as in a folder walk.
    Ok(files
        .into_iter()
        .filter(|p| {
            !p.file_name()
                .is_some_and(|n| n.to_string_lossy().contains(".solution."))
        })
        .collect())
}

fn walk(dir: &Path, keep: &dyn Fn(&str) -> bool, out: &mut Vec<PathBuf>) -> Result<()> {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list folder", dir.display()))?
        .map(|e| e.map(|e| e.path()))
        .collect::<std::result::Result<_, _>>()
        .with_context(|| format!("{}: cannot list folder", dir.display()))?;
    entries.sort();
    for path in entries {
        if path.is_dir() {
            walk(&path, keep, out)?;
        } else if path.file_name().and_then(|n| n.to_str()).is_some_and(keep) {
            out.push(path);
        }
    }
    Ok(())
}

/// Writes pretty JSON atomically.
pub(crate) fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<()> {
    let mut bytes = serde_json::to_vec_pretty(value)?;
    bytes.push(b'\n');
    ztrs_scene::write_atomically(path, &bytes)?;
    Ok(())
}

/// The command line of one `cargo xtask` command (`build-vocab --dataset d.ztrs --k 256 ...`), built flag
/// by flag from typed settings and shown in summaries so that a step can be rerun by hand. Values are
/// written with `Display`, unquoted.
pub(crate) struct CommandLine {
    words: Vec<String>,
}

impl CommandLine {
    /// The command's name, without flags yet.
    pub(crate) fn new(command: &str) -> Self {
        CommandLine {
            words: vec![command.to_string()],
        }
    }

    /// `--name`, a flag without a value, when `include`.
    pub(crate) fn flag_if(mut self, name: &str, include: bool) -> Self {
        if include {
            self.words.push(format!("--{name}"));
        }
        self
    }

    /// `--name value`.
    pub(crate) fn value(self, name: &str, value: impl Display) -> Self {
        self.values(name, [value])
    }

    /// `--name v1 v2 ...`, a flag taking several values.
    pub(crate) fn values<T: Display>(
        mut self,
        name: &str,
        values: impl IntoIterator<Item = T>,
    ) -> Self {
        self.words.push(format!("--{name}"));
        self.words.extend(values.into_iter().map(|v| v.to_string()));
        self
    }

    /// `--name value` when `include` (e.g. when the value is not the command's default).
    pub(crate) fn value_if(self, name: &str, value: impl Display, include: bool) -> Self {
        if include {
            self.value(name, value)
        } else {
            self
        }
    }

    /// `--name value` when there is a value.
    pub(crate) fn value_if_some(self, name: &str, value: Option<impl Display>) -> Self {
        match value {
            Some(value) => self.value(name, value),
            None => self,
        }
    }
}

impl Display for CommandLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.words.join(" "))
    }
}

/// Test helpers shared by the driver's modules.
#[cfg(test)]
pub(crate) mod testing {
    use std::path::{Path, PathBuf};
    use ztrs_scene::Dataset;

    /// The repository root.
    pub(crate) fn root() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
    }

    /// The dataset of one fixture recording (`data-fixtures/commonroad/<rel>`), imported with the
    /// checked-in settings.
    #[allow(clippy::unwrap_used)]
    pub(crate) fn fixture_dataset(rel: &str) -> Dataset {
        let import = ztrs_import::commonroad::CommonRoadConfig::from_toml_file(
            &root().join("xtask/configs/import.toml"),
        )
        .unwrap();
        let file = ztrs_import::commonroad::import_file(
            &root().join("data-fixtures/commonroad").join(rel),
            &import,
        )
        .unwrap();
        let mut dataset = Dataset::new();
        dataset.push_cut(file.cut).unwrap();
        dataset
    }
}
