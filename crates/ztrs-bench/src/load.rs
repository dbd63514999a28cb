//! `bench load`: seconds to load a dataset file, per 1000 scenes. The dataset is the scenes of a
//! folder of conformance cases repeated under new ids (`<id>#<copy>`) until it has at least the
//! number asked for, saved once to a scratch folder and loaded `repeats` times.

use crate::{Error, Result, best_of};
use std::fmt;
use std::path::{Path, PathBuf};
use ztrs_scene::{Dataset, DatasetEntry};

/// What to measure.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Options {
    /// The folder (or files) of scene cases whose scenes make up the dataset.
    pub cases: PathBuf,
    /// Scenes in the dataset (at least).
    pub scenes: usize,
    /// Timed loads (the best counts).
    pub repeats: usize,
    /// Where the dataset file is written: a folder `ztrs-bench-load-<pid>` is made in it and removed
    /// after the loads.
    pub scratch: PathBuf,
}

/// The figures of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Scenes in the dataset.
    pub scenes: usize,
    /// Size of the dataset file, bytes.
    pub bytes: u64,
    /// Maps stored in it.
    pub maps: usize,
    /// Timed loads.
    pub repeats: usize,
    /// The best load time, seconds.
    pub best_s: f64,
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "scenes: {}  file: {:.1} MB  maps: {}",
            self.scenes,
            self.bytes as f64 / 1e6,
            self.maps
        )?;
        writeln!(f, "best of {}: {:.3} s per load", self.repeats, self.best_s)?;
        writeln!(
            f,
            "seconds_per_1000_scenes: {:.3}",
            self.best_s * 1000.0 / self.scenes as f64
        )
    }
}

/// The scenes of the cases at `cases`, repeated under new ids until there are at least `scenes`.
///
/// # Errors
/// [`Error::Conformance`] when a case cannot be read, [`Error::Input`] when there is none.
pub fn dataset(cases: &Path, scenes: usize) -> Result<Dataset> {
    let base = ztrs_conformance::scenes_in_dir(cases)?.scenes;
    if base.is_empty() {
        return Err(Error::input(cases.display().to_string(), "no scene cases"));
    }
    let mut dataset = Dataset::new();
    let mut copy = 0;
    while dataset.len() < scenes {
        for scene in &base {
            let mut scene = scene.clone();
            scene.id = format!("{}#{copy}", scene.id);
            dataset.push(DatasetEntry {
                scene,
                previous: None,
            })?;
        }
        copy += 1;
    }
    Ok(dataset)
}

/// Builds the dataset, saves it, and times its loads.
///
/// # Errors
/// As [`dataset`]; [`Error::Io`] / [`Error::Scene`] when the scratch file cannot be written, read or
/// removed; [`Error::Input`] when a load gives another number of scenes.
pub fn run(options: &Options) -> Result<Report> {
    let dataset = dataset(&options.cases, options.scenes)?;
    let dir = options
        .scratch
        .join(format!("ztrs-bench-load-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(Error::io(&dir))?;
    let path = dir.join("bench.ztrs");
    dataset.save(&path)?;
    let bytes = std::fs::metadata(&path).map_err(Error::io(&path))?.len();
    let timed = best_of(options.repeats, || Ok(Dataset::load(&path)?.len()));
    std::fs::remove_dir_all(&dir).map_err(Error::io(&dir))?;
    let (best_s, loaded) = timed?;
    if loaded != dataset.len() {
        return Err(Error::input(
            path.display().to_string(),
            format!("loaded {loaded} scenes, saved {}", dataset.len()),
        ));
    }
    Ok(Report {
        scenes: dataset.len(),
        bytes,
        maps: dataset.n_maps(),
        repeats: options.repeats,
        best_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures;

    #[test]
    fn the_cases_are_repeated_under_new_ids_and_the_scratch_folder_is_removed() {
        let cases = fixtures().join("conformance/epdms");
        let one = dataset(&cases, 1).unwrap();
        let n = one.len();
        assert!(n > 100, "{n} scene cases");
        let two = dataset(&cases, n + 1).unwrap();
        assert_eq!(two.len(), 2 * n);
        assert!(two.entries()[0].scene.id.ends_with("#0"));
        assert!(two.entries()[n].scene.id.ends_with("#1"));

        let scratch =
            std::env::temp_dir().join(format!("ztrs-bench-load-test-{}", std::process::id()));
        std::fs::create_dir_all(&scratch).unwrap();
        let report = run(&Options {
            cases,
            scenes: 10,
            repeats: 1,
            scratch: scratch.clone(),
        })
        .unwrap();
        let left = std::fs::read_dir(&scratch).unwrap().count();
        std::fs::remove_dir_all(&scratch).unwrap();
        assert_eq!(left, 0, "the scratch folder is left behind");
        assert_eq!(report.scenes, n);
        assert!(report.bytes > 0 && report.maps > 0);
        assert_eq!(report.to_string().lines().count(), 3);
    }

    #[test]
    fn a_folder_without_cases_is_refused() {
        let empty =
            std::env::temp_dir().join(format!("ztrs-bench-no-cases-{}", std::process::id()));
        std::fs::create_dir_all(&empty).unwrap();
        let error = dataset(&empty, 10)
            .map(|d| d.len())
            .unwrap_err()
            .to_string();
        std::fs::remove_dir_all(&empty).unwrap();
        assert!(error.ends_with(": no scene cases"), "{error}");
    }
}
