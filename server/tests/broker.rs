//! The trial broker without the network: leases, the first outcome winning, every kind of
//! refusal counted and changing nothing, re-issues on expiry and on a lost agent, and a restart
//! from the journal that loses nothing and ends where an uninterrupted run ends.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::{Arc, Mutex};

use pushoff_proto::secret::LeaseKey;
use pushoff_proto::{
    AgentBuild, JournalEntry, LeaseReply, LeaseRequest, Message as _, RobotFiles, RolloutOutcome, RunPlan, Step,
    TRIAL_SCHEMA_VERSION, Trial, TrialOutcome, keys,
};
use pushoff_server::{AuditVerdict, Broker, BrokerSettings, Journal, LeaseRefusal, OtherBuilds, Refusal, Stopping};
use pushoff_sim::shipped;

/// A journal that keeps its entries in memory, and reads them back as a file journal does
/// (unless `.1`: a journal that keeps nothing to read, so the broker keeps its own copy).
#[derive(Clone, Default)]
struct VecJournal(Arc<Mutex<Vec<JournalEntry>>>, bool);

impl Journal for VecJournal {
    fn append(&mut self, entry: &JournalEntry) -> std::io::Result<()> {
        self.0.lock().unwrap().push(entry.clone());
        Ok(())
    }

    fn reads_back(&self) -> bool {
        !self.1
    }

    fn read_back(&self) -> std::io::Result<Vec<JournalEntry>> {
        Ok(self.0.lock().unwrap().clone())
    }
}

/// A stand-in rollout with a known optimum (phi = 30 deg, 1/k = 0.004).
fn bowl(trial: &Trial) -> RolloutOutcome {
    let c = (trial.phi_deg - 30.0).powi(2) / 100.0 + (1e4 * (trial.inv_k - 0.004)).powi(2);
    RolloutOutcome {
        cost_total: c.min(9999.0),
        pos_error_m: Some(c / 100.0),
        cost_position: Some(c / 100.0),
        contact: true,
        first_contact_s: Some(0.5),
        time_exponent: trial.time_exponent,
        ..RolloutOutcome::failed(&trial.robot, trial.condition, trial.phi_deg, trial.inv_k)
    }
}

fn plan(max_evaluations: u64) -> RunPlan {
    let lib = shipped::library().unwrap();
    RunPlan {
        schema_version: TRIAL_SCHEMA_VERSION,
        robots: vec!["pushbot".into()],
        conditions: vec![lib.skills[1].condition, lib.skills[5].condition],
        seed: 3,
        max_evaluations,
        lease_ms: 1000,
        weights: None,
        time_exponent: None,
    }
}

fn broker(plan: &RunPlan, journal: VecJournal, epoch: u64) -> Broker {
    let lib = shipped::library().unwrap();
    let robot = shipped::robot("pushbot").unwrap();
    let hash = RobotFiles::hash_of(&robot.toml_text, &robot.urdf_text);
    let settings = BrokerSettings { lease_ms: plan.lease_ms, ..BrokerSettings::default() };
    let mut b = Broker::new(plan, &lib, &[(robot.summary(), hash)], settings, Box::new(journal), epoch).unwrap();
    // One key across starts, as a state folder keeps it.
    b.set_lease_key(LeaseKey::from_bytes([7; 32]));
    for agent in ["a1", "a2", "slow", "quick", "other"] {
        b.agent_up(agent);
    }
    b
}

fn request(agent: &str, n: u32) -> LeaseRequest {
    LeaseRequest::new(agent, vec![], n)
}

fn trials(reply: Result<LeaseReply, LeaseRefusal>) -> Vec<Trial> {
    match reply.unwrap() {
        LeaseReply::Trials { trials, .. } => trials,
        LeaseReply::NoWork { .. } => Vec::new(),
    }
}

fn payload(t: &Trial, agent: &str, outcome: RolloutOutcome) -> (String, Vec<u8>) {
    (keys::outcome_key("p", &t.id), TrialOutcome::of(t, agent, outcome).to_json())
}

/// Runs the broker to its end with one agent, telling each leased batch in reverse order.
fn drain(b: &mut Broker, agent: &str, now: &mut u64) {
    while !b.all_done() {
        let batch = trials(b.lease(&request(agent, 64), None, *now));
        assert!(!batch.is_empty(), "work must be queued while campaigns run");
        for t in batch.iter().rev() {
            let (key, bytes) = payload(t, agent, bowl(t));
            b.outcome("p", &key, &bytes).unwrap();
        }
        *now += 10;
    }
}

#[test]
fn both_campaigns_run_at_once_and_end_as_the_offline_optimisation() {
    let plan = plan(40);
    let mut b = broker(&plan, VecJournal::default(), 1);
    // Both copy-and-scale trials are out at once: the campaigns run side by side.
    let first = trials(b.lease(&request("a1", 64), None, 0));
    assert_eq!(first.len(), 2);
    assert!(matches!(b.lease(&request("a2", 8), None, 0).unwrap(), LeaseReply::NoWork { finished: false, .. }));
    for t in &first {
        let (key, bytes) = payload(t, "a1", bowl(t));
        b.outcome("p", &key, &bytes).unwrap();
    }
    let mut now = 10;
    drain(&mut b, "a1", &mut now);
    // Out of order, in batches, through the broker: the same result as the offline engine.
    let lib = shipped::library().unwrap();
    let summary = shipped::robot("pushbot").unwrap().summary();
    let stopping = Stopping { max_evaluations: 40, ..Stopping::default() };
    struct Bowl;
    impl pushoff_server::Evaluator for Bowl {
        fn evaluate(
            &self,
            robot: &str,
            skill: &pushoff_proto::ConditionSkill,
            trials: &[pushoff_server::TrialSpec],
        ) -> Result<Vec<RolloutOutcome>, pushoff_server::CampaignError> {
            Ok(trials
                .iter()
                .map(|t| {
                    bowl(&Trial {
                        id: t.id.clone(),
                        lease: 0,
                        robot: robot.into(),
                        robot_hash: String::new(),
                        condition: skill.condition,
                        skill_revision: 0,
                        phi_deg: t.phi_deg,
                        inv_k: t.inv_k,
                        lease_ms: 0,
                        time_exponent: t.time_exponent,
                        secret: String::new(),
                    })
                })
                .collect())
        }
    }
    let offline: Vec<_> = plan
        .conditions
        .iter()
        .map(|c| {
            let seed = pushoff_proto::campaign_seed(3, &summary.name, c);
            pushoff_server::run_campaign(&summary, lib.get(c).unwrap(), &Bowl, seed, &stopping, &mut |_, _| {}).unwrap()
        })
        .collect();
    assert_eq!(b.results(), offline);
    let s = b.server_status();
    assert_eq!((s.campaigns, s.campaigns_done), (2, 2));
    assert_eq!(s.trials.completed, s.evaluations);
    assert_eq!((s.trials.reissued, s.trials.duplicates, s.trials.lost, s.trials.rejected.total()), (0, 0, 0, 0));
    assert!(matches!(b.lease(&request("a1", 1), None, now).unwrap(), LeaseReply::NoWork { finished: true, .. }));
}

#[test]
fn refused_outcomes_are_counted_by_kind_and_change_nothing() {
    let mut b = broker(&plan(40), VecJournal::default(), 1);
    let t = trials(b.lease(&request("a1", 1), None, 0)).remove(0);
    let before = format!("{:?}", b.campaign(0));
    let (key, good) = payload(&t, "a1", bowl(&t));
    // Malformed: not JSON; another message; a key that names another trial.
    assert!(matches!(b.outcome("p", &key, b"{not json"), Err(Refusal::Malformed { .. })));
    assert!(matches!(b.outcome("p", &key, br#"{"schema_version": 1}"#), Err(Refusal::Malformed { .. })));
    let other_key = key.replace("~0~0", "~0~1");
    assert!(matches!(b.outcome("p", &other_key, &good), Err(Refusal::Malformed { .. })));
    assert!(matches!(b.outcome("p", "p/outcome/x", &good), Err(Refusal::Malformed { .. })));
    // Invalid: a NaN cost (JSON null, or Python's NaN token), an infinite one, another theta.
    let mut nan = bowl(&t);
    nan.cost_total = f64::NAN;
    let (_, nan_bytes) = payload(&t, "a1", nan);
    assert!(matches!(b.outcome("p", &key, &nan_bytes), Err(Refusal::Invalid { .. })));
    let python = String::from_utf8(good.clone()).unwrap().replacen("\"cost_total\":", "\"cost_total\":NaN,\"x\":", 1);
    assert!(matches!(b.outcome("p", &key, python.as_bytes()), Err(Refusal::Invalid { .. })));
    let mut inf = bowl(&t);
    inf.cost_total = f64::INFINITY;
    assert!(matches!(b.outcome("p", &key, &payload(&t, "a1", inf).1), Err(Refusal::Invalid { .. })));
    let mut moved = bowl(&t);
    moved.phi_deg += 1.0;
    assert!(matches!(b.outcome("p", &key, &payload(&t, "a1", moved).1), Err(Refusal::Invalid { .. })));
    // Not leased to it: another agent, or the right agent under another lease number.
    assert!(matches!(b.outcome("p", &key, &payload(&t, "a2", bowl(&t)).1), Err(Refusal::NotLeaseHolder { .. })));
    let stale = Trial { lease: t.lease + 7, ..t.clone() };
    assert!(matches!(b.outcome("p", &key, &payload(&stale, "a1", bowl(&t)).1), Err(Refusal::NotLeaseHolder { .. })));
    // A forger that knows the holder's id and lease number (both are in every reply) but not
    // the lease's secret: refused as not the holder; without any secret: not an outcome at all.
    let forged = Trial { secret: "0123456789abcdef0123456789abcdef".into(), ..t.clone() };
    assert!(matches!(b.outcome("p", &key, &payload(&forged, "a1", bowl(&t)).1), Err(Refusal::NotLeaseHolder { .. })));
    let bare = Trial { secret: String::new(), ..t.clone() };
    let e = b.outcome("p", &key, &payload(&bare, "a1", bowl(&t)).1).unwrap_err();
    assert!(e.to_string().contains("secret"), "{e}");
    // Unknown trial: a generation that does not exist.
    let mut ghost = t.clone();
    ghost.id.generation = 9;
    let (gkey, gbytes) = payload(&ghost, "a1", bowl(&t));
    assert!(matches!(b.outcome("p", &gkey, &gbytes), Err(Refusal::UnknownTrial { .. })));
    assert_eq!(format!("{:?}", b.campaign(0)), before, "no refusal changed the campaign");
    // The good one is accepted once; the second is a duplicate.
    assert!(b.outcome("p", &key, &good).is_ok());
    assert!(matches!(b.outcome("p", &key, &good), Err(Refusal::Duplicate { .. })));
    let c = b.status(0).trials;
    assert_eq!(
        (
            c.completed,
            c.duplicates,
            c.rejected.malformed,
            c.rejected.invalid,
            c.rejected.not_lease_holder,
            c.rejected.unknown_trial
        ),
        (1, 1, 3, 5, 3, 1)
    );
    assert_eq!(b.counters().rejected.malformed, 4, "the key that names no campaign counts apart");
}

#[test]
fn leases_are_refused_for_unknown_robots_and_agents_without_a_token() {
    let mut b = broker(&plan(40), VecJournal::default(), 1);
    let e = b.lease(&request("a1", 4), Some("ballbot"), 0).unwrap_err();
    assert_eq!(e, LeaseRefusal::UnknownRobot { robot: "ballbot".into(), known: "pushbot".into() });
    assert!(e.to_string().contains("no robot ballbot in this run (its robots: pushbot)"), "{e}");
    let only_ballbot = LeaseRequest { robots: vec!["ballbot".into()], ..request("a1", 4) };
    assert!(matches!(b.lease(&only_ballbot, None, 0), Err(LeaseRefusal::NoRobotOfTheRun { .. })));
    let e = b.lease(&request("stranger", 4), None, 0).unwrap_err();
    assert!(e.to_string().contains("stranger holds no liveliness token"), "{e}");
    assert_eq!(b.server_status().leases_refused, 3);
    assert_eq!(b.server_status().leased, 0, "no refusal leased anything");
    // Its token up, the same agent gets trials, each with its own secret; once it is gone, no more.
    b.agent_up("stranger");
    let out = trials(b.lease(&request("stranger", 4), Some("pushbot"), 0));
    assert_eq!(out.len(), 2);
    assert_ne!(out[0].secret, out[1].secret);
    assert_eq!(b.agent_gone("stranger"), 2);
    assert!(matches!(b.lease(&request("stranger", 4), None, 0), Err(LeaseRefusal::NoToken { .. })));
}

#[test]
fn expired_leases_and_lost_agents_give_their_trials_back() {
    let mut b = broker(&plan(40), VecJournal::default(), 1);
    let out = trials(b.lease(&request("slow", 2), None, 0));
    assert_eq!(out.len(), 2);
    assert_eq!(b.expire(999), 0, "not yet");
    assert_eq!(b.expire(1000), 2, "the lease lasted 1000 ms");
    let again = trials(b.lease(&request("quick", 2), None, 1000));
    assert_eq!(again.iter().map(|t| &t.id).collect::<Vec<_>>(), out.iter().map(|t| &t.id).collect::<Vec<_>>());
    assert!(again.iter().zip(&out).all(|(a, o)| a.phi_deg.to_bits() == o.phi_deg.to_bits() && a.lease != o.lease));
    // The slow agent's late outcome, under the lease that ran out, wins while the quick agent
    // holds the trial; then the quick one's is a duplicate.
    let (key, bytes) = payload(&out[0], "slow", bowl(&out[0]));
    b.outcome("p", &key, &bytes).unwrap();
    assert_eq!(b.server_status().leased_by_agent.get("quick"), Some(&1), "its lease of that trial ended");
    let (key, bytes) = payload(&again[0], "quick", bowl(&again[0]));
    assert!(matches!(b.outcome("p", &key, &bytes), Err(Refusal::Duplicate { .. })));
    // A late outcome is still its agent's: under another agent's name, or another lease's
    // number, it is refused.
    let (key, bytes) = payload(&out[1], "quick", bowl(&out[1]));
    assert!(matches!(b.outcome("p", &key, &bytes), Err(Refusal::NotLeaseHolder { .. })));
    let (key, bytes) = payload(&Trial { lease: again[1].lease, ..out[1].clone() }, "slow", bowl(&out[1]));
    assert!(matches!(b.outcome("p", &key, &bytes), Err(Refusal::NotLeaseHolder { .. })));
    // An agent whose token goes away gives its trials back at once, and what it puts after
    // (a link that reconnected) still counts.
    b.agent_up("quick");
    assert_eq!(b.agent_gone("quick"), 1);
    let back = trials(b.lease(&request("other", 8), None, 1000));
    assert!(back.iter().any(|t| t.id == again[1].id));
    let c = b.counters();
    assert_eq!((c.issued, c.reissued), (2 + 2 + back.len() as u64, 2 + 1));
    let (key, bytes) = payload(&again[1], "quick", bowl(&again[1]));
    b.outcome("p", &key, &bytes).unwrap();
    let c = b.counters();
    assert_eq!((c.completed, c.duplicates, c.rejected.not_lease_holder), (2, 1, 2));
}

#[test]
fn a_restart_replays_the_journal_and_ends_where_an_uninterrupted_run_ends() {
    let plan = plan(40);
    let journal = VecJournal::default();
    let mut b = broker(&plan, journal.clone(), 1);
    let mut now = 0;
    // Half a run, a snapshot on the way, then the "kill": leased trials are lost with the process.
    let mut snapshot = None;
    for round in 0..6 {
        for t in trials(b.lease(&request("a1", 64), None, now)) {
            let (key, bytes) = payload(&t, "a1", bowl(&t));
            b.outcome("p", &key, &bytes).unwrap();
        }
        if round == 2 {
            snapshot = Some(b.snapshot());
        }
        now += 10;
    }
    let snapshot = snapshot.unwrap();
    assert!(snapshot.journal_entries > 0);
    let in_hand = trials(b.lease(&request("a1", 3), None, now));
    let accepted = journal.0.lock().unwrap().clone();
    let evaluations: u64 = (0..b.len()).map(|k| b.campaign(k).evaluations()).sum();
    drop(b);

    // Start 2: replay everything, then the agent's outcomes of the trials it had in hand arrive
    // under leases of start 1 (orphans: nobody holds those trials now), then the rest of the run.
    let mut b = broker(&plan, journal.clone(), 2);
    b.replay(accepted.clone());
    assert_eq!(
        (0..b.len()).map(|k| b.campaign(k).evaluations()).sum::<u64>(),
        evaluations,
        "nothing accepted was lost"
    );
    // From the snapshot and the journal entries after it: the same state.
    let mut from_snapshot = broker(&plan, VecJournal::default(), 2);
    let tail = accepted[snapshot.journal_entries as usize..].to_vec();
    from_snapshot.restore(snapshot).unwrap();
    from_snapshot.replay(tail);
    for k in 0..b.len() {
        assert_eq!(format!("{:?}", from_snapshot.campaign(k)), format!("{:?}", b.campaign(k)));
    }
    for t in &in_hand {
        let (key, bytes) = payload(t, "a1", bowl(t));
        b.outcome("p", &key, &bytes).unwrap();
    }
    drain(&mut b, "a1", &mut now);
    let resumed = b.results();

    // The same run without the restart.
    let mut plain = broker(&plan, VecJournal::default(), 1);
    let mut now = 0;
    drain(&mut plain, "a1", &mut now);
    assert_eq!(resumed, plain.results());
    // Every entry accepted before the kill is still in the journal, first.
    let full = journal.0.lock().unwrap().clone();
    assert_eq!(&full[..accepted.len()], &accepted[..]);
}

/// A snapshot taken after any outcome, a restart's first generation included (whose best so far
/// was once infinity, which JSON cannot hold), reads back through JSON as a checked message, and
/// a fresh broker restored from it takes the same snapshot.
#[test]
fn every_snapshot_of_a_run_reads_back_through_json() {
    let plan = plan(40);
    let mut b = broker(&plan, VecJournal::default(), 1);
    let mut now = 0;
    let mut snapshots = 0;
    while !b.all_done() {
        for t in trials(b.lease(&request("a1", 1), None, now)) {
            let (key, bytes) = payload(&t, "a1", bowl(&t));
            b.outcome("p", &key, &bytes).unwrap();
            let snapshot = b.snapshot();
            let back = pushoff_proto::snapshot::StateSnapshot::from_json(&snapshot.to_json())
                .unwrap_or_else(|e| panic!("snapshot {snapshots}: {e}"));
            assert_eq!(back, snapshot);
            if snapshots % 10 == 0 {
                let mut fresh = broker(&plan, VecJournal::default(), 1);
                fresh.restore(back).unwrap_or_else(|e| panic!("snapshot {snapshots}: {e}"));
                assert_eq!(fresh.snapshot(), snapshot, "snapshot {snapshots}");
            }
            snapshots += 1;
        }
        now += 10;
    }
    assert!(snapshots >= 80, "{snapshots}");
}

/// A plan with the time exponent tuned: every trial carries one in the plan's range, an outcome
/// that does not echo it (an older agent that ran the robot's own) is refused by name, and the
/// echoing one is accepted.
#[test]
fn a_time_exponent_travels_in_trials_and_an_outcome_must_echo_it() {
    let tuned = RunPlan { time_exponent: Some([0.25, 1.75]), weights: Some([3000.0, 0.01, 1.0]), ..plan(40) };
    let mut b = broker(&tuned, VecJournal::default(), 1);
    let t = trials(b.lease(&request("a1", 1), None, 0)).remove(0);
    // Copy-and-scale runs at the robot's own exponent (0.5), inside the range.
    assert_eq!(t.time_exponent, Some(0.5));
    let (key, _) = payload(&t, "a1", bowl(&t));
    let without = RolloutOutcome { time_exponent: None, ..bowl(&t) };
    match b.outcome("p", &key, &payload(&t, "a1", without).1) {
        Err(Refusal::Invalid { why, .. }) => assert!(why.contains("time_exponent"), "{why}"),
        other => panic!("{other:?}"),
    }
    let echoed = RolloutOutcome { time_exponent: t.time_exponent, ..bowl(&t) };
    assert!(b.outcome("p", &key, &payload(&t, "a1", echoed).1).is_ok());
    // The step after it, the design (a fifth of the 40-evaluation budget), then the first
    // CMA-ES generation: each trial's exponent in the range.
    let case = t.id.campaign_id().clone();
    let design: Vec<Trial> =
        trials(b.lease(&request("a1", 64), None, 1)).into_iter().filter(|d| *d.id.campaign_id() == case).collect();
    assert_eq!(design.len(), 8, "{design:?}");
    assert!(design.iter().all(|d| d.id.step() == Step::Design), "{design:?}");
    for d in &design {
        let echoed = RolloutOutcome { time_exponent: d.time_exponent, ..bowl(d) };
        let (key, bytes) = payload(d, "a1", echoed);
        assert!(b.outcome("p", &key, &bytes).is_ok());
    }
    let next = trials(b.lease(&request("a1", 64), None, 2));
    let run0: Vec<&Trial> =
        next.iter().filter(|n| *n.id.campaign_id() == case && n.id.step() == Step::Run(0)).collect();
    assert_eq!(run0.len(), 7, "4 + floor(3 ln 3) for three parameters");
    for step in [&design, &next] {
        assert!(step.iter().all(|t| t.time_exponent.is_some_and(|e| (0.25..=1.75).contains(&e))), "{step:?}");
    }
    assert!(run0.iter().any(|t| t.time_exponent != Some(0.5)), "the exponent is searched: {run0:?}");
    assert!(design.iter().any(|t| t.time_exponent != Some(0.5)), "the design spans the exponent: {design:?}");
}

/// The state folder's snapshot: written as the versioned message, read back equal; one written
/// before the version (no `schema_version`) is read as version 1; a torn or inconsistent one is
/// refused by what is wrong, and a broker refusing it keeps its own state.
#[test]
fn the_state_folder_keeps_a_versioned_snapshot_and_refuses_a_broken_one() {
    let plan = plan(40);
    let mut b = broker(&plan, VecJournal::default(), 1);
    for t in trials(b.lease(&request("a1", 8), None, 0)) {
        let (key, bytes) = payload(&t, "a1", bowl(&t));
        b.outcome("p", &key, &bytes).unwrap();
    }
    let snapshot = b.snapshot();
    let dir = tempfile::tempdir().unwrap();
    let state = pushoff_server::StateDir::open(dir.path()).unwrap();
    state.save_snapshot(&snapshot).unwrap();
    assert_eq!(state.snapshot().unwrap().as_ref(), Some(&snapshot));
    let path = dir.path().join("snapshot.json");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("{\"schema_version\":2,"), "{}", &text[..40]);
    // Version 1 (before the audit's counters) still reads, and so does one without a version.
    let v1 = pushoff_proto::snapshot::StateSnapshot { schema_version: 1, ..snapshot.clone() };
    std::fs::write(&path, text.replacen("\"schema_version\":2,", "\"schema_version\":1,", 1)).unwrap();
    assert_eq!(state.snapshot().unwrap().as_ref(), Some(&v1));
    std::fs::write(&path, text.replacen("\"schema_version\":2,", "", 1)).unwrap();
    assert_eq!(state.snapshot().unwrap().as_ref(), Some(&v1), "an unversioned snapshot reads as version 1");
    std::fs::write(&path, &text[..text.len() / 2]).unwrap();
    let torn = state.snapshot().unwrap_err().to_string();
    assert!(torn.contains("snapshot.json"), "{torn}");
    std::fs::write(&path, text.replacen("\"schema_version\":2,", "\"schema_version\":9,", 1)).unwrap();
    let newer = state.snapshot().unwrap_err().to_string();
    assert!(newer.contains("schema_version 9"), "{newer}");
    let mut wrong = snapshot.clone();
    wrong.counters.pop();
    let before = b.snapshot();
    let e = b.restore(wrong).unwrap_err().to_string();
    assert!(e.contains("counters"), "{e}");
    let mut swapped = snapshot.clone();
    swapped.campaigns.swap(0, 1);
    swapped.counters.swap(0, 1);
    swapped.completed.swap(0, 1);
    let e = b.restore(swapped).unwrap_err().to_string();
    assert!(e.contains("another order"), "{e}");
    assert_eq!(b.snapshot(), before, "a refused snapshot changes nothing");
}

/// The audit: a forging agent whose made-up costs were told to the campaigns (and moved them on)
/// is caught when one of its outcomes is checked, refused from then on, every outcome it gave is
/// taken back and the campaigns run again from the journal without them; the run then ends as
/// an honest run ends, and a restart from the journal ends there too.
#[test]
fn a_forger_caught_by_an_audit_is_refused_and_the_run_ends_as_an_honest_one() {
    // The rewind reads the journal back (a file journal), or goes over the broker's own copy.
    forger_caught(&VecJournal::default());
    forger_caught(&VecJournal(Arc::default(), true));
}

fn forger_caught(journal: &VecJournal) {
    let plan = plan(40);
    let audited = BrokerSettings { lease_ms: plan.lease_ms, audit_fraction: 1.0, ..BrokerSettings::default() };
    let lib = shipped::library().unwrap();
    let robot = shipped::robot("pushbot").unwrap();
    let hash = RobotFiles::hash_of(&robot.toml_text, &robot.urdf_text);
    let mut b =
        Broker::new(&plan, &lib, &[(robot.summary(), hash.clone())], audited, Box::new(journal.clone()), 1).unwrap();
    b.set_lease_key(LeaseKey::from_bytes([7; 32]));
    b.agent_up("honest");
    b.agent_up("forger");
    // What a rollout really gives, as the server's own rerun sees it.
    let rerun = |o: &RolloutOutcome| {
        bowl(&Trial {
            id: "pushbot/walking-0-45/run0/0/0".parse().unwrap(),
            lease: 0,
            robot: o.robot.clone(),
            robot_hash: String::new(),
            condition: o.condition,
            skill_revision: 0,
            phi_deg: o.phi_deg,
            inv_k: o.inv_k,
            lease_ms: 0,
            time_exponent: o.time_exponent,
            secret: String::new(),
        })
    };
    // The forger and the honest agent share the work for a while; the audits are answered late,
    // after the forger's costs have moved the campaigns on.
    let mut jobs = Vec::new();
    let mut now = 0;
    for round in 0..8 {
        for (agent, n) in [("forger", 3), ("honest", 64)] {
            for t in trials(b.lease(&request(agent, n), None, now)) {
                let mut o = bowl(&t);
                if agent == "forger" {
                    o.cost_total = (o.cost_total * 0.5 + f64::from(round)).min(9999.0);
                }
                let (key, bytes) = payload(&t, agent, o);
                if let Some(job) = b.outcome("p", &key, &bytes).unwrap().audit {
                    jobs.push(job);
                }
            }
        }
        now += 10;
    }
    assert!(jobs.iter().filter(|j| j.outcome.agent == "forger").count() >= 3, "the forger gave outcomes");
    assert_eq!(b.audits_outstanding(), jobs.len() as u64);
    let forged_told = b.counters().completed;
    let mut caught = 0;
    for job in &jobs {
        match b.audited(job, &rerun(&job.outcome.outcome)).unwrap() {
            AuditVerdict::Caught { agent, retracted, .. } => {
                assert_eq!(agent, "forger");
                assert!(retracted >= 3, "its outcomes, and those of the steps they led to, are taken back");
                caught += 1;
            }
            AuditVerdict::Agrees => assert_eq!(job.outcome.agent, "honest"),
            AuditVerdict::AlreadyRefused => assert_eq!(job.outcome.agent, "forger"),
        }
    }
    assert_eq!(caught, 1, "caught once, then refused");
    assert_eq!(b.audits_outstanding(), 0);
    let s = b.server_status();
    assert_eq!(s.refused_agents, vec!["forger".to_owned()]);
    assert_eq!(s.trials.audit_failed, 1);
    assert_eq!(s.trials.completed + s.trials.retracted, forged_told);
    // Refused from now on: no lease, no outcome.
    assert!(matches!(b.lease(&request("forger", 4), None, now), Err(LeaseRefusal::RefusedAgent { .. })));
    let t = trials(b.lease(&request("honest", 1), None, now)).remove(0);
    let forged = TrialOutcome {
        schema_version: TRIAL_SCHEMA_VERSION,
        trial: t.id.clone(),
        lease: t.lease,
        agent: "forger".into(),
        secret: t.secret.clone(),
        outcome: bowl(&t),
    };
    let e = b.outcome("p", &keys::outcome_key("p", &t.id), &forged.to_json()).unwrap_err();
    assert!(matches!(e, Refusal::RefusedAgent { .. } | Refusal::NotLeaseHolder { .. }), "{e}");
    let (key, bytes) = payload(&t, "honest", bowl(&t));
    b.outcome("p", &key, &bytes).unwrap();
    // The honest agent finishes the run (its audits answered as they come): the results are an
    // honest run's.
    while !b.all_done() {
        for t in trials(b.lease(&request("honest", 64), None, now)) {
            let (key, bytes) = payload(&t, "honest", bowl(&t));
            if let Some(job) = b.outcome("p", &key, &bytes).unwrap().audit {
                assert_eq!(b.audited(&job, &rerun(&job.outcome.outcome)).unwrap(), AuditVerdict::Agrees);
            }
        }
        now += 10;
    }
    let mut honest = broker(&plan, VecJournal::default(), 1);
    drain(&mut honest, "a1", &mut 0);
    assert_eq!(format!("{:?}", b.results()), format!("{:?}", honest.results()), "the run ends as an honest run");
    assert_eq!(b.counters().lost, 0);
    // A restart from the journal (the forger's outcomes, then its refusal, in it) ends there too:
    // the restarted broker appends to the same journal, as a server to its state folder's file.
    let entries = journal.0.lock().unwrap().clone();
    let mut again = broker(&plan, journal.clone(), 2);
    again.replay(entries);
    assert!(again.all_done());
    assert_eq!(format!("{:?}", again.results()), format!("{:?}", honest.results()));
    assert_eq!(again.refused_agents(), vec!["forger".to_owned()]);
}

/// Bounds: an outcome payload over 64 KiB is refused unread; one agent holds at most 256 trials
/// at once however many it asks for, and others still get work.
#[test]
fn payloads_and_leases_per_agent_are_bounded() {
    let lib = shipped::library().unwrap();
    let plan = RunPlan { conditions: lib.skills.iter().map(|s| s.condition).collect(), ..plan(240) };
    let mut b = broker(&plan, VecJournal::default(), 1);
    let mut held = Vec::new();
    for _ in 0..6 {
        held.extend(trials(b.lease(&request("a1", 64), None, 0)));
    }
    // Copy-and-scale first: each campaign's one trial; then their designs, as they close.
    for t in held.drain(..) {
        let (key, bytes) = payload(&t, "a1", bowl(&t));
        b.outcome("p", &key, &bytes).unwrap();
    }
    for _ in 0..8 {
        held.extend(trials(b.lease(&request("a1", 64), None, 0)));
    }
    assert_eq!(held.len(), pushoff_proto::MAX_LEASED_PER_AGENT, "one agent holds at most the cap");
    assert!(!trials(b.lease(&request("a2", 64), None, 0)).is_empty(), "another agent still gets work");
    let t = &held[0];
    let (key, mut bytes) = payload(t, "a1", bowl(t));
    bytes.resize(pushoff_proto::MAX_TRIAL_PAYLOAD_BYTES + 1, b' ');
    let e = b.outcome("p", &key, &bytes).unwrap_err().to_string();
    assert!(e.contains("65537 bytes, more than the 65536 accepted"), "{e}");
    let (key, bytes) = payload(t, "a1", bowl(t));
    b.outcome("p", &key, &bytes).unwrap();
}

#[test]
fn agents_of_another_build_are_audited_more_or_refused_by_option() {
    let plan = plan(40);
    let lib = shipped::library().unwrap();
    let robot = shipped::robot("pushbot").unwrap();
    let hash = RobotFiles::hash_of(&robot.toml_text, &robot.urdf_text);
    let make = |other_builds| {
        let settings =
            BrokerSettings { lease_ms: plan.lease_ms, audit_fraction: 0.0, other_builds, ..BrokerSettings::default() };
        let mut b =
            Broker::new(&plan, &lib, &[(robot.summary(), hash.clone())], settings, Box::new(VecJournal::default()), 1)
                .unwrap();
        b.set_lease_key(LeaseKey::from_bytes([7; 32]));
        for agent in ["same", "newer", "silent"] {
            b.agent_up(agent);
        }
        b
    };
    let newer = |n| LeaseRequest {
        build: Some(AgentBuild { version: "9.9.9".into(), target: AgentBuild::this().target }),
        ..request("newer", n)
    };
    let silent = |n| LeaseRequest { schema_version: 2, build: None, ..request("silent", n) };
    // Audit every outcome of another build (or of none), none of this build's.
    let mut b = make(OtherBuilds::Audit(1.0));
    let mut drawn = std::collections::BTreeMap::<&str, (usize, usize)>::new();
    let mut now = 0;
    while !b.all_done() {
        for (agent, req) in [("same", request("same", 2)), ("newer", newer(2)), ("silent", silent(2))] {
            for t in trials(b.lease(&req, None, now)) {
                let (key, bytes) = payload(&t, agent, bowl(&t));
                let a = b.outcome("p", &key, &bytes).unwrap();
                let e = drawn.entry(agent).or_default();
                e.0 += 1;
                e.1 += usize::from(a.audit.is_some());
            }
        }
        now += 10;
    }
    let (same, newer_n, silent_n) = (drawn["same"], drawn["newer"], drawn["silent"]);
    assert!(same.0 > 0 && newer_n.0 > 0 && silent_n.0 > 0, "{drawn:?}");
    assert_eq!(same.1, 0, "this build's outcomes are audited at the run's rate (0 here): {drawn:?}");
    assert_eq!(newer_n.1, newer_n.0, "another build's at the other-build rate (1 here): {drawn:?}");
    assert_eq!(silent_n.1, silent_n.0, "a request without a build counts as another build: {drawn:?}");
    // Refused by option: an error naming both builds; this build still leases.
    let mut b = make(OtherBuilds::Refuse);
    let e = b.lease(&newer(1), None, 0).unwrap_err().to_string();
    let ours = AgentBuild::this().to_string();
    assert!(e.contains("runs build 9.9.9 ") && e.contains(&ours) && e.contains("refuses other builds"), "{e}");
    let e = b.lease(&silent(1), None, 0).unwrap_err().to_string();
    assert!(e.contains("runs build unstated"), "{e}");
    assert_eq!(b.server_status().leases_refused, 2);
    assert_eq!(trials(b.lease(&request("same", 2), None, 0)).len(), 2);
    // The option's spellings.
    assert_eq!("refuse".parse::<OtherBuilds>(), Ok(OtherBuilds::Refuse));
    assert_eq!("0.5".parse::<OtherBuilds>(), Ok(OtherBuilds::Audit(0.5)));
    for bad in ["1.5", "NaN", "-0.1", "audit"] {
        assert!(bad.parse::<OtherBuilds>().is_err(), "{bad}");
    }
}

#[test]
fn an_agent_that_floods_lease_requests_is_told_to_slow_down_and_others_are_not() {
    let plan = plan(40);
    let mut b = broker(&plan, VecJournal::default(), 1);
    let rate = pushoff_proto::MAX_LEASE_REQUESTS_PER_AGENT_PER_S;
    // A second's worth at once is answered (work or no work), then an error naming the rate.
    let answered = (0..rate + 500).filter(|_| b.lease(&request("a1", 1), None, 5).is_ok()).count();
    assert_eq!(answered, rate as usize);
    let e = b.lease(&request("a1", 1), None, 5).unwrap_err().to_string();
    assert!(e.contains("agent a1 asks for leases faster than 1000 per second"), "{e}");
    // Another agent is not slowed; the flooder gets its rate back as time passes.
    assert!(b.lease(&request("a2", 1), None, 5).is_ok());
    assert!(b.lease(&request("a1", 1), None, 6).is_ok());
    assert!(b.lease(&request("a1", 1), None, 6).is_err());
    let status = b.server_status();
    assert_eq!(status.shed.lease_requests, 502);
    assert_eq!(status.leases_refused, 502);
    // Ids without a token are refused before they cost a bucket.
    for i in 0..100 {
        assert!(b.lease(&request(&format!("nobody{i}"), 1), None, 7).is_err());
    }
    assert_eq!(b.server_status().shed.lease_requests, 502);
}
