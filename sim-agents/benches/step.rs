//! Benchmark: cost of one controlled simulation step (rapier at 1 kHz + the Cartesian impedance
//! controller on the control model) for the PushBot, drifting into the wall and pushing off.
//! Target (DESIGN.md section 10): at most 10 us per PushBot step on one core. Prints a table.
//!
//! Run with `cargo bench -p pushoff-sim --bench step`. The Ballbot row comes with its balancing
//! controller (issue 3, not built yet).

use std::time::Instant;

use nalgebra::{Isometry3, Vector3};
use pushoff_sim::{
    CartesianCommand, CartesianImpedance, GRAVITY_MPS2, Robot, add_colliders, add_robot, add_wall, clear_efforts,
    drive_arm, new_world, robots_dir, wall_normal_impulse,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let robot = Robot::load(&robots_dir().join("pushbot.toml"))?;
    let steps = 3000;
    let mut rows = Vec::new();
    for run in 1..=3 {
        let mut world = new_world(0.001);
        let sim = add_robot(&mut world, &robot.urdf, "world", &Isometry3::identity(), true)?;
        add_colliders(&mut world, &robot.urdf, &sim, 0.3);
        let wall = add_wall(&mut world, &Isometry3::translation(0.0, -0.32, 0.0), 0.3);
        let by = sim.joint_index("base_y").ok_or("base_y")?;
        sim.set_joint_velocity(&mut world, by, -0.4).ok_or("velocity")?;
        let arm: Vec<usize> = robot.arm.joints.iter().filter_map(|j| sim.joint_index(&j.name)).collect();
        let controller =
            CartesianImpedance { gains: robot.config.gains.clone(), neutral_q: robot.config.arm.neutral_q_rad.clone() };
        let target = robot.base_from_shoulder.translation.vector + Vector3::new(0.0, -0.12, 0.0);
        let command = CartesianCommand {
            position_m: target,
            velocity_mps: Vector3::zeros(),
            acceleration_mps2: Vector3::zeros(),
        };
        let g = Vector3::new(0.0, 0.0, -GRAVITY_MPS2);
        let mut impulse = 0.0;
        let (mut t_control, mut t_physics) = (0.0, 0.0);
        for _ in 0..steps {
            let t = Instant::now();
            clear_efforts(&mut world, &sim);
            drive_arm(&mut world, &sim, &arm, &robot.arm, &controller, &command, &g).ok_or("drive")?;
            let t1 = Instant::now();
            world.step();
            let t2 = Instant::now();
            t_control += (t1 - t).as_secs_f64();
            t_physics += (t2 - t1).as_secs_f64();
            impulse += wall_normal_impulse(&world, wall).y;
        }
        rows.push((run, 1e6 * t_control / f64::from(steps), 1e6 * t_physics / f64::from(steps), impulse));
    }
    println!("PushBot controlled step, {steps} steps at 1 kHz (3 s simulated), 1 thread (target <= 10 us/step)");
    println!(
        "| run | control (us/step) | physics (us/step) | total (us/step) | real-time factor | wall impulse (N s) |"
    );
    println!("|---|---|---|---|---|---|");
    for (run, c, p, j) in &rows {
        println!("| {run} | {c:.2} | {p:.2} | {:.2} | {:.0}x | {j:.3} |", c + p, 1000.0 / (c + p));
    }
    let best = rows.iter().map(|r| r.1 + r.2).fold(f64::INFINITY, f64::min);
    println!(
        "best: {best:.2} us/step ({})",
        if best <= 10.0 { "meets the 10 us target" } else { "MISSES the 10 us target" }
    );
    Ok(())
}
