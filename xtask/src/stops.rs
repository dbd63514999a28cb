//! `cargo xtask stop-positions`: where recorded vehicles stop at red, relative to the lane-connector
//! starts of the imported maps, and how many scenes start with the ego already over a red on-route
//! connector (`ztrs_import::stop_report`, which measures and summarises). Here: the flags, the JSON and
//! Markdown files, and the two histograms drawn with `ztrs_viz`.

use anyhow::Result;
use std::path::{Path, PathBuf};
use ztrs_import::stop_positions::StopSettings;
use ztrs_import::stop_report::{self, Plot, StopReportOptions};
use ztrs_scene::files::{with_suffix, write_json};
use ztrs_viz::{Histogram, Series, render_histogram, save_png};

#[derive(clap::Args)]
pub(crate) struct Args {
    /// CommonRoad files or folders (`*.solution.xml*` are ignored).
    #[arg(long, num_args = 1..)]
    commonroad: Vec<PathBuf>,
    /// Import settings (TOML with a `[commonroad]` table).
    #[arg(long, default_value = "xtask/configs/import.toml")]
    config: PathBuf,
    /// The JSON report (the Markdown summary goes to `<json>.md`).
    #[arg(long)]
    json: PathBuf,
    /// Histogram of the stop positions at red (PNG).
    #[arg(long)]
    png: Option<PathBuf>,
    /// Histogram of how far the ego's front bumper is past a red connector it overlaps at t0 (PNG).
    #[arg(long)]
    ego_png: Option<PathBuf>,
    /// A vehicle slower than this (m/s) is stopped.
    #[arg(long, default_value_t = StopSettings::sind_evidence().max_speed_mps)]
    max_speed_mps: f64,
    /// A stop lasts at least this long (s).
    #[arg(long, default_value_t = StopSettings::sind_evidence().min_stop_s)]
    min_stop_s: f64,
    /// Measure against the connector starts as the files give them (without the stop-line table of
    /// `--config`): the evidence the table is made from.
    #[arg(long)]
    unshifted: bool,
}

pub(crate) fn run(args: Args) -> Result<()> {
    let options = StopReportOptions {
        commonroad: args.commonroad,
        config: args.config,
        settings: StopSettings {
            max_speed_mps: args.max_speed_mps,
            min_stop_s: args.min_stop_s,
            ..StopSettings::sind_evidence()
        },
        unshifted: args.unshifted,
    };
    let report = stop_report::run(&options, &crate::util::Bars)?;
    if let Some(parent) = args.json.parent() {
        std::fs::create_dir_all(parent)?;
    }
    write_json(&args.json, &report)?;
    let md_path = with_suffix(&args.json, ".md");
    let md = report.to_string();
    ztrs_scene::write_atomically(&md_path, md.as_bytes())?;
    print!("{md}");
    if let Some(png) = &args.png {
        draw(report.stops_plot(), png)?;
    }
    if let Some(png) = &args.ego_png {
        draw(report.ego_plot(), png)?;
    }
    println!("wrote {} and {}", args.json.display(), md_path.display());
    Ok(())
}

/// Draws a histogram of the report at 1200 × 640.
fn draw(plot: Plot, png: &Path) -> Result<()> {
    let histogram = Histogram {
        title: plot.title,
        x_label: plot.x_label,
        y_label: plot.y_label,
        x_min: plot.x_min,
        x_max: plot.x_max,
        bin_width: plot.bin_width,
        series: plot
            .series
            .into_iter()
            .map(|s| Series {
                label: s.label,
                rgb: s.rgb,
                values: s.values,
            })
            .collect(),
        markers: plot.markers,
    };
    save_png(&render_histogram(&histogram, 1200, 640)?, png)?;
    println!("wrote {}", png.display());
    Ok(())
}
