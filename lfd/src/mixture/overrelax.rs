//! Over-relaxed EM steps: a mixture moved past the EM update, `θ + η (M(θ) − θ)` with
//! `η > 1` (adaptive over-relaxation, Salakhutdinov & Roweis 2003). A deviation from
//! acag-spec §7, for speed: where EM crawls (a component sliding slowly into place, the
//! long tails of the shipped strokes' histories) each iteration repeats nearly the same
//! step, and a longer one along it reaches the same place in fewer E-steps. The EM loop
//! keeps such a step only when it raises the likelihood by more than the convergence
//! tolerance; otherwise it falls back to the plain update, so monotonicity, the stopping
//! rule and the rounding rule of §8.5 are judged on plain EM steps as before.

use crate::mixture::acag::{AcaG, Frame};
use crate::mixture::gaussian::{Covariance2, Gaussian};
use crate::mixture::model::{Component, Mixture};

/// How much longer each accepted step makes the next one.
pub const GROWTH: f64 = 1.5;

/// The longest step, in multiples of the EM update.
pub const MAX_STEP: f64 = 8.0;

/// `old + step · (new − old)` component by component, or `None` when nothing can be moved
/// (another component count). Weights move in log space and are renormalised; variances
/// move in log space, so they stay positive; an AcaG's frame turns by its angle. A
/// component whose kind changed, or whose moved parameters are not valid, keeps `new`.
pub fn extrapolate(old: &Mixture, new: &Mixture, step: f64) -> Option<Mixture> {
    if old.len() != new.len() || old.is_empty() {
        return None;
    }
    let log_weights: Vec<f64> = old
        .weights
        .iter()
        .zip(&new.weights)
        .map(|(o, n)| n.ln() + (step - 1.0) * (n.ln() - o.ln()))
        .collect();
    let top = log_weights
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let raw: Vec<f64> = log_weights.iter().map(|l| (l - top).exp()).collect();
    let total: f64 = raw.iter().sum();
    if !(total.is_finite() && total > 0.0) {
        return None;
    }
    let weights = raw.iter().map(|w| w / total).collect();
    let components = old
        .components
        .iter()
        .zip(&new.components)
        .map(|(o, n)| moved(o, n, step).unwrap_or_else(|| n.clone()))
        .collect();
    Some(Mixture {
        weights,
        components,
        density: new.density,
    })
}

/// Linear extrapolation of one value.
fn line(old: f64, new: f64, step: f64) -> f64 {
    old + step * (new - old)
}

/// Extrapolation of a positive value in log space.
fn ratio(old: f64, new: f64, step: f64) -> f64 {
    new * (new / old).powf(step - 1.0)
}

fn moved(old: &Component, new: &Component, step: f64) -> Option<Component> {
    match (old, new) {
        (Component::Gaussian(o), Component::Gaussian(n)) => {
            let (om, nm) = (o.mean(), n.mean());
            let (oc, nc) = (o.covariance(), n.covariance());
            let covariance = Covariance2 {
                tt: ratio(oc.tt, nc.tt, step),
                tx: line(oc.tx, nc.tx, step),
                xx: ratio(oc.xx, nc.xx, step),
            };
            let mean = [line(om[0], nm[0], step), line(om[1], nm[1], step)];
            Gaussian::new(mean, covariance).map(Component::Gaussian)
        }
        (Component::AcaG(o), Component::AcaG(n)) => moved_acag(o, n, step).map(Component::AcaG),
        _ => None,
    }
}

fn moved_acag(old: &AcaG, new: &AcaG, step: f64) -> Option<AcaG> {
    let angle = |g: &AcaG| g.axes[0][1].atan2(g.axes[0][0]);
    let (from, to) = (angle(old), angle(new));
    let theta = line(from, to, step);
    // The frame's convention (e1 forward in time, `e1[0] ≥ 0`) holds for |θ| ≤ π/2 only.
    if !(theta.abs() <= std::f64::consts::FRAC_PI_2 && (to - from).abs() < 0.5) {
        return None;
    }
    let (sin, cos) = theta.sin_cos();
    let frame = Frame {
        origin: [
            line(old.origin[0], new.origin[0], step),
            line(old.origin[1], new.origin[1], step),
        ],
        axes: [[cos, sin], [-sin, cos]],
        lambda: new.lambda,
        weight: 1.0,
        det: new.lambda[0] * new.lambda[1],
    };
    AcaG::new(
        &frame,
        line(old.a, new.a, step),
        line(old.b, new.b, step),
        ratio(old.var_arc, new.var_arc, step),
        ratio(old.var_normal, new.var_normal, step),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mixture::acag::DensityMode;

    fn gaussian(mean: [f64; 2], tt: f64) -> Component {
        Component::Gaussian(
            Gaussian::new(
                mean,
                Covariance2 {
                    tt,
                    tx: 0.0,
                    xx: 1.0,
                },
            )
            .expect("a valid covariance"),
        )
    }

    fn mixture(weights: Vec<f64>, components: Vec<Component>) -> Mixture {
        Mixture {
            weights,
            components,
            density: DensityMode::Nearest,
        }
    }

    #[test]
    fn a_unit_step_is_the_new_mixture_and_a_longer_one_goes_further() {
        let old = mixture(
            vec![0.5, 0.5],
            vec![gaussian([0.0, 0.0], 1.0), gaussian([1.0, 0.0], 1.0)],
        );
        let new = mixture(
            vec![0.6, 0.4],
            vec![gaussian([0.1, 0.0], 2.0), gaussian([1.0, 0.2], 1.0)],
        );
        let same = extrapolate(&old, &new, 1.0).expect("moved");
        for (a, b) in same.weights.iter().zip(&new.weights) {
            assert!((a - b).abs() < 1e-12);
        }
        let far = extrapolate(&old, &new, 2.0).expect("moved");
        let Component::Gaussian(g) = &far.components[0] else {
            panic!("kind kept")
        };
        assert!((g.mean()[0] - 0.2).abs() < 1e-12);
        assert!(
            (g.covariance().tt - 4.0).abs() < 1e-12,
            "variances move in log space"
        );
        assert!(far.weights[0] > 0.6 && (far.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_changed_kind_or_count_is_not_moved() {
        let old = mixture(vec![1.0], vec![gaussian([0.0, 0.0], 1.0)]);
        let two = mixture(
            vec![0.5, 0.5],
            vec![gaussian([0.0, 0.0], 1.0), gaussian([1.0, 0.0], 1.0)],
        );
        assert!(extrapolate(&old, &two, 2.0).is_none());
    }
}
