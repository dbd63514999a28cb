//! `cargo xtask compare-planners --spec <toml> --out <md>`: a results document (docs/results.md) made
//! from `eval-planner` reports and training run folders, as a spec file lists them
//! (`xtask/configs/results/*.toml`): the table of every report under its label (EPDMS, every
//! sub-score, and for trained planners the run's steps, time and best step), one table per data
//! group, the spec's extra tables (rows picked by label), paired differences between reports on the
//! same scenes (from the per-scene CSV `eval-planner` writes beside its JSON; a bootstrap interval), the
//! training-signal census the runs recorded, learning curves as PNGs, and a hand-written discussion
//! file included at the end.
//! Nothing in it is typed by hand but the labels and the discussion.
//!
//! ```toml
//! title = "Zero-demonstration learning on real traffic"
//! intro = "docs/results-intro.md"      # optional, included after the title
//! notes = "docs/results-notes.md"      # optional, included at the end
//!
//! [[report]]
//! label = "EPO λ 0.2, seed 0"
//! json = "out/real/eval/val-epo.json"  # cargo xtask eval-planner ... --json
//! run = "out/real/train/epo"           # optional: the run folder (summary.json, log.jsonl)
//!
//! [[table]]
//! title = "Ablation"
//! rows = ["IL", "EPO λ 0.2"]
//!
//! [[paired]]
//! title = "EPO against IL, scene by scene"
//! pairs = [["EPO λ 0.2, seed 0", "IL"]]  # a − b over their common scenes
//!
//! [[curves]]
//! title = "EPO against IL"
//! png = "docs/results-epo-il.png"      # written; linked relative to --out
//! runs = ["EPO λ 0.2, seed 0", "IL, seed 0"]
//!
//! [[two_stage]]                        # reports of `eval-planner --two-stage`
//! title = "Long-tail scenes, two stages"
//! rows = ["PDM-Closed", "EPO λ 0.2, seed 0"]
//! ```
//!
//! `scenes_title` (optional, default "Validation") names the section of the main table and
//! `scenes_note` (optional) is a paragraph under its heading; for a two-stage report that table holds
//! its stage-1 rows. A `[[two_stage]]` table may list its reports itself, `reports = [["label",
//! "path.json"], ...]` instead of `rows`, to keep them out of the main table (long-tail reports in a
//! document of open-loop ones, say). A `[[curves]]` may have a `note` under its picture. `[[closed_loop]]` tables list `cargo xtask
//! closed-loop` reports (`rows = [["label", "path.json"], ...]`; they are not `[[report]]`s, which a
//! spec of closed-loop tables alone may leave out): HD-Score, route completion, the ends of the
//! episodes and the per-plan sub-scores, overall and per group.

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use ztrs_epo::LogRow;
use ztrs_eval::{Column, Report, Summary};

#[derive(Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct Spec {
    pub(crate) title: String,
    #[serde(default)]
    pub(crate) intro: Option<PathBuf>,
    #[serde(default)]
    pub(crate) notes: Option<PathBuf>,
    #[serde(default)]
    pub(crate) report: Vec<ReportSpec>,
    #[serde(default)]
    pub(crate) table: Vec<TableSpec>,
    #[serde(default)]
    pub(crate) paired: Vec<PairedSpec>,
    #[serde(default)]
    pub(crate) curves: Vec<CurvesSpec>,
    #[serde(default)]
    pub(crate) two_stage: Vec<TableSpec>,
    #[serde(default)]
    pub(crate) closed_loop: Vec<ClosedLoopSpec>,
    #[serde(default)]
    pub(crate) scenes_title: Option<String>,
    #[serde(default)]
    pub(crate) scenes_note: Option<String>,
}

#[derive(Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct ClosedLoopSpec {
    pub(crate) title: String,
    #[serde(default)]
    pub(crate) note: Option<String>,
    pub(crate) rows: Vec<[String; 2]>,
}

/// The part of an `eval-planner --two-stage` JSON beyond its report.
#[derive(Deserialize)]
pub(crate) struct TwoStagePart {
    #[serde(default)]
    pub(crate) agents: Option<String>,
    #[serde(default)]
    pub(crate) two_stage: Option<ztrs_eval::TwoStageReport>,
}

#[derive(Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct PairedSpec {
    pub(crate) title: String,
    pub(crate) pairs: Vec<[String; 2]>,
    #[serde(default)]
    pub(crate) note: Option<String>,
}

#[derive(Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct ReportSpec {
    pub(crate) label: String,
    pub(crate) json: PathBuf,
    #[serde(default)]
    pub(crate) run: Option<PathBuf>,
}

#[derive(Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct TableSpec {
    pub(crate) title: String,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(crate) rows: Vec<String>,
    /// Reports named here rather than by label (`[[two_stage]]` only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub(crate) reports: Vec<[String; 2]>,
    #[serde(default)]
    pub(crate) note: Option<String>,
}

#[derive(Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct CurvesSpec {
    pub(crate) title: String,
    pub(crate) png: PathBuf,
    pub(crate) runs: Vec<String>,
    #[serde(default)]
    pub(crate) note: Option<String>,
}

/// What a run folder's `summary.json` says (the fields used here; older runs lack `signal`).
#[derive(Deserialize)]
struct RunSummary {
    config: String,
    outcome: RunOutcome,
}

#[derive(Deserialize)]
struct RunOutcome {
    total_steps: usize,
    first_step: usize,
    train_scenes: usize,
    #[serde(default)]
    signal: Option<ztrs_epo::data::SignalCensus>,
    best: Option<(usize, f64)>,
    seconds: f64,
}

struct Run {
    summary: RunSummary,
    rows: Vec<LogRow>,
}

struct Entry {
    label: String,
    report: Report,
    two_stage: TwoStagePart,
    json: PathBuf,
    run: Option<Run>,
    run_dir: Option<PathBuf>,
}

/// `path` read as JSON, `what` naming the expected contents in the error.
pub(crate) fn read_json<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not {what}", path.display()))
}

fn load(spec_path: &Path, spec: &Spec) -> Result<Vec<Entry>> {
    let mut seen = std::collections::BTreeSet::new();
    spec.report
        .iter()
        .map(|r| {
            if !seen.insert(r.label.as_str()) {
                anyhow::bail!("{}: report label {:?} twice", spec_path.display(), r.label);
            }
            entry(&r.label, &r.json, r.run.as_deref())
        })
        .collect()
}

/// The report at `json` under `label`, with its training run if it has one.
fn entry(label: &str, json: &Path, run_dir: Option<&Path>) -> Result<Entry> {
    let report: Report = read_json(json, "an eval-planner report")?;
    let two_stage: TwoStagePart = read_json(json, "an eval-planner report")?;
    let run = run_dir
        .map(|dir| -> Result<Run> {
            Ok(Run {
                summary: read_json(&dir.join("summary.json"), "a training summary")?,
                rows: ztrs_epo::train::read_log(&dir.join("log.jsonl"))?,
            })
        })
        .transpose()?;
    Ok(Entry {
        label: label.to_string(),
        report,
        two_stage,
        json: json.to_path_buf(),
        run,
        run_dir: run_dir.map(Path::to_path_buf),
    })
}

fn header(md: &mut String) {
    md.push_str("| planner | scenes | EPDMS |");
    for c in Column::ALL {
        let _ = write!(md, " {} |", c.key().to_uppercase());
    }
    md.push_str(" steps | best step | train min |\n|---|---|---|");
    for _ in Column::ALL {
        md.push_str("---|");
    }
    md.push_str("---|---|---|\n");
}

fn row(md: &mut String, entry: &Entry, summary: &Summary) {
    let _ = write!(
        md,
        "| {} | {} | {:.4} |",
        entry.label, summary.scenes, summary.epdms
    );
    for c in Column::ALL {
        match summary.mean(c) {
            Some(v) => {
                let _ = write!(md, " {v:.3} |");
            }
            None => md.push_str(" - |"),
        }
    }
    match &entry.run {
        Some(run) => {
            let o = &run.summary.outcome;
            let best = o.best.map_or("-".to_string(), |(s, _)| s.to_string());
            // The wall time covers the whole run only when its last invocation started at step 1.
            let minutes = if o.first_step == 1 {
                format!("{:.0}", o.seconds / 60.0)
            } else {
                format!("{:.0} (resumed part)", o.seconds / 60.0)
            };
            let _ = writeln!(md, " {} | {best} | {minutes} |", o.total_steps);
        }
        None => md.push_str(" - | - | - |\n"),
    }
}

/// The `(scene id, EPDMS)` rows of the per-scene CSV that `eval-planner` writes beside `json`.
pub(crate) fn scene_scores(json: &Path) -> Result<Vec<(String, f64)>> {
    let path = json.with_extension("csv");
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "{}: cannot read (the per-scene rows of {})",
            path.display(),
            json.display()
        )
    })?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let column = |name: &str| {
        header.iter().position(|h| *h == name).with_context(|| {
            format!(
                "{}: line 1: no column {name:?} in the header",
                path.display()
            )
        })
    };
    let (id, epdms) = (column("id")?, column("epdms")?);
    lines
        .enumerate()
        .map(|(i, line)| {
            let fields: Vec<&str> = line.split(',').collect();
            let at = || format!("{}: line {}", path.display(), i + 2);
            anyhow::ensure!(
                fields.len() == header.len(),
                "{}: {} fields, the header has {}",
                at(),
                fields.len(),
                header.len()
            );
            let value: f64 = fields[epdms]
                .parse()
                .with_context(|| format!("{}: epdms {:?} is not a number", at(), fields[epdms]))?;
            Ok((fields[id].to_string(), value))
        })
        .collect()
}

/// The seed of every paired bootstrap in a document.
const PAIRED_SEED: u64 = 0;

fn paired_table(
    md: &mut String,
    spec_path: &Path,
    entries: &[Entry],
    p: &PairedSpec,
) -> Result<()> {
    let _ = writeln!(md, "## {}\n", p.title);
    if let Some(note) = &p.note {
        let _ = writeln!(md, "{}\n", note.trim());
    }
    md.push_str(
        "| a | b | scenes | mean a − b | 95 % interval | a higher | b higher |\n|---|---|---|---|---|---|---|\n",
    );
    for [a, b] in &p.pairs {
        let (ea, eb) = (
            by_label(entries, a, spec_path)?,
            by_label(entries, b, spec_path)?,
        );
        let d = ztrs_eval::PairedDifference::of(
            &scene_scores(&ea.json)?,
            &scene_scores(&eb.json)?,
            PAIRED_SEED,
        )
        .with_context(|| format!("{}: paired {a:?} and {b:?}", spec_path.display()))?;
        let _ = writeln!(
            md,
            "| {a} | {b} | {} | {:+.4} | [{:+.4}, {:+.4}] | {} | {} |",
            d.scenes, d.mean, d.low, d.high, d.a_better, d.b_better
        );
    }
    md.push('\n');
    Ok(())
}

fn by_label<'a>(entries: &'a [Entry], label: &str, spec_path: &Path) -> Result<&'a Entry> {
    entries
        .iter()
        .find(|e| e.label == label)
        .with_context(|| format!("{}: no report labelled {label:?}", spec_path.display()))
}

/// Where `target` is seen from the folder of `from` (both relative to the working directory).
pub(crate) fn relative(target: &Path, from: &Path) -> String {
    let base: Vec<_> = from
        .parent()
        .map(|p| p.components().collect())
        .unwrap_or_default();
    let parts: Vec<_> = target.components().collect();
    let common = base.iter().zip(&parts).take_while(|(a, b)| a == b).count();
    let mut out = PathBuf::new();
    for _ in common..base.len() {
        out.push("..");
    }
    for p in &parts[common..] {
        out.push(p);
    }
    out.display().to_string()
}

const PALETTE: [[u8; 3]; 8] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [255, 127, 14],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
];

fn curves_png(spec_path: &Path, entries: &[Entry], curves: &CurvesSpec) -> Result<()> {
    let mut val = Vec::new();
    let mut ec = Vec::new();
    let mut reward = Vec::new();
    for (i, label) in curves.runs.iter().enumerate() {
        let entry = by_label(entries, label, spec_path)?;
        let run = entry.run.as_ref().with_context(|| {
            format!(
                "{}: curves {:?}: report {label:?} has no run folder",
                spec_path.display(),
                curves.title
            )
        })?;
        let rgb = PALETTE[i % PALETTE.len()];
        let line = |points| ztrs_viz::Line {
            label: label.clone(),
            rgb,
            points,
        };
        let validations = || {
            run.rows.iter().filter_map(|r| match r {
                LogRow::Validation(v) => Some(v),
                LogRow::Train(_) => None,
            })
        };
        val.push(line(
            validations()
                .map(|v| (v.step as f64, v.val_epdms))
                .collect(),
        ));
        ec.push(line(
            validations()
                .filter_map(|v| v.sub_scores.get("val_ec").map(|e| (v.step as f64, *e)))
                .collect(),
        ));
        reward.push(line(
            run.rows
                .iter()
                .filter_map(|r| match r {
                    LogRow::Train(t) => Some((t.step as f64, t.reward_chosen)),
                    LogRow::Validation(_) => None,
                })
                .collect(),
        ));
    }
    let panel = |title: &str, lines| ztrs_viz::Panel {
        title: format!("{}: {title}", curves.title),
        x_label: "step".into(),
        lines,
    };
    let panels = [
        panel("validation EPDMS", val),
        panel("validation EC", ec),
        panel("training batches: table reward of the chosen entry", reward),
    ];
    let pixmap = ztrs_viz::render_panels(&panels, 960, 300)?;
    if let Some(dir) = curves.png.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create folder", dir.display()))?;
    }
    ztrs_viz::save_png(&pixmap, &curves.png)?;
    Ok(())
}

/// Two tables of two-stage reports: overall (groups, stage-1 and stage-2 means, the two-stage EPDMS and
/// its sub-score columns), then the two-stage EPDMS per kind.
fn two_stage_tables(
    md: &mut String,
    spec_path: &Path,
    entries: &[Entry],
    table: &TableSpec,
) -> Result<()> {
    let _ = writeln!(md, "## {}\n", table.title);
    if let Some(note) = &table.note {
        let _ = writeln!(md, "{}\n", note.trim());
    }
    anyhow::ensure!(
        table.rows.is_empty() != table.reports.is_empty(),
        "{}: two-stage table {:?}: give `rows` (labels of reports) or `reports` ([label, path] pairs), one of the two",
        spec_path.display(),
        table.title
    );
    let own: Vec<Entry> = table
        .reports
        .iter()
        .map(|[label, json]| entry(label, Path::new(json), None))
        .collect::<Result<_>>()?;
    let mut chosen: Vec<&Entry> = own.iter().collect();
    for label in &table.rows {
        chosen.push(by_label(entries, label, spec_path)?);
    }
    let mut rows = Vec::new();
    for e in chosen {
        let label = &e.label;
        let two = e.two_stage.two_stage.as_ref().with_context(|| {
            format!(
                "{}: report {label:?} ({}) has no two_stage part (eval-planner --two-stage)",
                spec_path.display(),
                e.json.display()
            )
        })?;
        rows.push((e, two));
    }
    let cell = |v: Option<f64>| {
        v.filter(|v| v.is_finite())
            .map_or("-".to_string(), |v| format!("{v:.4}"))
    };
    md.push_str("| planner | agents | groups | invalid | stage 1 | stage 2 | two-stage EPDMS |");
    for c in Column::ALL {
        let _ = write!(md, " {} |", c.key().to_uppercase());
    }
    md.push_str("\n|---|---|---|---|---|---|---|");
    for _ in Column::ALL {
        md.push_str("---|");
    }
    md.push('\n');
    for (e, two) in &rows {
        let o = &two.overall;
        let _ = write!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} |",
            e.label,
            e.two_stage.agents.as_deref().unwrap_or("-"),
            o.groups,
            o.invalid,
            cell(Some(o.stage1.epdms)),
            cell(Some(o.stage2.epdms)),
            cell(o.epdms)
        );
        for c in Column::ALL {
            match o.metrics.get(c.key()) {
                Some(v) => {
                    let _ = write!(md, " {v:.3} |");
                }
                None => md.push_str(" - |"),
            }
        }
        md.push('\n');
    }
    let kinds: std::collections::BTreeSet<&String> =
        rows.iter().flat_map(|(_, t)| t.kinds.keys()).collect();
    md.push_str("\nTwo-stage EPDMS per kind (stage 1 / stage 2 / two-stage; groups in brackets):\n\n| planner |");
    for k in &kinds {
        let _ = write!(md, " {k} |");
    }
    md.push_str("\n|---|");
    for _ in &kinds {
        md.push_str("---|");
    }
    md.push('\n');
    for (e, two) in &rows {
        let _ = write!(md, "| {} |", e.label);
        for k in &kinds {
            match two.kinds.get(*k) {
                Some(s) => {
                    let three = |v: f64| {
                        if v.is_finite() {
                            format!("{v:.3}")
                        } else {
                            "-".to_string()
                        }
                    };
                    let _ = write!(
                        md,
                        " {} / {} / {} ({}) |",
                        three(s.stage1.epdms),
                        three(s.stage2.epdms),
                        three(s.epdms.unwrap_or(f64::NAN)),
                        s.groups
                    );
                }
                None => md.push_str(" - |"),
            }
        }
        md.push('\n');
    }
    md.push('\n');
    Ok(())
}

/// A table of closed-loop reports, then one per data group.
fn closed_loop_tables(md: &mut String, spec: &ClosedLoopSpec) -> Result<()> {
    let _ = writeln!(md, "## {}\n", spec.title);
    if let Some(note) = &spec.note {
        let _ = writeln!(md, "{}\n", note.trim());
    }
    let mut rows = Vec::new();
    for [label, json] in &spec.rows {
        let report: ztrs_closedloop::ClosedLoopReport =
            read_json(Path::new(json), "a closed-loop report")?;
        rows.push((label, report));
    }
    let head = "| planner | agents | episodes | HD-Score | route completion | at-fault collision | any collision | off road | NC | DAC | TTC | C |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    let line = |md: &mut String,
                label: &str,
                agents: &str,
                s: &ztrs_closedloop::ClosedLoopSummary| {
        let _ = writeln!(
            md,
            "| {label} | {agents} | {} | {:.4} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
            s.episodes,
            s.hd_score,
            s.route_completion,
            s.collision_rate,
            s.any_collision_rate,
            s.offroad_rate,
            s.nc,
            s.dac,
            s.ttc,
            s.comfort
        );
    };
    md.push_str(head);
    for (label, r) in &rows {
        line(md, label, &r.agents, &r.overall);
    }
    md.push('\n');
    let groups: std::collections::BTreeSet<&String> =
        rows.iter().flat_map(|(_, r)| r.groups.keys()).collect();
    for g in groups {
        let _ = writeln!(md, "### {g}\n");
        md.push_str(head);
        for (label, r) in &rows {
            if let Some(s) = r.groups.get(g) {
                line(md, label, &r.agents, s);
            }
        }
        md.push('\n');
    }
    Ok(())
}

fn include(md: &mut String, path: &Path) -> Result<()> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    md.push_str(text.trim_end());
    md.push_str("\n\n");
    Ok(())
}

/// The document of `spec_path`, its PNGs written beside `out` as the spec names them.
pub(crate) fn document(spec_path: &Path, out: &Path) -> Result<String> {
    let text = std::fs::read_to_string(spec_path)
        .with_context(|| format!("{}: cannot read", spec_path.display()))?;
    let spec: Spec = toml::from_str(&text).with_context(|| format!("{}", spec_path.display()))?;
    let entries = load(spec_path, &spec)?;
    let mut md = format!(
        "# {}\n\n<!-- Generated by `cargo xtask compare-planners --spec {} --out {}`: edit the spec or the \
         files it includes, not this file. -->\n\n",
        spec.title,
        spec_path.display(),
        out.display()
    );
    if let Some(intro) = &spec.intro {
        include(&mut md, intro)?;
    }
    if !entries.is_empty() {
        let datasets: std::collections::BTreeSet<&str> =
            entries.iter().map(|e| e.report.dataset.as_str()).collect();
        let _ = writeln!(
            md,
            "## {}\n\nEvery planner on the same scenes ({}). `steps`, `best step` and `train min` \
             are the training run's (the evaluated checkpoint is its best validation).\n",
            spec.scenes_title.as_deref().unwrap_or("Validation"),
            datasets
                .iter()
                .map(|d| format!("`{d}`"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        if let Some(note) = &spec.scenes_note {
            let _ = writeln!(md, "{}\n", note.trim());
        }
        header(&mut md);
        for e in &entries {
            row(&mut md, e, &e.report.overall());
        }
        md.push('\n');
        let groups: std::collections::BTreeSet<&String> = entries
            .iter()
            .flat_map(|e| e.report.groups.keys())
            .collect();
        for group in groups {
            let _ = writeln!(md, "### {group}\n");
            header(&mut md);
            for e in &entries {
                if let Some(s) = e.report.groups.get(group) {
                    row(&mut md, e, s);
                }
            }
            md.push('\n');
        }
    }
    for table in &spec.table {
        let _ = writeln!(md, "## {}\n", table.title);
        if let Some(note) = &table.note {
            let _ = writeln!(md, "{}\n", note.trim());
        }
        header(&mut md);
        for label in &table.rows {
            let e = by_label(&entries, label, spec_path)?;
            row(&mut md, e, &e.report.overall());
        }
        md.push('\n');
    }
    for p in &spec.paired {
        paired_table(&mut md, spec_path, &entries, p)?;
    }
    for t in &spec.two_stage {
        two_stage_tables(&mut md, spec_path, &entries, t)?;
    }
    for c in &spec.closed_loop {
        closed_loop_tables(&mut md, c)?;
    }
    // One row per run folder (several reports may come from one run), under its first label.
    let mut folders = std::collections::BTreeSet::new();
    let censuses: Vec<(&Entry, &RunSummary)> = entries
        .iter()
        .filter_map(|e| e.run.as_ref().map(|r| (e, &r.summary)))
        .filter(|(_, s)| s.outcome.signal.is_some())
        .filter(|(e, _)| folders.insert(e.run_dir.clone()))
        .collect();
    if !censuses.is_empty() {
        md.push_str(
            "## Training signal\n\nOf each run's training scenes (before `informative_only` drops any): \
             those whose reward is the same for every vocabulary entry, and those where every entry \
             has EP 1.\n\n| run | config | training scenes | constant reward | EP 1 everywhere | trained on |\n|---|---|---|---|---|---|\n",
        );
        for (e, s) in censuses {
            if let Some(c) = &s.outcome.signal {
                let _ = writeln!(
                    md,
                    "| {} | `{}` | {} | {} ({:.1} %) | {} ({:.1} %) | {} |",
                    e.label,
                    s.config,
                    c.scenes,
                    c.constant_reward,
                    100.0 * c.share(c.constant_reward),
                    c.ep_all_one,
                    100.0 * c.share(c.ep_all_one),
                    s.outcome.train_scenes
                );
            }
        }
        md.push('\n');
    }
    if !spec.curves.is_empty() {
        md.push_str("## Learning curves\n\n");
        for curves in &spec.curves {
            curves_png(spec_path, &entries, curves)?;
            let _ = writeln!(md, "![{}]({})\n", curves.title, relative(&curves.png, out));
            if let Some(note) = &curves.note {
                let _ = writeln!(md, "{}\n", note.trim());
            }
        }
    }
    if let Some(notes) = &spec.notes {
        include(&mut md, notes)?;
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    fn report(planner: &str, epdms: f64) -> String {
        format!(
            r#"{{"planner":"{planner}","dataset":"d","epdms":{epdms},"scenes":2,"metrics":{{"nc":1.0,"ec":0.5}},
            "skipped":{{}},"groups":{{"ngsim":{{"epdms":{epdms},"scenes":2,"metrics":{{"nc":1.0}}}}}}}}"#
        )
    }

    #[test]
    fn a_spec_makes_a_document_with_its_rows_tables_census_curves_and_notes() {
        let dir = std::env::temp_dir().join(format!("ztrs-results-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let run = dir.join("run");
        std::fs::create_dir_all(&run).unwrap();
        std::fs::write(dir.join("a.json"), report("pdm", 0.75)).unwrap();
        std::fs::write(dir.join("b.json"), report("model x", 0.5)).unwrap();
        let csv = |v: [f64; 2]| {
            format!(
                "id,group,nc,epdms\nx/t1,ngsim,1,{}\nx/t2,ngsim,1,{}\n",
                v[0], v[1]
            )
        };
        std::fs::write(dir.join("a.csv"), csv([0.5, 1.0])).unwrap();
        std::fs::write(dir.join("b.csv"), csv([0.5, 0.5])).unwrap();
        std::fs::write(
            run.join("summary.json"),
            r#"{"config":"c.toml","outcome":{"total_steps":20,"first_step":1,"train_scenes":9,
               "signal":{"scenes":10,"constant_reward":1,"ep_all_one":2},"best":[10,0.5],"seconds":120.0}}"#,
        )
        .unwrap();
        std::fs::write(
            run.join("log.jsonl"),
            concat!(
                r#"{"kind":"validation","step":0,"epoch":0.0,"val_epdms":0.25,"val_scenes":2,"val_ec":0.1}"#,
                "\n",
                r#"{"kind":"train","step":10,"epoch":1.0,"loss":1.0,"policy_loss":0.5,"head_loss":0.5,"reward_chosen":0.6,"grad_norm":1.0,"samples_per_s":3.0}"#,
                "\n",
                r#"{"kind":"validation","step":10,"epoch":1.0,"val_epdms":0.5,"val_scenes":2,"val_ec":0.4}"#,
                "\n"
            ),
        )
        .unwrap();
        std::fs::write(dir.join("notes.md"), "Honest notes.\n").unwrap();
        let png = dir.join("docs/curves.png");
        let spec = dir.join("spec.toml");
        let d = dir.display();
        std::fs::write(
            &spec,
            format!(
                r#"title = "T"
notes = "{d}/notes.md"
[[report]]
label = "PDM"
json = "{d}/a.json"
[[report]]
label = "EPO"
json = "{d}/b.json"
run = "{d}/run"
[[table]]
title = "Ablation"
rows = ["EPO"]
[[paired]]
title = "Scene by scene"
pairs = [["PDM", "EPO"]]
[[curves]]
title = "EPO alone"
png = "{}"
runs = ["EPO"]
"#,
                png.display()
            ),
        )
        .unwrap();
        let md = super::document(&spec, &dir.join("docs/results.md")).unwrap();
        assert!(md.contains("| PDM | 2 | 0.7500 | 1.000 |"), "{md}");
        assert!(
            md.contains("| EPO | 2 | 0.5000 |") && md.contains(" 20 | 10 | 2 |"),
            "{md}"
        );
        assert!(
            md.contains("### ngsim") && md.contains("## Ablation"),
            "{md}"
        );
        assert!(
            md.contains("| EPO | `c.toml` | 10 | 1 (10.0 %) | 2 (20.0 %) | 9 |"),
            "{md}"
        );
        assert!(
            md.contains("![EPO alone](curves.png)") && md.trim_end().ends_with("Honest notes."),
            "{md}"
        );
        assert!(std::fs::metadata(&png).unwrap().len() > 1000);
        // PDM − EPO: differences 0 and 0.5, so every resample has mean 0, 0.25 or 0.5.
        assert!(
            md.contains("## Scene by scene")
                && md.contains("| PDM | EPO | 2 | +0.2500 | [+0.0000, +0.5000] | 1 | 0 |"),
            "{md}"
        );
        // A per-scene file that does not parse is an error naming its line.
        std::fs::write(
            dir.join("b.csv"),
            "id,group,nc,epdms\nx/t1,ngsim,1,0.5\nx/t2,ngsim,1,high\n",
        )
        .unwrap();
        let e = format!(
            "{:#}",
            super::document(&spec, &dir.join("r.md")).unwrap_err()
        );
        assert!(e.contains("b.csv: line 3") && e.contains("high"), "{e}");
        std::fs::write(dir.join("b.csv"), csv([0.5, 0.5])).unwrap();
        // A row or curve naming an unknown label, and a duplicate label, are errors naming the spec.
        let text = std::fs::read_to_string(&spec).unwrap();
        std::fs::write(&spec, text.replace("rows = [\"EPO\"]", "rows = [\"EPX\"]")).unwrap();
        let e = super::document(&spec, &dir.join("r.md"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("spec.toml") && e.contains("EPX"), "{e}");
        std::fs::write(&spec, text.replace("label = \"EPO\"", "label = \"PDM\"")).unwrap();
        let e = super::document(&spec, &dir.join("r.md"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("twice"), "{e}");
    }

    #[test]
    fn two_stage_reports_make_their_tables_and_a_report_without_them_is_refused() {
        let dir = std::env::temp_dir().join(format!("ztrs-results-2s-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let summary =
            |epdms: f64| format!(r#"{{"epdms":{epdms},"scenes":2,"metrics":{{"nc":1.0}}}}"#);
        let two = format!(
            r#"{{"overall":{{"groups":2,"invalid":1,"epdms":0.25,"metrics":{{"nc":0.5}},
                "stage1":{s1},"stage2":{s2}}},
               "kinds":{{"debris":{{"groups":2,"invalid":1,"epdms":0.25,"metrics":{{}},"stage1":{s1},"stage2":{s2}}}}}}}"#,
            s1 = summary(0.75),
            s2 = summary(0.5)
        );
        let base = report("pdm", 0.75);
        let with_two = base.trim_end().strip_suffix('}').unwrap().to_string()
            + &format!(r#","agents":"idm","two_stage":{two}}}"#);
        std::fs::write(dir.join("a.json"), with_two).unwrap();
        std::fs::write(dir.join("b.json"), report("cv", 0.5)).unwrap();
        let spec = dir.join("spec.toml");
        let write_spec = |rows: &str| {
            std::fs::write(
                &spec,
                format!(
                    "title = \"T\"\nscenes_title = \"Stage 1\"\n                     [[report]]\nlabel = \"PDM\"\njson = {:?}\n                     [[report]]\nlabel = \"CV\"\njson = {:?}\n                     [[two_stage]]\ntitle = \"Two stages\"\nrows = [{rows}]\n",
                    dir.join("a.json"),
                    dir.join("b.json")
                ),
            )
            .unwrap();
        };
        write_spec("\"PDM\"");
        let md = super::document(&spec, &dir.join("r.md")).unwrap();
        assert!(md.contains("## Stage 1\n"), "{md}");
        assert!(
            md.contains("| PDM | idm | 2 | 1 | 0.7500 | 0.5000 | 0.2500 | 0.500 |"),
            "{md}"
        );
        assert!(md.contains("| PDM | 0.750 / 0.500 / 0.250 (2) |"), "{md}");
        write_spec("\"PDM\", \"CV\"");
        let e = format!(
            "{:#}",
            super::document(&spec, &dir.join("r.md")).unwrap_err()
        );
        assert!(e.contains("CV") && e.contains("--two-stage"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn closed_loop_reports_make_their_table_without_any_report() {
        let dir = std::env::temp_dir().join(format!("ztrs-results-cl-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let rec = ztrs_scene::synthetic::road_recording();
        let config = ztrs_closedloop::ClosedLoopConfig {
            duration_s: 2.0,
            ..ztrs_closedloop::ClosedLoopConfig::default()
        };
        let episode = ztrs_closedloop::run_episode(
            &rec,
            &ztrs_scene::synthetic::road_key(50),
            ztrs_closedloop::Driver::LogReplay,
            &config,
        )
        .unwrap();
        let report =
            ztrs_closedloop::ClosedLoopReport::new("human", "road", "log-replay", &[episode]);
        std::fs::write(dir.join("h.json"), serde_json::to_string(&report).unwrap()).unwrap();
        let spec = dir.join("spec.toml");
        std::fs::write(
            &spec,
            format!(
                "title = \"T\"\n[[closed_loop]]\ntitle = \"Closed loop\"\nrows = [[\"human\", {:?}]]\n",
                dir.join("h.json")
            ),
        )
        .unwrap();
        let md = super::document(&spec, &dir.join("r.md")).unwrap();
        assert!(!md.contains("## Validation"), "{md}");
        assert!(
            md.contains("| human | log-replay | 1 | ") && md.contains("### synthetic"),
            "{md}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn pictures_are_linked_relative_to_the_document() {
        let r = super::relative;
        assert_eq!(
            r(Path::new("docs/a.png"), Path::new("docs/results.md")),
            "a.png"
        );
        assert_eq!(
            r(Path::new("docs/a.png"), Path::new("results.md")),
            "docs/a.png"
        );
        assert_eq!(
            r(Path::new("docs/a.png"), Path::new("out/x/r.md")),
            "../../docs/a.png"
        );
    }
}
