//! Pictures and logs of a finished optimisation: the paper's Figs. 10 and 11 (top-view CoM paths
//! of the optimised skills with their targets), CMA-ES convergence per robot, and one MCAP per
//! robot holding the best rollout of every case.

use std::path::{Path, PathBuf};

use pushoff_proto::{CampaignResult, SkillLibrary, Speed};
use pushoff_sim::{LogError, Robot, RolloutError, rollout, write_rollouts_mcap};
use rayon::prelude::*;

/// A report that could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// A folder that cannot be created.
    #[error("creating {path}: {cause}")]
    Folder {
        /// The folder.
        path: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
    /// A plot that cannot be drawn.
    #[error(transparent)]
    Plot(#[from] pushoff_skill::FileError),
    /// An MCAP log that cannot be written.
    #[error(transparent)]
    Log(#[from] LogError),
    /// A best theta that no longer rolls out (the robot or library changed since the run).
    #[error("re-running the best rollout of {campaign}: {cause}")]
    Rollout {
        /// The campaign.
        campaign: String,
        /// Why it failed.
        cause: RolloutError,
    },
}

/// Writes `out/plots/fig10_ballbot.svg`-style top views (`fig_paths_<robot>.svg`), convergence
/// plots (`convergence_<robot>.svg`) and `out/mcap/<robot>.mcap` (the best rollout of each case,
/// in condition order, see [`write_rollouts_mcap`]); returns the files.
pub fn write_report(
    results: &[CampaignResult],
    robots: &[Robot],
    lib: &SkillLibrary,
    out: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    let plots = out.join("plots");
    let mcaps = out.join("mcap");
    for dir in [&plots, &mcaps] {
        std::fs::create_dir_all(dir).map_err(|cause| ReportError::Folder { path: dir.clone(), cause })?;
    }
    let mut files = Vec::new();
    for robot in robots {
        let name = &robot.config.name;
        let mine: Vec<&CampaignResult> = results.iter().filter(|r| &r.best.robot == name).collect();
        if mine.is_empty() {
            continue;
        }
        // Re-run each best theta for its trace (rollouts are deterministic). A campaign whose
        // condition the library lacks is left out of the pictures, with a warning.
        let runs: Vec<_> = mine
            .par_iter()
            .filter_map(|r| {
                let Some(skill) = lib.get(&r.best.condition) else {
                    tracing::warn!(campaign = %r.campaign, "left out of the report: the skill library has no such condition");
                    return None;
                };
                Some(
                    rollout(robot, skill, r.best.phi_deg, r.best.inv_k)
                        .map(|(o, trace)| (skill.clone(), o, trace))
                        .map_err(|cause| ReportError::Rollout { campaign: r.campaign.clone(), cause }),
                )
            })
            .collect::<Result<_, _>>()?;
        let mut panels = Vec::new();
        for speed in Speed::ALL {
            for entry in [0.0, 45.0] {
                let mut paths = Vec::new();
                let mut targets = Vec::new();
                for (skill, o, trace) in runs
                    .iter()
                    .filter(|(s, ..)| s.condition.speed == speed && (s.condition.entry_deg - entry).abs() < 1e-9)
                {
                    let pts: Vec<(f64, f64)> = trace.iter().step_by(20).map(|t| (t.com_m.x, t.com_m.y)).collect();
                    paths.push((format!("exit {}", skill.condition.exit_deg), skill.condition.exit_deg, pts));
                    if let Some(tc) = o.first_contact_s
                        && let Some(at) = trace.iter().find(|t| t.t_s >= tc)
                    {
                        let d = pushoff_skill::retarget::target_displacement_m(&robot.summary(), skill);
                        targets.push((at.com_m.x + d[0], at.com_m.y + d[1]));
                    }
                }
                panels.push((format!("{name}, {speed}, entry {entry} deg: optimised CoM paths"), paths, targets));
            }
        }
        // One MCAP per robot: the best rollout of every case, one after another.
        let cases: Vec<(String, &pushoff_proto::RolloutOutcome, &[pushoff_sim::TraceSample])> =
            runs.iter().map(|(skill, o, trace)| (skill.condition.name(), o, trace.as_slice())).collect();
        let file = mcaps.join(format!("{name}.mcap"));
        write_rollouts_mcap(&file, robot, &cases)?;
        files.push(file);
        let fig = plots.join(format!("fig_paths_{name}.svg"));
        pushoff_skill::plots::top_view_panels(&panels, &fig)?;
        files.push(fig);
        let series: Vec<(String, Vec<f64>)> =
            mine.iter().map(|r| (r.best.condition.name(), r.best_cost_per_generation.clone())).collect();
        let conv = plots.join(format!("convergence_{name}.svg"));
        pushoff_skill::plots::convergence(&format!("{name}: CMA-ES best c_t per generation"), &series, &conv)?;
        files.push(conv);
    }
    Ok(files)
}
