//! `cargo xtask conformance`: scores every case of the EPDMS conformance suite and compares with the
//! reference's outputs under the tolerance rules of shared/conformance/README.md section 6
//! (`ztrs_conformance::check::run` with `ztrs_epdms::conformance::CaseScorer`).

use crate::util::{Bars, prepare_outputs};
use anyhow::{Result, bail};
use std::path::PathBuf;
use ztrs_epdms::conformance::CaseScorer;
use ztrs_vocab::Vocabulary;

#[derive(clap::Args)]
pub(crate) struct Args {
    /// A folder (searched recursively) or files of conformance cases (`.json` or `.json.gz`).
    #[arg(long, num_args = 1.., default_value = "data-fixtures/conformance")]
    cases: Vec<PathBuf>,
    /// The vocabulary that `vocab_index` proposals refer to.
    #[arg(long, default_value = "data-fixtures/vocab/navsim_8192.npy")]
    vocab: PathBuf,
    /// Write the summary as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Print at most this many mismatch lines (all are counted).
    #[arg(long, default_value_t = 200)]
    max_lines: usize,
}

pub(crate) fn run(args: Args) -> Result<()> {
    if let Some(json) = &args.json {
        prepare_outputs(&[("--vocab", &args.vocab)], &[("--json", json)])?;
    }
    let vocab = Vocabulary::load_npy(&args.vocab)?;
    let lookup = |i| vocab.poses(i);
    let options = ztrs_conformance::check::Options {
        cases: args.cases,
        max_lines: args.max_lines,
    };
    let report = ztrs_conformance::check::run(&options, &CaseScorer::new(&lookup), &Bars)?;
    print!("{report}");
    if let Some(json) = &args.json {
        ztrs_scene::files::write_json(json, &report.summary)?;
    }
    let mismatched = report.mismatches();
    if mismatched > 0 {
        bail!("{mismatched} mismatches against the reference");
    }
    Ok(())
}
