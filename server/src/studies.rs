//! Table III over several draws of the synthetic study: for each study seed the skills fitted to
//! that draw, the paper's method on them (`optimize`'s campaigns) and an exploration beyond the
//! paper (`explore`'s campaigns), and one table of both per robot beside the paper's Table III
//! ([`studies_markdown`]), with the checks of whether the comparison holds over the draws.

use std::fmt::Write as _;

use pushoff_proto::{CampaignResult, RolloutOutcome};

use crate::explore::ExploredCase;
use crate::table3::{NEAR_TARGET_M, PaperRow};

/// One draw of the study and what its skills gave.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRun {
    /// The study seed (`pushoff synth --seed N`); the campaigns are seeded with it too.
    pub study_seed: u64,
    /// The paper's method on the skills of this draw: one campaign per (robot, condition).
    pub paper_method: Vec<CampaignResult>,
    /// The exploration on the same skills (empty when none ran).
    pub explored: Vec<ExploredCase>,
}

/// Per robot, the successful cases' mean e_p and mean c_t, how many are under
/// [`NEAR_TARGET_M`], how many succeeded and how many there are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotStats {
    /// Mean e_p of the successful cases, m (NaN for none).
    pub mean_e_p_m: f64,
    /// Mean c_t of the successful cases (NaN for none).
    pub mean_c_t: f64,
    /// Successful cases with e_p under [`NEAR_TARGET_M`].
    pub under: usize,
    /// Successful cases.
    pub succeeded: usize,
    /// All cases.
    pub cases: usize,
}

impl RobotStats {
    /// The statistics of `outcomes` (each case's best).
    pub fn of<'a>(outcomes: impl Iterator<Item = &'a RolloutOutcome>) -> RobotStats {
        let (mut e, mut c, mut under, mut succeeded, mut cases) = (0.0, 0.0, 0, 0, 0);
        for o in outcomes {
            cases += 1;
            if o.succeeded() {
                succeeded += 1;
                e += o.pos_error_or_nan();
                c += o.cost_total;
                under += usize::from(o.pos_error_or_nan() < NEAR_TARGET_M);
            }
        }
        let n = succeeded as f64;
        RobotStats { mean_e_p_m: e / n, mean_c_t: c / n, under, succeeded, cases }
    }
}

/// The paper's Table III for `robot` at `conditions` (condition names): mean e_p, mean c_t and
/// cases under 0.2 m of those rows (`None` unless it has a row for each of them).
pub fn paper_stats(paper: &[PaperRow], robot: &str, conditions: &[String]) -> Option<RobotStats> {
    let rows: Vec<&PaperRow> = paper.iter().filter(|p| p.robot == robot && conditions.contains(&p.condition)).collect();
    if rows.is_empty() || rows.len() != conditions.len() {
        return None;
    }
    let n = rows.len() as f64;
    Some(RobotStats {
        mean_e_p_m: rows.iter().map(|p| p.values[2]).sum::<f64>() / n,
        mean_c_t: rows.iter().map(|p| p.values[1]).sum::<f64>() / n,
        under: rows.iter().filter(|p| p.values[2] < NEAR_TARGET_M).count(),
        succeeded: rows.len(),
        cases: rows.len(),
    })
}

fn draws(n: usize) -> String {
    if n == 1 { "1 draw".to_owned() } else { format!("{n} draws") }
}

fn met(ok: bool) -> &'static str {
    if ok { "met" } else { "NOT met" }
}

/// The robots of the runs, in the order they first appear.
fn robots_of(runs: &[StudyRun]) -> Vec<String> {
    let mut robots: Vec<String> = Vec::new();
    for r in runs {
        for name in r.paper_method.iter().map(|c| &c.best.robot).chain(r.explored.iter().map(|c| &c.robot)) {
            if !robots.contains(name) {
                robots.push(name.clone());
            }
        }
    }
    robots
}

/// Per robot, a row per statistic and a column per study seed, their mean and the paper's
/// Table III; then per robot whether the paper's method is at or below the paper on mean e_p
/// and mean c_t averaged over the draws with at least as many cases under 0.2 m on average, and
/// whether the exploration (`explore_label` says its settings) is at or below half the paper's
/// mean e_p on every draw. The paper's numbers are those of the conditions the runs have; a
/// robot the paper does not have at all of them gets its rows without the checks.
pub fn studies_markdown(runs: &[StudyRun], paper: &[PaperRow], explore_label: &str) -> String {
    let mut md = String::from("| robot | statistic |");
    for r in runs {
        let _ = write!(md, " study seed {} |", r.study_seed);
    }
    md.push_str(" mean | the paper |\n|---|---|");
    md.push_str(&"---|".repeat(runs.len() + 2));
    md.push('\n');
    let mut checks = String::new();
    for robot in robots_of(runs) {
        let ours: Vec<RobotStats> = runs
            .iter()
            .map(|r| RobotStats::of(r.paper_method.iter().map(|c| &c.best).filter(|b| b.robot == robot)))
            .collect();
        let explored: Vec<Option<RobotStats>> = runs
            .iter()
            .map(|r| {
                let mine = r.explored.iter().filter(|c| c.robot == robot).map(|c| &c.result.best);
                Some(RobotStats::of(mine)).filter(|s| s.cases > 0)
            })
            .collect();
        let mut conditions: Vec<String> = Vec::new();
        for r in runs {
            for c in r.paper_method.iter().filter(|c| c.best.robot == robot) {
                if !conditions.contains(&c.best.condition.name()) {
                    conditions.push(c.best.condition.name());
                }
            }
        }
        let theirs = paper_stats(paper, &robot, &conditions);
        let n = ours.len().max(1) as f64;
        let mean_of = |f: &dyn Fn(&RobotStats) -> f64| ours.iter().map(f).sum::<f64>() / n;
        let (e_mean, c_mean, u_mean) =
            (mean_of(&|s| s.mean_e_p_m), mean_of(&|s| s.mean_c_t), mean_of(&|s| s.under as f64));
        let mut row = |label: &str, cells: Vec<String>, mean: String, paper: String| {
            let _ = writeln!(md, "| {robot} | {label} | {} | {mean} | {paper} |", cells.join(" | "));
        };
        let paper_cell = |f: &dyn Fn(&RobotStats) -> String| theirs.as_ref().map_or("-".to_owned(), f);
        row(
            "paper's method: mean e_p (m)",
            ours.iter().map(|s| format!("{:.3}", s.mean_e_p_m)).collect(),
            format!("{e_mean:.3}"),
            paper_cell(&|p| format!("{:.3}", p.mean_e_p_m)),
        );
        row(
            "paper's method: mean c_t",
            ours.iter().map(|s| format!("{:.1}", s.mean_c_t)).collect(),
            format!("{c_mean:.1}"),
            paper_cell(&|p| format!("{:.1}", p.mean_c_t)),
        );
        row(
            "paper's method: cases under 0.2 m",
            ours.iter().map(|s| s.under.to_string()).collect(),
            format!("{u_mean:.1}"),
            paper_cell(&|p| p.under.to_string()),
        );
        row(
            "paper's method: cases succeeded",
            ours.iter().map(|s| format!("{} of {}", s.succeeded, s.cases)).collect(),
            "-".to_owned(),
            paper_cell(&|p| format!("{} of {}", p.succeeded, p.cases)),
        );
        let any_explored = explored.iter().any(Option::is_some);
        if any_explored {
            let cell = |s: &Option<RobotStats>, f: &dyn Fn(&RobotStats) -> String| s.as_ref().map_or("-".to_owned(), f);
            let known: Vec<&RobotStats> = explored.iter().flatten().collect();
            let k = known.len().max(1) as f64;
            row(
                "explore: mean e_p (m)",
                explored.iter().map(|s| cell(s, &|s| format!("{:.3}", s.mean_e_p_m))).collect(),
                format!("{:.3}", known.iter().map(|s| s.mean_e_p_m).sum::<f64>() / k),
                paper_cell(&|p| format!("half: {:.3}", 0.5 * p.mean_e_p_m)),
            );
            row(
                "explore: mean c_t (the paper's weights)",
                explored.iter().map(|s| cell(s, &|s| format!("{:.1}", s.mean_c_t))).collect(),
                format!("{:.1}", known.iter().map(|s| s.mean_c_t).sum::<f64>() / k),
                paper_cell(&|p| format!("{:.1}", p.mean_c_t)),
            );
            row(
                "explore: cases under 0.2 m",
                explored.iter().map(|s| cell(s, &|s| s.under.to_string())).collect(),
                format!("{:.1}", known.iter().map(|s| s.under as f64).sum::<f64>() / k),
                paper_cell(&|p| p.under.to_string()),
            );
        }
        let Some(p) = theirs else { continue };
        let _ = write!(
            checks,
            "- {robot}, the paper's method averaged over {}: mean e_p {e_mean:.3} <= {:.3} m ({}), mean c_t {c_mean:.1} <= {:.1} ({}), cases under 0.2 m {u_mean:.1} >= {} ({})",
            draws(runs.len()),
            p.mean_e_p_m,
            met(e_mean <= p.mean_e_p_m),
            p.mean_c_t,
            met(c_mean <= p.mean_c_t),
            p.under,
            met(u_mean >= p.under as f64),
        );
        if any_explored {
            let half = 0.5 * p.mean_e_p_m;
            let good = explored.iter().filter(|s| s.is_some_and(|s| s.mean_e_p_m <= half)).count();
            let _ = write!(
                checks,
                "; explore ({explore_label}) at or below half the paper's mean e_p ({half:.3} m) on {good} of {} ({})",
                draws(runs.len()),
                met(good == runs.len()),
            );
        }
        checks.push('\n');
    }
    if !checks.is_empty() {
        md.push('\n');
        md.push_str(&checks);
    }
    md
}

#[cfg(test)]
mod tests {
    use pushoff_proto::{Condition, StopReason};

    use super::*;
    use crate::explore::ExploreResult;

    fn outcome(robot: &str, condition: &str, c_t: f64, e_p: f64) -> RolloutOutcome {
        let condition: Condition = condition.parse().unwrap_or_else(|e| panic!("{e}"));
        let mut best = RolloutOutcome::failed(robot, condition, 0.0, 0.001);
        (best.cost_total, best.pos_error_m, best.contact) = (c_t, Some(e_p), true);
        (best.cost_position, best.cost_angle, best.cost_heading) = (Some(e_p), Some(1.0), Some(1.0));
        best
    }

    fn campaign(robot: &str, condition: &str, c_t: f64, e_p: f64) -> CampaignResult {
        let best = outcome(robot, condition, c_t, e_p);
        CampaignResult {
            campaign: pushoff_proto::CampaignId::new(robot.parse().unwrap(), best.condition).unwrap(),
            copy_and_scale: best.clone(),
            best,
            best_cost_per_generation: vec![c_t],
            evaluations: 10,
            stopped_by: Vec::new(),
            weights: None,
        }
    }

    fn explored(robot: &str, condition: &str, c_t: f64, e_p: f64) -> ExploredCase {
        let best = outcome(robot, condition, c_t, e_p);
        ExploredCase {
            robot: robot.into(),
            condition: condition.into(),
            result: ExploreResult {
                time_exponent: 1.0,
                objective: c_t,
                copy_and_scale: best.clone(),
                best,
                evaluations: 10,
                stopped_by: vec![StopReason::MaxEvaluations],
            },
        }
    }

    fn paper() -> Vec<PaperRow> {
        let row = |condition: &str, c_t: f64, e_p: f64| PaperRow {
            robot: "pushbot".into(),
            condition: condition.into(),
            values: [0.0, c_t, e_p, 0.0, 0.0, 0.001],
        };
        vec![row("walking-0-45", 100.0, 0.1), row("walking-45-0", 200.0, 0.5)]
    }

    /// Two draws of two cases each; the means, counts and checks are the hand-computed ones.
    #[test]
    fn the_table_averages_the_draws_and_checks_them_against_the_paper() {
        let runs = [
            StudyRun {
                study_seed: 1,
                paper_method: vec![
                    campaign("pushbot", "walking-0-45", 80.0, 0.1),
                    campaign("pushbot", "walking-45-0", 120.0, 0.5),
                ],
                explored: vec![
                    explored("pushbot", "walking-0-45", 90.0, 0.1),
                    explored("pushbot", "walking-45-0", 130.0, 0.1),
                ],
            },
            StudyRun {
                study_seed: 2,
                paper_method: vec![
                    campaign("pushbot", "walking-0-45", 100.0, 0.3),
                    campaign("pushbot", "walking-45-0", 300.0, 0.5),
                ],
                explored: vec![
                    explored("pushbot", "walking-0-45", 90.0, 0.1),
                    explored("pushbot", "walking-45-0", 130.0, 0.3),
                ],
            },
        ];
        let md = studies_markdown(&runs, &paper(), "the README's");
        assert!(md.contains("| pushbot | paper's method: mean e_p (m) | 0.300 | 0.400 | 0.350 | 0.300 |"), "{md}");
        assert!(md.contains("| pushbot | paper's method: mean c_t | 100.0 | 200.0 | 150.0 | 150.0 |"), "{md}");
        assert!(md.contains("| pushbot | paper's method: cases under 0.2 m | 1 | 0 | 0.5 | 1 |"), "{md}");
        assert!(md.contains("| pushbot | explore: mean e_p (m) | 0.100 | 0.200 | 0.150 | half: 0.150 |"), "{md}");
        assert!(
            md.contains("mean e_p 0.350 <= 0.300 m (NOT met), mean c_t 150.0 <= 150.0 (met), cases under 0.2 m 0.5 >= 1 (NOT met); explore (the README's) at or below half the paper's mean e_p (0.150 m) on 1 of 2 draws (NOT met)"),
            "{md}"
        );
    }

    /// A failed case is counted, not averaged; a robot the paper lacks gets no checks.
    #[test]
    fn failed_cases_are_counted_and_unknown_robots_are_not_checked() {
        let mut failed = campaign("mybot", "walking-45-0", 10.0, 0.01);
        failed.best = RolloutOutcome::failed("mybot", failed.best.condition, 0.0, 0.001);
        let runs = [StudyRun {
            study_seed: 3,
            paper_method: vec![campaign("mybot", "walking-0-45", 50.0, 0.4), failed],
            explored: Vec::new(),
        }];
        let md = studies_markdown(&runs, &paper(), "x");
        assert!(md.contains("| mybot | paper's method: mean e_p (m) | 0.400 | 0.400 | - |"), "{md}");
        assert!(md.contains("| mybot | paper's method: cases succeeded | 1 of 2 | - | - |"), "{md}");
        assert!(!md.contains("explore"), "{md}");
        assert!(!md.contains("(met)") && !md.contains("NOT met"), "{md}");
    }

    /// A run of some conditions is held to the paper's rows of those conditions only.
    #[test]
    fn the_paper_is_taken_at_the_conditions_run() {
        let runs = [StudyRun {
            study_seed: 1,
            paper_method: vec![campaign("pushbot", "walking-45-0", 120.0, 0.4)],
            explored: Vec::new(),
        }];
        let md = studies_markdown(&runs, &paper(), "x");
        assert!(md.contains("| pushbot | paper's method: mean c_t | 120.0 | 120.0 | 200.0 |"), "{md}");
        assert!(md.contains("mean e_p 0.400 <= 0.500 m (met)"), "{md}");
    }
}
