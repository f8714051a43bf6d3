//! Seeded k-means++ clustering of 2-D points (acag-spec §7.1): the initialisation of every
//! mixture fit.

use crate::random::Rng;
use crate::runtime::vectorised::vectorised;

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
    kmeans_weighted(points, None, k, seed, max_iterations)
}

/// [`kmeans`] of weighted points (a point of weight `w` counts as `w` points at one spot,
/// as the coreset's cells do, see `coreset`): the seeding draws by weight and the centres
/// are weighted means. With `None` every weight is one, and the result is [`kmeans`]'s to
/// the bit.
pub fn kmeans_weighted(
    points: &[[f64; 2]],
    weights: Option<&[f64]>,
    k: usize,
    seed: u64,
    max_iterations: usize,
) -> Clustering {
    let n = points.len();
    let k = k.min(n).max(1);
    if n == 0 {
        return Clustering {
            centres: Vec::new(),
            labels: Vec::new(),
        };
    }
    let mut centres = plus_plus_seeding(points, weights, k, seed);
    if k <= FULL_SEARCH_CLUSTERS {
        return full_search_lloyd(points, weights, centres, max_iterations);
    }
    // Lloyd iterations with Hamerly's bounds: a point whose distance to its own centre is
    // below both half the gap from that centre to the next one and a lower bound on its
    // distance to every other centre cannot change cluster, so it is not searched. The
    // labels and centres are exactly Lloyd's (ties and near-ties always get the full
    // search); on the (t, x) points of a stroke most points lie far from any boundary and
    // the assignment step shrinks to a fraction.
    let mut labels = vec![usize::MAX; n];
    // Upper bound on each point's distance to its centre; lower bound on its distance to
    // the nearest other centre.
    let mut upper = vec![f64::INFINITY; n];
    let mut lower = vec![0.0; n];
    let mut half_gap = vec![f64::INFINITY; k];
    // One pass over the points per iteration: it first moves the point's bounds with the
    // centres' last moves, then assigns it, then adds it to its cluster's sums. Each step
    // is the same arithmetic, in the same point order, as three separate passes.
    let mut sums = vec![[0.0; 3]; k];
    let mut moved = vec![0.0; k];
    let mut largest = 0.0_f64;
    for _ in 0..max_iterations.max(1) {
        for (j, gap) in half_gap.iter_mut().enumerate() {
            *gap = centres
                .iter()
                .enumerate()
                .filter(|&(o, _)| o != j)
                .map(|(_, c)| 0.5 * dist2(c, &centres[j]).sqrt())
                .fold(f64::INFINITY, f64::min);
        }
        let mut sums_of = ClusterSums::new(&mut sums);
        let mut changed = false;
        let per_point = points
            .iter()
            .zip(labels.iter_mut())
            .zip(upper.iter_mut().zip(lower.iter_mut()));
        for (i, ((p, label), (upper, lower))) in per_point.enumerate() {
            let own = *label;
            'assign: {
                if own != usize::MAX {
                    // The own centre moved by at most `moved[own]`, every other one by at
                    // most the largest move.
                    *upper += moved[own];
                    *lower = (*lower - largest).max(0.0);
                    let bound = half_gap[own].max(*lower) * (1.0 - BOUND_MARGIN);
                    if *upper * (1.0 + BOUND_MARGIN) < bound {
                        break 'assign;
                    }
                    *upper = dist2(p, &centres[own]).sqrt();
                    if *upper * (1.0 + BOUND_MARGIN) < bound {
                        break 'assign;
                    }
                }
                let (best, first, second) = two_nearest(p, &centres);
                if best != own {
                    *label = best;
                    changed = true;
                }
                *upper = first;
                *lower = second;
            }
            sums_of.add(*label, p, weights.map_or(1.0, |w| w[i]));
        }
        sums_of.finish();
        if !changed {
            break;
        }
        moved = centres_from_sums(&sums, &mut centres);
        largest = moved.iter().copied().fold(0.0, f64::max);
    }
    Clustering { centres, labels }
}

/// Up to this many clusters, Lloyd's iterations search every centre for every point (eight
/// points at a time, vectorised) instead of keeping Hamerly's bounds: with few centres the
/// full search costs less than the bookkeeping that avoids it, whose branches dominated the
/// k-means runs of a `learn` (where strokes start with 4 to 6 components).
const FULL_SEARCH_CLUSTERS: usize = 8;

/// Lloyd's iterations from `centres` with a full search per point: the clustering
/// [`kmeans_weighted`]'s bounded iterations give, to the bit (the same labels, and the
/// centres from the same sums in the same order).
fn full_search_lloyd(
    points: &[[f64; 2]],
    weights: Option<&[f64]>,
    mut centres: Vec<[f64; 2]>,
    max_iterations: usize,
) -> Clustering {
    let mut labels = vec![usize::MAX; points.len()];
    let mut sums = vec![[0.0; 3]; centres.len()];
    for _ in 0..max_iterations.max(1) {
        if !assign_nearest(points, &centres, &mut labels) {
            break;
        }
        let mut sums_of = ClusterSums::new(&mut sums);
        for (i, (p, &label)) in points.iter().zip(&labels).enumerate() {
            sums_of.add(label, p, weights.map_or(1.0, |w| w[i]));
        }
        sums_of.finish();
        centres_from_sums(&sums, &mut centres);
    }
    Clustering { centres, labels }
}

/// Points searched together by [`assign_nearest`].
const SEARCH_BLOCK: usize = 8;

vectorised! {
    /// Gives every point its nearest centre (the first of equals, as [`two_nearest`]);
    /// returns whether any label changed.
    fn assign_nearest(points: &[[f64; 2]], centres: &[[f64; 2]], labels: &mut [usize]) -> bool {
        let mut changed = false;
        for (block, block_labels) in points.chunks(SEARCH_BLOCK).zip(labels.chunks_mut(SEARCH_BLOCK)) {
            // A short last block is padded with its own first point, whose result is unused.
            let mut padded = [block[0]; SEARCH_BLOCK];
            padded[..block.len()].copy_from_slice(block);
            let nearest = nearest_of_block(&padded, centres);
            for (label, &best) in block_labels.iter_mut().zip(&nearest) {
                let best = best as usize;
                changed |= *label != best;
                *label = best;
            }
        }
        changed
    }
}

/// The nearest centre of each of a block of points, the first of equals, as a float: every
/// select of the search is then one of floats. (With the index in integer lanes, interleaved
/// runs of a `learn` of 永 3 took 1.1 ms more CPU, 18.6 against 17.5 ms over 150 runs, although
/// this search itself took less; the rest of the learn ran slower after it.)
#[inline(always)]
fn nearest_of_block(block: &[[f64; 2]; SEARCH_BLOCK], centres: &[[f64; 2]]) -> [f64; SEARCH_BLOCK] {
    let mut best_d = [f64::INFINITY; SEARCH_BLOCK];
    let mut best = [0.0; SEARCH_BLOCK];
    for (j, c) in centres.iter().enumerate() {
        let j = j as f64;
        for l in 0..SEARCH_BLOCK {
            let d = dist2(&block[l], c);
            let nearer = d < best_d[l];
            best_d[l] = if nearer { d } else { best_d[l] };
            best[l] = if nearer { j } else { best[l] };
        }
    }
    best
}

/// Moves every centre to the mean of its points (see [`centres_from_sums`]).
#[cfg(test)]
fn update_centres(points: &[[f64; 2]], labels: &[usize], centres: &mut [[f64; 2]]) -> Vec<f64> {
    let mut sums = vec![[0.0; 3]; centres.len()];
    for (&l, p) in labels.iter().zip(points) {
        add_to_sums(&mut sums[l], p, 1.0);
    }
    centres_from_sums(&sums, centres)
}

/// Each cluster's weighted coordinate sums and weight, from points added in order. The sums
/// of the cluster whose run of points is being added (consecutive points of a stroke mostly
/// share one) are held apart and written back when the cluster changes: the same additions
/// in the same order as adding into the cluster's sums directly, without a store and a
/// reload per point, which made each point wait for the last.
struct ClusterSums<'a> {
    sums: &'a mut [[f64; 3]],
    run_label: usize,
    run: [f64; 3],
}

impl<'a> ClusterSums<'a> {
    /// Starts every cluster's sums at zero.
    #[inline(always)]
    fn new(sums: &'a mut [[f64; 3]]) -> Self {
        sums.fill([0.0; 3]);
        ClusterSums {
            sums,
            run_label: usize::MAX,
            run: [0.0; 3],
        }
    }

    /// Adds the point `p` of weight `w` to cluster `label`.
    #[inline(always)]
    fn add(&mut self, label: usize, p: &[f64; 2], w: f64) {
        if label != self.run_label {
            if let Some(done) = self.sums.get_mut(self.run_label) {
                *done = self.run;
            }
            self.run = self.sums[label];
            self.run_label = label;
        }
        add_to_sums(&mut self.run, p, w);
    }

    /// Writes the last run back.
    #[inline(always)]
    fn finish(self) {
        if let Some(done) = self.sums.get_mut(self.run_label) {
            *done = self.run;
        }
    }
}

/// Adds a point of weight `w` to its cluster's weighted coordinate sums and weight (exact
/// sums and counts for `w = 1`).
#[inline(always)]
fn add_to_sums(sums: &mut [f64; 3], p: &[f64; 2], w: f64) {
    sums[0] += w * p[0];
    sums[1] += w * p[1];
    sums[2] += w;
}

/// Moves every centre to the mean of its points, from their sums; returns how far each one
/// moved. An emptied cluster keeps its centre (the EM drops it later if it stays empty).
fn centres_from_sums(sums: &[[f64; 3]], centres: &mut [[f64; 2]]) -> Vec<f64> {
    let mut moved = vec![0.0; centres.len()];
    for ((c, s), m) in centres.iter_mut().zip(sums).zip(&mut moved) {
        if s[2] > 0.0 {
            let next = [s[0] / s[2], s[1] / s[2]];
            *m = dist2(c, &next).sqrt();
            *c = next;
        }
    }
    moved
}

/// k-means++ seeding of `k` centres among `points` (not empty, `k` ≤ their number).
fn plus_plus_seeding(
    points: &[[f64; 2]],
    weights: Option<&[f64]>,
    k: usize,
    seed: u64,
) -> Vec<[f64; 2]> {
    let n = points.len();
    let mut rng = Rng::new(seed);
    let mut centres = Vec::with_capacity(k);
    let first = match weights {
        None => rng.below(n),
        Some(w) => draw_by_weight(w.iter().copied(), w.iter().sum(), &mut rng).unwrap_or(0),
    };
    centres.push(points[first]);
    let mut nearest = vec![f64::INFINITY; n];
    move_nearer(&mut nearest, points, weights, centres[0]);
    while centres.len() < k {
        let total = lane_sum(&nearest);
        let chosen = if total > 0.0 {
            first_past(&nearest, rng.uniform() * total).unwrap_or(n - 1)
        } else {
            rng.below(n)
        };
        let c = points[chosen];
        centres.push(c);
        move_nearer(&mut nearest, points, weights, c);
    }
    centres
}

vectorised! {
    /// Lowers each point's weighted squared distance to its nearest centre in `nearest` to
    /// its distance to the new centre `c` where that is nearer (from `INFINITY`: the
    /// distances to the first centre). A loop of its own, so that it vectorises.
    fn move_nearer(nearest: &mut [f64], points: &[[f64; 2]], weights: Option<&[f64]>, c: [f64; 2]) {
        match weights {
            None => {
                for (d, p) in nearest.iter_mut().zip(points) {
                    *d = d.min(dist2(p, &c));
                }
            }
            Some(w) => {
                for ((d, p), w) in nearest.iter_mut().zip(points).zip(w) {
                    *d = d.min(w * dist2(p, &c));
                }
            }
        }
    }
}

/// Width of the blocks of [`lane_sum`] and [`first_past`].
const BLOCK: usize = 8;

/// `Σ values`, in [`BLOCK`] interleaved lanes. The k-means++ draw needs the total of all
/// points' distances once per centre; summed one after another, each addition waited for
/// the last, which made the seeding most of a k-means run. (The lanes round differently
/// from one running sum, by a few ulp of the total: a draw can differ only where its
/// target falls within that of a boundary between two points.)
fn lane_sum(values: &[f64]) -> f64 {
    let mut lanes = [0.0; BLOCK];
    let blocks = values.chunks_exact(BLOCK);
    let rest = blocks.remainder();
    for block in blocks {
        for (lane, v) in lanes.iter_mut().zip(block) {
            *lane += v;
        }
    }
    let mut total = lanes.iter().fold(0.0, |sum, lane| sum + lane);
    for v in rest {
        total += v;
    }
    total
}

/// The first index at which the running sum of `values` (non-negative) exceeds `target`;
/// `None` if it never does. Whole blocks are passed by their sums, and the running sum is
/// followed value by value only inside the block where it crosses.
fn first_past(values: &[f64], target: f64) -> Option<usize> {
    let mut passed = 0.0;
    for (b, block) in values.chunks(BLOCK).enumerate() {
        let sum = block.iter().fold(0.0, |sum, v| sum + v);
        if passed + sum > target {
            let mut left = target - passed;
            for (i, v) in block.iter().enumerate() {
                left -= v;
                if left < 0.0 {
                    return Some(b * BLOCK + i);
                }
            }
        }
        passed += sum;
    }
    None
}

/// The index drawn with probability proportional to its weight (`total` their sum).
fn draw_by_weight(weights: impl Iterator<Item = f64>, total: f64, rng: &mut Rng) -> Option<usize> {
    let mut target = rng.uniform() * total;
    let mut last = None;
    for (i, w) in weights.enumerate() {
        target -= w;
        last = Some(i);
        if target < 0.0 {
            return last;
        }
    }
    last
}

/// Relative slack on Hamerly's bounds, far above their rounding error: a point within it of
/// a tie is searched in full, so the skipping never changes a label.
const BOUND_MARGIN: f64 = 1e-9;

/// The nearest centre (the first of equals, as Lloyd's search) and the distances to the
/// nearest and second-nearest centres.
fn two_nearest(p: &[f64; 2], centres: &[[f64; 2]]) -> (usize, f64, f64) {
    let mut best = 0;
    let mut best_d = f64::INFINITY;
    let mut second_d = f64::INFINITY;
    for (j, c) in centres.iter().enumerate() {
        let d = dist2(p, c);
        if d < best_d {
            second_d = best_d;
            best_d = d;
            best = j;
        } else if d < second_d {
            second_d = d;
        }
    }
    (best, best_d.sqrt(), second_d.sqrt())
}

#[inline]
fn dist2(a: &[f64; 2], b: &[f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_blocked_draw_is_the_running_sum_draw() {
        let mut rng = Rng::new(5);
        for n in [1, 7, 8, 9, 100, 1001] {
            // Zero distances (points on a centre) among them, which are never drawn.
            let values: Vec<f64> = (0..n)
                .map(|i| if i % 5 == 2 { 0.0 } else { rng.uniform() * 3.0 })
                .collect();
            let sequential: f64 = values.iter().sum();
            let total = lane_sum(&values);
            assert!((total - sequential).abs() <= 1e-12 * sequential, "n {n}");
            for _ in 0..200 {
                let target = rng.uniform() * total;
                let mut left = target;
                let running = values.iter().position(|v| {
                    left -= v;
                    left < 0.0
                });
                let drawn = first_past(&values, target);
                assert_eq!(drawn, running, "n {n}, target {target}");
                if let Some(i) = drawn {
                    assert!(values[i] > 0.0);
                }
            }
        }
        assert_eq!(first_past(&[0.0, 0.0], 0.0), None);
        assert_eq!(lane_sum(&[]), 0.0);
    }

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

    /// Plain Lloyd iterations from the same k-means++ seeding and centre update: what
    /// `kmeans` must equal.
    fn lloyd(points: &[[f64; 2]], k: usize, seed: u64, max_iterations: usize) -> Clustering {
        let mut centres = plus_plus_seeding(points, None, k.min(points.len()).max(1), seed);
        let mut labels = vec![usize::MAX; points.len()];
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
            update_centres(points, &labels, &mut centres);
        }
        Clustering { centres, labels }
    }

    /// The nearest centre, the first of equals (`min_by` keeps the first minimum).
    fn nearest_centre(p: &[f64; 2], centres: &[[f64; 2]]) -> usize {
        (0..centres.len())
            .min_by(|&a, &b| dist2(p, &centres[a]).total_cmp(&dist2(p, &centres[b])))
            .unwrap_or(0)
    }

    #[test]
    fn hamerly_bounds_give_exactly_lloyds_clustering() {
        let mut rng = Rng::new(7);
        // Points strung along a curve, as a stroke's (t, x) points are, and shapeless blobs.
        let curve: Vec<[f64; 2]> = (0..700)
            .map(|i| {
                let t = i as f64 / 70.0;
                [t, (1.3 * t).sin() * 2.0 + 0.05 * rng.normal()]
            })
            .collect();
        let blobs: Vec<[f64; 2]> = (0..500).map(|_| [rng.normal(), rng.normal()]).collect();
        // A lattice: many exact ties between centres.
        let lattice: Vec<[f64; 2]> = (0..400)
            .map(|i| [(i % 20) as f64, (i / 20) as f64])
            .collect();
        for points in [&curve, &blobs, &lattice] {
            // Both searches: full up to FULL_SEARCH_CLUSTERS, bounded beyond.
            for k in [1, 2, 5, 8, 9, 20] {
                for seed in 0..4 {
                    for cap in [1, 3, 100] {
                        assert_eq!(
                            kmeans(points, k, seed, cap),
                            lloyd(points, k, seed, cap),
                            "k {k}, seed {seed}, cap {cap}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn more_clusters_than_points_is_capped() {
        let points = [[0.0, 0.0], [1.0, 1.0]];
        let c = kmeans(&points, 5, 0, 10);
        assert_eq!(c.centres.len(), 2);
    }
}
