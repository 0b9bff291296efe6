//! The skill query service over Zenoh (`DESIGN.md` section 8): a queryable on
//! `{prefix}/skill/**` answering [`SkillAnswer`]s as JSON (the server opens it on a router
//! session, see [`pushoff_proto::net`]).
//!
//! A query whose key does not follow the protocol, names an unknown robot or carries angles
//! that are not numbers in [0, 90] gets an error reply (an [`ErrorAnswer`] as JSON) naming what
//! was wrong; the queryable keeps serving. Every reply carries Zenoh's `application/json`
//! encoding, so Python, C and C++ Zenoh clients read it without Rust.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, RwLock};

use pushoff_proto::net::{NetError, zenoh_message};
use pushoff_proto::{
    BestTheta, CAMPAIGN_STATUS_SCHEMA_VERSION, CampaignStatus, Condition, ErrorAnswer, Message, RolloutOutcome,
    SkillAnswer, Theta, ThetaSource, TrialCounters, keys,
};
use zenoh::Wait;
use zenoh::bytes::Encoding;

use crate::campaign::{CampaignError, Evaluator, Stopping, run_campaign};
use crate::store::SkillStore;

/// Counters of a running service.
#[derive(Debug, Default)]
pub struct ServiceStats {
    /// Queries answered with a skill.
    pub answered: AtomicU64,
    /// Queries answered with an error.
    pub refused: AtomicU64,
}

/// The running skill queryable. Dropping it undeclares it.
#[derive(Debug)]
pub struct SkillService {
    _queryable: zenoh::query::Queryable<()>,
    /// The store it answers from (shared: campaigns update it while it serves).
    pub store: Arc<RwLock<SkillStore>>,
    /// Counters.
    pub stats: Arc<ServiceStats>,
}

/// The reply to one skill key: the answer, or an error reply naming what was wrong.
pub fn answer_key(store: &SkillStore, prefix: &str, key: &str) -> Result<SkillAnswer, ErrorAnswer> {
    let request = keys::parse_skill_key(prefix, key).map_err(|e| ErrorAnswer::new(key, e.to_string()))?;
    store.answer(&request.robot, &request.condition).map_err(|e| ErrorAnswer::new(key, e.to_string()))
}

/// Declares the skill queryable on `{prefix}/skill/**` of `session`.
pub fn serve_skills(
    session: &zenoh::Session,
    store: Arc<RwLock<SkillStore>>,
    prefix: &str,
) -> Result<SkillService, NetError> {
    let stats = Arc::new(ServiceStats::default());
    let (st, sts, pre) = (store.clone(), stats.clone(), prefix.to_owned());
    let key_expr = keys::skill_key_expr(prefix);
    let queryable = session
        .declare_queryable(&key_expr)
        .callback(move |query| {
            let key = query.key_expr().as_str().to_owned();
            // A poisoned lock still holds a consistent store (writers replace whole thetas).
            let result = {
                let guard = st.read().unwrap_or_else(std::sync::PoisonError::into_inner);
                answer_key(&guard, &pre, &key)
            };
            let sent = match result {
                Ok(answer) => {
                    sts.answered.fetch_add(1, Ordering::Relaxed);
                    query.reply(query.key_expr().clone(), answer.to_json()).encoding(Encoding::APPLICATION_JSON).wait()
                }
                Err(err) => {
                    sts.refused.fetch_add(1, Ordering::Relaxed);
                    tracing::info!(key = %pushoff_proto::quote_key(&key), error = %err.error, "refused a skill query");
                    query.reply_err(err.to_json()).encoding(Encoding::APPLICATION_JSON).wait()
                }
            };
            if let Err(e) = sent {
                tracing::warn!(key = %pushoff_proto::quote_key(&key), "could not reply: {}", zenoh_message(&e));
            }
        })
        .wait()
        .map_err(|e| NetError::Declare { what: "skill queryable", key: key_expr, message: zenoh_message(&e) })?;
    Ok(SkillService { _queryable: queryable, store, stats })
}

/// Publishes `value` as JSON on `key` (a failure is logged: a publication is best effort).
pub fn publish_json<M: Message>(session: &zenoh::Session, key: &str, value: &M) {
    if let Err(e) = session.put(key, value.to_json()).encoding(Encoding::APPLICATION_JSON).wait() {
        tracing::warn!(key, "could not publish: {}", zenoh_message(&e));
    }
}

/// The status of a campaign from its best outcome so far.
pub fn campaign_status(
    robot: &str,
    condition: &Condition,
    progress: (u64, u64, u64),
    best: Option<&RolloutOutcome>,
    done: bool,
    trials: TrialCounters,
) -> CampaignStatus {
    let (generation, evaluations, max_evaluations) = progress;
    CampaignStatus {
        schema_version: CAMPAIGN_STATUS_SCHEMA_VERSION,
        robot: robot.to_owned(),
        condition: *condition,
        generation,
        evaluations,
        max_evaluations,
        best: best.map(|b| BestTheta {
            phi_deg: b.phi_deg,
            inv_k: b.inv_k,
            cost_total: b.cost_total,
            pos_error_m: b.pos_error_m,
        }),
        done,
        trials,
    }
}

/// Serves an improvement: the store takes `best` as the robot's optimised theta for its
/// condition, and when that changed the answer, publishes it on the condition's skill key.
pub fn serve_improvement(
    session: &zenoh::Session,
    store: &RwLock<SkillStore>,
    prefix: &str,
    best: &RolloutOutcome,
    evaluations: u64,
) {
    let theta = Theta {
        phi_deg: best.phi_deg,
        inv_k: best.inv_k,
        cost_total: Some(best.cost_total),
        evaluations,
        source: ThetaSource::Optimised,
    };
    let answer = {
        let mut guard = store.write().unwrap_or_else(std::sync::PoisonError::into_inner);
        if guard.set_theta(&best.robot, &best.condition, theta) {
            guard.answer(&best.robot, &best.condition).ok()
        } else {
            None
        }
    };
    if let Some(answer) = answer {
        publish_json(session, &keys::skill_key(prefix, &best.robot, &best.condition), &answer);
    }
}

/// What [`refine`] refines.
#[derive(Debug, Clone, PartialEq)]
pub struct RefinePlan {
    /// Robots (served ones; others are skipped).
    pub robots: Vec<String>,
    /// Conditions (empty: every condition of the library).
    pub conditions: Vec<Condition>,
    /// Stopping rules of each campaign.
    pub stopping: Stopping,
    /// Seed (campaign k of a robot, in library order, gets seed + k).
    pub seed: u64,
}

/// Online refinement while serving, on `evaluator`: one campaign per (robot, condition) of
/// `plan`, one after another. Every improvement goes into the store (so queries get it at once)
/// and is published as the new [`SkillAnswer`] on the condition's skill key; a
/// [`CampaignStatus`] is published on `{prefix}/campaign/{robot}/{condition}` with each
/// improvement and at the end. Returns when all campaigns have stopped.
pub fn refine(
    session: &zenoh::Session,
    store: &Arc<RwLock<SkillStore>>,
    prefix: &str,
    evaluator: &dyn Evaluator,
    plan: &RefinePlan,
) -> Result<(), CampaignError> {
    let (stopping, seed) = (&plan.stopping, plan.seed);
    let (library, robots) = {
        let guard = store.read().unwrap_or_else(std::sync::PoisonError::into_inner);
        let robots: Vec<_> = plan.robots.iter().filter_map(|r| guard.robot(r).cloned()).collect();
        (guard.library().clone(), robots)
    };
    for robot in &robots {
        for (k, skill) in library.skills.iter().enumerate() {
            let condition = skill.condition;
            if !plan.conditions.is_empty() && !plan.conditions.iter().any(|c| c.same_as(&condition, 1e-9)) {
                continue;
            }
            let status_key = keys::campaign_key(prefix, &robot.name, &condition);
            let max = stopping.max_evaluations;
            let mut on_improvement = |best: &RolloutOutcome, evaluations: u64| {
                serve_improvement(session, store, prefix, best, evaluations);
                let status = campaign_status(
                    &robot.name,
                    &condition,
                    (0, evaluations, max),
                    Some(best),
                    false,
                    TrialCounters::default(),
                );
                publish_json(session, &status_key, &status);
            };
            let seed = seed.wrapping_add(k as u64);
            let result = run_campaign(robot, skill, evaluator, seed, stopping, &mut on_improvement)?;
            let status = campaign_status(
                &robot.name,
                &condition,
                (result.best_cost_per_generation.len() as u64, result.evaluations, max),
                Some(&result.best),
                true,
                TrialCounters::default(),
            );
            publish_json(session, &status_key, &status);
        }
    }
    Ok(())
}
