//! The binaries run on a machine that has only them: copied into a temporary folder and started
//! there with the checkout hidden, `pushoff-agent rollout` simulates a shipped robot with the
//! shipped skills, and `pushoff-server serve` answers for a second.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use pushoff_proto::{Message as _, RolloutOutcome};
use pushoff_tests::{binary, run_without_checkout};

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
