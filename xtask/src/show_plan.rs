//! `cargo xtask show-plan --checkpoint <file> --dataset <file> --id <scene> --out <png> [--table <rwd>]`:
//! what the scorer thinks of one scene. Left: the bird's-eye view with the model's best `--top`
//! vocabulary candidates coloured by its fused score (red lowest of those drawn → green highest; the
//! chosen one, the highest, drawn last and thicker), PDM-Closed's plan (orange) and the recorded human
//! future (white). Right, with `--table`: the same candidates coloured by their true reward from the
//! table. Under both: the scene, its time and command, and the chosen entry's predicted sub-scores
//! (the heads' probabilities) next to the table's.
//!
//! `eval-planner model --pictures <dir> --worst 20` draws these for the scenes where the model scores
//! worst.

use crate::sensor::SensorFrames;
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use ztrs_model::{Model, SCORE_HEADS, Weights};
use ztrs_rewards::{Metric, RewardTable, Verify};
use ztrs_scene::{Dataset, Pose, Scene};
use ztrs_viz::{Annotation, BevOptions, Overlay, ScoredTrajectory, render_bev, save_png};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// The checkpoint (`cargo xtask train`).
    #[arg(long)]
    checkpoint: PathBuf,
    /// The dataset.
    #[arg(long)]
    dataset: PathBuf,
    /// The scene id (`cargo xtask show-scene --list` lists them).
    #[arg(long)]
    id: String,
    /// The PNG to write.
    #[arg(long)]
    out: PathBuf,
    /// A reward table of the checkpoint's vocabulary: the right panel shows the true rewards.
    #[arg(long)]
    table: Option<PathBuf>,
    /// Camera settings (default: those the checkpoint records, else xtask/configs/sensor.toml), the
    /// views rescaled to the checkpoint's input.
    #[arg(long)]
    sensor: Option<PathBuf>,
    /// Candidates drawn.
    #[arg(long, default_value_t = 64)]
    top: usize,
    /// Side of each panel, pixels.
    #[arg(long, default_value_t = 800)]
    size: u32,
}

/// What the pictures are drawn with.
pub(crate) struct PlanPictures<'a> {
    pub(crate) model: &'a Model,
    pub(crate) frames: &'a SensorFrames,
    pub(crate) table: Option<&'a RewardTable>,
    pub(crate) top: usize,
    pub(crate) size: u32,
}

/// Refuses a table of another vocabulary than the checkpoint's.
pub(crate) fn check_table(table: &RewardTable, model: &Model, checkpoint: &Path) -> Result<()> {
    let found = &table.header().vocabulary_hash;
    let expected = model.vocabulary().content_hash();
    if found != expected {
        bail!(
            "{}: scored with vocabulary {found}, but {} carries vocabulary {expected}; give the table of the checkpoint's vocabulary",
            table.path().display(),
            checkpoint.display()
        );
    }
    Ok(())
}

/// Local poses (rear-axle frame at t0) in the world.
fn to_global(ego: &Pose, local: &[Pose]) -> Vec<Pose> {
    local
        .iter()
        .map(|l| {
            let p = ego.offset(l.x, l.y);
            Pose::new(p[0], p[1], ego.heading + l.heading)
        })
        .collect()
}

impl PlanPictures<'_> {
    /// Draws the picture of `scene` to `out`, with `extra` as a last line of words.
    pub(crate) fn draw(&self, scene: &Scene, out: &Path, extra: Option<String>) -> Result<()> {
        let mut pixels = Vec::new();
        ztrs_epo::Frames::render(self.frames, scene, &mut pixels)
            .map_err(|e| anyhow::anyhow!("scene {}: camera: {e}", scene.id))?;
        let (image, status) = ztrs_epo::frames::to_tensors(
            ztrs_epo::Frames::shape(self.frames),
            pixels,
            ztrs_model::ego_status(scene).to_vec(),
            self.model.device(),
        )?;
        let plan = self.model.plan(&image, &status, self.top.max(1))?;
        let vocabulary = self.model.vocabulary();
        let ego = scene.ego.current.pose;
        let poses = |k: usize| {
            to_global(
                &ego,
                &vocabulary.poses(k).map(|p| p.to_vec()).unwrap_or_default(),
            )
        };
        let (lo, hi) = plan
            .top
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
                (lo.min(c.score), hi.max(c.score))
            });
        let spread = (hi - lo).max(1e-12);
        let options = BevOptions::ego_view(self.size, self.size, 0.125);
        // The bird's-eye view with the candidates, each coloured by `score(candidate)` in 0..=1.
        let panel = |score: &dyn Fn(&ztrs_model::PlanCandidate) -> f64| {
            let overlay = Overlay {
                trajectories: plan
                    .top
                    .iter()
                    .map(|c| ScoredTrajectory {
                        poses: poses(c.index),
                        score: score(c) as f32,
                    })
                    .collect(),
            };
            render_bev(scene, &options, Some(&overlay))
                .with_context(|| format!("scene {}", scene.id))
        };
        let left = panel(&|c| (c.score - lo) / spread)?;
        let chosen = &plan.top[0];
        let heads: Vec<String> = SCORE_HEADS
            .iter()
            .zip(chosen.probabilities)
            .map(|(h, p)| format!("{} {p:.2}", h.to_uppercase()))
            .collect();
        let mut lines = vec![
            format!(
                "{}  t0 {:.1} s  {}  command {:?}  ego {:.1} m/s",
                scene.id,
                scene.source.t0_s,
                scene.source.group,
                scene.ego.command,
                scene.ego.current.vx.hypot(scene.ego.current.vy)
            ),
            format!(
                "LEFT: THE MODEL'S FUSED SCORE OF ITS {} BEST ENTRIES (RED {lo:.2} .. GREEN {hi:.2}); CHOSEN ENTRY {} (POLICY {:.3})",
                plan.top.len(),
                chosen.index,
                chosen.policy_probability
            ),
            format!("PREDICTED: {}", heads.join("  ")),
        ];
        let mut panels = vec![left];
        if let Some(table) = self.table {
            let block = table.position(&scene.id).with_context(|| {
                format!("{}: no row for scene {}", table.path().display(), scene.id)
            })?;
            let rewards = table.scene(block)?;
            let reward = |k: usize| rewards.value(Metric::Reward, k).unwrap_or(f64::NAN);
            panels.push(panel(&|c| reward(c.index).clamp(0.0, 1.0))?);
            let true_heads: Vec<String> = SCORE_HEADS
                .iter()
                .map(|h| {
                    let value = ztrs_epo::head_metric(h)
                        .and_then(|m| rewards.value(m, chosen.index))
                        .unwrap_or(f64::NAN);
                    format!("{} {value:.2}", h.to_uppercase())
                })
                .collect();
            let best = (0..vocabulary.len())
                .max_by(|&a, &b| reward(a).total_cmp(&reward(b)).then(b.cmp(&a)))
                .unwrap_or(0);
            lines.push(format!(
                "TRUE (TABLE): {}  REWARD {:.3} (BEST ENTRY {best}: {:.3})",
                true_heads.join("  "),
                reward(chosen.index),
                reward(best)
            ));
            lines.push(
                "RIGHT: THE SAME CANDIDATES COLOURED BY THEIR TABLE REWARD (RED 0 .. GREEN 1)"
                    .into(),
            );
        }
        lines.extend(extra);
        let words = Annotation {
            lines,
            keys: Vec::new(),
        };
        let refs: Vec<&ztrs_viz::Pixmap> = panels.iter().collect();
        let picture = ztrs_viz::side_by_side(&refs, 130, &words)?;
        save_png(&picture, out)?;
        Ok(())
    }
}

pub(crate) fn run(args: Args) -> Result<()> {
    crate::util::prepare_outputs(
        &[
            ("--dataset", &args.dataset),
            ("--checkpoint", &args.checkpoint),
        ],
        &[("--out", &args.out)],
    )?;
    let dataset = Dataset::load(&args.dataset)?;
    let scene = dataset.get(&args.id).with_context(|| {
        format!(
            "{}: no scene {} (cargo xtask show-scene --dataset {0} --list)",
            args.dataset.display(),
            args.id
        )
    })?;
    let model = Model::load(
        &args.checkpoint,
        Weights::Constant,
        &candle_core::Device::Cpu,
    )?;
    let frames =
        SensorFrames::for_checkpoint(args.sensor.as_deref(), &args.checkpoint, model.config())?;
    let table = args
        .table
        .as_ref()
        .map(|p| RewardTable::open(p, Verify::Header))
        .transpose()?;
    if let Some(table) = &table {
        check_table(table, &model, &args.checkpoint)?;
    }
    let pictures = PlanPictures {
        model: &model,
        frames: &frames,
        table: table.as_ref(),
        top: args.top,
        size: args.size,
    };
    pictures.draw(scene, &args.out, None)?;
    println!("wrote {}", args.out.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::util::testing::{fixture_dataset, root};

    #[test]
    fn pictures_are_deterministic_and_a_table_of_another_vocabulary_is_refused() {
        let mut dataset = fixture_dataset("ngsim/USA_Peach-4_4_T-1.xml.gz");
        let plan = ztrs_planner::plan(
            &dataset.entries()[0].scene,
            &ztrs_planner::PdmClosedConfig::navsim(),
        )
        .unwrap()
        .poses;
        dataset
            .set_reference_plan(0, ztrs_scene::Frame::Sample, Some(plan))
            .unwrap();
        let mut subset = Dataset::new();
        subset.push(dataset.entries()[0].clone()).unwrap();
        let scene = &subset.entries()[0].scene;
        let full =
            ztrs_vocab::Vocabulary::load_npy(&root().join("data-fixtures/vocab/navsim_8192.npy"))
                .unwrap();
        let vocabulary =
            ztrs_vocab::Vocabulary::new(full.trajectories().iter().step_by(128).copied().collect())
                .unwrap();
        let mut config =
            ztrs_model::ModelConfig::from_toml_file(&root().join("xtask/configs/model/tiny.toml"))
                .unwrap();
        config.vocab_size = vocabulary.len();
        let model = Model::new(&config, &vocabulary, 5, &candle_core::Device::Cpu)
            .unwrap()
            .to_constant()
            .unwrap();
        let frames =
            SensorFrames::for_model(&root().join("xtask/configs/sensor.toml"), model.config())
                .unwrap();
        let dir = std::env::temp_dir().join(format!("ztrs-show-plan-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // The camera a checkpoint records is the one it is evaluated with.
        let saved = dir.join("m.safetensors");
        model
            .save_with(&saved, &ztrs_epo::Frames::metadata(&frames))
            .unwrap();
        let recorded = SensorFrames::for_checkpoint(None, &saved, model.config()).unwrap();
        let draw = |f: &SensorFrames| {
            let mut v = Vec::new();
            ztrs_epo::Frames::render(f, scene, &mut v).unwrap();
            v
        };
        assert_eq!(draw(&recorded), draw(&frames));
        let table_path = dir.join("t.rwd");
        let hash = subset.content_hash().unwrap();
        let inputs = ztrs_rewards::Inputs {
            dataset: &subset,
            dataset_hash: &hash,
            vocabulary: &vocabulary,
        };
        let options = ztrs_rewards::Options {
            shard: ztrs_rewards::Shard::ALL,
            threads: 1,
            chunk_scenes: 1,
            comfort_encoding: ztrs_rewards::ComfortEncoding::FixedI32,
        };
        let _ = ztrs_rewards::precompute(&inputs, &table_path, &options, &|_| {}).unwrap();
        let table = RewardTable::open(&table_path, Verify::Full).unwrap();
        check_table(&table, &model, Path::new("model.safetensors")).unwrap();
        let pictures = PlanPictures {
            model: &model,
            frames: &frames,
            table: Some(&table),
            top: 16,
            size: 320,
        };
        let (a, b) = (dir.join("a.png"), dir.join("b.png"));
        pictures.draw(scene, &a, Some("EXTRA".into())).unwrap();
        pictures.draw(scene, &b, Some("EXTRA".into())).unwrap();
        let bytes = std::fs::read(&a).unwrap();
        assert!(bytes.len() > 10_000);
        assert_eq!(bytes, std::fs::read(&b).unwrap(), "the same picture twice");
        // Another vocabulary: refused with both hashes named.
        let other = ztrs_vocab::Vocabulary::new(vocabulary.trajectories()[1..].to_vec()).unwrap();
        let mut other_config = config.clone();
        other_config.vocab_size = other.len();
        let other_model = Model::new(&other_config, &other, 5, &candle_core::Device::Cpu).unwrap();
        let e = check_table(&table, &other_model, Path::new("other.safetensors"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("other.safetensors") && e.contains(other.content_hash()),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
