//! A whole import into one dataset, as `cargo xtask import` runs it: the CommonRoad files under the
//! inputs ([`commonroad_files`]) imported in parallel and merged in sorted file order (so the dataset is
//! byte-identical for any thread count), then whole scenes read by another reader (the conformance
//! cases, [`Snapshot`]) stored after them, and the [`ImportSummary`] of what was seen (counts per data
//! group, skips by reason, the dataset's content hash).
//!
//! What this module does not do: read conformance cases (that is `ztrs-conformance`; the caller passes
//! the scenes), or write the dataset or the summary (the caller does, with `Dataset::save` and
//! `ztrs_scene::files::write_json`).

use crate::commonroad::{self, CommonRoadConfig};
use crate::error::{Error, Result};
use crate::report::{ImportReport, Skip};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;
use std::time::Instant;
use ztrs_scene::{Dataset, DatasetEntry, Progress, Scene};

/// The CommonRoad scenario files under `inputs` (`*.xml`, `*.xml.gz`), folders walked recursively in
/// sorted order (`ztrs_scene::files::collect_files`); `*.solution.*` files are left out, also when named
/// one by one (a shell glob).
///
/// # Errors
/// [`Error::File`] naming an input that does not exist or a folder that cannot be listed.
pub fn commonroad_files(inputs: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let files = ztrs_scene::files::collect_files(inputs, &|name: &str| {
        name.ends_with(".xml") || name.ends_with(".xml.gz")
    })?;
    Ok(files
        .into_iter()
        .filter(|p| {
            !p.file_name()
                .is_some_and(|n| n.to_string_lossy().contains(".solution."))
        })
        .collect())
}

/// A file read by another reader (a conformance case) for the dataset: a scene stored whole after the
/// recordings, or a file that holds none (a counted skip).
#[derive(Clone, Debug)]
pub enum Snapshot {
    /// A scene, counted as one file, one scene and one ego of `group`.
    Scene {
        /// The file it was read from (named when the dataset refuses it).
        path: PathBuf,
        /// The data group it is counted under (`conformance`).
        group: String,
        /// The scene.
        scene: Box<Scene>,
    },
    /// A file that holds no scene (a case of another kind): counted as a file read and a skip.
    Skipped(Skip),
}

/// What [`import`] imports.
#[derive(Clone, Debug)]
pub struct ImportOptions {
    /// CommonRoad files or folders ([`commonroad_files`]).
    pub commonroad: Vec<PathBuf>,
    /// Whole scenes stored after the recordings, in this order.
    pub snapshots: Vec<Snapshot>,
    /// The importer's settings.
    pub config: CommonRoadConfig,
    /// Count CommonRoad files that cannot be read as skips (`file-error`) instead of failing.
    pub skip_bad_files: bool,
}

impl ImportOptions {
    /// The recordings under `commonroad` with `config`, no snapshots, bad files refused.
    pub fn recordings(commonroad: Vec<PathBuf>, config: CommonRoadConfig) -> Self {
        ImportOptions {
            commonroad,
            snapshots: Vec::new(),
            config,
            skip_bad_files: false,
        }
    }
}

/// The counts of one data group.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupCounts {
    /// Files read.
    pub files: usize,
    /// Samples produced.
    pub scenes: usize,
    /// Distinct egos.
    pub egos: usize,
}

/// What an import saw: the JSON report beside the dataset (`<out>.import.json`); its [`Display`](fmt::Display)
/// is the summary the command prints.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportSummary {
    /// Files read (CommonRoad files and snapshot files).
    pub files: usize,
    /// Samples in the dataset.
    pub scenes: usize,
    /// Distinct egos.
    pub egos: usize,
    /// Skips by reason.
    pub skipped: BTreeMap<String, usize>,
    /// Counts per data group (`sind`, `ngsim`, ..., `conformance`).
    pub by_group: BTreeMap<String, GroupCounts>,
    /// `Dataset::content_hash` of the dataset.
    pub dataset_hash: String,
    /// Wall-clock seconds the import took.
    pub seconds: f64,
    /// Every skip.
    pub skips: Vec<Skip>,
}

impl fmt::Display for ImportSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "files: {}  scenes: {}  egos: {}  ({:.1} s)",
            self.files, self.scenes, self.egos, self.seconds
        )?;
        for (group, counts) in &self.by_group {
            writeln!(
                f,
                "  {group:<12} files {:>4}  scenes {:>6}  egos {:>5}",
                counts.files, counts.scenes, counts.egos
            )?;
        }
        if !self.skipped.is_empty() {
            writeln!(f, "skipped:")?;
            for (reason, n) in &self.skipped {
                writeln!(f, "  {reason:<26} {n}")?;
            }
        }
        Ok(())
    }
}

/// Imports the CommonRoad files of `options` (in parallel, merged in sorted file order), then its
/// snapshots, into one dataset; returns it with its summary. The dataset may be empty (the summary says
/// why).
///
/// # Errors
/// [`Error::File`] for an input that does not exist; [`Error::Failed`] listing every CommonRoad file
/// that could not be imported (unless `skip_bad_files`); [`Error::Scene`] naming the file when the
/// dataset refuses a sample (a duplicate id).
pub fn import(options: ImportOptions, progress: &dyn Progress) -> Result<(Dataset, ImportSummary)> {
    let start = Instant::now();
    let files = commonroad_files(&options.commonroad)?;
    let task = progress.task("import", files.len() as u64);
    let results: Vec<_> = files
        .par_iter()
        .map(|path| {
            let result = commonroad::import_file(path, &options.config);
            task.advance(1);
            result
        })
        .collect();
    task.finish();

    let mut dataset = Dataset::new();
    let mut report = ImportReport::default();
    let mut by_group: BTreeMap<String, GroupCounts> = BTreeMap::new();
    let mut failures = Vec::new();
    for (path, result) in files.iter().zip(results) {
        match result {
            Ok(file) => {
                let counts = by_group.entry(file.group.clone()).or_default();
                counts.files += 1;
                counts.scenes += file.report.scenes;
                counts.egos += file.report.egos;
                report.merge(file.report);
                dataset.push_cut(file.cut).map_err(|source| Error::Scene {
                    path: path.clone(),
                    source,
                })?;
            }
            Err(error) if options.skip_bad_files => {
                report.files += 1;
                report.skip(
                    &path.display().to_string(),
                    "file".into(),
                    "file-error",
                    error.to_string(),
                );
            }
            Err(error) => failures.push(error),
        }
    }
    if !failures.is_empty() {
        return Err(Error::Failed {
            files: files.len(),
            failures,
        });
    }

    for snapshot in options.snapshots {
        report.files += 1;
        match snapshot {
            Snapshot::Scene { path, group, scene } => {
                let counts = by_group.entry(group).or_default();
                counts.files += 1;
                counts.scenes += 1;
                counts.egos += 1;
                report.scenes += 1;
                report.egos += 1;
                dataset
                    .push(DatasetEntry {
                        scene: *scene,
                        previous: None,
                    })
                    .map_err(|source| Error::Scene { path, source })?;
            }
            Snapshot::Skipped(skip) => {
                report.skip(&skip.file, skip.element, &skip.reason, skip.detail);
            }
        }
    }
    let summary = ImportSummary {
        files: report.files,
        scenes: report.scenes,
        egos: report.egos,
        skipped: report.skipped,
        by_group,
        dataset_hash: dataset.content_hash()?,
        seconds: start.elapsed().as_secs_f64(),
        skips: report.skips,
    };
    Ok((dataset, summary))
}

#[cfg(test)]
mod tests {
    use super::*;
    use ztrs_testkit::{fixture, repo_root};

    fn config() -> CommonRoadConfig {
        CommonRoadConfig::from_toml_file(&repo_root().join("xtask/configs/import.toml")).unwrap()
    }

    /// The files of a folder walk come sorted, without solution files, and a solution file named by
    /// itself is left out too.
    #[test]
    fn commonroad_files_are_sorted_and_leave_out_solutions() {
        let dir = std::env::temp_dir().join(format!("ztrs-import-files-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("b")).unwrap();
        for name in [
            "b/z.xml.gz",
            "a.xml",
            "a.solution.xml",
            "notes.txt",
            "c.xml",
        ] {
            std::fs::write(dir.join(name), "").unwrap();
        }
        let files = commonroad_files(std::slice::from_ref(&dir)).unwrap();
        let names: Vec<_> = files
            .iter()
            .map(|p| p.strip_prefix(&dir).unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.xml", "b/z.xml.gz", "c.xml"]);
        let alone = commonroad_files(&[dir.join("a.solution.xml"), dir.join("notes.txt")]).unwrap();
        assert_eq!(
            alone,
            [dir.join("notes.txt")],
            "files as given, solutions left out"
        );
        let error = commonroad_files(&[dir.join("missing")]).unwrap_err();
        assert!(
            error.to_string().contains("no such file or folder"),
            "{error}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// The fixtures import into the groups the files belong to, snapshots come after them and count,
    /// and the summary reads back as it was written.
    #[test]
    fn an_import_counts_groups_snapshots_and_skips() {
        let commonroad = vec![fixture("commonroad")];
        let (recorded, _) = import(
            ImportOptions::recordings(commonroad.clone(), config()),
            &ztrs_scene::Silent,
        )
        .unwrap();
        let scene = recorded.scenes().next().unwrap().clone();
        let mut snapshot = scene.clone();
        snapshot.id = "snapshot/1".into();
        let options = ImportOptions {
            commonroad,
            snapshots: vec![
                Snapshot::Scene {
                    path: "case.json".into(),
                    group: "conformance".into(),
                    scene: Box::new(snapshot),
                },
                Snapshot::Skipped(Skip {
                    file: "ec.json".into(),
                    element: "case".into(),
                    reason: "not-a-scene-case".into(),
                    detail: "an EC case".into(),
                }),
            ],
            config: config(),
            skip_bad_files: false,
        };
        let (dataset, summary) = import(options.clone(), &ztrs_scene::Silent).unwrap();
        assert_eq!(dataset.len(), recorded.len() + 1);
        assert_eq!(summary.scenes, dataset.len());
        assert_eq!(summary.dataset_hash, dataset.content_hash().unwrap());
        let conformance = &summary.by_group["conformance"];
        assert_eq!(
            (conformance.files, conformance.scenes, conformance.egos),
            (1, 1, 1)
        );
        let recordings: usize = summary
            .by_group
            .iter()
            .filter(|(g, _)| *g != "conformance")
            .map(|(_, c)| c.files)
            .sum();
        assert_eq!(
            summary.files,
            recordings + 2,
            "the skipped snapshot is a file read"
        );
        assert_eq!(summary.skipped.get("not-a-scene-case"), Some(&1));
        let text = summary.to_string();
        assert!(text.starts_with(&format!(
            "files: {}  scenes: {}",
            summary.files, summary.scenes
        )));
        assert!(
            text.contains("  conformance  files    1  scenes      1  egos     1\n"),
            "{text}"
        );
        assert!(text.contains("skipped:\n"), "{text}");
        let json = serde_json::to_string(&summary).unwrap();
        assert_eq!(
            serde_json::from_str::<ImportSummary>(&json).unwrap(),
            summary
        );

        // The same scene id twice is refused, naming the snapshot's file.
        let mut twice = options;
        twice.snapshots = vec![Snapshot::Scene {
            path: "dup.json".into(),
            group: "conformance".into(),
            scene: Box::new(scene),
        }];
        let error = import(twice, &ztrs_scene::Silent).unwrap_err();
        assert!(error.to_string().starts_with("dup.json: "), "{error}");
    }

    /// A file that cannot be imported fails the import, listing it, or is a counted skip.
    #[test]
    fn bad_files_fail_or_are_skips() {
        let dir = std::env::temp_dir().join(format!("ztrs-import-bad-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("bad.xml"), "<html/>").unwrap();
        let mut options = ImportOptions::recordings(vec![dir.clone()], config());
        let error = import(options.clone(), &ztrs_scene::Silent).unwrap_err();
        let text = error.to_string();
        assert!(
            text.starts_with("1 of 1 files could not be imported (use --skip-bad-files")
                && text.contains("\n  ")
                && text.contains("bad.xml"),
            "{text}"
        );
        options.skip_bad_files = true;
        let (dataset, summary) = import(options, &ztrs_scene::Silent).unwrap();
        assert!(dataset.is_empty());
        assert_eq!(
            (summary.files, summary.skipped.get("file-error")),
            (1, Some(&1))
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
