//! Zero-phase Butterworth low-pass filtering (forward-backward, like `scipy.signal.filtfilt`) and
//! central-difference derivatives.

use std::f64::consts::PI;

/// One second-order section `(b0, b1, b2, a1, a2)` with `a0 = 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
}

impl Biquad {
    /// Direct-form-II-transposed state for a constant input `x` in steady state (unit DC gain).
    fn steady_state(&self, x: f64) -> [f64; 2] {
        let y = x * (self.b[0] + self.b[1] + self.b[2]) / (1.0 + self.a[0] + self.a[1]);
        let z2 = self.b[2] * x - self.a[1] * y;
        let z1 = self.b[1] * x - self.a[0] * y + z2;
        [z1, z2]
    }

    fn run(&self, data: &mut [f64], mut z: [f64; 2]) {
        for v in data.iter_mut() {
            let x = *v;
            let y = self.b[0] * x + z[0];
            z[0] = self.b[1] * x - self.a[0] * y + z[1];
            z[1] = self.b[2] * x - self.a[1] * y;
            *v = y;
        }
    }
}

/// Lowest cut-off accepted as a fraction of the sample rate (1e-4: 0.012 Hz at 120 Hz).
pub const MIN_CUTOFF_FRACTION: f64 = 1e-4;

/// A digital Butterworth low-pass filter of even order as cascaded second-order sections.
#[derive(Debug, Clone, PartialEq)]
pub struct Butterworth {
    sections: Vec<Biquad>,
    order: usize,
}

/// Why a filter cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// Cut-off not strictly between 0 and the Nyquist frequency.
    #[error("cut-off {cutoff_hz} Hz must lie strictly between 0 and the Nyquist frequency {nyquist_hz} Hz")]
    Cutoff {
        /// Requested cut-off.
        cutoff_hz: f64,
        /// Half the sample rate.
        nyquist_hz: f64,
    },
    /// Cut-off so far below the sample rate that the filter's poles sit on the unit circle in
    /// floating point (its output would be noise or NaN).
    #[error("cut-off {cutoff_hz} Hz is below {min_hz} Hz, the lowest stable cut-off at {rate_hz} Hz")]
    CutoffTooLow {
        /// Requested cut-off.
        cutoff_hz: f64,
        /// The lowest accepted, a 1e-4 fraction of the rate.
        min_hz: f64,
        /// The sample rate.
        rate_hz: f64,
    },
    /// Order zero, odd or above 12.
    #[error("filter order {order} must be even, from 2 to 12")]
    Order {
        /// Requested order.
        order: usize,
    },
}

impl Butterworth {
    /// Design a low-pass of `order` (even) at `cutoff_hz` for `rate_hz`, by the bilinear transform
    /// with pre-warping.
    pub fn low_pass(order: usize, cutoff_hz: f64, rate_hz: f64) -> Result<Self, FilterError> {
        let nyquist_hz = rate_hz / 2.0;
        if !(cutoff_hz > 0.0 && cutoff_hz < nyquist_hz) {
            return Err(FilterError::Cutoff { cutoff_hz, nyquist_hz });
        }
        let min_hz = MIN_CUTOFF_FRACTION * rate_hz;
        if cutoff_hz < min_hz {
            return Err(FilterError::CutoffTooLow { cutoff_hz, min_hz, rate_hz });
        }
        if order == 0 || order % 2 == 1 || order > 12 {
            return Err(FilterError::Order { order });
        }
        let k = 2.0 * rate_hz;
        let wc = k * (PI * cutoff_hz / rate_hz).tan();
        let n = order as f64;
        let sections = (0..order / 2)
            .map(|i| {
                // Analog pole pair at wc * exp(j theta), theta in the left half plane.
                let theta = PI * (2.0 * i as f64 + 1.0 + n) / (2.0 * n);
                let re = wc * theta.cos();
                let mag2 = wc * wc;
                let a0 = k * k - 2.0 * re * k + mag2;
                let a1 = -2.0 * k * k + 2.0 * mag2;
                let a2 = k * k + 2.0 * re * k + mag2;
                let g = wc * wc / a0;
                Biquad { b: [g, 2.0 * g, g], a: [a1 / a0, a2 / a0] }
            })
            .collect();
        Ok(Butterworth { sections, order })
    }

    /// Zero-phase filtering: forward then backward, on an odd reflection of the ends, each pass
    /// started in steady state. The effective order is twice the design order.
    pub fn filtfilt(&self, x: &[f64]) -> Vec<f64> {
        let n = x.len();
        if n < 2 {
            return x.to_vec();
        }
        let pad = (3 * (self.order + 1)).max(n / 4).min(n - 1);
        let mut ext = Vec::with_capacity(n + 2 * pad);
        for i in (1..=pad).rev() {
            ext.push(2.0 * x[0] - x[i]);
        }
        ext.extend_from_slice(x);
        for i in 1..=pad {
            ext.push(2.0 * x[n - 1] - x[n - 1 - i]);
        }
        for s in &self.sections {
            let z = s.steady_state(ext[0]);
            s.run(&mut ext, z);
        }
        ext.reverse();
        for s in &self.sections {
            let z = s.steady_state(ext[0]);
            s.run(&mut ext, z);
        }
        ext.reverse();
        ext[pad..pad + n].to_vec()
    }

    /// Magnitude of the (single-pass) frequency response at `f_hz`.
    pub fn gain(&self, f_hz: f64, rate_hz: f64) -> f64 {
        let w = 2.0 * PI * f_hz / rate_hz;
        let (c1, s1) = (w.cos(), -w.sin());
        let (c2, s2) = ((2.0 * w).cos(), -(2.0 * w).sin());
        self.sections
            .iter()
            .map(|s| {
                let nr = s.b[0] + s.b[1] * c1 + s.b[2] * c2;
                let ni = s.b[1] * s1 + s.b[2] * s2;
                let dr = 1.0 + s.a[0] * c1 + s.a[1] * c2;
                let di = s.a[0] * s1 + s.a[1] * s2;
                ((nr * nr + ni * ni) / (dr * dr + di * di)).sqrt()
            })
            .product()
    }
}

/// Derivative of uniformly sampled `x` by central differences (one-sided at the ends).
pub fn central_difference(x: &[f64], dt_s: f64) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return vec![0.0; n];
    }
    (0..n)
        .map(|i| {
            if i == 0 {
                (x[1] - x[0]) / dt_s
            } else if i == n - 1 {
                (x[n - 1] - x[n - 2]) / dt_s
            } else {
                (x[i + 1] - x[i - 1]) / (2.0 * dt_s)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn butterworth_response_is_maximally_flat_with_minus_3db_at_cutoff() {
        let f = Butterworth::low_pass(4, 6.0, 120.0).unwrap();
        assert!((f.gain(0.0, 120.0) - 1.0).abs() < 1e-12);
        assert!((f.gain(6.0, 120.0) - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9);
        // 4th order: about -24 dB per octave well above cut-off (bilinear makes it steeper).
        assert!(f.gain(24.0, 120.0) < 0.01);
        assert!(Butterworth::low_pass(3, 6.0, 120.0).is_err());
        assert!(Butterworth::low_pass(4, 70.0, 120.0).is_err());
    }

    #[test]
    fn filtfilt_has_no_lag_and_keeps_ramps() {
        let f = Butterworth::low_pass(4, 6.0, 120.0).unwrap();
        let rate = 120.0;
        // A slow sine passes with no phase shift.
        let x: Vec<f64> = (0..600).map(|i| (2.0 * PI * 1.0 * f64::from(i) / rate).sin()).collect();
        let y = f.filtfilt(&x);
        let err = x.iter().zip(&y).skip(60).take(480).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(err < 2e-3, "{err}");
        // A ramp is kept, ends included (odd reflection; the steady-state start assumes a
        // constant, so a ramp leaves a transient of well under 1 % of one sample's step).
        let r: Vec<f64> = (0..200).map(|i| 0.5 + 0.01 * f64::from(i)).collect();
        let yr = f.filtfilt(&r);
        let err = r.iter().zip(&yr).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(err < 1e-4, "{err}");
        // Fast noise is removed.
        let hf: Vec<f64> = (0..600).map(|i| (2.0 * PI * 40.0 * f64::from(i) / rate).sin()).collect();
        let yh = f.filtfilt(&hf);
        assert!(yh[100..500].iter().all(|v| v.abs() < 1e-3));
    }

    #[test]
    fn central_difference_is_exact_on_quadratics() {
        let dt = 0.01;
        let x: Vec<f64> = (0..50).map(|i| (f64::from(i) * dt).powi(2)).collect();
        let v = central_difference(&x, dt);
        for (i, vi) in v.iter().enumerate().skip(1).take(48) {
            assert!((vi - 2.0 * i as f64 * dt).abs() < 1e-9);
        }
    }
}
