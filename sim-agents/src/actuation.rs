//! Driving a simulated robot: clearing and applying joint efforts, an arm's joint torques from
//! its impedance controller, the sprung hands' springs and a second arm that follows the reflex
//! controller.

use nalgebra::Vector3;
use rapier3d_f64::prelude::*;

use crate::multibody::SimRobot;
use crate::world::SimError;

/// The simulator side of a robot's sprung hand ([`crate::robot_config::Compliance`]): its joint and
/// coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandSpring {
    /// Index of the prismatic joint in the robot's simulated joints.
    pub joint: usize,
    /// Stiffness, N/m.
    pub stiffness: f64,
    /// Damping, N s/m.
    pub damping: f64,
}

impl HandSpring {
    /// The springs of `robot` in `sim`: the pushing hand's (`[arm.compliance]`) and the held
    /// arm's (`[hold.compliance]`, unless the hold is locked, which locks its slide too).
    pub fn of(robot: &crate::Robot, sim: &SimRobot) -> Result<Vec<HandSpring>, SimError> {
        let held = robot
            .config
            .hold
            .as_ref()
            .filter(|h| h.mode() != crate::robot_config::HoldMode::Locked)
            .and_then(|h| h.compliance.as_ref());
        robot
            .config
            .arm
            .compliance
            .iter()
            .chain(held)
            .map(|c| {
                Ok(HandSpring {
                    joint: sim.joint(&c.joint)?,
                    stiffness: c.stiffness_n_per_m,
                    damping: c.damping_n_s_per_m,
                })
            })
            .collect()
    }

    /// Applies `-k q - c qd` for this step.
    pub fn apply(&self, world: &mut PhysicsWorld, sim: &SimRobot) {
        if let Some((q, qd)) = sim.joint_state(world, self.joint) {
            sim.apply_joint_effort(world, self.joint, -self.stiffness * q - self.damping * qd);
        }
    }
}

/// Clears the user forces and torques of every link (rapier keeps them across steps).
pub fn clear_efforts(world: &mut PhysicsWorld, sim: &SimRobot) {
    for h in &sim.bodies {
        if let Some(b) = world.bodies.get_mut(*h) {
            b.reset_forces(true);
            b.reset_torques(true);
        }
    }
}

/// One control tick of an arm: reads the arm's joint state (`arm_joints` are indices into
/// `sim.joints`, in chain order), asks the impedance controller for torques, saturates them at
/// the joints' effort limits and applies them as couples. Returns the applied torques.
pub fn drive_arm(
    world: &mut PhysicsWorld,
    sim: &SimRobot,
    arm_joints: &[usize],
    chain: &crate::dynamics::Chain,
    controller: &crate::control::CartesianImpedance,
    command: &crate::control::CartesianCommand,
    gravity_in_base: &Vector3<f64>,
) -> Option<nalgebra::DVector<f64>> {
    let mut q = Vec::with_capacity(arm_joints.len());
    let mut qd = Vec::with_capacity(arm_joints.len());
    for &i in arm_joints {
        let (a, b) = sim.joint_state(world, i)?;
        q.push(a);
        qd.push(b);
    }
    let mut tau = controller.torque(chain, &q, &qd, command, gravity_in_base);
    // Actuators saturate at the URDF effort limit (a limit of 0 means none is given).
    for (t, j) in tau.iter_mut().zip(&chain.joints) {
        if j.effort > 0.0 {
            *t = t.clamp(-j.effort, j.effort);
        }
    }
    for (k, &i) in arm_joints.iter().enumerate() {
        sim.apply_joint_effort(world, i, tau[k])?;
    }
    Some(tau)
}

/// The simulator side of a second arm that follows the reflex controller
/// ([`crate::robot_config::SecondArm`]): its joints in the simulated robot and its impedance
/// controller (the pushing arm's gains, the held pose as its rest pose).
#[derive(Debug, Clone, PartialEq)]
pub struct SecondArmDrive {
    /// Its joints (indices into the robot's simulated joints), chain order.
    pub joints: Vec<usize>,
    /// Its controller.
    pub controller: crate::control::CartesianImpedance,
}

impl SecondArmDrive {
    /// The drive of `robot`'s second arm in `sim`, if it has one.
    pub fn of(robot: &crate::Robot, sim: &SimRobot) -> Result<Option<SecondArmDrive>, SimError> {
        let (Some(arm), Some(h)) = (&robot.second_arm, &robot.config.hold) else { return Ok(None) };
        let joints = arm.chain.joints.iter().map(|j| sim.joint(&j.name)).collect::<Result<_, _>>()?;
        let controller =
            crate::control::CartesianImpedance { gains: robot.config.gains.clone(), neutral_q: h.q.clone() };
        Ok(Some(SecondArmDrive { joints, controller }))
    }

    /// Its joints at its rest pose (the held pose), to start from.
    pub fn rest_pose(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.joints.iter().copied().zip(self.controller.neutral_q.iter().copied())
    }

    /// One control tick: the second hand towards `command` (arm base frame; `None` holds its
    /// rest position).
    pub fn drive(
        &self,
        world: &mut PhysicsWorld,
        sim: &SimRobot,
        robot: &crate::Robot,
        command: Option<&crate::control::CartesianCommand>,
        gravity_in_base: &Vector3<f64>,
    ) {
        if let Some(arm) = &robot.second_arm {
            let rest = crate::control::CartesianCommand::hold(arm.rest_hand_m);
            let command = command.unwrap_or(&rest);
            drive_arm(world, sim, &self.joints, &arm.chain, &self.controller, command, gravity_in_base);
        }
    }
}
