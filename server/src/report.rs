//! Pictures and logs of a finished optimisation: the paper's Figs. 10 and 11 (top-view CoM paths
//! of the optimised skills with their targets), CMA-ES convergence per robot, and one MCAP per
//! robot holding the best rollout of every case.

use std::path::{Path, PathBuf};

use pushoff_proto::{SkillLibrary, Speed};
use pushoff_sim::{Robot, rollout, write_rollouts_mcap};
use rayon::prelude::*;

use crate::campaign::CampaignResult;

/// A report that could not be written.
#[derive(Debug, thiserror::Error)]
#[error("report: {0}")]
pub struct ReportError(pub String);

/// Writes `out/plots/fig10_ballbot.svg`-style top views (`fig_paths_<robot>.svg`), convergence
/// plots (`convergence_<robot>.svg`) and `out/mcap/<robot>.mcap` (the best rollout of each case,
/// in condition order, see [`write_rollouts_mcap`]); returns the files.
pub fn write_report(
    results: &[CampaignResult],
    robots: &[Robot],
    lib: &SkillLibrary,
    out: &Path,
) -> Result<Vec<PathBuf>, ReportError> {
    let err = |e: &dyn std::fmt::Display| ReportError(e.to_string());
    let plots = out.join("plots");
    let mcaps = out.join("mcap");
    std::fs::create_dir_all(&plots).map_err(|e| err(&e))?;
    std::fs::create_dir_all(&mcaps).map_err(|e| err(&e))?;
    let mut files = Vec::new();
    for robot in robots {
        let name = &robot.config.name;
        let mine: Vec<&CampaignResult> = results.iter().filter(|r| &r.best.robot == name).collect();
        if mine.is_empty() {
            continue;
        }
        // Re-run each best theta for its trace (rollouts are deterministic).
        let runs: Vec<_> = mine
            .par_iter()
            .filter_map(|r| {
                let skill = lib.get(&r.best.condition)?;
                let (o, trace) = rollout(robot, skill, r.best.phi_deg, r.best.inv_k).ok()?;
                Some((skill.clone(), o, trace))
            })
            .collect();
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
                        let s = (robot.reach_m / skill.human.arm_reach_m).sqrt();
                        let d = skill.targets.displacement_2s_m;
                        targets.push((at.com_m.x + s * d[0], at.com_m.y + s * d[1]));
                    }
                }
                panels.push((format!("{name}, {speed}, entry {entry} deg: optimised CoM paths"), paths, targets));
            }
        }
        // One MCAP per robot: the best rollout of every case, one after another.
        let cases: Vec<(String, &pushoff_proto::RolloutOutcome, &[pushoff_sim::TraceSample])> =
            runs.iter().map(|(skill, o, trace)| (skill.condition.name(), o, trace.as_slice())).collect();
        let file = mcaps.join(format!("{name}.mcap"));
        write_rollouts_mcap(&file, robot, &cases).map_err(|e| err(&e))?;
        files.push(file);
        let fig = plots.join(format!("fig_paths_{name}.svg"));
        pushoff_skill::plots::top_view_panels(&panels, &fig).map_err(|e| err(&e))?;
        files.push(fig);
        let series: Vec<(String, Vec<f64>)> =
            mine.iter().map(|r| (r.best.condition.name(), r.best_cost_per_generation.clone())).collect();
        let conv = plots.join(format!("convergence_{name}.svg"));
        pushoff_skill::plots::convergence(&format!("{name}: CMA-ES best c_t per generation"), &series, &conv)
            .map_err(|e| err(&e))?;
        files.push(conv);
    }
    Ok(files)
}
