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

use pushoff_proto::net::NetError;
use pushoff_proto::{ANSWER_SCHEMA_VERSION, ErrorAnswer, SkillAnswer, keys};
use zenoh::Wait;
use zenoh::bytes::Encoding;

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

/// The reply to one skill key: the answer's JSON, or an error's JSON.
pub fn answer_key(store: &SkillStore, prefix: &str, key: &str) -> Result<SkillAnswer, ErrorAnswer> {
    let refuse = |error: String| ErrorAnswer { schema_version: ANSWER_SCHEMA_VERSION, key: key.to_owned(), error };
    let request = keys::parse_skill_key(prefix, key).map_err(|e| refuse(e.to_string()))?;
    store.answer(&request.robot, &request.condition).map_err(|e| refuse(e.to_string()))
}

/// Declares the skill queryable on `{prefix}/skill/**` of `session`.
pub fn serve_skills(
    session: &zenoh::Session,
    store: Arc<RwLock<SkillStore>>,
    prefix: &str,
) -> Result<SkillService, NetError> {
    let stats = Arc::new(ServiceStats::default());
    let (st, sts, pre) = (store.clone(), stats.clone(), prefix.to_owned());
    let queryable = session
        .declare_queryable(keys::skill_key_expr(prefix))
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
                    let bytes = serde_json::to_vec(&answer).unwrap_or_default();
                    query.reply(query.key_expr().clone(), bytes).encoding(Encoding::APPLICATION_JSON).wait()
                }
                Err(err) => {
                    sts.refused.fetch_add(1, Ordering::Relaxed);
                    tracing::info!(key, error = %err.error, "refused a skill query");
                    let bytes = serde_json::to_vec(&err).unwrap_or_default();
                    query.reply_err(bytes).encoding(Encoding::APPLICATION_JSON).wait()
                }
            };
            if let Err(e) = sent {
                tracing::warn!(key, "could not reply: {e}");
            }
        })
        .wait()
        .map_err(|e| NetError(e.to_string()))?;
    Ok(SkillService { _queryable: queryable, store, stats })
}

/// Publishes `value` as JSON on `key` (a failure is logged: a publication is best effort).
fn publish_json(session: &zenoh::Session, key: &str, value: &impl serde::Serialize) {
    let bytes = serde_json::to_vec(value).unwrap_or_default();
    if let Err(e) = session.put(key, bytes).encoding(Encoding::APPLICATION_JSON).wait() {
        tracing::warn!(key, "could not publish: {e}");
    }
}

/// Status of one campaign, published on `{prefix}/campaign/{robot}/{condition}`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct CampaignStatus {
    /// [`ANSWER_SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Robot.
    pub robot: String,
    /// Condition name.
    pub condition: String,
    /// Rollouts so far.
    pub evaluations: u64,
    /// Best total cost so far.
    pub best_cost: f64,
    /// Best theta so far.
    pub phi_deg: f64,
    /// Best theta so far.
    pub inv_k: f64,
    /// True once the campaign has stopped.
    pub done: bool,
}

/// Online refinement while serving: one campaign per (robot, condition of the library, or only
/// those named in `only`), run one after another on this machine's cores (`LocalEvaluator`). Every improvement goes into
/// the store (so queries get it at once), is published as the new [`SkillAnswer`] on the
/// condition's skill key, and a [`CampaignStatus`] is published on
/// `{prefix}/campaign/{robot}/{condition}`. Returns when all campaigns have stopped.
pub fn refine(
    session: &zenoh::Session,
    store: &Arc<RwLock<SkillStore>>,
    prefix: &str,
    robots: &[pushoff_sim::Robot],
    stopping: &crate::Stopping,
    seed: u64,
    only: Option<&[String]>,
) {
    let library = {
        let guard = store.read().unwrap_or_else(std::sync::PoisonError::into_inner);
        guard.library().clone()
    };
    for robot in robots {
        let name = &robot.config.name;
        for (k, skill) in library.skills.iter().enumerate() {
            let condition = skill.condition;
            if only.is_some_and(|o| !o.contains(&condition.name())) {
                continue;
            }
            let status_key = format!("{prefix}/campaign/{name}/{condition}");
            let publish_status = |best: &pushoff_proto::RolloutOutcome, evaluations: u64, done: bool| {
                let status = CampaignStatus {
                    schema_version: ANSWER_SCHEMA_VERSION,
                    robot: name.clone(),
                    condition: condition.name(),
                    evaluations,
                    best_cost: best.cost_total,
                    phi_deg: best.phi_deg,
                    inv_k: best.inv_k,
                    done,
                };
                publish_json(session, &status_key, &status);
            };
            let mut on_improvement = |best: &pushoff_proto::RolloutOutcome, evaluations: u64| {
                let theta = pushoff_proto::Theta {
                    phi_deg: best.phi_deg,
                    inv_k: best.inv_k,
                    cost_total: Some(best.cost_total),
                    evaluations,
                    source: "optimised".into(),
                };
                let answer = {
                    let mut guard = store.write().unwrap_or_else(std::sync::PoisonError::into_inner);
                    if !guard.set_theta(name, &condition, theta) { None } else { guard.answer(name, &condition).ok() }
                };
                if let Some(answer) = answer {
                    publish_json(session, &keys::skill_key(prefix, name, &condition), &answer);
                }
                publish_status(best, evaluations, false);
            };
            let result = crate::campaign::run_campaign_with(
                robot,
                skill,
                &crate::LocalEvaluator,
                seed.wrapping_add(k as u64),
                stopping,
                &mut on_improvement,
            );
            publish_status(&result.best, result.evaluations, true);
        }
    }
}
