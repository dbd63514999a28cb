//! Savitzky–Golay filtering with the semantics of scipy's `savgol_filter(mode="interp")`, the rounding
//! helper the comfort metrics apply after every filter, and the heading unwrap of nuPlan's comfort code.
//!
//! scipy computes one output sample in one of two ways (spec 4.10):
//! - interior outputs `i` in `[h, n − h)` (`h = window / 2`): the window's coefficients are applied by
//!   `scipy.ndimage.convolve1d` to the samples `i − ⌊(window − 1)/2⌋ …`; for an even window that is the
//!   least-squares fit evaluated half a sample late;
//! - the `h` first and `h` last outputs: `polyfit` on the first (last) `window` samples and `polyval` at
//!   their positions, divided by `delta^deriv`.
//!
//! Both are linear in the input, so a [`SavgolFilter`] stores three tables (interior, head, tail) that
//! depend only on the window, the order, the derivative and `delta`, and filtering is a few dot products.
//! The interior is applied in `correlate1d`'s summation order. For the five filters the comfort metrics
//! use, the interior table holds the coefficients scipy 1.17.1 itself computes (with LAPACK's least
//! squares they differ from the exact ones by up to ~1e−14); the interior outputs then equal scipy's bit
//! for bit. The edge fits use the exact least-squares weights: scipy's `polyfit` rounds differently
//! (SVD), so edge outputs may differ from scipy's by about 1e−15 relative, which after the 8-decimal
//! rounding is very rarely visible (then by 1e−8).

use std::f64::consts::PI;

/// `2π` as nuPlan's `_phase_unwrap` computes it (`2.0 * np.pi`).
const TWO_PI: f64 = 2.0 * PI;

/// Which loop `scipy.ndimage.correlate1d` runs for a set of weights (it tests odd-sized weights for
/// symmetry within `DBL_EPSILON`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Symmetry {
    /// `w[c + k] == w[c − k]` within `DBL_EPSILON`: pairs of samples are added before the multiply.
    Symmetric,
    /// `w[c + k] == −w[c − k]` within `DBL_EPSILON`: pairs are subtracted before the multiply.
    Antisymmetric,
    /// The plain loop (always for even sizes).
    General,
}

/// A Savitzky–Golay filter with precomputed coefficient tables (scipy `savgol_filter`, `mode="interp"`).
///
/// Build it once ([`SavgolFilter::new`]) and apply it to any signal at least `window` samples long with
/// [`SavgolFilter::apply`]; applying allocates nothing.
#[derive(Clone, Debug)]
pub struct SavgolFilter {
    window: usize,
    polyorder: usize,
    deriv: usize,
    delta: f64,
    /// Interior weights in correlation order: `interior[k]` multiplies sample `i − ⌊(window−1)/2⌋ + k`.
    interior: Vec<f64>,
    symmetry: Symmetry,
    /// `h × window`, row `e`: weights of the first `window` samples for output `e` (unit spacing).
    head: Vec<f64>,
    /// `h × window`, row `e`: weights of the last `window` samples for output `n − h + e` (unit spacing).
    tail: Vec<f64>,
    /// `delta^deriv`, by which scipy divides the edge values.
    edge_divisor: f64,
}

impl SavgolFilter {
    /// The filter for `window` samples, a polynomial of degree `polyorder`, the `deriv`-th derivative and
    /// sample spacing `delta` (only used when `deriv > 0`). `None` when `window == 0` or
    /// `polyorder >= window` (scipy raises), or when `deriv > 0` and `delta` is not finite and non-zero.
    ///
    /// A `deriv > polyorder` gives the zero filter, as in scipy.
    pub fn new(window: usize, polyorder: usize, deriv: usize, delta: f64) -> Option<Self> {
        let delta_ok = deriv == 0 || (delta.is_finite() && delta != 0.0);
        (window > 0 && polyorder < window && delta_ok)
            .then(|| Self::build(window, polyorder, deriv, delta))
    }

    /// [`SavgolFilter::new`] without the checks (the caller guarantees `0 < window`, `polyorder < window`).
    fn build(window: usize, polyorder: usize, deriv: usize, delta: f64) -> Self {
        let half = window / 2;
        let interior =
            scipy_interior_coefficients(window, polyorder, deriv, delta).unwrap_or_else(|| {
                // What scipy's `savgol_coeffs` solves for: the fit evaluated at the window's centre, with
                // `y[deriv] = deriv! / delta^deriv`.
                let factorial = (1..=deriv).map(|k| k as f64).product::<f64>();
                let scale = factorial / delta.powi(deriv as i32);
                let centre = (window as f64 - 1.0) / 2.0;
                fit_weights(window, polyorder, deriv, centre)
                    .into_iter()
                    .map(|w| (w / factorial) * scale)
                    .collect()
            });
        let symmetry = correlate1d_symmetry(&interior);
        let mut head = Vec::with_capacity(half * window);
        let mut tail = Vec::with_capacity(half * window);
        for e in 0..half {
            head.extend(fit_weights(window, polyorder, deriv, e as f64));
            tail.extend(fit_weights(
                window,
                polyorder,
                deriv,
                (window - half + e) as f64,
            ));
        }
        SavgolFilter {
            window,
            polyorder,
            deriv,
            delta,
            interior,
            symmetry,
            head,
            tail,
            edge_divisor: delta.powi(deriv as i32),
        }
    }

    /// The window length.
    pub fn window(&self) -> usize {
        self.window
    }

    /// The polynomial order.
    pub fn polyorder(&self) -> usize {
        self.polyorder
    }

    /// The derivative order.
    pub fn deriv(&self) -> usize {
        self.deriv
    }

    /// The sample spacing.
    pub fn delta(&self) -> f64 {
        self.delta
    }

    /// Filters `x` into `out` (no rounding).
    ///
    /// # Panics
    /// If `x.len() < self.window()` (scipy raises too; see [`savgol_filter`] for the `min(window, n)`
    /// rule) or `out.len() != x.len()`.
    pub fn apply(&self, x: &[f64], out: &mut [f64]) {
        let n = x.len();
        let w = self.window;
        assert!(n >= w, "savgol: {n} samples < window {w}");
        assert_eq!(out.len(), n, "savgol: output length");
        let half = w / 2;
        let lead = (w - 1) / 2;
        let weights = &self.interior[..w];
        let interior = out.iter_mut().enumerate().take(n - half).skip(half);
        match self.symmetry {
            Symmetry::General => {
                for (i, o) in interior {
                    let xs = &x[i - lead..i - lead + w];
                    let mut acc = xs[w - 1] * weights[w - 1];
                    for (xk, wk) in xs[..w - 1].iter().zip(&weights[..w - 1]) {
                        acc += xk * wk;
                    }
                    *o = acc;
                }
            }
            Symmetry::Symmetric | Symmetry::Antisymmetric => {
                let c = w / 2;
                let sign = if self.symmetry == Symmetry::Symmetric {
                    1.0
                } else {
                    -1.0
                };
                for (i, o) in interior {
                    let xs = &x[i - lead..i - lead + w];
                    let mut acc = xs[c] * weights[c];
                    for k in 0..c {
                        // `a + 1·b` and `a + (−1)·b` are exactly `a + b` and `a − b`.
                        acc += (xs[k] + sign * xs[2 * c - k]) * weights[k];
                    }
                    *o = acc;
                }
            }
        }
        let first = &x[..w];
        let last = &x[n - w..];
        for e in 0..half {
            out[e] = dot(&self.head[e * w..(e + 1) * w], first) / self.edge_divisor;
            out[n - half + e] = dot(&self.tail[e * w..(e + 1) * w], last) / self.edge_divisor;
        }
    }

    /// [`SavgolFilter::apply`] followed by [`round8`] of every output, as the comfort metrics do.
    ///
    /// # Panics
    /// As [`SavgolFilter::apply`].
    pub fn apply_round8(&self, x: &[f64], out: &mut [f64]) {
        self.apply(x, out);
        for v in out.iter_mut() {
            *v = round8(*v);
        }
    }
}

/// scipy's `savgol_filter(x, min(window, n), polyorder, deriv, delta, mode="interp")`, allocating.
///
/// `None` when `x` is empty or the parameters are invalid for the clamped window (scipy raises). For
/// repeated use build a [`SavgolFilter`] once instead.
pub fn savgol_filter(
    x: &[f64],
    window: usize,
    polyorder: usize,
    deriv: usize,
    delta: f64,
) -> Option<Vec<f64>> {
    let filter = SavgolFilter::new(window.min(x.len()), polyorder, deriv, delta)?;
    let mut out = vec![0.0; x.len()];
    filter.apply(x, &mut out);
    Some(out)
}

/// numpy's `np.round(x, 8)`: `rint(x · 1e8) / 1e8`, ties to even.
#[inline]
pub fn round8(x: f64) -> f64 {
    round_ties_even(x * 1e8) / 1e8
}

/// `x.round_ties_even()` (C `rint` in the default rounding mode), bit for bit, without the library call
/// that the baseline x86-64 target (no SSE4.1 `roundsd`) makes for it.
///
/// For |x| < 2^52, `(|x| + 2^52) − 2^52` is |x| rounded to an integer, ties to even: the sum lies in
/// [2^52, 2^53), where the doubles are the integers, so it is rounded to the nearest integer with ties to
/// the even one, and 2^52 is even; the subtraction is exact. `copysign` restores the sign, zeros included
/// (`rint(−0.3) = −0`). Larger magnitudes are integers already, and NaN takes the library path.
#[inline]
pub(crate) fn round_ties_even(x: f64) -> f64 {
    const TWO_52: f64 = 4_503_599_627_370_496.0;
    let a = x.abs();
    if a < TWO_52 {
        ((a + TWO_52) - TWO_52).copysign(x)
    } else {
        x.round_ties_even()
    }
}

/// nuPlan's `_phase_unwrap`: `out[k] = h[k] − 2π·adj[k]` with `adj[0] = 0` and
/// `adj[k] = Σ_{j≤k} round((h[j] − h[j−1]) / 2π)` (ties to even).
///
/// # Panics
/// If `out.len() != headings.len()`.
pub fn unwrap_headings(headings: &[f64], out: &mut [f64]) {
    assert_eq!(out.len(), headings.len(), "unwrap: output length");
    let mut adjustment = 0.0;
    let mut previous: Option<f64> = None;
    for (o, &h) in out.iter_mut().zip(headings) {
        if let Some(p) = previous {
            adjustment += round_ties_even((h - p) / TWO_PI);
        }
        previous = Some(h);
        *o = h - TWO_PI * adjustment;
    }
}

/// Sequential dot product.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).fold(0.0, |acc, (x, y)| acc + x * y)
}

/// scipy's `correlate1d` symmetry test (odd sizes only, `DBL_EPSILON`, on the correlation weights).
fn correlate1d_symmetry(w: &[f64]) -> Symmetry {
    let n = w.len();
    if n.is_multiple_of(2) {
        return Symmetry::General;
    }
    let c = n / 2;
    if (1..=c).all(|k| (w[c + k] - w[c - k]).abs() <= f64::EPSILON) {
        Symmetry::Symmetric
    } else if (1..=c).all(|k| (w[c + k] + w[c - k]).abs() <= f64::EPSILON) {
        Symmetry::Antisymmetric
    } else {
        Symmetry::General
    }
}

/// Weights `w` such that `Σ_j w[j]·x[j]` is the `deriv`-th derivative, at position `at`, of the
/// least-squares polynomial of degree `polyorder` through the samples `x[j]` at positions
/// `j = 0 … window − 1` (unit spacing).
///
/// Computed with the discrete orthogonal (Gram) polynomials of the centred positions, which is
/// numerically stable: `w[j] = Σ_k p_k(t_j)·p_k⁽ᵈ⁾(s) / ‖p_k‖²`, with the monic three-term recurrence
/// `p_{k+1}(t) = t·p_k(t) − β_k·p_{k−1}(t)` (no `α` term: the positions are symmetric about 0).
fn fit_weights(window: usize, polyorder: usize, deriv: usize, at: f64) -> Vec<f64> {
    let mut weights = vec![0.0; window];
    if deriv > polyorder {
        return weights;
    }
    let centre = (window as f64 - 1.0) / 2.0;
    let nodes: Vec<f64> = (0..window).map(|j| j as f64 - centre).collect();
    let s = at - centre;
    // Polynomial values at the nodes and derivatives 0..=deriv at s, for k − 1 and k.
    let mut p_prev = vec![0.0; window];
    let mut p_cur = vec![1.0; window];
    let mut d_prev = vec![0.0; deriv + 1];
    let mut d_cur = vec![0.0; deriv + 1];
    d_cur[0] = 1.0;
    let mut norm_prev = 1.0;
    for k in 0..=polyorder {
        let norm: f64 = p_cur.iter().map(|p| p * p).sum();
        let factor = d_cur[deriv] / norm;
        for (w, p) in weights.iter_mut().zip(&p_cur) {
            *w += p * factor;
        }
        if k == polyorder {
            break;
        }
        let beta = if k == 0 { 0.0 } else { norm / norm_prev };
        let p_next: Vec<f64> = nodes
            .iter()
            .zip(p_cur.iter().zip(&p_prev))
            .map(|(t, (pc, pp))| t * pc - beta * pp)
            .collect();
        let d_next: Vec<f64> = (0..=deriv)
            .map(|m| {
                let lower = if m == 0 { 0.0 } else { m as f64 * d_cur[m - 1] };
                s * d_cur[m] + lower - beta * d_prev[m]
            })
            .collect();
        p_prev = std::mem::replace(&mut p_cur, p_next);
        d_prev = std::mem::replace(&mut d_cur, d_next);
        norm_prev = norm;
    }
    weights
}

/// The interior coefficients scipy 1.17.1 computes (`savgol_coeffs(...)[::-1]`, i.e. in correlation
/// order) for the five filters of the comfort metrics, with `delta = 0.1` for the derivatives. They are
/// LAPACK least-squares results, within ~1e−14 of the exact weights (a unit test checks this against
/// [`fit_weights`]); using them makes the interior outputs equal scipy's bit for bit.
fn scipy_interior_coefficients(
    window: usize,
    polyorder: usize,
    deriv: usize,
    delta: f64,
) -> Option<Vec<f64>> {
    const W8_P2_D0: [u64; 8] = [
        0xbfb8000000000002,
        0x3fb7fffffffffffc,
        0x3fcbfffffffffffd,
        0x3fd1fffffffffffe,
        0x3fd1fffffffffffe,
        0x3fcbfffffffffffa,
        0x3fb7fffffffffffc,
        0xbfb8000000000000,
    ];
    const W15_P2_D1: [u64; 15] = [
        0xbfcfffffffffffc9,
        0xbfcb6db6db6db6d3,
        0xbfc6db6db6db6dd4,
        0xbfc24924924924cd,
        0xbfbb6db6db6db781,
        0xbfb2492492492558,
        0xbfa2492492492647,
        0xbcec4060a5f5ab3c,
        0x3fa24924924922db,
        0x3fb24924924923ca,
        0x3fbb6db6db6db634,
        0x3fc2492492492456,
        0x3fc6db6db6db6d99,
        0x3fcb6db6db6db6db,
        0x3fd000000000001a,
    ];
    const W5_P2_D1: [u64; 5] = [
        0xc000000000000003,
        0xbfeffffffffffff9,
        0x3ce0b54cda58fbbf,
        0x3ff0000000000005,
        0x4000000000000000,
    ];
    const W5_P3_D2: [u64; 5] = [
        0x403c924924924925,
        0xc02c92492492492a,
        0xc03c92492492492a,
        0xc02c924924924930,
        0x403c924924924927,
    ];
    const W5_P2_D2: [u64; 5] = [
        0x403c924924924929,
        0xc02c924924924928,
        0xc03c924924924928,
        0xc02c92492492492c,
        0x403c924924924925,
    ];
    let delta_is_dt = delta.to_bits() == 0.1f64.to_bits();
    let table: &[u64] = match (window, polyorder, deriv) {
        (8, 2, 0) => &W8_P2_D0,
        (15, 2, 1) if delta_is_dt => &W15_P2_D1,
        (5, 2, 1) if delta_is_dt => &W5_P2_D1,
        (5, 3, 2) if delta_is_dt => &W5_P3_D2,
        (5, 2, 2) if delta_is_dt => &W5_P2_D2,
        _ => return None,
    };
    Some(table.iter().map(|&b| f64::from_bits(b)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact-weight construction of the interior for the given configuration (no scipy table).
    fn exact_interior(window: usize, polyorder: usize, deriv: usize, delta: f64) -> Vec<f64> {
        let factorial = (1..=deriv).map(|k| k as f64).product::<f64>();
        let scale = factorial / delta.powi(deriv as i32);
        fit_weights(window, polyorder, deriv, (window as f64 - 1.0) / 2.0)
            .into_iter()
            .map(|w| (w / factorial) * scale)
            .collect()
    }

    #[test]
    fn scipy_tables_agree_with_exact_weights() {
        for (w, p, d) in [(8, 2, 0), (15, 2, 1), (5, 2, 1), (5, 3, 2), (5, 2, 2)] {
            let scipy = scipy_interior_coefficients(w, p, d, 0.1).unwrap();
            let exact = exact_interior(w, p, d, 0.1);
            let scale = exact.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for (a, b) in scipy.iter().zip(&exact) {
                assert!((a - b).abs() <= 1e-13 * scale, "({w},{p},{d}): {a} vs {b}");
            }
        }
    }

    #[test]
    fn known_closed_form_weights() {
        // Classic tables: W5 P2 smoothing [-3, 12, 17, 12, -3]/35, first derivative [-2..2]/10,
        // second derivative [2, -1, -2, -1, 2]/7; W8 P2 at the half sample: [-3, 3, 7, 9, 9, 7, 3, -3]/32.
        let cases: [(usize, usize, usize, Vec<f64>); 4] = [
            (
                5,
                2,
                0,
                vec![-3.0, 12.0, 17.0, 12.0, -3.0]
                    .into_iter()
                    .map(|v| v / 35.0)
                    .collect(),
            ),
            (5, 2, 1, vec![-0.2, -0.1, 0.0, 0.1, 0.2]),
            (
                5,
                2,
                2,
                vec![2.0, -1.0, -2.0, -1.0, 2.0]
                    .into_iter()
                    .map(|v| v / 7.0)
                    .collect(),
            ),
            (
                8,
                2,
                0,
                vec![-3.0, 3.0, 7.0, 9.0, 9.0, 7.0, 3.0, -3.0]
                    .into_iter()
                    .map(|v| v / 32.0)
                    .collect(),
            ),
        ];
        for (w, p, d, expected) in cases {
            let got = fit_weights(w, p, d, (w as f64 - 1.0) / 2.0);
            for (a, b) in got.iter().zip(&expected) {
                assert!(
                    (a - b).abs() < 1e-15,
                    "({w},{p},{d}): {got:?} vs {expected:?}"
                );
            }
        }
    }

    #[test]
    fn symmetry_detection_follows_scipy() {
        // scipy's own tables are not symmetric within DBL_EPSILON, so correlate1d runs the plain loop.
        for (w, p, d) in [(15, 2, 1), (5, 2, 1), (5, 3, 2), (5, 2, 2)] {
            let f = SavgolFilter::new(w, p, d, 0.1).unwrap();
            assert_eq!(f.symmetry, Symmetry::General, "({w},{p},{d})");
        }
        assert_eq!(
            SavgolFilter::new(8, 2, 0, 1.0).unwrap().symmetry,
            Symmetry::General
        );
        // Exact weights are: a generic odd smoothing filter and a first derivative.
        assert_eq!(
            SavgolFilter::new(7, 2, 0, 1.0).unwrap().symmetry,
            Symmetry::Symmetric
        );
        assert_eq!(
            SavgolFilter::new(7, 2, 1, 0.5).unwrap().symmetry,
            Symmetry::Antisymmetric
        );
    }

    #[test]
    fn fast_round_ties_even_is_the_library_one() {
        let mut specials = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            2.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            9_007_199_254_740_993.0,
            1e300,
            -1e300,
            f64::MIN_POSITIVE,
            -f64::MIN_POSITIVE,
            5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        // Every k + ½ ± a few ulps around small integers, and a pseudo-random sweep of magnitudes.
        for k in -40..40 {
            let t = k as f64 + 0.5;
            for d in -3i64..=3 {
                specials.push(f64::from_bits((t.to_bits() as i64 + d) as u64));
            }
        }
        let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
        for _ in 0..200_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let exponent = (state >> 52) % 70; // 2^-10 … 2^59
            let mantissa = state & ((1 << 52) - 1);
            let bits = ((1013 + exponent) << 52) | mantissa | (state & (1 << 63));
            specials.push(f64::from_bits(bits));
        }
        for x in specials {
            let (a, b) = (round_ties_even(x), x.round_ties_even());
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "{x:e}: {a:e} vs {b:e}"
            );
            let (a, b) = (round8(x * 1e-8), (x * 1e-8 * 1e8).round_ties_even() / 1e8);
            assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()));
        }
    }

    #[test]
    fn invalid_parameters() {
        assert!(SavgolFilter::new(0, 0, 0, 1.0).is_none());
        assert!(SavgolFilter::new(3, 3, 0, 1.0).is_none());
        assert!(SavgolFilter::new(5, 2, 1, 0.0).is_none());
        assert!(savgol_filter(&[], 5, 2, 0, 1.0).is_none());
        // min(window, n) = 2 ≤ polyorder 2.
        assert!(savgol_filter(&[1.0, 2.0], 5, 2, 0, 1.0).is_none());
        // deriv > polyorder is the zero filter.
        let zero = savgol_filter(&[1.0, 4.0, 9.0, 16.0, 25.0, 36.0], 5, 1, 2, 1.0).unwrap();
        assert!(zero.iter().all(|&v| v == 0.0));
    }
}
