//! `pushoff-agent`: runs robot rollouts: as a sim agent of a pushoff server (`run`), one rollout
//! (`rollout`), the copy-and-scale table (`copy-scale`) and a grid scan of theta (`scan`). Robots are shipped names or robot TOML
//! paths; skills the shipped library or `--skills FILE` (an agent gets them from its server).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use pushoff_proto::{Condition, RolloutOutcome, outln};
use pushoff_sim::{rollout, shipped};

/// pushoff-agent: robot simulation rollouts of pushing skills.
#[derive(Debug, Parser)]
#[command(name = "pushoff-agent", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Work for a pushoff server: lease trials, run them, put their outcomes, until Ctrl-C
    /// (which finishes the trials in hand). Needs only the server's endpoint: skills and robots
    /// this binary does not ship come from the server.
    Run {
        #[command(flatten)]
        net: pushoff_proto::net::CommonArgs,
        /// Robots to run, comma separated: shipped names or robot TOML paths (default: any the
        /// server has; robots this agent lacks are fetched from it).
        #[arg(long, value_delimiter = ',')]
        robots: Vec<String>,
        /// Worker threads (default: one per core).
        #[arg(long)]
        workers: Option<usize>,
        /// This agent's id (default: host name and process id).
        #[arg(long)]
        id: Option<String>,
        /// Show each rollout as it runs on a Foxglove WebSocket server at HOST:PORT (open
        /// ws://HOST:PORT in Foxglove); off by default.
        #[arg(long)]
        foxglove: Option<String>,
    },
    /// Run one rollout and print its outcome.
    Rollout {
        /// Robot: a shipped name (pushbot, ballbot, iiwabot) or the path of a robot TOML.
        #[arg(long)]
        robot: String,
        /// Condition, e.g. walking-0-45.
        #[arg(long)]
        condition: Condition,
        /// Pushing angle phi, degrees, in [-90, 90].
        #[arg(long, allow_hyphen_values = true)]
        phi: f64,
        /// Inverse stiffness 1/k, m/N, in [0, the robot's bound].
        #[arg(long)]
        inv_k: f64,
        /// Skill library (default: the shipped one).
        #[arg(long)]
        skills: Option<PathBuf>,
        /// Print one JSON object instead of a summary.
        #[arg(long)]
        json: bool,
        /// Also write the rollout as an MCAP file (opens in Foxglove).
        #[arg(long)]
        mcap: Option<PathBuf>,
        /// The push's time exponent e in [0, 2] (duration = human mean x s^e), overriding the
        /// robot's `[skill] time_exponent` (as `pushoff-server explore --time-exponent` tunes it).
        #[arg(long)]
        time_exponent: Option<f64>,
    },
    /// Copy-and-scale rollouts (phi = 0, 1/k by dynamic similarity, the start of every
    /// campaign) for every condition and robot.
    CopyScale {
        /// Robots, comma separated: shipped names or robot TOML paths.
        #[arg(long, value_delimiter = ',', default_value = "pushbot")]
        robots: Vec<String>,
        /// Skill library (default: the shipped one).
        #[arg(long)]
        skills: Option<PathBuf>,
        /// Print a JSON array of the outcomes (one per robot and condition) instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Rollouts of a grid of theta = (phi, 1/k) over the robot's bounds, per condition: the
    /// least c_t (what CMA-ES looks for) and the least e_p on the grid (what no weighting of the
    /// costs beats there), beside the wall's bound for a hovercraft, and their means.
    Scan {
        /// Robot: a shipped name or the path of a robot TOML.
        #[arg(long)]
        robot: String,
        /// Conditions, comma separated (default: every condition of the skill library).
        #[arg(long, value_delimiter = ',')]
        conditions: Vec<Condition>,
        /// Step of phi from -90 to 90 degrees, a divisor of 180.
        #[arg(long, default_value_t = 10.0)]
        phi_step: f64,
        /// Number of 1/k values from 0 to the robot's bound, both included.
        #[arg(long, default_value_t = 11)]
        inv_k_steps: usize,
        /// Skill library (default: the shipped one).
        #[arg(long)]
        skills: Option<PathBuf>,
        /// Print every rollout as a JSON array (grid order, condition by condition) instead of
        /// the table.
        #[arg(long)]
        json: bool,
    },
}

/// `condition`'s skill in `lib`, or an error naming the condition.
fn skill_of<'a>(
    lib: &'a pushoff_proto::SkillLibrary,
    condition: &Condition,
) -> anyhow::Result<&'a pushoff_proto::ConditionSkill> {
    lib.get(condition).with_context(|| format!("the skill library has no {condition}"))
}

fn rollout_command(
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

fn copy_scale(robots: &[String], skills: Option<&std::path::Path>, json: bool) -> anyhow::Result<()> {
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

/// A copy-and-scale rollout that gave no push-off.
struct Failure {
    condition: Condition,
    outcome: RolloutOutcome,
    /// Whether the robot moved away from the wall at the end.
    away: bool,
    /// The first link other than a hand that met the wall.
    first_other: Option<String>,
}

/// What went wrong in the copy-and-scale rollouts of `robot` (given as `arg` on the command
/// line) that gave no push-off, grouped, with where to look: for whoever brings a robot of
/// their own.
fn why_no_push_off(robot: &str, arg: &str, n: usize, failed: &[Failure]) -> Vec<String> {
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

fn scan_command(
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

fn agent(
    net: pushoff_proto::net::CommonArgs,
    robots: &[String],
    workers: Option<usize>,
    id: Option<String>,
    foxglove: Option<&str>,
) -> anyhow::Result<()> {
    use pushoff_sim::agent::{AgentOptions, default_agent_id, start_agent};
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let workers = workers.unwrap_or(cores);
    anyhow::ensure!((1..=4 * cores).contains(&workers), "--workers {workers}: expected 1 to {}", 4 * cores);
    let mut local: Vec<pushoff_sim::Robot> =
        shipped::NAMES.iter().map(|n| shipped::robot(n)).collect::<Result<_, _>>()?;
    let mut names = Vec::new();
    for spec in robots {
        let robot = shipped::robot(spec)?;
        names.push(robot.config.name.clone());
        local.retain(|r| r.config.name != robot.config.name);
        local.push(robot);
    }
    let id = id.unwrap_or_else(default_agent_id);
    let stop = pushoff_proto::cli::stop_on_signals();
    let endpoint = net.clone().with_defaults("client").connect.join(", ");
    let live = match foxglove {
        Some(address) => {
            let view = pushoff_sim::LiveView::start(address, &format!("pushoff-agent {id}"))?;
            outln!("agent {id}: live view on {} (Foxglove: open a Foxglove WebSocket connection)", view.url());
            Some(std::sync::Arc::new(view))
        }
        None => None,
    };
    let running = start_agent(AgentOptions { net, id: id.clone(), robots: names, workers, local, live }, stop.clone())?;
    outln!("agent {id}: {workers} workers, server {endpoint}; Ctrl-C to stop");
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let stats = running.stats.clone();
    running.join();
    use std::sync::atomic::Ordering::Relaxed;
    outln!(
        "agent {id}: stopped after {} trials ({} robots fetched, {} trials given up, {} unanswered lease requests)",
        stats.trials.load(Relaxed),
        stats.robots_fetched.load(Relaxed),
        stats.given_up.load(Relaxed),
        stats.unanswered.load(Relaxed)
    );
    Ok(())
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run { net, robots, workers, id, foxglove } => agent(net, &robots, workers, id, foxglove.as_deref()),
        Command::Rollout { robot, condition, phi, inv_k, skills, json, mcap, time_exponent } => {
            rollout_command(&robot, &condition, (phi, inv_k, time_exponent), skills.as_deref(), json, mcap.as_deref())
        }
        Command::CopyScale { robots, skills, json } => copy_scale(&robots, skills.as_deref(), json),
        Command::Scan { robot, conditions, phi_step, inv_k_steps, skills, json } => scan_command(
            &robot,
            &conditions,
            pushoff_sim::scan::ScanGrid { phi_step_deg: phi_step, inv_k_steps },
            skills.as_deref(),
            json,
        ),
    }
}

fn main() -> ExitCode {
    pushoff_proto::cli::run_main(|| run(Cli::parse()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verify_cli() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
