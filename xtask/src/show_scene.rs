//! `cargo xtask show-scene`: a bird's-eye-view PNG of one scene of a dataset (`ztrs_viz::show_scene`),
//! or its scene ids (`Dataset::write_ids`) or digest (`Dataset::digest`).

use anyhow::Result;
use std::path::PathBuf;
use ztrs_scene::Dataset;
use ztrs_viz::{ShowOptions, show_scene};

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

/// `cargo xtask show-scene`.
pub(crate) fn run(args: Args) -> Result<()> {
    if !args.list {
        crate::util::prepare_outputs(&[("--dataset", &args.dataset)], &[("--out", &args.out)])?;
    }
    let dataset = Dataset::load(&args.dataset)?;
    if args.list {
        dataset.write_ids(&mut std::io::stdout().lock())?;
    } else if args.digest {
        println!("{}", dataset.digest()?);
    } else {
        let id = args.id.as_deref().unwrap_or_default();
        let options =
            ShowOptions::square(id, args.previous, args.size, args.metres_per_px, args.fit);
        println!(
            "{}",
            show_scene(&dataset, &args.dataset, &options, &args.out)?
        );
    }
    Ok(())
}
