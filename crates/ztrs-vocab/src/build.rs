//! Building a vocabulary from a dataset (`cargo xtask build-vocab`): the corpus of the files that are
//! not held out ([`corpus::is_held_out`]), k-means++ and Lloyd ([`kmeans`]) on a thread pool of the
//! requested size, the vocabulary written as `.npy` with its summary ([`BuildSummary`], JSON) beside it
//! (`<out>.json`), and optionally the clustered corpus and the initial centres.
//!
//! [`BuildSettings`] are the parameters (also read from TOML, validated); [`BuildOutputs`] the files;
//! [`build_vocabulary`] runs on a dataset in memory, [`run`] loads it first. The returned
//! [`BuildReport`] prints (`Display`) what the command prints. The vocabulary's bits do not depend on
//! the thread count; only the timings in the summary do.

use crate::corpus::{self, CorpusStats, DIM, Loaded, StatsLine};
use crate::kmeans::{self, KMeansConfig, Points};
use crate::{Error, Result, Vocabulary};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_scene::{Dataset, Progress};

/// The parameters of a k-means vocabulary build: every flag of `build-vocab` but its input and
/// outputs. In TOML every key is optional (the [`BuildSettings::DEFAULT`] value) and an unknown key is
/// refused.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BuildSettings {
    /// Number of vocabulary entries.
    pub k: usize,
    /// Seed of the k-means++ draws.
    pub seed: u64,
    /// Maximum Lloyd iterations.
    pub max_iter: usize,
    /// Relative centre-shift tolerance (0 = until no label changes).
    pub tol: f64,
    /// Share of source files held out (by file-name hash), not clustered.
    pub holdout_fraction: f64,
    /// Worker threads (`None`: every core); the vocabulary is the same for any count.
    pub threads: Option<usize>,
}

impl Default for BuildSettings {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl BuildSettings {
    /// The defaults of `build-vocab`.
    pub const DEFAULT: BuildSettings = BuildSettings {
        k: 8192,
        seed: 0,
        max_iter: 100,
        tol: 1e-4,
        holdout_fraction: 0.2,
        threads: None,
    };

    /// Settings from a TOML file (keys as the fields), validated.
    ///
    /// # Errors
    /// [`Error::Scene`] when the file cannot be read or holds an unknown key or a wrong type (file,
    /// key, line), [`Error::InvalidInput`] as [`BuildSettings::validate`].
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        ztrs_scene::files::read_config(path)
    }

    /// Refuses settings no corpus can take: a hold-out share outside [0, 1], `k` or `max_iter` of 0, a
    /// negative or non-finite `tol`, 0 threads. (Whether `k` fits the corpus is known only once it
    /// is extracted.)
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_fraction(self.holdout_fraction)?;
        if self.threads == Some(0) {
            return Err(Error::InvalidInput {
                field: "threads".into(),
                reason: "must be positive".into(),
            });
        }
        self.kmeans().validate(usize::MAX)
    }

    fn kmeans(&self) -> KMeansConfig {
        KMeansConfig {
            k: self.k,
            seed: self.seed,
            max_iter: self.max_iter,
            tol: self.tol,
        }
    }
}

impl ztrs_scene::files::Config for BuildSettings {
    type Error = Error;

    /// As [`BuildSettings::validate`] (its errors name the field, not the file).
    fn validate(&self, _path: &Path) -> Result<()> {
        BuildSettings::validate(self)
    }
}

/// A hold-out share must be in [0, 1].
pub(crate) fn check_fraction(fraction: f64) -> Result<()> {
    if (0.0..=1.0).contains(&fraction) {
        Ok(())
    } else {
        Err(Error::InvalidInput {
            field: "holdout_fraction".into(),
            reason: format!("must be in [0, 1], got {fraction}"),
        })
    }
}

/// The files a build writes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BuildOutputs {
    /// The vocabulary (`.npy`, k × 40 × 3); its summary goes to [`BuildOutputs::summary`].
    pub vocabulary: PathBuf,
    /// The clustered corpus as well (`.npy`, N × 40 × 3), e.g. for the scikit-learn comparison.
    pub corpus: Option<PathBuf>,
    /// The k-means++ centres before Lloyd as well (`.npy`, k × 40 × 3).
    pub init: Option<PathBuf>,
}

impl BuildOutputs {
    /// The vocabulary at `path` and nothing else but its summary.
    #[must_use]
    pub fn vocabulary(path: &Path) -> Self {
        BuildOutputs {
            vocabulary: path.to_path_buf(),
            corpus: None,
            init: None,
        }
    }

    /// The summary file beside the vocabulary: `<vocabulary>.json`.
    #[must_use]
    pub fn summary(&self) -> PathBuf {
        ztrs_scene::files::with_suffix(&self.vocabulary, ".json")
    }
}

/// Everything `build-vocab` needs: the dataset file, the settings and the outputs.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildOptions {
    /// The dataset file.
    pub dataset: PathBuf,
    /// The k-means parameters and the hold-out share.
    pub settings: BuildSettings,
    /// The files to write.
    pub outputs: BuildOutputs,
}

/// The summary written beside a vocabulary (`<out>.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BuildSummary {
    /// The dataset as it was named.
    pub dataset: String,
    /// Its content hash ([`Dataset::content_hash`]).
    pub dataset_hash: String,
    /// Share of source files held out.
    pub holdout_fraction: f64,
    /// The windows of every file.
    pub corpus_all: CorpusStats,
    /// The windows clustered (the files not held out).
    pub corpus_train: CorpusStats,
    /// Number of vocabulary entries.
    pub k: usize,
    /// Seed of the k-means++ draws.
    pub seed: u64,
    /// Maximum Lloyd iterations.
    pub max_iter: usize,
    /// Relative centre-shift tolerance.
    pub tol: f64,
    /// Worker threads the build ran on.
    pub threads: usize,
    /// Lloyd iterations run.
    pub iterations: usize,
    /// Whether a stopping rule other than `max_iter` fired.
    pub converged: bool,
    /// Sum of squared distances of the windows to their centres.
    pub inertia: f64,
    /// `inertia` over the number of windows clustered.
    pub inertia_per_window: f64,
    /// Wall-clock seconds of k-means++.
    pub seeding_seconds: f64,
    /// Wall-clock seconds of Lloyd.
    pub lloyd_seconds: f64,
    /// Corpus, k-means and writing (loading the dataset is not counted).
    pub seconds: f64,
    /// The vocabulary's content hash.
    pub vocab_hash: String,
    /// Every Lloyd iteration.
    pub history: Vec<IterationSummary>,
}

/// One Lloyd iteration in a [`BuildSummary`] (as [`kmeans::IterationStats`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationSummary {
    /// 1-based iteration number.
    pub iteration: usize,
    /// Inertia of the assignment of this iteration.
    pub inertia: f64,
    /// Windows whose label changed.
    pub changed: usize,
    /// Sum of squared centre shifts of the update that followed.
    pub shift: f64,
    /// Window–centre distances computed.
    pub distance_evaluations: u64,
    /// Clusters that were empty and re-seeded.
    pub empty_clusters: usize,
}

impl From<&kmeans::IterationStats> for IterationSummary {
    fn from(h: &kmeans::IterationStats) -> Self {
        IterationSummary {
            iteration: h.iteration,
            inertia: h.inertia,
            changed: h.changed,
            shift: h.shift,
            distance_evaluations: h.distance_evaluations,
            empty_clusters: h.empty_clusters,
        }
    }
}

/// What a build made: the vocabulary, its summary and the files written. `Display` gives the lines
/// `build-vocab` prints after loading (corpus sizes, the k-means run, the files).
#[derive(Clone, Debug, PartialEq)]
pub struct BuildReport {
    /// The vocabulary (also written to `outputs.vocabulary`).
    pub vocabulary: Vocabulary,
    /// The summary (also written to `outputs.summary()`).
    pub summary: BuildSummary,
    /// The files written.
    pub outputs: BuildOutputs,
}

impl fmt::Display for BuildReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = &self.summary;
        writeln!(f, "{}", StatsLine("corpus (all files)", &s.corpus_all))?;
        writeln!(f, "{}", StatsLine("corpus (clustered)", &s.corpus_train))?;
        if let Some(path) = &self.outputs.corpus {
            writeln!(f, "wrote {}", path.display())?;
        }
        writeln!(
            f,
            "k-means++: {} centres in {:.1} s",
            s.k, s.seeding_seconds
        )?;
        if let Some(path) = &self.outputs.init {
            writeln!(f, "wrote {}", path.display())?;
        }
        writeln!(
            f,
            "k = {}, n = {}: {} iterations ({}), inertia {:.6e} ({:.4} per window), k-means++ {:.1} s, Lloyd {:.1} s",
            s.k,
            s.corpus_train.kept,
            s.iterations,
            if s.converged {
                "converged"
            } else {
                "max_iter reached"
            },
            s.inertia,
            s.inertia_per_window,
            s.seeding_seconds,
            s.lloyd_seconds,
        )?;
        write!(
            f,
            "wrote {} and {}",
            self.outputs.vocabulary.display(),
            self.outputs.summary().display()
        )
    }
}

impl BuildReport {
    /// The Lloyd iterations, one line each (inertia and distance evaluations per window, labels
    /// changed, centre shift, empty clusters): what `build-vocab` writes to a log that is not a
    /// terminal, where no progress bar is drawn.
    #[must_use]
    pub fn iteration_log(&self) -> IterationLog<'_> {
        IterationLog(&self.summary)
    }
}

/// The per-iteration lines of a build ([`BuildReport::iteration_log`]).
#[derive(Clone, Copy, Debug)]
pub struct IterationLog<'a>(&'a BuildSummary);

impl fmt::Display for IterationLog<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.0.corpus_train.kept as f64;
        for (i, s) in self.0.history.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(
                f,
                "iteration {:>3}: inertia/window {:.4}  changed {:>7}  shift {:.3e}  evals/point {:>6.0}  empty {}",
                s.iteration,
                s.inertia / n,
                s.changed,
                s.shift,
                s.distance_evaluations as f64 / n,
                s.empty_clusters
            )?;
        }
        Ok(())
    }
}

/// What `build-vocab` did: the dataset loaded and the build. `Display` gives everything it prints.
#[derive(Clone, Debug, PartialEq)]
pub struct BuildRun {
    /// The dataset loaded.
    pub loaded: Loaded,
    /// The build.
    pub build: BuildReport,
}

impl fmt::Display for BuildRun {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.loaded)?;
        write!(f, "{}", self.build)
    }
}

/// `cargo xtask build-vocab`: validates the settings, loads the dataset and calls
/// [`build_vocabulary`].
///
/// # Errors
/// As [`BuildSettings::validate`], [`Error::Scene`] when the dataset cannot be loaded, and as
/// [`build_vocabulary`].
pub fn run(options: &BuildOptions, progress: &dyn Progress) -> Result<BuildRun> {
    options.settings.validate()?;
    let (data, loaded) = corpus::load(&options.dataset)?;
    let build = build_vocabulary(
        &data,
        &options.dataset,
        &options.settings,
        &options.outputs,
        progress,
    )?;
    Ok(BuildRun { loaded, build })
}

/// Builds the k-means vocabulary of `data` (loaded from or saved to `dataset_path`, the name its
/// summary gives) over the windows of its non-held-out files on `settings.threads` threads, and writes
/// it with its summary (and the corpus and initial centres where `outputs` asks for them).
///
/// # Errors
/// As [`BuildSettings::validate`]; [`Error::InvalidInput`] when the corpus has fewer windows than `k`
/// (or none); [`Error::ThreadPool`]; [`Error::Io`] / [`Error::Scene`] when a file cannot be written.
pub fn build_vocabulary(
    data: &Dataset,
    dataset_path: &Path,
    settings: &BuildSettings,
    outputs: &BuildOutputs,
    progress: &dyn Progress,
) -> Result<BuildReport> {
    settings.validate()?;
    let build = || build_on_current_threads(data, dataset_path, settings, outputs, progress);
    match settings.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()?
            .install(build),
        None => build(),
    }
}

fn build_on_current_threads(
    data: &Dataset,
    dataset_path: &Path,
    settings: &BuildSettings,
    outputs: &BuildOutputs,
    progress: &dyn Progress,
) -> Result<BuildReport> {
    let started = Instant::now();
    let (_, all_stats) = corpus::extract(data, |_| true);
    let fraction = settings.holdout_fraction;
    let (train, train_stats) =
        corpus::extract(data, |s| !corpus::is_held_out(&s.source.file, fraction));
    let config = settings.kmeans();
    let flat = train.flattened();
    let points = Points::new(&flat, DIM)?;
    config.validate(points.len())?;
    if let Some(path) = &outputs.corpus {
        Vocabulary::new(train.trajectories().to_vec())?.save_npy(path)?;
    }
    let seeding = Instant::now();
    let init = seed_centres(points, settings, progress)?;
    let seeding_seconds = seeding.elapsed().as_secs_f64();
    if let Some(path) = &outputs.init {
        Vocabulary::from_flat(&init)?.save_npy(path)?;
    }
    let lloyd = Instant::now();
    let result = lloyd_iterations(points, init, &config, progress)?;
    let lloyd_seconds = lloyd.elapsed().as_secs_f64();
    let vocabulary = Vocabulary::from_flat(&result.centres)?;
    vocabulary.save_npy(&outputs.vocabulary)?;
    let n = points.len();
    let summary = BuildSummary {
        dataset: dataset_path.display().to_string(),
        dataset_hash: data.content_hash()?,
        holdout_fraction: fraction,
        corpus_all: all_stats,
        corpus_train: train_stats,
        k: settings.k,
        seed: settings.seed,
        max_iter: settings.max_iter,
        tol: settings.tol,
        threads: rayon::current_num_threads(),
        iterations: result.iterations,
        converged: result.converged,
        inertia: result.inertia,
        inertia_per_window: result.inertia / n as f64,
        seeding_seconds,
        lloyd_seconds,
        seconds: started.elapsed().as_secs_f64(),
        vocab_hash: vocabulary.content_hash().to_string(),
        history: result.history.iter().map(IterationSummary::from).collect(),
    };
    ztrs_scene::files::write_json(&outputs.summary(), &summary)?;
    Ok(BuildReport {
        vocabulary,
        summary,
        outputs: outputs.clone(),
    })
}

/// k-means++ with a "k-means++" task over the centres.
fn seed_centres(
    points: Points<'_>,
    settings: &BuildSettings,
    progress: &dyn Progress,
) -> Result<Vec<f32>> {
    let task = progress.task("k-means++", settings.k as u64);
    let mut shown = 0;
    let init = kmeans::kmeans_plus_plus(points, settings.k, settings.seed, &mut |p| {
        if let kmeans::Progress::Seeding { done, .. } = p {
            task.advance((done as u64).saturating_sub(shown));
            shown = shown.max(done as u64);
        }
    });
    task.finish();
    init
}

/// Lloyd with a "Lloyd" task over the iterations, its message the running inertia per window, the
/// labels changed and the distance evaluations per window.
fn lloyd_iterations(
    points: Points<'_>,
    init: Vec<f32>,
    config: &KMeansConfig,
    progress: &dyn Progress,
) -> Result<kmeans::KMeansResult> {
    let task = progress.task("Lloyd", config.max_iter as u64);
    let n = points.len() as f64;
    let mut shown = 0;
    let result = kmeans::lloyd(points, init, config, &mut |p| {
        if let kmeans::Progress::Iteration(s) = p {
            task.advance((s.iteration as u64).saturating_sub(shown));
            shown = shown.max(s.iteration as u64);
            task.message(&format!(
                "inertia/window {:.3}, changed {}, evals/point {:.0}",
                s.inertia / n,
                s.changed,
                s.distance_evaluations as f64 / n
            ));
        }
    });
    task.finish();
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests_support::{scratch, varied_dataset};
    use ztrs_scene::Silent;

    #[test]
    fn a_build_writes_the_vocabulary_and_a_summary_that_reads_back() {
        let dir = scratch("build");
        let data = varied_dataset();
        let settings = BuildSettings {
            k: 4,
            holdout_fraction: 0.0,
            threads: Some(2),
            ..BuildSettings::DEFAULT
        };
        let outputs = BuildOutputs {
            vocabulary: dir.join("v.npy"),
            corpus: Some(dir.join("corpus.npy")),
            init: Some(dir.join("init.npy")),
        };
        let report =
            build_vocabulary(&data, Path::new("d.ztrs"), &settings, &outputs, &Silent).unwrap();
        assert_eq!(report.vocabulary.len(), 4);
        assert_eq!(
            Vocabulary::load_npy(&outputs.vocabulary).unwrap(),
            report.vocabulary
        );
        let corpus = Vocabulary::load_npy(&dir.join("corpus.npy")).unwrap();
        assert_eq!(corpus.len(), report.summary.corpus_train.kept);
        assert_eq!(
            Vocabulary::load_npy(&dir.join("init.npy")).unwrap().len(),
            4
        );
        let back: BuildSummary = ztrs_scene::files::read_json(&dir.join("v.npy.json")).unwrap();
        assert_eq!(back, report.summary);
        assert_eq!(back.threads, 2);
        assert_eq!(back.dataset, "d.ztrs");
        assert_eq!(back.vocab_hash, report.vocabulary.content_hash());
        assert_eq!(back.history.len(), back.iterations);
        assert_eq!(back.corpus_all, back.corpus_train, "nothing is held out");

        let text = report.to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 7, "{text}");
        assert!(lines[0].starts_with("corpus (all files): "), "{text}");
        assert!(lines[2].starts_with("wrote ") && lines[2].ends_with("corpus.npy"));
        assert!(lines[3].starts_with("k-means++: 4 centres in "), "{text}");
        assert!(lines[4].ends_with("init.npy"));
        assert!(lines[5].starts_with(&format!("k = 4, n = {}: ", corpus.len())));
        assert!(lines[6].ends_with("v.npy.json"));
        let log = report.iteration_log().to_string();
        assert_eq!(log.lines().count(), report.summary.iterations, "{log}");
        assert!(log.starts_with("iteration   1: inertia/window "), "{log}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn the_vocabulary_is_the_same_for_any_thread_count() {
        let dir = scratch("threads");
        let data = varied_dataset();
        let build = |threads, name: &str| {
            let settings = BuildSettings {
                k: 3,
                holdout_fraction: 0.0,
                threads: Some(threads),
                ..BuildSettings::DEFAULT
            };
            let outputs = BuildOutputs::vocabulary(&dir.join(name));
            build_vocabulary(&data, Path::new("d"), &settings, &outputs, &Silent).unwrap()
        };
        let (one, three) = (build(1, "1.npy"), build(3, "3.npy"));
        assert_eq!(one.vocabulary, three.vocabulary);
        assert_eq!(
            std::fs::read(dir.join("1.npy")).unwrap(),
            std::fs::read(dir.join("3.npy")).unwrap()
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn seeding_and_lloyd_are_reported_as_tasks() {
        let dir = scratch("progress");
        let settings = BuildSettings {
            k: 5,
            holdout_fraction: 0.0,
            ..BuildSettings::DEFAULT
        };
        let outputs = BuildOutputs::vocabulary(&dir.join("v.npy"));
        let recorder = crate::tests_support::Recorder::default();
        let report = build_vocabulary(
            &varied_dataset(),
            Path::new("d"),
            &settings,
            &outputs,
            &recorder,
        )
        .unwrap();
        let tasks = recorder.0.lock().unwrap().clone();
        assert_eq!(
            tasks,
            vec![
                ("k-means++".to_string(), 5, 5),
                ("Lloyd".to_string(), 100, report.summary.iterations as u64),
            ]
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn settings_are_validated_and_read_from_toml() {
        let bad = |settings: BuildSettings, field: &str| {
            let error = settings.validate().unwrap_err();
            assert!(
                matches!(&error, Error::InvalidInput { field: f, .. } if f == field),
                "{error}"
            );
        };
        let d = BuildSettings::DEFAULT;
        bad(
            BuildSettings {
                holdout_fraction: 1.5,
                ..d.clone()
            },
            "holdout_fraction",
        );
        bad(BuildSettings { k: 0, ..d.clone() }, "k");
        bad(
            BuildSettings {
                max_iter: 0,
                ..d.clone()
            },
            "max_iter",
        );
        bad(
            BuildSettings {
                tol: f64::NAN,
                ..d.clone()
            },
            "tol",
        );
        bad(
            BuildSettings {
                threads: Some(0),
                ..d.clone()
            },
            "threads",
        );

        let dir = scratch("toml");
        let path = dir.join("vocab.toml");
        std::fs::write(&path, "k = 64\nholdout_fraction = 0.0\n").unwrap();
        let read = BuildSettings::from_toml_file(&path).unwrap();
        assert_eq!(
            read,
            BuildSettings {
                k: 64,
                holdout_fraction: 0.0,
                ..d.clone()
            }
        );
        std::fs::write(&path, "k = 64\nclusters = 3\n").unwrap();
        let error = BuildSettings::from_toml_file(&path)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("vocab.toml") && error.contains("clusters"),
            "{error}"
        );
        std::fs::write(&path, "holdout_fraction = 2.0\n").unwrap();
        assert!(matches!(
            BuildSettings::from_toml_file(&path),
            Err(Error::InvalidInput { .. })
        ));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_corpus_smaller_than_k_is_refused() {
        let dir = scratch("small");
        let settings = BuildSettings {
            k: 100_000,
            ..BuildSettings::DEFAULT
        };
        let outputs = BuildOutputs::vocabulary(&dir.join("v.npy"));
        let error = build_vocabulary(
            &varied_dataset(),
            Path::new("d"),
            &settings,
            &outputs,
            &Silent,
        )
        .unwrap_err();
        assert!(
            matches!(error, Error::InvalidInput { ref field, .. } if field == "k"),
            "{error}"
        );
        assert!(!outputs.vocabulary.exists());
        std::fs::remove_dir_all(&dir).ok();
    }
}
