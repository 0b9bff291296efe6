//! Benchmark: campaign throughput through Zenoh agents against the local-thread evaluator, the
//! per-trial protocol overhead, and the broker's own ceiling. Targets (DESIGN.md section 10):
//! with as many agents as cores, at least 90 % of the local-thread throughput; per-trial network
//! overhead under 1 % of a Ballbot rollout. Prints a table. Run with
//! `cargo bench -p pushoff-tests --bench agents` (it takes a few minutes).
//!
//! - Throughput: four Ballbot campaigns (60 rollouts each, seeded as `optimize` seeds them) run
//!   by the local evaluator (rayon on every core), then by `pushoff-server run`'s service in this
//!   process with 1, 2 and 4 agents (each its own Zenoh session over TCP loopback, one worker).
//! - Overhead: what the agents spent talking to the server per trial (the lease request that
//!   brought the trial, the skill look-up, the outcome put) against their rollout time.
//! - Ceiling: 64 agent sessions whose rollout is a fixed 5 ms wait, against a run that never
//!   ends; trials per second the one server hands out and takes back.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use pushoff_proto::net::CommonArgs;
use pushoff_proto::{
    LeaseReply, LeaseRequest, Message as _, RolloutOutcome, RunPlan, TRIAL_SCHEMA_VERSION, TrialOutcome, keys,
};
use pushoff_server::run::{RunOptions, run};
use pushoff_server::{BrokerSettings, LocalEvaluator, StateDir, Stopping, run_campaign};
use pushoff_sim::agent::{AgentOptions, start_agent};
use pushoff_sim::{Robot, shipped};
use zenoh::Wait;

type Error = Box<dyn std::error::Error>;

const MAX_EVALS: u64 = 60;

fn net(listen: &str) -> CommonArgs {
    CommonArgs { listen: vec![listen.into()], mode: Some("router".into()), ..CommonArgs::default() }
}

fn client(endpoint: &str) -> CommonArgs {
    CommonArgs { connect: vec![endpoint.into()], mode: Some("client".into()), ..CommonArgs::default() }
}

fn plan(robots: &[&str], conditions: Vec<pushoff_proto::Condition>, max_evaluations: u64) -> RunPlan {
    RunPlan {
        schema_version: TRIAL_SCHEMA_VERSION,
        robots: robots.iter().map(|r| (*r).to_owned()).collect(),
        conditions,
        seed: 1,
        max_evaluations,
        lease_ms: 60_000,
        weights: None,
        time_exponent: None,
    }
}

/// One distributed run with `n` agents: (rollouts, wall s, protocol us, rollout us).
fn distributed(n: usize, plan: &RunPlan, robot: &Robot) -> Result<(u64, f64, u64, u64), Error> {
    let lib = shipped::library()?;
    let dir = tempfile::tempdir()?;
    let port = pushoff_proto::net::free_local_port()?;
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let options = RunOptions {
        net: net(&endpoint),
        out: dir.path().join("out"),
        local_agents: 0,
        exit_when_done: true,
        settings: BrokerSettings::default(),
        snapshot_every: Duration::from_secs(2),
        live: None,
        max_queries_per_s: pushoff_proto::DEFAULT_MAX_QUERIES_PER_S,
        max_outcomes_per_s: pushoff_proto::DEFAULT_MAX_OUTCOMES_PER_S,
        report: pushoff_server::run::ReportIn::ThisProcess,
    };
    let state = StateDir::open(&dir.path().join("state"))?;
    let stop = Arc::new(AtomicBool::new(false));
    let (plan2, robots) = (plan.clone(), vec![robot.clone()]);
    let server =
        std::thread::spawn(move || run(&plan2, &lib, robots, &state, &options, &stop).map_err(|e| e.to_string()));
    let agents_stop = Arc::new(AtomicBool::new(false));
    let agents: Vec<_> = (0..n)
        .map(|k| {
            let options = AgentOptions {
                net: client(&endpoint),
                id: format!("bench-{k}"),
                robots: Vec::new(),
                workers: 1,
                local: vec![robot.clone()],
                live: None,
                approaches: Default::default(),
            };
            start_agent(options, agents_stop.clone())
        })
        .collect::<Result<_, _>>()?;
    let report = server.join().map_err(|_| "the server thread panicked")??;
    agents_stop.store(true, Ordering::SeqCst);
    let (mut protocol, mut rollout) = (0, 0);
    for a in agents {
        protocol += a.stats.protocol_us.load(Ordering::Relaxed);
        rollout += a.stats.rollout_us.load(Ordering::Relaxed);
        a.join();
    }
    let summary = report.summary.ok_or("the run did not finish")?;
    Ok((summary.evaluations, summary.wall_s, protocol, rollout))
}

/// A fake agent: leases, waits `work`, puts a valid outcome, until `stop`. The costs fall with
/// every outcome any fake agent puts (`done`), so no campaign stalls and stops.
fn fake_agent(endpoint: &str, id: &str, work: Duration, stop: &AtomicBool, done: &AtomicU64) -> Result<(), Error> {
    let session = client(endpoint).open_waiting()?;
    let request = LeaseRequest::new(id, vec![], 1);
    let lease_key = keys::lease_key("pushoff", "*");
    // A lease needs the agent's liveliness token.
    let _token =
        session.liveliness().declare_token(keys::agent_key("pushoff", id)).wait().map_err(|e| e.to_string())?;
    while !stop.load(Ordering::Relaxed) {
        let replies = session
            .get(&lease_key)
            .payload(request.to_json())
            .timeout(Duration::from_secs(2))
            .wait()
            .map_err(|e| e.to_string())?;
        let Ok(reply) = replies.recv() else { continue };
        let Ok(sample) = reply.result() else { continue };
        let LeaseReply::Trials { trials, .. } = LeaseReply::from_json(&sample.payload().to_bytes())? else {
            std::thread::sleep(Duration::from_millis(5));
            continue;
        };
        for t in trials {
            std::thread::sleep(work);
            let cost = (9000.0 - 0.25 * done.load(Ordering::Relaxed) as f64).max(0.0);
            let outcome = RolloutOutcome {
                cost_total: cost.min(9999.0),
                pos_error_m: Some(0.1),
                contact: true,
                first_contact_s: Some(0.5),
                ..RolloutOutcome::failed(&t.robot, t.condition, t.phi_deg, t.inv_k)
            };
            let m = TrialOutcome::of(&t, id, outcome);
            session.put(keys::outcome_key("pushoff", &t.id), m.to_json()).wait().map_err(|e| e.to_string())?;
            done.fetch_add(1, Ordering::Relaxed);
        }
    }
    session.close().wait().map_err(|e| e.to_string())?;
    Ok(())
}

/// Trials per second one server hands out and takes back with `sessions` fake agents.
fn ceiling(sessions: usize, work: Duration, measure: Duration) -> Result<f64, Error> {
    let lib = shipped::library()?;
    let robots: Vec<Robot> = ["pushbot", "ballbot"].iter().map(|n| shipped::robot(n)).collect::<Result<_, _>>()?;
    let conditions = lib.skills.iter().map(|s| s.condition).collect();
    let plan = plan(&["pushbot", "ballbot"], conditions, 10_000_000);
    let dir = tempfile::tempdir()?;
    let port = pushoff_proto::net::free_local_port()?;
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let options = RunOptions {
        net: net(&endpoint),
        out: dir.path().join("out"),
        local_agents: 0,
        exit_when_done: true,
        settings: BrokerSettings::default(),
        snapshot_every: Duration::from_secs(5),
        live: None,
        max_queries_per_s: pushoff_proto::DEFAULT_MAX_QUERIES_PER_S,
        max_outcomes_per_s: pushoff_proto::DEFAULT_MAX_OUTCOMES_PER_S,
        report: pushoff_server::run::ReportIn::ThisProcess,
    };
    let options = RunOptions { exit_when_done: false, ..options };
    let state = StateDir::open(&dir.path().join("state"))?;
    let stop = Arc::new(AtomicBool::new(false));
    let server_stop = stop.clone();
    let server =
        std::thread::spawn(move || run(&plan, &lib, robots, &state, &options, &server_stop).map_err(|e| e.to_string()));
    let agents_stop = Arc::new(AtomicBool::new(false));
    let done = Arc::new(AtomicU64::new(0));
    let threads: Vec<_> = (0..sessions)
        .map(|k| {
            let (e, s, d) = (endpoint.clone(), agents_stop.clone(), done.clone());
            std::thread::spawn(move || fake_agent(&e, &format!("fake-{k}"), work, &s, &d).map_err(|e| e.to_string()))
        })
        .collect();
    // Warm up until trials flow, then measure.
    let start = Instant::now();
    while done.load(Ordering::Relaxed) < sessions as u64 && start.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(50));
    }
    let (n0, t0) = (done.load(Ordering::Relaxed), Instant::now());
    std::thread::sleep(measure);
    let rate = (done.load(Ordering::Relaxed) - n0) as f64 / t0.elapsed().as_secs_f64();
    agents_stop.store(true, Ordering::SeqCst);
    for t in threads {
        t.join().map_err(|_| "a fake agent panicked")??;
    }
    stop.store(true, Ordering::SeqCst);
    server.join().map_err(|_| "the server thread panicked")??;
    Ok(rate)
}

fn main() -> Result<(), Error> {
    let lib = shipped::library()?;
    let ballbot = shipped::robot("ballbot")?;
    let conditions: Vec<_> = lib.skills.iter().take(4).map(|s| s.condition).collect();
    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    let stopping = Stopping { max_evaluations: MAX_EVALS, ..Stopping::default() };

    let local = LocalEvaluator::new(vec![ballbot.clone()]);
    let start = Instant::now();
    let mut local_rollouts = 0;
    for c in &conditions {
        let skill = lib.get(c).ok_or("no skill")?;
        let seed = pushoff_proto::campaign_seed(1, "ballbot", c);
        local_rollouts += run_campaign(&ballbot.summary(), skill, &local, seed, &stopping, &mut |_, _| {})?.evaluations;
    }
    let local_s = start.elapsed().as_secs_f64();
    let local_rate = local_rollouts as f64 / local_s;

    let plan = plan(&["ballbot"], conditions, MAX_EVALS);
    println!(
        "campaign throughput, 4 Ballbot campaigns of {MAX_EVALS} rollouts, {cores} cores (target: >= 90 % of local threads with {cores} agents)"
    );
    println!("| evaluator | agents | rollouts | wall (s) | rollouts/s | of local threads |");
    println!("|---|---|---|---|---|---|");
    println!("| local threads (rayon) | - | {local_rollouts} | {local_s:.1} | {local_rate:.1} | 100 % |");
    let mut overhead = Vec::new();
    for n in [1, 2, 4] {
        let (rollouts, wall, protocol_us, rollout_us) = distributed(n, &plan, &ballbot)?;
        let rate = rollouts as f64 / wall;
        let mark = if n == cores { if rate >= 0.9 * local_rate { " (met)" } else { " (MISSED)" } } else { "" };
        println!(
            "| Zenoh agents | {n} | {rollouts} | {wall:.1} | {rate:.1} | {:.0} %{mark} |",
            100.0 * rate / local_rate
        );
        overhead.push((n, protocol_us as f64 / rollouts as f64, rollout_us as f64 / rollouts as f64));
    }
    for (n, p, r) in &overhead {
        // The target is for as many agents as cores; more agents than cores wait for a core
        // between lease and outcome, which counts as talking.
        let mark = match (*n).cmp(&cores) {
            std::cmp::Ordering::Greater => format!("{n} agents on {cores} cores, no target"),
            _ if p / r < 0.01 => "target < 1 %: met".to_owned(),
            _ => "target < 1 %: MISSED".to_owned(),
        };
        println!(
            "{n} agents: per trial {:.0} us talking to the server (lease, skill look-up, outcome put) against {:.1} ms of rollout: {:.2} % ({mark})",
            p,
            r / 1000.0,
            100.0 * p / r,
        );
    }
    let rate = ceiling(64, Duration::from_millis(5), Duration::from_secs(10))?;
    let ballbot_ms = overhead.iter().find(|o| o.0 == cores).or(overhead.first()).map_or(90.0, |o| o.2 / 1000.0);
    println!(
        "broker ceiling: 64 agent sessions, a fixed 5 ms \"rollout\": {rate:.0} trials/s handed out and taken back by one server, \
         i.e. about {:.0} agents running {ballbot_ms:.0} ms Ballbot rollouts",
        rate * ballbot_ms / 1000.0
    );
    Ok(())
}
