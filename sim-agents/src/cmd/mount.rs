//! `pushoff-agent mount`: an arm's URDF on a hovercraft base, with a first robot TOML.

use std::path::PathBuf;

use anyhow::Context as _;
use pushoff_proto::outln;
use pushoff_sim::{MountOptions, mount};

/// What `mount` was asked to do (what is not given is the iiwabot's,
/// [`MountOptions::iiwabot_like`]).
#[derive(Debug, clap::Args)]
pub(crate) struct MountArgs {
    /// The arm's URDF (one root link, the one it is mounted by; meshes need not be there).
    #[arg(long)]
    arm: PathBuf,
    /// The robot's name: NAME.urdf and NAME.toml are written into --out.
    #[arg(long)]
    name: String,
    /// Folder to write into (made if missing).
    #[arg(long, default_value = ".")]
    out: PathBuf,
    /// The arm's root in the body frame (x forward, y left, z up from the box's centre), m
    /// [default: 0.3,-0.3,0, the iiwabot's front right corner].
    #[arg(long, value_parser = three, allow_hyphen_values = true)]
    mount_xyz: Option<[f64; 3]>,
    /// The arm root's roll, pitch and yaw on the body, rad [default: 1.5707963268,0,1.5707963268,
    /// the iiwabot's: the arm's z axis pointing forward].
    #[arg(long, value_parser = three, allow_hyphen_values = true)]
    mount_rpy: Option<[f64; 3]>,
    /// The base box's mass, kg [default: 80].
    #[arg(long)]
    base_mass: Option<f64>,
    /// The base box's size x, y, z, m [default: 0.8,0.6,0.4].
    #[arg(long, value_parser = three, allow_hyphen_values = true)]
    base_size: Option<[f64; 3]>,
    /// Height of the box's centre above the floor, m (default: half its height).
    #[arg(long)]
    base_height: Option<f64>,
    /// The link the knob is fixed to (default: the link below the most revolute joints, on
    /// through fixed joints while a link has one child: a gripper's hand, not a finger).
    #[arg(long)]
    hand: Option<String>,
    /// The knob's centre in the hand link's frame, m [default: 0,0,0.085].
    #[arg(long, value_parser = three, allow_hyphen_values = true)]
    knob_xyz: Option<[f64; 3]>,
    /// The knob's radius, m [default: 0.04].
    #[arg(long)]
    knob_radius: Option<f64>,
    /// The knob's mass, kg [default: 0.3].
    #[arg(long)]
    knob_mass: Option<f64>,
    /// Overwrite NAME.toml if it exists (by default an edited TOML is kept: the command stops).
    #[arg(long)]
    force: bool,
}

/// `X,Y,Z`: three numbers.
fn three(text: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p:?}: {e}")))
        .collect::<Result<_, _>>()?;
    <[f64; 3]>::try_from(v.as_slice()).map_err(|_| format!("three numbers X,Y,Z, not {}", v.len()))
}

pub(crate) fn mount_command(args: &MountArgs) -> anyhow::Result<()> {
    let text = std::fs::read_to_string(&args.arm).with_context(|| format!("{}", args.arm.display()))?;
    let d = MountOptions::iiwabot_like(&args.name);
    let options = MountOptions {
        mount_xyz: args.mount_xyz.unwrap_or(d.mount_xyz),
        mount_rpy: args.mount_rpy.unwrap_or(d.mount_rpy),
        base_mass_kg: args.base_mass.unwrap_or(d.base_mass_kg),
        base_size_m: args.base_size.unwrap_or(d.base_size_m),
        base_height_m: args.base_height,
        hand_link: args.hand.clone(),
        knob_xyz: args.knob_xyz.unwrap_or(d.knob_xyz),
        knob_radius_m: args.knob_radius.unwrap_or(d.knob_radius_m),
        knob_mass_kg: args.knob_mass.unwrap_or(d.knob_mass_kg),
        ..d
    };
    let mounted = mount(&text, &options).with_context(|| format!("{}", args.arm.display()))?;
    let (urdf, toml) = (args.out.join(format!("{}.urdf", args.name)), args.out.join(format!("{}.toml", args.name)));
    anyhow::ensure!(
        args.force || !toml.exists(),
        "{} exists (perhaps edited): remove it, give another --out, or --force to overwrite it",
        toml.display()
    );
    // Loaded as it will be read back, before anything is written.
    let robot = pushoff_sim::Robot::from_texts(&toml, &mounted.toml, &mounted.urdf)
        .with_context(|| format!("the mounted robot does not load (nothing written to {})", args.out.display()))?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("{}", args.out.display()))?;
    std::fs::write(&urdf, &mounted.urdf).with_context(|| format!("{}", urdf.display()))?;
    std::fs::write(&toml, &mounted.toml).with_context(|| format!("{}", toml.display()))?;
    outln!(
        "mount: {} and {}: {} ({}) from {} to the knob on {}{}, {:.1} kg",
        urdf.display(),
        toml.display(),
        pushoff_proto::count(mounted.arm_joints.len(), "arm joint"),
        mounted.arm_joints.join(", "),
        robot.config.arm.base_link,
        mounted.hand_link,
        if args.hand.is_none() {
            " (the link below the most revolute joints, on through fixed ones; --hand LINK for another)"
        } else {
            ""
        },
        mounted.mass_kg
    );
    if !mounted.locked_joints.is_empty() {
        outln!(
            "locked in [hold]: {} off the chain to the hand ({})",
            pushoff_proto::count(mounted.locked_joints.len(), "moving joint"),
            mounted.locked_joints.join(", ")
        );
    }
    if !mounted.balanced_links.is_empty() {
        outln!(
            "balance_inertia = true: the URDF's inertia of {} is no rigid body's (the two smaller principal moments sum to less than the largest); the loader replaces it by the mean of its moments (better: correct the <inertia>)",
            mounted.balanced_links.join(", ")
        );
    }
    outln!(
        "next: set [arm] neutral_q_rad in {} (marked EDIT), look with `pushoff-agent describe --robot {}`, then try it with `pushoff-agent copy-scale --robots {}`",
        toml.display(),
        toml.display(),
        toml.display()
    );
    Ok(())
}
