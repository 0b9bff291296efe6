//! Benchmark: controlled step cost (rapier at 1 kHz + reflex and Cartesian impedance control on
//! the control model) and rollout cost, from copy-and-scale rollouts of all 18 conditions, the
//! way campaigns evaluate them (`pushoff_sim::evaluate`: no trace) beside the same rollouts with
//! their whole trace built (`rollout`, what every evaluation did before), in the same run.
//! Targets (DESIGN.md section 10): PushBot at most 6 us per step, Ballbot at most 20 us.
//! Prints a table. Run with `cargo bench -p pushoff-sim --bench step` (`-- ballbot` for one
//! robot).

use std::time::Instant;

use pushoff_sim::{DT_S, EvaluateOptions, SkillParams, evaluate, rollout, shipped};

const PASSES: usize = 3;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let lib = shipped::library()?;
    println!("copy-and-scale rollouts of {} conditions, 1 thread, best of {PASSES} passes", lib.skills.len());
    let mut spreads = Vec::new();
    println!(
        "| robot | rollouts | steps | us/step | ms/rollout | real-time factor | with trace us/step | trace / evaluate | target us/step |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let only: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with('-')).collect();
    for (name, target) in [("pushbot", 6.0), ("ballbot", 20.0)] {
        if !only.is_empty() && !only.iter().any(|o| o == name) {
            continue;
        }
        let robot = shipped::robot(name)?;
        let inv_k = robot.config.skill.inv_k_max / 2.0;
        // Passes alternate the two ways; the table shows the fastest of each (a shared VM's
        // noise only ever adds time), the spread is printed below it.
        let (mut plain, mut traced) = (Vec::new(), Vec::new());
        let (mut steps, mut runs) = (0u64, 0u32);
        for _ in 0..PASSES {
            let (mut pass_steps, mut secs, mut secs_traced, mut pass_runs) = (0u64, 0.0, 0.0, 0u32);
            for skill in &lib.skills {
                let t = Instant::now();
                let o = evaluate(&robot, skill, SkillParams::theta(0.0, inv_k), EvaluateOptions::default());
                secs += t.elapsed().as_secs_f64();
                let t = Instant::now();
                let with = rollout(&robot, skill, 0.0, inv_k);
                secs_traced += t.elapsed().as_secs_f64();
                if with.as_ref().map(|(w, _)| w) != Ok(&o) {
                    return Err(format!("{name} {}: evaluate and rollout disagree", skill.condition).into());
                }
                pass_steps += o.steps;
                pass_runs += 1;
            }
            plain.push(secs);
            traced.push(secs_traced);
            (steps, runs) = (pass_steps, pass_runs);
        }
        plain.sort_by(f64::total_cmp);
        traced.sort_by(f64::total_cmp);
        let per_step = |s: f64| 1e6 * s / steps as f64;
        spreads.push(format!(
            "{name}: us/step per pass {} (with trace {})",
            plain.iter().map(|s| format!("{:.1}", per_step(*s))).collect::<Vec<_>>().join(", "),
            traced.iter().map(|s| format!("{:.1}", per_step(*s))).collect::<Vec<_>>().join(", ")
        ));
        let us = per_step(plain[0]);
        println!(
            "| {name} | {runs} | {steps} | {us:.1} | {:.1} | {:.0}x | {:.1} | {:.3} | {target} ({}) |",
            1e3 * plain[0] / f64::from(runs),
            1e6 * DT_S / us,
            per_step(traced[0]),
            traced[0] / plain[0],
            if us <= target { "met" } else { "MISSED" }
        );
    }
    for line in spreads {
        println!("{line}");
    }
    Ok(())
}
