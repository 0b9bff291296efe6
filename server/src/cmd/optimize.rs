//! `optimize`, `seeds` and `explore`: campaigns on this machine's cores.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use pushoff_proto::{CAMPAIGNS_FILE_SCHEMA_VERSION, CampaignsFile, Message, outln};
use pushoff_server::run::{settings_line, write_tables};
use pushoff_server::{
    ExploreSettings, ExploredCase, LocalEvaluator, SeedRun, Stopping, explore_case, explore_markdown, optimize_cases,
    seeds_markdown,
};

use super::*;

/// What `optimize` was asked to do.
#[derive(Debug, clap::Args)]
pub(crate) struct OptimizeArgs {
    #[command(flatten)]
    pub(crate) inputs: Inputs,
    /// Output folder.
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Worker threads (default: all cores; at most 4 per core).
    #[arg(long)]
    pub(crate) jobs: Option<usize>,
    #[command(flatten)]
    pub(crate) budget: BudgetArgs,
    #[command(flatten)]
    pub(crate) space: SpaceArgs,
    /// Scenario profile of every robot, overriding its TOML: paper (the humans' approach
    /// speeds and targets; the default of robot TOMLs) or dynamic-similarity.
    #[arg(long)]
    pub(crate) profile: Option<pushoff_proto::ScenarioProfile>,
    /// Force model of every robot, overriding its TOML: offset (the paper's: the force
    /// displaces the impedance target) or feed-forward (its alternative: a separate force
    /// term).
    #[arg(long)]
    pub(crate) force_model: Option<pushoff_proto::ForceModel>,
}

/// What `seeds` was asked to do.
#[derive(Debug, clap::Args)]
pub(crate) struct SeedsArgs {
    #[command(flatten)]
    pub(crate) inputs: Inputs,
    /// Output folder.
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Run seeds, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3,4,5")]
    pub(crate) seeds: Vec<u64>,
    #[command(flatten)]
    pub(crate) space: SpaceArgs,
    #[command(flatten)]
    pub(crate) budget: BudgetArgs,
}

/// What `explore` was asked to do.
#[derive(Debug, clap::Args)]
pub(crate) struct ExploreArgs {
    #[command(flatten)]
    pub(crate) inputs: Inputs,
    #[command(flatten)]
    pub(crate) space: SpaceArgs,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    #[command(flatten)]
    pub(crate) budget: BudgetArgs,
    /// Print the results as JSON (an array: robot, condition, result) instead of tables.
    #[arg(long)]
    pub(crate) json: bool,
}

/// The campaigns of one run seed on this machine's cores behind a progress bar named `prefix`:
/// the results, the wall time in s, and Table III's settings line.
fn one_seed(
    evaluator: &LocalEvaluator,
    library: &pushoff_proto::SkillLibrary,
    conditions: &[pushoff_proto::Condition],
    (seed, stopping, space): (u64, &Stopping, pushoff_server::ParameterSpace),
    prefix: &str,
) -> anyhow::Result<(Vec<pushoff_proto::CampaignResult>, f64, String)> {
    let start = Instant::now();
    let bar = indicatif::ProgressBar::new((conditions.len() * evaluator.robots().len()) as u64);
    bar.set_prefix(prefix.to_owned());
    let results = optimize_cases(evaluator, library, conditions, (seed, stopping, space), &mut |_| bar.inc(1))?;
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    let line = settings_line(results.len(), seed, stopping.max_evaluations, &space, "");
    Ok((results, secs, format!("{line}, {secs:.0} s wall")))
}

pub(crate) fn optimize(args: OptimizeArgs) -> anyhow::Result<()> {
    let OptimizeArgs { inputs, out, seed, jobs, budget, space, profile, force_model } = args;
    let space = space.space()?;
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    if let Some(j) = jobs {
        anyhow::ensure!(
            (1..=4 * cores).contains(&j),
            "--jobs {j}: expected 1 to {} (4 per core on this machine)",
            4 * cores
        );
        rayon::ThreadPoolBuilder::new().num_threads(j).build_global().context("setting up the worker threads")?;
    }
    let stopping = budget.stopping()?;
    let max_evals = stopping.max_evaluations;
    let Loaded { mut robots, library, conditions } = load(&inputs)?;
    for r in &mut robots {
        if let Some(p) = profile {
            r.config.scenario.profile = p;
        }
        if let Some(m) = force_model {
            r.config.skill.force_model = m;
        }
    }
    prepare_out(&out)?;
    let evaluator = LocalEvaluator::new(robots);
    let (results, secs, settings) = one_seed(&evaluator, &library, &conditions, (seed, &stopping, space), "")?;
    let (n, failed) = (results.len(), results.iter().filter(|r| !r.best.succeeded()).count());
    if failed == n {
        let file = CampaignsFile {
            schema_version: CAMPAIGNS_FILE_SCHEMA_VERSION,
            seed,
            max_evaluations: max_evals,
            robot_hashes: pushoff_server::run::robot_hashes(evaluator.robots(), &results),
            campaigns: results,
        };
        std::fs::write(out.join("campaigns.json"), file.to_json_pretty())?;
        anyhow::bail!(
            "every campaign failed: no rollout made contact without falling or blowing up (see {}/campaigns.json)",
            out.display()
        );
    }
    let file = write_tables(&out, results, evaluator.robots(), &library, (seed, max_evals), &settings)?;
    let files = pushoff_server::write_report(&file.campaigns, evaluator.robots(), &library, &out)?;
    outln!(
        "optimize: {n} campaigns in {secs:.1} s -> {}/table3.csv, table3.md, campaigns.json and {} plots and MCAP files",
        out.display(),
        files.len()
    );
    if failed > 0 {
        tracing::warn!("{failed} of {n} campaigns found no successful rollout");
    }
    Ok(())
}

/// The explorations of every robot at every condition (seeded [`pushoff_proto::campaign_seed`]
/// of `seed` and the case), the cases in parallel behind a progress bar named `prefix`.
pub(crate) fn explore_cases(
    robots: &[pushoff_sim::Robot],
    library: &pushoff_proto::SkillLibrary,
    conditions: &[pushoff_proto::Condition],
    settings: &ExploreSettings,
    seed: u64,
    prefix: &str,
) -> anyhow::Result<Vec<ExploredCase>> {
    use rayon::prelude::*;
    let mut cases = Vec::new();
    for robot in robots {
        for condition in conditions {
            let skill = library.get(condition).with_context(|| format!("the skill library has no {condition}"))?;
            cases.push((robot, condition, skill, pushoff_proto::campaign_seed(seed, &robot.config.name, condition)));
        }
    }
    let bar = indicatif::ProgressBar::new(cases.len() as u64);
    bar.set_prefix(prefix.to_owned());
    let results: Vec<ExploredCase> = cases
        .par_iter()
        .map(|(robot, condition, skill, seed)| {
            let result = explore_case(robot, skill, settings, *seed);
            bar.inc(1);
            ExploredCase { robot: robot.config.name.clone(), condition: condition.name(), result }
        })
        .collect();
    bar.finish_and_clear();
    Ok(results)
}

pub(crate) fn explore(args: &ExploreArgs) -> anyhow::Result<()> {
    let ExploreArgs { inputs, space, seed, budget, json } = args;
    let (seed, json) = (*seed, *json);
    let space = space.space()?;
    let settings = ExploreSettings { space, stopping: budget.stopping()? };
    let max_evals = budget.max_evals;
    let Loaded { robots, library, conditions } = load(inputs)?;
    let start = Instant::now();
    let results = explore_cases(&robots, &library, &conditions, &settings, seed, "")?;
    let secs = start.elapsed().as_secs_f64();
    if json {
        outln!("{}", serde_json::to_string_pretty(&results)?);
        return Ok(());
    }
    let range = space.time_exponent.map_or("each robot's own, fixed".to_owned(), |[lo, hi]| format!("in [{lo}, {hi}]"));
    outln!(
        "explore: objective {} c_p + {} c_a + {} c_h, time exponent {range}; {} cases, seed {seed}, a budget of {max_evals} evaluations each, {secs:.0} s",
        space.weights[0],
        space.weights[1],
        space.weights[2],
        results.len()
    );
    outln!("");
    outln!("{}", explore_markdown(&results, &pushoff_server::paper_table3()).trim_end());
    Ok(())
}

pub(crate) fn seeds_command(args: &SeedsArgs) -> anyhow::Result<()> {
    let SeedsArgs { inputs, out, seeds, space, budget } = args;
    anyhow::ensure!(!seeds.is_empty(), "--seeds: give at least one seed");
    let space = space.space()?;
    let stopping = budget.stopping()?;
    let max_evals = stopping.max_evaluations;
    let Loaded { robots, library, conditions } = load(inputs)?;
    prepare_out(out)?;
    let evaluator = LocalEvaluator::new(robots);
    let mut runs = Vec::new();
    for &seed in seeds {
        let (campaigns, secs, settings) =
            one_seed(&evaluator, &library, &conditions, (seed, &stopping, space), &format!("seed {seed}"))?;
        let dir = out.join(format!("seed-{seed}"));
        let file = write_tables(&dir, campaigns.clone(), evaluator.robots(), &library, (seed, max_evals), &settings)?;
        pushoff_server::write_report(&file.campaigns, evaluator.robots(), &library, &dir)?;
        outln!(
            "seeds: seed {seed}: {} in {secs:.1} s -> {}",
            pushoff_proto::count(campaigns.len(), "campaign"),
            dir.display()
        );
        runs.push(SeedRun { seed, campaigns });
        // After each seed, so that a long run's table is there before it ends.
        let md = seeds_markdown(&runs);
        std::fs::write(out.join("seeds.md"), &md).with_context(|| format!("writing {}/seeds.md", out.display()))?;
    }
    outln!("{}", seeds_markdown(&runs));
    Ok(())
}
