//! Every library crate's example (`crates/<crate>/examples/<name>.rs`, the code its README shows),
//! compiled into this test and run: what a newcomer copies from a README builds and works. Each example
//! keeps `pub fn main` for this; `cargo run -p <crate> --example <name>` runs it alone.

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-agent/examples/shipped_model_plans.rs"]
mod shipped_model_plans;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-bench/examples/bench_inputs.rs"]
mod bench_inputs;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-closedloop/examples/drive_episode.rs"]
mod drive_episode;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-conformance/examples/read_case.rs"]
mod read_case;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-epdms/examples/score_trajectories.rs"]
mod score_trajectories;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-epo/examples/epo_loss.rs"]
mod epo_loss;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-eval/examples/evaluate_planner.rs"]
mod evaluate_planner;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-fuzz/examples/fuzz_targets.rs"]
mod fuzz_targets;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-import/examples/import_fixtures.rs"]
mod import_fixtures;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-longtail/examples/insert_hazard.rs"]
mod insert_hazard;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-model/examples/plan_one_frame.rs"]
mod plan_one_frame;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-pipeline/examples/fixture_commands.rs"]
mod fixture_commands;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-planner/examples/plan_red_light.rs"]
mod plan_red_light;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-render/examples/render_sensors.rs"]
mod render_sensors;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-report/examples/compare_reports.rs"]
mod compare_reports;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-rewards/examples/reward_table.rs"]
mod reward_table;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-scene/examples/build_scene.rs"]
mod build_scene;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-testkit/examples/fixture_paths.rs"]
mod fixture_paths;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-viz/examples/draw_scene.rs"]
mod draw_scene;

#[allow(unreachable_pub)]
#[path = "../../crates/ztrs-vocab/examples/vocabulary_kmeans.rs"]
mod vocabulary_kmeans;

#[test]
fn agent_example_runs() {
    shipped_model_plans::main().unwrap();
}

#[test]
fn bench_example_runs() {
    bench_inputs::main().unwrap();
}

#[test]
fn closedloop_example_runs() {
    drive_episode::main().unwrap();
}

#[test]
fn conformance_example_runs() {
    read_case::main().unwrap();
}

#[test]
fn epdms_example_runs() {
    score_trajectories::main().unwrap();
}

#[test]
fn epo_example_runs() {
    epo_loss::main().unwrap();
}

#[test]
fn eval_example_runs() {
    evaluate_planner::main().unwrap();
}

#[test]
fn fuzz_example_runs() {
    fuzz_targets::main().unwrap();
}

#[test]
fn import_example_runs() {
    import_fixtures::main().unwrap();
}

#[test]
fn longtail_example_runs() {
    insert_hazard::main().unwrap();
}

#[test]
fn model_example_runs() {
    plan_one_frame::main().unwrap();
}

#[test]
fn pipeline_example_runs() {
    fixture_commands::main().unwrap();
}

#[test]
fn planner_example_runs() {
    plan_red_light::main().unwrap();
}

#[test]
fn render_example_runs() {
    render_sensors::main().unwrap();
}

#[test]
fn report_example_runs() {
    compare_reports::main().unwrap();
}

#[test]
fn rewards_example_runs() {
    reward_table::main().unwrap();
}

#[test]
fn scene_example_runs() {
    build_scene::main().unwrap();
}

#[test]
fn testkit_example_runs() {
    fixture_paths::main().unwrap();
}

#[test]
fn viz_example_runs() {
    draw_scene::main().unwrap();
}

#[test]
fn vocab_example_runs() {
    vocabulary_kmeans::main().unwrap();
}
