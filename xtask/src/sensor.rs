//! `cargo xtask show-sensor`: a picture of what the model sees (`ztrs_agent::pictures::sensor_picture`);
//! `cargo xtask bench render` is `ztrs_bench::render`.

use anyhow::{Context, Result, bail};
use std::path::PathBuf;
use ztrs_agent::sensor::Sensor;
use ztrs_render::{CameraRenderer, PastAgents, SensorConfig};
use ztrs_scene::Dataset;

pub(crate) use ztrs_agent::SensorFrames;

/// The default sensor settings.
pub(crate) const DEFAULT_CONFIG: &str = ztrs_agent::sensor::DEFAULT_SENSOR_CONFIG;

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
    #[arg(long, default_value = "camera", value_parser = Sensor::NAMES)]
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

pub(crate) fn show(args: ShowArgs) -> Result<()> {
    crate::util::prepare_outputs(
        &[("--dataset", &args.dataset), ("--config", &args.config)],
        &[("--out", &args.out)],
    )?;
    let sensor = Sensor::by_name(&args.sensor).context("--sensor: camera or bev")?;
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
    let past = PastAgents::of_entry(&dataset, index);
    let camera = CameraRenderer::new(&config.camera)?;
    let frame = ztrs_agent::sensor::render(sensor, scene, &past, &config, &camera)?;
    let (picture, scale) = ztrs_agent::pictures::sensor_picture(
        sensor,
        &args.config,
        scene,
        &frame,
        &config,
        args.scale,
        args.side_by_side,
    )?;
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
