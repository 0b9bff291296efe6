//! `pushoff-agent`: runs robot rollouts. Today: one rollout (`rollout`) and the copy-and-scale
//! table (`copy-scale`); the Zenoh worker comes with the server.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use pushoff_proto::{Condition, SkillLibrary, outln};
use pushoff_sim::{Robot, robots_dir, rollout};

/// pushoff-agent: robot simulation rollouts of pushing skills.
#[derive(Debug, Parser)]
#[command(name = "pushoff-agent", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one rollout and print its outcome.
    Rollout {
        /// Robot: a name from sim-agents/robots (pushbot, ballbot) or a path to a robot TOML.
        #[arg(long)]
        robot: String,
        /// Condition, e.g. walking-0-45.
        #[arg(long)]
        condition: String,
        /// Pushing angle phi, degrees, in [-90, 90].
        #[arg(long, allow_hyphen_values = true)]
        phi: f64,
        /// Inverse stiffness 1/k, m/N, in [0, the robot's bound].
        #[arg(long)]
        inv_k: f64,
        /// Skill library (default: the one shipped with the crate).
        #[arg(long)]
        skills: Option<PathBuf>,
        /// Print one JSON object instead of a summary.
        #[arg(long)]
        json: bool,
        /// Also write the rollout as an MCAP file (opens in Foxglove).
        #[arg(long)]
        mcap: Option<PathBuf>,
    },
    /// Copy-and-scale rollouts (phi = 0, 1/k mid-range) for every condition and robot.
    CopyScale {
        /// Robots, comma separated.
        #[arg(long, default_value = "pushbot")]
        robots: String,
        /// Skill library (default: the one shipped with the crate).
        #[arg(long)]
        skills: Option<PathBuf>,
    },
}

/// The skill library shipped with the crate, made by `pushoff study --seed 1` (see README).
pub fn default_skills_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("skills/default.json")
}

fn load_robot(name: &str) -> anyhow::Result<Robot> {
    let path = if name.ends_with(".toml") { PathBuf::from(name) } else { robots_dir().join(format!("{name}.toml")) };
    if !path.exists() {
        anyhow::bail!("unknown robot {name:?}: no {} (shipped robots: pushbot, ballbot)", path.display());
    }
    Ok(Robot::load(&path)?)
}

fn load_skills(path: Option<&Path>) -> anyhow::Result<SkillLibrary> {
    let path = path.map_or_else(default_skills_path, Path::to_path_buf);
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    SkillLibrary::from_json(&text).with_context(|| path.display().to_string())
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Rollout { robot, condition, phi, inv_k, skills, json, mcap } => {
            let robot = load_robot(&robot)?;
            let condition: Condition = condition.parse()?;
            let lib = load_skills(skills.as_deref())?;
            let skill = lib.get(&condition).with_context(|| format!("the skill library has no {condition}"))?;
            let (outcome, trace) = rollout(&robot, skill, phi, inv_k)?;
            if let Some(path) = &mcap {
                pushoff_sim::write_rollout_mcap(path, &robot, &outcome, &trace)?;
            }
            if json {
                outln!("{}", serde_json::to_string(&outcome)?);
            } else {
                outln!(
                    "{} {}: phi {phi} deg, 1/k {inv_k}: c_t {:.1} (c_p {:.3} m, c_a {:.0} deg, c_h {:.1} deg), J {:.3} N s, F+ {:.2} N, contact {:.3} s{}",
                    robot.config.name,
                    condition,
                    outcome.cost_total,
                    outcome.cost_position,
                    outcome.cost_angle,
                    outcome.cost_heading,
                    outcome.impulse_ns,
                    outcome.max_force_n,
                    outcome.contact_duration_s,
                    if outcome.succeeded() { "" } else { " (FAILED: see flags with --json)" }
                );
            }
        }
        Command::CopyScale { robots, skills } => {
            use rayon::prelude::*;
            let lib = load_skills(skills.as_deref())?;
            outln!("| robot | condition | phi | 1/k | c_t | e_p (m) | J (N s) | F+ (N) | contact (s) | push-off |");
            outln!("|---|---|---|---|---|---|---|---|---|---|");
            for name in robots.split(',').map(str::trim) {
                let robot = load_robot(name)?;
                let inv_k = robot.config.skill.inv_k_max / 2.0;
                let rows: Vec<_> = lib.skills.par_iter().map(|s| rollout(&robot, s, 0.0, inv_k)).collect();
                for (s, r) in lib.skills.iter().zip(rows) {
                    let (o, trace) = r?;
                    // A push-off: the robot moves away from the wall after the contact.
                    let away = trace.last().is_some_and(|t| t.velocity_mps.y > 0.0);
                    outln!(
                        "| {} | {} | 0 | {inv_k} | {:.1} | {:.2} | {:.3} | {:.2} | {:.3} | {} |",
                        robot.config.name,
                        s.condition,
                        o.cost_total,
                        o.pos_error_m,
                        o.impulse_ns,
                        o.max_force_n,
                        o.contact_duration_s,
                        if o.contact && away { "yes" } else { "NO" }
                    );
                }
            }
        }
    }
    Ok(())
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
