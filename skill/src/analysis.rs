//! From a recording to CoM, momentum, the hand-wall contact, the wall impulse and the momentum
//! change normal to the wall (the paper's III-B and III-C, Table I), plus the per-push samples the
//! skill fit pools.

use pushoff_proto::Condition;

use crate::body::{ComMode, Joint, MassModel, dist};
use crate::error::{RecordingError, SettingsError};
use crate::filter::{Butterworth, central_difference};
use crate::recording::Recording;
use crate::table::Table1Row;

/// Settings of the analysis; every number here is written into the outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisSettings {
    /// Where bone CoMs lie.
    pub com_mode: ComMode,
    /// Low-pass cut-off for positions, Hz.
    pub cutoff_hz: f64,
    /// Butterworth design order (applied forward and backward).
    pub filter_order: usize,
    /// Normal force that starts a contact, N.
    pub on_threshold_n: f64,
    /// Normal force below which a contact ends (hysteresis), N.
    pub off_threshold_n: f64,
    /// The contact is extended outwards until the force drops below this, N.
    pub floor_n: f64,
    /// "Before" velocity window, seconds before t0: [t0 - a, t0 - b].
    pub window_before_s: [f64; 2],
    /// "After" velocity window, seconds after tf: [tf + a, tf + b].
    pub window_after_s: [f64; 2],
    /// Horizon of the targets after first contact, seconds.
    pub horizon_s: f64,
}

impl Default for AnalysisSettings {
    fn default() -> Self {
        AnalysisSettings {
            com_mode: ComMode::CylinderCentre,
            cutoff_hz: 6.0,
            filter_order: 4,
            on_threshold_n: 10.0,
            off_threshold_n: 5.0,
            floor_n: 2.0,
            window_before_s: crate::synth::WINDOW_BEFORE_S,
            window_after_s: crate::synth::WINDOW_AFTER_S,
            horizon_s: 2.0,
        }
    }
}

impl AnalysisSettings {
    /// Checks the settings: a cut-off in [0.1, 100] Hz, an even filter order from 2 to 12,
    /// thresholds with 0 < floor <= off <= on <= 10 kN, windows inside 10 s with their start
    /// before their end, a horizon in (0, 60] s.
    pub fn validate(&self) -> Result<(), SettingsError> {
        let check =
            |field, value: f64, ok: bool, why| if ok { Ok(()) } else { Err(SettingsError { field, value, why }) };
        let c = self.cutoff_hz;
        check("cutoff_hz", c, c.is_finite() && (0.1..=100.0).contains(&c), "must be in [0.1, 100] Hz")?;
        let o = self.filter_order;
        check("filter_order", o as f64, (2..=12).contains(&o) && o.is_multiple_of(2), "must be even, from 2 to 12")?;
        let (on, off, floor) = (self.on_threshold_n, self.off_threshold_n, self.floor_n);
        check("on_threshold_n", on, on.is_finite() && on > 0.0 && on <= 1e4, "must be in (0, 10000] N")?;
        check("off_threshold_n", off, off.is_finite() && off > 0.0 && off <= on, "must be in (0, on_threshold_n]")?;
        check("floor_n", floor, floor.is_finite() && floor > 0.0 && floor <= off, "must be in (0, off_threshold_n]")?;
        let [b0, b1] = self.window_before_s;
        check("window_before_s", b0, b0.is_finite() && b0 <= 10.0 && b1 >= 0.0 && b0 > b1, "must be 10 >= a > b >= 0")?;
        let [a0, a1] = self.window_after_s;
        check("window_after_s", a1, a1.is_finite() && a1 <= 10.0 && a0 >= 0.0 && a1 > a0, "must be 0 <= a < b <= 10")?;
        let h = self.horizon_s;
        check("horizon_s", h, h.is_finite() && h > 0.0 && h <= 60.0, "must be in (0, 60] s")
    }

    /// The settings as `key = value` lines, for output files.
    pub fn describe(&self) -> Vec<String> {
        vec![
            format!("com_mode = {:?}", self.com_mode),
            format!("position low-pass = Butterworth order {} at {} Hz, zero-phase", self.filter_order, self.cutoff_hz),
            format!(
                "contact = normal force > {} N on, < {} N off, extended to {} N",
                self.on_threshold_n, self.off_threshold_n, self.floor_n
            ),
            format!("before window = [t0 - {}, t0 - {}] s", self.window_before_s[0], self.window_before_s[1]),
            format!("after window = [tf + {}, tf + {}] s", self.window_after_s[0], self.window_after_s[1]),
            format!("target horizon = t0 + {} s", self.horizon_s),
        ]
    }
}

/// The analysis of one push.
#[derive(Debug, Clone, PartialEq)]
pub struct PushAnalysis {
    /// Recording name.
    pub recording: String,
    /// Where the recording came from (its `source`).
    pub source: String,
    /// Subject id.
    pub subject_id: String,
    /// Condition.
    pub condition: Condition,
    /// Body mass, kg.
    pub mass_kg: f64,
    /// Mocap frame times, s.
    pub times_s: Vec<f64>,
    /// Filtered CoM in W per frame, m.
    pub com_m: Vec<[f64; 3]>,
    /// CoM velocity in W per frame, m/s.
    pub velocity_mps: Vec<[f64; 3]>,
    /// Heading (yaw of B in W, unwrapped, filtered) per frame, rad.
    pub heading_rad: Vec<f64>,
    /// Contact start and end, s.
    pub contact_s: [f64; 2],
    /// Normal wall impulse J_n, N s.
    pub jn_n_s: f64,
    /// Peak normal wall force, N.
    pub peak_force_n: f64,
    /// Normal momentum change Delta p_tn, N s.
    pub dptn_n_s: f64,
    /// Mean normal velocity in the before and after windows, m/s.
    pub normal_velocity_mps: [f64; 2],
    /// Mean horizontal CoM speed in the before window, m/s.
    pub approach_speed_mps: f64,
    /// Right hand in B during the contact: (normalised time, position m).
    pub hand_samples: Vec<(f64, [f64; 3])>,
    /// Force on the wall in B during the contact, time-normalised to
    /// [`FORCE_SAMPLES_PER_PUSH`] samples: (normalised time, force N).
    pub force_samples: Vec<(f64, [f64; 3])>,
    /// Right hand in B at t0, m.
    pub hand_at_contact_m: [f64; 3],
    /// Right shoulder in B at t0, m.
    pub shoulder_at_contact_m: [f64; 3],
    /// Right arm length (shoulder-elbow-wrist-palm), m.
    pub arm_reach_m: f64,
    /// The joint centres (unfiltered, W) at the mocap frame of first contact, m, indexed by
    /// [`crate::body::Joint::index`].
    pub joints_at_contact_m: [[f64; 3]; 19],
    /// The body model's cylinders at that frame (the paper's Fig. 4).
    pub cylinders_at_contact: Vec<crate::body::Cylinder>,
    /// CoM displacement in W (x, y) from t0 to t0 + horizon, m.
    pub displacement_m: [f64; 2],
    /// Direction of the after-window CoM velocity in W, degrees.
    pub push_off_angle_deg: f64,
    /// Heading at t0 + horizon, degrees.
    pub heading_end_deg: f64,
}

impl PushAnalysis {
    /// J_n / Delta p_tn in percent.
    pub fn ratio_pct(&self) -> f64 {
        100.0 * self.jn_n_s / self.dptn_n_s
    }

    /// Linear momentum m v in W per frame, N s.
    pub fn momentum_n_s(&self) -> Vec<[f64; 3]> {
        self.velocity_mps.iter().map(|v| v.map(|c| c * self.mass_kg)).collect()
    }
}

/// Linear interpolation of uniformly sampled `x` (start `t_start`, rate `rate`) at `t`.
fn interp(x: &[f64], t_start: f64, rate: f64, t: f64) -> f64 {
    let u = ((t - t_start) * rate).clamp(0.0, (x.len() - 1) as f64);
    let i = (u.floor() as usize).min(x.len().saturating_sub(2));
    let f = u - i as f64;
    x[i] * (1.0 - f) + x[(i + 1).min(x.len() - 1)] * f
}

fn yaw_rotate(yaw: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = yaw.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
}

fn mean_in(times: &[f64], x: &[f64], a: f64, b: f64) -> Option<f64> {
    let (s, n) = times
        .iter()
        .zip(x)
        .filter(|(t, _)| **t >= a - 1e-9 && **t <= b + 1e-9)
        .fold((0.0, 0u32), |(s, n), (_, v)| (s + v, n + 1));
    (n > 0).then(|| s / f64::from(n))
}

/// Filtered CoM, velocity and heading per mocap frame.
struct Kinematics {
    times: Vec<f64>,
    com_axes: Vec<Vec<f64>>,
    com: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
    heading: Vec<f64>,
}

/// Step 1: the CoM of the mass model per frame, low-passed, differentiated; the heading from the
/// hips (forward = left x up), unwrapped and low-passed.
fn kinematics(rec: &Recording, joints: &[[[f64; 3]; 19]], model: &MassModel, filter: &Butterworth) -> Kinematics {
    let n = joints.len();
    let dt = 1.0 / rec.mocap_rate_hz;
    let times: Vec<f64> = (0..n).map(|i| rec.mocap_time_s(i)).collect();
    let raw_com: Vec<[f64; 3]> = joints.iter().map(|j| model.com(j)).collect();
    let com_axes: Vec<Vec<f64>> =
        (0..3).map(|k| filter.filtfilt(&(0..n).map(|i| raw_com[i][k]).collect::<Vec<_>>())).collect();
    let vel_axes: Vec<Vec<f64>> = com_axes.iter().map(|c| central_difference(c, dt)).collect();
    let com: Vec<[f64; 3]> = (0..n).map(|i| [com_axes[0][i], com_axes[1][i], com_axes[2][i]]).collect();
    let vel: Vec<[f64; 3]> = (0..n).map(|i| [vel_axes[0][i], vel_axes[1][i], vel_axes[2][i]]).collect();
    let mut heading = Vec::with_capacity(n);
    let mut prev: Option<f64> = None;
    for j in joints {
        let l = j[Joint::LHip.index()];
        let r = j[Joint::RHip.index()];
        let left = [l[0] - r[0], l[1] - r[1]];
        let mut h = (-left[0]).atan2(left[1]);
        if let Some(p) = prev {
            while h - p > std::f64::consts::PI {
                h -= 2.0 * std::f64::consts::PI;
            }
            while h - p < -std::f64::consts::PI {
                h += 2.0 * std::f64::consts::PI;
            }
        }
        prev = Some(h);
        heading.push(h);
    }
    let heading = filter.filtfilt(&heading);
    Kinematics { times, com_axes, com, vel, heading }
}

/// The hand-wall contact: first and last wall sample, and the sensor offset per axis.
struct Contact {
    s: usize,
    e: usize,
    baseline: [f64; 3],
}

/// The strongest run of normal force above the on-threshold (ending below the off-threshold),
/// extended outwards to the floor, with the normal force taken against `baseline`.
fn strongest_run(rec: &Recording, settings: &AnalysisSettings, baseline: &[f64; 3]) -> Option<(usize, usize)> {
    let nw = rec.wall.len();
    let wall_dt = 1.0 / rec.wall_rate_hz;
    let fnorm: Vec<f64> = rec.wall.iter().map(|w| -(w.force_n[1] - baseline[1])).collect();
    let mut best: Option<(usize, usize, f64)> = None;
    let mut i = 0;
    while i < nw {
        if fnorm[i] > settings.on_threshold_n {
            let start = i;
            while i < nw && fnorm[i] > settings.off_threshold_n {
                i += 1;
            }
            let end = i.saturating_sub(1);
            let imp: f64 = fnorm[start..=end].iter().sum::<f64>() * wall_dt;
            if best.is_none_or(|b| imp > b.2) {
                best = Some((start, end, imp));
            }
        }
        i += 1;
    }
    let (mut s, mut e, _) = best?;
    while s > 0 && fnorm[s - 1] > settings.floor_n {
        s -= 1;
    }
    while e + 1 < nw && fnorm[e + 1] > settings.floor_n {
        e += 1;
    }
    Some((s, e))
}

/// Step 2: the contact, found against the median sensor offset, then again against the offset
/// re-estimated from the samples well away from the first finding.
fn detect_contact(rec: &Recording, settings: &AnalysisSettings) -> Result<Contact, RecordingError> {
    let median = |k: usize| {
        let mut v: Vec<f64> = rec.wall.iter().map(|w| w.force_n[k]).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let mut baseline = [median(0), median(1), median(2)];
    let no_contact = || RecordingError::NoContact { recording: rec.name.clone(), threshold_n: settings.on_threshold_n };
    let (s0, e0) = strongest_run(rec, settings, &baseline).ok_or_else(no_contact)?;
    let guard = (0.1 * rec.wall_rate_hz) as usize;
    for (k, b) in baseline.iter_mut().enumerate() {
        let (sum, cnt) = rec
            .wall
            .iter()
            .enumerate()
            .filter(|(i, _)| *i + guard < s0 || *i > e0 + guard)
            .fold((0.0, 0usize), |(s, c), (_, w)| (s + w.force_n[k], c + 1));
        if cnt > 10 {
            *b = sum / cnt as f64;
        }
    }
    let (s, e) = strongest_run(rec, settings, &baseline).ok_or_else(no_contact)?;
    Ok(Contact { s, e, baseline })
}

impl Contact {
    fn force_on_wall(&self, rec: &Recording, i: usize) -> [f64; 3] {
        [0, 1, 2].map(|k| rec.wall[i].force_n[k] - self.baseline[k])
    }

    /// Step 3: the normal impulse J_n (trapezoid, the first and last samples standing for half a
    /// sample each beyond it) and the peak normal force.
    fn impulse_and_peak(&self, rec: &Recording) -> (f64, f64) {
        let wall_dt = 1.0 / rec.wall_rate_hz;
        let fn_at = |i: usize| -self.force_on_wall(rec, i)[1];
        let (s, e) = (self.s, self.e);
        let mut jn = 0.0;
        for i in s..e {
            jn += 0.5 * (fn_at(i) + fn_at(i + 1)) * wall_dt;
        }
        jn += 0.5 * (fn_at(s) + fn_at(e)) * wall_dt;
        let peak = (s..=e).map(fn_at).fold(f64::NEG_INFINITY, f64::max);
        (jn, peak)
    }
}

/// Step 4: mean velocities in the before and after windows (normal: y; tangential x after; the
/// horizontal speed before), which together with the horizon must lie inside the recording.
fn window_velocities(
    rec: &Recording,
    settings: &AnalysisSettings,
    k: &Kinematics,
    t0: f64,
    tf: f64,
) -> Result<[f64; 4], RecordingError> {
    let too_short = |what: String| RecordingError::TooShort { recording: rec.name.clone(), what };
    let t_first = k.times[0];
    let t_last = k.times[k.times.len() - 1];
    let before = [t0 - settings.window_before_s[0], t0 - settings.window_before_s[1]];
    let after = [tf + settings.window_after_s[0], tf + settings.window_after_s[1]];
    if before[0] < t_first {
        return Err(too_short(format!("before window starts at {:.3} s, recording at {t_first:.3} s", before[0])));
    }
    let t_end = (t0 + settings.horizon_s).max(after[1]);
    if t_end > t_last {
        return Err(too_short(format!(
            "needs data until {t_end:.3} s (t0 + {} s), recording ends at {t_last:.3} s",
            settings.horizon_s
        )));
    }
    let vy: Vec<f64> = k.vel.iter().map(|v| v[1]).collect();
    let vx: Vec<f64> = k.vel.iter().map(|v| v[0]).collect();
    let v_before =
        mean_in(&k.times, &vy, before[0], before[1]).ok_or_else(|| too_short("empty before window".into()))?;
    let v_after = mean_in(&k.times, &vy, after[0], after[1]).ok_or_else(|| too_short("empty after window".into()))?;
    let vx_after = mean_in(&k.times, &vx, after[0], after[1]).unwrap_or(0.0);
    let speed: Vec<f64> = k.vel.iter().map(|v| v[0].hypot(v[1])).collect();
    let approach = mean_in(&k.times, &speed, before[0], before[1]).unwrap_or(0.0);
    Ok([v_before, v_after, vx_after, approach])
}

/// What the skill fit pools from one push, in the CoM frame B.
struct PushSamples {
    hand: Vec<(f64, [f64; 3])>,
    force: Vec<(f64, [f64; 3])>,
    hand_at_contact_m: [f64; 3],
    shoulder_at_contact_m: [f64; 3],
    arm_reach_m: f64,
}

/// Step 5: the right hand and the wall force in B over the contact (the force time-normalised),
/// the hand and shoulder in B at t0, and the mean right-arm length.
fn push_samples(
    rec: &Recording,
    joints: &[[[f64; 3]; 19]],
    filter: &Butterworth,
    k: &Kinematics,
    contact: &Contact,
) -> PushSamples {
    let n = joints.len();
    let rate = rec.mocap_rate_hz;
    let t_first = k.times[0];
    let (t0, tf) = (rec.wall_time_s(contact.s), rec.wall_time_s(contact.e));
    let axis = |joint: Joint| -> Vec<Vec<f64>> {
        (0..3).map(|d| filter.filtfilt(&(0..n).map(|i| joints[i][joint.index()][d]).collect::<Vec<_>>())).collect()
    };
    let in_b = |t: f64, p_w: [f64; 3]| {
        let c = [0, 1, 2].map(|d| interp(&k.com_axes[d], t_first, rate, t));
        let yaw = interp(&k.heading, t_first, rate, t);
        yaw_rotate(-yaw, [p_w[0] - c[0], p_w[1] - c[1], p_w[2] - c[2]])
    };
    let duration = tf - t0;
    let hand_w = axis(Joint::RHand);
    let hand: Vec<(f64, [f64; 3])> = k
        .times
        .iter()
        .enumerate()
        .filter(|(_, t)| **t >= t0 && **t <= tf)
        .map(|(i, t)| ((t - t0) / duration, in_b(*t, [hand_w[0][i], hand_w[1][i], hand_w[2][i]])))
        .collect();
    let raw_force: Vec<(f64, [f64; 3])> = (contact.s..=contact.e)
        .map(|i| {
            let t = rec.wall_time_s(i);
            let yaw = interp(&k.heading, t_first, rate, t);
            ((t - t0) / duration, yaw_rotate(-yaw, contact.force_on_wall(rec, i)))
        })
        .collect();
    let force = time_normalise(&raw_force, FORCE_SAMPLES_PER_PUSH);
    let hand_at_contact_m = in_b(t0, [0, 1, 2].map(|d| interp(&hand_w[d], t_first, rate, t0)));
    let sh_w = axis(Joint::RShoulder);
    let shoulder_at_contact_m = in_b(t0, [0, 1, 2].map(|d| interp(&sh_w[d], t_first, rate, t0)));
    let arm_reach_m = joints
        .iter()
        .map(|j| {
            dist(j[Joint::RShoulder.index()], j[Joint::RElbow.index()])
                + dist(j[Joint::RElbow.index()], j[Joint::RWrist.index()])
                + dist(j[Joint::RWrist.index()], j[Joint::RHand.index()])
        })
        .sum::<f64>()
        / n as f64;
    PushSamples { hand, force, hand_at_contact_m, shoulder_at_contact_m, arm_reach_m }
}

/// Analyses one recording: kinematics, contact, impulse, momentum change, the samples of the
/// skill fit and the targets. Errors name the recording; a result with a non-finite number is
/// an error too.
pub fn analyze(rec: &Recording, settings: &AnalysisSettings) -> Result<PushAnalysis, RecordingError> {
    settings.validate()?;
    rec.validate()?;
    let joints = rec.joints_in_wall()?;
    let rate = rec.mocap_rate_hz;
    let model = MassModel::new(&rec.subject, settings.com_mode);
    let filter = Butterworth::low_pass(settings.filter_order, settings.cutoff_hz, rate)
        .map_err(|e| RecordingError::Invalid { recording: rec.name.clone(), what: e.to_string() })?;
    let k = kinematics(rec, &joints, &model, &filter);
    let contact = detect_contact(rec, settings)?;
    let (t0, tf) = (rec.wall_time_s(contact.s), rec.wall_time_s(contact.e));
    let (jn, peak) = contact.impulse_and_peak(rec);
    let [v_before, v_after, vx_after, approach] = window_velocities(rec, settings, &k, t0, tf)?;
    let dptn = rec.subject.mass_kg * (v_after - v_before);
    let samples = push_samples(rec, &joints, &filter, &k, &contact);
    let t_first = k.times[0];
    let c_at = |t: f64| [0, 1].map(|d| interp(&k.com_axes[d], t_first, rate, t));
    let (ca, cb) = (c_at(t0), c_at(t0 + settings.horizon_s));
    let heading_end = interp(&k.heading, t_first, rate, t0 + settings.horizon_s);
    let contact_frame = (((t0 - t_first) * rate).round().max(0.0) as usize).min(joints.len() - 1);
    let joints_at_contact_m = joints[contact_frame];
    let cylinders_at_contact = model.cylinders(&joints_at_contact_m);
    let a = PushAnalysis {
        recording: rec.name.clone(),
        source: rec.source.clone(),
        subject_id: rec.subject.id.clone(),
        condition: rec.condition,
        mass_kg: rec.subject.mass_kg,
        times_s: k.times,
        com_m: k.com,
        velocity_mps: k.vel,
        contact_s: [t0, tf],
        jn_n_s: jn,
        peak_force_n: peak,
        dptn_n_s: dptn,
        normal_velocity_mps: [v_before, v_after],
        approach_speed_mps: approach,
        hand_samples: samples.hand,
        force_samples: samples.force,
        hand_at_contact_m: samples.hand_at_contact_m,
        shoulder_at_contact_m: samples.shoulder_at_contact_m,
        arm_reach_m: samples.arm_reach_m,
        joints_at_contact_m,
        cylinders_at_contact,
        displacement_m: [cb[0] - ca[0], cb[1] - ca[1]],
        push_off_angle_deg: v_after.atan2(vx_after).to_degrees(),
        heading_end_deg: wrap_deg(heading_end.to_degrees()),
        heading_rad: k.heading,
    };
    a.check_finite()?;
    Ok(a)
}

impl PushAnalysis {
    /// An error naming the first non-finite result (a recording whose numbers overflow).
    fn check_finite(&self) -> Result<(), RecordingError> {
        let scalars = [
            ("J_n", self.jn_n_s),
            ("peak force", self.peak_force_n),
            ("Delta p_tn", self.dptn_n_s),
            ("arm reach", self.arm_reach_m),
            ("push-off angle", self.push_off_angle_deg),
            ("approach speed", self.approach_speed_mps),
            ("heading", self.heading_end_deg),
            ("displacement", self.displacement_m[0] + self.displacement_m[1]),
        ];
        let series = self
            .com_m
            .iter()
            .chain(&self.velocity_mps)
            .flatten()
            .chain(self.hand_samples.iter().chain(&self.force_samples).flat_map(|s| &s.1))
            .chain(&self.hand_at_contact_m)
            .chain(&self.shoulder_at_contact_m);
        let what = scalars
            .iter()
            .find(|(_, v)| !v.is_finite())
            .map(|(w, _)| *w)
            .or_else(|| series.clone().any(|v| !v.is_finite()).then_some("CoM, velocity or the push samples"));
        match what {
            Some(w) => Err(RecordingError::NonFinite { recording: self.recording.clone(), what: w.to_owned() }),
            None => Ok(()),
        }
    }
}

/// Number of normalised-time samples kept of each push's force (0 %, 1 %, ..., 100 % of the
/// contact, as in gait analysis): each is the mean of the raw samples within half a step.
pub const FORCE_SAMPLES_PER_PUSH: usize = 101;

/// Resamples `(t~, value)` pairs (t~ ascending in [0, 1]) onto `n` evenly spaced t~, each the mean
/// of the samples within half a step, or the linear interpolation where no sample falls.
fn time_normalise(raw: &[(f64, [f64; 3])], n: usize) -> Vec<(f64, [f64; 3])> {
    let step = 1.0 / (n - 1) as f64;
    (0..n)
        .map(|k| {
            let tk = k as f64 * step;
            let (mut acc, mut cnt) = ([0.0; 3], 0usize);
            for (_, v) in raw.iter().filter(|(t, _)| (t - tk).abs() <= 0.5 * step) {
                for d in 0..3 {
                    acc[d] += v[d];
                }
                cnt += 1;
            }
            if cnt > 0 {
                return (tk, acc.map(|a| a / cnt as f64));
            }
            let j = raw.iter().position(|(t, _)| *t >= tk).unwrap_or(raw.len() - 1).max(1);
            let (ta, va) = raw[j - 1];
            let (tb, vb) = raw[j];
            let f = if tb > ta { ((tk - ta) / (tb - ta)).clamp(0.0, 1.0) } else { 0.0 };
            (tk, [0, 1, 2].map(|d| va[d] + f * (vb[d] - va[d])))
        })
        .collect()
}

/// An angle in degrees wrapped to (-180, 180].
pub fn wrap_deg(a: f64) -> f64 {
    let mut x = a % 360.0;
    if x > 180.0 {
        x -= 360.0;
    }
    if x <= -180.0 {
        x += 360.0;
    }
    x
}

/// Mean and sample standard deviation.
pub fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = x.iter().sum::<f64>() / n;
    let v = if x.len() > 1 { x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (m, v.sqrt())
}

/// The distinct conditions of `analyses`: study-grid conditions first in the paper's order, then
/// any others in order of appearance.
pub fn conditions_of(analyses: &[PushAnalysis]) -> Vec<Condition> {
    let mut out: Vec<Condition> =
        Condition::study_grid().into_iter().filter(|c| analyses.iter().any(|a| a.condition.same_as(c, 1e-9))).collect();
    for a in analyses {
        if !out.iter().any(|c| c.same_as(&a.condition, 1e-9)) {
            out.push(a.condition);
        }
    }
    out
}

/// Table I: one row per condition.
pub fn table1(analyses: &[PushAnalysis]) -> Vec<Table1Row> {
    conditions_of(analyses)
        .into_iter()
        .map(|c| {
            let group: Vec<&PushAnalysis> = analyses.iter().filter(|a| a.condition.same_as(&c, 1e-9)).collect();
            let peaks: Vec<f64> = group.iter().map(|a| a.peak_force_n).collect();
            let (jm, js) = mean_std(&group.iter().map(|a| a.jn_n_s).collect::<Vec<_>>());
            let (dm, ds) = mean_std(&group.iter().map(|a| a.dptn_n_s).collect::<Vec<_>>());
            let (rm, rs) = mean_std(&group.iter().map(|a| a.ratio_pct()).collect::<Vec<_>>());
            Table1Row {
                condition: c,
                fw_max_mean_n: mean_std(&peaks).0,
                fw_max_max_n: peaks.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                jn_mean_n_s: jm,
                jn_std_n_s: js,
                dptn_mean_n_s: dm,
                dptn_std_n_s: ds,
                ratio_mean_pct: rm,
                ratio_std_pct: rs,
            }
        })
        .collect()
}
