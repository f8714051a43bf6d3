//! Expectation–maximisation for a mixture over 2-D (t, x) points (acag-spec §7–8): k-means++
//! initialisation, log-domain E-step, M-step with a variance floor, dead-component removal,
//! convergence test and `n_init` restarts keeping the best log-likelihood.

use crate::error::LearnError;
use crate::mixture::acag::{AcaG, AcagSettings, DensityMode};
use crate::mixture::gaussian::{Gaussian, weighted_moments, weighted_moments_of};
use crate::mixture::kmeans::kmeans_weighted;
use crate::mixture::model::{Component, Mixture, TubeCache, ordered_row_sums};
use crate::mixture::overrelax;
use crate::skill::config::ModelKind;

/// Settings of one mixture fit.
#[derive(Debug, Clone, PartialEq)]
pub struct EmSettings {
    /// Number of components to start from.
    pub components: usize,
    /// Iteration cap (acag-spec §8.5; the paper used a fixed 10).
    pub max_iterations: usize,
    /// Absolute tolerance per point: stop when the gain is at most `tolerance_abs · N`.
    pub tolerance_abs: f64,
    /// Relative tolerance: stop when the gain is at most `tolerance_rel · |LL|`.
    pub tolerance_rel: f64,
    /// Number of k-means++ restarts of the whole EM.
    pub restarts: usize,
    /// Seed of the first restart (restart r uses `seed + r`).
    pub seed: u64,
    /// Variance floor relative to the mean per-coordinate variance of the data.
    pub regularization: f64,
    /// Conventional (`Gmm`) or generalized (`Ggmm`) mixture.
    pub model: ModelKind,
    /// AcaG settings (used by `Ggmm`).
    pub acag: AcagSettings,
    /// Over-relaxed steps where EM crawls (see [`crate::mixture::overrelax`]); `false` is plain EM.
    pub overrelax: bool,
    /// Where in time (z-space, increasing) the first EM run's components meet: one
    /// component starts from the points of each time piece instead of from k-means, and the
    /// k-means restarts compete with it. Empty: k-means only. (An extension of acag-spec §7:
    /// the capacity's pieces end where the mean turns, and a component across a corner
    /// rounds it off.)
    pub time_breaks: Vec<f64>,
}

impl Default for EmSettings {
    fn default() -> Self {
        EmSettings {
            components: 5,
            max_iterations: 200,
            tolerance_abs: 1e-9,
            tolerance_rel: 1e-10,
            restarts: 5,
            seed: 0,
            regularization: 1e-6,
            model: ModelKind::Gmm,
            acag: AcagSettings::default(),
            overrelax: true,
            time_breaks: Vec::new(),
        }
    }
}

/// The result of a mixture fit.
#[derive(Debug, Clone, PartialEq)]
pub struct MixtureFit {
    /// The fitted mixture.
    pub mixture: Mixture,
    /// Its log-likelihood on the data.
    pub log_likelihood: f64,
    /// EM iterations of the kept restart.
    pub iterations: usize,
    /// Whether the kept restart met the tolerance before the iteration cap.
    pub converged: bool,
    /// Components removed as dead (initial clusters under 3 points, or responsibility mass
    /// below `max(3, 1e-4 N)`), in the kept restart.
    pub removed_components: usize,
    /// Log-likelihood before each iteration's M-step, then of the final parameters.
    pub history: Vec<f64>,
    /// Index of the kept restart.
    pub restart: usize,
}

/// Called after every EM iteration with `(restart, iteration, log_likelihood)`; returning
/// `false` cancels the fit.
pub type IterationHook<'a> = &'a mut dyn FnMut(usize, usize, f64) -> bool;

/// Fits a Gaussian mixture to `points` by EM with restarts.
pub fn fit(
    points: &[[f64; 2]],
    settings: &EmSettings,
    hook: IterationHook<'_>,
) -> Result<MixtureFit, LearnError> {
    fit_weighted(points, None, settings, hook)
}

/// [`fit`] to weighted points: a point of weight `w` counts as `w` points at one spot (the
/// cells of a `coreset`). Weights are positive and finite. The log-likelihood, the masses
/// behind the mixing weights, the dead-component mass and the absolute tolerance are all
/// in points, so a fit to a coreset reads like one to the points it stands for. With
/// `None` this is [`fit`], to the bit.
pub fn fit_weighted(
    points: &[[f64; 2]],
    weights: Option<&[f64]>,
    settings: &EmSettings,
    hook: IterationHook<'_>,
) -> Result<MixtureFit, LearnError> {
    if points.len() < 3 {
        return Err(mixture_error(format!(
            "{} points are too few for a mixture (at least 3)",
            points.len()
        )));
    }
    if let Some(w) = weights
        && (w.len() != points.len() || w.iter().any(|w| !(w.is_finite() && *w > 0.0)))
    {
        return Err(mixture_error(format!(
            "{} weights for {} points, or a weight that is not positive and finite",
            w.len(),
            points.len()
        )));
    }
    let data = Weighted {
        points,
        weights,
        total: weights.map_or(points.len() as f64, |w| w.iter().sum()),
    };
    let floor = variance_floor_weighted(points, weights, settings.regularization);
    // Every restart runs a few iterations; only the most likely one runs to convergence
    // ("short EM" screening: the restarts cost little more than one fit).
    let pieces = !settings.time_breaks.is_empty();
    let candidates = settings.restarts.max(1) + usize::from(pieces);
    let mut runs = Vec::with_capacity(candidates);
    for restart in 0..candidates {
        // The k-means restarts keep their seeds `seed + r` whether or not pieces come first.
        let labels = match restart.checked_sub(usize::from(pieces)) {
            None => time_piece_labels(points, &settings.time_breaks),
            Some(r) => {
                let seed = settings.seed.wrapping_add(r as u64);
                kmeans_weighted(points, weights, settings.components, seed, 100).labels
            }
        };
        if let Some(initial) = initialise(&data, &labels, settings, floor) {
            let mut run = EmRun::new(initial, restart);
            let screen = if candidates > 1 {
                SCREENING_ITERATIONS
            } else {
                usize::MAX
            };
            run.advance(&data, settings, floor, screen, hook)?;
            runs.push(run);
        }
    }
    let mut best = runs
        .into_iter()
        .max_by(|a, b| a.log_likelihood().total_cmp(&b.log_likelihood()))
        .ok_or_else(|| {
            mixture_error(
                "every initialisation was degenerate (all points coincide?); use fewer \
                 components or raise `regularization`"
                    .into(),
            )
        })?;
    if !best.finished {
        best.advance(&data, settings, floor, usize::MAX, hook)?;
    }
    Ok(best.into_fit())
}

fn mixture_error(reason: String) -> LearnError {
    LearnError::Mixture {
        stroke: 0,
        dim: 0,
        reason,
    }
}

/// Points with their weights (`None`: all one) and the total weight.
struct Weighted<'a> {
    points: &'a [[f64; 2]],
    weights: Option<&'a [f64]>,
    total: f64,
}

impl Weighted<'_> {
    /// The number of points the data stand for (the total weight, rounded), for the
    /// curvature test's BIC.
    fn point_count(&self) -> usize {
        self.total.round() as usize
    }
}

/// `regularization · mean of the per-coordinate variances` (acag-spec §7).
pub fn variance_floor(points: &[[f64; 2]], regularization: f64) -> f64 {
    variance_floor_weighted(points, None, regularization)
}

/// [`variance_floor`] of weighted points.
fn variance_floor_weighted(
    points: &[[f64; 2]],
    weights: Option<&[f64]>,
    regularization: f64,
) -> f64 {
    let ones;
    let weights = match weights {
        Some(w) => w,
        None => {
            ones = vec![1.0; points.len()];
            &ones
        }
    };
    weighted_moments(points, weights)
        .map_or(regularization, |(_, _, s)| {
            regularization * 0.5 * (s.tt + s.xx)
        })
        .max(f64::MIN_POSITIVE)
}

/// The time piece of every point: piece `j` holds the points with
/// `breaks[j - 1] <= t < breaks[j]`.
fn time_piece_labels(points: &[[f64; 2]], breaks: &[f64]) -> Vec<usize> {
    points
        .iter()
        .map(|p| breaks.partition_point(|&b| b <= p[0]))
        .collect()
}

/// Clusters (k-means++ labels, or time pieces) to initial components (acag-spec §7): one
/// component fitted to each label's points; clusters with fewer than 3 points are dropped
/// and counted; with the generalized model each cluster becomes an AcaG when its PCA frame
/// and parabola pass the curvature test (eqs. 13–14 for the variances).
fn initialise(
    data: &Weighted<'_>,
    labels: &[usize],
    settings: &EmSettings,
    floor: f64,
) -> Option<(Mixture, usize, Vec<TubeCache>)> {
    let points = data.points;
    let clusters = labels.iter().max().map_or(0, |&l| l + 1);
    let n = data.total;
    let mut weights = Vec::new();
    let mut components = Vec::new();
    let mut tubes = Vec::new();
    let mut removed = 0;
    // Each cluster's points, in increasing order: one pass over the labels, and each fit
    // visits its own points only (the fits take the others at weight zero, which adds
    // nothing to their sums).
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); clusters];
    for (i, &l) in labels.iter().enumerate() {
        if let Some(m) = members.get_mut(l) {
            m.push(i);
        }
    }
    let mut member_points = Vec::new();
    let mut member_weights = Vec::new();
    for cluster in &members {
        member_points.clear();
        member_points.extend(cluster.iter().map(|&i| points[i]));
        member_weights.clear();
        member_weights.extend(cluster.iter().map(|&i| data.weights.map_or(1.0, |w| w[i])));
        // The cluster's weight (its point count when every weight is one).
        let count = member_weights.iter().fold(0.0, |sum, w| sum + w);
        let component = if count >= 3.0 {
            fit_cluster(
                data,
                cluster,
                &member_points,
                &member_weights,
                floor,
                settings,
            )
        } else {
            None
        };
        match component {
            Some((c, tube)) => {
                weights.push(count / n);
                components.push(c);
                tubes.push(tube);
            }
            None => removed += 1,
        }
    }
    if components.is_empty() {
        return None;
    }
    let total: f64 = weights.iter().sum();
    weights.iter_mut().for_each(|w| *w /= total);
    Some((
        Mixture {
            weights,
            components,
            density: settings.acag.density,
        },
        removed,
        tubes,
    ))
}

/// A fresh component fitted to a cluster: a Gaussian for `Gmm`; for `Ggmm` an AcaG when the
/// curvature test says so (acag-spec §3.3, §8.3), else a Gaussian. An AcaG comes with the
/// tube coordinates of its axis for the first E-step (`NaN` off the cluster). The fit is
/// the one under weights that are the data's on the cluster's `members` and zero
/// elsewhere, to the bit, from the members' points and weights alone.
fn fit_cluster(
    data: &Weighted<'_>,
    members: &[usize],
    member_points: &[[f64; 2]],
    member_weights: &[f64],
    floor: f64,
    settings: &EmSettings,
) -> Option<(Component, TubeCache)> {
    let moments = weighted_moments_of(data.points, members, member_weights)?;
    if settings.model == ModelKind::Ggmm {
        let mut member_tube = Vec::new();
        let test = (settings.acag.curvature_test, data.point_count());
        if let Some((acag, _, _)) = AcaG::fit_passing(
            member_points,
            member_weights,
            &moments,
            floor,
            &mut member_tube,
            test,
        ) {
            let mut tube = vec![(f64::NAN, f64::NAN); data.points.len()];
            for (&i, &c) in members.iter().zip(&member_tube) {
                tube[i] = c;
            }
            return Some((Component::AcaG(acag), TubeCache::new(&acag, tube)));
        }
    }
    Gaussian::from_moments(&moments, floor).map(|g| (Component::Gaussian(g), TubeCache::default()))
}

/// The new parameters of one component (acag-spec §8.3–8.4). With the safeguard, the fresh
/// fit competes with the old geometry under re-estimated variances and with the unchanged
/// old parameters; the one with the largest weighted log-likelihood wins, so no component's
/// term of the EM lower bound decreases. Returns the winner and, for an AcaG, the tube
/// coordinates of its axis, for the next E-step.
fn update_component(
    data: &Weighted<'_>,
    weights: &[f64],
    current: &Component,
    mut current_tube: TubeCache,
    floor: f64,
    settings: &EmSettings,
) -> Option<(Component, TubeCache)> {
    let points = data.points;
    if settings.model == ModelKind::Gmm {
        return Gaussian::fit_weighted(points, weights, floor)
            .map(|g| (Component::Gaussian(g), TubeCache::default()));
    }
    let density = settings.acag.density;
    let test = settings.acag.curvature_test;
    let nearest = density == DensityMode::Nearest;
    let mut fresh_tube = Vec::new();
    // One pass for the weighted moments, which the fresh AcaG's frame and every Gaussian
    // fitted below share.
    let moments = weighted_moments(points, weights);
    let gaussian = || moments.and_then(|m| Gaussian::from_moments(&m, floor));
    // The fresh fit: an AcaG if the curvature test passes, else a Gaussian.
    let judged = (test, data.point_count());
    let fitted = moments
        .and_then(|m| AcaG::fit_passing(points, weights, &m, floor, &mut fresh_tube, judged));
    let mut current_ll = None;
    let fresh = match fitted {
        Some((acag, _, moments)) => {
            let ll = if nearest {
                acag.weighted_log_likelihood_of(&moments)
            } else {
                Component::AcaG(acag).weighted_log_likelihood(points, weights, density)
            };
            let tube = TubeCache::new(&acag, fresh_tube);
            Some((ll, Component::AcaG(acag), tube))
        }
        _ => gaussian().map(|g| {
            // A Gaussian that stays one is scored with its old parameters in the same pass.
            let ll = match current {
                Component::Gaussian(old) if settings.acag.safeguard => {
                    let (fresh_ll, old_ll) = g.weighted_log_likelihood_beside(old, points, weights);
                    current_ll = Some(old_ll);
                    fresh_ll
                }
                _ => Component::Gaussian(g).weighted_log_likelihood(points, weights, density),
            };
            (ll, Component::Gaussian(g), TubeCache::default())
        }),
    };
    if !settings.acag.safeguard {
        return fresh.map(|(_, c, tube)| (c, tube));
    }
    // The old geometry with re-estimated variances, and the unchanged old parameters; for
    // an AcaG both are scored from the moments of its tube coordinates (those of the
    // E-step, completed where it left points out).
    let old_moments = match current {
        Component::AcaG(g) if nearest => {
            if !current_tube.holds(g, points.len()) {
                current_tube.reset(g, points.len());
            }
            Some(g.tube_moments(points, &mut current_tube.coords, weights))
        }
        _ => None,
    };
    let score = |c: Component| -> (f64, Component) {
        let ll = match (&c, &old_moments) {
            (Component::AcaG(g), Some(m)) => g.weighted_log_likelihood_of(m),
            _ => c.weighted_log_likelihood(points, weights, density),
        };
        (ll, c)
    };
    let kept = match current {
        Component::Gaussian(_) => fresh
            .as_ref()
            .filter(|(_, c, _)| matches!(c, Component::Gaussian(_)))
            .map(|(ll, c, _)| (*ll, c.clone()))
            .or_else(|| gaussian().map(|g| score(Component::Gaussian(g)))),
        Component::AcaG(g) => match &old_moments {
            Some(m) => g.with_moments(m, floor),
            None => g.with_variances(points, weights, floor),
        }
        .map(|g| score(Component::AcaG(g))),
    };
    let unchanged = match current_ll {
        Some(ll) => (ll, current.clone()),
        None => score(current.clone()),
    };
    let old = [kept, Some(unchanged)]
        .into_iter()
        .flatten()
        .filter(|(ll, _)| !ll.is_nan())
        .max_by(|a, b| a.0.total_cmp(&b.0));
    match (fresh.filter(|f| !f.0.is_nan()), old) {
        // Ties go to the old parameters (as `max_by` over fresh, kept, current did).
        (Some((fresh_ll, c, tube)), Some((old_ll, _))) if fresh_ll > old_ll => Some((c, tube)),
        (Some((_, c, tube)), None) => Some((c, tube)),
        (_, Some((_, c))) => Some((c, current_tube)),
        (None, None) => None,
    }
}

/// EM iterations every restart runs before the best one is chosen to run to convergence
/// (0: restarts are compared by the log-likelihood of their initial mixture, one E-step).
/// A deviation from acag-spec §7 (every restart to convergence), for speed: on the six
/// shipped demonstration sets, screening by 0, 1, 2, 3 or 5 iterations keeps skills whose
/// score.py ratios differ by at most 0.003, while each screening iteration of a discarded
/// restart costs as much as one of the kept run (at 5, screening was 30 % of `learn`).
pub const SCREENING_ITERATIONS: usize = 0;

/// One EM run in progress (one restart).
struct EmRun {
    mixture: Mixture,
    removed: usize,
    responsibilities: Vec<f64>,
    /// Tube coordinates of every point for each AcaG, from the last E-step (or, before
    /// it, from the M-step that chose the axis).
    tubes: Vec<TubeCache>,
    history: Vec<f64>,
    previous: Option<(Mixture, f64)>,
    iterations: usize,
    finished: bool,
    converged: bool,
    restart: usize,
    /// Log-likelihood of the current parameters when a run was paused after its E-step
    /// (the responsibilities are still those of that E-step).
    pending: Option<f64>,
    /// Length of the next over-relaxed step, in multiples of the EM update (1: plain EM).
    step: f64,
    /// The plain EM update and its tube coordinates, while `mixture` is an over-relaxed
    /// step past it that its E-step has yet to accept.
    plain: Option<(Mixture, Vec<TubeCache>)>,
}

impl EmRun {
    fn new((mixture, removed, tubes): (Mixture, usize, Vec<TubeCache>), restart: usize) -> Self {
        EmRun {
            mixture,
            removed,
            responsibilities: Vec::new(),
            tubes,
            history: Vec::new(),
            previous: None,
            iterations: 0,
            finished: false,
            converged: false,
            restart,
            pending: None,
            step: 1.0,
            plain: None,
        }
    }

    /// The log-likelihood of the current parameters, once evaluated.
    fn log_likelihood(&self) -> f64 {
        self.pending
            .or_else(|| self.history.last().copied())
            .unwrap_or(f64::NEG_INFINITY)
    }

    /// Runs E- and M-steps until convergence, the iteration cap, or `until` iterations.
    fn advance(
        &mut self,
        data: &Weighted<'_>,
        settings: &EmSettings,
        floor: f64,
        until: usize,
        hook: IterationHook<'_>,
    ) -> Result<(), LearnError> {
        let n = data.total;
        let dead_mass = 3f64.max(1e-4 * n);
        while !self.finished {
            let ll = match self.pending.take() {
                Some(ll) => ll,
                None => self.mixture.weighted_e_step_with_tubes(
                    data.points,
                    data.weights,
                    &mut self.responsibilities,
                    &mut self.tubes,
                ),
            };
            if let Some((_, old_ll)) = &self.previous {
                let old_ll = *old_ll;
                let gain = ll - old_ll;
                let tolerance =
                    (settings.tolerance_abs * n).max(settings.tolerance_rel * old_ll.abs());
                if gain <= tolerance
                    && let Some((plain, tubes)) = self.plain.take()
                {
                    // The over-relaxed step gained no more than the tolerance: take the
                    // plain update instead, whose E-step decides as without acceleration.
                    self.mixture = plain;
                    self.tubes = tubes;
                    self.step = 1.0;
                    continue;
                }
                if gain < -1e-9 * old_ll.abs() {
                    // Rounding made the likelihood fall: keep the better parameters
                    // (acag-spec §8.5).
                    if let Some((old, _)) = self.previous.take() {
                        self.mixture = old;
                    }
                    self.history.push(old_ll);
                    self.finished = true;
                    self.converged = true;
                    break;
                }
                if gain <= tolerance {
                    self.history.push(ll);
                    self.finished = true;
                    self.converged = true;
                    break;
                }
                self.plain = None;
                if settings.overrelax {
                    self.step = (self.step * overrelax::GROWTH).min(overrelax::MAX_STEP);
                }
            }
            if self.iterations >= until && self.iterations < settings.max_iterations {
                self.pending = Some(ll);
                break;
            }
            self.history.push(ll);
            if self.iterations >= settings.max_iterations {
                self.finished = true;
                break;
            }
            self.iterations += 1;
            if !hook(self.restart, self.iterations, ll) {
                return Err(LearnError::Cancelled);
            }
            let (next, dropped) = m_step(
                data,
                &self.responsibilities,
                &mut self.tubes,
                &self.mixture,
                floor,
                dead_mass,
                settings,
            );
            self.removed += dropped;
            // A removed component invalidates the monotonicity baseline for one iteration.
            let old = std::mem::replace(&mut self.mixture, next);
            if dropped != 0 {
                self.step = 1.0;
            } else if self.step > 1.0
                && let Some(further) = overrelax::extrapolate(&old, &self.mixture, self.step)
            {
                let plain = std::mem::replace(&mut self.mixture, further);
                self.plain = Some((plain, self.tubes.clone()));
            }
            self.previous = (dropped == 0).then_some((old, ll));
        }
        Ok(())
    }

    fn into_fit(self) -> MixtureFit {
        MixtureFit {
            log_likelihood: self.log_likelihood(),
            mixture: self.mixture,
            iterations: self.iterations,
            converged: self.converged,
            removed_components: self.removed,
            history: self.history,
            restart: self.restart,
        }
    }
}

/// M-step (acag-spec §8.2–8.5): new weights and components; components whose
/// responsibility mass falls below `dead_mass` (or that turn degenerate) are removed, and an
/// AcaG with less than 5 points of mass becomes a Gaussian.
fn m_step(
    data: &Weighted<'_>,
    responsibilities: &[f64],
    tubes: &mut Vec<TubeCache>,
    current: &Mixture,
    floor: f64,
    dead_mass: f64,
    settings: &EmSettings,
) -> (Mixture, usize) {
    let points = data.points;
    let n = points.len();
    let mut weights = Vec::with_capacity(current.len());
    let mut components = Vec::with_capacity(current.len());
    let mut dropped = 0;
    let mut old_tubes = std::mem::take(tubes);
    old_tubes.resize_with(current.len(), TubeCache::default);
    let masses = ordered_row_sums(&responsibilities[..current.len() * n], n);
    for (j, (component, tube)) in current.components.iter().zip(old_tubes).enumerate() {
        let r = &responsibilities[j * n..(j + 1) * n];
        let mass = masses[j];
        let fitted = if mass < dead_mass {
            None
        } else if mass < 5.0 && matches!(component, Component::AcaG(_)) {
            Gaussian::fit_weighted(points, r, floor)
                .map(|g| (Component::Gaussian(g), TubeCache::default()))
        } else {
            update_component(data, r, component, tube, floor, settings)
        };
        match fitted {
            Some((c, tube)) => {
                weights.push(mass / data.total);
                components.push(c);
                tubes.push(tube);
            }
            None => dropped += 1,
        }
    }
    if components.is_empty() {
        return (current.clone(), 0);
    }
    let total: f64 = weights.iter().sum();
    weights.iter_mut().for_each(|w| *w /= total);
    (
        Mixture {
            weights,
            components,
            density: current.density,
        },
        dropped,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mixture::gaussian::Covariance2;
    use crate::random::Rng;

    fn sample(g: &Gaussian, rng: &mut Rng) -> [f64; 2] {
        let c = g.covariance();
        let l00 = c.tt.sqrt();
        let l10 = c.tx / l00;
        let l11 = (c.xx - l10 * l10).sqrt();
        let (a, b) = (rng.normal(), rng.normal());
        let m = g.mean();
        [m[0] + l00 * a, m[1] + l10 * a + l11 * b]
    }

    #[test]
    fn recovers_a_sampled_known_mixture() {
        let truth = [
            (
                0.3,
                Gaussian::new(
                    [0.0, 0.0],
                    Covariance2 {
                        tt: 1.0,
                        tx: 0.5,
                        xx: 0.8,
                    },
                ),
            ),
            (
                0.5,
                Gaussian::new(
                    [6.0, 3.0],
                    Covariance2 {
                        tt: 0.6,
                        tx: -0.2,
                        xx: 0.4,
                    },
                ),
            ),
            (
                0.2,
                Gaussian::new(
                    [2.0, 7.0],
                    Covariance2 {
                        tt: 0.3,
                        tx: 0.0,
                        xx: 1.2,
                    },
                ),
            ),
        ];
        let mut rng = Rng::new(42);
        let n = 9000;
        let mut points = Vec::with_capacity(n);
        for _ in 0..n {
            let u = rng.uniform();
            let g = if u < 0.3 {
                &truth[0].1
            } else if u < 0.8 {
                &truth[1].1
            } else {
                &truth[2].1
            };
            points.push(sample(g.as_ref().expect("valid"), &mut rng));
        }
        let settings = EmSettings {
            components: 3,
            ..EmSettings::default()
        };
        let fit = fit(&points, &settings, &mut |_, _, _| true).expect("fits");
        assert_eq!(fit.mixture.len(), 3);
        assert!(fit.converged);
        for (w, g) in &truth {
            let g = g.as_ref().expect("valid");
            let (j, found) = fit
                .mixture
                .components
                .iter()
                .enumerate()
                .filter_map(|(j, c)| match c {
                    Component::Gaussian(f) => Some((j, *f)),
                    Component::AcaG(_) => None,
                })
                .min_by(|a, b| {
                    let d =
                        |f: &Gaussian| (f.mean()[0] - g.mean()[0]).hypot(f.mean()[1] - g.mean()[1]);
                    d(&a.1).total_cmp(&d(&b.1))
                })
                .expect("components");
            assert!(
                (fit.mixture.weights[j] - w).abs() < 0.02,
                "weight {}",
                fit.mixture.weights[j]
            );
            assert!((found.mean()[0] - g.mean()[0]).abs() < 0.06);
            assert!((found.mean()[1] - g.mean()[1]).abs() < 0.06);
            let (a, b) = (found.covariance(), g.covariance());
            for (x, y) in [(a.tt, b.tt), (a.tx, b.tx), (a.xx, b.xx)] {
                assert!((x - y).abs() < 0.08, "covariance {x} vs {y}");
            }
        }
        // EM never lowers the likelihood.
        for w in fit.history.windows(2) {
            assert!(w[1] >= w[0] - 1e-9 * w[0].abs(), "{w:?}");
        }
    }

    #[test]
    fn empty_components_are_removed_and_reported() {
        // Two tight blobs, asked for 6 components of which most get starved.
        let mut rng = Rng::new(1);
        let mut points: Vec<[f64; 2]> = (0..40)
            .map(|_| [rng.normal() * 0.01, rng.normal() * 0.01])
            .collect();
        points.extend((0..40).map(|_| [10.0 + rng.normal() * 0.01, rng.normal() * 0.01]));
        points.push([5.0, 100.0]);
        let settings = EmSettings {
            components: 6,
            restarts: 1,
            ..EmSettings::default()
        };
        let fit = fit(&points, &settings, &mut |_, _, _| true).expect("fits");
        assert!(fit.mixture.len() < 6);
        assert_eq!(fit.mixture.len() + fit.removed_components, 6);
        assert!(fit.log_likelihood.is_finite());
    }

    #[test]
    fn a_cluster_fits_as_under_a_zero_one_mask_of_every_point() {
        // Interleaved clusters (k-means labels need not be runs), bent and straight.
        let points: Vec<[f64; 2]> = (0..241)
            .map(|i| {
                let t = i as f64 / 60.0 - 2.0;
                [
                    t,
                    if i % 3 == 0 {
                        0.3 * t * t
                    } else {
                        0.5 * t + 0.01 * (i as f64).sin()
                    },
                ]
            })
            .collect();
        let data = Weighted {
            points: &points,
            weights: None,
            total: points.len() as f64,
        };
        let settings = EmSettings {
            model: ModelKind::Ggmm,
            ..EmSettings::default()
        };
        let floor = variance_floor(&points, settings.regularization);
        let mut acags = 0;
        for cluster in 0..3 {
            let members: Vec<usize> = (0..points.len()).filter(|i| i % 3 == cluster).collect();
            let member_points: Vec<[f64; 2]> = members.iter().map(|&i| points[i]).collect();
            let member_weights = vec![1.0; members.len()];
            let mask: Vec<f64> = (0..points.len())
                .map(|i| if i % 3 == cluster { 1.0 } else { 0.0 })
                .collect();
            let (component, tube) = fit_cluster(
                &data,
                &members,
                &member_points,
                &member_weights,
                floor,
                &settings,
            )
            .expect("fits");
            let moments = weighted_moments(&points, &mask).expect("weights");
            let test = (settings.acag.curvature_test, data.point_count());
            let mut masked_tube = Vec::new();
            match AcaG::fit_passing(&points, &mask, &moments, floor, &mut masked_tube, test) {
                Some((acag, _, _)) => {
                    acags += 1;
                    assert_eq!(component, Component::AcaG(acag));
                    let bits = |c: &[(f64, f64)]| -> Vec<(u64, u64)> {
                        c.iter().map(|(s, d)| (s.to_bits(), d.to_bits())).collect()
                    };
                    assert_eq!(bits(&tube.coords), bits(&masked_tube));
                }
                None => {
                    let g = Gaussian::from_moments(&moments, floor).expect("fits");
                    assert_eq!(component, Component::Gaussian(g));
                }
            }
        }
        assert!(acags >= 1, "the bent cluster fits an AcaG");
    }

    #[test]
    fn pieces_of_time_start_one_component_each() {
        let points: Vec<[f64; 2]> = (0..90)
            .map(|i| {
                let t = i as f64 / 30.0 - 1.5;
                [
                    t,
                    if t < -0.5 {
                        t
                    } else if t < 0.5 {
                        -t
                    } else {
                        t - 1.0
                    },
                ]
            })
            .collect();
        let breaks = [-0.5, 0.5];
        let labels = time_piece_labels(&points, &breaks);
        assert_eq!(labels[0], 0);
        assert_eq!(labels[45], 1);
        assert_eq!(labels[89], 2);
        assert_eq!(labels.iter().filter(|&&l| l == 1).count(), 30);
        let settings = EmSettings {
            components: 3,
            restarts: 1,
            time_breaks: breaks.to_vec(),
            ..EmSettings::default()
        };
        let fit = fit(&points, &settings, &mut |_, _, _| true).expect("fits");
        assert_eq!(fit.mixture.len(), 3);
    }

    #[test]
    fn too_few_points_is_an_error() {
        let err = fit(&[[0.0, 0.0]], &EmSettings::default(), &mut |_, _, _| true);
        assert!(matches!(err, Err(LearnError::Mixture { .. })));
    }

    #[test]
    fn the_hook_cancels() {
        let points: Vec<[f64; 2]> = (0..50).map(|i| [i as f64, (i as f64).sin()]).collect();
        let err = fit(&points, &EmSettings::default(), &mut |_, _, _| false);
        assert_eq!(err, Err(LearnError::Cancelled));
    }
}
