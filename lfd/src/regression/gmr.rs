//! Gaussian mixture regression of position on time (acag-spec §9.1 and §9.6): per-component
//! conditionals mixed by `β_k ∝ α_k p(t_q | k)`.

use serde::{Deserialize, Serialize};

use crate::mixture::acag::GmrMode;
use crate::mixture::model::{Component, Mixture};

/// How the regression variance is formed (acag-spec §9.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VarianceMode {
    /// Law of total variance: `Σ β_k (σ̂²_k + x̂_k²) − x̂²` (the default).
    #[default]
    Total,
    /// The paper's eq. 28: `Σ β_k² σ̂²_k`.
    Paper,
}

/// The regression at one query time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Conditional mean `x̂`.
    pub mean: f64,
    /// Conditional variance `σ̂²`.
    pub variance: f64,
}

/// Mixes per-component conditionals `(log α_k + log p(t|k), x̂_k, σ̂²_k)` (acag-spec §9.6).
pub fn mix(terms: &[(f64, f64, f64)], mode: VarianceMode) -> Prediction {
    let m = terms.iter().map(|t| t.0).fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        // No component has mass at this time: fall back to equal weights so the output
        // stays defined (and continuous in the limit).
        let k = terms.len().max(1) as f64;
        let mean = terms.iter().map(|t| t.1).sum::<f64>() / k;
        let variance = terms.iter().map(|t| t.2 + t.1 * t.1).sum::<f64>() / k - mean * mean;
        return Prediction { mean, variance };
    }
    let betas: Vec<f64> = terms.iter().map(|t| (t.0 - m).exp()).collect();
    let z: f64 = betas.iter().sum();
    let mut mean = 0.0;
    let mut second = 0.0;
    let mut paper = 0.0;
    for (b, t) in betas.iter().zip(terms) {
        let b = b / z;
        mean += b * t.1;
        second += b * (t.2 + t.1 * t.1);
        paper += b * b * t.2;
    }
    let variance = match mode {
        VarianceMode::Total => (second - mean * mean).max(0.0),
        VarianceMode::Paper => paper,
    };
    Prediction { mean, variance }
}

/// GMR of `x` given `t` (both in the mixture's space), AcaGs by the tangent rule.
pub fn regress(mixture: &Mixture, t: f64, mode: VarianceMode) -> Prediction {
    regress_with(mixture, t, mode, GmrMode::Tangent)
}

/// GMR of `x` given `t` with an explicit treatment of AcaG components (acag-spec §9.5).
/// `PaperLiteral` also switches to the paper's β² variance.
///
/// In `Tangent` mode an AcaG that needs the numerical quadrature (the time line misses its
/// axis, or crosses it at `|τ_t| < 0.8`) gets it only if a cheap estimate of its weight —
/// the bound of [`crate::mixture::acag::AcaG::miss_bound`], or the tangent Gaussian's — comes within
/// e^−30 of the strongest component; otherwise the estimate stands in, at a weight below
/// 1e-13 of the others', which no output can tell apart from the exact one.
pub fn regress_with(mixture: &Mixture, t: f64, mode: VarianceMode, gmr: GmrMode) -> Prediction {
    let density = mixture.density;
    let mut terms: Vec<(f64, f64, f64)> = Vec::with_capacity(mixture.len());
    let mut deferred: Vec<usize> = Vec::new();
    for (j, (c, w)) in mixture.components.iter().zip(&mixture.weights).enumerate() {
        if gmr == GmrMode::Tangent
            && let Component::AcaG(g) = c
        {
            match g.tangent_at(t) {
                Some((tangent, tau_t)) => {
                    terms.push((
                        w.ln() + tangent.log_marginal,
                        tangent.mean,
                        tangent.variance,
                    ));
                    if tau_t < 0.8 {
                        deferred.push(j);
                    }
                }
                None => {
                    let (bound, x_turn) = g.miss_bound(t).unwrap_or((f64::NEG_INFINITY, 0.0));
                    terms.push((w.ln() + bound, x_turn, g.var_normal));
                    deferred.push(j);
                }
            }
            continue;
        }
        let cond = c.condition_on_time(t, gmr, density);
        terms.push((w.ln() + cond.log_marginal, cond.mean, cond.variance));
    }
    if !deferred.is_empty() {
        let settled = terms
            .iter()
            .enumerate()
            .filter(|(j, _)| !deferred.contains(j))
            .map(|(_, t)| t.0)
            .fold(f64::NEG_INFINITY, f64::max);
        let strongest = if settled.is_finite() {
            settled
        } else {
            deferred
                .iter()
                .map(|&j| terms[j].0)
                .fold(f64::NEG_INFINITY, f64::max)
        };
        for j in deferred {
            if terms[j].0 > strongest - 30.0 {
                let cond = mixture.components[j].condition_on_time(t, gmr, density);
                terms[j] = (
                    mixture.weights[j].ln() + cond.log_marginal,
                    cond.mean,
                    cond.variance,
                );
            }
        }
    }
    let mode = if gmr == GmrMode::PaperLiteral {
        VarianceMode::Paper
    } else {
        mode
    };
    mix(&terms, mode)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mixture::gaussian::{Covariance2, Gaussian};
    use crate::mixture::model::Component;

    /// A mixture of Gaussians of `(weight, mean)` sharing the covariance `[tt, tx, xx]`.
    fn gaussians(parts: &[(f64, [f64; 2])], [tt, tx, xx]: [f64; 3]) -> Mixture {
        let covariance = Covariance2 { tt, tx, xx };
        Mixture {
            weights: parts.iter().map(|part| part.0).collect(),
            components: parts
                .iter()
                .map(|&(_, mean)| {
                    Component::Gaussian(Gaussian::new(mean, covariance).expect("valid"))
                })
                .collect(),
            density: Default::default(),
        }
    }

    #[test]
    fn single_gaussian_gives_its_regression_line_and_constant_variance() {
        let mixture = gaussians(&[(1.0, [1.0, 3.0])], [2.0, 0.6, 0.5]);
        for t in [-3.0, 0.0, 1.0, 2.5, 10.0] {
            let p = regress(&mixture, t, VarianceMode::Total);
            assert!((p.mean - (3.0 + 0.3 * (t - 1.0))).abs() < 1e-12);
            assert!((p.variance - (0.5 - 0.36 / 2.0)).abs() < 1e-12);
        }
    }

    #[test]
    fn total_variance_versus_the_papers_beta_squared() {
        // acag-spec §12 item 14.
        let terms = [(0.5f64.ln(), 0.0, 1.0), (0.5f64.ln(), 2.0, 1.0)];
        let total = mix(&terms, VarianceMode::Total);
        let paper = mix(&terms, VarianceMode::Paper);
        assert!((total.mean - 1.0).abs() < 1e-12);
        assert!((total.variance - 2.0).abs() < 1e-12);
        assert!((paper.variance - 0.5).abs() < 1e-12);
    }

    #[test]
    fn mixing_weights_enter_beta() {
        // Two components with the same time marginal but unequal weights.
        let mixture = gaussians(&[(0.75, [0.0, 0.0]), (0.25, [0.0, 4.0])], [1.0, 0.0, 1.0]);
        let p = regress(&mixture, 0.3, VarianceMode::Total);
        assert!((p.mean - 1.0).abs() < 1e-12);
    }
}
