//! `pushoff study`: synth, analyze and fit in one go (the recordings analysed once).

use pushoff_proto::outln;
use std::path::Path;

/// Runs the whole offline study into `out`.
pub fn run(out: &Path, seed: u64) -> anyhow::Result<()> {
    let recordings = out.join("recordings");
    super::synth::run(&recordings, seed)?;
    let (analyses, settings) = super::load_and_analyze(&recordings, &super::AnalysisOpts::standard())?;
    super::analyze::write(&analyses, &settings, &recordings, &out.join("analysis"))?;
    super::fit::write(&analyses, &settings, &recordings, &out.join("skills.json"))?;
    outln!("study: done; see {}/analysis/table1.md and {}/skills.json", out.display(), out.display());
    Ok(())
}
