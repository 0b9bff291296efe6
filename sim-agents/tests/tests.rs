//! Tests of the robot models against independent truth: the closed-form 2-link planar arm,
//! finite differences of forward kinematics and of the mass matrix, and the shipped robots.

// Test helpers outside #[test] functions may unwrap too: a panic is a failed test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use std::path::Path;

use nalgebra::{DMatrix, DVector, Vector3};
use pushoff_sim::*;
use pushoff_skill::retarget::RetargetedSkill;

/// A deterministic pseudo-random sequence in [-1, 1].
fn randoms(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
        .collect()
}

fn ballbot() -> Robot {
    shipped::robot("ballbot").unwrap()
}

/// The folder of the shipped robots' files in this checkout (for tests that write variants).
fn robots_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("robots")
}

mod planar_two_link {
    use super::*;

    const M1: f64 = 1.3;
    const M2: f64 = 0.7;
    const L1: f64 = 0.45;
    const LC1: f64 = 0.2;
    const LC2: f64 = 0.15;
    const I1: f64 = 0.021;
    const I2: f64 = 0.008;
    const G: f64 = 9.81;

    fn chain() -> Chain {
        let urdf = format!(
            r#"<robot name="two_link">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <link name="l1"><inertial><origin xyz="{LC1} 0 0"/><mass value="{M1}"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="{I1}"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="{L1} 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <link name="l2"><inertial><origin xyz="{LC2} 0 0"/><mass value="{M2}"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="{I2}"/></inertial></link>
</robot>"#
        );
        let robot = urdf_rs::read_from_string(&urdf).unwrap();
        build_chain(&robot, "base", "l2", &[]).unwrap()
    }

    #[test]
    fn mass_matrix_coriolis_and_gravity_match_the_closed_form() {
        let chain = chain();
        // Gravity along -y in the arm's plane.
        let g = Vector3::new(0.0, -G, 0.0);
        for (k, pair) in randoms(3, 40).chunks(4).enumerate() {
            let q = [pair[0] * 3.0, pair[1] * 3.0];
            let qd = [pair[2] * 4.0, pair[3] * 4.0];
            let (c2, s2) = (q[1].cos(), q[1].sin());
            let m11 = M1 * LC1 * LC1 + I1 + M2 * (L1 * L1 + LC2 * LC2 + 2.0 * L1 * LC2 * c2) + I2;
            let m12 = M2 * (LC2 * LC2 + L1 * LC2 * c2) + I2;
            let m22 = M2 * LC2 * LC2 + I2;
            let h = M2 * L1 * LC2 * s2;
            let cqd = [-h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]), h * qd[0] * qd[0]];
            let grav = [
                (M1 * LC1 + M2 * L1) * G * q[0].cos() + M2 * LC2 * G * (q[0] + q[1]).cos(),
                M2 * LC2 * G * (q[0] + q[1]).cos(),
            ];
            let m = chain.mass_matrix(&q);
            let c = chain.coriolis(&q, &qd);
            let gq = chain.gravity(&q, &g);
            let close = |a: f64, b: f64| (a - b).abs() < 1e-12 * (1.0 + b.abs());
            assert!(
                close(m[(0, 0)], m11) && close(m[(0, 1)], m12) && close(m[(1, 0)], m12) && close(m[(1, 1)], m22),
                "{k}: {m}"
            );
            assert!(close(c[0], cqd[0]) && close(c[1], cqd[1]), "{k}: {c} vs {cqd:?}");
            assert!(close(gq[0], grav[0]) && close(gq[1], grav[1]), "{k}: {gq} vs {grav:?}");
        }
    }

    #[test]
    fn forward_kinematics_is_the_planar_formula() {
        let chain = chain();
        let q = [0.4, -1.1];
        let p = chain.forward_kinematics(&q).translation.vector;
        // The tip frame is the second link's frame (no fixed offset after j2).
        assert!((p.x - L1 * q[0].cos()).abs() < 1e-14 && (p.y - L1 * q[0].sin()).abs() < 1e-14);
    }
}

mod seven_dof {
    use super::*;

    #[test]
    fn jacobian_matches_finite_differences_of_forward_kinematics() {
        let arm = ballbot().arm;
        for seed in 0..5 {
            let q: Vec<f64> = randoms(seed + 10, 7).iter().map(|v| v * 2.0).collect();
            let jac = arm.jacobian(&q);
            let h = 1e-6;
            for i in 0..7 {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[i] += h;
                qm[i] -= h;
                let (tp, tm) = (arm.forward_kinematics(&qp), arm.forward_kinematics(&qm));
                let dp = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
                // Angular velocity from the rotation difference: log(R+ R-^T) / 2h.
                let dr = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
                for k in 0..3 {
                    assert!((jac[(k, i)] - dp[k]).abs() < 1e-7, "seed {seed} joint {i} lin {k}");
                    assert!((jac[(k + 3, i)] - dr[k]).abs() < 1e-7, "seed {seed} joint {i} ang {k}");
                }
            }
        }
    }

    #[test]
    fn rnea_equals_m_qdd_plus_c_qd_plus_g() {
        let arm = ballbot().arm;
        let g = Vector3::new(0.3, -0.2, -9.81);
        for seed in 0..10 {
            let r = randoms(seed + 100, 21);
            let q: Vec<f64> = r[..7].iter().map(|v| v * 2.5).collect();
            let qd: Vec<f64> = r[7..14].iter().map(|v| v * 3.0).collect();
            let qdd: Vec<f64> = r[14..].iter().map(|v| v * 10.0).collect();
            let tau = arm.rnea(&q, &qd, &qdd, &g);
            let m = arm.mass_matrix(&q);
            let expect = &m * DVector::from_column_slice(&qdd) + arm.coriolis(&q, &qd) + arm.gravity(&q, &g);
            assert!((tau - &expect).amax() < 1e-9 * (1.0 + expect.amax()), "seed {seed}");
            // M is symmetric positive definite.
            assert!((&m - m.transpose()).amax() < 1e-12);
            assert!(m.clone().cholesky().is_some());
        }
    }

    #[test]
    fn coriolis_matches_christoffel_symbols_of_the_mass_matrix() {
        // Independent of RNEA: C(q, qd) qd = dM/dt qd - 1/2 d(qd^T M qd)/dq, by finite differences.
        let arm = ballbot().arm;
        for seed in 0..4 {
            let r = randoms(seed + 200, 14);
            let q: Vec<f64> = r[..7].iter().map(|v| v * 2.0).collect();
            let qd: Vec<f64> = r[7..].iter().map(|v| v * 2.0).collect();
            let h = 1e-6;
            let v = DVector::from_column_slice(&qd);
            let mut mdot = DMatrix::zeros(7, 7);
            let mut grad = DVector::zeros(7);
            for i in 0..7 {
                let mut qp = q.clone();
                let mut qm = q.clone();
                qp[i] += h;
                qm[i] -= h;
                let dm = (arm.mass_matrix(&qp) - arm.mass_matrix(&qm)) / (2.0 * h);
                mdot += &dm * qd[i];
                grad[i] = 0.5 * (v.transpose() * &dm * &v)[0];
            }
            let expect = &mdot * &v - grad;
            let c = arm.coriolis(&q, &qd);
            assert!((c - &expect).amax() < 1e-6 * (1.0 + expect.amax()), "seed {seed}");
        }
    }

    #[test]
    fn gravity_is_the_gradient_of_potential_energy() {
        let arm = ballbot().arm;
        let g = Vector3::new(0.0, 0.0, -9.81);
        let q: Vec<f64> = randoms(7, 7).iter().map(|v| v * 2.0).collect();
        let zero = vec![0.0; 7];
        let grav = arm.gravity(&q, &g);
        for i in 0..7 {
            let h = 1e-6;
            let mut qp = q.clone();
            let mut qm = q.clone();
            qp[i] += h;
            qm[i] -= h;
            let dv = (arm.energy(&qp, &zero, &g) - arm.energy(&qm, &zero, &g)) / (2.0 * h);
            assert!((grav[i] - dv).abs() < 1e-6, "joint {i}: {} vs {dv}", grav[i]);
        }
    }
}

mod robots {
    use super::*;

    #[test]
    fn shipped_robots_load_with_their_masses_and_arms() {
        let pushbot = shipped::robot("pushbot").unwrap();
        assert!((pushbot.total_mass_kg - 0.666).abs() < 1e-9, "{}", pushbot.total_mass_kg);
        assert_eq!(pushbot.arm.dof(), 2);
        assert!((pushbot.config.gains.kp_x - 100.0).abs() < 1e-12);
        let reach = pushbot.arm.forward_kinematics(&[0.0, 0.0]).translation.vector
            - pushbot.base_from_shoulder.translation.vector;
        assert!((reach.norm() - 0.14).abs() < 1e-12, "{}", reach.norm());
        let ballbot = ballbot();
        assert!((ballbot.total_mass_kg - 94.952).abs() < 1e-9);
        assert_eq!(ballbot.arm.dof(), 7);
        // Arm mass is 13.5 kg: the CRBA's composite inertia of the first body carries it all.
        let arm_mass: f64 = ballbot.arm.inertias.iter().map(|i| i[(3, 3)]).sum();
        assert!((arm_mass - 13.5).abs() < 1e-9, "{arm_mass}");
        // Straight arm: shoulder to knob 0.333 + 0.205 + 0.266 m.
        let straight = ballbot.arm.forward_kinematics(&[0.0; 7]).translation.vector
            - ballbot.base_from_shoulder.translation.vector;
        assert!((straight.norm() - 0.804).abs() < 1e-12);
    }

    /// What the simulator makes of each shipped robot: the degrees of freedom its multibody has
    /// once stepped (a fixed root's free joint gone, locked arms and fixed links merged), its
    /// colliders and which of them stand in for meshes.
    #[test]
    fn describe_counts_what_the_simulator_built() {
        let pushbot = pushoff_sim::describe(&shipped::robot("pushbot").unwrap()).unwrap();
        // x, y, yaw and the right arm's two joints; the left arm locked.
        assert_eq!((pushbot.dofs, pushbot.bodies, pushbot.urdf_links), (5, 4, 10));
        assert_eq!(pushbot.arm_joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(), ["r_shoulder", "r_elbow"]);
        assert!(pushbot.other_arm.starts_with("locked at q = [0.9, -1.2]"), "{}", pushbot.other_arm);
        assert!(pushbot.colliders.iter().all(|c| !c.mesh_stand_in));
        // The ball's free joint (6), the drive's spherical joint (3), seven arm joints and the
        // sprung knob's slide.
        let ballbot = pushoff_sim::describe(&ballbot()).unwrap();
        assert_eq!((ballbot.dofs, ballbot.bodies), (17, 10));
        assert!(ballbot.settings.iter().any(|s| s.starts_with("sprung hand: joint \"r_knob_slide\", 30000 N/m")));
        let iiwa = pushoff_sim::describe(&shipped::robot("iiwabot").unwrap()).unwrap();
        assert_eq!((iiwa.dofs, iiwa.other_arm.as_str()), (10, "none"));
        let stand_ins: Vec<&str> = iiwa.colliders.iter().filter(|c| c.mesh_stand_in).map(|c| c.link.as_str()).collect();
        assert_eq!(stand_ins, (1..=7).map(|k| format!("lbr_iiwa_link_{k}")).collect::<Vec<_>>());
        assert!(iiwa.colliders.iter().any(|c| c.link == "knob" && c.shape == "ball r 0.040 m"), "{:?}", iiwa.colliders);
        let text = iiwa.to_string();
        assert!(text.contains("in simulation 9 rigid bodies") && text.contains("with 10 degrees of freedom"), "{text}");
        assert!(text.contains("9 colliders, 7 of them standing in for meshes"), "{text}");
        assert!(text.contains("  lbr_iiwa_link_6: capsule r 0.020 m, 0.081 m long (for its mesh)\n"), "{text}");
    }

    #[test]
    fn the_shipped_library_says_where_it_came_from_without_a_local_path() {
        let lib = shipped::library().unwrap();
        assert_eq!(lib.source, "594 recordings (pushoff synth seed 1) from folder recordings");
        assert_eq!((lib.skills.len(), lib.n_recordings), (18, 594));
    }

    fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn broken_urdf_and_unknown_links_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let toml = std::fs::read_to_string(robots_dir().join("pushbot.toml")).unwrap();
        let urdf = std::fs::read_to_string(robots_dir().join("pushbot.urdf")).unwrap();

        write(dir.path(), "pushbot.urdf", &urdf[..urdf.len() / 2]);
        let t = write(dir.path(), "r.toml", &toml);
        let err = Robot::load(&t).unwrap_err().to_string();
        assert!(err.contains("pushbot.urdf") && err.contains("broken URDF"), "{err}");

        write(dir.path(), "pushbot.urdf", &urdf);
        let t = write(dir.path(), "r.toml", &toml.replace("end_link = \"r_knob\"", "end_link = \"r_claw\""));
        let err = Robot::load(&t).unwrap_err().to_string();
        assert!(err.contains("r.toml") && err.contains("arm.end_link") && err.contains("r_claw"), "{err}");

        let t = write(dir.path(), "r.toml", &toml.replace("end_link = \"r_knob\"", "end_link = \"world\""));
        let err = Robot::load(&t).unwrap_err().to_string();
        assert!(err.contains("is not below link"), "{err}");

        let t = write(dir.path(), "r.toml", &toml.replace("neutral_q_rad = [-0.9, 1.2]", "neutral_q_rad = [0.0]"));
        let err = Robot::load(&t).unwrap_err().to_string();
        assert!(err.contains("neutral_q_rad has 1 values"), "{err}");

        let t = write(dir.path(), "r.toml", "name = 3\n");
        let err = Robot::load(&t).unwrap_err().to_string();
        assert!(err.contains("r.toml") && err.contains("bad robot description"), "{err}");

        let t = write(dir.path(), "r.toml", &toml.replace("urdf = \"pushbot.urdf\"", "urdf = \"missing.urdf\""));
        let err = Robot::load(&t).unwrap_err().to_string();
        assert!(err.contains("missing.urdf"), "{err}");
    }
}

mod rapier_world {
    use super::*;

    #[test]
    fn fixed_links_merge_into_their_parents_keeping_mass_centre_and_poses() {
        for (name, root) in [("pushbot", "world"), ("ballbot", "ball")] {
            let robot = shipped::robot(name).unwrap();
            let mut world = new_world(0.001);
            world.gravity = rapier3d_f64::math::Vector::ZERO;
            let start = nalgebra::Isometry3::translation(0.3, 0.2, 0.1);
            let sim = add_robot(&mut world, &robot.urdf, root, &start, true).unwrap();
            let fixed = robot.urdf.joints.iter().filter(|j| matches!(j.joint_type, urdf_rs::JointType::Fixed)).count();
            // The PushBot's knobs sit on fixed joints (the Ballbot's on sprung slides).
            assert!(fixed > 0 || name == "ballbot", "{name}");
            // The PushBot's planar base (prismatic x, prismatic y, yaw) runs through two virtual
            // links, which become part of one three-DoF rapier joint.
            let virtual_links = if name == "pushbot" { 2 } else { 0 };
            assert_eq!(sim.bodies.len(), robot.urdf.links.len() - fixed - virtual_links, "{name}");
            world.step(); // rapier fills in the mass properties on the first step
            // Mass and centre of mass of the moving links: rapier's bodies vs the URDF at q = 0.
            let (mut m_sim, mut c_sim, mut m_urdf, mut c_urdf) = (0.0, Vector3::zeros(), 0.0, Vector3::zeros());
            for h in sim.bodies.iter().filter(|h| **h != sim.root) {
                let b = &world.bodies[*h];
                m_sim += b.mass();
                c_sim += from_vec(b.center_of_mass()) * b.mass();
            }
            for l in robot.urdf.links.iter().filter(|l| l.name != root) {
                let pose = sim.initial_poses[&l.name];
                let o = &l.inertial.origin.xyz;
                m_urdf += l.inertial.mass.value;
                c_urdf += (pose * nalgebra::Point3::new(o[0], o[1], o[2])).coords * l.inertial.mass.value;
            }
            assert!((m_sim - m_urdf).abs() < 1e-9, "{name}: mass {m_sim} vs {m_urdf}");
            assert!((c_sim / m_sim - c_urdf / m_urdf).norm() < 1e-6, "{name}: centre of mass");
            // A merged link (the knob) is where forward kinematics puts it.
            let end = &robot.config.arm.end_link;
            let p = sim.link_pose(&world, end).unwrap();
            assert!((p.translation.vector - sim.initial_poses[end].translation.vector).norm() < 1e-6, "{name}: {end}");
            assert!(sim.collider_of(end).is_none(), "colliders come with add_colliders");
        }
    }

    #[test]
    fn a_rigid_hold_locks_the_held_arm_at_its_pose() {
        let robot = ballbot();
        let locked = robot.locked_joints();
        assert_eq!(locked.len(), 8, "ballbot.toml holds the left arm and its knob's slide rigidly");
        let mut world = new_world(0.001);
        world.gravity = rapier3d_f64::math::Vector::ZERO;
        let start = nalgebra::Isometry3::translation(0.0, 0.0, 0.1);
        let free = add_robot(&mut world, &robot.urdf, "body", &start, true).unwrap();
        let sim = add_robot_locked(&mut world, &robot.urdf, "body", &start, true, &locked).unwrap();
        assert_eq!(sim.bodies.len(), free.bodies.len() - 8);
        assert!(sim.joint_index("l_elbow").is_none() && sim.joint_index("r_elbow").is_some());
        // The left knob sits where the control model puts the held pose.
        let hold = robot.config.hold.as_ref().unwrap();
        let chain = build_chain(&robot.urdf, "body", "l_knob", &["l_knob_slide"]).unwrap();
        let expected = start * chain.forward_kinematics(&hold.q);
        let got = sim.link_pose(&world, "l_knob").unwrap();
        assert!((got.translation.vector - expected.translation.vector).norm() < 1e-9);
        assert!(got.rotation.angle_to(&expected.rotation) < 1e-9);
        // Locking a joint that does not exist, or is fixed, is an error naming it.
        let bad = std::collections::BTreeMap::from([("l_elbw".to_owned(), 0.0)]);
        let e = add_robot_locked(&mut world, &robot.urdf, "body", &start, true, &bad).unwrap_err();
        assert!(e.to_string().contains("l_elbw"), "{e}");
        let pushbot = shipped::robot("pushbot").unwrap();
        let bad = std::collections::BTreeMap::from([("l_knob_mount".to_owned(), 0.0)]);
        let e = add_robot_locked(&mut world, &pushbot.urdf, "body", &start, true, &bad).unwrap_err();
        assert!(e.to_string().contains("l_knob_mount"), "{e}");
    }

    #[test]
    fn planar_base_joints_keep_their_urdf_coordinates() {
        let robot = shipped::robot("pushbot").unwrap();
        let mut world = new_world(0.001);
        world.gravity = rapier3d_f64::math::Vector::ZERO;
        let sim = add_robot(&mut world, &robot.urdf, "world", &nalgebra::Isometry3::identity(), true).unwrap();
        let [bx, by, yaw, sh] = ["base_x", "base_y", "base_yaw", "r_shoulder"].map(|n| sim.joint_index(n).unwrap());
        assert_eq!(sim.joints[bx].handle, sim.joints[yaw].handle, "one rapier joint for the base");
        sim.set_joint_positions(&mut world, &[(bx, 0.2), (by, -0.1), (yaw, 0.5), (sh, 0.3)]).unwrap();
        for (i, q) in [(bx, 0.2), (by, -0.1), (yaw, 0.5), (sh, 0.3)] {
            assert!((sim.joint_state(&world, i).unwrap().0 - q).abs() < 1e-12, "{}", sim.joints[i].name);
        }
        let body = sim.link_pose(&world, "body").unwrap();
        let expected = nalgebra::Isometry3::new(Vector3::new(0.2, -0.1, 0.03), Vector3::z() * 0.5);
        assert!((body.translation.vector - expected.translation.vector).norm() < 1e-12);
        assert!(body.rotation.angle_to(&expected.rotation) < 1e-12);
        // Velocities and efforts along the URDF axes: a force on base_y moves the robot along y.
        sim.set_joint_velocity(&mut world, bx, 0.4).unwrap();
        sim.apply_joint_effort(&mut world, by, 1.0).unwrap();
        world.step();
        clear_efforts(&mut world, &sim);
        world.step(); // rapier copies joint velocities to the bodies during the next step
        let (_, vx) = sim.joint_state(&world, bx).unwrap();
        assert!((vx - 0.4).abs() < 1e-3, "vx {vx}");
        // No other external force: the robot's momentum is the start momentum plus the 1 mN s
        // impulse along the world's y axis (the URDF axis of base_y), none along x.
        let p = linear_momentum(&world, &sim);
        let m = robot.total_mass_kg;
        assert!((p.x - 0.4 * m).abs() < 1e-6, "p {p:?}");
        assert!((p.y - 0.001).abs() < 1e-6, "p {p:?}");
    }

    #[test]
    fn unactuated_arm_in_rapier_keeps_the_model_energy() {
        // The Ballbot's body fixed in the world, both arms free: the right arm starts hanging
        // with joint velocities and swings under gravity alone. The control model's energy of
        // the state rapier reports must stay what it was (rapier's integrator drifts a little;
        // stated bound: 0.5 % of the initial energy above the rest energy over 2 s at 1 kHz;
        // measured: 0.08 %).
        let robot = ballbot();
        let mut world = new_world(0.001);
        // The sprung knob locked at 0, as the control model holds it.
        let slide = robot.config.arm.compliance.as_ref().map(|c| (c.joint.clone(), 0.0)).into_iter().collect();
        let sim =
            add_robot_locked(&mut world, &robot.urdf, "body", &nalgebra::Isometry3::identity(), true, &slide).unwrap();
        let index: Vec<usize> = robot.arm.joints.iter().map(|j| sim.joint_index(&j.name).unwrap()).collect();
        let qd0 = [1.2, -0.8, 0.5, 1.5, -1.0, 0.7, 0.9];
        for (k, &i) in index.iter().enumerate() {
            sim.set_joint_velocity(&mut world, i, qd0[k]).unwrap();
        }
        let g = Vector3::new(0.0, 0.0, -GRAVITY_MPS2);
        let state = |world: &rapier3d_f64::prelude::PhysicsWorld| {
            let s: Vec<(f64, f64)> = index.iter().map(|&i| sim.joint_state(world, i).unwrap()).collect();
            (s.iter().map(|x| x.0).collect::<Vec<_>>(), s.iter().map(|x| x.1).collect::<Vec<_>>())
        };
        let (q, qd) = state(&world);
        assert!(q.iter().all(|v| v.abs() < 1e-12));
        for (a, b) in qd.iter().zip(qd0) {
            assert!((a - b).abs() < 1e-12);
        }
        let rest = robot.arm.energy(&[0.0; 7], &[0.0; 7], &g);
        let e0 = robot.arm.energy(&q, &qd, &g);
        let mut worst = 0.0f64;
        let mut moved = 0.0f64;
        for _ in 0..2000 {
            world.step();
            let (q, qd) = state(&world);
            moved = moved.max(q.iter().map(|v| v.abs()).fold(0.0, f64::max));
            let e = robot.arm.energy(&q, &qd, &g);
            worst = worst.max((e - e0).abs());
        }
        assert!(moved > 0.3, "the arm should swing: max |q| {moved}");
        let drift = worst / (e0 - rest);
        eprintln!("energy drift over 2 s: {:.4} % of {:.3} J, max |q| {moved:.2} rad", 100.0 * drift, e0 - rest);
        assert!(drift < 0.005, "energy drift {:.3} % of {:.2} J", 100.0 * drift, e0 - rest);
    }
}

mod pushbot_contact {
    use super::*;

    #[test]
    fn same_inputs_give_bit_identical_states() {
        let run = || {
            let robot = shipped::robot("pushbot").unwrap();
            let mut world = new_world(0.001);
            let mut sim = add_robot(&mut world, &robot.urdf, "world", &nalgebra::Isometry3::identity(), true).unwrap();
            add_colliders(&mut world, &robot.urdf, &mut sim, 0.3);
            let wall = add_wall(&mut world, &nalgebra::Isometry3::translation(0.0, -0.32, 0.0), 0.3);
            sim.set_joint_velocity(&mut world, sim.joint_index("base_y").unwrap(), -0.4).unwrap();
            sim.set_joint_velocity(&mut world, sim.joint_index("base_x").unwrap(), 0.3).unwrap();
            let arm: Vec<usize> = robot.arm.joints.iter().map(|j| sim.joint_index(&j.name).unwrap()).collect();
            let controller = CartesianImpedance {
                gains: robot.config.gains.clone(),
                neutral_q: robot.config.arm.neutral_q_rad.clone(),
            };
            let target = robot.base_from_shoulder.translation.vector + Vector3::new(0.05, -0.12, 0.0);
            let command = CartesianCommand {
                position_m: target,
                velocity_mps: Vector3::zeros(),
                acceleration_mps2: Vector3::zeros(),
                force_n: Vector3::zeros(),
            };
            let g = Vector3::new(0.0, 0.0, -GRAVITY_MPS2);
            let mut impulse = Vector3::zeros();
            for _ in 0..800 {
                clear_efforts(&mut world, &sim);
                drive_arm(&mut world, &sim, &arm, &robot.arm, &controller, &command, &g).unwrap();
                world.step();
                impulse += wall_normal_impulse(&world, wall);
            }
            let mut bits: Vec<u64> = (0..sim.joints.len())
                .flat_map(|i| {
                    let (q, qd) = sim.joint_state(&world, i).unwrap();
                    [q.to_bits(), qd.to_bits()]
                })
                .collect();
            bits.extend(impulse.iter().map(|v| v.to_bits()));
            (bits, impulse)
        };
        let (a, impulse) = run();
        let (b, _) = run();
        assert!(impulse.norm() > 0.01, "the scenario must touch the wall");
        assert_eq!(a, b);
    }

    #[test]
    fn wall_impulse_equals_momentum_change_on_the_frictionless_floor() {
        // The PushBot drifts at the wall (0.4 m/s), its right arm held by the impedance
        // controller (Table II gains) pointing at the wall; the knob hits, the arm's spring
        // compresses and pushes off. On the frictionless floor (prismatic base joints) the wall is
        // the only horizontal external force: its impulse must equal the robot's momentum change
        // within 2 %. Frictionless contact here, so the normal impulse is the whole impulse.
        let robot = shipped::robot("pushbot").unwrap();
        let mut world = new_world(0.001);
        let mut sim = add_robot(&mut world, &robot.urdf, "world", &nalgebra::Isometry3::identity(), true).unwrap();
        add_colliders(&mut world, &robot.urdf, &mut sim, 0.0);
        let wall_pose = nalgebra::Isometry3::translation(0.0, -0.32, 0.0);
        let wall = add_wall(&mut world, &wall_pose, 0.0);
        let by = sim.joint_index("base_y").unwrap();
        sim.set_joint_velocity(&mut world, by, -0.4).unwrap();
        let arm: Vec<usize> = robot.arm.joints.iter().map(|j| sim.joint_index(&j.name).unwrap()).collect();
        let controller =
            CartesianImpedance { gains: robot.config.gains.clone(), neutral_q: robot.config.arm.neutral_q_rad.clone() };
        // Knob 0.12 m to the right of the shoulder (towards the wall), in the body frame.
        let target = robot.base_from_shoulder.translation.vector + Vector3::new(0.0, -0.12, 0.0);
        let command = CartesianCommand {
            position_m: target,
            velocity_mps: Vector3::zeros(),
            acceleration_mps2: Vector3::zeros(),
            force_n: Vector3::zeros(),
        };
        let g = Vector3::new(0.0, 0.0, -GRAVITY_MPS2);
        // One step first: rapier updates the links' velocities from the joint velocities in a step.
        world.step();
        assert!(wall_normal_impulse(&world, wall).norm() < 1e-12, "no contact yet");
        let p0 = linear_momentum(&world, &sim);
        let mut impulse = Vector3::zeros();
        let mut peak = 0.0f64;
        for _ in 0..1500 {
            clear_efforts(&mut world, &sim);
            drive_arm(&mut world, &sim, &arm, &robot.arm, &controller, &command, &g).unwrap();
            world.step();
            let j = wall_normal_impulse(&world, wall);
            peak = peak.max(j.norm() / 0.001);
            impulse += j;
        }
        let p1 = linear_momentum(&world, &sim);
        let dp = p1 - p0;
        eprintln!("wall impulse {impulse:?} N s, momentum change {dp:?} N s, peak force {peak:.2} N");
        assert!(impulse.y > 0.05, "the knob must push on the wall: {impulse:?}");
        assert!(dp.y > 0.2 * 0.4 * 0.666, "the robot must bounce: {dp:?}");
        assert!((impulse.y - dp.y).abs() < 0.02 * dp.y.abs(), "impulse {} vs momentum change {}", impulse.y, dp.y);
        assert!((impulse.x - dp.x).abs() < 0.02 * dp.y.abs(), "x: impulse {} vs momentum change {}", impulse.x, dp.x);
    }
}

mod rollouts {
    use super::*;
    use pushoff_proto::SkillLibrary;

    fn library() -> SkillLibrary {
        shipped::library().unwrap()
    }

    fn pushbot() -> Robot {
        shipped::robot("pushbot").unwrap()
    }

    #[test]
    fn retargeting_scales_and_rotates_about_the_shoulder() {
        let lib = library();
        let skill = &lib.skills[1];
        let robot = pushbot();
        let a = RetargetedSkill::new(&robot.summary(), skill, 0.0, 0.0);
        let b = RetargetedSkill::new(&robot.summary(), skill, 30.0, 0.0);
        let s = robot.reach_m / skill.human.arm_reach_m;
        assert!((a.scale - s).abs() < 1e-12);
        assert!((a.duration_s - skill.duration_s.mean * s.sqrt()).abs() < 1e-12);
        let human = Vector3::from(skill.hand_in_com.eval(0.5)) - Vector3::from(skill.human.shoulder_in_com_m);
        assert!((a.push_m(0.5) - human * s).norm() < 1e-12);
        // phi rotates about the vertical: same length, same height, 30 degrees apart.
        let (pa, pb) = (a.push_m(0.5), b.push_m(0.5));
        assert!((pa.norm() - pb.norm()).abs() < 1e-12 && (pa.z - pb.z).abs() < 1e-12);
        let ang = (pb.y.atan2(pb.x) - pa.y.atan2(pa.x)).to_degrees();
        assert!((ang - 30.0).abs() < 1e-9, "{ang}");
        // 1/k adds the scaled force.
        let c = RetargetedSkill::new(&robot.summary(), skill, 0.0, 0.01);
        let f = Vector3::from(skill.force_in_com.eval(0.5));
        assert!((c.unclamped_push_m(0.5) - a.unclamped_push_m(0.5) - f * 0.01 * s).norm() < 1e-12);
    }

    #[test]
    fn reflex_goes_freemotion_push_recovery_freemotion() {
        let lib = library();
        let mut reflex = Reflex::new(RetargetedSkill::new(&pushbot().summary(), &lib.skills[0], 0.0, 0.0));
        let d = reflex.skill.duration_s;
        assert_eq!(reflex.update(0.0, false).position_m, reflex.skill.freemotion_m);
        assert_eq!(reflex.mode, ReflexMode::Freemotion);
        reflex.update(0.1, true);
        assert_eq!(reflex.mode, ReflexMode::Push { start_s: 0.1 });
        assert!((reflex.target(0.1).position_m - reflex.skill.freemotion_m).norm() < 1e-12, "no jump at the switch");
        assert!((reflex.target(0.1 + d / 2.0).position_m - reflex.skill.push_m(0.5)).norm() < 1e-12);
        reflex.update(0.1 + d, false);
        assert!(matches!(reflex.mode, ReflexMode::Recovery { .. }));
        // The recovery starts and ends at rest, and its velocity is the derivative of its path.
        let r = reflex.recovery_s;
        assert!(reflex.target(0.1 + d).velocity_mps.norm() < 1e-12);
        let h = 1e-6;
        let mid = 0.1 + d + 0.3 * r;
        let fd = (reflex.target(mid + h).position_m - reflex.target(mid - h).position_m) / (2.0 * h);
        assert!((fd - reflex.target(mid).velocity_mps).norm() < 1e-6, "{fd} vs {}", reflex.target(mid).velocity_mps);
        reflex.update(0.1 + d + r, false);
        assert_eq!(reflex.mode, ReflexMode::Freemotion);
    }

    /// The push target's velocity and acceleration are the derivatives of its position in real
    /// time (central differences), on the free path and where it is held on the workspace sphere.
    #[test]
    fn push_rates_are_the_derivatives_of_the_push_path() {
        let lib = library();
        let robot = ballbot();
        let summary = robot.summary();
        // (The acceleration is the hand path's alone, so it is compared with 1/k = 0.)
        for (skill, inv_k) in [(&lib.skills[3], 0.0), (&lib.skills[16], summary.inv_k_max)] {
            let r = RetargetedSkill::new(&summary, skill, 30.0, inv_k);
            let h = 1e-5;
            for t in [0.1, 0.35, 0.6, 0.9] {
                let (p, q) = (r.push_point(t - h), r.push_point(t + h));
                let c = r.push_point(t);
                let v_fd = (q.position_m - p.position_m) / (2.0 * h * r.duration_s);
                let a_fd = (q.velocity_mps - p.velocity_mps) / (2.0 * h * r.duration_s);
                assert!(
                    (v_fd - c.velocity_mps).norm() < 1e-4 * (1.0 + v_fd.norm()),
                    "t {t}: v {v_fd} vs {}",
                    c.velocity_mps
                );
                if inv_k == 0.0 {
                    if r.unclamped_push_m(t).norm() < r.workspace_m {
                        assert!((a_fd - c.acceleration_mps2).norm() < 1e-3 * (1.0 + a_fd.norm()), "t {t}: a {a_fd}");
                    }
                    assert!(c.position_m.norm() <= r.workspace_m + 1e-12, "hand path outside the workspace at t {t}");
                }
            }
        }
    }

    /// The alternative force model: the target follows the hand path alone, and the force comes
    /// as `Kp_x s (1/k) R F`, the force the offset would make against a rigid wall; a rollout
    /// with it pushes.
    #[test]
    fn the_feed_forward_force_model_moves_the_force_out_of_the_target() {
        let lib = library();
        let skill = &lib.skills[1];
        let mut robot = pushbot();
        let offset = RetargetedSkill::new(&robot.summary(), skill, 20.0, 0.004);
        robot.config.skill.force_model = pushoff_proto::ForceModel::FeedForward;
        let summary = robot.summary();
        let ff = RetargetedSkill::new(&summary, skill, 20.0, 0.004);
        let plain = RetargetedSkill::new(&summary, skill, 20.0, 0.0);
        for t in [0.0, 0.3, 0.7, 1.0] {
            assert!((ff.unclamped_push_m(t) - plain.unclamped_push_m(t)).norm() < 1e-12);
            // The force is the spring force of the offset model's target displacement.
            let displacement = offset.unclamped_push_m(t) - plain.unclamped_push_m(t);
            assert!((ff.push_force_n(t) - displacement * summary.kp_x).norm() < 1e-9, "t {t}");
            assert!(offset.push_force_n(t).norm() == 0.0);
        }
        let (o, _) = rollout(&robot, skill, 0.0, 0.01).unwrap();
        assert!(o.succeeded() && o.impulse_n_s > 0.05, "{o:?}");
    }

    /// The hand path of every push of every shipped condition lies inside the arm's workspace
    /// (the paper: "scaled to lie within arm workspace"), and the force displacement rides on
    /// top of it unchanged, so at the 1/k bound it reaches beyond the workspace: the spring's
    /// force command, not a place the hand is sent to.
    #[test]
    fn push_hand_paths_stay_within_the_arm_workspace_and_the_force_rides_on_top() {
        let lib = library();
        for robot in [pushbot(), ballbot()] {
            let summary = robot.summary();
            let mut beyond = 0;
            for skill in &lib.skills {
                for phi in [-90.0, 0.0, 90.0] {
                    let plain = RetargetedSkill::new(&summary, skill, phi, 0.0);
                    let pushed = RetargetedSkill::new(&summary, skill, phi, summary.inv_k_max);
                    for i in 0..=20 {
                        let t = f64::from(i) / 20.0;
                        assert!(plain.push_m(t).norm() <= 0.95 * robot.reach_m + 1e-12);
                        let offset = pushed.unclamped_push_m(t) - plain.unclamped_push_m(t);
                        let f = Vector3::from(skill.force_in_com.eval(t));
                        assert!((offset.norm() - f.norm() * plain.scale * summary.inv_k_max).abs() < 1e-9);
                        assert!((pushed.push_m(t) - plain.push_m(t) - offset).norm() < 1e-12, "t {t}");
                        beyond += usize::from(pushed.push_m(t).norm() > pushed.workspace_m);
                    }
                }
            }
            assert!(beyond > 0, "{}: no push target beyond the workspace at the 1/k bound", summary.name);
        }
    }

    /// phi rotates the push, not the freemotion pose the hand waits in, so a push rotated almost
    /// a quarter turn still begins with the hand on the wall (the paper's Ballbot optima on 45
    /// degree entries lie at phi = 88-90 degrees).
    #[test]
    fn phi_of_88_degrees_makes_contact_on_a_45_degree_entry() {
        let lib = library();
        let robot = pushbot();
        let condition: pushoff_proto::Condition = "jogging-45-60".parse().unwrap();
        let skill = lib.get(&condition).unwrap();
        let a = RetargetedSkill::new(&robot.summary(), skill, 0.0, 0.001);
        let b = RetargetedSkill::new(&robot.summary(), skill, 88.0, 0.001);
        assert_eq!(a.freemotion_m, b.freemotion_m, "phi must not move the freemotion pose");
        for robot in [pushbot(), ballbot()] {
            let inv_k = robot.config.skill.inv_k_max / 2.0;
            let (o, _) = rollout(&robot, skill, 88.0, inv_k).unwrap();
            assert!(o.contact && o.first_contact_s.is_some(), "{}: {o:?}", robot.config.name);
            assert!(o.impulse_n_s > 0.0);
        }
    }

    #[test]
    fn task_inertia_inverts_the_hand_mobility_where_the_arm_can_move() {
        // Lambda (J M^-1 J^T) is the identity for the 7-DoF arm and the projector onto the
        // arm's plane for the planar 2-DoF one; a point mass on a light arm weighs as itself.
        for (robot, planar) in [(ballbot(), false), (pushbot(), true)] {
            let q = robot.config.arm.neutral_q_rad.clone();
            let jac: nalgebra::DMatrix<f64> = robot.arm.jacobian(&q).rows(0, 3).into_owned();
            let m_inv = robot.arm.mass_matrix(&q).try_inverse().unwrap();
            let a = &jac * m_inv * jac.transpose();
            let a = nalgebra::Matrix3::from_iterator(a.iter().copied());
            let lambda = task_inertia(&robot.arm, &q, &jac);
            let expected = if planar {
                nalgebra::Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 0.0))
            } else {
                nalgebra::Matrix3::identity()
            };
            assert!((lambda * a - expected).norm() < 1e-9, "{}: {}", robot.config.name, lambda * a);
            assert!((lambda - lambda.transpose()).norm() < 1e-9 * lambda.norm(), "symmetric");
            let e = lambda.symmetric_eigen().eigenvalues;
            assert!(e.iter().all(|v| *v > -1e-9), "positive semidefinite: {e}");
            eprintln!("{}: hand inertia eigenvalues {e:.3} kg", robot.config.name);
        }
    }

    /// `[gains] damping`: "hand" damps the hand's velocity, so the command's velocity changes no
    /// torque; "error" damps the error's rate, so a command velocity v adds `J^T Kd_x v`.
    #[test]
    fn the_damping_acts_on_the_hand_or_on_the_error_as_the_robot_says() {
        let robot = ballbot();
        assert_eq!(robot.config.gains.damping, Damping::Hand, "the shipped Ballbot damps the hand");
        let q = robot.config.arm.neutral_q_rad.clone();
        let qd: Vec<f64> = randoms(7, q.len());
        let g = Vector3::new(0.0, 0.0, -GRAVITY_MPS2);
        let target = robot.arm.forward_kinematics(&q).translation.vector + Vector3::new(0.05, -0.1, 0.02);
        let still = CartesianCommand::hold(target);
        let moving = CartesianCommand { velocity_mps: Vector3::new(1.5, -2.0, 0.5), ..still };
        let jac: DMatrix<f64> = robot.arm.jacobian(&q).rows(0, 3).into_owned();
        let hand_velocity = &jac * DVector::from_column_slice(&qd);
        for damping in [Damping::Hand, Damping::Error] {
            let mut gains = robot.config.gains.clone();
            gains.damping = damping;
            let c = CartesianImpedance { gains, neutral_q: q.clone() };
            let (a, b) = (c.torque(&robot.arm, &q, &qd, &still, &g), c.torque(&robot.arm, &q, &qd, &moving, &g));
            let expected = match damping {
                Damping::Hand => DVector::zeros(q.len()),
                Damping::Error => {
                    jac.transpose()
                        * DVector::from_column_slice(moving.velocity_mps.as_slice())
                        * robot.config.gains.kd_x
                }
            };
            assert!((&b - &a - &expected).norm() < 1e-9 * (1.0 + expected.norm()), "{damping:?}: {}", &b - &a);
            // Either way the hand's own velocity is damped: at rest the torque differs.
            let rest = c.torque(&robot.arm, &q, &vec![0.0; q.len()], &still, &g);
            assert!((rest - &a).norm() > 1e-3 * hand_velocity.norm(), "{damping:?}");
        }
    }

    #[test]
    fn a_pushbot_rollout_changes_momentum_only_by_its_wall_impulse() {
        // On the frictionless floor only wall contacts change the PushBot's momentum: normal
        // to the wall by the normal impulse J (+ the body's bumps). This failed when the
        // desired acceleration was fed forward unscaled: the elbow spun at hundreds of rad/s
        // and rapier's multibody lost momentum in free flight (walking-0-30, phi -73.1, 1/k
        // 0.0157: 0.26 N s of momentum change for J = 0.56 N s).
        let lib = library();
        let robot = pushbot();
        let m = robot.total_mass_kg;
        let cases = [
            ("walking-0-30", -73.1, 0.0157),
            ("walking-0-90", -19.3, 0.0004),
            ("walking-45-90", -78.6, 0.0169),
            ("jogging-0-45", -49.3, 0.0078),
            ("jogging-45-90", 81.4, 0.0070),
            ("jogging-45-45", 32.3, 0.0092),
        ];
        for (condition, phi, inv_k) in cases {
            let skill = lib.get(&condition.parse().unwrap()).unwrap();
            let (o, trace) = rollout(&robot, skill, phi, inv_k).unwrap();
            let tc = o.first_contact_s.unwrap();
            let at_contact = trace.iter().rposition(|s| s.t_s < tc).unwrap();
            let dp = (trace.last().unwrap().velocity_mps - trace[at_contact].velocity_mps) * m;
            let j = o.impulse_n_s + o.other_impulse_n_s;
            eprintln!("{condition} phi {phi} 1/k {inv_k}: J {j:.3} N s, momentum change {dp:.3?}");
            // Within 10 %: rapier reports a hard impact's normal impulse up to 7 % short (the part
            // that pushes a penetration out is not in it; 1.3 % in a gentle contact).
            assert!((dp.y - j).abs() < 0.1 * j + 0.01, "{condition}: J {j} vs momentum change {}", dp.y);
            // Coulomb friction bounds the change along the wall.
            let mu = robot.config.scenario.wall_friction;
            assert!(dp.x.abs() <= mu * dp.y * 1.1 + 0.01, "{condition}: along the wall {} for {}", dp.x, dp.y);
            // So no push ends nearer its target than the friction cone allows.
            let bound = pushoff_sim::position_error_bound_m(&robot, skill).unwrap();
            let e_p = o.pos_error_m.unwrap();
            assert!(e_p >= bound - 0.01, "{condition}: e_p {e_p} below the wall's bound {bound}");
        }
    }

    /// The wall-only bound on e_p is the friction cone's (hand-checked in `costs`), zero where a
    /// 45-degree entry needs less friction than the knob has, positive where a 0-degree entry
    /// must lose more speed along the wall than friction allows, and none for a Ballbot, whose
    /// ball pushes on the floor.
    #[test]
    fn the_wall_only_bound_follows_the_friction_and_needs_a_hovercraft() {
        let lib = library();
        let mut robot = pushbot();
        let get = |c: &str| lib.get(&c.parse().unwrap()).unwrap();
        robot.config.scenario.wall_friction = 0.5;
        let slow = pushoff_sim::position_error_bound_m(&robot, get("jogging-0-45")).unwrap();
        assert!(pushoff_sim::position_error_bound_m(&robot, get("walking-45-60")).unwrap() < 1e-12);
        robot.config.scenario.wall_friction = 1.0;
        let grippy = pushoff_sim::position_error_bound_m(&robot, get("jogging-0-45")).unwrap();
        eprintln!("jogging-0-45: least e_p {slow:.3} m at friction 0.5, {grippy:.3} m at 1.0");
        assert!(slow > 0.5 && grippy < slow, "{slow} {grippy}");
        assert_eq!(pushoff_sim::position_error_bound_m(&ballbot(), get("jogging-0-45")), None);
    }

    #[test]
    fn copy_and_scale_pushes_off_in_every_condition_and_repeats_exactly() {
        let lib = library();
        let robot = pushbot();
        let inv_k = robot.config.skill.inv_k_max / 2.0;
        let mut stuck = Vec::new();
        for skill in &lib.skills {
            let (o, trace) = rollout(&robot, skill, 0.0, inv_k).unwrap();
            assert!(o.succeeded(), "{}: {o:?}", skill.condition);
            assert!(o.impulse_n_s > 0.05 && o.max_force_n > 1.0, "{}: {o:?}", skill.condition);
            // A slow 45 degree entry turned to a
            // 90 degree exit may only stop the approach at phi = 0 (the campaign turns phi).
            if trace.last().unwrap().velocity_mps.y <= 0.05 {
                stuck.push(skill.condition.name());
            }
            assert!(o.cost_total.is_finite() && o.cost_total < pushoff_proto::FAILED_ROLLOUT_COST);
            // The run ends 2 s after first contact.
            let tc = o.first_contact_s.unwrap();
            assert!((trace.last().unwrap().t_s - (tc + HORIZON_S)).abs() < 2e-3);
        }
        assert!(stuck.len() <= 2, "no push-off in {stuck:?}");
        let skill = &lib.skills[7];
        let (a, _) = rollout(&robot, skill, 12.5, 0.004).unwrap();
        let (b, _) = rollout(&robot, skill, 12.5, 0.004).unwrap();
        assert_eq!(serde_json::to_string(&a).unwrap(), serde_json::to_string(&b).unwrap());
    }

    #[test]
    fn bad_parameters_and_unsupported_robots_are_named() {
        let lib = library();
        let robot = pushbot();
        let err = rollout(&robot, &lib.skills[0], 0.0, 0.5).unwrap_err().to_string();
        assert!(err.contains("inv_k") && err.contains("pushbot"), "{err}");
        let err = rollout(&robot, &lib.skills[0], f64::NAN, 0.0).unwrap_err().to_string();
        assert!(err.contains("phi_deg"), "{err}");
        // An unknown locomotion model is refused when the robot loads, naming the file.
        let dir = tempfile::tempdir().unwrap();
        let toml = std::fs::read_to_string(robots_dir().join("pushbot.toml")).unwrap();
        std::fs::write(dir.path().join("pushbot.urdf"), robot.urdf_text.as_bytes()).unwrap();
        let t = dir.path().join("legged.toml");
        std::fs::write(&t, toml.replace("model = \"hovercraft\"", "model = \"legged\"")).unwrap();
        let err = Robot::load(&t).unwrap_err().to_string();
        assert!(err.contains("legged.toml") && err.contains("legged") && err.contains("hovercraft"), "{err}");
    }
}

mod ballbot_balance {
    use super::*;

    #[test]
    fn lqr_gains_are_about_the_published_ones() {
        // DESIGN.md: Q = diag(1, 100, 1, 100), R = 1 gives about [-1, -173, -2, -49].
        let model = PlanarBallbot {
            ball_mass_kg: 2.4,
            ball_inertia_kgm2: 0.4 * 2.4 * 0.1058 * 0.1058,
            ball_radius_m: 0.1058,
            body_mass_kg: 92.55,
            com_height_m: 0.69,
            body_inertia_kgm2: 12.0,
        };
        let k = model.lqr(0.001, [1.0, 100.0, 1.0, 100.0], 1.0).unwrap();
        eprintln!("K = {k:?}");
        assert!((-1.1..-0.9).contains(&k[0]) && (-260.0..-150.0).contains(&k[1]), "{k:?}");
        assert!((-2.5..-1.8).contains(&k[2]) && (-55.0..-43.0).contains(&k[3]), "{k:?}");
        // Closed loop stable: all eigenvalues of A - B K inside the unit circle (discrete).
        let (a, b) = model.linearised();
        let closed = a - b * k.transpose();
        let eig = closed.complex_eigenvalues();
        assert!(eig.iter().all(|e| e.re < 0.0), "{eig:?}");
    }
}

mod ballbot_world {
    use super::*;

    fn hold_command(robot: &Robot) -> CartesianCommand {
        let p = robot.arm.forward_kinematics(&robot.config.arm.neutral_q_rad).translation.vector;
        CartesianCommand::hold(p)
    }

    #[test]
    fn wall_impulse_equals_the_momentum_change_of_a_ballbot_on_a_frictionless_floor() {
        // As the PushBot's test: the Ballbot (ball root, spherical joint, 7-DoF arm under the
        // impedance controller, sprung knob) drifts sideways at 0.5 m/s into a wall at y = 0, its
        // right knob held out towards it; the knob hits, its slide's spring and the arm take the
        // impact and push off. Floor and wall are frictionless and the balancer is off (it would
        // need the floor's friction, whose impulse rapier 0.36 does not report in rolling
        // contact), so the wall's normal impulse is the only horizontal external one: it must
        // equal the robot's momentum change within 2 %, and gravity plus the floor's the
        // vertical one.
        let robot = ballbot();
        let mut bb = BallbotSim::new(&robot, 0.0, 1.0, 0.0, [0.0, -0.5]).unwrap();
        for (_, c) in bb.world.colliders.iter_mut() {
            c.set_friction(0.0);
            c.set_friction_combine_rule(rapier3d_f64::prelude::CoefficientCombineRule::Min);
        }
        let wall = add_wall(&mut bb.world, &nalgebra::Isometry3::identity(), 0.0);
        let knob = bb.sim.collider_of("r_knob").unwrap();
        let shoulder = robot.base_from_shoulder.translation.vector;
        let cmd = CartesianCommand::hold(shoulder + Vector3::new(0.1, -0.6, -0.3));
        let tick = |bb: &mut BallbotSim| {
            clear_efforts(&mut bb.world, &bb.sim);
            let body = *bb.world.bodies[bb.body].position();
            let g = from_pose(&body).rotation.inverse() * Vector3::new(0.0, 0.0, -GRAVITY_MPS2);
            drive_arm(&mut bb.world, &bb.sim, &bb.arm, &robot.arm, &bb.controller, &cmd, &g).unwrap();
            for s in &bb.springs {
                s.apply(&mut bb.world, &bb.sim);
            }
            bb.world.step();
        };
        // One step first: the start's link velocities settle into the multibody's.
        tick(&mut bb);
        let p0 = linear_momentum(&bb.world, &bb.sim);
        let steps: u32 = 800;
        let (mut on_knob, mut others, mut external) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        let mut peak = 0.0f64;
        for _ in 0..steps {
            tick(&mut bb);
            let c = wall_impulse_by_contact(&bb.world, wall, &[knob]);
            let (k, o) = (c.on_hand, c.others);
            peak = peak.max(k.norm() / DT_S);
            on_knob += k;
            others += o;
            external += external_normal_impulse(&bb.world, &bb.sim);
        }
        let dp = linear_momentum(&bb.world, &bb.sim) - p0;
        let gravity = -GRAVITY_MPS2 * robot.total_mass_kg * f64::from(steps) * DT_S;
        eprintln!(
            "knob on the wall {on_knob:.3?} N s (peak {peak:.0} N), other wall contacts {others:.3?}, \
             momentum change {dp:.3?} N s, lean {:.3} rad",
            bb.lean_rad()
        );
        assert!(on_knob.y > 20.0, "the knob must push on the wall: {on_knob:?}");
        assert!(others.norm() < 1e-9, "only the knob touches the wall: {others:?}");
        assert!(dp.y > 0.2 * 0.5 * robot.total_mass_kg, "the wall must stop a good part of its momentum: {dp:?}");
        let tolerance = 0.02 * dp.y;
        assert!((on_knob.y - dp.y).abs() < tolerance, "y: impulse {} vs momentum change {}", on_knob.y, dp.y);
        assert!(dp.x.abs() < tolerance, "x: no horizontal force along the wall, momentum change {}", dp.x);
        // Vertically, the floor's normal impulse (from the contacts) balances gravity's.
        let z = external.z + gravity;
        assert!((dp.z - z).abs() < tolerance, "z: impulses {z} vs momentum change {}", dp.z);
    }

    #[test]
    fn ballbot_balances_10_s_standing_and_recovers_from_a_push() {
        let robot = ballbot();
        let cmd = hold_command(&robot);
        let goal = BalanceGoal { position_m: Some([0.0, 0.0]), velocity_mps: [0.0, 0.0], yaw_rad: Some(0.0) };
        let mut bb = BallbotSim::new(&robot, 0.0, 0.0, 0.0, [0.0, 0.0]).unwrap();
        let start = bb.state().com_m;
        let mut drift = 0.0f64;
        for _ in 0..10_000 {
            bb.step(&goal, &cmd, &robot);
            let c = bb.state().com_m;
            drift = drift.max(((c.x - start.x).powi(2) + (c.y - start.y).powi(2)).sqrt());
        }
        eprintln!("standing 10 s: CoM drift {:.4} m", drift);
        assert!(drift < 0.05, "standing: CoM drift {drift} m");

        // Started at 0.3 m/s along x and 0.2 m/s along y: it stops, leans no more than 10
        // degrees beyond its rest lean, and is back within 5 cm of where it started after 10 s.
        let mut bb = BallbotSim::new(&robot, 0.0, 0.0, 0.0, [0.3, 0.2]).unwrap();
        let rest_lean = bb.lean_rad();
        let mut lean = 0.0f64;
        let mut farthest = 0.0f64;
        for _ in 0..10_000 {
            bb.step(&goal, &cmd, &robot);
            lean = lean.max(bb.lean_rad() - rest_lean);
            let b = bb.state().ball_m;
            farthest = farthest.max((b.x * b.x + b.y * b.y).sqrt());
        }
        let end = bb.state();
        let home = (end.ball_m.x.powi(2) + end.ball_m.y.powi(2)).sqrt();
        eprintln!(
            "push recovery: farthest {farthest:.3} m, extra lean {:.2} deg, home error {home:.4} m",
            lean.to_degrees()
        );
        assert!(farthest > 0.05, "the push must move it: {farthest}");
        assert!(lean < 10f64.to_radians(), "lean {} deg", lean.to_degrees());
        assert!(home < 0.05, "home error {home} m");
    }

    #[test]
    fn ballbot_tracks_1_mps_for_3_s_without_falling() {
        let robot = ballbot();
        let cmd = hold_command(&robot);
        let mut bb = BallbotSim::new(&robot, 0.0, 0.0, 0.0, [0.0, 0.0]).unwrap();
        let rest_lean = bb.lean_rad();
        // Velocity reference ramps to 1 m/s along x over 1 s, then holds for 3 s; the position
        // reference integrates it.
        let (mut x_ref, mut worst_lean, mut x_at_1s) = (0.0, 0.0f64, 0.0);
        for i in 0..4000 {
            let t = f64::from(i) * 0.001;
            let v = t.min(1.0);
            x_ref += v * 0.001;
            let goal = BalanceGoal { position_m: Some([x_ref, 0.0]), velocity_mps: [v, 0.0], yaw_rad: Some(0.0) };
            bb.step(&goal, &cmd, &robot);
            worst_lean = worst_lean.max((bb.lean_rad() - rest_lean).abs());
            if i == 1000 {
                x_at_1s = bb.state().ball_m.x;
            }
        }
        let s = bb.state();
        let mean_speed = (s.ball_m.x - x_at_1s) / 3.0;
        eprintln!(
            "tracking: mean speed over the 3 s at 1 m/s: {mean_speed:.3} m/s, end velocity {:.3?} m/s, worst extra lean {:.2} deg",
            s.ball_velocity_mps.as_slice(),
            worst_lean.to_degrees()
        );
        assert!(worst_lean < 15f64.to_radians(), "lean {} deg", worst_lean.to_degrees());
        // Measured 1.10 m/s: the position reference makes it catch up the distance lost while
        // accelerating.
        assert!((mean_speed - 1.0).abs() < 0.15, "mean speed {mean_speed}");
        assert!(s.ball_velocity_mps.y.abs() < 0.05);
    }
}

mod iiwabot_rollouts {
    use super::*;

    /// Mesh links stand in as capsules and balls sized by their inertia, bounded by their mass
    /// at a foam's density: a placeholder inertia (pybullet's Panda fingers: 0.1 kg m^2 on
    /// 0.1 kg) gives a finger-sized ball, not a 1.4 m one; a plausible link keeps its size.
    #[test]
    fn mesh_stand_ins_follow_the_inertia_within_the_links_mass() {
        let urdf = urdf_rs::read_from_string(
            r#"<robot name="r">
              <link name="hand"><inertial><mass value="1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
              <joint name="f" type="fixed"><parent link="hand"/><child link="finger"/><origin xyz="0 0 0.1"/></joint>
              <link name="finger"><inertial><origin xyz="0 0.01 0.02"/><mass value="0.1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
                <collision><geometry><mesh filename="package://finger.obj"/></geometry></collision></link>
              <link name="pad"><inertial><mass value="0.1"/><inertia ixx="2e-5" ixy="0" ixz="0" iyy="2e-5" iyz="0" izz="2e-5"/></inertial></link>
            </robot>"#,
        )
        .unwrap();
        let link = |n: &str| urdf.links.iter().find(|l| l.name == n).unwrap();
        let (finger, at) = pushoff_sim::mesh_stand_in(&urdf, link("finger")).unwrap();
        let r = finger.as_ball().unwrap().radius;
        // A 0.1 kg ball at 100 kg/m^3: (3 x 0.1 / (4 pi 100))^(1/3) = 0.0620 m (by the inertia: 1.41 m).
        assert!((r - 0.0620).abs() < 1e-4, "finger stand-in radius {r}");
        assert!((at.translation.vector - Vector3::new(0.0, 0.01, 0.02)).norm() < 1e-12);
        // Plausible inertia: the cylinder radius sqrt(2 I / m) = 0.02 m, under the density bound.
        let (pad, _) = pushoff_sim::mesh_stand_in(&urdf, link("pad")).unwrap();
        assert!((pad.as_ball().unwrap().radius - 0.02).abs() < 1e-9);
        // The hand's capsule to its child joint: sqrt(2 x 0.001 / 1) = 0.0447 m, within a
        // quarter of the 0.1 m segment (0.025).
        let (hand, _) = pushoff_sim::mesh_stand_in(&urdf, link("hand")).unwrap();
        assert!((hand.as_capsule().unwrap().radius - 0.025).abs() < 1e-12);
    }

    /// The iiwabot's arm alone: its URDF without the base and the knob pushoff added.
    pub(super) fn iiwa_arm() -> String {
        let s = std::fs::read_to_string(robots_dir().join("iiwabot.urdf")).unwrap();
        let cut = |s: &str, from: &str, to_after: &str| {
            let a = s.find(from).unwrap();
            let b = a + s[a..].find(to_after).unwrap() + to_after.len();
            format!("{}{}", &s[..a], &s[b..])
        };
        let s = cut(&s, "  <link name=\"world\"/>", "<child link=\"lbr_iiwa_link_0\"/>\n");
        let s = cut(&s, "    <origin xyz=\"0.3 -0.3 0\"", "</joint>\n");
        cut(&s, "  <joint name=\"knob_mount\"", "</robot>").replace("</robot>", "") + "</robot>\n"
    }

    /// `mount` of the iiwabot's arm with the iiwabot's base and knob builds the iiwabot: the
    /// same rollouts to the last bit as the shipped file, once the shipped file's names are the
    /// mount's (its root `floor`, the mount `arm_mount`) and its rounded inertias (3.4667,
    /// 0.0002) are the box's and the ball's exact ones; the arm's text (its licence) is kept.
    #[test]
    fn mount_rebuilds_the_iiwabot_from_its_arm() {
        let arm = iiwa_arm();
        assert!(
            !arm.contains("<joint name=\"base_x\"")
                && !arm.contains("<link name=\"knob\"")
                && arm.contains("<joint name=\"lbr_iiwa_joint_7\""),
            "{arm}"
        );
        let mounted = mount(&arm, &MountOptions::iiwabot_like("iiwabot")).unwrap();
        assert!(mounted.urdf.contains("Copyright (c) 2015, Robert Krug & Todor Stoyanov"));
        assert_eq!(mounted.hand_link, "lbr_iiwa_link_7");
        assert_eq!(mounted.arm_joints.len(), 7);
        assert!((mounted.mass_kg - 97.8).abs() < 0.01, "{}", mounted.mass_kg);
        let shipped = std::fs::read_to_string(robots_dir().join("iiwabot.urdf")).unwrap();
        let (m, [sx, sy, sz]) = (80.0_f64, [0.8_f64, 0.6, 0.4]);
        let knob_i = 0.4 * 0.3 * 0.04 * 0.04;
        let reference = shipped
            .replace("<link name=\"world\"/>", "<link name=\"floor\"/>")
            .replace("<parent link=\"world\"/>", "<parent link=\"floor\"/>")
            .replace("iiwa_mount", "arm_mount")
            .replace("ixx=\"3.4667\"", &format!("ixx=\"{}\"", m / 12.0 * (sy * sy + sz * sz)))
            .replace("iyy=\"5.3333\"", &format!("iyy=\"{}\"", m / 12.0 * (sx * sx + sz * sz)))
            .replace("izz=\"6.6667\"", &format!("izz=\"{}\"", m / 12.0 * (sx * sx + sy * sy)))
            .replace(
                "ixx=\"0.0002\" ixy=\"0\" ixz=\"0\" iyy=\"0.0002\" iyz=\"0\" izz=\"0.0002\"",
                &format!("ixx=\"{knob_i}\" ixy=\"0\" ixz=\"0\" iyy=\"{knob_i}\" iyz=\"0\" izz=\"{knob_i}\""),
            );
        let toml = std::fs::read_to_string(robots_dir().join("iiwabot.toml"))
            .unwrap()
            .replace("root_link = \"world\"", "root_link = \"floor\"");
        let path = robots_dir().join("iiwabot.toml");
        let built = Robot::from_texts(&path, &toml, &mounted.urdf).unwrap();
        let by_hand = Robot::from_texts(&path, &toml, &reference).unwrap();
        let lib = shipped::library().unwrap();
        for name in ["walking-0-45", "jogging-45-90"] {
            let skill = lib.skills.iter().find(|s| s.condition.name() == name).unwrap();
            let (a, _) = rollout(&built, skill, 10.0, 0.001).unwrap();
            let (b, _) = rollout(&by_hand, skill, 10.0, 0.001).unwrap();
            assert!(a.contact && a.impulse_n_s > 10.0, "{name}: {a:?}");
            assert_eq!(a, b, "{name}");
        }
    }

    /// What `mount` refuses, by name: an arm that uses the base's names, a hand it does not
    /// have, a chain of one moving joint, two roots, a base of no mass.
    #[test]
    fn mount_refuses_what_makes_no_robot() {
        let arm = iiwa_arm();
        let mut options = MountOptions::iiwabot_like("mine");
        let err = |arm: &str, o: &MountOptions| mount(arm, o).unwrap_err().to_string();
        assert_eq!(
            err(&arm.replace("lbr_iiwa_link_3", "body"), &options),
            "the arm's URDF already names link \"body\" (the base and knob `mount` adds use these names: rename them in the arm's URDF)"
        );
        options.hand_link = Some("flange".into());
        assert_eq!(err(&arm, &options), "--hand \"flange\" is not a link of the arm's URDF");
        options.hand_link = Some("lbr_iiwa_link_1".into());
        assert_eq!(
            err(&arm, &options),
            "the chain from lbr_iiwa_link_0 to lbr_iiwa_link_1 has 1 moving joints: a pushing arm needs at least 2"
        );
        options.hand_link = None;
        let two_roots = arm.replace("</robot>", "<link name=\"spare\"/></robot>");
        assert_eq!(
            err(&two_roots, &options),
            "the arm's URDF has 2 root links (lbr_iiwa_link_0, spare): an arm has one, the link it is mounted by"
        );
        let joint = |n: &str, p: &str, c: &str| {
            format!(
                "<joint name=\"{n}\" type=\"revolute\"><parent link=\"{p}\"/><child link=\"{c}\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>"
            )
        };
        let looped = arm.replace(
            "</robot>",
            &format!("<link name=\"p\"/><link name=\"q\"/>{}{}</robot>", joint("pq", "p", "q"), joint("qp", "q", "p")),
        );
        assert_eq!(
            err(&looped, &options),
            "the arm's URDF: joint \"pq\" closes a loop: link \"q\" is its own ancestor (a URDF is a tree)"
        );
        let dangling = arm.replace("</robot>", &format!("<link name=\"p\"/>{}</robot>", joint("gp", "ghost", "p")));
        assert_eq!(
            err(&dangling, &options),
            "the arm's URDF: joint \"gp\" names link \"ghost\", which is not in the URDF"
        );
        options.base_mass_kg = 0.0;
        assert_eq!(err(&arm, &options), "--base-mass = 0 must be finite and positive");
        options.base_mass_kg = 80.0;
        options.name = "My Bot".into();
        assert!(err(&arm, &options).contains("a robot name is 1-64 characters of a-z 0-9 _ -"));
        assert!(
            err("<robot name=\"r\"><link", &MountOptions::iiwabot_like("r"))
                .starts_with("the arm's URDF: broken URDF: ")
        );
        // A description for display: no link has mass.
        let mut parts = arm.split("<mass value=\"");
        let massless = parts.next().unwrap().to_owned()
            + &parts.map(|p| format!("<mass value=\"0{}", &p[p.find('"').unwrap()..])).collect::<String>();
        assert!(!massless.contains("<mass value=\"1") && massless.contains("<mass value=\"0\""));
        let links = arm.matches("<link name=").count();
        assert_eq!(
            err(&massless, &MountOptions::iiwabot_like("mine")),
            format!(
                "the arm's URDF: none of its {links} links has mass (no <inertial> with a <mass> above 0: a description for planning or display, not for dynamics); the simulator needs each moving link's mass and inertia: add an <inertial> to each (the vendor's dynamic parameters, or a CAD tool's estimate)"
            )
        );
        // Said once: the message is no error chain's source too (anyhow's `{:#}` would repeat it).
        let e = mount(&looped, &options).unwrap_err();
        assert!(std::error::Error::source(&e).is_none(), "{e}");
        let xacro =
            arm.replace("</robot>", "  <xacro:include filename=\"$(find my_gripper)/gripper.xacro\"/>\n</robot>");
        let line = xacro.lines().position(|l| l.contains("<xacro:include")).unwrap() + 1;
        assert_eq!(
            err(&xacro, &MountOptions::iiwabot_like("mine")),
            format!(
                "the arm's URDF: line {line} has \"<xacro:include\": this is a xacro file, not a URDF: expand it first and give the .urdf (`xacro FILE.xacro > FILE.urdf` with ROS's xacro; without ROS, `pip install xacro` expands it once each `$(find PKG)` in it and its includes is replaced by that package's folder)"
            )
        );
    }

    /// An arm as vendors ship them: a gripper whose two fingers slide off the hand (on a flange
    /// fixed to the last link), and a link whose inertia no rigid body has (the xArm 6's link3 in
    /// pybullet_data is 13 % short of the triangle inequality). `mount` puts the knob on the
    /// gripper's hand, not on a finger, locks the fingers in `[hold]`, and drafts `balance_inertia
    /// = true`; the robot loads, the link's inertia is the mean of its principal moments about
    /// every axis, and without that line the loader refuses it by name.
    #[test]
    fn mount_takes_a_grippers_hand_locks_its_fingers_and_balances_what_no_body_has() {
        let finger = |name: &str, y: f64| {
            format!(
                r#"  <joint name="{name}_slide" type="prismatic"><parent link="gripper"/><child link="{name}"/><origin xyz="0 {y} 0.06" rpy="0 0 0"/><axis xyz="0 1 0"/><limit lower="-0.04" upper="0.04" effort="20" velocity="0.2"/></joint>
  <link name="{name}"><inertial><mass value="0.1"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial><collision><geometry><box size="0.01 0.01 0.05"/></geometry></collision></link>
"#
            )
        };
        let gripper = format!(
            r#"  <joint name="flange_mount" type="fixed"><parent link="lbr_iiwa_link_7"/><child link="flange"/><origin xyz="0 0 0.045" rpy="0 0 0"/></joint>
  <link name="flange"/>
  <joint name="gripper_mount" type="fixed"><parent link="flange"/><child link="gripper"/><origin xyz="0 0 0.01" rpy="0 0 0"/></joint>
  <link name="gripper"><inertial><mass value="0.6"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
{}{}</robot>
"#,
            finger("finger_l", 0.02),
            finger("finger_r", -0.02)
        );
        let bad = r#"ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.05""#;
        let arm = iiwa_arm()
            .replace("</robot>\n", &gripper)
            .replace(r#"ixx="0.03" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.029""#, bad);
        assert!(arm.contains(bad) && arm.contains("finger_r_slide"));
        let mut options = MountOptions::iiwabot_like("gripbot");
        options.knob_xyz = [0.0, 0.0, 0.12];
        let mounted = mount(&arm, &options).unwrap();
        assert_eq!(mounted.hand_link, "gripper");
        assert_eq!(mounted.arm_joints, (1..=7).map(|i| format!("lbr_iiwa_joint_{i}")).collect::<Vec<_>>());
        assert_eq!(mounted.locked_joints, ["finger_l_slide", "finger_r_slide"]);
        assert_eq!(mounted.balanced_links, ["lbr_iiwa_link_4"]);
        assert!(mounted.toml.contains("\nbalance_inertia = true\n"), "{}", mounted.toml);
        assert!(
            mounted.toml.contains(
                "[hold]\njoints = [\"finger_l_slide\", \"finger_r_slide\"]\nq = [0.0, 0.0]\nkp = 0.0\nkd = 0.0\nmode = \"locked\"\n"
            ),
            "{}",
            mounted.toml
        );
        let dir = tempfile::tempdir().unwrap();
        let toml_path = dir.path().join("gripbot.toml");
        let robot = Robot::from_texts(&toml_path, &mounted.toml, &mounted.urdf).unwrap();
        assert_eq!(robot.arm.joints.len(), 7);
        // The knob's link is fixed to the gripper's hand, 0.12 m along its z.
        let knob = robot.urdf.joints.iter().find(|j| j.name == "knob_mount").unwrap();
        assert_eq!((knob.parent.link.as_str(), knob.origin.xyz.0), ("gripper", [0.0, 0.0, 0.12]));
        let link4 = robot.urdf.links.iter().find(|l| l.name == "lbr_iiwa_link_4").unwrap();
        let i = &link4.inertial.inertia;
        let mean = (0.01 + 0.01 + 0.05) / 3.0;
        for (v, want) in [(i.ixx, mean), (i.iyy, mean), (i.izz, mean), (i.ixy, 0.0), (i.ixz, 0.0), (i.iyz, 0.0)] {
            assert!((v - want).abs() < 1e-15, "{i:?}");
        }
        // The rest of the arm as the URDF gives it.
        let link3 = robot.urdf.links.iter().find(|l| l.name == "lbr_iiwa_link_3").unwrap();
        assert_eq!(link3.inertial.inertia.ixx.to_bits(), 0.08_f64.to_bits());
        assert_eq!(robot.balanced_links, ["lbr_iiwa_link_4"]);
        let described = describe(&robot).unwrap().to_string();
        assert!(described.contains("\nbalance_inertia: lbr_iiwa_link_4 (the URDF's principal moments"), "{described}");
        let held = robot.locked_joints();
        assert_eq!(held.keys().collect::<Vec<_>>(), ["finger_l_slide", "finger_r_slide"]);
        let refused = Robot::from_texts(&toml_path, &mounted.toml.replace("balance_inertia = true", ""), &mounted.urdf)
            .unwrap_err()
            .to_string();
        assert!(
            refused.ends_with(
                "gripbot.urdf: link \"lbr_iiwa_link_4\": its inertia's principal moments 0.01, 0.01, 0.05 kg m^2 are no rigid body's: the two smaller sum to 0.02, less than the largest (a + b >= c for every solid); correct its <inertia>, or set `balance_inertia = true` in the robot TOML to replace such a link's moments by their mean (MuJoCo's `balanceinertia`)"
            ),
            "{refused}"
        );
        // It runs: a rollout with the fingers locked neither blows up nor falls.
        let lib = shipped::library().unwrap();
        let skill = lib.get(&"walking-0-45".parse().unwrap()).unwrap();
        let (o, _) = rollout(&robot, skill, 0.0, 0.001).unwrap();
        assert!(!o.blew_up && !o.fell, "{o:?}");
    }

    /// A xacro file where a URDF is read is refused with the line and what to do, by the robot
    /// loader as by `mount`; an expanded URDF that keeps `xmlns:xacro` on its `<robot>` tag (as
    /// pybullet_data's Panda and iiwa do) and xacro's text in its comments is a URDF.
    #[test]
    fn a_xacro_file_is_refused_and_an_expanded_one_is_read() {
        let toml_path = robots_dir().join("iiwabot.toml");
        let toml = std::fs::read_to_string(&toml_path).unwrap();
        let urdf = std::fs::read_to_string(robots_dir().join("iiwabot.urdf")).unwrap();
        let tagged = urdf.replacen("<robot ", "<robot xmlns:xacro=\"http://www.ros.org/wiki/xacro\" ", 1).replacen(
            "<link name=\"lbr_iiwa_link_2\">",
            "<!-- xacro keeps comments: ${prefix}link_2 and\n     $(find lbr_description) stay --><link name=\"lbr_iiwa_link_2\">",
            1,
        );
        assert_ne!(tagged, urdf);
        assert_eq!(Robot::from_texts(&toml_path, &toml, &tagged).unwrap().arm.joints.len(), 7);
        let xacro = tagged.replacen("<link name=\"lbr_iiwa_link_2\">", "<link name=\"${prefix}link_2\">", 1);
        let line = xacro.lines().position(|l| l.contains("name=\"${prefix}")).unwrap() + 1;
        let err = Robot::from_texts(&toml_path, &toml, &xacro).unwrap_err().to_string();
        assert!(
            err.ends_with(&format!(
                "iiwabot.urdf: line {line} has \"${{prefix}}link_2\": this is a xacro file, not a URDF: expand it first and give the .urdf (`xacro FILE.xacro > FILE.urdf` with ROS's xacro; without ROS, `pip install xacro` expands it once each `$(find PKG)` in it and its includes is replaced by that package's folder)"
            )),
            "{err}"
        );
    }

    /// The third robot, from a public URDF (mesh-only links, a massless base link, joint limits,
    /// fixed mounts): copy-and-scale makes contact in every condition, and it never falls.
    #[test]
    fn iiwabot_makes_contact_in_all_18_conditions_at_copy_and_scale() {
        let robot = shipped::robot("iiwabot").unwrap();
        assert!((robot.total_mass_kg - 97.8).abs() < 0.1, "{}", robot.total_mass_kg);
        assert_eq!(robot.arm.joints.len(), 7);
        let lib = shipped::library().unwrap();
        let summary = robot.summary();
        for skill in &lib.skills {
            let theta = pushoff_skill::retarget::copy_and_scale(&summary, skill);
            let (o, _) = rollout(&robot, skill, theta.phi_deg, theta.inv_k).unwrap();
            assert!(o.contact && !o.fell && !o.blew_up, "{}: {o:?}", skill.condition);
            assert!(o.impulse_n_s > 10.0, "{}: J {}", skill.condition, o.impulse_n_s);
        }
    }
}

mod ballbot_rollouts {
    use super::*;

    /// The Ballbot's knob sits on a sprung slide: its 45 degree jogging entry meets the wall at
    /// about 1 m/s, and the sprung hand keeps F+ near the paper's range (measured 893 N; with a
    /// rigid knob 3305 N); a compliance joint the URDF lacks is refused by name.
    #[test]
    fn the_sprung_knob_takes_the_impact() {
        let lib = shipped::library().unwrap();
        let robot = ballbot();
        let skill = lib.get(&"jogging-45-90".parse().unwrap()).unwrap();
        let (o, _) = rollout(&robot, skill, 45.0, 0.001).unwrap();
        assert!(o.succeeded(), "{o:?}");
        assert!(o.max_force_n < 1200.0, "F+ {}", o.max_force_n);
        let dir = tempfile::tempdir().unwrap();
        let toml = std::fs::read_to_string(robots_dir().join("ballbot.toml"))
            .unwrap()
            .replace("\"r_knob_slide\"", "\"r_knob_spring\"");
        std::fs::write(dir.path().join("b.toml"), toml).unwrap();
        std::fs::copy(robots_dir().join("ballbot.urdf"), dir.path().join("ballbot.urdf")).unwrap();
        let err = Robot::load(&dir.path().join("b.toml")).unwrap_err().to_string();
        assert!(err.contains("arm.compliance.joint") && err.contains("r_knob_spring"), "{err}");
    }

    #[test]
    fn ballbot_survives_jogging_45_90_at_the_parameter_bounds() {
        let lib = shipped::library().unwrap();
        let robot = ballbot();
        let skill = lib.get(&"jogging-45-90".parse().unwrap()).unwrap();
        let k_max = robot.config.skill.inv_k_max;
        for (phi, inv_k) in [(-90.0, 0.0), (-90.0, k_max), (90.0, 0.0), (90.0, k_max), (0.0, k_max / 2.0)] {
            let (o, trace) = rollout(&robot, skill, phi, inv_k).unwrap();
            assert!(!o.fell && !o.blew_up, "phi {phi}, 1/k {inv_k}: {o:?}");
            // phi turns the push, not the freemotion pose: every theta meets the wall.
            assert!(o.contact, "phi {phi}, 1/k {inv_k}: no contact");
            // The hand arrives during the approach, not from a start inside the wall.
            let tc = o.first_contact_s.unwrap();
            assert!(tc > 0.2, "phi {phi}, 1/k {inv_k}: first contact at {tc} s");
            let last = trace.last().unwrap();
            assert!(last.com_m.z > 0.7, "phi {phi}, 1/k {inv_k}: CoM at {:?}", last.com_m);
        }
    }
}

mod two_arms {
    use super::*;

    /// The shipped Ballbot with its `[hold]` mode replaced by `mode`, loaded from a temporary
    /// folder (plus `extra` edits of the TOML).
    fn ballbot_with(mode: &str, extra: impl Fn(String) -> String) -> Result<Robot, RobotError> {
        let dir = tempfile::tempdir().unwrap();
        let toml = std::fs::read_to_string(robots_dir().join("ballbot.toml"))
            .unwrap()
            .replace("mode = \"locked\"", &format!("mode = \"{mode}\""));
        std::fs::write(dir.path().join("b.toml"), extra(toml)).unwrap();
        std::fs::copy(robots_dir().join("ballbot.urdf"), dir.path().join("ballbot.urdf")).unwrap();
        Robot::load(&dir.path().join("b.toml"))
    }

    #[test]
    fn engagement_rises_over_the_push_blend_and_falls_over_the_recovery() {
        let lib = shipped::library().unwrap();
        let robot = ballbot();
        let skill = lib.get(&"jogging-45-60".parse().unwrap()).unwrap();
        let mut reflex = Reflex::new(RetargetedSkill::new(&robot.summary(), skill, 0.0, 0.001));
        assert_eq!(reflex.engagement(0.1), (0.0, 0.0, 0.0), "freemotion");
        reflex.update(1.0, true);
        let d = reflex.skill.duration_s;
        // Derivatives by central differences, inside the blend and inside the recovery.
        let fd = |r: &Reflex, t: f64| {
            let h = 1e-5;
            let (a, b) = (r.engagement(t - h), r.engagement(t + h));
            ((b.0 - a.0) / (2.0 * h), (b.1 - a.1) / (2.0 * h))
        };
        let t = 1.0 + 0.1 * d;
        let (w, dw, ddw) = reflex.engagement(t);
        assert!(w > 0.1 && w < 0.9, "half way through the blend: {w}");
        let (dw_fd, ddw_fd) = fd(&reflex, t);
        assert!((dw - dw_fd).abs() < 1e-4 * dw.abs().max(1.0), "{dw} vs {dw_fd}");
        assert!((ddw - ddw_fd).abs() < 1e-3 * ddw.abs().max(1.0), "{ddw} vs {ddw_fd}");
        assert_eq!(reflex.engagement(1.0 + 0.5 * d), (1.0, 0.0, 0.0), "after the blend, fully engaged");
        reflex.update(1.0 + d, false);
        assert!(matches!(reflex.mode, ReflexMode::Recovery { .. }));
        let t = 1.0 + d + 0.3 * reflex.recovery_s;
        let (w, dw, _) = reflex.engagement(t);
        assert!(w > 0.1 && w < 0.9 && dw < 0.0, "recovering: {w}, {dw}");
        assert!((dw - fd(&reflex, t).0).abs() < 1e-4 * dw.abs().max(1.0));
        assert!(reflex.engagement(1.0 + d + reflex.recovery_s).0.abs() < 1e-12, "back at rest");
    }

    #[test]
    fn the_second_arm_follows_from_rest_onto_the_offset_target_within_its_workspace() {
        let robot =
            ballbot_with("reflex", |t| t.replace("hand_offset_m = [0.0, 0.0, 0.0]", "hand_offset_m = [0.0, 0.1, 0.0]"))
                .unwrap();
        let arm = robot.second_arm.as_ref().unwrap();
        assert_eq!(arm.hand_offset_m, Vector3::new(0.0, 0.1, 0.0));
        let hold = robot.config.hold.as_ref().unwrap();
        assert_eq!(arm.rest_hand_m, arm.chain.forward_kinematics(&hold.q).translation.vector);
        let command = CartesianCommand {
            position_m: Vector3::new(0.4, 0.0, 1.0),
            velocity_mps: Vector3::new(0.2, 0.0, 0.0),
            acceleration_mps2: Vector3::new(0.0, 1.0, 0.0),
            force_n: Vector3::new(0.0, 10.0, 0.0),
        };
        assert_eq!(arm.follow(&command, (0.0, 0.0, 0.0)), CartesianCommand::hold(arm.rest_hand_m));
        let full = arm.follow(&command, (1.0, 0.0, 0.0));
        assert!((full.position_m - (command.position_m + arm.hand_offset_m)).norm() < 1e-12, "reachable: as offset");
        assert_eq!(full.velocity_mps, command.velocity_mps);
        assert_eq!(full.force_n, command.force_n);
        // Out of reach: on the workspace sphere of its own shoulder.
        let far = CartesianCommand::hold(Vector3::new(0.0, -2.0, 1.3));
        let p = arm.follow(&far, (1.0, 0.0, 0.0)).position_m;
        assert!(((p - arm.shoulder_m).norm() - arm.workspace_m).abs() < 1e-12);
        // Half way, moving: position, velocity and acceleration of the blend.
        let (w, dw, ddw) = (0.5, 2.0, 3.0);
        let half = arm.follow(&command, (w, dw, ddw));
        let d = command.position_m + arm.hand_offset_m - arm.rest_hand_m;
        assert!((half.position_m - (arm.rest_hand_m + d * w)).norm() < 1e-12);
        assert!((half.velocity_mps - (command.velocity_mps * w + d * dw)).norm() < 1e-12);
        let a = command.acceleration_mps2 * w + command.velocity_mps * (2.0 * dw) + d * ddw;
        assert!((half.acceleration_mps2 - a).norm() < 1e-12);
    }

    #[test]
    fn the_second_arm_meets_the_wall_and_takes_part_of_the_impact() {
        let lib = shipped::library().unwrap();
        let skill = lib.get(&"jogging-45-60".parse().unwrap()).unwrap();
        let locked = ballbot();
        let two = ballbot_with("reflex", |t| t).unwrap();
        let (one_arm, locked_trace) = rollout(&locked, skill, 88.0, 0.001).unwrap();
        let (o, trace) = rollout(&two, skill, 88.0, 0.001).unwrap();
        assert!(o.succeeded() && !o.fell, "{o:?}");
        let tc = o.first_contact_s.unwrap();
        // Freemotion: the left arm holds its rest pose, so the approach is the locked arm's.
        assert!((tc - one_arm.first_contact_s.unwrap()).abs() < 0.005, "first contact {tc} vs {one_arm:?}");
        let second_j: f64 = trace.iter().map(|s| s.second_hand_force_n * DT_S).sum();
        let second_peak = trace.iter().map(|s| s.second_hand_force_n).fold(0.0, f64::max);
        // A real share of the push, through the sprung knob (its spring, not a strut).
        assert!(second_j > 0.1 * o.impulse_n_s, "the second hand pushes: {second_j} of {} N s", o.impulse_n_s);
        assert!(second_peak > 100.0 && second_peak < 2000.0, "second hand's peak {second_peak} N");
        assert!(second_j < o.impulse_n_s, "the second hand's impulse is part of J");
        let first_second = trace.iter().find(|s| s.second_hand_force_n > 0.0).map(|s| s.t_s).unwrap();
        assert!(first_second > tc && first_second < tc + 0.5, "it meets the wall during the push: {first_second}");
        // The locked arm never pushes.
        assert!(locked_trace.iter().all(|s| s.second_hand_force_n == 0.0));
    }

    #[test]
    fn second_arm_settings_that_do_not_fit_are_named() {
        let err = ballbot_with("reflex", |t| t.replace("end_link = \"l_knob\"\n", "")).unwrap_err().to_string();
        assert!(err.contains("hold.end_link") && err.contains("reflex"), "{err}");
        let err = ballbot_with("reflex", |t| t.replace("end_link = \"l_knob\"", "end_link = \"l_wr2\""))
            .unwrap_err()
            .to_string();
        assert!(err.contains("hold.end_link") && err.contains("l_wr2") && err.contains("collision"), "{err}");
        let err = ballbot_with("reflex", |t| t.replace("end_link = \"l_knob\"", "end_link = \"l_nob\""))
            .unwrap_err()
            .to_string();
        assert!(err.contains("hold.end_link") && err.contains("l_nob"), "{err}");
        let err =
            ballbot_with("reflex", |t| t.replace("\"l_sh_pitch\", \"l_sh_roll\"", "\"l_sh_roll\", \"l_sh_pitch\""))
                .unwrap_err()
                .to_string();
        assert!(err.contains("hold.joints") && err.contains("in order"), "{err}");
        let err = ballbot_with("reflex", |t| t.replace("end_link = \"l_knob\"", "end_link = \"l_knob\"\nrigid = true"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("hold.rigid") && err.contains("Reflex"), "{err}");
        let err = ballbot_with("flailing", |t| t).unwrap_err().to_string();
        assert!(err.contains("flailing") && err.contains("mode"), "{err}");
        let err =
            ballbot_with("reflex", |t| t.replace("hand_offset_m = [0.0, 0.0, 0.0]", "hand_offset_m = [0.0, nan, 0.0]"))
                .unwrap_err()
                .to_string();
        assert!(err.contains("hold.hand_offset_m"), "{err}");
        // The older spelling still locks.
        let old = ballbot_with("locked", |t| t.replace("mode = \"locked\"", "rigid = true")).unwrap();
        assert_eq!(old.locked_joints().len(), 8);
        assert!(old.second_arm.is_none());
    }
}

mod rollout_logs {
    use super::*;
    use pushoff_proto::RolloutOutcome;

    #[test]
    fn rollout_mcap_holds_scene_frames_state_and_outcome() {
        let lib = shipped::library().unwrap();
        let robot = shipped::robot("pushbot").unwrap();
        let (outcome, trace) = rollout(&robot, &lib.skills[5], 10.0, 0.005).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.mcap");
        write_rollout_mcap(&path, &robot, &outcome, &trace).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let mut counts = std::collections::BTreeMap::<String, usize>::new();
        let mut logged: Option<RolloutOutcome> = None;
        let mut schemas = std::collections::BTreeMap::<String, String>::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            *counts.entry(m.channel.topic.clone()).or_default() += 1;
            let schema = m.channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
            schemas.insert(m.channel.topic.clone(), schema);
            if m.channel.topic == "/rollout/outcome" {
                assert_eq!(m.channel.message_encoding, "json");
                logged = Some(serde_json::from_slice(&m.data).unwrap());
            }
        }
        // Stable protocol names for our own channels, not Rust paths.
        assert_eq!(schemas["/rollout/state"], "pushoff.RolloutState");
        assert_eq!(schemas["/rollout/outcome"], "pushoff.RolloutOutcome");
        assert_eq!(schemas["/scene"], "foxglove.SceneUpdate");
        let steps = trace.len();
        assert!(counts["/scene"] >= steps / 17, "{counts:?}");
        assert_eq!(counts["/scene"], counts["/tf"]);
        assert!(counts["/rollout/state"] >= steps / 5, "{counts:?}");
        assert_eq!(counts["/rollout/outcome"], 1);
        let logged = logged.unwrap();
        assert_eq!(logged.cost_total.to_bits(), outcome.cost_total.to_bits());
        assert_eq!(logged.impulse_n_s.to_bits(), outcome.impulse_n_s.to_bits());
    }
}

mod hostile_robots {
    use super::*;
    use std::time::{Duration, Instant};

    /// A robot TOML of the older spelling (`damping_ns_per_m`, before newton-seconds were spelled
    /// `_n_s`) loads as the current one.
    #[test]
    fn the_older_spelling_of_a_compliance_damping_still_loads() {
        let toml = std::fs::read_to_string(robots_dir().join("ballbot.toml")).unwrap();
        assert!(toml.contains("damping_n_s_per_m"), "the shipped Ballbot spells its knob's damping so");
        let urdf = std::fs::read_to_string(robots_dir().join("ballbot.urdf")).unwrap();
        let path = robots_dir().join("ballbot.toml");
        let now = Robot::from_texts(&path, &toml, &urdf).unwrap();
        let older = Robot::from_texts(&path, &toml.replace("damping_n_s_per_m", "damping_ns_per_m"), &urdf).unwrap();
        assert_eq!(older.config, now.config);
    }

    /// Loads the PushBot with `urdf_edit` applied to its URDF and `toml_edit` to its TOML; the
    /// error text (never a hang: the whole load is bounded by the test's 10 s check).
    fn load_edited(urdf_edit: impl Fn(&str) -> String, toml_edit: impl Fn(&str) -> String) -> String {
        let dir = tempfile::tempdir().unwrap();
        let urdf = std::fs::read_to_string(robots_dir().join("pushbot.urdf")).unwrap();
        let toml = std::fs::read_to_string(robots_dir().join("pushbot.toml")).unwrap();
        std::fs::write(dir.path().join("pushbot.urdf"), urdf_edit(&urdf)).unwrap();
        let t = dir.path().join("bad.toml");
        std::fs::write(&t, toml_edit(&toml)).unwrap();
        let start = Instant::now();
        let err = Robot::load(&t).map(|_| ()).unwrap_err().to_string();
        assert!(start.elapsed() < Duration::from_secs(10), "loading took {:?}", start.elapsed());
        err
    }

    fn same(s: &str) -> String {
        s.to_owned()
    }

    #[test]
    fn joint_loops_and_impossible_urdfs_are_refused_naming_the_joint_or_link() {
        // A joint whose child is an ancestor: r_elbow's child becomes the body (a loop
        // body -> r_upper_arm -> body), which used to hang every simulation command.
        let e = load_edited(
            |u| {
                u.replacen(
                    "<parent link=\"r_upper_arm\"/>\n    <child link=\"r_forearm\"/>",
                    "<parent link=\"r_upper_arm\"/>\n    <child link=\"body\"/>",
                    1,
                )
            },
            same,
        );
        assert!(
            e.contains("pushbot.urdf") && e.contains("body") && (e.contains("two joints") || e.contains("loop")),
            "{e}"
        );
        // A link its own parent.
        let e = load_edited(|u| u.replacen("<child link=\"r_forearm\"/>", "<child link=\"r_upper_arm\"/>", 1), same);
        assert!(e.contains("joint \"r_elbow\" makes link \"r_upper_arm\" its own parent"), "{e}");
        // A pure cycle beside the tree: a -> b -> a.
        let e = load_edited(
            |u| {
                u.replacen(
                    "</robot>",
                    "<link name=\"a\"/><link name=\"b\"/>\
                     <joint name=\"ab\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>\
                     <joint name=\"ba\" type=\"fixed\"><parent link=\"b\"/><child link=\"a\"/></joint></robot>",
                    1,
                )
            },
            same,
        );
        assert!(e.contains("closes a loop"), "{e}");
        // Negative mass, a negative principal moment, a zero-size collision shape.
        let e = load_edited(|u| u.replacen("<mass value=\"0.498\"/>", "<mass value=\"-0.498\"/>", 1), same);
        assert!(e.contains("link \"body\": mass = -0.498"), "{e}");
        let e = load_edited(|u| u.replacen("izz=\"0.0020169\"", "izz=\"-0.0020169\"", 1), same);
        assert!(e.contains("link \"body\"") && e.contains("inertia"), "{e}");
        let e = load_edited(
            |u| {
                u.replacen(
                    "radius=\"0.09\" length=\"0.05\"/></geometry></collision>",
                    "radius=\"0\" length=\"0.05\"/></geometry></collision>",
                    1,
                )
            },
            same,
        );
        assert!(e.contains("collision size = 0 must be positive"), "{e}");
        // A joint that moves about no axis (the planar base's yaw, outside the arm's chain).
        let e = load_edited(|u| u.replacen("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>", 1), same);
        assert!(e.contains("joint \"base_yaw\" has a zero axis"), "{e}");
        // A collision or visual shape placed at NaN.
        let e = load_edited(
            |u| u.replacen("<collision><origin xyz=\"0.0375 0 0\"", "<collision><origin xyz=\"0.0375 nan 0\"", 1),
            same,
        );
        assert!(e.contains("link \"r_upper_arm\": collision origin = NaN must be finite"), "{e}");
        let e = load_edited(
            |u| u.replacen("<visual><origin xyz=\"0.0375 0 0\"", "<visual><origin xyz=\"inf 0 0\"", 1),
            same,
        );
        assert!(e.contains("link \"r_upper_arm\": visual origin = inf must be finite"), "{e}");
        // A moving link without mass.
        let e = load_edited(|u| u.replacen("<mass value=\"0.04\"/>", "<mass value=\"0\"/>", 1), same);
        assert!(e.contains("link \"r_upper_arm\" moves on joint \"r_shoulder\" but has no mass"), "{e}");
        // A joint limit that is no number (a NaN went through `lower > upper` unseen).
        let e = load_edited(|u| u.replacen("lower=\"-2.6\" upper=\"2.6\"", "lower=\"NaN\" upper=\"2.6\"", 1), same);
        assert!(e.contains("joint \"r_shoulder\": limit lower = NaN must be a number"), "{e}");
    }

    #[test]
    fn impossible_robot_tomls_are_refused_naming_the_key() {
        for (from, to, needle) in [
            ("reach_m = 0.14", "reach_m = 0.0", "reach_m = 0 must be positive"),
            ("reach_m = 0.14", "reach_m = -1.0", "reach_m = -1 must be positive"),
            ("kp_x = 100.0", "kp_x = -100.0", "kp_x = -100 must be positive"),
            ("kd_x = 1.0", "kd_x = -1.0", "gains.kd_x = -1 is outside"),
            ("inv_k_max = 0.02", "inv_k_max = 0.0", "inv_k_max = 0 must be positive"),
            ("time_exponent = 0.5", "time_exponent = 3.0", "time_exponent = 3 is outside [0, 2]"),
            ("name = \"pushbot\"", "name = \"../../escape\"", "a robot name is 1-64 characters"),
            (
                "joints = [\"l_shoulder\", \"l_elbow\"]",
                "joints = [\"l_shoulder\", \"l_knee\"]",
                "hold.joints names \"l_knee\"",
            ),
            ("q = [0.9, -1.2]", "q = [0.9]", "hold.q has 1 values, expected 2"),
            // Past a joint's stop: the controller would press it there for ever.
            (
                "neutral_q_rad = [-0.9, 1.2]",
                "neutral_q_rad = [-0.9, 2.7]",
                "arm.neutral_q_rad[1] = 2.7 is outside joint \"r_elbow\"'s limits [-2.6, 2.6] in the URDF",
            ),
            (
                "q = [0.9, -1.2]",
                "q = [-3.0, -1.2]",
                "hold.q[0] = -3 is outside joint \"l_shoulder\"'s limits [-2.6, 2.6]",
            ),
            ("wall_friction = 1.0", "wall_friction = -0.5", "scenario.wall_friction = -0.5"),
            ("model = \"hovercraft\"", "model = \"walker\"", "unknown variant `walker`"),
            ("damping = \"hand\"", "damping = \"wall\"", "unknown variant `wall`, expected `hand` or `error`"),
        ] {
            let e = load_edited(same, |t| {
                assert!(t.contains(from), "{from}");
                t.replacen(from, to, 1)
            });
            assert!(e.contains("bad.toml") && e.contains(needle), "{to}: {e}");
        }
        // A pushing hand without a collision shape could never touch the wall.
        let e = load_edited(
            |u| {
                let start = u.find("<link name=\"r_knob\">").unwrap();
                let end = start + u[start..].find("</link>").unwrap();
                let link = &u[start..end];
                let without = link.split("<collision>").next().unwrap().to_owned();
                u.replacen(link, &without, 1)
            },
            same,
        );
        assert!(e.contains("arm.end_link = \"r_knob\" has no collision shape"), "{e}");
    }
}

mod cli {
    use super::robots_dir;
    use std::process::Command;

    /// `rollout --csv` writes the trace a row per step, every number reading back to the bit
    /// what the rollout computed (the same rollout in this process): the header's columns, then
    /// the time, the time since the hand's first contact, the mode, the CoM, the hand and the
    /// reflex target, and the arm's joints by name.
    #[test]
    fn rollout_csv_is_the_trace_a_row_per_step() {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("trace.csv");
        let args =
            ["rollout", "--robot", "ballbot", "--condition", "walking-0-45", "--phi", "12.5", "--inv-k", "0.0008"];
        let out = Command::new(env!("CARGO_BIN_EXE_pushoff-agent")).args(args).arg("--csv").arg(&csv).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let robot = pushoff_sim::shipped::robot("ballbot").unwrap();
        let lib = pushoff_sim::shipped::library().unwrap();
        let skill = lib.get(&"walking-0-45".parse().unwrap()).unwrap();
        let (outcome, trace) = pushoff_sim::rollout(&robot, skill, 12.5, 0.0008).unwrap();
        let text = std::fs::read_to_string(&csv).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let joints: Vec<String> = robot.arm.joints.iter().map(|j| format!("{}_rad", j.name)).collect();
        assert_eq!(header.len(), pushoff_sim::TRACE_CSV_COLUMNS.len() + 7);
        assert_eq!(header[..22], pushoff_sim::TRACE_CSV_COLUMNS);
        assert_eq!(header[22..], joints.iter().map(String::as_str).collect::<Vec<_>>()[..]);
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), trace.len());
        assert_eq!(rows.len() as u64, outcome.steps);
        let tc = outcome.first_contact_s.unwrap();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let num = |row: &[&str], name: &str| row[col(name)].parse::<f64>().unwrap();
        let mut modes = std::collections::BTreeSet::new();
        for (row, s) in rows.iter().zip(&trace) {
            assert_eq!(row.len(), header.len());
            let same =
                |name: &str, want: f64| assert_eq!(num(row, name).to_bits(), want.to_bits(), "{name} at {}", s.t_s);
            same("t_s", s.t_s);
            same("t_since_contact_s", s.t_s - tc);
            same("com_x_m", s.com_m.x);
            same("com_vy_mps", s.velocity_mps.y);
            same("heading_deg", s.heading_rad.to_degrees());
            same("wall_force_n", s.wall_force_n);
            same("hand_z_m", s.hand_m.z);
            same("target_in_shoulder_x_m", s.target_in_shoulder.position_m.x);
            for (j, q) in joints.iter().zip(&s.arm_q_rad) {
                same(j, *q);
            }
            modes.insert(row[col("mode")].to_owned());
            assert_eq!(row[col("other_wall_link")], s.other_wall_link.as_deref().unwrap_or(""));
        }
        assert_eq!(modes.into_iter().collect::<Vec<_>>(), ["freemotion", "push", "recovery"]);
        // The last row is 2 s after the first contact, where the costs are read.
        assert!((num(rows.last().unwrap(), "t_since_contact_s") - 2.0).abs() < 2e-3);
    }

    /// `pushoff-agent mount` of an arm's URDF writes a URDF and a TOML that load, describe and
    /// push off in every condition at copy-and-scale (with the rest pose the draft leaves at
    /// zero); it keeps an existing TOML unless `--force`, and names what it refuses.
    #[test]
    fn mount_makes_a_robot_of_an_arm() {
        let dir = tempfile::tempdir().unwrap();
        let arm = dir.path().join("arm.urdf");
        std::fs::write(&arm, super::iiwabot_rollouts::iiwa_arm()).unwrap();
        let agent = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_pushoff-agent")).args(args).output().unwrap();
        let out_dir = dir.path().join("mine");
        let (arm_s, out_s) = (arm.to_str().unwrap(), out_dir.to_str().unwrap());
        // The iiwabot's mount given as options (what the defaults are), each X,Y,Z one argument.
        let mount_at = ["--mount-rpy", "1.5707963268,0,1.5707963268", "--mount-xyz", "0.3,-0.3,0"];
        let out = agent(
            &[&["mount", "--arm", arm_s, "--name", "mine", "--out", out_s], &mount_at[..], &["--base-mass", "60"]]
                .concat(),
        );
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            text.contains("mine.toml: 7 arm joints (lbr_iiwa_joint_1, ")
                && text.contains(
                    "to the knob on lbr_iiwa_link_7 (the link below the most revolute joints, on through fixed ones; --hand LINK for another), 77.8 kg"
                ),
            "{text}"
        );
        let toml = std::fs::read_to_string(out_dir.join("mine.toml")).unwrap();
        assert!(
            toml.contains("neutral_q_rad = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]") && toml.contains("# EDIT"),
            "{toml}"
        );
        let toml_path = out_dir.join("mine.toml");
        let toml_s = toml_path.to_str().unwrap();
        let out = agent(&["describe", "--json", "--robot", toml_s]);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(
            (v["dofs"].as_u64(), v["bodies"].as_u64(), v["arm_end_link"].as_str()),
            (Some(10), Some(9), Some("knob"))
        );
        let out = agent(&["copy-scale", "--json", "--robots", toml_s]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let outcomes: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(outcomes.len(), 18);
        for o in &outcomes {
            assert!(o["contact"] == true && o["fell"] == false && o["blew_up"] == false, "{o}");
        }
        // An edited TOML is kept; --force overwrites it.
        std::fs::write(&toml_path, "edited").unwrap();
        let out = agent(&["mount", "--arm", arm_s, "--name", "mine", "--out", out_s]);
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success()
                && e.contains("mine.toml exists (perhaps edited): remove it, give another --out, or --force"),
            "{e}"
        );
        assert_eq!(std::fs::read_to_string(&toml_path).unwrap(), "edited");
        let out = agent(&["mount", "--arm", arm_s, "--name", "mine", "--out", out_s, "--force"]);
        assert!(out.status.success() && std::fs::read_to_string(&toml_path).unwrap().contains("name = \"mine\""));
        let out = agent(&["mount", "--arm", arm_s, "--name", "mine", "--out", out_s, "--force", "--hand", "flange"]);
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && e.contains("--hand \"flange\" is not a link of the arm's URDF"), "{e}");
        let out = agent(&["mount", "--arm", arm_s, "--name", "mine", "--out", out_s, "--mount-rpy", "0,0"]);
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && e.contains("three numbers X,Y,Z, not 2"), "{e}");
        // An arm whose joints have no origins, its knob on the hand's origin, makes no robot:
        // said, and nothing is written.
        let flat = dir.path().join("flat.urdf");
        let joint = |n: &str, p: &str, c: &str| {
            format!(
                r#"<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="10" velocity="1"/></joint><link name="{c}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>"#
            )
        };
        std::fs::write(
            &flat,
            format!(
                "<robot name=\"flat\"><link name=\"base\"/>{}{}</robot>",
                joint("j1", "base", "l1"),
                joint("j2", "l1", "l2")
            ),
        )
        .unwrap();
        let nowhere = dir.path().join("nowhere");
        let (flat, nowhere_s) = (flat.to_str().unwrap(), nowhere.to_str().unwrap());
        let out = agent(&["mount", "--arm", flat, "--name", "flat", "--out", nowhere_s, "--knob-xyz", "0,0,0"]);
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success()
                && e.contains("the mounted robot does not load (nothing written to ")
                && e.contains("flat.urdf: the arm chain from \"body\" to \"knob\" is 0 m long")
                && e.contains("give its joints their origins, or set [arm] reach_m in "),
            "{e}"
        );
        assert!(!nowhere.exists());
    }

    #[test]
    fn agent_errors_name_the_file_once() {
        let dir = tempfile::tempdir().unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_pushoff-agent"))
            .args(["rollout", "--robot", "pushbot", "--condition", "walking-0-45", "--phi", "0", "--inv-k", "0.001"])
            .arg("--skills")
            .arg(dir.path())
            .output()
            .unwrap();
        assert!(!out.status.success());
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains(&dir.path().display().to_string()), "{e}");
        assert_eq!(e.matches("Is a directory").count(), 1, "{e}");
        let out = Command::new(env!("CARGO_BIN_EXE_pushoff-agent"))
            .args(["copy-scale", "--robots", "pushbot,robbie"])
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && e.contains("unknown robot \"robbie\""), "{e}");
        // Every robot is loaded before the table starts: no header of a table that never comes.
        assert!(out.stdout.is_empty(), "{}", String::from_utf8_lossy(&out.stdout));
        let out =
            Command::new(env!("CARGO_BIN_EXE_pushoff-agent")).args(["describe", "--robot", "robbie"]).output().unwrap();
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && e.contains("unknown robot \"robbie\""), "{e}");
    }

    /// `describe` of a robot TOML of one's own (a copy of the PushBot under another name).
    #[test]
    fn describe_reads_a_robot_of_ones_own() {
        let dir = tempfile::tempdir().unwrap();
        let toml = std::fs::read_to_string(robots_dir().join("pushbot.toml")).unwrap();
        std::fs::write(dir.path().join("mine.toml"), toml.replace("name = \"pushbot\"", "name = \"mine\"")).unwrap();
        std::fs::copy(robots_dir().join("pushbot.urdf"), dir.path().join("pushbot.urdf")).unwrap();
        let out = Command::new(env!("CARGO_BIN_EXE_pushoff-agent"))
            .args(["describe", "--robot"])
            .arg(dir.path().join("mine.toml"))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.starts_with("robot mine: 0.666 kg\n"), "{text}");
        assert!(text.contains("pushing arm: \"body\" to \"r_knob\", 2 joints, reach 0.140 m"), "{text}");
        // Where the rest pose holds the hand (what the robot's maker sets neutral_q_rad for).
        assert!(
            text.contains("  at rest (neutral_q_rad): the hand 0.109 m ahead of, 0.040 m right of and 0.000 m above the shoulder, 0.116 m from it"),
            "{text}"
        );
        let out = Command::new(env!("CARGO_BIN_EXE_pushoff-agent"))
            .args(["describe", "--json", "--robot"])
            .arg(dir.path().join("mine.toml"))
            .output()
            .unwrap();
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!((v["name"].as_str(), v["dofs"].as_u64(), v["bodies"].as_u64()), (Some("mine"), Some(5), Some(4)));
        let rest = v["rest_hand_from_shoulder_m"].as_array().unwrap();
        assert!((rest[0].as_f64().unwrap() - 0.109).abs() < 5e-4 && rest[1].as_f64().unwrap() < 0.0, "{rest:?}");
        assert_eq!(
            (&v["arm_end_link"], &v["arm_joints"][1]["name"]),
            (&serde_json::json!("r_knob"), &serde_json::json!("r_elbow"))
        );
    }

    /// An agent started before its server waits for it, and a Ctrl-C (SIGTERM here) while it
    /// waits stops it at once: it holds no trial.
    #[test]
    fn an_agent_waiting_for_its_server_stops_at_the_first_signal() {
        let port = pushoff_proto::net::free_local_port().unwrap();
        let mut agent = Command::new(env!("CARGO_BIN_EXE_pushoff-agent"))
            .args(["run", "--connect", &format!("tcp/127.0.0.1:{port}"), "--id", "early", "--workers", "1"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1500));
        assert!(agent.try_wait().unwrap().is_none(), "the agent did not wait for its server");
        let killed = Command::new("kill").args(["-TERM", &agent.id().to_string()]).status().unwrap();
        assert!(killed.success());
        let start = std::time::Instant::now();
        let status = loop {
            if let Some(status) = agent.try_wait().unwrap() {
                break status;
            }
            if start.elapsed() > std::time::Duration::from_secs(10) {
                let _ = agent.kill();
                panic!("the agent was still waiting 10 s after SIGTERM");
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        };
        let out = agent.wait_with_output().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(status.success(), "{status}: {stdout} {}", String::from_utf8_lossy(&out.stderr));
        assert!(stdout.contains(&format!("agent early: connecting to tcp/127.0.0.1:{port}")), "{stdout}");
        assert!(stdout.contains("agent early: stopped before the server answered"), "{stdout}");
    }

    /// `rollout --time-exponent` runs the push with that duration exponent: the outcome of a
    /// robot whose TOML says so, not the shipped one's; out of [0, 2] it is refused by name.
    #[test]
    fn rollout_takes_the_time_exponent_of_an_explored_skill() {
        let rollout = |extra: &[&str]| {
            Command::new(env!("CARGO_BIN_EXE_pushoff-agent"))
                .args(["rollout", "--robot", "pushbot", "--condition", "walking-0-90", "--phi", "-53.4"])
                .args(["--inv-k", "0.0007", "--json"])
                .args(extra)
                .output()
                .unwrap()
        };
        let json = |out: std::process::Output| -> pushoff_proto::RolloutOutcome {
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            serde_json::from_slice(&out.stdout).unwrap()
        };
        let (shipped, slow) = (json(rollout(&[])), json(rollout(&["--time-exponent", "1.73"])));
        let mut robot = pushoff_sim::shipped::robot("pushbot").unwrap();
        robot.config.skill.time_exponent = 1.73;
        let lib = pushoff_sim::shipped::library().unwrap();
        let skill = lib.skills.iter().find(|s| s.condition.name() == "walking-0-90").unwrap();
        let (want, _) = pushoff_sim::rollout(&robot, skill, -53.4, 0.0007).unwrap();
        // The same rollout, the exponent echoed as an agent echoes a trial's.
        assert_eq!(slow, pushoff_proto::RolloutOutcome { time_exponent: Some(1.73), ..want });
        assert_ne!(slow.pos_error_m, shipped.pos_error_m);
        let out = rollout(&["--time-exponent", "2.5"]);
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && e.contains("--time-exponent 2.5 is outside [0, 2]"), "{e}");
    }

    /// `copy-scale` of a robot that cannot push says why under its table: a PushBot whose reach
    /// is set to 2 cm holds its knob by the shoulder, and its forearm meets the wall first. The
    /// shipped PushBot pushes off in every condition and gets no such lines.
    #[test]
    fn copy_scale_says_which_link_met_the_wall_when_the_hand_did_not() {
        let dir = tempfile::tempdir().unwrap();
        let robots = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
        let toml = std::fs::read_to_string(robots.join("pushbot.toml")).unwrap();
        assert!(toml.contains("reach_m = 0.14"));
        let bad = dir.path().join("short.toml");
        std::fs::write(&bad, toml.replace("reach_m = 0.14", "reach_m = 0.02")).unwrap();
        std::fs::copy(robots.join("pushbot.urdf"), dir.path().join("pushbot.urdf")).unwrap();
        let copy_scale = |robot: &str| {
            let out = Command::new(env!("CARGO_BIN_EXE_pushoff-agent"))
                .args(["copy-scale", "--robots", robot])
                .output()
                .unwrap();
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            String::from_utf8_lossy(&out.stdout).into_owned()
        };
        let text = copy_scale(bad.to_str().unwrap());
        assert!(text.contains("pushbot: no push-off in 18 of 18 conditions:"), "{text}");
        assert!(text.contains("- the hand (arm.end_link) never touched the wall in 18 (walking-0-30,"), "{text}");
        assert!(text.contains("the first to touch: r_forearm in 18)"), "{text}");
        assert!(
            text.contains(&format!("pushoff-agent rollout --robot {} --condition walking-0-30", bad.display())),
            "{text}"
        );
        assert!(!text.contains("stand-in"), "{text}");
        // With the forearm's collision a mesh, its stand-in is named, and what to do about it.
        let urdf = std::fs::read_to_string(robots.join("pushbot.urdf")).unwrap();
        let cylinder = r#"<collision><origin xyz="0.0325 0 0" rpy="0 1.5708 0"/><geometry><cylinder radius="0.008" length="0.065"/></geometry></collision>"#;
        assert_eq!(urdf.matches(cylinder).count(), 2);
        let meshed = urdf.replacen(
            cylinder,
            r#"<collision><geometry><mesh filename="package://pushbot/forearm.stl"/></geometry></collision>"#,
            1,
        );
        let meshes = tempfile::tempdir().unwrap();
        std::fs::write(meshes.path().join("pushbot.urdf"), meshed).unwrap();
        let bad = meshes.path().join("short.toml");
        std::fs::write(&bad, toml.replace("reach_m = 0.14", "reach_m = 0.02")).unwrap();
        let text = copy_scale(bad.to_str().unwrap());
        assert!(text.contains("the first to touch: r_forearm in 14, r_upper_arm in 4)"), "{text}");
        assert!(
            text.contains("; r_forearm collides as the stand-in for its mesh (`pushoff-agent describe` gives its size): where one is bigger than the link, give the link a <collision> box, cylinder or sphere of its own in the URDF;"),
            "{text}"
        );
        let shipped = copy_scale("pushbot");
        assert_eq!(shipped.matches("| yes |").count(), 18, "{shipped}");
        assert!(!shipped.contains("no push-off"), "{shipped}");
    }

    /// `scan` prints one row per condition and the means; `--json` gives every rollout of the
    /// grid; a step that misses the bounds is refused, naming it.
    #[test]
    fn scan_prints_the_grid_least_cost_and_least_error_and_refuses_a_bad_step() {
        let scan = |step: &str, extra: &[&str]| {
            Command::new(env!("CARGO_BIN_EXE_pushoff-agent"))
                .args(["scan", "--robot", "pushbot", "--conditions", "walking-0-45,jogging-45-60"])
                .args(["--phi-step", step, "--inv-k-steps", "2"])
                .args(extra)
                .output()
                .unwrap()
        };
        let out = scan("90", &[]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(text.starts_with("pushbot: 6 rollouts per condition"), "{text}");
        assert_eq!(
            text.lines().filter(|l| l.starts_with("| walking-0-45 |") || l.starts_with("| jogging-45-60 |")).count(),
            2
        );
        assert!(text.contains("mean over 2 conditions: at the least c_t e_p"), "{text}");
        let out = scan("90", &["--json"]);
        let all: Vec<pushoff_proto::RolloutOutcome> = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(all.len(), 12);
        assert_eq!(all.iter().filter(|o| o.condition.name() == "jogging-45-60").count(), 6);
        let out = scan("7", &[]);
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && e.contains("phi step 7 deg"), "{e}");
    }
}

/// A fixed set of rollouts per robot, hashed: a change of rapier, nalgebra or our code that moves
/// any result shows here. The committed digest is updated only on purpose, with the reason in the
/// commit (`PUSHOFF_BLESS=1` rewrites it and the outcomes beside it).
mod digest {
    use super::*;

    /// (robot, condition, phi_deg, 1/k): both shipped robots, both speeds, both entry angles.
    const CASES: [(&str, &str, f64, f64); 6] = [
        ("pushbot", "walking-0-45", 0.0, 0.005),
        ("pushbot", "jogging-45-90", -30.0, 0.012),
        ("pushbot", "walking-45-0", 40.0, 0.002),
        ("ballbot", "walking-0-45", 10.0, 0.0008),
        ("ballbot", "jogging-45-60", -20.0, 0.0015),
        ("ballbot", "walking-45-90", 35.0, 0.0004),
    ];

    /// `evaluate` is `rollout` without the trace: the same outcome, with or without an observer,
    /// which sees every step of the trace in order.
    #[test]
    fn evaluate_is_the_rollout_and_an_observer_sees_every_step_and_changes_nothing() {
        let lib = shipped::library().unwrap();
        let robot = shipped::robot("pushbot").unwrap();
        let skill = &lib.skills[1];
        let (plain, plain_trace) = rollout(&robot, skill, 15.0, 0.004).unwrap();
        let theta = pushoff_sim::SkillParams::theta(15.0, 0.004);
        assert_eq!(pushoff_sim::evaluate(&robot, skill, theta, pushoff_sim::EvaluateOptions::default()), plain);
        let mut seen = Vec::new();
        let mut watch = |s: &costs::TraceSample| seen.push(s.clone());
        let options = pushoff_sim::EvaluateOptions { observer: Some(&mut watch), ..Default::default() };
        assert_eq!(pushoff_sim::evaluate(&robot, skill, theta, options), plain);
        assert_eq!(seen, plain_trace);
        // A rollout that cannot run is a failed outcome naming the case.
        let bad =
            pushoff_sim::evaluate(&robot, skill, pushoff_sim::SkillParams::theta(f64::NAN, 0.0), Default::default());
        assert!(bad.blew_up && !bad.succeeded() && bad.robot == "pushbot", "{bad:?}");
        let e = pushoff_sim::SkillParams { time_exponent: Some(2.5), ..theta };
        assert!(pushoff_sim::evaluate(&robot, skill, e, Default::default()).blew_up);
        // The time exponent given is the one the rollout runs with: the robot's own (0.5) as
        // its TOML, another as a robot whose TOML says it.
        let own = pushoff_sim::SkillParams { time_exponent: Some(0.5), ..theta };
        let echoed = |o: &pushoff_proto::RolloutOutcome, e| pushoff_proto::RolloutOutcome {
            time_exponent: Some(e),
            ..o.clone()
        };
        assert_eq!(pushoff_sim::evaluate(&robot, skill, own, Default::default()), echoed(&plain, 0.5));
        let mut slow = robot.clone();
        slow.config.skill.time_exponent = 1.2;
        let (want, _) = rollout(&slow, skill, 15.0, 0.004).unwrap();
        let given = pushoff_sim::SkillParams { time_exponent: Some(1.2), ..theta };
        assert_eq!(pushoff_sim::evaluate(&robot, skill, given, Default::default()), echoed(&want, 1.2));
        assert_ne!(want, plain);
    }

    /// A rollout resumed from its case's kept approach is the rollout to the last bit, for
    /// every digest case (each kept by another theta's rollout first); a skill that differs is
    /// another case, not served from the first one's approach.
    #[test]
    fn a_rollout_resumed_from_its_kept_approach_is_the_whole_rollout_to_the_last_bit() {
        let lib = shipped::library().unwrap();
        let approaches = pushoff_sim::Approaches::new();
        let with = |a| pushoff_sim::EvaluateOptions { approaches: Some(a), ..Default::default() };
        for (n, (name, condition, phi, inv_k)) in CASES.into_iter().enumerate() {
            let robot = shipped::robot(name).unwrap();
            let skill = lib.get(&condition.parse().unwrap()).unwrap();
            let (plain, _) = rollout(&robot, skill, phi, inv_k).unwrap();
            let first = pushoff_sim::evaluate(&robot, skill, SkillParams::theta(-phi, inv_k / 2.0), with(&approaches));
            assert_eq!(approaches.len(), n + 1, "{name} {condition}: kept by its first rollout");
            assert_eq!(first, rollout(&robot, skill, -phi, inv_k / 2.0).unwrap().0, "{name} {condition} (first)");
            let resumed = pushoff_sim::evaluate(&robot, skill, SkillParams::theta(phi, inv_k), with(&approaches));
            assert_eq!(resumed, plain, "{name} {condition}: resumed from the kept approach");
            assert_eq!(approaches.len(), n + 1, "{name} {condition}: resumed, not kept again");
        }
        let robot = shipped::robot("pushbot").unwrap();
        let mut other = lib.get(&"walking-0-45".parse().unwrap()).unwrap().clone();
        other.freemotion_hand_in_com_m[0] += 0.05;
        let theta = SkillParams::theta(0.0, 0.005);
        let o = pushoff_sim::evaluate(&robot, &other, theta, with(&approaches));
        assert_eq!(approaches.len(), CASES.len() + 1, "another skill of the same condition is another case");
        assert_eq!(o, rollout(&robot, &other, 0.0, 0.005).unwrap().0);
        assert_ne!(o, rollout(&robot, lib.get(&"walking-0-45".parse().unwrap()).unwrap(), 0.0, 0.005).unwrap().0);
    }

    #[test]
    fn the_fixed_rollouts_give_the_committed_digest() {
        let lib = shipped::library().unwrap();
        let mut lines = String::new();
        for (robot, condition, phi, inv_k) in CASES {
            let robot = shipped::robot(robot).unwrap();
            let skill = lib.get(&condition.parse().unwrap()).unwrap();
            let (outcome, trace) = rollout(&robot, skill, phi, inv_k).unwrap();
            let last = trace.last().unwrap();
            lines.push_str(&String::from_utf8(pushoff_proto::Message::to_json(&outcome)).unwrap());
            lines.push_str(&format!(
                "\nfinal CoM {:?} velocity {:?} heading {:?}\n",
                last.com_m.as_slice(),
                last.velocity_mps.as_slice(),
                last.heading_rad
            ));
        }
        let hash = ring::digest::digest(&ring::digest::SHA256, lines.as_bytes());
        let digest: String = hash.as_ref().iter().map(|b| format!("{b:02x}")).collect();
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden");
        if std::env::var_os("PUSHOFF_BLESS").is_some() {
            std::fs::write(dir.join("rollout_digest.txt"), format!("{digest}\n")).unwrap();
            std::fs::write(dir.join("rollout_digest_outcomes.txt"), &lines).unwrap();
        }
        let committed = std::fs::read_to_string(dir.join("rollout_digest.txt")).unwrap();
        assert_eq!(
            committed.trim(),
            digest,
            "the rollouts' results moved: if on purpose, run with PUSHOFF_BLESS=1 and say why in the commit; \
             the outcomes now:\n{lines}\nthe committed ones are in tests/golden/rollout_digest_outcomes.txt"
        );
    }
}
