//! How much a case's result hangs on the run seed: the paper's campaigns of every (robot,
//! condition) run with several seeds ([`optimize_cases`] for each), and a table of each case's
//! c_t per seed beside the best of them ([`seeds_markdown`]). A case is *steady* when every seed
//! ends within [`STEADY_FRACTION`] of the best of all seeds.

use std::fmt::Write as _;

use pushoff_proto::{CampaignResult, Condition, SkillLibrary, campaign_seed};

use crate::campaign::{CampaignError, ParameterSpace, Stopping, run_campaign_in};
use crate::local::LocalEvaluator;

/// A case is steady when each seed's c_t is at most this fraction above the best seed's.
pub const STEADY_FRACTION: f64 = 0.10;

/// The campaigns over `space` of every robot of `evaluator` at every condition of `conditions`
/// (robot by robot, in order), each seeded [`campaign_seed`] of `seed` and its case; `done` is
/// called after each.
pub fn optimize_cases(
    evaluator: &LocalEvaluator,
    library: &SkillLibrary,
    conditions: &[Condition],
    (seed, stopping, space): (u64, &Stopping, ParameterSpace),
    done: &mut dyn FnMut(&CampaignResult),
) -> Result<Vec<CampaignResult>, CampaignError> {
    let mut results = Vec::new();
    for robot in evaluator.robots() {
        let summary = robot.summary();
        for condition in conditions {
            let skill = library
                .get(condition)
                .ok_or(CampaignError::Stopped { why: "the skill library has no skill for a condition asked" })?;
            let seed = campaign_seed(seed, &summary.name, condition);
            let r = run_campaign_in(&summary, skill, evaluator, (seed, stopping, space), &mut |_, _| {})?;
            done(&r);
            results.push(r);
        }
    }
    Ok(results)
}

/// One seed's campaigns.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedRun {
    /// The run seed.
    pub seed: u64,
    /// Its campaigns (any order).
    pub campaigns: Vec<CampaignResult>,
}

/// Per case, c_t of each seed (a failed case counts as its cost), the best, and whether it is
/// steady; per robot, the mean c_t and mean e_p (of the successful cases) and the cases under
/// 0.2 m of each seed, then the count of steady cases.
pub fn seeds_markdown(runs: &[SeedRun]) -> String {
    let mut md = String::from("| case |");
    for r in runs {
        let _ = write!(md, " seed {} |", r.seed);
    }
    md.push_str(" best | worst / best |\n|---|");
    md.push_str(&"---|".repeat(runs.len() + 2));
    md.push('\n');
    let mut names: Vec<&pushoff_proto::CampaignId> = Vec::new();
    for r in runs {
        for c in &r.campaigns {
            if !names.contains(&&c.campaign) {
                names.push(&c.campaign);
            }
        }
    }
    let (mut steady, mut cases) = (0usize, 0usize);
    let mut robots: Vec<&str> = Vec::new();
    for name in &names {
        let costs: Vec<Option<f64>> =
            runs.iter().map(|r| r.campaigns.iter().find(|c| c.campaign == **name).map(|c| c.best.cost_total)).collect();
        let known: Vec<f64> = costs.iter().flatten().copied().collect();
        let best = known.iter().copied().fold(f64::INFINITY, f64::min);
        let worst = known.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let ratio = worst / best;
        let is_steady = known.len() == runs.len() && worst <= best * (1.0 + STEADY_FRACTION);
        cases += 1;
        steady += usize::from(is_steady);
        let _ = write!(md, "| {name} |");
        for c in &costs {
            let _ = write!(md, " {} |", c.map_or("-".to_owned(), |v| format!("{v:.1}")));
        }
        let _ = writeln!(md, " {best:.1} | {ratio:.3}{} |", if is_steady { "" } else { " (not steady)" });
        let robot = name.robot().as_str();
        if !robots.contains(&robot) {
            robots.push(robot);
        }
    }
    let _ = writeln!(
        md,
        "\n{steady} of {cases} cases steady (every seed's c_t within {:.0} % of the best seed's).\n",
        100.0 * STEADY_FRACTION
    );
    md.push_str("| robot |");
    for r in runs {
        let _ = write!(md, " seed {} |", r.seed);
    }
    md.push_str(" mean |\n|---|");
    md.push_str(&"---|".repeat(runs.len() + 1));
    md.push('\n');
    for robot in robots {
        let stats: Vec<(f64, f64, usize)> = runs
            .iter()
            .map(|r| {
                let mine: Vec<&CampaignResult> =
                    r.campaigns.iter().filter(|c| c.best.robot == robot && c.best.succeeded()).collect();
                let n = mine.len().max(1) as f64;
                let c_t = mine.iter().map(|c| c.best.cost_total).sum::<f64>() / n;
                let e_p = mine.iter().map(|c| c.best.pos_error_or_nan()).sum::<f64>() / n;
                (c_t, e_p, mine.iter().filter(|c| c.best.pos_error_or_nan() < crate::table3::NEAR_TARGET_M).count())
            })
            .collect();
        let n = stats.len().max(1) as f64;
        let _ = write!(md, "| {robot} mean c_t |");
        for s in &stats {
            let _ = write!(md, " {:.1} |", s.0);
        }
        let _ = writeln!(md, " {:.1} |", stats.iter().map(|s| s.0).sum::<f64>() / n);
        let _ = write!(md, "| {robot} mean e_p (m) |");
        for s in &stats {
            let _ = write!(md, " {:.3} |", s.1);
        }
        let _ = writeln!(md, " {:.3} |", stats.iter().map(|s| s.1).sum::<f64>() / n);
        let _ = write!(md, "| {robot} cases under 0.2 m |");
        for s in &stats {
            let _ = write!(md, " {} |", s.2);
        }
        let _ = writeln!(md, " {:.1} |", stats.iter().map(|s| s.2 as f64).sum::<f64>() / n);
    }
    md
}

#[cfg(test)]
mod tests {
    use pushoff_proto::RolloutOutcome;

    use super::*;

    fn result(robot: &str, condition: &str, c_t: f64, e_p: f64) -> CampaignResult {
        let condition: Condition = condition.parse().unwrap_or_else(|e| panic!("{e}"));
        let mut best = RolloutOutcome::failed(robot, condition, 0.0, 0.001);
        (best.cost_total, best.pos_error_m, best.contact) = (c_t, Some(e_p), true);
        (best.cost_position, best.cost_angle, best.cost_heading) = (Some(e_p), Some(1.0), Some(1.0));
        CampaignResult {
            campaign: pushoff_proto::CampaignId::new(robot.parse().unwrap(), condition).unwrap(),
            best: best.clone(),
            copy_and_scale: best,
            best_cost_per_generation: vec![c_t],
            evaluations: 10,
            stopped_by: Vec::new(),
            weights: None,
        }
    }

    /// Two seeds, two cases: one within 10 % (100 and 109), one not (50 and 60); the means are
    /// the hand-computed ones.
    #[test]
    fn the_table_marks_cases_whose_seeds_disagree_by_more_than_a_tenth() {
        let runs = [
            SeedRun {
                seed: 1,
                campaigns: vec![
                    result("pushbot", "walking-0-45", 100.0, 0.1),
                    result("pushbot", "walking-45-0", 50.0, 0.3),
                ],
            },
            SeedRun {
                seed: 2,
                campaigns: vec![
                    result("pushbot", "walking-0-45", 109.0, 0.2),
                    result("pushbot", "walking-45-0", 60.0, 0.1),
                ],
            },
        ];
        let md = seeds_markdown(&runs);
        assert!(md.contains("| pushbot/walking-0-45 | 100.0 | 109.0 | 100.0 | 1.090 |"), "{md}");
        assert!(md.contains("| pushbot/walking-45-0 | 50.0 | 60.0 | 50.0 | 1.200 (not steady) |"), "{md}");
        assert!(md.contains("1 of 2 cases steady"), "{md}");
        assert!(md.contains("| pushbot mean c_t | 75.0 | 84.5 | 79.8 |"), "{md}");
        assert!(md.contains("| pushbot mean e_p (m) | 0.200 | 0.150 | 0.175 |"), "{md}");
        assert!(md.contains("| pushbot cases under 0.2 m | 1 | 1 | 1.0 |"), "{md}");
    }
}
