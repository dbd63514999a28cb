//! Draws a bird's-eye-view picture of a scene built in code (ztrs-scene's small synthetic road: two
//! lanes, an intersection with a red light, a car park, four road users) with three candidate
//! trajectories coloured by made-up scores, writes it as PNG to a temporary folder and prints what it
//! wrote. It asserts that the picture is centred on the ego, that the trajectories change pixels of
//! the picture drawn without them, and that the file written is a PNG.
//!
//! Run it with `cargo run -p ztrs-viz --example draw_scene`.

use ztrs_scene::{Pose, synthetic};
use ztrs_viz::{BevOptions, Overlay, ScoredTrajectory, ViewTransform, render_bev, save_png};

/// 40 global rear-axle poses at 0.1 s from `start`: `speed` m/s along its heading while turning at
/// `yaw_rate` rad/s.
fn arc(start: &Pose, speed: f64, yaw_rate: f64) -> Vec<Pose> {
    (1..=40)
        .map(|k| {
            let t = 0.1 * f64::from(k);
            let heading = yaw_rate * t;
            let (forward, left) = if yaw_rate == 0.0 {
                (speed * t, 0.0)
            } else {
                let r = speed / yaw_rate;
                (r * heading.sin(), r * (1.0 - heading.cos()))
            };
            let [x, y] = start.offset(forward, left);
            Pose::new(x, y, start.heading + heading)
        })
        .collect()
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene = synthetic::road_scene();
    let ego = scene.ego.current.pose;

    // The scores would come from a metric (ztrs-epdms); here they are made up.
    let overlay = Overlay {
        trajectories: vec![
            ScoredTrajectory {
                poses: arc(&ego, 5.0, 0.0),
                score: 0.9,
            },
            ScoredTrajectory {
                poses: arc(&ego, 5.0, 0.25),
                score: 0.4,
            },
            ScoredTrajectory {
                poses: arc(&ego, 8.0, -0.2),
                score: 0.05,
            },
        ],
        shapes: Vec::new(),
    };

    // Centred on the ego, its heading up, 0.1 m per pixel: +-32 m around it.
    let options = BevOptions::ego_view(640, 640, 0.1);
    let pixmap = render_bev(&scene, &options, Some(&overlay))?;
    let view = ViewTransform::new(&scene, &options)?;
    let [px, py] = view.world_to_pixel([ego.x, ego.y]);
    // The same view without the trajectories: they are drawn over it.
    let bare = render_bev(&scene, &options, None)?;
    let changed = bare
        .pixels()
        .iter()
        .zip(pixmap.pixels())
        .filter(|(a, b)| a != b)
        .count();

    let dir = std::env::temp_dir().join(format!("ztrs-viz-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("bev.png");
    save_png(&pixmap, &path)?;
    let png = std::fs::read(&path)?;
    let bytes = png.len();
    std::fs::remove_dir_all(&dir)?;

    let background = pixmap.pixel(0, 0).ok_or("an empty picture")?;
    let drawn = pixmap.pixels().iter().filter(|p| **p != background).count();
    println!(
        "scene {}: {} agents drawn with {} candidate trajectories",
        scene.id,
        scene.agents.len(),
        overlay.trajectories.len()
    );
    println!(
        "picture: {} x {} px at {} m/px, ego rear axle at pixel ({px:.0}, {py:.0})",
        pixmap.width(),
        pixmap.height(),
        view.metres_per_px()
    );
    println!(
        "{:.1} % of the pixels differ from the background; bev.png was {bytes} bytes",
        100.0 * drawn as f64 / pixmap.pixels().len() as f64
    );
    println!("the trajectories changed {changed} pixels");
    assert_eq!((pixmap.width(), pixmap.height()), (640, 640));
    assert!(
        (px - 320.0).abs() <= 1.0 && (py - 320.0).abs() <= 1.0,
        "ego at ({px}, {py})"
    );
    assert!(
        drawn > 0 && drawn < pixmap.pixels().len(),
        "{drawn} pixels drawn"
    );
    assert!(changed > 0, "the trajectories left no mark");
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"), "bev.png is no PNG");
    Ok(())
}
