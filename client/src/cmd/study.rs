//! `pushoff study`: synth, analyze and fit in one go.

use pushoff_proto::outln;
use std::path::Path;

/// Runs the whole offline study into `out`.
pub fn run(out: &Path, seed: u64) -> anyhow::Result<()> {
    let recordings = out.join("recordings");
    super::synth::run(&recordings, seed)?;
    let opts = super::AnalysisOpts { cutoff_hz: 6.0, de_leva_com: false, threshold_n: 10.0, strict: true };
    super::analyze::run(&recordings, &out.join("analysis"), &opts)?;
    super::fit::run(&recordings, &out.join("skills.json"), &opts)?;
    outln!("study: done; see {}/analysis/table1.md and {}/skills.json", out.display(), out.display());
    Ok(())
}
