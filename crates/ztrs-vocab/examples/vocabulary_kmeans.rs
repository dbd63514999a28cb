//! Loads the reference vocabulary data-fixtures/vocab/navsim_8192.npy and prints its size, then
//! clusters a handful of trajectories made in code (constant speed and yaw rate, 4 s) with seeded
//! k-means into a 4-entry vocabulary, and measures how well each vocabulary covers those trajectories.
//! It asserts that a second run gives the same centres, that every centre has members, and that the
//! 8192 entries cover the trajectories better than the four centres do.
//!
//! Run it with `cargo run -p ztrs-vocab --example vocabulary_kmeans`.

use std::path::{Path, PathBuf};
use ztrs_vocab::kmeans::{KMeansConfig, Points, kmeans};
use ztrs_vocab::{POSES, Trajectory, Vocabulary, quality};

/// The first ancestor of this crate's folder that holds `data-fixtures/`.
fn repository_root() -> Result<PathBuf, Box<dyn std::error::Error>> {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .find(|dir| dir.join("data-fixtures").is_dir())
        .map(Path::to_path_buf)
        .ok_or_else(|| "no data-fixtures folder above this crate".into())
}

/// 4 s at `speed` m/s turning at `yaw_rate` rad/s, in the rear-axle frame at t = 0: 40 poses
/// (x forward, y left, heading) at 0.1 … 4.0 s.
fn arc(speed: f64, yaw_rate: f64) -> Trajectory {
    std::array::from_fn(|k| {
        let t = 0.1 * (k + 1) as f64;
        let heading = yaw_rate * t;
        let (x, y) = if yaw_rate == 0.0 {
            (speed * t, 0.0)
        } else {
            let r = speed / yaw_rate;
            (r * heading.sin(), r * (1.0 - heading.cos()))
        };
        [x as f32, y as f32, heading as f32]
    })
}

/// "x, y, heading" of a trajectory's last pose.
fn end(t: &Trajectory) -> String {
    let [x, y, h] = t[POSES - 1];
    format!("({x:6.2} m, {y:6.2} m, {h:5.2} rad)")
}

/// Runs the example (`pub` so that the workspace tests can run it too).
pub fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = repository_root()?.join("data-fixtures/vocab/navsim_8192.npy");
    let reference = Vocabulary::load_npy(&path)?;
    println!(
        "navsim_8192.npy: {} trajectories of {POSES} poses\ncontent hash {}",
        reference.len(),
        reference.content_hash()
    );
    assert_eq!(reference.len(), 8192);

    // Fifteen trajectories: five speeds, each straight, turning left and turning right.
    let mut trajectories = Vec::new();
    for speed in [0.0, 3.0, 6.0, 9.0, 12.0] {
        for yaw_rate in [-0.15, 0.0, 0.15] {
            trajectories.push(arc(speed, yaw_rate));
        }
    }
    let data = Vocabulary::new(trajectories)?;

    // k-means over the flattened 120-D vectors (40 poses × x, y, heading), seeded: the same
    // centres on every run and for any thread count.
    let flat = data.flattened();
    let points = Points::new(&flat, POSES * 3)?;
    let config = KMeansConfig {
        k: 4,
        seed: 7,
        max_iter: 100,
        tol: 0.0,
    };
    let result = kmeans(points, &config, &mut |_progress| {})?;
    let small = Vocabulary::from_flat(&result.centres)?;
    // Seeded: the same result again.
    assert_eq!(kmeans(points, &config, &mut |_progress| {})?, result);
    assert!(result.converged && small.len() == 4 && result.labels.len() == data.len());
    println!(
        "k-means: {} trajectories into {} centres, {} iterations (converged: {}), inertia {:.1}",
        data.len(),
        small.len(),
        result.iterations,
        result.converged,
        result.inertia
    );
    for (c, centre) in small.trajectories().iter().enumerate() {
        let members = result.labels.iter().filter(|&&l| l as usize == c).count();
        assert!(members > 0, "centre {c} without members");
        println!(
            "  centre {c}: cluster of {members:2}, ends at {}",
            end(centre)
        );
    }

    // Coverage of the fifteen trajectories: mean min-ADE to the nearest entry of each vocabulary.
    let mut ade = Vec::new();
    for (name, vocabulary) in [("navsim_8192", &reference), ("k-means (4)", &small)] {
        let q = quality::measure(data.trajectories(), vocabulary, 0.5);
        println!(
            "{name:<12} mean min-ADE {:.3} m, mean final displacement {:.3} m",
            q.mean_min_ade, q.mean_fde
        );
        ade.push(q.mean_min_ade);
    }
    assert!(ade[0] < ade[1], "8192 entries cover worse than 4: {ade:?}");
    Ok(())
}
