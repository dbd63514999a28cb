//! The ego-status input (spec 1.4): the driving command one-hot (left, straight, right, unknown), then
//! the rear axle's vx, vy, ax, ay at t0 in the ego frame, as f32: raw (m/s, m/s², the reference's) or
//! divided by the scales of a `[model.status]` ([`crate::StatusConfig`]).

use crate::config::StatusConfig;
use crate::net::STATUS_DIM;
use ztrs_scene::{DrivingCommand, Scene};

/// The raw status vector of `scene`'s ego at t0 (the reference's).
pub fn ego_status(scene: &Scene) -> [f32; STATUS_DIM] {
    ego_status_with(scene, None)
}

/// The status vector as a model of `status` takes it: vx, vy divided by `speed_scale_mps` and ax, ay by
/// `accel_scale_mps2` (raw without a `[model.status]`).
pub fn ego_status_with(scene: &Scene, status: Option<&StatusConfig>) -> [f32; STATUS_DIM] {
    let e = &scene.ego;
    let mut s = [0.0f32; STATUS_DIM];
    let command = match e.command {
        DrivingCommand::Left => 0,
        DrivingCommand::Straight => 1,
        DrivingCommand::Right => 2,
        DrivingCommand::Unknown => 3,
    };
    s[command] = 1.0;
    let (speed, accel) = status.map_or((1.0, 1.0), |c| (c.speed_scale_mps, c.accel_scale_mps2));
    s[4] = (e.current.vx / speed) as f32;
    s[5] = (e.current.vy / speed) as f32;
    s[6] = (e.current.ax / accel) as f32;
    s[7] = (e.current.ay / accel) as f32;
    s
}
