//! `pushoff-agent`: runs robot rollouts: as a sim agent of a pushoff server (`run`), one rollout
//! (`rollout`), the copy-and-scale table (`copy-scale`), a grid scan of theta (`scan`) and what
//! the simulator makes of a robot (`describe`) and an arm's URDF made a robot (`mount`). Robots are shipped names or robot TOML
//! paths; skills the shipped library or `--skills FILE` (an agent gets them from its server).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;

use cmd::agent::{AgentArgs, agent};
use cmd::mount::{MountArgs, mount_command};
use cmd::rollout::{CopyScaleArgs, RolloutArgs, copy_scale, rollout_command};
use cmd::scan::{ScanArgs, scan_command};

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
    Run(AgentArgs),
    /// Run one rollout and print its outcome.
    Rollout(RolloutArgs),
    /// Print this binary's build as the JSON `build` of a lease request (`{"version": ...,
    /// "target": ...}`): an agent in another language that runs its rollouts with this binary
    /// says it in its lease requests, so the server audits it at the run's own rate.
    Build,
    /// Copy-and-scale rollouts (phi = 0, 1/k by dynamic similarity, the start of every
    /// campaign) for every condition and robot.
    CopyScale(CopyScaleArgs),
    /// Rollouts of a grid of theta = (phi, 1/k) over the robot's bounds, per condition: the
    /// least c_t (what CMA-ES looks for) and the least e_p on the grid (what no weighting of the
    /// costs beats there), beside the wall's bound for a hovercraft, and their means.
    Scan(ScanArgs),
    /// What the simulator makes of a robot: its URDF beside the rapier model built from it
    /// (rigid bodies after merging, degrees of freedom, every collider and the mesh stand-ins),
    /// the pushing arm's joints, the other arm and the TOML's settings. The first thing to run on
    /// a robot of your own, with `copy-scale` after it.
    Describe {
        /// Robot: a shipped name (pushbot, ballbot, iiwabot) or the path of a robot TOML.
        #[arg(long)]
        robot: String,
        /// Print one JSON object instead (the same fields, for scripts).
        #[arg(long)]
        json: bool,
    },
    /// Mount an arm's URDF on a hovercraft base (prismatic x and y, a passive yaw, a box body,
    /// a knob on the hand) and draft its robot TOML: NAME.urdf and NAME.toml in --out, the arm's
    /// text kept as it is. Then set its rest pose and run `describe` and `copy-scale` on it.
    Mount(MountArgs),
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run(args) => agent(&args),
        Command::Rollout(args) => rollout_command(&args),
        Command::Build => {
            println!("{}", serde_json::to_string(&pushoff_proto::AgentBuild::this())?);
            Ok(())
        }
        Command::CopyScale(args) => copy_scale(&args),
        Command::Scan(args) => scan_command(&args),
        Command::Mount(args) => mount_command(&args),
        Command::Describe { robot, json } => {
            let robot = pushoff_sim::shipped::robot(&robot)?;
            let description = pushoff_sim::describe(&robot)?;
            let text = if json { serde_json::to_string_pretty(&description)? } else { description.to_string() };
            pushoff_proto::outln!("{}", text.trim_end_matches('\n'));
            Ok(())
        }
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
