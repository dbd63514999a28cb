//! `cargo xtask compare-planners`: `eval-planner` reports side by side ([`reports_markdown`]), or the
//! document of a results spec ([`crate::document`]); [`compare`] is the command's body, writing its
//! Markdown and returning what it prints.

use crate::Result;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use ztrs_eval::{Column, Report, ReportFile, Summary};

/// Reports side by side: one table over all scenes, then one per data group, each a row per report
/// (EPDMS and every sub-score; `-` where a report has no value, EC included when no scene had a
/// previous frame).
#[must_use]
pub fn reports_markdown(reports: &[Report]) -> String {
    let mut md = String::new();
    let table = |md: &mut String, title: &str, rows: &[(&str, &str, Summary)]| {
        let _ = writeln!(md, "### {title}\n");
        md.push_str("| planner | dataset | scenes | EPDMS |");
        for c in Column::ALL {
            let _ = write!(md, " {} |", c.key().to_uppercase());
        }
        md.push_str("\n|---|---|---|---|");
        for _ in Column::ALL {
            md.push_str("---|");
        }
        md.push('\n');
        for (planner, dataset, s) in rows {
            let _ = write!(
                md,
                "| {planner} | {dataset} | {} | {:.4} |",
                s.scenes, s.epdms
            );
            for c in Column::ALL {
                match s.mean(c) {
                    Some(v) => {
                        let _ = write!(md, " {v:.3} |");
                    }
                    None => md.push_str(" - |"),
                }
            }
            md.push('\n');
        }
        md.push('\n');
    };
    let all: Vec<(&str, &str, Summary)> = reports
        .iter()
        .map(|r| (r.planner.as_str(), r.dataset.as_str(), r.overall()))
        .collect();
    table(&mut md, "All scenes", &all);
    let groups: std::collections::BTreeSet<&String> =
        reports.iter().flat_map(|r| r.groups.keys()).collect();
    for group in groups {
        let rows: Vec<(&str, &str, Summary)> = reports
            .iter()
            .filter_map(|r| {
                r.groups
                    .get(group)
                    .map(|s| (r.planner.as_str(), r.dataset.as_str(), s.clone()))
            })
            .collect();
        table(&mut md, group, &rows);
    }
    md
}

/// What `compare-planners` compares.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CompareOptions {
    /// `eval-planner` JSON reports side by side, the Markdown written to `out` when given.
    Reports {
        /// The reports, in row order.
        reports: Vec<PathBuf>,
        /// Where to write the Markdown.
        out: Option<PathBuf>,
    },
    /// The document of a results spec, written to `out`.
    Spec {
        /// The spec (`xtask/configs/results/*.toml`).
        spec: PathBuf,
        /// Where to write the document.
        out: PathBuf,
    },
}

/// What `compare-planners` made; its `Display` is what the command prints (the side-by-side tables
/// themselves, and the file written).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Comparison {
    /// The Markdown.
    pub markdown: String,
    /// Whether the Markdown is printed (side-by-side reports) or only written (a spec's document).
    pub printed: bool,
    /// The file written, if any.
    pub written: Option<PathBuf>,
}

impl std::fmt::Display for Comparison {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.printed {
            f.write_str(&self.markdown)?;
        }
        if let Some(out) = &self.written {
            writeln!(f, "wrote {}", out.display())?;
        }
        Ok(())
    }
}

/// Makes the Markdown of `options` and writes it (atomically) where they say; a spec's learning
/// curves are written as its `[[curves]]` name them. The caller checks beforehand that no output is
/// one of the inputs, and creates the output's folder.
///
/// # Errors
/// As [`crate::document`]; [`crate::Error::File`] for a report that cannot be read or lacks a field, or
/// an output that cannot be written.
pub fn compare(options: &CompareOptions) -> Result<Comparison> {
    match options {
        CompareOptions::Spec { spec, out } => {
            let markdown = crate::document(spec, out)?;
            write(out, &markdown)?;
            Ok(Comparison {
                markdown,
                printed: false,
                written: Some(out.clone()),
            })
        }
        CompareOptions::Reports { reports, out } => {
            let reports = reports
                .iter()
                .map(|path| ztrs_scene::files::read_json(path).map(|f: ReportFile| f.report))
                .collect::<ztrs_scene::Result<Vec<Report>>>()?;
            let markdown = reports_markdown(&reports);
            if let Some(out) = out {
                write(out, &markdown)?;
            }
            Ok(Comparison {
                markdown,
                printed: true,
                written: out.clone(),
            })
        }
    }
}

fn write(out: &Path, markdown: &str) -> Result<()> {
    Ok(ztrs_scene::write_atomically(out, markdown.as_bytes())?)
}
