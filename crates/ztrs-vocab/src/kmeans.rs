//! k-means over row-major `f32` points: k-means++ seeding and Lloyd iterations, exact and parallel.
//!
//! - **Seeding**: k-means++ (Arthur and Vassilvitskii 2007), one candidate per step, drawn with
//!   [`SplitMix64`]. The distance of each point to its nearest chosen centre is kept and only updated
//!   where the new centre can be closer (triangle inequality: skipped when
//!   d(new, nearest) ≥ 2·d(point, nearest)).
//! - **Lloyd**: each iteration assigns every point to its nearest centre, then moves every centre to the
//!   mean of its points. The assignment is exact Lloyd, accelerated with Yinyang bounds (Ding et al.
//!   2015): the centres are split into groups (k-means of the initial centres), each point keeps an
//!   upper bound on the distance to its centre and a lower bound per group, moved by the centres' drifts;
//!   only groups whose bound fails are searched. The first iteration searches everything.
//! - **Distance kernel**: candidate distances are computed as `‖x‖² + ‖c‖² − 2 x·c` with f32 dot
//!   products over centres transposed into panels of 16 (register-blocked: 4 points × 16 centres in the
//!   first, full pass; 1 point × 16 centres with 4 partial sums in the group searches). From a rigorous
//!   bound on its rounding error, each value gives a lower and an upper bound on the true distance;
//!   every centre whose lower bound does not exceed the smallest upper bound is re-checked with the
//!   exact difference-form squared distance, so labels are the exact `(dist2, id)` minimum whatever the
//!   kernel's rounding, and the Yinyang lower bounds stay valid.
//! - **Empty clusters** take the points farthest from their centres (largest upper bound, lowest index
//!   first), as scikit-learn does.
//! - **Stopping**: when no label changes (strict convergence), when the sum of squared centre shifts is at
//!   most `tol × mean per-dimension variance` (scikit-learn's rule; `tol = 0` leaves only strict
//!   convergence), or after `max_iter` iterations. A final assignment then matches the labels to the
//!   returned centres, and the inertia (sum of squared distances, f64) is computed exactly.
//!
//! Determinism: every per-point computation is independent of the others, distances are summed in a
//! fixed order with 8 fixed partial sums, and every reduction runs over fixed chunks combined in index
//! order in f64, so results are bit-identical for a seed and any rayon thread count. Ties go to the
//! lowest centre index among the centres a point examines.

use crate::rng::SplitMix64;
use crate::{Error, Result};
use rayon::prelude::*;

/// Points per parallel work item (fixed so that reductions do not depend on the thread count).
const CHUNK: usize = 256;
/// Target number of centres per Yinyang group.
const GROUP_SIZE: usize = 128;
/// Safety factor on bound comparisons (f32 rounding of distances).
const BOUND_SLACK: f32 = 1.0 - 1e-5;

/// Settings of one k-means run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KMeansConfig {
    /// Number of clusters (1 ≤ k ≤ number of points).
    pub k: usize,
    /// Seed of the k-means++ draws.
    pub seed: u64,
    /// Maximum number of Lloyd iterations (≥ 1).
    pub max_iter: usize,
    /// Relative tolerance on the centre shift (≥ 0; scikit-learn's `tol`).
    pub tol: f64,
}

/// One Lloyd iteration, as reported to the progress callback and kept in the result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IterationStats {
    /// 1-based iteration number.
    pub iteration: usize,
    /// Inertia of the assignment of this iteration against the centres it was made with.
    pub inertia: f64,
    /// Points whose label changed (all points in the first iteration).
    pub changed: usize,
    /// Sum of squared centre shifts of the update that followed (0 if none).
    pub shift: f64,
    /// Point–centre distances computed by the assignment.
    pub distance_evaluations: u64,
    /// Clusters that were empty and re-seeded.
    pub empty_clusters: usize,
}

/// Progress of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Progress {
    /// k-means++ has chosen `done` of `total` centres.
    Seeding {
        /// Centres chosen.
        done: usize,
        /// k.
        total: usize,
    },
    /// A Lloyd iteration finished.
    Iteration(IterationStats),
}

/// The outcome of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct KMeansResult {
    /// Row-major `k × dim` centres.
    pub centres: Vec<f32>,
    /// The centre of each point (nearest to the returned centres).
    pub labels: Vec<u32>,
    /// Sum of squared distances of the points to their centres.
    pub inertia: f64,
    /// Lloyd iterations run.
    pub iterations: usize,
    /// `true` if a stopping rule other than `max_iter` fired.
    pub converged: bool,
    /// Per-iteration statistics.
    pub history: Vec<IterationStats>,
}

/// Row-major points of dimension `dim`, checked: at least one, all finite.
#[derive(Clone, Copy, Debug)]
pub struct Points<'a> {
    data: &'a [f32],
    dim: usize,
}

impl<'a> Points<'a> {
    /// Checks the shape and the values.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a zero dimension, a length that is not a multiple of it or no point;
    /// [`Error::NonFiniteInput`] naming the row and column of a NaN or infinity.
    pub fn new(data: &'a [f32], dim: usize) -> Result<Self> {
        if dim == 0 {
            return Err(invalid("dim", "must be positive".into()));
        }
        if !data.len().is_multiple_of(dim) {
            return Err(invalid(
                "data",
                format!("{} values is not a multiple of dim = {dim}", data.len()),
            ));
        }
        if data.is_empty() {
            return Err(invalid("data", "no points".into()));
        }
        if let Some(at) = data.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteInput {
                row: at / dim,
                column: at % dim,
            });
        }
        Ok(Points { data, dim })
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.data.len() / self.dim
    }

    /// Always `false` (checked at construction).
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    fn row(&self, i: usize) -> &'a [f32] {
        &self.data[i * self.dim..(i + 1) * self.dim]
    }
}

fn invalid(field: &str, reason: String) -> Error {
    Error::InvalidInput {
        field: field.to_string(),
        reason,
    }
}

impl KMeansConfig {
    /// Checks the settings against a number of points.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the setting.
    pub fn validate(&self, n: usize) -> Result<()> {
        if self.k == 0 {
            return Err(invalid("k", "must be positive".into()));
        }
        if self.k > n {
            return Err(invalid(
                "k",
                format!("k = {} exceeds the number of points ({n})", self.k),
            ));
        }
        if u32::try_from(self.k).is_err() {
            return Err(invalid("k", "too large".into()));
        }
        if self.max_iter == 0 {
            return Err(invalid("max_iter", "must be positive".into()));
        }
        if !(self.tol.is_finite() && self.tol >= 0.0) {
            return Err(invalid("tol", "must be finite and non-negative".into()));
        }
        Ok(())
    }
}

/// Squared Euclidean distance with 8 fixed partial sums (the same bits whatever the SIMD width).
#[inline(always)]
pub(crate) fn dist2(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0f32; 8];
    let (a8, ar) = a.as_chunks::<8>();
    let (b8, br) = b.as_chunks::<8>();
    for (x, y) in a8.iter().zip(b8) {
        step8(&mut acc, x, y);
    }
    for (l, (x, y)) in ar.iter().zip(br).enumerate() {
        let d = x - y;
        acc[l] += d * d;
    }
    reduce8(&acc)
}

/// `acc[l] += (x[l] − y[l])²` for the 8 lanes (one vector operation each on AVX2).
#[inline(always)]
fn step8(acc: &mut [f32; 8], x: &[f32; 8], y: &[f32; 8]) {
    let mut d = [0f32; 8];
    for l in 0..8 {
        d[l] = x[l] - y[l];
    }
    for l in 0..8 {
        acc[l] += d[l] * d[l];
    }
}

#[inline(always)]
fn reduce8(acc: &[f32; 8]) -> f32 {
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))
}

/// Centres per panel of the dot-product kernel (the lanes of its accumulators).
const LANES: usize = 16;
/// Points per tile of the full-pass kernel.
const TILE: usize = 4;

/// Squared norms of the points and the error model of the dot-product kernel.
///
/// Distances are filtered with `‖x‖² + ‖c‖² − 2 x·c` (f32, fixed order) and then re-checked exactly
/// with [`dist2`]. For a point `x` and a centre `c`, the filtered value is within
/// `slack × (‖x‖² + ‖c‖²)` of the true squared distance (rounding of the `dim`-term dot product, of the
/// norms and of the sums: (dim + 4) units of roundoff, taken as dim + 16), and [`dist2`] is within a
/// relative `rel` of it ((dim + 4) units, taken as dim + 16).
struct PointNorms {
    /// Squared norm of each point.
    norms: Vec<f32>,
    /// Absolute error factor of the kernel.
    slack: f32,
    /// Relative error of [`dist2`].
    rel: f32,
}

impl PointNorms {
    fn new(points: Points<'_>) -> Self {
        let dim = points.dim();
        let norms = points.data.chunks_exact(dim).map(norm2).collect();
        let units = (dim + 16) as f32 * f32::EPSILON / 2.0;
        PointNorms {
            norms,
            slack: units,
            rel: units,
        }
    }

    /// Factor turning the smallest upper bound into the candidate threshold on lower bounds:
    /// `dist2(c) ≤ dist2(best)` is possible only if `lo(c)·(1 − rel) ≤ hi_min·(1 + rel)`.
    fn widen(&self) -> f32 {
        (1.0 + self.rel) / (1.0 - self.rel) * (1.0 + 4.0 * f32::EPSILON)
    }
}

/// Squared norm, summed in f64.
fn norm2(row: &[f32]) -> f32 {
    row.iter()
        .map(|&v| f64::from(v) * f64::from(v))
        .sum::<f64>() as f32
}

/// Centres in group order, transposed into panels of [`LANES`] centres (`dim × LANES` each); every
/// group starts a new panel, the unused lanes are padding.
struct Panels {
    /// `panels × dim × LANES` coordinates (padding 0).
    data: Vec<f32>,
    /// `panels × LANES` values `‖c‖²·(1 − slack)`, for lower bounds (padding +∞, never a candidate).
    norms_lo: Vec<f32>,
    /// `panels × LANES` values `2·slack·‖c‖²`, added to a lower bound to get the upper bound.
    widths: Vec<f32>,
    /// `panels × LANES` centre ids (padding `u32::MAX`).
    ids: Vec<u32>,
    /// First panel of each group (length groups + 1).
    first: Vec<usize>,
    dim: usize,
}

impl Panels {
    fn new(centres: &[f32], grouping: &Grouping, norms: &PointNorms, dim: usize) -> Self {
        let groups = grouping.start.len() - 1;
        let mut first = Vec::with_capacity(groups + 1);
        let mut ids = Vec::new();
        first.push(0);
        for g in 0..groups {
            let members = &grouping.order[grouping.start[g]..grouping.start[g + 1]];
            ids.extend_from_slice(members);
            ids.resize(ids.len().next_multiple_of(LANES), u32::MAX);
            first.push(ids.len() / LANES);
        }
        let mut data = vec![0f32; ids.len() * dim];
        let mut norms_lo = vec![f32::INFINITY; ids.len()];
        let mut widths = vec![f32::INFINITY; ids.len()];
        for (slot, &id) in ids.iter().enumerate() {
            if id == u32::MAX {
                continue;
            }
            let row = centre(centres, id, dim);
            let (panel, lane) = (slot / LANES, slot % LANES);
            for (d, &v) in row.iter().enumerate() {
                data[(panel * dim + d) * LANES + lane] = v;
            }
            let n = norm2(row);
            norms_lo[slot] = n * (1.0 - norms.slack);
            widths[slot] = 2.0 * norms.slack * n;
        }
        Panels {
            data,
            norms_lo,
            widths,
            ids,
            first,
            dim,
        }
    }

    fn panel(&self, p: usize) -> &[f32] {
        &self.data[p * self.dim * LANES..(p + 1) * self.dim * LANES]
    }

    fn lanes<T>(v: &[T], p: usize) -> &[T; LANES] {
        v[p * LANES..(p + 1) * LANES]
            .as_chunks::<LANES>()
            .0
            .first()
            .expect("a panel has LANES lanes")
    }
}

/// Dot products of [`TILE`] points with the [`LANES`] centres of a panel (register-blocked:
/// `TILE × LANES` independent accumulators, fixed summation order over the dimensions).
#[inline(always)]
fn tile_dots(rows: [&[f32]; TILE], panel: &[f32]) -> [[f32; LANES]; TILE] {
    let (cols, _) = panel.as_chunks::<LANES>();
    let rows = rows.map(|r| &r[..cols.len()]);
    let mut acc = [[0f32; LANES]; TILE];
    for (d, c) in cols.iter().enumerate() {
        for (a, r) in acc.iter_mut().zip(&rows) {
            axpy(a, r[d], c);
        }
    }
    acc
}

/// `acc += x·c`, lane-wise, fused (one rounding per step; the error bound of [`PointNorms`] holds
/// with or without fusion).
#[inline(always)]
fn axpy(acc: &mut [f32; LANES], x: f32, c: &[f32; LANES]) {
    for l in 0..LANES {
        acc[l] = x.mul_add(c[l], acc[l]);
    }
}

/// Dot products of one point with the [`LANES`] centres of a panel (four interleaved partial sums
/// over the dimensions, for independent dependency chains).
#[inline(always)]
fn point_dots(x: &[f32], panel: &[f32]) -> [f32; LANES] {
    let (cols, _) = panel.as_chunks::<LANES>();
    let x = &x[..cols.len()];
    let (mut a0, mut a1, mut a2, mut a3) =
        ([0f32; LANES], [0f32; LANES], [0f32; LANES], [0f32; LANES]);
    let (c4, cr) = cols.as_chunks::<4>();
    let (x4, xr) = x.as_chunks::<4>();
    for (cc, xx) in c4.iter().zip(x4) {
        axpy(&mut a0, xx[0], &cc[0]);
        axpy(&mut a1, xx[1], &cc[1]);
        axpy(&mut a2, xx[2], &cc[2]);
        axpy(&mut a3, xx[3], &cc[3]);
    }
    for (c, &xv) in cr.iter().zip(xr) {
        axpy(&mut a0, xv, c);
    }
    let mut out = [0f32; LANES];
    for l in 0..LANES {
        out[l] = (a0[l] + a2[l]) + (a1[l] + a3[l]);
    }
    out
}

/// Smallest of the lanes.
#[inline(always)]
fn lane_min(v: &[f32; LANES]) -> f32 {
    v.iter()
        .fold(f32::INFINITY, |a, &b| if b < a { b } else { a })
}

/// Runs `f` with the widest SIMD instruction set the CPU has enabled for code generation. [`dist2`]
/// uses no fused operations and a summation order fixed in the source, so its bits do not depend on
/// it; the dot-product kernel uses `mul_add` (an FMA instruction where the CPU has one, a slower
/// software fused multiply-add otherwise), which only selects the centres that [`dist2`] re-checks.
#[inline(always)]
fn simd<R>(f: impl FnOnce() -> R) -> R {
    pulp::Arch::new().dispatch(f)
}

/// k-means++ seeding: `k` distinct-draw centres (row-major), and for each point its nearest one.
///
/// # Errors
/// As [`KMeansConfig::validate`].
pub fn kmeans_plus_plus(
    points: Points<'_>,
    k: usize,
    seed: u64,
    progress: &mut dyn FnMut(Progress),
) -> Result<Vec<f32>> {
    let n = points.len();
    let dim = points.dim();
    KMeansConfig {
        k,
        seed,
        max_iter: 1,
        tol: 0.0,
    }
    .validate(n)?;
    let mut rng = SplitMix64::new(seed);
    let mut centres = Vec::with_capacity(k * dim);
    let first = rng.below(n as u64) as usize;
    centres.extend_from_slice(points.row(first));
    let mut nearest = vec![0u32; n];
    let mut d2 = vec![0f32; n];
    let mut chunk_sums: Vec<f64> = d2
        .par_chunks_mut(CHUNK)
        .enumerate()
        .map(|(c, out)| {
            simd(
                #[inline(always)]
                || {
                    let mut s = 0f64;
                    for (j, o) in out.iter_mut().enumerate() {
                        *o = dist2(points.row(c * CHUNK + j), &centres[..dim]);
                        s += f64::from(*o);
                    }
                    s
                },
            )
        })
        .collect();
    let report_every = (k / 200).max(1);
    let mut between = vec![0f32; k];
    for j in 1..k {
        let total: f64 = chunk_sums.iter().sum();
        let chosen = if total > 0.0 {
            let mut r = rng.next_f64() * total;
            let mut pick = None;
            for (c, &s) in chunk_sums.iter().enumerate() {
                if r < s {
                    let start = c * CHUNK;
                    let end = (start + CHUNK).min(n);
                    let mut last_positive = None;
                    for (i, &v) in d2[start..end].iter().enumerate() {
                        if v > 0.0 {
                            last_positive = Some(start + i);
                            if r < f64::from(v) {
                                pick = last_positive;
                                break;
                            }
                            r -= f64::from(v);
                        }
                    }
                    pick = pick.or(last_positive);
                    break;
                }
                r -= s;
            }
            pick.or_else(|| d2.iter().rposition(|&v| v > 0.0))
                .unwrap_or(0)
        } else {
            // Fewer distinct points than k: any point (the duplicate centre will be re-seeded or stay
            // empty-handled by Lloyd).
            rng.below(n as u64) as usize
        };
        let new = points.row(chosen).to_vec();
        // Distances from the new centre to the previous ones, for the triangle-inequality skip.
        between[..j]
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                simd(
                    #[inline(always)]
                    || {
                        for (i, o) in out.iter_mut().enumerate() {
                            let at = (c * CHUNK + i) * dim;
                            *o = dist2(&centres[at..at + dim], &new);
                        }
                    },
                )
            });
        let between = &between;
        let new_ref = &new;
        chunk_sums = d2
            .par_chunks_mut(CHUNK)
            .zip(nearest.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, (out, near))| {
                simd(
                    #[inline(always)]
                    || {
                        let mut s = 0f64;
                        for (i, (o, a)) in out.iter_mut().zip(near.iter_mut()).enumerate() {
                            // d(new, a) >= 2 d(x, a)  <=>  d²(new, a) >= 4 d²(x, a): new cannot be closer.
                            if between[*a as usize] * BOUND_SLACK < 4.0 * *o {
                                let d = dist2(points.row(c * CHUNK + i), new_ref);
                                if d < *o {
                                    *o = d;
                                    *a = j as u32;
                                }
                            }
                            s += f64::from(*o);
                        }
                        s
                    },
                )
            })
            .collect();
        centres.extend_from_slice(&new);
        if j % report_every == 0 || j + 1 == k {
            progress(Progress::Seeding {
                done: j + 1,
                total: k,
            });
        }
    }
    Ok(centres)
}

/// k-means++ then Lloyd.
///
/// # Errors
/// As [`Points::new`] and [`KMeansConfig::validate`].
pub fn kmeans(
    points: Points<'_>,
    config: &KMeansConfig,
    progress: &mut dyn FnMut(Progress),
) -> Result<KMeansResult> {
    config.validate(points.len())?;
    let init = kmeans_plus_plus(points, config.k, config.seed, progress)?;
    lloyd(points, init, config, progress)
}

/// Per-point state of the bounded assignment.
struct Bounds {
    labels: Vec<u32>,
    upper: Vec<f32>,
    /// `n × groups` lower bounds.
    lower: Vec<f32>,
    groups: usize,
}

/// Centres laid out by group, with the drift bookkeeping.
struct Grouping {
    /// Centre ids in group order.
    order: Vec<u32>,
    /// Start of each group in `order` (length groups + 1).
    start: Vec<usize>,
    /// Group of each centre id.
    group_of: Vec<u32>,
}

/// Lloyd iterations from given centres (row-major `k × dim`; `config.k` must match).
///
/// # Errors
/// [`Error::InvalidInput`] if the centres do not have `k × dim` finite values, and as
/// [`KMeansConfig::validate`].
pub fn lloyd(
    points: Points<'_>,
    init: Vec<f32>,
    config: &KMeansConfig,
    progress: &mut dyn FnMut(Progress),
) -> Result<KMeansResult> {
    let n = points.len();
    let dim = points.dim();
    let k = config.k;
    config.validate(n)?;
    if init.len() != k * dim {
        return Err(invalid(
            "init",
            format!("{} values, expected k × dim = {}", init.len(), k * dim),
        ));
    }
    if init.iter().any(|v| !v.is_finite()) {
        return Err(invalid("init", "non-finite value".into()));
    }
    let tol_scaled = config.tol * mean_variance(points);
    let grouping = group_centres(&init, k, dim);
    let norms = PointNorms::new(points);
    let mut centres = init;
    let groups = grouping.start.len() - 1;
    let mut bounds = Bounds {
        labels: vec![0; n],
        upper: vec![0.0; n],
        lower: vec![0.0; n * groups],
        groups,
    };
    let mut history = Vec::new();
    let mut converged = false;
    let mut drift = vec![0f32; k];
    let mut strict = false;
    for iteration in 1..=config.max_iter {
        let panels = Panels::new(&centres, &grouping, &norms, dim);
        let (changed, evaluations) = if iteration == 1 {
            let evaluations =
                full_assign(points, &norms, &centres, &grouping, &panels, &mut bounds);
            (n, evaluations)
        } else {
            bounded_assign(
                points,
                &norms,
                &centres,
                &grouping,
                &panels,
                &drift,
                &mut bounds,
            )
        };
        let inertia = inertia_of(points, &centres, &bounds.labels);
        let mut stats = IterationStats {
            iteration,
            inertia,
            changed,
            shift: 0.0,
            distance_evaluations: evaluations,
            empty_clusters: 0,
        };
        if iteration > 1 && changed == 0 {
            converged = true;
            strict = true;
            history.push(stats);
            progress(Progress::Iteration(stats));
            break;
        }
        let (new, empty) = update(points, &centres, &bounds, k);
        drift = simd(|| {
            (0..k)
                .into_par_iter()
                .map(|c| {
                    dist2(
                        &centres[c * dim..(c + 1) * dim],
                        &new[c * dim..(c + 1) * dim],
                    )
                    .sqrt()
                })
                .collect()
        });
        stats.shift = drift.iter().map(|&d| f64::from(d) * f64::from(d)).sum();
        stats.empty_clusters = empty;
        centres = new;
        history.push(stats);
        progress(Progress::Iteration(stats));
        if stats.shift <= tol_scaled {
            converged = true;
            break;
        }
    }
    if !strict {
        let panels = Panels::new(&centres, &grouping, &norms, dim);
        let _ = bounded_assign(
            points,
            &norms,
            &centres,
            &grouping,
            &panels,
            &drift,
            &mut bounds,
        );
    }
    let inertia = inertia_of(points, &centres, &bounds.labels);
    Ok(KMeansResult {
        centres,
        labels: bounds.labels,
        inertia,
        iterations: history.len(),
        converged,
        history,
    })
}

/// Mean over dimensions of the per-dimension variance (f64, fixed chunks).
fn mean_variance(points: Points<'_>) -> f64 {
    let (n, dim) = (points.len(), points.dim());
    let sums: Vec<Vec<f64>> = points
        .data
        .par_chunks(CHUNK * dim)
        .map(|chunk| {
            let mut s = vec![0f64; 2 * dim];
            for row in chunk.chunks_exact(dim) {
                for (j, &v) in row.iter().enumerate() {
                    s[j] += f64::from(v);
                    s[dim + j] += f64::from(v) * f64::from(v);
                }
            }
            s
        })
        .collect();
    let mut total = vec![0f64; 2 * dim];
    for s in &sums {
        for (t, v) in total.iter_mut().zip(s) {
            *t += v;
        }
    }
    let nf = n as f64;
    (0..dim)
        .map(|j| (total[dim + j] / nf - (total[j] / nf).powi(2)).max(0.0))
        .sum::<f64>()
        / dim as f64
}

/// Groups of centres for the Yinyang bounds: a few Lloyd iterations over the centres themselves,
/// seeded with evenly spaced centres.
fn group_centres(centres: &[f32], k: usize, dim: usize) -> Grouping {
    let groups = k.div_ceil(GROUP_SIZE).max(1);
    let mut seeds: Vec<f32> = (0..groups)
        .flat_map(|g| {
            let c = g * k / groups;
            centres[c * dim..(c + 1) * dim].to_vec()
        })
        .collect();
    let mut group_of = vec![0u32; k];
    for _ in 0..5 {
        group_of = simd(|| {
            (0..k)
                .into_par_iter()
                .map(|c| {
                    let row = &centres[c * dim..(c + 1) * dim];
                    let mut best = (f32::INFINITY, 0u32);
                    for g in 0..groups {
                        let d = dist2(row, &seeds[g * dim..(g + 1) * dim]);
                        if d < best.0 {
                            best = (d, g as u32);
                        }
                    }
                    best.1
                })
                .collect()
        });
        let mut sums = vec![0f64; groups * dim];
        let mut counts = vec![0usize; groups];
        for (c, &g) in group_of.iter().enumerate() {
            counts[g as usize] += 1;
            for (s, &v) in sums[g as usize * dim..(g as usize + 1) * dim]
                .iter_mut()
                .zip(&centres[c * dim..(c + 1) * dim])
            {
                *s += f64::from(v);
            }
        }
        for g in 0..groups {
            if counts[g] > 0 {
                for j in 0..dim {
                    seeds[g * dim + j] = (sums[g * dim + j] / counts[g] as f64) as f32;
                }
            }
        }
    }
    let mut order: Vec<u32> = (0..k as u32).collect();
    order.sort_by_key(|&c| (group_of[c as usize], c));
    let mut start = vec![0usize; groups + 1];
    for &g in &group_of {
        start[g as usize + 1] += 1;
    }
    for g in 0..groups {
        start[g + 1] += start[g];
    }
    Grouping {
        order,
        start,
        group_of,
    }
}

/// `(distance, centre id)` ordering: smaller distance, then lower id.
#[inline(always)]
fn better(d: f32, c: u32, best_d: f32, best_c: u32) -> bool {
    d < best_d || (d == best_d && c < best_c)
}

/// The row of centre `id`.
#[inline(always)]
fn centre(centres: &[f32], id: u32, dim: usize) -> &[f32] {
    &centres[id as usize * dim..(id as usize + 1) * dim]
}

/// First assignment: every centre, with the blocked dot-product kernel, then an exact [`dist2`]
/// re-check of the centres that the kernel's error bounds cannot rule out, so that the label is the
/// exact `(dist2, id)` minimum. Returns the number of distance evaluations.
fn full_assign(
    points: Points<'_>,
    norms: &PointNorms,
    centres: &[f32],
    grouping: &Grouping,
    panels: &Panels,
    bounds: &mut Bounds,
) -> u64 {
    let dim = points.dim();
    let groups = bounds.groups;
    let rechecks: u64 = bounds
        .labels
        .par_chunks_mut(CHUNK)
        .zip(bounds.upper.par_chunks_mut(CHUNK))
        .zip(bounds.lower.par_chunks_mut(CHUNK * groups))
        .enumerate()
        .map(|(c, ((labels, upper), lower))| {
            simd(
                #[inline(always)]
                || {
                    let m = labels.len();
                    let base = c * CHUNK;
                    // Per point and group: (min, its id, second min) of the lower bounds less the
                    // point's part (`‖c‖²(1 − slack) − 2 x·c`); per point: min of the upper bounds.
                    let mut gm = vec![(f32::INFINITY, u32::MAX, f32::INFINITY); m * groups];
                    let mut hi = vec![f32::INFINITY; m];
                    for g in 0..groups {
                        for p in panels.first[g]..panels.first[g + 1] {
                            let panel = panels.panel(p);
                            let lo_norms = Panels::lanes(&panels.norms_lo, p);
                            let widths = Panels::lanes(&panels.widths, p);
                            let ids = Panels::lanes(&panels.ids, p);
                            for t in (0..m).step_by(TILE) {
                                let rows: [&[f32]; TILE] =
                                    std::array::from_fn(|j| points.row(base + (t + j).min(m - 1)));
                                let acc = tile_dots(rows, panel);
                                for (j, a) in acc.iter().enumerate().take(m - t) {
                                    let mut lo = [0f32; LANES];
                                    let mut up = [0f32; LANES];
                                    for l in 0..LANES {
                                        lo[l] = lo_norms[l] - 2.0 * a[l];
                                        up[l] = lo[l] + widths[l];
                                    }
                                    let h = &mut hi[t + j];
                                    *h = h.min(lane_min(&up));
                                    let st = &mut gm[(t + j) * groups + g];
                                    if lane_min(&lo) < st.2 {
                                        for (&d, &id) in lo.iter().zip(ids) {
                                            if better(d, id, st.0, st.1) {
                                                st.2 = st.0;
                                                st.0 = d;
                                                st.1 = id;
                                            } else if d < st.2 {
                                                st.2 = d;
                                            }
                                        }
                                    }
                                }
                            }
                        }
                    }
                    let mut rechecks = 0u64;
                    let widen = norms.widen();
                    for (i, (label, up)) in labels.iter_mut().zip(upper.iter_mut()).enumerate() {
                        let x = points.row(base + i);
                        let nx = norms.norms[base + i];
                        let (nx_lo, nx_hi) = (nx * (1.0 - norms.slack), nx * (1.0 + norms.slack));
                        // Candidates: lower bound ≤ threshold (as `lo − nx_lo`).
                        let threshold = (nx_hi + hi[i]) * widen - nx_lo;
                        let gm = &gm[i * groups..(i + 1) * groups];
                        let mut best = (f32::INFINITY, u32::MAX);
                        for (g, s) in gm.iter().enumerate() {
                            if s.0 > threshold {
                                continue;
                            }
                            let members: &[u32] = if s.2 <= threshold {
                                &grouping.order[grouping.start[g]..grouping.start[g + 1]]
                            } else {
                                std::slice::from_ref(&s.1)
                            };
                            for &id in members {
                                let d = dist2(x, centre(centres, id, dim));
                                rechecks += 1;
                                if better(d, id, best.0, best.1) {
                                    best = (d, id);
                                }
                            }
                        }
                        *label = best.1;
                        *up = best.0.sqrt();
                        let lower = &mut lower[i * groups..(i + 1) * groups];
                        for (l, s) in lower.iter_mut().zip(gm) {
                            let v = if s.1 == best.1 { s.2 } else { s.0 };
                            *l = ((nx_lo + v) * (1.0 - norms.rel)).max(0.0).sqrt();
                        }
                    }
                    rechecks
                },
            )
        })
        .sum();
    (points.len() * centres.len() / dim) as u64 + rechecks
}

/// Exact search of group `g` for a point, its current best `skip` excluded: bounds from the kernel,
/// then [`dist2`] for the centres that can be the group's minimum and at most `cap` away. Returns
/// (distance, id, lower bound on the others), in distance (not squared) units; the id is `u32::MAX`
/// and the distance a lower bound (at least `cap`) when no centre of the group can be that close.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn search_group(
    x: &[f32],
    nx: f32,
    norms: &PointNorms,
    centres: &[f32],
    panels: &Panels,
    g: usize,
    skip: u32,
    cap: f32,
    scratch: &mut Vec<f32>,
    evaluations: &mut u64,
) -> (f32, u32, f32) {
    let dim = panels.dim;
    let (first, last) = (panels.first[g], panels.first[g + 1]);
    let nx_lo = nx * (1.0 - norms.slack);
    let ids = &panels.ids[first * LANES..last * LANES];
    scratch.clear();
    let mut hi = f32::INFINITY;
    for p in first..last {
        let dots = point_dots(x, panels.panel(p));
        let lo_norms = Panels::lanes(&panels.norms_lo, p);
        let widths = Panels::lanes(&panels.widths, p);
        let lane_ids = Panels::lanes(&panels.ids, p);
        let mut lo = [0f32; LANES];
        let mut up = [0f32; LANES];
        for l in 0..LANES {
            lo[l] = lo_norms[l] - 2.0 * dots[l];
            up[l] = if lane_ids[l] == skip {
                f32::INFINITY
            } else {
                lo[l] + widths[l]
            };
        }
        hi = hi.min(lane_min(&up));
        scratch.extend_from_slice(&lo);
    }
    *evaluations += ids.iter().filter(|&&id| id != u32::MAX).count() as u64;
    let nx_hi = nx * (1.0 + norms.slack);
    // Squared cap, rounded up.
    let cap2 = cap * cap * (1.0 + 4.0 * f32::EPSILON);
    let threshold = ((nx_hi + hi) * (1.0 + norms.rel)).min(cap2) / (1.0 - norms.rel)
        * (1.0 + 4.0 * f32::EPSILON)
        - nx_lo;
    let mut m = (f32::INFINITY, u32::MAX, f32::INFINITY);
    let mut others = f32::INFINITY;
    for (&v, &id) in scratch.iter().zip(ids) {
        if id == skip || id == u32::MAX {
            continue;
        }
        if v <= threshold {
            let d = dist2(x, centre(centres, id, dim)).sqrt();
            *evaluations += 1;
            if better(d, id, m.0, m.1) {
                m.2 = m.0;
                m.0 = d;
                m.1 = id;
            } else if d < m.2 {
                m.2 = d;
            }
        } else {
            others = others.min(v);
        }
    }
    let others = ((nx_lo + others) * (1.0 - norms.rel)).max(0.0).sqrt();
    if m.1 == u32::MAX {
        (others.max(cap), u32::MAX, f32::INFINITY)
    } else {
        (m.0, m.1, m.2.min(others))
    }
}

/// A bounded assignment after the centres moved by `drift`. Returns (labels changed, distance
/// evaluations).
fn bounded_assign(
    points: Points<'_>,
    norms: &PointNorms,
    centres: &[f32],
    grouping: &Grouping,
    panels: &Panels,
    drift: &[f32],
    bounds: &mut Bounds,
) -> (usize, u64) {
    let dim = points.dim();
    let groups = bounds.groups;
    let group_drift: Vec<f32> = (0..groups)
        .map(|g| {
            grouping.order[grouping.start[g]..grouping.start[g + 1]]
                .iter()
                .map(|&c| drift[c as usize])
                .fold(0f32, f32::max)
        })
        .collect();
    let group_drift = &group_drift;
    let per_chunk: Vec<(usize, u64)> = bounds
        .labels
        .par_chunks_mut(CHUNK)
        .zip(bounds.upper.par_chunks_mut(CHUNK))
        .zip(bounds.lower.par_chunks_mut(CHUNK * groups))
        .enumerate()
        .map(|(c, ((labels, upper), lower))| {
            simd(
                #[inline(always)]
                || {
                    let mut changed = 0usize;
                    let mut scratch = Vec::with_capacity(GROUP_SIZE * 2);
                    let mut evaluations = 0u64;
                    for (i, (label, up)) in labels.iter_mut().zip(upper.iter_mut()).enumerate() {
                        let lower = &mut lower[i * groups..(i + 1) * groups];
                        let mut global = f32::INFINITY;
                        for (l, &d) in lower.iter_mut().zip(group_drift) {
                            *l = (*l - d).max(0.0);
                            global = global.min(*l);
                        }
                        *up += drift[*label as usize];
                        if *up <= global * BOUND_SLACK {
                            continue;
                        }
                        let at = c * CHUNK + i;
                        let x = points.row(at);
                        let own = *label;
                        *up = dist2(x, centre(centres, own, dim)).sqrt();
                        evaluations += 1;
                        if *up <= global * BOUND_SLACK {
                            continue;
                        }
                        let nx = norms.norms[at];
                        let mut best = (*up, own);
                        for g in 0..groups {
                            if lower[g] * BOUND_SLACK >= best.0 {
                                continue;
                            }
                            // (min, id, second min) over the group, the current best excluded.
                            let m = search_group(
                                x,
                                nx,
                                norms,
                                centres,
                                panels,
                                g,
                                best.1,
                                best.0,
                                &mut scratch,
                                &mut evaluations,
                            );
                            if better(m.0, m.1, best.0, best.1) {
                                let previous_group = grouping.group_of[best.1 as usize] as usize;
                                if previous_group == g {
                                    lower[g] = m.2.min(best.0);
                                } else {
                                    lower[g] = m.2;
                                    lower[previous_group] = lower[previous_group].min(best.0);
                                }
                                best = (m.0, m.1);
                            } else {
                                lower[g] = m.0;
                            }
                        }
                        *up = best.0;
                        if best.1 != own {
                            *label = best.1;
                            changed += 1;
                        }
                    }
                    (changed, evaluations)
                },
            )
        })
        .collect();
    per_chunk
        .iter()
        .fold((0, 0), |(a, b), &(c, e)| (a + c, b + e))
}

/// Exact inertia of labels against centres (f64, fixed chunks).
fn inertia_of(points: Points<'_>, centres: &[f32], labels: &[u32]) -> f64 {
    let dim = points.dim();
    let sums: Vec<f64> = labels
        .par_chunks(CHUNK)
        .enumerate()
        .map(|(c, labels)| {
            simd(
                #[inline(always)]
                || {
                    labels
                        .iter()
                        .enumerate()
                        .map(|(i, &l)| {
                            let l = l as usize;
                            f64::from(dist2(
                                points.row(c * CHUNK + i),
                                &centres[l * dim..(l + 1) * dim],
                            ))
                        })
                        .sum::<f64>()
                },
            )
        })
        .collect();
    sums.iter().sum()
}

/// New centres (means of their points, summed in point order in f64) and the number of empty
/// clusters, which take the points with the largest upper bounds.
fn update(points: Points<'_>, centres: &[f32], bounds: &Bounds, k: usize) -> (Vec<f32>, usize) {
    let dim = points.dim();
    let mut start = vec![0usize; k + 1];
    for &l in &bounds.labels {
        start[l as usize + 1] += 1;
    }
    for c in 0..k {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut members = vec![0u32; bounds.labels.len()];
    for (i, &l) in bounds.labels.iter().enumerate() {
        members[fill[l as usize]] = i as u32;
        fill[l as usize] += 1;
    }
    let mut new: Vec<f32> = (0..k)
        .into_par_iter()
        .flat_map_iter(|c| {
            let mine = &members[start[c]..start[c + 1]];
            let mut sum = vec![0f64; dim];
            for &i in mine {
                for (s, &v) in sum.iter_mut().zip(points.row(i as usize)) {
                    *s += f64::from(v);
                }
            }
            let count = mine.len();
            let old = &centres[c * dim..(c + 1) * dim];
            sum.into_iter().zip(old).map(move |(s, &o)| {
                if count == 0 {
                    o
                } else {
                    (s / count as f64) as f32
                }
            })
        })
        .collect();
    let empty: Vec<usize> = (0..k).filter(|&c| start[c] == start[c + 1]).collect();
    if !empty.is_empty() {
        let mut far: Vec<u32> = (0..bounds.labels.len() as u32).collect();
        let take = empty.len().min(far.len());
        let order = |a: &u32, b: &u32| {
            bounds.upper[*b as usize]
                .total_cmp(&bounds.upper[*a as usize])
                .then(a.cmp(b))
        };
        far.select_nth_unstable_by(take - 1, order);
        far.truncate(take);
        far.sort_by(order);
        for (&c, &i) in empty.iter().zip(&far) {
            new[c * dim..(c + 1) * dim].copy_from_slice(points.row(i as usize));
        }
    }
    (new, empty.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` points around each of `centres` (dim = centres[0].len()), noise ±`spread`.
    fn blobs(centres: &[Vec<f32>], n: usize, spread: f32, seed: u64) -> (Vec<f32>, Vec<usize>) {
        let mut rng = SplitMix64::new(seed);
        let mut data = Vec::new();
        let mut truth = Vec::new();
        for i in 0..n {
            for (c, centre) in centres.iter().enumerate() {
                let _ = i;
                data.extend(
                    centre
                        .iter()
                        .map(|&v| v + spread * (2.0 * rng.next_f64() as f32 - 1.0)),
                );
                truth.push(c);
            }
        }
        (data, truth)
    }

    fn random(n: usize, dim: usize, seed: u64) -> Vec<f32> {
        let mut rng = SplitMix64::new(seed);
        (0..n * dim)
            .map(|i| (rng.next_f64() as f32) * if i % 3 == 0 { 10.0 } else { 1.0 })
            .collect()
    }

    fn config(k: usize) -> KMeansConfig {
        KMeansConfig {
            k,
            seed: 0,
            max_iter: 100,
            tol: 0.0,
        }
    }

    #[test]
    fn finds_well_separated_clusters() {
        let centres: Vec<Vec<f32>> = (0..4)
            .map(|c| (0..120).map(|j| ((c * 7 + j) % 5) as f32 * 10.0).collect())
            .collect();
        let (data, truth) = blobs(&centres, 50, 0.5, 1);
        let points = Points::new(&data, 120).unwrap();
        let result = kmeans(points, &config(4), &mut |_| {}).unwrap();
        assert!(result.converged);
        // The partition is the true one (up to renaming).
        for (a, b) in result.labels.iter().zip(&truth) {
            for (c, d) in result.labels.iter().zip(&truth) {
                assert_eq!(a == c, b == d);
            }
        }
        // Every centre is within the noise of a true centre.
        for row in result.centres.chunks_exact(120) {
            let near = centres
                .iter()
                .map(|c| dist2(row, c).sqrt())
                .fold(f32::INFINITY, f32::min);
            assert!(near < 0.5, "{near}");
        }
        assert!(result.inertia > 0.0);
    }

    #[test]
    fn bounded_assignment_is_exact_lloyd() {
        // k > GROUP_SIZE so that there are several Yinyang groups.
        let (n, dim, k) = (3000, 6, 300);
        let data = random(n, dim, 3);
        let points = Points::new(&data, dim).unwrap();
        let cfg = KMeansConfig {
            max_iter: 15,
            ..config(k)
        };
        let result = kmeans(points, &cfg, &mut |_| {}).unwrap();
        let pruned: u64 = result.history.iter().map(|h| h.distance_evaluations).sum();
        assert!(pruned < (cfg.max_iter * n * k) as u64 / 2, "{pruned}");
        for i in 0..n {
            let x = points.row(i);
            let mut best = (f32::INFINITY, 0usize);
            for c in 0..k {
                let d = dist2(x, &result.centres[c * dim..(c + 1) * dim]);
                if d < best.0 {
                    best = (d, c);
                }
            }
            let own = result.labels[i] as usize;
            let d_own = dist2(x, &result.centres[own * dim..(own + 1) * dim]);
            assert!(
                d_own <= best.0 * (1.0 + 1e-5),
                "point {i}: {d_own} vs {}",
                best.0
            );
        }
        // Inertia never increases along Lloyd iterations.
        for w in result.history.windows(2) {
            assert!(w[1].inertia <= w[0].inertia * (1.0 + 1e-9));
        }
    }

    /// Exact `(dist2, id)` argmin by brute force.
    fn brute_force(points: Points<'_>, centres: &[f32]) -> Vec<u32> {
        let dim = points.dim();
        (0..points.len())
            .map(|i| {
                let mut best = (f32::INFINITY, u32::MAX);
                for (c, row) in centres.chunks_exact(dim).enumerate() {
                    let d = dist2(points.row(i), row);
                    if better(d, c as u32, best.0, best.1) {
                        best = (d, c as u32);
                    }
                }
                best.1
            })
            .collect()
    }

    #[test]
    fn dot_product_kernel_is_exact_far_from_the_origin() {
        // Points far from the origin with a heavy tail of large norms and near-duplicates: the
        // kernel's cancellation error is large, the exact re-check must still find the true minimum.
        let (n, dim, k) = (1500, 120, 260);
        let mut rng = SplitMix64::new(11);
        let mut data = random(n, dim, 7);
        for (i, row) in data.chunks_exact_mut(dim).enumerate() {
            let scale = if i % 50 == 0 { 300.0 } else { 1.0 };
            for v in row.iter_mut() {
                *v = 1000.0 + scale * *v;
            }
            if i % 7 == 1 {
                // A near-duplicate of the previous point.
                let tweak = 1e-3 * rng.next_f64() as f32;
                row[0] += tweak;
            }
        }
        for i in (1..n).step_by(7) {
            let (prev, row) = data.split_at_mut(i * dim);
            row[1..dim].copy_from_slice(&prev[(i - 1) * dim + 1..i * dim]);
        }
        let points = Points::new(&data, dim).unwrap();
        let init = kmeans_plus_plus(points, k, 3, &mut |_| {}).unwrap();
        let grouping = group_centres(&init, k, dim);
        let groups = grouping.start.len() - 1;
        assert!(groups > 1);
        let norms = PointNorms::new(points);
        let panels = Panels::new(&init, &grouping, &norms, dim);
        let mut bounds = Bounds {
            labels: vec![0; n],
            upper: vec![0.0; n],
            lower: vec![0.0; n * groups],
            groups,
        };
        full_assign(points, &norms, &init, &grouping, &panels, &mut bounds);
        assert_eq!(bounds.labels, brute_force(points, &init));
        // The bounds are valid: upper is the distance to the label, lower below every other centre.
        for i in 0..n {
            let x = points.row(i);
            let own = bounds.labels[i];
            assert_eq!(bounds.upper[i], dist2(x, centre(&init, own, dim)).sqrt());
            for c in 0..k as u32 {
                if c != own {
                    let g = grouping.group_of[c as usize] as usize;
                    let d = dist2(x, centre(&init, c, dim)).sqrt();
                    assert!(bounds.lower[i * groups + g] <= d, "point {i}, centre {c}");
                }
            }
        }
        // And the whole run keeps exact labels.
        let cfg = KMeansConfig {
            max_iter: 8,
            ..config(k)
        };
        let result = lloyd(points, init, &cfg, &mut |_| {}).unwrap();
        assert_eq!(result.labels, brute_force(points, &result.centres));
    }

    #[test]
    fn same_bits_for_any_thread_count() {
        let (n, dim, k) = (2000, 120, 150);
        let data = random(n, dim, 5);
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    let points = Points::new(&data, dim).unwrap();
                    kmeans(
                        points,
                        &KMeansConfig {
                            max_iter: 10,
                            ..config(k)
                        },
                        &mut |_| {},
                    )
                    .unwrap()
                })
        };
        let one = run(1);
        for threads in [2, 5] {
            let other = run(threads);
            assert_eq!(one.labels, other.labels);
            assert_eq!(one.inertia.to_bits(), other.inertia.to_bits());
            assert!(
                one.centres
                    .iter()
                    .zip(&other.centres)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            );
        }
        // And a different seed gives a different result.
        let points = Points::new(&data, dim).unwrap();
        let seeded = kmeans(
            points,
            &KMeansConfig {
                seed: 1,
                max_iter: 10,
                ..config(k)
            },
            &mut |_| {},
        )
        .unwrap();
        assert_ne!(seeded.labels, one.labels);
    }

    #[test]
    fn duplicate_points_and_empty_clusters() {
        // Two distinct points, k = 3: k-means++ must draw a duplicate; Lloyd re-seeds the empty cluster.
        let data: Vec<f32> = (0..10)
            .flat_map(|i| [f32::from(u8::from(i % 2 == 0)), 0.0])
            .collect();
        let points = Points::new(&data, 2).unwrap();
        let result = kmeans(points, &config(3), &mut |_| {}).unwrap();
        assert!(result.inertia.abs() < 1e-12);
        assert!(result.centres.iter().all(|v| v.is_finite()));
        // k = n: every point its own cluster.
        let data = random(20, 3, 9);
        let points = Points::new(&data, 3).unwrap();
        let result = kmeans(points, &config(20), &mut |_| {}).unwrap();
        assert!(result.inertia < 1e-9, "{}", result.inertia);
    }

    #[test]
    fn bad_input_is_refused() {
        let mut data = random(10, 4, 1);
        assert!(matches!(
            Points::new(&data[..7], 4),
            Err(Error::InvalidInput { ref field, .. }) if field == "data"
        ));
        assert!(matches!(
            Points::new(&[], 4),
            Err(Error::InvalidInput { .. })
        ));
        assert!(matches!(
            Points::new(&data, 0),
            Err(Error::InvalidInput { .. })
        ));
        data[9] = f32::NAN;
        assert!(matches!(
            Points::new(&data, 4),
            Err(Error::NonFiniteInput { row: 2, column: 1 })
        ));
        data[9] = 0.0;
        let points = Points::new(&data, 4).unwrap();
        for (k, max_iter, tol) in [
            (0, 10, 0.0),
            (11, 10, 0.0),
            (3, 0, 0.0),
            (3, 10, -1.0),
            (3, 10, f64::NAN),
        ] {
            let cfg = KMeansConfig {
                k,
                seed: 0,
                max_iter,
                tol,
            };
            assert!(matches!(
                kmeans(points, &cfg, &mut |_| {}),
                Err(Error::InvalidInput { .. })
            ));
        }
        assert!(matches!(
            lloyd(points, vec![0.0; 5], &config(2), &mut |_| {}),
            Err(Error::InvalidInput { ref field, .. }) if field == "init"
        ));
    }

    #[test]
    fn progress_is_reported_and_tol_stops_early() {
        let data = random(500, 5, 2);
        let points = Points::new(&data, 5).unwrap();
        let mut seeding = 0;
        let mut iterations = 0;
        let cfg = KMeansConfig {
            tol: 1e-1,
            ..config(20)
        };
        let result = kmeans(points, &cfg, &mut |p| match p {
            Progress::Seeding { .. } => seeding += 1,
            Progress::Iteration(_) => iterations += 1,
        })
        .unwrap();
        assert!(seeding > 0);
        assert_eq!(iterations, result.iterations);
        assert!(result.converged && result.iterations < 100);
    }
}
