//! Renders the two sensors the model sees, the front camera and the BEV raster, for a scene built in
//! code (ztrs-scene's small synthetic road: two lanes, a car ahead, a pedestrian, a bicycle and a cone)
//! with the settings of xtask/configs/sensor.toml, and prints the frame sizes and a few pixel statistics.
//! It asserts them: the frames have the configured sizes, the camera shows more than one colour, the
//! BEV has the road, the route, the agents and the ego drawn and its motion channels left empty.
//!
//! Run it with `cargo run -p ztrs-render --example render_sensors`.

use std::path::{Path, PathBuf};
use ztrs_render::{BevChannel, CameraRenderer, PastAgents, SensorConfig, render_bev};
use ztrs_scene::synthetic;

/// The first folder at or above this crate that holds `data-fixtures` (the repository root).
fn repository_root() -> Result<PathBuf, Box<dyn std::error::Error>> {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|dir| dir.join("data-fixtures").is_dir())
        .map(Path::to_path_buf)
        .ok_or_else(|| "no data-fixtures folder above this crate".into())
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let config =
        SensorConfig::from_toml_file(&repository_root()?.join("xtask/configs/sensor.toml"))?;

    let scene = synthetic::road_scene();
    // A scene holds its agents from t0 on. The BEV's motion channels (agents 0.5 s and 1.0 s before
    // t0) take boxes from the recording a scene was cut from (`PastAgents::from_recording`) or from its
    // previous frame (`PastAgents::from_previous_frame`); this scene has neither, so they stay empty.
    let past: Vec<PastAgents> = Vec::new();
    println!("scene {}: {} agents at t0", scene.id, scene.agents.len());

    // The camera: 3 planes (R, G, B), one u8 per pixel.
    let camera = CameraRenderer::new(&config.camera)?.render(&scene)?;
    let [channels, height, width] = camera.shape();
    let means: Vec<String> = ["R", "G", "B"]
        .iter()
        .enumerate()
        .map(|(c, name)| {
            let plane = camera.plane(c);
            let sum: u64 = plane.iter().map(|&v| u64::from(v)).sum();
            format!("{name} {:.1}", sum as f64 / plane.len() as f64)
        })
        .collect();
    println!(
        "camera: {channels} x {height} x {width} (CHW), mean {}",
        means.join(", ")
    );
    let size = |height: u32, width: u32| [height as usize, width as usize];
    assert_eq!(
        [channels, height, width],
        [
            3,
            config.camera.height_px as usize,
            config.camera.width_px() as usize
        ]
    );
    let red = camera.plane(0);
    assert!(
        red.iter().any(|&v| v != red[0]),
        "a camera picture of one colour"
    );

    // The BEV raster: one plane per configured channel, ego heading up.
    let bev = render_bev(&scene, &past, &config.bev)?;
    let [channels, height, width] = bev.shape();
    assert_eq!(channels, config.bev.channels.len());
    assert_eq!(
        [height, width],
        size(config.bev.height_px, config.bev.width_px)
    );
    println!(
        "bev: {channels} x {height} x {width} at {} m per cell; cells set per channel:",
        config.bev.metres_per_px
    );
    for (c, channel) in config.bev.channels.iter().enumerate() {
        let plane = bev.plane(c);
        // The lane-direction planes are 128 off the lanes; every other plane is 0 where empty.
        let empty = if channel.name().starts_with("lane-direction") {
            128
        } else {
            0
        };
        let set = plane.iter().filter(|&&v| v != empty).count();
        println!("  {:<19} {set:>5} of {}", channel.name(), plane.len());
        match channel {
            // No past boxes were given.
            BevChannel::AgentsMinus05 | BevChannel::AgentsMinus10 => assert_eq!(set, 0),
            BevChannel::Drivable | BevChannel::Route | BevChannel::Agents | BevChannel::Ego => {
                assert!(set > 0, "nothing drawn in {}", channel.name());
            }
            _ => {}
        }
    }
    let picture = bev.to_rgb();
    println!(
        "bev as a picture for people: {} x {} RGB",
        picture.width, picture.height
    );
    assert_eq!(size(picture.height, picture.width), [height, width]);
    Ok(())
}
