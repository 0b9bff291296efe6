//! The trial broker: every campaign of a run as [`Campaign`] state machines behind one queue of
//! trials, leased to agents and told their outcomes (`DESIGN.md` sections 7 and 8). This is the
//! network evaluator behind the campaign engine, without the network: the Zenoh service
//! ([`crate::run`]) feeds it lease requests, outcome payloads, liveliness changes and the time.
//!
//! - Every campaign runs at once: the queue holds the pending trials of all of them, so agents
//!   never idle while one campaign waits for the last candidate of a generation.
//! - A lease request gets up to `max_trials` queued trials of the robots it names, each under a
//!   new lease with a deadline; a trial past its deadline, or leased to an agent whose liveliness
//!   token went away, goes back to the front of the queue (a re-issue keeps its id and theta).
//! - The first outcome per trial wins, under the trial's current lease or an earlier one (late,
//!   after its lease ran out or went back with its agent's token); a second is a duplicate; an
//!   outcome for a trial the broker does not know, without the secret of a lease of the trial
//!   to its agent, with a payload that does not decode, or with impossible values is refused;
//!   each is counted and changes nothing. An outcome is journaled (written and synced) before
//!   the campaign is told.
//! - A trial handed out more than `max_reissues` times closes its generation early when enough
//!   of it is in (the dropped trials count as lost); in a healthy run that never happens, so the
//!   result equals the offline optimisation's.
//!
//! Time is passed in (milliseconds on the caller's monotonic clock), so tests drive it.

use std::collections::{BTreeSet, HashMap, VecDeque};

use pushoff_proto::secret::LeaseKey;
use pushoff_proto::snapshot::{STATE_SNAPSHOT_SCHEMA_VERSION, StateSnapshot};
use pushoff_proto::{
    AgentBuild, CampaignId, CampaignResult, CampaignStatus, ConditionSkill, JournalEntry, LeaseReply, LeaseRequest,
    Message as _, ProtoError, RejectCounts, RobotSummary, RolloutOutcome, RunPlan, ServerStatus, SkillLibrary,
    TRIAL_SCHEMA_VERSION, Trial, TrialCounters, TrialId, TrialOutcome, keys,
};

use crate::campaign::{Campaign, CampaignError, ParameterSpace, Stopping, Told, TrialSpec};

/// Settings of the broker.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrokerSettings {
    /// How long a lease lasts, ms.
    pub lease_ms: u64,
    /// Hand-outs of one trial beyond which its generation may close without it.
    pub max_reissues: u32,
    /// Share of a generation that must be in to close it early.
    pub early_close_fraction: f64,
    /// What a lease request without work is told to wait, ms.
    pub retry_after_ms: u64,
    /// Share of accepted outcomes the server runs again itself to check the agent's word (0: no
    /// audit). Which ones is drawn under the lease key, so no agent can tell.
    pub audit_fraction: f64,
    /// What the broker does with an agent whose lease request names another build than the
    /// server's, or none.
    pub other_builds: OtherBuilds,
}

/// What the broker does with agents of another build than the server's (their rollouts may
/// differ honestly in the last bits, so an audit may find them out of tolerance).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OtherBuilds {
    /// Lease to them, and audit this share of their accepted outcomes (the larger of it and
    /// the run's audit fraction).
    Audit(f64),
    /// Refuse their lease requests.
    Refuse,
}

/// The share of an agent of another build's outcomes `pushoff-server run` audits unless told
/// otherwise (`--other-builds`).
pub const DEFAULT_OTHER_BUILD_AUDIT: f64 = 0.25;

impl std::str::FromStr for OtherBuilds {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        if s == "refuse" {
            return Ok(OtherBuilds::Refuse);
        }
        match s.parse::<f64>() {
            Ok(f) if (0.0..=1.0).contains(&f) => Ok(OtherBuilds::Audit(f)),
            _ => Err(format!("{s:?} is neither `refuse` nor a share of outcomes to audit from 0 to 1")),
        }
    }
}

impl std::fmt::Display for OtherBuilds {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OtherBuilds::Audit(share) => write!(f, "{share}"),
            OtherBuilds::Refuse => f.write_str("refuse"),
        }
    }
}

impl Default for BrokerSettings {
    fn default() -> Self {
        BrokerSettings {
            lease_ms: 60_000,
            max_reissues: 3,
            early_close_fraction: 0.85,
            retry_after_ms: 250,
            audit_fraction: 0.0,
            other_builds: OtherBuilds::Audit(DEFAULT_OTHER_BUILD_AUDIT),
        }
    }
}

/// Relative tolerance of an audit: the agent's costs and the server's rerun's must agree to this
/// share of the larger (and 1e-9 absolute), their flags exactly. Rollouts of one build are
/// deterministic, so an honest agent of the same build agrees to the last bit.
pub const AUDIT_TOLERANCE: f64 = 1e-6;

/// The share of accepted outcomes `pushoff-server run` audits unless told otherwise (`--audit`).
pub const DEFAULT_AUDIT: f64 = 0.02;

/// Why an outcome was refused (each kind has its counter in [`RejectCounts`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Refusal {
    /// Not a trial outcome.
    #[error("malformed outcome on {key}: {cause}")]
    Malformed {
        /// The key it came on (cut at 200 characters).
        key: String,
        /// What is wrong.
        cause: ProtoError,
    },
    /// A decoded outcome with impossible values, or values that are not its trial's.
    #[error("invalid outcome for {trial}: {why}")]
    Invalid {
        /// The trial.
        trial: String,
        /// What is wrong.
        why: String,
    },
    /// A trial the broker does not know (or whose step closed without it).
    #[error("outcome for unknown trial {trial}")]
    UnknownTrial {
        /// The trial.
        trial: String,
    },
    /// Without the secret of a lease of the trial to the agent (another agent's id, another
    /// lease number, a made-up secret).
    #[error(
        "outcome for {trial} from {agent} under lease {lease}, which was not leased to it (or not with the lease's secret)"
    )]
    NotLeaseHolder {
        /// The trial.
        trial: String,
        /// The agent.
        agent: String,
        /// The lease it named.
        lease: u64,
    },
    /// A second outcome for a trial (ignored; the first one won).
    #[error("duplicate outcome for {trial} from {agent}")]
    Duplicate {
        /// The trial.
        trial: String,
        /// The agent.
        agent: String,
    },
    /// From an agent the server refuses since an audit caught it.
    #[error("outcome for {trial} from {agent}, which is refused since an audit caught it")]
    RefusedAgent {
        /// The trial.
        trial: String,
        /// The agent.
        agent: String,
    },
    /// The journal could not be written: the outcome is not accepted (the agent's trial will be
    /// re-issued when its lease ends).
    #[error("journal: {0}")]
    Journal(String),
}

/// Why a lease request was refused (answered with an error; counted in
/// [`ServerStatus::leases_refused`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LeaseRefusal {
    /// The lease key names a robot the run does not have.
    #[error("no robot {robot} in this run (its robots: {known})")]
    UnknownRobot {
        /// The robot asked for.
        robot: String,
        /// The run's robots, comma-separated.
        known: String,
    },
    /// The request's `robots` name none of the run's.
    #[error("the agent runs {asked}, none of this run's robots ({known})")]
    NoRobotOfTheRun {
        /// The request's robots, comma-separated.
        asked: String,
        /// The run's robots, comma-separated.
        known: String,
    },
    /// The agent was caught by an audit and is refused from then on.
    #[error("agent {agent} is refused: {reason}")]
    RefusedAgent {
        /// The agent id.
        agent: String,
        /// What the audit found.
        reason: String,
    },
    /// The agent asks for leases faster than one agent may.
    #[error("agent {agent} asks for leases faster than {rate} per second: ask again after a pause")]
    TooFast {
        /// The agent id.
        agent: String,
        /// The most lease requests per second one agent may make.
        rate: u32,
    },
    /// The agent runs another build than the server's, and the server refuses other builds.
    #[error(
        "agent {agent} runs build {build}, not this server's {ours}, and this server refuses other builds (run --other-builds refuse)"
    )]
    OtherBuild {
        /// The agent id.
        agent: String,
        /// The build it named (`unstated` when it named none).
        build: String,
        /// The server's build.
        ours: String,
    },
    /// The agent named holds no liveliness token the server sees.
    #[error(
        "agent {agent} holds no liveliness token: declare {{prefix}}/agent/{agent} before leasing (a just-declared token may take a moment to reach the server: ask again)"
    )]
    NoToken {
        /// The agent id of the request.
        agent: String,
    },
}

/// What an accepted outcome did.
#[derive(Debug, Clone, PartialEq)]
pub struct Accepted {
    /// The campaign's index.
    pub campaign: usize,
    /// Whether it closed its campaign's step.
    pub step_closed: bool,
    /// Whether the campaign's best outcome improved.
    pub improved: bool,
    /// Whether the campaign is now done.
    pub done: bool,
    /// The outcome drawn for an audit: run it again and give the result to [`Broker::audited`].
    pub audit: Option<AuditJob>,
}

/// An accepted outcome to check: the server runs its trial again and compares.
#[derive(Debug, Clone, PartialEq)]
pub struct AuditJob {
    /// The campaign's index.
    pub campaign: usize,
    /// The outcome as the agent gave it.
    pub outcome: TrialOutcome,
}

/// What an audit found.
#[derive(Debug, Clone, PartialEq)]
pub enum AuditVerdict {
    /// The agent's outcome agrees with the rerun.
    Agrees,
    /// It does not: the agent is refused from now on and its outcomes taken back.
    Caught {
        /// The agent.
        agent: String,
        /// What differed.
        reason: String,
        /// Accepted outcomes taken back (its own, and those of steps run again).
        retracted: u64,
    },
    /// Its agent was refused already (by an earlier audit).
    AlreadyRefused,
}

/// Whether an agent's outcome and the server's rerun of its trial agree: flags exactly, costs to
/// [`AUDIT_TOLERANCE`]. `None` when they do, else what differs.
pub fn audit_difference(said: &RolloutOutcome, rerun: &RolloutOutcome) -> Option<String> {
    let close = |a: f64, b: f64| (a - b).abs() <= AUDIT_TOLERANCE * a.abs().max(b.abs()) + 1e-9;
    let close_opt = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) => close(a, b),
        (None, None) => true,
        _ => false,
    };
    let flags = |o: &RolloutOutcome| (o.contact, o.blew_up, o.fell);
    if flags(said) != flags(rerun) {
        return Some(format!(
            "the agent said contact/blew_up/fell {:?}, the server's rerun gives {:?}",
            flags(said),
            flags(rerun)
        ));
    }
    let pairs = [
        ("cost_total", Some(said.cost_total), Some(rerun.cost_total)),
        ("cost_position", said.cost_position, rerun.cost_position),
        ("cost_angle", said.cost_angle, rerun.cost_angle),
        ("cost_heading", said.cost_heading, rerun.cost_heading),
        ("impulse_n_s", Some(said.impulse_n_s), Some(rerun.impulse_n_s)),
    ];
    pairs
        .iter()
        .find(|(_, a, b)| !close_opt(*a, *b))
        .map(|(name, a, b)| format!("the agent said {name} {a:?}, the server's rerun gives {b:?}"))
}

/// Where accepted outcomes and early closes are written before they take effect.
pub trait Journal: Send {
    /// Appends and syncs an entry.
    fn append(&mut self, entry: &JournalEntry) -> std::io::Result<()>;

    /// Whether [`Journal::read_back`] gives the entries back (a rewind needs them); when not,
    /// the broker keeps its own copy in memory. A file journal reads its file, so a run's
    /// memory does not grow with its outcomes.
    fn reads_back(&self) -> bool {
        false
    }

    /// Every entry appended so far, earlier starts' included, read back from where the journal
    /// keeps them.
    fn read_back(&self) -> std::io::Result<Vec<JournalEntry>> {
        Err(std::io::Error::new(std::io::ErrorKind::Unsupported, "this journal keeps no entries to read back"))
    }
}

/// A journal that keeps nothing (a run without a state folder).
#[derive(Debug, Default)]
pub struct NoJournal;

impl Journal for NoJournal {
    fn append(&mut self, _entry: &JournalEntry) -> std::io::Result<()> {
        Ok(())
    }
}

#[derive(Debug, Clone, PartialEq)]
struct LeaseInfo {
    lease: u64,
    agent: String,
    deadline_ms: u64,
    /// Whether the agent said it runs the server's build.
    same_build: bool,
}

/// The accepted trials of one campaign: a bit per index for each step and generation, so a
/// run's memory grows with its generations, not with its outcomes.
#[derive(Debug, Default)]
struct Completed {
    bits: HashMap<(pushoff_proto::Step, u64), Vec<u64>>,
}

impl Completed {
    fn insert(&mut self, id: &TrialId) {
        let words = self.bits.entry((id.step(), id.generation)).or_default();
        let (word, bit) = (id.index / 64, 1u64 << (id.index % 64));
        if words.len() <= word {
            words.resize(word + 1, 0);
        }
        words[word] |= bit;
    }

    fn contains(&self, id: &TrialId) -> bool {
        self.bits
            .get(&(id.step(), id.generation))
            .and_then(|words| words.get(id.index / 64))
            .is_some_and(|w| w & (1u64 << (id.index % 64)) != 0)
    }

    fn clear(&mut self) {
        self.bits.clear();
    }

    /// How many trials were accepted (counted from the bits: only a rewind asks).
    fn len(&self) -> usize {
        self.bits.values().flatten().map(|w| w.count_ones() as usize).sum()
    }

    /// Every accepted trial, in order, of `campaign` (the slot's).
    fn trials(&self, campaign: &CampaignId) -> Vec<TrialId> {
        let mut v: Vec<TrialId> = self
            .bits
            .iter()
            .flat_map(|(&(step, generation), words)| {
                words.iter().enumerate().flat_map(move |(w, &word)| {
                    (0..64).filter(move |b| word & (1u64 << b) != 0).map(move |b| (step, generation, w * 64 + b))
                })
            })
            .map(|(step, generation, index)| TrialId::new(campaign.step(step), generation, index))
            .collect();
        v.sort();
        v
    }
}

/// One campaign of the run.
#[derive(Debug)]
struct Slot {
    campaign: Campaign,
    skill: ConditionSkill,
    robot_hash: String,
    counters: TrialCounters,
    /// Accepted trials (the campaign is the slot's: no string per trial).
    completed: Completed,
}

/// The broker.
pub struct Broker {
    settings: BrokerSettings,
    plan: RunPlan,
    skill_revision: u64,
    slots: Vec<Slot>,
    by_name: HashMap<CampaignId, usize>,
    queue: VecDeque<TrialId>,
    specs: HashMap<TrialId, TrialSpec>,
    leases: HashMap<TrialId, LeaseInfo>,
    handouts: HashMap<TrialId, u32>,
    /// Lease ids are `epoch << 32 | n`, so a restarted server numbers its leases apart from an
    /// earlier start's; an outcome under any lease of its trial that the server signed (in this
    /// start or an earlier one) is accepted while the trial is pending.
    epoch: u64,
    next_lease: u64,
    unattributed: TrialCounters,
    agents: BTreeSet<String>,
    agents_seen: BTreeSet<String>,
    journal: Box<dyn Journal>,
    journal_entries: u64,
    lease_key: LeaseKey,
    leases_refused: u64,
    /// Each agent's lease requests ([`pushoff_proto::MAX_LEASE_REQUESTS_PER_AGENT_PER_S`]),
    /// for agents with a token (so the map is as large as the agents up).
    lease_rates: std::collections::BTreeMap<String, crate::limits::TokenBucket>,
    lease_requests_shed: u64,
    /// Every campaign as it started, to run again from the journal without a refused agent.
    initial: Vec<Campaign>,
    /// Accepted outcomes, early closes and refusals of agents of the run, in journal order
    /// (earlier starts included), when the journal cannot read them back.
    history: Vec<JournalEntry>,
    /// Whether the journal reads its entries back (then `history` stays empty).
    reads_back: bool,
    /// Agents refused since an audit caught them, with why.
    refused: std::collections::BTreeMap<String, String>,
    /// Audit jobs handed out and not yet answered (this start's).
    audits_outstanding: u64,
}

impl std::fmt::Debug for Broker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Broker")
            .field("campaigns", &self.slots.len())
            .field("queued", &self.queue.len())
            .field("leased", &self.leases.len())
            .field("epoch", &self.epoch)
            .finish_non_exhaustive()
    }
}

fn cut(key: &str) -> String {
    key.chars().take(pushoff_proto::MAX_QUOTED_KEY_CHARS).collect()
}

impl Broker {
    /// A broker for `plan`: one campaign per (robot, condition), robots in plan order and
    /// conditions in plan order, each campaign seeded [`pushoff_proto::campaign_seed`] of the
    /// plan's seed and its case (as the offline optimisation seeds them). `robots` gives each plan robot's summary and files hash;
    /// `epoch` numbers this start of the server on its state folder (1 for the first).
    pub fn new(
        plan: &RunPlan,
        library: &SkillLibrary,
        robots: &[(RobotSummary, String)],
        settings: BrokerSettings,
        journal: Box<dyn Journal>,
        epoch: u64,
    ) -> Result<Broker, ProtoError> {
        // A journal that reads its entries back keeps the history (a file); otherwise the
        // broker keeps a copy.
        let reads_back = journal.reads_back();
        let mut slots = Vec::new();
        let stopping = Stopping::with_budget(plan.max_evaluations);
        let space = ParameterSpace::of_plan(plan.weights, plan.time_exponent);
        for name in &plan.robots {
            let (summary, hash) = robots.iter().find(|(r, _)| &r.name == name).ok_or_else(|| ProtoError::Unknown {
                what: "robot",
                name: name.clone(),
                known: robots.iter().map(|r| r.0.name.clone()).collect::<Vec<_>>().join(", "),
            })?;
            for condition in &plan.conditions {
                let skill = library.get(condition).ok_or_else(|| ProtoError::Unknown {
                    what: "condition",
                    name: condition.name(),
                    known: library.skills.iter().map(|s| s.condition.name()).collect::<Vec<_>>().join(", "),
                })?;
                let seed = pushoff_proto::campaign_seed(plan.seed, name, condition);
                let campaign = Campaign::in_space(summary, skill, seed, &stopping, space)?;
                slots.push(Slot {
                    campaign,
                    skill: skill.clone(),
                    robot_hash: hash.clone(),
                    counters: TrialCounters::default(),
                    completed: Completed::default(),
                });
            }
        }
        let by_name = slots.iter().enumerate().map(|(i, s)| (s.campaign.id().clone(), i)).collect();
        let initial = slots.iter().map(|s| s.campaign.clone()).collect();
        let mut b = Broker {
            settings,
            plan: plan.clone(),
            skill_revision: 0,
            slots,
            by_name,
            queue: VecDeque::new(),
            specs: HashMap::new(),
            leases: HashMap::new(),
            handouts: HashMap::new(),
            epoch,
            next_lease: 1,
            unattributed: TrialCounters::default(),
            agents: BTreeSet::new(),
            agents_seen: BTreeSet::new(),
            journal,
            journal_entries: 0,
            lease_key: LeaseKey::random()?,
            leases_refused: 0,
            lease_rates: std::collections::BTreeMap::new(),
            lease_requests_shed: 0,
            initial,
            history: Vec::new(),
            reads_back,
            refused: std::collections::BTreeMap::new(),
            audits_outstanding: 0,
        };
        b.refill();
        Ok(b)
    }

    /// Counts a lease request refused before the broker saw it (too large, not decodable).
    pub fn lease_refused_unread(&mut self) {
        self.leases_refused += 1;
    }

    /// Makes lease secrets with `key` from now on (a server keeps its key in its state folder,
    /// so that it still knows the secrets of an earlier start's leases). A new broker has a
    /// random key.
    pub fn set_lease_key(&mut self, key: LeaseKey) {
        self.lease_key = key;
    }

    /// The run's plan.
    pub fn plan(&self) -> &RunPlan {
        &self.plan
    }

    /// Takes a snapshot's state (campaigns, counters, accepted trials), then the journal
    /// entries after it are replayed with [`Broker::replay`].
    /// Nothing changes unless the whole snapshot is taken.
    pub fn restore(&mut self, snapshot: StateSnapshot) -> Result<(), ProtoError> {
        snapshot.validate()?;
        if snapshot.campaigns.len() != self.slots.len() {
            return Err(ProtoError::Inconsistent {
                what: "snapshot",
                field: "campaigns",
                why: "are not the run plan's (another run's state folder?)",
            });
        }
        let mut campaigns = Vec::with_capacity(self.slots.len());
        for (slot, c) in self.slots.iter().zip(snapshot.campaigns) {
            if *slot.campaign.id() != c.name {
                return Err(ProtoError::Inconsistent {
                    what: "snapshot",
                    field: "campaigns",
                    why: "are in another order than the run plan's",
                });
            }
            let name = c.name.to_string();
            campaigns.push(Campaign::from_state(c).map_err(|e| e.within(format!("snapshot campaign {name}")))?);
        }
        let parts = campaigns.into_iter().zip(snapshot.counters).zip(snapshot.completed);
        for (slot, ((campaign, counters), completed)) in self.slots.iter_mut().zip(parts) {
            slot.campaign = campaign;
            slot.counters = counters;
            slot.completed = Completed::default();
            for id in &completed {
                slot.completed.insert(id);
            }
        }
        self.unattributed = snapshot.unattributed;
        self.agents_seen = snapshot.agents_seen.into_iter().collect();
        self.journal_entries = snapshot.journal_entries;
        self.queue.clear();
        self.specs.clear();
        self.refill();
        Ok(())
    }

    /// Replays journal entries written by an earlier start (without writing them again): the
    /// accepted outcomes are told, the early closes done. An entry that no longer applies is
    /// skipped with a warning.
    pub fn replay(&mut self, entries: impl IntoIterator<Item = JournalEntry>) {
        for entry in entries {
            self.journal_entries += 1;
            self.keep(entry.clone());
            match entry {
                JournalEntry::Outcome { outcome } => {
                    if self.refused.contains_key(&outcome.agent) {
                        continue;
                    }
                    if let Some(k) = self.retell(&outcome) {
                        self.slots[k].counters.completed += 1;
                    }
                }
                JournalEntry::Close { campaign } => self.reclose(&campaign),
                JournalEntry::RefuseAgent { agent, reason } => {
                    self.refused.insert(agent, reason);
                    if let Err(e) = self.rewind() {
                        tracing::error!("a refused agent's outcomes could not be taken back: reading the journal: {e}");
                    }
                }
            }
        }
        self.queue.clear();
        self.specs.clear();
        self.refill();
    }

    /// Remembers journal entries a snapshot already holds (written before it): the campaigns are
    /// not told again, but a later rewind runs them, and their refused agents stay refused.
    pub fn remember(&mut self, entries: impl IntoIterator<Item = JournalEntry>) {
        for entry in entries {
            if let JournalEntry::RefuseAgent { agent, reason } = &entry {
                self.refused.insert(agent.clone(), reason.clone());
            }
            self.keep(entry);
        }
    }

    /// Tells a journaled outcome to its campaign again (a replay, a rewind) when it still
    /// applies: its trial pending with the outcome's theta. Returns the campaign's index.
    fn retell(&mut self, outcome: &TrialOutcome) -> Option<usize> {
        let id = &outcome.trial;
        let Some(&k) = self.by_name.get(id.campaign_id()) else {
            tracing::warn!(trial = %id, "journal entry for a campaign not in the plan, skipped");
            return None;
        };
        let slot = &mut self.slots[k];
        let o = &outcome.outcome;
        if !slot.campaign.pending().iter().any(|s| s.id == *id && not_its_trial(s, o).is_none()) {
            tracing::debug!(trial = %id, "journal entry no longer applies, skipped");
            return None;
        }
        match slot.campaign.tell(id, o.clone()) {
            Ok(_) => {
                slot.completed.insert(id);
                Some(k)
            }
            Err(e) => {
                tracing::warn!("journal entry no longer applies, skipped: {e}");
                None
            }
        }
    }

    fn reclose(&mut self, campaign: &str) {
        if let Some(&k) = self.by_name.get(campaign)
            && let Err(e) = self.slots[k].campaign.close_step(0.0)
        {
            tracing::warn!("journaled close no longer applies, skipped: {e}");
        }
    }

    /// Runs every campaign again from its start over the history without the refused agents'
    /// outcomes: what an honest run would have told them so far. Outcomes no longer told are
    /// counted as taken back; leases of trials no longer pending, and the refused agents'
    /// leases, end (not counted as lost: their trials are issued again, or are no longer
    /// wanted); the queue is made again.
    fn rewind(&mut self) -> std::io::Result<()> {
        let history = if self.reads_back {
            // The journal's entries so far (a torn last line is no entry).
            let mut entries = self.journal.read_back()?;
            entries.truncate(usize::try_from(self.journal_entries).unwrap_or(usize::MAX));
            entries
        } else {
            std::mem::take(&mut self.history)
        };
        let before: Vec<usize> = self.slots.iter().map(|s| s.completed.len()).collect();
        for (slot, start) in self.slots.iter_mut().zip(&self.initial) {
            slot.campaign = start.clone();
            slot.completed.clear();
        }
        for entry in &history {
            match entry {
                JournalEntry::Outcome { outcome } if !self.refused.contains_key(&outcome.agent) => {
                    self.retell(outcome);
                }
                JournalEntry::Close { campaign } => self.reclose(campaign),
                _ => {}
            }
        }
        if !self.reads_back {
            self.history = history;
        }
        for (slot, n) in self.slots.iter_mut().zip(before) {
            let taken = (n as u64).saturating_sub(slot.completed.len() as u64);
            slot.counters.retracted += taken;
            slot.counters.completed = slot.counters.completed.saturating_sub(taken);
        }
        let pending: HashMap<TrialId, TrialSpec> =
            self.slots.iter_mut().flat_map(|s| s.campaign.pending()).map(|p| (p.id.clone(), p)).collect();
        let refused = &self.refused;
        let specs = &self.specs;
        self.leases.retain(|id, l| {
            !refused.contains_key(&l.agent) && specs.get(id).is_some_and(|s| pending.get(id) == Some(s))
        });
        let leases = &self.leases;
        self.specs.retain(|id, _| leases.contains_key(id));
        self.handouts.retain(|id, _| leases.contains_key(id));
        self.queue.clear();
        self.refill();
        Ok(())
    }

    /// Keeps a journal entry for a rewind when the journal cannot read it back.
    fn keep(&mut self, entry: JournalEntry) {
        if !self.reads_back {
            self.history.push(entry);
        }
    }

    /// Whether the accepted outcome of `trial` is drawn for an audit (`same_build`: from an
    /// agent that said it runs the server's build). One draw per trial, so an outcome drawn at
    /// the run's fraction is drawn at any larger one.
    fn drawn_for_audit(&self, trial: &TrialId, same_build: bool) -> bool {
        let f = match self.settings.other_builds {
            OtherBuilds::Audit(other) if !same_build => other.max(self.settings.audit_fraction),
            _ => self.settings.audit_fraction,
        };
        f > 0.0 && self.lease_key.draw(&format!("audit\n{trial}")) < f
    }

    /// Takes the server's rerun of an audited outcome: when it agrees, counted; when it does not,
    /// the agent is refused from now on (journaled), every outcome it gave in the run is taken
    /// back and the campaigns run again from the journal without them.
    pub fn audited(&mut self, job: &AuditJob, rerun: &RolloutOutcome) -> Result<AuditVerdict, Refusal> {
        self.audits_outstanding = self.audits_outstanding.saturating_sub(1);
        let agent = &job.outcome.agent;
        if self.refused.contains_key(agent) {
            return Ok(AuditVerdict::AlreadyRefused);
        }
        let Some(why) = audit_difference(&job.outcome.outcome, rerun) else {
            self.slots[job.campaign].counters.audited += 1;
            return Ok(AuditVerdict::Agrees);
        };
        self.slots[job.campaign].counters.audit_failed += 1;
        let reason = format!("the audit of {}: {why}", job.outcome.trial);
        let retracted = self.refuse_agent(agent, &reason)?;
        Ok(AuditVerdict::Caught { agent: agent.clone(), reason, retracted })
    }

    /// Refuses `agent` from now on (journaled first) and takes back its outcomes; returns how
    /// many accepted outcomes were taken back.
    pub fn refuse_agent(&mut self, agent: &str, reason: &str) -> Result<u64, Refusal> {
        let entry = JournalEntry::RefuseAgent { agent: agent.to_owned(), reason: reason.to_owned() };
        self.journal.append(&entry).map_err(|e| Refusal::Journal(e.to_string()))?;
        self.journal_entries += 1;
        self.keep(entry);
        self.refused.insert(agent.to_owned(), reason.to_owned());
        let before = self.counters().retracted;
        self.rewind().map_err(|e| Refusal::Journal(format!("reading the journal back for a rewind: {e}")))?;
        Ok(self.counters().retracted - before)
    }

    /// An audit job that will not be answered (the auditor is gone).
    pub fn audit_abandoned(&mut self, job: &AuditJob) {
        tracing::warn!(trial = %job.outcome.trial, "an audit was not run");
        self.audits_outstanding = self.audits_outstanding.saturating_sub(1);
    }

    /// Audit jobs handed out (with accepted outcomes) and not yet answered.
    pub fn audits_outstanding(&self) -> u64 {
        self.audits_outstanding
    }

    /// Agents refused since an audit caught them.
    pub fn refused_agents(&self) -> Vec<String> {
        self.refused.keys().cloned().collect()
    }

    /// What a snapshot keeps now.
    pub fn snapshot(&self) -> StateSnapshot {
        StateSnapshot {
            schema_version: STATE_SNAPSHOT_SCHEMA_VERSION,
            journal_entries: self.journal_entries,
            campaigns: self.slots.iter().map(|s| s.campaign.to_state()).collect(),
            counters: self.slots.iter().map(|s| s.counters).collect(),
            completed: self.slots.iter().map(|s| s.completed.trials(s.campaign.id())).collect(),
            unattributed: self.unattributed,
            agents_seen: self.agents_seen.iter().cloned().collect(),
        }
    }

    /// Puts every pending trial of every campaign that is neither queued, leased nor done in
    /// the queue.
    fn refill(&mut self) {
        for slot in &mut self.slots {
            if slot.campaign.is_done() {
                continue;
            }
            for spec in slot.campaign.pending() {
                if self.specs.contains_key(&spec.id) || slot.completed.contains(&spec.id) {
                    continue;
                }
                self.queue.push_back(spec.id.clone());
                self.specs.insert(spec.id.clone(), spec);
            }
        }
    }

    /// Hands out up to `request.max_trials` queued trials of the robots the request and the key
    /// allow (`key_robot`: the robot of the lease key, `None` for `*`), each with its lease's
    /// secret. Refused (and counted) for a robot not in the run, a request that names none of
    /// its robots, or an agent whose liveliness token the server does not see.
    pub fn lease(
        &mut self,
        request: &LeaseRequest,
        key_robot: Option<&str>,
        now_ms: u64,
    ) -> Result<LeaseReply, LeaseRefusal> {
        let known = || self.plan.robots.join(", ");
        let refusal = if let Some(r) = key_robot.filter(|r| !self.plan.robots.iter().any(|p| p == r)) {
            Some(LeaseRefusal::UnknownRobot { robot: r.to_owned(), known: known() })
        } else if !request.robots.is_empty() && !request.robots.iter().any(|r| self.plan.robots.contains(r)) {
            Some(LeaseRefusal::NoRobotOfTheRun { asked: request.robots.join(", "), known: known() })
        } else if let Some(reason) = self.refused.get(&request.agent) {
            Some(LeaseRefusal::RefusedAgent { agent: request.agent.clone(), reason: reason.clone() })
        } else if !self.agents.contains(&request.agent) {
            Some(LeaseRefusal::NoToken { agent: request.agent.clone() })
        } else if !self
            .lease_rates
            .entry(request.agent.clone())
            .or_insert_with(|| {
                crate::limits::TokenBucket::new(pushoff_proto::MAX_LEASE_REQUESTS_PER_AGENT_PER_S, now_ms)
            })
            .take(now_ms)
        {
            self.lease_requests_shed += 1;
            Some(LeaseRefusal::TooFast {
                agent: request.agent.clone(),
                rate: pushoff_proto::MAX_LEASE_REQUESTS_PER_AGENT_PER_S,
            })
        } else if self.settings.other_builds == OtherBuilds::Refuse && !same_build(request) {
            Some(LeaseRefusal::OtherBuild {
                agent: request.agent.clone(),
                build: request.build.as_ref().map_or_else(|| "unstated".to_owned(), ToString::to_string),
                ours: AgentBuild::this().to_string(),
            })
        } else {
            None
        };
        if let Some(r) = refusal {
            self.leases_refused += 1;
            return Err(r);
        }
        self.agent_seen(&request.agent);
        // No agent hoards the queue: it holds at most MAX_LEASED_PER_AGENT trials at once.
        let held = self.leases.values().filter(|l| l.agent == request.agent).count();
        let room = pushoff_proto::MAX_LEASED_PER_AGENT.saturating_sub(held);
        let max_trials = (request.max_trials as usize).min(room);
        let wanted = |robot: &str| {
            key_robot.is_none_or(|k| k == robot)
                && (request.robots.is_empty() || request.robots.iter().any(|r| r == robot))
        };
        let mut trials = Vec::new();
        let mut kept = VecDeque::with_capacity(self.queue.len());
        while let Some(id) = self.queue.pop_front() {
            if trials.len() >= max_trials || !wanted(id.robot().as_str()) {
                kept.push_back(id);
                continue;
            }
            let Some(spec) = self.specs.get(&id) else { continue };
            let Some(&k) = self.by_name.get(id.campaign_id()) else { continue };
            let slot = &mut self.slots[k];
            let lease = self.epoch << 32 | self.next_lease;
            self.next_lease += 1;
            let n = self.handouts.entry(id.clone()).or_default();
            *n += 1;
            slot.counters.issued += 1;
            if *n > 1 {
                slot.counters.reissued += 1;
            }
            self.leases.insert(
                id.clone(),
                LeaseInfo {
                    lease,
                    agent: request.agent.clone(),
                    deadline_ms: now_ms + self.settings.lease_ms,
                    same_build: same_build(request),
                },
            );
            trials.push(Trial {
                id: id.clone(),
                lease,
                robot: id.robot().to_string(),
                robot_hash: slot.robot_hash.clone(),
                condition: slot.campaign.condition,
                skill_revision: self.skill_revision,
                phi_deg: spec.phi_deg,
                inv_k: spec.inv_k,
                lease_ms: self.settings.lease_ms,
                time_exponent: spec.time_exponent,
                secret: self.lease_key.secret(lease, &id, &request.agent),
            });
        }
        self.queue = kept;
        Ok(if trials.is_empty() {
            LeaseReply::NoWork {
                schema_version: TRIAL_SCHEMA_VERSION,
                retry_after_ms: self.settings.retry_after_ms,
                finished: self.all_done() && self.audits_outstanding == 0,
            }
        } else {
            LeaseReply::Trials { schema_version: TRIAL_SCHEMA_VERSION, trials }
        })
    }

    /// Counts a refusal on its campaign (or as unattributed).
    fn count(&mut self, campaign: Option<usize>, f: impl FnOnce(&mut TrialCounters)) {
        match campaign {
            Some(k) => f(&mut self.slots[k].counters),
            None => f(&mut self.unattributed),
        }
    }

    /// Takes an outcome put on `key`: accepted (journaled, then told), or refused and counted.
    pub fn outcome(&mut self, prefix: &str, key: &str, payload: &[u8]) -> Result<Accepted, Refusal> {
        let limit = pushoff_proto::MAX_TRIAL_PAYLOAD_BYTES;
        if payload.len() > limit {
            self.count(None, |c| c.rejected.malformed += 1);
            let cause = ProtoError::TooLarge { what: "trial outcome", bytes: payload.len(), limit };
            return Err(Refusal::Malformed { key: cut(key), cause });
        }
        let key_trial = match keys::parse_outcome_key(prefix, key) {
            Ok(trial) => trial,
            Err(cause) => {
                self.count(None, |c| c.rejected.malformed += 1);
                return Err(Refusal::Malformed { key: cut(key), cause });
            }
        };
        let by_key = self.by_name.get(key_trial.campaign_id()).copied();
        let t = match TrialOutcome::from_json(payload) {
            Ok(t) => t,
            Err(cause) => {
                let invalid = !matches!(cause, ProtoError::Json { .. } | ProtoError::SchemaVersion { .. })
                    || (matches!(cause, ProtoError::Json { .. }) && non_finite_number(payload));
                if invalid {
                    self.count(by_key, |c| c.rejected.invalid += 1);
                    return Err(Refusal::Invalid { trial: cut(key), why: cause.to_string() });
                }
                self.count(by_key, |c| c.rejected.malformed += 1);
                return Err(Refusal::Malformed { key: cut(key), cause });
            }
        };
        let id = t.trial.clone();
        if id != key_trial {
            self.count(by_key, |c| c.rejected.malformed += 1);
            let cause = ProtoError::Inconsistent {
                what: "trial outcome",
                field: "trial",
                why: "is not the trial its key names",
            };
            return Err(Refusal::Malformed { key: cut(key), cause });
        }
        let Some(&k) = self.by_name.get(id.campaign_id()) else {
            self.count(None, |c| c.rejected.unknown_trial += 1);
            return Err(Refusal::UnknownTrial { trial: id.to_string() });
        };
        self.agent_seen(&t.agent);
        if self.refused.contains_key(&t.agent) {
            self.slots[k].counters.rejected.refused_agent += 1;
            return Err(Refusal::RefusedAgent { trial: id.to_string(), agent: t.agent });
        }
        if self.slots[k].completed.contains(&id) {
            self.slots[k].counters.duplicates += 1;
            return Err(Refusal::Duplicate { trial: id.to_string(), agent: t.agent });
        }
        if !self.slots[k].campaign.is_pending(&id) {
            self.slots[k].counters.rejected.unknown_trial += 1;
            return Err(Refusal::UnknownTrial { trial: id.to_string() });
        }
        // The secret proves that this server (this start or an earlier one: the key is the state
        // folder's) leased this trial to this agent under this lease. Such an outcome of a
        // pending trial wins whether the lease is still held, ran out, went back with the agent's
        // token or is held by another agent now: the first outcome of a trial wins.
        let signed = self.lease_key.verify(&t.secret, t.lease, &id, &t.agent);
        if !signed {
            self.slots[k].counters.rejected.not_lease_holder += 1;
            return Err(Refusal::NotLeaseHolder { trial: id.to_string(), agent: t.agent, lease: t.lease });
        }
        // Only a lease still held says its agent's build; any other (a late outcome, an earlier
        // start's) is audited as another build's.
        let from_same_build = self.leases.get(&id).is_some_and(|l| l.lease == t.lease && l.same_build);
        if let Some(why) = self.specs.get(&id).and_then(|spec| not_its_trial(spec, &t.outcome)) {
            self.slots[k].counters.rejected.invalid += 1;
            return Err(Refusal::Invalid { trial: id.to_string(), why: why.into() });
        }
        self.accept(k, t, from_same_build)
    }

    fn accept(&mut self, k: usize, t: TrialOutcome, same_build: bool) -> Result<Accepted, Refusal> {
        let id = t.trial.clone();
        let outcome = t.outcome.clone();
        let audit = self.drawn_for_audit(&id, same_build).then(|| AuditJob { campaign: k, outcome: t.clone() });
        self.audits_outstanding += u64::from(audit.is_some());
        let entry = JournalEntry::Outcome { outcome: Box::new(t) };
        self.journal.append(&entry).map_err(|e| Refusal::Journal(e.to_string()))?;
        self.journal_entries += 1;
        self.keep(entry);
        let slot = &mut self.slots[k];
        let told = slot.campaign.tell(&id, outcome).map_err(|e: CampaignError| {
            // Checked above: a pending trial of this campaign, of its robot and condition.
            Refusal::Invalid { trial: id.to_string(), why: e.to_string() }
        })?;
        slot.completed.insert(&id);
        slot.counters.completed += 1;
        self.leases.remove(&id);
        self.specs.remove(&id);
        self.handouts.remove(&id);
        let (step_closed, improved) = match told {
            Told::Stored => (false, false),
            Told::StepClosed { improved } => (true, improved),
        };
        if step_closed {
            self.drop_stale();
            self.refill();
        }
        Ok(Accepted { campaign: k, step_closed, improved, done: self.slots[k].campaign.is_done(), audit })
    }

    /// Forgets queued and leased trials whose step closed without them (counted as lost).
    fn drop_stale(&mut self) {
        let stale: Vec<TrialId> = self
            .specs
            .keys()
            .filter(|id| self.by_name.get(id.campaign_id()).is_some_and(|&k| !self.slots[k].campaign.is_pending(id)))
            .cloned()
            .collect();
        for id in stale {
            if let Some(&k) = self.by_name.get(id.campaign_id()) {
                self.slots[k].counters.lost += 1;
            }
            self.specs.remove(&id);
            self.leases.remove(&id);
            self.handouts.remove(&id);
            self.queue.retain(|q| q != &id);
        }
    }

    /// Puts the trials of expired leases back at the front of the queue; then closes early a
    /// generation whose trial was handed out more than `max_reissues` times, if enough of it is
    /// in. Returns the number of trials put back.
    pub fn expire(&mut self, now_ms: u64) -> usize {
        let n = self.give_back(|l| l.deadline_ms <= now_ms);
        self.close_poisoned();
        n
    }

    /// Ends the leases `which` selects and puts their trials at the front of the queue, in the
    /// order they were handed out. Returns how many.
    fn give_back(&mut self, which: impl Fn(&LeaseInfo) -> bool) -> usize {
        let mut back: Vec<(u64, TrialId)> =
            self.leases.iter().filter(|(_, l)| which(l)).map(|(id, l)| (l.lease, id.clone())).collect();
        back.sort();
        for (_, id) in back.iter().rev() {
            self.leases.remove(id);
            self.queue.push_front(id.clone());
        }
        back.len()
    }

    fn close_poisoned(&mut self) {
        let max = self.settings.max_reissues;
        let poisoned: BTreeSet<usize> = self
            .handouts
            .iter()
            .filter(|(id, n)| **n > max && !self.leases.contains_key(*id))
            .filter_map(|(id, _)| self.by_name.get(id.campaign_id()).copied())
            .collect();
        for k in poisoned {
            let name = self.slots[k].campaign.id().to_string();
            let mut probe = self.slots[k].campaign.clone();
            if !matches!(probe.close_step(self.settings.early_close_fraction), Ok(true)) {
                continue;
            }
            let entry = JournalEntry::Close { campaign: name.clone() };
            if let Err(e) = self.journal.append(&entry) {
                tracing::error!(campaign = %name, "cannot journal an early close: {e}");
                continue;
            }
            self.journal_entries += 1;
            self.keep(entry);
            self.slots[k].campaign = probe;
            tracing::warn!(campaign = %name, "closed a generation early: a trial failed {max} times");
            self.drop_stale();
            self.refill();
        }
    }

    /// An agent's liveliness token appeared.
    pub fn agent_up(&mut self, agent: &str) {
        self.agents.insert(agent.to_owned());
        self.agent_seen(agent);
    }

    fn agent_seen(&mut self, agent: &str) {
        if !self.agents_seen.contains(agent) {
            self.agents_seen.insert(agent.to_owned());
        }
    }

    /// An agent's liveliness token disappeared: its leased trials go back to the front of the
    /// queue at once. Returns how many.
    pub fn agent_gone(&mut self, agent: &str) -> usize {
        self.agents.remove(agent);
        self.lease_rates.remove(agent);
        self.give_back(|l| l.agent == agent)
    }

    /// Number of campaigns.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// True when the run has no campaign.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// True when every campaign has stopped.
    pub fn all_done(&self) -> bool {
        self.slots.iter().all(|s| s.campaign.is_done())
    }

    /// Campaign `k`.
    pub fn campaign(&self, k: usize) -> &Campaign {
        &self.slots[k].campaign
    }

    /// The status of campaign `k`.
    pub fn status(&self, k: usize) -> CampaignStatus {
        let s = &self.slots[k];
        let c = &s.campaign;
        crate::service::campaign_status(
            &c.robot.name,
            &c.condition,
            (c.generations(), c.evaluations(), c.max_evaluations()),
            c.best(),
            c.is_done(),
            s.counters,
        )
    }

    /// Every campaign's status, in run order.
    pub fn statuses(&self) -> Vec<CampaignStatus> {
        (0..self.len()).map(|k| self.status(k)).collect()
    }

    /// The counters of all campaigns together, refusals that named none included.
    pub fn counters(&self) -> TrialCounters {
        let mut total = self.unattributed;
        for s in &self.slots {
            total.add(&s.counters);
        }
        total
    }

    /// The run as a whole.
    pub fn server_status(&self) -> ServerStatus {
        ServerStatus {
            schema_version: pushoff_proto::SERVER_STATUS_SCHEMA_VERSION,
            campaigns: self.slots.len() as u64,
            campaigns_done: self.slots.iter().filter(|s| s.campaign.is_done()).count() as u64,
            evaluations: self.slots.iter().map(|s| s.campaign.evaluations()).sum(),
            agents: self.agents.iter().cloned().collect(),
            queued: self.queue.len() as u64,
            leased: self.leases.len() as u64,
            leased_by_agent: self.leases.values().fold(std::collections::BTreeMap::new(), |mut m, l| {
                *m.entry(l.agent.clone()).or_default() += 1;
                m
            }),
            trials: self.counters(),
            leases_refused: self.leases_refused,
            refused_agents: self.refused_agents(),
            shed: pushoff_proto::ShedCounts { lease_requests: self.lease_requests_shed, ..Default::default() },
        }
    }

    /// Agents seen during the run (this start and those before, from the snapshot).
    pub fn agents_seen(&self) -> Vec<String> {
        self.agents_seen.iter().cloned().collect()
    }

    /// The results of the finished campaigns, in run order.
    pub fn results(&self) -> Vec<CampaignResult> {
        self.slots.iter().filter(|s| s.campaign.is_done()).filter_map(|s| s.campaign.result()).collect()
    }

    /// The skill of campaign `k`.
    pub fn skill(&self, k: usize) -> &ConditionSkill {
        &self.slots[k].skill
    }

    /// Refusals counted so far, over all campaigns.
    pub fn rejected(&self) -> RejectCounts {
        self.counters().rejected
    }
}

/// Why `o` is not the outcome of the trial `spec` (another theta or time exponent, to the bit),
/// or `None` when it is.
fn not_its_trial(spec: &TrialSpec, o: &RolloutOutcome) -> Option<&'static str> {
    if spec.time_exponent.map(f64::to_bits) != o.time_exponent.map(f64::to_bits) {
        Some("its time_exponent is not the trial's")
    } else if spec.phi_deg.to_bits() != o.phi_deg.to_bits() || spec.inv_k.to_bits() != o.inv_k.to_bits() {
        Some("its theta is not the trial's")
    } else {
        None
    }
}

/// Whether a payload that did not decode carries a number JSON cannot hold: a `NaN` or
/// `Infinity` token (as Python's `json.dumps` writes them) or a `null` cost (as serde writes
/// NaN): an impossible value rather than a malformed message.
fn non_finite_number(payload: &[u8]) -> bool {
    let text = String::from_utf8_lossy(payload);
    let mut in_string = false;
    let mut escaped = false;
    let mut outside = String::with_capacity(text.len());
    for c in text.chars() {
        if in_string {
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
            continue;
        }
        if c == '"' {
            in_string = true;
            outside.push(' ');
        } else {
            outside.push(c);
        }
    }
    if outside.contains("NaN") || outside.contains("Infinity") {
        return true;
    }
    serde_json::from_slice::<serde_json::Value>(payload)
        .is_ok_and(|v| v.pointer("/outcome/cost_total").is_some_and(serde_json::Value::is_null))
}

/// Whether a lease request says it comes from the server's own build.
fn same_build(request: &LeaseRequest) -> bool {
    request.build.as_ref().is_some_and(|b| *b == AgentBuild::this())
}

#[cfg(test)]
mod tests {
    use super::Completed;
    use pushoff_proto::{CampaignId, Step, TrialId};

    #[test]
    fn accepted_trials_are_kept_a_bit_each_and_listed_in_order() {
        let campaign: CampaignId = "pushbot/walking-0-45".parse().unwrap_or_else(|e| panic!("{e}"));
        let id = |step, generation, index| TrialId::new(campaign.step(step), generation, index);
        let mut c = Completed::default();
        let ids = [
            id(Step::Run(1), 0, 130),
            id(Step::Design, 0, 3),
            id(Step::Run(0), 2, 0),
            id(Step::Run(0), 2, 63),
            id(Step::Run(0), 2, 64),
        ];
        for t in &ids {
            c.insert(t);
        }
        c.insert(&ids[0]);
        assert_eq!(c.len(), 5, "an insert of a trial already there counts once");
        assert!(ids.iter().all(|t| c.contains(t)));
        for t in [
            id(Step::Run(1), 0, 2),
            id(Step::Run(0), 1, 0),
            id(Step::Run(0), 2, 65),
            id(Step::Run(2), 0, 130),
            id(Step::Design, 1, 3),
        ] {
            assert!(!c.contains(&t), "{t} was never accepted");
        }
        let mut sorted = ids.to_vec();
        sorted.sort();
        assert_eq!(c.trials(&campaign), sorted);
        c.clear();
        assert_eq!(c.len(), 0);
        assert!(c.trials(&campaign).is_empty() && !c.contains(&ids[1]));
    }
}
