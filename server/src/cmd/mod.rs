//! The commands of `pushoff-server`, one module each, and what they share: where the skills
//! and robots come from ([`Inputs`]), what campaigns search ([`SpaceArgs`]), the checked
//! inputs ([`Loaded`]).

pub(crate) mod certs;
pub(crate) mod fuzz;
pub(crate) mod optimize;
pub(crate) mod run;
pub(crate) mod serve;
pub(crate) mod soak;
pub(crate) mod studies;

use optimize::explore_cases;

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use pushoff_proto::{Condition, SkillLibrary};
use pushoff_server::ParameterSpace;
use pushoff_sim::{Robot, shipped};

/// Where the skills and robots come from, and which conditions run.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct Inputs {
    /// Skill library (default: the shipped one).
    #[arg(long)]
    pub(crate) skills: Option<PathBuf>,
    /// Robots, comma separated: shipped names (pushbot, ballbot, iiwabot) or paths to robot TOMLs.
    #[arg(long, value_delimiter = ',', default_value = "pushbot,ballbot")]
    pub(crate) robots: Vec<String>,
    /// Only these conditions (comma separated, e.g. walking-0-45,jogging-45-90); default all of
    /// the library.
    #[arg(long, value_delimiter = ',')]
    pub(crate) conditions: Vec<Condition>,
}

/// `--max-evals`: how many evaluations a campaign may spend.
#[derive(Debug, Clone, Copy, clap::Args)]
pub(crate) struct BudgetArgs {
    /// Evaluation budget per campaign (all its restarts together).
    #[arg(long, default_value_t = pushoff_server::Stopping::default().max_evaluations)]
    pub(crate) max_evals: u64,
}

impl BudgetArgs {
    /// The campaigns' stopping rule, the budget checked.
    pub(crate) fn stopping(self) -> anyhow::Result<pushoff_server::Stopping> {
        anyhow::ensure!(self.max_evals >= 1, "--max-evals must be at least 1");
        Ok(pushoff_server::Stopping::with_budget(self.max_evals))
    }
}

/// What the campaigns search and minimise (the paper's by default).
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct SpaceArgs {
    /// Weights w_p,w_a,w_h of c_p (m), c_a (degrees) and c_h (degrees) in the objective the
    /// campaigns minimise; the paper's by default (its c_t). Table III's c_t stays the paper's.
    #[arg(long, value_delimiter = ',', default_value = "100,0.01,1", allow_hyphen_values = true)]
    pub(crate) weights: Vec<f64>,
    /// Tune the push's time exponent e (duration = human mean x s^e) within LO,HI (inside
    /// [0, 2]) as a third parameter (LO = HI holds it there); default: each robot's `[skill]
    /// time_exponent`, fixed.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub(crate) time_exponent: Vec<f64>,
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

/// The robots, the library and the conditions to run, checked: every condition named must be
/// in the library.
pub(crate) struct Loaded {
    pub(crate) robots: Vec<Robot>,
    pub(crate) library: SkillLibrary,
    pub(crate) conditions: Vec<Condition>,
}

pub(crate) fn load(inputs: &Inputs) -> anyhow::Result<Loaded> {
    let library = shipped::library_file(inputs.skills.as_deref())?;
    let mut robots: Vec<Robot> = Vec::new();
    for spec in &inputs.robots {
        robots.push(shipped::robot(spec.trim()).with_context(|| format!("robot {spec}"))?);
    }
    load_with(inputs, library, robots)
}

/// Checks robots (none twice) and conditions (each in `library`) against each other.
pub(crate) fn load_with(inputs: &Inputs, library: SkillLibrary, robots: Vec<Robot>) -> anyhow::Result<Loaded> {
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

/// Makes `out` and checks it can be written, before any campaign runs.
pub(crate) fn prepare_out(out: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let probe = out.join(".pushoff-write-test");
    std::fs::write(&probe, b"").with_context(|| format!("{} is not writable", out.display()))?;
    std::fs::remove_file(&probe).with_context(|| format!("{} is not writable", out.display()))?;
    Ok(())
}
