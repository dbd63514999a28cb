//! The methods on toy problems where the answer is known, the closed-form EPO gradient, Ψ with a
//! hand-made EC pair, sampling determinism and the settings' checks.

#![allow(clippy::unwrap_used)]

use crate::{Method, PolicyTargets, SplitMix64, ec_violations, policy_loss, psi, validate_method};
use candle_core::{Device, Tensor, Var};
use candle_nn::Optimizer;
use ztrs_epdms::NUM_STATES;
use ztrs_epdms::comfort::ComfortSeries;

const ALL: [&str; 5] = ["epo", "reinforce", "grpo", "il", "il-argmax"];

fn method(name: &str) -> Method {
    toml::from_str(&format!("name = \"{name}\"")).unwrap()
}

/// B samples over N entries: Ψ a fixed pseudo-random value in [0, 0.6) per entry, and 1.0 at one best
/// entry per sample.
fn toy(b: usize, n: usize) -> (Tensor, Vec<usize>) {
    let mut rng = SplitMix64::new(7);
    let best: Vec<usize> = (0..b).map(|i| (3 * i + 5) % n).collect();
    let mut v = Vec::new();
    for &k in &best {
        for a in 0..n {
            v.push(if a == k {
                1.0
            } else {
                0.6 * rng.next_f64() as f32
            });
        }
    }
    (Tensor::from_vec(v, (b, n), &Device::Cpu).unwrap(), best)
}

/// Every sample has a human entry.
fn some(best: &[usize]) -> Vec<Option<usize>> {
    best.iter().map(|&i| Some(i)).collect()
}

fn probabilities(logits: &Var) -> Vec<Vec<f32>> {
    candle_nn::ops::softmax(logits.as_tensor(), 1)
        .unwrap()
        .to_vec2()
        .unwrap()
}

/// E_π[Ψ], the objective every method climbs.
fn expected_psi(logits: &Var, psi: &Tensor) -> f64 {
    let p = probabilities(logits);
    let psi: Vec<Vec<f32>> = psi.to_vec2().unwrap();
    let per: Vec<f64> = p
        .iter()
        .zip(&psi)
        .map(|(p, s)| p.iter().zip(s).map(|(a, b)| f64::from(a * b)).sum())
        .collect();
    per.iter().sum::<f64>() / per.len() as f64
}

#[test]
fn the_epo_gradient_is_the_closed_form() {
    let (psi_t, _) = toy(3, 9);
    let logits = Var::from_tensor(
        &Tensor::from_vec(
            (0..27)
                .map(|i| ((i * 37) % 11) as f32 * 0.1 - 0.5)
                .collect::<Vec<_>>(),
            (3, 9),
            &Device::Cpu,
        )
        .unwrap(),
    )
    .unwrap();
    let targets = PolicyTargets {
        psi: &psi_t,
        human: None,
        reference: None,
    };
    let out = policy_loss(
        &method("epo"),
        logits.as_tensor(),
        &targets,
        &mut SplitMix64::new(0),
    )
    .unwrap();
    let grad: Vec<Vec<f32>> = out
        .loss
        .backward()
        .unwrap()
        .get(&logits)
        .unwrap()
        .to_vec2()
        .unwrap();
    let a: Vec<Vec<f32>> = ztrs_model::loss::advantage(&psi_t)
        .unwrap()
        .to_vec2()
        .unwrap();
    for (b, p) in probabilities(&logits).iter().enumerate() {
        let pa: f32 = p.iter().zip(&a[b]).map(|(x, y)| x * y).sum();
        for j in 0..9 {
            let expected = -(1.0 / 3.0) * p[j] * (a[b][j] - pa);
            assert!(
                (grad[b][j] - expected).abs() < 1e-6,
                "({b}, {j}): {} vs {expected}",
                grad[b][j]
            );
        }
    }
}

#[test]
fn every_method_learns_the_best_entry_of_a_toy_problem() {
    let (b, n) = (4, 12);
    let (psi_t, best) = toy(b, n);
    let human = some(&best);
    for name in ALL {
        let logits = Var::from_tensor(
            &Tensor::zeros((b, n), candle_core::DType::F32, &Device::Cpu).unwrap(),
        )
        .unwrap();
        let mut adam = candle_nn::AdamW::new(
            vec![logits.clone()],
            candle_nn::ParamsAdamW {
                lr: 0.05,
                weight_decay: 0.0,
                ..Default::default()
            },
        )
        .unwrap();
        let targets = PolicyTargets {
            psi: &psi_t,
            human: Some(&human),
            reference: None,
        };
        let mut rng = SplitMix64::new(11);
        let m = method(name);
        let start = expected_psi(&logits, &psi_t);
        let first = policy_loss(&m, logits.as_tensor(), &targets, &mut rng.clone()).unwrap();
        let first = first.loss.to_scalar::<f32>().unwrap();
        for _ in 0..300 {
            let out = policy_loss(&m, logits.as_tensor(), &targets, &mut rng).unwrap();
            adam.backward_step(&out.loss).unwrap();
        }
        let end = expected_psi(&logits, &psi_t);
        assert!(end > start + 0.2, "{name}: E[Ψ] {start:.3} -> {end:.3}");
        let p = probabilities(&logits);
        for (s, &k) in best.iter().enumerate() {
            let chosen = (0..n).fold(0, |m, a| if p[s][a] > p[s][m] { a } else { m });
            assert_eq!(
                chosen, k,
                "{name}: sample {s} prefers {chosen}, not the best {k}"
            );
        }
        // The exhaustive and supervised losses are deterministic: they must have fallen.
        if matches!(name, "epo" | "il" | "il-argmax") {
            let last = policy_loss(&m, logits.as_tensor(), &targets, &mut rng).unwrap();
            let last = last.loss.to_scalar::<f32>().unwrap();
            assert!(last < first, "{name}: loss {first} -> {last}");
        }
    }
}

#[test]
fn sampling_is_seeded() {
    let (psi_t, best) = toy(3, 20);
    let human = some(&best);
    let logits = Tensor::zeros((3, 20), candle_core::DType::F32, &Device::Cpu).unwrap();
    let targets = PolicyTargets {
        psi: &psi_t,
        human: Some(&human),
        reference: None,
    };
    let draw = |seed| {
        policy_loss(
            &method("grpo"),
            &logits,
            &targets,
            &mut SplitMix64::new(seed),
        )
        .unwrap()
        .actions
    };
    assert_eq!(draw(5), draw(5));
    assert_ne!(draw(5), draw(6));
    assert_eq!(draw(5)[0].len(), 8);
}

fn series(acceleration: f64) -> ComfortSeries {
    ComfortSeries {
        acceleration: [acceleration; NUM_STATES],
        jerk: [0.0; NUM_STATES],
        yaw_rate: [0.0; NUM_STATES],
        yaw_accel: [0.0; NUM_STATES],
    }
}

#[test]
fn the_ec_penalty_falls_on_the_entries_that_break_comfort() {
    // a_{t−1} accelerated at 1 m/s²: an entry at 1.5 stays within 0.7 RMS, one at 2.0 does not.
    let previous = series(1.0);
    let violations = ec_violations(&previous, &[series(1.0), series(1.5), series(2.0)]);
    assert_eq!(violations, [false, false, true]);
    let p = psi(&[0.9, 0.8, 0.95], &violations, 0.2).unwrap();
    assert!((p[2] - 0.75).abs() < 1e-6 && p[0] == 0.9 && p[1] == 0.8);
    // λ = 0: Ψ is the table's reward.
    assert_eq!(
        psi(&[0.9, 0.8, 0.95], &violations, 0.0).unwrap(),
        [0.9, 0.8, 0.95]
    );
    assert!(psi(&[0.9], &violations, 0.2).is_err());
    assert!(psi(&[0.9, f32::NAN, 0.1], &violations, 0.2).is_err());
    assert!(psi(&[0.9, 0.8, 0.95], &violations, -1.0).is_err());
}

#[test]
fn settings_are_read_and_checked() {
    let grpo: Method = toml::from_str("name = \"grpo\"\nsamples = 16").unwrap();
    assert_eq!(
        grpo,
        Method::Grpo {
            samples: 16,
            clip: 0.2,
            kl: 0.0
        }
    );
    assert_eq!(method("epo"), Method::Epo { lambda: 0.2 });
    assert_eq!(method("epo").lambda(), 0.2);
    assert_eq!(method("il").lambda(), 0.0);
    for (text, what) in [
        ("name = \"epo\"\nlamda = 0.1", "lamda"),
        ("name = \"ppo\"", "ppo"),
    ] {
        let e = toml::from_str::<Method>(text).unwrap_err().to_string();
        assert!(e.contains(what), "{e}");
    }
    let e = validate_method(&Method::Grpo {
        samples: 64,
        clip: 0.2,
        kl: 0.0,
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("grpo.samples"), "{e}");
    let e = validate_method(&Method::Epo { lambda: -0.1 })
        .unwrap_err()
        .to_string();
    assert!(e.contains("epo.lambda"), "{e}");
}

#[test]
fn bad_targets_are_errors_naming_them() {
    let (psi_t, best) = toy(2, 6);
    let human = some(&best);
    let logits = Tensor::zeros((2, 6), candle_core::DType::F32, &Device::Cpu).unwrap();
    let mut rng = SplitMix64::new(0);
    let no_human = PolicyTargets {
        psi: &psi_t,
        human: None,
        reference: None,
    };
    let e = policy_loss(&method("il"), &logits, &no_human, &mut rng)
        .unwrap_err()
        .to_string();
    assert!(e.contains("human"), "{e}");
    let far = [Some(0), Some(6)];
    let outside = PolicyTargets {
        psi: &psi_t,
        human: Some(&far),
        reference: None,
    };
    let e = policy_loss(&method("il"), &logits, &outside, &mut rng)
        .unwrap_err()
        .to_string();
    assert!(e.contains("outside"), "{e}");
    let other = Tensor::zeros((2, 5), candle_core::DType::F32, &Device::Cpu).unwrap();
    let wrong = PolicyTargets {
        psi: &other,
        human: Some(&human),
        reference: None,
    };
    let e = policy_loss(&method("epo"), &logits, &wrong, &mut rng)
        .unwrap_err()
        .to_string();
    assert!(e.contains("psi"), "{e}");
}

fn tiny_model(seed: u64) -> ztrs_model::Model {
    let root = ztrs_testkit::repo_root();
    let config =
        ztrs_model::ModelConfig::from_toml_file(&root.join("xtask/configs/model/tiny.toml"))
            .unwrap();
    let full =
        ztrs_vocab::Vocabulary::load_npy(&ztrs_testkit::fixture("vocab/navsim_8192.npy")).unwrap();
    let vocab =
        ztrs_vocab::Vocabulary::new(full.trajectories()[..config.vocab_size].to_vec()).unwrap();
    ztrs_model::Model::new(&config, &vocab, seed, &Device::Cpu).unwrap()
}

/// A batch of 2 for the tiny model: deterministic images and statuses, Ψ with one best entry per sample,
/// sub-scores that say the best entry is the only safe one.
fn tiny_batch(
    model: &ztrs_model::Model,
) -> (Tensor, Tensor, ztrs_model::loss::Targets, Vec<usize>) {
    let [c, h, w] = model.config().input_shape();
    let (b, n) = (2, model.config().vocab_size);
    let pixels: Vec<f32> = (0..b * c * h * w)
        .map(|i| ((i * 7919) % 251) as f32 / 250.0)
        .collect();
    let image = Tensor::from_vec(pixels, (b, c, h, w), &Device::Cpu).unwrap();
    let status = Tensor::from_vec(
        vec![
            0.0, 1.0, 0.0, 0.0, 5.0, 0.0, 0.2, 0.0, 1.0, 0.0, 0.0, 0.0, 8.0, 0.1, -0.3, 0.0f32,
        ],
        (b, 8),
        &Device::Cpu,
    )
    .unwrap();
    let (psi_t, best) = toy(b, n);
    let mut sub = vec![0.0f32; b * n * 8];
    for (s, &k) in best.iter().enumerate() {
        for h in 0..8 {
            sub[(s * n + k) * 8 + h] = 1.0;
        }
    }
    let targets = ztrs_model::loss::Targets {
        sub_scores: Tensor::from_vec(sub, (b, n, 8), &Device::Cpu).unwrap(),
        psi: psi_t,
    };
    (image, status, targets, best)
}

#[test]
fn for_epo_the_objective_is_the_models_ztrs_loss() {
    let model = tiny_model(3);
    let (image, status, targets, _) = tiny_batch(&model);
    let out = model.forward(&image, &status).unwrap();
    let ours = crate::objective(
        &method("epo"),
        &out,
        &targets,
        None,
        None,
        &mut SplitMix64::new(0),
    )
    .unwrap();
    let theirs = ztrs_model::loss::ztrs_loss(&out, &targets).unwrap();
    assert_eq!(
        ours.total.to_scalar::<f32>().unwrap().to_bits(),
        theirs.total.to_scalar::<f32>().unwrap().to_bits()
    );
}

/// `steps` Adam steps of `name` on the tiny model from seed 0; the objective before and after, and the
/// final weights' bits.
fn train_tiny(name: &str, steps: usize) -> (f32, f32, Vec<u32>) {
    let model = tiny_model(0);
    let (image, status, targets, best) = tiny_batch(&model);
    let human = some(&best);
    let mut adam = candle_nn::AdamW::new(
        model.vars().values().cloned().collect(),
        candle_nn::ParamsAdamW {
            lr: 1e-3,
            weight_decay: 0.0,
            ..Default::default()
        },
    )
    .unwrap();
    let m = method(name);
    let mut rng = SplitMix64::new(1);
    let eval = |rng: &mut SplitMix64| {
        let out = model.forward(&image, &status).unwrap();
        crate::objective(&m, &out, &targets, Some(&human), None, rng)
            .unwrap()
            .total
            .to_scalar::<f32>()
            .unwrap()
    };
    let first = eval(&mut rng.clone());
    for _ in 0..steps {
        let out = model.forward(&image, &status).unwrap();
        let obj = crate::objective(&m, &out, &targets, Some(&human), None, &mut rng).unwrap();
        adam.backward_step(&obj.total).unwrap();
    }
    let last = eval(&mut rng.clone());
    let bits = model
        .vars()
        .values()
        .flat_map(|v| {
            v.as_tensor()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap()
        })
        .map(f32::to_bits)
        .collect();
    (first, last, bits)
}

#[test]
fn every_method_trains_the_tiny_model_and_a_seed_repeats_it_bit_for_bit() {
    for name in ALL {
        let (first, last, bits) = train_tiny(name, 6);
        assert!(last < first, "{name}: objective {first} -> {last}");
        assert!(first.is_finite() && last.is_finite(), "{name}");
        if name == "grpo" {
            assert_eq!(bits, train_tiny(name, 6).2, "{name}: a second run differs");
        }
    }
}

#[test]
fn adam_takes_the_steps_of_candles_adamw_and_its_state_round_trips() {
    let init = Tensor::from_vec(
        (0..24).map(|i| (i as f32 * 0.37).sin()).collect::<Vec<_>>(),
        (4, 6),
        &Device::Cpu,
    )
    .unwrap();
    let ours = Var::from_tensor(&init).unwrap();
    let theirs = Var::from_tensor(&init).unwrap();
    let vars = std::collections::BTreeMap::from([("w".to_string(), ours.clone())]);
    let config = crate::AdamConfig {
        lr: 1e-2,
        ..Default::default()
    };
    let mut adam = crate::Adam::new(&config, &vars).unwrap();
    let mut reference = candle_nn::AdamW::new(
        vec![theirs.clone()],
        candle_nn::ParamsAdamW {
            lr: 1e-2,
            weight_decay: 0.0,
            ..Default::default()
        },
    )
    .unwrap();
    let loss = |v: &Var| {
        v.as_tensor()
            .sqr()
            .unwrap()
            .sum_all()
            .unwrap()
            .sin()
            .unwrap()
    };
    for _ in 0..5 {
        adam.step(&vars, &loss(&ours).backward().unwrap()).unwrap();
        reference.backward_step(&loss(&theirs)).unwrap();
    }
    let a: Vec<f32> = ours.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
    let b: Vec<f32> = theirs.as_tensor().flatten_all().unwrap().to_vec1().unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-6, "{x} vs {y}");
    }
    // Saved and restored, the optimiser continues exactly as the original.
    let (state, steps) = adam.state();
    let state: std::collections::BTreeMap<String, Tensor> = state.into_iter().collect();
    let copy = Var::from_tensor(ours.as_tensor()).unwrap();
    let copies = std::collections::BTreeMap::from([("w".to_string(), copy.clone())]);
    let mut restored = crate::Adam::from_state(&config, &copies, &state, steps).unwrap();
    adam.step(&vars, &loss(&ours).backward().unwrap()).unwrap();
    restored
        .step(&copies, &loss(&copy).backward().unwrap())
        .unwrap();
    let bits = |v: &Var| -> Vec<u32> {
        v.as_tensor()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()
            .into_iter()
            .map(f32::to_bits)
            .collect()
    };
    assert_eq!(bits(&ours), bits(&copy));
    assert!(crate::Adam::from_state(&config, &copies, &Default::default(), steps).is_err());
}

#[test]
fn each_epoch_visits_every_training_scene_once_in_a_seeded_order() {
    let train: Vec<usize> = (10..27).collect();
    let batches: Vec<Vec<(usize, usize)>> = (1..=9)
        .map(|step| crate::data::step_batch(&train, 5, step, 4))
        .collect();
    let stream: Vec<(usize, usize)> = batches.concat();
    for epoch in 0..2 {
        let mut seen: Vec<usize> = stream
            .iter()
            .filter(|(_, e)| *e == epoch)
            .map(|(i, _)| *i)
            .collect();
        assert_eq!(seen.len(), train.len());
        seen.sort_unstable();
        assert_eq!(seen, train);
    }
    assert_ne!(
        crate::data::epoch_order(&train, 5, 0),
        crate::data::epoch_order(&train, 5, 1)
    );
    assert_ne!(
        crate::data::epoch_order(&train, 5, 0),
        crate::data::epoch_order(&train, 6, 0)
    );
    assert_eq!(crate::data::step_batch(&train, 5, 7, 4), batches[6]);
}

#[test]
fn training_configs_are_checked_naming_the_field() {
    let base =
        std::fs::read_to_string(ztrs_testkit::repo_root().join("xtask/configs/train/tiny.toml"))
            .unwrap();
    let path = std::path::Path::new("tiny.toml");
    let config = crate::TrainConfig::from_toml_str(&base, path).unwrap();
    assert_eq!(config.method.name(), "epo");
    assert_eq!(config.total_steps(100), 60);
    for (from, to, field) in [
        ("steps = 60", "steps = 60\nepochs = 2", "schedule"),
        (
            "checkpoint_every = 30",
            "checkpoint_every = 32",
            "schedule.checkpoint_every",
        ),
        ("fraction = 0.2", "fraction = 1.5", "validation.fraction"),
        ("lr = 2e-4", "lr = -1.0", "optimizer.lr"),
        ("lambda = 0.2", "lambda = -1.0", "method.epo.lambda"),
        ("batch_size = 8", "batch_size = 8\nbatch = 3", "toml"),
    ] {
        let text = base.replace(from, to);
        assert_ne!(text, base, "{from}");
        let e = crate::TrainConfig::from_toml_str(&text, path)
            .unwrap_err()
            .to_string();
        assert!(e.contains("tiny.toml") && e.contains(field), "{field}: {e}");
    }
    let epochs = base.replace("steps = 60", "epochs = 2");
    let config = crate::TrainConfig::from_toml_str(&epochs, path).unwrap();
    assert_eq!(config.total_steps(100), 25);
}

#[test]
fn il_leaves_out_the_samples_without_a_human_future() {
    let (psi_t, best) = toy(3, 8);
    let logits = Tensor::from_vec(
        (0..24).map(|i| (i as f32 * 0.7).cos()).collect::<Vec<_>>(),
        (3, 8),
        &Device::Cpu,
    )
    .unwrap();
    let mut rng = SplitMix64::new(0);
    let loss = |human: &[Option<usize>], rng: &mut SplitMix64| {
        let targets = PolicyTargets {
            psi: &psi_t,
            human: Some(human),
            reference: None,
        };
        policy_loss(&method("il"), &logits, &targets, rng)
            .unwrap()
            .loss
            .to_scalar::<f32>()
            .unwrap()
    };
    // Sample 1 without a future: the mean over samples 0 and 2 only.
    let partial = loss(&[Some(best[0]), None, Some(best[2])], &mut rng);
    let logp = candle_nn::ops::log_softmax(&logits, 1)
        .unwrap()
        .to_vec2::<f32>()
        .unwrap();
    let expected = -(logp[0][best[0]] + logp[2][best[2]]) / 2.0;
    assert!((partial - expected).abs() < 1e-6, "{partial} vs {expected}");
    assert_eq!(loss(&[None, None, None], &mut rng), 0.0);
}

#[test]
fn grpos_kl_penalty_is_zero_at_the_reference_and_positive_away_from_it() {
    let (psi_t, _) = toy(3, 10);
    let logits = Tensor::from_vec(
        (0..30).map(|i| (i as f32 * 0.3).sin()).collect::<Vec<_>>(),
        (3, 10),
        &Device::Cpu,
    )
    .unwrap();
    let other = (logits.clone() * 3.0).unwrap();
    let with_kl: Method = toml::from_str("name = \"grpo\"\nkl = 0.5").unwrap();
    assert!(with_kl.needs_reference() && !method("grpo").needs_reference());
    let loss = |m: &Method, reference: Option<&Tensor>| {
        let targets = PolicyTargets {
            psi: &psi_t,
            human: None,
            reference,
        };
        policy_loss(m, &logits, &targets, &mut SplitMix64::new(4))
            .map(|l| l.loss.to_scalar::<f32>().unwrap())
    };
    let plain = loss(&method("grpo"), None).unwrap();
    assert!((loss(&with_kl, Some(&logits)).unwrap() - plain).abs() < 1e-7);
    assert!(loss(&with_kl, Some(&other)).unwrap() > plain + 1e-4);
    let e = loss(&with_kl, None).unwrap_err().to_string();
    assert!(e.contains("reference"), "{e}");
    let bad: Method = toml::from_str("name = \"grpo\"\nkl = -1.0").unwrap();
    assert!(
        validate_method(&bad)
            .unwrap_err()
            .to_string()
            .contains("grpo.kl")
    );
}

#[test]
fn every_checked_in_training_config_reads() {
    let dir = ztrs_testkit::repo_root().join("xtask/configs/train");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            crate::TrainConfig::from_toml_file(&path).unwrap();
            n += 1;
        }
    }
    assert!(n >= 3, "{n} configs");
}

#[test]
fn a_variant_config_takes_its_base_and_replaces_what_it_names() {
    let dir = std::env::temp_dir().join(format!("ztrs-epo-base-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base =
        std::fs::read_to_string(ztrs_testkit::repo_root().join("xtask/configs/train/tiny.toml"))
            .unwrap();
    std::fs::write(dir.join("base.toml"), &base).unwrap();
    let base_config = crate::TrainConfig::from_toml_str(&base, &dir.join("base.toml")).unwrap();
    let variant = dir.join("variant.toml");
    let text = "base = \"base.toml\"\n[method]\nname = \"il\"\n[schedule]\nseed = 7\n[data]\ninformative_only = true\n";
    let config = crate::TrainConfig::from_toml_str(text, &variant).unwrap();
    // [method] replaced whole (no lambda left over), [schedule] and [data] key by key.
    assert_eq!(config.method, method("il"));
    assert_eq!(config.schedule.seed, 7);
    assert_eq!(config.schedule.steps, base_config.schedule.steps);
    assert!(config.data.informative_only);
    assert_eq!(config.data.dataset, base_config.data.dataset);
    assert_eq!(config.validation, base_config.validation);
    // Chains resolve relative to each file; a cycle, a missing base and a bad key are named.
    std::fs::write(&variant, text).unwrap();
    let second = "base = \"variant.toml\"\n[schedule]\nbatch_size = 3\n";
    let chained = crate::TrainConfig::from_toml_str(second, &dir.join("second.toml")).unwrap();
    assert_eq!((chained.schedule.seed, chained.schedule.batch_size), (7, 3));
    std::fs::write(dir.join("loop.toml"), "base = \"loop.toml\"\n").unwrap();
    let e = crate::TrainConfig::from_toml_file(&dir.join("loop.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("base") && e.contains("deep"), "{e}");
    let e = crate::TrainConfig::from_toml_str("base = \"nowhere.toml\"\n", &variant)
        .unwrap_err()
        .to_string();
    assert!(e.contains("nowhere.toml"), "{e}");
    let e =
        crate::TrainConfig::from_toml_str("base = \"base.toml\"\n[schedule]\nsede = 1\n", &variant)
            .unwrap_err()
            .to_string();
    assert!(e.contains("variant.toml") && e.contains("sede"), "{e}");
    let e = crate::TrainConfig::from_toml_str("base = 3\n", &variant)
        .unwrap_err()
        .to_string();
    assert!(e.contains("variant.toml: base"), "{e}");
}

#[test]
fn status_dropout_zeroes_the_kinematics_of_a_seeded_share_of_samples() {
    let status: Vec<f32> = (0..64 * 8).map(|i| 1.0 + i as f32).collect();
    let samples: Vec<usize> = (100..164).collect();
    let dropped = |p: f64, seed: u64, step: usize| {
        let mut s = status.clone();
        crate::config::Augment { status_dropout: p }.drop_status(seed, step, &samples, &mut s);
        s
    };
    assert_eq!(dropped(0.0, 0, 3), status);
    let all = dropped(1.0, 0, 3);
    for (row, original) in all.chunks(8).zip(status.chunks(8)) {
        assert_eq!(row[..4], original[..4], "the command stays");
        assert_eq!(row[4..], [0.0; 4]);
    }
    let half = dropped(0.5, 0, 3);
    let zeroed = half.chunks(8).filter(|r| r[4..] == [0.0; 4]).count();
    assert!((16..=48).contains(&zeroed), "{zeroed} of 64");
    assert_eq!(dropped(0.5, 0, 3), half, "the same draw on a resumed run");
    assert_ne!(dropped(0.5, 0, 4), half, "another step, another draw");
    // Out of [0, 1]: refused, naming the field.
    let path = ztrs_testkit::repo_root().join("xtask/configs/train/tiny.toml");
    let mut config = crate::TrainConfig::from_toml_file(&path).unwrap();
    config.augment = Some(crate::config::Augment {
        status_dropout: 1.5,
    });
    let e = config.validate(&path).unwrap_err().to_string();
    assert!(e.contains("augment.status_dropout"), "{e}");
}
