//! `cargo xtask show-scene`: a bird's-eye-view PNG of one scene of a dataset.

use anyhow::{Context, Result};
use std::path::PathBuf;
use ztrs_scene::Dataset;
use ztrs_viz::{BevOptions, render_bev, save_png};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// The dataset file.
    #[arg(long)]
    dataset: PathBuf,
    /// The scene id (`cargo xtask show-scene --dataset D --list` prints them).
    #[arg(long, required_unless_present_any = ["list", "digest"])]
    id: Option<String>,
    /// Print the scene ids and exit.
    #[arg(long)]
    list: bool,
    /// Print the number of samples and the digest of every scene and previous frame
    /// (`Dataset::scenes_digest`: equal digests, equal scenes whatever the file format) and exit.
    #[arg(long)]
    digest: bool,
    /// Draw the scene's previous frame (t0 − 0.5 s) instead.
    #[arg(long)]
    previous: bool,
    /// The PNG to write.
    #[arg(long, default_value = "scene.png")]
    out: PathBuf,
    /// Picture size in pixels (square).
    #[arg(long, default_value_t = 1000)]
    size: u32,
    /// Metres per pixel of the ego-centred view.
    #[arg(long, default_value_t = 0.1)]
    metres_per_px: f64,
    /// Fit the whole map (north up) instead of centring on the ego.
    #[arg(long)]
    fit: bool,
}

pub(crate) fn run(args: Args) -> Result<()> {
    if !args.list {
        crate::util::prepare_outputs(&[("--dataset", &args.dataset)], &[("--out", &args.out)])?;
    }
    let dataset = Dataset::load(&args.dataset)?;
    if args.list {
        use std::io::Write as _;
        let mut out = std::io::stdout().lock();
        for scene in dataset.scenes() {
            // A reader that stops early (`| head`) ends the listing, not the program with a panic.
            if let Err(e) = writeln!(out, "{}", scene.id) {
                if e.kind() == std::io::ErrorKind::BrokenPipe {
                    return Ok(());
                }
                return Err(e.into());
            }
        }
        return Ok(());
    }
    if args.digest {
        println!(
            "{} samples, {} recordings, scenes digest {}",
            dataset.len(),
            dataset.recordings().len(),
            dataset.scenes_digest()?
        );
        return Ok(());
    }
    let id = args.id.as_deref().unwrap_or_default();
    let index = dataset.position(id).with_context(|| {
        format!(
            "{}: no scene `{id}` (use --list to see the {} ids)",
            args.dataset.display(),
            dataset.len()
        )
    })?;
    let scene = if args.previous {
        dataset
            .previous(index)
            .with_context(|| format!("scene `{id}` has no previous frame"))?
    } else {
        &dataset.entries()[index].scene
    };
    let options = if args.fit {
        BevOptions::fit(args.size, args.size)
    } else {
        BevOptions::ego_view(args.size, args.size, args.metres_per_px)
    };
    save_scene_png(scene, &options, &args.out)?;
    println!(
        "wrote {} ({}: {} agents, {} lanes, {} lights, command {:?})",
        args.out.display(),
        scene.id,
        scene.agents.len(),
        scene.map.lanes.len(),
        scene.traffic_lights.len(),
        scene.ego.command
    );
    Ok(())
}

/// Renders and writes one picture.
pub(crate) fn save_scene_png(
    scene: &ztrs_scene::Scene,
    options: &BevOptions,
    out: &std::path::Path,
) -> Result<()> {
    let pixmap = render_bev(scene, options, None).with_context(|| format!("scene {}", scene.id))?;
    save_png(&pixmap, out)?;
    Ok(())
}
