//! `studies`: Table III over several draws of the synthetic study (synthesise, analyse, fit,
//! the paper's campaigns, an exploration), one draw after another, resumable.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;
use pushoff_proto::{CampaignsFile, Message, outln};
use pushoff_server::run::{settings_line, write_tables};
use pushoff_server::{
    ExploreSettings, ExploredCase, LocalEvaluator, Stopping, StudyRun, optimize_cases, studies_markdown,
};
use serde::{Deserialize, Serialize};

use super::explore_cases;
use super::run::run_library;
use super::*;

/// What `studies` was asked to do.
#[derive(Debug, clap::Args)]
pub(crate) struct StudiesArgs {
    /// Robots, comma separated: shipped names (pushbot, ballbot, iiwabot) or paths to robot TOMLs.
    #[arg(long, value_delimiter = ',', default_value = "pushbot,ballbot")]
    pub(crate) robots: Vec<String>,
    /// Only these conditions (comma separated); default all of each draw's skills.
    #[arg(long, value_delimiter = ',')]
    pub(crate) conditions: Vec<pushoff_proto::Condition>,
    /// Output folder.
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Study seeds, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2,3,4,5")]
    pub(crate) seeds: Vec<u64>,
    #[command(flatten)]
    pub(crate) budget: BudgetArgs,
    /// The exploration's weights w_p,w_a,w_h (README's "Beyond the paper").
    #[arg(long, value_delimiter = ',', default_value = "3000,0.01,1", allow_hyphen_values = true)]
    pub(crate) explore_weights: Vec<f64>,
    /// The exploration's time exponent range LO,HI (README's "Beyond the paper").
    #[arg(long, value_delimiter = ',', default_value = "0,2", allow_hyphen_values = true)]
    pub(crate) explore_time_exponent: Vec<f64>,
    /// No exploration: the paper's method only.
    #[arg(long)]
    pub(crate) no_explore: bool,
    /// Keep each draw's synthesised recordings (OUT/study-N/recordings; removed after the
    /// fit by default, the seed makes them again).
    #[arg(long)]
    pub(crate) keep_recordings: bool,
}

/// What one draw's exploration wrote: its settings (a later run resumes only on the same) and
/// its cases.
#[derive(Debug, Serialize, Deserialize)]
struct ExploreFile {
    seed: u64,
    settings: ExploreSettings,
    cases: Vec<ExploredCase>,
}

pub(crate) fn studies(args: StudiesArgs) -> anyhow::Result<()> {
    let StudiesArgs {
        robots,
        conditions,
        out,
        seeds,
        budget,
        explore_weights,
        explore_time_exponent,
        no_explore,
        keep_recordings,
    } = args;
    let explore = (!no_explore).then_some(SpaceArgs { weights: explore_weights, time_exponent: explore_time_exponent });
    anyhow::ensure!(!seeds.is_empty(), "--seeds: give at least one study seed");
    let stopping = budget.stopping()?;
    let explore = match &explore {
        Some(s) => {
            let space = s.space().context("the exploration's --explore-weights and --explore-time-exponent")?;
            Some(ExploreSettings { space, stopping })
        }
        None => None,
    };
    let label = explore.as_ref().map_or(String::new(), |e| {
        let range = e.space.time_exponent.map_or("fixed".to_owned(), |[lo, hi]| format!("{lo},{hi}"));
        format!(
            "--weights {},{},{} --time-exponent {range}",
            e.space.weights[0], e.space.weights[1], e.space.weights[2]
        )
    });
    prepare_out(&out)?;
    let inputs = Inputs { skills: None, robots, conditions };
    // Once, and before any draw is made: a robot that cannot load stops the command at once.
    let robots = inputs
        .robots
        .iter()
        .map(|spec| shipped::robot(spec.trim()).with_context(|| format!("robot {spec}")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut runs = Vec::new();
    for &seed in &seeds {
        let dir = out.join(format!("study-{seed}"));
        let start = Instant::now();
        let library = study_library(&inputs, &dir, seed, keep_recordings)?;
        let Loaded { robots, library, conditions } = load_with(&inputs, library, robots.clone())?;
        let paper_method = paper_campaigns(&dir, &robots, &library, &conditions, seed, &stopping)?;
        let explored = match &explore {
            Some(settings) => explored_cases(&dir, &robots, &library, &conditions, seed, settings)?,
            None => Vec::new(),
        };
        outln!("studies: study seed {seed} done in {:.0} s -> {}", start.elapsed().as_secs_f64(), dir.display());
        runs.push(StudyRun { study_seed: seed, paper_method, explored });
        // After each draw, so that a long run's table is there before it ends.
        let md = studies_markdown(&runs, &pushoff_server::paper_table3(), &label);
        std::fs::write(out.join("studies.md"), &md).with_context(|| format!("writing {}/studies.md", out.display()))?;
    }
    outln!("{}", studies_markdown(&runs, &pushoff_server::paper_table3(), &label).trim_end());
    Ok(())
}

/// The skills of study seed `seed`: DIR/skills.json when an earlier run left it, else the study
/// synthesised into DIR/recordings, analysed (DIR/analysis) and fitted (DIR/skills.json); the
/// recordings are removed afterwards unless kept (the seed makes them again).
fn study_library(inputs: &Inputs, dir: &Path, seed: u64, keep: bool) -> anyhow::Result<pushoff_proto::SkillLibrary> {
    let skills = dir.join("skills.json");
    if skills.exists() {
        outln!("studies: study seed {seed}: the skills of an earlier run, {}", skills.display());
        return Ok(shipped::library_file(Some(&skills))?);
    }
    let library = run_library(inputs, None, dir, seed)?;
    if !keep {
        let recordings = dir.join("recordings");
        std::fs::remove_dir_all(&recordings).with_context(|| format!("removing {}", recordings.display()))?;
    }
    Ok(library)
}

/// The paper's campaigns on one draw's skills, seeded with the study seed (as `run --seed N`
/// seeds both): DIR/campaigns.json of an earlier run with the same seed, budget and cases, else run
/// and written (what `optimize` writes) into DIR.
fn paper_campaigns(
    dir: &Path,
    robots: &[pushoff_sim::Robot],
    library: &pushoff_proto::SkillLibrary,
    conditions: &[pushoff_proto::Condition],
    seed: u64,
    stopping: &Stopping,
) -> anyhow::Result<Vec<pushoff_proto::CampaignResult>> {
    let path = dir.join("campaigns.json");
    if let Ok(bytes) = std::fs::read(&path) {
        let file = CampaignsFile::from_json(&bytes).with_context(|| format!("reading {}", path.display()))?;
        let covers = covers(robots, conditions, file.campaigns.len(), |robot, c| {
            file.campaigns.iter().any(|f| f.campaign.is_of(robot, c))
        });
        if file.seed == seed && file.max_evaluations == stopping.max_evaluations && covers {
            outln!("studies: study seed {seed}: the campaigns of an earlier run, {}", path.display());
            return Ok(file.campaigns);
        }
    }
    let start = Instant::now();
    let evaluator = LocalEvaluator::new(robots.to_vec());
    let space = pushoff_server::ParameterSpace::default();
    let bar = indicatif::ProgressBar::new((conditions.len() * robots.len()) as u64);
    bar.set_prefix(format!("study {seed}, the paper's method"));
    let results = optimize_cases(&evaluator, library, conditions, (seed, stopping, space), &mut |_| bar.inc(1))?;
    bar.finish_and_clear();
    let secs = start.elapsed().as_secs_f64();
    let line = settings_line(results.len(), seed, stopping.max_evaluations, &space, "");
    let settings = format!("{line}, skills of study seed {seed}, {secs:.0} s wall");
    let file = write_tables(dir, results.clone(), robots, library, (seed, stopping.max_evaluations), &settings)?;
    pushoff_server::write_report(&file.campaigns, robots, library, dir)?;
    outln!(
        "studies: study seed {seed}: {} in {secs:.0} s -> {}/table3.csv",
        pushoff_proto::count(results.len(), "campaign"),
        dir.display()
    );
    Ok(results)
}

/// The exploration on one draw's skills: DIR/explore.json of an earlier run with the same seed,
/// settings and cases, else run and written there.
fn explored_cases(
    dir: &Path,
    robots: &[pushoff_sim::Robot],
    library: &pushoff_proto::SkillLibrary,
    conditions: &[pushoff_proto::Condition],
    seed: u64,
    settings: &ExploreSettings,
) -> anyhow::Result<Vec<ExploredCase>> {
    let path = dir.join("explore.json");
    if let Some(file) = std::fs::read(&path).ok().and_then(|b| serde_json::from_slice::<ExploreFile>(&b).ok()) {
        let covers = covers(robots, conditions, file.cases.len(), |robot, c| {
            file.cases.iter().any(|f| f.robot == robot && f.condition == c.name())
        });
        if file.seed == seed && file.settings == *settings && covers {
            outln!("studies: study seed {seed}: the exploration of an earlier run, {}", path.display());
            return Ok(file.cases);
        }
    }
    let start = Instant::now();
    let cases = explore_cases(robots, library, conditions, settings, seed, &format!("study {seed}, explore"))?;
    let file = ExploreFile { seed, settings: settings.clone(), cases };
    pushoff_server::write_atomic(&path, serde_json::to_string_pretty(&file)?.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    outln!(
        "studies: study seed {seed}: {} explored cases in {:.0} s -> {}",
        file.cases.len(),
        start.elapsed().as_secs_f64(),
        path.display()
    );
    Ok(file.cases)
}

/// Whether the `n` cases of an earlier run's file are exactly one per robot and condition
/// (`has(robot, condition)`: the file holds that case).
fn covers(
    robots: &[pushoff_sim::Robot],
    conditions: &[pushoff_proto::Condition],
    n: usize,
    has: impl Fn(&str, &pushoff_proto::Condition) -> bool,
) -> bool {
    n == robots.len() * conditions.len() && robots.iter().all(|r| conditions.iter().all(|c| has(&r.config.name, c)))
}
