//! The live view (`--foxglove HOST:PORT`), watched the way Foxglove watches it: a real WebSocket
//! client (Python `websockets`, `tests/python/foxglove_live.py`) connects to the server's and an
//! agent's Foxglove WebSocket servers while a small run goes on, negotiates `foxglove.sdk.v1`,
//! sees the channels advertised, subscribes and receives messages: the campaigns and the
//! server's status from `pushoff-server run`, the rollouts as they run from `pushoff-agent run`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;
use std::time::Duration;

use pushoff_tests::{Proc, binary, python, wait_for, workspace_root};

/// A watcher of `url` that creates `ready` once it has subscribed to what is advertised.
fn watch(url: &str, ready: &std::path::Path, topics: &[&str]) -> std::process::Child {
    Command::new(python())
        .arg(workspace_root().join("tests/python/foxglove_live.py"))
        .arg("--ready")
        .arg(ready)
        .args([url, "60"])
        .args(topics)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

fn seen(child: std::process::Child) -> serde_json::Value {
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn foxglove_sees_the_campaigns_and_the_rollouts_while_a_run_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let port = |_: ()| pushoff_proto::net::free_local_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{}", port(()));
    let (server_view, agent_view) = (format!("127.0.0.1:{}", port(())), format!("127.0.0.1:{}", port(())));
    let skills = dir.path().join("skills.json");
    std::fs::write(&skills, pushoff_sim::shipped::DEFAULT_LIBRARY_JSON).unwrap();
    let out = dir.path().join("out");
    let args = [
        "run",
        "--listen",
        &endpoint,
        "--local-agents",
        "0",
        "--exit-when-done",
        "--robots",
        "pushbot",
        "--conditions",
        "walking-0-45",
        "--max-evals",
        "24",
        "--foxglove",
        &server_view,
        "--skills",
        skills.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    let mut server = Proc::spawn(&binary("pushoff-server"), &args, dir.path(), "server");
    wait_for(Duration::from_secs(30), "the server's live view", &[&server], || {
        server.output().contains("live view on ws://").then_some(())
    });
    // The server's view is watched before any agent runs a trial: the run cannot end before the
    // watcher has subscribed, and the server shows its status and every campaign once a second.
    let server_ready = dir.path().join("server-watcher-ready");
    let on_server = watch(&format!("ws://{server_view}"), &server_ready, &["/status", "/campaigns"]);
    wait_for(Duration::from_secs(30), "the server's watcher to subscribe", &[&server], || {
        server_ready.exists().then_some(())
    });
    let agent_args = ["run", "--connect", &endpoint, "--id", "live-agent", "--workers", "1", "--foxglove", &agent_view];
    let agent = Proc::spawn(&binary("pushoff-agent"), &agent_args, dir.path(), "agent");
    wait_for(Duration::from_secs(30), "the agent's live view", &[&agent], || {
        agent.output().contains("live view on ws://").then_some(())
    });
    let agent_ready = dir.path().join("agent-watcher-ready");
    let on_agent =
        watch(&format!("ws://{agent_view}"), &agent_ready, &["/scene", "/rollout/state", "/rollout/hand_paths"]);
    let (server_seen, agent_seen) = (seen(on_server), seen(on_agent));

    for (view, what) in [(&server_seen, "server"), (&agent_seen, "agent")] {
        assert_eq!(view["subprotocol"], "foxglove.sdk.v1", "{what}: {view}");
    }
    assert_eq!(server_seen["server"], "pushoff-server", "{server_seen}");
    assert_eq!(server_seen["advertised"]["/status"]["schema"], "pushoff.ServerStatus", "{server_seen}");
    assert_eq!(server_seen["advertised"]["/campaigns"]["schema"], "pushoff.CampaignStatus", "{server_seen}");
    assert!(server_seen["received"]["/status"].as_u64().unwrap_or(0) >= 1, "{server_seen}");
    assert!(server_seen["received"]["/campaigns"].as_u64().unwrap_or(0) >= 1, "{server_seen}");
    assert!(server_seen["first"]["/campaigns"]["robot"] == "pushbot", "{server_seen}");
    assert!(server_seen["first"]["/status"]["campaigns"].as_u64() == Some(1), "{server_seen}");

    assert_eq!(agent_seen["advertised"]["/scene"]["schema"], "foxglove.SceneUpdate", "{agent_seen}");
    assert_eq!(agent_seen["advertised"]["/rollout/state"]["schema"], "pushoff.RolloutState", "{agent_seen}");
    for topic in ["/scene", "/rollout/state", "/rollout/hand_paths"] {
        assert!(agent_seen["received"][topic].as_u64().unwrap_or(0) >= 1, "{topic}: {agent_seen}");
    }
    let mode = &agent_seen["first"]["/rollout/state"]["mode"];
    assert!(["freemotion", "push", "recovery"].contains(&mode.as_str().unwrap_or("")), "{agent_seen}");

    // The run completes as without a view: nothing lost.
    let status = server.wait_exit(Duration::from_secs(600));
    assert!(status.success(), "{}", server.output());
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run-summary.json")).unwrap()).unwrap();
    assert_eq!(summary["trials"]["lost"], 0, "{summary}");
}
