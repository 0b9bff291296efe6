//! `pushoff fit`.

use pushoff_proto::outln;
use std::path::Path;
use std::time::Instant;

use pushoff_skill::{AnalysisSettings, PushAnalysis};

use super::AnalysisOpts;

/// Fits the skill library of `dir` and writes it to `out`.
pub fn run(dir: &Path, out: &Path, opts: &AnalysisOpts) -> anyhow::Result<()> {
    let (analyses, settings) = super::load_and_analyze(dir, opts)?;
    write(&analyses, &settings, dir, out)
}

/// Fits the skill library of `analyses` (of the recordings in `dir`) and writes it to `out`.
pub fn write(analyses: &[PushAnalysis], settings: &AnalysisSettings, dir: &Path, out: &Path) -> anyhow::Result<()> {
    let start = Instant::now();
    let library = pushoff_skill::study::fit_to(analyses, settings, dir, out)?;
    outln!(
        "fit: {} skills from {} recordings -> {} (schema version {}, {:.1} s)",
        library.skills.len(),
        library.n_recordings,
        out.display(),
        library.schema_version,
        start.elapsed().as_secs_f64()
    );
    for s in &library.skills {
        outln!(
            "  {:<14} {:2} pushes, {:2} subjects, contact {:.3} +- {:.3} s, hand rms {:.3} m, force rms {:.1} N, push-off {:5.1} deg, heading {:5.1} deg",
            s.condition.name(),
            s.n_pushes,
            s.n_subjects,
            s.duration_s.mean,
            s.duration_s.std,
            s.hand_in_com.rms_m.iter().map(|v| v * v).sum::<f64>().sqrt(),
            s.force_in_com.rms_n.iter().map(|v| v * v).sum::<f64>().sqrt(),
            s.targets.push_off_angle_deg,
            s.targets.heading_deg,
        );
    }
    Ok(())
}
