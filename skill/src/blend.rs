//! Skills for any entry and exit angle: the weighted blend of the neighbouring conditions of the
//! study grid ([`blend_weights`], [`blend_skills`]).
//!
//! Every field of a skill is blended explicitly (the parts are destructured field by field), so
//! a field added to [`ConditionSkill`] later does not compile here until its blend is written,
//! rather than silently keeping the first part's value.

use pushoff_proto::{
    Condition, ConditionSkill, Cubic, CubicPath, Fourier3, FourierForce, HumanBody, MeanStd, SkillLibrary, SkillTargets,
};

use crate::fit::fit_fourier3;

/// Where `x` falls among the sorted `grid` values: the neighbours and their weights (one with
/// weight 1 at or beyond the ends: no extrapolation).
fn bracket(grid: &[f64], x: f64) -> Vec<(f64, f64)> {
    let (Some(&lo), Some(&hi)) = (grid.first(), grid.last()) else { return Vec::new() };
    if x <= lo {
        return vec![(lo, 1.0)];
    }
    if x >= hi {
        return vec![(hi, 1.0)];
    }
    for w in grid.windows(2) {
        if (w[0]..=w[1]).contains(&x) {
            let t = (x - w[0]) / (w[1] - w[0]);
            return [(w[0], 1.0 - t), (w[1], t)].into_iter().filter(|(_, wt)| *wt > 0.0).collect();
        }
    }
    Vec::new()
}

/// The grid conditions that blend into `condition` and their weights (summing to 1): linear in
/// the entry angle between the library's entry rows of that speed, and within each row linear in
/// the exit angle between its neighbouring exits (clamped at a row's ends).
pub fn blend_weights(library: &SkillLibrary, condition: &Condition) -> Vec<(usize, f64)> {
    let same_speed: Vec<(usize, &ConditionSkill)> =
        library.skills.iter().enumerate().filter(|(_, s)| s.condition.speed == condition.speed).collect();
    let mut entries: Vec<f64> = same_speed.iter().map(|(_, s)| s.condition.entry_deg).collect();
    entries.sort_by(f64::total_cmp);
    entries.dedup();
    let mut out = Vec::new();
    for (entry, we) in bracket(&entries, condition.entry_deg) {
        let row: Vec<(usize, f64)> = same_speed
            .iter()
            .filter(|(_, s)| s.condition.entry_deg.total_cmp(&entry).is_eq())
            .map(|(i, s)| (*i, s.condition.exit_deg))
            .collect();
        let mut exits: Vec<f64> = row.iter().map(|r| r.1).collect();
        exits.sort_by(f64::total_cmp);
        for (exit, wx) in bracket(&exits, condition.exit_deg) {
            if let Some((i, _)) = row.iter().find(|r| r.1.total_cmp(&exit).is_eq()) {
                out.push((*i, we * wx));
            }
        }
    }
    out
}

fn add<const N: usize>(acc: &mut [f64; N], v: &[f64; N], w: f64) {
    for k in 0..N {
        acc[k] += w * v[k];
    }
}

fn blend_cubic(acc: &mut Cubic, c: &Cubic, w: f64) {
    let Cubic { coeffs } = c;
    add(&mut acc.coeffs, coeffs, w);
}

/// The weighted sum of the parts' Fourier coefficients (a placeholder that the curve refit in
/// [`blend_skills`] replaces when it succeeds).
fn blend_fourier(acc: &mut Fourier3, f: &Fourier3, w: f64) {
    let Fourier3 { a0, a, b, w_rad } = f;
    acc.a0 += w * a0;
    add(&mut acc.a, a, w);
    add(&mut acc.b, b, w);
    acc.w_rad += w * w_rad;
}

fn zero_cubic() -> Cubic {
    Cubic { coeffs: [0.0; 4] }
}

fn zero_fourier() -> Fourier3 {
    Fourier3 { a0: 0.0, a: [0.0; 3], b: [0.0; 3], w_rad: 0.0 }
}

/// The weighted blend of skills (weights summing to 1), labelled `condition`: counts add up
/// (pushes) or take the largest (subjects); hand-path cubics, residuals, durations, freemotion
/// pose, targets and the demonstrators' body blend linearly; the force is the weighted mean of
/// the parts' curves, refitted as one Fourier series (the parts' frequencies differ, so blending
/// coefficients alone is off by several per cent). `None` without parts.
pub fn blend_skills(parts: &[(&ConditionSkill, f64)], condition: Condition) -> Option<ConditionSkill> {
    if let [(only, _)] = parts {
        return Some(ConditionSkill { condition, ..(*only).clone() });
    }
    parts.first()?;
    let mut out = ConditionSkill {
        condition,
        n_pushes: 0,
        n_subjects: 0,
        hand_in_com: CubicPath { x: zero_cubic(), y: zero_cubic(), z: zero_cubic(), rms_m: [0.0; 3], n_samples: 0 },
        force_in_com: FourierForce {
            x: zero_fourier(),
            y: zero_fourier(),
            z: zero_fourier(),
            rms_n: [0.0; 3],
            n_samples: 0,
        },
        duration_s: MeanStd { mean: 0.0, std: 0.0 },
        freemotion_hand_in_com_m: [0.0; 3],
        targets: SkillTargets {
            displacement_2s_m: [0.0; 2],
            push_off_angle_deg: 0.0,
            heading_deg: 0.0,
            approach_speed_mps: Some(0.0),
        },
        human: HumanBody { mass_kg: 0.0, shoulder_in_com_m: [0.0; 3], arm_reach_m: 0.0 },
    };
    for (part, w) in parts {
        let w = *w;
        let ConditionSkill {
            condition: _,
            n_pushes,
            n_subjects,
            hand_in_com,
            force_in_com,
            duration_s,
            freemotion_hand_in_com_m,
            targets,
            human,
        } = part;
        out.n_pushes += n_pushes;
        out.n_subjects = out.n_subjects.max(*n_subjects);
        let CubicPath { x, y, z, rms_m, n_samples } = hand_in_com;
        blend_cubic(&mut out.hand_in_com.x, x, w);
        blend_cubic(&mut out.hand_in_com.y, y, w);
        blend_cubic(&mut out.hand_in_com.z, z, w);
        add(&mut out.hand_in_com.rms_m, rms_m, w);
        out.hand_in_com.n_samples += n_samples;
        let FourierForce { x, y, z, rms_n, n_samples } = force_in_com;
        blend_fourier(&mut out.force_in_com.x, x, w);
        blend_fourier(&mut out.force_in_com.y, y, w);
        blend_fourier(&mut out.force_in_com.z, z, w);
        add(&mut out.force_in_com.rms_n, rms_n, w);
        out.force_in_com.n_samples += n_samples;
        let MeanStd { mean, std } = duration_s;
        out.duration_s.mean += w * mean;
        out.duration_s.std += w * std;
        add(&mut out.freemotion_hand_in_com_m, freemotion_hand_in_com_m, w);
        let SkillTargets { displacement_2s_m, push_off_angle_deg, heading_deg, approach_speed_mps } = targets;
        add(&mut out.targets.displacement_2s_m, displacement_2s_m, w);
        out.targets.push_off_angle_deg += w * push_off_angle_deg;
        out.targets.heading_deg += w * heading_deg;
        // Known only when every part knows it.
        out.targets.approach_speed_mps =
            out.targets.approach_speed_mps.zip(*approach_speed_mps).map(|(a, v)| a + w * v);
        let HumanBody { mass_kg, shoulder_in_com_m, arm_reach_m } = human;
        out.human.mass_kg += w * mass_kg;
        add(&mut out.human.shoulder_in_com_m, shoulder_in_com_m, w);
        out.human.arm_reach_m += w * arm_reach_m;
    }
    let t: Vec<f64> = (0..=100).map(|i| f64::from(i) / 100.0).collect();
    for axis in 0..3 {
        let y: Vec<f64> =
            t.iter().map(|&ti| parts.iter().map(|(p, w)| w * p.force_in_com.eval(ti)[axis]).sum()).collect();
        if let Ok((fit, _)) = fit_fourier3(&t, &y) {
            *[&mut out.force_in_com.x, &mut out.force_in_com.y, &mut out.force_in_com.z][axis] = fit;
        }
    }
    Some(out)
}
