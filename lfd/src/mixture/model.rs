//! A mixture over (t, x) whose components are conventional Gaussians (or, with the
//! generalized model, AcaGs): density, responsibilities (acag-spec §8.1) and BIC.

use crate::mixture::acag::{AcaG, DensityMode, GmrMode};
use crate::mixture::gaussian::{Conditional, Gaussian};
use crate::runtime::fastmath::exp_nonpositive;
use crate::runtime::gather::indices_where;
use crate::runtime::vectorised::vectorised;

/// One mixture component.
#[derive(Debug, Clone, PartialEq)]
pub enum Component {
    /// A conventional Gaussian.
    Gaussian(Gaussian),
    /// An active curve axis Gaussian.
    AcaG(AcaG),
}

impl Component {
    /// Natural log of the component density at `p`.
    #[inline]
    pub fn log_density(&self, p: &[f64; 2], density: DensityMode) -> f64 {
        match self {
            Component::Gaussian(g) => g.log_density(p),
            Component::AcaG(g) => g.log_density(p, density),
        }
    }

    /// `Σ_n w_n log p(ξ_n)` over the points with positive weight.
    ///
    /// Out of line and specialised per kind: inlined into the M-step, the running sum was
    /// kept on the stack (a store and a load per point), which profiles showed as most of
    /// the M-step's own time. The sum is the same, in the same order.
    #[inline(never)]
    pub fn weighted_log_likelihood(
        &self,
        points: &[[f64; 2]],
        weights: &[f64],
        density: DensityMode,
    ) -> f64 {
        match self {
            Component::Gaussian(g) => weighted_sum(points, weights, |p| g.log_density(p)),
            Component::AcaG(g) => weighted_sum(points, weights, |p| g.log_density(p, density)),
        }
    }

    /// Writes `offset + log p(ξ_n)` for every point into `out` (one dispatch per call, so
    /// that the loop inside is specialised and vectorised; inlined into the E-step's AVX2
    /// copy).
    #[inline]
    pub fn log_density_into(
        &self,
        points: &[[f64; 2]],
        offset: f64,
        density: DensityMode,
        out: &mut [f64],
    ) {
        match self {
            Component::Gaussian(g) => {
                for (o, p) in out.iter_mut().zip(points) {
                    *o = offset + g.log_density(p);
                }
            }
            Component::AcaG(g) => {
                for (o, p) in out.iter_mut().zip(points) {
                    *o = offset + g.log_density(p, density);
                }
            }
        }
    }

    /// The GMR conditional of position given time.
    pub fn condition_on_time(&self, t: f64, gmr: GmrMode, density: DensityMode) -> Conditional {
        match self {
            Component::Gaussian(g) => g.condition_on_time(t),
            Component::AcaG(g) => g.condition_on_time(t, gmr, density),
        }
    }

    /// Free parameters of the component, for BIC.
    pub fn parameter_count(&self) -> usize {
        match self {
            Component::Gaussian(_) => Gaussian::PARAMETERS,
            Component::AcaG(_) => AcaG::PARAMETERS,
        }
    }

    /// `"gaussian"` or `"acag"`.
    pub fn kind(&self) -> &'static str {
        match self {
            Component::Gaussian(_) => "gaussian",
            Component::AcaG(_) => "acag",
        }
    }
}

/// Tube coordinates `(s, d)` of every point under one AcaG's axis (`NaN` where a point was
/// not projected). Only the axis (frame, `a`, `b`) matters, not the variances, so the
/// coordinates stay valid while an EM run re-estimates Σ1 and Σ2.
#[derive(Debug, Clone, Default)]
pub struct TubeCache {
    /// The AcaG whose axis the coordinates belong to.
    axis: Option<AcaG>,
    /// Per point `(s, d)`, or `(NaN, NaN)`.
    pub coords: Vec<(f64, f64)>,
}

impl TubeCache {
    /// A cache of `coords` computed under `acag`'s axis.
    pub fn new(acag: &AcaG, coords: Vec<(f64, f64)>) -> Self {
        TubeCache {
            axis: Some(*acag),
            coords,
        }
    }

    /// Whether this cache holds the coordinates of `n` points under `acag`'s axis.
    pub fn holds(&self, acag: &AcaG, n: usize) -> bool {
        self.coords.len() == n && self.axis.is_some_and(|g| g.same_axis(acag))
    }

    /// Empties the cache for `n` points under `acag`'s axis.
    pub fn reset(&mut self, acag: &AcaG, n: usize) {
        self.axis = Some(*acag);
        self.coords.clear();
        self.coords.resize(n, (f64::NAN, f64::NAN));
    }
}

/// Weighted components; the weights sum to one.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixture {
    /// Mixing weights `α_k`.
    pub weights: Vec<f64>,
    /// The components.
    pub components: Vec<Component>,
    /// How AcaG components evaluate their density.
    pub density: DensityMode,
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
        self.e_step_with_tubes(points, responsibilities, &mut Vec::new())
    }

    /// E-step that also keeps, for every AcaG component (nearest-foot-point density), the
    /// tube coordinates `(s, d)` of every point, so that the M-step can score the current
    /// geometry without projecting the points again. `tubes[j]` is empty for the others.
    ///
    /// On entry `tubes[j]` may already hold coordinates for component `j`'s axis (the
    /// M-step leaves those of the axis it chose): they are used instead of projecting the
    /// points again, which halves the foot-point work of an EM iteration.
    pub fn e_step_with_tubes(
        &self,
        points: &[[f64; 2]],
        responsibilities: &mut Vec<f64>,
        tubes: &mut Vec<TubeCache>,
    ) -> f64 {
        e_step_kernel(self, points, None, responsibilities, tubes)
    }

    /// [`Mixture::e_step_with_tubes`] of weighted points (a coreset's cells): each point's
    /// responsibilities are scaled by its weight, so that they sum to it and the M-step's
    /// weighted moments count the cell as its points, and the log-likelihood is
    /// `Σ w_n log p(ξ_n)`. `None` is [`Mixture::e_step_with_tubes`], to the bit.
    pub fn weighted_e_step_with_tubes(
        &self,
        points: &[[f64; 2]],
        weights: Option<&[f64]>,
        responsibilities: &mut Vec<f64>,
        tubes: &mut Vec<TubeCache>,
    ) -> f64 {
        e_step_kernel(self, points, weights, responsibilities, tubes)
    }
}

/// `Σ w f(p)` over the points of positive weight, in their order (from −0, as `sum` starts).
#[inline(always)]
fn weighted_sum(points: &[[f64; 2]], weights: &[f64], f: impl Fn(&[f64; 2]) -> f64) -> f64 {
    let mut total = -0.0;
    for (p, &w) in points.iter().zip(weights) {
        if w > 0.0 {
            total += w * f(p);
        }
    }
    total
}

/// `Σ r` in order (out of line for the reason given at
/// [`Component::weighted_log_likelihood`]).
#[inline(never)]
pub(crate) fn ordered_sum(values: &[f64]) -> f64 {
    values.iter().sum()
}

/// [`ordered_sum`] of each row of `rows` (rows of `n` values, end to end). Each row is summed
/// in its own order, to the bit; four rows at a time advance their sums side by side, where
/// one row's sum is a chain of additions that each wait for the last.
#[inline(never)]
pub(crate) fn ordered_row_sums(rows: &[f64], n: usize) -> Vec<f64> {
    if n == 0 {
        return Vec::new();
    }
    let mut sums = Vec::with_capacity(rows.len() / n);
    let mut groups = rows.chunks_exact(4 * n);
    for group in &mut groups {
        let (r0, rest) = group.split_at(n);
        let (r1, rest) = rest.split_at(n);
        let (r2, r3) = rest.split_at(n);
        // The sums start where `Sum` starts (−0.0), so that they are its to the bit.
        let mut acc = [-0.0f64; 4];
        for (((a, b), c), d) in r0.iter().zip(r1).zip(r2).zip(r3) {
            acc[0] += a;
            acc[1] += b;
            acc[2] += c;
            acc[3] += d;
        }
        sums.extend_from_slice(&acc);
    }
    sums.extend(groups.remainder().chunks_exact(n).map(ordered_sum));
    sums
}

vectorised! {
    /// [`Mixture::e_step_with_tubes`]'s work, in a function of its own so that its loops
    /// get the AVX2 copy where the CPU has it.
    fn e_step_kernel(
        mixture: &Mixture,
        points: &[[f64; 2]],
        weights: Option<&[f64]>,
        responsibilities: &mut Vec<f64>,
        tubes: &mut Vec<TubeCache>,
    ) -> f64 {
        let n = points.len();
        let k = mixture.len();
        // Every entry is written below, so the buffer is only sized, not cleared (clearing
        // it cost a memset of n·k values per iteration).
        responsibilities.resize(n * k, 0.0);
        tubes.resize_with(k, TubeCache::default);
        let log_weights: Vec<f64> = mixture.weights.iter().map(|w| w.ln()).collect();
        let mut acags: Vec<(usize, &AcaG)> = Vec::new();
        for (j, component) in mixture.components.iter().enumerate() {
            let row = &mut responsibilities[j * n..(j + 1) * n];
            let offset = log_weights[j];
            match component {
                Component::AcaG(g) if mixture.density == DensityMode::Nearest => {
                    let cache = &mut tubes[j];
                    if !cache.holds(g, n) {
                        cache.reset(g, n);
                    }
                    // Exact values where the cache has them, bounds elsewhere (made exact
                    // below where they can matter); both are computed and one selected, so
                    // that the loop vectorises.
                    for ((o, p), &(s, d)) in row.iter_mut().zip(points).zip(&cache.coords) {
                        let bound = g.log_density_bound(p);
                        let exact = g.log_density_at(s, d);
                        *o = offset + if s.is_nan() { bound } else { exact };
                    }
                    acags.push((j, g));
                }
                _ => {
                    tubes[j] = TubeCache::default();
                    component.log_density_into(points, offset, mixture.density, row);
                }
            }
        }
        if !acags.is_empty() {
            // Project a point onto an AcaG only where its bound comes within PRUNE nats of
            // the best exact value of the point so far (the Gaussians', the cached ones,
            // those of the AcaGs projected before): a skipped component keeps its bound,
            // and its responsibility (below e^−40) changes nothing the EM reports. Each
            // AcaG projects its points in one vectorised batch.
            const PRUNE: f64 = 40.0;
            let mut best = vec![f64::NEG_INFINITY; n];
            for (j, row) in responsibilities.chunks_exact(n).enumerate() {
                if acags.iter().any(|(a, _)| *a == j) {
                    // Bounds do not count: a point not projected adds −∞, which `max` skips
                    // (`best` is never NaN), so that the loop has no branch.
                    let cached = &tubes[j].coords;
                    for ((b, &value), &(s, _)) in best.iter_mut().zip(row).zip(cached) {
                        *b = b.max(if s.is_nan() { f64::NEG_INFINITY } else { value });
                    }
                } else {
                    for (b, &value) in best.iter_mut().zip(row) {
                        *b = b.max(value);
                    }
                }
            }
            let mut wanted = Vec::with_capacity(n);
            for &(j, g) in &acags {
                let row = &mut responsibilities[j * n..(j + 1) * n];
                let cache = &mut tubes[j].coords;
                indices_where(n, &mut wanted, |i| {
                    cache[i].0.is_nan() & (row[i] > best[i] - PRUNE)
                });
                g.project_into(points, &wanted, cache);
                for &i in &wanted {
                    let (s, d) = cache[i];
                    let value = log_weights[j] + g.log_density_at(s, d);
                    row[i] = value;
                    best[i] = best[i].max(value);
                }
            }
        }
        // Component-major passes over contiguous rows, so that the compiler can vectorise
        // the log-sum-exp.
        let mut maxes = vec![f64::NEG_INFINITY; n];
        for row in responsibilities.chunks_exact(n) {
            for (m, &l) in maxes.iter_mut().zip(row) {
                *m = m.max(l);
            }
        }
        let mut stranded = Vec::new();
        if maxes.iter().any(|m| !m.is_finite()) {
            indices_where(n, &mut stranded, |i| !maxes[i].is_finite());
        }
        for &i in &stranded {
            maxes[i] = 0.0;
        }
        let mut sums = vec![0.0; n];
        for row in responsibilities.chunks_exact_mut(n) {
            for ((r, &m), s) in row.iter_mut().zip(&maxes).zip(sums.iter_mut()) {
                let e = exp_nonpositive(*r - m);
                *r = e;
                *s += e;
            }
        }
        let inverse: Vec<f64> = match weights {
            None => sums.iter().map(|s| 1.0 / s).collect(),
            Some(w) => sums.iter().zip(w).map(|(s, w)| w / s).collect(),
        };
        for row in responsibilities.chunks_exact_mut(n) {
            for (r, inv) in row.iter_mut().zip(&inverse) {
                *r *= inv;
            }
        }
        let mut total = match weights {
            None => {
                // Sums of exp lie in [1, K]; multiplying 16 of them before one `ln` stays
                // far from overflow (64^16 = 8e28) and saves most logarithms.
                let mut total: f64 = maxes.iter().sum();
                for chunk in sums.chunks(16) {
                    total += chunk.iter().product::<f64>().ln();
                }
                total
            }
            Some(w) => maxes
                .iter()
                .zip(&sums)
                .zip(w)
                .map(|((m, s), w)| w * (m + s.ln()))
                .sum(),
        };
        for &i in &stranded {
            // No component gives the point any density: share it equally rather than produce
            // NaN; the log-likelihood reports the problem as -inf.
            let share = weights.map_or(1.0, |w| w[i]) / k as f64;
            for j in 0..k {
                responsibilities[j * n + i] = share;
            }
            total = f64::NEG_INFINITY;
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use super::{ordered_row_sums, ordered_sum};

    #[test]
    fn row_sums_are_each_rows_ordered_sum_to_the_bit() {
        let mut rng = crate::random::Rng::new(3);
        for (rows, n) in [(1, 7), (4, 7), (5, 300), (9, 33), (8, 1)] {
            // Values of many magnitudes, so that the order of the additions shows.
            let values: Vec<f64> = (0..rows * n)
                .map(|_| rng.uniform() * 10f64.powi((rng.uniform() * 20.0) as i32 - 10))
                .collect();
            let sums = ordered_row_sums(&values, n);
            let expected: Vec<u64> = values.chunks(n).map(|r| ordered_sum(r).to_bits()).collect();
            assert_eq!(
                sums.iter().map(|s| s.to_bits()).collect::<Vec<_>>(),
                expected
            );
        }
    }
}
