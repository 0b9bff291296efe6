//! `pushoff-server`: the main job over Zenoh (`run`, whose report a child `report` writes), the
//! skill server (`serve`), the offline optimisation (`optimize`, `seeds`, `studies`), the same
//! beyond the paper's cost and skill (`explore`), the lab network's certificates (`certs`),
//! hostile input (`fuzz`), churn (`soak`) and the JSON Schemas of what it sends (`schemas`).

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;

use cmd::certs::{CertsArgs, certs};
use cmd::fuzz::{FuzzArgs, fuzz_command};
use cmd::optimize::{ExploreArgs, OptimizeArgs, SeedsArgs, explore, optimize, seeds_command};
use cmd::run::{ReportArgs, RunArgs, report_command, run_command};
use cmd::serve::{SchemasArgs, ServeArgs, serve, write_schemas};
use cmd::soak::{SoakArgs, soak};
use cmd::studies::{StudiesArgs, studies};

/// pushoff-server: CMA-ES campaigns over robot rollouts of pushing skills, and the skill server.
#[derive(Debug, Parser)]
#[command(name = "pushoff-server", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The main job: the study (or your recordings or skill library), the skills served over
    /// Zenoh, every (robot, condition) campaign refined through sim agents (in this process and
    /// anywhere on the network), Table III. Writes into OUT what `pushoff study` and `optimize`
    /// write, plus run-summary.json; serves on until Ctrl-C unless --exit-when-done. Started
    /// again on the same state folder, it resumes where it stood.
    Run(RunArgs),
    /// Draws a finished run's report again: the plots (OUT/plots) and MCAP logs (OUT/mcap) of
    /// the best rollout of every case, replayed from the run's state folder (its robots and
    /// skill library) and OUT/campaigns.json. `run` writes its report this way, in a child
    /// process, so that a server serving on holds none of the report's memory. Prints the files
    /// written, one per line.
    Report(ReportArgs),
    /// Makes a throw-away certificate authority and, signed by it, the server's certificate (its
    /// hosts as subject alternative names), agent-1..N and client-1..N certificates (their
    /// names as common names, for access rules), and users.txt (a random password each for
    /// users agent and client), into OUT: what `--certs OUT` fills a configuration from.
    Certs(CertsArgs),
    /// Hostile input: seeded random and mutated bytes against every decoder an untrusted party
    /// reaches (key parsers, every JSON message, robot TOML and URDF, MCAP recordings, C3D),
    /// for --seconds each; prints inputs per second per target and saves any input that
    /// panicked or took longer than --slow-ms (and then exits with an error).
    Fuzz(FuzzArgs),
    /// Churn for --minutes: a real server (this binary's `run`, a child process) while
    /// `pushoff-agent` processes join, leave, get kill -9, SIGSTOP/SIGCONT and lose their
    /// network (each through its own loopback proxy) at random from --seed; then every agent is
    /// healed and the run completes. Prints trials issued, completed, re-issued, refused and
    /// lost, the server's resident memory after the first minute and at the end, and whether
    /// table3.csv equals offline `optimize` of the same plan; an error if a trial was lost, the
    /// tables differ or the memory grew more than --max-rss-growth.
    Soak(SoakArgs),
    /// Writes the JSON Schemas of what the server sends and reads (skill answers, error replies,
    /// campaign status, outcomes, skill libraries, campaigns files, lease requests and replies,
    /// trial outcomes, robot files, server status, run summary, the state folder's snapshot) into
    /// OUT.
    Schemas(SchemasArgs),
    /// Serves skills over Zenoh: a router session (default: listening on tcp/127.0.0.1:7447) with
    /// a queryable on PREFIX/skill/ROBOT/SPEED/ENTRY/EXIT answering JSON.
    Serve(ServeArgs),
    /// One campaign per (robot, condition); writes OUT/table3.csv, OUT/table3.md, OUT/campaigns.json,
    /// OUT/plots/*.svg and OUT/mcap/<robot>.mcap (the best rollout of each case, one after another).
    Optimize(OptimizeArgs),
    /// How much each case's result hangs on the run seed: optimize once per seed into
    /// OUT/seed-N (what optimize writes), then OUT/seeds.md: each case's c_t per seed beside the
    /// best, whether every seed is within 10 % of it, and per robot the means per seed.
    Seeds(SeedsArgs),
    /// Table III over several draws of the synthetic study: for each study seed N, the study
    /// synthesised with seed N, analysed and fitted (OUT/study-N/skills.json, analysis/), the
    /// paper's campaigns on those skills seeded N (what optimize writes, into OUT/study-N) and an
    /// exploration (OUT/study-N/explore.json); then OUT/studies.md: per robot and draw the mean
    /// e_p, mean c_t and cases under 0.2 m beside the paper's, and whether the comparison holds.
    /// Started again on the same OUT, it reuses what an earlier run finished.
    Studies(StudiesArgs),
    /// Beyond the paper: a campaign per (robot, condition) like optimize's, minimising
    /// w_p c_p + w_a c_a + w_h c_h with weights of your choice, and with --time-exponent LO,HI
    /// tuning the push's duration exponent (duration = human mean x s^e) as a third skill
    /// parameter. Prints each case and a summary per robot beside the paper's Table III (each row
    /// keeps the paper's c_t); writes nothing.
    Explore(ExploreArgs),
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run(args) => run_command(&args),
        Command::Report(args) => report_command(&args),
        Command::Certs(args) => certs(&args),
        Command::Fuzz(args) => fuzz_command(&args),
        Command::Schemas(args) => write_schemas(&args.out),
        Command::Soak(args) => soak(&args),
        Command::Serve(args) => serve(args),
        Command::Optimize(args) => optimize(args),
        Command::Seeds(args) => seeds_command(&args),
        Command::Studies(args) => studies(args),
        Command::Explore(args) => explore(&args),
    }
}

fn main() -> ExitCode {
    pushoff_server::memory::keep_large_allocations_mapped();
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
