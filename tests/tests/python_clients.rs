//! The Python examples a lab starts from, run with the Python Zenoh binding (`eclipse-zenoh`,
//! the version of the workspace's zenoh) against the built server over TCP on loopback: the
//! client `examples/query_skill.py` gets what the Rust client gets and the server's refusals,
//! `examples/trajectory.py` gets the trajectories the Rust client gets (on and off the grid, a
//! speed in m/s, a rate) and the refusals of bad rates, frames and speeds, the agent
//! `examples/python_agent.py`, alone, completes a run whose `table3.csv` equals the offline
//! optimisation's, and says so when its server hands out no trials, and the watcher
//! `examples/watch_campaigns.py` records every step of a run's campaigns.
//!
//! The interpreter is `$PUSHOFF_PYTHON`, else `target/python/bin/python3` (the virtual
//! environment `scripts/check.sh` makes), else `python3`; without `import zenoh` the tests fail
//! saying how to get it.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Mutex;
use std::time::Duration;

use pushoff_client::SkillClient;
use pushoff_proto::net::CommonArgs;
use pushoff_proto::{Condition, SkillAnswer, Speed, SpeedQuery, ThetaSource, TrajectoryFrame, TrajectoryParams};
use pushoff_tests::{Proc, binary, first_answer, python, wait_for, workspace_root};

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn example(name: &str) -> PathBuf {
    workspace_root().join("examples").join(name)
}

/// `pushoff-server serve` of the shipped library on a free loopback port, up and answering.
fn serve(dir: &Path) -> (Proc, String) {
    let port = pushoff_proto::net::free_local_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let server = Proc::spawn(&binary("pushoff-server"), &["serve", "--listen", &endpoint], dir, "server");
    wait_for(Duration::from_secs(30), "the server listening", &[&server], || {
        server.output().contains("listening on").then_some(())
    });
    (server, endpoint)
}

fn rust_answer(endpoint: &str, robot: &str, condition: &Condition) -> SkillAnswer {
    let args = CommonArgs { connect: vec![endpoint.to_owned()], mode: Some("client".into()), ..CommonArgs::default() };
    let client = SkillClient::connect(&args, Duration::from_secs(2)).unwrap();
    first_answer(Duration::from_secs(10), || client.skill(robot, condition)).unwrap()
}

fn query_py(python: &Path, endpoint: &str, robot: &str, speed: &str, entry: &str, exit: &str) -> Output {
    Command::new(python).arg(example("query_skill.py")).args([robot, speed, entry, exit, endpoint]).output().unwrap()
}

#[test]
fn the_python_client_gets_the_rust_clients_answer_and_the_servers_refusals() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let (server, endpoint) = serve(dir.path());

    for (robot, speed, entry, exit) in [("ballbot", Speed::Walking, 0.0, 45.0), ("pushbot", Speed::Jogging, 20.0, 50.0)]
    {
        let condition = Condition::new(speed, entry, exit).unwrap();
        let rust = rust_answer(&endpoint, robot, &condition);
        let out = query_py(&python, &endpoint, robot, speed.as_str(), &format!("{entry}"), &format!("{exit}"));
        assert!(out.status.success(), "{}\n{}", String::from_utf8_lossy(&out.stderr), server.output());
        let py: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let theta = rust.theta.as_ref().unwrap();
        assert_eq!(py["robot"], robot);
        assert_eq!(py["interpolated"], rust.interpolated);
        assert_eq!(py["theta"]["phi_deg"].as_f64(), Some(theta.phi_deg), "{py}");
        assert_eq!(py["theta"]["inv_k"].as_f64(), Some(theta.inv_k), "{py}");
        let source = if rust.interpolated { ThetaSource::Interpolated } else { ThetaSource::CopyAndScale };
        assert_eq!(theta.source, source);
        assert_eq!(py["theta"]["source"], serde_json::to_value(source).unwrap());
        assert_eq!(py["targets"], serde_json::to_value(&rust.skill.targets).unwrap());
    }

    // A speed in m/s: the walking and jogging skills blended by their human approach speeds.
    let args = CommonArgs { connect: vec![endpoint.clone()], mode: Some("client".into()), ..CommonArgs::default() };
    let client = SkillClient::connect(&args, Duration::from_secs(2)).unwrap();
    let rust = client.skill_at("ballbot", SpeedQuery::Mps(1.6), 0.0, 45.0).unwrap();
    let out = query_py(&python, &endpoint, "ballbot", "1.6", "0", "45");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let py: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(py["interpolated"], true, "{py}");
    assert_eq!(py["theta"]["phi_deg"].as_f64(), rust.theta.as_ref().map(|t| t.phi_deg), "{py}");
    assert_eq!(py["targets"]["approach_speed_mps"].as_f64(), Some(1.6), "{py}");
    assert_eq!(rust.blend.len(), 2, "walking-0-45 and jogging-0-45: {:?}", rust.blend);

    // Refusals reach Python as the server's text; the server serves on.
    for (args, names) in [
        (["ballbot", "walking", "nan", "45"], "entry_deg must be a finite number"),
        (["ballbot", "walking", "0", "91"], "exit_deg = 91 is outside [0, 90]"),
        (["robbie", "walking", "0", "45"], "unknown robot \"robbie\""),
        (["ballbot", "-1", "0", "45"], "speed_mps = -1 is outside [0.5, 3]"),
    ] {
        let out = query_py(&python, &endpoint, args[0], args[1], args[2], args[3]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(names), "{args:?}: {err}");
    }
    let out = query_py(&python, &endpoint, "human", "walking", "45", "60");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()["theta"], serde_json::Value::Null);
}

#[test]
fn a_python_agent_alone_completes_a_run_equal_to_the_offline_optimisation() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let port = pushoff_proto::net::free_local_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let run = ["--robots", "pushbot", "--conditions", "walking-0-45", "--max-evals", "20"];
    let out = dir.path().join("out");
    let skills = dir.path().join("skills.json");
    std::fs::write(&skills, pushoff_sim::shipped::DEFAULT_LIBRARY_JSON).unwrap();
    let mut args = vec!["run", "--listen", &endpoint, "--local-agents", "0", "--exit-when-done"];
    args.extend_from_slice(&["--skills", skills.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    args.extend_from_slice(&run);
    let mut server = Proc::spawn(&binary("pushoff-server"), &args, dir.path(), "server");

    let bin_dir = binary("pushoff-agent").parent().unwrap().to_path_buf();
    let path = std::env::join_paths(
        std::iter::once(bin_dir).chain(std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default())),
    )
    .unwrap();
    let agent_log = dir.path().join("python-agent.log");
    let log = std::fs::File::create(&agent_log).unwrap();
    let mut agent = Command::new(&python)
        .arg(example("python_agent.py"))
        .args(["--connect", &endpoint, "--id", "py-agent", "--robots", "pushbot"])
        .env("PATH", path)
        .stdout(log.try_clone().unwrap())
        .stderr(log)
        .spawn()
        .unwrap();
    let status = server.wait_exit(Duration::from_secs(240));
    let agent_status = agent.wait();
    let agent_text = std::fs::read_to_string(&agent_log).unwrap_or_default();
    assert!(status.success(), "{}\n--- python agent ---\n{agent_text}", server.output());
    assert!(agent_status.is_ok_and(|s| s.success()), "{agent_text}");
    // Copy-and-scale, 4 design points (a fifth of 20), three generations of 6.
    assert!(agent_text.contains("py-agent: 23 trials run"), "{agent_text}");

    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run-summary.json")).unwrap()).unwrap();
    assert_eq!(summary["agents_seen"], serde_json::json!(["py-agent"]), "{summary}");
    assert_eq!(summary["trials"]["lost"], 0, "{summary}");

    let offline = dir.path().join("offline");
    let done =
        Command::new(binary("pushoff-server")).arg("optimize").args(run).arg("--out").arg(&offline).output().unwrap();
    assert!(done.status.success(), "{}", String::from_utf8_lossy(&done.stderr));
    assert_eq!(
        std::fs::read_to_string(out.join("table3.csv")).unwrap(),
        std::fs::read_to_string(offline.join("table3.csv")).unwrap(),
        "the Python agent's run and the offline optimisation differ"
    );
}

/// Both Python clients say in one line that nobody answers at an endpoint without a server.
#[test]
fn the_python_clients_say_so_when_no_server_answers() {
    let python = python();
    let endpoint = format!("tcp/127.0.0.1:{}", pushoff_proto::net::free_local_port().unwrap());
    let want = format!("error: no pushoff server answers at {endpoint} (");
    let out = query_py(&python, &endpoint, "ballbot", "walking", "0", "45");
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && e.starts_with(&want) && !e.contains("Traceback") && !e.contains(".rs:"), "{e}");
    let out = trajectory_py(&python, &endpoint, &["ballbot", "walking", "0", "45"]);
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && e.starts_with(&want) && !e.contains("Traceback") && !e.contains(".rs:"), "{e}");
}

/// The Python agent started before its server waits for it, and a Ctrl-C (SIGINT) while it
/// waits stops it at once: it holds no trial.
/// `examples/python_agent.py` as agent `id` of the server at `endpoint`, rolling out with the
/// built `pushoff-agent`.
fn python_agent(python: &Path, endpoint: &str, id: &str, dir: &Path) -> Proc {
    let (script, rollout) = (example("python_agent.py"), binary("pushoff-agent"));
    let args =
        [script.to_str().unwrap(), "--connect", endpoint, "--id", id, "--rollout-binary", rollout.to_str().unwrap()];
    Proc::spawn(python, &args, dir, id)
}

#[test]
fn the_python_agent_waiting_for_its_server_stops_at_the_first_ctrl_c() {
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let port = pushoff_proto::net::free_local_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let mut agent = python_agent(&python, &endpoint, "py-early", dir.path());
    std::thread::sleep(Duration::from_secs(2));
    assert!(agent.running(), "the Python agent did not wait for its server: {}", agent.output());
    agent.signal("INT");
    let status = agent.wait_exit(Duration::from_secs(10));
    let log = agent.output();
    assert!(status.success(), "{status}: {log}");
    assert!(log.contains(&format!("agent py-early: connecting to {endpoint}")), "{log}");
    assert!(log.contains("agent py-early: stopped before the server answered (no trial in hand)"), "{log}");
}

#[test]
fn the_python_agent_of_a_server_that_hands_out_no_trials_says_so() {
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let (server, endpoint) = serve(dir.path());
    let mut agent = python_agent(&python, &endpoint, "py-lonely", dir.path());
    let said =
        wait_for(Duration::from_secs(40), "the Python agent saying why it has no trial", &[&agent, &server], || {
            agent.output().lines().find(|l| l.contains("no answer to its lease requests")).map(str::to_owned)
        });
    assert_eq!(
        said,
        format!(
            "agent py-lonely: no answer to its lease requests for 10 s: is `pushoff-server run` serving at {endpoint}? \
             (`pushoff-server serve` hands out no trials)"
        )
    );
    agent.signal("INT");
    let status = agent.wait_exit(Duration::from_secs(10));
    let log = agent.output();
    assert!(status.success(), "{status}: {log}");
    assert_eq!(log.matches("no answer to its lease requests").count(), 1, "said once: {log}");
    assert!(log.contains("agent py-lonely: 0 trials run"), "{log}");
}

fn trajectory_py(python: &Path, endpoint: &str, args: &[&str]) -> Output {
    Command::new(python).arg(example("trajectory.py")).args(args).args(["--connect", endpoint]).output().unwrap()
}

#[test]
fn the_python_client_gets_trajectories_and_the_servers_refusals() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let (server, endpoint) = serve(dir.path());
    let args = CommonArgs { connect: vec![endpoint.clone()], mode: Some("client".into()), ..CommonArgs::default() };
    let client = SkillClient::connect(&args, Duration::from_secs(5)).unwrap();
    // The server is up once it answers a skill.
    rust_answer(&endpoint, "ballbot", &Condition::new(Speed::Walking, 0.0, 45.0).unwrap());

    let cases: [(&[&str], SpeedQuery, f64, f64, f64); 3] = [
        (&["ballbot", "walking", "0", "45", "--csv"], SpeedQuery::Class(Speed::Walking), 0.0, 45.0, 500.0),
        (&["pushbot", "1.6", "10", "50", "--csv"], SpeedQuery::Mps(1.6), 10.0, 50.0, 500.0),
        (
            &["ballbot", "jogging", "45", "90", "--rate-hz", "200", "--csv"],
            SpeedQuery::Class(Speed::Jogging),
            45.0,
            90.0,
            200.0,
        ),
    ];
    for (py_args, speed, entry, exit, rate_hz) in cases {
        let out = trajectory_py(&python, &endpoint, py_args);
        assert!(out.status.success(), "{py_args:?}: {}\n{}", String::from_utf8_lossy(&out.stderr), server.output());
        let params = TrajectoryParams { rate_hz, frame: TrajectoryFrame::Shoulder };
        let rust = client.trajectory(py_args[0], speed, entry, exit, &params).unwrap();
        let csv = String::from_utf8(out.stdout).unwrap();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(&header[..4], ["t_s", "phase", "hand_in_shoulder_x_m", "hand_in_shoulder_y_m"], "{py_args:?}");
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), rust.points.len(), "{py_args:?}: one row per point");
        assert!(rows.len() > 10, "{py_args:?}");
        for (row, p) in rows.iter().zip(&rust.points) {
            let num = |i: usize| row[i].parse::<f64>().unwrap();
            assert_eq!(num(0), p.t_s);
            assert_eq!([num(2), num(3), num(4)], p.hand_in_frame_m, "{py_args:?} at {} s", p.t_s);
            assert_eq!([num(5), num(6), num(7)], p.hand_velocity_in_frame_mps);
        }
        let dt = rust.points[1].t_s - rust.points[0].t_s;
        assert!((dt - 1.0 / rate_hz).abs() < 1e-12, "{py_args:?}: samples {dt} s apart");
        assert_eq!(rust.speed_mps, if let SpeedQuery::Mps(v) = speed { Some(v) } else { None });
        assert_eq!(rust.interpolated, py_args[0] == "pushbot", "{py_args:?}");
    }

    // Refusals reach Python as the server's text, and the server serves on.
    for (py_args, names) in [
        (&["ballbot", "walking", "0", "45", "--rate-hz", "0"][..], "rate_hz = 0 is outside [1, 2000]"),
        (&["ballbot", "walking", "0", "45", "--rate-hz", "1e9"][..], "rate_hz = 1e9 is outside [1, 2000]"),
        (&["ballbot", "walking", "0", "45", "--frame", "moon"][..], "unknown frame \"moon\" (known: shoulder, body)"),
        (&["ballbot", "-1", "0", "45"][..], "speed_mps = -1 is outside [0.5, 3]"),
        (&["human", "walking", "0", "45"][..], "human has no retargeted trajectory"),
    ] {
        let out = trajectory_py(&python, &endpoint, py_args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{py_args:?}: {err}");
        assert!(err.contains(names), "{py_args:?}: {err}");
    }
    let out = trajectory_py(&python, &endpoint, &["pushbot", "walking", "0", "45", "--frame", "body"]);
    assert!(out.status.success(), "after the refusals: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let summary: serde_json::Value = serde_json::from_str(text.lines().next().unwrap()).unwrap();
    assert_eq!(summary["frame"]["name"], "body", "{summary}");
    assert_eq!(summary["frame"]["base_link"], "body", "{summary}");
    assert!(summary["points"].as_u64().unwrap() > 10, "{summary}");
}

/// `examples/watch_campaigns.py`, started before its server, sees every step of a run's
/// campaigns (an agent starts once it is watching) and records each campaign's convergence: in
/// its CSV the rollouts grow and the best c_t never rises, step after step, and each campaign's
/// last row is done at the best the run's `campaigns.json` reports, to the bit.
#[test]
fn the_python_watcher_records_every_campaigns_convergence() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let python = python();
    let dir = tempfile::tempdir().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{}", pushoff_proto::net::free_local_port().unwrap());
    let csv = dir.path().join("convergence.csv");
    let script = example("watch_campaigns.py");
    let args = [script.to_str().unwrap(), "--connect", &endpoint, "--csv", csv.to_str().unwrap(), "--until-done"];
    let mut watcher = Proc::spawn(&python, &args, dir.path(), "watcher");
    std::thread::sleep(Duration::from_secs(1));
    let skills = dir.path().join("skills.json");
    std::fs::write(&skills, pushoff_sim::shipped::DEFAULT_LIBRARY_JSON).unwrap();
    let out = dir.path().join("out");
    let server_args = [
        "run",
        "--listen",
        &endpoint,
        "--local-agents",
        "0",
        "--skills",
        skills.to_str().unwrap(),
        "--robots",
        "pushbot",
        "--conditions",
        "walking-0-45,jogging-45-60",
        "--max-evals",
        "20",
        "--out",
        out.to_str().unwrap(),
    ];
    let server = Proc::spawn(&binary("pushoff-server"), &server_args, dir.path(), "server");
    wait_for(Duration::from_secs(60), "the watcher seeing the server", &[&watcher, &server], || {
        watcher.output().contains("server up: 0 of 2 campaigns done, 0 rollouts").then_some(())
    });
    let agent =
        Proc::spawn(&binary("pushoff-agent"), &["run", "--connect", &endpoint, "--id", "a"], dir.path(), "agent");
    let status = watcher.wait_exit(Duration::from_secs(240));
    let log = watcher.output();
    assert!(status.success(), "{status}: {log}\n{}\n{}", server.output(), agent.output());
    assert!(log.contains("all 2 campaigns done") && !log.contains("Traceback"), "{log}");
    let campaigns: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("campaigns.json")).unwrap()).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("campaign,generation,evaluations,best_cost_total,best_phi_deg,best_inv_k,best_pos_error_m,done")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    for c in campaigns["campaigns"].as_array().unwrap() {
        let name = c["campaign"].as_str().unwrap();
        let mine: Vec<&Vec<&str>> = rows.iter().filter(|r| r[0] == name).collect();
        // The copy-and-scale rollout (generation 0), then each generation's close.
        let generations = c["best_cost_per_generation"].as_array().unwrap().len();
        assert_eq!(mine.len(), generations + 1, "{name}: one row per step:\n{text}");
        for (k, r) in mine.iter().enumerate() {
            assert_eq!(r[1].parse::<usize>().unwrap(), k, "{name}: generations in order:\n{text}");
        }
        for pair in mine.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            assert!(b[2].parse::<u64>().unwrap() > a[2].parse::<u64>().unwrap(), "{name}:\n{text}");
            assert!(b[3].parse::<f64>().unwrap() <= a[3].parse::<f64>().unwrap(), "{name}: best rose:\n{text}");
        }
        let last = mine.last().unwrap();
        assert_eq!(last[7], "true", "{name}: {last:?}");
        assert_eq!(last[3].parse::<f64>().unwrap(), c["best"]["cost_total"].as_f64().unwrap(), "{name}");
        assert_eq!(last[4].parse::<f64>().unwrap(), c["best"]["phi_deg"].as_f64().unwrap(), "{name}");
        assert_eq!(last[2].parse::<u64>().unwrap(), c["evaluations"].as_u64().unwrap(), "{name}");
    }
    drop((server, agent));
}
