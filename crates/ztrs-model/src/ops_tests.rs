//! Each fused op against the same computation in candle primitives: values and the gradient of every
//! input, a strided input, several row blocks, and thread-count independence of the column sums.

use super::*;
use candle_core::{Device, Module, Var};

/// Deterministic values in about [−2, 2].
fn values(n: usize, seed: u64) -> Vec<f32> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            ((s >> 40) as f32 / (1u64 << 24) as f32) * 4.0 - 2.0
        })
        .collect()
}

fn var(shape: &[usize], seed: u64) -> Var {
    let n = shape.iter().product();
    Var::from_tensor(&Tensor::from_vec(values(n, seed), shape, &Device::Cpu).unwrap()).unwrap()
}

/// The largest |value| of `t`.
pub(crate) fn max_abs(t: &Tensor) -> f32 {
    t.abs()
        .unwrap()
        .flatten_all()
        .unwrap()
        .max(0)
        .unwrap()
        .to_scalar::<f32>()
        .unwrap()
}

fn max_diff(a: &Tensor, b: &Tensor) -> f32 {
    assert_eq!(a.dims(), b.dims());
    max_abs(&(a - b).unwrap())
}

/// The fused op and its primitive reference agree on the value and on the gradient of every input under
/// a random upstream gradient (a weighted sum of the output).
fn agree(
    inputs: &[Var],
    fused: impl Fn(&[Tensor]) -> Tensor,
    reference: impl Fn(&[Tensor]) -> Tensor,
) {
    let ts: Vec<Tensor> = inputs.iter().map(|v| v.as_tensor().clone()).collect();
    let (yf, yr) = (fused(&ts), reference(&ts));
    assert!(
        max_diff(&yf, &yr) < 1e-5,
        "forward differs by {}",
        max_diff(&yf, &yr)
    );
    let weights = Tensor::from_vec(values(yf.elem_count(), 99), yf.shape(), &Device::Cpu).unwrap();
    let gf = (&yf * &weights)
        .unwrap()
        .sum_all()
        .unwrap()
        .backward()
        .unwrap();
    let gr = (&yr * &weights)
        .unwrap()
        .sum_all()
        .unwrap()
        .backward()
        .unwrap();
    for (i, v) in inputs.iter().enumerate() {
        let (a, b) = (gf.get(v).unwrap(), gr.get(v).unwrap());
        let scale = max_abs(b);
        let diff = max_diff(a, b);
        assert!(
            diff <= 1e-4 * scale.max(1.0),
            "gradient of input {i} differs by {diff} (scale {scale})"
        );
    }
}

#[test]
fn layer_norm_matches_primitives() {
    // 3 × 70 rows: more than one block of rows, and a last partial block.
    let (x, w, b) = (var(&[3, 70, 24], 1), var(&[24], 2), var(&[24], 3));
    agree(
        &[x, w, b],
        |t| layer_norm(&t[0], &t[1], &t[2], 1e-5).unwrap(),
        |t| layer_norm_reference(&t[0], &t[1], &t[2], 1e-5).unwrap(),
    );
}

#[test]
fn softmax_matches_primitives_also_on_a_strided_input() {
    let x = var(&[5, 40, 33], 4);
    agree(
        std::slice::from_ref(&x),
        |t| softmax_last(&t[0].transpose(0, 1).unwrap()).unwrap(),
        |t| candle_nn::ops::softmax(&t[0].transpose(0, 1).unwrap(), D::Minus1).unwrap(),
    );
}

#[test]
fn bias_relu_matches_primitives() {
    let (z, b) = (var(&[130, 17], 5), var(&[17], 6));
    agree(
        &[z, b],
        |t| bias_relu(&t[0], &t[1]).unwrap(),
        |t| t[0].broadcast_add(&t[1]).unwrap().relu().unwrap(),
    );
}

#[test]
fn linear_matches_candle_nn() {
    let (x, w, b) = (var(&[2, 9, 12], 7), var(&[5, 12], 8), var(&[5], 9));
    agree(
        &[x.clone(), w.clone(), b.clone()],
        |t| linear(&t[0], &t[1], Some(&t[2])).unwrap(),
        |t| {
            candle_nn::Linear::new(t[1].clone(), Some(t[2].clone()))
                .forward(&t[0])
                .unwrap()
        },
    );
    agree(
        &[x, w, b],
        |t| linear_relu(&t[0], &t[1], &t[2]).unwrap(),
        |t| {
            candle_nn::Linear::new(t[1].clone(), Some(t[2].clone()))
                .forward(&t[0])
                .unwrap()
                .relu()
                .unwrap()
        },
    );
}

#[test]
fn column_sums_do_not_depend_on_the_thread_count() {
    let (x, w, b) = (var(&[1000, 32], 10), var(&[32], 11), var(&[32], 12));
    let grads = |threads: usize| -> Vec<Vec<f32>> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let y = layer_norm(x.as_tensor(), w.as_tensor(), b.as_tensor(), 1e-5).unwrap();
            let y = bias_relu(&y, b.as_tensor()).unwrap();
            let g = y.sqr().unwrap().sum_all().unwrap().backward().unwrap();
            [&x, &w, &b]
                .iter()
                .map(|v| {
                    g.get(v)
                        .unwrap()
                        .flatten_all()
                        .unwrap()
                        .to_vec1::<f32>()
                        .unwrap()
                })
                .collect()
        })
    };
    assert_eq!(grads(1), grads(3));
}

#[test]
fn attention_matches_primitives() {
    // Cross-attention (N ≠ L, several query blocks) and self-attention.
    let (q, k, v) = (
        var(&[2, 150, 16], 13),
        var(&[2, 7, 16], 14),
        var(&[2, 7, 16], 15),
    );
    agree(
        &[q, k, v],
        |t| attention(&t[0], &t[1], &t[2], 4).unwrap(),
        |t| attention_reference(&t[0], &t[1], &t[2], 4).unwrap(),
    );
    let x = var(&[1, 90, 8], 16);
    agree(
        std::slice::from_ref(&x),
        |t| attention(&t[0], &(&t[0] * 0.5).unwrap(), &t[0], 2).unwrap(),
        |t| attention_reference(&t[0], &(&t[0] * 0.5).unwrap(), &t[0], 2).unwrap(),
    );
}

#[test]
fn the_residual_convolution_matches_candle_conv2d() {
    let (x, w, b) = (
        var(&[2, 8, 10, 3], 20),
        var(&[3, 3, 3, 3], 21),
        var(&[3], 22),
    );
    let shortcut = var(&[2, 8, 10, 3], 23);
    agree(
        &[x, w, b, shortcut],
        |t| conv2d_nhwc_residual(&t[0], &t[1], &t[2], 1, 1, &t[3]).unwrap(),
        |t| {
            (conv2d_nhwc_reference(&t[0], &t[1], &t[2], 1, 1, false).unwrap() + &t[3])
                .unwrap()
                .relu()
                .unwrap()
        },
    );
}

#[test]
fn convolution_matches_candle_conv2d() {
    for (k, stride, pad, relu) in [
        (3, 1, 1, true),
        (3, 2, 1, false),
        (1, 2, 0, false),
        (1, 1, 0, true),
    ] {
        // Even sides: candle's conv2d backward takes one output padding for both sides.
        let (x, w, b) = (
            var(&[2, 8, 10, 3], 17),
            var(&[4, 3, k, k], 18),
            var(&[4], 19),
        );
        agree(
            &[x, w, b],
            |t| conv2d_nhwc(&t[0], &t[1], &t[2], stride, pad, relu).unwrap(),
            |t| conv2d_nhwc_reference(&t[0], &t[1], &t[2], stride, pad, relu).unwrap(),
        );
    }
}

#[test]
fn the_vectorised_exp_is_within_an_ulp_or_two_of_libm() {
    let mut worst = 0.0f64;
    for i in 0..=200_000 {
        let x = -87.0 + 175.0 * i as f32 / 200_000.0;
        let (ours, libm) = (f64::from(exp(x)), f64::from(x.exp()));
        worst = worst.max((ours - libm).abs() / libm);
    }
    assert!(worst < 3e-7, "worst relative error {worst}");
    assert_eq!(exp(0.0), 1.0);
    assert!(exp(-1000.0) > 0.0 && exp(-1000.0) < 1e-37);
}

#[test]
fn masked_attention_is_attention_over_the_real_keys_alone() {
    let (b, n, l, d, heads) = (3, 70, 9, 16, 4);
    let q = var(&[b, n, d], 11);
    let k = var(&[b, l, d], 12);
    let v = var(&[b, l, d], 13);
    let valid = [1, 9, 4];
    let fused = attention_masked(&q, &k, &v, heads, &valid).unwrap();
    let reference = attention_masked_reference(&q, &k, &v, heads, &valid).unwrap();
    assert!(max_diff(&fused, &reference) < 1e-5);
    let w = Tensor::from_vec(values(b * n * d, 14), (b, n, d), &Device::Cpu).unwrap();
    let gf = (&fused * &w)
        .unwrap()
        .sum_all()
        .unwrap()
        .backward()
        .unwrap();
    let gr = (&reference * &w)
        .unwrap()
        .sum_all()
        .unwrap()
        .backward()
        .unwrap();
    for (name, x) in [("q", &q), ("k", &k), ("v", &v)] {
        let (a, r) = (gf.get(x).unwrap(), gr.get(x).unwrap());
        assert!(max_diff(a, r) < 1e-4, "{name}: {}", max_diff(a, r));
    }
    // The masked keys get no gradient at all.
    let dk: Vec<Vec<Vec<f32>>> = gf.get(&k).unwrap().to_vec3().unwrap();
    assert!(dk[0][1..].iter().flatten().all(|&x| x == 0.0));
    assert!(dk[2][4..].iter().flatten().all(|&x| x == 0.0));
    // All keys real: the unmasked kernel, bit for bit.
    let all = attention_masked(&q, &k, &v, heads, &[l; 3]).unwrap();
    let plain = attention(&q, &k, &v, heads).unwrap();
    assert_eq!(
        all.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
        plain.flatten_all().unwrap().to_vec1::<f32>().unwrap()
    );
    // A count of 0 or above L is refused.
    assert!(attention_masked(&q, &k, &v, heads, &[0, 1, 1]).is_err());
    assert!(attention_masked(&q, &k, &v, heads, &[1, 10, 1]).is_err());
}
