//! Tests of the configuration and the frame type.

use super::*;
use std::path::Path;

#[test]
fn the_default_config_survives_toml() {
    let config = SensorConfig::cpu_default();
    config.validate(Path::new("x")).unwrap();
    let text = config.to_toml_string().unwrap();
    assert_eq!(
        SensorConfig::from_toml_str(&text, Path::new("x")).unwrap(),
        config
    );
}

#[test]
fn bad_values_name_the_field() {
    let field_of = |edit: &dyn Fn(&mut SensorConfig)| {
        let mut c = SensorConfig::cpu_default();
        edit(&mut c);
        match c.validate(Path::new("s.toml")) {
            Err(Error::Config { field, .. }) => field,
            other => panic!("expected a config error, got {other:?}"),
        }
    };
    assert_eq!(field_of(&|c| c.camera.height_px = 0), "camera.height_px");
    assert_eq!(field_of(&|c| c.camera.pitch_deg = 90.0), "camera.pitch_deg");
    assert_eq!(
        field_of(&|c| c.camera.pitch_deg = f64::NAN),
        "camera.pitch_deg"
    );
    assert_eq!(
        field_of(&|c| c.camera.views[0].hfov_deg = 180.0),
        "camera.views[0].hfov_deg"
    );
    assert_eq!(field_of(&|c| c.camera.views.clear()), "camera.views");
    assert_eq!(field_of(&|c| c.bev.width_px = 0), "bev.width_px");
    assert_eq!(
        field_of(&|c| c.bev.metres_per_px = 0.0),
        "bev.metres_per_px"
    );
    assert_eq!(field_of(&|c| c.bev.ahead_m = 1000.0), "bev.ahead_m");
    assert_eq!(
        field_of(&|c| c.bev.channels.push(BevChannel::Ego)),
        "bev.channels[10]"
    );
    assert!(matches!(
        SensorConfig::from_toml_str("[sensor]\n", Path::new("s.toml")),
        Err(Error::File(ztrs_scene::Error::Document { path, reason }))
            if path == Path::new("s.toml") && reason.contains("missing field `camera`")
    ));
}

#[test]
fn frames_are_channel_major() {
    let config = SensorConfig::cpu_default();
    let mut frame = SensorFrame::zeros(2, 3, 4, FrameConfig::Bev(config.bev));
    frame.plane_mut(1)[2 * 4 + 3] = 7;
    assert_eq!(frame.get(1, 2, 3), Some(7));
    assert_eq!(frame.data[12 + 11], 7);
    assert_eq!(frame.get(2, 0, 0), None);
    assert_eq!(frame.shape(), [2, 3, 4]);
    assert_eq!(frame.to_f32()[23], 7.0 / 255.0);
    let rgb = frame.to_rgb().upscaled(2);
    assert_eq!((rgb.width, rgb.height, rgb.data.len()), (8, 6, 8 * 6 * 3));
}

fn checked_in(name: &str) -> SensorConfig {
    let path = ztrs_testkit::repo_root().join("xtask/configs").join(name);
    SensorConfig::from_toml_file(&path).unwrap()
}

#[test]
fn the_checked_in_configs_are_valid_and_the_cpu_one_is_the_default() {
    assert_eq!(checked_in("sensor.toml"), SensorConfig::cpu_default());
    let paper = checked_in("sensor-paper.toml");
    assert_eq!(
        (paper.camera.height_px, paper.camera.width_px()),
        (512, 2048)
    );
    assert_eq!(paper.camera.views.len(), 3);
}
