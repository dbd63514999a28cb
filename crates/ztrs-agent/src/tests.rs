//! The agent layer's tests on the fixtures: the sensor a model takes, the shipped models, and the
//! plan pictures.
#![allow(clippy::unwrap_used)]

use crate::pictures::{PlanPictures, check_table};
use crate::sensor::{DEFAULT_SENSOR_CONFIG as DEFAULT_CONFIG, SENSOR_METADATA, SensorFrames};
use std::path::Path;
use ztrs_epo::Frames as _;
use ztrs_model::Model;
use ztrs_render::{PastAgents, SensorConfig, render_bev};
use ztrs_rewards::{RewardTable, Verify};
use ztrs_scene::Dataset;
use ztrs_testkit::{fixture, repo_root};

/// The dataset of one fixture recording, imported with the checked-in settings.
fn fixture_dataset(rel: &str) -> Dataset {
    let import = ztrs_import::commonroad::CommonRoadConfig::from_toml_file(
        &repo_root().join("xtask/configs/import.toml"),
    )
    .unwrap();
    let file =
        ztrs_import::commonroad::import_file(&fixture("commonroad").join(rel), &import).unwrap();
    let mut dataset = Dataset::new();
    dataset.push_cut(file.cut).unwrap();
    dataset
}

#[test]
fn a_bev_model_gets_bev_frames_with_the_past_from_the_recording() {
    let dataset = fixture_dataset("ngsim/USA_Peach-4_4_T-1.xml.gz");
    let scene = &dataset.entries()[0].scene;
    let bev_model = ztrs_model::ModelConfig::from_toml_file(
        &repo_root().join("xtask/configs/model/cpu-bev.toml"),
    )
    .unwrap();
    let sensor_path = repo_root().join("xtask/configs/sensor-bev.toml");
    let frames = SensorFrames::for_model(&sensor_path, &bev_model).unwrap();
    assert_eq!(frames.shape(), [8, 64, 64]);
    let mut pixels = Vec::new();
    frames.render(scene, &mut pixels).unwrap();
    let config = SensorConfig::from_toml_file(&sensor_path).unwrap();
    let expected = render_bev(scene, &[], &config.bev).unwrap().to_f32();
    assert_eq!(pixels, expected);
    assert!(pixels.iter().any(|v| *v > 0.0), "an empty raster");
    // The default sensor config has 10 channels, the past agents among them: an 8-channel model is
    // refused, by shape; the 10-channel motion model draws them from the recording.
    let e = SensorFrames::for_model(&repo_root().join(DEFAULT_CONFIG), &bev_model)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("sensor.toml") && e.contains("8 x 64 x 64"),
        "{e}"
    );
    let motion = ztrs_model::ModelConfig::from_toml_file(
        &repo_root().join("xtask/configs/model/cpu-bev-motion.toml"),
    )
    .unwrap();
    let sensor = SensorConfig::from_toml_file(&repo_root().join(DEFAULT_CONFIG)).unwrap();
    let frames = SensorFrames::for_model(&repo_root().join(DEFAULT_CONFIG), &motion)
        .unwrap()
        .with_past_of(&dataset);
    // A scene whose agents were there 1 s before.
    let index = (0..dataset.len())
        .find(|&i| {
            PastAgents::of_entry(&dataset, i)
                .iter()
                .all(|p| !p.boxes.is_empty())
        })
        .unwrap();
    let scene = &dataset.entries()[index].scene;
    let past = PastAgents::of_entry(&dataset, index);
    let mut pixels = Vec::new();
    frames.render(scene, &mut pixels).unwrap();
    assert_eq!(
        pixels,
        render_bev(scene, &past, &sensor.bev).unwrap().to_f32()
    );
    let plane = 64 * 64;
    for (c, channel) in sensor.bev.channels.iter().enumerate() {
        if channel.past_seconds().is_some() {
            assert!(
                pixels[c * plane..(c + 1) * plane].iter().any(|v| *v > 0.0),
                "{} is empty",
                channel.name()
            );
        }
    }
    // Its previous frame reads its own past (0.5 s earlier), not the sample's.
    if let Some(previous) = &dataset.entries()[index].previous {
        assert_eq!(
            frames.past(previous),
            PastAgents::of_previous(&dataset, index)
        );
        assert_ne!(frames.past(previous), past);
    }
}

#[test]
fn a_scene_model_gets_its_tokens_with_the_past_from_the_recording() {
    let dataset = fixture_dataset("ngsim/USA_Peach-4_4_T-1.xml.gz");
    let model = ztrs_model::ModelConfig::from_toml_file(
        &repo_root().join("xtask/configs/model/cpu-scene.toml"),
    )
    .unwrap();
    let frames = SensorFrames::for_model(&repo_root().join(DEFAULT_CONFIG), &model)
        .unwrap()
        .with_past_of(&dataset);
    assert_eq!(frames.shape(), model.input_shape());
    let index = dataset.len() / 2;
    let scene = &dataset.entries()[index].scene;
    let mut rows = Vec::new();
    frames.render(scene, &mut rows).unwrap();
    let mut expected = Vec::new();
    ztrs_model::scene_tokens::write_scene_tokens(
        scene,
        &PastAgents::of_entry(&dataset, index),
        model.scene.as_ref().unwrap(),
        &mut expected,
    );
    assert_eq!(rows, expected);
    // Some agent was seen 1 s before (its history flag set).
    let width = model.input_shape()[2];
    assert!(
        rows.chunks(width)
            .any(|r| r[0] == 1.0 && r[5 + 15] == 1.0 && r[width - 1] == 1.0)
    );
}

/// The models in data-fixtures/models/ load, carry the camera they were trained with, stay under
/// 20 MB, and plan the fixture scenes as a `LearnedPlanner` (what `eval-planner model` runs).
#[test]
fn the_shipped_models_load_and_plan() {
    let dataset = fixture_dataset("sind/CHN_SIND-8021_1_T-75.cr.xml.gz");
    for name in ["ztrs-cpu-epo", "ztrs-cpu-il"] {
        let path = fixture(format!("models/{name}.safetensors"));
        let bytes = std::fs::metadata(&path).unwrap().len();
        assert!(bytes < 20 << 20, "{name}: {bytes} bytes");
        let model = ztrs_model::Model::load(
            &path,
            ztrs_model::Weights::Constant,
            &candle_core::Device::Cpu,
        )
        .unwrap();
        assert_eq!(model.config().vocab_size, 1024, "{name}");
        assert!(
            ztrs_model::checkpoint_metadata(&path)
                .unwrap()
                .contains_key(SENSOR_METADATA),
            "{name}: no sensor settings"
        );
        let frames = SensorFrames::for_checkpoint(None, &path, model.config()).unwrap();
        let planner = ztrs_epo::LearnedPlanner::new(name, &model, &frames).unwrap();
        for entry in dataset.entries().iter().step_by(7).take(8) {
            let (index, poses) = planner.choose(&entry.scene).unwrap();
            assert!(
                index < 1024 && poses.len() == 40,
                "{name}: {}",
                entry.scene.id
            );
        }
        // The file is what the checkpoint writer makes of its contents: read and saved again, it
        // gives its own bytes (so its sha256 in the README is the one a rerun of its training gives).
        let metadata = ztrs_model::checkpoint_metadata(&path).unwrap();
        let extra: Vec<(String, String)> = metadata
            .into_iter()
            .filter(|(k, _)| k == SENSOR_METADATA)
            .collect();
        let again = std::env::temp_dir().join(format!("ztrs-{}-{name}.st", std::process::id()));
        model.save_with(&again, &extra).unwrap();
        let same = std::fs::read(&again).unwrap() == std::fs::read(&path).unwrap();
        let _ = std::fs::remove_file(&again);
        assert!(same, "{name}: not in the checkpoint writer's form");
    }
}

#[test]
fn pictures_are_deterministic_and_a_table_of_another_vocabulary_is_refused() {
    let mut dataset = fixture_dataset("ngsim/USA_Peach-4_4_T-1.xml.gz");
    let plan = ztrs_planner::plan(
        &dataset.entries()[0].scene,
        &ztrs_planner::PdmClosedConfig::navsim(),
    )
    .unwrap()
    .poses;
    dataset
        .set_reference_plan(0, ztrs_scene::Frame::Sample, Some(plan))
        .unwrap();
    let mut subset = Dataset::new();
    subset.push(dataset.entries()[0].clone()).unwrap();
    let scene = &subset.entries()[0].scene;
    let full = ztrs_vocab::Vocabulary::load_npy(&fixture("vocab/navsim_8192.npy")).unwrap();
    let vocabulary =
        ztrs_vocab::Vocabulary::new(full.trajectories().iter().step_by(128).copied().collect())
            .unwrap();
    let mut config =
        ztrs_model::ModelConfig::from_toml_file(&repo_root().join("xtask/configs/model/tiny.toml"))
            .unwrap();
    config.vocab_size = vocabulary.len();
    let model = Model::new(&config, &vocabulary, 5, &candle_core::Device::Cpu)
        .unwrap()
        .to_constant()
        .unwrap();
    let frames = SensorFrames::for_model(
        &repo_root().join("xtask/configs/sensor.toml"),
        model.config(),
    )
    .unwrap();
    let dir = std::env::temp_dir().join(format!("ztrs-show-plan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // The camera a checkpoint records is the one it is evaluated with.
    let saved = dir.join("m.safetensors");
    model
        .save_with(&saved, &ztrs_epo::Frames::metadata(&frames))
        .unwrap();
    let recorded = SensorFrames::for_checkpoint(None, &saved, model.config()).unwrap();
    let draw = |f: &SensorFrames| {
        let mut v = Vec::new();
        ztrs_epo::Frames::render(f, scene, &mut v).unwrap();
        v
    };
    assert_eq!(draw(&recorded), draw(&frames));
    let table_path = dir.join("t.rwd");
    let hash = subset.content_hash().unwrap();
    let inputs = ztrs_rewards::Inputs {
        dataset: &subset,
        dataset_hash: &hash,
        vocabulary: &vocabulary,
    };
    let options = ztrs_rewards::Options {
        shard: ztrs_rewards::Shard::ALL,
        threads: 1,
        chunk_scenes: 1,
        comfort_encoding: ztrs_rewards::ComfortEncoding::FixedI32,
        targets: ztrs_rewards::Targets::HumanFiltered,
    };
    let _ = ztrs_rewards::precompute(&inputs, &table_path, &options, &|_| {}).unwrap();
    let table = RewardTable::open(&table_path, Verify::Full).unwrap();
    check_table(&table, &model, Path::new("model.safetensors")).unwrap();
    let pictures = PlanPictures {
        model: &model,
        frames: &frames,
        table: Some(&table),
        top: 16,
        size: 320,
    };
    let (a, b) = (dir.join("a.png"), dir.join("b.png"));
    pictures.draw(scene, &a, Some("EXTRA".into())).unwrap();
    pictures.draw(scene, &b, Some("EXTRA".into())).unwrap();
    let bytes = std::fs::read(&a).unwrap();
    assert!(bytes.len() > 10_000);
    assert_eq!(bytes, std::fs::read(&b).unwrap(), "the same picture twice");
    // Another vocabulary: refused with both hashes named.
    let other = ztrs_vocab::Vocabulary::new(vocabulary.trajectories()[1..].to_vec()).unwrap();
    let mut other_config = config.clone();
    other_config.vocab_size = other.len();
    let other_model = Model::new(&other_config, &other, 5, &candle_core::Device::Cpu).unwrap();
    let e = check_table(&table, &other_model, Path::new("other.safetensors"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("other.safetensors") && e.contains(other.content_hash()),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_camera_model_can_take_the_previous_frame_stacked() {
    let dataset = fixture_dataset("ngsim/USA_Peach-4_4_T-1.xml.gz");
    let model = ztrs_model::ModelConfig::from_toml_file(
        &repo_root().join("xtask/configs/model/cpu-camera-motion.toml"),
    )
    .unwrap();
    let sensor_path = repo_root().join("xtask/configs/sensor-previous.toml");
    let frames = SensorFrames::for_model(&sensor_path, &model)
        .unwrap()
        .with_past_of(&dataset);
    assert_eq!(frames.shape(), [6, 64, 256]);
    let index = dataset.len() / 2;
    let scene = &dataset.entries()[index].scene;
    let mut pixels = Vec::new();
    frames.render(scene, &mut pixels).unwrap();
    let sensor = SensorConfig::from_toml_file(&sensor_path).unwrap();
    let camera = ztrs_render::CameraRenderer::new(&sensor.camera).unwrap();
    let now = camera.render(scene).unwrap().to_f32();
    let earlier =
        ztrs_scene::scene_before(scene, &PastAgents::of_entry(&dataset, index), 0.5).unwrap();
    let before = camera.render(&earlier).unwrap().to_f32();
    assert_eq!(pixels[..now.len()], now[..]);
    assert_eq!(pixels[now.len()..], before[..]);
    assert_ne!(now, before, "the earlier view differs (the ego moved)");
    // The 3-channel camera model refuses this sensor, naming both shapes.
    let three =
        ztrs_model::ModelConfig::from_toml_file(&repo_root().join("xtask/configs/model/cpu.toml"))
            .unwrap();
    let e = SensorFrames::for_model(&sensor_path, &three)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("3 x 64 x 256") && e.contains("6 x 64 x 256"),
        "{e}"
    );
}
