//! The distributed run the way it fails in a lab: real `pushoff-server run` and `pushoff-agent
//! run` processes on loopback (free ports, Zenoh itself), `kill -9`, `SIGSTOP`, refused
//! outcomes, an agent that has only its binary. With deterministic rollouts every run's
//! `table3.csv` equals the offline `optimize` result for the same seed and settings, byte for
//! byte, whatever failed on the way. The tests run one at a time (they share the cores).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};
use std::time::Duration;

use pushoff_proto::{LeaseReply, LeaseRequest, Message as _, RolloutOutcome, RunSummary, TrialOutcome, keys};
use pushoff_tests::{Probe, Proc, binary, wait_for};
use zenoh::Wait;

/// The reduced run of these tests: both robots, two conditions, 36 rollouts a campaign (7 design
/// points and four or five CMA-ES generations: enough for every rule these tests check).
const ROBOTS: &str = "pushbot,ballbot";
const CONDITIONS: &str = "walking-0-45,jogging-45-60";
const MAX_EVALS: &str = "36";
const LONG: Duration = Duration::from_secs(240);

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A folder, a free port and the shipped skill library as a file.
struct Lab {
    dir: tempfile::TempDir,
    endpoint: String,
    skills: PathBuf,
}

impl Lab {
    fn new() -> Lab {
        let dir = tempfile::tempdir().unwrap();
        let skills = dir.path().join("skills.json");
        std::fs::write(&skills, pushoff_sim::shipped::DEFAULT_LIBRARY_JSON).unwrap();
        let port = pushoff_proto::net::free_local_port().unwrap();
        Lab { dir, endpoint: format!("tcp/127.0.0.1:{port}"), skills }
    }

    fn path(&self) -> &Path {
        self.dir.path()
    }

    fn out(&self) -> PathBuf {
        self.path().join("out")
    }

    /// `pushoff-server run` of the reduced run, no local agents, plus `extra`.
    fn server(&self, name: &str, extra: &[&str]) -> Proc {
        let out = self.out();
        let mut args = vec![
            "run",
            "--listen",
            &self.endpoint,
            "--local-agents",
            "0",
            "--skills",
            self.skills.to_str().unwrap(),
            "--robots",
            ROBOTS,
            "--conditions",
            CONDITIONS,
            "--max-evals",
            MAX_EVALS,
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        Proc::spawn(&binary("pushoff-server"), &args, self.path(), name)
    }

    fn agent(&self, id: &str) -> Proc {
        let args = ["run", "--connect", &self.endpoint, "--id", id, "--workers", "1"];
        Proc::spawn(&binary("pushoff-agent"), &args, self.path(), id)
    }

    fn summary(&self) -> Option<RunSummary> {
        RunSummary::from_json(&std::fs::read(self.out().join("run-summary.json")).ok()?).ok()
    }

    fn table3(&self) -> String {
        std::fs::read_to_string(self.out().join("table3.csv")).unwrap()
    }
}

/// The offline `optimize` result of the reduced run (computed once).
fn offline_table3() -> &'static str {
    static OFFLINE: OnceLock<String> = OnceLock::new();
    OFFLINE.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("offline");
        let status = std::process::Command::new(binary("pushoff-server"))
            .args(["optimize", "--robots", ROBOTS, "--conditions", CONDITIONS, "--max-evals", MAX_EVALS, "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
        std::fs::read_to_string(out.join("table3.csv")).unwrap()
    })
}

/// Waits until the server has told at least `n` rollouts.
fn wait_evaluations(probe: &Probe, n: u64, logs: &[&Proc]) {
    wait_for(LONG, &format!("{n} rollouts told"), logs, || probe.status().filter(|s| s.evaluations >= n));
}

/// SIGSTOPs `agent` at a moment it holds a lease (asking the server), and returns.
fn stop_while_holding(agent: &Proc, id: &str, probe: &Probe, logs: &[&Proc]) {
    wait_for(LONG, &format!("{id} stopped holding a lease"), logs, || {
        agent.signal("STOP");
        std::thread::sleep(Duration::from_millis(100));
        let held = probe.status().is_some_and(|s| s.leased_by_agent.get(id).copied().unwrap_or(0) > 0);
        if !held {
            agent.signal("CONT");
            std::thread::sleep(Duration::from_millis(20));
        }
        held.then_some(())
    });
}

#[test]
fn two_agents_complete_the_run_and_equal_the_offline_optimisation() {
    let _one = serial();
    let lab = Lab::new();
    let mut server = lab.server("server", &["--exit-when-done"]);
    let (a, b) = (lab.agent("agent-a"), lab.agent("agent-b"));
    let status = server.wait_exit(LONG);
    assert!(status.success(), "{}", server.output());
    let s = lab.summary().unwrap();
    assert_eq!((s.campaigns, s.trials.lost, s.trials.rejected.total()), (4, 0, 0));
    assert_eq!(s.trials.completed, s.evaluations);
    assert_eq!(s.agents_seen, ["agent-a", "agent-b"]);
    assert_eq!(lab.table3(), offline_table3(), "distributed and offline results differ");
    for f in ["table3.md", "campaigns.json", "mcap/pushbot.mcap", "plots/fig_paths_ballbot.svg"] {
        assert!(lab.out().join(f).exists(), "{f}");
    }
    drop((a, b));
}

/// `pushoff watch` started a second before its server waits for it, says when it comes up (with its
/// campaigns as they stand), prints the campaigns' and skills' publications, agents joining and
/// leaving and every campaign done, and says when the server goes (`kill -9`) and comes back.
#[test]
fn watch_waits_for_the_server_and_says_what_changes() {
    let _one = serial();
    let lab = Lab::new();
    let mut watch =
        Proc::spawn(&binary("pushoff"), &["watch", "--connect", &lab.endpoint, "--for-s", "600"], lab.path(), "watch");
    let log = watch.log.clone();
    wait_for(LONG, "watch waiting", &[&watch], said(&log, "(waiting for the server if it is not up; Ctrl-C to stop)"));
    std::thread::sleep(Duration::from_secs(1));
    let mut server = lab.server("server-1", &[]);
    let probe = Probe::connect(&lab.endpoint, "pushoff");
    wait_for(LONG, "watch seeing the server", &[&watch, &server], said(&log, "server up: 0 of 4 campaigns done"));
    let mut agent = lab.agent("agent-a");
    wait_for(LONG, "the run done", &[&watch, &server, &agent], || {
        probe.status().filter(|s| s.campaigns_done == 4).map(drop)
    });
    wait_for(LONG, "watch seeing the run done", &[&watch, &server], said(&log, "all 4 campaigns done, "));
    agent.signal("TERM");
    assert!(agent.wait_exit(LONG).success(), "{}", agent.output());
    wait_for(LONG, "watch seeing the agent leave", &[&watch, &server], said(&log, "agent agent-a left"));
    server.kill9();
    wait_for(LONG, "watch seeing the server go", &[&watch], said(&log, "server gone: no answer on pushoff/status"));
    let again = lab.server("server-2", &[]);
    wait_for(LONG, "watch seeing the server back", &[&watch, &again], said(&log, "server back: 4 of 4 campaigns done"));
    watch.signal("INT");
    assert!(watch.wait_exit(LONG).success(), "{}", watch.output());
    let out = watch.output();
    assert!(!out.contains("finishing the work in hand"), "a watch has no work in hand:\n{out}");
    // In this order, each once where it says a change.
    let order = [
        "watching pushoff/skill/** and pushoff/campaign/** at ",
        "server up: 0 of 4 campaigns done, 0 rollouts; 0 agents alive",
        "  campaign ballbot/jogging-45-60: generation 0, 0/36 rollouts, no outcome yet",
        "skill pushbot walking-0-45 rev 1: ",
        "campaign pushbot/walking-0-45: generation 1, ",
        ", done",
        "all 4 campaigns done, ",
        "agent agent-a left",
        "server gone: no answer on pushoff/status for 4 s (stopped, or the link is down); waiting for it",
        "server back: 4 of 4 campaigns done, ",
        "  campaign pushbot/walking-0-45: generation ",
    ];
    let mut at = 0;
    for text in order {
        let found = out[at..].find(text).unwrap_or_else(|| panic!("{text:?} not after byte {at} of:\n{out}"));
        at += found + text.len();
    }
    // The agent's arrival is seen at the server's next status (every 2 s), its trials' first
    // publications perhaps before it.
    let joined = out.find("agent agent-a joined").unwrap_or_else(|| panic!("no join in:\n{out}"));
    assert!(
        out.find("server up").is_some_and(|up| up < joined)
            && out.find("all 4 campaigns done").is_some_and(|all| joined < all)
    );
    for once in ["server up", "agent agent-a joined", "agent agent-a left", "all 4 campaigns done", "server gone"] {
        assert_eq!(out.matches(once).count(), 1, "{once:?} in:\n{out}");
    }
}

/// A poll for [`wait_for`]: `Some` once the log file `log` holds `text`.
fn said<'a>(log: &'a Path, text: &'a str) -> impl FnMut() -> Option<()> + 'a {
    move || std::fs::read_to_string(log).ok().filter(|o| o.contains(text)).map(drop)
}

/// A forging agent (well-formed outcomes, each with its lease's secret, and costs made up
/// without running anything) is caught by the audit, refused, its outcomes taken back and
/// their trials issued again; an honest agent then finishes a run that equals the offline
/// optimisation byte for byte.
#[test]
fn a_forging_agent_is_caught_by_the_audit_and_the_run_still_equals_the_offline_optimisation() {
    let _one = serial();
    let lab = Lab::new();
    let mut server = lab.server("server", &["--exit-when-done", "--audit", "0.3"]);
    let probe = Probe::connect(&lab.endpoint, "pushoff");
    let forger = {
        let endpoint = lab.endpoint.clone();
        std::thread::spawn(move || forge(&endpoint))
    };
    let s =
        wait_for(LONG, "the forger refused", &[&server], || probe.status().filter(|s| s.refused_agents == ["forger"]));
    assert_eq!(s.trials.audit_failed, 1, "{s:?}");
    assert!(s.trials.retracted >= 1, "its outcomes are taken back: {s:?}");
    let (forged, refusal) = forger.join().unwrap();
    assert!(forged >= 1, "the forger put outcomes");
    assert!(refusal.contains("forger is refused"), "{refusal}");
    let agent = lab.agent("agent-a");
    let status = server.wait_exit(LONG);
    assert!(status.success(), "{}", server.output());
    let s = lab.summary().unwrap();
    assert_eq!(s.refused_agents, ["forger"]);
    assert!(s.trials.audited >= 1, "honest outcomes were audited too: {s:?}");
    assert_eq!((s.trials.audit_failed, s.trials.lost), (1, 0));
    assert!(server.output().contains("agent forger refused"), "{}", server.output());
    assert_eq!(lab.table3(), offline_table3(), "the forger's costs reached the results");
    drop(agent);
}

/// A flood from one session (skill queries and outcome puts as fast as the session sends them,
/// never waiting for an answer) is shed: queries beyond the server's rate are answered `server
/// busy`, puts beyond it dropped unread, both counted in the status; meanwhile an honest agent
/// completes the run, which loses nothing and equals the offline optimisation byte for byte.
#[test]
fn a_flood_from_one_session_is_shed_and_counted_and_the_run_still_equals_the_offline_optimisation() {
    let _one = serial();
    let lab = Lab::new();
    let limits = ["--max-queries-per-s", "300", "--max-outcomes-per-s", "300", "--lease-s", "3"];
    let mut server = lab.server("server", &[&["--exit-when-done"][..], &limits].concat());
    let probe = Probe::connect(&lab.endpoint, "pushoff");
    wait_for(LONG, "the server's status", &[&server], || probe.status());
    let agent = lab.agent("agent-a");
    wait_evaluations(&probe, 4, &[&server, &agent]);
    let flood = Probe::connect(&lab.endpoint, "pushoff");
    let busy = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    let (mut queries, mut puts) = (0u64, 0u64);
    let until = std::time::Instant::now() + Duration::from_secs(3);
    while std::time::Instant::now() < until {
        for _ in 0..50 {
            let b = busy.clone();
            flood
                .session
                .get("pushoff/skill/pushbot/walking/0/45")
                .callback(move |reply| {
                    if let Err(e) = reply.result()
                        && String::from_utf8_lossy(&e.payload().to_bytes()).contains("server busy")
                    {
                        b.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    }
                })
                .timeout(Duration::from_secs(2))
                .wait()
                .unwrap();
            let junk = format!("{{\"schema_version\": 2, \"flood\": {puts}}}");
            flood.session.put("pushoff/outcome/pushbot/walking-0-45/run0~0~0", junk).wait().unwrap();
            queries += 1;
            puts += 1;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let s = wait_for(LONG, "the flood counted", &[&server], || {
        probe.status().filter(|s| s.shed.queries > 0 && s.shed.outcomes > 0)
    });
    // Every flood query answered (or timed out) by now: the counts of a later status hold them all.
    std::thread::sleep(Duration::from_secs(3));
    let s = wait_for(LONG, "the status after the flood", &[&server], || {
        probe.status().filter(|t| t.shed.queries >= s.shed.queries)
    });
    let busy = busy.load(std::sync::atomic::Ordering::Relaxed);
    assert!(busy > 0 && busy <= queries, "{busy} of {queries} flood queries answered busy");
    assert!(s.shed.queries >= busy, "every busy answer is counted: {s:?}");
    assert!(s.shed.outcomes + s.trials.rejected.malformed <= puts + 10, "{s:?} of {puts} puts");
    assert_eq!(s.shed.lease_requests, 0, "one honest agent is not too fast: {s:?}");
    let status = server.wait_exit(LONG);
    assert!(status.success(), "{}", server.output());
    assert!(server.output().contains("run: shed under floods:"), "{}", server.output());
    let summary = lab.summary().unwrap();
    assert_eq!(summary.trials.lost, 0);
    assert_eq!(summary.trials.completed, summary.evaluations);
    assert_eq!(lab.table3(), offline_table3(), "a flood changed the results");
    drop(agent);
}

/// A short `pushoff-server soak`: agents of the built binary join, leave, get kill -9,
/// SIGSTOP/SIGCONT and lose their network while a run goes on; the command says nothing was
/// lost and the run equals offline `optimize` (it checks both and fails otherwise). The run has
/// more work than 30 s of chaos, so the agents that replace those gone lease trials too.
#[test]
fn a_short_soak_loses_nothing_and_equals_the_offline_optimisation() {
    let _one = serial();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("soak");
    let done = std::process::Command::new(binary("pushoff-server"))
        .args(["soak", "--minutes", "0.5", "--agents", "2", "--seed", "2", "--robots", "pushbot"])
        .args(["--conditions", "walking-0-45,jogging-45-60,walking-45-90", "--max-evals", "200", "--lease-s", "3"])
        .arg("--agent-binary")
        .arg(binary("pushoff-agent"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&done.stdout).into_owned() + &String::from_utf8_lossy(&done.stderr);
    assert!(done.status.success(), "{text}");
    assert!(text.contains("joins,") && text.contains("kill -9,") && text.contains("network losses"), "{text}");
    let counts = text.lines().find(|l| l.starts_with("soak: trials issued")).expect("the trial counts");
    assert!(counts.ends_with("lost 0"), "{counts}");
    assert!(text.contains("soak: table3.csv equals offline optimize"), "{text}");
    let summary = RunSummary::from_json(&std::fs::read(out.join("run/run-summary.json")).unwrap()).unwrap();
    assert!(summary.agents_seen.len() >= 3, "agents came and went: {:?}", summary.agents_seen);
    assert_eq!(summary.trials.lost, 0);
}

/// The forger of the test above: leases as agent `forger` (with its token) and puts made-up
/// costs until its lease requests are refused. Returns the outcomes it put and the refusal.
fn forge(endpoint: &str) -> (u64, String) {
    let probe = Probe::connect(endpoint, "pushoff");
    let _token = probe.session.liveliness().declare_token(keys::agent_key("pushoff", "forger")).wait().unwrap();
    let request = LeaseRequest::new("forger", vec![], 4);
    let mut put = 0;
    let deadline = std::time::Instant::now() + LONG;
    while std::time::Instant::now() < deadline {
        let Ok(replies) = probe
            .session
            .get(keys::lease_key("pushoff", "*"))
            .payload(request.to_json())
            .timeout(Duration::from_secs(2))
            .wait()
        else {
            continue;
        };
        let Ok(reply) = replies.recv() else { continue };
        let sample = match reply.result() {
            Ok(sample) => sample,
            Err(err) => {
                let text = String::from_utf8_lossy(&err.payload().to_bytes()).into_owned();
                if text.contains("is refused") {
                    return (put, text);
                }
                std::thread::sleep(Duration::from_millis(50));
                continue;
            }
        };
        let Ok(LeaseReply::Trials { trials, .. }) = LeaseReply::from_json(&sample.payload().to_bytes()) else {
            std::thread::sleep(Duration::from_millis(50));
            continue;
        };
        for t in trials {
            let outcome = RolloutOutcome {
                cost_total: 1.0 + put as f64 * 1e-3,
                pos_error_m: Some(0.01),
                cost_position: Some(0.01),
                cost_angle: Some(0.0),
                cost_heading: Some(0.0),
                contact: true,
                first_contact_s: Some(0.5),
                steps: 2500,
                ..RolloutOutcome::failed(&t.robot, t.condition, t.phi_deg, t.inv_k)
            };
            let m = TrialOutcome::of(&t, "forger", outcome);
            probe.session.put(keys::outcome_key("pushoff", &t.id), m.to_json()).wait().unwrap();
            put += 1;
        }
    }
    (put, "never refused".into())
}

/// The three-parameter run (the time exponent tuned, the objective's weights of one's own),
/// through two agents, equals the offline `optimize` of the same options byte for byte: the
/// exponent travels in every trial and outcome, and the served skill carries it.
#[test]
fn a_three_parameter_run_through_agents_equals_the_offline_optimisation() {
    let _one = serial();
    let lab = Lab::new();
    let space = ["--weights", "3000,0.01,1", "--time-exponent", "0,2"];
    let reduced = ["--robots", "pushbot", "--conditions", "walking-0-45", "--max-evals", "30"];
    let offline = lab.path().join("offline");
    let status = std::process::Command::new(binary("pushoff-server"))
        .arg("optimize")
        .args(reduced)
        .args(space)
        .arg("--out")
        .arg(&offline)
        .output()
        .unwrap();
    assert!(status.status.success(), "{}", String::from_utf8_lossy(&status.stderr));
    let out = lab.out();
    let mut args = vec!["run", "--listen", &lab.endpoint, "--local-agents", "0", "--skills"];
    args.push(lab.skills.to_str().unwrap());
    args.extend(reduced);
    args.extend(space);
    args.extend(["--out", out.to_str().unwrap(), "--exit-when-done"]);
    let mut server = Proc::spawn(&binary("pushoff-server"), &args, lab.path(), "server");
    let (a, b) = (lab.agent("agent-a"), lab.agent("agent-b"));
    let status = server.wait_exit(LONG);
    assert!(status.success(), "{}", server.output());
    for f in ["table3.csv", "campaigns.json"] {
        let (ours, theirs) = (std::fs::read(out.join(f)).unwrap(), std::fs::read(offline.join(f)).unwrap());
        assert!(ours == theirs, "{f}: distributed and offline results differ");
    }
    let campaigns: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("campaigns.json")).unwrap()).unwrap();
    let c = &campaigns["campaigns"][0];
    let e = c["best"]["time_exponent"].as_f64().unwrap();
    assert!((0.0..=2.0).contains(&e), "{c}");
    assert_eq!(c["weights"], serde_json::json!([3000.0, 0.01, 1.0]));
    assert_eq!(c["copy_and_scale"]["time_exponent"].as_f64(), Some(0.5), "the robot's own, in the range");
    let s = lab.summary().unwrap();
    assert_eq!((s.trials.lost, s.trials.rejected.total()), (0, 0));
    drop((a, b));
}

#[test]
fn kill_9_of_an_agent_re_issues_its_trials_and_loses_nothing() {
    let _one = serial();
    let lab = Lab::new();
    let mut server = lab.server("server", &["--exit-when-done"]);
    let probe = Probe::connect(&lab.endpoint, "pushoff");
    let mut a = lab.agent("agent-a");
    let b = lab.agent("agent-b");
    wait_evaluations(&probe, 20, &[&server, &a, &b]);
    // kill -9 while it surely holds a trial: the token goes with the process, the trial back.
    stop_while_holding(&a, "agent-a", &probe, &[&server, &a, &b]);
    a.kill9();
    let status = server.wait_exit(LONG);
    assert!(status.success(), "{}", server.output());
    let s = lab.summary().unwrap();
    assert!(s.trials.reissued >= 1, "{s:?}");
    assert_eq!(s.trials.lost, 0);
    assert_eq!(lab.table3(), offline_table3(), "a re-issued trial keeps its candidate");
    drop(b);
}

#[test]
fn kill_9_of_the_server_then_a_restart_resumes_and_loses_no_accepted_outcome() {
    let _one = serial();
    let lab = Lab::new();
    let mut server = lab.server("server-1", &["--exit-when-done"]);
    let probe = Probe::connect(&lab.endpoint, "pushoff");
    let a = lab.agent("agent-a");
    let b = lab.agent("agent-b");
    wait_evaluations(&probe, 40, &[&server, &a, &b]);
    server.kill9();
    let journal = lab.out().join("state/journal.jsonl");
    let before = std::fs::read_to_string(&journal).unwrap();
    let accepted_before = before.lines().filter(|l| l.contains("\"kind\":\"outcome\"")).count();
    assert!(accepted_before >= 40, "{accepted_before}");
    std::thread::sleep(Duration::from_millis(500));
    // The same command on the same folder; the same agent processes reconnect by themselves.
    let mut again = lab.server("server-2", &["--exit-when-done"]);
    let status = again.wait_exit(LONG);
    assert!(status.success(), "{}", again.output());
    assert!(again.output().contains("start 2 on"), "{}", again.output());
    let after = std::fs::read_to_string(&journal).unwrap();
    let complete: Vec<&str> = before.lines().filter(|l| !l.is_empty()).collect();
    // Every entry accepted before the kill is in the final journal, in order (a torn last line
    // of the kill, if any, was cut).
    let after_lines: Vec<&str> = after.lines().collect();
    assert!(complete.len() <= after_lines.len() + 1);
    for (x, y) in complete.iter().zip(&after_lines).take(accepted_before.saturating_sub(1)) {
        assert_eq!(x, y);
    }
    let s = lab.summary().unwrap();
    assert_eq!((s.starts, s.trials.lost), (2, 0));
    assert_eq!(lab.table3(), offline_table3());
    assert!(a.output().is_empty() || !a.output().contains("panicked"));
    drop((a, b));
}

#[test]
fn a_sigstopped_agent_past_its_lease_is_re_issued_and_its_late_outcome_is_a_duplicate() {
    let _one = serial();
    let lab = Lab::new();
    let server = lab.server("server", &["--lease-s", "1.5"]);
    let probe = Probe::connect(&lab.endpoint, "pushoff");
    let a = lab.agent("agent-a");
    let b = lab.agent("agent-b");
    wait_evaluations(&probe, 10, &[&server, &a, &b]);
    stop_while_holding(&a, "agent-a", &probe, &[&server, &a, &b]);
    // Past its lease the trial goes to agent-b, which finishes the run.
    wait_for(LONG, "every campaign done", &[&server, &a, &b], || {
        probe.status().filter(|s| s.campaigns_done == s.campaigns && s.trials.reissued >= 1)
    });
    a.signal("CONT");
    let s = wait_for(LONG, "the late outcome counted", &[&server, &a, &b], || {
        probe.status().filter(|s| s.trials.duplicates >= 1)
    });
    assert_eq!(s.trials.lost, 0);
    // The status says "done" before the run writes its results; run-summary.json comes last.
    wait_for(LONG, "the run's results written", &[&server, &a, &b], || lab.summary());
    assert_eq!(lab.table3(), offline_table3());
    drop((server, a, b));
}

/// A trial leased by the test itself (acting as agent `tester`, with its liveliness token, which
/// the caller keeps while it answers for the trial).
fn lease_one(probe: &Probe) -> (pushoff_proto::Trial, zenoh::liveliness::LivelinessToken) {
    let request = LeaseRequest::new("tester", vec![], 1);
    let token = probe.session.liveliness().declare_token(keys::agent_key(&probe.prefix, "tester")).wait().unwrap();
    let trial = wait_for(LONG, "a lease", &[], || {
        let replies = probe
            .session
            .get(keys::lease_key(&probe.prefix, "*"))
            .payload(request.to_json())
            .timeout(Duration::from_secs(2))
            .wait()
            .ok()?;
        let reply = replies.recv().ok()?;
        match LeaseReply::from_json(&reply.result().ok()?.payload().to_bytes()).ok()? {
            LeaseReply::Trials { mut trials, .. } => trials.pop(),
            LeaseReply::NoWork { .. } => None,
        }
    });
    (trial, token)
}

/// The error text of the first reply to a lease request on `key`, if it is an error.
fn lease_error(probe: &Probe, key: &str, agent: &str) -> Option<String> {
    let request = LeaseRequest::new(agent, vec![], 1);
    let replies = probe.session.get(key).payload(request.to_json()).timeout(Duration::from_secs(2)).wait().ok()?;
    let err = replies.recv().ok()?.result().err()?.payload().to_bytes().into_owned();
    Some(pushoff_proto::ErrorAnswer::from_json(&err).map_or_else(|e| e.to_string(), |a| a.error))
}

/// A failed rollout of trial `t` (no contact): its documented finite cost and flags.
fn failed_rollout(t: &pushoff_proto::Trial) -> RolloutOutcome {
    RolloutOutcome { steps: 3001, ..RolloutOutcome::failed(&t.robot, t.condition, t.phi_deg, t.inv_k) }
}

#[test]
fn a_late_outcome_under_a_lease_that_ran_out_wins_over_the_reissue() {
    let _one = serial();
    let lab = Lab::new();
    let server = lab.server("server", &["--lease-s", "1"]);
    let probe = Probe::connect(&lab.endpoint, "pushoff");
    let (first, _token) = lease_one(&probe);
    // Nobody answers within the lease: the trial goes back to the front of the queue, and the
    // next lease request gets it again under a new lease.
    wait_for(LONG, "the lease run out", &[&server], || {
        probe.status().filter(|s| s.leased_by_agent.get("tester").is_none_or(|n| *n == 0))
    });
    let (again, _token2) = lease_one(&probe);
    assert_eq!(again.id, first.id, "the trial given back is leased first");
    assert_ne!(again.lease, first.lease);
    let outcome = |t: &pushoff_proto::Trial| TrialOutcome::of(t, "tester", failed_rollout(t));
    // The outcome under the lease that ran out is the first: it wins.
    probe.session.put(keys::outcome_key("pushoff", &first.id), outcome(&first).to_json()).wait().unwrap();
    let s = wait_for(LONG, "the late outcome accepted", &[&server], || {
        probe.status().filter(|s| s.trials.completed + s.trials.rejected.total() >= 1)
    });
    assert_eq!((s.trials.completed, s.trials.rejected.total(), s.trials.reissued), (1, 0, 1), "{s:?}");
    assert_eq!(s.leased_by_agent.get("tester").copied().unwrap_or(0), 0, "the new lease ended with it: {s:?}");
    probe.session.put(keys::outcome_key("pushoff", &again.id), outcome(&again).to_json()).wait().unwrap();
    let s = wait_for(LONG, "the second outcome counted", &[&server], || {
        probe.status().filter(|s| s.trials.duplicates >= 1)
    });
    assert_eq!((s.trials.completed, s.trials.duplicates, s.trials.rejected.total()), (1, 1, 0), "{s:?}");
    drop(server);
}

#[test]
fn refused_outcomes_are_counted_by_kind_and_change_no_campaign() {
    let _one = serial();
    let lab = Lab::new();
    let server = lab.server("server", &[]);
    let probe = Probe::connect(&lab.endpoint, "pushoff");
    // No lease for a robot the run does not have, or for an agent without a liveliness token.
    let e = wait_for(LONG, "the server's refusal of a lease of another robot", &[&server], || {
        lease_error(&probe, &keys::lease_key("pushoff", "iiwabot"), "tester")
    });
    assert!(e.contains("no robot iiwabot in this run"), "{e}");
    let e = lease_error(&probe, &keys::lease_key("pushoff", "*"), "tokenless").expect("an error reply");
    assert!(e.contains("tokenless holds no liveliness token"), "{e}");
    let (t, _token) = lease_one(&probe);
    let put = |key: &str, bytes: Vec<u8>| probe.session.put(key, bytes).wait().unwrap();
    let key = keys::outcome_key("pushoff", &t.id);
    let good = |agent: &str, outcome: RolloutOutcome| TrialOutcome::of(&t, agent, outcome);
    // A failed rollout (no contact) carries its documented finite cost and flags: not refused.
    let failed = failed_rollout(&t);
    let mut nan = failed.clone();
    nan.cost_total = f64::NAN;
    let mut ghost = good("tester", failed.clone());
    ghost.trial.generation = 99;
    put(&keys::outcome_key("pushoff", &ghost.trial), ghost.to_json());
    put(&key, good("intruder", failed.clone()).to_json());
    // Another agent answering with the holder's id and lease number (in every reply) but not
    // the lease's secret.
    let forged = TrialOutcome { secret: "00112233445566778899aabbccddeeff".into(), ..good("tester", failed.clone()) };
    put(&key, forged.to_json());
    put(&key, b"{\"schema_version\": 1, \"trial\": 7".to_vec());
    put(&key, good("tester", nan).to_json());
    put(&key, good("tester", failed.clone()).to_json());
    let s = wait_for(LONG, "six outcomes handled", &[&server], || {
        probe.status().filter(|s| s.trials.rejected.total() + s.trials.completed >= 6)
    });
    let r = s.trials.rejected;
    assert_eq!((r.unknown_trial, r.not_lease_holder, r.malformed, r.invalid), (1, 2, 1, 1), "{s:?}");
    assert_eq!(s.leases_refused, 2, "{s:?}");
    assert_eq!((s.trials.completed, s.evaluations), (1, 1), "only the holder's valid outcome counted");
    drop(server);
}

#[test]
fn an_agent_with_only_its_binary_runs_a_robot_only_the_server_has() {
    let _one = serial();
    let lab = Lab::new();
    // A robot nobody ships: the PushBot's files under another name, stiffer.
    let robots = Path::new(env!("CARGO_MANIFEST_DIR")).join("../sim-agents/robots");
    let toml = std::fs::read_to_string(robots.join("pushbot.toml")).unwrap();
    let toml = toml.replace("name = \"pushbot\"", "name = \"tinybot\"").replace("kp_x = 100.0", "kp_x = 120.0");
    std::fs::write(lab.path().join("tinybot.toml"), toml).unwrap();
    std::fs::copy(robots.join("pushbot.urdf"), lab.path().join("pushbot.urdf")).unwrap();
    let out = lab.out();
    let args = [
        "run",
        "--listen",
        &lab.endpoint,
        "--local-agents",
        "0",
        "--skills",
        lab.skills.to_str().unwrap(),
        "--robots",
        "tinybot.toml",
        "--conditions",
        "walking-0-45",
        "--max-evals",
        "13",
        "--out",
        out.to_str().unwrap(),
        "--exit-when-done",
    ];
    let mut server = Proc::spawn(&binary("pushoff-server"), &args, lab.path(), "server");
    let (agent, _agent_dir) = pushoff_tests::spawn_without_checkout(
        &binary("pushoff-agent"),
        &["run", "--connect", &lab.endpoint, "--id", "remote", "--workers", "1"],
    );
    // Killed if the test fails before it stops it.
    struct KillOnDrop(Option<std::process::Child>);
    impl Drop for KillOnDrop {
        fn drop(&mut self) {
            if let Some(c) = &mut self.0 {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
    let mut guard = KillOnDrop(Some(agent));
    let status = server.wait_exit(LONG);
    assert!(status.success(), "{}", server.output());
    let s = lab.summary().unwrap();
    assert_eq!((s.campaigns, s.agents_seen.as_slice()), (1, ["remote".to_owned()].as_slice()));
    assert!(std::fs::read_to_string(out.join("table3.csv")).unwrap().contains("\ntinybot,walking,0,45,"));
    // Stopped with SIGTERM, the agent says what it did: it fetched the robot.
    let agent = guard.0.take().unwrap();
    let _ = std::process::Command::new("kill").arg("-TERM").arg(agent.id().to_string()).status();
    let output = agent.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(text.contains("1 robot fetched"), "{text}\n{}", String::from_utf8_lossy(&output.stderr));
}

/// A Zenoh client configuration with the credentials `user` and `password`.
fn credentials(dir: &Path, user: &str, password: &str) -> PathBuf {
    let file = dir.join(format!("{user}.json5"));
    let text = format!("{{ transport: {{ auth: {{ usrpwd: {{ user: \"{user}\", password: \"{password}\" }} }} }} }}");
    std::fs::write(&file, text).unwrap();
    file
}

#[test]
fn the_access_control_example_lets_agents_run_trials_and_clients_only_ask() {
    let _one = serial();
    let lab = Lab::new();
    let acl_file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/server-acl.json5");
    // No password ships: `certs` makes the dictionary, `--certs` points the config at it.
    let certs = lab.path().join("certs");
    let made = std::process::Command::new(binary("pushoff-server"))
        .args(["certs", "--out", certs.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let users = std::fs::read_to_string(certs.join("users.txt")).unwrap();
    let password =
        |user: &str| users.lines().find_map(|l| l.strip_prefix(&format!("{user}:"))).unwrap().trim().to_owned();
    let out = lab.out();
    let args = [
        "run",
        "--config",
        acl_file.to_str().unwrap(),
        "--certs",
        certs.to_str().unwrap(),
        "--listen",
        &lab.endpoint,
        "--local-agents",
        "0",
        "--skills",
        lab.skills.to_str().unwrap(),
        "--robots",
        "pushbot",
        "--conditions",
        "walking-0-45",
        "--max-evals",
        "13",
        "--out",
        out.to_str().unwrap(),
    ];
    let server = Proc::spawn(&binary("pushoff-server"), &args, lab.path(), "server");
    // Without credentials nobody gets in.
    let anonymous = pushoff_proto::net::CommonArgs {
        connect: vec![lab.endpoint.clone()],
        mode: Some("client".into()),
        ..pushoff_proto::net::CommonArgs::default()
    };
    std::thread::sleep(Duration::from_secs(1));
    assert!(anonymous.open().is_err(), "a session without credentials was let in");
    let wrong = pushoff_proto::net::CommonArgs {
        config: Some(credentials(lab.path(), "agent", "not-the-password")),
        ..anonymous.clone()
    };
    assert!(wrong.open().is_err(), "a session with a wrong password was let in");
    // A client may ask for skills and the status, but cannot lease trials or put outcomes.
    let client =
        Probe::connect_with(&lab.endpoint, "pushoff", Some(&credentials(lab.path(), "client", &password("client"))));
    wait_for(LONG, "the server's status, for a client", &[&server], || client.status());
    let skill =
        client.session.get("pushoff/skill/pushbot/walking/0/45").timeout(Duration::from_secs(2)).wait().unwrap();
    assert!(skill.recv().unwrap().result().is_ok(), "a client may ask for a skill");
    let request = LeaseRequest::new("sneaky", vec![], 1);
    let lease =
        client.session.get(keys::lease_key("pushoff", "*")).payload(request.to_json()).timeout(Duration::from_secs(2));
    assert!(lease.wait().unwrap().recv().is_err(), "a client got an answer to a lease request");
    client.session.put("pushoff/outcome/pushbot/walking-0-45/run-1~0~0", b"{}".to_vec()).wait().unwrap();
    // An agent with its credentials runs the campaign.
    let agent_config = credentials(lab.path(), "agent", &password("agent"));
    let agent = Proc::spawn(
        &binary("pushoff-agent"),
        &["run", "--config", agent_config.to_str().unwrap(), "--connect", &lab.endpoint, "--id", "lab-agent"],
        lab.path(),
        "agent",
    );
    let s = wait_for(LONG, "the campaign done", &[&server, &agent], || {
        client.status().filter(|s| s.campaigns_done == s.campaigns)
    });
    assert_eq!(s.trials.rejected.total(), 0, "the client's outcome must not reach the broker: {s:?}");
    // Copy-and-scale, 2 design points (a fifth of 13), two generations of 6.
    assert_eq!(s.trials.completed, 15);
    drop((server, agent));
}
