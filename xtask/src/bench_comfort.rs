//! `cargo xtask bench comfort --dataset D --table T1 T2 ...`: what a comfort encoding costs training.
//!
//! For every scene of the tables that has a previous frame in the dataset, a_{t−1} is simulated in the
//! previous frame (as training does, `ztrs_epo::chosen_series`) for three choices of it: the entry
//! nearest the recorded human future and two seeded random entries. Against each, every vocabulary
//! entry's EC verdict is taken three ways: from the exact series (every entry simulated again,
//! `ztrs_rewards::compute::entry_comfort`), and from each table (`SceneRewards::ec_violation`, which
//! for a compact table recomputes the entries its code leaves undecided). Printed per table: bytes of
//! comfort per entry, the verdict loop's time per (scene, a_{t−1}) pair including recomputes, the share
//! of entries recomputed, and the verdicts that differ from the exact ones.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_epdms::comfort::{ComfortSeries, extended_comfort_from_series};
use ztrs_rewards::compute::entry_comfort;
use ztrs_rewards::{RewardTable, Verify};
use ztrs_scene::Dataset;
use ztrs_vocab::Vocabulary;
use ztrs_vocab::rng::SplitMix64;

/// What one table gave.
#[derive(Default)]
struct Tally {
    seconds: f64,
    recomputed: usize,
    mismatches: usize,
    broken: usize,
}

pub(crate) fn run(
    dataset: &Path,
    tables: &[PathBuf],
    vocab: &Path,
    max_scenes: usize,
) -> Result<()> {
    if tables.is_empty() {
        bail!("bench comfort: give one or more --table files (the same scenes, any encodings)");
    }
    let dataset = Dataset::load(dataset).with_context(|| dataset.display().to_string())?;
    let vocab = Vocabulary::load_npy(vocab).with_context(|| vocab.display().to_string())?;
    let opened: Vec<RewardTable> = tables
        .iter()
        .map(|t| RewardTable::open(t, Verify::Full).with_context(|| t.display().to_string()))
        .collect::<Result<_>>()?;
    let n = vocab.len();
    for (t, path) in opened.iter().zip(tables) {
        if t.vocabulary_len() != n {
            bail!(
                "{}: {} entries, the vocabulary has {n}",
                path.display(),
                t.vocabulary_len()
            );
        }
    }
    let plans: Vec<_> = (0..n).filter_map(|k| vocab.poses(k)).collect();
    // Per table: a_(t-1) nearest the human future, then a random entry.
    let mut tallies: Vec<[Tally; 2]> = opened.iter().map(|_| Default::default()).collect();
    let (mut scenes, mut exact_seconds) = (0usize, 0.0);
    let mut pairs = [0usize; 2];
    for entry in dataset.entries() {
        if scenes >= max_scenes {
            break;
        }
        let Some(previous) = entry.previous.as_ref() else {
            continue;
        };
        let blocks: Vec<usize> = match opened
            .iter()
            .map(|t| t.position(&entry.scene.id))
            .collect::<Option<Vec<_>>>()
        {
            Some(b) => b,
            None => continue,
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
        bail!("bench comfort: no scene of the tables has a previous frame in the dataset");
    }
    println!(
        "{scenes} scenes with a previous frame, {} (scene, a_(t-1)) pairs x {n} entries (a_(t-1): {} \
         nearest the human future, {} random); the exact series of every entry simulated again: \
         {:.2} ms per scene",
        pairs[0] + pairs[1],
        pairs[0],
        pairs[1],
        exact_seconds / scenes as f64 * 1e3
    );
    for ((table, path), tally) in opened.iter().zip(tables).zip(&tallies) {
        let layout = table.block_layout();
        let comfort_bytes = 4 * layout.comfort_bytes();
        println!(
            "{}: {} comfort, {:.1} bytes per entry (block {:.1} bytes per entry)",
            path.display(),
            layout.comfort_encoding.name(),
            comfort_bytes as f64 / n as f64,
            layout.len as f64 / n as f64,
        );
        for (kind, (tally, &pairs)) in ["human", "random"].iter().zip(tally.iter().zip(&pairs)) {
            if pairs == 0 {
                continue;
            }
            let verdicts = (pairs * n) as f64;
            println!(
                "  a_(t-1) {kind:6}: verdicts {:.3} ms per pair ({:.1} ns per entry); recomputed {} \
                 ({:.3} %); broken {:.2} %; differing from the exact series: {}",
                tally.seconds / pairs as f64 * 1e3,
                tally.seconds / verdicts * 1e9,
                tally.recomputed,
                tally.recomputed as f64 / verdicts * 100.0,
                tally.broken as f64 / verdicts * 100.0,
                tally.mismatches
            );
        }
    }
    Ok(())
}
