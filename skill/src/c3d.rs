//! C3D import: a lab's file plus a label map (TOML) becomes a [`Recording`].
//!
//! `c3dio` reads the file. The wall sensor is either a force platform (TYPE-1/2/3/4; forces are
//! computed here from the analog channels, with the TYPE-4 calibration matrix, which `c3dio` 0.8
//! drops, read from the raw parameter section) or six analog channels. Units come from
//! `POINT:UNITS` and `ANALOG:UNITS` unless the map overrides them. Marker gaps (negative
//! residual) up to `max_gap_frames` are filled linearly; longer gaps are an error naming the label.
//!
//! A label map (all lengths of the wall frame in metres, lab coordinates):
//!
//! ```toml
//! label_prefix = "IS070607:"     # optional, put before every label
//! max_gap_frames = 10            # optional
//! length_unit = "mm"             # optional, overrides POINT:UNITS
//!
//! [joints]                        # every joint of pushoff's skeleton: one label or the mean of several
//! Pelvis = ["LASI", "RASI", "LPSI", "RPSI"]
//! RShoulder = ["RSHO"]
//! # ...
//!
//! [wall]
//! platform = 1                    # 1-based FORCE_PLATFORM index
//! platform_reports = "reaction"   # or "applied": what its channels measure
//! # or, instead of a platform:
//! # channels = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"]   # with sensor_axes and scales
//! origin_m = [0.0, 0.0, 0.0]      # a point of the wall surface
//! along = [1.0, 0.0, 0.0]         # wall x: along the wall, direction of travel
//! normal = [0.0, 1.0, 0.0]        # wall y: normal into the room
//!
//! [subject]                       # optional when a trial sheet gives each trial's (crate::TrialSheet)
//! id = "P01"
//! mass_kg = 72.5
//! height_m = 1.78
//! sex = "male"
//!
//! [condition]                     # optional likewise
//! name = "walking-0-45"
//! repetition = 1
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use c3dio::{C3d, ForcePlatformType};
use pushoff_proto::{Condition, Subject, count};
use serde::{Deserialize, Serialize};

use crate::body::Joint;
use crate::error::FileError;
use crate::recording::{Pose, Recording, Wrench, pose_from_matrix};

/// What a C3D file holds, as read (forces in the plate frame, newtons).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct C3dInfo {
    /// Number of point frames.
    pub frames: usize,
    /// Point frame rate, Hz.
    pub point_rate_hz: f64,
    /// Number of points per frame.
    pub n_points: usize,
    /// Point labels (as many as points).
    pub point_labels: Vec<String>,
    /// `POINT:UNITS`.
    pub point_units: String,
    /// Analog rate, Hz.
    pub analog_rate_hz: f64,
    /// Number of analog channels.
    pub n_analog: usize,
    /// Analog channel labels (as many as channels; a channel without a label is empty).
    pub analog_labels: Vec<String>,
    /// Force platforms.
    pub platforms: Vec<PlatformInfo>,
}

impl C3dInfo {
    /// The file in one line: frames, rates, points, units, analog channels, platforms.
    pub fn summary(&self) -> String {
        let duration = if self.point_rate_hz > 0.0 { self.frames as f64 / self.point_rate_hz } else { f64::NAN };
        format!(
            "{} at {} Hz ({duration:.2} s), {} in {:?}, {} at {} Hz, {}",
            count(self.frames, "frame"),
            rate(self.point_rate_hz),
            count(self.n_points, "point"),
            self.point_units,
            count(self.n_analog, "analog channel"),
            rate(self.analog_rate_hz),
            count(self.platforms.len(), "force platform")
        )
    }
}

/// A rate as read (an f32 in the file) to the millihertz: 65.036, not 65.03642272949219.
fn rate(hz: f64) -> f64 {
    (hz * 1000.0).round() / 1000.0
}

/// One force platform.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlatformInfo {
    /// 1-based index, as in `FORCE_PLATFORM`.
    pub index: usize,
    /// `FORCE_PLATFORM:TYPE` (1-4).
    pub plate_type: u8,
    /// Analog channels used (1-based).
    pub channels: Vec<u8>,
    /// Whether a calibration matrix was applied (TYPE-4).
    pub calibrated: bool,
    /// Largest |Fz| in the plate frame over the file, N.
    pub peak_fz_n: f64,
}

/// A label map, read from TOML (see the module docs).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabelMap {
    /// Prefix put before every label (e.g. a subject name).
    #[serde(default)]
    pub label_prefix: String,
    /// Overrides `POINT:UNITS`: `mm`, `cm` or `m`.
    pub length_unit: Option<String>,
    /// Longest gap (frames) filled by linear interpolation.
    pub max_gap_frames: Option<usize>,
    /// pushoff joint name -> C3D labels (their mean).
    pub joints: BTreeMap<String, Vec<String>>,
    /// The wall sensor and wall frame.
    pub wall: WallMap,
    /// Who. Optional in the file: a trial sheet gives each trial's ([`crate::TrialSheet`]).
    #[serde(default)]
    pub subject: Option<SubjectMap>,
    /// Which condition. Optional in the file: a trial sheet gives each trial's.
    #[serde(default)]
    pub condition: Option<ConditionMap>,
}

/// The wall part of a label map.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallMap {
    /// 1-based force platform index.
    pub platform: Option<usize>,
    /// What the platform channels measure: `reaction` (the default: the force on the subject, as
    /// in all six sample files, where a loaded plate reads negative Fz with z into the plate) or
    /// `applied` (the force on the plate). Either way the recording stores the force applied to
    /// the wall.
    pub platform_reports: Option<String>,
    /// Or six analog labels: Fx, Fy, Fz, Mx, My, Mz in the sensor frame (force applied to it).
    pub channels: Option<Vec<String>>,
    /// Newtons per analog unit for `channels` (default from `ANALOG:UNITS`).
    pub force_scale: Option<f64>,
    /// Newton-metres per analog unit for `channels` (default from `ANALOG:UNITS`).
    pub torque_scale: Option<f64>,
    /// Sensor x, y, z axes in lab coordinates for `channels` (default: the lab axes).
    pub sensor_axes: Option<[[f64; 3]; 3]>,
    /// A point of the wall surface, lab frame, metres.
    pub origin_m: [f64; 3],
    /// Wall x axis (along the wall, direction of travel), lab frame.
    pub along: [f64; 3],
    /// Wall y axis (normal, into the room), lab frame.
    pub normal: [f64; 3],
}

/// Where a label map's wall force comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum WallSensor<'a> {
    /// A force platform, 1-based.
    Platform(usize),
    /// Six analog channels.
    Channels(&'a [String]),
}

impl WallMap {
    /// The wall sensor the map names: a platform or channels, never both nor neither.
    pub(crate) fn sensor(&self) -> Result<WallSensor<'_>, &'static str> {
        match (self.platform, &self.channels) {
            (Some(_), Some(_)) => Err("wall has both platform and channels; give one"),
            (None, None) => Err("wall needs platform = N or channels = [...]"),
            (Some(p), None) => Ok(WallSensor::Platform(p)),
            (None, Some(chs)) => Ok(WallSensor::Channels(chs)),
        }
    }
}

/// The subject part of a label map.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubjectMap {
    /// Identifier.
    pub id: String,
    /// Body mass, kg.
    pub mass_kg: Option<f64>,
    /// Height, m.
    pub height_m: f64,
    /// `female` or `male`.
    pub sex: String,
}

/// The condition part of a label map.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConditionMap {
    /// Condition name, e.g. `walking-0-45`.
    pub name: String,
    /// Repetition number.
    #[serde(default = "one")]
    pub repetition: u32,
}

fn one() -> u32 {
    1
}

impl LabelMap {
    /// Reads a map from a TOML file.
    pub fn load(path: &Path) -> Result<Self, FileError> {
        let text = std::fs::read_to_string(path).map_err(|e| FileError::io(path, e))?;
        Self::parse(path, &text)
    }

    /// Parses a map; `path` only names the file in errors.
    pub fn parse(path: &Path, text: &str) -> Result<Self, FileError> {
        toml::from_str(text).map_err(|e| FileError::LabelMap { path: path.to_owned(), why: e.to_string() })
    }
}

fn c3d_err(path: &Path, why: impl Into<String>) -> FileError {
    FileError::C3d { path: path.to_owned(), why: why.into() }
}

fn content_err(path: &Path, what: impl Into<String>) -> FileError {
    FileError::C3dContent { path: path.to_owned(), what: what.into() }
}

fn load(path: &Path) -> Result<(C3d, Vec<u8>), FileError> {
    let bytes = std::fs::read(path).map_err(|e| FileError::io(path, e))?;
    if bytes.len() < 512 {
        return Err(c3d_err(path, format!("{} bytes, shorter than the 512-byte header", bytes.len())));
    }
    // c3dio indexes into the data without bounds checks on some truncated files; turn such a
    // panic into an error naming the file rather than taking the process down (and without the
    // panic's own message on stderr).
    let parsed = quietly(|| C3d::from_bytes(&bytes).map_err(Box::new));
    match parsed {
        Ok(Ok(c)) => {
            // c3dio returns the frames it could read; the header says how many there should be.
            let declared = usize::from(c.points.last_frame).saturating_sub(usize::from(c.points.first_frame)) + 1;
            let held =
                c.points.rows().max(c.analog.rows() / usize::from(c.analog.samples_per_channel_per_frame.max(1)));
            if c.points.last_frame >= c.points.first_frame && held < declared {
                return Err(c3d_err(
                    path,
                    format!(
                        "truncated: the header declares {declared} frames ({}..={}), the data section holds {held}",
                        c.points.first_frame, c.points.last_frame
                    ),
                ));
            }
            Ok((c, bytes))
        }
        Ok(Err(e)) => Err(c3d_err(path, describe(&e))),
        Err(_) => Err(c3d_err(path, "the C3D reader failed on this file (truncated or corrupt data section)")),
    }
}

thread_local! {
    static QUIET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f`, catching a panic; a panic on this thread while `f` runs prints nothing (the panic
/// hook installed once here stays silent for such threads and calls the previous hook for all
/// others).
fn quietly<T>(f: impl FnOnce() -> T) -> std::thread::Result<T> {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(std::cell::Cell::get) {
                previous(info);
            }
        }));
    });
    QUIET.with(|q| q.set(true));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    QUIET.with(|q| q.set(false));
    r
}

/// c3dio's error in words (its own Display is its Debug text).
fn describe(e: &c3dio::C3dParseError) -> String {
    use c3dio::C3dParseError as E;
    match e {
        E::ReadError(io) => format!("cannot read: {io}"),
        E::InsufficientBlocks(what) => format!("truncated: not enough 512-byte blocks for the {what}"),
        E::NotEnoughData => "truncated: the data section is shorter than the header says".into(),
        E::NumFramesMismatch(a, b) => format!("the header declares {a} frames, the data section holds {b}"),
        E::MissingGroup(g) | E::GroupNotFound(g) => format!("parameter group {g} is missing"),
        E::MissingParameter(p) | E::RequiredParameterNotFound(p) => format!("parameter {p} is missing"),
        E::ParameterNotFound(g, p) => format!("parameter {g}:{p} is missing"),
        E::InvalidParameterFormat(p) | E::InvalidParameterType(p) | E::InvalidParameterDimensions(p) => {
            format!("parameter {p} has an unexpected format")
        }
        E::InvalidProcessorType => "unknown processor type in the parameter section".into(),
        other => format!("malformed ({})", format!("{other:?}").chars().take(120).collect::<String>()),
    }
}

/// Processor type of the parameter section: 84 Intel, 85 DEC, 86 MIPS.
fn read_f32(b: &[u8], processor: u8) -> f32 {
    match processor {
        86 => f32::from_be_bytes([b[0], b[1], b[2], b[3]]),
        85 => {
            // DEC floats: word-swapped, exponent bias 2 higher than IEEE.
            f32::from_le_bytes([b[2], b[3], b[0], b[1]]) / 4.0
        }
        _ => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
    }
}

/// Reads a float parameter straight from the parameter section: (dimensions, data).
fn raw_float_parameter(bytes: &[u8], group: &str, name: &str) -> Option<(Vec<usize>, Vec<f32>)> {
    let start = (usize::from(bytes[0]).max(1) - 1) * 512;
    let header = bytes.get(start..start + 4)?;
    let processor = header[3];
    let n_blocks = usize::from(header[2]);
    let end = (start + n_blocks * 512).min(bytes.len());
    let i16_at = |p: usize| -> Option<i16> {
        let b = bytes.get(p..p + 2)?;
        Some(if processor == 86 { i16::from_be_bytes([b[0], b[1]]) } else { i16::from_le_bytes([b[0], b[1]]) })
    };
    let mut groups: BTreeMap<i8, String> = BTreeMap::new();
    let mut params: Vec<(i8, String, usize)> = Vec::new();
    let mut p = start + 4;
    while p + 2 <= end {
        let name_len = (bytes[p] as i8).unsigned_abs() as usize;
        let id = bytes[p + 1] as i8;
        if name_len == 0 {
            break;
        }
        let label = String::from_utf8_lossy(bytes.get(p + 2..p + 2 + name_len)?).trim().to_ascii_uppercase();
        let next_at = p + 2 + name_len;
        let offset = i16_at(next_at)?;
        if id < 0 {
            groups.insert(-id, label);
        } else {
            params.push((id, label, next_at + 2));
        }
        if offset <= 0 {
            break;
        }
        p = next_at + offset as usize;
    }
    let gid = *groups.iter().find(|(_, n)| n.as_str() == group)?.0;
    let (_, _, body) = params.into_iter().find(|(g, n, _)| *g == gid && n == name)?;
    let dtype = bytes[body] as i8;
    if dtype != 4 {
        return None;
    }
    let nd = usize::from(bytes[body + 1]);
    let dims: Vec<usize> = bytes.get(body + 2..body + 2 + nd)?.iter().map(|d| usize::from(*d)).collect();
    let count: usize = dims.iter().product();
    let data_at = body + 2 + nd;
    let raw = bytes.get(data_at..data_at + 4 * count)?;
    Some((dims, raw.chunks_exact(4).map(|c| read_f32(c, processor)).collect()))
}

fn type_code(t: &ForcePlatformType) -> u8 {
    match t {
        ForcePlatformType::Type1 => 1,
        ForcePlatformType::Type2 => 2,
        ForcePlatformType::Type3 => 3,
        ForcePlatformType::Type4 => 4,
    }
}

/// Metres per unit of a length-unit string.
fn length_scale(unit: &str) -> Option<f64> {
    match unit.trim().to_ascii_lowercase().as_str() {
        "mm" => Some(0.001),
        "cm" => Some(0.01),
        "m" => Some(1.0),
        _ => None,
    }
}

/// Newton-metres per unit of a moment unit string (`Nmm`, `Nm`, `ntmm`).
fn torque_scale(unit: &str) -> f64 {
    let u = unit.trim().to_ascii_lowercase();
    if u.ends_with("mm") { 0.001 } else { 1.0 }
}

/// A platform's force and moment per analog sample in the plate frame (N, N m).
struct PlatformSignals {
    wrench: Vec<([f64; 3], [f64; 3])>,
    calibrated: bool,
}

fn platform_signals(path: &Path, c: &C3d, bytes: &[u8], index0: usize) -> Result<PlatformSignals, FileError> {
    let fp = &c.forces.force_platforms[index0];
    let rows = c.analog.rows();
    let col = |ch: u8| -> Result<usize, FileError> {
        let k = usize::from(ch);
        if k == 0 || k > c.analog.cols() {
            return Err(content_err(
                path,
                format!(
                    "FORCE_PLATFORM:CHANNEL of platform {} names analog channel {k}, the file has {}",
                    index0 + 1,
                    c.analog.cols()
                ),
            ));
        }
        Ok(k - 1)
    };
    let units = |k: usize| c.analog.units.get(k).cloned().unwrap_or_default();
    let mut wrench = Vec::with_capacity(rows);
    let mut calibrated = false;
    match fp.plate_type {
        ForcePlatformType::Type3 => {
            let cols: Vec<usize> = fp.channels.iter().map(|&ch| col(ch)).collect::<Result<_, _>>()?;
            // ORIGIN of a TYPE-3 plate holds the sensor offsets a, b (and the height), in length units.
            let ls = length_scale(&c.points.units.iter().collect::<String>()).unwrap_or(0.001);
            let (a, b) = (f64::from(fp.origin[0]) * ls, f64::from(fp.origin[1]) * ls);
            for r in 0..rows {
                let v: Vec<f64> = cols.iter().map(|&k| c.analog[r][k]).collect();
                let (fx12, fx34, fy14, fy23, fz1, fz2, fz3, fz4) = (v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7]);
                let f = [fx12 + fx34, fy14 + fy23, fz1 + fz2 + fz3 + fz4];
                let m =
                    [b * (fz1 + fz2 - fz3 - fz4), a * (-fz1 + fz2 + fz3 - fz4), b * (-fx12 + fx34) + a * (fy14 - fy23)];
                wrench.push((f, m));
            }
        }
        _ => {
            let cols: Vec<usize> = fp.channels[..6].iter().map(|&ch| col(ch)).collect::<Result<_, _>>()?;
            let cal = if fp.plate_type == ForcePlatformType::Type4 {
                let (dims, data) = raw_float_parameter(bytes, "FORCE_PLATFORM", "CAL_MATRIX").ok_or_else(|| {
                    content_err(
                        path,
                        format!(
                            "platform {} is TYPE-4 but FORCE_PLATFORM:CAL_MATRIX is missing or not float",
                            index0 + 1
                        ),
                    )
                })?;
                let n4 = c.forces.force_platforms[..index0]
                    .iter()
                    .filter(|p| p.plate_type == ForcePlatformType::Type4)
                    .count();
                if dims.len() < 2 || dims[0] != 6 || dims[1] != 6 || data.len() < 36 * (n4 + 1) {
                    return Err(content_err(
                        path,
                        format!("FORCE_PLATFORM:CAL_MATRIX has dimensions {dims:?}, expected 6x6 per TYPE-4 plate"),
                    ));
                }
                calibrated = true;
                // First index fastest: element (row i, column j) at i + 6 j.
                let m: [[f64; 6]; 6] =
                    std::array::from_fn(|i| std::array::from_fn(|j| f64::from(data[36 * n4 + i + 6 * j])));
                Some(m)
            } else {
                None
            };
            // After calibration a TYPE-4 plate gives N and N m (mm-based plates say so in units).
            let ts = torque_scale(&units(cols[3]));
            for r in 0..rows {
                let raw: [f64; 6] = std::array::from_fn(|k| c.analog[r][cols[k]]);
                let v = match &cal {
                    Some(m) => std::array::from_fn(|i| (0..6).map(|j| m[i][j] * raw[j]).sum::<f64>()),
                    None => raw,
                };
                if fp.plate_type == ForcePlatformType::Type1 {
                    wrench.push(([v[0], v[1], v[2]], [0.0, 0.0, v[5] * ts]));
                } else {
                    wrench.push(([v[0], v[1], v[2]], [v[3] * ts, v[4] * ts, v[5] * ts]));
                }
            }
        }
    }
    Ok(PlatformSignals { wrench, calibrated })
}

/// Reads a C3D file and reports what it holds, computing each platform's force.
pub fn inspect_c3d(path: &Path) -> Result<C3dInfo, FileError> {
    let (c, bytes) = load(path)?;
    let n_points = c.points.cols();
    let platforms = (0..c.forces.force_platforms.len())
        .map(|i| {
            let s = platform_signals(path, &c, &bytes, i)?;
            let fp = &c.forces.force_platforms[i];
            Ok(PlatformInfo {
                index: i + 1,
                plate_type: type_code(&fp.plate_type),
                channels: fp.channels.iter().copied().filter(|&ch| ch > 0).collect(),
                calibrated: s.calibrated,
                peak_fz_n: s.wrench.iter().map(|w| w.0[2].abs()).fold(0.0, f64::max),
            })
        })
        .collect::<Result<Vec<_>, FileError>>()?;
    Ok(C3dInfo {
        frames: c.points.rows(),
        point_rate_hz: f64::from(c.points.frame_rate),
        n_points,
        point_labels: c.points.labels.iter().take(n_points).map(|l| l.trim().to_owned()).collect(),
        point_units: c.points.units.iter().collect::<String>().trim().to_owned(),
        analog_rate_hz: f64::from(c.analog.rate),
        n_analog: c.analog.cols(),
        analog_labels: (0..c.analog.cols())
            .map(|k| c.analog.labels.get(k).map_or_else(String::new, |l| l.trim().to_owned()))
            .collect(),
        platforms,
    })
}

fn unit_vec(v: [f64; 3]) -> Option<[f64; 3]> {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (n > 1e-9 && n.is_finite()).then(|| v.map(|x| x / n))
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn mat_vec(cols: [[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| cols[0][i] * v[0] + cols[1][i] * v[1] + cols[2][i] * v[2])
}

/// The subject and condition a label map names, checked.
fn subject_and_condition(map: &LabelMap, map_path: &Path) -> Result<(Subject, Condition), FileError> {
    let map_err = |why: String| FileError::LabelMap { path: map_path.to_owned(), why };
    let none = |table: &str| {
        map_err(format!(
            "the map has no [{table}] table: give one, or import with a trial sheet (`pushoff import-c3d --trials`)"
        ))
    };
    let (Some(subject_map), Some(condition_map)) = (&map.subject, &map.condition) else {
        return Err(none(if map.subject.is_none() { "subject" } else { "condition" }));
    };
    let sex = subject_map
        .sex
        .parse()
        .map_err(|_| map_err(format!("subject.sex = {:?} must be female or male", subject_map.sex)))?;
    let mass_kg = subject_map
        .mass_kg
        .ok_or_else(|| map_err("subject.mass_kg is not given (C3D files rarely carry it)".into()))?;
    let subject = Subject { id: subject_map.id.clone(), mass_kg, height_m: subject_map.height_m, sex };
    subject.validate().map_err(|e| map_err(e.to_string()))?;
    let condition: Condition =
        condition_map.name.parse().map_err(|e: pushoff_proto::ProtoError| map_err(e.to_string()))?;
    Ok((subject, condition))
}

/// Of how many joints an import error lists the missing labels by name.
const MISSING_SHOWN: usize = 6;

/// Each of `sources` with the map's `label_prefix` before it, and its column among the file's
/// trimmed point `labels` (`None` where the file lacks it; a label past the points' count names
/// none): what the import reads and the map check reports.
pub(crate) fn label_columns(
    map: &LabelMap,
    sources: &[String],
    labels: &[String],
    n_points: usize,
) -> Vec<(String, Option<usize>)> {
    sources
        .iter()
        .map(|l| {
            let full = format!("{}{l}", map.label_prefix);
            let k = labels.iter().position(|x| *x == full).filter(|&k| k < n_points);
            (full, k)
        })
        .collect()
}

/// Joint names and, per frame, the joint centres in that order.
type JointSeries = (Vec<String>, Vec<Vec<[f64; 3]>>);

/// The joint centres of pushoff's skeleton per frame (each the mean of its mapped labels, gaps
/// filled), metres in the lab frame: (joint names, frames).
fn joint_series(path: &Path, c: &C3d, map: &LabelMap, map_path: &Path, ls: f64) -> Result<JointSeries, FileError> {
    let map_err = |why: String| FileError::LabelMap { path: map_path.to_owned(), why };
    let frames = c.points.rows();
    let labels: Vec<String> = c.points.labels.iter().map(|l| l.trim().to_owned()).collect();
    let max_gap = map.max_gap_frames.unwrap_or(10);
    let mut sources_of = Vec::new();
    for j in Joint::ALL {
        let sources = map.joints.get(j.name()).ok_or_else(|| map_err(format!("joints.{} is not mapped", j.name())))?;
        if sources.is_empty() {
            return Err(map_err(format!("joints.{} has no labels", j.name())));
        }
        sources_of.push((j, sources));
    }
    // Every label the map names and the file lacks, in one error: a lab fixes its map once.
    let (mut resolved, mut missing) = (Vec::new(), Vec::new());
    for (j, sources) in sources_of {
        let columns = label_columns(map, sources, &labels, c.points.cols());
        let lacks: Vec<String> =
            columns.iter().filter(|(_, k)| k.is_none()).map(|(full, _)| format!("{full:?}")).collect();
        if lacks.is_empty() {
            resolved.push((j, columns.into_iter().filter_map(|(full, k)| Some((full, k?))).collect::<Vec<_>>()));
        } else {
            missing.push((j, lacks));
        }
    }
    if !missing.is_empty() {
        let of: usize = missing.iter().map(|(_, l)| l.len()).sum();
        let mut shown: Vec<String> = missing
            .iter()
            .take(MISSING_SHOWN)
            .map(|(j, l)| format!("{} (mapped to {})", l.join(", "), j.name()))
            .collect();
        if missing.len() > MISSING_SHOWN {
            shown.push(format!("and those of {} more joints", missing.len() - MISSING_SHOWN));
        }
        let what = format!("POINT:LABELS has no {} ({of} labels of the map missing)", shown.join(", "));
        return Err(FileError::MissingLabels { path: path.to_owned(), what });
    }
    let mut joint_names = Vec::new();
    let mut columns: Vec<Vec<[f64; 3]>> = Vec::new();
    for (j, sources) in resolved {
        let mut series = vec![[0.0; 3]; frames];
        let n = sources.len() as f64;
        for (full, k) in sources {
            let mut raw: Vec<Option<[f64; 3]>> = (0..frames)
                .map(|f| {
                    let m = &c.points[f][k];
                    let p = m.point.map(|v| f64::from(v) * ls);
                    (m.residual >= 0.0 && p.iter().all(|v| v.is_finite())).then_some(p)
                })
                .collect();
            fill_gaps(&mut raw, max_gap).map_err(|(a, b)| {
                content_err(
                    path,
                    format!("point {full:?} is missing in frames {a}-{b}, longer than max_gap_frames = {max_gap}"),
                )
            })?;
            for (f, p) in raw.iter().enumerate() {
                let p = p.unwrap_or([0.0; 3]);
                for d in 0..3 {
                    series[f][d] += p[d] / n;
                }
            }
        }
        joint_names.push(j.name().to_owned());
        columns.push(series);
    }
    let joints_m = (0..frames).map(|f| columns.iter().map(|col| col[f]).collect()).collect();
    Ok((joint_names, joints_m))
}

/// The wall frame of a label map: its pose in the lab and its axes (x along, y normal, z up).
fn wall_frame(map: &LabelMap, map_path: &Path) -> Result<(Pose, [[f64; 3]; 3]), FileError> {
    let map_err = |why: &str| FileError::LabelMap { path: map_path.to_owned(), why: why.to_owned() };
    let w = &map.wall;
    let x = unit_vec(w.along).ok_or_else(|| map_err("wall.along is zero"))?;
    let n = unit_vec(w.normal).ok_or_else(|| map_err("wall.normal is zero"))?;
    let y = unit_vec([0, 1, 2].map(|i| n[i] - dot(n, x) * x[i]))
        .ok_or_else(|| map_err("wall.normal is parallel to wall.along"))?;
    let z = cross(x, y);
    let pose = pose_from_matrix([[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]], w.origin_m);
    Ok((pose, [x, y, z]))
}

/// The wall wrench from force platform `p` (1-based; `ls` metres per point unit), in the wall
/// frame with axes `wall`.
fn platform_wrench(
    path: &Path,
    c: &C3d,
    bytes: &[u8],
    map: &LabelMap,
    map_path: &Path,
    (p, ls): (usize, f64),
    wall: [[f64; 3]; 3],
) -> Result<Vec<Wrench>, FileError> {
    let map_err = |why: String| FileError::LabelMap { path: map_path.to_owned(), why };
    let count = c.forces.force_platforms.len();
    if p == 0 || p > count {
        return Err(content_err(path, format!("FORCE_PLATFORM:USED is {count}, the map asks for platform {p}")));
    }
    let fp = &c.forces.force_platforms[p - 1];
    let s = platform_signals(path, c, bytes, p - 1)?;
    // Plate axes from its corners (point units): x from corner 2 to 1, y from 4 to 1.
    let cs: Vec<[f64; 3]> = fp.corners.iter().map(|c| c.map(|v| f64::from(v) * ls)).collect();
    let px = unit_vec([0, 1, 2].map(|i| cs[0][i] - cs[1][i]));
    let py = unit_vec([0, 1, 2].map(|i| cs[0][i] - cs[3][i]));
    let (Some(px), Some(py)) = (px, py) else {
        return Err(content_err(path, format!("FORCE_PLATFORM:CORNERS of platform {p} are degenerate")));
    };
    let pz = cross(px, py);
    let sign = match map.wall.platform_reports.as_deref().unwrap_or("reaction") {
        "reaction" => -1.0,
        "applied" => 1.0,
        other => return Err(map_err(format!("wall.platform_reports = {other:?} must be reaction or applied"))),
    };
    let axes = [px, py, pz].map(|a| a.map(|v| v * sign));
    let to_wall = |v: [f64; 3]| [dot(wall[0], v), dot(wall[1], v), dot(wall[2], v)];
    Ok(s.wrench
        .iter()
        .map(|(f, m)| Wrench { force_n: to_wall(mat_vec(axes, *f)), torque_nm: to_wall(mat_vec(axes, *m)) })
        .collect())
}

/// The wall wrench from six analog channels, in the wall frame with axes `wall`.
fn channel_wrench(
    path: &Path,
    c: &C3d,
    map: &LabelMap,
    map_path: &Path,
    chs: &[String],
    wall: [[f64; 3]; 3],
) -> Result<Vec<Wrench>, FileError> {
    if chs.len() != 6 {
        return Err(FileError::LabelMap {
            path: map_path.to_owned(),
            why: format!("wall.channels has {} labels, expected 6 (Fx Fy Fz Mx My Mz)", chs.len()),
        });
    }
    let cols: Vec<usize> = chs
        .iter()
        .map(|l| {
            c.analog
                .labels
                .iter()
                .position(|a| a.trim() == l)
                .ok_or_else(|| content_err(path, format!("ANALOG:LABELS has no {l:?}")))
        })
        .collect::<Result<_, _>>()?;
    let w = &map.wall;
    let unit = |k: usize| c.analog.units.get(k).cloned().unwrap_or_default();
    let fs = w.force_scale.unwrap_or(1.0);
    let ts = w.torque_scale.unwrap_or_else(|| torque_scale(&unit(cols[3])));
    let axes = w.sensor_axes.unwrap_or([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    let to_wall = |v: [f64; 3]| [dot(wall[0], v), dot(wall[1], v), dot(wall[2], v)];
    Ok((0..c.analog.rows())
        .map(|r| {
            let f = [0, 1, 2].map(|k| c.analog[r][cols[k]] * fs);
            let m = [3, 4, 5].map(|k| c.analog[r][cols[k]] * ts);
            Wrench { force_n: to_wall(mat_vec(axes, f)), torque_nm: to_wall(mat_vec(axes, m)) }
        })
        .collect())
}

/// Imports a C3D file with a label map into a validated [`Recording`]. `map_path` names the map
/// in errors.
pub fn import_c3d(path: &Path, map: &LabelMap, map_path: &Path) -> Result<Recording, FileError> {
    let map_err = |why: &str| FileError::LabelMap { path: map_path.to_owned(), why: why.to_owned() };
    let (c, bytes) = load(path)?;
    let (subject, condition) = subject_and_condition(map, map_path)?;
    let units = map.length_unit.clone().unwrap_or_else(|| c.points.units.iter().collect::<String>());
    let ls = length_scale(&units).ok_or_else(|| {
        content_err(path, format!("POINT:UNITS = {units:?} is not mm, cm or m (set length_unit in the map)"))
    })?;
    let frames = c.points.rows();
    if frames < 2 {
        return Err(content_err(path, format!("POINT has {frames} frames")));
    }
    let (joint_names, joints_m) = joint_series(path, &c, map, map_path, ls)?;
    let (world_from_wall, axes) = wall_frame(map, map_path)?;
    let wall = match map.wall.sensor().map_err(map_err)? {
        WallSensor::Platform(p) => platform_wrench(path, &c, &bytes, map, map_path, (p, ls), axes)?,
        WallSensor::Channels(chs) => channel_wrench(path, &c, map, map_path, chs, axes)?,
    };
    let rate = f64::from(c.points.frame_rate);
    let first_frame = f64::from(c.points.first_frame.max(1) - 1);
    let file_name = path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let rec = Recording {
        name: path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default(),
        subject,
        condition,
        repetition: map.condition.as_ref().map_or(1, |c| c.repetition),
        source: format!("C3D file {file_name}"),
        world_from_wall,
        mocap_rate_hz: rate,
        mocap_start_s: first_frame / rate,
        joint_names,
        joints_m,
        wall_rate_hz: f64::from(c.analog.rate),
        wall_start_s: first_frame / rate,
        wall,
    };
    rec.validate().map_err(|cause| FileError::Recording { path: PathBuf::from(path), cause })?;
    Ok(rec)
}

/// Fills runs of `None` no longer than `max_gap` by linear interpolation (ends by the nearest
/// sample); a longer run or an all-missing series returns its frame range.
fn fill_gaps(x: &mut [Option<[f64; 3]>], max_gap: usize) -> Result<(), (usize, usize)> {
    let n = x.len();
    let mut i = 0;
    while i < n {
        if x[i].is_some() {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && x[i].is_none() {
            i += 1;
        }
        let end = i; // exclusive
        if end - start > max_gap || (start == 0 && end == n) {
            return Err((start, end - 1));
        }
        let before = start.checked_sub(1).and_then(|k| x[k]);
        let after = x.get(end).copied().flatten();
        for (k, slot) in x.iter_mut().enumerate().take(end).skip(start) {
            *slot = match (before, after) {
                (Some(a), Some(b)) => {
                    let f = (k + 1 - start) as f64 / (end - start + 1) as f64;
                    Some([0, 1, 2].map(|d| a[d] + f * (b[d] - a[d])))
                }
                (Some(a), None) => Some(a),
                (None, Some(b)) => Some(b),
                (None, None) => None,
            };
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_are_filled_or_named() {
        let mut x = vec![Some([0.0; 3]), None, None, Some([3.0; 3])];
        fill_gaps(&mut x, 2).unwrap();
        assert_eq!(x[1], Some([1.0; 3]));
        assert_eq!(x[2], Some([2.0; 3]));
        let mut y = vec![Some([0.0; 3]), None, None, None, Some([3.0; 3])];
        assert_eq!(fill_gaps(&mut y, 2), Err((1, 3)));
    }
}
