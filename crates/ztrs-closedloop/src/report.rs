//! The tables of a closed-loop run: the means over episodes ([`ClosedLoopSummary`]), overall and per
//! data group ([`ClosedLoopReport`]), the JSON document a run writes ([`RunReport`]: the report with the
//! episode length and the wall-clock seconds; its `Display` is what the driver prints) and one CSV line
//! per episode ([`EpisodeRow`], [`episodes_csv`], read back by [`EpisodeRow::parse_csv`]). Only text and
//! types: the caller writes the files.

use crate::{End, EpisodeResult, Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Means over episodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoopSummary {
    /// Episodes.
    pub episodes: usize,
    /// Mean HD-Score.
    pub hd_score: f64,
    /// Mean route completion.
    pub route_completion: f64,
    /// Share of episodes that ended in an at-fault collision.
    pub collision_rate: f64,
    /// Share of episodes that ended in any collision.
    pub any_collision_rate: f64,
    /// Share of episodes that ended off road.
    pub offroad_rate: f64,
    /// Share of episodes that ended without a plan.
    pub no_plan_rate: f64,
    /// Means of the key frames' NC, DAC, TTC and comfort (per episode, then over episodes).
    pub nc: f64,
    /// DAC.
    pub dac: f64,
    /// TTC.
    pub ttc: f64,
    /// Comfort.
    pub comfort: f64,
    /// Mean seconds driven against the route.
    pub wrong_way_s: f64,
}

impl ClosedLoopSummary {
    /// The summary of `episodes`.
    pub fn of<'a>(episodes: impl Iterator<Item = &'a EpisodeResult> + Clone) -> ClosedLoopSummary {
        let n = episodes.clone().count();
        let mean = |f: &dyn Fn(&EpisodeResult) -> f64| {
            if n == 0 {
                f64::NAN
            } else {
                episodes.clone().map(f).sum::<f64>() / n as f64
            }
        };
        let share = |f: &dyn Fn(&End) -> bool| mean(&|e| f64::from(u8::from(f(&e.end))));
        ClosedLoopSummary {
            episodes: n,
            hd_score: mean(&|e| e.hd_score),
            route_completion: mean(&|e| e.route_completion),
            collision_rate: share(&|e| matches!(e, End::Collision { at_fault: true, .. })),
            any_collision_rate: share(&|e| matches!(e, End::Collision { .. })),
            offroad_rate: share(&|e| matches!(e, End::OffRoad { .. })),
            no_plan_rate: share(&|e| matches!(e, End::NoPlan { .. })),
            nc: mean(&|e| e.nc),
            dac: mean(&|e| e.dac),
            ttc: mean(&|e| e.ttc),
            comfort: mean(&|e| e.comfort),
            wrong_way_s: mean(&|e| e.wrong_way_s),
        }
    }
}

/// A closed-loop report: overall and per data group.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoopReport {
    /// The planner's name.
    pub planner: String,
    /// The dataset, as the caller names it.
    pub dataset: String,
    /// `log-replay` or `idm`.
    pub agents: String,
    /// Over every episode.
    #[serde(flatten)]
    pub overall: ClosedLoopSummary,
    /// Per data group.
    pub groups: BTreeMap<String, ClosedLoopSummary>,
}

impl ClosedLoopReport {
    /// The report of `episodes`.
    pub fn new(planner: &str, dataset: &str, agents: &str, episodes: &[EpisodeResult]) -> Self {
        let groups: std::collections::BTreeSet<&str> =
            episodes.iter().map(|e| e.group.as_str()).collect();
        ClosedLoopReport {
            planner: planner.into(),
            dataset: dataset.into(),
            agents: agents.into(),
            overall: ClosedLoopSummary::of(episodes.iter()),
            groups: groups
                .into_iter()
                .map(|g| {
                    (
                        g.to_string(),
                        ClosedLoopSummary::of(episodes.iter().filter(move |e| e.group == g)),
                    )
                })
                .collect(),
        }
    }
}

/// The JSON document of a closed-loop run: the report, then the episode length asked for and the
/// wall-clock seconds the episodes took (the one number that differs between two runs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    /// Overall and per group.
    #[serde(flatten)]
    pub report: ClosedLoopReport,
    /// The longest episode asked for, s.
    pub duration_s: f64,
    /// Wall-clock seconds of the episodes.
    pub seconds: f64,
}

impl std::fmt::Display for RunReport {
    /// One line overall (planner, traffic, episodes, seconds, HD-Score, route completion and the ends),
    /// then one per data group.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = &self.report;
        let o = &r.overall;
        write!(
            f,
            "{} ({} agents): {} episodes in {:.1} s; HD-Score {:.4}, route completion {:.3}, \
             at-fault collisions {:.3}, any collision {:.3}, off road {:.3}, no plan {:.3}",
            r.planner,
            r.agents,
            o.episodes,
            self.seconds,
            o.hd_score,
            o.route_completion,
            o.collision_rate,
            o.any_collision_rate,
            o.offroad_rate,
            o.no_plan_rate
        )?;
        for (g, s) in &r.groups {
            write!(
                f,
                "\n  {g:<8} {:>4} episodes  HD {:.4}  RC {:.3}  collisions {:.3}  off road {:.3}",
                s.episodes, s.hd_score, s.route_completion, s.collision_rate, s.offroad_rate
            )?;
        }
        Ok(())
    }
}

impl End {
    /// The `end` column of [`episodes_csv`]: `completed`, `collision-at-fault-<id>`,
    /// `collision-not-at-fault-<id>`, `off-road` or `no-plan`.
    pub fn label(&self) -> String {
        match self {
            End::Completed => "completed".to_string(),
            End::Collision { at_fault, with, .. } => {
                let fault = if *at_fault {
                    "at-fault"
                } else {
                    "not-at-fault"
                };
                format!("collision-{fault}-{with}")
            }
            End::OffRoad { .. } => "off-road".to_string(),
            End::NoPlan { .. } => "no-plan".to_string(),
        }
    }
}

/// One line of [`episodes_csv`]: an episode's end and scores, at the precision the CSV keeps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRow {
    /// The episode (its key's scene id).
    pub id: String,
    /// The recording's data group.
    pub group: String,
    /// How it ended ([`End::label`]).
    pub end: String,
    /// Simulated ticks.
    pub ticks: usize,
    /// Route completion (6 decimals).
    pub route_completion: f64,
    /// HD-Score (6 decimals).
    pub hd_score: f64,
    /// Mean NC over key frames (4 decimals).
    pub nc: f64,
    /// Mean DAC (4 decimals).
    pub dac: f64,
    /// Mean TTC (4 decimals).
    pub ttc: f64,
    /// Mean comfort (4 decimals).
    pub comfort: f64,
    /// Seconds against the route's direction (1 decimal).
    pub wrong_way_s: f64,
}

impl EpisodeRow {
    /// The CSV's first line.
    pub const CSV_HEADER: &'static str =
        "id,group,end,ticks,route_completion,hd_score,nc,dac,ttc,comfort,wrong_way_s";

    /// The row of `episode`.
    pub fn of(episode: &EpisodeResult) -> EpisodeRow {
        EpisodeRow {
            id: episode.id.clone(),
            group: episode.group.clone(),
            end: episode.end.label(),
            ticks: episode.ticks,
            route_completion: episode.route_completion,
            hd_score: episode.hd_score,
            nc: episode.nc,
            dac: episode.dac,
            ttc: episode.ttc,
            comfort: episode.comfort,
            wrong_way_s: episode.wrong_way_s,
        }
    }

    /// The row as one CSV line (no newline), the numbers at the precision of the field docs.
    pub fn csv_line(&self) -> String {
        format!(
            "{},{},{},{},{:.6},{:.6},{:.4},{:.4},{:.4},{:.4},{:.1}",
            self.id,
            self.group,
            self.end,
            self.ticks,
            self.route_completion,
            self.hd_score,
            self.nc,
            self.dac,
            self.ttc,
            self.comfort,
            self.wrong_way_s
        )
    }

    /// The rows of a CSV text [`episodes_csv`] made.
    ///
    /// # Errors
    /// [`Error::Csv`] naming the line (1-based) and the column: a header other than
    /// [`EpisodeRow::CSV_HEADER`], a line without 11 fields, a number that does not parse.
    pub fn parse_csv(text: &str) -> Result<Vec<EpisodeRow>> {
        let mut lines = text.lines();
        if lines.next() != Some(Self::CSV_HEADER) {
            return Err(Error::Csv {
                line: 1,
                column: "header",
                reason: format!("expected `{}`", Self::CSV_HEADER),
            });
        }
        lines
            .enumerate()
            .map(|(i, line)| Self::parse_line(i + 2, line))
            .collect()
    }

    fn parse_line(line: usize, text: &str) -> Result<EpisodeRow> {
        let fields: Vec<&str> = text.split(',').collect();
        let [
            id,
            group,
            end,
            ticks,
            rc,
            hd,
            nc,
            dac,
            ttc,
            comfort,
            wrong_way,
        ] = fields[..]
        else {
            return Err(Error::Csv {
                line,
                column: "line",
                reason: format!("{} fields, expected 11", fields.len()),
            });
        };
        let number = |column: &'static str, text: &str| {
            text.parse::<f64>().map_err(|e| Error::Csv {
                line,
                column,
                reason: format!("{text:?}: {e}"),
            })
        };
        Ok(EpisodeRow {
            id: id.to_string(),
            group: group.to_string(),
            end: end.to_string(),
            ticks: ticks.parse().map_err(|e| Error::Csv {
                line,
                column: "ticks",
                reason: format!("{ticks:?}: {e}"),
            })?,
            route_completion: number("route_completion", rc)?,
            hd_score: number("hd_score", hd)?,
            nc: number("nc", nc)?,
            dac: number("dac", dac)?,
            ttc: number("ttc", ttc)?,
            comfort: number("comfort", comfort)?,
            wrong_way_s: number("wrong_way_s", wrong_way)?,
        })
    }
}

/// The CSV text of `episodes`: [`EpisodeRow::CSV_HEADER`], then one [`EpisodeRow::csv_line`] per
/// episode, in order, each line ending in a newline.
pub fn episodes_csv(episodes: &[EpisodeResult]) -> String {
    let mut out = format!("{}\n", EpisodeRow::CSV_HEADER);
    for e in episodes {
        let _ = writeln!(out, "{}", EpisodeRow::of(e).csv_line());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ClosedLoopConfig, Driver, run_episode};
    use ztrs_eval::ConstantVelocity;
    use ztrs_scene::synthetic::{recorded_car, road_key, road_recording};

    /// The human on the synthetic road (completed) and constant velocity into a standing lead car
    /// (an at-fault collision).
    fn two_episodes() -> Vec<EpisodeResult> {
        let config = ClosedLoopConfig {
            duration_s: 6.0,
            ..ClosedLoopConfig::default()
        };
        let human = run_episode(&road_recording(), &road_key(50), Driver::LogReplay, &config);
        let mut blocked = road_recording();
        blocked.objects[1] = recorded_car("lead", 130.0, 0.0, 0.0, 200);
        let crash = run_episode(
            &blocked,
            &road_key(50),
            Driver::Plan(&ConstantVelocity),
            &config,
        );
        vec![human.unwrap(), crash.unwrap()]
    }

    #[test]
    fn the_csv_has_one_line_per_episode_and_reads_back() {
        let episodes = two_episodes();
        let csv = episodes_csv(&episodes);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0], EpisodeRow::CSV_HEADER);
        assert_eq!(
            lines[1],
            "road/t50,synthetic,completed,60,1.000000,1.000000,1.0000,1.0000,1.0000,1.0000,0.0"
        );
        assert!(
            lines[2].starts_with("road/t50,synthetic,collision-at-fault-lead,"),
            "{}",
            lines[2]
        );
        assert!(csv.ends_with('\n'));
        let rows = EpisodeRow::parse_csv(&csv).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].end, "collision-at-fault-lead");
        assert_eq!(rows[1].ticks, episodes[1].ticks);
        assert!((rows[1].hd_score - episodes[1].hd_score).abs() < 1e-6);
        let again: Vec<String> = rows.iter().map(EpisodeRow::csv_line).collect();
        assert_eq!(again, lines[1..]);
    }

    #[test]
    fn a_broken_csv_names_its_line_and_column() {
        let header = EpisodeRow::CSV_HEADER;
        let e = EpisodeRow::parse_csv("id,group\n").unwrap_err();
        assert!(
            matches!(
                e,
                Error::Csv {
                    line: 1,
                    column: "header",
                    ..
                }
            ),
            "{e}"
        );
        let e = EpisodeRow::parse_csv(&format!("{header}\na,b,completed,1\n")).unwrap_err();
        assert!(
            matches!(
                e,
                Error::Csv {
                    line: 2,
                    column: "line",
                    ..
                }
            ),
            "{e}"
        );
        let bad =
            format!("{header}\na,g,completed,3,1,0.5,1,1,1,1,0\na,g,completed,3,1,x,1,1,1,1,0\n");
        let e = EpisodeRow::parse_csv(&bad).unwrap_err();
        assert!(
            matches!(
                e,
                Error::Csv {
                    line: 3,
                    column: "hd_score",
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn every_end_has_its_label() {
        let collision = |at_fault| End::Collision {
            tick: 3,
            with: "car 7".into(),
            at_fault,
        };
        assert_eq!(End::Completed.label(), "completed");
        assert_eq!(collision(true).label(), "collision-at-fault-car 7");
        assert_eq!(collision(false).label(), "collision-not-at-fault-car 7");
        assert_eq!(End::OffRoad { tick: 1 }.label(), "off-road");
        assert_eq!(End::NoPlan { tick: 1 }.label(), "no-plan");
    }

    #[test]
    fn the_run_report_reads_back_and_says_its_figures() {
        let episodes = two_episodes();
        let run = RunReport {
            report: ClosedLoopReport::new("mixed", "road.ztrs", "log-replay", &episodes),
            duration_s: 6.0,
            seconds: 1.5,
        };
        let json = serde_json::to_string_pretty(&run).unwrap();
        let keys: Vec<&str> = json
            .lines()
            .filter(|l| l.starts_with("  \""))
            .map(|l| l.trim().split('"').nth(1).unwrap())
            .collect();
        assert_eq!(
            keys,
            [
                "planner",
                "dataset",
                "agents",
                "episodes",
                "hd_score",
                "route_completion",
                "collision_rate",
                "any_collision_rate",
                "offroad_rate",
                "no_plan_rate",
                "nc",
                "dac",
                "ttc",
                "comfort",
                "wrong_way_s",
                "groups",
                "duration_s",
                "seconds"
            ]
        );
        let back: RunReport = serde_json::from_str(&json).unwrap();
        assert_eq!(back, run);
        // The report alone reads from the same document (what the summaries read).
        let report: ClosedLoopReport = serde_json::from_str(&json).unwrap();
        assert_eq!(report, run.report);
        let missing = json.replace("\"seconds\"", "\"second\"");
        assert!(serde_json::from_str::<RunReport>(&missing).is_err());

        let o = &run.report.overall;
        assert_eq!(o.episodes, 2);
        assert_eq!((o.collision_rate, o.any_collision_rate), (0.5, 0.5));
        let text = run.to_string();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        assert!(
            lines[0].starts_with("mixed (log-replay agents): 2 episodes in 1.5 s; HD-Score "),
            "{}",
            lines[0]
        );
        assert!(
            lines[0].ends_with(
                "at-fault collisions 0.500, any collision 0.500, off road 0.000, no plan 0.000"
            ),
            "{}",
            lines[0]
        );
        assert!(
            lines[1].starts_with("  synthetic    2 episodes  HD "),
            "{}",
            lines[1]
        );
    }
}
