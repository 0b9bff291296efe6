//! `pushoff analyze`.

use pushoff_proto::outln;
use std::path::Path;
use std::time::Instant;

use pushoff_skill::{AnalysisSettings, PushAnalysis};

use super::AnalysisOpts;

/// Analyses `dir` into `out`; returns the analyses and the settings used.
pub fn run(dir: &Path, out: &Path, opts: &AnalysisOpts) -> anyhow::Result<(Vec<PushAnalysis>, AnalysisSettings)> {
    let (analyses, settings) = super::load_and_analyze(dir, opts)?;
    write(&analyses, &settings, dir, out)?;
    Ok((analyses, settings))
}

/// Writes Table I, the per-push CSV and the figures of `analyses` (of the recordings in `dir`)
/// into `out`, and prints each condition beside the paper.
pub fn write(analyses: &[PushAnalysis], settings: &AnalysisSettings, dir: &Path, out: &Path) -> anyhow::Result<()> {
    let start = Instant::now();
    let (rows, figures) = pushoff_skill::study::write_analysis(analyses, settings, dir, out)?;
    outln!(
        "analyze: {}, {} -> {}/table1.csv, table1.md, pushes.csv and {} figures in plots/ ({:.1} s)",
        pushoff_proto::count(analyses.len(), "recording"),
        pushoff_proto::count(rows.len(), "condition"),
        out.display(),
        figures.len(),
        start.elapsed().as_secs_f64()
    );
    for r in &rows {
        let paper = pushoff_skill::paper_row(&r.condition);
        let rel = |ours: f64, p: Option<f64>| {
            p.map_or(String::new(), |p| format!(" ({:+.1} %)", pushoff_skill::rel_diff_pct(ours, p)))
        };
        outln!(
            "  {:<14} F {:6.1} N{}  J_n {:5.1} N s{}  Dp_tn {:6.1} N s{}",
            r.condition.name(),
            r.fw_max_mean_n,
            rel(r.fw_max_mean_n, paper.as_ref().map(|p| p.fw_max_mean_n)),
            r.jn_mean_n_s,
            rel(r.jn_mean_n_s, paper.as_ref().map(|p| p.jn_mean_n_s)),
            r.dptn_mean_n_s,
            rel(r.dptn_mean_n_s, paper.as_ref().map(|p| p.dptn_mean_n_s)),
        );
    }
    Ok(())
}
