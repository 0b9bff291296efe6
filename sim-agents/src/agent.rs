//! A sim agent over Zenoh (`DESIGN.md` section 8): a client session to the server, a liveliness
//! token `{prefix}/agent/{id}`, and one lease loop per worker thread: ask `{prefix}/lease/*` for a
//! trial, run it ([`crate::rollout`]), put the outcome on `{prefix}/outcome/...`, ask again.
//!
//! An agent needs only its binary and the server's endpoint: the skill of a trial comes from the
//! server's `human` skill answer of the trial's condition (checked against the trial's skill
//! revision, cached), and a robot the agent does not ship, or ships in another version, from
//! `{prefix}/robot/{name}` (checked by hash, cached). When the server is down the agent waits
//! and asks again; Zenoh reconnects by itself and declares the token again. When told to stop
//! (Ctrl-C), each worker finishes the trial in hand, puts its outcome and stops; the token goes
//! away, so the server re-issues anything else the agent held.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

use pushoff_proto::net::{CommonArgs, NetError, zenoh_message};
use pushoff_proto::{
    ConditionSkill, ErrorAnswer, LeaseReply, LeaseRequest, Message, ProtoError, RobotFiles, SkillAnswer, Trial,
    TrialOutcome, keys,
};
use zenoh::Wait;
use zenoh::bytes::Encoding;

use crate::robot::Robot;

/// How long an agent waits for an answer of the server, each time it asks.
pub const QUERY_TIMEOUT: Duration = Duration::from_secs(3);

/// Why an agent cannot start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AgentError {
    /// The Zenoh session or a declaration failed.
    #[error(transparent)]
    Net(#[from] NetError),
    /// A bad option (agent id, robot name).
    #[error(transparent)]
    Bad(#[from] ProtoError),
}

/// What an agent is.
#[derive(Debug, Clone)]
pub struct AgentOptions {
    /// Connection (client mode to the server's endpoint by default).
    pub net: CommonArgs,
    /// Its id (a key chunk).
    pub id: String,
    /// Robots it runs (empty: any; it fetches the ones it lacks).
    pub robots: Vec<String>,
    /// Worker threads.
    pub workers: usize,
    /// Robots it has without asking (the shipped ones, TOMLs given on the command line).
    pub local: Vec<Robot>,
    /// A live view its rollouts are shown on as they run (`--foxglove`).
    pub live: Option<Arc<crate::live::LiveView>>,
    /// The cases' approaches its trials resume from (agents in one process may share them).
    pub approaches: Arc<crate::Approaches>,
}

/// What an agent did.
#[derive(Debug, Default)]
pub struct AgentStats {
    /// Trials run and their outcomes put.
    pub trials: AtomicU64,
    /// Lease requests that got no answer (server down or unreachable).
    pub unanswered: AtomicU64,
    /// Lease requests the server answered with no work (nothing to run now).
    pub no_work: AtomicU64,
    /// The last of those said every campaign has finished.
    pub finished: std::sync::atomic::AtomicBool,
    /// Lease requests the server refused (an error reply).
    pub refused: AtomicU64,
    /// Trials given up (their robot or skill could not be fetched).
    pub given_up: AtomicU64,
    /// Robots fetched from the server.
    pub robots_fetched: AtomicU64,
    /// Time spent in rollouts, us.
    pub rollout_us: AtomicU64,
    /// Time spent talking to the server for trials that were run: lease requests that brought
    /// work, skill and robot look-ups, outcome puts, us.
    pub protocol_us: AtomicU64,
}

fn micros(d: Duration) -> u64 {
    u64::try_from(d.as_micros()).unwrap_or(u64::MAX)
}

/// A default agent id: the host name and the process id, as a key chunk.
pub fn default_agent_id() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "agent".into());
    let clean: String = host
        .trim()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' { c } else { '-' })
        .take(48)
        .collect();
    format!("{}-{}", if clean.is_empty() { "agent" } else { &clean }, std::process::id())
}

/// Robots and skills an agent has, by name and hash, and by condition and revision.
struct Caches {
    local: HashMap<String, (String, Arc<Robot>)>,
    fetched: Mutex<HashMap<(String, String), Arc<Robot>>>,
    skills: Mutex<HashMap<(String, u64), Arc<ConditionSkill>>>,
}

/// What every worker of an agent shares.
struct Shared {
    session: zenoh::Session,
    prefix: String,
    options: AgentOptions,
    caches: Caches,
    stats: Arc<AgentStats>,
    stop: Arc<AtomicBool>,
    wake: (Mutex<u64>, Condvar),
}

impl Shared {
    /// Sends a query of `key` (with `payload`); its replies arrive while the caller goes on.
    fn send(&self, key: &str, payload: Option<Vec<u8>>) -> Option<Replies> {
        // Express, as every query of pushoff's (`pushoff_proto::net::query`).
        match pushoff_proto::net::query_with(&self.session, key, payload, QUERY_TIMEOUT) {
            Ok(r) => Some(r),
            Err(e) => {
                tracing::warn!(key, "{e}");
                None
            }
        }
    }

    /// The first reply of a sent query, as the answer's bytes or the error reply's text; `None`
    /// when nothing answered in time.
    fn first_reply(replies: &Replies) -> Option<Result<Vec<u8>, String>> {
        let reply = replies.recv().ok()?;
        Some(match reply.result() {
            Ok(sample) => Ok(sample.payload().to_bytes().into_owned()),
            Err(err) => {
                let bytes = err.payload().to_bytes();
                Err(ErrorAnswer::from_json(&bytes)
                    .map_or_else(|_| String::from_utf8_lossy(&bytes).into_owned(), |e| e.error))
            }
        })
    }

    /// The first reply to a query of `key` (with `payload`), waiting for it.
    fn ask(&self, key: &str, payload: Option<Vec<u8>>) -> Option<Result<Vec<u8>, String>> {
        Self::first_reply(&self.send(key, payload)?)
    }

    /// The robot of `trial`: ours if its files hash as the server's, else the server's
    /// (fetched once, checked by hash).
    fn robot(&self, trial: &Trial) -> Result<Arc<Robot>, String> {
        if let Some((hash, robot)) = self.caches.local.get(&trial.robot)
            && *hash == trial.robot_hash
        {
            return Ok(robot.clone());
        }
        let key = (trial.robot.clone(), trial.robot_hash.clone());
        if let Some(r) = self.caches.fetched.lock().unwrap_or_else(std::sync::PoisonError::into_inner).get(&key) {
            return Ok(r.clone());
        }
        let k = keys::robot_key(&self.prefix, &trial.robot);
        let bytes = self.ask(&k, None).ok_or_else(|| format!("{k}: no answer"))?.map_err(|e| format!("{k}: {e}"))?;
        let files = RobotFiles::from_json(&bytes).map_err(|e| format!("{k}: {e}"))?;
        if files.hash != trial.robot_hash {
            return Err(format!(
                "{k}: the server sends files of hash {}, the trial names {}",
                files.hash, trial.robot_hash
            ));
        }
        let path = std::path::PathBuf::from(format!("server/{}.toml", files.name));
        let robot = Robot::from_texts(&path, &files.toml, &files.urdf).map_err(|e| e.to_string())?;
        let robot = Arc::new(robot);
        self.stats.robots_fetched.fetch_add(1, Ordering::Relaxed);
        tracing::info!(robot = %files.name, hash = %files.hash, "fetched a robot from the server");
        self.caches.fetched.lock().unwrap_or_else(std::sync::PoisonError::into_inner).insert(key, robot.clone());
        Ok(robot)
    }

    /// The skill of `trial`: the server's `human` answer of its condition, of its revision.
    fn skill(&self, trial: &Trial) -> Result<Arc<ConditionSkill>, String> {
        let key = (trial.condition.name(), trial.skill_revision);
        if let Some(s) = self.caches.skills.lock().unwrap_or_else(std::sync::PoisonError::into_inner).get(&key) {
            return Ok(s.clone());
        }
        let k = keys::skill_key(&self.prefix, keys::HUMAN, &trial.condition);
        let bytes = self.ask(&k, None).ok_or_else(|| format!("{k}: no answer"))?.map_err(|e| format!("{k}: {e}"))?;
        let answer = SkillAnswer::from_json(&bytes).map_err(|e| format!("{k}: {e}"))?;
        if answer.revision != trial.skill_revision || answer.interpolated {
            return Err(format!(
                "{k}: the server answers revision {} (interpolated: {}), the trial needs revision {} on the grid",
                answer.revision, answer.interpolated, trial.skill_revision
            ));
        }
        let skill = Arc::new(answer.skill);
        self.caches.skills.lock().unwrap_or_else(std::sync::PoisonError::into_inner).insert(key, skill.clone());
        Ok(skill)
    }

    /// Runs `trial` and puts its outcome.
    fn run(&self, trial: &Trial) {
        let asked = std::time::Instant::now();
        let (robot, skill) = match (self.robot(trial), self.skill(trial)) {
            (Ok(r), Ok(s)) => (r, s),
            (Err(e), _) | (_, Err(e)) => {
                // Its lease will end and the server will hand it to another agent.
                tracing::warn!(trial = %trial.id, "cannot run the trial: {e}");
                self.stats.given_up.fetch_add(1, Ordering::Relaxed);
                return;
            }
        };
        let started = std::time::Instant::now();
        let lookups = started - asked;
        let params =
            crate::SkillParams { phi_deg: trial.phi_deg, inv_k: trial.inv_k, time_exponent: trial.time_exponent };
        let outcome = match &self.options.live {
            Some(live) => {
                let label = format!("{} {} ({})", trial.robot, trial.condition, trial.id);
                live.evaluate(&robot, &skill, params, &label)
            }
            None => crate::evaluate(
                &robot,
                &skill,
                params,
                crate::EvaluateOptions { approaches: Some(&self.options.approaches), ..Default::default() },
            ),
        };
        let message = TrialOutcome::of(trial, &self.options.id, outcome);
        let rolled = started.elapsed();
        let key = keys::outcome_key(&self.prefix, &trial.id);
        let put_at = std::time::Instant::now();
        match self.session.put(&key, message.to_json()).encoding(Encoding::APPLICATION_JSON).wait() {
            Ok(()) => {
                self.stats.trials.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => tracing::warn!(key, "could not put the outcome: {}", zenoh_message(&e)),
        }
        self.stats.rollout_us.fetch_add(micros(rolled), Ordering::Relaxed);
        self.stats.protocol_us.fetch_add(micros(lookups + put_at.elapsed()), Ordering::Relaxed);
    }

    /// Waits up to `d`, or until a campaign publication or a stop wakes us.
    fn pause(&self, d: Duration) {
        let (lock, cvar) = &self.wake;
        let guard = lock.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let seen = *guard;
        let _unused = cvar
            .wait_timeout_while(guard, d, |n| *n == seen && !self.stop.load(Ordering::Relaxed))
            .unwrap_or_else(std::sync::PoisonError::into_inner);
    }

    /// One worker: lease, run, put, until told to stop. While it runs a trial, the lease
    /// request of the next one is already on its way (its reply waits in the receiver), so the
    /// round trip to the server overlaps the rollout. When told to stop, a worker finishes the
    /// trial it runs; a trial that arrived for later is given back with the agent's token.
    fn work(&self) {
        let request = LeaseRequest::new(self.options.id.clone(), self.options.robots.clone(), 1);
        let lease_key = keys::lease_key(&self.prefix, "*");
        let mut backoff = Duration::from_millis(100);
        let mut next: Option<Replies> = None;
        let mut held: std::collections::VecDeque<Trial> = std::collections::VecDeque::new();
        while !self.stop.load(Ordering::Relaxed) {
            if let Some(trial) = held.pop_front() {
                if held.is_empty() && next.is_none() {
                    next = self.send(&lease_key, Some(request.to_json()));
                }
                self.run(&trial);
                continue;
            }
            let waited = std::time::Instant::now();
            let replies = next.take().or_else(|| self.send(&lease_key, Some(request.to_json())));
            let reply = match replies.as_ref().and_then(Self::first_reply) {
                None => {
                    self.stats.unanswered.fetch_add(1, Ordering::Relaxed);
                    self.pause(backoff);
                    backoff = (backoff * 2).min(Duration::from_secs(2));
                    continue;
                }
                Some(Err(e)) => {
                    // A token declared a moment ago may not have reached the server yet: the
                    // first refusals are asked again soon, then every 2 s.
                    tracing::warn!("the server refused a lease request: {e}");
                    self.stats.refused.fetch_add(1, Ordering::Relaxed);
                    self.pause(backoff);
                    backoff = (backoff * 2).min(Duration::from_secs(2));
                    continue;
                }
                Some(Ok(bytes)) => LeaseReply::from_json(&bytes),
            };
            backoff = Duration::from_millis(100);
            match reply {
                Ok(LeaseReply::Trials { trials, .. }) => {
                    self.stats.protocol_us.fetch_add(micros(waited.elapsed()), Ordering::Relaxed);
                    held.extend(trials);
                }
                Ok(LeaseReply::NoWork { retry_after_ms, finished, .. }) => {
                    self.stats.finished.store(finished, Ordering::Relaxed);
                    self.stats.no_work.fetch_add(1, Ordering::Relaxed);
                    self.pause(Duration::from_millis(retry_after_ms.clamp(10, 10_000)));
                }
                Err(e) => {
                    tracing::warn!("a lease reply this agent cannot read: {e}");
                    self.pause(Duration::from_secs(1));
                }
            }
        }
    }
}

/// The replies of a query in flight.
type Replies = zenoh::handlers::FifoChannelHandler<zenoh::query::Reply>;

/// A running agent (its token, subscriber and workers). [`RunningAgent::join`] waits for the
/// workers after the stop flag is set.
#[derive(Debug)]
pub struct RunningAgent {
    workers: Vec<std::thread::JoinHandle<()>>,
    _token: zenoh::liveliness::LivelinessToken,
    _wake_sub: zenoh::pubsub::Subscriber<()>,
    session: zenoh::Session,
    /// What it did so far.
    pub stats: Arc<AgentStats>,
    stop: Arc<AtomicBool>,
    shared: Arc<Shared>,
}

impl std::fmt::Debug for Shared {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Shared").field("agent", &self.options.id).finish_non_exhaustive()
    }
}

impl RunningAgent {
    /// Waits until the workers have finished their trials in hand (after the stop flag was
    /// set), then closes the session (the token goes away).
    pub fn join(self) {
        {
            let (lock, cvar) = &self.shared.wake;
            *lock.lock().unwrap_or_else(std::sync::PoisonError::into_inner) += 1;
            cvar.notify_all();
        }
        for w in self.workers {
            if w.join().is_err() {
                tracing::error!("an agent worker panicked");
            }
        }
        if let Err(e) = self.session.close().wait() {
            tracing::warn!("closing the session: {}", zenoh_message(&e));
        }
    }

    /// True once the stop flag is set.
    pub fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// Starts an agent: the session (waiting for the server if it is not up yet), the liveliness
/// token, a subscriber on campaign publications (work may have appeared) and `workers` lease
/// loops. It runs until `stop` is set.
pub fn start_agent(options: AgentOptions, stop: Arc<AtomicBool>) -> Result<RunningAgent, AgentError> {
    keys::validate_agent_id(&options.id)?;
    for r in &options.robots {
        keys::validate_robot_name(r)?;
    }
    let net = options.net.clone().with_defaults("client").with_identity(&pushoff_proto::net::certs::agent_name(1));
    let session = net.open_waiting()?;
    let prefix = net.prefix.clone();
    let token_key = keys::agent_key(&prefix, &options.id);
    let token = session.liveliness().declare_token(&token_key).wait().map_err(|e| NetError::Declare {
        what: "liveliness token",
        key: token_key.clone(),
        message: zenoh_message(&e),
    })?;
    let local = options
        .local
        .iter()
        .map(|r| {
            let hash = RobotFiles::hash_of(&r.toml_text, &r.urdf_text);
            (r.config.name.clone(), (hash, Arc::new(r.clone())))
        })
        .collect();
    let shared = Arc::new(Shared {
        session: session.clone(),
        prefix: prefix.clone(),
        caches: Caches { local, fetched: Mutex::default(), skills: Mutex::default() },
        stats: Arc::new(AgentStats::default()),
        stop: stop.clone(),
        wake: (Mutex::new(0), Condvar::new()),
        options,
    });
    let waker = shared.clone();
    let campaigns = keys::campaign_key_expr(&prefix);
    let wake_sub = session
        .declare_subscriber(&campaigns)
        .callback(move |_| {
            let (lock, cvar) = &waker.wake;
            *lock.lock().unwrap_or_else(std::sync::PoisonError::into_inner) += 1;
            cvar.notify_all();
        })
        .wait()
        .map_err(|e| NetError::Declare { what: "subscriber", key: campaigns.clone(), message: zenoh_message(&e) })?;
    let workers = (0..shared.options.workers.max(1))
        .map(|k| {
            let s = shared.clone();
            std::thread::Builder::new()
                .name(format!("{}-w{k}", s.options.id))
                .spawn(move || s.work())
                .map_err(|e| NetError::Open { message: format!("cannot start a worker thread: {e}") })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(RunningAgent { workers, _token: token, _wake_sub: wake_sub, session, stats: shared.stats.clone(), stop, shared })
}
