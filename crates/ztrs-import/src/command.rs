//! `import`: CommonRoad files and conformance cases into one dataset file, with its summary beside it
//! (`<out>.import.json`, [`ImportSummary`]). The conformance cases are read by `ztrs-conformance` (the
//! one reader of their files) and become snapshots: scene cases are stored whole, cases of another
//! kind are counted skips (`not-a-scene-case`).

use crate::{Error, ImportOptions, ImportSummary, Result, Skip, Snapshot};
use std::fmt;
use std::path::PathBuf;
use ztrs_scene::Progress;

/// What `import` is asked.
#[derive(Clone, Debug)]
pub struct ImportCommand {
    /// CommonRoad files (as listed by [`crate::commonroad_files`]).
    pub commonroad: Vec<PathBuf>,
    /// Conformance-suite folders or files.
    pub conformance: Vec<PathBuf>,
    /// The dataset file to write.
    pub out: PathBuf,
    /// Import settings (TOML with a `[commonroad]` table).
    pub config: PathBuf,
    /// The summary to write.
    pub report: PathBuf,
    /// Count files that cannot be read as skips instead of failing.
    pub skip_bad_files: bool,
}

/// What `import` wrote; its `Display` is what the command prints.
#[derive(Clone, Debug)]
pub struct Imported {
    /// The summary written.
    pub summary: ImportSummary,
    /// The dataset written, and its scenes.
    pub out: PathBuf,
    /// Scenes in it.
    pub scenes: usize,
    /// The summary's file.
    pub report: PathBuf,
}

impl fmt::Display for Imported {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}wrote {} ({} scenes) and {}",
            self.summary,
            self.out.display(),
            self.scenes,
            self.report.display()
        )
    }
}

/// Runs `import` (module doc); nothing is written when no scene is imported.
///
/// # Errors
/// [`Error::Empty`] when no scene is imported; the config's, the readers' and the files' errors.
pub fn run(options: &ImportCommand, progress: &dyn Progress) -> Result<Imported> {
    let import = ImportOptions {
        commonroad: options.commonroad.clone(),
        config: crate::commonroad::CommonRoadConfig::from_toml_file(&options.config)?,
        snapshots: conformance_snapshots(&options.conformance)?,
        skip_bad_files: options.skip_bad_files,
    };
    let (dataset, summary) = crate::import(import, progress)?;
    if dataset.is_empty() {
        return Err(Error::Empty {
            summary: summary.to_string(),
            files: summary.files,
            out: options.out.clone(),
        });
    }
    dataset.save(&options.out)?;
    ztrs_scene::files::write_json(&options.report, &summary)?;
    Ok(Imported {
        summary,
        out: options.out.clone(),
        scenes: dataset.len(),
        report: options.report.clone(),
    })
}

/// The scene cases under `inputs` as snapshots for the dataset; a case of another kind is a counted
/// skip (`not-a-scene-case`).
///
/// # Errors
/// [`Error::Conformance`] for a case that cannot be read.
pub fn conformance_snapshots(inputs: &[PathBuf]) -> Result<Vec<Snapshot>> {
    let mut snapshots = Vec::new();
    for path in ztrs_conformance::list_cases(inputs)? {
        snapshots.push(match ztrs_conformance::read_case_scene(&path) {
            Ok(scene) => Snapshot::Scene {
                path,
                group: "conformance".into(),
                scene: Box::new(scene),
            },
            Err(ztrs_conformance::Error::Invalid { field, reason, .. }) if field == "format" => {
                Snapshot::Skipped(Skip {
                    file: path.display().to_string(),
                    element: "case".into(),
                    reason: "not-a-scene-case".into(),
                    detail: reason,
                })
            }
            Err(error) => return Err(error.into()),
        });
    }
    Ok(snapshots)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fixture cases: scene cases become snapshots, the EC cases counted skips.
    #[test]
    fn conformance_cases_become_snapshots_or_skips() {
        let snapshots = conformance_snapshots(&[ztrs_testkit::fixture("conformance")])
            .expect("the fixture cases");
        let scenes = snapshots
            .iter()
            .filter(|s| matches!(s, Snapshot::Scene { group, .. } if group == "conformance"))
            .count();
        assert!(scenes > 0, "scene cases");
        assert!(scenes < snapshots.len(), "EC cases too");
        assert!(snapshots.iter().all(|s| match s {
            Snapshot::Skipped(skip) => skip.reason == "not-a-scene-case",
            Snapshot::Scene { .. } => true,
        }));
    }
}
