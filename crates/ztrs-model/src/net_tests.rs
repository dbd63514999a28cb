//! Tests of the network on the tiny config.

#![allow(clippy::unwrap_used)]

use super::*;
use candle_core::{DType, Device, Tensor};
use ztrs_testkit::repo_root;

fn tiny() -> (ModelConfig, Vocabulary) {
    let config =
        ModelConfig::from_toml_file(&repo_root().join("xtask/configs/model/tiny.toml")).unwrap();
    let full =
        Vocabulary::load_npy(&repo_root().join("data-fixtures/vocab/navsim_8192.npy")).unwrap();
    let rows = full.trajectories()[..config.vocab_size].to_vec();
    (config, Vocabulary::new(rows).unwrap())
}

/// A batch of `b` deterministic inputs.
fn batch(config: &ModelConfig, b: usize) -> (Tensor, Tensor) {
    let [c, h, w] = config.input_shape();
    let n = b * c * h * w;
    let image: Vec<f32> = (0..n).map(|i| ((i * 7919) % 251) as f32 / 250.0).collect();
    let image = Tensor::from_vec(image, (b, c, h, w), &Device::Cpu).unwrap();
    let status: Vec<f32> = (0..b * STATUS_DIM)
        .map(|i| {
            if i % STATUS_DIM == 1 {
                1.0
            } else {
                0.1 * (i % 5) as f32
            }
        })
        .collect();
    let status = Tensor::from_vec(status, (b, STATUS_DIM), &Device::Cpu).unwrap();
    (image, status)
}

#[test]
fn outputs_have_the_documented_shapes() {
    let (config, vocab) = tiny();
    let model = Model::new(&config, &vocab, 0, &Device::Cpu).unwrap();
    let (image, status) = batch(&config, 2);
    let out = model.forward(&image, &status).unwrap();
    assert_eq!(out.policy.dims(), [2, config.vocab_size]);
    assert_eq!(out.scores.dims(), [2, config.vocab_size, SCORE_HEADS.len()]);
    assert_eq!(out.policy.dtype(), DType::F32);
    let tokens = model.vocabulary_tokens().unwrap();
    assert_eq!(tokens.dims(), [1, config.vocab_size, config.d_model]);
    let values: Vec<f32> = out.scores.flatten_all().unwrap().to_vec1().unwrap();
    assert!(values.iter().all(|v| v.is_finite()));
}

#[test]
fn every_trainable_tensor_receives_a_gradient() {
    let (config, vocab) = tiny();
    let model = Model::new(&config, &vocab, 1, &Device::Cpu).unwrap();
    let (image, status) = batch(&config, 2);
    let out = model.forward(&image, &status).unwrap();
    let loss = (out.policy.sqr().unwrap().sum_all().unwrap()
        + out.scores.sqr().unwrap().sum_all().unwrap())
    .unwrap();
    let grads = loss.backward().unwrap();
    let mut missing = Vec::new();
    for (name, var) in model.vars() {
        let Some(g) = grads.get(var.as_tensor()) else {
            missing.push(format!("{name}: no gradient"));
            continue;
        };
        let max = crate::ops::tests::max_abs(g);
        if !(max > 0.0 && max.is_finite()) {
            missing.push(format!("{name}: gradient max |g| = {max}"));
        }
    }
    assert!(missing.is_empty(), "{missing:#?}");
    assert!(model.vars().len() > 50, "{} tensors", model.vars().len());
}

#[test]
fn a_seed_gives_the_same_model_and_another_seed_another() {
    let (config, vocab) = tiny();
    let (image, status) = batch(&config, 1);
    let run = |seed: u64| -> Vec<u32> {
        let model = Model::new(&config, &vocab, seed, &Device::Cpu).unwrap();
        let out = model.forward(&image, &status).unwrap();
        let v: Vec<f32> = out.policy.flatten_all().unwrap().to_vec1().unwrap();
        v.into_iter().map(f32::to_bits).collect()
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8));
}

#[test]
fn wrong_inputs_are_errors_naming_them() {
    let (config, vocab) = tiny();
    let model = Model::new(&config, &vocab, 0, &Device::Cpu).unwrap();
    let (image, status) = batch(&config, 2);
    let small = Tensor::zeros((2, 3, 8, 8), DType::F32, &Device::Cpu).unwrap();
    assert!(
        matches!(model.forward(&small, &status), Err(Error::Input { what, .. }) if what == "image")
    );
    let short = Tensor::zeros((2, 4), DType::F32, &Device::Cpu).unwrap();
    assert!(
        matches!(model.forward(&image, &short), Err(Error::Input { what, .. }) if what == "status")
    );
    let mut other = config.clone();
    other.vocab_size = 10;
    assert!(matches!(
        Model::new(&other, &vocab, 0, &Device::Cpu),
        Err(Error::Config { field, .. }) if field == "model.vocab_size"
    ));
}

fn outputs_bits(model: &Model, image: &Tensor, status: &Tensor) -> Vec<u32> {
    let out = model.forward(image, status).unwrap();
    let mut v: Vec<f32> = out.policy.flatten_all().unwrap().to_vec1().unwrap();
    v.extend(out.scores.flatten_all().unwrap().to_vec1::<f32>().unwrap());
    v.into_iter().map(f32::to_bits).collect()
}

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir();
    dir.join(format!("ztrs-model-{}-{name}", std::process::id()))
}

#[test]
fn a_checkpoint_round_trips_bit_for_bit_and_carries_its_config_and_vocabulary() {
    let (config, vocab) = tiny();
    let model = Model::new(&config, &vocab, 3, &Device::Cpu).unwrap();
    let path = temp("round-trip.safetensors");
    model.save(&path).unwrap();
    let (image, status) = batch(&config, 2);
    let expected = outputs_bits(&model, &image, &status);
    for weights in [Weights::Trainable, Weights::Constant] {
        let loaded = Model::load(&path, weights, &Device::Cpu).unwrap();
        assert_eq!(loaded.config(), &config);
        assert_eq!(loaded.vocabulary().content_hash(), vocab.content_hash());
        assert_eq!(loaded.weights(), weights);
        assert_eq!(
            outputs_bits(&loaded, &image, &status),
            expected,
            "{weights:?}"
        );
        // Twice: the constant model's cached vocabulary tokens give the same bytes.
        assert_eq!(
            outputs_bits(&loaded, &image, &status),
            expected,
            "{weights:?}"
        );
    }
    let constant = Model::load(&path, Weights::Constant, &Device::Cpu).unwrap();
    assert!(constant.vars().is_empty());
    assert_eq!(constant.tensors().len(), model.vars().len());
    let _ = std::fs::remove_file(&path);
}

#[test]
fn the_same_weights_and_metadata_give_the_same_file_bytes() {
    let (config, vocab) = tiny();
    let model = Model::new(&config, &vocab, 3, &Device::Cpu).unwrap();
    let extra: Vec<(String, String)> = (0..12)
        .map(|i| (format!("k{i}"), format!("value \"{i}\"\n")))
        .collect();
    let (a, b, c) = (temp("same-a.st"), temp("same-b.st"), temp("same-c.st"));
    model.save_with(&a, &extra).unwrap();
    // Another insertion order of the metadata, and a model read back from the first file.
    let reversed: Vec<_> = extra.iter().rev().cloned().collect();
    model.save_with(&b, &reversed).unwrap();
    Model::load(&a, Weights::Constant, &Device::Cpu)
        .unwrap()
        .save_with(&c, &extra)
        .unwrap();
    let bytes = std::fs::read(&a).unwrap();
    assert_eq!(bytes, std::fs::read(&b).unwrap());
    assert_eq!(bytes, std::fs::read(&c).unwrap());
    // A valid safetensors file: the header is padded to 8 bytes and holds the metadata.
    let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
    assert_eq!(n % 8, 0);
    let meta = crate::checkpoint_metadata(&a).unwrap();
    assert_eq!(meta["k3"], "value \"3\"\n");
    // Names that cannot be encoded are refused with the path.
    let t = Tensor::zeros(2, DType::F32, &Device::Cpu).unwrap();
    for names in [["x", "x"], ["__metadata__", "y"]] {
        let tensors: Vec<_> = names.iter().map(|n| (n.to_string(), t.clone())).collect();
        match crate::write_safetensors(&b, &tensors, Default::default()) {
            Err(Error::Checkpoint { path, reason }) => {
                assert_eq!(path, b);
                assert!(reason.contains(names[0]), "{reason}");
            }
            other => panic!("expected a checkpoint error, got {other:?}"),
        }
    }
    for p in [a, b, c] {
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn mismatched_truncated_and_foreign_checkpoints_are_refused() {
    let (config, vocab) = tiny();
    let model = Model::new(&config, &vocab, 3, &Device::Cpu).unwrap();
    let path = temp("refused.safetensors");
    model.save(&path).unwrap();
    let reason = |r: Result<Model>| match r {
        Err(Error::Checkpoint { reason, path: p }) => {
            assert_eq!(p, path);
            reason
        }
        other => panic!("expected a checkpoint error, got {other:?}"),
    };
    // Another width: the first tensor that differs is named with both shapes.
    let mut wider = config.clone();
    wider.head_hidden = 96;
    let r = reason(Model::load_with_config(
        &path,
        &wider,
        Weights::Constant,
        &Device::Cpu,
    ));
    assert!(
        r.contains("policy.0.") && r.contains("[64, 32]") && r.contains("[96, 32]"),
        "{r}"
    );
    // Fewer decoder layers: a tensor the config does not have.
    let mut shallow = config.clone();
    shallow.decoder_layers = 2;
    let r = reason(Model::load_with_config(
        &path,
        &shallow,
        Weights::Constant,
        &Device::Cpu,
    ));
    assert!(r.contains("decoder2") && r.contains("not part"), "{r}");
    // Truncated.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let r = reason(Model::load(&path, Weights::Constant, &Device::Cpu));
    assert!(r.contains("truncated"), "{r}");
    // Not a checkpoint at all.
    std::fs::write(&path, b"hello").unwrap();
    let _ = reason(Model::load(&path, Weights::Constant, &Device::Cpu));
    let _ = std::fs::remove_file(&path);
    assert!(matches!(
        Model::load(&path, Weights::Constant, &Device::Cpu),
        Err(Error::Io { .. })
    ));
}

#[test]
fn a_plan_is_the_best_fused_score_with_its_trajectory() {
    let (config, vocab) = tiny();
    let model = Model::new(&config, &vocab, 5, &Device::Cpu).unwrap();
    let (image, status) = batch(&config, 1);
    let plan = model.plan(&image, &status, 5).unwrap();
    assert_eq!(plan.top.len(), 5);
    assert_eq!(plan.top[0].index, plan.index);
    assert_eq!(plan.trajectory, vocab.trajectories()[plan.index]);
    assert!(plan.top.windows(2).all(|w| w[0].score >= w[1].score));
    for c in &plan.top {
        assert!(c.policy_probability > 0.0 && c.policy_probability < 1.0);
        assert!(c.probabilities.iter().all(|p| *p > 0.0 && *p < 1.0));
    }
    // The same as the selection over the raw logits.
    let out = model.forward(&image, &status).unwrap();
    let policy: Vec<f32> = out.policy.flatten_all().unwrap().to_vec1().unwrap();
    let s: Vec<Vec<f32>> = out
        .scores
        .squeeze(0)
        .unwrap()
        .t()
        .unwrap()
        .to_vec2()
        .unwrap();
    let logits = crate::select::HeadLogits {
        policy: &policy,
        nc: &s[0],
        dac: &s[1],
        ttc: &s[2],
        ep: &s[3],
        ddc: &s[4],
        lk: &s[5],
        tlc: &s[6],
    };
    assert_eq!(
        crate::select::select(&logits, 1).unwrap()[0].index,
        plan.index
    );
    let (image2, status2) = batch(&config, 2);
    assert!(matches!(
        model.plan(&image2, &status2, 1),
        Err(Error::Input { .. })
    ));
    // A batch's choices are each sample's plan.
    let (image3, status3) = batch(&config, 3);
    let chosen = Model::choose(&model.forward(&image3, &status3).unwrap()).unwrap();
    for (i, &c) in chosen.iter().enumerate() {
        let one = |t: &Tensor| t.narrow(0, i, 1).unwrap();
        assert_eq!(
            c,
            model.plan(&one(&image3), &one(&status3), 1).unwrap().index,
            "sample {i}"
        );
    }
}

#[test]
fn parameter_counts_match_the_model_and_the_reference() {
    let (config, vocab) = tiny();
    let model = Model::new(&config, &vocab, 0, &Device::Cpu).unwrap();
    let actual: usize = model.tensors().values().map(|t| t.elem_count()).sum();
    let counted: usize = config.parameter_counts().iter().map(|(_, n)| n).sum();
    assert_eq!(actual, counted);
    // ../shared/specs/ztrs-model.md 1.5: the used non-backbone weights of the reference, 8,453,385
    // (pos_embed 550,144; encoder 788,736; decoder 3,160,320; heads 2,113,544; rl 1,313,793; status
    // 2,304; 1x1 conv 262,400; positional embedding 262,144).
    let paper =
        ModelConfig::from_toml_file(&repo_root().join("xtask/configs/model/paper.toml")).unwrap();
    let counts: std::collections::BTreeMap<&str, usize> =
        paper.parameter_counts().into_iter().collect();
    assert_eq!(counts["tokenizer"], 550_144);
    assert_eq!(counts["encoder"], 788_736);
    assert_eq!(counts["decoder"], 3_160_320);
    assert_eq!(counts["scoring_heads"], 2_113_544);
    assert_eq!(counts["policy_head"], 1_313_793);
    assert_eq!(counts["status"], 2_304);
    assert_eq!(counts["image_tokens"], 262_400 + 262_144);
    let non_backbone: usize = counts
        .iter()
        .filter(|(k, _)| **k != "backbone")
        .map(|(_, n)| n)
        .sum();
    assert_eq!(non_backbone, 8_453_385);
    // The cpu config: built and run at batch 1 (shapes).
    let cpu =
        ModelConfig::from_toml_file(&repo_root().join("xtask/configs/model/cpu.toml")).unwrap();
    let full =
        Vocabulary::load_npy(&repo_root().join("data-fixtures/vocab/navsim_8192.npy")).unwrap();
    let cpu_vocab = Vocabulary::new(full.trajectories()[..cpu.vocab_size].to_vec()).unwrap();
    let model = Model::new(&cpu, &cpu_vocab, 0, &Device::Cpu).unwrap();
    let (image, status) = batch(&cpu, 1);
    let out = model.forward(&image, &status).unwrap();
    assert_eq!(out.policy.dims(), [1, cpu.vocab_size]);
    assert_eq!(out.scores.dims(), [1, cpu.vocab_size, 8]);
}

#[test]
fn gradients_match_finite_differences() {
    let (config, vocab) = tiny();
    let model = Model::new(&config, &vocab, 11, &Device::Cpu).unwrap();
    let (image, status) = batch(&config, 2);
    // A smooth scalar of every output: sum of tanh, so no unit saturates the check.
    let loss = |m: &Model| -> Tensor {
        let out = m.forward(&image, &status).unwrap();
        (out.policy.tanh().unwrap().sum_all().unwrap()
            + out.scores.tanh().unwrap().sum_all().unwrap())
        .unwrap()
    };
    let grads = loss(&model).backward().unwrap();
    for name in [
        "policy.2.bias",
        "scores.out.weight",
        "decoder1.ln2.weight",
        "encoder0.attention.q.weight",
        "tokenizer.up.weight",
        "backbone.position.weight",
    ] {
        let var = &model.vars()[name];
        let analytic: Vec<f32> = grads
            .get(var.as_tensor())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1()
            .unwrap();
        let original = var.as_tensor().copy().unwrap();
        let values: Vec<f32> = original.flatten_all().unwrap().to_vec1().unwrap();
        // The element with the largest gradient, perturbed both ways in f64-sized steps of f32.
        let (i, g) = analytic
            .iter()
            .copied()
            .enumerate()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .unwrap();
        let eps = 1e-2f32;
        let at = |delta: f32| -> f64 {
            let mut v = values.clone();
            v[i] += delta;
            var.set(&Tensor::from_vec(v, original.dims(), &Device::Cpu).unwrap())
                .unwrap();
            f64::from(loss(&model).to_scalar::<f32>().unwrap())
        };
        let numeric = (at(eps) - at(-eps)) / (2.0 * f64::from(eps));
        var.set(&original).unwrap();
        let g = f64::from(g);
        assert!(
            (numeric - g).abs() <= 0.05 * g.abs().max(1e-2),
            "{name}[{i}]: analytic {g}, numeric {numeric}"
        );
    }
}

#[test]
fn a_model_scores_another_vocabulary_with_the_same_weights() {
    let (config, vocab) = tiny();
    let model = Model::new(&config, &vocab, 2, &Device::Cpu).unwrap();
    let (image, status) = batch(&config, 1);
    let full =
        Vocabulary::load_npy(&repo_root().join("data-fixtures/vocab/navsim_8192.npy")).unwrap();
    // Three times as many entries, the weights unchanged; the same vocabulary gives the same logits.
    let larger = Vocabulary::new(full.trajectories()[..3 * config.vocab_size].to_vec()).unwrap();
    let swapped = model.with_vocabulary(&larger).unwrap();
    assert_eq!(swapped.config().vocab_size, larger.len());
    assert_eq!(swapped.vocabulary().content_hash(), larger.content_hash());
    let out = swapped.forward(&image, &status).unwrap();
    assert_eq!(out.policy.dims(), [1, larger.len()]);
    let same = model.with_vocabulary(&vocab).unwrap();
    let policy = |m: &Model| -> Vec<f32> {
        let out = m.forward(&image, &status).unwrap();
        out.policy.flatten_all().unwrap().to_vec1().unwrap()
    };
    let (a, b) = (policy(&model), policy(&same));
    assert_eq!(a, b);
    let plan = swapped.plan(&image, &status, 1).unwrap();
    assert!(plan.index < larger.len());
}

fn tiny_scene() -> (ModelConfig, Vocabulary) {
    let config =
        ModelConfig::from_toml_file(&repo_root().join("xtask/configs/model/tiny-scene.toml"))
            .unwrap();
    let (_, vocab) = tiny();
    (config, vocab)
}

/// Scene rows for `b` samples, sample i with `real[i]` real tokens of deterministic values and padding
/// rows holding `padding` in every feature (their flag 0).
fn scene_batch(config: &ModelConfig, real: &[usize], padding: f32) -> (Tensor, Tensor) {
    let [_, tokens, width] = config.input_shape();
    let mut rows = Vec::new();
    for (i, &r) in real.iter().enumerate() {
        for t in 0..tokens {
            for k in 0..width {
                rows.push(match (t < r, k + 1 == width) {
                    (true, true) => 1.0,
                    (true, false) => ((i * 31 + t * 7 + k * 13) % 17) as f32 / 8.0 - 1.0,
                    (false, true) => 0.0,
                    (false, false) => padding,
                });
            }
        }
    }
    let b = real.len();
    let image = Tensor::from_vec(rows, (b, 1, tokens, width), &Device::Cpu).unwrap();
    let (_, status) = batch(config, b);
    (image, status)
}

#[test]
fn the_scene_input_runs_and_every_weight_learns() {
    let (config, vocab) = tiny_scene();
    let model = Model::new(&config, &vocab, 1, &Device::Cpu).unwrap();
    let [_, tokens, _] = config.input_shape();
    let (image, status) = scene_batch(&config, &[3, tokens], 0.0);
    let out = model.forward(&image, &status).unwrap();
    assert_eq!(out.policy.dims(), [2, config.vocab_size]);
    assert_eq!(out.scores.dims(), [2, config.vocab_size, 8]);
    let loss = (out.policy.sqr().unwrap().sum_all().unwrap()
        + out.scores.sqr().unwrap().sum_all().unwrap())
    .unwrap();
    let grads = loss.backward().unwrap();
    let dead: Vec<&String> = model
        .vars()
        .iter()
        .filter(|(_, v)| {
            grads.get(v.as_tensor()).is_none_or(|g| {
                let m = crate::ops::tests::max_abs(g);
                !(m > 0.0 && m.is_finite())
            })
        })
        .map(|(k, _)| k)
        .collect();
    assert!(dead.is_empty(), "{dead:?}");
    assert!(model.vars().keys().any(|k| k.starts_with("scene.encoder0")));
    assert!(!model.vars().keys().any(|k| k.starts_with("backbone")));
    let counts: usize = config.parameter_counts().iter().map(|(_, n)| n).sum();
    let held: usize = model.vars().values().map(|v| v.elem_count()).sum();
    assert_eq!(counts, held);
}

#[test]
fn padding_tokens_change_no_output() {
    let (config, vocab) = tiny_scene();
    let model = Model::new(&config, &vocab, 2, &Device::Cpu).unwrap();
    let real = [1, 5];
    let (zeros, status) = scene_batch(&config, &real, 0.0);
    let (noise, _) = scene_batch(&config, &real, 7.5);
    assert_eq!(
        outputs_bits(&model, &zeros, &status),
        outputs_bits(&model, &noise, &status)
    );
    // And the gradients of the weights are the same too.
    let grads = |image: &Tensor| {
        let out = model.forward(image, &status).unwrap();
        let g = out.scores.sum_all().unwrap().backward().unwrap();
        let w = &model.vars()["scene.encoder0.attention.q.weight"];
        g.get(w.as_tensor())
            .unwrap()
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()
    };
    assert_eq!(grads(&zeros), grads(&noise));
    // A real token moved behind the padding is refused.
    let [_, tokens, width] = config.input_shape();
    let mut rows: Vec<f32> = zeros.flatten_all().unwrap().to_vec1().unwrap();
    rows[(tokens - 1) * width + width - 1] = 1.0;
    let bad = Tensor::from_vec(rows, zeros.dims(), &Device::Cpu).unwrap();
    assert!(matches!(
        model.forward(&bad, &status),
        Err(Error::Input { what, .. }) if what == "scene tokens"
    ));
}

#[test]
fn a_scene_checkpoint_round_trips_with_its_token_settings() {
    let (config, vocab) = tiny_scene();
    let model = Model::new(&config, &vocab, 4, &Device::Cpu).unwrap();
    let path = temp("scene-round-trip.safetensors");
    model.save(&path).unwrap();
    let (image, status) = scene_batch(&config, &[4, 2], 0.0);
    let expected = outputs_bits(&model, &image, &status);
    let loaded = Model::load(&path, Weights::Constant, &Device::Cpu).unwrap();
    assert_eq!(loaded.config(), &config);
    assert_eq!(loaded.config().scene, config.scene);
    assert_eq!(loaded.config().status, config.status);
    assert_eq!(outputs_bits(&loaded, &image, &status), expected);
    let _ = std::fs::remove_file(&path);
}

#[test]
fn the_status_enters_before_the_decoder_when_the_config_says_so() {
    // With the status before the decoder, a status change moves the policy logits of the entries
    // differently (the decoder's nonlinearity sees it); added after it, the policy head's first layer
    // is the only place it mixes, so with the reference config the logits stay distinct too: this test
    // checks that the two settings give different networks from the same weights.
    let (mut config, vocab) = tiny_scene();
    let model = Model::new(&config, &vocab, 5, &Device::Cpu).unwrap();
    let (image, status) = scene_batch(&config, &[3], 0.0);
    let before = outputs_bits(&model, &image, &status);
    if let Some(s) = &mut config.status {
        s.enters = crate::StatusEntry::AfterDecoder;
    }
    let loaded = Model::from_tensors(
        &config,
        &vocab,
        model
            .tensors()
            .iter()
            .map(|(k, t)| (k.clone(), t.clone()))
            .collect(),
        Weights::Constant,
        &Device::Cpu,
    )
    .unwrap();
    assert_ne!(outputs_bits(&loaded, &image, &status), before);
}
