//! `pushoff-server`: the main job over Zenoh (`run`, whose report a child `report` writes), the
//! skill server (`serve`), the offline optimisation (`optimize`, `seeds`, `studies`), the same
//! beyond the paper's cost and skill (`explore`), the lab network's certificates (`certs`),
//! hostile input (`fuzz`), churn (`soak`) and the JSON Schemas of what it sends (`schemas`).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use pushoff_proto::net::CommonArgs;
use pushoff_proto::{DEFAULT_MAX_OUTCOMES_PER_S, DEFAULT_MAX_QUERIES_PER_S};
use pushoff_server::{DEFAULT_AUDIT, DEFAULT_OTHER_BUILD_AUDIT, OtherBuilds, Stopping};

mod cmd;

use cmd::certs::{CertsArgs, certs};
use cmd::fuzz::{FuzzArgs, fuzz_command};
use cmd::optimize::{OptimizeArgs, explore, optimize, seeds_command};
use cmd::run::{RunArgs, report_command, run_command};
use cmd::serve::{ServeArgs, serve, write_schemas};
use cmd::soak::{SoakArgs, soak};
use cmd::studies::{StudiesArgs, studies};
use cmd::{Inputs, SpaceArgs};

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
    Run {
        #[command(flatten)]
        net: CommonArgs,
        #[command(flatten)]
        inputs: Inputs,
        /// Analyse and fit these recordings (a folder of *.mcap) instead of the synthetic study.
        #[arg(long, conflicts_with = "skills")]
        recordings: Option<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// State folder (default: OUT/state); a run started again on it resumes.
        #[arg(long)]
        state: Option<PathBuf>,
        /// Sim agents in this process, each its own Zenoh session (default: one per core).
        #[arg(long)]
        local_agents: Option<usize>,
        /// Evaluation budget per campaign (all its restarts together).
        #[arg(long, default_value_t = Stopping::default().max_evaluations)]
        max_evals: u64,
        /// Seed of the synthetic study and of the campaigns.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[command(flatten)]
        space: SpaceArgs,
        /// How long a trial's lease lasts, s (then it goes to another agent).
        #[arg(long, default_value_t = 60.0)]
        lease_s: f64,
        /// Share of accepted outcomes the server runs again itself to check the agent's word, 0
        /// to 1 (0: no audit); an agent caught once is refused and its outcomes taken back.
        #[arg(long, default_value_t = DEFAULT_AUDIT)]
        audit: f64,
        /// Agents whose lease requests name another build (pushoff version and target triple)
        /// than the server's, or none: a share 0 to 1 of their accepted outcomes to audit (at
        /// least --audit), or `refuse` to lease them nothing.
        #[arg(long, default_value_t = OtherBuilds::Audit(DEFAULT_OTHER_BUILD_AUDIT))]
        other_builds: OtherBuilds,
        /// Queries (skills, trajectories, robots, campaigns, status, leases) answered per second
        /// at most, over all clients; beyond it a query is answered `server busy` (counted).
        #[arg(long, default_value_t = DEFAULT_MAX_QUERIES_PER_S, value_parser = clap::value_parser!(u32).range(1..))]
        max_queries_per_s: u32,
        /// Outcome puts read per second at most; beyond it a put is dropped unread (counted; its
        /// trial is issued again when its lease runs out).
        #[arg(long, default_value_t = DEFAULT_MAX_OUTCOMES_PER_S, value_parser = clap::value_parser!(u32).range(1..))]
        max_outcomes_per_s: u32,
        /// Exit once every campaign is done and the results are written.
        #[arg(long)]
        exit_when_done: bool,
        /// Show the campaigns (best-so-far, convergence, agents, trial counters) and the local
        /// agents' rollouts live on a Foxglove WebSocket server at HOST:PORT; off by default.
        #[arg(long)]
        foxglove: Option<String>,
    },
    /// Draws a finished run's report again: the plots (OUT/plots) and MCAP logs (OUT/mcap) of
    /// the best rollout of every case, replayed from the run's state folder (its robots and
    /// skill library) and OUT/campaigns.json. `run` writes its report this way, in a child
    /// process, so that a server serving on holds none of the report's memory. Prints the files
    /// written, one per line.
    Report {
        /// The run's output folder (it holds campaigns.json; the report goes there too).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// The run's state folder (default: OUT/state).
        #[arg(long)]
        state: Option<PathBuf>,
    },
    /// Makes a throw-away certificate authority and, signed by it, the server's certificate (its
    /// hosts as subject alternative names), agent-1..N and client-1..N certificates (their
    /// names as common names, for access rules), and users.txt (a random password each for
    /// users agent and client), into OUT: what `--certs OUT` fills a configuration from.
    Certs {
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// The server's host names and addresses, comma-separated (those agents and clients
        /// connect to, e.g. tls/192.168.1.10:7447).
        #[arg(long, value_delimiter = ',', default_value = "localhost,127.0.0.1")]
        hosts: Vec<String>,
        /// Agent certificates to make.
        #[arg(long, default_value_t = 2)]
        agents: usize,
        /// Client certificates to make.
        #[arg(long, default_value_t = 1)]
        clients: usize,
    },
    /// Hostile input: seeded random and mutated bytes against every decoder an untrusted party
    /// reaches (key parsers, every JSON message, robot TOML and URDF, MCAP recordings, C3D),
    /// for --seconds each; prints inputs per second per target and saves any input that
    /// panicked or took longer than --slow-ms (and then exits with an error).
    Fuzz {
        /// Seconds per target.
        #[arg(long, default_value_t = 60.0)]
        seconds: f64,
        /// Targets, comma-separated (default: all of keys, messages, robot, mcap, c3d).
        #[arg(long, value_delimiter = ',')]
        targets: Vec<String>,
        /// Seed of the mutations.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// A folder of extra seeds by extension (.json, .c3d, .mcap, .toml, .urdf, .key), such
        /// as a lab's own C3D files.
        #[arg(long)]
        corpus: Option<PathBuf>,
        /// Where inputs that panicked or were slow are saved.
        #[arg(long, default_value = "fuzz-findings")]
        out: PathBuf,
        /// An input taking longer than this is saved as slow, ms.
        #[arg(long, default_value_t = 1000.0)]
        slow_ms: f64,
    },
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
    Schemas {
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Serves skills over Zenoh: a router session (default: listening on tcp/127.0.0.1:7447) with
    /// a queryable on PREFIX/skill/ROBOT/SPEED/ENTRY/EXIT answering JSON.
    Serve {
        #[command(flatten)]
        net: CommonArgs,
        #[command(flatten)]
        inputs: Inputs,
        /// campaigns.json of an `optimize` run, whose best thetas are served.
        #[arg(long)]
        campaigns: Option<PathBuf>,
        /// Stop after this many seconds (default: serve until killed).
        #[arg(long)]
        for_s: Option<f64>,
        /// Queries answered per second at most, over all clients; beyond it a query is answered
        /// `server busy` (counted).
        #[arg(long, default_value_t = DEFAULT_MAX_QUERIES_PER_S, value_parser = clap::value_parser!(u32).range(1..))]
        max_queries_per_s: u32,
    },
    /// One campaign per (robot, condition); writes OUT/table3.csv, OUT/table3.md, OUT/campaigns.json,
    /// OUT/plots/*.svg and OUT/mcap/<robot>.mcap (the best rollout of each case, one after another).
    Optimize {
        #[command(flatten)]
        inputs: Inputs,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Worker threads (default: all cores; at most 4 per core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Evaluation budget per campaign (all its restarts together).
        #[arg(long, default_value_t = Stopping::default().max_evaluations)]
        max_evals: u64,
        #[command(flatten)]
        space: SpaceArgs,
        /// Scenario profile of every robot, overriding its TOML: paper (the humans' approach
        /// speeds and targets; the default of robot TOMLs) or dynamic-similarity.
        #[arg(long)]
        profile: Option<pushoff_proto::ScenarioProfile>,
        /// Force model of every robot, overriding its TOML: offset (the paper's: the force
        /// displaces the impedance target) or feed-forward (its alternative: a separate force
        /// term).
        #[arg(long)]
        force_model: Option<pushoff_proto::ForceModel>,
    },
    /// How much each case's result hangs on the run seed: optimize once per seed into
    /// OUT/seed-N (what optimize writes), then OUT/seeds.md: each case's c_t per seed beside the
    /// best, whether every seed is within 10 % of it, and per robot the means per seed.
    Seeds {
        #[command(flatten)]
        inputs: Inputs,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Run seeds, comma separated.
        #[arg(long, value_delimiter = ',', default_value = "1,2,3,4,5")]
        seeds: Vec<u64>,
        #[command(flatten)]
        space: SpaceArgs,
        /// Evaluation budget per campaign (all its restarts together).
        #[arg(long, default_value_t = Stopping::default().max_evaluations)]
        max_evals: u64,
    },
    /// Table III over several draws of the synthetic study: for each study seed N, the study
    /// synthesised with seed N, analysed and fitted (OUT/study-N/skills.json, analysis/), the
    /// paper's campaigns on those skills seeded N (what optimize writes, into OUT/study-N) and an
    /// exploration (OUT/study-N/explore.json); then OUT/studies.md: per robot and draw the mean
    /// e_p, mean c_t and cases under 0.2 m beside the paper's, and whether the comparison holds.
    /// Started again on the same OUT, it reuses what an earlier run finished.
    Studies {
        /// Robots, comma separated: shipped names (pushbot, ballbot, iiwabot) or paths to robot TOMLs.
        #[arg(long, value_delimiter = ',', default_value = "pushbot,ballbot")]
        robots: Vec<String>,
        /// Only these conditions (comma separated); default all of each draw's skills.
        #[arg(long, value_delimiter = ',')]
        conditions: Vec<pushoff_proto::Condition>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Study seeds, comma separated.
        #[arg(long, value_delimiter = ',', default_value = "1,2,3,4,5")]
        seeds: Vec<u64>,
        /// Evaluation budget per campaign (all its restarts together), the paper's and the
        /// exploration's.
        #[arg(long, default_value_t = Stopping::default().max_evaluations)]
        max_evals: u64,
        /// The exploration's weights w_p,w_a,w_h (README's "Beyond the paper").
        #[arg(long, value_delimiter = ',', default_value = "3000,0.01,1", allow_hyphen_values = true)]
        explore_weights: Vec<f64>,
        /// The exploration's time exponent range LO,HI (README's "Beyond the paper").
        #[arg(long, value_delimiter = ',', default_value = "0,2", allow_hyphen_values = true)]
        explore_time_exponent: Vec<f64>,
        /// No exploration: the paper's method only.
        #[arg(long)]
        no_explore: bool,
        /// Keep each draw's synthesised recordings (OUT/study-N/recordings; removed after the
        /// fit by default, the seed makes them again).
        #[arg(long)]
        keep_recordings: bool,
    },
    /// Beyond the paper: a campaign per (robot, condition) like optimize's, minimising
    /// w_p c_p + w_a c_a + w_h c_h with weights of your choice, and with --time-exponent LO,HI
    /// tuning the push's duration exponent (duration = human mean x s^e) as a third skill
    /// parameter. Prints each case and a summary per robot beside the paper's Table III (each row
    /// keeps the paper's c_t); writes nothing.
    Explore {
        #[command(flatten)]
        inputs: Inputs,
        #[command(flatten)]
        space: SpaceArgs,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Evaluation budget per campaign (all its restarts together).
        #[arg(long, default_value_t = Stopping::default().max_evaluations)]
        max_evals: u64,
        /// Print the results as JSON (an array: robot, condition, result) instead of tables.
        #[arg(long)]
        json: bool,
    },
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Run {
            net,
            inputs,
            recordings,
            out,
            state,
            local_agents,
            max_evals,
            seed,
            space,
            lease_s,
            audit,
            other_builds,
            max_queries_per_s,
            max_outcomes_per_s,
            exit_when_done,
            foxglove,
        } => {
            let state = state.unwrap_or_else(|| out.join("state"));
            run_command(&RunArgs {
                net,
                inputs,
                recordings,
                out,
                state,
                local_agents,
                max_evals,
                seed,
                space,
                lease_s,
                audit,
                other_builds,
                max_queries_per_s,
                max_outcomes_per_s,
                exit_when_done,
                foxglove,
            })
        }
        Command::Report { out, state } => report_command(&state.unwrap_or_else(|| out.join("state")), &out),
        Command::Certs { out, hosts, agents, clients } => certs(&CertsArgs { out, hosts, agents, clients }),
        Command::Fuzz { seconds, targets, seed, corpus, out, slow_ms } => {
            fuzz_command(&FuzzArgs { seconds, targets, seed, corpus, out, slow_ms })
        }
        Command::Schemas { out } => write_schemas(&out),
        Command::Soak(args) => soak(&args),
        Command::Serve { net, inputs, campaigns, for_s, max_queries_per_s } => {
            serve(ServeArgs { net, inputs, campaigns, for_s, max_queries_per_s })
        }
        Command::Optimize { inputs, out, seed, jobs, max_evals, space, profile, force_model } => {
            optimize(OptimizeArgs { inputs, out, seed, jobs, max_evals, space, profile, force_model })
        }
        Command::Seeds { inputs, out, seeds, space, max_evals } => {
            seeds_command(&inputs, &out, &seeds, &space, max_evals)
        }
        Command::Studies {
            robots,
            conditions,
            out,
            seeds,
            max_evals,
            explore_weights,
            explore_time_exponent,
            no_explore,
            keep_recordings,
        } => studies(StudiesArgs {
            robots,
            conditions,
            out,
            seeds,
            max_evals,
            explore: (!no_explore)
                .then_some(SpaceArgs { weights: explore_weights, time_exponent: explore_time_exponent }),
            keep_recordings,
        }),
        Command::Explore { inputs, space, seed, max_evals, json } => explore(&inputs, &space, seed, max_evals, json),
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
