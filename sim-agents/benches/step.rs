//! Benchmark: controlled step cost (rapier at 1 kHz + reflex and Cartesian impedance control on
//! the control model) and rollout cost, from copy-and-scale rollouts of all 18 conditions.
//! Targets (DESIGN.md section 10): PushBot at most 6 us per step, Ballbot at most 20 us.
//! Prints a table. Run with `cargo bench -p pushoff-sim --bench step`.

use std::time::Instant;

use pushoff_sim::{DT_S, SkillParams, rollout_outcome, shipped};

const PASSES: usize = 3;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let lib = shipped::library()?;
    println!("copy-and-scale rollouts of {} conditions, 1 thread, best of {PASSES} passes", lib.skills.len());
    let mut spreads = Vec::new();
    println!("| robot | rollouts | steps | us/step | ms/rollout | real-time factor | target us/step |");
    println!("|---|---|---|---|---|---|---|");
    // `cargo bench --bench step -- ballbot` measures one robot only (for profiling).
    let only: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with('-')).collect();
    for (name, target) in [("pushbot", 6.0), ("ballbot", 20.0)] {
        if !only.is_empty() && !only.iter().any(|o| o == name) {
            continue;
        }
        let robot = shipped::robot(name)?;
        let inv_k = robot.config.skill.inv_k_max / 2.0;
        // Three passes over the 18 conditions; the table shows the fastest (a shared VM's
        // noise only ever adds time), the spread is printed below it.
        let mut passes = Vec::new();
        let (mut steps, mut runs) = (0u64, 0u32);
        for _ in 0..PASSES {
            let (mut pass_steps, mut secs, mut pass_runs) = (0u64, 0.0, 0u32);
            for skill in &lib.skills {
                let t = Instant::now();
                let Ok(o) = rollout_outcome(&robot, skill, SkillParams::theta(0.0, inv_k)) else {
                    continue;
                };
                secs += t.elapsed().as_secs_f64();
                pass_steps += o.steps;
                pass_runs += 1;
            }
            passes.push(secs);
            (steps, runs) = (pass_steps, pass_runs);
        }
        if runs == 0 {
            println!("| {name} | 0 | - | - | - | - | {target} (not simulated yet) |");
            continue;
        }
        passes.sort_by(f64::total_cmp);
        spreads.push(format!(
            "{name}: us/step per pass {}",
            passes.iter().map(|s| format!("{:.1}", 1e6 * s / steps as f64)).collect::<Vec<_>>().join(", ")
        ));
        let secs = passes[0];
        let us = 1e6 * secs / steps as f64;
        println!(
            "| {name} | {runs} | {steps} | {us:.1} | {:.1} | {:.0}x | {target} ({}) |",
            1e3 * secs / f64::from(runs),
            1e6 * DT_S / us,
            if us <= target { "met" } else { "MISSED" }
        );
    }
    for line in spreads {
        println!("{line}");
    }
    Ok(())
}
