//! CMA-ES with an ask/tell interface (Hansen's tutorial, default parameters), written for
//! campaigns whose evaluations arrive out of order from remote agents:
//!
//! - every candidate carries a [`CandidateId`] (campaign, generation, index);
//! - bounds through a bijective transform `x = c + h tanh(y / h)` (identity near the middle), so
//!   the sample that was asked is the one that is told, never a repaired one;
//! - a generation closes when all its candidates are told, or early with at least a minimum
//!   fraction of them ([`Cmaes::close_generation`]), the missing ones dropped; a late outcome for
//!   an older generation is refused;
//! - the whole state (including the RNG) is a snapshot's `CmaesState` ([`Cmaes::to_state`]);
//!   restoring it ([`Cmaes::from_state`]) continues exactly.

use nalgebra::{DMatrix, DVector};
use pushoff_proto::snapshot::CmaesState;
use pushoff_skill::Rng;
use serde::{Deserialize, Serialize};

/// Identifies a candidate: the optimiser's name (its [`CmaesConfig::campaign`]), the generation
/// and the index within it. A campaign maps it to its typed trial id
/// ([`pushoff_proto::TrialId`]), which has the same three fields on the wire.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct CandidateId {
    /// The optimiser's name.
    pub campaign: String,
    /// Generation number (0-based).
    pub generation: u64,
    /// Index within the generation.
    pub index: usize,
}

impl std::fmt::Display for CandidateId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}/{}", self.campaign, self.generation, self.index)
    }
}

/// A point to evaluate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Its id.
    pub id: CandidateId,
    /// The point in the problem's (bounded) coordinates.
    pub x: Vec<f64>,
}

/// Why a tell was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TellError {
    /// The id belongs to another campaign.
    #[error("candidate of campaign {got:?} told to campaign {expected:?}")]
    WrongCampaign {
        /// Campaign of this optimiser.
        expected: String,
        /// Campaign of the id.
        got: String,
    },
    /// The generation already closed (or is not yet asked).
    #[error("candidate {index} of generation {generation} is not pending (current generation {current})")]
    NotPending {
        /// Generation of the id.
        generation: u64,
        /// Index of the id.
        index: usize,
        /// Current generation.
        current: u64,
    },
    /// A second value for the same candidate.
    #[error("candidate {index} of generation {generation} was already told")]
    Duplicate {
        /// Generation.
        generation: u64,
        /// Index.
        index: usize,
    },
    /// A NaN or infinite value.
    #[error("f = {0} is not finite")]
    NotFinite(f64),
    /// Too few values to close the generation early.
    #[error("only {told} of {total} candidates told, need {need}")]
    TooFew {
        /// Told so far.
        told: usize,
        /// Population size.
        total: usize,
        /// Needed.
        need: usize,
    },
}

/// Settings of one optimisation (a snapshot's type: the optimiser's state is written as it is).
pub use pushoff_proto::snapshot::CmaesConfig;

/// The optimiser. Its whole state is written and read as a snapshot's
/// [`pushoff_proto::snapshot::CmaesState`] ([`Cmaes::to_state`], [`Cmaes::from_state`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Cmaes {
    config: CmaesConfig,
    n: usize,
    lambda: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    chi_n: f64,
    /// Mean in internal coordinates.
    mean: Vec<f64>,
    sigma: f64,
    cov: Vec<f64>,
    p_sigma: Vec<f64>,
    p_c: Vec<f64>,
    generation: u64,
    rng: Rng,
    /// Internal points of the pending generation and their values.
    pending: Vec<(Vec<f64>, Option<f64>)>,
    evaluations: u64,
    best: Option<(Vec<f64>, f64)>,
}

fn to_internal(x: f64, b: [f64; 2]) -> f64 {
    if !(b[0].is_finite() && b[1].is_finite()) {
        return x;
    }
    let (c, h) = (0.5 * (b[0] + b[1]), 0.5 * (b[1] - b[0]));
    let u = ((x - c) / h).clamp(-1.0 + 1e-15, 1.0 - 1e-15);
    h * u.atanh()
}

/// Largest useful |internal coordinate| of a bounded coordinate: tanh(18) = 1 - 5e-16, the bound
/// to double precision.
fn internal_limit(b: [f64; 2]) -> Option<f64> {
    (b[0].is_finite() && b[1].is_finite()).then(|| 18.0 * 0.5 * (b[1] - b[0]))
}

fn to_external(y: f64, b: [f64; 2]) -> f64 {
    if !(b[0].is_finite() && b[1].is_finite()) {
        return y;
    }
    let (c, h) = (0.5 * (b[0] + b[1]), 0.5 * (b[1] - b[0]));
    c + h * (y / h).tanh()
}

impl Cmaes {
    /// The whole state, as a snapshot holds it.
    pub fn to_state(&self) -> CmaesState {
        CmaesState {
            config: self.config.clone(),
            n: self.n,
            lambda: self.lambda,
            weights: self.weights.clone(),
            mu_eff: self.mu_eff,
            c_sigma: self.c_sigma,
            d_sigma: self.d_sigma,
            c_c: self.c_c,
            c_1: self.c_1,
            c_mu: self.c_mu,
            chi_n: self.chi_n,
            mean: self.mean.clone(),
            sigma: self.sigma,
            cov: self.cov.clone(),
            p_sigma: self.p_sigma.clone(),
            p_c: self.p_c.clone(),
            generation: self.generation,
            rng: self.rng.to_state(),
            pending: self.pending.clone(),
            evaluations: self.evaluations,
            best: self.best.clone(),
        }
    }

    /// The optimiser of a snapshot's state (checked: [`CmaesState::validate`]); it goes on
    /// exactly where the one that wrote it stood.
    pub fn from_state(s: CmaesState) -> Result<Cmaes, pushoff_proto::ProtoError> {
        s.validate()?;
        Ok(Cmaes {
            rng: Rng::from_state(&s.rng),
            config: s.config,
            n: s.n,
            lambda: s.lambda,
            weights: s.weights,
            mu_eff: s.mu_eff,
            c_sigma: s.c_sigma,
            d_sigma: s.d_sigma,
            c_c: s.c_c,
            c_1: s.c_1,
            c_mu: s.c_mu,
            chi_n: s.chi_n,
            mean: s.mean,
            sigma: s.sigma,
            cov: s.cov,
            p_sigma: s.p_sigma,
            p_c: s.p_c,
            generation: s.generation,
            pending: s.pending,
            evaluations: s.evaluations,
            best: s.best,
        })
    }

    /// A new optimiser. Panics never: the dimension is the length of `x0` (at least 1), a missing
    /// bound means none, extra bounds are ignored.
    pub fn new(config: CmaesConfig) -> Cmaes {
        let n = config.x0.len().max(1);
        let lambda = config.lambda.unwrap_or(4 + (3.0 * (n as f64).ln()).floor() as usize).max(2);
        let mu = lambda / 2;
        let nf = n as f64;
        // Hansen's 2016 default weights: positive for the best mu, negative ("active CMA", as in
        // pycma's default) for the rest.
        let raw: Vec<f64> = (0..lambda).map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - ((i + 1) as f64).ln()).collect();
        let pos_sum: f64 = raw[..mu].iter().sum();
        let mu_eff = pos_sum.powi(2) / raw[..mu].iter().map(|w| w * w).sum::<f64>();
        let neg_sum: f64 = raw[mu..].iter().map(|w| w.abs()).sum();
        let mu_eff_neg =
            if neg_sum > 0.0 { neg_sum.powi(2) / raw[mu..].iter().map(|w| w * w).sum::<f64>() } else { 0.0 };
        let alpha_cov = 2.0;
        let c_1 = alpha_cov / ((nf + 1.3).powi(2) + mu_eff);
        let c_mu = (1.0 - c_1)
            .min(alpha_cov * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + alpha_cov * mu_eff / 2.0));
        let alpha_neg =
            (1.0 + c_1 / c_mu).min(1.0 + 2.0 * mu_eff_neg / (mu_eff + 2.0)).min((1.0 - c_1 - c_mu) / (nf * c_mu));
        let weights: Vec<f64> = raw
            .iter()
            .map(|&w| {
                if w >= 0.0 {
                    w / pos_sum
                } else if neg_sum > 0.0 {
                    alpha_neg * w / neg_sum
                } else {
                    0.0
                }
            })
            .collect();
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        let bound = |i: usize| config.bounds.get(i).copied().unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
        let mean: Vec<f64> = (0..n).map(|i| to_internal(config.x0.get(i).copied().unwrap_or(0.0), bound(i))).collect();
        let mut cov = vec![0.0; n * n];
        for i in 0..n {
            cov[i * n + i] = 1.0;
        }
        let rng = Rng::new(config.seed);
        Cmaes {
            sigma: config.sigma0,
            config,
            n,
            lambda,
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
            mean,
            cov,
            p_sigma: vec![0.0; n],
            p_c: vec![0.0; n],
            generation: 0,
            rng,
            pending: Vec::new(),
            evaluations: 0,
            best: None,
        }
    }

    fn bound(&self, i: usize) -> [f64; 2] {
        self.config.bounds.get(i).copied().unwrap_or([f64::NEG_INFINITY, f64::INFINITY])
    }

    fn external(&self, y: &[f64]) -> Vec<f64> {
        y.iter().enumerate().map(|(i, v)| to_external(*v, self.bound(i))).collect()
    }

    fn cov_matrix(&self) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.n, self.n, &self.cov)
    }

    /// The candidates of the current generation (sampled on the first call of a generation; the
    /// same ones, with their ids, on later calls until it closes).
    pub fn ask(&mut self) -> Vec<Candidate> {
        if self.pending.is_empty() {
            let eig = self.cov_matrix().symmetric_eigen();
            let d: Vec<f64> = eig.eigenvalues.iter().map(|v| v.max(0.0).sqrt()).collect();
            for _ in 0..self.lambda {
                let z = DVector::from_iterator(self.n, (0..self.n).map(|_| self.rng.normal()));
                let dz = DVector::from_iterator(self.n, (0..self.n).map(|i| d[i] * z[i]));
                let y = &eig.eigenvectors * dz;
                let x: Vec<f64> = (0..self.n).map(|i| self.mean[i] + self.sigma * y[i]).collect();
                self.pending.push((x, None));
            }
        }
        self.pending
            .iter()
            .enumerate()
            .map(|(index, (y, _))| Candidate {
                id: CandidateId { campaign: self.config.campaign.clone(), generation: self.generation, index },
                x: self.external(y),
            })
            .collect()
    }

    /// Records the value of a candidate; closes the generation when all are in.
    pub fn tell(&mut self, id: &CandidateId, f: f64) -> Result<(), TellError> {
        if id.campaign != self.config.campaign {
            return Err(TellError::WrongCampaign { expected: self.config.campaign.clone(), got: id.campaign.clone() });
        }
        if !f.is_finite() {
            return Err(TellError::NotFinite(f));
        }
        if id.generation != self.generation || id.index >= self.pending.len() {
            return Err(TellError::NotPending { generation: id.generation, index: id.index, current: self.generation });
        }
        if self.pending[id.index].1.is_some() {
            return Err(TellError::Duplicate { generation: id.generation, index: id.index });
        }
        self.pending[id.index].1 = Some(f);
        self.evaluations += 1;
        let x = self.external(&self.pending[id.index].0);
        if self.best.as_ref().is_none_or(|b| f < b.1) {
            self.best = Some((x, f));
        }
        if self.pending.iter().all(|p| p.1.is_some()) {
            self.update();
        }
        Ok(())
    }

    /// Closes the current generation with the values told so far, if at least `min_fraction` of
    /// the population is in (a deadline passed); the rest is dropped.
    pub fn close_generation(&mut self, min_fraction: f64) -> Result<(), TellError> {
        let told = self.pending.iter().filter(|p| p.1.is_some()).count();
        let need = ((min_fraction * self.lambda as f64).ceil() as usize).max(2);
        if told < need {
            return Err(TellError::TooFew { told, total: self.lambda, need });
        }
        self.update();
        Ok(())
    }

    fn update(&mut self) {
        let n = self.n;
        let mut done: Vec<(Vec<f64>, f64)> = self.pending.drain(..).filter_map(|(y, f)| f.map(|f| (y, f))).collect();
        done.sort_by(|a, b| a.1.total_cmp(&b.1));
        // With fewer told than the population (a generation closed early), recombine the best of
        // them with the default positive weights for that size and skip the active update.
        let w: Vec<f64> = if done.len() == self.lambda {
            self.weights.clone()
        } else {
            let mu = (done.len() / 2).max(1);
            let raw: Vec<f64> =
                (0..mu).map(|i| ((done.len() as f64 + 1.0) / 2.0).ln() - ((i + 1) as f64).ln()).collect();
            let sum: f64 = raw.iter().sum();
            raw.iter().map(|v| v / sum).collect()
        };
        let mu_eff = {
            let pos: Vec<f64> = w.iter().copied().filter(|v| *v > 0.0).collect();
            pos.iter().sum::<f64>().powi(2) / pos.iter().map(|v| v * v).sum::<f64>()
        };
        let old = DVector::from_column_slice(&self.mean);
        let mut new = DVector::zeros(n);
        for (wi, (y, _)) in w.iter().zip(&done).filter(|(wi, _)| **wi > 0.0) {
            new += DVector::from_column_slice(y) * *wi;
        }
        let y_w = (&new - &old) / self.sigma;
        let c = self.cov_matrix();
        let eig = c.clone().symmetric_eigen();
        let inv_sqrt = DMatrix::from_diagonal(&eig.eigenvalues.map(|v| 1.0 / v.max(1e-300).sqrt()));
        let c_inv_sqrt = &eig.eigenvectors * inv_sqrt * eig.eigenvectors.transpose();
        let ps = DVector::from_column_slice(&self.p_sigma) * (1.0 - self.c_sigma)
            + &c_inv_sqrt * &y_w * (self.c_sigma * (2.0 - self.c_sigma) * mu_eff).sqrt();
        let g = (self.generation + 1) as f64;
        let norm_ps = ps.norm();
        let h_sigma =
            norm_ps / (1.0 - (1.0 - self.c_sigma).powf(2.0 * g)).sqrt() < (1.4 + 2.0 / (n as f64 + 1.0)) * self.chi_n;
        let hs = if h_sigma { 1.0 } else { 0.0 };
        let pc = DVector::from_column_slice(&self.p_c) * (1.0 - self.c_c)
            + &y_w * (hs * (self.c_c * (2.0 - self.c_c) * mu_eff).sqrt());
        let mut rank_mu = DMatrix::zeros(n, n);
        for (wi, (y, _)) in w.iter().zip(&done) {
            let yi = (DVector::from_column_slice(y) - &old) / self.sigma;
            // Negative weights are rescaled by n / |C^-1/2 y|^2 (bounded update).
            let wi = if *wi < 0.0 { *wi * n as f64 / (&c_inv_sqrt * &yi).norm_squared().max(1e-300) } else { *wi };
            rank_mu += &yi * yi.transpose() * wi;
        }
        let delta = (1.0 - hs) * self.c_c * (2.0 - self.c_c);
        let w_sum: f64 = w.iter().sum();
        let c_new = c * (1.0 - self.c_1 - self.c_mu * w_sum + self.c_1 * delta)
            + &pc * pc.transpose() * self.c_1
            + rank_mu * self.c_mu;
        // Keep it exactly symmetric.
        let c_sym = (&c_new + c_new.transpose()) * 0.5;
        self.sigma *= ((self.c_sigma / self.d_sigma) * (norm_ps / self.chi_n - 1.0)).exp();
        // An optimum on a bound lies at infinity in internal coordinates: the mean stops at the
        // internal limit (the bound to double precision) and the step size cannot outgrow it.
        if let Some(cap) = (0..n).filter_map(|i| internal_limit(self.bound(i))).reduce(f64::max) {
            self.sigma = self.sigma.min(cap);
        }
        self.mean =
            new.iter().enumerate().map(|(i, v)| internal_limit(self.bound(i)).map_or(*v, |l| v.clamp(-l, l))).collect();
        self.p_sigma = ps.as_slice().to_vec();
        self.p_c = pc.as_slice().to_vec();
        self.cov = (0..n * n).map(|k| c_sym[(k / n, k % n)]).collect();
        self.generation += 1;
    }

    /// Current generation number.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// Evaluations told so far.
    pub fn evaluations(&self) -> u64 {
        self.evaluations
    }

    /// Best point and value seen so far.
    pub fn best(&self) -> Option<(&[f64], f64)> {
        self.best.as_ref().map(|(x, f)| (x.as_slice(), *f))
    }

    /// Current mean, problem coordinates.
    pub fn mean(&self) -> Vec<f64> {
        self.external(&self.mean)
    }

    /// Current step size (internal coordinates).
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Population size.
    pub fn lambda(&self) -> usize {
        self.lambda
    }

    /// Largest standard deviation along a coordinate (internal coordinates), for a stopping rule.
    pub fn max_std(&self) -> f64 {
        (0..self.n).map(|i| self.sigma * self.cov[i * self.n + i].sqrt()).fold(0.0, f64::max)
    }
}
