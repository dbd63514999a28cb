//! Long-tail scenes made from real ones (the analogue of NAVSIM's navhard): a hazard inserted into a
//! recorded scene, and the follow-up scenes that two-stage scoring needs.
//!
//! [`generate`] takes a dataset of recorded scenes and, for every `stride`-th entry, draws a kind from
//! the config's mix with a generator seeded by the seed and the scene id (so the result does not depend
//! on the order or the thread count), places the hazard ([`hazard`]: its kinds, constants and checks),
//! and adds:
//! - the **stage-1** scene `lt-<kind>-<base id>`: the base key cut from the same recording with a
//!   [`RecordingEdit`] that adds the hazard's tracks and hides the recorded objects that would meet
//!   them, with PDM-Closed's reference plan (planned on the new scene, so it sees the hazard);
//! - its **stage-2** scenes `<stage-1 id>/s2-<k>` ([`followup`]): 4 s later, from each perturbation of
//!   the config around the stage-1 endpoint, with a synthetic ego and the recorded ego hidden.
//!
//! The recordings are shared with the base dataset; an entry stores only its key and edit. Each edit's
//! `note` is the entry's [`LongtailRecord`] (JSON): kind, stage, base scene, inserted and hidden object
//! ids, drawn parameters and the perturbation, so that reports can split by kind and
//! [`two_stage_groups`] can rebuild the stage-1 → stage-2 mapping from the dataset alone. Base scenes
//! where no placement is possible are counted skips with a reason ([`Skip`]).
//!
//! [`command`] is the body of `cargo xtask make-longtail`: [`generate`] with progress, and the dataset
//! written with its summary (`.summary.json`, `.summary.md`) beside it.
//!
//! What this crate does not do: score (that is `ztrs-eval`), plan the follow-up frames' reference plans
//! (the caller fills every missing one, as for any dataset), or read data files other than its TOML
//! (it writes the dataset and the summary it makes).

pub mod command;
pub mod config;
pub mod error;
pub mod followup;
pub mod geometry;
pub mod hazard;

pub use config::{Anchor, LongtailConfig};
pub use error::{Error, Result};
pub use hazard::{Kind, Skip};

use followup::{AnchorPath, STAGE2_OFFSET_TICKS, start_is_free, synthetic_ego};
use hazard::{Context, Placement, place};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;
use ztrs_eval::TwoStageGroup;
use ztrs_planner::PdmClosedConfig;
use ztrs_scene::rng::SplitMix64;
use ztrs_scene::{
    Dataset, EntryOrigin, FrameKey, PREVIOUS_TICKS, Pose, Recording, RecordingEdit, SceneKey,
};
use ztrs_scene::{DrivableArea, PolylineFrame};

/// The version of [`LongtailRecord`] this build writes.
pub const RECORD_VERSION: u32 = 1;

/// Which stage an entry belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Stage {
    /// The long-tail scene itself.
    Stage1,
    /// A follow-up scene 4 s later.
    Stage2,
}

/// What a long-tail entry is: stored as JSON in its edit's `note`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LongtailRecord {
    /// [`RECORD_VERSION`].
    pub version: u32,
    /// The hazard.
    pub kind: Kind,
    /// The stage.
    pub stage: Stage,
    /// The id of the recorded scene it was made from.
    pub base_scene: String,
    /// For stage 2, the stage-1 scene's id.
    pub parent: Option<String>,
    /// Ids of the inserted objects (the hazard's; a follow-up's synthetic ego is not one).
    pub inserted: Vec<String>,
    /// Ids of the recorded objects hidden because the hazard meets them.
    pub hidden: Vec<String>,
    /// The hazard's drawn parameters.
    pub parameters: BTreeMap<String, f64>,
    /// For stage 2: [left offset m, heading change rad, speed factor].
    pub perturbation: Option<[f64; 3]>,
}

impl LongtailRecord {
    /// The record of entry `index`, if its edit carries one.
    ///
    /// # Errors
    /// [`Error::Record`] when an edit's note is not a record.
    pub fn of(dataset: &Dataset, index: usize) -> Result<Option<LongtailRecord>> {
        let Some(EntryOrigin::Recording {
            edit: Some(edit), ..
        }) = dataset.origin(index)
        else {
            return Ok(None);
        };
        let id = &dataset.entries()[index].scene.id;
        let record: LongtailRecord =
            serde_json::from_str(&edit.note).map_err(|e| Error::Record {
                scene_id: id.clone(),
                reason: e.to_string(),
            })?;
        if record.version != RECORD_VERSION {
            return Err(Error::Record {
                scene_id: id.clone(),
                reason: format!(
                    "record version {}, this build reads {RECORD_VERSION}",
                    record.version
                ),
            });
        }
        Ok(Some(record))
    }
}

/// The stage-1 → stage-2 mapping of a long-tail dataset, in dataset order of the stage-1 entries.
///
/// # Errors
/// [`Error::Record`] for a record that does not parse or a stage-2 entry whose parent is missing.
pub fn two_stage_groups(dataset: &Dataset) -> Result<Vec<TwoStageGroup>> {
    let mut groups: Vec<TwoStageGroup> = Vec::new();
    let mut by_id: BTreeMap<String, usize> = BTreeMap::new();
    let mut followers: Vec<(usize, String)> = Vec::new();
    for i in 0..dataset.len() {
        let Some(record) = LongtailRecord::of(dataset, i)? else {
            continue;
        };
        match record.stage {
            Stage::Stage1 => {
                let _ = by_id.insert(dataset.entries()[i].scene.id.clone(), groups.len());
                groups.push(TwoStageGroup {
                    kind: record.kind.name().to_string(),
                    stage1: i,
                    stage2: Vec::new(),
                });
            }
            Stage::Stage2 => {
                let parent = record.parent.ok_or_else(|| Error::Record {
                    scene_id: dataset.entries()[i].scene.id.clone(),
                    reason: "a stage-2 record without a parent".into(),
                })?;
                followers.push((i, parent));
            }
        }
    }
    for (i, parent) in followers {
        let g = *by_id.get(&parent).ok_or_else(|| Error::Record {
            scene_id: dataset.entries()[i].scene.id.clone(),
            reason: format!("parent {parent} is not a stage-1 entry of the dataset"),
        })?;
        groups[g].stage2.push(i);
    }
    Ok(groups)
}

/// What [`generate`] made and skipped.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LongtailSummary {
    /// Base entries tried.
    pub tried: usize,
    /// Stage-1 scenes per kind.
    pub made: BTreeMap<String, usize>,
    /// Stage-2 scenes per kind.
    pub stage2: BTreeMap<String, usize>,
    /// Follow-up starts dropped because they were not free.
    pub stage2_dropped: usize,
    /// Recorded objects hidden, per kind.
    pub hidden: BTreeMap<String, usize>,
    /// Skips per kind, then per reason.
    pub skipped: BTreeMap<String, BTreeMap<String, usize>>,
}

/// A long-tail dataset and its summary.
pub struct Generated {
    /// Stage-1 and stage-2 entries, each group's stage 2 right after its stage 1.
    pub dataset: Dataset,
    /// Counts.
    pub summary: LongtailSummary,
}

struct Made {
    kind: Kind,
    recording: usize,
    stage1: (SceneKey, RecordingEdit, Vec<Pose>),
    stage2: Vec<(SceneKey, RecordingEdit)>,
    dropped: usize,
    hidden: usize,
}

fn scene_seed(seed: u64, id: &str) -> u64 {
    // FNV-1a of the id, mixed with the seed through SplitMix64.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in id.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    SplitMix64::new(seed ^ h).next_u64()
}

fn record_json(record: &LongtailRecord) -> String {
    serde_json::to_string(record).unwrap_or_default()
}

/// One base entry (module doc).
fn make_one(
    base: &Dataset,
    index: usize,
    config: &LongtailConfig,
    planner: &PdmClosedConfig,
    seed: u64,
) -> std::result::Result<Made, (Kind, Skip)> {
    let entry = &base.entries()[index];
    let mut rng = SplitMix64::new(scene_seed(seed, &entry.scene.id));
    let kind = config.pick(rng.next_f64());
    let skip = |s: Skip| (kind, s);
    let Some(EntryOrigin::Recording {
        recording: r,
        key,
        edit: None,
    }) = base.origin(index)
    else {
        return Err(skip(Skip::NotFromRecording));
    };
    if key.previous.is_none() {
        return Err(skip(Skip::NoPreviousFrame));
    }
    let recording: &Arc<Recording> = &base.recordings()[*r];
    let scene = &entry.scene;
    let v = scene.ego.current.vx;
    if v < config.scenes.min_ego_speed_mps {
        return Err(skip(Skip::EgoTooSlow));
    }
    let frame = PolylineFrame::new(&scene.route.centerline).ok_or(skip(Skip::NoRoute))?;
    let front = scene
        .ego
        .current
        .pose
        .offset(scene.ego.vehicle.front_length, 0.0);
    let (s_front, _) = frame.project(front);
    let drivable = DrivableArea::new(scene.map.as_ref());
    let ctx = Context {
        scene,
        recording,
        t0_tick: key.scene.t0_tick,
        ego: key.ego,
        frame,
        s_front,
        v,
        max_hidden: config.scenes.max_hidden,
        drivable: &drivable,
    };
    let Placement {
        objects,
        hidden,
        parameters,
    } = place(kind, &ctx, &mut rng).map_err(skip)?;
    let inserted: Vec<String> = objects.iter().map(|o| o.id.clone()).collect();
    let hidden_ids: Vec<String> = hidden
        .iter()
        .map(|&j| recording.objects[j as usize].id.clone())
        .collect();
    let stage1_id = format!("lt-{}-{}", kind.name(), scene.id);
    let record = LongtailRecord {
        version: RECORD_VERSION,
        kind,
        stage: Stage::Stage1,
        base_scene: scene.id.clone(),
        parent: None,
        inserted: inserted.clone(),
        hidden: hidden_ids.clone(),
        parameters: parameters.clone(),
        perturbation: None,
    };
    let edit = RecordingEdit {
        added: objects.clone(),
        hidden: hidden.clone(),
        synthetic_ego: false,
        note: record_json(&record),
    };
    let mut key1 = key.clone();
    key1.scene.id.clone_from(&stage1_id);
    if let Some(p) = key1.previous.as_mut() {
        p.id = format!("{stage1_id}/prev");
    }
    let (stage1_scene, _) = recording
        .cut_pair_with(&key1, Some(&edit))
        .map_err(|_| skip(Skip::NoReferencePlan))?;
    let plan = ztrs_planner::plan(&stage1_scene, planner)
        .map_err(|_| skip(Skip::NoReferencePlan))?
        .poses;
    let path = match config.stage2.anchor {
        Anchor::Reference => AnchorPath::from_plan(&plan),
        Anchor::Human => AnchorPath::from_human(&stage1_scene),
    }
    .ok_or(skip(Skip::NoFollowUpStart))?;
    let base_ego = &recording.objects[key.ego as usize];
    let t0 = key.scene.t0_tick;
    let t2 = t0 + STAGE2_OFFSET_TICKS;
    let mut stage2 = Vec::new();
    let mut dropped = 0;
    for (k, perturbation) in config.stage2.perturbations().into_iter().enumerate() {
        let id = format!("{stage1_id}/s2-{k:02}");
        let ego = synthetic_ego(
            recording,
            base_ego,
            &path,
            perturbation,
            t0,
            format!("lt-ego-{k:02}"),
        );
        let hidden_now: Vec<u32> = hidden
            .iter()
            .copied()
            .chain(std::iter::once(key.ego))
            .collect();
        let others = recording
            .objects
            .iter()
            .enumerate()
            .filter(|(j, _)| !hidden_now.contains(&(*j as u32)))
            .map(|(_, o)| o)
            .chain(objects.iter());
        if !start_is_free(&stage1_scene, &drivable, &ego, recording, others, t2) {
            dropped += 1;
            continue;
        }
        let ego_index = (recording.objects.len() + objects.len()) as u32;
        let mut added = objects.clone();
        added.push(ego);
        let record = LongtailRecord {
            version: RECORD_VERSION,
            kind,
            stage: Stage::Stage2,
            base_scene: scene.id.clone(),
            parent: Some(stage1_id.clone()),
            inserted: inserted.clone(),
            hidden: hidden_ids.clone(),
            parameters: parameters.clone(),
            perturbation: Some(perturbation),
        };
        let edit = RecordingEdit {
            added,
            hidden: hidden_now,
            synthetic_ego: true,
            note: record_json(&record),
        };
        let key2 = SceneKey {
            ego: ego_index,
            scene: FrameKey {
                id: id.clone(),
                t0_tick: t2,
                route: key.scene.route.clone(),
                command: key.scene.command,
            },
            previous: Some(FrameKey {
                id: format!("{id}/prev"),
                t0_tick: t2 - PREVIOUS_TICKS,
                route: key.scene.route.clone(),
                command: key.scene.command,
            }),
        };
        if recording.cut_pair_with(&key2, Some(&edit)).is_err() {
            dropped += 1;
            continue;
        }
        stage2.push((key2, edit));
    }
    if stage2.is_empty() {
        return Err(skip(Skip::NoFollowUpStart));
    }
    Ok(Made {
        kind,
        recording: *r,
        stage1: (key1, edit, plan),
        stage2,
        dropped,
        hidden: hidden.len(),
    })
}

/// Makes the long-tail dataset of the entries of `base` at `indices` (module doc; every `stride`-th of
/// them), deterministic for a seed; base entries are tried in parallel on the current rayon pool and
/// added in the order of `indices`.
///
/// # Errors
/// [`Error::Scene`] when an entry the generator checked cannot be stored (a bug, not a skip).
pub fn generate(
    base: &Dataset,
    indices: &[usize],
    config: &LongtailConfig,
    planner: &PdmClosedConfig,
    seed: u64,
    on_entry: &(dyn Fn() + Sync),
) -> Result<Generated> {
    let tried: Vec<usize> = indices
        .iter()
        .copied()
        .filter(|&i| i < base.len())
        .step_by(config.scenes.stride)
        .collect();
    let outcomes: Vec<std::result::Result<Made, (Kind, Skip)>> = tried
        .par_iter()
        .map(|&i| {
            let outcome = make_one(base, i, config, planner, seed);
            on_entry();
            outcome
        })
        .collect();
    let mut dataset = Dataset::new();
    let mut summary = LongtailSummary {
        tried: tried.len(),
        ..LongtailSummary::default()
    };
    let mut recordings: BTreeMap<usize, usize> = BTreeMap::new();
    let mut made_total = 0;
    for outcome in outcomes {
        let made = match outcome {
            Ok(made) => made,
            Err((kind, skip)) => {
                *summary
                    .skipped
                    .entry(kind.name().into())
                    .or_default()
                    .entry(skip.name().into())
                    .or_default() += 1;
                continue;
            }
        };
        if config.scenes.max_scenes > 0 && made_total >= config.scenes.max_scenes {
            break;
        }
        made_total += 1;
        let r = match recordings.get(&made.recording) {
            Some(&r) => r,
            None => {
                let r = dataset.add_recording(Arc::clone(&base.recordings()[made.recording]))?;
                let _ = recordings.insert(made.recording, r);
                r
            }
        };
        let name = made.kind.name().to_string();
        let (key1, edit1, plan) = made.stage1;
        dataset.push_edited(r, key1, edit1)?;
        dataset.set_reference_plan(dataset.len() - 1, ztrs_scene::Frame::Sample, Some(plan))?;
        *summary.made.entry(name.clone()).or_default() += 1;
        *summary.stage2.entry(name.clone()).or_default() += made.stage2.len();
        *summary.hidden.entry(name).or_default() += made.hidden;
        summary.stage2_dropped += made.dropped;
        for (key, edit) in made.stage2 {
            dataset.push_edited(r, key, edit)?;
        }
    }
    Ok(Generated { dataset, summary })
}

#[cfg(test)]
mod tests;
