//! Campaigns evaluated on this machine's cores: [`LocalEvaluator`] runs each trial through the
//! simulator's one evaluation boundary ([`pushoff_sim::evaluate`]), the way a Zenoh agent does.

use pushoff_proto::{ConditionSkill, RolloutOutcome};
use pushoff_sim::{EvaluateOptions, Robot, SkillParams, evaluate};

use crate::campaign::{CampaignError, Evaluator, TrialSpec};

/// What a rollout of `trial` runs with.
pub fn trial_params(trial: &TrialSpec) -> SkillParams {
    SkillParams { phi_deg: trial.phi_deg, inv_k: trial.inv_k, time_exponent: trial.time_exponent }
}

/// Evaluates on this machine's cores (rayon).
#[derive(Debug, Clone, Default)]
pub struct LocalEvaluator {
    robots: Vec<Robot>,
}

impl LocalEvaluator {
    /// An evaluator for these robots.
    pub fn new(robots: Vec<Robot>) -> LocalEvaluator {
        LocalEvaluator { robots }
    }

    /// The robots it evaluates.
    pub fn robots(&self) -> &[Robot] {
        &self.robots
    }
}

impl Evaluator for LocalEvaluator {
    fn evaluate(
        &self,
        robot: &str,
        skill: &ConditionSkill,
        trials: &[TrialSpec],
    ) -> Result<Vec<RolloutOutcome>, CampaignError> {
        use rayon::prelude::*;
        let r = self
            .robots
            .iter()
            .find(|r| r.config.name == robot)
            .ok_or_else(|| CampaignError::UnknownRobot { robot: robot.to_owned() })?;
        Ok(trials.par_iter().map(|t| evaluate(r, skill, trial_params(t), EvaluateOptions::default())).collect())
    }
}
