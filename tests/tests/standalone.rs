//! The binaries run on a machine that has only them: copied into a temporary folder and started
//! there with the checkout hidden, `pushoff-agent rollout` simulates a shipped robot with the
//! shipped skills, and `pushoff-server serve` answers for a second. An agent pointed at a server
//! that hands out no trials (`serve`, not `run`) says so while it waits.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use pushoff_proto::{Message as _, RolloutOutcome};
use pushoff_tests::{Proc, binary, run_without_checkout, wait_for};

#[test]
fn agent_and_server_binaries_run_without_a_checkout() {
    let (out, _dir) = run_without_checkout(
        &binary("pushoff-agent"),
        &["rollout", "--robot", "pushbot", "--condition", "walking-0-45", "--phi", "-10", "--inv-k", "0.004", "--json"],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let outcome = RolloutOutcome::from_json(&out.stdout).unwrap();
    assert!(outcome.contact && outcome.robot == "pushbot", "{outcome:?}");

    let port = pushoff_proto::net::free_local_port().unwrap();
    let listen = format!("tcp/127.0.0.1:{port}");
    let (out, _dir) = run_without_checkout(&binary("pushoff-server"), &["serve", "--for-s", "1", "--listen", &listen]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}\n{stdout}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("skills of ballbot, human, pushbot") && stdout.contains(&listen), "{stdout}");
}

#[test]
fn an_agent_of_a_server_that_hands_out_no_trials_says_so_while_it_waits() {
    let dir = tempfile::tempdir().unwrap();
    let port = pushoff_proto::net::free_local_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let server = Proc::spawn(&binary("pushoff-server"), &["serve", "--listen", &endpoint], dir.path(), "server");
    wait_for(std::time::Duration::from_secs(30), "the server listening", &[&server], || {
        server.output().contains("listening on").then_some(())
    });
    let mut agent = Proc::spawn(
        &binary("pushoff-agent"),
        &["run", "--connect", &endpoint, "--id", "lonely", "--workers", "1"],
        dir.path(),
        "agent",
    );
    let said = wait_for(
        std::time::Duration::from_secs(30),
        "the agent saying why it has no trial",
        &[&agent, &server],
        || agent.output().lines().find(|l| l.contains("no answer to its lease requests")).map(str::to_owned),
    );
    assert!(said.starts_with("agent lonely: no answer to its lease requests for 10 s"), "{said}");
    assert!(said.contains(&format!("serving at {endpoint} with prefix pushoff?")), "{said}");
    assert!(said.contains("`pushoff-server serve` hands out no trials"), "{said}");
    agent.signal("TERM");
    assert!(agent.wait_exit(std::time::Duration::from_secs(10)).success(), "{}", agent.output());
    let out = agent.output();
    assert_eq!(out.matches("no answer to its lease requests").count(), 1, "said once: {out}");
    assert!(out.contains("agent lonely: stopped after 0 trials"), "{out}");
}
