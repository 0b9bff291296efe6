//! A skill server and a client on separate Zenoh sessions over TCP on loopback.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::atomic::Ordering;
use std::time::Duration;

use pushoff_client::ClientError;
use pushoff_proto::{CampaignStatus, Condition, Message as _, SkillAnswer, Speed, ThetaSource, keys};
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
    assert_eq!(a.theta.as_ref().unwrap().source, ThetaSource::CopyAndScale);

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

#[test]
fn online_refinement_is_served_and_published() {
    use zenoh::Wait;
    let prefix = "refine";
    let server = TestServer::start(prefix);
    let client = server.client(prefix);
    let lib = shipped_library();
    let condition = lib.skills[5].condition;
    // A second session listens to the publications.
    let args = pushoff_proto::net::CommonArgs {
        connect: vec![server.endpoint.clone()],
        mode: Some("client".into()),
        prefix: prefix.into(),
        ..Default::default()
    };
    let listener = args.open().unwrap();
    let skills = listener.declare_subscriber(keys::robot_skills_key_expr(prefix, "pushbot")).wait().unwrap();
    let statuses = listener.declare_subscriber(keys::robot_campaigns_key_expr(prefix, "pushbot")).wait().unwrap();
    let before = first_answer(Duration::from_secs(10), || client.skill("pushbot", &condition)).unwrap();
    assert_eq!(before.theta.as_ref().unwrap().source, ThetaSource::CopyAndScale);
    std::thread::sleep(Duration::from_millis(300)); // let the subscriptions reach the router

    let evaluator = pushoff_server::LocalEvaluator::new(vec![pushoff_tests::shipped_robot("pushbot")]);
    let plan = pushoff_server::RefinePlan {
        robots: vec!["pushbot".into()],
        conditions: vec![condition],
        stopping: pushoff_server::Stopping { max_evaluations: 13, ..Default::default() },
        seed: 3,
    };
    pushoff_server::refine(&server.session, &server.service.store, prefix, &evaluator, &plan).unwrap();

    // Every improvement was published on the condition's skill key, each better than the last.
    let mut published = Vec::new();
    while let Ok(Some(sample)) = skills.recv_timeout(Duration::from_millis(500)) {
        assert_eq!(sample.key_expr().as_str(), pushoff_proto::keys::skill_key(prefix, "pushbot", &condition));
        published.push(SkillAnswer::from_json(&sample.payload().to_bytes()).unwrap());
    }
    assert!(!published.is_empty(), "no improvement was published");
    let costs: Vec<f64> = published.iter().map(|a| a.theta.as_ref().unwrap().cost_total.unwrap()).collect();
    assert!(costs.windows(2).all(|w| w[1] < w[0]), "{costs:?}");
    let revisions: Vec<u64> = published.iter().map(|a| a.revision).collect();
    assert!(revisions.windows(2).all(|w| w[1] > w[0]), "{revisions:?}");
    // The last status says done, with the best cost published last.
    let mut last = None;
    while let Ok(Some(sample)) = statuses.recv_timeout(Duration::from_millis(500)) {
        last = Some(CampaignStatus::from_json(&sample.payload().to_bytes()).unwrap());
    }
    let last = last.expect("campaign statuses were published");
    assert!(last.done && last.evaluations >= 13, "{last:?}");
    assert!((last.best.unwrap().cost_total - costs[costs.len() - 1]).abs() < 1e-9);
    // A query now gets the refined theta.
    let after = client.skill("pushbot", &condition).unwrap();
    assert_eq!(after.theta, published.last().unwrap().theta);
    assert_eq!(after.theta.as_ref().unwrap().source, ThetaSource::Optimised);
}
