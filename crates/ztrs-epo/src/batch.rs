//! A batch's targets read from the reward table, in the model's order: the 8 sub-scores per entry in
//! `ztrs_model::SCORE_HEADS` order (as stored: NC and DDC keep their 0.5) and Ψ per entry, the table's
//! reward less λ where the entry breaks extended comfort against a_{t−1}.

use crate::error::{Error, Result};
use crate::psi::psi;
use candle_core::{Device, Tensor};
use ztrs_epdms::comfort::ComfortSeries;
use ztrs_model::SCORE_HEADS;
use ztrs_model::loss::Targets;
use ztrs_rewards::{METRICS, Metric, RewardTable};

/// The table column of a scoring head (by its `ztrs_model::SCORE_HEADS` name).
pub fn head_metric(head: &str) -> Option<Metric> {
    Some(match head {
        "nc" => Metric::Nc,
        "dac" => Metric::Dac,
        "ttc" => Metric::Ttc,
        "ep" => Metric::Ep,
        "ddc" => Metric::Ddc,
        "lk" => Metric::Lk,
        "tlc" => Metric::Tlc,
        "hc" => Metric::Hc,
        _ => return None,
    })
}

/// The targets of the table's scenes `blocks`; `previous[b]` is the comfort series of a_{t−1} for
/// scene b, or `None` where the scene has no previous frame (then Ψ is the reward).
///
/// # Errors
/// [`Error::Input`] when `previous` and `blocks` differ in length, or when a compact table leaves an
/// EC verdict undecided (use [`table_targets_exact`] with the scenes); the table's errors (a block out
/// of range or corrupt); candle errors.
pub fn table_targets(
    table: &RewardTable,
    blocks: &[usize],
    previous: &[Option<ComfortSeries>],
    lambda: f32,
    device: &Device,
) -> Result<Targets> {
    let no_scenes = |s: usize, k: usize| -> Result<ComfortSeries> {
        Err(Error::Input {
            what: "exact comfort series".into(),
            reason: format!(
                "the compact table leaves EC of entry {k} of sample {s} undecided, and no scene was \
                 given to simulate it (table_targets_exact)"
            ),
        })
    };
    table_targets_exact(table, blocks, previous, lambda, device, &no_scenes).map(|(t, _)| t)
}

/// [`table_targets`], with `exact(s, k)` giving the exact comfort series of entry k of sample s
/// (`ztrs_rewards::compute::entry_comfort` of that sample's scene) where a compact table's code
/// leaves EC undecided ([`ztrs_rewards::SceneRewards::ec_violation`]); also returns how many entries
/// were recomputed (0 for the other encodings).
///
/// # Errors
/// As [`table_targets`], and `exact`'s errors.
pub fn table_targets_exact(
    table: &RewardTable,
    blocks: &[usize],
    previous: &[Option<ComfortSeries>],
    lambda: f32,
    device: &Device,
    exact: &dyn Fn(usize, usize) -> Result<ComfortSeries>,
) -> Result<(Targets, usize)> {
    if previous.len() != blocks.len() {
        return Err(Error::Input {
            what: "previous".into(),
            reason: format!(
                "{} a_(t-1) series for {} scenes",
                previous.len(),
                blocks.len()
            ),
        });
    }
    let (b, n) = (blocks.len(), table.vocabulary_len());
    let mut decoded = vec![0.0f32; b * METRICS.len() * n];
    table.decode_batch(blocks, &mut decoded)?;
    let column = |metric: Metric| METRICS.iter().position(|&m| m == metric).unwrap_or(0);
    let heads: Vec<usize> = SCORE_HEADS
        .iter()
        .map(|h| head_metric(h).map_or(0, column))
        .collect();
    let reward_column = column(Metric::Reward);
    let mut sub_scores = vec![0.0f32; b * n * heads.len()];
    let mut all_psi = Vec::with_capacity(b * n);
    let mut recomputed = 0usize;
    for (s, (&block, prev)) in blocks.iter().zip(previous).enumerate() {
        let scene = &decoded[s * METRICS.len() * n..][..METRICS.len() * n];
        for k in 0..n {
            for (h, &c) in heads.iter().enumerate() {
                sub_scores[(s * n + k) * heads.len() + h] = scene[c * n + k];
            }
        }
        let reward = &scene[reward_column * n..][..n];
        let violations: Vec<bool> = match prev {
            Some(series) => {
                let rewards = table.scene(block)?;
                let mut v = Vec::with_capacity(n);
                for k in 0..n {
                    let (broken, again) = rewards.ec_violation(series, k, |k| exact(s, k))?;
                    recomputed += usize::from(again);
                    v.push(broken);
                }
                v
            }
            None => vec![false; n],
        };
        all_psi.extend(psi(reward, &violations, lambda)?);
    }
    let targets = Targets {
        sub_scores: Tensor::from_vec(sub_scores, (b, n, heads.len()), device)?,
        psi: Tensor::from_vec(all_psi, (b, n), device)?,
    };
    Ok((targets, recomputed))
}
