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
