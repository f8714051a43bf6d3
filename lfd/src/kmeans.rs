//! Seeded k-means++ clustering of 2-D points (acag-spec §7.1): the initialisation of every
//! mixture fit.

use crate::random::Rng;

/// A k-means partition.
#[derive(Debug, Clone, PartialEq)]
pub struct Clustering {
    /// Cluster centres.
    pub centres: Vec<[f64; 2]>,
    /// The cluster of each point.
    pub labels: Vec<usize>,
}

/// k-means++ seeding followed by Lloyd iterations until no assignment changes (at most
/// `max_iterations`). Deterministic for a given `seed`. `k` is capped at the number of
/// points.
pub fn kmeans(points: &[[f64; 2]], k: usize, seed: u64, max_iterations: usize) -> Clustering {
    let n = points.len();
    let k = k.min(n).max(1);
    let mut rng = Rng::new(seed);
    let mut centres = Vec::with_capacity(k);
    if n == 0 {
        return Clustering {
            centres,
            labels: Vec::new(),
        };
    }
    centres.push(points[rng.below(n)]);
    let mut nearest: Vec<f64> = points.iter().map(|p| dist2(p, &centres[0])).collect();
    while centres.len() < k {
        let total: f64 = nearest.iter().sum();
        let chosen = if total > 0.0 {
            let mut target = rng.uniform() * total;
            let mut chosen = n - 1;
            for (i, d) in nearest.iter().enumerate() {
                target -= d;
                if target < 0.0 {
                    chosen = i;
                    break;
                }
            }
            chosen
        } else {
            rng.below(n)
        };
        let c = points[chosen];
        centres.push(c);
        for (d, p) in nearest.iter_mut().zip(points) {
            *d = d.min(dist2(p, &c));
        }
    }
    let mut labels = vec![usize::MAX; n];
    for _ in 0..max_iterations.max(1) {
        let mut changed = false;
        for (label, p) in labels.iter_mut().zip(points) {
            let best = nearest_centre(p, &centres);
            if *label != best {
                *label = best;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        let mut sums = vec![[0.0; 3]; k];
        for (&l, p) in labels.iter().zip(points) {
            sums[l][0] += p[0];
            sums[l][1] += p[1];
            sums[l][2] += 1.0;
        }
        for (c, s) in centres.iter_mut().zip(&sums) {
            // An emptied cluster keeps its centre; the EM drops it later if it stays empty.
            if s[2] > 0.0 {
                *c = [s[0] / s[2], s[1] / s[2]];
            }
        }
    }
    Clustering { centres, labels }
}

fn nearest_centre(p: &[f64; 2], centres: &[[f64; 2]]) -> usize {
    let mut best = 0;
    let mut best_d = f64::INFINITY;
    for (j, c) in centres.iter().enumerate() {
        let d = dist2(p, c);
        if d < best_d {
            best_d = d;
            best = j;
        }
    }
    best
}

fn dist2(a: &[f64; 2], b: &[f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separates_three_blobs_deterministically() {
        let mut rng = Rng::new(3);
        let truth = [[0.0, 0.0], [10.0, 0.0], [0.0, 10.0]];
        let points: Vec<[f64; 2]> = (0..300)
            .map(|i| {
                let c = truth[i % 3];
                [c[0] + rng.normal(), c[1] + rng.normal()]
            })
            .collect();
        let a = kmeans(&points, 3, 11, 100);
        let b = kmeans(&points, 3, 11, 100);
        assert_eq!(a, b);
        for (i, &l) in a.labels.iter().enumerate() {
            assert_eq!(l, a.labels[i % 3], "point {i} grouped with another blob");
        }
        for t in truth {
            assert!(
                a.centres.iter().any(|c| dist2(c, &t) < 0.1),
                "{t:?} not found"
            );
        }
    }

    #[test]
    fn more_clusters_than_points_is_capped() {
        let points = [[0.0, 0.0], [1.0, 1.0]];
        let c = kmeans(&points, 5, 0, 10);
        assert_eq!(c.centres.len(), 2);
    }
}
