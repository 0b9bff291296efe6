//! The reflex controller of the paper's IV-C (Fig. 7): freemotion (the hand held at the
//! retargeted freemotion pose) -> push (on hand contact, the retargeted push path) -> recovery
//! (a straight line back) -> freemotion. Targets are in the robot's shoulder frame.

use nalgebra::Vector3;
use pushoff_proto::channels::ReflexModeName;
use pushoff_skill::retarget::RetargetedSkill;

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
        let recovery_s = 0.5 * skill.duration_s;
        Reflex { mode: ReflexMode::Freemotion, skill, recovery_s }
    }

    /// Advances the mode at time `t_s` given whether the hand touches an obstacle, and returns the
    /// hand target in the shoulder frame.
    pub fn update(&mut self, t_s: f64, hand_contact: bool) -> Vector3<f64> {
        match self.mode {
            ReflexMode::Freemotion if hand_contact => self.mode = ReflexMode::Push { start_s: t_s },
            ReflexMode::Push { start_s } if t_s - start_s >= self.skill.duration_s => {
                let from = self.skill.push_m(1.0);
                self.mode = ReflexMode::Recovery { start_s: t_s, from: [from.x, from.y, from.z] };
            }
            ReflexMode::Recovery { start_s, .. } if t_s - start_s >= self.recovery_s => {
                self.mode = ReflexMode::Freemotion;
            }
            _ => {}
        }
        self.target(t_s)
    }

    /// The hand target of the current mode at `t_s`, shoulder frame.
    pub fn target(&self, t_s: f64) -> Vector3<f64> {
        match self.mode {
            ReflexMode::Freemotion => self.skill.freemotion_m,
            ReflexMode::Push { start_s } => self.skill.push_m((t_s - start_s) / self.skill.duration_s),
            ReflexMode::Recovery { start_s, from } => {
                let f = ((t_s - start_s) / self.recovery_s).clamp(0.0, 1.0);
                Vector3::from(from) * (1.0 - f) + self.skill.freemotion_m * f
            }
        }
    }
}
