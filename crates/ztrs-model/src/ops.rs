//! Fused CPU kernels with hand-written backward passes for the ops that dominate a training step.
//!
//! candle's CPU autograd spends most of a step outside matmul: every primitive allocates its output, and
//! every gradient contribution allocates a zeroed accumulator and adds into it. LayerNorm built from
//! primitives is ~9 ops forward and ~25 backward; softmax ~5 and ~15; `relu(x + b)` 2 and ~8. Here each
//! is one candle custom op forward and one backward:
//! - [`layer_norm`]: `(x − mean) / sqrt(var + eps) · w + b` over the last dimension (population
//!   variance, as PyTorch's), backward recomputing the row statistics;
//! - [`softmax_last`]: softmax over the last dimension, backward `y · (g − Σ g·y)`;
//! - [`bias_relu`]: `relu(z + b)` for a `(rows, width)` matmul output and a `width` bias, backward
//!   from the output alone.
//!
//! Column sums (the gradients of `w`, `b`) are taken over fixed blocks of rows and added in block order,
//! so results do not depend on the number of threads. On any device other than the CPU (the `cuda`
//! feature) the same functions fall back to compositions of candle primitives, which are also the
//! reference the tests compare the kernels with.
//!
//! What this module does not do: matmuls (candle's gemm), convolutions, or anything with dtypes other
//! than f32.

use candle_core::{CpuStorage, CustomOp1, CustomOp2, CustomOp3, D, Layout, Shape, Tensor};
use rayon::prelude::*;

/// Rows per parallel task (and per partial column sum: fixed, so sums are thread-count independent).
const BLOCK_ROWS: usize = 64;

type CResult<T> = candle_core::Result<T>;

fn contiguous<'a>(s: &'a CpuStorage, l: &Layout, op: &'static str) -> CResult<&'a [f32]> {
    let data = s.as_slice::<f32>()?;
    match l.contiguous_offsets() {
        Some((start, end)) => Ok(&data[start..end]),
        None => Err(candle_core::Error::RequiresContiguous { op }),
    }
}

fn last_dim(shape: &Shape) -> CResult<usize> {
    shape.dims().last().copied().ok_or_else(|| {
        candle_core::Error::Msg("a fused op needs at least one dimension".into()).bt()
    })
}

/// Sums `partials` (each `width` long, in block order) into one row.
fn sum_partials(partials: &[Vec<f32>], width: usize) -> Vec<f32> {
    let mut total = vec![0.0f32; width];
    for p in partials {
        for (t, v) in total.iter_mut().zip(p) {
            *t += v;
        }
    }
    total
}

/// `f(out_block, x_block)` over blocks of [`BLOCK_ROWS`] rows of width `d`, in parallel: the output.
fn map_rows(x: &[f32], d: usize, f: impl Fn(&mut [f32], &[f32]) + Sync) -> Vec<f32> {
    let block = BLOCK_ROWS * d.max(1);
    let mut out = vec![0.0f32; x.len()];
    out.par_chunks_mut(block)
        .zip(x.par_chunks(block))
        .for_each(|(o, xb)| f(o, xb));
    out
}

/// [`map_rows`] over two inputs of the same shape, where `f` also returns its block's column sums
/// (`sums` wide): the output rows, then the sums over all blocks added in block order.
fn map_rows_with_sums(
    a: &[f32],
    b: &[f32],
    d: usize,
    sums: usize,
    f: impl Fn(&mut [f32], &[f32], &[f32]) -> Vec<f32> + Sync,
) -> Vec<f32> {
    let block = BLOCK_ROWS * d.max(1);
    let mut out = vec![0.0f32; a.len() + sums];
    let (rows, tail) = out.split_at_mut(a.len());
    let partials: Vec<Vec<f32>> = rows
        .par_chunks_mut(block)
        .zip(a.par_chunks(block).zip(b.par_chunks(block)))
        .map(|(o, (ab, bb))| f(o, ab, bb))
        .collect();
    tail.copy_from_slice(&sum_partials(&partials, sums));
    out
}

/// `kernel! { fn name(args) -> R { body } }`: `name` runs `body` compiled for AVX2 and FMA where the CPU
/// has them (detected at run time), so that its loops use 8-lane vectors, and as plain code elsewhere.
/// Results are the same either way: only the vector width changes, not the order of any operation.
macro_rules! kernel {
    ($(#[$meta:meta])* fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        #[allow(clippy::too_many_arguments)]
        fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn body($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2,fma")]
                #[allow(clippy::too_many_arguments)]
                fn avx2($($arg: $ty),*) $(-> $ret)? {
                    body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                {
                    // SAFETY: `avx2` needs only the CPU features detected just above.
                    #[allow(unsafe_code)]
                    return unsafe { avx2($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
}

/// e^x for the softmaxes, in plain arithmetic that vectorises (libm's `expf` is one call per element):
/// x = n·ln 2 + r with |r| ≤ ln 2 / 2, e^r by its Taylor polynomial to degree 7 (relative error below
/// 2e−8, under an f32 ulp), 2^n from the exponent bits. Inputs are clamped to [−87, 88], where e^x is
/// a normal f32.
#[inline(always)]
fn exp(x: f32) -> f32 {
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = x.clamp(-87.0, 88.0);
    let n = (x * std::f32::consts::LOG2_E + 0.5).floor();
    let r = x - n * LN2_HI - n * LN2_LO;
    let mut p = 1.0 / 5040.0;
    for c in [
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        p = p * r + c;
    }
    p * f32::from_bits(((n as i32 + 127) as u32) << 23)
}

/// Keys per block of attention scores: four 8-wide vectors, so that the adds overlap.
const LANES: usize = 32;

/// Σ a·b in 8 interleaved partial sums (so that it vectorises; a fixed order all the same).
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    let whole = n / 8 * 8;
    let mut acc = [0.0f32; 8];
    for (ca, cb) in a[..whole].chunks_exact(8).zip(b[..whole].chunks_exact(8)) {
        for i in 0..8 {
            acc[i] += ca[i] * cb[i];
        }
    }
    let mut tail = 0.0f32;
    for i in whole..n {
        tail += a[i] * b[i];
    }
    acc.iter().sum::<f32>() + tail
}

/// Σ a in 8 interleaved partial sums.
#[inline(always)]
fn sum(a: &[f32]) -> f32 {
    let whole = a.len() / 8 * 8;
    let mut acc = [0.0f32; 8];
    for c in a[..whole].chunks_exact(8) {
        for i in 0..8 {
            acc[i] += c[i];
        }
    }
    acc.iter().sum::<f32>() + a[whole..].iter().sum::<f32>()
}

/// max of a in 8 interleaved partial maxima.
#[inline(always)]
fn max(a: &[f32]) -> f32 {
    let whole = a.len() / 8 * 8;
    let mut acc = [f32::NEG_INFINITY; 8];
    for c in a[..whole].chunks_exact(8) {
        for i in 0..8 {
            acc[i] = acc[i].max(c[i]);
        }
    }
    a[whole..]
        .iter()
        .chain(&acc)
        .copied()
        .fold(f32::NEG_INFINITY, f32::max)
}

// ---------------------------------------------------------------------------------------------------
// LayerNorm.

/// Mean and 1 / sqrt(var + eps) of one row.
#[inline(always)]
fn row_stats(row: &[f32], eps: f32) -> (f32, f32) {
    let n = row.len() as f32;
    let mean = sum(row) / n;
    let whole = row.len() / 8 * 8;
    let mut acc = [0.0f32; 8];
    for c in row[..whole].chunks_exact(8) {
        for i in 0..8 {
            acc[i] += (c[i] - mean) * (c[i] - mean);
        }
    }
    let tail: f32 = row[whole..].iter().map(|v| (v - mean) * (v - mean)).sum();
    let var = (acc.iter().sum::<f32>() + tail) / n;
    (mean, 1.0 / (var + eps).sqrt())
}

kernel! {
    /// LayerNorm of whole rows of `x` into `y`.
    fn layer_norm_rows(y: &mut [f32], x: &[f32], w: &[f32], b: &[f32], eps: f32) {
        let d = w.len();
        for (yr, xr) in y.chunks_mut(d).zip(x.chunks(d)) {
            let (mean, rstd) = row_stats(xr, eps);
            for k in 0..d {
                yr[k] = (xr[k] - mean) * rstd * w[k] + b[k];
            }
        }
    }
}

kernel! {
    /// The LayerNorm gradient of whole rows into `dx`; returns this block's (Σ g·x̂, Σ g).
    fn layer_norm_backward_rows(dx: &mut [f32], x: &[f32], g: &[f32], w: &[f32], eps: f32) -> Vec<f32> {
        let d = w.len();
        // dw in [..d], db in [d..].
        let mut partial = vec![0.0f32; 2 * d];
        let mut xhat = vec![0.0f32; d];
        let mut dxhat = vec![0.0f32; d];
        for ((dxr, xr), gr) in dx.chunks_mut(d).zip(x.chunks(d)).zip(g.chunks(d)) {
            let (mean, rstd) = row_stats(xr, eps);
            for k in 0..d {
                xhat[k] = (xr[k] - mean) * rstd;
                dxhat[k] = gr[k] * w[k];
                partial[k] += gr[k] * xhat[k];
                partial[d + k] += gr[k];
            }
            let mean_dxhat = sum(&dxhat) / d as f32;
            let mean_dxhat_xhat = dot(&dxhat, &xhat) / d as f32;
            for k in 0..d {
                dxr[k] = rstd * (dxhat[k] - mean_dxhat - xhat[k] * mean_dxhat_xhat);
            }
        }
        partial
    }
}

struct LayerNorm {
    eps: f32,
}

impl CustomOp3 for LayerNorm {
    fn name(&self) -> &'static str {
        "ztrs-layer-norm"
    }

    fn cpu_fwd(
        &self,
        sx: &CpuStorage,
        lx: &Layout,
        sw: &CpuStorage,
        lw: &Layout,
        sb: &CpuStorage,
        lb: &Layout,
    ) -> CResult<(CpuStorage, Shape)> {
        let x = contiguous(sx, lx, self.name())?;
        let w = contiguous(sw, lw, self.name())?;
        let b = contiguous(sb, lb, self.name())?;
        let d = last_dim(lx.shape())?;
        let y = map_rows(x, d, |yb, xb| layer_norm_rows(yb, xb, w, b, self.eps));
        Ok((CpuStorage::F32(y), lx.shape().clone()))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _b: &Tensor,
        _y: &Tensor,
        g: &Tensor,
    ) -> CResult<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let rows = x.elem_count() / last_dim(x.shape())?;
        let all = x.apply_op3_no_bwd(w, &g.contiguous()?, &LayerNormBackward { eps: self.eps })?;
        let dx = all.narrow(0, 0, rows)?.reshape(x.shape())?;
        Ok((Some(dx), Some(all.get(rows)?), Some(all.get(rows + 1)?)))
    }
}

/// (x, w, g) → (rows + 2, d): dx by row, then dw, then db.
struct LayerNormBackward {
    eps: f32,
}

impl CustomOp3 for LayerNormBackward {
    fn name(&self) -> &'static str {
        "ztrs-layer-norm-backward"
    }

    fn cpu_fwd(
        &self,
        sx: &CpuStorage,
        lx: &Layout,
        sw: &CpuStorage,
        lw: &Layout,
        sg: &CpuStorage,
        lg: &Layout,
    ) -> CResult<(CpuStorage, Shape)> {
        let x = contiguous(sx, lx, self.name())?;
        let w = contiguous(sw, lw, self.name())?;
        let g = contiguous(sg, lg, self.name())?;
        let d = last_dim(lx.shape())?;
        let rows = x.len() / d;
        let out = map_rows_with_sums(x, g, d, 2 * d, |dxb, xb, gb| {
            layer_norm_backward_rows(dxb, xb, gb, w, self.eps)
        });
        Ok((CpuStorage::F32(out), Shape::from((rows + 2, d))))
    }
}

/// LayerNorm over the last dimension with weight `w` and bias `b` (each `d`).
///
/// # Errors
/// candle errors (shapes, dtypes).
pub fn layer_norm(x: &Tensor, w: &Tensor, b: &Tensor, eps: f64) -> CResult<Tensor> {
    if !x.device().is_cpu() {
        return layer_norm_reference(x, w, b, eps);
    }
    x.contiguous()?
        .apply_op3(w, b, LayerNorm { eps: eps as f32 })
}

/// [`layer_norm`] from candle primitives.
///
/// # Errors
/// candle errors.
pub fn layer_norm_reference(x: &Tensor, w: &Tensor, b: &Tensor, eps: f64) -> CResult<Tensor> {
    let mean = x.mean_keepdim(D::Minus1)?;
    let centred = x.broadcast_sub(&mean)?;
    let var = centred.sqr()?.mean_keepdim(D::Minus1)?;
    let normed = centred.broadcast_div(&(var + eps)?.sqrt()?)?;
    normed.broadcast_mul(w)?.broadcast_add(b)
}

// ---------------------------------------------------------------------------------------------------
// Softmax.

kernel! {
    /// Softmax of whole rows (of `d`) of `x` into `y`.
    fn softmax_rows(y: &mut [f32], x: &[f32], d: usize) {
        for (yr, xr) in y.chunks_mut(d).zip(x.chunks(d)) {
            softmax_row(yr, xr);
        }
    }
}

/// Softmax of one row.
#[inline(always)]
fn softmax_row(y: &mut [f32], x: &[f32]) {
    let m = max(x);
    for (o, &v) in y.iter_mut().zip(x) {
        *o = exp(v - m);
    }
    let inv = 1.0 / sum(y);
    for o in y.iter_mut() {
        *o *= inv;
    }
}

kernel! {
    /// The softmax gradient y · (g − Σ g·y) of whole rows into `dx`.
    fn softmax_backward_rows(dx: &mut [f32], y: &[f32], g: &[f32], d: usize) {
        for ((dr, yr), gr) in dx.chunks_mut(d).zip(y.chunks(d)).zip(g.chunks(d)) {
            let yg = dot(yr, gr);
            for k in 0..d {
                dr[k] = yr[k] * (gr[k] - yg);
            }
        }
    }
}

struct Softmax;

impl CustomOp1 for Softmax {
    fn name(&self) -> &'static str {
        "ztrs-softmax"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> CResult<(CpuStorage, Shape)> {
        let x = contiguous(s, l, self.name())?;
        let d = last_dim(l.shape())?;
        let y = map_rows(x, d, |yb, xb| softmax_rows(yb, xb, d));
        Ok((CpuStorage::F32(y), l.shape().clone()))
    }

    fn bwd(&self, _x: &Tensor, y: &Tensor, g: &Tensor) -> CResult<Option<Tensor>> {
        Ok(Some(
            y.apply_op2_no_bwd(&g.contiguous()?, &SoftmaxBackward)?,
        ))
    }
}

/// (y, g) → y · (g − Σ g·y) by row.
struct SoftmaxBackward;

impl CustomOp2 for SoftmaxBackward {
    fn name(&self) -> &'static str {
        "ztrs-softmax-backward"
    }

    fn cpu_fwd(
        &self,
        sy: &CpuStorage,
        ly: &Layout,
        sg: &CpuStorage,
        lg: &Layout,
    ) -> CResult<(CpuStorage, Shape)> {
        let y = contiguous(sy, ly, self.name())?;
        let g = contiguous(sg, lg, self.name())?;
        let d = last_dim(ly.shape())?;
        let mut dx = vec![0.0f32; y.len()];
        let block = BLOCK_ROWS * d.max(1);
        dx.par_chunks_mut(block)
            .zip(y.par_chunks(block).zip(g.par_chunks(block)))
            .for_each(|(db, (yb, gb))| softmax_backward_rows(db, yb, gb, d));
        Ok((CpuStorage::F32(dx), ly.shape().clone()))
    }
}

/// Softmax over the last dimension.
///
/// # Errors
/// candle errors.
pub fn softmax_last(x: &Tensor) -> CResult<Tensor> {
    if !x.device().is_cpu() {
        return candle_nn::ops::softmax(x, D::Minus1);
    }
    x.contiguous()?.apply_op1(Softmax)
}

// ---------------------------------------------------------------------------------------------------
// relu(z + b).

kernel! {
    /// relu(z + b) of whole rows into `y`.
    fn bias_relu_rows(y: &mut [f32], z: &[f32], b: &[f32]) {
        let d = b.len();
        for (yr, zr) in y.chunks_mut(d).zip(z.chunks(d)) {
            for k in 0..d {
                yr[k] = (zr[k] + b[k]).max(0.0);
            }
        }
    }
}

kernel! {
    /// g · 1[y > 0] of whole rows (of `d`) into `dz`; returns this block's column sum.
    fn bias_relu_backward_rows(dz: &mut [f32], y: &[f32], g: &[f32], d: usize) -> Vec<f32> {
        let mut partial = vec![0.0f32; d];
        for ((dr, yr), gr) in dz.chunks_mut(d).zip(y.chunks(d)).zip(g.chunks(d)) {
            for k in 0..d {
                let v = if yr[k] > 0.0 { gr[k] } else { 0.0 };
                dr[k] = v;
                partial[k] += v;
            }
        }
        partial
    }
}

struct BiasRelu;

impl CustomOp2 for BiasRelu {
    fn name(&self) -> &'static str {
        "ztrs-bias-relu"
    }

    fn cpu_fwd(
        &self,
        sz: &CpuStorage,
        lz: &Layout,
        sb: &CpuStorage,
        lb: &Layout,
    ) -> CResult<(CpuStorage, Shape)> {
        let z = contiguous(sz, lz, self.name())?;
        let b = contiguous(sb, lb, self.name())?;
        let d = last_dim(lz.shape())?;
        let y = map_rows(z, d, |yb, zb| bias_relu_rows(yb, zb, b));
        Ok((CpuStorage::F32(y), lz.shape().clone()))
    }

    fn bwd(
        &self,
        z: &Tensor,
        _b: &Tensor,
        y: &Tensor,
        g: &Tensor,
    ) -> CResult<(Option<Tensor>, Option<Tensor>)> {
        let (dz, db) = relu_backward(y, g, z)?;
        Ok((Some(dz), Some(db)))
    }
}

/// The gradient through a ReLU output `y` for `g`: g · 1[y > 0] in the shape of `input` (what was added
/// before the ReLU), and its column sum (the bias gradient).
fn relu_backward(y: &Tensor, g: &Tensor, input: &Tensor) -> CResult<(Tensor, Tensor)> {
    let rows = input.elem_count() / last_dim(input.shape())?;
    let all = y.apply_op2_no_bwd(&g.contiguous()?, &BiasReluBackward)?;
    Ok((
        all.narrow(0, 0, rows)?.reshape(input.shape())?,
        all.get(rows)?,
    ))
}

/// (y, g) → (rows + 1, d): g · 1[y > 0] by row, then its column sum.
struct BiasReluBackward;

impl CustomOp2 for BiasReluBackward {
    fn name(&self) -> &'static str {
        "ztrs-bias-relu-backward"
    }

    fn cpu_fwd(
        &self,
        sy: &CpuStorage,
        ly: &Layout,
        sg: &CpuStorage,
        lg: &Layout,
    ) -> CResult<(CpuStorage, Shape)> {
        let y = contiguous(sy, ly, self.name())?;
        let g = contiguous(sg, lg, self.name())?;
        let d = last_dim(ly.shape())?;
        let rows = y.len() / d;
        let out = map_rows_with_sums(y, g, d, d, |db, yb, gb| {
            bias_relu_backward_rows(db, yb, gb, d)
        });
        Ok((CpuStorage::F32(out), Shape::from((rows + 1, d))))
    }
}

/// `relu(z + b)`: `z` (…, d), `b` (d).
///
/// # Errors
/// candle errors.
pub fn bias_relu(z: &Tensor, b: &Tensor) -> CResult<Tensor> {
    if !z.device().is_cpu() {
        return z.broadcast_add(b)?.relu();
    }
    z.contiguous()?.apply_op2(b, BiasRelu)
}

// ---------------------------------------------------------------------------------------------------
// Multi-head attention.

/// (B, L, d) → (B, H, hd, L): each head's keys (or values) with the key index last, so that a query's
/// scores (and a gradient's dot products with the values) are contiguous axpys over L.
fn heads_last(x: &[f32], l: usize, heads: usize, hd: usize) -> Vec<f32> {
    let d = heads * hd;
    let mut t = vec![0.0f32; x.len()];
    t.par_chunks_mut(d * l).enumerate().for_each(|(bi, tb)| {
        let xb = &x[bi * l * d..(bi + 1) * l * d];
        for li in 0..l {
            for h in 0..heads {
                for j in 0..hd {
                    tb[(h * hd + j) * l + li] = xb[li * d + h * hd + j];
                }
            }
        }
    });
    t
}

/// out[c] = scale · Σ_j x[j] · m[j, c] for `m` (len(x), len(out)) row-major: [`LANES`] columns at a
/// time, their sums in registers across the rows.
#[inline(always)]
fn project_columns(x: &[f32], m: &[f32], scale: f32, out: &mut [f32]) {
    let l = out.len();
    let whole = l / LANES * LANES;
    for c in (0..whole).step_by(LANES) {
        let mut acc = [0.0f32; LANES];
        for (j, &xj) in x.iter().enumerate() {
            let row = &m[j * l + c..][..LANES];
            for i in 0..LANES {
                acc[i] += xj * row[i];
            }
        }
        for i in 0..LANES {
            out[c + i] = acc[i] * scale;
        }
    }
    for (c, oc) in out.iter_mut().enumerate().skip(whole) {
        let mut acc = 0.0f32;
        for (j, &xj) in x.iter().enumerate() {
            acc += xj * m[j * l + c];
        }
        *oc = acc * scale;
    }
}

/// out[j] = Σ_l w[l] · m[l·stride + j] for j < len(out) (a weighted sum of rows of `m`): 8 output
/// columns at a time, four rows interleaved so that the adds overlap.
#[inline(always)]
fn weighted_rows(w: &[f32], m: &[f32], stride: usize, out: &mut [f32]) {
    // Head widths of 8, 16 and 32 (every config here) keep all the sums in registers.
    match out.len() {
        8 => return weighted_rows_fixed::<8>(w, m, stride, out),
        16 => return weighted_rows_fixed::<16>(w, m, stride, out),
        32 => return weighted_rows_fixed::<32>(w, m, stride, out),
        _ => {}
    }
    let width = out.len();
    let rows = w.len();
    let whole_rows = rows / 4 * 4;
    let mut j0 = 0;
    while j0 + 8 <= width {
        let mut acc = [[0.0f32; 8]; 4];
        for r in (0..whole_rows).step_by(4) {
            for u in 0..4 {
                let row = &m[(r + u) * stride + j0..][..8];
                for i in 0..8 {
                    acc[u][i] += w[r + u] * row[i];
                }
            }
        }
        for i in 0..8 {
            let mut t = acc[0][i] + acc[1][i] + acc[2][i] + acc[3][i];
            for r in whole_rows..rows {
                t += w[r] * m[r * stride + j0 + i];
            }
            out[j0 + i] = t;
        }
        j0 += 8;
    }
    for j in j0..width {
        out[j] = (0..rows).map(|r| w[r] * m[r * stride + j]).sum();
    }
}

/// [`weighted_rows`] for a width known at compile time: four rows interleaved, `W` sums each.
#[inline(always)]
fn weighted_rows_fixed<const W: usize>(w: &[f32], m: &[f32], stride: usize, out: &mut [f32]) {
    let rows = w.len();
    let row = |r: usize| -> &[f32; W] {
        // In range: m holds `rows` rows of `stride` ≥ W values from the head's offset.
        m[r * stride..r * stride + W]
            .try_into()
            .unwrap_or(&[0.0; W])
    };
    let mut acc = [[0.0f32; W]; 4];
    let whole = rows / 4 * 4;
    for r in (0..whole).step_by(4) {
        for u in 0..4 {
            let (x, wu) = (row(r + u), w[r + u]);
            for i in 0..W {
                acc[u][i] += wu * x[i];
            }
        }
    }
    for (r, &wr) in w.iter().enumerate().skip(whole) {
        let x = row(r);
        for i in 0..W {
            acc[0][i] += wr * x[i];
        }
    }
    for (i, o) in out.iter_mut().enumerate().take(W) {
        *o = acc[0][i] + acc[1][i] + acc[2][i] + acc[3][i];
    }
}

/// The attention of one query head `qh` (hd) into `p` (L): softmax of scale · q·k over the first
/// `valid` keys, exactly 0 for the others (masked), with `kt_h` the head's keys as (hd, L).
#[inline(always)]
fn attention_weights(qh: &[f32], kt_h: &[f32], scale: f32, valid: usize, p: &mut [f32]) {
    project_columns(qh, kt_h, scale, p);
    let (live, masked) = p.split_at_mut(valid.min(p.len()));
    let m = max(live);
    for pl in live.iter_mut() {
        *pl = exp(*pl - m);
    }
    let inv = 1.0 / sum(live);
    for pl in live.iter_mut() {
        *pl *= inv;
    }
    masked.fill(0.0);
}

kernel! {
    /// The attention output of a block of query rows `q` (rows × d) of one sample into `out`: `kt` its
    /// keys as (H, hd, L), `v` its values (L, d).
    fn attention_rows(out: &mut [f32], q: &[f32], kt: &[f32], v: &[f32], heads: usize, l: usize, valid: usize, scale: f32) {
        let d = v.len() / l;
        let hd = d / heads;
        let mut p = vec![0.0f32; l];
        for (or, qr) in out.chunks_mut(d).zip(q.chunks(d)) {
            for h in 0..heads {
                attention_weights(&qr[h * hd..(h + 1) * hd], &kt[h * hd * l..][..hd * l], scale, valid, &mut p);
                weighted_rows(&p, &v[h * hd..], d, &mut or[h * hd..(h + 1) * hd]);
            }
        }
    }
}

kernel! {
    /// The attention gradients of a block of query rows of one sample: `dq` for its rows, and its
    /// contributions to the sample's `dk`, `dv` (L × d); `kt`, `vt` are the keys and values as (H, hd, L).
    fn attention_backward_rows(
        dq: &mut [f32],
        dk: &mut [f32],
        dv: &mut [f32],
        q: &[f32],
        g: &[f32],
        k: &[f32],
        kt: &[f32],
        vt: &[f32],
        heads: usize,
        l: usize,
        valid: usize,
        scale: f32,
    ) {
        let d = k.len() / l;
        let hd = d / heads;
        let (mut p, mut dp) = (vec![0.0f32; l], vec![0.0f32; l]);
        for ((dqr, qr), gr) in dq.chunks_mut(d).zip(q.chunks(d)).zip(g.chunks(d)) {
            for h in 0..heads {
                let (qh, gh) = (&qr[h * hd..][..hd], &gr[h * hd..][..hd]);
                let (kt_h, vt_h) = (&kt[h * hd * l..][..hd * l], &vt[h * hd * l..][..hd * l]);
                attention_weights(qh, kt_h, scale, valid, &mut p);
                project_columns(gh, vt_h, 1.0, &mut dp);
                // ds = p · (dp − p·dp) · scale, kept in dp.
                let pdp = dot(&p, &dp);
                for (x, &pl) in dp.iter_mut().zip(&p) {
                    *x = pl * (*x - pdp) * scale;
                }
                weighted_rows(&dp, &k[h * hd..], d, &mut dqr[h * hd..][..hd]);
                for li in 0..l {
                    let (ds, pl, off) = (dp[li], p[li], li * d + h * hd);
                    let (dkh, dvh) = (&mut dk[off..][..hd], &mut dv[off..][..hd]);
                    for j in 0..hd {
                        dkh[j] += ds * qh[j];
                        dvh[j] += pl * gh[j];
                    }
                }
            }
        }
    }
}

/// The blocks of query rows the attention kernels split a batch into: at most 8 per sample and at least
/// 64 rows each, from the shape alone (so that partial sums are thread-count independent).
fn query_blocks(b: usize, n: usize) -> Vec<(usize, usize, usize)> {
    let rows = n.div_ceil(8).max(64);
    let mut blocks = Vec::new();
    for bi in 0..b {
        let mut n0 = 0;
        while n0 < n {
            blocks.push((bi, n0, (n0 + rows).min(n)));
            n0 += rows;
        }
    }
    blocks
}

/// The three inputs of an attention kernel as contiguous slices, with (B, N, L, d).
#[allow(clippy::type_complexity)]
fn attention_inputs<'a>(
    op: &'static str,
    (sq, lq): (&'a CpuStorage, &Layout),
    (sk, lk): (&'a CpuStorage, &Layout),
    (sv, lv): (&'a CpuStorage, &Layout),
) -> CResult<(
    (usize, usize, usize, usize),
    &'a [f32],
    &'a [f32],
    &'a [f32],
)> {
    let shapes = attention_shapes(lq, lk, lv)?;
    Ok((
        shapes,
        contiguous(sq, lq, op)?,
        contiguous(sk, lk, op)?,
        contiguous(sv, lv, op)?,
    ))
}

/// Shapes of an attention call: (B, N, L, d).
fn attention_shapes(
    lq: &Layout,
    lk: &Layout,
    lv: &Layout,
) -> CResult<(usize, usize, usize, usize)> {
    let (b, n, d) = lq.shape().dims3()?;
    let (bk, l, dk) = lk.shape().dims3()?;
    if (bk, dk) != (b, d) || lv.shape().dims() != [b, l, d] || l == 0 {
        return Err(candle_core::Error::Msg(format!(
            "attention: q {:?}, k {:?}, v {:?}",
            lq.shape(),
            lk.shape(),
            lv.shape()
        ))
        .bt());
    }
    Ok((b, n, l, d))
}

struct Attention {
    heads: usize,
    /// Per sample, how many leading keys are real (the rest masked); `None`: all.
    valid: Option<std::sync::Arc<[usize]>>,
}

/// The attention scale of `heads` heads of d / heads: 1 / √(d / heads).
fn attention_scale(d: usize, heads: usize) -> f32 {
    1.0 / ((d / heads) as f32).sqrt()
}

/// Sample `bi`'s number of real keys of `l` (all without a mask).
fn valid_keys(valid: Option<&[usize]>, bi: usize, l: usize) -> usize {
    valid.and_then(|v| v.get(bi)).map_or(l, |&v| v.min(l))
}

impl CustomOp3 for Attention {
    fn name(&self) -> &'static str {
        "ztrs-attention"
    }

    fn cpu_fwd(
        &self,
        sq: &CpuStorage,
        lq: &Layout,
        sk: &CpuStorage,
        lk: &Layout,
        sv: &CpuStorage,
        lv: &Layout,
    ) -> CResult<(CpuStorage, Shape)> {
        let ((b, n, l, d), q, k, v) = attention_inputs(self.name(), (sq, lq), (sk, lk), (sv, lv))?;
        let (heads, hd, scale) = (self.heads, d / self.heads, attention_scale(d, self.heads));
        let kt = heads_last(k, l, heads, hd);
        let blocks: Vec<Vec<f32>> = query_blocks(b, n)
            .into_par_iter()
            .map(|(bi, n0, n1)| {
                let mut out = vec![0.0f32; (n1 - n0) * d];
                attention_rows(
                    &mut out,
                    &q[(bi * n + n0) * d..(bi * n + n1) * d],
                    &kt[bi * heads * hd * l..][..heads * hd * l],
                    &v[bi * l * d..(bi + 1) * l * d],
                    heads,
                    l,
                    valid_keys(self.valid.as_deref(), bi, l),
                    scale,
                );
                out
            })
            .collect();
        Ok((CpuStorage::F32(blocks.concat()), Shape::from((b, n, d))))
    }

    fn bwd(
        &self,
        q: &Tensor,
        k: &Tensor,
        v: &Tensor,
        _out: &Tensor,
        g: &Tensor,
    ) -> CResult<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (qn, kn) = (q.elem_count(), k.elem_count());
        let g = g.contiguous()?;
        // (q, k, v) → one flat tensor: dq, then dk, then dv; g rides along as the op's state.
        let all = q.apply_op3_no_bwd(
            k,
            v,
            &AttentionBackward {
                heads: self.heads,
                valid: self.valid.clone(),
                g,
            },
        )?;
        Ok((
            Some(all.narrow(0, 0, qn)?.reshape(q.shape())?),
            Some(all.narrow(0, qn, kn)?.reshape(k.shape())?),
            Some(all.narrow(0, qn + kn, kn)?.reshape(v.shape())?),
        ))
    }
}

/// The gradients of [`Attention`] for the upstream gradient `g`, recomputing the attention weights.
struct AttentionBackward {
    heads: usize,
    valid: Option<std::sync::Arc<[usize]>>,
    g: Tensor,
}

impl CustomOp3 for AttentionBackward {
    fn name(&self) -> &'static str {
        "ztrs-attention-backward"
    }

    fn cpu_fwd(
        &self,
        sq: &CpuStorage,
        lq: &Layout,
        sk: &CpuStorage,
        lk: &Layout,
        sv: &CpuStorage,
        lv: &Layout,
    ) -> CResult<(CpuStorage, Shape)> {
        let ((b, n, l, d), q, k, v) = attention_inputs(self.name(), (sq, lq), (sk, lk), (sv, lv))?;
        let (gs, gl) = self.g.storage_and_layout();
        let candle_core::Storage::Cpu(gs) = &*gs else {
            return Err(candle_core::Error::Msg("attention backward: g off the CPU".into()).bt());
        };
        let g = contiguous(gs, gl, self.name())?;
        if g.len() != q.len() {
            return Err(
                candle_core::Error::Msg("attention backward: g of another shape".into()).bt(),
            );
        }
        let heads = self.heads;
        let (hd, scale) = (d / heads, attention_scale(d, heads));
        let kt = heads_last(k, l, heads, hd);
        let vt = heads_last(v, l, heads, hd);
        let blocks = query_blocks(b, n);
        let parts: Vec<(Vec<f32>, Vec<f32>, Vec<f32>)> = blocks
            .par_iter()
            .map(|&(bi, n0, n1)| {
                let mut dq = vec![0.0f32; (n1 - n0) * d];
                let mut dk = vec![0.0f32; l * d];
                let mut dv = vec![0.0f32; l * d];
                let (rows, sample) = (
                    (bi * n + n0) * d..(bi * n + n1) * d,
                    bi * l * d..(bi + 1) * l * d,
                );
                attention_backward_rows(
                    &mut dq,
                    &mut dk,
                    &mut dv,
                    &q[rows.clone()],
                    &g[rows],
                    &k[sample.clone()],
                    &kt[sample.clone()],
                    &vt[sample],
                    heads,
                    l,
                    valid_keys(self.valid.as_deref(), bi, l),
                    scale,
                );
                (dq, dk, dv)
            })
            .collect();
        let mut out = vec![0.0f32; q.len() + 2 * k.len()];
        let (dq_all, rest) = out.split_at_mut(q.len());
        let (dk_all, dv_all) = rest.split_at_mut(k.len());
        for (&(bi, n0, n1), (dq, dk, dv)) in blocks.iter().zip(&parts) {
            dq_all[(bi * n + n0) * d..(bi * n + n1) * d].copy_from_slice(dq);
            for (t, x) in dk_all[bi * l * d..(bi + 1) * l * d].iter_mut().zip(dk) {
                *t += x;
            }
            for (t, x) in dv_all[bi * l * d..(bi + 1) * l * d].iter_mut().zip(dv) {
                *t += x;
            }
        }
        Ok((CpuStorage::F32(out), Shape::from(q.len() + 2 * k.len())))
    }
}

/// Multi-head scaled dot-product attention of queries `q` (B, N, d) over keys `k` and values `v`
/// (B, L, d), `heads` heads of d / heads, no mask: the projections are the caller's.
///
/// # Errors
/// candle errors (shapes).
pub fn attention(q: &Tensor, k: &Tensor, v: &Tensor, heads: usize) -> CResult<Tensor> {
    if !q.device().is_cpu() {
        return attention_reference(q, k, v, heads);
    }
    q.contiguous()?.apply_op3(
        &k.contiguous()?,
        &v.contiguous()?,
        Attention { heads, valid: None },
    )
}

/// [`attention`] where sample `b` attends to its first `valid[b]` keys only (1 ≤ `valid[b]` ≤ L): the
/// others are padding, their weights exactly 0, so that nothing in them reaches the output or the
/// gradients of the real keys.
///
/// # Errors
/// candle errors (shapes, a count per sample that is 0 or above L).
pub fn attention_masked(
    q: &Tensor,
    k: &Tensor,
    v: &Tensor,
    heads: usize,
    valid: &[usize],
) -> CResult<Tensor> {
    let (b, l) = (q.dim(0)?, k.dim(1)?);
    if valid.len() != b || valid.iter().any(|&v| v == 0 || v > l) {
        return Err(candle_core::Error::Msg(format!(
            "attention: {} key counts for a batch of {b} (each from 1 to {l})",
            valid.len()
        ))
        .bt());
    }
    if !q.device().is_cpu() {
        return attention_masked_reference(q, k, v, heads, valid);
    }
    q.contiguous()?.apply_op3(
        &k.contiguous()?,
        &v.contiguous()?,
        Attention {
            heads,
            valid: Some(valid.into()),
        },
    )
}

/// [`attention_masked`] from candle primitives: each sample's attention over its real keys alone.
///
/// # Errors
/// candle errors.
pub fn attention_masked_reference(
    q: &Tensor,
    k: &Tensor,
    v: &Tensor,
    heads: usize,
    valid: &[usize],
) -> CResult<Tensor> {
    let rows = valid
        .iter()
        .enumerate()
        .map(|(i, &n)| {
            attention_reference(
                &q.narrow(0, i, 1)?,
                &k.narrow(0, i, 1)?.narrow(1, 0, n)?,
                &v.narrow(0, i, 1)?.narrow(1, 0, n)?,
                heads,
            )
        })
        .collect::<CResult<Vec<_>>>()?;
    Tensor::cat(&rows, 0)
}

/// [`attention`] from candle primitives.
///
/// # Errors
/// candle errors.
pub fn attention_reference(q: &Tensor, k: &Tensor, v: &Tensor, heads: usize) -> CResult<Tensor> {
    let (b, lq, d) = q.dims3()?;
    let lk = k.dim(1)?;
    let hd = d / heads;
    let split = |t: &Tensor, l: usize| -> CResult<Tensor> {
        t.reshape((b, l, heads, hd))?.transpose(1, 2)?.contiguous()
    };
    let (q, k, v) = (split(q, lq)?, split(k, lk)?, split(v, lk)?);
    let scores = (q.matmul(&k.t()?.contiguous()?)? * (1.0 / (hd as f64).sqrt()))?;
    candle_nn::ops::softmax(&scores, D::Minus1)?
        .matmul(&v)?
        .transpose(1, 2)?
        .contiguous()?
        .reshape((b, lq, d))
}

// ---------------------------------------------------------------------------------------------------
// Convolution as patches × matmul, channels last.

/// Output side of a convolution.
fn conv_out(size: usize, k: usize, stride: usize, pad: usize) -> usize {
    (size + 2 * pad - k) / stride + 1
}

/// (B, H, W, C) → (B, Ho, Wo, k·k·C): every output pixel's k × k input patch (zero outside the image),
/// in (ky, kx, c) order.
#[derive(Clone, Copy)]
struct Im2col {
    k: usize,
    stride: usize,
    pad: usize,
}

impl Im2col {
    /// Calls `f(image offset, patch offset)` for every run of `c` values shared by an image (H, W, C)
    /// and its patches (Ho, Wo, k·k·C); runs that fall in the zero padding are skipped.
    #[inline(always)]
    fn walk(&self, (h, w, c): (usize, usize, usize), mut f: impl FnMut(usize, usize)) {
        let (ho, wo) = (
            conv_out(h, self.k, self.stride, self.pad),
            conv_out(w, self.k, self.stride, self.pad),
        );
        let kkc = self.k * self.k * c;
        for oy in 0..ho {
            for ox in 0..wo {
                let patch = (oy * wo + ox) * kkc;
                for ky in 0..self.k {
                    let iy = (oy * self.stride + ky).wrapping_sub(self.pad);
                    if iy >= h {
                        continue;
                    }
                    for kx in 0..self.k {
                        let ix = (ox * self.stride + kx).wrapping_sub(self.pad);
                        if ix < w {
                            f((iy * w + ix) * c, patch + (ky * self.k + kx) * c);
                        }
                    }
                }
            }
        }
    }
}

impl CustomOp1 for Im2col {
    fn name(&self) -> &'static str {
        "ztrs-im2col"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> CResult<(CpuStorage, Shape)> {
        let x = contiguous(s, l, self.name())?;
        let (b, h, w, c) = l.shape().dims4()?;
        let (ho, wo) = (
            conv_out(h, self.k, self.stride, self.pad),
            conv_out(w, self.k, self.stride, self.pad),
        );
        let kkc = self.k * self.k * c;
        let mut out = vec![0.0f32; b * ho * wo * kkc];
        out.par_chunks_mut(ho * wo * kkc)
            .zip(x.par_chunks(h * w * c))
            .for_each(|(patches, image)| {
                self.walk((h, w, c), |i, p| {
                    patches[p..p + c].copy_from_slice(&image[i..i + c]);
                });
            });
        Ok((CpuStorage::F32(out), Shape::from((b, ho, wo, kkc))))
    }

    fn bwd(&self, x: &Tensor, _res: &Tensor, g: &Tensor) -> CResult<Option<Tensor>> {
        let (_, h, w, c) = x.dims4()?;
        Ok(Some(g.contiguous()?.apply_op1_no_bwd(&Col2im {
            geometry: *self,
            size: (h, w, c),
        })?))
    }
}

/// The adjoint of [`Im2col`]: patch gradients summed back onto the image.
struct Col2im {
    geometry: Im2col,
    size: (usize, usize, usize),
}

impl CustomOp1 for Col2im {
    fn name(&self) -> &'static str {
        "ztrs-col2im"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> CResult<(CpuStorage, Shape)> {
        let g = contiguous(s, l, self.name())?;
        let (b, ho, wo, kkc) = l.shape().dims4()?;
        let (h, w, c) = self.size;
        let mut out = vec![0.0f32; b * h * w * c];
        out.par_chunks_mut(h * w * c)
            .zip(g.par_chunks(ho * wo * kkc))
            .for_each(|(image, patches)| {
                self.geometry.walk(self.size, |i, p| {
                    for (x, g) in image[i..i + c].iter_mut().zip(&patches[p..p + c]) {
                        *x += g;
                    }
                });
            });
        Ok((CpuStorage::F32(out), Shape::from((b, h, w, c))))
    }
}

/// A 2-D convolution of a channels-last image `x` (B, H, W, Cin) with a PyTorch-layout kernel `w`
/// (Cout, Cin, k, k) and bias `b` (Cout), zero padding `pad`: (B, Ho, Wo, Cout); `relu` fuses a ReLU.
///
/// The image is cut into patches (im2col) and multiplied with the kernel in one gemm, so the
/// backward is two gemms and a scatter of the patch gradient (candle's own conv backward goes through
/// a direct transposed convolution, several times slower here).
///
/// # Errors
/// candle errors (shapes).
pub fn conv2d_nhwc(
    x: &Tensor,
    w: &Tensor,
    b: &Tensor,
    stride: usize,
    pad: usize,
    relu: bool,
) -> CResult<Tensor> {
    if !x.device().is_cpu() {
        return conv2d_nhwc_reference(x, w, b, stride, pad, relu);
    }
    let (patches, kernel) = patches_and_kernel(x, w, stride, pad)?;
    if relu {
        linear_relu(&patches, &kernel, b)
    } else {
        linear(&patches, &kernel, Some(b))
    }
}

/// A residual block's end: `relu(conv(x) + b + shortcut)`, the convolution as in [`conv2d_nhwc`] and the
/// bias, the shortcut and the ReLU one fused op.
///
/// # Errors
/// candle errors (shapes).
pub fn conv2d_nhwc_residual(
    x: &Tensor,
    w: &Tensor,
    b: &Tensor,
    stride: usize,
    pad: usize,
    shortcut: &Tensor,
) -> CResult<Tensor> {
    if !x.device().is_cpu() {
        return (conv2d_nhwc_reference(x, w, b, stride, pad, false)? + shortcut)?.relu();
    }
    let (patches, kernel) = patches_and_kernel(x, w, stride, pad)?;
    let y = matmul_rows(&patches, &kernel)?;
    y.apply_op3(&shortcut.contiguous()?, b, ResidualBiasRelu)
}

/// The im2col patches of `x` and the kernel as a (Cout, k·k·Cin) matrix in the patches' order.
fn patches_and_kernel(
    x: &Tensor,
    w: &Tensor,
    stride: usize,
    pad: usize,
) -> CResult<(Tensor, Tensor)> {
    let (cout, cin, k, _) = w.dims4()?;
    let kernel = w.permute((0, 2, 3, 1))?.reshape((cout, k * k * cin))?;
    let patches = if (k, stride, pad) == (1, 1, 0) {
        x.clone()
    } else {
        x.contiguous()?.apply_op1(Im2col { k, stride, pad })?
    };
    Ok((patches, kernel))
}

kernel! {
    /// relu(y + s + b) of whole rows into `out`.
    fn residual_bias_relu_rows(out: &mut [f32], y: &[f32], s: &[f32], b: &[f32]) {
        let d = b.len();
        for ((or, yr), sr) in out.chunks_mut(d).zip(y.chunks(d)).zip(s.chunks(d)) {
            for k in 0..d {
                or[k] = (yr[k] + sr[k] + b[k]).max(0.0);
            }
        }
    }
}

/// (y, s, b) → relu(y + s + b); the backward is [`BiasReluBackward`]'s, for y and s alike.
struct ResidualBiasRelu;

impl CustomOp3 for ResidualBiasRelu {
    fn name(&self) -> &'static str {
        "ztrs-residual-bias-relu"
    }

    fn cpu_fwd(
        &self,
        sy: &CpuStorage,
        ly: &Layout,
        ss: &CpuStorage,
        ls: &Layout,
        sb: &CpuStorage,
        lb: &Layout,
    ) -> CResult<(CpuStorage, Shape)> {
        let y = contiguous(sy, ly, self.name())?;
        let s = contiguous(ss, ls, self.name())?;
        let b = contiguous(sb, lb, self.name())?;
        let d = last_dim(ly.shape())?;
        if s.len() != y.len() || b.len() != d {
            return Err(candle_core::Error::Msg(format!(
                "residual: y {:?}, shortcut {:?}, bias {:?}",
                ly.shape(),
                ls.shape(),
                lb.shape()
            ))
            .bt());
        }
        let block = BLOCK_ROWS * d;
        let mut out = vec![0.0f32; y.len()];
        out.par_chunks_mut(block)
            .zip(y.par_chunks(block).zip(s.par_chunks(block)))
            .for_each(|(o, (yb, sb))| residual_bias_relu_rows(o, yb, sb, b));
        Ok((CpuStorage::F32(out), ly.shape().clone()))
    }

    fn bwd(
        &self,
        y: &Tensor,
        _s: &Tensor,
        _b: &Tensor,
        out: &Tensor,
        g: &Tensor,
    ) -> CResult<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (dy, db) = relu_backward(out, g, y)?;
        Ok((Some(dy.clone()), Some(dy), Some(db)))
    }
}

/// [`conv2d_nhwc`] through candle's `conv2d` (channels first).
///
/// # Errors
/// candle errors.
pub fn conv2d_nhwc_reference(
    x: &Tensor,
    w: &Tensor,
    b: &Tensor,
    stride: usize,
    pad: usize,
    relu: bool,
) -> CResult<Tensor> {
    let y = x
        .permute((0, 3, 1, 2))?
        .contiguous()?
        .conv2d(w, pad, stride, 1, 1)?
        .broadcast_add(&b.reshape((1, b.dim(0)?, 1, 1))?)?
        .permute((0, 2, 3, 1))?;
    if relu { y.relu() } else { Ok(y) }
}

/// `x · wᵀ (+ b)` for `x` (…, in), `w` (out, in), as one 2-D matmul over every leading row (one gemm and
/// a plain weight gradient, where candle-nn's `Linear` broadcasts the weight over the batch).
///
/// # Errors
/// candle errors.
pub fn linear(x: &Tensor, w: &Tensor, b: Option<&Tensor>) -> CResult<Tensor> {
    let y = matmul_rows(x, w)?;
    match b {
        Some(b) => y.broadcast_add(b),
        None => Ok(y),
    }
}

/// `relu(x · wᵀ + b)`, the bias and ReLU fused ([`bias_relu`]).
///
/// # Errors
/// candle errors.
pub fn linear_relu(x: &Tensor, w: &Tensor, b: &Tensor) -> CResult<Tensor> {
    bias_relu(&matmul_rows(x, w)?, b)
}

fn matmul_rows(x: &Tensor, w: &Tensor) -> CResult<Tensor> {
    let dims = x.dims();
    let (inputs, lead) = match dims.split_last() {
        Some((&i, lead)) => (i, lead.to_vec()),
        None => return Err(candle_core::Error::Msg("linear of a scalar".into()).bt()),
    };
    let rows: usize = lead.iter().product();
    let y = x.reshape((rows, inputs))?.matmul(&w.t()?)?;
    let mut shape = lead;
    shape.push(w.dim(0)?);
    y.reshape(shape)
}

#[cfg(test)]
#[path = "ops_tests.rs"]
pub(crate) mod tests;
