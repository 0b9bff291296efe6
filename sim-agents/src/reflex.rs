//! The reflex controller of the paper's IV-C (Fig. 7): freemotion (the hand held at the
//! retargeted freemotion pose) -> push (on hand contact, the retargeted push path) -> recovery
//! (a straight line back) -> freemotion. Targets are in the robot's shoulder frame, with their
//! velocity and acceleration: the push path's analytic derivatives, a recovery that starts and
//! ends at rest, so that no mode switch puts a spike into the impedance controller's
//! feed-forward.

use nalgebra::Vector3;
use pushoff_proto::channels::ReflexModeName;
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

/// The part of the push, as a fraction of its duration, over which the target moves from the
/// freemotion pose onto the push path (rotated by phi, the path starts elsewhere): a smooth
/// step instead of a jump of up to a reach at the mode switch.
pub const PUSH_BLEND_FRACTION: f64 = 0.2;

/// A smooth step from 1 to 0 over `u` in [0, 1] and its first two derivatives in `u`.
fn fade_out(u: f64) -> (f64, f64, f64) {
    if u >= 1.0 {
        return (0.0, 0.0, 0.0);
    }
    let u = u.max(0.0);
    (1.0 - u * u * (3.0 - 2.0 * u), -6.0 * u * (1.0 - u), -(6.0 - 12.0 * u))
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
    pub fn update(&mut self, t_s: f64, hand_contact: bool) -> PathPoint {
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

    /// The push target `dt_s` after the push started: the push path, with the offset from the
    /// freemotion pose to the path's start fading out over [`PUSH_BLEND_FRACTION`] of it.
    fn push_target(&self, dt_s: f64) -> PathPoint {
        let d = self.skill.duration_s;
        let p = self.skill.push_point(dt_s / d);
        let offset = self.skill.freemotion_m - self.skill.push_m(0.0);
        let tau = PUSH_BLEND_FRACTION * d;
        let (g, dg, ddg) = fade_out(dt_s / tau);
        PathPoint {
            position_m: p.position_m + offset * g,
            velocity_mps: p.velocity_mps + offset * (dg / tau),
            acceleration_mps2: p.acceleration_mps2 + offset * (ddg / (tau * tau)),
            force_n: p.force_n,
        }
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
            ReflexMode::Push { start_s } => self.push_target(t_s - start_s),
            ReflexMode::Recovery { start_s, from } => {
                // A straight line with a smooth-step profile: at rest at both ends.
                let u = ((t_s - start_s) / self.recovery_s).clamp(0.0, 1.0);
                let (f, df, ddf) = (u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u), 6.0 - 12.0 * u);
                let d = self.skill.freemotion_m - Vector3::from(from);
                let inside = u > 0.0 && u < 1.0;
                PathPoint {
                    position_m: Vector3::from(from) + d * f,
                    velocity_mps: d * (df / self.recovery_s),
                    acceleration_mps2: if inside {
                        d * (ddf / (self.recovery_s * self.recovery_s))
                    } else {
                        Vector3::zeros()
                    },
                    force_n: Vector3::zeros(),
                }
            }
        }
    }
}
