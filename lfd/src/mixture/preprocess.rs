//! Preprocessing of (t, x) data before mixture fitting (acag-spec §2): z-score both
//! coordinates, then stretch time by γ. Results are mapped back to data units.

use serde::{Deserialize, Serialize};

/// The affine map between data units (s, m) and the preprocessed space ("z-space").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Scaling {
    /// Mean of time (s).
    pub t_mean: f64,
    /// Standard deviation of time (s).
    pub t_std: f64,
    /// Mean of the position coordinate (m).
    pub x_mean: f64,
    /// Standard deviation of the position coordinate (m).
    pub x_std: f64,
    /// Time stretch γ (acag-spec §2, default 3).
    pub time_stretch: f64,
}

impl Scaling {
    /// The z-score statistics of `points` with time stretch `time_stretch`. A coordinate
    /// with no spread gets unit scale so that nothing divides by zero.
    pub fn fit(points: &[[f64; 2]], time_stretch: f64) -> Self {
        let n = points.len().max(1) as f64;
        let mut mean = [0.0; 2];
        for p in points {
            mean[0] += p[0];
            mean[1] += p[1];
        }
        mean[0] /= n;
        mean[1] /= n;
        let mut var = [0.0; 2];
        for p in points {
            var[0] += (p[0] - mean[0]).powi(2);
            var[1] += (p[1] - mean[1]).powi(2);
        }
        let std = |v: f64, m: f64| {
            let s = (v / n).sqrt();
            if s > 1e-12 * m.abs().max(1e-9) {
                s
            } else {
                1.0
            }
        };
        Scaling {
            t_mean: mean[0],
            t_std: std(var[0], mean[0]),
            x_mean: mean[1],
            x_std: std(var[1], mean[1]),
            time_stretch,
        }
    }

    /// Time in z-space.
    pub fn time_to_z(&self, t: f64) -> f64 {
        self.time_stretch * (t - self.t_mean) / self.t_std
    }

    /// A data point in z-space.
    pub fn to_z(&self, p: [f64; 2]) -> [f64; 2] {
        [self.time_to_z(p[0]), (p[1] - self.x_mean) / self.x_std]
    }

    /// A z-space point in data units.
    pub fn from_z(&self, z: [f64; 2]) -> [f64; 2] {
        [
            self.t_mean + z[0] * self.t_std / self.time_stretch,
            self.x_mean + z[1] * self.x_std,
        ]
    }

    /// Scale factors from z-space to data units, per coordinate.
    pub fn scale(&self) -> [f64; 2] {
        [self.t_std / self.time_stretch, self.x_std]
    }
}
