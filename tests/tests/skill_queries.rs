//! A skill server and a client on separate Zenoh sessions over TCP on loopback.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

use std::sync::atomic::Ordering;
use std::time::Duration;

use pushoff_client::ClientError;
use pushoff_proto::{Condition, Message as _, SkillAnswer, Speed, ThetaSource, keys};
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
fn improvements_are_served_at_once_and_published() {
    use zenoh::Wait;
    let prefix = "improve";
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
    let before = first_answer(Duration::from_secs(10), || client.skill("pushbot", &condition)).unwrap();
    assert_eq!(before.theta.as_ref().unwrap().source, ThetaSource::CopyAndScale);
    std::thread::sleep(Duration::from_millis(300)); // let the subscription reach the router

    // Three better outcomes and a worse one, as a campaign reports them.
    let outcome = |phi: f64, cost: f64| pushoff_proto::RolloutOutcome {
        cost_total: cost,
        pos_error_m: Some(cost / 100.0),
        contact: true,
        first_contact_s: Some(0.5),
        ..pushoff_proto::RolloutOutcome::failed("pushbot", condition, phi, 0.004)
    };
    for (k, (phi, cost)) in [(0.0, 90.0), (-10.0, 70.0), (-20.0, 75.0), (-25.0, 50.0)].into_iter().enumerate() {
        pushoff_server::serve_improvement(
            &server.session,
            &server.service.store,
            prefix,
            (&outcome(phi, cost), 6 * k as u64 + 1),
            &pushoff_proto::COST_WEIGHTS,
        );
    }
    let mut published = Vec::new();
    while let Ok(Some(sample)) = skills.recv_timeout(Duration::from_millis(500)) {
        assert_eq!(sample.key_expr().as_str(), keys::skill_key(prefix, "pushbot", &condition));
        published.push(SkillAnswer::from_json(&sample.payload().to_bytes()).unwrap());
    }
    let costs: Vec<f64> = published.iter().map(|a| a.theta.as_ref().unwrap().cost_total.unwrap()).collect();
    assert_eq!(costs, [90.0, 70.0, 50.0], "the worse one is neither taken nor published");
    let revisions: Vec<u64> = published.iter().map(|a| a.revision).collect();
    assert!(revisions.windows(2).all(|w| w[1] > w[0]), "{revisions:?}");
    // A query now gets the best theta.
    let after = client.skill("pushbot", &condition).unwrap();
    assert_eq!(after.theta, published.last().unwrap().theta);
    assert_eq!(after.theta.as_ref().unwrap().source, ThetaSource::Optimised);
}

#[test]
fn wildcard_queries_get_one_reply_per_matching_skill() {
    let server = TestServer::start("wild");
    let client = server.client("wild");
    let _ = first_answer(Duration::from_secs(10), || client.skill("human", &shipped_library().skills[0].condition));
    let answers = client.get_all("wild/skill/*/walking/0/45").unwrap();
    let mut robots: Vec<String> = answers.iter().map(|a| a.as_ref().unwrap().robot.clone()).collect();
    robots.sort();
    assert_eq!(robots, ["ballbot", "human", "pushbot"]);
    let all = client.get_all("wild/skill/ballbot/**").unwrap();
    assert_eq!(all.len(), 18);
    assert!(all.iter().all(|a| a.as_ref().is_ok_and(|a| a.robot == "ballbot" && !a.interpolated)));
    let jog = client.get_all("wild/skill/pushbot/jogging/45/*").unwrap();
    assert_eq!(jog.len(), 5);
    // A wildcard that matches nothing says so.
    let none = client.get_all("wild/skill/robbie/**").unwrap();
    match &none[..] {
        [Err(ClientError::Refused { error, .. })] => assert!(error.contains("matches no skill"), "{error}"),
        other => panic!("{other:?}"),
    }
    // A 5 kB key is quoted back in at most about 200 characters.
    let long = format!("wild/skill/ballbot/walking/0/{}", "9".repeat(5000));
    match client.get(&long) {
        Err(ClientError::Refused { error, .. }) => assert!(error.len() < 400, "{} characters", error.len()),
        other => panic!("{other:?}"),
    }
}

#[test]
fn wildcard_trajectory_queries_get_one_trajectory_per_robot_and_grid_condition() {
    use pushoff_proto::{PushTrajectory, TrajectoryFrame};
    let server = TestServer::start("wildt");
    let client = server.client("wildt");
    first_answer(Duration::from_secs(10), || client.skill("ballbot", &shipped_library().skills[0].condition)).unwrap();
    let args = pushoff_proto::net::CommonArgs {
        connect: vec![server.endpoint.clone()],
        mode: Some("client".into()),
        ..Default::default()
    };
    let session = args.open().unwrap();
    let get = |selector: &str| -> Vec<Result<(String, PushTrajectory), String>> {
        let replies = pushoff_proto::net::query(&session, selector, Duration::from_secs(3)).unwrap();
        let mut out = Vec::new();
        while let Ok(r) = replies.recv() {
            out.push(match r.result() {
                Ok(s) => {
                    Ok((s.key_expr().as_str().to_owned(), PushTrajectory::from_json(&s.payload().to_bytes()).unwrap()))
                }
                Err(e) => Err(String::from_utf8_lossy(&e.payload().to_bytes()).into_owned()),
            });
        }
        out
    };
    // Every served robot but `human`, each with its own key, at the parameters asked.
    let both = get("wildt/trajectory/*/walking/0/45?rate_hz=100;frame=body");
    let mut keys: Vec<String> = both.iter().map(|r| r.as_ref().unwrap().0.clone()).collect();
    keys.sort();
    assert_eq!(keys, ["wildt/trajectory/ballbot/walking/0/45", "wildt/trajectory/pushbot/walking/0/45"]);
    for r in &both {
        let t = &r.as_ref().unwrap().1;
        assert_eq!((t.rate_hz, t.frame.name), (100.0, TrajectoryFrame::Body), "{}", t.robot);
    }
    let ballbot = get("wildt/trajectory/ballbot/**");
    assert_eq!(ballbot.len(), 18, "one per grid condition");
    // A refused parameter refuses every reply, and the service answers on.
    let bad = get("wildt/trajectory/*/walking/0/45?rate_hz=0");
    assert!(bad.iter().all(|r| r.as_ref().is_err_and(|e| e.contains("rate_hz = 0 is outside [1, 2000]"))), "{bad:?}");
    assert!(get("wildt/trajectory/pushbot/1.6/10/50")[0].is_ok());
    assert!(server.service.stats.trajectories.load(Ordering::Relaxed) >= 21);
}

#[test]
fn a_repeated_query_gets_the_kept_bytes_until_its_robot_changes() {
    let prefix = "kept";
    let server = TestServer::start(prefix);
    let client = server.client(prefix);
    let lib = shipped_library();
    let condition = lib.skills[3].condition;
    let walking = pushoff_proto::SpeedQuery::Class(condition.speed);
    let params = pushoff_proto::TrajectoryParams::default();
    let traj = |robot: &str, p: &pushoff_proto::TrajectoryParams| {
        client.trajectory(robot, walking, condition.entry_deg, condition.exit_deg, p).unwrap()
    };
    let kept = || server.service.stats.kept.load(Ordering::Relaxed);
    first_answer(Duration::from_secs(10), || client.skill("pushbot", &condition)).unwrap();
    let (first, k0) = (traj("pushbot", &params), kept());
    let again = traj("pushbot", &params);
    assert_eq!(kept(), k0 + 1, "the second query of the same key is answered from what was kept");
    assert_eq!(again.to_json(), first.to_json());
    // Other selector parameters are another reply.
    let coarse = pushoff_proto::TrajectoryParams { rate_hz: 100.0, ..params };
    let slow = traj("pushbot", &coarse);
    assert_eq!(kept(), k0 + 1);
    assert!(slow.points.len() < first.points.len(), "{} vs {}", slow.points.len(), first.points.len());
    let ballbot = traj("ballbot", &params);

    // An improvement of the PushBot: its next answers are new, the Ballbot's still kept.
    let outcome = pushoff_proto::RolloutOutcome {
        cost_total: 10.0,
        pos_error_m: Some(0.1),
        contact: true,
        first_contact_s: Some(0.5),
        ..pushoff_proto::RolloutOutcome::failed("pushbot", condition, -12.5, 0.004)
    };
    pushoff_server::serve_improvement(
        &server.session,
        &server.service.store,
        prefix,
        (&outcome, 7),
        &pushoff_proto::COST_WEIGHTS,
    );
    let k1 = kept();
    let after = traj("pushbot", &params);
    assert_eq!(kept(), k1, "a changed robot's answer is made afresh");
    assert_eq!(after.theta.phi_deg, -12.5);
    assert!(after.revision > first.revision);
    assert_eq!(traj("ballbot", &params).to_json(), ballbot.to_json());
    assert_eq!(kept(), k1 + 1, "the other robot's reply is still the kept one");
    let skill = client.skill("pushbot", &condition).unwrap();
    assert_eq!(skill.theta.unwrap().phi_deg, -12.5);

    // Wildcard queries are answered afresh, one reply per match.
    let k2 = kept();
    let all = client
        .get_all(&format!("{prefix}/skill/*/{}/{}/{}", condition.speed, condition.entry_deg, condition.exit_deg))
        .unwrap();
    assert!(all.len() >= 2, "{}", all.len());
    assert_eq!(kept(), k2);
    assert!(!server.service.cache.is_empty());
}
