//! An arm's URDF mounted on a hovercraft base (`pushoff-agent mount`): a lab's manipulator made a
//! pushoff robot, as the shipped iiwabot is the KUKA iiwa arm on an 80 kg base.
//!
//! The arm's URDF text is kept as it is (its comments and licence with it); the base is written
//! after its `<robot>` tag and the knob before `</robot>`: a root link `floor`, prismatic joints
//! `base_x` and `base_y` along the floor, a passive yaw `base_yaw` under the box `body` (its
//! centre `base_height_m` above the floor), the arm's root fixed to the body at `mount_xyz` /
//! `mount_rpy` (`arm_mount`), and a sphere `knob` fixed to the hand (`knob_mount`). A robot TOML
//! drafted beside it names these parts, with the iiwabot's gains scaled by the robot's mass and
//! what only its maker can know (the rest pose) marked EDIT.

use std::collections::BTreeSet;
use std::fmt::Write as _;

/// What `mount` makes of an arm: where it sits on the base, the base and the knob.
#[derive(Debug, Clone, PartialEq)]
pub struct MountOptions {
    /// The robot's name (the TOML's `name`, a key chunk).
    pub name: String,
    /// The arm's root in the body frame (x forward, y left, z up from the body's centre), m.
    pub mount_xyz: [f64; 3],
    /// The arm root's orientation on the body, roll, pitch, yaw (URDF's rpy), rad.
    pub mount_rpy: [f64; 3],
    /// The base box's mass, kg.
    pub base_mass_kg: f64,
    /// The base box's size x, y, z, m.
    pub base_size_m: [f64; 3],
    /// Height of the box's centre above the floor, m (half its height: it sits on the floor).
    pub base_height_m: Option<f64>,
    /// The arm link the knob is fixed to (default: the tip of the arm's longest chain of
    /// revolute joints, on through fixed joints to where the tree branches, e.g. a gripper's hand).
    pub hand_link: Option<String>,
    /// The knob's centre in the hand link's frame, m.
    pub knob_xyz: [f64; 3],
    /// The knob's radius, m.
    pub knob_radius_m: f64,
    /// The knob's mass, kg.
    pub knob_mass_kg: f64,
}

impl MountOptions {
    /// The iiwabot's base and knob for an arm named `name`: an 80 kg box of 0.8 x 0.6 x 0.4 m,
    /// the arm at its front right corner pointing forward (the iiwa's z axis along the body's
    /// x), a 4 cm knob 8.5 cm along the hand's z axis.
    // The iiwabot's URDF spells the right angle with 10 decimals; the same digits give the same
    // robot to the last bit.
    #[allow(clippy::approx_constant)]
    pub fn iiwabot_like(name: &str) -> MountOptions {
        MountOptions {
            name: name.to_owned(),
            mount_xyz: [0.3, -0.3, 0.0],
            mount_rpy: [1.5707963268, 0.0, 1.5707963268],
            base_mass_kg: 80.0,
            base_size_m: [0.8, 0.6, 0.4],
            base_height_m: None,
            hand_link: None,
            knob_xyz: [0.0, 0.0, 0.085],
            knob_radius_m: 0.04,
            knob_mass_kg: 0.3,
        }
    }
}

/// Why an arm could not be mounted.
#[derive(Debug, thiserror::Error)]
pub enum MountError {
    /// The arm's URDF does not parse.
    #[error("the arm's URDF does not parse: {0}")]
    Parse(String),
    /// The arm's URDF has no single root link.
    #[error("the arm's URDF has {count} root links ({names}): an arm has one, the link it is mounted by")]
    Roots {
        /// How many.
        count: usize,
        /// Their names.
        names: String,
    },
    /// Names of the arm that the base would take.
    #[error(
        "the arm's URDF already names {0} (the base and knob `mount` adds use these names: rename them in the arm's URDF)"
    )]
    Clash(String),
    /// The arm's URDF does not parse or is no tree of possible links and joints (what the robot
    /// loader refuses). Not a `source`: the message says it, and said again by an error chain.
    #[error("the arm's URDF: {0}")]
    Urdf(crate::urdf_model::UrdfError),
    /// The hand link named is not one of the arm's links.
    #[error("--hand {0:?} is not a link of the arm's URDF")]
    NoHand(String),
    /// Too few moving joints from the arm's root to its hand.
    #[error("the chain from {root} to {hand} has {joints} moving joints: a pushing arm needs at least 2")]
    ShortChain {
        /// The arm's root.
        root: String,
        /// The hand.
        hand: String,
        /// Moving joints on the chain.
        joints: usize,
    },
    /// A number that makes no base.
    #[error("{what} = {value} must be finite and positive")]
    Bad {
        /// Which option.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A robot name that is no key chunk.
    #[error(transparent)]
    Name(#[from] pushoff_proto::ProtoError),
}

impl From<crate::urdf_model::UrdfError> for MountError {
    fn from(e: crate::urdf_model::UrdfError) -> MountError {
        MountError::Urdf(e)
    }
}

/// The robot `mount` wrote: its URDF and a first robot TOML.
#[derive(Debug, Clone, PartialEq)]
pub struct Mounted {
    /// The arm's URDF text with the base and knob.
    pub urdf: String,
    /// A robot TOML for it (its `urdf` is `{name}.urdf`, beside it).
    pub toml: String,
    /// The hand the knob is on.
    pub hand_link: String,
    /// The arm's moving joints from its root to the hand.
    pub arm_joints: Vec<String>,
    /// The arm's other moving joints (a gripper's fingers, say), locked in the TOML's `[hold]`.
    pub locked_joints: Vec<String>,
    /// The arm's links whose inertia no rigid body has, balanced (`balance_inertia = true`).
    pub balanced_links: Vec<String>,
    /// The robot's mass, kg (base, arm and knob).
    pub mass_kg: f64,
}

/// The names `mount` adds: links, then joints.
pub const MOUNT_LINKS: [&str; 5] = ["floor", "base_x_link", "base_y_link", "body", "knob"];
/// The joints `mount` adds.
pub const MOUNT_JOINTS: [&str; 5] = ["base_x", "base_y", "base_yaw", "arm_mount", "knob_mount"];

/// The iiwabot's mass, kg, which the drafted gains are scaled from.
const IIWABOT_MASS_KG: f64 = 97.8;

fn positive(what: &'static str, value: f64) -> Result<f64, MountError> {
    if value.is_finite() && value > 0.0 { Ok(value) } else { Err(MountError::Bad { what, value }) }
}

fn moving(j: &urdf_rs::Joint) -> bool {
    !matches!(j.joint_type, urdf_rs::JointType::Fixed)
}

/// The hand `mount` takes when none is given: the link below the most revolute (or continuous)
/// joints, nearest the root on a tie (so a gripper's sliding fingers are not the arm's), then on
/// through fixed joints while a link has exactly one child and its joint is fixed (a flange, a
/// tool frame, a hand: not past where a gripper's fingers branch off).
fn default_hand(urdf: &urdf_rs::Robot) -> String {
    let turning = |link: &str| -> usize {
        let mut n = 0;
        let mut at = link;
        while let Some(j) = urdf.joints.iter().find(|j| j.child.link == at) {
            n += usize::from(matches!(j.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous));
            at = &j.parent.link;
        }
        n
    };
    let ranked = urdf.links.iter().map(|l| (turning(&l.name), &l.name));
    let tip = ranked.fold(None::<(usize, &String)>, |best, c| match best {
        Some(b) if b.0 >= c.0 => Some(b),
        _ => Some(c),
    });
    let Some((_, tip)) = tip else { return String::new() };
    let mut hand = tip.as_str();
    loop {
        let children: Vec<&urdf_rs::Joint> = urdf.joints.iter().filter(|j| j.parent.link == hand).collect();
        match children.as_slice() {
            [only] if !moving(only) => hand = &only.child.link,
            _ => return hand.to_owned(),
        }
    }
}

/// Mounts the arm of URDF text `arm` on a hovercraft base as `options` say.
pub fn mount(arm: &str, options: &MountOptions) -> Result<Mounted, MountError> {
    pushoff_proto::keys::validate_robot_name(&options.name)?;
    let mut urdf = crate::urdf_model::parse_urdf(arm)?;
    // A vendor's inertias that no rigid body has are balanced, as the drafted TOML will ask
    // the loader to; then the loader's checks of a URDF (a tree of possible links and joints),
    // before the walks below rely on it.
    let balanced_links = crate::urdf_model::balance_inertia(&mut urdf);
    crate::urdf_model::validate_urdf(&urdf)?;
    let sizes = options.base_size_m.map(|v| ("--base-size", v));
    let scalars = [
        ("--base-mass", options.base_mass_kg),
        ("--knob-radius", options.knob_radius_m),
        ("--knob-mass", options.knob_mass_kg),
    ];
    for (what, v) in scalars.into_iter().chain(sizes) {
        positive(what, v)?;
    }
    let height = positive("--base-height", options.base_height_m.unwrap_or(options.base_size_m[2] / 2.0))?;
    for v in options.mount_xyz.iter().chain(&options.mount_rpy).chain(&options.knob_xyz) {
        if !v.is_finite() {
            return Err(MountError::Bad { what: "--mount-xyz, --mount-rpy and --knob-xyz", value: *v });
        }
    }
    let mut clashes: Vec<String> = urdf
        .links
        .iter()
        .filter(|l| MOUNT_LINKS.contains(&l.name.as_str()))
        .map(|l| format!("link {:?}", l.name))
        .collect();
    clashes.extend(
        urdf.joints.iter().filter(|j| MOUNT_JOINTS.contains(&j.name.as_str())).map(|j| format!("joint {:?}", j.name)),
    );
    if !clashes.is_empty() {
        return Err(MountError::Clash(clashes.join(", ")));
    }
    let children: BTreeSet<&str> = urdf.joints.iter().map(|j| j.child.link.as_str()).collect();
    let roots: Vec<&str> = urdf.links.iter().map(|l| l.name.as_str()).filter(|n| !children.contains(n)).collect();
    let [root] = roots.as_slice() else {
        return Err(MountError::Roots { count: roots.len(), names: roots.join(", ") });
    };
    // The moving joints from the root down to each link.
    let chain_to = |link: &str| -> Vec<String> {
        let mut chain = Vec::new();
        let mut at = link;
        while let Some(j) = urdf.joints.iter().find(|j| j.child.link == at) {
            if moving(j) {
                chain.push(j.name.clone());
            }
            at = &j.parent.link;
        }
        chain.reverse();
        chain
    };
    let hand = match &options.hand_link {
        Some(h) if urdf.links.iter().any(|l| &l.name == h) => h.clone(),
        Some(h) => return Err(MountError::NoHand(h.clone())),
        None => default_hand(&urdf),
    };
    let arm_joints = chain_to(&hand);
    let locked: Vec<&urdf_rs::Joint> =
        urdf.joints.iter().filter(|j| moving(j) && !arm_joints.contains(&j.name)).collect();
    let locked_joints: Vec<String> = locked.iter().map(|j| j.name.clone()).collect();
    if arm_joints.len() < 2 {
        return Err(MountError::ShortChain { root: (*root).to_owned(), hand, joints: arm_joints.len() });
    }
    let arm_mass: f64 = urdf.links.iter().map(|l| l.inertial.mass.value).sum();
    let mass_kg = options.base_mass_kg + arm_mass + options.knob_mass_kg;

    let v3 = |v: [f64; 3]| format!("{} {} {}", v[0], v[1], v[2]);
    let [sx, sy, sz] = options.base_size_m;
    let m = options.base_mass_kg;
    let (ixx, iyy, izz) =
        (m / 12.0 * (sy * sy + sz * sz), m / 12.0 * (sx * sx + sz * sz), m / 12.0 * (sx * sx + sy * sy));
    // A prismatic joint along the floor and the near-massless link it moves.
    let slide = |joint: &str, parent: &str, child: &str, axis: &str| {
        format!(
            r#"  <joint name="{joint}" type="prismatic">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="{axis}"/>
    <limit lower="-100" upper="100" effort="0" velocity="100"/>
  </joint>
  <link name="{child}">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.001"/>
      <inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/>
    </inertial>
  </link>
"#
        )
    };
    let mut base = String::new();
    let _ = write!(
        base,
        r#"
  <!-- Added by `pushoff-agent mount`: the hovercraft base (prismatic x and y on a frictionless
       floor, a passive yaw, the body box) and the arm's root {root} fixed to the body. -->
  <link name="floor"/>
{x}{y}  <joint name="base_yaw" type="continuous">
    <parent link="base_y_link"/>
    <child link="body"/>
    <origin xyz="0 0 {height}" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0" effort="0" velocity="100"/>
  </joint>
  <link name="body">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="{m}"/>
      <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="{size}"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><box size="{size}"/></geometry></collision>
  </link>
  <joint name="arm_mount" type="fixed">
    <parent link="body"/>
    <child link="{root}"/>
    <origin xyz="{xyz}" rpy="{rpy}"/>
  </joint>
"#,
        x = slide("base_x", "floor", "base_x_link", "1 0 0"),
        y = slide("base_y", "base_x_link", "base_y_link", "0 1 0"),
        size = v3(options.base_size_m),
        xyz = v3(options.mount_xyz),
        rpy = v3(options.mount_rpy),
    );
    let r = options.knob_radius_m;
    let i = 0.4 * options.knob_mass_kg * r * r;
    let knob = format!(
        r#"  <!-- Added by `pushoff-agent mount`: the knob the hand pushes with. -->
  <joint name="knob_mount" type="fixed">
    <parent link="{hand}"/>
    <child link="knob"/>
    <origin xyz="{xyz}" rpy="0 0 0"/>
  </joint>
  <link name="knob">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="{mass}"/>
      <inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/>
    </inertial>
    <visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="{r}"/></geometry></visual>
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="{r}"/></geometry></collision>
  </link>
"#,
        xyz = v3(options.knob_xyz),
        mass = options.knob_mass_kg,
    );
    // After the <robot ...> tag, before the last </robot>.
    let open = arm.find("<robot").and_then(|at| arm[at..].find('>').map(|end| at + end + 1));
    let close = arm.rfind("</robot>");
    let (Some(open), Some(close)) = (open, close) else {
        return Err(MountError::Parse("no <robot> ... </robot> element".into()));
    };
    let mut text = String::with_capacity(arm.len() + base.len() + knob.len());
    text.push_str(&arm[..open]);
    text.push_str(&base);
    text.push_str(&arm[open..close]);
    text.push_str(&knob);
    text.push_str(&arm[close..]);

    let scale = mass_kg / IIWABOT_MASS_KG;
    let n = arm_joints.len();
    // The rest pose at 0, kept within each joint's limits (the loader refuses one outside).
    let zeros = arm_joints
        .iter()
        .map(|name| urdf.joints.iter().find(|j| &j.name == name).map_or_else(|| "0.0".to_owned(), zero_within_limits))
        .collect::<Vec<_>>()
        .join(", ");
    let toml = format!(
        r#"# {name}: drafted by `pushoff-agent mount` (the arm of its URDF on a hovercraft base, {mass_kg:.1} kg
# in all). Check it with `pushoff-agent describe --robot {name}.toml`, then `copy-scale`; what
# is marked EDIT only the arm's maker knows. Paths are relative to this file.
name = "{name}"
urdf = "{name}.urdf"
{balance}
[arm]
base_link = "body"
end_link = "knob"
# EDIT: the rest pose of the arm's {n} joints ({joints}), rad: a pose that holds the
# knob ahead of and to the right of the shoulder, clear of the body (the iiwabot's folds its
# elbow: [0.0, 0.6, 0.0, 2.0, 0.0, 0.0, 0.0]).
neutral_q_rad = [{zeros}]

# Cartesian impedance gains: the iiwabot's scaled by mass ({scale:.3} x its {IIWABOT_MASS_KG} kg).
[gains]
kp_x = {kp_x:.1}
kd_x = {kd_x:.1}
kp_q = 25.0
kd_q = 2.0
null_space_projection = {redundant}   # {n} DoF for a 3-D position task
damping = "hand"

[locomotion]
model = "hovercraft"
root_link = "floor"
planar_joints = ["base_x", "base_y"]
yaw_joint = "base_yaw"
body_link = "body"
# The arm swinging to its freemotion pose turns the base; this drive holds the heading until
# first contact (then the yaw is passive). The iiwabot's, scaled by mass.
approach_yaw_hold = [{yaw_kp:.1}, {yaw_kd:.1}]

[scenario]
wall_friction = 0.5

[skill]
# EDIT: the upper bound of 1/k, m/N (the iiwabot's; the PushBot's 0.02, the Ballbot's 0.002).
inv_k_max = 0.003
{hold}"#,
        hold = hold_table(&locked),
        name = options.name,
        joints = arm_joints.join(", "),
        kp_x = 2500.0 * scale,
        kd_x = 250.0 * scale,
        redundant = n > 3,
        yaw_kp = 2000.0 * scale,
        yaw_kd = 400.0 * scale,
        balance = balance_line(&balanced_links),
    );
    Ok(Mounted { urdf: text, toml, hand_link: hand, arm_joints, locked_joints, balanced_links, mass_kg })
}

/// The TOML's `balance_inertia` line, said why, when the arm has links to balance.
fn balance_line(links: &[String]) -> String {
    if links.is_empty() {
        return String::new();
    }
    let names: Vec<String> = links.iter().map(|l| format!("{l:?}")).collect();
    format!(
        "# The URDF's inertia of {} has principal moments no rigid body has (the two smaller sum\n\
         # to less than the largest): the loader replaces them by their mean, as MuJoCo's\n\
         # `balanceinertia` does. Better: correct the <inertia> and remove this line.\n\
         balance_inertia = true\n",
        names.join(", ")
    )
}

/// 0 kept within joint `j`'s limits (those of a revolute or prismatic joint), as TOML.
fn zero_within_limits(j: &urdf_rs::Joint) -> String {
    let at = match j.joint_type {
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic => 0.0_f64.max(j.limit.lower).min(j.limit.upper),
        _ => 0.0,
    };
    format!("{at:?}")
}

/// A `[hold]` table locking the arm's moving joints off its chain, each at 0 kept within its
/// limits (a gripper's fingers: a lock removes their DoFs from the simulation).
fn hold_table(locked: &[&urdf_rs::Joint]) -> String {
    if locked.is_empty() {
        return String::new();
    }
    let names: Vec<String> = locked.iter().map(|j| format!("{:?}", j.name)).collect();
    let q: Vec<String> = locked.iter().map(|j| zero_within_limits(j)).collect();
    format!(
        "\n# The arm's other moving joints (off the chain to the hand: a gripper's, say), locked in\n\
         # simulation at q (0 within their limits; EDIT to hold them elsewhere).\n\
         [hold]\n\
         joints = [{}]\n\
         q = [{}]\n\
         kp = 0.0\n\
         kd = 0.0\n\
         mode = \"locked\"\n",
        names.join(", "),
        q.join(", ")
    )
}
