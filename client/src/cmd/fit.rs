//! `pushoff fit`.

use pushoff_proto::{Message as _, outln};
use std::path::Path;
use std::time::Instant;

use anyhow::Context as _;
use pushoff_skill::{AnalysisSettings, PushAnalysis, fit_library};

use super::AnalysisOpts;

/// Fits the skill library of `dir` and writes it to `out`.
pub fn run(dir: &Path, out: &Path, opts: &AnalysisOpts) -> anyhow::Result<()> {
    let (analyses, settings) = super::load_and_analyze(dir, opts)?;
    write(&analyses, &settings, dir, out)
}

/// Fits the skill library of `analyses` (of the recordings in `dir`) and writes it to `out`.
pub fn write(analyses: &[PushAnalysis], settings: &AnalysisSettings, dir: &Path, out: &Path) -> anyhow::Result<()> {
    let start = Instant::now();
    let library = fit_library(analyses, &super::describe_source(dir, analyses), settings.describe())?;
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).with_context(|| format!("creating {}", parent.display()))?;
    }
    std::fs::write(out, library.to_json_pretty()).with_context(|| format!("writing {}", out.display()))?;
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
