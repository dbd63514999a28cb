//! `cargo xtask show-sensor` (a picture of what the model sees) and the `render` bench: the sensors of
//! `ztrs-render` on dataset scenes.

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::time::Instant;
use ztrs_render::{
    CameraRenderer, PastAgents, RgbImage, SensorConfig, SensorFrame, bev_display_colour, render_bev,
};
use ztrs_scene::{Dataset, EntryOrigin, Scene};
use ztrs_viz::{Annotation, BevOptions, Corner, annotate, pixmap_from_rgb, render_bev as draw_bev};

/// The default sensor settings.
pub(crate) const DEFAULT_CONFIG: &str = "xtask/configs/sensor.toml";

#[derive(clap::Args)]
pub(crate) struct ShowArgs {
    /// The dataset file.
    #[arg(long)]
    dataset: PathBuf,
    /// The scene id (`cargo xtask show-scene --dataset D --list` prints them).
    #[arg(long)]
    id: String,
    /// The PNG to write.
    #[arg(long, default_value = "sensor.png")]
    out: PathBuf,
    /// Which sensor.
    #[arg(long, default_value = "camera", value_parser = ["camera", "bev"])]
    sensor: String,
    /// Sensor settings (TOML with a `[sensor]` table).
    #[arg(long, default_value = DEFAULT_CONFIG)]
    config: PathBuf,
    /// Pixels per sensor pixel (0: so that the picture is about 1024 px wide).
    #[arg(long, default_value_t = 0)]
    scale: u32,
    /// Put a bird's-eye-view picture of the same scene (ztrs-viz, with its legend) beside it.
    #[arg(long)]
    side_by_side: bool,
}

/// The agent boxes 0.5 s and 1.0 s before t0 of entry `index`, from the recording it was cut from
/// (none for standalone scenes).
pub(crate) fn past_agents(dataset: &Dataset, index: usize) -> Vec<PastAgents> {
    let Some(EntryOrigin::Recording {
        recording,
        key,
        edit,
    }) = dataset.origin(index)
    else {
        return Vec::new();
    };
    let (Some(recording), Some(entry)) = (
        dataset.recordings().get(*recording),
        dataset.entries().get(index),
    ) else {
        return Vec::new();
    };
    [0.5, 1.0]
        .into_iter()
        .map(|s| {
            PastAgents::from_recording(
                recording,
                edit.as_deref(),
                key.scene.t0_tick,
                &entry.scene,
                s,
            )
        })
        .collect()
}

/// The camera of the sensor config at `path` drawing frames of the model's input size: a model of
/// another size (tiny.toml) sees the same views rendered at its height, each view's width scaled with it.
pub(crate) fn camera_for_model(
    path: &Path,
    config: &ztrs_model::ModelConfig,
) -> Result<CameraRenderer> {
    match SensorFrames::for_model(path, config)?.source {
        Source::Camera(renderer) => Ok(renderer),
        Source::Bev(_) => bail!(
            "{}: the model takes the BEV, not the camera",
            path.display()
        ),
    }
}

/// `sensor` with its camera rescaled to the model's input (see [`camera_for_model`]).
fn rescaled(
    mut sensor: SensorConfig,
    origin: &str,
    config: &ztrs_model::ModelConfig,
) -> Result<SensorConfig> {
    let width = sensor.camera.width_px() as usize;
    if (sensor.camera.height_px as usize, width) != (config.input.height, config.input.width) {
        sensor.camera.height_px = config.input.height as u32;
        for view in &mut sensor.camera.views {
            view.width_px = (view.width_px as usize * config.input.width / width) as u32;
        }
    }
    anyhow::ensure!(
        (
            3,
            sensor.camera.height_px as usize,
            sensor.camera.width_px() as usize
        ) == (
            config.input.channels,
            config.input.height,
            config.input.width
        ),
        "{origin}: the model takes {} x {} x {}, the camera resized renders 3 x {} x {}",
        config.input.channels,
        config.input.height,
        config.input.width,
        sensor.camera.height_px,
        sensor.camera.width_px()
    );
    Ok(sensor)
}

/// The metadata key of the sensor settings in a checkpoint.
pub(crate) const SENSOR_METADATA: &str = "ztrs.sensor";

/// The sensor a model takes (its `input.kind`: the camera at the model's input size, or the BEV
/// raster) as the trainer's and the learned planner's frame source; the trainer records the sensor
/// settings in every checkpoint ([`SENSOR_METADATA`]). Frames are of one instant: the BEV's past-agent
/// channels stay empty here (they need the recording around the scene), so a BEV config for training
/// leaves them out (xtask/configs/sensor-bev.toml).
pub(crate) struct SensorFrames {
    source: Source,
    shape: [usize; 3],
    settings: String,
}

enum Source {
    Camera(CameraRenderer),
    Bev(ztrs_render::BevConfig),
}

impl SensorFrames {
    fn new(sensor: SensorConfig, origin: &str, config: &ztrs_model::ModelConfig) -> Result<Self> {
        let shape = [
            config.input.channels,
            config.input.height,
            config.input.width,
        ];
        match config.input.kind {
            ztrs_model::InputKind::Camera => {
                let sensor = rescaled(sensor, origin, config)?;
                Ok(SensorFrames {
                    source: Source::Camera(CameraRenderer::new(&sensor.camera)?),
                    shape,
                    settings: sensor.to_toml_string()?,
                })
            }
            ztrs_model::InputKind::Bev => {
                let bev = &sensor.bev;
                let renders = [
                    bev.channels.len(),
                    bev.height_px as usize,
                    bev.width_px as usize,
                ];
                anyhow::ensure!(
                    renders == shape,
                    "{origin}: the model takes a BEV of {} x {} x {}, the sensor config renders {} x {} x {}",
                    shape[0],
                    shape[1],
                    shape[2],
                    renders[0],
                    renders[1],
                    renders[2]
                );
                let past: Vec<&str> = bev
                    .channels
                    .iter()
                    .filter(|c| c.past_seconds().is_some())
                    .map(|c| c.name())
                    .collect();
                anyhow::ensure!(
                    past.is_empty(),
                    "{origin}: BEV channels {} need the recording around each scene, which training and \
                     evaluation frames do not carry; leave them out (xtask/configs/sensor-bev.toml)",
                    past.join(", ")
                );
                Ok(SensorFrames {
                    source: Source::Bev(bev.clone()),
                    shape,
                    settings: sensor.to_toml_string()?,
                })
            }
        }
    }

    /// The sensor of the config file at `path`, as the model takes it.
    pub(crate) fn for_model(path: &Path, config: &ztrs_model::ModelConfig) -> Result<Self> {
        Self::new(
            SensorConfig::from_toml_file(path)?,
            &path.display().to_string(),
            config,
        )
    }

    /// The sensor a checkpoint was trained with: `sensor` when given, else the settings the checkpoint
    /// records, else the default config.
    pub(crate) fn for_checkpoint(
        sensor: Option<&Path>,
        checkpoint: &Path,
        config: &ztrs_model::ModelConfig,
    ) -> Result<Self> {
        if let Some(path) = sensor {
            return Self::for_model(path, config);
        }
        match ztrs_model::checkpoint_metadata(checkpoint)?.get(SENSOR_METADATA) {
            Some(text) => {
                let origin = format!("{} ({SENSOR_METADATA})", checkpoint.display());
                let sensor = SensorConfig::from_toml_str(text, Path::new(&origin))?;
                Self::new(sensor, &origin, config)
            }
            None => Self::for_model(Path::new(DEFAULT_CONFIG), config),
        }
    }
}

impl ztrs_epo::Frames for SensorFrames {
    fn shape(&self) -> [usize; 3] {
        self.shape
    }

    fn render(&self, scene: &Scene, out: &mut Vec<f32>) -> std::result::Result<(), String> {
        let frame = match &self.source {
            Source::Camera(renderer) => renderer.render(scene),
            Source::Bev(config) => render_bev(scene, &[], config),
        }
        .map_err(|e| e.to_string())?;
        out.extend(frame.to_f32());
        Ok(())
    }

    fn metadata(&self) -> Vec<(String, String)> {
        vec![(SENSOR_METADATA.to_string(), self.settings.clone())]
    }
}

/// Renders one sensor of a scene.
pub(crate) fn render(
    sensor: &str,
    scene: &Scene,
    past: &[PastAgents],
    config: &SensorConfig,
    camera: &CameraRenderer,
) -> Result<SensorFrame> {
    Ok(match sensor {
        "bev" => render_bev(scene, past, &config.bev)?,
        _ => camera.render(scene)?,
    })
}

pub(crate) fn pixmap_to_rgb(pixmap: &ztrs_viz::Pixmap) -> RgbImage {
    let data = pixmap
        .pixels()
        .iter()
        .flat_map(|p| {
            let c = p.demultiply();
            [c.red(), c.green(), c.blue()]
        })
        .collect();
    RgbImage {
        width: pixmap.width(),
        height: pixmap.height(),
        data,
    }
}

/// `top` over `bottom` (left-aligned, black where the narrower one ends).
fn stack(top: &RgbImage, bottom: &RgbImage) -> RgbImage {
    let width = top.width.max(bottom.width);
    let mut data = vec![0u8; width as usize * (top.height + bottom.height) as usize * 3];
    for (image, y0) in [(top, 0), (bottom, top.height)] {
        let row_bytes = image.width as usize * 3;
        for row in 0..image.height as usize {
            let start = ((y0 as usize + row) * width as usize) * 3;
            data[start..start + row_bytes]
                .copy_from_slice(&image.data[row * row_bytes..(row + 1) * row_bytes]);
        }
    }
    RgbImage {
        width,
        height: top.height + bottom.height,
        data,
    }
}

/// The words on a sensor picture: what it is, the scene, and a key to its colours.
fn annotation(
    args: &ShowArgs,
    scene: &Scene,
    frame: &SensorFrame,
    config: &SensorConfig,
) -> Annotation {
    let mut lines = vec![
        format!(
            "{} {} x {} x {} ({})",
            args.sensor,
            frame.channels,
            frame.height,
            frame.width,
            args.config
                .file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        ),
        scene.id.clone(),
        format!("t0 = {:.1} s  {}", scene.source.t0_s, scene.source.group),
    ];
    let keys = if args.sensor == "bev" {
        let hidden: Vec<&str> = config
            .bev
            .channels
            .iter()
            .filter(|c| bev_display_colour(**c).is_none())
            .map(|c| c.name())
            .collect();
        if !hidden.is_empty() {
            lines.push(format!("not drawn: {}", hidden.join(", ")));
        }
        config
            .bev
            .channels
            .iter()
            .filter_map(|c| Some((bev_display_colour(*c)?, c.name().to_string())))
            .collect()
    } else {
        ztrs_render::camera::PALETTE
            .iter()
            .map(|(name, rgb)| (*rgb, (*name).to_string()))
            .collect()
    };
    Annotation { lines, keys }
}

pub(crate) fn show(args: ShowArgs) -> Result<()> {
    crate::util::prepare_outputs(
        &[("--dataset", &args.dataset), ("--config", &args.config)],
        &[("--out", &args.out)],
    )?;
    let config = SensorConfig::from_toml_file(&args.config)?;
    let dataset = Dataset::load(&args.dataset)?;
    let Some(index) = dataset.position(&args.id) else {
        bail!(
            "{}: no scene {:?} (`cargo xtask show-scene --dataset {} --list` lists them)",
            args.dataset.display(),
            args.id,
            args.dataset.display()
        );
    };
    let scene = &dataset.entries()[index].scene;
    let past = past_agents(&dataset, index);
    let camera = CameraRenderer::new(&config.camera)?;
    let frame = render(&args.sensor, scene, &past, &config, &camera)?;
    let scale = if args.scale == 0 {
        (1024 / frame.width.max(1)).clamp(1, 16)
    } else {
        args.scale
    };
    let picture = frame.to_rgb().upscaled(scale);
    // The words go on a strip under the picture, so that they hide nothing of it.
    let words = annotation(&args, scene, &frame, &config);
    let rows = (words.lines.len() + words.keys.len()) as u32;
    let strip_h = rows * 12 + 14;
    let mut strip = pixmap_from_rgb(
        picture.width,
        strip_h,
        &vec![0u8; picture.width as usize * strip_h as usize * 3],
    )?;
    annotate(&mut strip, &words, Corner::TopLeft);
    let mut picture = stack(&picture, &pixmap_to_rgb(&strip));
    if args.side_by_side {
        let side = picture.height.max(512);
        let bev = draw_bev(scene, &BevOptions::ego_view(side, side, 0.1), None)?;
        picture = picture.beside(&pixmap_to_rgb(&bev), 8);
    }
    picture.save_png(&args.out)?;
    println!(
        "{} {} ({} x {} x {}, scale {scale}) of {} -> {}",
        args.sensor,
        args.config.display(),
        frame.channels,
        frame.height,
        frame.width,
        scene.id,
        args.out.display()
    );
    Ok(())
}

/// `cargo xtask bench render`: camera and BEV frames per second on one thread over the scenes of
/// `dataset` (each scene rendered `repeats` times after one warm-up pass; the best pass counts).
pub(crate) fn bench(dataset: &Dataset, config_path: &Path, repeats: usize) -> Result<()> {
    let config = SensorConfig::from_toml_file(config_path)
        .with_context(|| format!("reading {}", config_path.display()))?;
    anyhow::ensure!(!dataset.is_empty(), "the dataset has no scenes");
    let camera = CameraRenderer::new(&config.camera)?;
    let past: Vec<Vec<PastAgents>> = (0..dataset.len())
        .map(|i| past_agents(dataset, i))
        .collect();
    // Every scene once, by group, each sensor: best of `repeats` passes after a warm-up.
    let mut groups: std::collections::BTreeMap<&str, Vec<usize>> =
        std::collections::BTreeMap::new();
    for (i, entry) in dataset.entries().iter().enumerate() {
        groups
            .entry(entry.scene.source.group.as_str())
            .or_default()
            .push(i);
    }
    let mut all = [0.0f64; 2];
    let mut rows = Vec::new();
    for (group, indices) in &groups {
        let mut per_sensor = [0.0f64; 2];
        for (k, sensor) in ["camera", "bev"].into_iter().enumerate() {
            let pass = || -> Result<f64> {
                let start = Instant::now();
                for &i in indices {
                    let frame = render(
                        sensor,
                        &dataset.entries()[i].scene,
                        &past[i],
                        &config,
                        &camera,
                    )?;
                    std::hint::black_box(&frame.data);
                }
                Ok(start.elapsed().as_secs_f64())
            };
            let _ = pass()?;
            let mut best = f64::INFINITY;
            for _ in 0..repeats.max(1) {
                best = best.min(pass()?);
            }
            per_sensor[k] = best;
            all[k] += best;
        }
        rows.push((*group, indices.len(), per_sensor));
    }
    println!(
        "scenes: {}  camera: {} x {} ({} views)  bev: {} channels x {} x {}  config: {}",
        dataset.len(),
        config.camera.height_px,
        config.camera.width_px(),
        config.camera.views.len(),
        config.bev.channels.len(),
        config.bev.height_px,
        config.bev.width_px,
        config_path.display()
    );
    for (group, n, [camera_s, bev_s]) in &rows {
        println!(
            "  {group:<12} {n:>6} scenes: camera {:.1} us, bev {:.1} us per frame",
            camera_s * 1e6 / *n as f64,
            bev_s * 1e6 / *n as f64
        );
    }
    for (k, sensor) in ["camera", "bev"].into_iter().enumerate() {
        let per_s = dataset.len() as f64 / all[k];
        println!(
            "{sensor}_frames_per_s_per_core: {per_s:.0}  ({:.1} us per frame)",
            1e6 / per_s
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::util::testing::{fixture_dataset, root};
    use ztrs_epo::Frames as _;

    #[test]
    fn a_bev_model_gets_bev_frames_and_past_channels_are_refused() {
        let dataset = fixture_dataset("ngsim/USA_Peach-4_4_T-1.xml.gz");
        let scene = &dataset.entries()[0].scene;
        let bev_model = ztrs_model::ModelConfig::from_toml_file(
            &root().join("xtask/configs/model/cpu-bev.toml"),
        )
        .unwrap();
        let sensor_path = root().join("xtask/configs/sensor-bev.toml");
        let frames = SensorFrames::for_model(&sensor_path, &bev_model).unwrap();
        assert_eq!(frames.shape(), [8, 64, 64]);
        let mut pixels = Vec::new();
        frames.render(scene, &mut pixels).unwrap();
        let config = SensorConfig::from_toml_file(&sensor_path).unwrap();
        let expected = render_bev(scene, &[], &config.bev).unwrap().to_f32();
        assert_eq!(pixels, expected);
        assert!(pixels.iter().any(|v| *v > 0.0), "an empty raster");
        // The default sensor config has the past-agent channels (and 10 of them): refused, by name.
        let e = SensorFrames::for_model(&root().join(DEFAULT_CONFIG), &bev_model)
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("sensor.toml") && e.contains("8 x 64 x 64"),
            "{e}"
        );
        let mut ten = bev_model.clone();
        ten.input.channels = 10;
        let e = SensorFrames::for_model(&root().join(DEFAULT_CONFIG), &ten)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("agents-minus05"), "{e}");
    }
}

#[cfg(test)]
mod shipped_models {
    use super::*;
    use crate::util::testing::{fixture_dataset, root};

    /// The models in data-fixtures/models/ load, carry the camera they were trained with, stay under
    /// 20 MB, and plan the fixture scenes as a `LearnedPlanner` (what `eval-planner model` runs).
    #[test]
    fn the_shipped_models_load_and_plan() {
        let dataset = fixture_dataset("sind/CHN_SIND-8021_1_T-75.cr.xml.gz");
        for name in ["ztrs-cpu-epo", "ztrs-cpu-il"] {
            let path = root().join(format!("data-fixtures/models/{name}.safetensors"));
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
}
