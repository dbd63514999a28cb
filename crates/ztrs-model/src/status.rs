//! The ego-status input (spec 1.4): the driving command one-hot (left, straight, right, unknown), then
//! the rear axle's vx, vy, ax, ay at t0 in the ego frame (m/s, m/s²), as f32.

use crate::net::STATUS_DIM;
use ztrs_scene::{DrivingCommand, Scene};

/// The status vector of `scene`'s ego at t0.
pub fn ego_status(scene: &Scene) -> [f32; STATUS_DIM] {
    let e = &scene.ego;
    let mut s = [0.0f32; STATUS_DIM];
    let command = match e.command {
        DrivingCommand::Left => 0,
        DrivingCommand::Straight => 1,
        DrivingCommand::Right => 2,
        DrivingCommand::Unknown => 3,
    };
    s[command] = 1.0;
    s[4] = e.current.vx as f32;
    s[5] = e.current.vy as f32;
    s[6] = e.current.ax as f32;
    s[7] = e.current.ay as f32;
    s
}
