//! How well a vocabulary covers recorded driving: for each recorded trajectory, the vocabulary entry
//! with the smallest average displacement (min-ADE over the 40 poses, x and y only), and that entry's
//! final displacement (at 4.0 s). Also the share of near-stationary entries.
//!
//! [`measure`] measures one vocabulary on a set of trajectories. `cargo xtask vocab-quality` is
//! [`run`]: vocabularies measured by [`measure_quality`] on the windows of a dataset's held-out files
//! (the files [`build_vocabulary`](crate::build::build_vocabulary) did not cluster), the table as a
//! typed [`QualitySummary`] (JSON) whose `Display` is the printed table.

use crate::corpus::{self, CorpusStats, Loaded, StatsLine};
use crate::{Error, POSES, Result, Trajectory, Vocabulary};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_scene::{Dataset, Progress};

/// Summary of a vocabulary against a corpus.
#[derive(Clone, Debug, PartialEq)]
pub struct Quality {
    /// Recorded trajectories measured.
    pub trajectories: usize,
    /// Vocabulary entries.
    pub entries: usize,
    /// Mean min-ADE, metres.
    pub mean_min_ade: f64,
    /// 95th percentile of min-ADE, metres.
    pub p95_min_ade: f64,
    /// Mean final displacement of the min-ADE entry, metres.
    pub mean_fde: f64,
    /// 95th percentile of that final displacement, metres.
    pub p95_fde: f64,
    /// Share of vocabulary entries that never leave a circle of `stationary_radius_m` around the start.
    pub stationary_entries: f64,
    /// Share of recorded trajectories that never leave that circle.
    pub stationary_recorded: f64,
}

/// The ADE/FDE of `trajectory` to its min-ADE entry of `xs`/`ys` (entries × 40, structure of arrays).
#[inline(always)]
fn nearest(t: &Trajectory, xs: &[[f32; POSES]], ys: &[[f32; POSES]]) -> (f32, f32) {
    let tx: [f32; POSES] = std::array::from_fn(|k| t[k][0]);
    let ty: [f32; POSES] = std::array::from_fn(|k| t[k][1]);
    let mut best = (f32::INFINITY, f32::INFINITY);
    for (ex, ey) in xs.iter().zip(ys) {
        let mut sum = 0f32;
        for k in 0..POSES {
            let (dx, dy) = (ex[k] - tx[k], ey[k] - ty[k]);
            sum += (dx * dx + dy * dy).sqrt();
        }
        if sum < best.0 {
            let (dx, dy) = (ex[POSES - 1] - tx[POSES - 1], ey[POSES - 1] - ty[POSES - 1]);
            best = (sum, (dx * dx + dy * dy).sqrt());
        }
    }
    (best.0 / POSES as f32, best.1)
}

fn is_stationary(t: &Trajectory, radius: f32) -> bool {
    t.iter().all(|p| p[0].hypot(p[1]) <= radius)
}

/// Nearest-entry displacements of `corpus` to `vocabulary`; `stationary_radius_m` defines a
/// near-stationary trajectory. An empty corpus gives NaN statistics.
pub fn measure(
    corpus: &[Trajectory],
    vocabulary: &Vocabulary,
    stationary_radius_m: f32,
) -> Quality {
    let entries = vocabulary.trajectories();
    let xs: Vec<[f32; POSES]> = entries
        .iter()
        .map(|e| std::array::from_fn(|k| e[k][0]))
        .collect();
    let ys: Vec<[f32; POSES]> = entries
        .iter()
        .map(|e| std::array::from_fn(|k| e[k][1]))
        .collect();
    let per: Vec<(f32, f32)> = corpus
        .par_iter()
        .with_min_len(16)
        .map(|t| {
            pulp::Arch::new().dispatch(
                #[inline(always)]
                || nearest(t, &xs, &ys),
            )
        })
        .collect();
    let mut ade: Vec<f64> = per.iter().map(|p| f64::from(p.0)).collect();
    let mut fde: Vec<f64> = per.iter().map(|p| f64::from(p.1)).collect();
    let share = |items: &[Trajectory]| {
        items
            .iter()
            .filter(|t| is_stationary(t, stationary_radius_m))
            .count() as f64
            / items.len() as f64
    };
    Quality {
        trajectories: corpus.len(),
        entries: entries.len(),
        mean_min_ade: mean(&ade),
        p95_min_ade: percentile(&mut ade, 0.95),
        mean_fde: mean(&fde),
        p95_fde: percentile(&mut fde, 0.95),
        stationary_entries: share(entries),
        stationary_recorded: share(corpus),
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Linear-interpolation percentile (NumPy's default, [`ztrs_scene::stats::percentile`]) of `v` sorted in
/// place, `q` in [0, 1]; NaN for an empty sample.
fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    ztrs_scene::stats::percentile(v, q).unwrap_or(f64::NAN)
}

/// The settings of a vocabulary measurement: every flag of `vocab-quality` but its inputs and output.
#[derive(Clone, Debug, PartialEq)]
pub struct QualitySettings {
    /// Share of source files held out (must match the build's).
    pub holdout_fraction: f64,
    /// Measure on every window instead of the held-out ones.
    pub all: bool,
    /// A trajectory that never leaves a circle of this radius (m) is near-stationary.
    pub stationary_radius_m: f32,
}

impl Default for QualitySettings {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl QualitySettings {
    /// The defaults of `vocab-quality`.
    pub const DEFAULT: QualitySettings = QualitySettings {
        holdout_fraction: 0.2,
        all: false,
        stationary_radius_m: 1.0,
    };

    /// Refuses a hold-out share outside [0, 1].
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming `holdout_fraction`.
    pub fn validate(&self) -> Result<()> {
        crate::build::check_fraction(self.holdout_fraction)
    }
}

/// Everything `vocab-quality` needs.
#[derive(Clone, Debug, PartialEq)]
pub struct QualityOptions {
    /// The dataset file.
    pub dataset: PathBuf,
    /// The vocabularies to measure (`.npy`), in table order.
    pub vocabularies: Vec<PathBuf>,
    /// The split and the near-stationary radius.
    pub settings: QualitySettings,
    /// Where to write the table as JSON ([`QualitySummary`]).
    pub json: Option<PathBuf>,
}

/// One vocabulary's row of the table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QualityRow {
    /// The vocabulary as it was named.
    pub vocab: String,
    /// Its content hash.
    pub vocab_hash: String,
    /// Its entries.
    pub entries: usize,
    /// Recorded windows measured.
    pub trajectories: usize,
    /// Mean min-ADE, metres.
    pub mean_min_ade_m: f64,
    /// 95th percentile of min-ADE, metres.
    pub p95_min_ade_m: f64,
    /// Mean final displacement of the min-ADE entry, metres.
    pub mean_fde_m: f64,
    /// 95th percentile of that final displacement, metres.
    pub p95_fde_m: f64,
    /// Share of entries that are near-stationary.
    pub stationary_entries: f64,
    /// Share of recorded windows that are near-stationary.
    pub stationary_recorded: f64,
    /// Wall-clock seconds of the measurement.
    pub seconds: f64,
}

/// The table of `vocab-quality` (its `--json` file). `Display` gives the corpus line, the table and
/// the near-stationary share of the recorded windows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QualitySummary {
    /// The dataset as it was named.
    pub dataset: String,
    /// Share of source files held out.
    pub holdout_fraction: f64,
    /// Whether every window was measured instead of the held-out ones.
    pub all_windows: bool,
    /// The windows measured on.
    pub corpus: CorpusStats,
    /// The near-stationary radius, metres.
    pub stationary_radius_m: f32,
    /// One row per vocabulary, in the order given.
    pub rows: Vec<QualityRow>,
}

impl fmt::Display for QualitySummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = if self.all_windows {
            "corpus (all files)"
        } else {
            "corpus (held-out files)"
        };
        writeln!(f, "{}", StatsLine(what, &self.corpus))?;
        write!(
            f,
            "{:<40} {:>6} {:>8} {:>10} {:>10} {:>10} {:>10} {:>11}",
            "vocabulary",
            "k",
            "windows",
            "ADE mean",
            "ADE p95",
            "FDE mean",
            "FDE p95",
            "stationary"
        )?;
        for r in &self.rows {
            write!(
                f,
                "\n{:<40} {:>6} {:>8} {:>10.3} {:>10.3} {:>10.3} {:>10.3} {:>10.1}%",
                r.vocab,
                r.entries,
                r.trajectories,
                r.mean_min_ade_m,
                r.p95_min_ade_m,
                r.mean_fde_m,
                r.p95_fde_m,
                100.0 * r.stationary_entries
            )?;
        }
        if let Some(first) = self.rows.first() {
            write!(
                f,
                "\nnear-stationary (never beyond {} m) recorded windows: {:.1}%",
                self.stationary_radius_m,
                100.0 * first.stationary_recorded
            )?;
        }
        Ok(())
    }
}

/// What `vocab-quality` did. `Display` gives everything it prints.
#[derive(Clone, Debug, PartialEq)]
pub struct QualityReport {
    /// The dataset loaded.
    pub loaded: Loaded,
    /// The table.
    pub summary: QualitySummary,
    /// Where the table was written as JSON, if asked.
    pub json: Option<PathBuf>,
}

impl fmt::Display for QualityReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.loaded)?;
        write!(f, "{}", self.summary)?;
        if let Some(json) = &self.json {
            write!(f, "\nwrote {}", json.display())?;
        }
        Ok(())
    }
}

/// `cargo xtask vocab-quality`: validates the settings, loads the vocabularies and the dataset, calls
/// [`measure_quality`] and writes the table to `options.json` when given.
///
/// # Errors
/// As [`QualitySettings::validate`]; [`Error::Io`] / [`Error::Format`] for a vocabulary,
/// [`Error::Scene`] for the dataset or the JSON; as [`measure_quality`].
pub fn run(options: &QualityOptions, progress: &dyn Progress) -> Result<QualityReport> {
    options.settings.validate()?;
    let vocabularies: Vec<Vocabulary> = options
        .vocabularies
        .iter()
        .map(|path| Vocabulary::load_npy(path))
        .collect::<Result<_>>()?;
    let (data, loaded) = corpus::load(&options.dataset)?;
    let named: Vec<(&Path, &Vocabulary)> = options
        .vocabularies
        .iter()
        .map(PathBuf::as_path)
        .zip(&vocabularies)
        .collect();
    let summary = measure_quality(&data, &options.dataset, &named, &options.settings, progress)?;
    if let Some(json) = &options.json {
        ztrs_scene::files::write_json(json, &summary)?;
    }
    Ok(QualityReport {
        loaded,
        summary,
        json: options.json.clone(),
    })
}

/// Measures `vocabs` (each named by its file) on the held-out windows of `data` (every window with
/// `settings.all`; `dataset_path` is the name the summary gives the dataset), one "measuring" task
/// step per vocabulary.
///
/// # Errors
/// As [`QualitySettings::validate`]; [`Error::NoWindow`] when there is no window to measure on.
pub fn measure_quality(
    data: &Dataset,
    dataset_path: &Path,
    vocabs: &[(&Path, &Vocabulary)],
    settings: &QualitySettings,
    progress: &dyn Progress,
) -> Result<QualitySummary> {
    settings.validate()?;
    let fraction = settings.holdout_fraction;
    let all = settings.all;
    let (held, stats) = corpus::extract(data, |s| {
        all || corpus::is_held_out(&s.source.file, fraction)
    });
    if held.is_empty() {
        return Err(Error::NoWindow {
            dataset: dataset_path.to_path_buf(),
        });
    }
    let task = progress.task("measuring", vocabs.len() as u64);
    let mut rows = Vec::new();
    for (path, vocab) in vocabs {
        let started = Instant::now();
        let q = measure(held.trajectories(), vocab, settings.stationary_radius_m);
        rows.push(QualityRow {
            vocab: path.display().to_string(),
            vocab_hash: vocab.content_hash().to_string(),
            entries: q.entries,
            trajectories: q.trajectories,
            mean_min_ade_m: q.mean_min_ade,
            p95_min_ade_m: q.p95_min_ade,
            mean_fde_m: q.mean_fde,
            p95_fde_m: q.p95_fde,
            stationary_entries: q.stationary_entries,
            stationary_recorded: q.stationary_recorded,
            seconds: started.elapsed().as_secs_f64(),
        });
        task.advance(1);
    }
    task.finish();
    Ok(QualitySummary {
        dataset: dataset_path.display().to_string(),
        holdout_fraction: fraction,
        all_windows: all,
        corpus: stats,
        stationary_radius_m: settings.stationary_radius_m,
        rows,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests_support::{scratch, varied_dataset};
    use ztrs_scene::Silent;

    #[test]
    fn the_table_reads_back_and_prints_one_row_per_vocabulary() {
        let dir = scratch("quality");
        let data = varied_dataset();
        let reference = Vocabulary::load_npy(&crate::tests_support::reference()).unwrap();
        let small = Vocabulary::new(
            reference
                .trajectories()
                .iter()
                .step_by(512)
                .copied()
                .collect(),
        )
        .unwrap();
        let settings = QualitySettings {
            all: true,
            ..QualitySettings::DEFAULT
        };
        let named = [
            (Path::new("navsim_8192.npy"), &reference),
            (Path::new("small.npy"), &small),
        ];
        let summary =
            measure_quality(&data, Path::new("d.ztrs"), &named, &settings, &Silent).unwrap();
        assert_eq!(summary.rows.len(), 2);
        assert_eq!(summary.rows[1].entries, 16);
        assert!(summary.rows[0].mean_min_ade_m <= summary.rows[1].mean_min_ade_m);
        assert_eq!(summary.rows[0].trajectories, summary.corpus.kept);
        let path = dir.join("q.json");
        ztrs_scene::files::write_json(&path, &summary).unwrap();
        let back: QualitySummary = ztrs_scene::files::read_json(&path).unwrap();
        assert_eq!(back, summary);

        let text = summary.to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 5, "{text}");
        assert!(lines[0].starts_with("corpus (all files): "), "{text}");
        assert!(lines[1].starts_with("vocabulary ") && lines[1].ends_with(" stationary"));
        assert!(lines[2].starts_with("navsim_8192.npy ") && lines[2].ends_with('%'));
        assert!(lines[3].starts_with("small.npy ") && lines[3].contains(" 16 "));
        assert!(lines[4].starts_with("near-stationary (never beyond 1 m) recorded windows: "));
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn no_window_to_measure_on_is_an_error_naming_the_dataset() {
        let reference = Vocabulary::load_npy(&crate::tests_support::reference()).unwrap();
        let settings = QualitySettings {
            holdout_fraction: 0.0,
            ..QualitySettings::DEFAULT
        };
        let error = measure_quality(
            &crate::tests_support::varied_dataset(),
            Path::new("d.ztrs"),
            &[(Path::new("v"), &reference)],
            &settings,
            &Silent,
        )
        .unwrap_err();
        assert!(matches!(error, Error::NoWindow { .. }), "{error}");
        assert!(error.to_string().contains("d.ztrs"), "{error}");
        let bad = QualitySettings {
            holdout_fraction: -0.1,
            ..QualitySettings::DEFAULT
        };
        assert!(matches!(bad.validate(), Err(Error::InvalidInput { .. })));
    }

    #[test]
    fn percentile_matches_numpy() {
        let mut v = vec![4.0, 1.0, 3.0, 2.0];
        assert!((percentile(&mut v, 0.95) - 3.85).abs() < 1e-12);
        assert!(percentile(&mut [], 0.5).is_nan());
    }
}
