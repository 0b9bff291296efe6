//! `scan`: a grid of theta per case.

use std::path::PathBuf;

use pushoff_proto::{Condition, outln};
use pushoff_sim::shipped;

use super::*;

/// What `scan` was asked to do.
#[derive(Debug, clap::Args)]
pub(crate) struct ScanArgs {
    /// Robot: a shipped name or the path of a robot TOML.
    #[arg(long)]
    pub(crate) robot: String,
    /// Conditions, comma separated (default: every condition of the skill library).
    #[arg(long, value_delimiter = ',')]
    pub(crate) conditions: Vec<Condition>,
    /// Step of phi from -90 to 90 degrees, a divisor of 180.
    #[arg(long, default_value_t = 10.0)]
    pub(crate) phi_step: f64,
    /// Number of 1/k values from 0 to the robot's bound, both included.
    #[arg(long, default_value_t = 11)]
    pub(crate) inv_k_steps: usize,
    /// Skill library (default: the shipped one).
    #[arg(long)]
    pub(crate) skills: Option<PathBuf>,
    /// Print every rollout as a JSON array (grid order, condition by condition) instead of
    /// the table.
    #[arg(long)]
    pub(crate) json: bool,
}

pub(crate) fn scan_command(args: &ScanArgs) -> anyhow::Result<()> {
    let ScanArgs { robot, conditions, phi_step, inv_k_steps, skills, json } = args;
    let grid = pushoff_sim::scan::ScanGrid { phi_step_deg: *phi_step, inv_k_steps: *inv_k_steps };
    let (skills, json) = (skills.as_deref(), *json);
    let robot = shipped::robot(robot)?;
    let lib = shipped::library_file(skills)?;
    let skills: Vec<_> = if conditions.is_empty() {
        lib.skills.iter().collect()
    } else {
        conditions.iter().map(|c| skill_of(&lib, c)).collect::<Result<_, _>>()?
    };
    let points = grid.points(robot.config.skill.inv_k_max)?.len();
    if !json {
        outln!(
            "{}: {points} rollouts per condition (phi every {} deg, {} values of 1/k up to {})",
            robot.config.name,
            grid.phi_step_deg,
            grid.inv_k_steps,
            robot.config.skill.inv_k_max
        );
        outln!(
            "| condition | least c_t: phi, 1/k | c_t | e_p (m) | least e_p: phi, 1/k | e_p (m) | c_t | wall bound (m) |"
        );
        outln!("|---|---|---|---|---|---|---|---|");
    }
    let f2 = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.2}"));
    let (mut all, mut sums) = (Vec::new(), [0.0_f64; 3]);
    let mut under = [0_usize; 2];
    for skill in &skills {
        let s = pushoff_sim::scan::scan(&robot, skill, &grid)?;
        let c = s.best_cost();
        let e = s.best_error();
        let (ec, ee) = (c.pos_error_or_nan(), e.map_or(f64::NAN, pushoff_proto::RolloutOutcome::pos_error_or_nan));
        sums[0] += ec;
        sums[1] += ee;
        sums[2] += c.cost_total;
        under[0] += usize::from(ec < 0.2);
        under[1] += usize::from(ee < 0.2);
        if !json {
            outln!(
                "| {} | {:.0}, {:.4} | {:.1} | {} | {} | {} | {} | {} |",
                skill.condition,
                c.phi_deg,
                c.inv_k,
                c.cost_total,
                f2(c.pos_error_m),
                e.map_or_else(|| "-".to_owned(), |o| format!("{:.0}, {:.4}", o.phi_deg, o.inv_k)),
                f2(e.and_then(|o| o.pos_error_m)),
                e.map_or_else(|| "-".to_owned(), |o| format!("{:.1}", o.cost_total)),
                f2(s.bound_m)
            );
        }
        all.extend(s.rollouts);
    }
    if json {
        outln!("{}", serde_json::to_string_pretty(&all)?);
    } else {
        let n = skills.len() as f64;
        outln!(
            "mean over {}: at the least c_t e_p {:.3} m ({} under 0.2 m), c_t {:.1}; the least e_p {:.3} m ({} under 0.2 m)",
            pushoff_proto::count(skills.len(), "condition"),
            sums[0] / n,
            under[0],
            sums[2] / n,
            sums[1] / n,
            under[1]
        );
    }
    Ok(())
}
