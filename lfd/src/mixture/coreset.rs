//! A weighted coreset of a mixture's points (an extension of the paper, whose EM visits
//! every sample of every demonstration): beyond a few thousand points, the (t, x) plane is cut
//! into cells small next to what the mixture resolves (a fraction of the demonstrations'
//! spread across, a few time steps along), and each occupied cell becomes one point at its
//! points' mean, weighted by their number. EM on the cells ([`crate::mixture::em::fit_weighted`]) then
//! costs what a handful of demonstrations cost, however many were recorded, while the
//! points' mean and mass per cell, and so the mixture's means, weights and most of its
//! covariances, stay as they were. What a cell loses is its own scatter, at most
//! `cell²/12` per axis: at the default `cell_spread` of 1/2 that is 2 % of the
//! demonstrations' variance across the path.
//!
//! Below `min_points` the points are used as they are: every shipped hanzi set (at most
//! 2,835 points per mixture) learns to the bit as without coresets. Lower, EM on 7 demos of
//! 口 settled elsewhere (score.py ratio 0.218 against 0.207 at `min_points` 1000), while
//! LASA (7,000 points, on coresets by default) scores as without them (mean spread ratio
//! 0.664 either way), and 100 demos of 永 or 10 at 1 kHz score within 0.003 of exact EM.

use serde::{Deserialize, Serialize};

use crate::error::LearnError;

/// When and how finely a mixture's points are reduced to a coreset.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CoresetSettings {
    /// A mixture over more points than this is fitted to their coreset.
    pub min_points: usize,
    /// A cell's width across the path, as a fraction of the demonstrations' RMS spread about
    /// their pointwise mean.
    pub cell_spread: f64,
    /// A cell's length in time, in sample steps of the aligned demonstrations.
    pub cell_steps: f64,
}

impl Default for CoresetSettings {
    fn default() -> Self {
        CoresetSettings {
            min_points: 4096,
            cell_spread: 0.5,
            cell_steps: 4.0,
        }
    }
}

impl CoresetSettings {
    /// Checks ranges, naming the setting at fault.
    pub fn check(&self) -> Result<(), LearnError> {
        use crate::error::bad_setting as bad;
        if !(self.cell_spread > 0.0 && self.cell_spread <= 10.0) {
            return bad("coreset.cell_spread", "must lie in (0, 10]");
        }
        if !(self.cell_steps >= 1.0 && self.cell_steps <= 1000.0) {
            return bad("coreset.cell_steps", "must lie in [1, 1000]");
        }
        Ok(())
    }
}

/// Weighted points standing for a larger set of points.
#[derive(Debug, Clone, PartialEq)]
pub struct Coreset {
    /// Each cell's mean point.
    pub points: Vec<[f64; 2]>,
    /// Each cell's number of points.
    pub weights: Vec<f64>,
}

/// The coreset of `points` on cells of `cell = [width in t, width in x]` (same units as the
/// points; both positive), in the order of their cells (by time, then x), so that the result
/// does not depend on the order of the points.
pub fn reduce(points: &[[f64; 2]], cell: [f64; 2]) -> Coreset {
    let Some(origin) = points.first() else {
        return Coreset {
            points: Vec::new(),
            weights: Vec::new(),
        };
    };
    let (t0, x0) = points.iter().fold((origin[0], origin[1]), |(t, x), p| {
        (t.min(p[0]), x.min(p[1]))
    });
    let key = |p: &[f64; 2]| {
        (
            ((p[0] - t0) / cell[0]).floor() as i64,
            ((p[1] - x0) / cell[1]).floor() as i64,
        )
    };
    let mut order: Vec<(i64, i64, usize)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (a, b) = key(p);
            (a, b, i)
        })
        .collect();
    order.sort_unstable();
    let mut reduced = Coreset {
        points: Vec::new(),
        weights: Vec::new(),
    };
    let mut run = order.as_slice();
    while let Some(&(a, b, _)) = run.first() {
        let end = run
            .iter()
            .position(|&(x, y, _)| (x, y) != (a, b))
            .unwrap_or(run.len());
        let (cell_points, rest) = run.split_at(end);
        let count = cell_points.len() as f64;
        let mut mean = [0.0; 2];
        for &(_, _, i) in cell_points {
            mean[0] += points[i][0];
            mean[1] += points[i][1];
        }
        reduced.points.push([mean[0] / count, mean[1] / count]);
        reduced.weights.push(count);
        run = rest;
    }
    reduced
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_keep_the_mass_and_the_mean() {
        let points: Vec<[f64; 2]> = (0..10_000)
            .map(|i| {
                let t = (i % 500) as f64 * 0.01;
                [t, t.sin() + 0.01 * ((i / 500) as f64 - 10.0)]
            })
            .collect();
        let reduced = reduce(&points, [0.04, 0.05]);
        assert!(
            reduced.points.len() < points.len() / 4,
            "{}",
            reduced.points.len()
        );
        let mass: f64 = reduced.weights.iter().sum();
        assert_eq!(mass, points.len() as f64);
        let mean = |ps: &[[f64; 2]], ws: Option<&[f64]>| {
            let mut m = [0.0; 2];
            let mut total = 0.0;
            for (i, p) in ps.iter().enumerate() {
                let w = ws.map_or(1.0, |w| w[i]);
                m[0] += w * p[0];
                m[1] += w * p[1];
                total += w;
            }
            [m[0] / total, m[1] / total]
        };
        let (a, b) = (
            mean(&points, None),
            mean(&reduced.points, Some(&reduced.weights)),
        );
        assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
    }

    #[test]
    fn the_order_of_the_points_does_not_matter() {
        let points: Vec<[f64; 2]> = (0..3000)
            .map(|i| [(i % 300) as f64 * 0.1, ((i * 7919) % 1000) as f64 * 1e-3])
            .collect();
        let mut reversed = points.clone();
        reversed.reverse();
        let (a, b) = (reduce(&points, [0.3, 0.1]), reduce(&reversed, [0.3, 0.1]));
        assert_eq!(a.weights, b.weights);
        for (p, q) in a.points.iter().zip(&b.points) {
            assert!((p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
        }
    }
}
