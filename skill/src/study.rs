//! The human study as steps on folders, shared by the `pushoff` CLI (`synth`, `analyze`, `fit`,
//! `study`) and `pushoff-server run`: synthesise the recordings into a folder, analyse a folder
//! of recordings (bad ones and copies skipped, each said why), write Table I with the per-push
//! CSV and the figures, fit and write the skill library.

use std::path::{Path, PathBuf};

use pushoff_proto::{Message as _, SkillLibrary};
use rayon::prelude::*;

use crate::analysis::{AnalysisSettings, PushAnalysis, analyze, table1};
use crate::error::FileError;
use crate::fit::{FitError, fit_library};
use crate::mcap_io::{read_recording, recording_files, write_recording};
use crate::synth::{SynthConfig, SynthError, synthesize_push};
use crate::table::{table1_csv, table1_markdown};

/// A step of the study that failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// A file or folder that cannot be read or written.
    #[error(transparent)]
    File(#[from] FileError),
    /// The synthesis refused its settings.
    #[error(transparent)]
    Synth(#[from] SynthError),
    /// The fit failed.
    #[error(transparent)]
    Fit(#[from] FitError),
    /// A folder without recordings.
    #[error("{} holds no *.mcap recordings", .0.display())]
    NoRecordings(PathBuf),
    /// A folder none of whose recordings could be analysed.
    #[error("no recording in {} could be analysed: {}", .dir.display(), first_reasons(.reasons))]
    NoneAnalysed {
        /// The folder.
        dir: PathBuf,
        /// Why each was skipped.
        reasons: Vec<String>,
    },
    /// A recording that cannot be used (strict mode stops at the first).
    #[error("{path}: {why}")]
    Skipped {
        /// The file.
        path: PathBuf,
        /// Why.
        why: String,
    },
}

fn first_reasons(reasons: &[String]) -> String {
    let shown: Vec<&str> = reasons.iter().take(3).map(String::as_str).collect();
    let more = reasons.len().saturating_sub(3);
    if more > 0 { format!("{}; and {more} more", shown.join("; ")) } else { shown.join("; ") }
}

/// Writes the synthetic study (`config`: subjects, conditions, repetitions, seed) into `dir`,
/// one MCAP per push, in parallel; `tick` is called after each. Returns (recordings, bytes).
pub fn synthesize_to(dir: &Path, config: &SynthConfig, tick: &(dyn Fn() + Sync)) -> Result<(usize, u64), StudyError> {
    std::fs::create_dir_all(dir).map_err(|e| FileError::io(dir, e))?;
    config.validate()?;
    let subjects = config.subjects();
    let jobs: Vec<_> = (0..subjects.len())
        .flat_map(|s| config.conditions.iter().flat_map(move |c| (1..=config.repetitions).map(move |r| (s, *c, r))))
        .collect();
    let bytes = jobs
        .par_iter()
        .map(|(s, c, r)| -> Result<u64, StudyError> {
            let (rec, truth) = synthesize_push(config, &subjects[*s], *s, c, *r)?;
            let path = dir.join(format!("{}.mcap", rec.name));
            write_recording(&path, &rec, Some(&truth))?;
            tick();
            Ok(std::fs::metadata(&path).map_or(0, |m| m.len()))
        })
        .sum::<Result<u64, StudyError>>()?;
    Ok((jobs.len(), bytes))
}

/// The analyses of a folder: every `*.mcap` read and analysed in parallel (`tick` after each).
/// A recording that cannot be used, or a second file holding a recording of the same name (a
/// copy, counted once), is skipped and listed with why, or, when `strict`, stops the analysis.
/// At least one must succeed.
pub fn analyze_folder(
    dir: &Path,
    settings: &AnalysisSettings,
    strict: bool,
    tick: &(dyn Fn() + Sync),
) -> Result<(Vec<PushAnalysis>, Vec<StudyError>), StudyError> {
    let files = recording_files(dir)?;
    if files.is_empty() {
        return Err(StudyError::NoRecordings(dir.to_owned()));
    }
    let results: Vec<Result<PushAnalysis, StudyError>> = files
        .par_iter()
        .map(|f| {
            let r = read_recording(f).map_err(StudyError::from).and_then(|(rec, _)| {
                analyze(&rec, settings).map_err(|e| StudyError::Skipped { path: f.clone(), why: e.to_string() })
            });
            tick();
            r
        })
        .collect();
    let mut analyses: Vec<PushAnalysis> = Vec::with_capacity(results.len());
    let mut skipped = Vec::new();
    let mut seen: std::collections::HashMap<String, &Path> = std::collections::HashMap::new();
    for (r, file) in results.into_iter().zip(&files) {
        let r = r.and_then(|a| match seen.get(&a.recording) {
            Some(first) => Err(StudyError::Skipped {
                path: file.clone(),
                why: format!(
                    "recording {} is already in {} (a duplicate is counted once)",
                    a.recording,
                    first.display()
                ),
            }),
            None => {
                seen.insert(a.recording.clone(), file);
                Ok(a)
            }
        });
        match r {
            Ok(a) => analyses.push(a),
            Err(e) if strict => return Err(e),
            Err(e) => skipped.push(e),
        }
    }
    if analyses.is_empty() {
        let reasons = skipped.iter().map(ToString::to_string).collect();
        return Err(StudyError::NoneAnalysed { dir: dir.to_owned(), reasons });
    }
    Ok((analyses, skipped))
}

/// What a skill library or table says it came from: the number of recordings, their sources
/// (e.g. `pushoff synth seed 1`, `C3D file trial01.c3d`) and the folder's name, never a path
/// that only means something on this machine.
pub fn describe_source(dir: &Path, analyses: &[PushAnalysis]) -> String {
    let folder = dir.file_name().map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into_owned());
    let mut sources: Vec<&str> = analyses.iter().map(|a| a.source.as_str()).collect();
    sources.sort_unstable();
    sources.dedup();
    let shown = if sources.len() <= 3 { sources.join(", ") } else { format!("{} sources", sources.len()) };
    format!("{} recordings ({shown}) from folder {folder}", analyses.len())
}

/// What agreement with the paper means for synthetic recordings.
pub const SYNTHETIC_NOTE: &str = "\nThese recordings are synthetic (`pushoff synth`): each push is drawn around the paper's \
Table I means for its condition (peak force, J_n, Dp_tn, with subject and repetition variability and sensor noise), \
so agreement here shows that the analysis recovers what the generator put in: a calibration check of the analysis, \
not a finding about people. The test `calibration::every_condition_within_15_percent_of_table_i` bounds every mean \
at 15 %.\n";

/// Per-push results as CSV.
pub fn pushes_csv(analyses: &[PushAnalysis]) -> String {
    use std::fmt::Write as _;
    let mut s = String::from(
        "recording,subject,condition,mass_kg,t0_s,tf_s,peak_force_N,jn_Ns,dptn_Ns,ratio_pct,push_off_angle_deg,heading_end_deg,dx_2s_m,dy_2s_m,approach_speed_mps\n",
    );
    for a in analyses {
        // Writing into a String cannot fail.
        let _ = writeln!(
            s,
            "{},{},{},{:.1},{:.4},{:.4},{:.2},{:.3},{:.3},{:.1},{:.2},{:.2},{:.4},{:.4},{:.3}",
            a.recording,
            a.subject_id,
            a.condition,
            a.mass_kg,
            a.contact_s[0],
            a.contact_s[1],
            a.peak_force_n,
            a.jn_n_s,
            a.dptn_n_s,
            a.ratio_pct(),
            a.push_off_angle_deg,
            a.heading_end_deg,
            a.displacement_m[0],
            a.displacement_m[1],
            a.approach_speed_mps
        );
    }
    s
}

/// Writes `table1.csv`, `table1.md` (with [`SYNTHETIC_NOTE`] when every recording is
/// synthetic), `pushes.csv` and the figures (`plots/`) of `analyses` (of the recordings in
/// `dir`) into `out`; returns Table I's rows and the figure files.
pub fn write_analysis(
    analyses: &[PushAnalysis],
    settings: &AnalysisSettings,
    dir: &Path,
    out: &Path,
) -> Result<(Vec<crate::table::Table1Row>, Vec<PathBuf>), StudyError> {
    std::fs::create_dir_all(out).map_err(|e| FileError::io(out, e))?;
    let rows = table1(analyses);
    let write = |name: &str, text: String| -> Result<(), StudyError> {
        let p = out.join(name);
        std::fs::write(&p, text).map_err(|e| StudyError::File(FileError::io(&p, e)))
    };
    write("table1.csv", table1_csv(&rows))?;
    let source = describe_source(dir, analyses);
    let mut md = table1_markdown(&rows, &source, &settings.describe());
    if analyses.iter().all(|a| a.source.starts_with("pushoff synth")) {
        md.push_str(SYNTHETIC_NOTE);
    }
    write("table1.md", md)?;
    write("pushes.csv", pushes_csv(analyses))?;
    let library = fit_library(analyses, &source, settings.describe())?;
    let figures = crate::plots::write_all(analyses, &library.skills, &out.join("plots"))?;
    Ok((rows, figures))
}

/// Fits the skill library of `analyses` (of the recordings in `dir`) and writes it to `out`.
pub fn fit_to(
    analyses: &[PushAnalysis],
    settings: &AnalysisSettings,
    dir: &Path,
    out: &Path,
) -> Result<SkillLibrary, StudyError> {
    let library = fit_library(analyses, &describe_source(dir, analyses), settings.describe())?;
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| FileError::io(parent, e))?;
    }
    std::fs::write(out, library.to_json_pretty()).map_err(|e| FileError::io(out, e))?;
    Ok(library)
}
