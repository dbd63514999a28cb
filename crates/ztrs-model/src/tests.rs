//! Tests of the configuration, the tokenizer features and the selection.

#![allow(clippy::unwrap_used)]

use super::*;
use crate::select::{HeadLogits, fused_scores, log_sigmoid, select};
use crate::tokenizer::{FEATURES, trajectory_features, vocabulary_features};
use std::path::Path;
use ztrs_testkit::repo_root;
use ztrs_vocab::Vocabulary;

#[test]
fn the_three_configs_load_and_survive_toml() {
    for name in ["paper", "cpu", "tiny"] {
        let path = repo_root().join(format!("xtask/configs/model/{name}.toml"));
        let config = ModelConfig::from_toml_file(&path).unwrap();
        let text = config.to_toml_string().unwrap();
        assert_eq!(
            ModelConfig::from_toml_str(&text, &path).unwrap(),
            config,
            "{name}"
        );
    }
    let paper =
        ModelConfig::from_toml_file(&repo_root().join("xtask/configs/model/paper.toml")).unwrap();
    assert_eq!(
        (paper.d_model, paper.ffn_dim, paper.head_hidden),
        (256, 1024, 1024)
    );
    assert_eq!((paper.vocab_size, paper.image_tokens()), (8192, 1024));
    assert!(paper.decoder_self_attention);
    assert_eq!(
        (paper.input.height, paper.input.width),
        (Some(512), Some(2048))
    );
}

/// The field named by the error of `base` edited by `edit`.
fn refused_field(base: &ModelConfig, edit: &dyn Fn(&mut ModelConfig)) -> String {
    let mut c = base.clone();
    edit(&mut c);
    match c.validate(Path::new("m.toml")) {
        Err(Error::Config { field, .. }) => field,
        other => panic!("expected a config error, got {other:?}"),
    }
}

#[test]
fn bad_configs_name_the_field() {
    let path = repo_root().join("xtask/configs/model/tiny.toml");
    let base = ModelConfig::from_toml_file(&path).unwrap();
    let field_of = |edit: &dyn Fn(&mut ModelConfig)| refused_field(&base, edit);
    assert_eq!(field_of(&|c| c.d_model = 0), "model.d_model");
    assert_eq!(field_of(&|c| c.heads = 5), "model.heads");
    assert_eq!(
        field_of(&|c| c.input.channels = Some(10)),
        "model.input.channels"
    );
    assert_eq!(field_of(&|c| c.input.width = None), "model.input.width");
    assert_eq!(field_of(&|c| c.backbone = None), "model.backbone");
    assert_eq!(
        field_of(&|c| {
            if let Some(b) = &mut c.backbone {
                b.blocks_per_stage.pop();
            }
        }),
        "model.backbone.blocks_per_stage"
    );
    assert_eq!(
        field_of(&|c| {
            if let Some(b) = &mut c.backbone {
                b.token_cols = 1000;
            }
        }),
        "model.backbone.token_rows"
    );
    assert!(matches!(
        ModelConfig::from_toml_str("[model]\nd_model = 3\n", Path::new("m.toml")),
        Err(Error::File(ztrs_scene::Error::Document { path, reason }))
            if path == Path::new("m.toml") && reason.contains("missing field")
    ));
}

#[test]
fn trajectory_features_follow_the_reference_layout() {
    let mut poses = [[0.0f32; 3]; 40];
    for (t, p) in poses.iter_mut().enumerate() {
        let t = t as f32 + 1.0;
        *p = [0.5 * t, 0.1 * t, 0.02 * t];
    }
    let f = trajectory_features(&poses);
    assert_eq!(f.len(), FEATURES);
    // Pose 0: x 0.5, y 0.1, h 0.02, dx from the origin.
    use crate::tokenizer::{DX_MEAN, DX_RANGE, DY_MEAN, DY_RANGE};
    let dx = (0.5 - DX_MEAN) / DX_RANGE;
    let dy = (0.1 - DY_MEAN) / DY_RANGE;
    let expect0 = [0.5f32, 0.1, 0.02, dx, dy, 0.02f32.sin(), 0.02f32.cos()];
    assert_eq!(&f[0..7], &expect0);
    // Pose 9 (t = 1.0 s): time-major index 9 * 7 + c; dx from pose 8.
    let x9 = 0.5f32 * 10.0;
    assert_eq!(f[63], x9);
    assert!((f[66] - ((x9 - 0.5 * 9.0) - DX_MEAN) / DX_RANGE).abs() < 1e-6);
    assert!((DX_MEAN - 2.950_225_6).abs() < 1e-6 && (DY_RANGE - 5.072_81).abs() < 1e-5);
    assert!((f[69] - (0.2f32).cos()).abs() < 1e-6);
}

#[test]
fn on_the_navsim_vocabulary_the_normalised_steps_are_where_the_spec_says() {
    let vocab =
        Vocabulary::load_npy(&repo_root().join("data-fixtures/vocab/navsim_8192.npy")).unwrap();
    let f = vocabulary_features(&vocab);
    assert_eq!(f.len(), 8192 * FEATURES);
    let range = |c: usize| {
        f.chunks_exact(7)
            .map(|p| p[c])
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    // ../shared/specs/ztrs-model.md 1.3: dx_norm in [-0.72, -0.33], dy_norm in [-0.17, 0.18].
    let (dx_lo, dx_hi) = range(3);
    let (dy_lo, dy_hi) = range(4);
    assert!(
        (dx_lo + 0.72).abs() < 0.01 && (dx_hi + 0.33).abs() < 0.01,
        "{dx_lo} {dx_hi}"
    );
    assert!(
        (dy_lo + 0.17).abs() < 0.01 && (dy_hi - 0.18).abs() < 0.01,
        "{dy_lo} {dy_hi}"
    );
}

#[test]
fn selection_fuses_the_heads_as_the_reference() {
    // Three candidates; hand-computed scores.
    let policy = [0.0f32, 1.0, 2.0];
    let good = [3.0f32, 3.0, 3.0];
    let nc = [3.0f32, -2.0, 3.0];
    let ttc = [0.0f32, 0.0, -1.0];
    let logits = HeadLogits {
        policy: &policy,
        nc: &nc,
        dac: &good,
        ddc: &good,
        tlc: &good,
        ttc: &ttc,
        ep: &good,
        lk: &good,
    };
    let sig = |x: f64| 1.0 / (1.0 + (-x).exp());
    let log_z = (1.0f64 + 1f64.exp() + 2f64.exp()).ln();
    let by_hand = |a: usize| {
        let l = |s: &[f32]| f64::from(s[a]);
        0.05 * (l(&policy) - log_z)
            + 0.5 * (sig(l(&good)).ln() * 3.0 + sig(l(&nc)).ln())
            + 8.0 * (5.0 * sig(l(&ttc)) + 5.0 * sig(l(&good)) + 5.0 * sig(l(&good))).ln()
    };
    let scores = fused_scores(&logits).unwrap();
    for (a, s) in scores.iter().enumerate() {
        assert!((s - by_hand(a)).abs() < 1e-12, "{a}: {s} vs {}", by_hand(a));
    }
    // Candidate 1 collides (NC), candidate 2 has the best policy logit but a worse TTC: 0 wins.
    let chosen = select(&logits, 2).unwrap();
    assert_eq!(chosen[0].index, 0);
    assert_eq!(chosen.len(), 2);
    assert!(chosen[0].score >= chosen[1].score);
}

#[test]
fn selection_is_stable_and_refuses_bad_input() {
    assert!((log_sigmoid(-800.0) + 800.0).abs() < 1e-9);
    assert!(log_sigmoid(800.0).abs() < 1e-12);
    let big = [1e4f32, -1e4];
    let logits = HeadLogits {
        policy: &big,
        nc: &big,
        dac: &big,
        ddc: &big,
        tlc: &big,
        ttc: &big,
        ep: &big,
        lk: &big,
    };
    let scores = fused_scores(&logits).unwrap();
    assert!(scores.iter().all(|s| s.is_finite()), "{scores:?}");
    let short = [0.0f32];
    let bad = HeadLogits {
        nc: &short,
        ..logits
    };
    assert!(matches!(fused_scores(&bad), Err(Error::Input { .. })));
    let nan = [f32::NAN, 0.0];
    let bad = HeadLogits { ep: &nan, ..logits };
    assert!(matches!(fused_scores(&bad), Err(Error::Input { .. })));
}

#[test]
fn the_status_vector_is_the_command_one_hot_then_the_ego_motion() {
    let mut scene = ztrs_scene::synthetic::road_scene();
    scene.ego.command = ztrs_scene::DrivingCommand::Right;
    scene.ego.current.vx = 7.5;
    scene.ego.current.vy = -0.25;
    scene.ego.current.ax = 1.0;
    scene.ego.current.ay = 0.5;
    assert_eq!(
        crate::ego_status(&scene),
        [0.0, 0.0, 1.0, 0.0, 7.5, -0.25, 1.0, 0.5]
    );
    scene.ego.command = ztrs_scene::DrivingCommand::Unknown;
    assert_eq!(crate::ego_status(&scene)[..4], [0.0, 0.0, 0.0, 1.0]);
}

#[test]
fn the_scaled_status_is_what_the_config_says() {
    let mut scene = ztrs_scene::synthetic::road_scene();
    scene.ego.current.vx = 7.5;
    scene.ego.current.vy = -0.3;
    scene.ego.current.ax = 1.5;
    scene.ego.current.ay = -0.6;
    let config =
        ModelConfig::from_toml_file(&repo_root().join("xtask/configs/model/cpu-scene.toml"))
            .unwrap();
    let status = config.status.as_ref().unwrap();
    assert_eq!(
        (status.speed_scale_mps, status.accel_scale_mps2),
        (15.0, 3.0)
    );
    assert_eq!(status.enters, StatusEntry::BeforeDecoder);
    let scaled = crate::ego_status_with(&scene, Some(status));
    assert_eq!(scaled[..4], crate::ego_status(&scene)[..4]);
    assert_eq!(scaled[4..], [0.5, -0.02, 0.5, -0.2]);
    // Without [model.status]: raw, as every checkpoint before it.
    assert_eq!(
        crate::ego_status_with(&scene, None),
        crate::ego_status(&scene)
    );
    assert_eq!(crate::ego_status(&scene)[4..], [7.5, -0.3, 1.5, -0.6]);
}

#[test]
fn scene_configs_load_and_refuse_image_settings() {
    for name in ["cpu-scene", "tiny-scene"] {
        let path = repo_root().join(format!("xtask/configs/model/{name}.toml"));
        let config = ModelConfig::from_toml_file(&path).unwrap();
        let text = config.to_toml_string().unwrap();
        assert_eq!(ModelConfig::from_toml_str(&text, &path).unwrap(), config);
        assert_eq!(config.input.kind, InputKind::Scene);
        assert_eq!(config.image_tokens(), 0);
    }
    let path = repo_root().join("xtask/configs/model/tiny-scene.toml");
    let base = ModelConfig::from_toml_file(&path).unwrap();
    let [c, t, w] = base.input_shape();
    assert_eq!((c, t), (1, 8 + 12));
    assert_eq!(
        w,
        crate::scene_tokens::SceneLayout::new(base.scene.as_ref().unwrap()).row_width()
    );
    let field_of = |edit: &dyn Fn(&mut ModelConfig)| refused_field(&base, edit);
    assert_eq!(
        field_of(&|c| c.input.height = Some(4)),
        "model.input.height"
    );
    assert_eq!(field_of(&|c| c.scene = None), "model.scene");
    let camera =
        ModelConfig::from_toml_file(&repo_root().join("xtask/configs/model/tiny.toml")).unwrap();
    assert_eq!(
        field_of(&|c| c.backbone = camera.backbone.clone()),
        "model.backbone"
    );
    assert_eq!(
        field_of(&|c| {
            if let Some(s) = &mut c.scene {
                s.chunk_points = 1;
            }
        }),
        "model.scene.chunk_points"
    );
    assert_eq!(
        field_of(&|c| {
            if let Some(s) = &mut c.scene {
                s.speed_scale_mps = 0.0;
            }
        }),
        "model.scene.speed_scale_mps"
    );
    assert_eq!(
        field_of(&|c| {
            if let Some(s) = &mut c.status {
                s.accel_scale_mps2 = f64::NAN;
            }
        }),
        "model.status.accel_scale_mps2"
    );
    // An image config may not carry scene tokens.
    let mut image = camera.clone();
    image.scene = base.scene.clone();
    assert!(matches!(
        image.validate(Path::new("m.toml")),
        Err(Error::Config { field, .. }) if field == "model.scene"
    ));
}
