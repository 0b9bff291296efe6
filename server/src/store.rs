//! The skill store behind the query service: the human skill library, each robot's theta per
//! condition (copy-and-scale until a campaign improves it), and answers for any condition by
//! interpolation between the neighbouring conditions of the study grid. It knows robots by their
//! [`RobotSummary`] only: no URDF, no simulator.

use std::collections::BTreeMap;

use pushoff_proto::{
    ANSWER_SCHEMA_VERSION, BlendPart, CampaignResult, Condition, ConditionSkill, ProtoError, PushTrajectory,
    RobotSummary, RolloutOutcome, SkillAnswer, SkillLibrary, Speed, SpeedQuery, Theta, ThetaSource, TrajectoryParams,
    keys::HUMAN, keys::SkillRequest,
};
use pushoff_skill::reflex::{TrajectoryError, push_trajectory};
use pushoff_skill::{blend_skills, blend_weights, retarget};

/// Why a query cannot be answered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnswerError {
    /// The robot is not served.
    #[error("unknown robot {robot:?} (served: {known})")]
    UnknownRobot {
        /// The name asked for.
        robot: String,
        /// The robots served, comma-separated.
        known: String,
    },
    /// The library has no condition at that speed.
    #[error("the skill library has no {speed} conditions")]
    NoConditions {
        /// The speed asked for.
        speed: String,
    },
    /// No trajectory can be made for the answer.
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
}

/// Blended skills kept for repeated off-grid queries (the force refit costs milliseconds).
const BLEND_CACHE_MAX: usize = 4096;

/// (speed: 0 walking, 1 jogging, else the bits of a speed in m/s; entry bits; exit bits).
type BlendKey = (u64, u64, u64);

/// Skills and thetas, answered by robot and condition.
#[derive(Debug, Clone)]
pub struct SkillStore {
    library: SkillLibrary,
    /// Off-grid blends by (speed, entry bits, exit bits); the library never changes, so neither
    /// do they.
    blends: std::sync::Arc<std::sync::Mutex<std::collections::HashMap<BlendKey, ConditionSkill>>>,
    robots: BTreeMap<String, RobotSummary>,
    /// Theta per robot, per condition name.
    thetas: BTreeMap<String, BTreeMap<String, Theta>>,
    /// What each optimised theta is ranked by (its campaign's objective), by robot and condition
    /// name; a theta without a rank here is ranked by its `cost_total`.
    ranks: BTreeMap<(String, String), f64>,
    revisions: BTreeMap<String, u64>,
    /// What each robot's answers are now, as a number no other state of any store in this
    /// process has had ([`SkillStore::stamp`]).
    stamps: BTreeMap<String, u64>,
}

/// The next number of [`SkillStore::stamp`] (process-wide, so that two stores, or a copy of one
/// changed on its own, never give the same stamp to different answers).
fn next_stamp() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// A theta of a campaign result that the store refuses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ThetaError {
    /// The campaign's robot is not served.
    #[error("campaign {campaign}: robot {robot:?} is not served")]
    UnknownRobot {
        /// The campaign.
        campaign: String,
        /// Its robot.
        robot: String,
    },
    /// The campaign's condition is not in the library.
    #[error("campaign {campaign}: condition {condition} is not in the skill library")]
    UnknownCondition {
        /// The campaign.
        campaign: String,
        /// Its condition.
        condition: String,
    },
    /// A theta outside the robot's bounds.
    #[error("campaign {campaign}: {cause}")]
    OutOfBounds {
        /// The campaign.
        campaign: String,
        /// Which value and bound.
        cause: ProtoError,
    },
}

/// The theta a campaign's best outcome gives: its phi, 1/k and time exponent, its c_t, the
/// evaluations spent.
pub fn optimised_theta(best: &RolloutOutcome, evaluations: u64) -> Theta {
    Theta {
        phi_deg: best.phi_deg,
        inv_k: best.inv_k,
        cost_total: Some(best.cost_total),
        evaluations,
        source: ThetaSource::Optimised,
        time_exponent: best.time_exponent,
    }
}

impl SkillStore {
    /// A store serving `robots` (and `human`) with copy-and-scale thetas: phi = 0 and 1/k by
    /// dynamic similarity.
    pub fn new(library: SkillLibrary, robots: &[RobotSummary]) -> SkillStore {
        let mut thetas = BTreeMap::new();
        for robot in robots {
            let per: BTreeMap<String, Theta> =
                library.skills.iter().map(|s| (s.condition.name(), retarget::copy_and_scale(robot, s))).collect();
            thetas.insert(robot.name.clone(), per);
        }
        let revisions: BTreeMap<String, u64> =
            thetas.keys().map(|k| (k.clone(), 0)).chain([(HUMAN.to_owned(), 0)]).collect();
        let stamps = revisions.keys().map(|k| (k.clone(), next_stamp())).collect();
        let robots = robots.iter().map(|r| (r.name.clone(), r.clone())).collect();
        SkillStore { library, blends: Default::default(), robots, thetas, ranks: BTreeMap::new(), revisions, stamps }
    }

    /// The human skill library.
    pub fn library(&self) -> &SkillLibrary {
        &self.library
    }

    /// The robots served, `human` included, sorted.
    pub fn robots(&self) -> Vec<String> {
        let mut r: Vec<String> = self.thetas.keys().cloned().chain([HUMAN.to_owned()]).collect();
        r.sort();
        r
    }

    /// A served robot's summary.
    pub fn robot(&self, name: &str) -> Option<&RobotSummary> {
        self.robots.get(name)
    }

    /// The theta held for `robot` at a grid condition.
    pub fn theta(&self, robot: &str, condition: &Condition) -> Option<&Theta> {
        self.thetas.get(robot)?.get(&condition.name())
    }

    /// The revision of `robot`'s answers.
    pub fn revision(&self, robot: &str) -> u64 {
        self.revisions.get(robot).copied().unwrap_or(0)
    }

    /// A number that names what `robot`'s answers (skills and trajectories) are now: it changes
    /// whenever they may change, and no other state of any store in this process has it, so an
    /// answer kept with it is still the answer while the stamp is the same. `None` for a robot
    /// not served.
    pub fn stamp(&self, robot: &str) -> Option<u64> {
        self.stamps.get(robot).copied()
    }

    /// `robot`'s answers changed: its revision increases and it gets a new stamp.
    fn changed(&mut self, robot: &str) {
        *self.revisions.entry(robot.to_owned()).or_default() += 1;
        self.stamps.insert(robot.to_owned(), next_stamp());
    }

    /// Checks the best thetas of finished campaigns against the served robots, the library and
    /// the robots' bounds, then takes each whose cost beats the one held; returns how many
    /// changed. Nothing is taken when any is refused; a campaign without a successful rollout
    /// (no contact, a fall) leaves its condition at copy-and-scale.
    pub fn apply_campaigns(&mut self, results: &[CampaignResult]) -> Result<usize, ThetaError> {
        let mut thetas = Vec::with_capacity(results.len());
        for r in results {
            let b = &r.best;
            let robot = self
                .robots
                .get(&b.robot)
                .ok_or_else(|| ThetaError::UnknownRobot { campaign: r.campaign.to_string(), robot: b.robot.clone() })?;
            if self.library.get(&b.condition).is_none() {
                return Err(ThetaError::UnknownCondition {
                    campaign: r.campaign.to_string(),
                    condition: b.condition.name(),
                });
            }
            let theta = optimised_theta(b, r.evaluations);
            theta
                .validate(robot.inv_k_max)
                .map_err(|cause| ThetaError::OutOfBounds { campaign: r.campaign.to_string(), cause })?;
            let rank = b.objective(&r.weights.unwrap_or(pushoff_proto::COST_WEIGHTS));
            thetas.push((b.robot.clone(), b.condition, theta, rank));
        }
        let usable = results.iter().map(|r| r.best.succeeded());
        Ok(thetas
            .into_iter()
            .zip(usable)
            .filter(|((robot, c, theta, rank), ok)| *ok && self.set_theta_ranked(robot, c, theta.clone(), Some(*rank)))
            .count())
    }

    /// Sets a robot's theta for a grid condition when it has no cost yet or a higher one; true
    /// when it changed (the robot's revision then increases).
    pub fn set_theta(&mut self, robot: &str, condition: &Condition, theta: Theta) -> bool {
        let rank = theta.cost_total;
        self.set_theta_ranked(robot, condition, theta, rank)
    }

    /// [`SkillStore::set_theta`] ranked by `rank` (its campaign's objective: the paper's c_t, or
    /// the weighted sum a run with `--weights` minimises) instead of its `cost_total`.
    pub fn set_theta_ranked(&mut self, robot: &str, condition: &Condition, theta: Theta, rank: Option<f64>) -> bool {
        let Some(per) = self.thetas.get_mut(robot) else { return false };
        let Some(held) = per.get_mut(&condition.name()) else { return false };
        let key = (robot.to_owned(), condition.name());
        let held_rank = self.ranks.get(&key).copied().or(held.cost_total);
        let better = match (held_rank, rank) {
            (_, None) => false,
            (None, Some(_)) => true,
            (Some(old), Some(new)) => new < old,
        };
        if better {
            *held = theta;
            if let Some(r) = rank {
                self.ranks.insert(key, r);
            }
            self.changed(robot);
        }
        better
    }

    /// Serves `best` (a theta and its rank) for `robot` on `condition` whatever it held, or the
    /// copy-and-scale theta for `None` (a campaign rewound to before its first success); true
    /// when it changed (the robot's revision then increases).
    pub fn replace_theta(&mut self, robot: &str, condition: &Condition, best: Option<(Theta, f64)>) -> bool {
        let Some(summary) = self.robots.get(robot) else { return false };
        let Some(skill) = self.library.get(condition) else { return false };
        let copy = retarget::copy_and_scale(summary, skill);
        let key = (robot.to_owned(), condition.name());
        let Some(held) = self.thetas.get_mut(robot).and_then(|per| per.get_mut(&condition.name())) else {
            return false;
        };
        let (theta, rank) = match best {
            Some((theta, rank)) => (theta, Some(rank)),
            None => (copy, None),
        };
        if *held == theta && self.ranks.get(&key).copied().map(f64::to_bits) == rank.map(f64::to_bits) {
            return false;
        }
        *held = theta;
        match rank {
            Some(r) => self.ranks.insert(key, r),
            None => self.ranks.remove(&key),
        };
        self.changed(robot);
        true
    }

    fn blend_cached(&self, parts: &[(&ConditionSkill, f64)], condition: &Condition) -> Option<ConditionSkill> {
        let speed = u64::from(condition.speed == Speed::Jogging);
        self.blend_cached_as((speed, condition.entry_deg.to_bits(), condition.exit_deg.to_bits()), parts, condition)
    }

    fn blend_cached_as(
        &self,
        key: BlendKey,
        parts: &[(&ConditionSkill, f64)],
        condition: &Condition,
    ) -> Option<ConditionSkill> {
        if parts.len() == 1 {
            return blend_skills(parts, *condition);
        }
        let mut cache = self.blends.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(s) = cache.get(&key) {
            return Some(s.clone());
        }
        // Computed under the lock: concurrent queries of one new condition refit it once.
        let s = blend_skills(parts, *condition)?;
        if cache.len() >= BLEND_CACHE_MAX {
            cache.clear();
        }
        cache.insert(key, s.clone());
        Some(s)
    }

    /// A served robot's own time exponent (what a theta without one runs with).
    fn own_exponent(&self, robot: &str) -> f64 {
        self.robots.get(robot).map_or(pushoff_proto::DEFAULT_TIME_EXPONENT, |r| r.time_exponent)
    }

    /// The theta of an answer: the grid condition's own, or the blend of its parts' thetas.
    fn blend_theta(
        per: &BTreeMap<String, Theta>,
        parts: &[(&ConditionSkill, f64)],
        on_grid: bool,
        own_e: f64,
    ) -> Theta {
        let mut t = Theta {
            phi_deg: 0.0,
            inv_k: 0.0,
            cost_total: None,
            evaluations: 0,
            source: ThetaSource::Interpolated,
            time_exponent: None,
        };
        let tuned = parts.iter().any(|(s, _)| per.get(&s.condition.name()).is_some_and(|h| h.time_exponent.is_some()));
        let mut e = 0.0;
        for (s, w) in parts {
            if let Some(h) = per.get(&s.condition.name()) {
                t.phi_deg += w * h.phi_deg;
                t.inv_k += w * h.inv_k;
                e += w * h.time_exponent.unwrap_or(own_e);
                t.evaluations += h.evaluations;
                if on_grid {
                    t.cost_total = h.cost_total;
                    t.source = h.source;
                    t.time_exponent = h.time_exponent;
                }
            }
        }
        if tuned && !on_grid {
            t.time_exponent = Some(e);
        }
        t
    }

    /// The answer for `robot` at `condition` (any angles in [0, 90]).
    pub fn answer(&self, robot: &str, condition: &Condition) -> Result<SkillAnswer, AnswerError> {
        let thetas = if robot == HUMAN {
            None
        } else {
            Some(self.thetas.get(robot).ok_or_else(|| AnswerError::UnknownRobot {
                robot: robot.to_owned(),
                known: self.robots().join(", "),
            })?)
        };
        let weights = blend_weights(&self.library, condition);
        if weights.is_empty() {
            return Err(AnswerError::NoConditions { speed: condition.speed.to_string() });
        }
        let parts: Vec<(&ConditionSkill, f64)> = weights.iter().map(|&(i, w)| (&self.library.skills[i], w)).collect();
        let on_grid = parts.len() == 1 && parts[0].0.condition.same_as(condition, 1e-9);
        let skill = self
            .blend_cached(&parts, condition)
            .ok_or_else(|| AnswerError::NoConditions { speed: condition.speed.to_string() })?;
        Ok(SkillAnswer {
            schema_version: ANSWER_SCHEMA_VERSION,
            robot: robot.to_owned(),
            condition: *condition,
            speed_mps: None,
            interpolated: !on_grid,
            extrapolated: false,
            blend: parts.iter().map(|(s, w)| BlendPart { condition: s.condition, weight: *w }).collect(),
            skill,
            theta: thetas.map(|per| Self::blend_theta(per, &parts, on_grid, self.own_exponent(robot))),
            revision: self.revision(robot),
        })
    }

    /// The answer to a skill key's request: [`SkillStore::answer`] for a speed class; for a
    /// speed in m/s, the condition's walking and jogging answers blended by their measured human
    /// approach speeds (`targets.approach_speed_mps`): linear in the speed between them
    /// (`interpolated`, the blend's weights the products of both blends'), the nearer one's alone
    /// beyond them (`extrapolated`). The skill's approach speed is the speed asked for.
    pub fn answer_request(&self, request: &SkillRequest) -> Result<SkillAnswer, AnswerError> {
        let v = match request.speed {
            SpeedQuery::Class(speed) => return self.answer(&request.robot, &request.condition_at(speed)),
            SpeedQuery::Mps(v) => v,
        };
        let walk = self.answer(&request.robot, &request.condition_at(Speed::Walking));
        let jog = self.answer(&request.robot, &request.condition_at(Speed::Jogging));
        let (walk, jog) = match (walk, jog) {
            (Ok(w), Ok(j)) => (w, j),
            // A library of one speed: that speed answers, extrapolated unless it is the speed asked.
            (Ok(only), Err(AnswerError::NoConditions { .. })) | (Err(AnswerError::NoConditions { .. }), Ok(only)) => {
                let at = retarget::human_approach_mps(&only.skill);
                return Ok(Self::at_speed(only, v, (v - at).abs() > 1e-9));
            }
            (Err(e), _) | (_, Err(e)) => return Err(e),
        };
        let (vw, vj) = (retarget::human_approach_mps(&walk.skill), retarget::human_approach_mps(&jog.skill));
        let w = if vj > vw {
            (v - vw) / (vj - vw)
        } else if v < 0.5 * (vw + vj) {
            0.0
        } else {
            1.0
        };
        if w <= 0.0 {
            return Ok(Self::at_speed(walk, v, w < 0.0));
        }
        if w >= 1.0 {
            return Ok(Self::at_speed(jog, v, w > 1.0));
        }
        let label = request.condition_at(if w < 0.5 { Speed::Walking } else { Speed::Jogging });
        let parts = [(&walk.skill, 1.0 - w), (&jog.skill, w)];
        let key = (v.to_bits(), request.entry_deg.to_bits(), request.exit_deg.to_bits());
        let mut skill = self
            .blend_cached_as(key, &parts, &label)
            .ok_or_else(|| AnswerError::NoConditions { speed: request.speed.to_string() })?;
        skill.targets.approach_speed_mps = Some(v);
        let blend = walk
            .blend
            .iter()
            .map(|p| BlendPart { condition: p.condition, weight: (1.0 - w) * p.weight })
            .chain(jog.blend.iter().map(|p| BlendPart { condition: p.condition, weight: w * p.weight }))
            .collect();
        let own_e = self.own_exponent(&request.robot);
        let theta = walk.theta.as_ref().zip(jog.theta.as_ref()).map(|(a, b)| Theta {
            phi_deg: (1.0 - w) * a.phi_deg + w * b.phi_deg,
            inv_k: (1.0 - w) * a.inv_k + w * b.inv_k,
            cost_total: None,
            evaluations: a.evaluations + b.evaluations,
            source: ThetaSource::Interpolated,
            time_exponent: (a.time_exponent.is_some() || b.time_exponent.is_some())
                .then(|| (1.0 - w) * a.time_exponent.unwrap_or(own_e) + w * b.time_exponent.unwrap_or(own_e)),
        });
        Ok(SkillAnswer {
            schema_version: ANSWER_SCHEMA_VERSION,
            robot: request.robot.clone(),
            condition: label,
            speed_mps: Some(v),
            interpolated: true,
            extrapolated: false,
            blend,
            skill,
            theta,
            revision: walk.revision,
        })
    }

    /// One speed's answer given for a speed in m/s.
    fn at_speed(mut answer: SkillAnswer, v: f64, extrapolated: bool) -> SkillAnswer {
        answer.speed_mps = Some(v);
        answer.extrapolated = extrapolated;
        answer.skill.targets.approach_speed_mps = Some(v);
        answer
    }

    /// The pushing trajectory a robot executes for a skill key's request: the answer of
    /// [`SkillStore::answer_request`] retargeted with its theta and sampled by
    /// [`push_trajectory`] (the reflex controller's own targets).
    pub fn trajectory(&self, request: &SkillRequest, params: &TrajectoryParams) -> Result<PushTrajectory, AnswerError> {
        let answer = self.answer_request(request)?;
        let Some(robot) = self.robots.get(&request.robot) else {
            return Err(TrajectoryError::NoTheta { robot: request.robot.clone() }.into());
        };
        match answer.theta.as_ref().and_then(|t| t.time_exponent) {
            Some(e) => Ok(push_trajectory(&RobotSummary { time_exponent: e, ..robot.clone() }, &answer, params)?),
            None => Ok(push_trajectory(robot, &answer, params)?),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pushoff_proto::{Message as _, ScenarioProfile};

    #[test]
    fn a_store_is_built_from_robot_summaries_without_urdf_or_simulator() {
        let text = include_str!("../../proto/tests/golden/skill_library.json");
        let library = SkillLibrary::from_json(text.as_bytes()).unwrap();
        let summary = RobotSummary {
            name: "paperbot".into(),
            mass_kg: 7.0,
            reach_m: 0.35,
            kp_x: 500.0,
            inv_k_max: 0.005,
            profile: ScenarioProfile::Paper,
            approach_mps: [None, None],
            force_model: pushoff_proto::ForceModel::Offset,
            time_exponent: pushoff_proto::DEFAULT_TIME_EXPONENT,
            base_link: None,
            shoulder_in_base_m: None,
        };
        let store = SkillStore::new(library.clone(), std::slice::from_ref(&summary));
        assert_eq!(store.robots(), ["human", "paperbot"]);
        let c = library.skills[0].condition;
        let a = store.answer("paperbot", &c).unwrap();
        let theta = a.theta.unwrap();
        assert_eq!(theta.source, ThetaSource::CopyAndScale);
        assert_eq!(theta.inv_k.to_bits(), retarget::copy_and_scale(&summary, &library.skills[0]).inv_k.to_bits());
        assert!(store.answer("ballbot", &c).unwrap_err().to_string().contains("served: human, paperbot"));
    }
}
