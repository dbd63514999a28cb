//! PDM-Closed on every fixture frame: the checked-in settings are NAVSIM's, every frame plans, plans
//! are deterministic and start at the ego's projection on their path, and as a planner PDM-Closed
//! beats constant velocity.

use ztrs_epdms::score::{HumanFilter, ProgressMode, ScoreConfig, Scorer};
use ztrs_planner::PdmClosedConfig;
use ztrs_scene::{Pose, Scene};
use ztrs_testkit::repo_root;

fn checked_in_config() -> PdmClosedConfig {
    let text = std::fs::read_to_string(repo_root().join("xtask/configs/pdm-closed.toml")).unwrap();
    toml::from_str(&text).unwrap()
}

/// The pdm_score (evaluation mode, no human filter) of a local plan, with `reference` as proposal 0.
fn pdm_score(scene: &Scene, reference: &[Pose], plan: &[Pose]) -> f64 {
    let config = ScoreConfig {
        progress_mode: ProgressMode::Evaluation,
        human_filter: HumanFilter::Off,
        keep_states: false,
        keep_comfort_series: false,
    };
    let batch = Scorer::new(scene)
        .unwrap()
        .score_batch(reference, &[plan], &config)
        .unwrap();
    batch.proposals[0].pdm_score
}

#[test]
fn the_checked_in_planner_settings_are_navsims() {
    assert_eq!(checked_in_config(), PdmClosedConfig::navsim());
}

#[test]
fn every_fixture_frame_plans_and_pdm_closed_beats_constant_velocity() {
    let dataset = super::pipeline::import_all();
    let config = checked_in_config();
    let (mut pdm_total, mut cv_total, mut n) = (0.0, 0.0, 0);
    for entry in dataset.entries() {
        for scene in std::iter::once(&entry.scene).chain(entry.previous.as_ref()) {
            let plan = ztrs_planner::plan(scene, &config).unwrap();
            assert_eq!(plan.poses.len(), 51, "{}", scene.id);
            assert!(plan.poses.iter().all(Pose::is_finite), "{}", scene.id);
            // Pose 0 is the ego's projection on the winning path (NAVSIM's convention).
            let ego = scene.ego.current.pose;
            let reach = plan.speed_limit_mps * 5.0 + scene.ego.vehicle.length() + 10.0;
            let centre = ztrs_planner::Path::route_centerline(scene, reach).unwrap();
            let offset = config.lateral_offset_of(plan.proposal_index).unwrap();
            let path = if offset == 0.0 {
                centre
            } else {
                centre.offset(offset)
            };
            let on_path = path.interpolate(path.project_heading_aware([ego.x, ego.y], ego.heading));
            assert_eq!(plan.poses[0], on_path, "{}", scene.id);
            assert_eq!(plan, ztrs_planner::plan(scene, &config).unwrap());
        }
        let scene = &entry.scene;
        let reference = ztrs_planner::plan(scene, &config).unwrap().poses;
        let local: Vec<Pose> = reference[1..41]
            .iter()
            .map(|p| scene.ego.current.pose.to_local_pose(p))
            .collect();
        let v = scene.ego.current.vx;
        let cv: Vec<Pose> = (1..=40)
            .map(|k| Pose::new(v * 0.1 * f64::from(k), 0.0, 0.0))
            .collect();
        pdm_total += pdm_score(scene, &reference, &local);
        cv_total += pdm_score(scene, &reference, &cv);
        n += 1;
    }
    let (pdm, cv) = (pdm_total / n as f64, cv_total / n as f64);
    assert!(
        pdm > cv + 0.03,
        "PDM-Closed {pdm:.4} vs constant velocity {cv:.4}"
    );
}
