//! `rollout` and `copy-scale`.

use std::path::PathBuf;

use pushoff_proto::{Condition, RolloutOutcome, outln};
use pushoff_sim::{rollout, shipped};

use super::*;

/// What `rollout` was asked to do.
#[derive(Debug, clap::Args)]
pub(crate) struct RolloutArgs {
    /// Robot: a shipped name (pushbot, ballbot, iiwabot) or the path of a robot TOML.
    #[arg(long)]
    pub(crate) robot: String,
    /// Condition, e.g. walking-0-45.
    #[arg(long)]
    pub(crate) condition: Condition,
    /// Pushing angle phi, degrees, in [-90, 90].
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) phi: f64,
    /// Inverse stiffness 1/k, m/N, in [0, the robot's bound].
    #[arg(long)]
    pub(crate) inv_k: f64,
    /// Skill library (default: the shipped one).
    #[arg(long)]
    pub(crate) skills: Option<PathBuf>,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    pub(crate) json: bool,
    /// Also write the rollout as an MCAP file (opens in Foxglove).
    #[arg(long)]
    pub(crate) mcap: Option<PathBuf>,
    /// Also write the rollout's trace as CSV, a row per 1 ms step: time (and since the hand's
    /// first contact), reflex mode, CoM, velocity, heading, wall forces, the hand, its command
    /// and the reflex target in the shoulder frame, the pushing arm's joint positions.
    #[arg(long)]
    pub(crate) csv: Option<PathBuf>,
    /// The push's time exponent e in [0, 2] (duration = human mean x s^e), overriding the
    /// robot's `[skill] time_exponent` (as `pushoff-server explore --time-exponent` tunes it).
    #[arg(long)]
    pub(crate) time_exponent: Option<f64>,
}

/// What `copy-scale` was asked to do.
#[derive(Debug, clap::Args)]
pub(crate) struct CopyScaleArgs {
    /// Robots, comma separated: shipped names or robot TOML paths.
    #[arg(long, value_delimiter = ',', default_value = "pushbot")]
    pub(crate) robots: Vec<String>,
    /// Skill library (default: the shipped one).
    #[arg(long)]
    pub(crate) skills: Option<PathBuf>,
    /// Print a JSON array of the outcomes (one per robot and condition) instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
}

pub(crate) fn rollout_command(args: &RolloutArgs) -> anyhow::Result<()> {
    let RolloutArgs { robot, condition, phi, inv_k, skills, json, mcap, csv, time_exponent } = args;
    let (phi, inv_k, time_exponent, json) = (*phi, *inv_k, *time_exponent, *json);
    let (skills, mcap) = (skills.as_deref(), mcap.as_deref());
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
    if let Some(path) = csv {
        let file = std::fs::File::create(path).with_context(|| format!("{}", path.display()))?;
        let mut w = std::io::BufWriter::new(file);
        pushoff_sim::write_trace_csv(&mut w, &robot, outcome.first_contact_s, &trace)
            .and_then(|()| std::io::Write::flush(&mut w))
            .with_context(|| format!("{}", path.display()))?;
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
        outcome.impulse_n_s,
        outcome.max_force_n,
        outcome.contact_duration_s,
        if outcome.succeeded() { "" } else { " (FAILED: see flags with --json)" }
    );
    Ok(())
}

pub(crate) fn copy_scale(args: &CopyScaleArgs) -> anyhow::Result<()> {
    let CopyScaleArgs { robots, skills, json } = args;
    let (skills, json) = (skills.as_deref(), *json);
    use rayon::prelude::*;
    let lib = shipped::library_file(skills)?;
    // Every robot is loaded before the table starts, so a broken one is an error alone.
    let loaded: Vec<_> = robots.iter().map(|name| shipped::robot(name)).collect::<Result<_, _>>()?;
    if !json {
        outln!("| robot | condition | phi | 1/k | c_t | e_p (m) | J (N s) | F+ (N) | contact (s) | push-off |");
        outln!("|---|---|---|---|---|---|---|---|---|---|");
    }
    let mut all = Vec::new();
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
                    o.impulse_n_s,
                    o.max_force_n,
                    o.contact_duration_s,
                    if o.contact && !o.fell && away { "yes" } else { "NO" }
                );
            }
            all.push(o);
        }
        if !json {
            let stand_ins = pushoff_sim::mesh_links(&robot.urdf);
            for line in why_no_push_off(&robot.config.name, arg, lib.skills.len(), &failed, &stand_ins) {
                outln!("{line}");
            }
        }
    }
    if json {
        outln!("{}", serde_json::to_string_pretty(&all)?);
    }
    Ok(())
}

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
///
/// `stand_ins` are the links that collide as stand-ins for their meshes.
pub(crate) fn why_no_push_off(
    robot: &str,
    arg: &str,
    n: usize,
    failed: &[Failure],
    stand_ins: &std::collections::BTreeSet<&str>,
) -> Vec<String> {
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
    lines.push(format!("{robot}: no push-off in {} of {}:", failed.len(), pushoff_proto::count(n, "condition")));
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
    let (bumped, k, which) = of_kind(&|o, _| ok(o) && !o.contact && o.other_impulse_n_s > 0.0);
    if let Some(c) = bumped.first().map(|x| x.condition) {
        let range = bumped
            .iter()
            .map(|x| x.outcome.other_impulse_n_s)
            .fold((f64::INFINITY, 0.0_f64), |(lo, hi), j| (lo.min(j), hi.max(j)));
        let mut links = std::collections::BTreeMap::<&str, usize>::new();
        for x in &bumped {
            *links.entry(x.first_other.as_deref().unwrap_or("?")).or_default() += 1;
        }
        let meshes: Vec<&str> = links.keys().copied().filter(|l| stand_ins.contains(l)).collect();
        let links: Vec<String> = links.iter().map(|(l, k)| format!("{l} in {k}")).collect();
        // One link's words, or several links'.
        let (verb, stand_in, mesh, size) = if meshes.len() == 1 {
            ("collides", "the stand-in", "its mesh", "its size")
        } else {
            ("collide", "the stand-ins", "their meshes", "their sizes")
        };
        let meshes = if meshes.is_empty() {
            String::new()
        } else {
            format!(
                "; {} {verb} as {stand_in} for {mesh} (`pushoff-agent describe` gives {size}): where one is bigger than \
                 the link, give the link a <collision> box, cylinder or sphere of its own in the URDF",
                meshes.join(", ")
            )
        };
        lines.push(format!(
            "- the hand (arm.end_link) never touched the wall in {k} ({which}); other links did ({:.2}-{:.2} N s; the \
             first to touch: {}): in the freemotion pose they are nearer the wall than the hand; check [arm] \
             neutral_q_rad and reach_m and the arm's mount in the URDF{meshes}; `pushoff-agent rollout --robot {arg} \
             --condition {c} --phi 0 --inv-k 0 --mcap F.mcap` shows it in Foxglove",
            range.0,
            range.1,
            links.join(", ")
        ));
    }
    let (_, k, which) = of_kind(&|o, _| ok(o) && !o.contact && o.other_impulse_n_s <= 0.0);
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
