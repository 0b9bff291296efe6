//! Benchmark: the full Table III optimisation, 36 campaigns (PushBot and Ballbot, 18 conditions
//! each) on this machine's cores, with the default stopping rules. Target (DESIGN.md section
//! 10): at most 10 minutes on 2 cores. Prints a table. Run with
//! `cargo bench -p pushoff-server --bench optimize` (it takes minutes).

use std::time::Instant;

use pushoff_proto::SkillLibrary;
use pushoff_server::{LocalEvaluator, Stopping, run_campaign};
use pushoff_sim::{Robot, robots_dir};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let lib = SkillLibrary::from_json(&std::fs::read_to_string(robots_dir().join("../skills/default.json"))?)?;
    let stopping = Stopping::default();
    let start = Instant::now();
    let mut rows = Vec::new();
    for name in ["pushbot", "ballbot"] {
        let robot = Robot::load(&robots_dir().join(format!("{name}.toml")))?;
        let t = Instant::now();
        let mut evals = 0;
        for (k, skill) in lib.skills.iter().enumerate() {
            evals += run_campaign(&robot, skill, &LocalEvaluator, 1 + k as u64, &stopping).evaluations;
        }
        rows.push((name, lib.skills.len(), evals, t.elapsed().as_secs_f64()));
    }
    let total = start.elapsed().as_secs_f64();
    println!(
        "Table III optimisation, {} threads (target <= 600 s for both robots on 2 cores)",
        rayon::current_num_threads()
    );
    println!("| robot | campaigns | evaluations | wall (s) |");
    println!("|---|---|---|---|");
    for (name, n, e, s) in &rows {
        println!("| {name} | {n} | {e} | {s:.1} |");
    }
    println!(
        "total: {total:.1} s ({})",
        if total <= 600.0 { "meets the 10 min target" } else { "MISSES the 10 min target" }
    );
    Ok(())
}
