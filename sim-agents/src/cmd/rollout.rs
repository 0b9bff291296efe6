//! `rollout` and `copy-scale`.

use pushoff_proto::{Condition, outln};
use pushoff_sim::{rollout, shipped};

use super::scan::{Failure, why_no_push_off};
use super::*;

pub(crate) fn rollout_command(
    robot: &str,
    condition: &Condition,
    (phi, inv_k, time_exponent): (f64, f64, Option<f64>),
    skills: Option<&std::path::Path>,
    json: bool,
    mcap: Option<&std::path::Path>,
) -> anyhow::Result<()> {
    let robot = shipped::robot(robot)?;
    if let Some(e) = time_exponent {
        let max = pushoff_proto::TIME_EXPONENT_MAX;
        anyhow::ensure!((0.0..=max).contains(&e), "--time-exponent {e} is outside [0, {max}]");
    }
    let lib = shipped::library_file(skills)?;
    let skill = skill_of(&lib, condition)?;
    // The outcome echoes the exponent given (as an agent's outcome of a trial that carries one).
    let (outcome, trace) =
        pushoff_sim::rollout_with(&robot, skill, pushoff_sim::SkillParams { phi_deg: phi, inv_k, time_exponent })?;
    if let Some(path) = mcap {
        pushoff_sim::write_rollout_mcap(path, &robot, &outcome, &trace)?;
    }
    if json {
        outln!("{}", serde_json::to_string(&outcome)?);
        return Ok(());
    }
    let term = |v: Option<f64>, digits: usize| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.digits$}"));
    outln!(
        "{} {}: phi {phi} deg, 1/k {inv_k}: c_t {:.1} (c_p {} m, c_a {} deg, c_h {} deg), J {:.3} N s, F+ {:.2} N, contact {:.3} s{}",
        robot.config.name,
        condition,
        outcome.cost_total,
        term(outcome.cost_position, 3),
        term(outcome.cost_angle, 0),
        term(outcome.cost_heading, 1),
        outcome.impulse_ns,
        outcome.max_force_n,
        outcome.contact_duration_s,
        if outcome.succeeded() { "" } else { " (FAILED: see flags with --json)" }
    );
    Ok(())
}

pub(crate) fn copy_scale(robots: &[String], skills: Option<&std::path::Path>, json: bool) -> anyhow::Result<()> {
    use rayon::prelude::*;
    let lib = shipped::library_file(skills)?;
    if !json {
        outln!("| robot | condition | phi | 1/k | c_t | e_p (m) | J (N s) | F+ (N) | contact (s) | push-off |");
        outln!("|---|---|---|---|---|---|---|---|---|---|");
    }
    let mut all = Vec::new();
    let loaded: Vec<_> = robots.iter().map(|name| shipped::robot(name)).collect::<Result<_, _>>()?;
    for (arg, robot) in robots.iter().zip(loaded) {
        let summary = robot.summary();
        let mut failed = Vec::new();
        let rows: Vec<_> = lib
            .skills
            .par_iter()
            .map(|s| {
                let theta = pushoff_skill::retarget::copy_and_scale(&summary, s);
                rollout(&robot, s, theta.phi_deg, theta.inv_k)
            })
            .collect();
        for (s, r) in lib.skills.iter().zip(rows) {
            let (o, trace) = r?;
            // A push-off: the robot moves away from the wall after the contact.
            let away = trace.last().is_some_and(|t| t.velocity_mps.y > 0.0);
            if !(o.contact && !o.fell && away) {
                let first_other = trace.iter().find_map(|t| t.other_wall_link.clone());
                failed.push(Failure { condition: s.condition, outcome: o.clone(), away, first_other });
            }
            if !json {
                outln!(
                    "| {} | {} | 0 | {:.6} | {:.1} | {} | {:.3} | {:.2} | {:.3} | {} |",
                    robot.config.name,
                    s.condition,
                    o.inv_k,
                    o.cost_total,
                    o.pos_error_m.map_or_else(|| "-".to_owned(), |e| format!("{e:.2}")),
                    o.impulse_ns,
                    o.max_force_n,
                    o.contact_duration_s,
                    if o.contact && !o.fell && away { "yes" } else { "NO" }
                );
            }
            all.push(o);
        }
        if !json {
            for line in why_no_push_off(&robot.config.name, arg, lib.skills.len(), &failed) {
                outln!("{line}");
            }
        }
    }
    if json {
        outln!("{}", serde_json::to_string_pretty(&all)?);
    }
    Ok(())
}
