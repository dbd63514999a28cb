//! Tests of the loss against closed forms.

#![allow(clippy::unwrap_used)]

use super::*;
use candle_core::{Device, Var};

fn t2(values: &[f32], b: usize, n: usize) -> Tensor {
    Tensor::from_vec(values.to_vec(), (b, n), &Device::Cpu).unwrap()
}

#[test]
fn the_advantage_is_a_clamped_unbiased_z_score() {
    let psi = t2(&[0.0, 1.0, 2.0, 3.0, 1.0, 1.0, 1.0, 1.0], 2, 4);
    let a: Vec<Vec<f32>> = advantage(&psi).unwrap().to_vec2().unwrap();
    // Row 0: mean 1.5, unbiased std sqrt(5/3).
    let std = (5.0f64 / 3.0).sqrt() + 1e-7;
    for (k, v) in a[0].iter().enumerate() {
        assert!((f64::from(*v) - (k as f64 - 1.5) / std).abs() < 1e-6);
    }
    // Row 1: constant Ψ gives A = 0 (no signal), not NaN.
    assert!(a[1].iter().all(|v| *v == 0.0));
    // One outlier among many: clamped at 3.
    let mut big = vec![0.0f32; 100];
    big[0] = 100.0;
    let a: Vec<Vec<f32>> = advantage(&t2(&big, 1, 100)).unwrap().to_vec2().unwrap();
    assert_eq!(a[0][0], 3.0);
    assert!(matches!(
        advantage(&t2(&[1.0], 1, 1)),
        Err(Error::Input { .. })
    ));
}

#[test]
fn the_policy_gradient_is_the_exhaustive_closed_form() {
    // ∂L/∂z_j = −(1/B) π_j (A_j − Σ_k π_k A_k)  (../shared/specs/ztrs-model.md 2.4).
    let (b, n) = (2, 5);
    let z: Vec<f32> = (0..b * n)
        .map(|i| ((i * 37) % 11) as f32 / 5.0 - 1.0)
        .collect();
    let psi: Vec<f32> = (0..b * n).map(|i| ((i * 13) % 7) as f32 / 7.0).collect();
    let logits = Var::from_tensor(&t2(&z, b, n)).unwrap();
    let outputs = Outputs {
        policy: logits.as_tensor().clone(),
        scores: Tensor::zeros((b, n, 8), candle_core::DType::F32, &Device::Cpu).unwrap(),
    };
    let targets = Targets {
        sub_scores: Tensor::ones((b, n, 8), candle_core::DType::F32, &Device::Cpu).unwrap(),
        psi: t2(&psi, b, n),
    };
    let loss = ztrs_loss(&outputs, &targets).unwrap();
    let grad: Vec<Vec<f32>> = loss
        .policy
        .backward()
        .unwrap()
        .get(logits.as_tensor())
        .unwrap()
        .to_vec2()
        .unwrap();
    let a: Vec<Vec<f32>> = advantage(&targets.psi).unwrap().to_vec2().unwrap();
    for r in 0..b {
        let zr = &z[r * n..(r + 1) * n];
        let max = zr.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        let e: Vec<f64> = zr.iter().map(|v| f64::from(v - max).exp()).collect();
        let s: f64 = e.iter().sum();
        let pi: Vec<f64> = e.iter().map(|v| v / s).collect();
        let mean_a: f64 = pi.iter().zip(&a[r]).map(|(p, a)| p * f64::from(*a)).sum();
        for j in 0..n {
            let expected = -(1.0 / b as f64) * pi[j] * (f64::from(a[r][j]) - mean_a);
            assert!((f64::from(grad[r][j]) - expected).abs() < 1e-6, "{r},{j}");
        }
    }
}

#[test]
fn head_losses_are_stable_weighted_and_two_class_for_nc_and_ddc() {
    let (b, n) = (1, 3);
    // Huge logits stay finite; BCE(50, 1) ≈ 0, BCE(-50, 1) ≈ 50.
    let logits = t2(&[50.0, -50.0, 0.0], b, n);
    let ones = t2(&[1.0, 1.0, 1.0], b, n);
    let v = bce_with_logits(&logits, &ones)
        .unwrap()
        .to_scalar::<f32>()
        .unwrap();
    assert!(
        (f64::from(v) - (50.0 + 2f64.ln()) / 3.0).abs() < 1e-4,
        "{v}"
    );
    // Sub-scores of 0.5 count as 0 for NC (head 0) and DDC (head 4), as they are for DAC (head 1).
    let scores = Tensor::zeros((b, n, 8), candle_core::DType::F32, &Device::Cpu).unwrap();
    let sub: Vec<f32> = (0..n * 8).map(|_| 0.5).collect();
    let targets = Targets {
        sub_scores: Tensor::from_vec(sub, (b, n, 8), &Device::Cpu).unwrap(),
        psi: t2(&[0.0, 0.5, 1.0], b, n),
    };
    let outputs = Outputs {
        policy: t2(&[0.0, 0.0, 0.0], b, n),
        scores,
    };
    let loss = ztrs_loss(&outputs, &targets).unwrap();
    let head = |h: usize| f64::from(loss.heads[h].to_scalar::<f32>().unwrap());
    // At logit 0, BCE is log 2 whatever the target.
    for h in 0..8 {
        assert!((head(h) - 2f64.ln()).abs() < 1e-6);
    }
    // π uniform and Σ A = 0: L_rl = 0; the total is Σ w · log 2 = 19 log 2.
    let total = f64::from(loss.total.to_scalar::<f32>().unwrap());
    assert!((total - 19.0 * 2f64.ln()).abs() < 1e-5, "{total}");
    // Two-class targets: with logits +5 an NC target of 0.5 costs as a 0 would (≈ 5), DAC's 0.5 less.
    let outputs = Outputs {
        policy: t2(&[0.0, 0.0, 0.0], b, n),
        scores: Tensor::full(5.0f32, (b, n, 8), &Device::Cpu).unwrap(),
    };
    let loss = ztrs_loss(&outputs, &targets).unwrap();
    let head = |h: usize| f64::from(loss.heads[h].to_scalar::<f32>().unwrap());
    let bce = |x: f64, t: f64| x.max(0.0) - x * t + (-x.abs()).exp().ln_1p();
    assert!((head(0) - bce(5.0, 0.0)).abs() < 1e-5);
    assert!((head(4) - bce(5.0, 0.0)).abs() < 1e-5);
    assert!((head(1) - bce(5.0, 0.5)).abs() < 1e-5);
}
