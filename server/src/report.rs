//! Pictures and logs of a finished optimisation: the paper's Fig. 8 (one skill on the human and
//! on each robot), Fig. 9 (optimised pushes: CoM path, target circle, push-off directions), Figs.
//! 10 and 11 (top-view CoM paths of the optimised skills with their targets), CMA-ES convergence
//! per robot, and one MCAP per robot holding the best rollout of every case.

use std::path::{Path, PathBuf};

use pushoff_proto::{CampaignResult, ConditionSkill, RolloutOutcome, SkillLibrary, Speed};
use pushoff_sim::{LogError, Robot, RolloutError, SkillParams, TraceSample, rollout_with, write_rollouts_mcap};
use pushoff_skill::plots::{RGBColor, Sketch};
use pushoff_skill::retarget::{RetargetedSkill, copy_and_scale};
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
                    rollout_with(robot, skill, SkillParams {
                        phi_deg: r.best.phi_deg,
                        inv_k: r.best.inv_k,
                        time_exponent: r.best.time_exponent,
                    })
                        .map(|(o, trace)| (skill.clone(), o, trace))
                        .map_err(|cause| ReportError::Rollout { campaign: r.campaign.to_string(), cause }),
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
        let fig9 = plots.join(format!("fig9_{name}.svg"));
        pushoff_skill::plots::sketches(&fig9_panels(robot, &runs), 2, &fig9)?;
        files.push(fig9);
        let series: Vec<(String, Vec<f64>)> =
            mine.iter().map(|r| (r.best.condition.name(), r.best_cost_per_generation.clone())).collect();
        let conv = plots.join(format!("convergence_{name}.svg"));
        pushoff_skill::plots::convergence(&format!("{name}: CMA-ES best c_t per generation"), &series, &conv)?;
        files.push(conv);
    }
    let fig8_skill = FIG8_CONDITION.parse().ok().and_then(|c| lib.get(&c)).or(lib.skills.first());
    if let Some(skill) = fig8_skill {
        let fig8 = plots.join("fig8_skill_on_bodies.svg");
        pushoff_skill::plots::sketches(&fig8_panels(skill, robots), 3, &fig8)?;
        files.push(fig8);
    }
    Ok(files)
}

/// The condition Fig. 8 shows.
const FIG8_CONDITION: &str = "walking-0-45";

/// The cases Fig. 9 shows (the paper's choice: shallow and acute, both speeds), where run.
const FIG9_CASES: [&str; 4] = ["walking-0-45", "walking-45-90", "jogging-0-90", "jogging-45-60"];

const WALL: RGBColor = RGBColor(0, 0, 0);
const PATH: RGBColor = RGBColor(31, 119, 180);
const TARGET: RGBColor = RGBColor(214, 39, 40);
const ACHIEVED: RGBColor = RGBColor(44, 160, 44);
const FORCE: RGBColor = RGBColor(148, 103, 189);
const GREY: RGBColor = RGBColor(160, 160, 160);

/// Fig. 8: the skill of one condition on the human (hand path and combined path in the CoM
/// frame) and on each robot (retargeted at copy-and-scale, in its body frame), top view with x
/// forward up and y left to the left; the force offsets as arrows.
fn fig8_panels(skill: &ConditionSkill, robots: &[Robot]) -> Vec<Sketch> {
    let top = |p: [f64; 3]| (-p[1], p[0]);
    let ts: Vec<f64> = (0..=40).map(|i| f64::from(i) / 40.0).collect();
    let axes = ("right (m)".to_owned(), "forward (m)".to_owned());
    let mut panels = Vec::new();
    // The human: 1/k so that the largest offset is a tenth of the reach.
    let peak = ts.iter().map(|&t| skill.force_in_com.eval(t)).map(|f| f[0].hypot(f[1])).fold(1e-9, f64::max);
    let inv_k = 0.1 * skill.human.arm_reach_m / peak;
    let hand: Vec<_> = ts.iter().map(|&t| top(skill.hand_in_com.eval(t))).collect();
    let combined: Vec<_> = ts.iter().map(|&t| top(skill.xi_push(t, inv_k))).collect();
    panels.push(Sketch {
        title: format!(
            "{}: the human ({:.0} kg, reach {:.2} m)",
            skill.condition, skill.human.mass_kg, skill.human.arm_reach_m
        ),
        axes: axes.clone(),
        lines: vec![
            ("hand path".into(), PATH, hand.clone()),
            (format!("with (1/k) F, 1/k {inv_k:.5}"), FORCE, combined.clone()),
        ],
        arrows: hand.iter().zip(&combined).step_by(8).map(|(a, b)| (String::new(), FORCE, *a, *b)).collect(),
        points: vec![("CoM".into(), TARGET, (0.0, 0.0)), ("shoulder".into(), WALL, top(skill.human.shoulder_in_com_m))],
        ..Sketch::default()
    });
    for robot in robots {
        let summary = robot.summary();
        let theta = copy_and_scale(&summary, skill);
        let plain = RetargetedSkill::new(&summary, skill, 0.0, 0.0);
        let pushed = RetargetedSkill::new(&summary, skill, 0.0, theta.inv_k);
        let sh = robot.base_from_shoulder.translation.vector;
        let body = |v: nalgebra::Vector3<f64>| top([v.x + sh.x, v.y + sh.y, v.z + sh.z]);
        let hand: Vec<_> = ts.iter().map(|&t| body(plain.push_m(t))).collect();
        let combined: Vec<_> = ts.iter().map(|&t| body(pushed.push_m(t))).collect();
        panels.push(Sketch {
            title: format!(
                "{} ({:.1} kg, reach {:.2} m): s {:.2}, 1/k {:.5}",
                summary.name, summary.mass_kg, summary.reach_m, plain.scale, theta.inv_k
            ),
            axes: axes.clone(),
            lines: vec![("hand path".into(), PATH, hand.clone()), ("with (1/k) F".into(), FORCE, combined.clone())],
            circles: vec![("workspace".into(), GREY, top([sh.x, sh.y, sh.z]), plain.workspace_m)],
            arrows: hand.iter().zip(&combined).step_by(8).map(|(a, b)| (String::new(), FORCE, *a, *b)).collect(),
            points: vec![
                ("body origin".into(), TARGET, (0.0, 0.0)),
                ("shoulder".into(), WALL, top([sh.x, sh.y, sh.z])),
            ],
        });
    }
    panels
}

/// Fig. 9: optimised pushes of a few cases: the CoM path from the start, the wall, the target
/// with the 0.2 m circle of a good push, and from first contact the target push-off direction
/// and the achieved one (the CoM velocity 0.5 s after contact), 0.5 m long.
fn fig9_panels(robot: &Robot, runs: &[(ConditionSkill, RolloutOutcome, Vec<TraceSample>)]) -> Vec<Sketch> {
    let summary = robot.summary();
    let mut picked: Vec<&(ConditionSkill, RolloutOutcome, Vec<TraceSample>)> =
        FIG9_CASES.iter().filter_map(|c| runs.iter().find(|r| r.0.condition.name() == *c)).collect();
    if picked.is_empty() {
        picked = runs.iter().take(4).collect();
    }
    picked
        .into_iter()
        .map(|(skill, o, trace)| {
            let path: Vec<(f64, f64)> = trace.iter().step_by(20).map(|t| (t.com_m.x, t.com_m.y)).collect();
            let (x0, x1) = path.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
            let mut sketch = Sketch {
                title: format!(
                    "{} {}: phi {:.1} deg, 1/k {:.5}, e_p {:.2} m",
                    summary.name,
                    skill.condition,
                    o.phi_deg,
                    o.inv_k,
                    o.pos_error_or_nan()
                ),
                axes: ("x along the wall (m)".into(), "y from the wall (m)".into()),
                lines: vec![("wall".into(), WALL, vec![(x0 - 0.2, 0.0), (x1 + 0.2, 0.0)]), ("CoM".into(), PATH, path)],
                ..Sketch::default()
            };
            if let Some(tc) = o.first_contact_s
                && let Some(at) = trace.iter().find(|t| t.t_s >= tc)
            {
                let d = pushoff_skill::retarget::target_displacement_m(&summary, skill);
                let c = (at.com_m.x, at.com_m.y);
                sketch.circles.push(("target, 0.2 m".into(), TARGET, (c.0 + d[0], c.1 + d[1]), 0.2));
                let dir = |deg: f64| (c.0 + 0.5 * deg.to_radians().cos(), c.1 + 0.5 * deg.to_radians().sin());
                sketch.arrows.push(("target push-off".into(), TARGET, c, dir(skill.targets.push_off_angle_deg)));
                if let Some(later) = trace.iter().find(|t| t.t_s >= tc + 0.5) {
                    let v = later.velocity_mps;
                    sketch.arrows.push(("achieved".into(), ACHIEVED, c, dir(v.y.atan2(v.x).to_degrees())));
                }
                sketch.points.push(("first contact".into(), WALL, c));
            }
            sketch
        })
        .collect()
}
