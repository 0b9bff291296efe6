//! The skill store: answers on the grid, interpolation off it, thetas from campaigns.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::float_cmp)]

use pushoff_proto::{Condition, RobotSummary, SkillLibrary, ThetaSource};
use pushoff_server::{AnswerError, SkillStore};
use pushoff_sim::shipped;
use pushoff_skill::blend_weights;

fn setup() -> (SkillLibrary, Vec<RobotSummary>) {
    let lib = shipped::library().unwrap();
    let robots = ["pushbot", "ballbot"].map(|n| shipped::robot(n).unwrap().summary());
    (lib, robots.into())
}

#[test]
fn grid_conditions_answer_the_library_and_copy_and_scale() {
    let (lib, robots) = setup();
    let store = SkillStore::new(lib.clone(), &robots);
    assert_eq!(store.robots(), ["ballbot", "human", "pushbot"]);
    for skill in &lib.skills {
        let a = store.answer("ballbot", &skill.condition).unwrap();
        assert!(!a.interpolated);
        assert_eq!(&a.skill, skill);
        let t = a.theta.unwrap();
        assert_eq!((t.phi_deg, t.source), (0.0, ThetaSource::CopyAndScale));
        assert!(t.inv_k > 0.0 && t.inv_k <= robots[1].inv_k_max);
        assert!(store.answer("human", &skill.condition).unwrap().theta.is_none());
    }
    let e = store.answer("ballbotx", &lib.skills[0].condition).unwrap_err();
    assert_eq!(e, AnswerError::UnknownRobot { robot: "ballbotx".into(), known: "ballbot, human, pushbot".into() });
}

#[test]
fn off_grid_conditions_blend_their_neighbours() {
    let (lib, robots) = setup();
    let store = SkillStore::new(lib.clone(), &robots);
    let at = |s: &str| lib.get(&s.parse().unwrap()).unwrap();
    // Halfway between exits 30 and 45 at entry 0.
    let c = Condition::new(pushoff_proto::Speed::Walking, 0.0, 37.5).unwrap();
    let a = store.answer("pushbot", &c).unwrap();
    assert!(a.interpolated);
    assert_eq!(a.blend.len(), 2);
    assert!(a.blend.iter().all(|b| (b.weight - 0.5).abs() < 1e-12));
    let (p, q) = (at("walking-0-30"), at("walking-0-45"));
    for t in [0.0, 0.3, 0.7, 1.0] {
        let hand = a.skill.hand_in_com.eval(t);
        let (hp, hq) = (p.hand_in_com.eval(t), q.hand_in_com.eval(t));
        for k in 0..3 {
            assert!((hand[k] - 0.5 * (hp[k] + hq[k])).abs() < 1e-12, "hand paths blend exactly");
        }
    }
    // The force is the mean of the two curves, refitted: within 2 % of the larger peak of it at
    // every time.
    let peak = (0..=100)
        .map(|i| {
            let t = f64::from(i) / 100.0;
            let (fp, fq) = (p.force_in_com.eval(t), q.force_in_com.eval(t));
            (0..3).map(|k| fp[k].abs().max(fq[k].abs())).fold(0.0, f64::max)
        })
        .fold(0.0, f64::max);
    for i in 0..=100 {
        let t = f64::from(i) / 100.0;
        let (f, fp, fq) = (a.skill.force_in_com.eval(t), p.force_in_com.eval(t), q.force_in_com.eval(t));
        for k in 0..3 {
            let mean = 0.5 * (fp[k] + fq[k]);
            assert!((f[k] - mean).abs() < 0.02 * peak, "t {t} axis {k}: {} vs {mean} (peak {peak})", f[k]);
        }
    }
    assert!(
        (a.skill.targets.push_off_angle_deg - 0.5 * (p.targets.push_off_angle_deg + q.targets.push_off_angle_deg))
            .abs()
            < 1e-12
    );
    let theta = a.theta.unwrap();
    assert_eq!(theta.source, ThetaSource::Interpolated);
    // Entry 22.5, exit 30: the two rows, each at its exit-30 neighbour(s).
    let w = blend_weights(&lib, &Condition::new(pushoff_proto::Speed::Jogging, 22.5, 30.0).unwrap());
    let names: Vec<String> = w.iter().map(|(i, _)| lib.skills[*i].condition.name()).collect();
    assert_eq!(names, ["jogging-0-30", "jogging-45-30"]);
    assert!((w.iter().map(|x| x.1).sum::<f64>() - 1.0).abs() < 1e-12);
    // Entry 0, exit 10: below the row's first exit, clamped to it (no extrapolation) and said so.
    let a = store.answer("human", &Condition::new(pushoff_proto::Speed::Walking, 0.0, 10.0).unwrap()).unwrap();
    assert!(a.interpolated && a.blend.len() == 1 && a.blend[0].condition.name() == "walking-0-30");
}

#[test]
fn better_campaign_thetas_replace_held_ones_and_bump_the_revision() {
    let (lib, robots) = setup();
    let mut store = SkillStore::new(lib.clone(), &robots);
    let c = lib.skills[3].condition;
    let theta = |cost| pushoff_proto::Theta {
        phi_deg: -20.0,
        inv_k: 0.001,
        cost_total: Some(cost),
        evaluations: 50,
        source: ThetaSource::Optimised,
        time_exponent: None,
    };
    assert!(store.set_theta("ballbot", &c, theta(80.0)));
    assert!(!store.set_theta("ballbot", &c, theta(90.0)), "a worse theta is ignored");
    assert!(!store.set_theta("nobot", &c, theta(1.0)));
    let a = store.answer("ballbot", &c).unwrap();
    assert_eq!(a.revision, 1);
    assert_eq!(a.theta.unwrap(), theta(80.0));
    assert_eq!(store.answer("pushbot", &c).unwrap().revision, 0);
}

#[test]
fn a_speed_in_metres_per_second_blends_walking_and_jogging_by_their_human_approach_speeds() {
    use pushoff_proto::SpeedQuery;
    use pushoff_proto::keys::SkillRequest;
    let (lib, robots) = setup();
    let mut store = SkillStore::new(lib.clone(), &robots);
    let walk = lib.get(&"walking-0-45".parse().unwrap()).unwrap().clone();
    let jog = lib.get(&"jogging-0-45".parse().unwrap()).unwrap().clone();
    let (vw, vj) = (walk.targets.approach_speed_mps.unwrap(), jog.targets.approach_speed_mps.unwrap());
    assert!(vj > vw + 0.3, "the study's jogging is faster: {vw} {vj}");
    // Give the two grid conditions different optimised thetas, to see them blend.
    let theta = |phi, inv_k| pushoff_proto::Theta {
        phi_deg: phi,
        inv_k,
        cost_total: Some(10.0),
        evaluations: 30,
        source: ThetaSource::Optimised,
        time_exponent: None,
    };
    store.set_theta("ballbot", &walk.condition, theta(-20.0, 0.001));
    store.set_theta("ballbot", &jog.condition, theta(40.0, 0.0015));
    let at = |v: f64| {
        let request =
            SkillRequest { robot: "ballbot".into(), speed: SpeedQuery::Mps(v), entry_deg: 0.0, exit_deg: 45.0 };
        store.answer_request(&request).unwrap()
    };
    let quarter = vw + 0.25 * (vj - vw);
    let a = at(quarter);
    assert!(a.interpolated && !a.extrapolated);
    assert_eq!(a.speed_mps, Some(quarter));
    assert_eq!(a.condition.name(), "walking-0-45", "labelled by the speed weighted most");
    let weights: Vec<(String, f64)> = a.blend.iter().map(|b| (b.condition.name(), b.weight)).collect();
    assert_eq!(weights.len(), 2);
    assert!((weights[0].1 - 0.75).abs() < 1e-12 && weights[0].0 == "walking-0-45", "{weights:?}");
    assert!((weights[1].1 - 0.25).abs() < 1e-12 && weights[1].0 == "jogging-0-45", "{weights:?}");
    let t = a.theta.unwrap();
    assert_eq!(t.source, ThetaSource::Interpolated);
    assert!((t.phi_deg - (0.75 * -20.0 + 0.25 * 40.0)).abs() < 1e-12, "{t:?}");
    assert!((t.inv_k - (0.75 * 0.001 + 0.25 * 0.0015)).abs() < 1e-15);
    assert!((a.skill.targets.approach_speed_mps.unwrap() - quarter).abs() < 1e-12);
    let d = 0.75 * walk.duration_s.mean + 0.25 * jog.duration_s.mean;
    assert!((a.skill.duration_s.mean - d).abs() < 1e-12);
    for k in 0..3 {
        let h = 0.75 * walk.hand_in_com.eval(0.4)[k] + 0.25 * jog.hand_in_com.eval(0.4)[k];
        assert!((a.skill.hand_in_com.eval(0.4)[k] - h).abs() < 1e-12, "hand paths blend exactly");
    }
    // At the study's own speeds: its skill; beyond them: the nearest, flagged extrapolated.
    let exact = at(vw);
    assert!(!exact.interpolated && !exact.extrapolated && exact.skill.hand_in_com == walk.hand_in_com);
    let slow = at(0.6);
    assert!(slow.extrapolated && slow.condition.name() == "walking-0-45");
    assert_eq!(slow.theta.unwrap().phi_deg, -20.0);
    let fast = at(2.9);
    assert!(fast.extrapolated && fast.condition.name() == "jogging-0-45");
    assert_eq!(fast.skill.targets.approach_speed_mps, Some(2.9), "the approach of the speed asked");
    // Off the grid and between the speeds: both blends at once, weights summing to 1.
    let request =
        SkillRequest { robot: "pushbot".into(), speed: SpeedQuery::Mps(1.6), entry_deg: 10.0, exit_deg: 50.0 };
    let b = store.answer_request(&request).unwrap();
    assert!(b.blend.len() >= 4, "{:?}", b.blend);
    assert!((b.blend.iter().map(|p| p.weight).sum::<f64>() - 1.0).abs() < 1e-12);
}

/// A campaign that tuned the time exponent: the served theta carries it, off the grid it blends
/// with the robot's own, the trajectory's push lasts what it says, and a campaign of custom
/// weights is ranked by its own objective, not by c_t.
#[test]
fn a_tuned_time_exponent_is_served_blended_and_driven() {
    use pushoff_proto::{CampaignResult, RolloutOutcome, TrajectoryParams, keys::SkillRequest};
    let (lib, robots) = setup();
    let mut store = SkillStore::new(lib.clone(), &robots);
    let c = lib.skills[0].condition;
    let best = |phi: f64, c_t: f64, c_p: f64, e: f64| RolloutOutcome {
        cost_total: c_t,
        cost_position: Some(c_p),
        cost_angle: Some(100.0),
        cost_heading: Some(10.0),
        pos_error_m: Some(c_p),
        contact: true,
        first_contact_s: Some(0.5),
        time_exponent: Some(e),
        ..RolloutOutcome::failed("pushbot", c, phi, 0.004)
    };
    let result = |b: RolloutOutcome| CampaignResult {
        campaign: CampaignResult::name_of("pushbot", &c).parse().unwrap(),
        copy_and_scale: RolloutOutcome { cost_position: Some(5.0), ..b.clone() },
        best: b,
        best_cost_per_generation: vec![1.0],
        evaluations: 30,
        stopped_by: Vec::new(),
        weights: Some([3000.0, 0.01, 1.0]),
    };
    assert_eq!(store.apply_campaigns(&[result(best(-20.0, 60.0, 0.2, 1.25))]).unwrap(), 1);
    let t = store.answer("pushbot", &c).unwrap().theta.unwrap();
    assert_eq!((t.phi_deg, t.time_exponent), (-20.0, Some(1.25)));
    // Higher c_t but lower by the campaign's objective (3000 x 0.1 + 1 + 10 < 3000 x 0.2 + 1 + 10).
    assert_eq!(store.apply_campaigns(&[result(best(-30.0, 70.0, 0.1, 1.5))]).unwrap(), 1);
    assert_eq!(store.answer("pushbot", &c).unwrap().theta.unwrap().time_exponent, Some(1.5));
    // Halfway to a neighbour at the robot's own exponent (0.5): the blend of the two.
    let other = lib
        .skills
        .iter()
        .find(|s| s.condition.speed == c.speed && s.condition.entry_deg == c.entry_deg && s.condition != c)
        .unwrap();
    let mid = Condition::new(c.speed, c.entry_deg, 0.5 * (c.exit_deg + other.condition.exit_deg)).unwrap();
    let blended = store.answer("pushbot", &mid).unwrap().theta.unwrap().time_exponent.unwrap();
    assert!((blended - (0.5 * 1.5 + 0.5 * 0.5)).abs() < 1e-9, "{blended}");
    // The trajectory's push lasts the human mean x s^1.5, not x s^0.5.
    let request = SkillRequest {
        robot: "pushbot".into(),
        speed: pushoff_proto::SpeedQuery::Class(c.speed),
        entry_deg: c.entry_deg,
        exit_deg: c.exit_deg,
    };
    let traj = store.trajectory(&request, &TrajectoryParams::default()).unwrap();
    assert_eq!(traj.time_exponent, 1.5);
    let tuned = RobotSummary { time_exponent: 1.5, ..robots[0].clone() };
    let want = pushoff_skill::retarget::duration_s(&tuned, &lib.skills[0]);
    assert!(
        want > 1.01 * pushoff_skill::retarget::duration_s(&robots[0], &lib.skills[0])
            || want < 0.99 * pushoff_skill::retarget::duration_s(&robots[0], &lib.skills[0])
    );
    assert!((traj.push_duration_s - want).abs() < 1e-9, "{} vs {want}", traj.push_duration_s);
}
