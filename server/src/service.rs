//! The skill query service over Zenoh (`DESIGN.md` section 8): a queryable on
//! `{prefix}/skill/**` answering [`SkillAnswer`]s and one on `{prefix}/trajectory/**` answering
//! [`PushTrajectory`]s as JSON (the server opens them on a router session, see
//! [`pushoff_proto::net`]).
//!
//! A query whose key does not follow the protocol, names an unknown robot or carries angles
//! that are not numbers in [0, 90] gets an error reply (an [`ErrorAnswer`] as JSON) naming what
//! was wrong; the queryable keeps serving. Every reply carries Zenoh's `application/json`
//! encoding, so Python, C and C++ Zenoh clients read it without Rust. The reply to a key without
//! wildcards is kept ([`ReplyCache`]) and sent again to the same query until its robot's answers
//! change.

use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError, RwLock};

use pushoff_proto::keys::ConditionKey;
use pushoff_proto::net::{NetError, zenoh_message};
use pushoff_proto::{
    BestTheta, CAMPAIGN_STATUS_SCHEMA_VERSION, CampaignStatus, Condition, ErrorAnswer, Message, PushTrajectory,
    RolloutOutcome, SkillAnswer, SpeedQuery, TrajectoryParams, TrialCounters, keys,
};
use zenoh::Wait;
use zenoh::bytes::{Encoding, ZBytes};

use crate::limits::Limiter;
use crate::store::SkillStore;

/// Counters of a running service.
#[derive(Debug, Default)]
pub struct ServiceStats {
    /// Queries answered with a skill.
    pub answered: AtomicU64,
    /// Queries answered with an error.
    pub refused: AtomicU64,
    /// Trajectory queries answered with a trajectory.
    pub trajectories: AtomicU64,
    /// Of the answers (skills and trajectories), those sent as kept ([`ReplyCache`]).
    pub kept: AtomicU64,
}

/// Most bytes of replies a [`ReplyCache`] keeps (all are let go when a new one would exceed it).
pub const REPLY_CACHE_MAX_BYTES: usize = 32 << 20;
/// Most replies a [`ReplyCache`] keeps.
pub const REPLY_CACHE_MAX_REPLIES: usize = 4096;

/// The encoded replies of concrete keys (no wildcard), each kept with its robot's
/// [`SkillStore::stamp`] of when it was made: a query of the same key and selector parameters
/// while the stamp is the same gets the same bytes without the answer being made and encoded
/// again (a Ballbot trajectory takes about half a millisecond to make and encode). Error replies
/// are not kept.
#[derive(Debug, Default)]
pub struct ReplyCache {
    kept: Mutex<KeptReplies>,
}

#[derive(Debug, Default)]
struct KeptReplies {
    /// By key, then selector parameters.
    replies: HashMap<String, HashMap<String, KeptReply>>,
    count: usize,
    bytes: usize,
}

#[derive(Debug)]
struct KeptReply {
    stamp: u64,
    payload: ZBytes,
}

impl ReplyCache {
    /// The kept reply to `key` with `parameters`, if it was made at `stamp`.
    fn get(&self, key: &str, parameters: &str, stamp: u64) -> Option<ZBytes> {
        let kept = self.kept.lock().unwrap_or_else(PoisonError::into_inner);
        let r = kept.replies.get(key)?.get(parameters)?;
        (r.stamp == stamp).then(|| r.payload.clone())
    }

    /// Keeps `payload` as the reply to `key` with `parameters` made at `stamp`.
    fn keep(&self, key: &str, parameters: &str, stamp: u64, payload: ZBytes) {
        let mut kept = self.kept.lock().unwrap_or_else(PoisonError::into_inner);
        let len = payload.len();
        if len > REPLY_CACHE_MAX_BYTES {
            return;
        }
        if kept.bytes + len > REPLY_CACHE_MAX_BYTES || kept.count >= REPLY_CACHE_MAX_REPLIES {
            *kept = KeptReplies::default();
        }
        let old =
            kept.replies.entry(key.to_owned()).or_default().insert(parameters.to_owned(), KeptReply { stamp, payload });
        match old {
            Some(o) => kept.bytes -= o.payload.len(),
            None => kept.count += 1,
        }
        kept.bytes += len;
    }

    /// How many replies are kept.
    pub fn len(&self) -> usize {
        self.kept.lock().unwrap_or_else(PoisonError::into_inner).count
    }

    /// Whether none is.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Answers `server busy` to `query` when `limit` has no token for it now (counted by the
/// limiter); whether the query may be answered.
pub fn admitted(query: &zenoh::query::Query, limit: &Limiter) -> bool {
    if limit.allow() {
        return true;
    }
    let key = query.key_expr().as_str();
    let e = ErrorAnswer::new(key, limit.busy("queries"));
    if let Err(err) = query.reply_err(e.to_json()).encoding(Encoding::APPLICATION_JSON).wait() {
        tracing::warn!(key = %pushoff_proto::quote_key(key), "could not reply: {}", zenoh_message(&err));
    }
    false
}

/// The running skill and trajectory queryables. Dropping it undeclares them.
#[derive(Debug)]
pub struct SkillService {
    _queryable: zenoh::query::Queryable<()>,
    _trajectories: zenoh::query::Queryable<()>,
    /// The store it answers from (shared: campaigns update it while it serves).
    pub store: Arc<RwLock<SkillStore>>,
    /// Counters.
    pub stats: Arc<ServiceStats>,
    /// The rate its queries are answered at (shared with a run's other queryables).
    pub queries: Arc<Limiter>,
    /// The replies it keeps.
    pub cache: Arc<ReplyCache>,
}

/// The reply to one skill key: the answer, or an error reply naming what was wrong.
pub fn answer_key(store: &SkillStore, prefix: &str, key: &str) -> Result<SkillAnswer, ErrorAnswer> {
    let request = keys::parse_skill_key(prefix, key).map_err(|e| ErrorAnswer::new(key, e.to_string()))?;
    store.answer_request(&request).map_err(|e| ErrorAnswer::new(key, e.to_string()))
}

/// The reply to one trajectory key with its selector parameters (`rate_hz=500;frame=body`):
/// the trajectory, or an error reply naming what was wrong.
pub fn trajectory_of_key(
    store: &SkillStore,
    prefix: &str,
    key: &str,
    parameters: &str,
) -> Result<PushTrajectory, ErrorAnswer> {
    let err = |e: &dyn std::fmt::Display| ErrorAnswer::new(key, e.to_string());
    let request = keys::parse_trajectory_key(prefix, key).map_err(|e| err(&e))?;
    let params = TrajectoryParams::parse(parameters).map_err(|e| err(&e))?;
    store.trajectory(&request, &params).map_err(|e| err(&e))
}

/// Most replies one wildcard skill query gets (one per matching robot and grid condition); the
/// rest are left out with an error reply saying how many.
pub const MAX_WILDCARD_REPLIES: usize = 256;

/// The replies to a query of `key` of one kind: one answer for a concrete key; for a key with
/// wildcards one per served robot (of `robots`) and grid condition whose key it matches, at most
/// [`MAX_WILDCARD_REPLIES`], each with its own key. A key that matches nothing gets one error
/// reply.
fn replies_of<T>(
    store: &SkillStore,
    prefix: &str,
    key: &str,
    kind: ConditionKey,
    robots: &[String],
    one: impl Fn(&str) -> Result<T, ErrorAnswer>,
) -> Vec<(String, Result<T, ErrorAnswer>)> {
    if !keys::is_wildcard(key) {
        return vec![(key.to_owned(), one(key))];
    }
    let Ok(asked) = zenoh::key_expr::KeyExpr::try_from(key) else {
        return vec![(key.to_owned(), Err(ErrorAnswer::new(key, "not a valid key expression")))];
    };
    let mut replies = Vec::new();
    let mut more = 0usize;
    for robot in robots {
        for skill in &store.library().skills {
            let c = skill.condition;
            let candidate = kind.key(prefix, robot, SpeedQuery::Class(c.speed), c.entry_deg, c.exit_deg);
            let matches = zenoh::key_expr::KeyExpr::try_from(candidate.as_str()).is_ok_and(|k| asked.intersects(&k));
            if !matches {
                continue;
            }
            if replies.len() >= MAX_WILDCARD_REPLIES {
                more += 1;
                continue;
            }
            let answer = one(&candidate);
            replies.push((candidate, answer));
        }
    }
    if replies.is_empty() {
        let why = format!(
            "matches no {} of the grid (served robots: {}; wildcards match grid conditions only)",
            kind.chunk(),
            robots.join(", ")
        );
        replies.push((key.to_owned(), Err(ErrorAnswer::new(key, why))));
    } else if more > 0 {
        let why = format!(
            "{more} more matching {}s were left out (at most {MAX_WILDCARD_REPLIES} replies per query)",
            kind.chunk()
        );
        replies.push((key.to_owned(), Err(ErrorAnswer::new(key, why))));
    }
    replies
}

/// The replies to a skill query of `key`: one answer for a concrete key; for a key with
/// wildcards (`pushoff/skill/*/walking/0/45`, `pushoff/skill/ballbot/**`) one per served robot
/// and grid condition whose key it matches, at most [`MAX_WILDCARD_REPLIES`], each with its own
/// key. A key that matches nothing, or is not a skill key, gets one error reply.
pub fn answer_query(store: &SkillStore, prefix: &str, key: &str) -> Vec<(String, Result<SkillAnswer, ErrorAnswer>)> {
    replies_of(store, prefix, key, ConditionKey::Skill, &store.robots(), |k| answer_key(store, prefix, k))
}

/// The replies to a trajectory query of `key` with selector `parameters`, as
/// [`answer_query`] for skills (wildcards match the served robots, not `human`).
pub fn trajectory_query(
    store: &SkillStore,
    prefix: &str,
    key: &str,
    parameters: &str,
) -> Vec<(String, Result<PushTrajectory, ErrorAnswer>)> {
    let robots: Vec<String> = store.robots().into_iter().filter(|r| r != keys::HUMAN).collect();
    replies_of(store, prefix, key, ConditionKey::Trajectory, &robots, |k| {
        trajectory_of_key(store, prefix, k, parameters)
    })
}

/// Answers `query` of one kind: a concrete key's reply from `cache` when it was made at its
/// robot's stamp now, else `make`'s replies (under one read of the store, with the stamp),
/// sent and counted, a concrete key's answer kept in `cache`.
fn answer<M: Message>(
    query: &zenoh::query::Query,
    store: &RwLock<SkillStore>,
    prefix: &str,
    kind: ConditionKey,
    cache: &ReplyCache,
    stats: &ServiceStats,
    make: impl FnOnce(&SkillStore, &str, &str) -> Vec<(String, Result<M, ErrorAnswer>)>,
) {
    let key = query.key_expr().as_str();
    let parameters = query.parameters().as_str();
    let ok = match kind {
        ConditionKey::Skill => &stats.answered,
        ConditionKey::Trajectory => &stats.trajectories,
    };
    let robot = if keys::is_wildcard(key) { None } else { kind.parse(prefix, key).ok().map(|r| r.robot) };
    let (replies, stamp) = {
        // A poisoned lock still holds a consistent store (writers replace whole thetas).
        let guard = store.read().unwrap_or_else(PoisonError::into_inner);
        let stamp = robot.and_then(|r| guard.stamp(&r));
        if let Some(payload) = stamp.and_then(|s| cache.get(key, parameters, s)) {
            drop(guard);
            ok.fetch_add(1, Ordering::Relaxed);
            stats.kept.fetch_add(1, Ordering::Relaxed);
            if let Err(e) = query.reply(key, payload).encoding(Encoding::APPLICATION_JSON).wait() {
                tracing::warn!(key = %pushoff_proto::quote_key(key), "could not reply: {}", zenoh_message(&e));
            }
            return;
        }
        (make(&guard, prefix, key), stamp)
    };
    // A stamp only for a concrete key, whose one reply is to that key.
    for (reply_key, result) in replies {
        let sent = match result {
            Ok(answer) => {
                ok.fetch_add(1, Ordering::Relaxed);
                let payload = ZBytes::from(answer.to_json());
                if let Some(stamp) = stamp {
                    cache.keep(key, parameters, stamp, payload.clone());
                }
                query.reply(reply_key, payload).encoding(Encoding::APPLICATION_JSON).wait()
            }
            Err(err) => {
                stats.refused.fetch_add(1, Ordering::Relaxed);
                tracing::info!(key = %pushoff_proto::quote_key(key), error = %err.error, "refused a query");
                query.reply_err(err.to_json()).encoding(Encoding::APPLICATION_JSON).wait()
            }
        };
        if let Err(e) = sent {
            tracing::warn!(key = %pushoff_proto::quote_key(key), "could not reply: {}", zenoh_message(&e));
        }
    }
}

/// Declares the skill queryable on `{prefix}/skill/**` and the trajectory queryable on
/// `{prefix}/trajectory/**` of `session`.
pub fn serve_skills(
    session: &zenoh::Session,
    store: Arc<RwLock<SkillStore>>,
    prefix: &str,
    queries: Arc<Limiter>,
) -> Result<SkillService, NetError> {
    let stats = Arc::new(ServiceStats::default());
    let cache = Arc::new(ReplyCache::default());
    let (st, sts, pre, limit, kept) = (store.clone(), stats.clone(), prefix.to_owned(), queries.clone(), cache.clone());
    let key_expr = keys::skill_key_expr(prefix);
    let queryable = session
        .declare_queryable(&key_expr)
        .callback(move |query| {
            if !admitted(&query, &limit) {
                return;
            }
            answer(&query, &st, &pre, ConditionKey::Skill, &kept, &sts, answer_query);
        })
        .wait()
        .map_err(|e| NetError::Declare { what: "skill queryable", key: key_expr, message: zenoh_message(&e) })?;
    let (st, sts, pre, limit, kept) = (store.clone(), stats.clone(), prefix.to_owned(), queries.clone(), cache.clone());
    let key_expr = ConditionKey::Trajectory.key_expr(prefix);
    let trajectories = session
        .declare_queryable(&key_expr)
        .callback(move |query| {
            if !admitted(&query, &limit) {
                return;
            }
            let parameters = query.parameters().as_str().to_owned();
            answer(&query, &st, &pre, ConditionKey::Trajectory, &kept, &sts, |store, prefix, key| {
                trajectory_query(store, prefix, key, &parameters)
            });
        })
        .wait()
        .map_err(|e| NetError::Declare { what: "trajectory queryable", key: key_expr, message: zenoh_message(&e) })?;
    Ok(SkillService { _queryable: queryable, _trajectories: trajectories, store, stats, queries, cache })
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
            time_exponent: b.time_exponent,
        }),
        done,
        trials,
    }
}

/// Serves an improvement: the store takes `best` as the robot's optimised theta for its
/// condition (ranked by the campaign's objective, of `weights`), and when that changed the
/// answer, publishes it on the condition's skill key.
pub fn serve_improvement(
    session: &zenoh::Session,
    store: &RwLock<SkillStore>,
    prefix: &str,
    (best, evaluations): (&RolloutOutcome, u64),
    weights: &[f64; 3],
) {
    let theta = crate::store::optimised_theta(best, evaluations);
    let answer = {
        let mut guard = store.write().unwrap_or_else(std::sync::PoisonError::into_inner);
        if guard.set_theta_ranked(&best.robot, &best.condition, theta, Some(best.objective(weights))) {
            guard.answer(&best.robot, &best.condition).ok()
        } else {
            None
        }
    };
    if let Some(answer) = answer {
        publish_json(session, &keys::skill_key(prefix, &best.robot, &best.condition), &answer);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kept_replies_are_the_stamps_and_stay_within_their_bounds() {
        let cache = ReplyCache::default();
        let bytes = |n: usize| ZBytes::from(vec![b'x'; n]);
        cache.keep("p/skill/a/walking/0/45", "", 7, bytes(10));
        assert_eq!(cache.get("p/skill/a/walking/0/45", "", 7).map(|b| b.len()), Some(10));
        assert!(cache.get("p/skill/a/walking/0/45", "", 8).is_none(), "another stamp is another state");
        assert!(cache.get("p/skill/a/walking/0/45", "rate_hz=100", 7).is_none());
        // The same key again replaces its reply.
        cache.keep("p/skill/a/walking/0/45", "", 8, bytes(20));
        assert_eq!((cache.len(), cache.kept.lock().unwrap_or_else(PoisonError::into_inner).bytes), (1, 20));
        // A reply over the bound is not kept; one that would pass it lets all go first.
        cache.keep("big", "", 1, bytes(REPLY_CACHE_MAX_BYTES + 1));
        assert_eq!(cache.len(), 1);
        cache.keep("half", "", 1, bytes(REPLY_CACHE_MAX_BYTES - 10));
        assert_eq!(cache.len(), 1, "the 20 bytes and the new ones would pass the bound: only the new kept");
        assert!(cache.get("half", "", 1).is_some());
        // At most REPLY_CACHE_MAX_REPLIES replies.
        let cache = ReplyCache::default();
        for k in 0..REPLY_CACHE_MAX_REPLIES {
            cache.keep(&format!("k{k}"), "", 1, bytes(1));
        }
        assert_eq!(cache.len(), REPLY_CACHE_MAX_REPLIES);
        cache.keep("one more", "", 1, bytes(1));
        assert_eq!(cache.len(), 1);
    }
}
