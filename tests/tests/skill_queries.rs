//! A skill server and a client on separate Zenoh sessions over TCP on loopback.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::atomic::Ordering;
use std::time::Duration;

use pushoff_client::ClientError;
use pushoff_proto::{Condition, Speed};
use pushoff_tests::{TestServer, first_answer, shipped_library};

#[test]
fn skills_are_answered_on_and_off_the_grid_and_bad_queries_are_refused() {
    let server = TestServer::start("pushoff");
    let client = server.client("pushoff");
    let lib = shipped_library();
    let grid = lib.skills[4].condition;

    // On the grid: the library's skill and the robot's copy-and-scale theta.
    let a = first_answer(Duration::from_secs(10), || client.skill("ballbot", &grid)).unwrap();
    assert!(!a.interpolated);
    assert_eq!(a.skill, lib.skills[4]);
    assert_eq!(a.theta.as_ref().unwrap().source, "copy-and-scale");

    // Off the grid: a blend, said so.
    let off = Condition::new(Speed::Jogging, 20.0, 50.0).unwrap();
    let a = client.skill("pushbot", &off).unwrap();
    assert!(a.interpolated && a.blend.len() == 4, "{:?}", a.blend);
    assert_eq!(a.condition, off);
    assert!(client.skill("human", &off).unwrap().theta.is_none());

    // Bad queries get error replies naming what was wrong.
    let refused = |key: &str| match client.get(key) {
        Err(ClientError::Refused { error, .. }) => error,
        other => panic!("{key}: expected a refusal, got {other:?}"),
    };
    assert!(refused("pushoff/skill/ballbot/walking/nan/45").contains("entry_deg must be a finite number"));
    assert!(refused("pushoff/skill/ballbot/walking/0/91").contains("exit_deg = 91 is outside [0, 90]"));
    assert!(
        refused("pushoff/skill/robbie/walking/0/45")
            .contains("unknown robot \"robbie\" (served: ballbot, human, pushbot)")
    );
    assert!(refused("pushoff/skill/ballbot/crawling/0/45").contains("unknown speed"));
    assert!(refused("pushoff/skill/ballbot/walking/45").contains("expected PREFIX/skill/ROBOT/SPEED/ENTRY/EXIT"));

    // ... and the server keeps serving.
    let again = client.skill("ballbot", &grid).unwrap();
    assert_eq!(again.skill, lib.skills[4]);
    assert!(server.service.stats.answered.load(Ordering::Relaxed) >= 4);
    assert_eq!(server.service.stats.refused.load(Ordering::Relaxed), 5);
}

#[test]
fn a_client_without_a_server_says_so_in_time() {
    let port = pushoff_proto::net::free_local_port().unwrap();
    let args = pushoff_proto::net::CommonArgs {
        connect: vec![format!("tcp/127.0.0.1:{port}")],
        mode: Some("peer".into()),
        ..Default::default()
    };
    // A peer does not need the endpoint to be up to open; the query then finds nobody.
    let client = pushoff_client::SkillClient::connect(&args, Duration::from_millis(300)).unwrap();
    let c = shipped_library().skills[0].condition;
    match client.skill("ballbot", &c) {
        Err(ClientError::NoAnswer { timeout_ms, .. }) => assert_eq!(timeout_ms, 300),
        other => panic!("expected no answer, got {other:?}"),
    }
}
