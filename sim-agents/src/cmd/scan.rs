//! `scan`: a grid of theta per case.

use pushoff_proto::{Condition, RolloutOutcome, outln};
use pushoff_sim::shipped;

use super::*;

/// A copy-and-scale rollout that gave no push-off.
pub(crate) struct Failure {
    pub(crate) condition: Condition,
    pub(crate) outcome: RolloutOutcome,
    /// Whether the robot moved away from the wall at the end.
    pub(crate) away: bool,
    /// The first link other than a hand that met the wall.
    pub(crate) first_other: Option<String>,
}

/// What went wrong in the copy-and-scale rollouts of `robot` (given as `arg` on the command
/// line) that gave no push-off, grouped, with where to look: for whoever brings a robot of
/// their own.
pub(crate) fn why_no_push_off(robot: &str, arg: &str, n: usize, failed: &[Failure]) -> Vec<String> {
    // The failures of one kind, their number and the first few conditions.
    let of_kind = |f: &dyn Fn(&RolloutOutcome, bool) -> bool| -> (Vec<&Failure>, usize, String) {
        let hits: Vec<_> = failed.iter().filter(|x| f(&x.outcome, x.away)).collect();
        let mut text: Vec<String> = hits.iter().take(4).map(|x| x.condition.to_string()).collect();
        if hits.len() > 4 {
            text.push("...".into());
        }
        let k = hits.len();
        (hits, k, text.join(", "))
    };
    let mut lines = Vec::new();
    if failed.is_empty() {
        return lines;
    }
    lines.push(format!("{robot}: no push-off in {} of {n} conditions:", failed.len()));
    let (_, k, which) = of_kind(&|o, _| o.blew_up);
    if k > 0 {
        lines.push(format!(
            "- the simulation blew up in {k} ({which}): check the URDF's masses and inertias, the gains"
        ));
    }
    let (_, k, which) = of_kind(&|o, _| o.fell && !o.blew_up);
    if k > 0 {
        lines.push(format!(
            "- the robot fell in {k} ({which}): check its balancing ([locomotion]) and the push's force (1/k)"
        ));
    }
    let ok = |o: &RolloutOutcome| !o.blew_up && !o.fell;
    let (bumped, k, which) = of_kind(&|o, _| ok(o) && !o.contact && o.other_impulse_ns > 0.0);
    if let Some(c) = bumped.first().map(|x| x.condition) {
        let range = bumped
            .iter()
            .map(|x| x.outcome.other_impulse_ns)
            .fold((f64::INFINITY, 0.0_f64), |(lo, hi), j| (lo.min(j), hi.max(j)));
        let mut links = std::collections::BTreeMap::<&str, usize>::new();
        for x in &bumped {
            *links.entry(x.first_other.as_deref().unwrap_or("?")).or_default() += 1;
        }
        let links: Vec<String> = links.iter().map(|(l, k)| format!("{l} in {k}")).collect();
        lines.push(format!(
            "- the hand (arm.end_link) never touched the wall in {k} ({which}); other links did ({:.2}-{:.2} N s; the \
             first to touch: {}): in the freemotion pose they are nearer the wall than the hand; check [arm] \
             neutral_q_rad and reach_m and the arm's mount in the URDF; `pushoff-agent rollout --robot {arg} \
             --condition {c} --phi 0 --inv-k 0 --mcap F.mcap` shows it in Foxglove",
            range.0,
            range.1,
            links.join(", ")
        ));
    }
    let (_, k, which) = of_kind(&|o, _| ok(o) && !o.contact && o.other_impulse_ns <= 0.0);
    if k > 0 {
        lines.push(format!(
            "- nothing touched the wall within {} s in {k} ({which}): the robot never reached it",
            pushoff_sim::MAX_WAIT_S
        ));
    }
    let (_, k, which) = of_kind(&|o, away| ok(o) && o.contact && !away);
    if k > 0 {
        lines.push(format!(
            "- the hand pushed but the robot did not leave the wall in {k} ({which}): the push is too weak for its mass \
             (Kp_x, 1/k) or the body stays against the wall"
        ));
    }
    lines
}

pub(crate) fn scan_command(
    robot: &str,
    conditions: &[Condition],
    grid: pushoff_sim::scan::ScanGrid,
    skills: Option<&std::path::Path>,
    json: bool,
) -> anyhow::Result<()> {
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
            "mean over {} conditions: at the least c_t e_p {:.3} m ({} under 0.2 m), c_t {:.1}; the least e_p {:.3} m ({} under 0.2 m)",
            skills.len(),
            sums[0] / n,
            under[0],
            sums[2] / n,
            sums[1] / n,
            under[1]
        );
    }
    Ok(())
}
