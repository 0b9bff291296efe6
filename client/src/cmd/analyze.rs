//! `pushoff analyze`.

use pushoff_proto::outln;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::Context as _;
use pushoff_skill::{AnalysisSettings, PushAnalysis, fit_library, plots, table1, table1_csv, table1_markdown};

use super::AnalysisOpts;

/// What agreement with the paper means for synthetic recordings.
const SYNTHETIC_NOTE: &str = "\nThese recordings are synthetic (`pushoff synth`): each push is drawn around the paper's \
Table I means for its condition (peak force, J_n, Dp_tn, with subject and repetition variability and sensor noise), \
so agreement here shows that the analysis recovers what the generator put in: a calibration check of the analysis, \
not a finding about people. The test `calibration::every_condition_within_15_percent_of_table_i` bounds every mean \
at 15 %.\n";

/// Per-push results as CSV.
fn pushes_csv(analyses: &[PushAnalysis]) -> String {
    let mut s = String::from(
        "recording,subject,condition,mass_kg,t0_s,tf_s,peak_force_N,jn_Ns,dptn_Ns,ratio_pct,push_off_angle_deg,heading_end_deg,dx_2s_m,dy_2s_m\n",
    );
    for a in analyses {
        // Writing into a String cannot fail.
        let _ = writeln!(
            s,
            "{},{},{},{:.1},{:.4},{:.4},{:.2},{:.3},{:.3},{:.1},{:.2},{:.2},{:.4},{:.4}",
            a.recording,
            a.subject_id,
            a.condition,
            a.mass_kg,
            a.contact_s[0],
            a.contact_s[1],
            a.peak_force_n,
            a.jn_ns,
            a.dptn_ns,
            a.ratio_pct(),
            a.push_off_angle_deg,
            a.heading_end_deg,
            a.displacement_m[0],
            a.displacement_m[1]
        );
    }
    s
}

/// Analyses `dir` into `out`; returns the analyses and the settings used.
pub fn run(dir: &Path, out: &Path, opts: &AnalysisOpts) -> anyhow::Result<(Vec<PushAnalysis>, AnalysisSettings)> {
    let (analyses, settings) = super::load_and_analyze(dir, opts)?;
    write(&analyses, &settings, dir, out)?;
    Ok((analyses, settings))
}

/// Writes Table I, the per-push CSV and the figures of `analyses` (of the recordings in `dir`)
/// into `out`.
pub fn write(analyses: &[PushAnalysis], settings: &AnalysisSettings, dir: &Path, out: &Path) -> anyhow::Result<()> {
    let start = Instant::now();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let rows = table1(analyses);
    let write = |name: &str, text: String| -> anyhow::Result<()> {
        let p = out.join(name);
        std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))
    };
    write("table1.csv", table1_csv(&rows))?;
    let source = super::describe_source(dir, analyses);
    let mut md = table1_markdown(&rows, &source, &settings.describe());
    if analyses.iter().all(|a| a.source.starts_with("pushoff synth")) {
        md.push_str(SYNTHETIC_NOTE);
    }
    write("table1.md", md)?;
    write("pushes.csv", pushes_csv(analyses))?;
    let library = fit_library(analyses, &source, settings.describe())?;
    let figures = plots::write_all(analyses, &library.skills, &out.join("plots"))?;
    outln!(
        "analyze: {} recordings, {} conditions -> {}/table1.csv, table1.md, pushes.csv and {} figures in plots/ ({:.1} s)",
        analyses.len(),
        rows.len(),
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
            r.jn_mean_ns,
            rel(r.jn_mean_ns, paper.as_ref().map(|p| p.jn_mean_ns)),
            r.dptn_mean_ns,
            rel(r.dptn_mean_ns, paper.as_ref().map(|p| p.dptn_mean_ns)),
        );
    }
    Ok(())
}
