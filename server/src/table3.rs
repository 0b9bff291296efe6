//! Table III: our campaign results beside the paper's (`table3.csv`, `table3.md`).
//!
//! (`let _ = writeln!(s, ..)` below writes into a `String`, which cannot fail.)

use std::fmt::Write as _;

use pushoff_proto::{CampaignResult, RobotSummary, StopReason};

/// The paper's Table III as shipped in `../shared/reference/table3.csv` (copied into the repo).
pub const PAPER_TABLE3_CSV: &str = include_str!("../../skill/data/table3.csv");

/// The columns of Table III, in order.
pub const TABLE3_COLUMNS: [&str; 10] = [
    "robot",
    "speed",
    "entry_deg",
    "exit_deg",
    "phi_deg",
    "inv_k",
    "cost_total",
    "pos_error_m",
    "impulse_Ns",
    "max_force_N",
];

/// A case counts as reaching its target when its e_p is below this, m (the paper's "under 0.2 m").
pub const NEAR_TARGET_M: f64 = 0.2;

/// One row of the paper's table: robot, condition name, phi, 1/k, c_t, e_p, J, F+.
#[derive(Debug, Clone, PartialEq)]
pub struct PaperRow {
    /// Robot.
    pub robot: String,
    /// Condition name.
    pub condition: String,
    /// phi*, c_t, e_p, J, F+ and 1/k*.
    pub values: [f64; 6],
}

/// The least e_p the wall allows in one case, for a robot the wall alone moves
/// ([`pushoff_sim::position_error_bound_m`]).
#[derive(Debug, Clone, PartialEq)]
pub struct WallBound {
    /// Robot.
    pub robot: String,
    /// Condition name.
    pub condition: String,
    /// The robot's wall friction coefficient.
    pub friction: f64,
    /// The bound, m.
    pub e_p_min_m: f64,
}

/// The paper's rows.
pub fn paper_table3() -> Vec<PaperRow> {
    PAPER_TABLE3_CSV
        .lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            if f.len() != 10 {
                return None;
            }
            let num = |k: usize| f[k].trim().parse::<f64>().ok();
            Some(PaperRow {
                robot: f[0].to_owned(),
                condition: format!("{}-{}-{}", f[1], f[2], f[3]),
                values: [num(4)?, num(6)?, num(7)?, num(8)?, num(9)?, num(5)?],
            })
        })
        .collect()
}

/// Our results as CSV with exactly [`TABLE3_COLUMNS`].
pub fn table3_csv(results: &[CampaignResult]) -> String {
    let mut s = TABLE3_COLUMNS.join(",");
    s.push('\n');
    for r in results {
        let b = &r.best;
        let c = b.condition;
        let _ = writeln!(
            s,
            "{},{},{},{},{:.2},{:.4},{:.1},{:.2},{:.2},{:.2}",
            b.robot,
            c.speed,
            c.entry_deg,
            c.exit_deg,
            b.phi_deg,
            b.inv_k,
            b.cost_total,
            b.pos_error_or_nan(),
            b.impulse_n_s,
            b.max_force_n
        );
    }
    s
}

/// Markdown: the scenario profile and force model of each robot of `summaries`, each case beside
/// the paper's, the improvement over copy-and-scale, where we do worse and why, and a summary per
/// robot (mean e_p, cases with e_p < 0.2 m, mean c_t, F+ and J ranges, ours / the paper's).
pub fn table3_markdown(
    results: &[CampaignResult],
    settings: &str,
    summaries: &[RobotSummary],
    bounds: &[WallBound],
) -> String {
    let paper = paper_table3();
    let mut s = String::new();
    let _ = writeln!(s, "# Table III: ours beside the paper's\n");
    let _ = writeln!(s, "{settings}\n");
    let named: Vec<String> = summaries
        .iter()
        .map(|r| format!("{} on \"{}\" with the force as {}", r.name, r.profile.as_str(), r.force_model.as_str()))
        .collect();
    let _ = writeln!(
        s,
        "Scenario profile (robot TOML `[scenario] profile`) and force model (`[skill] force_model`: offset, the \
         paper's position offset, or feed-forward, its alternative): {}. \"paper\" is the paper's scenario: the humans' \
         approach speed of each condition and their target displacement, push-off angle and heading, unscaled; \
         \"dynamic-similarity\" scales approach speed and target displacement by sqrt(s). The paper's column \
         is its own scenario, so only \"paper\" rows compare like for like.\n",
        named.join(", ")
    );
    let _ = writeln!(
        s,
        "Each cell is ours / paper. c_t gain = how much the optimisation lowered c_t against copy-and-scale (phi = 0, starting 1/k).\n"
    );
    let _ =
        writeln!(s, "| robot | condition | phi* (deg) | 1/k* | c_t | e_p (m) | J (N s) | F+ (N) | c_t gain | evals |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for r in results {
        let b = &r.best;
        let name = b.condition.name();
        let p = paper.iter().find(|p| p.robot == b.robot && p.condition == name);
        let cell = |ours: f64, k: usize, prec: usize| match p {
            Some(p) => format!("{ours:.prec$} / {:.prec$}", p.values[k]),
            None => format!("{ours:.prec$}"),
        };
        let gain = r.copy_and_scale.cost_total - b.cost_total;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.1} ({:.0} %) | {} |",
            b.robot,
            name,
            cell(b.phi_deg, 0, 1),
            cell(b.inv_k, 5, 4),
            cell(b.cost_total, 1, 1),
            cell(b.pos_error_or_nan(), 2, 2),
            cell(b.impulse_n_s, 3, 2),
            cell(b.max_force_n, 4, 1),
            gain,
            100.0 * gain / r.copy_and_scale.cost_total,
            r.evaluations
        );
    }
    wall_bounds(&mut s, results, bounds, &paper);
    // The summary closes the file; the shortfalls, if any, come before it.
    let mut summary = String::new();
    let _ = writeln!(summary, "\n## Summary per robot\n");
    let _ = writeln!(
        summary,
        "Each cell is ours / paper.\n\n| robot | profile | mean e_p (m) | cases e_p < 0.2 m | mean c_t | F+ range (N) | J range (N s) |"
    );
    let _ = writeln!(summary, "|---|---|---|---|---|---|---|");
    let mut shortfalls = Vec::new();
    let mut robots: Vec<&str> = results.iter().map(|r| r.best.robot.as_str()).collect();
    robots.dedup();
    for robot in robots {
        let ours: Vec<f64> =
            results.iter().filter(|r| r.best.robot == robot).map(|r| r.best.pos_error_or_nan()).collect();
        let theirs: Vec<f64> = paper.iter().filter(|p| p.robot == robot).map(|p| p.values[2]).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let below = |v: &[f64]| v.iter().filter(|e| **e < NEAR_TARGET_M).count();
        let range = |v: &[f64], prec: usize| {
            let (lo, hi) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(*x), b.max(*x)));
            if v.is_empty() { "-".to_owned() } else { format!("{lo:.prec$}-{hi:.prec$}") }
        };
        let of = |k: usize| -> Vec<f64> {
            let mine = results.iter().filter(|r| r.best.robot == robot).map(|r| &r.best);
            match k {
                1 => mine.map(|b| b.cost_total).collect(),
                3 => mine.map(|b| b.impulse_n_s).collect(),
                _ => mine.map(|b| b.max_force_n).collect(),
            }
        };
        let paper_of =
            |k: usize| -> Vec<f64> { paper.iter().filter(|p| p.robot == robot).map(|p| p.values[k]).collect() };
        let profile = summaries.iter().find(|r| r.name == robot).map_or("-", |r| r.profile.as_str());
        if theirs.is_empty() {
            // A robot the paper did not run: ours alone.
            let _ = writeln!(
                summary,
                "| {robot} | {profile} | {:.2} / - | {} of {} / - | {:.1} / - | {} / - | {} / - |",
                mean(&ours),
                below(&ours),
                ours.len(),
                mean(&of(1)),
                range(&of(4), 0),
                range(&of(3), 2),
            );
            continue;
        }
        let _ = writeln!(
            summary,
            "| {robot} | {profile} | {:.2} / {:.2} | {} of {} / {} of {} | {:.1} / {:.1} | {} / {} | {} / {} |",
            mean(&ours),
            mean(&theirs),
            below(&ours),
            ours.len(),
            below(&theirs),
            theirs.len(),
            mean(&of(1)),
            mean(&paper_of(1)),
            range(&of(4), 0),
            range(&paper_of(4), 0),
            range(&of(3), 2),
            range(&paper_of(3), 2),
        );
        if ours.len() == theirs.len()
            && (mean(&ours) > mean(&theirs) || below(&ours) < below(&theirs) || mean(&of(1)) > mean(&paper_of(1)))
        {
            let mine: Vec<&CampaignResult> = results.iter().filter(|r| r.best.robot == robot).collect();
            let w = pushoff_proto::COST_WEIGHTS;
            // What c_t spends besides position: w_a c_a + w_h c_h = c_t - w_p e_p.
            let rest_ours: Vec<f64> =
                mine.iter().map(|r| r.best.cost_total - w[0] * r.best.pos_error_or_nan()).collect();
            let rest_paper: Vec<f64> =
                paper.iter().filter(|p| p.robot == robot).map(|p| p.values[1] - w[0] * p.values[2]).collect();
            let heading: Vec<f64> = mine.iter().filter_map(|r| r.best.cost_heading).collect();
            let near = ours.iter().filter(|e| (0.2..0.3).contains(*e)).count();
            let out_of_budget =
                mine.iter().filter(|r| r.stopped_by.last() == Some(&StopReason::MaxEvaluations)).count();
            shortfalls.push(format!(
                "- {robot}: mean e_p {:.2} m against the paper's {:.2} m, {} against {} cases below 0.2 m, mean c_t {:.1} against {:.1}. \
                 CMA-ES minimises c_t, of which position is one term: the angle and heading terms \
                 (c_t - {} e_p) average {:.1} here against {:.1} in the paper (our mean heading error c_h: {:.1} \
                 deg); {near} of our cases are just above the line (0.2 m <= e_p < 0.3 m); {out_of_budget} of {} \
                 campaigns ended on the evaluation budget rather than converging.",
                mean(&ours),
                mean(&theirs),
                below(&ours),
                below(&theirs),
                mean(&of(1)),
                mean(&paper_of(1)),
                w[0],
                mean(&rest_ours),
                mean(&rest_paper),
                mean(&heading),
                mine.len(),
            ));
        }
    }
    if !shortfalls.is_empty() {
        let _ = writeln!(s, "\n## Where we do worse than the paper, and why\n");
        for line in &shortfalls {
            let _ = writeln!(s, "{line}");
        }
        let _ = writeln!(
            s,
            "\nAlso: our simulator differs from the paper's (rapier at 1 kHz with rigid contact against PyBullet at \
             240 Hz; our own PushBot and Ballbot models from the paper's description)."
        );
    }
    s.push_str(&summary);
    s
}

/// The section on what the wall allows, for the robots in `bounds`: per case the least e_p, and
/// the paper's rows that lie below it.
fn wall_bounds(s: &mut String, results: &[CampaignResult], bounds: &[WallBound], paper: &[PaperRow]) {
    let mut robots: Vec<&str> = bounds.iter().map(|b| b.robot.as_str()).collect();
    robots.dedup();
    if robots.is_empty() {
        return;
    }
    let _ = writeln!(s, "\n## What the wall allows\n");
    let _ = writeln!(
        s,
        "A robot moved only by its wall contacts (a hovercraft on a frictionless floor) leaves the wall with its \
         approach velocity plus wall impulses, and each wall force lies in the friction cone (along the wall at \
         most the friction coefficient times the normal part). So 2 s after first contact its CoM lies in the \
         coasting point plus that cone, and no push can reach an e_p below the distance from the target to it \
         (`pushoff_sim::position_error_bound_m`)."
    );
    for robot in robots {
        let mine: Vec<&WallBound> = bounds.iter().filter(|b| b.robot == robot).collect();
        let ours = |c: &str| results.iter().find(|r| r.best.robot == robot && r.best.condition.name() == c);
        let cases: Vec<String> = mine.iter().map(|b| format!("{} {:.2}", b.condition, b.e_p_min_m)).collect();
        let mean = mine.iter().map(|b| b.e_p_min_m).sum::<f64>() / mine.len() as f64;
        let reachable = mine.iter().filter(|b| b.e_p_min_m < NEAR_TARGET_M).count();
        let ours_mean = mine.iter().filter_map(|b| ours(&b.condition)).map(|r| r.best.pos_error_or_nan()).sum::<f64>()
            / mine.len() as f64;
        let below: Vec<String> = mine
            .iter()
            .filter_map(|b| {
                let p = paper.iter().find(|p| p.robot == robot && p.condition == b.condition)?;
                (p.values[2] < b.e_p_min_m - 0.005)
                    .then(|| format!("{} ({:.2} < {:.2})", b.condition, p.values[2], b.e_p_min_m))
            })
            .collect();
        let theirs = if !paper.iter().any(|p| p.robot == robot) {
            String::new()
        } else if below.is_empty() {
            " The paper's rows below the bound, out of reach of this model: none.".to_owned()
        } else {
            format!(" The paper's rows below the bound, out of reach of this model: {}.", below.join(", "))
        };
        let _ = writeln!(
            s,
            "\n- {robot}, wall friction {}: least e_p per case {}; mean {mean:.2} m (ours {ours_mean:.2} m), {reachable} of {} \
             cases with a bound below 0.2 m.{theirs}",
            mine[0].friction,
            cases.join(", "),
            mine.len(),
        );
    }
}
