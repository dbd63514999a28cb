//! `cargo xtask closed-loop`: planners driving recorded episodes in a closed loop
//! (`ztrs_agent::closed_loop`, whose module doc says what it writes). Here: the flags.

use crate::util::{Bars, prepare_outputs};
use anyhow::Result;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// The planner: `pdm-closed` (re-planned every interval from the simulated state),
    /// `constant-velocity`, `human` (the recording: the reference episode) or `model` (`--checkpoint`).
    #[arg(value_parser = ztrs_agent::drive::CLOSED_LOOP_PLANNERS)]
    planner: String,
    /// `model`: the checkpoint (it carries its config, vocabulary and camera settings).
    #[arg(long)]
    checkpoint: Option<PathBuf>,
    /// The dataset: every sample cut from a recording is an episode start.
    #[arg(long)]
    dataset: PathBuf,
    /// The JSON report; one line per episode goes to the same path with `.csv`.
    #[arg(long)]
    json: PathBuf,
    /// What the other road users do.
    #[arg(long, default_value = "log-replay", value_parser = ztrs_eval::Traffic::NAMES)]
    agents: String,
    /// At most this many episodes, spread evenly over the selected samples (0: all).
    #[arg(long, default_value_t = 0)]
    episodes: usize,
    /// Shifts which samples the spread takes (episode k is sample `(k * step + seed) mod n`).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Episode length, s (shorter where the recorded ego's track ends).
    #[arg(long, default_value_t = 15.0)]
    duration: f64,
    /// Only samples of this data group.
    #[arg(long)]
    group: Option<String>,
    /// Only the validation samples of this training config.
    #[arg(long)]
    validation_of: Option<PathBuf>,
    /// PDM-Closed settings.
    #[arg(long, default_value = "xtask/configs/pdm-closed.toml")]
    config: PathBuf,
    /// Draw a PNG strip of these episodes (ids, or `first`, `worst`) into `--pictures`.
    #[arg(long, requires = "pictures")]
    picture: Vec<String>,
    /// Where the strips go.
    #[arg(long)]
    pictures: Option<PathBuf>,
    /// With `--picture`: also an animated GIF of each, one frame per plan (0.5 s, real time).
    #[arg(long, requires = "pictures")]
    gif: bool,
}

impl Args {
    /// Whether it runs the candle model (and so wants the malloc setting of `main`).
    pub(crate) fn runs_model(&self) -> bool {
        self.planner == "model"
    }
}

pub(crate) fn run(args: Args) -> Result<()> {
    let options = ztrs_agent::ClosedLoopOptions {
        planner: args.planner,
        checkpoint: args.checkpoint,
        dataset: args.dataset,
        json: args.json,
        agents: args.agents,
        episodes: args.episodes,
        seed: args.seed,
        duration_s: args.duration,
        group: args.group,
        validation_of: args.validation_of,
        config: args.config,
        picture: args.picture,
        pictures: args.pictures,
        gif: args.gif,
    };
    let mut inputs: Vec<(&str, &Path)> = vec![
        ("--dataset", &options.dataset),
        ("--config", &options.config),
    ];
    inputs.extend(crate::util::given(&[
        ("--checkpoint", &options.checkpoint),
        ("--validation-of", &options.validation_of),
    ]));
    let csv = options.csv();
    prepare_outputs(
        &inputs,
        &[("--json", &options.json), ("--json (beside it)", &csv)],
    )?;
    println!("{}", ztrs_agent::closed_loop(&options, &Bars)?);
    Ok(())
}
