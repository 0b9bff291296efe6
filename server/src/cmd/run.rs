//! `run`: the main job.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use pushoff_proto::net::CommonArgs;
use pushoff_proto::{RunPlan, SkillLibrary, outln};
use pushoff_server::ParameterSpace;
use pushoff_sim::{Robot, shipped};

use super::*;

/// What `run` was asked to do.
#[derive(Debug, clap::Args)]
pub(crate) struct RunArgs {
    #[command(flatten)]
    pub(crate) net: CommonArgs,
    #[command(flatten)]
    pub(crate) inputs: Inputs,
    /// Analyse and fit these recordings (a folder of *.mcap) instead of the synthetic study.
    #[arg(long, conflicts_with = "skills")]
    pub(crate) recordings: Option<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "out")]
    pub(crate) out: PathBuf,
    /// State folder (default: OUT/state); a run started again on it resumes.
    #[arg(long)]
    pub(crate) state: Option<PathBuf>,
    /// Sim agents in this process, each its own Zenoh session (default: one per core).
    #[arg(long)]
    pub(crate) local_agents: Option<usize>,
    #[command(flatten)]
    pub(crate) budget: BudgetArgs,
    /// Seed of the synthetic study and of the campaigns.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    #[command(flatten)]
    pub(crate) space: SpaceArgs,
    /// How long a trial's lease lasts, s (then it goes to another agent).
    #[arg(long, default_value_t = 60.0)]
    pub(crate) lease_s: f64,
    /// Share of accepted outcomes the server runs again itself to check the agent's word, 0
    /// to 1 (0: no audit); an agent caught once is refused and its outcomes taken back.
    #[arg(long, default_value_t = pushoff_server::DEFAULT_AUDIT)]
    pub(crate) audit: f64,
    /// Agents whose lease requests name another build (pushoff version and target triple)
    /// than the server's, or none: a share 0 to 1 of their accepted outcomes to audit (at
    /// least --audit), or `refuse` to lease them nothing.
    #[arg(long, default_value_t = pushoff_server::OtherBuilds::Audit(pushoff_server::DEFAULT_OTHER_BUILD_AUDIT))]
    pub(crate) other_builds: pushoff_server::OtherBuilds,
    /// Queries (skills, trajectories, robots, campaigns, status, leases) answered per second
    /// at most, over all clients; beyond it a query is answered `server busy` (counted).
    #[arg(long, default_value_t = pushoff_proto::DEFAULT_MAX_QUERIES_PER_S, value_parser = clap::value_parser!(u32).range(1..))]
    pub(crate) max_queries_per_s: u32,
    /// Outcome puts read per second at most; beyond it a put is dropped unread (counted; its
    /// trial is issued again when its lease runs out).
    #[arg(long, default_value_t = pushoff_proto::DEFAULT_MAX_OUTCOMES_PER_S, value_parser = clap::value_parser!(u32).range(1..))]
    pub(crate) max_outcomes_per_s: u32,
    /// Exit once every campaign is done and the results are written.
    #[arg(long)]
    pub(crate) exit_when_done: bool,
    /// Show the campaigns (best-so-far, convergence, agents, trial counters) and the local
    /// agents' rollouts live on a Foxglove WebSocket server at HOST:PORT; off by default.
    #[arg(long)]
    pub(crate) foxglove: Option<String>,
}

/// A run's state folder: `--state`, or OUT/state (`run` and `report` alike).
fn state_dir(out: &Path, state: Option<&Path>) -> PathBuf {
    state.map_or_else(|| out.join("state"), Path::to_path_buf)
}

/// What `report` was asked to do.
#[derive(Debug, clap::Args)]
pub(crate) struct ReportArgs {
    /// The run's output folder (it holds campaigns.json; the report goes there too).
    #[arg(long, default_value = "out")]
    pub(crate) out: PathBuf,
    /// The run's state folder (default: OUT/state).
    #[arg(long)]
    pub(crate) state: Option<PathBuf>,
}

/// The skill library of a new run: the given file, the given recordings analysed and fitted,
/// or the synthetic study made, analysed and fitted (Table I, figures, skills.json into OUT).
pub(crate) fn run_library(
    inputs: &Inputs,
    recordings: Option<&Path>,
    out: &Path,
    seed: u64,
) -> anyhow::Result<SkillLibrary> {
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
        "run: {} analysed -> {}/analysis/table1.md ({}, {} figures) and {}/skills.json",
        pushoff_proto::count(analyses.len(), "recording"),
        out.display(),
        pushoff_proto::count(rows.len(), "condition"),
        figures.len(),
        out.display()
    );
    Ok(library)
}

/// The robots of the run `plan` as the state folder holds them.
fn stored_robots(state: &pushoff_server::StateDir, plan: &RunPlan) -> anyhow::Result<Vec<Robot>> {
    let mut stored = Vec::new();
    for name in &plan.robots {
        let (toml, urdf) = state.robot(name)?;
        let path = state.path().join("robots").join(format!("{name}.toml"));
        stored.push(Robot::from_texts(&path, &toml, &urdf)?);
    }
    Ok(stored)
}

/// The plan, library and robots of the run: those of the state folder when it holds a run
/// (the options must then agree with it), else new ones (written into the state folder).
pub(crate) fn run_inputs(
    args: &RunArgs,
    state: &pushoff_server::StateDir,
) -> anyhow::Result<(RunPlan, SkillLibrary, Vec<Robot>)> {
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
        let stored = stored_robots(state, &plan)?;
        let names: Vec<String> = robots.iter().map(|r| r.config.name.clone()).collect();
        let conditions =
            if args.inputs.conditions.is_empty() { plan.conditions.clone() } else { args.inputs.conditions.clone() };
        let same = names == plan.robots
            && conditions.len() == plan.conditions.len()
            && conditions.iter().zip(&plan.conditions).all(|(a, b)| a.same_as(b, 1e-9))
            && args.seed == plan.seed
            && args.budget.max_evals == plan.max_evaluations;
        anyhow::ensure!(
            same,
            "{} holds a run of {} ({}, seed {}, --max-evals {}): start it with the same --robots, --conditions, --seed and --max-evals to resume it, or give another --state (or --out) for a new run",
            state.path().display(),
            plan.robots.join(","),
            pushoff_proto::count(plan.conditions.len(), "condition"),
            plan.seed,
            plan.max_evaluations
        );
        // A robot edited since the run began is another robot: resuming would carry on the old
        // one's campaigns (the state folder's copy) as if they were the edited one's.
        for ((spec, given), kept) in args.inputs.robots.iter().zip(&robots).zip(&stored) {
            let changed: Vec<&str> =
                [("TOML", given.toml_text != kept.toml_text), ("URDF", given.urdf_text != kept.urdf_text)]
                    .into_iter()
                    .filter_map(|(what, differs)| differs.then_some(what))
                    .collect();
            anyhow::ensure!(
                changed.is_empty(),
                "robot {}: its {} differ{} from the copy of the run in {} (the robot changed since the run began): give another --state (or --out) for a run of the robot as it is now, or put its files back as they were to resume",
                spec.trim(),
                changed.join(" and "),
                if changed.len() == 1 { "s" } else { "" },
                state.path().display()
            );
        }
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
        max_evaluations: args.budget.max_evals,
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

pub(crate) fn run_command(args: &RunArgs) -> anyhow::Result<()> {
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let local_agents = args.local_agents.unwrap_or(cores);
    anyhow::ensure!(local_agents <= 4 * cores, "--local-agents {local_agents}: expected 0 to {}", 4 * cores);
    args.budget.stopping()?;
    anyhow::ensure!(
        args.audit.is_finite() && (0.0..=1.0).contains(&args.audit),
        "--audit {}: expected a share from 0 (no audit) to 1 (every outcome)",
        args.audit
    );
    prepare_out(&args.out)?;
    let stop = pushoff_proto::cli::stop_on_signals();
    let state = pushoff_server::StateDir::open(&state_dir(&args.out, args.state.as_deref()))?;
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
        settings: pushoff_server::BrokerSettings {
            lease_ms: plan.lease_ms,
            audit_fraction: args.audit,
            other_builds: args.other_builds,
            ..Default::default()
        },
        snapshot_every: Duration::from_secs(2),
        live,
        max_queries_per_s: args.max_queries_per_s,
        max_outcomes_per_s: args.max_outcomes_per_s,
        report: pushoff_server::run::ReportIn::this_program(),
    };
    let report = pushoff_server::run::run(&plan, &library, robots, &state, &options, &stop)?;
    if report.summary.is_none() {
        outln!("run: stopped before every campaign was done; start it again with the same options to resume");
    }
    Ok(())
}

/// `report`: the plots and MCAP logs of the run in `state` whose `campaigns.json` is in `out`
/// (what `run` has its child process write); prints the files written, one per line.
pub(crate) fn report_command(args: &ReportArgs) -> anyhow::Result<()> {
    let (state, out) = (&state_dir(&args.out, args.state.as_deref()), &args.out);
    anyhow::ensure!(
        state.join("run.json").is_file(),
        "{}: not the state folder of a run (no run.json); give the --state a run used",
        state.display()
    );
    let dir = pushoff_server::StateDir::open(state)?;
    let plan = dir.plan()?.with_context(|| format!("{}: no run", state.display()))?;
    let library = dir.library()?;
    let robots = stored_robots(&dir, &plan)?;
    let file = super::serve::read_campaigns(&out.join("campaigns.json"))?;
    let files = pushoff_server::write_report(&file.campaigns, &robots, &library, out)?;
    for f in files {
        outln!("{}", f.display());
    }
    Ok(())
}
