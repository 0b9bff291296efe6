//! The skill fit of the paper's III-D: per condition, pooling every push, a least-squares cubic per
//! axis of the right hand in B over normalised contact time, a three-term Fourier series per axis
//! of the wall force in B (with its fundamental frequency fitted: a grid and golden-section search
//! over w with linear least squares inside, then Gauss-Newton on all eight parameters), the contact
//! duration, the freemotion hand position and the targets.

use nalgebra::{DMatrix, DVector, SMatrix, SVector};
use pushoff_proto::{
    ConditionSkill, Cubic, CubicPath, Fourier3, FourierForce, HumanBody, MeanStd, SKILL_LIBRARY_SCHEMA_VERSION,
    SkillLibrary, SkillTargets,
};

use crate::analysis::{PushAnalysis, conditions_of, mean_std, wrap_deg};

/// Search range of the Fourier fundamental, radians per unit normalised time. The lower bound is
/// half a period over the push: below it the seven basis functions are nearly collinear on
/// [0, 1], and a fit reaches the same residual with coefficients of 1e5 that cancel each other
/// (meaningless to a client that differentiates, blends or truncates them).
pub const FOURIER_W_RANGE: [f64; 2] = [std::f64::consts::PI, 8.0];

/// A fit that cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Fewer samples than parameters.
    #[error("{what}: {n} samples, need at least {need}")]
    TooFewSamples {
        /// What was being fitted.
        what: String,
        /// Samples available.
        n: usize,
        /// Samples needed.
        need: usize,
    },
    /// No analyses to fit.
    #[error("no pushes to fit")]
    Empty,
    /// NaN or infinity among the samples (a linear solver would not return).
    #[error("{what}: a sample is NaN or infinite")]
    NotFinite {
        /// What was being fitted.
        what: String,
    },
    /// The fitted skill is not a valid skill (a value beyond its physical range). Not a
    /// `source`: the message says it, and an error chain would say it again.
    #[error("fitted {0}")]
    Invalid(pushoff_proto::ProtoError),
}

impl From<pushoff_proto::ProtoError> for FitError {
    fn from(e: pushoff_proto::ProtoError) -> FitError {
        FitError::Invalid(e)
    }
}

fn all_finite(what: &str, t: &[f64], y: &[f64]) -> Result<(), FitError> {
    if t.iter().chain(y).all(|v| v.is_finite()) { Ok(()) } else { Err(FitError::NotFinite { what: what.into() }) }
}

/// Least-squares cubic `y = c0 + c1 t + c2 t^2 + c3 t^3`, with the RMS residual.
pub fn fit_cubic(t: &[f64], y: &[f64]) -> Result<(Cubic, f64), FitError> {
    if t.len() < 4 {
        return Err(FitError::TooFewSamples { what: "cubic".into(), n: t.len(), need: 4 });
    }
    all_finite("cubic", t, y)?;
    let mut g = SMatrix::<f64, 4, 4>::zeros();
    let mut b = SVector::<f64, 4>::zeros();
    for (&ti, &yi) in t.iter().zip(y) {
        let phi = SVector::<f64, 4>::new(1.0, ti, ti * ti, ti * ti * ti);
        g += phi * phi.transpose();
        b += phi * yi;
    }
    let c = g.svd(true, true).solve(&b, 1e-14).unwrap_or_else(|_| SVector::zeros());
    let cubic = Cubic { coeffs: [c[0], c[1], c[2], c[3]] };
    let sse: f64 = t.iter().zip(y).map(|(&ti, &yi)| (cubic.eval(ti) - yi).powi(2)).sum();
    Ok((cubic, (sse / t.len() as f64).sqrt()))
}

fn fourier_basis(w: f64, t: f64) -> SVector<f64, 7> {
    let (s1, c1) = (w * t).sin_cos();
    let (s2, c2) = (2.0 * s1 * c1, c1 * c1 - s1 * s1);
    let (s3, c3) = (s2 * c1 + c2 * s1, c2 * c1 - s2 * s1);
    SVector::<f64, 7>::from_column_slice(&[1.0, c1, c2, c3, s1, s2, s3])
}

/// Linear least squares of the Fourier coefficients at a fixed `w`: (coefficients, SSE).
fn fourier_at(w: f64, t: &[f64], y: &[f64]) -> (SVector<f64, 7>, f64) {
    let mut g = SMatrix::<f64, 7, 7>::zeros();
    let mut b = SVector::<f64, 7>::zeros();
    // Each sample's basis once, for the normal equations and the residuals.
    let basis: Vec<SVector<f64, 7>> = t.iter().map(|&ti| fourier_basis(w, ti)).collect();
    for (phi, &yi) in basis.iter().zip(y) {
        g += phi * phi.transpose();
        b += phi * yi;
    }
    let c = g.svd(true, true).solve(&b, 1e-12).unwrap_or_else(|_| SVector::zeros());
    // The residuals directly: y'y - 2 c'b + c'Gc cancels catastrophically near a perfect fit.
    let sse = basis.iter().zip(y).map(|(phi, &yi)| (phi.dot(&c) - yi).powi(2)).sum();
    (c, sse)
}

fn to_fourier(c: &SVector<f64, 7>, w: f64) -> Fourier3 {
    Fourier3 { a0: c[0], a: [c[1], c[2], c[3]], b: [c[4], c[5], c[6]], w_rad: w }
}

fn sse_of(f: &Fourier3, t: &[f64], y: &[f64]) -> f64 {
    t.iter().zip(y).map(|(&ti, &yi)| (f.eval(ti) - yi).powi(2)).sum()
}

/// Three-term Fourier fit with the fundamental `w` fitted in [`FOURIER_W_RANGE`], with the RMS
/// residual.
pub fn fit_fourier3(t: &[f64], y: &[f64]) -> Result<(Fourier3, f64), FitError> {
    fit_fourier3_in(t, y, FOURIER_W_RANGE)
}

fn fit_fourier3_in(t: &[f64], y: &[f64], [w_lo, w_hi]: [f64; 2]) -> Result<(Fourier3, f64), FitError> {
    if t.len() < 8 {
        return Err(FitError::TooFewSamples { what: "Fourier series".into(), n: t.len(), need: 8 });
    }
    all_finite("Fourier series", t, y)?;
    // 1. Grid over w.
    let n_grid = 32;
    let grid: Vec<f64> = (0..=n_grid).map(|i| w_lo + (w_hi - w_lo) * i as f64 / n_grid as f64).collect();
    let sses: Vec<f64> = grid.iter().map(|&w| fourier_at(w, t, y).1).collect();
    let best = (0..grid.len()).min_by(|&a, &b| sses[a].total_cmp(&sses[b])).unwrap_or(0);
    // 2. Golden-section search between the best point's neighbours.
    let (mut a, mut b) = (grid[best.saturating_sub(1)], grid[(best + 1).min(n_grid)]);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (fourier_at(x1, t, y).1, fourier_at(x2, t, y).1);
    for _ in 0..40 {
        if f1 < f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = fourier_at(x1, t, y).1;
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = fourier_at(x2, t, y).1;
        }
    }
    let w0 = 0.5 * (a + b);
    let (c0, _) = fourier_at(w0, t, y);
    let mut fit = to_fourier(&c0, w0);
    let mut sse = sse_of(&fit, t, y);
    // 3. Gauss-Newton on (a0, a1..3, b1..3, w): golden section alone stops at sqrt(eps) in w.
    let n = t.len();
    for _ in 0..30 {
        let mut jac = DMatrix::<f64>::zeros(n, 8);
        let mut r = DVector::<f64>::zeros(n);
        for (i, (&ti, &yi)) in t.iter().zip(y).enumerate() {
            let phi = fourier_basis(fit.w_rad, ti);
            for k in 0..7 {
                jac[(i, k)] = phi[k];
            }
            let mut dw = 0.0;
            for j in 0..3 {
                let jf = (j + 1) as f64;
                let (s, c) = (jf * fit.w_rad * ti).sin_cos();
                dw += jf * ti * (-fit.a[j] * s + fit.b[j] * c);
            }
            jac[(i, 7)] = dw;
            r[i] = yi - fit.eval(ti);
        }
        let jt = jac.transpose();
        let Ok(step) = (&jt * &jac).svd(true, true).solve(&(&jt * &r), 1e-14) else { break };
        let cand = Fourier3 {
            a0: fit.a0 + step[0],
            a: [fit.a[0] + step[1], fit.a[1] + step[2], fit.a[2] + step[3]],
            b: [fit.b[0] + step[4], fit.b[1] + step[5], fit.b[2] + step[6]],
            w_rad: fit.w_rad + step[7],
        };
        let cand_sse = sse_of(&cand, t, y);
        if cand_sse.partial_cmp(&sse) != Some(std::cmp::Ordering::Less) || !(w_lo..=w_hi).contains(&cand.w_rad) {
            break;
        }
        let done = sse - cand_sse <= 1e-15 * sse.max(1e-300);
        fit = cand;
        sse = cand_sse;
        if done || sse == 0.0 {
            break;
        }
    }
    Ok((fit, (sse / n as f64).sqrt()))
}

/// Fits the skill of one condition from its pushes (all of the same condition).
pub fn fit_condition(pushes: &[&PushAnalysis]) -> Result<ConditionSkill, FitError> {
    let first = pushes.first().ok_or(FitError::Empty)?;
    let condition = first.condition;
    let name = condition.name();
    let hand: Vec<(f64, [f64; 3])> = pushes.iter().flat_map(|p| p.hand_samples.iter().copied()).collect();
    let force: Vec<(f64, [f64; 3])> = pushes.iter().flat_map(|p| p.force_samples.iter().copied()).collect();
    let ht: Vec<f64> = hand.iter().map(|s| s.0).collect();
    let ft: Vec<f64> = force.iter().map(|s| s.0).collect();
    let mut cubics = Vec::with_capacity(3);
    let mut fouriers = Vec::with_capacity(3);
    for k in 0..3 {
        let hy: Vec<f64> = hand.iter().map(|s| s.1[k]).collect();
        cubics.push(fit_cubic(&ht, &hy).map_err(|e| label(e, &name, "hand"))?);
        let fy: Vec<f64> = force.iter().map(|s| s.1[k]).collect();
        fouriers.push(fit_fourier3(&ft, &fy).map_err(|e| label(e, &name, "force"))?);
    }
    let mean3 = |f: &dyn Fn(&PushAnalysis) -> [f64; 3]| {
        let n = pushes.len() as f64;
        let mut acc = [0.0; 3];
        for p in pushes {
            let v = f(p);
            for k in 0..3 {
                acc[k] += v[k] / n;
            }
        }
        acc
    };
    let mean1 = |f: &dyn Fn(&PushAnalysis) -> f64| pushes.iter().map(|p| f(p)).sum::<f64>() / pushes.len() as f64;
    let (dm, ds) = mean_std(&pushes.iter().map(|p| p.contact_s[1] - p.contact_s[0]).collect::<Vec<_>>());
    let mut subjects: Vec<&str> = pushes.iter().map(|p| p.subject_id.as_str()).collect();
    subjects.sort_unstable();
    subjects.dedup();
    // Angles are averaged as unit vectors so that +179 and -179 average to 180.
    let circ_mean = |f: &dyn Fn(&PushAnalysis) -> f64| {
        let (s, c) = pushes.iter().fold((0.0, 0.0), |(s, c), p| {
            let a = f(p).to_radians();
            (s + a.sin(), c + a.cos())
        });
        wrap_deg(s.atan2(c).to_degrees())
    };
    let disp = mean3(&|p| [p.displacement_m[0], p.displacement_m[1], 0.0]);
    Ok(ConditionSkill {
        condition,
        n_pushes: pushes.len(),
        n_subjects: subjects.len(),
        hand_in_com: CubicPath {
            x: cubics[0].0,
            y: cubics[1].0,
            z: cubics[2].0,
            rms_m: [cubics[0].1, cubics[1].1, cubics[2].1],
            n_samples: hand.len(),
        },
        force_in_com: FourierForce {
            x: fouriers[0].0,
            y: fouriers[1].0,
            z: fouriers[2].0,
            rms_n: [fouriers[0].1, fouriers[1].1, fouriers[2].1],
            n_samples: force.len(),
        },
        duration_s: MeanStd { mean: dm, std: ds },
        freemotion_hand_in_com_m: mean3(&|p| p.hand_at_contact_m),
        targets: SkillTargets {
            displacement_2s_m: [disp[0], disp[1]],
            push_off_angle_deg: circ_mean(&|p| p.push_off_angle_deg),
            heading_deg: circ_mean(&|p| p.heading_end_deg),
            approach_speed_mps: Some(mean1(&|p| p.approach_speed_mps)),
        },
        human: HumanBody {
            mass_kg: mean1(&|p| p.mass_kg),
            shoulder_in_com_m: mean3(&|p| p.shoulder_at_contact_m),
            arm_reach_m: mean1(&|p| p.arm_reach_m),
        },
    })
}

fn label(e: FitError, condition: &str, what: &str) -> FitError {
    match e {
        FitError::TooFewSamples { what: w, n, need } => {
            FitError::TooFewSamples { what: format!("{condition} {what} {w}"), n, need }
        }
        FitError::NotFinite { what: w } => FitError::NotFinite { what: format!("{condition} {what} {w}") },
        other => other,
    }
}

/// Fits every condition present in `analyses` (in parallel) into a library, and validates it
/// (a recording whose numbers are huge but finite cannot slip NaN into the library).
pub fn fit_library(analyses: &[PushAnalysis], source: &str, settings: Vec<String>) -> Result<SkillLibrary, FitError> {
    use rayon::prelude::*;
    if analyses.is_empty() {
        return Err(FitError::Empty);
    }
    let skills = conditions_of(analyses)
        .par_iter()
        .map(|c| {
            let group: Vec<&PushAnalysis> = analyses.iter().filter(|a| a.condition.same_as(c, 1e-9)).collect();
            fit_condition(&group)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let library = SkillLibrary {
        schema_version: SKILL_LIBRARY_SCHEMA_VERSION,
        source: source.to_owned(),
        n_recordings: analyses.len(),
        settings,
        skills,
    };
    pushoff_proto::Message::validate(&library)?;
    Ok(library)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn cubic_recovers_known_coefficients() {
        let truth = Cubic { coeffs: [0.31, -0.52, 0.77, -0.2] };
        let t: Vec<f64> = (0..200).map(|i| f64::from(i % 50) / 49.0).collect();
        let y: Vec<f64> = t.iter().map(|&t| truth.eval(t)).collect();
        let (c, rms) = fit_cubic(&t, &y).unwrap();
        for k in 0..4 {
            assert!((c.coeffs[k] - truth.coeffs[k]).abs() < 1e-9, "{:?}", c.coeffs);
        }
        assert!(rms < 1e-12);
        // With 5 mm noise, coefficients stay within a few cm (stated tolerance: 0.03 m per
        // coefficient with 2000 samples) and the residual is the noise.
        let mut rng = Rng::new(3);
        let t: Vec<f64> = (0..2000).map(|i| f64::from(i % 40) / 39.0).collect();
        let y: Vec<f64> = t.iter().map(|&t| truth.eval(t) + 0.005 * rng.normal()).collect();
        let (c, rms) = fit_cubic(&t, &y).unwrap();
        for k in 0..4 {
            assert!((c.coeffs[k] - truth.coeffs[k]).abs() < 0.03, "{:?}", c.coeffs);
        }
        assert!((rms - 0.005).abs() < 0.0005, "{rms}");
        assert!(fit_cubic(&[0.0, 1.0], &[1.0, 2.0]).is_err());
    }

    #[test]
    fn fourier_recovers_known_coefficients_and_frequency() {
        let truth = Fourier3 { a0: -80.0, a: [60.0, 15.0, -4.0], b: [30.0, -8.0, 2.5], w_rad: 3.7 };
        // Several pushes' worth of samples on [0, 1], unevenly spaced.
        let t: Vec<f64> = (0..1500).map(|i| f64::from((i * 7919) % 1500) / 1499.0).collect();
        let y: Vec<f64> = t.iter().map(|&t| truth.eval(t)).collect();
        let (f, rms) = fit_fourier3(&t, &y).unwrap();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
        assert!(close(f.w_rad, truth.w_rad), "w = {}", f.w_rad);
        assert!(close(f.a0, truth.a0));
        for j in 0..3 {
            assert!(close(f.a[j], truth.a[j]) && close(f.b[j], truth.b[j]), "{f:?}");
        }
        assert!(rms < 1e-9);

        // With 2 N noise on a ~100 N signal, the fitted curve stays within 1.5 N of the truth
        // everywhere (stated tolerance) and w within 2 %.
        let mut rng = Rng::new(5);
        let yn: Vec<f64> = y.iter().map(|v| v + 2.0 * rng.normal()).collect();
        let (f, rms) = fit_fourier3(&t, &yn).unwrap();
        let worst =
            (0..=100).map(|i| f64::from(i) / 100.0).map(|t| (f.eval(t) - truth.eval(t)).abs()).fold(0.0, f64::max);
        assert!(worst < 1.5, "worst {worst}");
        assert!((f.w_rad - truth.w_rad).abs() / truth.w_rad < 0.02, "{}", f.w_rad);
        assert!((rms - 2.0).abs() < 0.2);
    }

    /// A push-like hump (a half sine with a late shoulder, plus noise): free down to w = 0.5 the
    /// fit finds coefficients far above the peak that cancel; bounded at half a period it keeps
    /// them within the peak at the same residual.
    #[test]
    fn bounded_frequency_keeps_coefficients_within_the_peak_at_equal_residual() {
        let mut rng = Rng::new(9);
        let t: Vec<f64> = (0..3000).map(|i| f64::from(i % 100) / 99.0).collect();
        let hump = |t: f64| -300.0 * (std::f64::consts::PI * t).sin().powf(1.5) * (1.0 + 0.3 * t);
        let y: Vec<f64> = t.iter().map(|&t| hump(t) + 15.0 * rng.normal()).collect();
        let peak = (0..=100).map(|i| hump(f64::from(i) / 100.0).abs()).fold(0.0, f64::max);
        let (free, rms_free) = fit_fourier3_in(&t, &y, [0.5, 8.0]).unwrap();
        let (bounded, rms) = fit_fourier3(&t, &y).unwrap();
        let largest = |f: &Fourier3| f.a.iter().chain(&f.b).fold(f.a0.abs(), |m, c| m.max(c.abs()));
        assert!(largest(&free) > 3.0 * peak, "the free fit was expected to cancel: {free:?}");
        assert!(largest(&bounded) < 3.0 * peak, "{bounded:?} against a peak of {peak} N");
        assert!(bounded.w_rad >= std::f64::consts::PI);
        assert!(rms <= 1.01 * rms_free, "residual {rms} against {rms_free}");
    }
}
