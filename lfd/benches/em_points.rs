//! The 7,000 (t, x) points of the EM benchmark, built without a random number generator so
//! that `benches/sklearn_em.py` can build the very same set: 7 demonstrations of a curve,
//! 1,000 samples each, with per-demo offsets and deterministic pseudo-noise, z-scored.

/// EM iterations of the timed fit (tolerance 0, so exactly this many run).
pub const ITERATIONS: usize = 100;

/// The benchmark points with time stretched by γ = 3, as the pipeline fits them
/// (acag-spec §2).
pub fn stretched() -> Vec<[f64; 2]> {
    points().into_iter().map(|p| [3.0 * p[0], p[1]]).collect()
}

/// The benchmark points in z-space.
pub fn points() -> Vec<[f64; 2]> {
    let mut raw = Vec::with_capacity(7000);
    for demo in 0..7 {
        for j in 0..1000 {
            let t = j as f64 / 999.0;
            let noise = ((demo * 1000 + j) as f64 * 12.9898).sin() * 43758.5453;
            let noise = noise - noise.floor() - 0.5;
            let x = (std::f64::consts::TAU * t).sin()
                + 0.3 * (3.0 * std::f64::consts::TAU * t).sin()
                + 0.05 * (demo as f64 - 3.0)
                + 0.06 * noise;
            raw.push([t, x]);
        }
    }
    let n = raw.len() as f64;
    let mean = |c: usize| raw.iter().map(|p| p[c]).sum::<f64>() / n;
    let (mt, mx) = (mean(0), mean(1));
    let std = |c: usize, m: f64| (raw.iter().map(|p| (p[c] - m).powi(2)).sum::<f64>() / n).sqrt();
    let (st, sx) = (std(0, mt), std(1, mx));
    raw.iter()
        .map(|p| [(p[0] - mt) / st, (p[1] - mx) / sx])
        .collect()
}
