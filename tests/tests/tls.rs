//! Transport security the way a lab runs it: real `pushoff-server run` and `pushoff-agent run`
//! processes over TLS on loopback with the certificates `pushoff-server certs` makes and the
//! shipped configurations (`config/server-mtls.json5`, `config/server-tls-usrpwd.json5`,
//! `config/client-tls.json5`), filled by `--certs DIR` (and `--user`). An
//! agent with its certificate runs trials; a session without a certificate, or with one of
//! another CA, or with a wrong password, is not opened; a client certificate may ask but not
//! lease or put.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Duration;

use pushoff_proto::net::CommonArgs;
use pushoff_proto::{LeaseRequest, Message as _, keys};
use pushoff_tests::{Probe, Proc, binary, wait_for, workspace_root};
use zenoh::Wait;

const LONG: Duration = Duration::from_secs(120);

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn shipped_config(name: &str) -> PathBuf {
    workspace_root().join("config").join(name)
}

/// `pushoff-server certs` into `dir/name` for the loopback server.
fn certs(dir: &Path, name: &str) -> PathBuf {
    let out = dir.join(name);
    let made = std::process::Command::new(binary("pushoff-server"))
        .args(["certs", "--out", out.to_str().unwrap(), "--hosts", "127.0.0.1,localhost", "--agents", "2"])
        .output()
        .unwrap();
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    for f in ["ca.pem", "server.pem", "server-key.pem", "agent-1.pem", "agent-2-key.pem", "client-1.pem", "users.txt"] {
        assert!(out.join(f).is_file(), "certs made no {f}");
    }
    out
}

/// `pushoff-server run` of one small campaign with `config`, listening on `endpoint` with the
/// certificates of `certs`.
fn server(dir: &Path, config: &str, endpoint: &str, certs: &Path) -> Proc {
    let skills = dir.join("skills.json");
    std::fs::write(&skills, pushoff_sim::shipped::DEFAULT_LIBRARY_JSON).unwrap();
    let out = dir.join("out");
    let config = shipped_config(config);
    let args = [
        "run",
        "--config",
        config.to_str().unwrap(),
        "--listen",
        endpoint,
        "--certs",
        certs.to_str().unwrap(),
        "--local-agents",
        "0",
        "--skills",
        skills.to_str().unwrap(),
        "--robots",
        "pushbot",
        "--conditions",
        "walking-0-45",
        "--max-evals",
        "13",
        "--out",
        out.to_str().unwrap(),
    ];
    Proc::spawn(&binary("pushoff-server"), &args, dir, "server")
}

/// `pushoff-agent run` as `lab-agent` with `config/client-tls.json5`, the certificates of
/// `certs` and `extra` options.
fn agent(dir: &Path, endpoint: &str, certs: &Path, extra: &[&str]) -> Proc {
    let config = shipped_config("client-tls.json5");
    let mut args = vec!["run", "--config", config.to_str().unwrap(), "--connect", endpoint];
    args.extend_from_slice(&["--certs", certs.to_str().unwrap(), "--id", "lab-agent"]);
    args.extend_from_slice(extra);
    Proc::spawn(&binary("pushoff-agent"), &args, dir, "agent")
}

/// Client options for `endpoint` with a configuration file written from `json5`.
fn client(dir: &Path, name: &str, endpoint: &str, json5: &str) -> CommonArgs {
    let file = dir.join(format!("{name}.json5"));
    std::fs::write(&file, json5).unwrap();
    CommonArgs {
        config: Some(file),
        connect: vec![endpoint.to_owned()],
        mode: Some("client".into()),
        ..CommonArgs::default()
    }
}

/// A probe on an opened session (waiting for the server to listen).
fn probe(args: &CommonArgs, logs: &[&Proc]) -> Probe {
    let session = wait_for(LONG, "a TLS session", logs, || args.open().ok());
    Probe { session, prefix: "pushoff".into() }
}

#[test]
fn mutual_tls_lets_agents_with_certificates_run_trials_and_clients_only_ask() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let dir = tempfile::tempdir().unwrap();
    let ours = certs(dir.path(), "certs");
    let theirs = certs(dir.path(), "other-ca");
    let endpoint = format!("tls/127.0.0.1:{}", pushoff_proto::net::free_local_port().unwrap());
    let server = server(dir.path(), "server-mtls.json5", &endpoint, &ours);
    // A client certificate of ours: it may ask for the status and skills.
    let as_client = CommonArgs {
        config: Some(shipped_config("client-tls.json5")),
        connect: vec![endpoint.clone()],
        certs: Some(ours.clone()),
        identity: Some("client-1".into()),
        ..CommonArgs::default()
    };
    let asker = probe(&as_client, &[&server]);
    wait_for(LONG, "the server's status, for a client", &[&server], || asker.status());
    let skill = asker.session.get("pushoff/skill/pushbot/walking/0/45").timeout(Duration::from_secs(2)).wait().unwrap();
    assert!(skill.recv().unwrap().result().is_ok(), "a client may ask for a skill");
    // ... but not lease (no answer reaches it) or put (dropped before the server sees it).
    let request = LeaseRequest::new("client-1", vec![], 1);
    let _token = asker.session.liveliness().declare_token(keys::agent_key("pushoff", "client-1")).wait().unwrap();
    let lease =
        asker.session.get(keys::lease_key("pushoff", "*")).payload(request.to_json()).timeout(Duration::from_secs(2));
    assert!(lease.wait().unwrap().recv().is_err(), "a client certificate got an answer to a lease request");
    asker.session.put("pushoff/outcome/pushbot/walking-0-45/copy-and-scale~0~0", b"{}".to_vec()).wait().unwrap();
    // No certificate, or one of another CA: no session.
    let ca = ours.join("ca.pem");
    let bare = client(
        dir.path(),
        "bare",
        &endpoint,
        &format!("{{ transport: {{ link: {{ tls: {{ root_ca_certificate: {:?} }} }} }} }}", ca.to_str().unwrap()),
    );
    assert!(bare.open().is_err(), "a session without a certificate was opened");
    let foreign = client(
        dir.path(),
        "foreign",
        &endpoint,
        &format!(
            "{{ transport: {{ link: {{ tls: {{ root_ca_certificate: {:?}, connect_certificate: {:?}, connect_private_key: {:?} }} }} }} }}",
            ca.to_str().unwrap(),
            theirs.join("agent-1.pem").to_str().unwrap(),
            theirs.join("agent-1-key.pem").to_str().unwrap()
        ),
    );
    assert!(foreign.open().is_err(), "a session with a certificate of another CA was opened");
    // An agent with its certificate runs the campaign.
    let agent = agent(dir.path(), &endpoint, &ours, &["--identity", "agent-2"]);
    let s = wait_for(LONG, "the campaign done", &[&server, &agent], || {
        asker.status().filter(|s| s.campaigns_done == s.campaigns)
    });
    // Copy-and-scale, 2 design points (a fifth of 13), two generations of 6.
    assert_eq!(s.trials.completed, 15, "{s:?}");
    // The client's put (`{}`) would be refused as malformed. On a loaded machine Zenoh 1.10.2's
    // TLS link can fail the agent's first writes ("handshake not complete"), Zenoh reconnects
    // within milliseconds, and the server sees the agent's liveliness token go and come back
    // (README, "Securing a lab network"): it issues the agent's trials again, and the agent's
    // late outcomes under the first leases are accepted (or are duplicates, after the re-issue's).
    let r = &s.trials.rejected;
    assert_eq!(r.total(), 0, "no outcome of the agent or the client refused: {s:?}");
    assert!(s.trials.duplicates <= s.trials.reissued, "a duplicate without a re-issue: {s:?}");
    assert_eq!(s.leases_refused, 0, "the client's lease request must not reach the broker: {s:?}");
    drop((server, agent));
}

#[test]
fn passwords_over_tls_let_the_agent_in_and_keep_a_wrong_password_out() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let dir = tempfile::tempdir().unwrap();
    let ours = certs(dir.path(), "certs");
    let endpoint = format!("tls/127.0.0.1:{}", pushoff_proto::net::free_local_port().unwrap());
    let server = server(dir.path(), "server-tls-usrpwd.json5", &endpoint, &ours);
    let as_client = CommonArgs {
        config: Some(shipped_config("client-tls.json5")),
        connect: vec![endpoint.clone()],
        certs: Some(ours.clone()),
        user: Some("client".into()),
        ..CommonArgs::default()
    };
    let asker = probe(&as_client, &[&server]);
    wait_for(LONG, "the server's status, for a client", &[&server], || asker.status());
    let ca = ours.join("ca.pem");
    let wrong = client(
        dir.path(),
        "wrong",
        &endpoint,
        &format!(
            "{{ transport: {{ link: {{ tls: {{ root_ca_certificate: {:?} }} }}, auth: {{ usrpwd: {{ user: \"agent\", password: \"not-the-password\" }} }} }} }}",
            ca.to_str().unwrap()
        ),
    );
    assert!(wrong.open().is_err(), "a session with a wrong password was opened");
    let agent = agent(dir.path(), &endpoint, &ours, &["--user", "agent"]);
    let s = wait_for(LONG, "the campaign done", &[&server, &agent], || {
        asker.status().filter(|s| s.campaigns_done == s.campaigns)
    });
    assert_eq!(s.trials.completed, 15, "{s:?}");
    drop((server, agent));
}
