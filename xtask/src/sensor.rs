//! `cargo xtask show-sensor`: a picture of what the model sees (`ztrs_agent::pictures::sensor_picture`);
//! `cargo xtask bench render` is `ztrs_bench::render`.

use anyhow::{Context, Result};
use std::path::PathBuf;
use ztrs_agent::sensor::Sensor;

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
    let options = ztrs_agent::pictures::ShowSensorOptions {
        dataset: args.dataset,
        id: args.id,
        out: args.out,
        sensor: Sensor::by_name(&args.sensor).context("--sensor: camera or bev")?,
        config: args.config,
        scale: args.scale,
        side_by_side: args.side_by_side,
    };
    println!("{}", ztrs_agent::pictures::show_sensor(&options)?);
    Ok(())
}
