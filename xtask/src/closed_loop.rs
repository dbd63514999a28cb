//! `cargo xtask closed-loop`: planners driving recorded episodes in a closed loop (ztrs-closedloop),
//! the report as JSON (overall and per group) with one CSV line per episode, and PNG strips of chosen
//! episodes (one bird's-eye view per second: the ego's path so far and the plan it just made).

use crate::planner::{load_config, selected_entries};
use crate::util::{prepare_outputs, progress, write_json};
use anyhow::{Context, Result, bail};
use std::fmt::Write as _;
use std::path::PathBuf;
use ztrs_closedloop::{
    ClosedLoopConfig, ClosedLoopReport, Driver, End, EpisodeResult, run_episode_watched,
    run_episodes,
};
use ztrs_scene::{Dataset, EntryOrigin, Recording, SceneKey};
use ztrs_viz::{BevOptions, Overlay, ScoredTrajectory};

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

fn episodes_csv(episodes: &[EpisodeResult]) -> String {
    let mut out = String::from(
        "id,group,end,ticks,route_completion,hd_score,nc,dac,ttc,comfort,wrong_way_s\n",
    );
    for e in episodes {
        let end = match &e.end {
            End::Completed => "completed".to_string(),
            End::Collision { at_fault, with, .. } => {
                format!(
                    "collision-{}-{with}",
                    if *at_fault {
                        "at-fault"
                    } else {
                        "not-at-fault"
                    }
                )
            }
            End::OffRoad { .. } => "off-road".to_string(),
            End::NoPlan { .. } => "no-plan".to_string(),
        };
        let _ = writeln!(
            out,
            "{},{},{end},{},{:.6},{:.6},{:.4},{:.4},{:.4},{:.4},{:.1}",
            e.id,
            e.group,
            e.ticks,
            e.route_completion,
            e.hd_score,
            e.nc,
            e.dac,
            e.ttc,
            e.comfort,
            e.wrong_way_s
        );
    }
    out
}

/// The episode starts of `dataset`: its samples cut from a recording (unedited), `n` of them spread
/// evenly (all with 0), shifted by `seed`.
fn starts<'a>(
    dataset: &'a Dataset,
    indices: &[usize],
    n: usize,
    seed: u64,
) -> Vec<(&'a Recording, &'a SceneKey)> {
    let cut: Vec<(&Recording, &SceneKey)> = indices
        .iter()
        .filter_map(|&i| match dataset.origin(i) {
            Some(EntryOrigin::Recording {
                recording,
                key,
                edit: None,
            }) => Some((dataset.recordings()[*recording].as_ref(), key)),
            _ => None,
        })
        .collect();
    if n == 0 || n >= cut.len() {
        return cut;
    }
    let step = cut.len() as f64 / n as f64;
    (0..n)
        .map(|k| cut[((k as f64 * step) as usize + seed as usize) % cut.len()])
        .collect()
}

/// Writes the frames (each `width × height` RGB) as an animated GIF, `delay_cs` hundredths of a second
/// each, looping.
fn write_gif(frames: &[ztrs_render::RgbImage], delay_cs: u16, out: &std::path::Path) -> Result<()> {
    let Some(first) = frames.first() else {
        bail!("{}: no frame to write", out.display());
    };
    let (w, h) = (
        u16::try_from(first.width).context("GIF frames are at most 65535 px wide")?,
        u16::try_from(first.height).context("GIF frames are at most 65535 px high")?,
    );
    let mut bytes = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut bytes, w, h, &[])?;
        encoder.set_repeat(gif::Repeat::Infinite)?;
        for f in frames {
            let mut frame = gif::Frame::from_rgb_speed(w, h, &f.data, 10);
            frame.delay = delay_cs;
            encoder.write_frame(&frame)?;
        }
    }
    ztrs_scene::write_atomically(out, &bytes)?;
    Ok(())
}

/// One strip: a bird's-eye view every second of the episode (every other key frame), side by side,
/// over a band of words (who drives, what the colours are, how it ended); with `gif`, also an animation
/// of every key frame beside it (`.gif`).
fn strip(
    recording: &Recording,
    key: &SceneKey,
    driver: Driver<'_>,
    config: &ClosedLoopConfig,
    who: &str,
    out: &std::path::Path,
    gif: bool,
) -> Result<()> {
    let mut panels: Vec<ztrs_viz::Pixmap> = Vec::new();
    let mut animation: Vec<ztrs_render::RgbImage> = Vec::new();
    let mut frame = 0usize;
    let mut failure: Option<anyhow::Error> = None;
    let result = run_episode_watched(recording, key, driver, config, &mut |scene, plan, path| {
        let wanted_panel = frame.is_multiple_of(2) && panels.len() < 16;
        let wanted_frame = gif && animation.len() < 60;
        if (wanted_panel || wanted_frame) && failure.is_none() {
            let overlay = Overlay {
                trajectories: vec![
                    ScoredTrajectory {
                        poses: path.to_vec(),
                        score: 0.5,
                    },
                    ScoredTrajectory {
                        poses: plan.to_vec(),
                        score: 1.0,
                    },
                ],
            };
            match ztrs_viz::render_bev(scene, &BevOptions::ego_view(360, 360, 0.15), Some(&overlay))
            {
                Ok(p) => {
                    if wanted_frame {
                        animation.push(crate::sensor::pixmap_to_rgb(&p));
                    }
                    if wanted_panel {
                        panels.push(p);
                    }
                }
                Err(e) => failure = Some(e.into()),
            }
        }
        frame += 1;
    })?;
    if let Some(e) = failure {
        return Err(e);
    }
    if panels.is_empty() {
        bail!("episode {} has no key frame to draw", key.scene.id);
    }
    let words = ztrs_viz::Annotation {
        lines: vec![
            format!(
                "{who} driving {} in a closed loop: one panel per second, left to right",
                key.scene.id
            ),
            format!(
                "ended: {:?}; HD-Score {:.3}, route completion {:.3}",
                result.end, result.hd_score, result.route_completion
            ),
        ],
        keys: vec![
            (ztrs_viz::score_rgb(0.5), "the path driven so far".into()),
            (ztrs_viz::score_rgb(1.0), "the plan at that moment".into()),
        ],
    };
    let refs: Vec<&ztrs_viz::Pixmap> = panels.iter().collect();
    let picture = ztrs_viz::side_by_side(&refs, 64, &words)?;
    ztrs_viz::save_png(&picture, out)?;
    if gif {
        let path = out.with_extension("gif");
        write_gif(&animation, 50, &path)?;
        println!(
            "wrote {} ({} frames, 0.5 s each)",
            path.display(),
            animation.len()
        );
    }
    println!(
        "wrote {} ({} panels, 1 s apart; yellow: the path so far, green: the plan; {:?}, HD-Score {:.3})",
        out.display(),
        panels.len(),
        result.end,
        result.hd_score
    );
    Ok(())
}

pub(crate) fn run(args: Args) -> Result<()> {
    let mut inputs: Vec<(&str, &std::path::Path)> =
        vec![("--dataset", &args.dataset), ("--config", &args.config)];
    inputs.extend(crate::util::given(&[
        ("--checkpoint", &args.checkpoint),
        ("--validation-of", &args.validation_of),
    ]));
    prepare_outputs(
        &inputs,
        &[
            ("--json", &args.json),
            ("--json (beside it)", &args.json.with_extension("csv")),
        ],
    )?;
    let pdm = load_config(&args.config)?;
    let dataset = Dataset::load(&args.dataset)?;
    let indices = selected_entries(
        &dataset,
        args.group.as_deref(),
        args.validation_of.as_deref(),
    )?;
    let episodes = starts(&dataset, &indices, args.episodes, args.seed);
    if episodes.is_empty() {
        bail!(
            "{}: no sample cut from a recording to start an episode from",
            args.dataset.display()
        );
    }
    for wanted in &args.picture {
        if !matches!(wanted.as_str(), "first" | "worst")
            && !episodes.iter().any(|(_, k)| k.scene.id == *wanted)
        {
            bail!(
                "--picture {wanted}: not an episode of this run (`first`, `worst` or an episode id)"
            );
        }
    }
    let traffic = ztrs_eval::Traffic::by_name(&args.agents)
        .with_context(|| format!("--agents {}: expected log-replay or idm", args.agents))?;
    let config = ClosedLoopConfig {
        duration_s: args.duration,
        traffic,
        ..ClosedLoopConfig::default()
    };
    let pdm_planner = ztrs_eval::PdmClosed::new(pdm.clone());
    let cv = ztrs_eval::ConstantVelocity;
    let model;
    let frames;
    let learned;
    let (driver, name): (Driver<'_>, String) = match args.planner.as_str() {
        "human" => (Driver::LogReplay, "human".into()),
        "pdm-closed" => (Driver::Plan(&pdm_planner), "pdm-closed".into()),
        "constant-velocity" => (Driver::Plan(&cv), "constant-velocity".into()),
        _ => {
            let path = args
                .checkpoint
                .as_ref()
                .context("closed-loop model needs --checkpoint")?;
            model = ztrs_model::Model::load(
                path,
                ztrs_model::Weights::Constant,
                &candle_core::Device::Cpu,
            )?;
            frames = crate::sensor::SensorFrames::for_checkpoint(None, path, model.config())?;
            learned = ztrs_epo::LearnedPlanner::new(
                &format!("model {}", path.display()),
                &model,
                &frames,
            )?;
            (Driver::Plan(&learned), format!("model {}", path.display()))
        }
    };
    let started = std::time::Instant::now();
    let bar = progress(episodes.len() as u64, "episodes");
    let results = run_episodes(&episodes, driver, &config, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let seconds = started.elapsed().as_secs_f64();
    let report = ClosedLoopReport::new(
        &name,
        &args.dataset.display().to_string(),
        &args.agents,
        &results,
    );
    #[derive(serde::Serialize)]
    struct Out<'a> {
        #[serde(flatten)]
        report: &'a ClosedLoopReport,
        duration_s: f64,
        seconds: f64,
    }
    write_json(
        &args.json,
        &Out {
            report: &report,
            duration_s: args.duration,
            seconds,
        },
    )?;
    let csv = args.json.with_extension("csv");
    ztrs_scene::write_atomically(&csv, episodes_csv(&results).as_bytes())?;
    let o = &report.overall;
    println!(
        "{name} ({} agents): {} episodes in {seconds:.1} s; HD-Score {:.4}, route completion {:.3}, \
         at-fault collisions {:.3}, any collision {:.3}, off road {:.3}, no plan {:.3}",
        args.agents,
        o.episodes,
        o.hd_score,
        o.route_completion,
        o.collision_rate,
        o.any_collision_rate,
        o.offroad_rate,
        o.no_plan_rate
    );
    for (g, s) in &report.groups {
        println!(
            "  {g:<8} {:>4} episodes  HD {:.4}  RC {:.3}  collisions {:.3}  off road {:.3}",
            s.episodes, s.hd_score, s.route_completion, s.collision_rate, s.offroad_rate
        );
    }
    println!("wrote {} and {}", args.json.display(), csv.display());
    if let Some(dir) = &args.pictures {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create folder", dir.display()))?;
        for wanted in &args.picture {
            let index = match wanted.as_str() {
                "first" => Some(0),
                "worst" => results
                    .iter()
                    .enumerate()
                    .min_by(|a, b| a.1.hd_score.total_cmp(&b.1.hd_score))
                    .map(|(i, _)| i),
                id => results.iter().position(|e| e.id == id),
            };
            let Some(i) = index else {
                bail!("--picture {wanted}: no such episode");
            };
            let (recording, key) = episodes[i];
            let file = dir.join(format!(
                "{}-{}.png",
                args.planner,
                key.scene.id.replace(['/', ' '], "_")
            ));
            let who = match &args.checkpoint {
                Some(c) if args.planner == "model" => format!("model {}", c.display()),
                _ => args.planner.clone(),
            };
            let who = format!("{who} ({} traffic)", args.agents);
            strip(recording, key, driver, &config, &who, &file, args.gif)?;
        }
    }
    Ok(())
}
