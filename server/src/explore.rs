//! Beyond the paper: campaigns ([`crate::Campaign`]) over a parameter space of your choice
//! ([`ParameterSpace`]): the weights of the cost terms and, optionally, the push's duration as a
//! third skill parameter.
//!
//! The paper tunes theta = (phi, 1/k) against c_t = 100 c_p + 0.01 c_a + c_h (`optimize` and
//! `run` do exactly that by default). [`explore_case`] runs the campaign of its settings' space
//! on this machine's cores and reports the best beside the paper's Table III: with the paper's
//! weights and no exponent range it is `optimize`'s campaign (a test checks it); `run` and
//! `optimize` take the same `--weights` and `--time-exponent`, so what an exploration finds can
//! be served and refined online. The outcomes keep the paper's c_t in `cost_total`, so they
//! compare with Table III as they are.

use pushoff_proto::{ConditionSkill, RolloutOutcome, StopReason};
use pushoff_sim::Robot;
use serde::{Deserialize, Serialize};

use crate::campaign::{ParameterSpace, Stopping, run_campaign_in};
use crate::local::LocalEvaluator;
use crate::table3::PaperRow;

/// What an exploration minimises and over what: the campaign's parameter space (checked by the
/// caller, [`ParameterSpace::check`]) and its stopping rules.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExploreSettings {
    /// The objective's weights and the time exponent's range.
    pub space: ParameterSpace,
    /// Stopping rules and budget.
    pub stopping: Stopping,
}

/// The best of one exploration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExploreResult {
    /// The time exponent of the best rollout.
    pub time_exponent: f64,
    /// Its objective.
    pub objective: f64,
    /// Its outcome (theta in `phi_deg` and `inv_k`; the paper's c_t in `cost_total`).
    pub best: RolloutOutcome,
    /// The copy-and-scale outcome it started from.
    pub copy_and_scale: RolloutOutcome,
    /// Evaluations used, the copy-and-scale rollout included.
    pub evaluations: u64,
    /// Why each CMA-ES run stopped.
    pub stopped_by: Vec<StopReason>,
}

/// Explores one (robot, condition), seeded `seed` (a run seeds it [`pushoff_proto::campaign_seed`]
/// of its seed and the case, as `optimize` seeds a campaign): the campaign of `settings`'
/// parameter space on this machine's cores.
pub fn explore_case(robot: &Robot, skill: &ConditionSkill, settings: &ExploreSettings, seed: u64) -> ExploreResult {
    let space = settings.space;
    let evaluator = LocalEvaluator::new(vec![robot.clone()]);
    let summary = robot.summary();
    let result = run_campaign_in(&summary, skill, &evaluator, (seed, &settings.stopping, space), &mut |_, _| {});
    match result {
        Ok(r) => ExploreResult {
            time_exponent: r.best.time_exponent.unwrap_or(summary.time_exponent),
            objective: space.objective(&r.best),
            best: r.best,
            copy_and_scale: r.copy_and_scale,
            evaluations: r.evaluations,
            stopped_by: r.stopped_by,
        },
        // The local evaluator has the robot and answers every trial: a campaign cannot fail.
        Err(e) => unreachable!("a local campaign of {}: {e}", summary.name),
    }
}

/// One explored (robot, condition), as `pushoff-server explore --json` prints it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExploredCase {
    /// Robot name.
    pub robot: String,
    /// Condition name.
    pub condition: String,
    /// What the exploration found.
    #[serde(flatten)]
    pub result: ExploreResult,
}

/// Mean of the values, NaN for none.
fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    s / n as f64
}

/// Smallest and largest of the values.
fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    v.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)))
}

/// The cases as Markdown: each beside the paper's Table III row where it has one (ours / paper;
/// c_t always by the paper's weights), then per robot the means and ranges beside the paper's
/// over the same conditions (when it has them all) and half its mean e_p.
pub fn explore_markdown(cases: &[ExploredCase], paper: &[PaperRow]) -> String {
    use std::fmt::Write as _;
    let find = |c: &ExploredCase| paper.iter().find(|p| p.robot == c.robot && p.condition == c.condition);
    let pair = |ours: String, theirs: Option<f64>, digits: usize| match theirs {
        Some(v) => format!("{ours} / {v:.digits$}"),
        None => ours,
    };
    let mut md = String::from(
        "| robot | condition | phi (deg) | 1/k | e | objective | c_t | e_p (m) | J (N s) | F+ (N) | evals |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for c in cases {
        let (b, p) = (&c.result.best, find(c).map(|p| p.values));
        let e_p = b.pos_error_m.map_or("-".to_owned(), |e| format!("{e:.2}"));
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.2} | {:.1} | {} | {} | {} | {} | {} |",
            c.robot,
            c.condition,
            pair(format!("{:.1}", b.phi_deg), p.map(|v| v[0]), 1),
            pair(format!("{:.4}", b.inv_k), p.map(|v| v[5]), 4),
            c.result.time_exponent,
            c.result.objective,
            pair(format!("{:.1}", b.cost_total), p.map(|v| v[1]), 1),
            pair(e_p, p.map(|v| v[2]), 2),
            pair(format!("{:.2}", b.impulse_n_s), p.map(|v| v[3]), 2),
            pair(format!("{:.1}", b.max_force_n), p.map(|v| v[4]), 1),
            c.result.evaluations
        );
    }
    md.push_str("\nEach cell with a slash is ours / the paper's Table III; c_t is by the paper's weights (100, 0.01, 1) whatever the objective.\n\n");
    let mut robots: Vec<&str> = Vec::new();
    for c in cases {
        if !robots.contains(&c.robot.as_str()) {
            robots.push(&c.robot);
        }
    }
    for robot in robots {
        let all: Vec<&ExploredCase> = cases.iter().filter(|c| c.robot == robot).collect();
        let ok: Vec<&RolloutOutcome> = all.iter().map(|c| &c.result.best).filter(|b| b.succeeded()).collect();
        let (f_lo, f_hi) = range(ok.iter().map(|b| b.max_force_n));
        let _ = write!(
            md,
            "{robot}: {} of {} cases succeeded; mean e_p {:.3} m, {} under 0.2 m, mean c_t {:.1}, F+ {f_lo:.0}-{f_hi:.0} N",
            ok.len(),
            all.len(),
            mean(ok.iter().map(|b| b.pos_error_or_nan())),
            ok.iter().filter(|b| b.pos_error_or_nan() < crate::table3::NEAR_TARGET_M).count(),
            mean(ok.iter().map(|b| b.cost_total)),
        );
        let rows: Vec<[f64; 6]> = all.iter().filter_map(|c| find(c).map(|p| p.values)).collect();
        if rows.len() == all.len() {
            let p_e = mean(rows.iter().map(|v| v[2]));
            let (p_lo, p_hi) = range(rows.iter().map(|v| v[4]));
            let _ = write!(
                md,
                "; the paper: mean e_p {p_e:.3} m (half of it {:.3} m), {} under 0.2 m, mean c_t {:.1}, F+ {p_lo:.0}-{p_hi:.0} N",
                0.5 * p_e,
                rows.iter().filter(|v| v[2] < crate::table3::NEAR_TARGET_M).count(),
                mean(rows.iter().map(|v| v[1])),
            );
        }
        md.push('\n');
    }
    md
}

#[cfg(test)]
mod tests {
    use pushoff_proto::FAILED_ROLLOUT_COST;

    use super::*;

    #[test]
    fn the_objective_weighs_the_terms_and_keeps_a_failures_cost() {
        let mut o = RolloutOutcome::failed("r", "walking-0-45".parse().unwrap_or_else(|e| panic!("{e}")), 0.0, 0.0);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
        assert!(close(o.objective(&[1000.0, 0.01, 1.0]), FAILED_ROLLOUT_COST));
        (o.cost_position, o.cost_angle, o.cost_heading) = (Some(0.25), Some(400.0), Some(30.0));
        assert!(close(o.objective(&[1000.0, 0.01, 1.0]), 250.0 + 4.0 + 30.0));
        assert!(close(o.objective(&[0.0, 0.0, 2.0]), 60.0));
        o.cost_heading = None;
        assert!(close(o.objective(&[0.0, 0.0, 2.0]), FAILED_ROLLOUT_COST));
    }

    #[test]
    fn the_markdown_puts_each_case_beside_the_papers_row_and_sums_up_per_robot() {
        let condition = "walking-0-45".parse().unwrap_or_else(|e| panic!("{e}"));
        let mut best = RolloutOutcome::failed("pushbot", condition, 12.5, 0.004);
        (best.cost_position, best.cost_angle, best.cost_heading) = (Some(0.1), Some(500.0), Some(20.0));
        (best.pos_error_m, best.cost_total, best.contact) = (Some(0.1), 35.0, true);
        (best.impulse_n_s, best.max_force_n) = (0.5, 42.0);
        let result = ExploreResult {
            time_exponent: 1.25,
            objective: 125.0,
            best: best.clone(),
            copy_and_scale: best,
            evaluations: 60,
            stopped_by: vec![StopReason::MaxEvaluations],
        };
        let case = |robot: &str| ExploredCase {
            robot: robot.into(),
            condition: "walking-0-45".into(),
            result: result.clone(),
        };
        let md = explore_markdown(&[case("pushbot"), case("mybot")], &crate::paper_table3());
        // The paper's PushBot walking-0-45: phi -85.82, 1/k 0.0009, c_t 59.1, e_p 0.40, J 0.47, F+ 10.28.
        let row = "| pushbot | walking-0-45 | 12.5 / -85.8 | 0.0040 / 0.0009 | 1.25 | 125.0 | 35.0 / 59.1 | 0.10 / 0.40 | 0.50 / 0.47 | 42.0 / 10.3 | 60 |";
        assert!(md.contains(row), "{md}");
        assert!(
            md.contains("| mybot | walking-0-45 | 12.5 | 0.0040 | 1.25 | 125.0 | 35.0 | 0.10 | 0.50 | 42.0 | 60 |"),
            "{md}"
        );
        assert!(
            md.contains("pushbot: 1 of 1 cases succeeded; mean e_p 0.100 m, 1 under 0.2 m, mean c_t 35.0, F+ 42-42 N; the paper: mean e_p 0.400 m (half of it 0.200 m), 0 under 0.2 m, mean c_t 59.1, F+ 10-10 N"),
            "{md}"
        );
        // A robot the paper does not have gets no paper's numbers.
        assert!(
            md.contains("mybot: 1 of 1 cases succeeded; mean e_p 0.100 m, 1 under 0.2 m, mean c_t 35.0, F+ 42-42 N\n"),
            "{md}"
        );
    }
}
