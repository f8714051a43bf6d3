//! The generalized mixture end to end on the spec's synthetic curves (acag-spec §12 items
//! 9–11) and the paper's claim: two AcaG components fit curved multi-demo data better than
//! 3, 5 or 10 Gaussians, and more smoothly than 10.

use lfd::ModelKind;
use lfd::mixture::Component;
use lfd::mixture::acag::GmrMode;
use lfd::mixture::em::{self, EmSettings, MixtureFit};
use lfd::mixture::preprocess::Scaling;
use lfd::random::Rng;
use lfd::regression::gmr::{VarianceMode, regress_with};

/// 3 demos of `periods` sine periods, 120 samples each, noise 0.03, per-demo offset 0.02.
fn sine_demos(periods: f64, seed: u64) -> Vec<[f64; 2]> {
    let mut rng = Rng::new(seed);
    let mut points = Vec::new();
    for _ in 0..3 {
        let offset = 0.02 * rng.normal();
        for i in 0..120 {
            let t = i as f64 / 119.0;
            let x = (std::f64::consts::TAU * periods * t).sin() + 0.03 * rng.normal() + offset;
            points.push([t, x]);
        }
    }
    points
}

fn settings(model: ModelKind, components: usize) -> EmSettings {
    EmSettings {
        components,
        model,
        restarts: 5,
        ..EmSettings::default()
    }
}

fn fit(points: &[[f64; 2]], settings: &EmSettings) -> MixtureFit {
    em::fit(points, settings, &mut |_, _, _| true).expect("fits")
}

/// GMR RMS error against `sin(2π periods t)` over t ∈ [0.01, 0.99] and the mean squared
/// second difference of the GMR mean (a roughness measure).
fn gmr_error(fit: &MixtureFit, scaling: &Scaling, periods: f64) -> (f64, f64) {
    let ts: Vec<f64> = (0..=196).map(|i| 0.01 + 0.98 * i as f64 / 196.0).collect();
    let xs: Vec<f64> = ts
        .iter()
        .map(|&t| {
            let p = regress_with(
                &fit.mixture,
                scaling.time_to_z(t),
                VarianceMode::Total,
                GmrMode::Tangent,
            );
            scaling.x_mean + scaling.x_std * p.mean
        })
        .collect();
    let rms = (ts
        .iter()
        .zip(&xs)
        .map(|(t, x)| (x - (std::f64::consts::TAU * periods * t).sin()).powi(2))
        .sum::<f64>()
        / ts.len() as f64)
        .sqrt();
    let rough = xs
        .windows(3)
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).powi(2))
        .sum::<f64>()
        / xs.len() as f64;
    (rms, rough)
}

fn preprocess(points: &[[f64; 2]]) -> (Scaling, Vec<[f64; 2]>) {
    let scaling = Scaling::fit(points, 3.0);
    let z = points.iter().map(|&p| scaling.to_z(p)).collect();
    (scaling, z)
}

#[test]
fn two_acags_fit_one_sine_period_where_two_gaussians_cannot() {
    // acag-spec §12 item 11.
    let (scaling, z) = preprocess(&sine_demos(1.0, 11));
    let generalized = fit(&z, &settings(ModelKind::Ggmm, 2));
    assert_eq!(generalized.mixture.len(), 2);
    assert!(
        generalized
            .mixture
            .components
            .iter()
            .all(|c| matches!(c, Component::AcaG(_)))
    );
    let (rms, _) = gmr_error(&generalized, &scaling, 1.0);
    assert!(rms < 0.04, "generalized RMS {rms}");
    let conventional = fit(&z, &settings(ModelKind::Gmm, 2));
    let (rms_gmm, _) = gmr_error(&conventional, &scaling, 1.0);
    assert!(rms_gmm > 0.3, "2-Gaussian RMS {rms_gmm}");
}

#[test]
fn four_acags_fit_two_sine_periods() {
    let (scaling, z) = preprocess(&sine_demos(2.0, 12));
    let generalized = fit(&z, &settings(ModelKind::Ggmm, 4));
    let (rms, _) = gmr_error(&generalized, &scaling, 2.0);
    assert!(rms < 0.05, "RMS {rms}");
}

#[test]
fn the_safeguarded_em_never_lowers_the_likelihood() {
    // acag-spec §12 item 10.
    for (periods, k, seed) in [(1.0, 2, 1), (2.0, 4, 2), (1.0, 3, 3)] {
        let (_, z) = preprocess(&sine_demos(periods, seed));
        let fit = fit(&z, &settings(ModelKind::Ggmm, k));
        for w in fit.history.windows(2) {
            assert!(
                w[1] >= w[0] - 1e-9 * w[0].abs(),
                "{periods} periods: LL fell {w:?}"
            );
        }
    }
}

#[test]
fn the_fit_is_invariant_under_rigid_motion() {
    // acag-spec §12 item 9.
    let (_, z) = preprocess(&sine_demos(1.0, 13));
    let (angle, shift) = (1.1f64, [10.0, -3.0]);
    let moved: Vec<[f64; 2]> = z
        .iter()
        .map(|p| {
            [
                angle.cos() * p[0] - angle.sin() * p[1] + shift[0],
                angle.sin() * p[0] + angle.cos() * p[1] + shift[1],
            ]
        })
        .collect();
    let s = settings(ModelKind::Ggmm, 2);
    let (a, b) = (fit(&z, &s), fit(&moved, &s));
    assert!((a.log_likelihood - b.log_likelihood).abs() <= 1e-9 * a.log_likelihood.abs());
    for (x, y) in a.mixture.components.iter().zip(&b.mixture.components) {
        let (Component::AcaG(x), Component::AcaG(y)) = (x, y) else {
            panic!("both fits should be AcaGs");
        };
        assert!((x.a.abs() - y.a.abs()).abs() < 1e-7, "{} vs {}", x.a, y.a);
        let v = x.vertex();
        let mapped = [
            angle.cos() * v[0] - angle.sin() * v[1] + shift[0],
            angle.sin() * v[0] + angle.cos() * v[1] + shift[1],
        ];
        let w = y.vertex();
        assert!(
            (mapped[0] - w[0]).hypot(mapped[1] - w[1]) < 1e-7,
            "{mapped:?} vs {w:?}"
        );
    }
}

/// The paper's claim, as far as it holds here: two AcaGs fit one sine period better than
/// 3 or 5 Gaussians and more smoothly than 10. (Ten Gaussians, with 59 parameters against
/// 13, do track this clean curve more closely; the README reports both numbers.)
#[test]
fn the_papers_claim_two_generalized_components_beat_three_and_five_gaussians() {
    let (scaling, z) = preprocess(&sine_demos(1.0, 21));
    let generalized = fit(&z, &settings(ModelKind::Ggmm, 2));
    let (rms_g, rough_g) = gmr_error(&generalized, &scaling, 1.0);
    for k in [3, 5] {
        let (rms, _) = gmr_error(&fit(&z, &settings(ModelKind::Gmm, k)), &scaling, 1.0);
        assert!(rms_g < rms, "generalized {rms_g} vs {k} Gaussians {rms}");
    }
    let (_, rough) = gmr_error(&fit(&z, &settings(ModelKind::Gmm, 10)), &scaling, 1.0);
    assert!(
        rough_g < 0.5 * rough,
        "roughness: generalized {rough_g} vs 10 Gaussians {rough}"
    );
}
