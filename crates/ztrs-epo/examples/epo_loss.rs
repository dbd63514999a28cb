//! The policy losses on a small made-up batch: two scenes, six vocabulary entries each. Ψ is built from
//! the entries' rewards and their extended-comfort verdicts against the previous plan (Ψ = reward −
//! λ·1[EC violated]); every method's loss is taken on the same policy logits; then a few Adam steps on
//! the logits alone show EPO moving the probability mass to the entries of high Ψ.
//!
//! No files and no network: the logits stand in for the scorer's policy head (`ztrs_model::Model`
//! gives them as `Outputs::policy`), the rewards for a reward table's row.
//!
//! Run it with `cargo run -p ztrs-epo --example epo_loss`.

use candle_core::{Device, Tensor, Var};
use std::collections::BTreeMap;
use ztrs_epo::{Adam, AdamConfig, Method, PolicyTargets, SplitMix64, policy_loss, psi};

/// π(· | s) of each sample, as plain numbers.
fn probabilities(logits: &Tensor) -> Result<Vec<Vec<f32>>, Box<dyn std::error::Error>> {
    Ok(ztrs_model::ops::softmax_last(logits)?.to_vec2::<f32>()?)
}

/// Σ_a π(a) · Ψ(a), averaged over the samples.
fn expected(pi: &[Vec<f32>], psi: &[Vec<f32>]) -> f32 {
    let total: f32 = pi
        .iter()
        .zip(psi)
        .map(|(p, v)| p.iter().zip(v).map(|(p, v)| p * v).sum::<f32>())
        .sum();
    total / pi.len() as f32
}

/// The index of the largest value (the first of equals).
fn argmax(values: &[f32]) -> usize {
    values
        .iter()
        .enumerate()
        .fold(0, |best, (i, v)| if *v > values[best] { i } else { best })
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let device = Device::Cpu;
    // EPO's EC penalty λ (f64 in the method, f32 where Ψ is built).
    let epo = Method::Epo { lambda: 0.2 };
    let lambda = epo.lambda() as f32;

    // Per scene: each entry's EPDMS reward and whether it breaks extended comfort against a_{t−1}.
    let rewards = [
        [0.92f32, 0.85, 0.10, 0.78, 0.00, 0.95],
        [0.40, 0.88, 0.91, 0.05, 0.70, 0.60],
    ];
    let violations = [
        [false, false, false, true, false, true],
        [false, true, false, false, false, false],
    ];
    let mut rows = Vec::new();
    for (reward, broken) in rewards.iter().zip(&violations) {
        let row = psi(reward, broken, lambda)?;
        println!("rewards {reward:?} -> psi {row:?}");
        // Ψ = reward − λ·1[EC violated], entry by entry.
        for ((r, &v), p) in reward.iter().zip(broken).zip(&row) {
            let want = r - if v { lambda } else { 0.0 };
            assert!(
                (p - want).abs() < 1e-6,
                "psi {p} for reward {r}, violated {v}"
            );
        }
        rows.push(row);
    }
    let (b, n) = (rows.len(), rows[0].len());
    let psi_tensor = Tensor::from_vec(rows.concat(), (b, n), &device)?;

    // The policy logits (B, N) a network would give, as a trainable variable.
    let start = vec![
        0.3f32, 0.1, 0.2, 0.0, -0.1, 0.6, // scene 0
        0.5, 0.4, -0.2, 0.1, 0.0, 0.2, // scene 1
    ];
    let logits = Var::from_tensor(&Tensor::from_vec(start, (b, n), &device)?)?;

    // Every method on the same batch; `il` also needs each scene's entry nearest the human future
    // (scene 1 has none, so it takes no part). `grpo`'s value is 0 here (one update per batch: the
    // ratio is 1 and the group advantages sum to 0); only its gradient counts.
    let human = [Some(1), None];
    let targets = PolicyTargets {
        psi: &psi_tensor,
        human: Some(&human),
        reference: None,
    };
    let methods = [
        epo.clone(),
        Method::Reinforce,
        Method::Grpo {
            samples: 4,
            clip: 0.2,
            kl: 0.0,
        },
        Method::Il,
        Method::IlArgmax,
    ];
    let mut rng = SplitMix64::new(7);
    for method in &methods {
        let out = policy_loss(method, logits.as_tensor(), &targets, &mut rng)?;
        println!(
            "{:>9} loss {:+.4}, actions {:?}",
            method.name(),
            out.loss.to_scalar::<f32>()?,
            out.actions
        );
        let value = out.loss.to_scalar::<f32>()?;
        match method {
            // EPO weighs every entry; its loss takes no sampled action.
            Method::Epo { .. } => assert!(out.actions.iter().all(Vec::is_empty)),
            Method::Grpo { .. } => assert!(value.abs() < 1e-6, "grpo's value is {value}"),
            // The human's entry in scene 0; scene 1 has none and takes no part.
            Method::Il => assert_eq!(out.actions, [vec![1], vec![]]),
            // The entry of the highest Ψ.
            Method::IlArgmax => {
                let best: Vec<Vec<usize>> = rows.iter().map(|r| vec![argmax(r)]).collect();
                assert_eq!(out.actions, best);
            }
            Method::Reinforce => {}
        }
    }

    // A few Adam steps on the logits with the EPO loss: the expected Ψ under π rises.
    let vars = BTreeMap::from([("policy".to_string(), logits.clone())]);
    let config = AdamConfig {
        lr: 0.1,
        ..AdamConfig::default()
    };
    let mut adam = Adam::new(&config, &vars)?;
    let before = expected(&probabilities(logits.as_tensor())?, &rows);
    println!("before: expected psi {before:.4}");
    for step in 1..=20 {
        let out = policy_loss(&epo, logits.as_tensor(), &targets, &mut rng)?;
        let grads = out.loss.backward()?;
        adam.step(&vars, &grads)?;
        if step % 5 == 0 {
            println!(
                "step {step:>2}: epo loss {:+.4}",
                out.loss.to_scalar::<f32>()?
            );
        }
    }
    let pi = probabilities(logits.as_tensor())?;
    let after = expected(&pi, &rows);
    println!("after {} steps: expected psi {after:.4}", adam.steps());
    for (s, p) in pi.iter().enumerate() {
        let shown: Vec<String> = p.iter().map(|v| format!("{v:.3}")).collect();
        println!("  scene {s} pi [{}]", shown.join(", "));
    }
    // The mass moved to high Ψ: the expected Ψ rose, and each scene's likeliest entry is its best.
    assert_eq!(adam.steps(), 20);
    assert!(after > before, "expected psi {before} -> {after}");
    for (p, v) in pi.iter().zip(&rows) {
        assert_eq!(argmax(p), argmax(v), "pi {p:?} for psi {v:?}");
    }
    Ok(())
}
