//! `pushoff-server`: the skill server over Zenoh (`serve`) and the offline optimisation
//! (`optimize`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use pushoff_proto::net::CommonArgs;
use pushoff_proto::{SkillLibrary, outln};
use pushoff_server::{LocalEvaluator, SkillStore, Stopping, run_campaign, serve_skills, table3_csv, table3_markdown};
use pushoff_sim::{Robot, robots_dir};

/// pushoff-server: CMA-ES campaigns over robot rollouts of pushing skills.
#[derive(Debug, Parser)]
#[command(name = "pushoff-server", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Writes the JSON Schemas of what the server sends (skill answers, error replies, campaign
    /// status) into OUT, for clients in other languages.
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
        /// Skill library (default: the one shipped with pushoff-sim).
        #[arg(long)]
        skills: Option<PathBuf>,
        /// Robots served besides `human`: names of shipped robots or paths to robot TOMLs.
        #[arg(long, default_value = "pushbot,ballbot")]
        robots: String,
        /// campaigns.json of an `optimize` run, whose best thetas are served.
        #[arg(long)]
        campaigns: Option<PathBuf>,
        /// Stop after this many seconds (default: serve until killed).
        #[arg(long)]
        for_s: Option<f64>,
        /// Refine online: run one CMA-ES campaign per (robot, condition) on this machine while
        /// serving; each improvement is served at once and published on its skill key.
        #[arg(long)]
        refine: bool,
        /// Evaluation budget per campaign when refining.
        #[arg(long, default_value_t = Stopping::default().max_evaluations)]
        max_evals: u64,
        /// Seed of the refinement.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// One campaign per (robot, condition); writes OUT/table3.csv, OUT/table3.md, OUT/campaigns.json,
    /// OUT/plots/*.svg and OUT/mcap/<robot>.mcap (the best rollout of each case, one after another).
    Optimize {
        /// Skill library (default: the one shipped with pushoff-sim).
        #[arg(long)]
        skills: Option<PathBuf>,
        /// Robots, comma separated: names of shipped robots or paths to robot TOMLs.
        #[arg(long, default_value = "pushbot,ballbot")]
        robots: String,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Worker threads (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Evaluation budget per campaign (all its restarts together).
        #[arg(long, default_value_t = Stopping::default().max_evaluations)]
        max_evals: u64,
        /// Only these conditions (comma separated), default all in the library.
        #[arg(long)]
        conditions: Option<String>,
    },
}

/// A robot by shipped name (`pushbot`) or by the path of its TOML.
fn load_robot(name: &str) -> anyhow::Result<Robot> {
    let path = if name.ends_with(".toml") { PathBuf::from(name) } else { robots_dir().join(format!("{name}.toml")) };
    Robot::load(&path).with_context(|| format!("robot {name}"))
}

fn load_library(skills: Option<PathBuf>) -> anyhow::Result<SkillLibrary> {
    let path = skills.unwrap_or_else(|| robots_dir().join("../skills/default.json"));
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    SkillLibrary::from_json(&text).with_context(|| path.display().to_string())
}

/// What `serve` was asked to do.
#[derive(Debug)]
struct ServeArgs {
    net: CommonArgs,
    skills: Option<PathBuf>,
    robots: String,
    campaigns: Option<PathBuf>,
    for_s: Option<f64>,
    refine: bool,
    max_evals: u64,
    seed: u64,
}

fn serve(args: ServeArgs) -> anyhow::Result<()> {
    let ServeArgs { net, skills, robots, campaigns, for_s, refine, max_evals, seed } = args;
    let lib = load_library(skills)?;
    let robots: Vec<Robot> =
        robots.split(',').map(str::trim).filter(|s| !s.is_empty()).map(load_robot).collect::<Result<_, _>>()?;
    let mut store = SkillStore::new(lib, &robots);
    if let Some(path) = campaigns {
        let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
        let results: Vec<pushoff_server::CampaignResult> =
            serde_json::from_str(&text).with_context(|| format!("{}: not a campaigns.json", path.display()))?;
        let n = store.apply_campaigns(&results);
        outln!("serve: {n} optimised thetas from {}", path.display());
    }
    let net = net.with_defaults("router");
    let session = net.open()?;
    let names = store.robots().join(", ");
    let store = std::sync::Arc::new(std::sync::RwLock::new(store));
    let service = serve_skills(&session, store.clone(), &net.prefix)?;
    outln!(
        "serve: skills of {names} on {}/skill/ROBOT/SPEED/ENTRY/EXIT, listening on {}",
        net.prefix,
        if net.listen.is_empty() { "the configured endpoints".to_owned() } else { net.listen.join(", ") }
    );
    if refine {
        let (session, store, prefix) = (session.clone(), store.clone(), net.prefix.clone());
        let stopping = Stopping { max_evaluations: max_evals, ..Stopping::default() };
        std::thread::spawn(move || {
            let start = Instant::now();
            pushoff_server::refine(&session, &store, &prefix, &robots, &stopping, seed, None);
            outln!("serve: refinement of every (robot, condition) done in {:.0} s", start.elapsed().as_secs_f64());
        });
    }
    match for_s {
        Some(s) => std::thread::sleep(std::time::Duration::from_secs_f64(s.max(0.0))),
        None => loop {
            std::thread::sleep(std::time::Duration::from_secs(3600));
        },
    }
    use std::sync::atomic::Ordering;
    outln!(
        "serve: answered {} queries, refused {}",
        service.stats.answered.load(Ordering::Relaxed),
        service.stats.refused.load(Ordering::Relaxed)
    );
    Ok(())
}

fn write_schemas(out: &std::path::Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let schemas = [
        ("skill_answer", schemars::schema_for!(pushoff_proto::SkillAnswer)),
        ("error_answer", schemars::schema_for!(pushoff_proto::ErrorAnswer)),
        ("campaign_status", schemars::schema_for!(pushoff_server::CampaignStatus)),
    ];
    for (name, schema) in &schemas {
        let path = out.join(format!("{name}.schema.json"));
        std::fs::write(&path, serde_json::to_string_pretty(schema)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    outln!("schemas: {} JSON Schemas -> {}", schemas.len(), out.display());
    Ok(())
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let (skills, robots, out, seed, jobs, max_evals, conditions) = match cli.command {
        Command::Schemas { out } => return write_schemas(&out),
        Command::Serve { net, skills, robots, campaigns, for_s, refine, max_evals, seed } => {
            return serve(ServeArgs { net, skills, robots, campaigns, for_s, refine, max_evals, seed });
        }
        Command::Optimize { skills, robots, out, seed, jobs, max_evals, conditions } => {
            (skills, robots, out, seed, jobs, max_evals, conditions)
        }
    };
    if let Some(j) = jobs {
        rayon::ThreadPoolBuilder::new()
            .num_threads(j.max(1))
            .build_global()
            .context("setting up the worker threads")?;
    }
    let lib = load_library(skills)?;
    let wanted: Option<Vec<String>> = conditions.map(|c| c.split(',').map(|s| s.trim().to_owned()).collect());
    let stopping = Stopping { max_evaluations: max_evals, ..Stopping::default() };
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let start = Instant::now();
    let mut results = Vec::new();
    let mut loaded = Vec::new();
    for name in robots.split(',').map(str::trim) {
        let robot = load_robot(name)?;
        let skills: Vec<_> =
            lib.skills.iter().filter(|s| wanted.as_ref().is_none_or(|w| w.contains(&s.condition.name()))).collect();
        let bar = indicatif::ProgressBar::new(skills.len() as u64);
        bar.set_prefix(name.to_owned());
        for (k, skill) in skills.iter().enumerate() {
            let r = run_campaign(&robot, skill, &LocalEvaluator, seed.wrapping_add(k as u64), &stopping);
            bar.inc(1);
            results.push(r);
        }
        bar.finish_and_clear();
        loaded.push(robot);
    }
    let secs = start.elapsed().as_secs_f64();
    std::fs::write(out.join("table3.csv"), table3_csv(&results))?;
    let settings = format!(
        "{} campaigns, seed {seed}, a budget of {max_evals} evaluations each, the copy-and-scale rollout included (the generation that reaches it completes; CMA-ES, population 6, sigma0 0.3 in normalised theta, seeded restarts), {secs:.0} s wall",
        results.len()
    );
    std::fs::write(out.join("table3.md"), table3_markdown(&results, &settings))?;
    std::fs::write(out.join("campaigns.json"), serde_json::to_string_pretty(&results)?)?;
    let files = pushoff_server::write_report(&results, &loaded, &lib, &out)?;
    outln!(
        "optimize: {} campaigns in {secs:.1} s -> {}/table3.csv, table3.md, campaigns.json and {} plots and MCAP files",
        results.len(),
        out.display(),
        files.len()
    );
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
