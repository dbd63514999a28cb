//! How well a vocabulary covers recorded driving: for each recorded trajectory, the vocabulary entry
//! with the smallest average displacement (min-ADE over the 40 poses, x and y only), and that entry's
//! final displacement (at 4.0 s). Also the share of near-stationary entries.

use crate::{POSES, Trajectory, Vocabulary};
use rayon::prelude::*;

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

/// Linear-interpolation percentile (NumPy's default), `q` in [0, 1].
fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let at = q * (v.len() - 1) as f64;
    let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
    v[lo] + (v[hi] - v[lo]) * (at - lo as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_matches_numpy() {
        let mut v = vec![4.0, 1.0, 3.0, 2.0];
        assert!((percentile(&mut v, 0.95) - 3.85).abs() < 1e-12);
        assert!(percentile(&mut [], 0.5).is_nan());
    }
}
