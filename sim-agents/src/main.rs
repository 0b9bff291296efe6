//! `pushoff-agent`: runs robot rollouts: as a sim agent of a pushoff server (`run`), one rollout
//! (`rollout`), the copy-and-scale table (`copy-scale`) and a grid scan of theta (`scan`). Robots are shipped names or robot TOML
//! paths; skills the shipped library or `--skills FILE` (an agent gets them from its server).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use pushoff_proto::Condition;

mod cmd;

use cmd::agent::agent;
use cmd::rollout::{copy_scale, rollout_command};
use cmd::scan::scan_command;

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
    /// Print this binary's build as the JSON `build` of a lease request (`{"version": ...,
    /// "target": ...}`): an agent in another language that runs its rollouts with this binary
    /// says it in its lease requests, so the server audits it at the run's own rate.
    Build,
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

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run { net, robots, workers, id, foxglove } => agent(net, &robots, workers, id, foxglove.as_deref()),
        Command::Rollout { robot, condition, phi, inv_k, skills, json, mcap, time_exponent } => {
            rollout_command(&robot, &condition, (phi, inv_k, time_exponent), skills.as_deref(), json, mcap.as_deref())
        }
        Command::Build => {
            println!("{}", serde_json::to_string(&pushoff_proto::AgentBuild::this())?);
            Ok(())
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
