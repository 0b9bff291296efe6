//! The skeleton (joint centres and bones) and the cylinder mass model of the paper (III-B).
//!
//! One cylinder per bone: length = bone length, uniform density 1 g/cm^3, mass = de Leva (1996)
//! fraction of body mass, radius `r = sqrt(m / (pi l rho))`, bone CoM at the cylinder centre (the
//! paper) or at de Leva's along-segment position ([`ComMode::DeLeva`]). Total CoM = mass-weighted
//! mean of the bone CoMs.

use pushoff_proto::{Sex, Subject};

/// Density of every cylinder, kg/m^3 (1 g/cm^3).
pub const DENSITY_KG_PER_M3: f64 = 1000.0;

/// The joint centres a recording carries, by name. C3D label maps produce these.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Joint {
    /// Top of the head (vertex).
    HeadTop,
    /// Base of the neck (cervicale, C7).
    Neck,
    /// Right shoulder joint centre.
    RShoulder,
    /// Left shoulder joint centre.
    LShoulder,
    /// Right elbow joint centre.
    RElbow,
    /// Left elbow joint centre.
    LElbow,
    /// Right wrist joint centre.
    RWrist,
    /// Left wrist joint centre.
    LWrist,
    /// Right hand (palm centre, the point that touches the wall).
    RHand,
    /// Left hand (palm centre).
    LHand,
    /// Mid-point of the hip joint centres.
    Pelvis,
    /// Right hip joint centre.
    RHip,
    /// Left hip joint centre.
    LHip,
    /// Right knee joint centre.
    RKnee,
    /// Left knee joint centre.
    LKnee,
    /// Right ankle joint centre.
    RAnkle,
    /// Left ankle joint centre.
    LAnkle,
    /// Right toe tip.
    RToe,
    /// Left toe tip.
    LToe,
}

impl Joint {
    /// Every joint, in recording order.
    pub const ALL: [Joint; 19] = [
        Joint::HeadTop,
        Joint::Neck,
        Joint::RShoulder,
        Joint::LShoulder,
        Joint::RElbow,
        Joint::LElbow,
        Joint::RWrist,
        Joint::LWrist,
        Joint::RHand,
        Joint::LHand,
        Joint::Pelvis,
        Joint::RHip,
        Joint::LHip,
        Joint::RKnee,
        Joint::LKnee,
        Joint::RAnkle,
        Joint::LAnkle,
        Joint::RToe,
        Joint::LToe,
    ];

    /// The name used in recordings and label maps.
    pub fn name(self) -> &'static str {
        match self {
            Joint::HeadTop => "HeadTop",
            Joint::Neck => "Neck",
            Joint::RShoulder => "RShoulder",
            Joint::LShoulder => "LShoulder",
            Joint::RElbow => "RElbow",
            Joint::LElbow => "LElbow",
            Joint::RWrist => "RWrist",
            Joint::LWrist => "LWrist",
            Joint::RHand => "RHand",
            Joint::LHand => "LHand",
            Joint::Pelvis => "Pelvis",
            Joint::RHip => "RHip",
            Joint::LHip => "LHip",
            Joint::RKnee => "RKnee",
            Joint::LKnee => "LKnee",
            Joint::RAnkle => "RAnkle",
            Joint::LAnkle => "LAnkle",
            Joint::RToe => "RToe",
            Joint::LToe => "LToe",
        }
    }

    /// The joint of a name, if it is one.
    pub fn from_name(name: &str) -> Option<Joint> {
        Joint::ALL.into_iter().find(|j| j.name() == name)
    }

    /// Position of this joint in [`Joint::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }
}

/// Kind of body segment, which selects its de Leva mass fraction and CoM location.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentKind {
    /// Head and neck.
    HeadNeck,
    /// Whole trunk (upper + middle + lower).
    Trunk,
    /// Upper arm.
    UpperArm,
    /// Forearm.
    Forearm,
    /// Hand.
    Hand,
    /// Thigh.
    Thigh,
    /// Shank.
    Shank,
    /// Foot.
    Foot,
}

impl SegmentKind {
    /// de Leva (1996) mass fraction (% of body mass) and CoM location (% of length from the
    /// proximal end), as tabulated in `DESIGN.md` section 4.
    pub fn de_leva(self, sex: Sex) -> (f64, f64) {
        let (f, m) = match self {
            SegmentKind::HeadNeck => ((6.68, 48.41), (6.94, 50.02)),
            SegmentKind::Trunk => ((42.57, 41.51), (43.46, 44.86)),
            SegmentKind::UpperArm => ((2.55, 57.54), (2.71, 57.72)),
            SegmentKind::Forearm => ((1.38, 45.59), (1.62, 45.74)),
            SegmentKind::Hand => ((0.56, 74.74), (0.61, 79.00)),
            SegmentKind::Thigh => ((14.78, 36.12), (14.16, 40.95)),
            SegmentKind::Shank => ((4.81, 43.52), (4.33, 43.95)),
            SegmentKind::Foot => ((1.29, 40.14), (1.37, 44.15)),
        };
        match sex {
            Sex::Female => f,
            Sex::Male => m,
        }
    }
}

/// One bone: a segment between two joint centres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bone {
    /// Name, e.g. `r_upper_arm`.
    pub name: &'static str,
    /// Segment kind.
    pub kind: SegmentKind,
    /// Proximal end (de Leva's reference end).
    pub proximal: Joint,
    /// Distal end.
    pub distal: Joint,
}

/// The 14 bones of the skeleton.
pub const BONES: [Bone; 14] = [
    Bone { name: "head_neck", kind: SegmentKind::HeadNeck, proximal: Joint::HeadTop, distal: Joint::Neck },
    Bone { name: "trunk", kind: SegmentKind::Trunk, proximal: Joint::Neck, distal: Joint::Pelvis },
    Bone { name: "r_upper_arm", kind: SegmentKind::UpperArm, proximal: Joint::RShoulder, distal: Joint::RElbow },
    Bone { name: "l_upper_arm", kind: SegmentKind::UpperArm, proximal: Joint::LShoulder, distal: Joint::LElbow },
    Bone { name: "r_forearm", kind: SegmentKind::Forearm, proximal: Joint::RElbow, distal: Joint::RWrist },
    Bone { name: "l_forearm", kind: SegmentKind::Forearm, proximal: Joint::LElbow, distal: Joint::LWrist },
    Bone { name: "r_hand", kind: SegmentKind::Hand, proximal: Joint::RWrist, distal: Joint::RHand },
    Bone { name: "l_hand", kind: SegmentKind::Hand, proximal: Joint::LWrist, distal: Joint::LHand },
    Bone { name: "r_thigh", kind: SegmentKind::Thigh, proximal: Joint::RHip, distal: Joint::RKnee },
    Bone { name: "l_thigh", kind: SegmentKind::Thigh, proximal: Joint::LHip, distal: Joint::LKnee },
    Bone { name: "r_shank", kind: SegmentKind::Shank, proximal: Joint::RKnee, distal: Joint::RAnkle },
    Bone { name: "l_shank", kind: SegmentKind::Shank, proximal: Joint::LKnee, distal: Joint::LAnkle },
    Bone { name: "r_foot", kind: SegmentKind::Foot, proximal: Joint::RAnkle, distal: Joint::RToe },
    Bone { name: "l_foot", kind: SegmentKind::Foot, proximal: Joint::LAnkle, distal: Joint::LToe },
];

/// Where a bone's CoM lies along it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ComMode {
    /// At the cylinder centre (the paper).
    #[default]
    CylinderCentre,
    /// At de Leva's along-segment position from the proximal end.
    DeLeva,
}

/// A bone as a cylinder, for one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    /// The bone.
    pub bone: Bone,
    /// Mass, kg.
    pub mass_kg: f64,
    /// Length, m.
    pub length_m: f64,
    /// Radius from `r = sqrt(m / (pi l rho))`, m.
    pub radius_m: f64,
    /// CoM position, m (frame of the joint centres).
    pub com_m: [f64; 3],
}

/// The mass model of one subject: bone masses and where their CoMs lie.
#[derive(Debug, Clone, PartialEq)]
pub struct MassModel {
    /// Mass of each bone of [`BONES`], kg; they sum to the body mass.
    pub bone_mass_kg: [f64; 14],
    /// Fraction along each bone (from proximal) of its CoM.
    pub com_fraction: [f64; 14],
    /// Body mass, kg.
    pub body_mass_kg: f64,
}

impl MassModel {
    /// The model of `subject` with bone CoMs placed by `mode`. The de Leva fractions are scaled
    /// so the bone masses sum exactly to the body mass.
    pub fn new(subject: &Subject, mode: ComMode) -> Self {
        let total_pct: f64 = BONES.iter().map(|b| b.kind.de_leva(subject.sex).0).sum();
        let mut bone_mass_kg = [0.0; 14];
        let mut com_fraction = [0.5; 14];
        for (i, b) in BONES.iter().enumerate() {
            let (pct, com_pct) = b.kind.de_leva(subject.sex);
            bone_mass_kg[i] = subject.mass_kg * pct / total_pct;
            if mode == ComMode::DeLeva {
                com_fraction[i] = com_pct / 100.0;
            }
        }
        MassModel { bone_mass_kg, com_fraction, body_mass_kg: subject.mass_kg }
    }

    /// Whole-body CoM of one frame of joint centres (indexed by [`Joint::index`]).
    pub fn com(&self, joints: &[[f64; 3]]) -> [f64; 3] {
        let mut acc = [0.0; 3];
        for (i, b) in BONES.iter().enumerate() {
            let p = joints[b.proximal.index()];
            let d = joints[b.distal.index()];
            let f = self.com_fraction[i];
            let w = self.bone_mass_kg[i];
            for k in 0..3 {
                acc[k] += w * (p[k] + f * (d[k] - p[k]));
            }
        }
        acc.map(|a| a / self.body_mass_kg)
    }

    /// The cylinders of one frame.
    pub fn cylinders(&self, joints: &[[f64; 3]]) -> Vec<Cylinder> {
        BONES
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let p = joints[b.proximal.index()];
                let d = joints[b.distal.index()];
                let length_m = dist(p, d);
                let mass_kg = self.bone_mass_kg[i];
                let f = self.com_fraction[i];
                Cylinder {
                    bone: *b,
                    mass_kg,
                    length_m,
                    radius_m: (mass_kg / (std::f64::consts::PI * length_m * DENSITY_KG_PER_M3)).sqrt(),
                    com_m: [0, 1, 2].map(|k| p[k] + f * (d[k] - p[k])),
                }
            })
            .collect()
    }
}

/// Euclidean distance.
pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A skeleton laid out on axes so each bone's midpoint is obvious.
    fn skeleton() -> Vec<[f64; 3]> {
        let mut j = vec![[0.0; 3]; 19];
        let set = |j: &mut Vec<[f64; 3]>, joint: Joint, p: [f64; 3]| j[joint.index()] = p;
        set(&mut j, Joint::HeadTop, [0.0, 0.0, 1.8]);
        set(&mut j, Joint::Neck, [0.0, 0.0, 1.5]);
        set(&mut j, Joint::Pelvis, [0.0, 0.0, 1.0]);
        set(&mut j, Joint::RShoulder, [0.0, -0.2, 1.5]);
        set(&mut j, Joint::LShoulder, [0.0, 0.2, 1.5]);
        // Right arm straight out sideways, left arm straight forward.
        set(&mut j, Joint::RElbow, [0.0, -0.5, 1.5]);
        set(&mut j, Joint::RWrist, [0.0, -0.8, 1.5]);
        set(&mut j, Joint::RHand, [0.0, -0.9, 1.5]);
        set(&mut j, Joint::LElbow, [0.3, 0.2, 1.5]);
        set(&mut j, Joint::LWrist, [0.6, 0.2, 1.5]);
        set(&mut j, Joint::LHand, [0.7, 0.2, 1.5]);
        set(&mut j, Joint::RHip, [0.0, -0.1, 1.0]);
        set(&mut j, Joint::LHip, [0.0, 0.1, 1.0]);
        set(&mut j, Joint::RKnee, [0.0, -0.1, 0.5]);
        set(&mut j, Joint::LKnee, [0.0, 0.1, 0.5]);
        set(&mut j, Joint::RAnkle, [0.0, -0.1, 0.1]);
        set(&mut j, Joint::LAnkle, [0.0, 0.1, 0.1]);
        set(&mut j, Joint::RToe, [0.2, -0.1, 0.0]);
        set(&mut j, Joint::LToe, [0.2, 0.1, 0.0]);
        j
    }

    #[test]
    fn cylinder_model_matches_hand_computation() {
        let subject = Subject { id: "T".into(), mass_kg: 100.0, height_m: 1.8, sex: Sex::Male };
        let model = MassModel::new(&subject, ComMode::CylinderCentre);
        let com = model.com(&skeleton());
        // By hand, male de Leva masses for 100 kg (they sum to 100.00 %): the x (forward) CoM is
        // the left forearm (1.62 kg at 0.45) + left hand (0.61 kg at 0.65) + left upper arm
        // (2.71 kg at 0.15) + two feet (1.37 kg each at 0.1) over 100 kg.
        let x = (2.71 * 0.15 + 1.62 * 0.45 + 0.61 * 0.65 + 2.0 * 1.37 * 0.1) / 100.0;
        // y: right arm (-0.35, -0.65, -0.85) and left arm (+0.2 each), legs cancel.
        let y = (2.71 * (-0.35) + 1.62 * (-0.65) + 0.61 * (-0.85) + (2.71 + 1.62 + 0.61) * 0.2) / 100.0;
        // z: head 1.65, trunk 1.25, arms 1.5, thighs 0.75, shanks 0.3, feet 0.05.
        let z = (6.94 * 1.65
            + 43.46 * 1.25
            + 2.0 * (2.71 + 1.62 + 0.61) * 1.5
            + 2.0 * 14.16 * 0.75
            + 2.0 * 4.33 * 0.3
            + 2.0 * 1.37 * 0.05)
            / 100.0;
        assert!((com[0] - x).abs() < 1e-12, "{} vs {x}", com[0]);
        assert!((com[1] - y).abs() < 1e-12, "{} vs {y}", com[1]);
        assert!((com[2] - z).abs() < 1e-12, "{} vs {z}", com[2]);

        // Radius of the trunk cylinder: 43.46 kg over 0.5 m at 1000 kg/m^3.
        let cyl = model.cylinders(&skeleton());
        let trunk = cyl.iter().find(|c| c.bone.name == "trunk").unwrap();
        assert!((trunk.radius_m - (43.46 / (std::f64::consts::PI * 0.5 * 1000.0)).sqrt()).abs() < 1e-12);
        let total: f64 = cyl.iter().map(|c| c.mass_kg).sum();
        assert!((total - 100.0).abs() < 1e-9);
    }

    #[test]
    fn de_leva_mode_moves_bone_coms() {
        let subject = Subject { id: "T".into(), mass_kg: 60.0, height_m: 1.6, sex: Sex::Female };
        let model = MassModel::new(&subject, ComMode::DeLeva);
        let c = model.cylinders(&skeleton());
        let head = c.iter().find(|c| c.bone.name == "head_neck").unwrap();
        // 48.41 % of the way from the vertex (1.8) to the neck (1.5).
        assert!((head.com_m[2] - (1.8 - 0.4841 * 0.3)).abs() < 1e-12);
        let total_pct = 6.68 + 42.57 + 2.0 * (2.55 + 1.38 + 0.56 + 14.78 + 4.81 + 1.29);
        assert!((head.mass_kg - 60.0 * 6.68 / total_pct).abs() < 1e-12);
    }

    #[test]
    fn joint_names_round_trip() {
        for j in Joint::ALL {
            assert_eq!(Joint::from_name(j.name()), Some(j));
            assert_eq!(Joint::ALL[j.index()], j);
        }
    }
}
