//! `bench comfort`: what a comfort encoding of the reward table costs training.
//!
//! For every scene of the tables that has a previous frame in the dataset, a_{t−1} is simulated in
//! the previous frame (as training does, `ztrs_epo::chosen_series`) for three choices of it: the
//! entry nearest the recorded human future and two seeded random entries. Against each, every
//! vocabulary entry's EC verdict is taken three ways: from the exact series (every entry simulated
//! again, `ztrs_rewards::compute::entry_comfort`), and from each table
//! (`SceneRewards::ec_violation`, which for a compact table recomputes the entries its code leaves
//! undecided). Reported per table: bytes of comfort per entry, the verdict loop's time per (scene,
//! a_{t−1}) pair including recomputes, the share of entries recomputed, and the verdicts that differ
//! from the exact ones.

use crate::{Error, Result};
use std::fmt;
use std::path::PathBuf;
use std::time::Instant;
use ztrs_epdms::comfort::{ComfortSeries, extended_comfort_from_series};
use ztrs_rewards::compute::entry_comfort;
use ztrs_rewards::{RewardTable, Verify};
use ztrs_scene::Dataset;
use ztrs_vocab::Vocabulary;
use ztrs_vocab::rng::SplitMix64;

/// What to compare.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Options {
    /// The dataset the tables were built from (its previous frames give a_{t−1}).
    pub dataset: PathBuf,
    /// Reward tables of the same scenes (any comfort encodings).
    pub tables: Vec<PathBuf>,
    /// The tables' vocabulary.
    pub vocab: PathBuf,
    /// The first this many scenes with a previous frame (and a block in every table).
    pub max_scenes: usize,
}

/// The verdicts of one table against one kind of a_{t−1}.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tally {
    /// Time in the verdict loop, seconds (recomputes included).
    pub seconds: f64,
    /// Entries the table's code left undecided, simulated again.
    pub recomputed: usize,
    /// Verdicts that differ from the exact series'.
    pub mismatches: usize,
    /// Verdicts of a violated EC.
    pub broken: usize,
}

/// One table's figures.
#[derive(Clone, Debug, PartialEq)]
pub struct TableRow {
    /// The table file.
    pub path: PathBuf,
    /// Its comfort encoding's name.
    pub encoding: &'static str,
    /// Bytes of comfort per block.
    pub comfort_bytes: usize,
    /// Bytes per block.
    pub block_bytes: usize,
    /// Against a_{t−1} nearest the human future, then random.
    pub tallies: [Tally; 2],
}

/// The figures of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    /// Scenes compared.
    pub scenes: usize,
    /// (scene, a_{t−1}) pairs: nearest the human future, random.
    pub pairs: [usize; 2],
    /// Vocabulary entries.
    pub entries: usize,
    /// Time to simulate every entry's exact series again, seconds, over all scenes.
    pub exact_seconds: f64,
    /// Per table, in the order given.
    pub tables: Vec<TableRow>,
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.entries;
        writeln!(
            f,
            "{} scenes with a previous frame, {} (scene, a_(t-1)) pairs x {n} entries (a_(t-1): {} \
             nearest the human future, {} random); the exact series of every entry simulated again: \
             {:.2} ms per scene",
            self.scenes,
            self.pairs[0] + self.pairs[1],
            self.pairs[0],
            self.pairs[1],
            self.exact_seconds / self.scenes as f64 * 1e3
        )?;
        for table in &self.tables {
            writeln!(
                f,
                "{}: {} comfort, {:.1} bytes per entry (block {:.1} bytes per entry)",
                table.path.display(),
                table.encoding,
                table.comfort_bytes as f64 / n as f64,
                table.block_bytes as f64 / n as f64,
            )?;
            for (kind, (tally, &pairs)) in ["human", "random"]
                .iter()
                .zip(table.tallies.iter().zip(&self.pairs))
            {
                if pairs == 0 {
                    continue;
                }
                let verdicts = (pairs * n) as f64;
                writeln!(
                    f,
                    "  a_(t-1) {kind:6}: verdicts {:.3} ms per pair ({:.1} ns per entry); recomputed {} \
                     ({:.3} %); broken {:.2} %; differing from the exact series: {}",
                    tally.seconds / pairs as f64 * 1e3,
                    tally.seconds / verdicts * 1e9,
                    tally.recomputed,
                    tally.recomputed as f64 / verdicts * 100.0,
                    tally.broken as f64 / verdicts * 100.0,
                    tally.mismatches
                )?;
            }
        }
        Ok(())
    }
}

/// Compares the tables' EC verdicts with the exact ones (module doc).
///
/// # Errors
/// [`Error::Input`] without tables, for a table of another vocabulary size, or when no scene of the
/// tables has a previous frame; the dataset, vocabulary, table and metric errors of the layers.
pub fn run(options: &Options) -> Result<Report> {
    if options.tables.is_empty() {
        return Err(Error::input(
            "bench comfort",
            "give one or more --table files (the same scenes, any encodings)",
        ));
    }
    let dataset = Dataset::load(&options.dataset)?;
    let vocab = Vocabulary::load_npy(&options.vocab)?;
    let opened: Vec<RewardTable> = options
        .tables
        .iter()
        .map(|t| RewardTable::open(t, Verify::Full))
        .collect::<std::result::Result<_, _>>()?;
    let n = vocab.len();
    for (t, path) in opened.iter().zip(&options.tables) {
        if t.vocabulary_len() != n {
            return Err(Error::input(
                path.display().to_string(),
                format!("{} entries, the vocabulary has {n}", t.vocabulary_len()),
            ));
        }
    }
    let plans: Vec<_> = (0..n).filter_map(|k| vocab.poses(k)).collect();
    // Per table: a_(t-1) nearest the human future, then a random entry.
    let mut tallies: Vec<[Tally; 2]> = opened.iter().map(|_| Default::default()).collect();
    let (mut scenes, mut exact_seconds) = (0usize, 0.0);
    let mut pairs = [0usize; 2];
    for entry in dataset.entries() {
        if scenes >= options.max_scenes {
            break;
        }
        let Some(previous) = entry.previous.as_ref() else {
            continue;
        };
        let Some(blocks) = opened
            .iter()
            .map(|t| t.position(&entry.scene.id))
            .collect::<Option<Vec<_>>>()
        else {
            continue;
        };
        scenes += 1;
        let start = Instant::now();
        let exact: Vec<ComfortSeries> = plans
            .iter()
            .map(|p| entry_comfort(&entry.scene, p))
            .collect::<std::result::Result<_, _>>()?;
        exact_seconds += start.elapsed().as_secs_f64();
        let mut rng = SplitMix64::new(0x00c0_ffee ^ scenes as u64);
        let choices = [
            (0, ztrs_epo::data::human_entry(previous, &vocab)),
            (1, Some(rng.below(n as u64) as usize)),
            (1, Some(rng.below(n as u64) as usize)),
        ];
        for (kind, choice) in choices {
            let Some(choice) = choice else { continue };
            pairs[kind] += 1;
            let series = ztrs_epo::chosen_series(previous, &plans[choice])?;
            let truth: Vec<bool> = exact
                .iter()
                .map(|c| !extended_comfort_from_series(&series, c).comfortable)
                .collect();
            for ((table, &block), tally) in opened.iter().zip(&blocks).zip(&mut tallies) {
                let tally = &mut tally[kind];
                let rewards = table.scene(block)?;
                let start = Instant::now();
                let mut verdicts = Vec::with_capacity(n);
                for k in 0..n {
                    let (broken, again) = rewards
                        .ec_violation(&series, k, |k| entry_comfort(&entry.scene, &plans[k]))?;
                    tally.recomputed += usize::from(again);
                    verdicts.push(broken);
                }
                tally.seconds += start.elapsed().as_secs_f64();
                tally.mismatches += verdicts.iter().zip(&truth).filter(|(a, b)| a != b).count();
                tally.broken += verdicts.iter().filter(|&&b| b).count();
            }
        }
    }
    if pairs == [0, 0] {
        return Err(Error::input(
            "bench comfort",
            "no scene of the tables has a previous frame in the dataset",
        ));
    }
    let tables = opened
        .iter()
        .zip(&options.tables)
        .zip(tallies)
        .map(|((table, path), tallies)| {
            let layout = table.block_layout();
            TableRow {
                path: path.clone(),
                encoding: layout.comfort_encoding.name(),
                comfort_bytes: 4 * layout.comfort_bytes(),
                block_bytes: layout.len,
                tallies,
            }
        })
        .collect();
    Ok(Report {
        scenes,
        pairs,
        entries: n,
        exact_seconds,
        tables,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_table_is_refused_before_anything_is_read() {
        let error = run(&Options {
            dataset: "no/such/dataset.ztrs".into(),
            tables: Vec::new(),
            vocab: "no/such/vocab.npy".into(),
            max_scenes: 1,
        })
        .unwrap_err();
        assert_eq!(
            error.to_string(),
            "bench comfort: give one or more --table files (the same scenes, any encodings)"
        );
    }

    #[test]
    fn the_report_prints_a_line_per_table_and_kind_of_a_t_minus_1() {
        let tally = |seconds, recomputed| Tally {
            seconds,
            recomputed,
            mismatches: 0,
            broken: 10,
        };
        let report = Report {
            scenes: 2,
            pairs: [2, 4],
            entries: 100,
            exact_seconds: 0.01,
            tables: vec![TableRow {
                path: "t.rwd".into(),
                encoding: "compact",
                comfort_bytes: 10_000,
                block_bytes: 12_000,
                tallies: [tally(0.002, 1), tally(0.004, 0)],
            }],
        };
        let text = report.to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4, "{text}");
        assert!(
            lines[0].starts_with("2 scenes with a previous frame, 6 (scene, a_(t-1)) pairs x 100")
        );
        assert!(lines[0].ends_with("5.00 ms per scene"), "{}", lines[0]);
        assert_eq!(
            lines[1],
            "t.rwd: compact comfort, 100.0 bytes per entry (block 120.0 bytes per entry)"
        );
        assert!(lines[2].starts_with("  a_(t-1) human : verdicts 1.000 ms per pair (10000.0 ns per entry); recomputed 1 (0.500 %); broken 5.00 %"), "{}", lines[2]);
        assert!(lines[3].starts_with("  a_(t-1) random: "), "{}", lines[3]);
    }
}
