//! The skill store behind the query service: the human skill library, each robot's theta per
//! condition (copy-and-scale until a campaign improves it), and answers for any condition by
//! interpolation between the neighbouring conditions of the study grid.

use std::collections::BTreeMap;

use pushoff_proto::{
    ANSWER_SCHEMA_VERSION, BlendPart, Condition, ConditionSkill, SkillAnswer, SkillLibrary, Theta, keys::HUMAN,
};
use pushoff_sim::Robot;

use crate::campaign::{CampaignResult, starting_inv_k};

/// Why a query cannot be answered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnswerError {
    /// The robot is not served.
    #[error("unknown robot {robot:?} (served: {known})")]
    UnknownRobot {
        /// The name asked for.
        robot: String,
        /// The robots served, comma-separated.
        known: String,
    },
    /// The library has no condition at that speed.
    #[error("the skill library has no {speed} conditions")]
    NoConditions {
        /// The speed asked for.
        speed: String,
    },
}

/// Blended skills kept for repeated off-grid queries (the force refit costs milliseconds).
const BLEND_CACHE_MAX: usize = 4096;

type BlendKey = (u8, u64, u64);

/// Skills and thetas, answered by robot and condition.
#[derive(Debug, Clone)]
pub struct SkillStore {
    library: SkillLibrary,
    /// Off-grid blends by (speed, entry bits, exit bits); the library never changes, so neither
    /// do they.
    blends: std::sync::Arc<std::sync::Mutex<std::collections::HashMap<BlendKey, ConditionSkill>>>,
    /// Theta per robot, per condition name.
    thetas: BTreeMap<String, BTreeMap<String, Theta>>,
    revisions: BTreeMap<String, u64>,
}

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

fn add3(acc: &mut [f64; 3], v: &[f64; 3], w: f64) {
    for k in 0..3 {
        acc[k] += w * v[k];
    }
}

/// The weighted blend of skills (weights summing to 1), labelled `condition`.
pub fn blend_skills(parts: &[(&ConditionSkill, f64)], condition: Condition) -> Option<ConditionSkill> {
    let first = parts.first()?.0;
    if parts.len() == 1 {
        return Some(ConditionSkill { condition, ..first.clone() });
    }
    let mut s = first.clone();
    s.condition = condition;
    s.n_pushes = parts.iter().map(|(p, _)| p.n_pushes).sum();
    s.n_subjects = parts.iter().map(|(p, _)| p.n_subjects).max().unwrap_or(0);
    let zero3 = [0.0; 3];
    for c in [&mut s.hand_in_com.x, &mut s.hand_in_com.y, &mut s.hand_in_com.z] {
        c.coeffs = [0.0; 4];
    }
    for f in [&mut s.force_in_com.x, &mut s.force_in_com.y, &mut s.force_in_com.z] {
        f.a0 = 0.0;
        f.a = zero3;
        f.b = zero3;
        f.w_rad = 0.0;
    }
    s.hand_in_com.rms_m = zero3;
    s.force_in_com.rms_n = zero3;
    s.duration_s.mean = 0.0;
    s.duration_s.std = 0.0;
    s.freemotion_hand_in_com_m = zero3;
    s.targets.displacement_2s_m = [0.0; 2];
    s.targets.push_off_angle_deg = 0.0;
    s.targets.heading_deg = 0.0;
    s.human.mass_kg = 0.0;
    s.human.shoulder_in_com_m = zero3;
    s.human.arm_reach_m = 0.0;
    for (p, w) in parts {
        let w = *w;
        for (acc, c) in [
            (&mut s.hand_in_com.x, &p.hand_in_com.x),
            (&mut s.hand_in_com.y, &p.hand_in_com.y),
            (&mut s.hand_in_com.z, &p.hand_in_com.z),
        ] {
            for k in 0..4 {
                acc.coeffs[k] += w * c.coeffs[k];
            }
        }
        for (acc, f) in [
            (&mut s.force_in_com.x, &p.force_in_com.x),
            (&mut s.force_in_com.y, &p.force_in_com.y),
            (&mut s.force_in_com.z, &p.force_in_com.z),
        ] {
            acc.a0 += w * f.a0;
            add3(&mut acc.a, &f.a, w);
            add3(&mut acc.b, &f.b, w);
            acc.w_rad += w * f.w_rad;
        }
        add3(&mut s.hand_in_com.rms_m, &p.hand_in_com.rms_m, w);
        add3(&mut s.force_in_com.rms_n, &p.force_in_com.rms_n, w);
        s.duration_s.mean += w * p.duration_s.mean;
        s.duration_s.std += w * p.duration_s.std;
        add3(&mut s.freemotion_hand_in_com_m, &p.freemotion_hand_in_com_m, w);
        for k in 0..2 {
            s.targets.displacement_2s_m[k] += w * p.targets.displacement_2s_m[k];
        }
        s.targets.push_off_angle_deg += w * p.targets.push_off_angle_deg;
        s.targets.heading_deg += w * p.targets.heading_deg;
        s.human.mass_kg += w * p.human.mass_kg;
        add3(&mut s.human.shoulder_in_com_m, &p.human.shoulder_in_com_m, w);
        s.human.arm_reach_m += w * p.human.arm_reach_m;
    }
    // The force: the weighted mean of the parts' curves, refitted as one Fourier series (the
    // parts' frequencies differ, so blending coefficients alone is off by several per cent).
    let t: Vec<f64> = (0..=100).map(|i| f64::from(i) / 100.0).collect();
    for axis in 0..3 {
        let y: Vec<f64> =
            t.iter().map(|&ti| parts.iter().map(|(p, w)| w * p.force_in_com.eval(ti)[axis]).sum()).collect();
        if let Ok((fit, _)) = pushoff_skill::fit_fourier3(&t, &y) {
            *[&mut s.force_in_com.x, &mut s.force_in_com.y, &mut s.force_in_com.z][axis] = fit;
        }
    }
    Some(s)
}

impl SkillStore {
    /// A store serving `robots` (and `human`) with copy-and-scale thetas: phi = 0 and 1/k by
    /// dynamic similarity.
    pub fn new(library: SkillLibrary, robots: &[Robot]) -> SkillStore {
        let mut thetas = BTreeMap::new();
        for robot in robots {
            let per: BTreeMap<String, Theta> = library
                .skills
                .iter()
                .map(|s| {
                    let theta = Theta {
                        phi_deg: 0.0,
                        inv_k: starting_inv_k(robot, s),
                        cost_total: None,
                        evaluations: 0,
                        source: "copy-and-scale".into(),
                    };
                    (s.condition.name(), theta)
                })
                .collect();
            thetas.insert(robot.config.name.clone(), per);
        }
        let revisions = thetas.keys().map(|k| (k.clone(), 0)).chain([(HUMAN.to_owned(), 0)]).collect();
        SkillStore { library, blends: Default::default(), thetas, revisions }
    }

    /// The human skill library.
    pub fn library(&self) -> &SkillLibrary {
        &self.library
    }

    /// The robots served, `human` included, sorted.
    pub fn robots(&self) -> Vec<String> {
        let mut r: Vec<String> = self.thetas.keys().cloned().chain([HUMAN.to_owned()]).collect();
        r.sort();
        r
    }

    /// Takes the best theta of each finished campaign whose cost beats the one held.
    pub fn apply_campaigns(&mut self, results: &[CampaignResult]) -> usize {
        let mut changed = 0;
        for r in results {
            let b = &r.best;
            let theta = Theta {
                phi_deg: b.phi_deg,
                inv_k: b.inv_k,
                cost_total: Some(b.cost_total),
                evaluations: r.evaluations,
                source: "optimised".into(),
            };
            if self.set_theta(&b.robot, &b.condition, theta) {
                changed += 1;
            }
        }
        changed
    }

    /// Sets a robot's theta for a grid condition when it has no cost yet or a higher one; true
    /// when it changed (the robot's revision then increases).
    pub fn set_theta(&mut self, robot: &str, condition: &Condition, theta: Theta) -> bool {
        let Some(per) = self.thetas.get_mut(robot) else { return false };
        let Some(held) = per.get_mut(&condition.name()) else { return false };
        let better = match (held.cost_total, theta.cost_total) {
            (_, None) => false,
            (None, Some(_)) => true,
            (Some(old), Some(new)) => new < old,
        };
        if better {
            *held = theta;
            *self.revisions.entry(robot.to_owned()).or_default() += 1;
        }
        better
    }

    fn blend_cached(&self, parts: &[(&ConditionSkill, f64)], condition: &Condition) -> Option<ConditionSkill> {
        if parts.len() == 1 {
            return blend_skills(parts, *condition);
        }
        let key = (
            u8::from(condition.speed == pushoff_proto::Speed::Jogging),
            condition.entry_deg.to_bits(),
            condition.exit_deg.to_bits(),
        );
        let mut cache = self.blends.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(s) = cache.get(&key) {
            return Some(s.clone());
        }
        // Computed under the lock: concurrent queries of one new condition refit it once.
        let s = blend_skills(parts, *condition)?;
        if cache.len() >= BLEND_CACHE_MAX {
            cache.clear();
        }
        cache.insert(key, s.clone());
        Some(s)
    }

    /// The answer for `robot` at `condition` (any angles in [0, 90]).
    pub fn answer(&self, robot: &str, condition: &Condition) -> Result<SkillAnswer, AnswerError> {
        let thetas = if robot == HUMAN {
            None
        } else {
            Some(self.thetas.get(robot).ok_or_else(|| AnswerError::UnknownRobot {
                robot: robot.to_owned(),
                known: self.robots().join(", "),
            })?)
        };
        let weights = blend_weights(&self.library, condition);
        if weights.is_empty() {
            return Err(AnswerError::NoConditions { speed: condition.speed.to_string() });
        }
        let parts: Vec<(&ConditionSkill, f64)> = weights.iter().map(|&(i, w)| (&self.library.skills[i], w)).collect();
        let on_grid = parts.len() == 1 && parts[0].0.condition.same_as(condition, 1e-9);
        let skill = self
            .blend_cached(&parts, condition)
            .ok_or_else(|| AnswerError::NoConditions { speed: condition.speed.to_string() })?;
        let theta = thetas.map(|per| {
            let mut t = Theta { phi_deg: 0.0, inv_k: 0.0, cost_total: None, evaluations: 0, source: String::new() };
            for (s, w) in &parts {
                if let Some(h) = per.get(&s.condition.name()) {
                    t.phi_deg += w * h.phi_deg;
                    t.inv_k += w * h.inv_k;
                    t.evaluations += h.evaluations;
                    if on_grid {
                        t.cost_total = h.cost_total;
                        t.source.clone_from(&h.source);
                    }
                }
            }
            if !on_grid {
                t.source = "interpolated".into();
            }
            t
        });
        Ok(SkillAnswer {
            schema_version: ANSWER_SCHEMA_VERSION,
            robot: robot.to_owned(),
            condition: *condition,
            interpolated: !on_grid,
            blend: parts.iter().map(|(s, w)| BlendPart { condition: s.condition, weight: *w }).collect(),
            skill,
            theta,
            revision: self.revisions.get(robot).copied().unwrap_or(0),
        })
    }
}
