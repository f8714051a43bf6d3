//! The conventional 2-D Gaussian component over (t, x): density, weighted fit
//! (acag-spec §8.3 "Conventional Gaussian") and the GMR conditional (acag-spec §9.1).

use serde::{Deserialize, Serialize};

const LOG_TAU: f64 = 1.837_877_066_409_345_5; // ln(2π)

/// A symmetric 2×2 covariance `[[tt, tx], [tx, xx]]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Covariance2 {
    /// Variance of the first coordinate (time).
    pub tt: f64,
    /// Covariance of time and position.
    pub tx: f64,
    /// Variance of the second coordinate (position).
    pub xx: f64,
}

impl Covariance2 {
    /// Determinant.
    pub fn det(&self) -> f64 {
        self.tt * self.xx - self.tx * self.tx
    }

    /// As a row-major 2×2 matrix.
    pub fn matrix(&self) -> [[f64; 2]; 2] {
        [[self.tt, self.tx], [self.tx, self.xx]]
    }
}

/// A 2-D Gaussian with its precision and normaliser cached for fast density evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gaussian {
    mean: [f64; 2],
    covariance: Covariance2,
    precision: Covariance2,
    log_normaliser: f64,
}

impl Gaussian {
    /// A Gaussian with the given mean and covariance, or `None` when the covariance is not
    /// positive definite (or not finite).
    pub fn new(mean: [f64; 2], covariance: Covariance2) -> Option<Self> {
        let det = covariance.det();
        if !(det > 0.0
            && covariance.tt > 0.0
            && det.is_finite()
            && mean.iter().all(|m| m.is_finite()))
        {
            return None;
        }
        let precision = Covariance2 {
            tt: covariance.xx / det,
            tx: -covariance.tx / det,
            xx: covariance.tt / det,
        };
        Some(Gaussian {
            mean,
            covariance,
            precision,
            log_normaliser: -LOG_TAU - 0.5 * det.ln(),
        })
    }

    /// The weighted maximum-likelihood Gaussian of `points` with weights `weights`, plus
    /// `floor` on the diagonal (acag-spec §7 regularisation). `None` if the weights sum to
    /// zero or the result is degenerate.
    pub fn fit_weighted(points: &[[f64; 2]], weights: &[f64], floor: f64) -> Option<Self> {
        Gaussian::from_moments(&weighted_moments(points, weights)?, floor)
    }

    /// [`Gaussian::fit_weighted`] from the points' [`weighted_moments`] (which a caller
    /// fitting an AcaG to the same weights has already computed).
    pub fn from_moments(moments: &Moments, floor: f64) -> Option<Self> {
        let (_, mean, scatter) = *moments;
        Gaussian::new(
            mean,
            Covariance2 {
                tt: scatter.tt + floor,
                tx: scatter.tx,
                xx: scatter.xx + floor,
            },
        )
    }

    /// Mean `[t, x]`.
    pub fn mean(&self) -> [f64; 2] {
        self.mean
    }

    /// Covariance.
    pub fn covariance(&self) -> Covariance2 {
        self.covariance
    }

    /// Natural log of the density at `p`.
    #[inline]
    pub fn log_density(&self, p: &[f64; 2]) -> f64 {
        let dt = p[0] - self.mean[0];
        let dx = p[1] - self.mean[1];
        let q = self.precision.tt * dt * dt
            + 2.0 * self.precision.tx * dt * dx
            + self.precision.xx * dx * dx;
        self.log_normaliser - 0.5 * q
    }

    /// `Σ_n w_n log p(ξ_n)` over the points of positive weight under this Gaussian and
    /// under `other`, in one pass: each sum is the one
    /// [`crate::mixture::model::Component::weighted_log_likelihood`] gives, in the same order, but
    /// the two running sums advance side by side instead of one pass after the other.
    #[inline(never)]
    pub fn weighted_log_likelihood_beside(
        &self,
        other: &Gaussian,
        points: &[[f64; 2]],
        weights: &[f64],
    ) -> (f64, f64) {
        let (mut mine, mut theirs) = (-0.0, -0.0);
        for (p, &w) in points.iter().zip(weights) {
            if w > 0.0 {
                mine += w * self.log_density(p);
                theirs += w * other.log_density(p);
            }
        }
        (mine, theirs)
    }

    /// GMR conditional given the first coordinate (acag-spec §9.1): `(log p(t), E[x|t],
    /// Var[x|t])`.
    pub fn condition_on_time(&self, t: f64) -> Conditional {
        let c = &self.covariance;
        let dt = t - self.mean[0];
        Conditional {
            log_marginal: -0.5 * (LOG_TAU + c.tt.ln()) - 0.5 * dt * dt / c.tt,
            mean: self.mean[1] + c.tx / c.tt * dt,
            variance: c.xx - c.tx * c.tx / c.tt,
        }
    }

    /// Number of free parameters (2 mean, 3 covariance), for BIC.
    pub const PARAMETERS: usize = 5;
}

/// One component's conditional of position given time, used by GMR.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conditional {
    /// `log p(t_q | k)`.
    pub log_marginal: f64,
    /// `E[x | t_q, k]`.
    pub mean: f64,
    /// `Var[x | t_q, k]`.
    pub variance: f64,
}

/// Weighted total, mean and (biased) scatter of 2-D points, as [`weighted_moments`] gives
/// them.
pub type Moments = (f64, [f64; 2], Covariance2);

/// Weighted total, mean and (biased) scatter of 2-D points; `None` if the weights sum to
/// zero. One pass over the data, accumulating about the first point so that the running
/// sums stay small whatever the data's offset.
pub fn weighted_moments(points: &[[f64; 2]], weights: &[f64]) -> Option<Moments> {
    let origin = *points.first()?;
    // Two independent lanes of accumulators break the add dependency chain (so the loop
    // runs at the machine's throughput, not its latency) without spilling registers.
    let mut acc = [[0.0f64; 2]; 6];
    let lanes = points.len() / 2 * 2;
    for (p4, w4) in points[..lanes]
        .chunks_exact(2)
        .zip(weights[..lanes].chunks_exact(2))
    {
        for l in 0..2 {
            add_moments(&mut acc, l, &p4[l], w4[l], &origin);
        }
    }
    for (p, &w) in points[lanes..].iter().zip(&weights[lanes..]) {
        add_moments(&mut acc, 0, p, w, &origin);
    }
    moments_from_sums(&acc, origin)
}

/// [`weighted_moments`] of `points` under weights that are zero everywhere but at
/// `members` (increasing indices), where they are `member_weights`: the same sums to the
/// bit, from a pass over the members only. Each member goes into the accumulator lane its
/// index gives in [`weighted_moments`], in the same order; the points left out would have
/// added exact zeros. k-means clusters start the EM this way: a pass over every point per
/// cluster made the initialisation's cost grow with the number of components.
pub fn weighted_moments_of(
    points: &[[f64; 2]],
    members: &[usize],
    member_weights: &[f64],
) -> Option<Moments> {
    let origin = *points.first()?;
    let lanes = points.len() / 2 * 2;
    let mut acc = [[0.0f64; 2]; 6];
    for (&i, &w) in members.iter().zip(member_weights) {
        let lane = if i < lanes { i & 1 } else { 0 };
        add_moments(&mut acc, lane, points.get(i)?, w, &origin);
    }
    moments_from_sums(&acc, origin)
}

/// Adds the point `p` of weight `w` to `lane` of the weighted sums `[w, t, x, tt, tx, xx]`
/// about `origin`.
#[inline(always)]
fn add_moments(acc: &mut [[f64; 2]; 6], lane: usize, p: &[f64; 2], w: f64, origin: &[f64; 2]) {
    let (t, x) = (p[0] - origin[0], p[1] - origin[1]);
    let (wt, wx) = (w * t, w * x);
    acc[0][lane] += w;
    acc[1][lane] += wt;
    acc[2][lane] += wx;
    acc[3][lane] += wt * t;
    acc[4][lane] += wt * x;
    acc[5][lane] += wx * x;
}

/// The moments from the two lanes of weighted sums `[w, t, x, tt, tx, xx]` about `origin`.
fn moments_from_sums(acc: &[[f64; 2]; 6], origin: [f64; 2]) -> Option<Moments> {
    let [w_sum, st, sx, stt, stx, sxx] = acc.map(|a| a[0] + a[1]);
    if !(w_sum > 0.0) {
        return None;
    }
    let (mt, mx) = (st / w_sum, sx / w_sum);
    let scatter = Covariance2 {
        tt: (stt / w_sum - mt * mt).max(0.0),
        tx: stx / w_sum - mt * mx,
        xx: (sxx / w_sum - mx * mx).max(0.0),
    };
    Some((w_sum, [origin[0] + mt, origin[1] + mx], scatter))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_of_members_are_the_moments_under_a_zero_one_mask_to_the_bit() {
        // Odd and even lengths: the last point of an odd set has a lane of its own.
        for n in [7, 8, 301] {
            let points: Vec<[f64; 2]> = (0..n)
                .map(|i| [3.0 + i as f64 * 0.013, (i as f64 * 0.37).sin() - 1.5])
                .collect();
            for stride in [1, 2, 3, 5] {
                let members: Vec<usize> = (0..n)
                    .filter(|&i: &usize| (i * 7 + 1).is_multiple_of(stride))
                    .collect();
                let member_weights: Vec<f64> =
                    members.iter().map(|&i| 0.5 + (i % 4) as f64).collect();
                let mut mask = vec![0.0; n];
                for (&i, &w) in members.iter().zip(&member_weights) {
                    mask[i] = w;
                }
                let full = weighted_moments(&points, &mask).expect("weights");
                let sparse =
                    weighted_moments_of(&points, &members, &member_weights).expect("weights");
                let bits = |(w, m, c): Moments| [w, m[0], m[1], c.tt, c.tx, c.xx].map(f64::to_bits);
                assert_eq!(bits(full), bits(sparse), "n {n}, stride {stride}");
            }
        }
        assert!(weighted_moments_of(&[[0.0, 0.0]], &[], &[]).is_none());
        assert!(weighted_moments_of(&[[0.0, 0.0]], &[3], &[1.0]).is_none());
    }

    #[test]
    fn two_log_likelihoods_in_one_pass_are_the_two_passes_to_the_bit() {
        use crate::mixture::acag::DensityMode;
        use crate::mixture::model::Component;
        let points: Vec<[f64; 2]> = (0..301)
            .map(|i| [i as f64 * 0.01, (i as f64 * 0.37).sin()])
            .collect();
        // Zero weights are skipped by both.
        let weights: Vec<f64> = (0..301).map(|i| ((i % 5) as f64) * 0.3).collect();
        let a = Gaussian::fit_weighted(&points, &weights, 1e-6).expect("fits");
        let b = Gaussian::new(
            [1.0, 0.2],
            Covariance2 {
                tt: 0.4,
                tx: -0.1,
                xx: 0.9,
            },
        )
        .expect("valid");
        let (mine, theirs) = a.weighted_log_likelihood_beside(&b, &points, &weights);
        let one = |g: Gaussian| {
            Component::Gaussian(g).weighted_log_likelihood(&points, &weights, DensityMode::Nearest)
        };
        assert_eq!(mine.to_bits(), one(a).to_bits());
        assert_eq!(theirs.to_bits(), one(b).to_bits());
    }

    #[test]
    fn density_integrates_to_one_and_matches_closed_form() {
        let g = Gaussian::new(
            [1.0, -2.0],
            Covariance2 {
                tt: 0.5,
                tx: 0.2,
                xx: 0.3,
            },
        )
        .expect("positive definite");
        let h = 0.02;
        let mut total = 0.0;
        for i in -300..=300 {
            for j in -300..=300 {
                let p = [1.0 + i as f64 * h, -2.0 + j as f64 * h];
                total += g.log_density(&p).exp() * h * h;
            }
        }
        assert!((total - 1.0).abs() < 1e-6, "{total}");
        let at_mean = g.log_density(&[1.0, -2.0]);
        let expected = -(std::f64::consts::TAU).ln() - 0.5 * (0.5f64 * 0.3 - 0.04).ln();
        assert!((at_mean - expected).abs() < 1e-12);
    }

    #[test]
    fn rejects_singular_covariance() {
        let c = Covariance2 {
            tt: 1.0,
            tx: 1.0,
            xx: 1.0,
        };
        assert!(Gaussian::new([0.0, 0.0], c).is_none());
    }
}
