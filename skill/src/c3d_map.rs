//! A label map beside the C3D file it is for: which of its labels the file lacks
//! ([`fit_label_map`]), and a first draft of a map for a file ([`draft_label_map`]), so that a lab
//! bringing its own recordings writes its map once, from what the file holds.

use crate::body::Joint;
use crate::c3d::{C3dInfo, LabelMap, WallSensor, label_columns};

/// How a label map's labels meet a C3D file's ([`fit_label_map`]).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct MapFit {
    /// Every joint of pushoff's skeleton, in [`Joint::ALL`]'s order.
    pub joints: Vec<JointFit>,
    /// What the map's `[wall]` asks of the file that the file does not have, in words (empty
    /// when the file has it).
    pub wall: Vec<String>,
}

/// One joint of a [`MapFit`].
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct JointFit {
    /// The joint's name (`RHand`).
    pub joint: &'static str,
    /// The labels the map names for it, with the map's `label_prefix`; `None` when the map
    /// does not map the joint.
    pub labels: Option<Vec<String>>,
    /// Those of `labels` the file's `POINT:LABELS` lacks.
    pub missing: Vec<String>,
}

impl MapFit {
    /// Whether every joint is mapped to labels the file has, and the wall sensor is there.
    pub fn fits(&self) -> bool {
        self.wall.is_empty()
            && self.joints.iter().all(|j| j.labels.as_ref().is_some_and(|l| !l.is_empty()) && j.missing.is_empty())
    }
}

/// Which labels of `map` the file described by `info` lacks, joint by joint, and whether it has
/// the wall sensor the map names (platform or analog channels). Units, gaps and the subject are
/// checked by [`crate::import_c3d`], which reads the frames.
pub fn fit_label_map(info: &C3dInfo, map: &LabelMap) -> MapFit {
    let joints = Joint::ALL
        .iter()
        .map(|j| {
            let columns = map.joints.get(j.name()).map(|ls| label_columns(map, ls, &info.point_labels, info.n_points));
            let missing = columns.iter().flatten().filter(|(_, k)| k.is_none()).map(|(full, _)| full.clone()).collect();
            let labels = columns.map(|c| c.into_iter().map(|(full, _)| full).collect());
            JointFit { joint: j.name(), labels, missing }
        })
        .collect();
    let mut wall = Vec::new();
    match map.wall.sensor() {
        Err(why) => wall.push(why.to_owned()),
        Ok(WallSensor::Platform(p)) => {
            if p == 0 || p > info.platforms.len() {
                wall.push(format!("wall.platform = {p}, but the file has {} force platforms", info.platforms.len()));
            }
        }
        Ok(WallSensor::Channels(chs)) => {
            if chs.len() != 6 {
                wall.push(format!("wall.channels has {} labels, expected 6 (Fx Fy Fz Mx My Mz)", chs.len()));
            }
            for l in chs.iter().filter(|l| !info.analog_labels.contains(l)) {
                wall.push(format!("ANALOG:LABELS has no {l:?} (in wall.channels)"));
            }
        }
    }
    MapFit { joints, wall }
}

/// Marker sets pushoff recognises per joint, best first: the joint centres that Plug-in Gait and
/// pyCGM2 models write as points (`RSJC`, `RHJC`, ...), then the standard Plug-in Gait markers
/// (a joint centre as the mean of markers about it, as in `examples/label-maps/plug-in-gait.toml`).
const KNOWN: [(Joint, &[&[&str]]); 19] = [
    (Joint::HeadTop, &[&["LFHD", "RFHD", "LBHD", "RBHD"]]),
    (Joint::Neck, &[&["C7", "CLAV"]]),
    (Joint::RShoulder, &[&["RSJC"], &["RSHO"]]),
    (Joint::LShoulder, &[&["LSJC"], &["LSHO"]]),
    (Joint::RElbow, &[&["REJC"], &["RELB"]]),
    (Joint::LElbow, &[&["LEJC"], &["LELB"]]),
    (Joint::RWrist, &[&["RWJC"], &["RWRA", "RWRB"]]),
    (Joint::LWrist, &[&["LWJC"], &["LWRA", "LWRB"]]),
    (Joint::RHand, &[&["RFIN"]]),
    (Joint::LHand, &[&["LFIN"]]),
    (Joint::Pelvis, &[&["LHJC", "RHJC"], &["LASI", "RASI", "LPSI", "RPSI"], &["LASI", "RASI", "SACR"]]),
    (Joint::RHip, &[&["RHJC"], &["RASI", "RPSI"]]),
    (Joint::LHip, &[&["LHJC"], &["LASI", "LPSI"]]),
    (Joint::RKnee, &[&["RKJC"], &["RKNE"]]),
    (Joint::LKnee, &[&["LKJC"], &["LKNE"]]),
    (Joint::RAnkle, &[&["RAJC"], &["RANK"]]),
    (Joint::LAnkle, &[&["LAJC"], &["LANK"]]),
    (Joint::RToe, &[&["RTOE"]]),
    (Joint::LToe, &[&["LTOE"]]),
];

/// The subject prefix most labels share (`Subject01:` of `Subject01:LASI`), if at least half of
/// them carry the same one.
fn common_prefix(labels: &[String]) -> Option<String> {
    let mut counts: std::collections::BTreeMap<&str, usize> = std::collections::BTreeMap::new();
    for l in labels {
        if let Some((p, rest)) = l.split_once(':')
            && !p.is_empty()
            && !rest.is_empty()
        {
            *counts.entry(p).or_default() += 1;
        }
    }
    let (p, n) = counts.into_iter().max_by_key(|&(p, n)| (n, std::cmp::Reverse(p)))?;
    (2 * n >= labels.len()).then(|| format!("{p}:"))
}

/// A TOML string.
fn quoted(s: &str) -> String {
    toml::Value::String(s.to_owned()).to_string()
}

/// A list of TOML strings.
fn quoted_list(items: &[String]) -> String {
    format!("[{}]", items.iter().map(|s| quoted(s)).collect::<Vec<_>>().join(", "))
}

/// A first draft of a label map for the file that `info` describes (`file` names it in the
/// draft's comments): each joint mapped to the first marker set of Plug-in Gait or pyCGM2 names
/// the file holds (case aside, after a subject prefix most labels share), a commented line
/// naming what was looked for where none is there; the wall on force platform 1 with every
/// platform listed, or the analog channels listed when there is none; the subject and condition
/// as placeholders to edit. What it cannot know (which plate is in the wall, the wall's pose in
/// the lab, who the subject was, which push this is) it says so in comments, and a draft with
/// an unmapped joint is refused by the import naming it.
pub fn draft_label_map(info: &C3dInfo, file: &str) -> String {
    let prefix = common_prefix(&info.point_labels);
    let p = prefix.as_deref().unwrap_or("");
    // The file's spelling of a known name (after the prefix), matched without regard to case;
    // else a label that is the name and a model's suffix (pyCGM2's `LHJC_CGM_2.4`).
    let labels: Vec<&str> = info.point_labels.iter().take(info.n_points).filter_map(|l| l.strip_prefix(p)).collect();
    let spelled = |name: &str| -> Option<String> {
        let suffixed = |l: &&str| {
            l.len() > name.len() + 1
                && l.is_char_boundary(name.len())
                && l[..name.len()].eq_ignore_ascii_case(name)
                && l[name.len()..].starts_with('_')
        };
        let mut all = labels.iter().copied();
        all.clone().find(|l| l.eq_ignore_ascii_case(name)).or_else(|| all.find(suffixed)).map(str::to_owned)
    };
    let mut out = String::new();
    let mut line = |s: &str| {
        out.push_str(s);
        out.push('\n');
    };
    line(&format!("# A draft label map for {file}, made by `pushoff inspect-c3d --draft-map`: check every line,"));
    line("# edit [wall], [subject] and [condition] (or leave those two out and give each trial's in a");
    line("# trial sheet: `pushoff import-c3d --map THIS.toml --trials trials.csv --out recordings`), then");
    line(&format!("#   pushoff import-c3d {file} --map THIS.toml --out {}.mcap", file.trim_end_matches(".c3d")));
    line("# Format: the module docs of skill/src/c3d.rs (pushoff-skill).");
    line(&format!("# The file: {}.", info.summary()));
    line("");
    match &prefix {
        Some(p) => line(&format!("label_prefix = {}    # most of the file's labels carry it", quoted(p))),
        None => line("# label_prefix = \"Subject01:\"   # if the labels carry the subject's name"),
    }
    line("max_gap_frames = 10             # marker gaps up to this many frames are filled linearly");
    line("");
    line("[joints]                        # each joint centre: the mean of the labels listed");
    let mut unmapped = 0;
    for (joint, sets) in KNOWN {
        let found = sets.iter().find_map(|set| set.iter().map(|n| spelled(n)).collect::<Option<Vec<String>>>());
        match found {
            Some(labels) => line(&format!("{} = {}", joint.name(), quoted_list(&labels))),
            None => {
                unmapped += 1;
                let tried: Vec<String> = sets.iter().map(|s| s.join("+")).collect();
                line(&format!(
                    "# {} = []   # none of {} in this file: name this joint's labels",
                    joint.name(),
                    tried.join(", ")
                ));
            }
        }
    }
    if unmapped > 0 {
        line(&format!("# {unmapped} joints above are not mapped yet: the import refuses the map until they are."));
    }
    line("");
    line("[wall]");
    if info.platforms.is_empty() {
        if info.n_analog >= 6 {
            line("# The file has no force platform: name the wall sensor's six analog channels (Fx Fy Fz Mx My Mz,");
            line("# the force applied to the sensor), with force_scale, torque_scale and sensor_axes if needed.");
            line(&format!("# Its analog labels: {}", info.analog_labels.join(", ")));
            line("# channels = [\"Fx\", \"Fy\", \"Fz\", \"Mx\", \"My\", \"Mz\"]");
        } else {
            line("# The file has no force platform and fewer than six analog channels: it records no wall force,");
            line("# and the import needs one (platform = N or channels = [six analog labels]).");
        }
    } else {
        line("platform = 1                    # the force platform in the wall (1-based); the file's:");
        for pl in &info.platforms {
            line(&format!(
                "#   {}: TYPE-{}, analog channels {:?}, peak |Fz| {:.0} N{}",
                pl.index,
                pl.plate_type,
                pl.channels,
                pl.peak_fz_n,
                if pl.calibrated { ", calibrated with its CAL_MATRIX" } else { "" }
            ));
        }
        line(
            "platform_reports = \"reaction\"   # its channels give the force on the subject (most labs); or \"applied\"",
        );
    }
    line("origin_m = [0.0, 2.0, 0.0]      # EDIT: a point of the wall surface, lab frame, metres");
    line("along = [1.0, 0.0, 0.0]         # EDIT: wall x, along the wall in the direction of travel");
    line("normal = [0.0, -1.0, 0.0]       # EDIT: the wall's normal, pointing into the room");
    line("");
    line("[subject]                       # EDIT: who pushed (C3D files rarely carry it)");
    line("id = \"P01\"");
    line("mass_kg = 72.5");
    line("height_m = 1.78");
    line("sex = \"male\"                    # female or male: selects the de Leva segment table");
    line("");
    line("[condition]                     # EDIT: which push this is");
    line("name = \"walking-0-45\"           # SPEED-ENTRY-EXIT, degrees");
    line("repetition = 1");
    out
}
