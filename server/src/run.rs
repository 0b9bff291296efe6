//! The distributed run (`pushoff-server run`): the skill server and the trial broker over Zenoh,
//! with sim agents in this process and anywhere else on the network.
//!
//! On a router session it declares the skill queryable (`PREFIX/skill/**`), the lease queryable
//! (`PREFIX/lease/*`), the outcome subscriber (`PREFIX/outcome/**`), a liveliness subscriber on
//! `PREFIX/agent/*`, and queryables for robots' files (`PREFIX/robot/*`), campaign statuses
//! (`PREFIX/campaign/**`) and the server's status (`PREFIX/status`). Every improvement of a
//! campaign is served at once and published on its skill key; campaign statuses are published as
//! they change. Local agents are ordinary agents ([`pushoff_sim::agent`]) on their own client
//! sessions to the server's endpoint. The state folder ([`crate::StateDir`]) makes a restart
//! resume where the run stood. When every campaign is done the results are written (Table III,
//! `campaigns.json`, plots, MCAP, `run-summary.json`).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::time::{Duration, Instant};

use pushoff_proto::net::{CommonArgs, NetError, zenoh_message};
use pushoff_proto::{
    CAMPAIGNS_FILE_SCHEMA_VERSION, CampaignsFile, ErrorAnswer, LeaseReply, LeaseRequest, Message, ProtoError,
    RobotFiles, RunPlan, RunSummary, ServerStatus, SkillLibrary, TRIAL_SCHEMA_VERSION, keys, outln,
};
use pushoff_sim::Robot;
use pushoff_sim::agent::{AgentError, AgentOptions, RunningAgent, start_agent};
use zenoh::Wait;
use zenoh::bytes::Encoding;

use crate::broker::{AuditJob, AuditVerdict, Broker, BrokerSettings, Refusal};
use crate::limits::Limiter;
use crate::service::{admitted, publish_json, serve_improvement, serve_skills};
use crate::state::{StateDir, StateError, write_atomic};
use crate::store::SkillStore;

/// Why a run stopped with an error.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The state folder.
    #[error(transparent)]
    State(#[from] StateError),
    /// Zenoh.
    #[error(transparent)]
    Net(#[from] NetError),
    /// The plan, library or robots do not fit together.
    #[error(transparent)]
    Proto(#[from] ProtoError),
    /// A local agent could not start.
    #[error(transparent)]
    Agent(#[from] AgentError),
    /// The results could not be written.
    #[error(transparent)]
    Report(#[from] crate::ReportError),
    /// The child process that writes the report failed.
    #[error("writing the report with {program}: {message}")]
    ReportChild {
        /// The program run.
        program: PathBuf,
        /// What went wrong (its exit status and last lines of its error output).
        message: String,
    },
    /// An output file.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        cause: std::io::Error,
    },
}

/// How a run serves and where it writes.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The server's Zenoh options (router mode and its listen endpoints already set).
    pub net: CommonArgs,
    /// Output folder.
    pub out: PathBuf,
    /// Agents started in this process (each its own session, one worker).
    pub local_agents: usize,
    /// Return once every campaign is done and the results are written, instead of serving on.
    pub exit_when_done: bool,
    /// Broker settings (lease length and the rest).
    pub settings: BrokerSettings,
    /// How often the state snapshot is written.
    pub snapshot_every: Duration,
    /// A live view the campaigns (and the local agents' rollouts) are shown on (`--foxglove`).
    pub live: Option<Arc<pushoff_sim::LiveView>>,
    /// Queries (skills, trajectories, robots, campaigns, status) answered per second at most;
    /// beyond, `server busy`.
    pub max_queries_per_s: u32,
    /// Outcome puts read per second at most; beyond, dropped unread.
    pub max_outcomes_per_s: u32,
    /// Where the report (the best rollouts replayed into plots and MCAP logs) is written.
    pub report: ReportIn,
}

/// Where a finished run writes its report: the plots and MCAP logs, for which every case's best
/// rollout is replayed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReportIn {
    /// In the server's own process.
    ThisProcess,
    /// In a child process of this program: `PROGRAM report --state STATE --out OUT`, which
    /// reads the run from its state folder and `OUT/campaigns.json` and prints the files it
    /// wrote, one per line. A server that serves on after its run then holds none of the
    /// report's memory: its replays, plots and MCAP writers, and the code they page in, live
    /// and die with the child.
    Child(PathBuf),
}

impl ReportIn {
    /// A child process of the running program: `/proc/self/exe` on Linux (the same program
    /// even if its file was replaced since it started), else [`std::env::current_exe`]; the
    /// server's own process when neither is known.
    pub fn this_program() -> ReportIn {
        let proc_exe = Path::new("/proc/self/exe");
        if proc_exe.exists() {
            return ReportIn::Child(proc_exe.to_owned());
        }
        std::env::current_exe().map_or(ReportIn::ThisProcess, ReportIn::Child)
    }
}

/// What a run ended with.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// The summary written to `run-summary.json` (when the run finished).
    pub summary: Option<RunSummary>,
}

/// The user the server's own agents present when its configuration checks passwords: `agent`
/// (its password of the `--certs` folder).
fn local_user(net: &CommonArgs, config: &zenoh::Config) -> Option<String> {
    let checks = config.get_json("transport/auth/usrpwd/dictionary_file").is_ok_and(|j| j != "null");
    (net.certs.is_some() && checks).then(|| pushoff_proto::net::certs::AGENT.to_owned())
}

/// The endpoint local agents connect to: the first listen endpoint, with an any-address
/// (`0.0.0.0`, `[::]`) turned into loopback.
pub fn local_endpoint(net: &CommonArgs, config: &zenoh::Config) -> Option<String> {
    let listen = if net.listen.is_empty() {
        config.get_json("listen/endpoints").ok().and_then(|j| serde_json::from_str::<Vec<String>>(&j).ok())?
    } else {
        net.listen.clone()
    };
    let first = listen.into_iter().next()?;
    Some(first.replace("0.0.0.0", "127.0.0.1").replace("[::]", "[::1]"))
}

/// Everything the callbacks share.
struct Shared {
    session: zenoh::Session,
    prefix: String,
    broker: Mutex<Broker>,
    store: Arc<RwLock<SkillStore>>,
    robots: Vec<(RobotFiles, Robot)>,
    clock: Instant,
    live: Option<Arc<pushoff_sim::LiveView>>,
    /// Outcomes drawn for an audit, to the auditor's thread.
    audits: Mutex<std::sync::mpsc::Sender<AuditJob>>,
    /// Every query's rate (the skill service's too).
    queries: Arc<Limiter>,
    /// The outcome puts' rate.
    outcomes: Limiter,
    /// Time the auditor spent re-running rollouts, ns (what the audit costs the server).
    audit_ns: std::sync::atomic::AtomicU64,
}

impl Shared {
    fn now_ms(&self) -> u64 {
        self.clock.elapsed().as_millis() as u64
    }

    /// The server status, with what the limiters shed.
    fn status(&self) -> ServerStatus {
        let status = self.broker().server_status();
        self.with_shed(status)
    }

    /// `status` (the broker's) with what the limiters shed.
    fn with_shed(&self, mut status: ServerStatus) -> ServerStatus {
        status.shed.queries = self.queries.shed();
        status.shed.outcomes = self.outcomes.shed();
        status
    }

    fn broker(&self) -> std::sync::MutexGuard<'_, Broker> {
        self.broker.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Sends an accepted outcome drawn for an audit to the auditor.
    fn audit(&self, job: AuditJob) {
        let sent = self.audits.lock().unwrap_or_else(std::sync::PoisonError::into_inner).send(job);
        if let Err(unsent) = sent {
            self.broker().audit_abandoned(&unsent.0);
        }
    }

    /// The server's own rerun of an audited outcome, and what the broker makes of it. After an
    /// agent is caught, every campaign's served theta and status are those of the campaigns as
    /// they run again without it.
    fn run_audit(&self, job: &AuditJob) {
        let o = &job.outcome.outcome;
        let Some((_, robot)) = self.robots.iter().find(|(f, _)| f.name == o.robot) else {
            return self.broker().audit_abandoned(job);
        };
        let skill = self.broker().skill(job.campaign).clone();
        let params = pushoff_sim::SkillParams { phi_deg: o.phi_deg, inv_k: o.inv_k, time_exponent: o.time_exponent };
        let rerun = pushoff_sim::evaluate(robot, &skill, params, pushoff_sim::EvaluateOptions::default());
        let verdict = self.broker().audited(job, &rerun);
        match verdict {
            Ok(AuditVerdict::Caught { agent, reason, retracted }) => {
                tracing::warn!(%agent, "agent refused from now on: {reason}; {retracted} accepted outcomes taken back");
                outln!(
                    "run: agent {agent} refused ({reason}); {retracted} accepted outcomes taken back, their trials issued again"
                );
                self.republish_all();
            }
            Ok(AuditVerdict::Agrees | AuditVerdict::AlreadyRefused) => {}
            Err(e) => tracing::error!("an audit could not be journaled: {e}"),
        }
    }

    /// Serves every campaign's best as it stands now (after a rewind) and publishes the
    /// statuses.
    fn republish_all(&self) {
        let rows: Vec<_> = {
            let b = self.broker();
            (0..b.len())
                .map(|k| {
                    let c = b.campaign(k);
                    let best = c.best().filter(|o| o.succeeded());
                    let theta =
                        best.map(|o| (crate::store::optimised_theta(o, c.evaluations()), c.space().objective(o)));
                    (b.status(k), theta)
                })
                .collect()
        };
        for (status, theta) in rows {
            let answer = {
                let mut guard = self.store.write().unwrap_or_else(std::sync::PoisonError::into_inner);
                if guard.replace_theta(&status.robot, &status.condition, theta) {
                    guard.answer(&status.robot, &status.condition).ok()
                } else {
                    None
                }
            };
            if let Some(answer) = answer {
                publish_json(&self.session, &keys::skill_key(&self.prefix, &status.robot, &status.condition), &answer);
            }
            publish_json(&self.session, &keys::campaign_key(&self.prefix, &status.robot, &status.condition), &status);
        }
    }

    /// After an accepted outcome: serve and publish an improvement, publish the status.
    fn published_outcome(&self, campaign: usize, improved: bool, done: bool) {
        let (status, best, evaluations, name, weights) = {
            let b = self.broker();
            let c = b.campaign(campaign);
            (b.status(campaign), c.best().cloned(), c.evaluations(), c.id().to_string(), c.space().weights)
        };
        if improved && let Some(best) = &best {
            serve_improvement(&self.session, &self.store, &self.prefix, (best, evaluations), &weights);
        }
        // The first outcome is the copy-and-scale rollout: one that failed says at once that the
        // robot (a lab's own, most likely) needs looking at, before the campaign's budget is spent.
        if evaluations == 1
            && let Some(why) = best.as_ref().and_then(pushoff_proto::RolloutOutcome::failure)
        {
            outln!(
                "run: {name}: the copy-and-scale rollout gave no push-off ({why}); the campaign goes on from there (`pushoff-agent copy-scale --robots` with the robot's TOML says why, per condition)"
            );
        }
        publish_json(&self.session, &keys::campaign_key(&self.prefix, &status.robot, &status.condition), &status);
        if let Some(live) = &self.live {
            live.campaign(&status);
        }
        if done {
            let (n_done, n) = {
                let b = self.broker();
                let s = b.server_status();
                (s.campaigns_done, s.campaigns)
            };
            let (c_t, e_p) = status.best.as_ref().map_or((f64::NAN, None), |b| (b.cost_total, b.pos_error_m));
            let none = if best.as_ref().is_some_and(pushoff_proto::RolloutOutcome::succeeded) {
                ""
            } else {
                ", none pushed off"
            };
            outln!(
                "campaign {name} done: c_t {c_t:.1}, e_p {} m, {evaluations} rollouts{none} ({n_done}/{n} done)",
                e_p.map_or_else(|| "-".to_owned(), |e| format!("{e:.2}"))
            );
        }
    }
}

fn reply_json(query: &zenoh::query::Query, key: &str, value: &impl Message) {
    if let Err(e) = query.reply(key, value.to_json()).encoding(Encoding::APPLICATION_JSON).wait() {
        tracing::warn!(key, "could not reply: {}", zenoh_message(&e));
    }
}

fn reply_error(query: &zenoh::query::Query, key: &str, error: String) {
    let e = ErrorAnswer::new(key, error);
    if let Err(err) = query.reply_err(e.to_json()).encoding(Encoding::APPLICATION_JSON).wait() {
        tracing::warn!(key = %pushoff_proto::quote_key(key), "could not reply: {}", zenoh_message(&err));
    }
}

/// The declarations of a run (dropping them undeclares).
struct Declared {
    _lease: zenoh::query::Queryable<()>,
    _outcomes: zenoh::pubsub::Subscriber<()>,
    _agents: zenoh::pubsub::Subscriber<()>,
    _robots: zenoh::query::Queryable<()>,
    _campaigns: zenoh::query::Queryable<()>,
    _status: zenoh::query::Queryable<()>,
}

fn declare_err<'a>(what: &'static str, key: &'a str) -> impl Fn(zenoh::Error) -> NetError + 'a {
    move |e| NetError::Declare { what, key: key.to_owned(), message: zenoh_message(&e) }
}

fn declare_lease(shared: &Arc<Shared>) -> Result<zenoh::query::Queryable<()>, NetError> {
    let key = keys::lease_key_expr(&shared.prefix);
    let s = shared.clone();
    shared
        .session
        .declare_queryable(&key)
        .callback(move |query| {
            if !admitted(&query, &s.queries) {
                return;
            }
            let asked = query.key_expr().as_str().to_owned();
            let robot = match keys::parse_lease_key(&s.prefix, &asked) {
                Ok(r) => r,
                Err(e) => return reply_error(&query, &asked, e.to_string()),
            };
            let bytes = query.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default();
            let limit = pushoff_proto::MAX_TRIAL_PAYLOAD_BYTES;
            if bytes.len() > limit {
                let e = ProtoError::TooLarge { what: "lease request", bytes: bytes.len(), limit };
                s.broker().lease_refused_unread();
                return reply_error(&query, &asked, e.to_string());
            }
            let request = match LeaseRequest::from_json(&bytes) {
                Ok(r) => r,
                Err(e) => {
                    s.broker().lease_refused_unread();
                    return reply_error(&query, &asked, e.to_string());
                }
            };
            let now = s.now_ms();
            let reply = match s.broker().lease(&request, robot.as_ref().map(pushoff_proto::RobotName::as_str), now) {
                Ok(r) => r,
                Err(e) => {
                    tracing::info!(agent = %request.agent, "lease refused: {e}");
                    return reply_error(&query, &asked, e.to_string());
                }
            };
            let reply_key = match (&reply, &robot) {
                (_, Some(r)) => keys::lease_key(&s.prefix, r.as_str()),
                (LeaseReply::Trials { trials, .. }, None) => {
                    keys::lease_key(&s.prefix, trials.first().map_or("any", |t| t.robot.as_str()))
                }
                (LeaseReply::NoWork { .. }, None) => keys::lease_key(&s.prefix, "any"),
            };
            reply_json(&query, &reply_key, &reply);
        })
        .wait()
        .map_err(declare_err("lease queryable", &key))
}

fn declare_outcomes(shared: &Arc<Shared>) -> Result<zenoh::pubsub::Subscriber<()>, NetError> {
    let key = keys::outcome_key_expr(&shared.prefix);
    let s = shared.clone();
    shared
        .session
        .declare_subscriber(&key)
        .callback(move |sample| {
            if !s.outcomes.allow() {
                return;
            }
            let key = sample.key_expr().as_str().to_owned();
            let bytes = sample.payload().to_bytes();
            let result = s.broker().outcome(&s.prefix, &key, &bytes);
            match result {
                Ok(a) => {
                    if a.step_closed {
                        s.published_outcome(a.campaign, a.improved, a.done);
                    }
                    if let Some(job) = a.audit {
                        s.audit(job);
                    }
                }
                Err(Refusal::Duplicate { trial, agent }) => {
                    tracing::info!(%trial, %agent, "duplicate outcome ignored");
                }
                Err(Refusal::Journal(e)) => tracing::error!("outcome not accepted, the journal failed: {e}"),
                Err(e) => tracing::warn!("outcome refused: {e}"),
            }
        })
        .wait()
        .map_err(declare_err("outcome subscriber", &key))
}

fn declare_agents(shared: &Arc<Shared>) -> Result<zenoh::pubsub::Subscriber<()>, NetError> {
    let key = keys::agent_key_expr(&shared.prefix);
    let s = shared.clone();
    shared
        .session
        .liveliness()
        .declare_subscriber(&key)
        .history(true)
        .callback(move |sample| {
            let Ok(agent) = keys::parse_agent_key(&s.prefix, sample.key_expr().as_str()) else { return };
            match sample.kind() {
                zenoh::sample::SampleKind::Put => {
                    tracing::info!(%agent, "agent up");
                    s.broker().agent_up(&agent);
                }
                zenoh::sample::SampleKind::Delete => {
                    let n = s.broker().agent_gone(&agent);
                    tracing::info!(%agent, "agent gone; {n} of its trials go back to the queue");
                }
            }
        })
        .wait()
        .map_err(declare_err("liveliness subscriber", &key))
}

fn declare_robots(shared: &Arc<Shared>) -> Result<zenoh::query::Queryable<()>, NetError> {
    let key = keys::robot_key_expr(&shared.prefix);
    let s = shared.clone();
    shared
        .session
        .declare_queryable(&key)
        .callback(move |query| {
            if !admitted(&query, &s.queries) {
                return;
            }
            let asked = query.key_expr().as_str().to_owned();
            let mut any = false;
            for (files, _) in &s.robots {
                let k = keys::robot_key(&s.prefix, &files.name);
                if zenoh::key_expr::KeyExpr::try_from(k.as_str()).is_ok_and(|ke| query.key_expr().intersects(&ke)) {
                    reply_json(&query, &k, files);
                    any = true;
                }
            }
            if !any {
                let known: Vec<&str> = s.robots.iter().map(|r| r.0.name.as_str()).collect();
                reply_error(&query, &asked, format!("no such robot (served: {})", known.join(", ")));
            }
        })
        .wait()
        .map_err(declare_err("robot queryable", &key))
}

fn declare_campaigns(shared: &Arc<Shared>) -> Result<zenoh::query::Queryable<()>, NetError> {
    let key = keys::campaign_key_expr(&shared.prefix);
    let s = shared.clone();
    shared
        .session
        .declare_queryable(&key)
        .callback(move |query| {
            if !admitted(&query, &s.queries) {
                return;
            }
            let statuses = s.broker().statuses();
            let mut any = false;
            for st in statuses {
                let k = keys::campaign_key(&s.prefix, &st.robot, &st.condition);
                if zenoh::key_expr::KeyExpr::try_from(k.as_str()).is_ok_and(|ke| query.key_expr().intersects(&ke)) {
                    reply_json(&query, &k, &st);
                    any = true;
                }
            }
            if !any {
                reply_error(&query, query.key_expr().as_str(), "no such campaign".into());
            }
        })
        .wait()
        .map_err(declare_err("campaign queryable", &key))
}

fn declare_status(shared: &Arc<Shared>) -> Result<zenoh::query::Queryable<()>, NetError> {
    let key = keys::status_key(&shared.prefix);
    let s = shared.clone();
    let k = key.clone();
    shared
        .session
        .declare_queryable(&key)
        .callback(move |query| {
            if !admitted(&query, &s.queries) {
                return;
            }
            let status = s.status();
            reply_json(&query, &k, &status);
        })
        .wait()
        .map_err(declare_err("status queryable", &key))
}

/// The broker of a run on its state folder: campaigns of the plan, resumed from the snapshot and
/// the journal of earlier starts.
fn resumed_broker(
    state: &StateDir,
    plan: &RunPlan,
    library: &SkillLibrary,
    robots: &[(RobotFiles, Robot)],
    settings: BrokerSettings,
) -> Result<(Broker, u64), RunError> {
    let epoch = state.next_start()?;
    let entries = state.journal_entries()?;
    let journal = state.journal()?;
    let pairs: Vec<_> = robots.iter().map(|(f, r)| (r.summary(), f.hash.clone())).collect();
    let mut broker = Broker::new(plan, library, &pairs, settings, Box::new(journal), epoch)?;
    broker.set_lease_key(state.lease_key()?);
    let mut skip = 0;
    if let Some(snapshot) = state.snapshot()? {
        skip = (snapshot.journal_entries as usize).min(entries.len());
        broker.restore(snapshot)?;
    }
    let replayed = entries.len() - skip;
    let mut entries = entries.into_iter();
    broker.remember(entries.by_ref().take(skip));
    broker.replay(entries);
    if epoch > 1 {
        let s = broker.server_status();
        outln!(
            "run: start {epoch} on {}: resumed {} ({replayed} from the journal), {}/{} campaigns done",
            state.path().display(),
            pushoff_proto::count(s.evaluations, "rollout"),
            s.campaigns_done,
            s.campaigns
        );
    }
    Ok((broker, epoch))
}

/// The settings line of Table III for `n` campaigns over `space` (`how`: where they ran).
pub fn settings_line(n: usize, seed: u64, max_evals: u64, space: &crate::ParameterSpace, how: &str) -> String {
    let params = if space.dim() == 3 { "theta and the time exponent" } else { "theta" };
    let stopping = crate::Stopping::with_budget(max_evals);
    let mut line = format!(
        "{n} campaigns{how}, seed {seed}, a budget of {max_evals} evaluations each, the copy-and-scale rollout included (the generation that reaches it completes; {} Halton design points in normalised {params}, then CMA-ES runs from the best of them in turn, sigma0 {}, population {} doubling per restart)",
        stopping.design_points(space.dim()),
        crate::campaign::DESIGN_SIGMA0,
        crate::campaign::default_lambda(space.dim())
    );
    if !space.is_papers() {
        line.push_str(&format!("; objective {:?} . (c_p, c_a, c_h)", space.weights));
        if let Some([lo, hi]) = space.time_exponent {
            line.push_str(&format!(", time exponent in [{lo}, {hi}]"));
        }
    }
    line
}

/// Writes Table III (`table3.csv`, `table3.md`) and `campaigns.json` of `results` into `out`;
/// returns what `campaigns.json` holds, for [`crate::write_report`] (the plots and MCAP logs).
pub fn write_tables(
    out: &Path,
    results: Vec<pushoff_proto::CampaignResult>,
    robots: &[Robot],
    library: &SkillLibrary,
    (seed, max_evaluations): (u64, u64),
    settings: &str,
) -> Result<CampaignsFile, RunError> {
    let write = |name: &str, bytes: &[u8]| {
        let p = out.join(name);
        std::fs::write(&p, bytes).map_err(|cause| RunError::Io { path: p, cause })
    };
    std::fs::create_dir_all(out).map_err(|cause| RunError::Io { path: out.to_owned(), cause })?;
    write("table3.csv", crate::table3_csv(&results).as_bytes())?;
    let summaries: Vec<_> = robots.iter().map(Robot::summary).collect();
    let bounds: Vec<crate::WallBound> = results
        .iter()
        .filter_map(|r| {
            let robot = robots.iter().find(|x| x.config.name == r.best.robot)?;
            let skill = library.get(&r.best.condition)?;
            Some(crate::WallBound {
                robot: robot.config.name.clone(),
                condition: r.best.condition.name(),
                friction: robot.config.scenario.wall_friction,
                e_p_min_m: pushoff_sim::position_error_bound_m(robot, skill)?,
            })
        })
        .collect();
    write("table3.md", crate::table3_markdown(&results, settings, &summaries, &bounds).as_bytes())?;
    let file = CampaignsFile {
        schema_version: CAMPAIGNS_FILE_SCHEMA_VERSION,
        seed,
        max_evaluations,
        robot_hashes: robot_hashes(robots, &results),
        campaigns: results,
    };
    write("campaigns.json", file.to_json_pretty().as_bytes())?;
    Ok(file)
}

/// The hash of each robot's files (its TOML and URDF, as robot files hash them) that has a
/// campaign among `results`: what `campaigns.json` records of the robots its campaigns ran.
pub fn robot_hashes(
    robots: &[Robot],
    results: &[pushoff_proto::CampaignResult],
) -> std::collections::BTreeMap<String, String> {
    robots
        .iter()
        .filter(|r| results.iter().any(|c| c.best.robot == r.config.name))
        .map(|r| (r.config.name.clone(), pushoff_proto::RobotFiles::hash_of(&r.toml_text, &r.urdf_text)))
        .collect()
}

/// Writes the report of the run whose state folder is `state` and whose `campaigns.json` is in
/// `out` by running `program report --state STATE --out OUT` (see [`ReportIn::Child`]); returns
/// the files it wrote.
fn report_in_child(program: &Path, state: &Path, out: &Path) -> Result<Vec<PathBuf>, RunError> {
    let failed = |message: String| RunError::ReportChild { program: program.to_owned(), message };
    let output = std::process::Command::new(program)
        .arg("report")
        .arg("--state")
        .arg(state)
        .arg("--out")
        .arg(out)
        .stdin(std::process::Stdio::null())
        .output()
        .map_err(|e| failed(format!("cannot start it: {e}")))?;
    if !output.status.success() {
        let err = String::from_utf8_lossy(&output.stderr);
        let tail: Vec<&str> = err.lines().rev().take(5).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        return Err(failed(format!("{}: {}", output.status, tail.join(" / "))));
    }
    // Its warnings (a campaign left out of the pictures) belong in the server's log.
    if !output.stderr.is_empty() {
        eprint!("{}", String::from_utf8_lossy(&output.stderr));
    }
    Ok(String::from_utf8_lossy(&output.stdout).lines().filter(|l| !l.is_empty()).map(PathBuf::from).collect())
}

/// Starts `n` local agents on their own sessions to `endpoint`.
fn local_agents(
    net: &CommonArgs,
    user: Option<&str>,
    endpoint: &str,
    robots: &[Robot],
    n: usize,
    stop: &Arc<AtomicBool>,
    live: Option<&Arc<pushoff_sim::LiveView>>,
) -> Result<Vec<RunningAgent>, RunError> {
    let id = pushoff_sim::agent::default_agent_id();
    // One process: the agents share the cases' approaches.
    let approaches = Arc::new(pushoff_sim::Approaches::new());
    (0..n)
        .map(|k| {
            // A server with certificates: its agents present the first agent's (and, when the
            // server checks passwords, the agent user's).
            let net = CommonArgs {
                config: None,
                connect: vec![endpoint.to_owned()],
                listen: Vec::new(),
                mode: Some("client".into()),
                prefix: net.prefix.clone(),
                certs: net.certs.clone(),
                identity: net.certs.as_ref().map(|_| pushoff_proto::net::certs::agent_name(1)),
                user: user.map(str::to_owned),
            };
            let options = AgentOptions {
                net,
                id: format!("{id}-local{k}"),
                robots: Vec::new(),
                workers: 1,
                local: robots.to_vec(),
                live: live.cloned(),
                approaches: approaches.clone(),
            };
            Ok(start_agent(options, stop.clone())?)
        })
        .collect()
}

/// Runs `plan` (with `library` and `robots`, the state folder `state`) until every campaign is
/// done (and then serves on until `stop` unless `exit_when_done`), or until `stop` is set.
pub fn run(
    plan: &RunPlan,
    library: &SkillLibrary,
    robots: Vec<Robot>,
    state: &StateDir,
    options: &RunOptions,
    stop: &Arc<AtomicBool>,
) -> Result<RunReport, RunError> {
    let started = Instant::now();
    let files: Vec<(RobotFiles, Robot)> =
        robots.into_iter().map(|r| (RobotFiles::new(&r.config.name, &r.toml_text, &r.urdf_text), r)).collect();
    let (broker, epoch) = resumed_broker(state, plan, library, &files, options.settings)?;
    let summaries: Vec<_> = files.iter().map(|(_, r)| r.summary()).collect();
    let mut store = SkillStore::new(library.clone(), &summaries);
    for k in 0..broker.len() {
        let c = broker.campaign(k);
        if let Some(best) = c.best().filter(|b| b.succeeded()) {
            let theta = crate::store::optimised_theta(best, c.evaluations());
            store.set_theta_ranked(&best.robot, &best.condition, theta, Some(c.space().objective(best)));
        }
    }
    let config = options.net.zenoh_config()?;
    let session = options.net.open()?;
    let store = Arc::new(RwLock::new(store));
    let (audit_tx, audit_rx) = std::sync::mpsc::channel::<AuditJob>();
    let queries = Arc::new(Limiter::new(options.max_queries_per_s));
    let service = serve_skills(&session, store.clone(), &options.net.prefix, queries.clone())?;
    let shared = Arc::new(Shared {
        session: session.clone(),
        prefix: options.net.prefix.clone(),
        broker: Mutex::new(broker),
        store,
        robots: files,
        clock: Instant::now(),
        live: options.live.clone(),
        audits: Mutex::new(audit_tx),
        queries,
        outcomes: Limiter::new(options.max_outcomes_per_s),
        audit_ns: std::sync::atomic::AtomicU64::new(0),
    });
    let auditor_stop = Arc::new(AtomicBool::new(false));
    let auditor = {
        let (s, stop) = (shared.clone(), auditor_stop.clone());
        std::thread::Builder::new()
            .name("auditor".into())
            .spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    match audit_rx.recv_timeout(Duration::from_millis(200)) {
                        Ok(job) => {
                            let t = Instant::now();
                            s.run_audit(&job);
                            let ns = u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX);
                            s.audit_ns.fetch_add(ns, Ordering::Relaxed);
                        }
                        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                        Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
                    }
                }
            })
            .map_err(|e| NetError::Open { message: format!("cannot start the auditor thread: {e}") })?
    };
    let declared = Declared {
        _lease: declare_lease(&shared)?,
        _outcomes: declare_outcomes(&shared)?,
        _agents: declare_agents(&shared)?,
        _robots: declare_robots(&shared)?,
        _campaigns: declare_campaigns(&shared)?,
        _status: declare_status(&shared)?,
    };
    let endpoint = local_endpoint(&options.net, &config);
    outln!(
        "run: {} of {}, serving on {} (prefix {}), state {}",
        pushoff_proto::count(plan.robots.len() * plan.conditions.len(), "campaign"),
        plan.robots.join(", "),
        endpoint.as_deref().unwrap_or("the configured endpoints"),
        options.net.prefix,
        state.path().display()
    );
    let other = match options.settings.other_builds {
        crate::OtherBuilds::Audit(f) => {
            format!("{}% of other builds' (or unstated)", 100.0 * f.max(options.settings.audit_fraction))
        }
        crate::OtherBuilds::Refuse => "other builds refused".to_owned(),
    };
    outln!(
        "run: build {}; audit {}% of accepted outcomes, {other}",
        pushoff_proto::AgentBuild::this(),
        100.0 * options.settings.audit_fraction
    );
    let agent_stop = Arc::new(AtomicBool::new(false));
    let robots_only: Vec<Robot> = shared.robots.iter().map(|(_, r)| r.clone()).collect();
    let agents = match (&endpoint, options.local_agents) {
        (_, 0) => Vec::new(),
        (Some(e), n) => {
            let user = local_user(&options.net, &config);
            local_agents(&options.net, user.as_deref(), e, &robots_only, n, &agent_stop, options.live.as_ref())?
        }
        (None, _) => {
            tracing::warn!("no listen endpoint to connect local agents to: none started");
            Vec::new()
        }
    };
    let summary = supervise(&shared, plan, state, options, stop, (epoch, started), library, &robots_only)?;
    agent_stop.store(true, Ordering::SeqCst);
    for a in agents {
        a.join();
    }
    auditor_stop.store(true, Ordering::SeqCst);
    if auditor.join().is_err() {
        tracing::error!("the auditor thread panicked");
    }
    state.save_snapshot(&shared.broker().snapshot())?;
    drop(declared);
    drop(service);
    if let Err(e) = session.close().wait() {
        tracing::warn!("closing the session: {}", zenoh_message(&e));
    }
    Ok(RunReport { summary })
}

/// The run's main loop: leases past their deadline, snapshots, progress, the results once every
/// campaign is done.
#[allow(clippy::too_many_arguments)]
fn supervise(
    shared: &Arc<Shared>,
    plan: &RunPlan,
    state: &StateDir,
    options: &RunOptions,
    stop: &Arc<AtomicBool>,
    (epoch, started): (u64, Instant),
    library: &SkillLibrary,
    robots: &[Robot],
) -> Result<Option<RunSummary>, RunError> {
    let bar = indicatif::ProgressBar::new(plan.robots.len() as u64 * plan.conditions.len() as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template("campaigns [{bar:30}] {pos}/{len} {msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    let mut last_snapshot = Instant::now();
    let mut last_live = Instant::now();
    let mut last_trim = Instant::now();
    let mut summary = None;
    while !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(100));
        let (status, done) = {
            let mut b = shared.broker();
            let n = b.expire(shared.now_ms());
            if n > 0 {
                tracing::info!("{n} leases ended without an outcome: their trials go to other agents");
            }
            // The results wait for the audits of outcomes already accepted: one of them may
            // take a campaign back.
            (b.server_status(), b.all_done() && b.audits_outstanding() == 0)
        };
        let status = shared.with_shed(status);
        // Once a second the view shows the server's status and every campaign's, so a viewer
        // that connects mid-run sees the whole run at once, not only the campaigns that move.
        if let Some(live) = shared.live.as_ref().filter(|_| last_live.elapsed() >= Duration::from_secs(1)) {
            live.server(&status);
            let campaigns = shared.broker().statuses();
            for c in &campaigns {
                live.campaign(c);
            }
            last_live = Instant::now();
        }
        bar.set_position(status.campaigns_done);
        bar.set_message(format!(
            "{}, {}, {} queued, {} leased",
            pushoff_proto::count(status.evaluations, "rollout"),
            pushoff_proto::count(status.agents.len(), "agent"),
            status.queued,
            status.leased
        ));
        if last_snapshot.elapsed() >= options.snapshot_every {
            state.save_snapshot(&shared.broker().snapshot())?;
            last_snapshot = Instant::now();
        }
        if last_trim.elapsed() >= Duration::from_secs(60) {
            crate::memory::give_back_freed();
            last_trim = Instant::now();
        }
        if done && summary.is_none() {
            bar.finish_and_clear();
            state.save_snapshot(&shared.broker().snapshot())?;
            summary = Some(finish(shared, plan, (state, options), (epoch, started), library, robots)?);
            if options.exit_when_done {
                // Agents that ask in the next moments learn that the run is finished (an agent
                // told "no work" while the last audits ran asks again after retry_after_ms).
                std::thread::sleep(Duration::from_millis((4 * options.settings.retry_after_ms).max(1000)));
                break;
            }
            outln!("run: serving on until Ctrl-C");
        }
    }
    Ok(summary)
}

/// Writes the results and `run-summary.json`.
fn finish(
    shared: &Arc<Shared>,
    plan: &RunPlan,
    (state, options): (&StateDir, &RunOptions),
    (epoch, started): (u64, Instant),
    library: &SkillLibrary,
    robots: &[Robot],
) -> Result<RunSummary, RunError> {
    let (results, status, agents_seen) = {
        let b = shared.broker();
        (b.results(), b.server_status(), b.agents_seen())
    };
    let status = shared.with_shed(status);
    let wall_s = started.elapsed().as_secs_f64();
    let space = crate::ParameterSpace::of_plan(plan.weights, plan.time_exponent);
    let how = format!(" through Zenoh agents (start {epoch} of the state folder)");
    let settings = settings_line(results.len(), plan.seed, plan.max_evaluations, &space, &how);
    let seed_and_budget = (plan.seed, plan.max_evaluations);
    let file = write_tables(&options.out, results, robots, library, seed_and_budget, &settings)?;
    let files = match &options.report {
        ReportIn::ThisProcess => crate::write_report(&file.campaigns, robots, library, &options.out)?,
        ReportIn::Child(program) => report_in_child(program, state.path(), &options.out)?,
    };
    // What the tables (and a report in this process) freed goes back before the summary says
    // the run is complete.
    crate::memory::give_back_freed();
    let summary = RunSummary {
        schema_version: TRIAL_SCHEMA_VERSION,
        campaigns: status.campaigns,
        evaluations: status.evaluations,
        trials: status.trials,
        starts: epoch,
        agents_seen,
        refused_agents: status.refused_agents.clone(),
        wall_s,
    };
    write_atomic(&options.out.join("run-summary.json"), summary.to_json_pretty().as_bytes())?;
    let t = &summary.trials;
    outln!(
        "run: {} done in {wall_s:.0} s -> {}/table3.csv, table3.md, campaigns.json, run-summary.json and {} plots and MCAP files",
        pushoff_proto::count(summary.campaigns, "campaign"),
        options.out.display(),
        files.len()
    );
    outln!("run: trials {t}");
    if t.audited + t.audit_failed > 0 {
        let audit_s = shared.audit_ns.load(Ordering::Relaxed) as f64 * 1e-9;
        outln!(
            "run: the audit re-ran {} of {} accepted outcomes ({:.1} %) in {audit_s:.1} s of the server's time, {:.1} % of the run's {wall_s:.0} s",
            t.audited + t.audit_failed,
            t.completed,
            100.0 * (t.audited + t.audit_failed) as f64 / t.completed.max(1) as f64,
            100.0 * audit_s / wall_s.max(1e-9)
        );
    }
    let shed = &status.shed;
    if shed.queries + shed.lease_requests + shed.outcomes > 0 {
        outln!(
            "run: shed under floods: {} queries answered busy, {} lease requests refused as too fast, {} outcome puts dropped",
            shed.queries,
            shed.lease_requests,
            shed.outcomes
        );
    }
    Ok(summary)
}
