//! A mixture over (t, x) whose components are conventional Gaussians (or, with the
//! generalized model, AcaGs): density, responsibilities (acag-spec §8.1) and BIC.

use crate::gaussian::{Conditional, Gaussian};

/// One mixture component.
#[derive(Debug, Clone, PartialEq)]
pub enum Component {
    /// A conventional Gaussian.
    Gaussian(Gaussian),
}

impl Component {
    /// Natural log of the component density at `p`.
    #[inline]
    pub fn log_density(&self, p: &[f64; 2]) -> f64 {
        match self {
            Component::Gaussian(g) => g.log_density(p),
        }
    }

    /// The GMR conditional of position given time.
    pub fn condition_on_time(&self, t: f64) -> Conditional {
        match self {
            Component::Gaussian(g) => g.condition_on_time(t),
        }
    }

    /// Free parameters of the component, for BIC.
    pub fn parameter_count(&self) -> usize {
        match self {
            Component::Gaussian(_) => Gaussian::PARAMETERS,
        }
    }

    /// `"gaussian"` or `"acag"`.
    pub fn kind(&self) -> &'static str {
        match self {
            Component::Gaussian(_) => "gaussian",
        }
    }
}

/// Weighted components; the weights sum to one.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixture {
    /// Mixing weights `α_k`.
    pub weights: Vec<f64>,
    /// The components.
    pub components: Vec<Component>,
}

impl Mixture {
    /// Number of components.
    pub fn len(&self) -> usize {
        self.components.len()
    }

    /// True when the mixture has no component.
    pub fn is_empty(&self) -> bool {
        self.components.is_empty()
    }

    /// Free parameters: every component's plus `K − 1` weights.
    pub fn parameter_count(&self) -> usize {
        self.components
            .iter()
            .map(Component::parameter_count)
            .sum::<usize>()
            + self.len().saturating_sub(1)
    }

    /// Bayesian information criterion `−2 LL + p ln N`.
    pub fn bic(&self, log_likelihood: f64, points: usize) -> f64 {
        -2.0 * log_likelihood + self.parameter_count() as f64 * (points as f64).ln()
    }

    /// Log-likelihood of `points` under the mixture.
    pub fn log_likelihood(&self, points: &[[f64; 2]]) -> f64 {
        let mut scratch = Vec::new();
        self.e_step(points, &mut scratch)
    }

    /// E-step (acag-spec §8.1): fills `responsibilities` (component-major, `K × N`) and
    /// returns the log-likelihood. Evaluated in the log domain with log-sum-exp.
    pub fn e_step(&self, points: &[[f64; 2]], responsibilities: &mut Vec<f64>) -> f64 {
        let n = points.len();
        let k = self.len();
        responsibilities.clear();
        responsibilities.resize(n * k, 0.0);
        for (j, (component, &w)) in self.components.iter().zip(&self.weights).enumerate() {
            let log_w = w.ln();
            let row = &mut responsibilities[j * n..(j + 1) * n];
            for (r, p) in row.iter_mut().zip(points) {
                *r = log_w + component.log_density(p);
            }
        }
        let mut total = 0.0;
        for i in 0..n {
            let mut m = f64::NEG_INFINITY;
            for j in 0..k {
                m = m.max(responsibilities[j * n + i]);
            }
            if !m.is_finite() {
                // No component gives the point any density: share it equally rather than
                // produce NaN; the log-likelihood reports the problem as -inf.
                for j in 0..k {
                    responsibilities[j * n + i] = 1.0 / k as f64;
                }
                total += m;
                continue;
            }
            let mut sum = 0.0;
            for j in 0..k {
                let e = (responsibilities[j * n + i] - m).exp();
                responsibilities[j * n + i] = e;
                sum += e;
            }
            let inv = 1.0 / sum;
            for j in 0..k {
                responsibilities[j * n + i] *= inv;
            }
            total += m + sum.ln();
        }
        total
    }
}
