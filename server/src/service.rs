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

/// Most replies one wildcard skill query gets (one per matching robot and grid condition); the
/// rest are left out with an error reply saying how many.
pub const MAX_WILDCARD_REPLIES: usize = 256;

/// The replies to a skill query of `key`: one answer for a concrete key; for a key with
/// wildcards (`pushoff/skill/*/walking/0/45`, `pushoff/skill/ballbot/**`) one per served robot
/// and grid condition whose key it matches, at most [`MAX_WILDCARD_REPLIES`], each with its own
/// key. A key that matches nothing, or is not a skill key, gets one error reply.
pub fn answer_query(store: &SkillStore, prefix: &str, key: &str) -> Vec<(String, Result<SkillAnswer, ErrorAnswer>)> {
    if !keys::is_wildcard(key) {
        return vec![(key.to_owned(), answer_key(store, prefix, key))];
    }
    let Ok(asked) = zenoh::key_expr::KeyExpr::try_from(key) else {
        return vec![(key.to_owned(), Err(ErrorAnswer::new(key, "not a valid key expression")))];
    };
    let mut replies = Vec::new();
    let mut more = 0usize;
    for robot in store.robots() {
        for skill in &store.library().skills {
            let candidate = keys::skill_key(prefix, &robot, &skill.condition);
            let matches = zenoh::key_expr::KeyExpr::try_from(candidate.as_str()).is_ok_and(|k| asked.intersects(&k));
            if !matches {
                continue;
            }
            if replies.len() >= MAX_WILDCARD_REPLIES {
                more += 1;
                continue;
            }
            let answer =
                store.answer(&robot, &skill.condition).map_err(|e| ErrorAnswer::new(&candidate, e.to_string()));
            replies.push((candidate, answer));
        }
    }
    if replies.is_empty() {
        let why = format!(
            "matches no skill of the grid (served robots: {}; wildcards match grid conditions only)",
            store.robots().join(", ")
        );
        replies.push((key.to_owned(), Err(ErrorAnswer::new(key, why))));
    } else if more > 0 {
        let why =
            format!("{more} more matching skills were left out (at most {MAX_WILDCARD_REPLIES} replies per query)");
        replies.push((key.to_owned(), Err(ErrorAnswer::new(key, why))));
    }
    replies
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
            let replies = {
                let guard = st.read().unwrap_or_else(std::sync::PoisonError::into_inner);
                answer_query(&guard, &pre, &key)
            };
            for (reply_key, result) in replies {
                let sent = match result {
                    Ok(answer) => {
                        sts.answered.fetch_add(1, Ordering::Relaxed);
                        query.reply(reply_key, answer.to_json()).encoding(Encoding::APPLICATION_JSON).wait()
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
