//! The reflex controller of the paper's IV-C (Fig. 7): freemotion (the hand held at the
//! retargeted freemotion pose) -> push (on hand contact, the retargeted push path) -> recovery
//! (a straight line back) -> freemotion. Targets are in the robot's shoulder frame, with their
//! velocity and acceleration: the push path's analytic derivatives, a recovery that starts and
//! ends at rest, so that no mode switch puts a spike into the impedance controller's
//! feed-forward. The targets of the push and the recovery come from
//! [`pushoff_skill::reflex`], the code the skill server samples into the trajectories it serves;
//! this state machine only decides when each starts.

use nalgebra::Vector3;
use pushoff_proto::channels::ReflexModeName;
pub use pushoff_skill::reflex::PUSH_BLEND_FRACTION;
use pushoff_skill::reflex::{fade_out, push_target, recovery_duration_s, recovery_start_m, recovery_target};
use pushoff_skill::retarget::{PathPoint, RetargetedSkill};

/// The reflex controller's modes (paper Fig. 7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReflexMode {
    /// Hand held at the freemotion pose, waiting for contact.
    Freemotion,
    /// Executing the push since `start_s`.
    Push {
        /// When the push started, s.
        start_s: f64,
    },
    /// Moving in a straight line from `from` back to freemotion since `start_s`.
    Recovery {
        /// When the recovery started, s.
        start_s: f64,
        /// Where it started, shoulder frame.
        from: [f64; 3],
    },
}

impl ReflexMode {
    /// The mode's name, as logged.
    pub fn name(&self) -> ReflexModeName {
        match self {
            ReflexMode::Freemotion => ReflexModeName::Freemotion,
            ReflexMode::Push { .. } => ReflexModeName::Push,
            ReflexMode::Recovery { .. } => ReflexModeName::Recovery,
        }
    }
}

/// Reflex controller: freemotion -> push (on hand contact) -> recovery -> freemotion.
#[derive(Debug, Clone, PartialEq)]
pub struct Reflex {
    /// Current mode.
    pub mode: ReflexMode,
    /// The retargeted skill.
    pub skill: RetargetedSkill,
    /// Recovery duration, s.
    pub recovery_s: f64,
}

impl Reflex {
    /// A controller in freemotion.
    pub fn new(skill: RetargetedSkill) -> Reflex {
        let recovery_s = recovery_duration_s(&skill);
        Reflex { mode: ReflexMode::Freemotion, skill, recovery_s }
    }

    /// Advances the mode at time `t_s` given whether the hand touches an obstacle, and returns the
    /// hand target in the shoulder frame.
    pub fn update(&mut self, t_s: f64, hand_contact: bool) -> PathPoint {
        match self.mode {
            ReflexMode::Freemotion if hand_contact => self.mode = ReflexMode::Push { start_s: t_s },
            ReflexMode::Push { start_s } if t_s - start_s >= self.skill.duration_s => {
                let from = recovery_start_m(&self.skill);
                self.mode = ReflexMode::Recovery { start_s: t_s, from: [from.x, from.y, from.z] };
            }
            ReflexMode::Recovery { start_s, .. } if t_s - start_s >= self.recovery_s => {
                self.mode = ReflexMode::Freemotion;
            }
            _ => {}
        }
        self.target(t_s)
    }

    /// How far a second arm is engaged in the push at `t_s` and its first two time derivatives:
    /// 0 in freemotion, rising to 1 over the push's blend ([`PUSH_BLEND_FRACTION`], the same
    /// smooth step that moves the pushing hand from the freemotion pose onto the push path),
    /// falling back to 0 over the recovery.
    pub fn engagement(&self, t_s: f64) -> (f64, f64, f64) {
        match self.mode {
            ReflexMode::Freemotion => (0.0, 0.0, 0.0),
            ReflexMode::Push { start_s } => {
                let tau = PUSH_BLEND_FRACTION * self.skill.duration_s;
                let (g, dg, ddg) = fade_out((t_s - start_s) / tau);
                (1.0 - g, -dg / tau, -ddg / (tau * tau))
            }
            ReflexMode::Recovery { start_s, .. } => {
                let u = (t_s - start_s) / self.recovery_s;
                let (g, dg, ddg) = fade_out(u);
                let r = self.recovery_s;
                // The smooth step's second derivative jumps at its ends: 0 outside.
                let ddg = if u > 0.0 && u < 1.0 { ddg } else { 0.0 };
                (g, dg / r, ddg / (r * r))
            }
        }
    }

    /// The hand target of the current mode at `t_s`, shoulder frame.
    pub fn target(&self, t_s: f64) -> PathPoint {
        match self.mode {
            ReflexMode::Freemotion => PathPoint::at_rest(self.skill.freemotion_m),
            ReflexMode::Push { start_s } => push_target(&self.skill, t_s - start_s).0,
            ReflexMode::Recovery { start_s, from } => {
                recovery_target(&self.skill, self.recovery_s, t_s - start_s, Vector3::from(from))
            }
        }
    }
}
