//! `cargo xtask closed-loop`: planners driving recorded episodes in a closed loop, the report as JSON
//! (overall and per group) with one CSV line per episode, and PNG strips (and GIFs) of chosen episodes.
//! The arguments, the planner (the model loaded here) and the file writing; the run, its report and
//! CSV text are `ztrs_closedloop::run`'s, the pictures `ztrs_viz::EpisodeFilm`'s.

use crate::planner::{load_config, selected_entries};
use crate::util::{Bars, prepare_outputs};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};
use ztrs_closedloop::{Driver, Picture, Run, RunOptions, episodes_csv, run_episode_watched};
use ztrs_scene::Dataset;
use ztrs_scene::files::write_json;
use ztrs_viz::{EpisodeCaption, EpisodeFilm};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// The planner: `pdm-closed` (re-planned every interval from the simulated state),
    /// `constant-velocity`, `human` (the recording: the reference episode) or `model` (`--checkpoint`).
    #[arg(value_parser = ["pdm-closed", "constant-velocity", "human", "model"])]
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
    let mut inputs: Vec<(&str, &Path)> =
        vec![("--dataset", &args.dataset), ("--config", &args.config)];
    inputs.extend(crate::util::given(&[
        ("--checkpoint", &args.checkpoint),
        ("--validation-of", &args.validation_of),
    ]));
    let csv = args.json.with_extension("csv");
    prepare_outputs(
        &inputs,
        &[("--json", &args.json), ("--json (beside it)", &csv)],
    )?;
    let pdm = load_config(&args.config)?;
    let dataset = Dataset::load(&args.dataset)?;
    let indices = selected_entries(
        &dataset,
        args.group.as_deref(),
        args.validation_of.as_deref(),
    )?;
    with_driver(&args, pdm, |driver, name| {
        let options = RunOptions {
            planner: name.to_string(),
            dataset: args.dataset.display().to_string(),
            agents: args.agents.clone(),
            episodes: args.episodes,
            seed: args.seed,
            duration_s: args.duration,
            pictures: args.picture.clone(),
        };
        let run = ztrs_closedloop::run(&dataset, &indices, driver, &options, &Bars)?;
        write_json(&args.json, &run.report)?;
        ztrs_scene::write_atomically(&csv, episodes_csv(&run.episodes).as_bytes())?;
        println!("{}", run.report);
        println!("wrote {} and {}", args.json.display(), csv.display());
        if let Some(dir) = &args.pictures {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("{}: cannot create folder", dir.display()))?;
            for picture in run.pictures(&args.planner)? {
                draw(
                    &run,
                    &picture,
                    driver,
                    &dir.join(&picture.file_name),
                    args.gif,
                )?;
            }
        }
        Ok(())
    })
}

/// Calls `body` with the driver `args` name and its name in the report (`model <checkpoint>` for the
/// model, which is loaded here).
fn with_driver(
    args: &Args,
    pdm: ztrs_planner::PdmClosedConfig,
    body: impl FnOnce(Driver<'_>, &str) -> Result<()>,
) -> Result<()> {
    match args.planner.as_str() {
        "human" => body(Driver::LogReplay, "human"),
        "pdm-closed" => body(Driver::Plan(&ztrs_eval::PdmClosed::new(pdm)), "pdm-closed"),
        "constant-velocity" => body(
            Driver::Plan(&ztrs_eval::ConstantVelocity),
            "constant-velocity",
        ),
        _ => {
            let path = args
                .checkpoint
                .as_ref()
                .context("closed-loop model needs --checkpoint")?;
            let model = ztrs_model::Model::load(
                path,
                ztrs_model::Weights::Constant,
                &candle_core::Device::Cpu,
            )?;
            let frames = crate::sensor::SensorFrames::for_checkpoint(None, path, model.config())?;
            let name = format!("model {}", path.display());
            let learned = ztrs_epo::LearnedPlanner::new(&name, &model, &frames)?;
            body(Driver::Plan(&learned), &name)
        }
    }
}

/// Drives the episode of `picture` again, drawing its key frames, and writes its strip to `file` (and
/// with `gif` its animation beside it).
fn draw(
    run: &Run<'_>,
    picture: &Picture<'_>,
    driver: Driver<'_>,
    file: &Path,
    gif: bool,
) -> Result<()> {
    let mut film = EpisodeFilm::new(run.config.replan_s, gif)?;
    let result = run_episode_watched(
        picture.recording,
        picture.key,
        driver,
        &run.config,
        &mut |scene, plan, path| film.key_frame(scene, plan, path),
    )?;
    let caption = EpisodeCaption {
        who: run.who(),
        episode: result.id.clone(),
        ended: format!("{:?}", result.end),
        hd_score: result.hd_score,
        route_completion: result.route_completion,
    };
    println!("{}", film.save(&caption, file)?);
    Ok(())
}
