//! `pushoff-server`: the main job over Zenoh (`run`), the skill server (`serve`), the offline
//! optimisation (`optimize`), the same beyond the paper's cost and skill (`explore`) and the JSON
//! Schemas of what it sends (`schemas`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::{Parser, Subcommand};
use pushoff_proto::net::CommonArgs;
use pushoff_proto::{CAMPAIGNS_FILE_SCHEMA_VERSION, CampaignsFile, Condition, Message, RunPlan, SkillLibrary, outln};
use pushoff_server::run::{settings_line, write_results};
use pushoff_server::{
    ExploreSettings, ExploredCase, LocalEvaluator, ParameterSpace, SeedRun, SkillStore, Stopping, explore_case,
    explore_markdown, optimize_cases, seeds_markdown, serve_skills,
};
use pushoff_sim::{Robot, shipped};

/// pushoff-server: CMA-ES campaigns over robot rollouts of pushing skills, and the skill server.
#[derive(Debug, Parser)]
#[command(name = "pushoff-server", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Where the skills and robots come from, and which conditions run.
#[derive(Debug, Clone, clap::Args)]
struct Inputs {
    /// Skill library (default: the shipped one).
    #[arg(long)]
    skills: Option<PathBuf>,
    /// Robots, comma separated: shipped names (pushbot, ballbot, iiwabot) or paths to robot TOMLs.
    #[arg(long, value_delimiter = ',', default_value = "pushbot,ballbot")]
    robots: Vec<String>,
    /// Only these conditions (comma separated, e.g. walking-0-45,jogging-45-90); default all of
    /// the library.
    #[arg(long, value_delimiter = ',')]
    conditions: Vec<Condition>,
}

/// What the campaigns search and minimise (the paper's by default).
#[derive(Debug, Clone, clap::Args)]
struct SpaceArgs {
    /// Weights w_p,w_a,w_h of c_p (m), c_a (degrees) and c_h (degrees) in the objective the
    /// campaigns minimise; the paper's by default (its c_t). Table III's c_t stays the paper's.
    #[arg(long, value_delimiter = ',', default_value = "100,0.01,1", allow_hyphen_values = true)]
    weights: Vec<f64>,
    /// Tune the push's time exponent e (duration = human mean x s^e) within LO,HI (inside
    /// [0, 2]) as a third parameter (LO = HI holds it there); default: each robot's `[skill]
    /// time_exponent`, fixed.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    time_exponent: Vec<f64>,
}

impl SpaceArgs {
    /// The parameter space, checked.
    fn space(&self) -> anyhow::Result<ParameterSpace> {
        let weights: [f64; 3] =
            self.weights.as_slice().try_into().map_err(|_| {
                anyhow::anyhow!("--weights takes three numbers w_p,w_a,w_h, got {}", self.weights.len())
            })?;
        let time_exponent = match self.time_exponent.as_slice() {
            [] => None,
            [lo, hi] => Some([*lo, *hi]),
            other => anyhow::bail!("--time-exponent takes two numbers LO,HI, got {}", other.len()),
        };
        let space = ParameterSpace { weights, time_exponent };
        space.check().map_err(|e| anyhow::anyhow!("--weights or --time-exponent: {e}"))?;
        Ok(space)
    }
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
        /// Exit once every campaign is done and the results are written.
        #[arg(long)]
        exit_when_done: bool,
        /// Show the campaigns (best-so-far, convergence, agents, trial counters) and the local
        /// agents' rollouts live on a Foxglove WebSocket server at HOST:PORT; off by default.
        #[arg(long)]
        foxglove: Option<String>,
    },
    /// Writes the JSON Schemas of what the server sends and reads (skill answers, error replies,
    /// campaign status, outcomes, skill libraries, campaigns files, lease requests and replies,
    /// trial outcomes, robot files, server status, run summary) into OUT.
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

/// The robots, the library and the conditions to run, checked: every condition named must be
/// in the library.
struct Loaded {
    robots: Vec<Robot>,
    library: SkillLibrary,
    conditions: Vec<Condition>,
}

fn load(inputs: &Inputs) -> anyhow::Result<Loaded> {
    let library = shipped::library_file(inputs.skills.as_deref())?;
    let mut robots: Vec<Robot> = Vec::new();
    for spec in &inputs.robots {
        robots.push(shipped::robot(spec.trim()).with_context(|| format!("robot {spec}"))?);
    }
    load_with(inputs, library, robots)
}

/// Checks robots (none twice) and conditions (each in `library`) against each other.
fn load_with(inputs: &Inputs, library: SkillLibrary, robots: Vec<Robot>) -> anyhow::Result<Loaded> {
    for (i, r) in robots.iter().enumerate() {
        anyhow::ensure!(
            !robots[..i].iter().any(|o| o.config.name == r.config.name),
            "robot {} is named twice in --robots",
            r.config.name
        );
    }
    anyhow::ensure!(!robots.is_empty(), "--robots names no robot");
    for c in &inputs.conditions {
        if library.get(c).is_none() {
            let known: Vec<String> = library.skills.iter().map(|s| s.condition.name()).collect();
            anyhow::bail!("--conditions: the skill library has no {c} (it has {})", known.join(", "));
        }
    }
    let conditions = if inputs.conditions.is_empty() {
        library.skills.iter().map(|s| s.condition).collect()
    } else {
        library
            .skills
            .iter()
            .map(|s| s.condition)
            .filter(|c| inputs.conditions.iter().any(|w| w.same_as(c, 1e-9)))
            .collect()
    };
    Ok(Loaded { robots, library, conditions })
}

/// What `serve` was asked to do.
#[derive(Debug)]
struct ServeArgs {
    net: CommonArgs,
    inputs: Inputs,
    campaigns: Option<PathBuf>,
    for_s: Option<f64>,
}

/// `--for-s`: a finite, non-negative number of seconds, at most a year.
fn serve_duration(for_s: Option<f64>) -> anyhow::Result<Option<Duration>> {
    let Some(s) = for_s else { return Ok(None) };
    anyhow::ensure!(
        s.is_finite() && (0.0..=3.2e7).contains(&s),
        "--for-s {s}: expected a number of seconds from 0 to 3.2e7 (a year); leave it out to serve until stopped"
    );
    Ok(Some(Duration::from_secs_f64(s)))
}

fn read_campaigns(path: &Path) -> anyhow::Result<CampaignsFile> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    CampaignsFile::from_json(&bytes).with_context(|| path.display().to_string())
}

fn serve(args: ServeArgs) -> anyhow::Result<()> {
    let ServeArgs { net, inputs, campaigns, for_s } = args;
    let duration = serve_duration(for_s)?;
    let Loaded { robots, library, .. } = load(&inputs)?;
    let summaries: Vec<_> = robots.iter().map(Robot::summary).collect();
    let mut store = SkillStore::new(library, &summaries);
    if let Some(path) = campaigns {
        let file = read_campaigns(&path)?;
        let n = store.apply_campaigns(&file.campaigns).with_context(|| path.display().to_string())?;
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
    match duration {
        Some(d) => std::thread::sleep(d),
        None => loop {
            std::thread::sleep(Duration::from_secs(3600));
        },
    }
    use std::sync::atomic::Ordering;
    outln!(
        "serve: answered {} queries, refused {}",
        service.stats.answered.load(Ordering::Relaxed),
        service.stats.refused.load(Ordering::Relaxed)
    );
    outln!("serve: answered {} trajectory queries", service.stats.trajectories.load(Ordering::Relaxed));
    Ok(())
}

fn write_schemas(out: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let schemas = [
        ("skill_answer", <pushoff_proto::SkillAnswer as Message>::schema()),
        ("push_trajectory", <pushoff_proto::PushTrajectory as Message>::schema()),
        ("error_answer", <pushoff_proto::ErrorAnswer as Message>::schema()),
        ("campaign_status", <pushoff_proto::CampaignStatus as Message>::schema()),
        ("rollout_outcome", <pushoff_proto::RolloutOutcome as Message>::schema()),
        ("skill_library", <pushoff_proto::SkillLibrary as Message>::schema()),
        ("campaigns_file", <pushoff_proto::CampaignsFile as Message>::schema()),
        ("lease_request", <pushoff_proto::LeaseRequest as Message>::schema()),
        ("lease_reply", <pushoff_proto::LeaseReply as Message>::schema()),
        ("trial_outcome", <pushoff_proto::TrialOutcome as Message>::schema()),
        ("robot_files", <pushoff_proto::RobotFiles as Message>::schema()),
        ("server_status", <pushoff_proto::ServerStatus as Message>::schema()),
        ("run_summary", <pushoff_proto::RunSummary as Message>::schema()),
    ];
    for (name, schema) in &schemas {
        let path = out.join(format!("{name}.schema.json"));
        std::fs::write(&path, serde_json::to_string_pretty(schema)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    outln!("schemas: {} JSON Schemas -> {}", schemas.len(), out.display());
    Ok(())
}

/// What `run` was asked to do.
struct RunArgs {
    net: CommonArgs,
    inputs: Inputs,
    recordings: Option<PathBuf>,
    out: PathBuf,
    state: PathBuf,
    local_agents: Option<usize>,
    max_evals: u64,
    seed: u64,
    space: SpaceArgs,
    lease_s: f64,
    exit_when_done: bool,
    foxglove: Option<String>,
}

/// The skill library of a new run: the given file, the given recordings analysed and fitted,
/// or the synthetic study made, analysed and fitted (Table I, figures, skills.json into OUT).
fn run_library(inputs: &Inputs, recordings: Option<&Path>, out: &Path, seed: u64) -> anyhow::Result<SkillLibrary> {
    if let Some(path) = &inputs.skills {
        return Ok(shipped::library_file(Some(path))?);
    }
    let settings = pushoff_skill::AnalysisSettings::default();
    let dir = match recordings {
        Some(d) => d.to_owned(),
        None => {
            let dir = out.join("recordings");
            let config = pushoff_skill::SynthConfig { seed, ..pushoff_skill::SynthConfig::default() };
            let start = Instant::now();
            let (n, bytes) = pushoff_skill::study::synthesize_to(&dir, &config, &|| {})?;
            outln!(
                "run: synthesised {n} recordings ({:.0} MB, seed {seed}) in {:.1} s",
                bytes as f64 / 1e6,
                start.elapsed().as_secs_f64()
            );
            dir
        }
    };
    let (analyses, skipped) = pushoff_skill::study::analyze_folder(&dir, &settings, false, &|| {})?;
    for e in &skipped {
        eprintln!("skipped: {e}");
    }
    let (rows, figures) = pushoff_skill::study::write_analysis(&analyses, &settings, &dir, &out.join("analysis"))?;
    let library = pushoff_skill::study::fit_to(&analyses, &settings, &dir, &out.join("skills.json"))?;
    outln!(
        "run: {} recordings analysed -> {}/analysis/table1.md ({} conditions, {} figures) and {}/skills.json",
        analyses.len(),
        out.display(),
        rows.len(),
        figures.len(),
        out.display()
    );
    Ok(library)
}

/// The plan, library and robots of the run: those of the state folder when it holds a run
/// (the options must then agree with it), else new ones (written into the state folder).
fn run_inputs(args: &RunArgs, state: &pushoff_server::StateDir) -> anyhow::Result<(RunPlan, SkillLibrary, Vec<Robot>)> {
    let lease_ms = (args.lease_s * 1000.0).round();
    anyhow::ensure!(
        args.lease_s.is_finite() && (0.1..=3600.0).contains(&args.lease_s),
        "--lease-s {}: expected 0.1 to 3600 s",
        args.lease_s
    );
    let space = args.space.space()?;
    let mut robots: Vec<Robot> = Vec::new();
    for spec in &args.inputs.robots {
        robots.push(shipped::robot(spec.trim()).with_context(|| format!("robot {spec}"))?);
    }
    if let Some(plan) = state.plan()? {
        let library = state.library()?;
        let mut stored = Vec::new();
        for name in &plan.robots {
            let (toml, urdf) = state.robot(name)?;
            let path = state.path().join("robots").join(format!("{name}.toml"));
            stored.push(Robot::from_texts(&path, &toml, &urdf)?);
        }
        let names: Vec<String> = robots.iter().map(|r| r.config.name.clone()).collect();
        let conditions =
            if args.inputs.conditions.is_empty() { plan.conditions.clone() } else { args.inputs.conditions.clone() };
        let same = names == plan.robots
            && conditions.len() == plan.conditions.len()
            && conditions.iter().zip(&plan.conditions).all(|(a, b)| a.same_as(b, 1e-9))
            && args.seed == plan.seed
            && args.max_evals == plan.max_evaluations;
        anyhow::ensure!(
            same,
            "{} holds a run of {} ({} conditions, seed {}, --max-evals {}): start it with the same --robots, --conditions, --seed and --max-evals to resume it, or give another --state (or --out) for a new run",
            state.path().display(),
            plan.robots.join(","),
            plan.conditions.len(),
            plan.seed,
            plan.max_evaluations
        );
        let planned = ParameterSpace::of_plan(plan.weights, plan.time_exponent);
        anyhow::ensure!(
            planned == space,
            "{} holds a run with --weights {} and --time-exponent {}: start it with the same to resume it, or give another --state (or --out) for a new run",
            state.path().display(),
            planned.weights.map(|w| w.to_string()).join(","),
            planned.time_exponent.map_or("(the robots' own)".to_owned(), |[lo, hi]| format!("{lo},{hi}"))
        );
        if let Some(path) = &args.inputs.skills {
            let given = shipped::library_file(Some(path))?;
            anyhow::ensure!(
                given == library,
                "{}: not the skill library of the run in {} (give the same file, or another --state for a new run)",
                path.display(),
                state.path().display()
            );
        }
        if args.recordings.is_some() {
            outln!(
                "run: resuming; the skill library fitted when the run began is served (--recordings is not read again)"
            );
        }
        return Ok((plan, library, stored));
    }
    let library = run_library(&args.inputs, args.recordings.as_deref(), &args.out, args.seed)?;
    let loaded = load_with(&args.inputs, library, robots)?;
    let plan = RunPlan {
        schema_version: pushoff_proto::TRIAL_SCHEMA_VERSION,
        robots: loaded.robots.iter().map(|r| r.config.name.clone()).collect(),
        conditions: loaded.conditions.clone(),
        seed: args.seed,
        max_evaluations: args.max_evals,
        lease_ms: lease_ms as u64,
        weights: space.custom_weights(),
        time_exponent: space.time_exponent,
    };
    pushoff_proto::Message::validate(&plan)?;
    let files: Vec<_> =
        loaded.robots.iter().map(|r| (r.config.name.clone(), r.toml_text.clone(), r.urdf_text.clone())).collect();
    state.init(&plan, &loaded.library, &files)?;
    Ok((plan, loaded.library, loaded.robots))
}

fn run_command(args: &RunArgs) -> anyhow::Result<()> {
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let local_agents = args.local_agents.unwrap_or(cores);
    anyhow::ensure!(local_agents <= 4 * cores, "--local-agents {local_agents}: expected 0 to {}", 4 * cores);
    anyhow::ensure!(args.max_evals >= 1, "--max-evals must be at least 1");
    prepare_out(&args.out)?;
    let stop = pushoff_proto::cli::stop_on_signals();
    let state = pushoff_server::StateDir::open(&args.state)?;
    let live = match &args.foxglove {
        Some(address) => {
            let view = pushoff_sim::LiveView::start(address, "pushoff-server")?;
            outln!("run: live view on {} (Foxglove: open a Foxglove WebSocket connection)", view.url());
            Some(std::sync::Arc::new(view))
        }
        None => None,
    };
    let (plan, library, robots) = run_inputs(args, &state)?;
    let options = pushoff_server::run::RunOptions {
        net: args.net.clone().with_defaults("router"),
        out: args.out.clone(),
        local_agents,
        exit_when_done: args.exit_when_done,
        settings: pushoff_server::BrokerSettings { lease_ms: plan.lease_ms, ..Default::default() },
        snapshot_every: Duration::from_secs(2),
        live,
    };
    let report = pushoff_server::run::run(&plan, &library, robots, &state, &options, &stop)?;
    if report.summary.is_none() {
        outln!("run: stopped before every campaign was done; start it again with the same options to resume");
    }
    Ok(())
}

/// Makes `out` and checks it can be written, before any campaign runs.
fn prepare_out(out: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let probe = out.join(".pushoff-write-test");
    std::fs::write(&probe, b"").with_context(|| format!("{} is not writable", out.display()))?;
    std::fs::remove_file(&probe).with_context(|| format!("{} is not writable", out.display()))?;
    Ok(())
}

/// What `optimize` was asked to do.
struct OptimizeArgs {
    inputs: Inputs,
    out: PathBuf,
    seed: u64,
    jobs: Option<usize>,
    max_evals: u64,
    space: SpaceArgs,
    profile: Option<pushoff_proto::ScenarioProfile>,
    force_model: Option<pushoff_proto::ForceModel>,
}

fn optimize(args: OptimizeArgs) -> anyhow::Result<()> {
    let OptimizeArgs { inputs, out, seed, jobs, max_evals, space, profile, force_model } = args;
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
    anyhow::ensure!(max_evals >= 1, "--max-evals must be at least 1");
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
    let stopping = Stopping { max_evaluations: max_evals, ..Stopping::default() };
    let start = Instant::now();
    let evaluator = LocalEvaluator::new(robots);
    let bar = indicatif::ProgressBar::new((conditions.len() * evaluator.robots().len()) as u64);
    let results = optimize_cases(&evaluator, &library, &conditions, (seed, &stopping, space), &mut |_| bar.inc(1))?;
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    let (n, failed) = (results.len(), results.iter().filter(|r| !r.best.succeeded()).count());
    let settings = format!("{}, {secs:.0} s wall", settings_line(n, seed, max_evals, &space, ""));
    if failed == n {
        let file = CampaignsFile {
            schema_version: CAMPAIGNS_FILE_SCHEMA_VERSION,
            seed,
            max_evaluations: max_evals,
            campaigns: results,
        };
        std::fs::write(out.join("campaigns.json"), file.to_json_pretty())?;
        anyhow::bail!(
            "every campaign failed: no rollout made contact without falling or blowing up (see {}/campaigns.json)",
            out.display()
        );
    }
    let files = write_results(&out, results, evaluator.robots(), &library, (seed, max_evals), &settings)?;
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

fn explore(inputs: &Inputs, space: &SpaceArgs, seed: u64, max_evals: u64, json: bool) -> anyhow::Result<()> {
    use rayon::prelude::*;
    let space = space.space()?;
    anyhow::ensure!(max_evals >= 1, "--max-evals must be at least 1");
    let settings = ExploreSettings {
        weights: space.weights,
        time_exponent: space.time_exponent,
        stopping: Stopping { max_evaluations: max_evals, ..Stopping::default() },
    };
    let Loaded { robots, library, conditions } = load(inputs)?;
    let start = Instant::now();
    let mut cases = Vec::new();
    for robot in &robots {
        for condition in &conditions {
            let skill = library.get(condition).with_context(|| format!("the skill library has no {condition}"))?;
            cases.push((robot, condition, skill, pushoff_proto::campaign_seed(seed, &robot.config.name, condition)));
        }
    }
    let bar = indicatif::ProgressBar::new(cases.len() as u64);
    let results: Vec<ExploredCase> = cases
        .par_iter()
        .map(|(robot, condition, skill, seed)| {
            let result = explore_case(robot, skill, &settings, *seed);
            bar.inc(1);
            ExploredCase { robot: robot.config.name.clone(), condition: condition.name(), result }
        })
        .collect();
    bar.finish_and_clear();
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

fn seeds_command(inputs: &Inputs, out: &Path, seeds: &[u64], space: &SpaceArgs, max_evals: u64) -> anyhow::Result<()> {
    anyhow::ensure!(!seeds.is_empty(), "--seeds: give at least one seed");
    let space = space.space()?;
    anyhow::ensure!(max_evals >= 1, "--max-evals must be at least 1");
    let Loaded { robots, library, conditions } = load(inputs)?;
    prepare_out(out)?;
    let stopping = Stopping { max_evaluations: max_evals, ..Stopping::default() };
    let evaluator = LocalEvaluator::new(robots);
    let mut runs = Vec::new();
    for &seed in seeds {
        let start = Instant::now();
        let bar = indicatif::ProgressBar::new((conditions.len() * evaluator.robots().len()) as u64);
        bar.set_prefix(format!("seed {seed}"));
        let campaigns =
            optimize_cases(&evaluator, &library, &conditions, (seed, &stopping, space), &mut |_| bar.inc(1))?;
        bar.finish_and_clear();
        let secs = start.elapsed().as_secs_f64();
        let dir = out.join(format!("seed-{seed}"));
        let line = settings_line(campaigns.len(), seed, max_evals, &space, "");
        let settings = format!("{line}, {secs:.0} s wall");
        write_results(&dir, campaigns.clone(), evaluator.robots(), &library, (seed, max_evals), &settings)?;
        outln!("seeds: seed {seed}: {} campaigns in {secs:.1} s -> {}", campaigns.len(), dir.display());
        runs.push(SeedRun { seed, campaigns });
        // After each seed, so that a long run's table is there before it ends.
        let md = seeds_markdown(&runs);
        std::fs::write(out.join("seeds.md"), &md).with_context(|| format!("writing {}/seeds.md", out.display()))?;
    }
    outln!("{}", seeds_markdown(&runs));
    Ok(())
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
                exit_when_done,
                foxglove,
            })
        }
        Command::Schemas { out } => write_schemas(&out),
        Command::Serve { net, inputs, campaigns, for_s } => serve(ServeArgs { net, inputs, campaigns, for_s }),
        Command::Optimize { inputs, out, seed, jobs, max_evals, space, profile, force_model } => {
            optimize(OptimizeArgs { inputs, out, seed, jobs, max_evals, space, profile, force_model })
        }
        Command::Seeds { inputs, out, seeds, space, max_evals } => {
            seeds_command(&inputs, &out, &seeds, &space, max_evals)
        }
        Command::Explore { inputs, space, seed, max_evals, json } => explore(&inputs, &space, seed, max_evals, json),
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

    #[test]
    fn for_s_refuses_what_a_duration_cannot_hold() {
        for bad in [f64::INFINITY, f64::NAN, -1.0, 1e300] {
            assert!(serve_duration(Some(bad)).unwrap_err().to_string().contains("--for-s"), "{bad}");
        }
        assert_eq!(serve_duration(Some(1.5)).unwrap(), Some(Duration::from_millis(1500)));
    }
}
