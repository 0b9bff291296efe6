//! Campaigns evaluated on this machine's cores: [`LocalEvaluator`] runs each trial through the
//! simulator's one evaluation boundary ([`pushoff_sim::evaluate`]), the way a Zenoh agent does.

use std::sync::Arc;

use pushoff_proto::{ConditionSkill, RolloutOutcome};
use pushoff_sim::{Approaches, EvaluateOptions, Robot, SkillParams, evaluate};

use crate::campaign::{CampaignError, Evaluator, TrialSpec};

/// What a rollout of `trial` runs with.
pub fn trial_params(trial: &TrialSpec) -> SkillParams {
    SkillParams { phi_deg: trial.phi_deg, inv_k: trial.inv_k, time_exponent: trial.time_exponent }
}

/// Evaluates on this machine's cores (rayon), every further trial of a case resumed from its
/// approach ([`Approaches`]; clones share them).
#[derive(Debug, Clone, Default)]
pub struct LocalEvaluator {
    robots: Vec<Robot>,
    approaches: Arc<Approaches>,
}

impl LocalEvaluator {
    /// An evaluator for these robots.
    pub fn new(robots: Vec<Robot>) -> LocalEvaluator {
        LocalEvaluator { robots, approaches: Arc::default() }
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
        let options = || EvaluateOptions { approaches: Some(&self.approaches), ..Default::default() };
        Ok(trials.par_iter().map(|t| evaluate(r, skill, trial_params(t), options())).collect())
    }
}
