//! Benchmark: the full Table III optimisation, 36 campaigns (PushBot and Ballbot, 18 conditions
//! each) on this machine's cores, with the default stopping rules. Target (DESIGN.md section
//! 10): at most 2 minutes on 2 cores. Prints a table. Run with
//! `cargo bench -p pushoff-server --bench optimize` (it takes minutes).

use std::time::Instant;

use pushoff_server::{LocalEvaluator, Stopping, run_campaign};
use pushoff_sim::shipped;

/// DESIGN.md section 10: the full Table III, both robots, on 2 cores.
const TARGET_S: f64 = 120.0;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let lib = shipped::library()?;
    let stopping = Stopping::default();
    let start = Instant::now();
    let mut rows = Vec::new();
    for name in ["pushbot", "ballbot"] {
        let robot = shipped::robot(name)?;
        let summary = robot.summary();
        let local = LocalEvaluator::new(vec![robot]);
        let t = Instant::now();
        let mut evals = 0;
        for skill in &lib.skills {
            let seed = pushoff_proto::campaign_seed(1, name, &skill.condition);
            evals += run_campaign(&summary, skill, &local, seed, &stopping, &mut |_, _| {})?.evaluations;
        }
        rows.push((name, lib.skills.len(), evals, t.elapsed().as_secs_f64()));
    }
    let total = start.elapsed().as_secs_f64();
    println!(
        "Table III optimisation, {} threads (target <= {TARGET_S} s for both robots on 2 cores)",
        rayon::current_num_threads()
    );
    println!("| robot | campaigns | evaluations | wall (s) |");
    println!("|---|---|---|---|");
    for (name, n, e, s) in &rows {
        println!("| {name} | {n} | {e} | {s:.1} |");
    }
    println!("total: {total:.1} s ({})", if total <= TARGET_S { "meets the target" } else { "MISSES the target" });
    Ok(())
}
