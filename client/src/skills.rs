//! Skill queries over Zenoh: [`SkillClient`].

use std::time::Duration;

use pushoff_proto::keys::ConditionKey;
use pushoff_proto::net::{CommonArgs, NetError, query};
use pushoff_proto::{
    Condition, ErrorAnswer, Message, ProtoError, PushTrajectory, SkillAnswer, SpeedQuery, TrajectoryParams,
};

/// Why a skill query failed.
#[derive(Debug, thiserror::Error)]
pub enum ClientError {
    /// The session could not be opened or the query not sent.
    #[error(transparent)]
    Net(#[from] NetError),
    /// The server answered with an error.
    #[error("{key}: the server refused: {error}")]
    Refused {
        /// The key asked.
        key: String,
        /// The server's reason.
        error: String,
    },
    /// Nothing answered in time (no server, or not reachable).
    #[error("{key}: no answer within {timeout_ms} ms (is a pushoff-server running and reachable?)")]
    NoAnswer {
        /// The key asked.
        key: String,
        /// The timeout, ms.
        timeout_ms: u128,
    },
    /// A request that is not valid, or an answer that is not a skill answer this build reads.
    #[error("{key}: {cause}")]
    BadAnswer {
        /// The key asked.
        key: String,
        /// What is wrong with it.
        cause: ProtoError,
    },
}

/// Asks a pushoff server for skills.
#[derive(Debug, Clone)]
pub struct SkillClient {
    session: zenoh::Session,
    prefix: String,
    timeout: Duration,
}

impl SkillClient {
    /// A client on its own Zenoh session (client mode, connecting to the server at
    /// `tcp/127.0.0.1:7447` unless `args` say otherwise).
    pub fn connect(args: &CommonArgs, timeout: Duration) -> Result<SkillClient, ClientError> {
        let args = args.clone().with_defaults("client");
        Ok(SkillClient { session: args.open()?, prefix: args.prefix, timeout })
    }

    /// A client on an existing session.
    pub fn with_session(session: zenoh::Session, prefix: &str, timeout: Duration) -> SkillClient {
        SkillClient { session, prefix: prefix.to_owned(), timeout }
    }

    /// The skill of `robot` (or `human`) at `condition`.
    pub fn skill(&self, robot: &str, condition: &Condition) -> Result<SkillAnswer, ClientError> {
        self.skill_at(robot, SpeedQuery::Class(condition.speed), condition.entry_deg, condition.exit_deg)
    }

    /// The key of `kind` for `robot` at `speed` (a class or m/s) and the two angles, checked.
    fn key_of(
        &self,
        kind: ConditionKey,
        robot: &str,
        speed: SpeedQuery,
        entry_deg: f64,
        exit_deg: f64,
    ) -> Result<String, ClientError> {
        let key = kind.key(&self.prefix, robot, speed, entry_deg, exit_deg);
        kind.parse(&self.prefix, &key).map_err(|cause| ClientError::BadAnswer { key: key.clone(), cause })?;
        Ok(key)
    }

    /// The skill of `robot` (or `human`) at `speed` (a class, or an approach speed in m/s that
    /// the server answers by blending the walking and jogging skills) and the two angles.
    pub fn skill_at(
        &self,
        robot: &str,
        speed: SpeedQuery,
        entry_deg: f64,
        exit_deg: f64,
    ) -> Result<SkillAnswer, ClientError> {
        let key = self.key_of(ConditionKey::Skill, robot, speed, entry_deg, exit_deg)?;
        self.get(&key)
    }

    /// The pushing trajectory `robot` executes at `speed` and the two angles, sampled at
    /// `params.rate_hz` in `params.frame`.
    pub fn trajectory(
        &self,
        robot: &str,
        speed: SpeedQuery,
        entry_deg: f64,
        exit_deg: f64,
        params: &TrajectoryParams,
    ) -> Result<PushTrajectory, ClientError> {
        let key = self.key_of(ConditionKey::Trajectory, robot, speed, entry_deg, exit_deg)?;
        let selector = format!("{key}?{}", params.to_selector());
        let replies = query(&self.session, &selector, self.timeout)?;
        let Ok(reply) = replies.recv() else {
            return Err(ClientError::NoAnswer { key, timeout_ms: self.timeout.as_millis() });
        };
        Self::read(&key, &reply)
    }

    /// Asks a key expression (wildcards allowed, e.g. `pushoff/skill/*/walking/0/45`) and reads
    /// every reply: one per matching skill, or the server's refusals.
    pub fn get_all(&self, key: &str) -> Result<Vec<Result<SkillAnswer, ClientError>>, ClientError> {
        let replies = query(&self.session, key, self.timeout)?;
        let mut out = Vec::new();
        while let Ok(reply) = replies.recv() {
            out.push(Self::read(key, &reply));
        }
        if out.is_empty() {
            return Err(ClientError::NoAnswer { key: key.to_owned(), timeout_ms: self.timeout.as_millis() });
        }
        Ok(out)
    }

    fn read<M: Message>(key: &str, reply: &zenoh::query::Reply) -> Result<M, ClientError> {
        match reply.result() {
            Ok(sample) => M::from_json(&sample.payload().to_bytes())
                .map_err(|cause| ClientError::BadAnswer { key: key.to_owned(), cause }),
            Err(err) => {
                let bytes = err.payload().to_bytes();
                let error = ErrorAnswer::from_json(&bytes)
                    .map_or_else(|_| String::from_utf8_lossy(&bytes).into_owned(), |e| e.error);
                Err(ClientError::Refused { key: key.to_owned(), error })
            }
        }
    }

    /// Asks one key and reads the first answer.
    pub fn get(&self, key: &str) -> Result<SkillAnswer, ClientError> {
        let replies = query(&self.session, key, self.timeout)?;
        let Ok(reply) = replies.recv() else {
            return Err(ClientError::NoAnswer { key: key.to_owned(), timeout_ms: self.timeout.as_millis() });
        };
        Self::read(key, &reply)
    }
}
