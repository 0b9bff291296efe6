//! The campaign engine with a stand-in evaluator whose optimum is known, and the Table III
//! outputs.

// Test helpers outside #[test] functions may unwrap too: a panic is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use pushoff_proto::{CampaignResult, ConditionSkill, RobotSummary, RolloutOutcome, SkillLibrary, StopReason};
use pushoff_server::{
    CampaignError, Evaluator, Stopping, TABLE3_COLUMNS, TrialSpec, WallBound, paper_table3, table3_csv, table3_markdown,
};
use pushoff_sim::{Robot, shipped};

fn pushbot() -> Robot {
    shipped::robot("pushbot").unwrap()
}

fn library() -> SkillLibrary {
    shipped::library().unwrap()
}

fn run_campaign(
    robot: &RobotSummary,
    skill: &ConditionSkill,
    evaluator: &dyn Evaluator,
    seed: u64,
    stopping: &Stopping,
) -> CampaignResult {
    pushoff_server::run_campaign(robot, skill, evaluator, seed, stopping, &mut |_, _| {}).unwrap()
}

/// Cost (phi - 30)^2 / 100 + (1e4 (1/k - 0.004))^2 with a position error that follows it.
struct Bowl;

impl Evaluator for Bowl {
    fn evaluate(
        &self,
        robot: &str,
        skill: &ConditionSkill,
        trials: &[TrialSpec],
    ) -> Result<Vec<RolloutOutcome>, CampaignError> {
        Ok(trials
            .iter()
            .map(|t| {
                let (phi, inv_k) = (t.phi_deg, t.inv_k);
                let c = (phi - 30.0).powi(2) / 100.0 + (1e4 * (inv_k - 0.004)).powi(2);
                RolloutOutcome {
                    cost_total: c,
                    cost_position: Some(c / 100.0),
                    pos_error_m: Some(c / 100.0),
                    impulse_n_s: 1.0,
                    max_force_n: 10.0,
                    contact: true,
                    first_contact_s: Some(0.5),
                    ..RolloutOutcome::failed(robot, skill.condition, phi, inv_k)
                }
            })
            .collect())
    }
}

/// Two basins in phi: a wide, shallow one at phi = +40 deg (cost 20 at its bottom) around the
/// start, and a narrower one at phi = -70 deg (cost 0), as a push off the wall can work turning
/// either way.
struct TwoBasins;

impl Evaluator for TwoBasins {
    fn evaluate(
        &self,
        robot: &str,
        skill: &ConditionSkill,
        trials: &[TrialSpec],
    ) -> Result<Vec<RolloutOutcome>, CampaignError> {
        Ok(trials
            .iter()
            .map(|t| {
                let (phi, inv_k) = (t.phi_deg, t.inv_k);
                let k = (1e4 * (inv_k - 0.004)).powi(2);
                let wide = 20.0 + (phi - 40.0).powi(2) / 50.0;
                let narrow = (phi + 70.0).powi(2) / 10.0;
                let c = wide.min(narrow) + k;
                RolloutOutcome {
                    cost_total: c,
                    pos_error_m: Some(c / 100.0),
                    contact: true,
                    first_contact_s: Some(0.5),
                    ..RolloutOutcome::failed(robot, skill.condition, phi, inv_k)
                }
            })
            .collect())
    }
}

#[test]
fn restarts_find_the_other_basin_within_the_budget() {
    let robot = pushbot().summary();
    let lib = library();
    let (mut single_found, mut restart_found) = (0, 0);
    for seed in 0..8 {
        // The paper's campaign: one run from copy-and-scale, no design, no restart.
        let once = Stopping { max_restarts: 0, design_per_dim: 0, ..Stopping::default() };
        let a = run_campaign(&robot, &lib.skills[0], &TwoBasins, seed, &once);
        let b = run_campaign(&robot, &lib.skills[0], &TwoBasins, seed, &Stopping::default());
        assert!(b.evaluations <= Stopping::default().max_evaluations + 24, "{}", b.evaluations);
        assert!(b.best.cost_total < 5.0 || b.best.cost_total <= a.best.cost_total, "{:?} vs {:?}", b.best, a.best);
        single_found += usize::from(a.best.cost_total < 5.0);
        restart_found += usize::from(b.best.cost_total < 5.0);
        if b.best.cost_total < 5.0 {
            assert!((b.best.phi_deg + 70.0).abs() < 7.0, "{:?}", b.best);
        }
    }
    eprintln!(
        "narrow basin found: {single_found} of 8 seeds by one run, {restart_found} of 8 with the design and restarts"
    );
    assert!(restart_found >= 7, "{restart_found} of 8");
    assert!(restart_found > single_found, "restarts must add something: {single_found} vs {restart_found}");
}

#[test]
fn campaign_finds_the_known_optimum_and_reports_it() {
    let robot = pushbot().summary();
    let lib = library();
    let stop = Stopping {
        max_evaluations: 600,
        tol_cost: 1e-9,
        stall_generations: 30,
        tol_u: 1e-7,
        max_restarts: 0,
        ..Stopping::default()
    };
    let r = run_campaign(&robot, &lib.skills[1], &Bowl, 3, &stop);
    assert!((r.best.phi_deg - 30.0).abs() < 0.5, "{:?}", r.best);
    assert!((r.best.inv_k - 0.004).abs() < 1e-4, "{:?}", r.best);
    assert!(r.best.cost_total < r.copy_and_scale.cost_total);
    assert!(r.copy_and_scale.phi_deg.abs() < 1e-12);
    assert!(r.best_cost_per_generation.windows(2).all(|w| w[1] <= w[0]));
    // Same seed, same result.
    let again = run_campaign(&robot, &lib.skills[1], &Bowl, 3, &stop);
    assert_eq!(serde_json::to_string(&again).unwrap(), serde_json::to_string(&r).unwrap());

    let csv = table3_csv(std::slice::from_ref(&r));
    assert_eq!(csv.lines().next().unwrap(), TABLE3_COLUMNS.join(","));
    let paper_header =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../skill/data/table3.csv")).unwrap();
    assert_eq!(csv.lines().next(), paper_header.lines().next());
    let md = table3_markdown(&[r], "test", &[], &[]);
    assert!(md.contains("walking-0-45") && md.contains("/ -85.8") && md.contains("3 of 18"), "{md}");
}

#[test]
fn report_writes_paths_convergence_and_best_rollout_mcaps() {
    let robot = pushbot().summary();
    let lib = library();
    let stop = Stopping { max_evaluations: 12, ..Stopping::default() };
    let results: Vec<_> = [0, 6].iter().map(|&k| run_campaign(&robot, &lib.skills[k], &Bowl, 1, &stop)).collect();
    let dir = tempfile::tempdir().unwrap();
    let files = pushoff_server::write_report(&results, &[pushbot()], &lib, dir.path()).unwrap();
    assert_eq!(files.len(), 5, "{files:?}");
    let fig = std::fs::read_to_string(dir.path().join("plots/fig_paths_pushbot.svg")).unwrap();
    assert!(fig.contains("walking, entry 45 deg") && fig.contains("exit 45"));
    assert!(dir.path().join("plots/convergence_pushbot.svg").exists());
    // Fig. 9: the optimised pushes with their targets and push-off directions; Fig. 8: the skill
    // on the human and the robot.
    let fig9 = std::fs::read_to_string(dir.path().join("plots/fig9_pushbot.svg")).unwrap();
    assert!(fig9.contains("target, 0.2 m") && fig9.contains("target push-off") && fig9.contains("achieved"), "fig9");
    let fig8 = std::fs::read_to_string(dir.path().join("plots/fig8_skill_on_bodies.svg")).unwrap();
    assert!(fig8.contains("the human") && fig8.contains("pushbot (") && fig8.contains("workspace"), "fig8");
    // One MCAP for the robot, holding both cases one after the other.
    let bytes = std::fs::read(dir.path().join("mcap/pushbot.mcap")).unwrap();
    let (mut cases, mut outcomes, mut last_time) = (Vec::new(), 0, 0);
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert!(m.log_time >= last_time, "one clock across the cases");
        last_time = m.log_time;
        match m.channel.topic.as_str() {
            "/rollout/case" => {
                let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                cases.push((v["case"].as_str().unwrap().to_owned(), v["start_s"].as_f64().unwrap()));
            }
            "/rollout/outcome" => outcomes += 1,
            _ => {}
        }
    }
    let names: Vec<&str> = cases.iter().map(|c| c.0.as_str()).collect();
    assert_eq!(names, [lib.skills[0].condition.name(), lib.skills[6].condition.name()]);
    assert!(cases[1].1 > 2.0, "the second case starts after the first: {cases:?}");
    assert_eq!(outcomes, 2);
}

#[test]
fn same_seed_same_table3_csv_with_real_rollouts() {
    let robot = pushbot().summary();
    let lib = library();
    let stop = Stopping { max_evaluations: 12, ..Stopping::default() };
    let local = pushoff_server::LocalEvaluator::new(vec![pushbot()]);
    let run = |seed| table3_csv(&[run_campaign(&robot, &lib.skills[9], &local, seed, &stop)]);
    let a = run(5);
    assert_eq!(a, run(5));
    assert_eq!(a.lines().count(), 2);
}

#[test]
fn table3_md_says_where_and_why_we_fall_short() {
    let lib = library();
    // 18 PushBot cases, every one 0.5 m off with 30 deg of heading error: worse than the paper.
    let results: Vec<pushoff_server::CampaignResult> = lib
        .skills
        .iter()
        .map(|s| {
            let best = RolloutOutcome {
                cost_total: 100.0 * 0.5 + 30.0 + 20.0,
                cost_position: Some(0.5),
                cost_angle: Some(2000.0),
                cost_heading: Some(30.0),
                pos_error_m: Some(0.5),
                contact: true,
                first_contact_s: Some(0.5),
                ..RolloutOutcome::failed("pushbot", s.condition, 0.0, 0.001)
            };
            CampaignResult {
                campaign: format!("pushbot/{}", s.condition).parse().unwrap(),
                copy_and_scale: best.clone(),
                best,
                best_cost_per_generation: vec![100.0],
                evaluations: 240,
                stopped_by: vec![StopReason::TolCost, StopReason::MaxEvaluations],
                weights: None,
            }
        })
        .collect();
    let md = table3_markdown(&results, "test", &[pushbot().summary()], &[]);
    assert!(md.contains("pushbot on \"paper\" with the force as offset"), "{md}");
    let why = md.split("## Where we do worse than the paper, and why").nth(1).expect("a shortfall section");
    assert!(why.contains("pushbot: mean e_p 0.50 m against the paper's 0.56 m, 0 against 3 cases"), "{why}");
    assert!(why.contains("average 50.0 here"), "{why}");
    assert!(why.contains("mean heading error c_h: 30.0 deg"), "{why}");
    assert!(why.contains("18 of 18 campaigns ended on the evaluation budget"), "{why}");
    // ... and the file ends with the summary per robot.
    let summary = md.rsplit("## Summary per robot").next().unwrap();
    // ours / paper: mean e_p, cases under 0.2 m, mean c_t, F+ range, J range.
    let paper_ct = paper_table3().iter().filter(|p| p.robot == "pushbot").map(|p| p.values[1]).sum::<f64>() / 18.0;
    let row = format!(
        "| pushbot | paper | 0.50 / 0.56 | 0 of 18 / 3 of 18 | 100.0 / {paper_ct:.1} | 0-0 / 3-49 | 0.00-0.00 / 0.05-1.51 |"
    );
    assert!(summary.trim_end().ends_with(&row), "{summary}\nexpected {row}");
    assert!(why.contains("mean c_t 100.0 against"), "{why}");
    assert!(!md.contains("## What the wall allows"), "no bounds, no section");

    // With the wall's bounds: a paper row below its bound is named (the paper's jogging-0-45
    // e_p is 0.14 m), one above is not (walking-45-60: 0.03 m against a bound of 0).
    let bound = |condition: &str, e_p_min_m: f64| WallBound {
        robot: "pushbot".into(),
        condition: condition.into(),
        friction: 0.5,
        e_p_min_m,
    };
    let bounds = [bound("jogging-0-45", 0.88), bound("walking-45-60", 0.0)];
    let md = table3_markdown(&results, "test", &[pushbot().summary()], &bounds);
    let wall = md.split("## What the wall allows").nth(1).expect("a wall section");
    let line = wall.lines().find(|l| l.starts_with("- pushbot")).expect("a pushbot line");
    assert!(line.contains("wall friction 0.5: least e_p per case jogging-0-45 0.88, walking-45-60 0.00"), "{line}");
    assert!(line.contains("mean 0.44 m (ours 0.50 m), 1 of 2 cases with a bound below 0.2 m"), "{line}");
    assert!(line.contains("out of reach of this model: jogging-0-45 (0.14 < 0.88)."), "{line}");
    assert!(!line.contains("walking-45-60 (0.03"), "{line}");
}
