//! Unit tests of the stop-position report: the statistics, the summary of hand-made stops and egos, and
//! a run over the SinD fixture (report read back, Markdown, plot series).

use super::*;
use ztrs_scene::LightState;

fn event(file: &str, turn: TurnDirection, position_m: f64, at_red: bool) -> StopEvent {
    StopEvent {
        file: file.into(),
        map: "junction".into(),
        object_id: "7".into(),
        tick: 10,
        end_tick: 60,
        approach_lane_id: "a".into(),
        connector_id: "c".into(),
        turn,
        connector_taken: true,
        at_red,
        light_at_rest: LightState::Red,
        position_m,
        rest_position_m: position_m,
        inside_connector: position_m > 3.0,
        red_end_tick: Some(50),
        move_off_tick: Some(61),
        arrived: true,
        entry_tick: None,
        light_at_entry: None,
    }
}

fn ego(id: &str, first_red_frame: usize, past_m: f64) -> EgoOverRed {
    EgoOverRed {
        scene_id: id.into(),
        file: "f.xml".into(),
        connector_id: "c".into(),
        turn: TurnDirection::Left,
        first_red_frame,
        front_bumper_past_start_m: past_m,
    }
}

#[test]
fn stats_take_the_finite_values() {
    let s = Stats::of([3.0, f64::NAN, 1.0, 2.0, f64::INFINITY, 4.0]);
    assert_eq!(s.count, 4);
    assert_eq!((s.p50, s.max), (Some(2.5), Some(4.0)));
    assert!((s.p95.unwrap_or(f64::NAN) - 3.85).abs() < 1e-12);
    assert_eq!(Stats::of([]), Stats::default());
}

/// Stationary stops are counted and left out; stops are keyed by light and place; egos over red at
/// frame 0 are counted by how far they are past the start, later reds apart.
#[test]
fn the_summary_counts_as_the_module_doc_says() {
    let mut stationary = event("f.xml", TurnDirection::Straight, -1.0, true);
    stationary.arrived = false;
    stationary.move_off_tick = None;
    let mut inside = event("f.xml", TurnDirection::Left, 5.0, true);
    inside.light_at_entry = Some(LightState::Green);
    let results = vec![FileResult {
        file: "f.xml".into(),
        geometry: "g1".into(),
        events: vec![
            stationary,
            event("f.xml", TurnDirection::Straight, -0.5, true),
            event("f.xml", TurnDirection::Straight, -1.5, true),
            event("f.xml", TurnDirection::Right, -4.0, false),
            inside,
        ],
        scenes: 4,
        over_red: vec![ego("s1", 0, 0.4), ego("s2", 0, 3.5), ego("s3", 5, 1.0)],
    }];
    let report = summarise(StopSettings::sind_evidence(), FILE_STARTS, 1, results);
    assert_eq!(report.stationary_whole_track, 1);
    let stops: Vec<_> = report.stops.iter().map(|(k, n)| (k.as_str(), *n)).collect();
    assert_eq!(
        stops,
        [
            ("not-red/at-start", 1),
            ("red/at-start", 2),
            ("red/inside-connector", 1)
        ]
    );
    assert_eq!(report.at_start.count, 2);
    assert_eq!(report.at_start_by_turn["straight"].max, Some(-0.5));
    assert_eq!(report.inside_connector["left/red"], 1);
    assert_eq!(report.inside_connector_red_by_light_at_entry["green"], 1);
    // Both front-of-queue red stops moved off 1.1 s after the end of red.
    assert_eq!(report.move_off_after_red_end_s.count, 2);
    assert!((report.move_off_after_red_end_s.p50.unwrap_or(0.0) - 1.1).abs() < 1e-9);
    assert_eq!(report.maps.len(), 1);
    assert_eq!(report.maps[0].approaches[0].inside_connector, 1);
    assert_eq!(
        (report.scenes_ego_over_red, report.scenes_ego_over_later_red),
        (2, 1)
    );
    assert_eq!(report.ego_over_red_share, 0.5);
    assert_eq!(report.scenes_ego_over_red_at_start, 1, "within 3 m");
    assert_eq!(report.scenes_ego_over_red_within["0.5"], 1);
    assert_eq!(report.scenes_ego_over_red_within["4.0"], 2);
    assert_eq!(report.events.len(), 3, "the red stops that are left");

    let stops_plot = report.stops_plot();
    assert!(
        stops_plot.title.contains("3 stops")
            && stops_plot.title.ends_with("stop lines of the files")
    );
    let labels: Vec<_> = stops_plot.series.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(
        labels,
        ["straight turn", "left turn"],
        "turns without values are left out"
    );
    let ego_plot = report.ego_plot();
    assert_eq!(ego_plot.series.len(), 1);
    assert_eq!(ego_plot.series[0].values, [0.4, 3.5]);
    assert!(ego_plot.title.contains("2 / 4 scenes"));

    let md = report.to_string();
    assert!(md.starts_with("# Stop positions at red\n\n1 files, settings StopSettings {"));
    assert!(
        md.contains("| all | 2 | -1.45 | -1.00 | -0.55 | -0.51 | -0.50 |\n"),
        "{md}"
    );
    assert!(
        md.contains("Red at t0: 2 of 4 scenes with scorable lights (50.00 %)"),
        "{md}"
    );
    assert!(
        md.ends_with("| front bumper past start (m) | 2 | 0.56 | 1.95 | 3.34 | 3.47 | 3.50 |\n"),
        "{md}"
    );
}

/// The SinD fixture measured with and without its stop-line table: the report reads back from its
/// JSON, and the plots hold every stop and every ego over red at t0.
#[test]
fn a_run_over_the_sind_fixture_reads_back() {
    let root = ztrs_testkit::repo_root();
    let mut options = StopReportOptions {
        commonroad: vec![root.join("data-fixtures/commonroad/sind")],
        config: root.join("xtask/configs/import.toml"),
        settings: StopSettings::sind_evidence(),
        unshifted: false,
    };
    let report = run(&options, &ztrs_scene::Silent).unwrap();
    assert_eq!(
        (report.files, report.connector_starts.as_str()),
        (1, MOVED_STARTS)
    );
    assert!(report.at_start.count > 0 && report.scenes > 0, "{report:?}");
    let json = serde_json::to_string_pretty(&report).unwrap();
    assert_eq!(serde_json::from_str::<StopReport>(&json).unwrap(), report);
    let plotted: usize = report
        .stops_plot()
        .series
        .iter()
        .map(|s| s.values.len())
        .sum();
    assert_eq!(plotted, report.events.len());
    let egos: usize = report
        .ego_plot()
        .series
        .iter()
        .map(|s| s.values.len())
        .sum();
    assert_eq!(egos, report.scenes_ego_over_red);
    assert!(report.stops_plot().title.ends_with(", moved stop lines"));

    options.unshifted = true;
    let unshifted = run(&options, &ztrs_scene::Silent).unwrap();
    assert_eq!(unshifted.connector_starts, FILE_STARTS);
    assert_eq!(
        unshifted.stops.values().sum::<usize>(),
        report.stops.values().sum::<usize>()
    );
    assert!(
        unshifted.at_start.max > report.at_start.max,
        "the table moves the starts forward: {:?} vs {:?}",
        unshifted.at_start,
        report.at_start
    );
}
