//! Benchmarks of the learning core: EM, GMR, DMP and the whole `learn` (issue targets are in
//! the README). `benches/em_points.rs` is shared with the scikit-learn comparison script.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use lfd::mixture::Mixture;
use lfd::mixture::em::{self, EmSettings};
use lfd::regression::gmr::{VarianceMode, regress};
use lfd::{DemoSet, Dmp, DmpSettings, LearnConfig, ModelKind};

#[path = "em_points.rs"]
mod em_points;

fn em_k5_7000(c: &mut Criterion) {
    let points = em_points::points();
    let settings = EmSettings {
        components: 5,
        max_iterations: em_points::ITERATIONS,
        tolerance_abs: 0.0,
        tolerance_rel: 0.0,
        restarts: 1,
        ..EmSettings::default()
    };
    c.bench_function("em/gmm_k5_7000_points_100_iterations", |b| {
        b.iter(|| em::fit(black_box(&points), &settings, &mut |_, _, _| true))
    });
}

fn ggmm_k4_7000(c: &mut Criterion) {
    let points = em_points::stretched();
    let mut group = c.benchmark_group("em");
    group.sample_size(10);
    for (name, iterations, tolerance) in [("10_iterations", 10, 0.0), ("converged", 200, 1e-4)] {
        let settings = EmSettings {
            components: 4,
            model: ModelKind::Ggmm,
            max_iterations: iterations,
            tolerance_abs: tolerance,
            tolerance_rel: 0.0,
            restarts: 1,
            ..EmSettings::default()
        };
        group.bench_function(format!("ggmm_k4_7000_points_{name}"), |b| {
            b.iter(|| em::fit(black_box(&points), &settings, &mut |_, _, _| true))
        });
    }
    group.finish();
}

/// The generalized K = 4 mixture of the stretched benchmark points, fitted with defaults.
fn ggmm_k4_fit(points: &[[f64; 2]]) -> lfd::mixture::em::MixtureFit {
    let settings = EmSettings {
        components: 4,
        model: ModelKind::Ggmm,
        ..EmSettings::default()
    };
    em::fit(points, &settings, &mut |_, _, _| true).unwrap_or_else(|e| panic!("{e}"))
}

/// GMR at 1000 times evenly spread over `span`.
fn bench_1000_queries(c: &mut Criterion, name: &str, mixture: &Mixture, span: (f64, f64)) {
    let queries: Vec<f64> = (0..1000)
        .map(|i| span.0 + (span.1 - span.0) * i as f64 / 999.0)
        .collect();
    c.bench_function(name, |b| {
        b.iter(|| {
            queries
                .iter()
                .map(|&t| regress(mixture, t, VarianceMode::Total).mean)
                .sum::<f64>()
        })
    });
}

fn gmr_acag_1000(c: &mut Criterion) {
    let fit = ggmm_k4_fit(&em_points::stretched());
    let acags = fit
        .mixture
        .components
        .iter()
        .filter(|c| matches!(c, lfd::mixture::Component::AcaG(_)))
        .count();
    assert!(acags > 0, "the benchmark mixture should hold AcaGs");
    bench_1000_queries(c, "gmr/ggmm_k4_1000_queries", &fit.mixture, (-5.0, 5.0));
}

fn projection_7000(c: &mut Criterion) {
    let points = em_points::stretched();
    let fit = ggmm_k4_fit(&points);
    let acags: Vec<lfd::mixture::acag::AcaG> = fit
        .mixture
        .components
        .iter()
        .filter_map(|c| match c {
            lfd::mixture::Component::AcaG(g) => Some(*g),
            lfd::mixture::Component::Gaussian(_) => None,
        })
        .collect();
    assert!(!acags.is_empty(), "the benchmark mixture should hold AcaGs");
    let weights = vec![1.0; points.len()];
    let mut tube = Vec::new();
    c.bench_function("acag/tube_coordinates_7000_points", |b| {
        b.iter(|| {
            tube.clear();
            acags[0].tube_moments(black_box(&points), &mut tube, &weights)
        })
    });
}

fn demo_set(name: &str) -> DemoSet {
    let path = format!("{}/../data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    DemoSet::from_json(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn gmr_1000(c: &mut Criterion) {
    let points = em_points::points();
    let fit = em::fit(&points, &EmSettings::default(), &mut |_, _, _| true)
        .unwrap_or_else(|e| panic!("{e}"));
    bench_1000_queries(c, "gmr/gmm_k5_1000_queries", &fit.mixture, (-3.0, 3.0));
}

fn dmp_fit_rollout(c: &mut Criterion) {
    let t: Vec<f64> = (0..=200).map(|i| i as f64 * 0.01).collect();
    let y: Vec<Vec<f64>> = t
        .iter()
        .map(|&s| vec![(3.0 * s).sin() * 0.05, (2.0 * s).cos() * 0.04])
        .collect();
    let settings = DmpSettings::default();
    c.bench_function("dmp/fit_and_1000_step_rollout_2d", |b| {
        b.iter(|| {
            let dmp = Dmp::fit(black_box(&t), &y, &settings).unwrap_or_else(|e| panic!("{e}"));
            dmp.rollout(&dmp.start, &dmp.goal, 2.0, 0.002)
        })
    });
}

fn parse_yong(c: &mut Criterion) {
    let path = format!("{}/../data/u6c38_n3.json", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    c.bench_function("demo/parse_u6c38_n3", |b| {
        b.iter(|| DemoSet::from_json(black_box(&text)).unwrap_or_else(|e| panic!("{e}")))
    });
}

fn learn_yong(c: &mut Criterion) {
    let set = demo_set("u6c38_n3.json");
    let mut group = c.benchmark_group("learn");
    group.sample_size(20);
    let defaults = LearnConfig::default();
    group.bench_function("u6c38_n3_defaults", |b| {
        b.iter(|| lfd::learn(black_box(&set), &defaults))
    });
    let gmm = LearnConfig {
        model: ModelKind::Gmm,
        ..LearnConfig::default()
    };
    group.bench_function("u6c38_n3_gmm_k5", |b| {
        b.iter(|| lfd::learn(black_box(&set), &gmm))
    });
    group.finish();
}

/// 40 characters of 永口人 in four lines of ten: composed into one writing, beside the 40
/// rollouts it is made of (issue 39: composing must cost little beyond them).
fn writing_40(c: &mut Criterion) {
    let defaults = LearnConfig::default();
    let skills: Vec<(char, lfd::Skill)> = [
        ('永', "u6c38_n3.json"),
        ('口', "u53e3_n3.json"),
        ('人', "u4eba_n3.json"),
    ]
    .into_iter()
    .map(|(glyph, file)| {
        let skill = lfd::learn(&demo_set(file), &defaults).unwrap_or_else(|e| panic!("{e}"));
        (glyph, skill)
    })
    .collect();
    let line: String = "永口人".chars().cycle().take(10).collect();
    let text = vec![line; 4].join("\n");
    assert_eq!(text.chars().filter(|c| !c.is_whitespace()).count(), 40);
    let layout = lfd::writing::Layout::default();
    let lookup = |glyph: char| skills.iter().find(|(g, _)| *g == glyph).map(|(_, s)| s);
    let mut group = c.benchmark_group("writing");
    group.sample_size(20);
    group.bench_function("compose_40_characters", |b| {
        b.iter(|| {
            lfd::writing::compose(black_box(&text), &layout, lookup, Default::default())
                .unwrap_or_else(|e| panic!("{e}"))
        })
    });
    let request = lfd::RolloutRequest::default();
    group.bench_function("40_rollouts_alone", |b| {
        b.iter(|| {
            for glyph in text.chars().filter(|c| !c.is_whitespace()) {
                if let Some(skill) = lookup(glyph) {
                    black_box(skill.rollout(&request).unwrap_or_else(|e| panic!("{e}")));
                }
            }
        })
    });
    group.finish();
}

criterion_group!(
    benches,
    writing_40,
    em_k5_7000,
    ggmm_k4_7000,
    gmr_1000,
    gmr_acag_1000,
    projection_7000,
    dmp_fit_rollout,
    parse_yong,
    learn_yong
);
criterion_main!(benches);
