//! Benchmark: controlled step cost (rapier at 1 kHz + reflex and Cartesian impedance control on
//! the control model) and rollout cost, from copy-and-scale rollouts of all 18 conditions, the
//! way campaigns evaluate them (`pushoff_sim::evaluate`: no trace) beside the same rollouts with
//! their whole trace built (`rollout`, what every evaluation did before), and resumed from the
//! case's kept approach (`EvaluateOptions::approaches`, what campaigns' evaluators do), in the
//! same run.
//! Targets (DESIGN.md section 10): PushBot at most 6 us per step, Ballbot at most 20 us on the
//! machine the design measured; as ratios to anchors measured in the same run (issue 19): the
//! PushBot within 1.4x of MuJoCo's bare step of its URDF, the Ballbot at most 0.15x of PyBullet's
//! physics-alone step of its URDF. The anchors run in `benches/anchors.py` in a venv this bench
//! makes under `target/bench-python` (mujoco and pybullet, pinned below), before and after our
//! rollouts (the best of both: a shared VM's noise only ever adds time).
//! Prints a table. Run with `cargo bench -p pushoff-sim --bench step` (`-- ballbot` for one
//! robot, `-- --no-anchors` without the anchors).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use pushoff_sim::{Approaches, DT_S, EvaluateOptions, SkillParams, evaluate, rollout, shipped};

const PASSES: usize = 3;
/// The anchors' packages, pinned.
const ANCHOR_PACKAGES: [&str; 2] = ["mujoco==3.3.7", "pybullet==3.2.7"];
/// The PushBot's step within this many times MuJoCo's.
const PUSHBOT_VS_MUJOCO: f64 = 1.4;
/// The Ballbot's step at most this many times PyBullet's.
const BALLBOT_VS_PYBULLET: f64 = 0.15;

/// The anchors' step costs, us.
#[derive(Debug, Clone, Copy)]
struct Anchors {
    mujoco_pushbot_us: f64,
    pybullet_ballbot_us: f64,
}

/// The venv's python, made (and the pinned packages installed) when it is missing.
fn anchor_python() -> Result<PathBuf, String> {
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/bench-python");
    let python = venv.join("bin/python");
    let marker = venv.join(format!("pushoff-{}", ANCHOR_PACKAGES.join("-")));
    if python.exists() && marker.exists() {
        return Ok(python);
    }
    let run = |cmd: &mut Command, what: &str| -> Result<(), String> {
        let out = cmd.output().map_err(|e| format!("{what}: {e}"))?;
        if out.status.success() {
            Ok(())
        } else {
            Err(format!("{what}: {}", String::from_utf8_lossy(&out.stderr).trim()))
        }
    };
    eprintln!("anchors: installing {} into {}", ANCHOR_PACKAGES.join(" "), venv.display());
    run(Command::new("python3").arg("-m").arg("venv").arg(&venv), "python3 -m venv")?;
    run(
        Command::new(&python)
            .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check"])
            .args(ANCHOR_PACKAGES),
        "pip install",
    )?;
    std::fs::write(&marker, b"").map_err(|e| format!("{}: {e}", marker.display()))?;
    Ok(python)
}

/// One measurement of both anchors (the best of [`PASSES`] passes each).
fn anchors(python: &Path, urdfs: &Path) -> Result<Anchors, String> {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/anchors.py");
    let out = Command::new(python)
        .arg(&script)
        .arg(urdfs)
        .arg(PASSES.to_string())
        .output()
        .map_err(|e| format!("{}: {e}", script.display()))?;
    if !out.status.success() {
        return Err(format!("anchors.py: {}", String::from_utf8_lossy(&out.stderr).trim()));
    }
    // pybullet prints its build time on stdout: the result is the last line, one JSON object.
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.lines().rev().find(|l| l.starts_with('{')).unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(line).map_err(|e| format!("anchors.py printed {stdout:?}: {e}"))?;
    let us = |k: &str| v[k].as_f64().ok_or_else(|| format!("anchors.py printed no {k}: {v}"));
    Ok(Anchors { mujoco_pushbot_us: us("mujoco_pushbot_us")?, pybullet_ballbot_us: us("pybullet_ballbot_us")? })
}

/// The anchors' URDFs (the shipped ones) in a temporary folder.
fn anchor_urdfs() -> Result<tempfile::TempDir, String> {
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    for name in ["pushbot", "ballbot"] {
        let (_, urdf) = shipped::robot_files(name).ok_or_else(|| format!("no shipped {name}"))?;
        std::fs::write(dir.path().join(format!("{name}.urdf")), urdf).map_err(|e| e.to_string())?;
    }
    Ok(dir)
}

/// The anchors measured now, or why not.
fn measure_anchors(
    python: &Result<PathBuf, String>,
    urdfs: &Result<tempfile::TempDir, String>,
) -> Result<Anchors, String> {
    let python = python.as_ref().map_err(Clone::clone)?;
    let urdfs = urdfs.as_ref().map_err(Clone::clone)?;
    anchors(python, urdfs.path())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let lib = shipped::library()?;
    let with_anchors = !std::env::args().any(|a| a == "--no-anchors");
    let (python, urdfs) = if with_anchors {
        (anchor_python(), anchor_urdfs())
    } else {
        (Err("--no-anchors".to_owned()), Err("--no-anchors".to_owned()))
    };
    let before = measure_anchors(&python, &urdfs);
    let mut ours = Vec::new();
    println!("copy-and-scale rollouts of {} conditions, 1 thread, best of {PASSES} passes", lib.skills.len());
    let mut spreads = Vec::new();
    println!(
        "| robot | rollouts | steps | us/step | ms/rollout | real-time factor | with trace us/step | trace / evaluate | resumed ms/rollout | resumed / evaluate | target us/step |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    let only: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with('-')).collect();
    for (name, target) in [("pushbot", 6.0), ("ballbot", 20.0)] {
        if !only.is_empty() && !only.iter().any(|o| o == name) {
            continue;
        }
        let robot = shipped::robot(name)?;
        let inv_k = robot.config.skill.inv_k_max / 2.0;
        // Passes alternate the two ways; the table shows the fastest of each (a shared VM's
        // noise only ever adds time), the spread is printed below it.
        let (mut plain, mut traced, mut resumed) = (Vec::new(), Vec::new(), Vec::new());
        let (mut steps, mut runs) = (0u64, 0u32);
        // What a campaign's evaluator keeps: each case's approach, resumed by its later trials
        // (kept here by a rollout at another theta before the passes).
        let approaches = Approaches::new();
        let with_approaches = || EvaluateOptions { approaches: Some(&approaches), ..Default::default() };
        for skill in &lib.skills {
            evaluate(&robot, skill, SkillParams::theta(10.0, inv_k / 2.0), with_approaches());
        }
        for _ in 0..PASSES {
            let (mut pass_steps, mut secs, mut secs_traced, mut secs_resumed, mut pass_runs) =
                (0u64, 0.0, 0.0, 0.0, 0u32);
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
                let t = Instant::now();
                let r = evaluate(&robot, skill, SkillParams::theta(0.0, inv_k), with_approaches());
                secs_resumed += t.elapsed().as_secs_f64();
                if r != o {
                    return Err(format!("{name} {}: the resumed rollout and evaluate disagree", skill.condition).into());
                }
                pass_steps += o.steps;
                pass_runs += 1;
            }
            plain.push(secs);
            traced.push(secs_traced);
            resumed.push(secs_resumed);
            (steps, runs) = (pass_steps, pass_runs);
        }
        plain.sort_by(f64::total_cmp);
        traced.sort_by(f64::total_cmp);
        resumed.sort_by(f64::total_cmp);
        let per_step = |s: f64| 1e6 * s / steps as f64;
        spreads.push(format!(
            "{name}: us/step per pass {} (with trace {})",
            plain.iter().map(|s| format!("{:.1}", per_step(*s))).collect::<Vec<_>>().join(", "),
            traced.iter().map(|s| format!("{:.1}", per_step(*s))).collect::<Vec<_>>().join(", ")
        ));
        let us = per_step(plain[0]);
        ours.push((name, us));
        println!(
            "| {name} | {runs} | {steps} | {us:.1} | {:.1} | {:.0}x | {:.1} | {:.3} | {:.1} | {:.3} | {target} ({}) |",
            1e3 * plain[0] / f64::from(runs),
            1e6 * DT_S / us,
            per_step(traced[0]),
            traced[0] / plain[0],
            1e3 * resumed[0] / f64::from(runs),
            resumed[0] / plain[0],
            if us <= target { "met" } else { "MISSED" }
        );
    }
    for line in spreads {
        println!("{line}");
    }
    let after = measure_anchors(&python, &urdfs);
    let anchors = match (before, after) {
        (Ok(a), Ok(b)) => Ok(Anchors {
            mujoco_pushbot_us: a.mujoco_pushbot_us.min(b.mujoco_pushbot_us),
            pybullet_ballbot_us: a.pybullet_ballbot_us.min(b.pybullet_ballbot_us),
        }),
        (Ok(a), Err(_)) | (Err(_), Ok(a)) => Ok(a),
        (Err(e), Err(_)) => Err(e),
    };
    println!();
    match anchors {
        Ok(a) => {
            println!("anchors in the same run ({}, best of before and after ours):", ANCHOR_PACKAGES.join(", "));
            println!("| robot | ours us/step | anchor | anchor us/step | ours / anchor | target |");
            println!("|---|---|---|---|---|---|");
            for (name, us) in ours {
                let (anchor, anchor_us, target, met) = if name == "pushbot" {
                    let r = us / a.mujoco_pushbot_us;
                    (
                        "MuJoCo bare step, PushBot URDF",
                        a.mujoco_pushbot_us,
                        format!("<= {PUSHBOT_VS_MUJOCO}x"),
                        r <= PUSHBOT_VS_MUJOCO,
                    )
                } else {
                    let r = us / a.pybullet_ballbot_us;
                    (
                        "PyBullet physics alone, Ballbot URDF",
                        a.pybullet_ballbot_us,
                        format!("<= {BALLBOT_VS_PYBULLET}x"),
                        r <= BALLBOT_VS_PYBULLET,
                    )
                };
                println!(
                    "| {name} | {us:.1} | {anchor} | {anchor_us:.1} | {:.2}x | {target} ({}) |",
                    us / anchor_us,
                    if met { "met" } else { "MISSED" }
                );
            }
        }
        Err(e) => println!("anchors: NOT MEASURED ({e}); the ratio targets are unchecked"),
    }
    Ok(())
}
