//! The campaign engine with a stand-in evaluator whose optimum is known, and the Table III
//! outputs.

// Test helpers outside #[test] functions may unwrap too: a panic is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use pushoff_proto::{ConditionSkill, RolloutOutcome, SkillLibrary};
use pushoff_server::{Evaluator, Stopping, TABLE3_COLUMNS, run_campaign, table3_csv, table3_markdown};
use pushoff_sim::{Robot, robots_dir};

/// Cost (phi - 30)^2 / 100 + (1e4 (1/k - 0.004))^2 with a position error that follows it.
struct Bowl;

impl Evaluator for Bowl {
    fn evaluate(&self, robot: &Robot, skill: &ConditionSkill, trials: &[(f64, f64)]) -> Vec<RolloutOutcome> {
        trials
            .iter()
            .map(|&(phi, inv_k)| {
                let c = (phi - 30.0).powi(2) / 100.0 + (1e4 * (inv_k - 0.004)).powi(2);
                RolloutOutcome {
                    cost_total: c,
                    cost_position: c / 100.0,
                    pos_error_m: c / 100.0,
                    impulse_ns: 1.0,
                    max_force_n: 10.0,
                    contact: true,
                    ..RolloutOutcome::failed(&robot.config.name, skill.condition, phi, inv_k)
                }
            })
            .collect()
    }
}

#[test]
fn campaign_finds_the_known_optimum_and_reports_it() {
    let robot = Robot::load(&robots_dir().join("pushbot.toml")).unwrap();
    let lib = SkillLibrary::from_json(&std::fs::read_to_string(robots_dir().join("../skills/default.json")).unwrap())
        .unwrap();
    let stop = Stopping { max_evaluations: 600, tol_cost: 1e-9, stall_generations: 30, tol_u: 1e-7 };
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
    let md = table3_markdown(&[r], "test");
    assert!(md.contains("walking-0-45") && md.contains("/ -85.8") && md.contains("3 of 18"), "{md}");
}

#[test]
fn report_writes_paths_convergence_and_best_rollout_mcaps() {
    let robot = Robot::load(&robots_dir().join("pushbot.toml")).unwrap();
    let lib = SkillLibrary::from_json(&std::fs::read_to_string(robots_dir().join("../skills/default.json")).unwrap())
        .unwrap();
    let stop = Stopping { max_evaluations: 12, ..Stopping::default() };
    let results: Vec<_> = [0, 6].iter().map(|&k| run_campaign(&robot, &lib.skills[k], &Bowl, 1, &stop)).collect();
    let dir = tempfile::tempdir().unwrap();
    let files = pushoff_server::write_report(&results, std::slice::from_ref(&robot), &lib, dir.path()).unwrap();
    assert_eq!(files.len(), 4, "{files:?}");
    let fig = std::fs::read_to_string(dir.path().join("plots/fig_paths_pushbot.svg")).unwrap();
    assert!(fig.contains("walking, entry 45 deg") && fig.contains("exit 45"));
    assert!(dir.path().join("plots/convergence_pushbot.svg").exists());
    let mcap = std::fs::read(dir.path().join("mcap/pushbot-walking-45-45.mcap")).unwrap();
    assert!(mcap.len() > 1000 && mcap.starts_with(b"\x89MCAP"));
}

#[test]
fn same_seed_same_table3_csv_with_real_rollouts() {
    let robot = Robot::load(&robots_dir().join("pushbot.toml")).unwrap();
    let lib = SkillLibrary::from_json(&std::fs::read_to_string(robots_dir().join("../skills/default.json")).unwrap())
        .unwrap();
    let stop = Stopping { max_evaluations: 12, ..Stopping::default() };
    let run = |seed| table3_csv(&[run_campaign(&robot, &lib.skills[9], &pushoff_server::LocalEvaluator, seed, &stop)]);
    let a = run(5);
    assert_eq!(a, run(5));
    assert_eq!(a.lines().count(), 2);
}
