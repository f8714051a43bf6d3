//! Demo selection (an extension of the paper, which averages whatever it is given): before
//! fitting, the demonstrations are compared by DTW on offset- and size-free shape features,
//! grouped into motions, and the largest group of at least two is learned. A set that mixes
//! two ways of drawing (another start point, another route) or holds a botched recording
//! would otherwise be averaged into a path nobody drew.
//!
//! A multi-stroke demonstration is compared by the mean of its strokes' distances and is
//! used or set aside as a whole.

use serde::{Deserialize, Serialize};

use crate::align::{average, dtw, shape_features};
use crate::input::demo::DemoSet;

/// What to do when the demonstrations are not all one motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SelectionMode {
    /// Learn from the largest group of at least two demonstrations (the default).
    #[default]
    Largest,
    /// Learn from every demonstration, as the paper does (groups are still reported).
    All,
    /// Fail unless every demonstration belongs to one group.
    Refuse,
}

/// Why a demonstration was set aside.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExclusionReason {
    /// It belongs to a group of at least two demonstrations of another motion.
    OtherMotion,
    /// It resembles no other demonstration (a botched recording, another character).
    Outlier,
}

/// One demonstration that was not learned from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Exclusion {
    /// Its index in the learned set (upload order).
    pub demo: usize,
    /// Why.
    pub reason: ExclusionReason,
    /// The distances behind the decision, for people.
    pub detail: String,
}

/// Which demonstrations a skill was learned from, and why the others were not.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Selection {
    /// Indices of the demonstrations learned from, increasing.
    pub used: Vec<usize>,
    /// The demonstrations set aside.
    pub excluded: Vec<Exclusion>,
    /// Every group of demonstrations that are one motion, largest first (singletons too).
    pub groups: Vec<Vec<usize>>,
    /// The shape distance below which two demonstrations count as one motion (a fraction
    /// of the path length).
    #[serde(default)]
    pub threshold: f64,
}

/// The shape distance between demonstrations, and the DTW warping paths found on the way
/// (reused by the alignment so that no pair is warped twice).
#[derive(Debug, Clone, Default)]
pub struct DemoDistances {
    demos: usize,
    /// Mean over strokes of the normalised DTW distance, `NaN` for pairs not compared.
    distance: Vec<f64>,
    /// Per stroke, the DTW distance and warping path of each compared pair `(i, j)`,
    /// `i < j`, the path as `(index in i, index in j)`.
    paths: Vec<StrokePairs>,
}

/// Beyond this many demonstrations each is compared with this many evenly spread probes
/// instead of with every other one, so that the comparison stays linear in the set's size.
pub const PROBES: usize = 16;

/// Beyond [`PROBES`] demonstrations, each stroke is compared on its shape features averaged
/// down to about this many samples.
pub const COMPARED_SAMPLES: usize = 64;

/// The pairs compared: every pair up to [`PROBES`] demonstrations, beyond that every
/// demonstration with each probe.
pub fn compared_pairs(demos: usize) -> Vec<(usize, usize)> {
    let probes: Vec<usize> = if demos <= PROBES {
        (0..demos).collect()
    } else {
        (0..PROBES).map(|i| i * demos / PROBES).collect()
    };
    let mut pairs = Vec::new();
    for i in 0..demos {
        for &j in &probes {
            if i < j || (i > j && !probes.contains(&i)) {
                pairs.push((i.min(j), i.max(j)));
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

impl DemoDistances {
    /// Compares the demonstrations of `set` pair by pair (see [`compared_pairs`]); `map`
    /// runs the DTW tasks, one per pair and stroke (the caller's thread pool), and returns
    /// their results in the order given.
    pub fn compute(set: &DemoSet, band: f64, map: PairMap<'_>) -> DemoDistances {
        let m = set.demos.len();
        let strokes = set.stroke_count();
        let dims = set.dims();
        // Beyond the probes the comparison only decides the groups and the medoid, so it
        // runs on features averaged down to a few samples and keeps no paths: the
        // alignment warps each demo onto the medoid at full rate, once.
        let coarse = m > PROBES;
        let features: Vec<Vec<Vec<f64>>> = set
            .demos
            .iter()
            .map(|d| {
                d.strokes
                    .iter()
                    .map(|s| {
                        let f = shape_features(s);
                        if coarse {
                            average(&f, dims, s.len().div_ceil(COMPARED_SAMPLES))
                        } else {
                            f
                        }
                    })
                    .collect()
            })
            .collect();
        let pairs = compared_pairs(m);
        // One task per pair and stroke, the longest first: a few demos give a few pairs, and
        // with one task per pair one core idled while the other warped the last pair. Task
        // `f` is stroke `f % strokes` of pair `f / strokes`.
        let task = |f: usize| PairStroke {
            pair: pairs[f / strokes],
            stroke: f % strokes,
        };
        let cost = |t: &PairStroke| {
            features[t.pair.0][t.stroke].len() * features[t.pair.1][t.stroke].len()
        };
        let mut order: Vec<usize> = (0..pairs.len() * strokes).collect();
        order.sort_by_key(|&f| std::cmp::Reverse(cost(&task(f))));
        let tasks: Vec<PairStroke> = order.iter().map(|&f| task(f)).collect();
        let results = map(&tasks, &|task: &PairStroke| {
            let ((i, j), k) = (task.pair, task.stroke);
            let (distance, path) = dtw(&features[i][k], &features[j][k], dims, band);
            (distance, (!coarse).then_some(path))
        });
        let mut warps: Vec<Option<Warp>> = vec![None; order.len()];
        for (&f, warp) in order.iter().zip(results) {
            warps[f] = Some(warp);
        }
        let mut distance = vec![f64::NAN; m * m];
        let mut paths = vec![std::collections::HashMap::new(); strokes];
        for (p, &(i, j)) in pairs.iter().enumerate() {
            let per_stroke = &mut warps[p * strokes..(p + 1) * strokes];
            // Summed in stroke order, as when one task warped all of a pair's strokes.
            let mean = per_stroke
                .iter()
                .map(|w| w.as_ref().map_or(0.0, |(d, _)| *d))
                .sum::<f64>()
                / strokes.max(1) as f64;
            distance[i * m + j] = mean;
            distance[j * m + i] = mean;
            // A pair the map returned nothing for keeps no paths (the alignment warps it).
            if per_stroke.iter().any(Option::is_some) {
                for (k, warp) in per_stroke.iter_mut().enumerate() {
                    paths[k].insert((i, j), warp.take().unwrap_or_default());
                }
            }
        }
        for i in 0..m {
            distance[i * m + i] = 0.0;
        }
        DemoDistances {
            demos: m,
            distance,
            paths,
        }
    }

    /// The distance between demonstrations `i` and `j` (`None` if not compared).
    pub fn get(&self, i: usize, j: usize) -> Option<f64> {
        let d = self.distance[i * self.demos + j];
        (!d.is_nan()).then_some(d)
    }

    /// The per-stroke DTW results, to be taken by the alignment (see [`take_pair`]).
    pub fn into_strokes(self) -> Vec<StrokePairs> {
        self.paths
    }
}

/// One stroke's DTW results `(distance, path)` by pair `(i, j)`, `i < j` (no path where
/// the pair was compared on averaged-down features).
pub type StrokePairs = std::collections::HashMap<(usize, usize), Warp>;

/// A DTW distance and, when it was found at full rate, the warping path.
pub type Warp = (f64, Option<Vec<(usize, usize)>>);

/// Takes the DTW of demonstrations `a` and `b` from `pairs`, the path as `(index in a,
/// index in b)`.
pub fn take_pair(pairs: &mut StrokePairs, a: usize, b: usize) -> Option<Warp> {
    let (distance, path) = pairs.remove(&(a.min(b), a.max(b)))?;
    Some(if a < b {
        (distance, path)
    } else {
        (
            distance,
            path.map(|p| p.into_iter().map(|(x, y)| (y, x)).collect()),
        )
    })
}

/// Runs the DTW of every pair and stroke given, results in their order (the caller's
/// thread pool).
pub type PairMap<'a> =
    &'a dyn Fn(&[PairStroke], &(dyn Fn(&PairStroke) -> Warp + Sync)) -> Vec<Warp>;

/// One stroke of one compared pair of demonstrations: a task of [`DemoDistances::compute`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PairStroke {
    /// The demonstrations `(i, j)`, `i < j`.
    pub pair: (usize, usize),
    /// The stroke.
    pub stroke: usize,
}

/// Shape distances below this always count as one motion: the DTW distance of shape
/// features is a fraction of the path length, and two drawings of one shape by a steady
/// hand differ by a few percent of it: within one motion, the shipped hanzi sets and LASA
/// lie 0.004–0.033 apart, LASA's mixed sets 0.11–0.43 between motions.
pub const SAME_MOTION_FLOOR: f64 = 0.04;

/// How many times the typical nearest-neighbour distance two demonstrations may lie apart
/// and still be one motion.
pub const SPREAD_FACTOR: f64 = 3.0;

/// Shape distances above this are never one motion, however unsteady the hand: otherwise a
/// set of demonstrations that all differ would make its own, large, typical distance.
pub const SAME_MOTION_CEILING: f64 = 0.12;

/// Groups the demonstrations and picks those to learn from (see [`SelectionMode`]).
pub fn select(distances: &DemoDistances, mode: SelectionMode) -> Selection {
    let m = distances.demos;
    // Each demonstration's nearest neighbour: in a set of one motion, the typical drawing-
    // to-drawing variation; in a mixed set still that of a motion (every member of a group
    // of two or more has its nearest neighbour in its own group).
    let nearest: Vec<f64> = (0..m)
        .map(|i| {
            (0..m)
                .filter(|&j| j != i)
                .filter_map(|j| distances.get(i, j))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let typical = median(&nearest);
    let threshold = if typical.is_finite() {
        (SPREAD_FACTOR * typical).clamp(SAME_MOTION_FLOOR, SAME_MOTION_CEILING)
    } else {
        SAME_MOTION_FLOOR
    };
    // Single linkage below the threshold: connected components.
    let mut group_of: Vec<usize> = (0..m).collect();
    fn root(group_of: &mut [usize], mut i: usize) -> usize {
        while group_of[i] != i {
            group_of[i] = group_of[group_of[i]];
            i = group_of[i];
        }
        i
    }
    for i in 0..m {
        for j in i + 1..m {
            if distances.get(i, j).is_some_and(|d| d <= threshold) {
                let (a, b) = (root(&mut group_of, i), root(&mut group_of, j));
                group_of[a.max(b)] = a.min(b);
            }
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut index_of_root = std::collections::HashMap::new();
    for i in 0..m {
        let r = root(&mut group_of, i);
        let g = *index_of_root.entry(r).or_insert_with(|| {
            groups.push(Vec::new());
            groups.len() - 1
        });
        groups[g].push(i);
    }
    // Largest first; ties by the group's first demonstration (upload order).
    groups.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    let chosen: Vec<usize> = match mode {
        SelectionMode::All => (0..m).collect(),
        SelectionMode::Largest | SelectionMode::Refuse => groups
            .first()
            .filter(|g| g.len() >= 2 || m == 1)
            .cloned()
            .unwrap_or_default(),
    };
    let excluded = (0..m)
        .filter(|i| !chosen.contains(i))
        .map(|i| {
            let group = groups.iter().find(|g| g.contains(&i)).map_or(1, Vec::len);
            let to_used = chosen
                .iter()
                .filter_map(|&j| distances.get(i, j))
                .fold(f64::INFINITY, f64::min);
            let (reason, what) = if group >= 2 {
                (
                    ExclusionReason::OtherMotion,
                    format!("one of {group} demonstrations of another motion"),
                )
            } else {
                (
                    ExclusionReason::Outlier,
                    "like no other demonstration".to_string(),
                )
            };
            let distance = if to_used.is_finite() {
                format!("{to_used:.3}")
            } else {
                format!("{:.3}", nearest[i])
            };
            Exclusion {
                demo: i,
                reason,
                detail: format!(
                    "{what}: shape distance {distance} to the nearest {} demonstration, \
                     one motion below {threshold:.3} (fractions of the path length)",
                    if to_used.is_finite() { "used" } else { "other" }
                ),
            }
        })
        .collect();
    Selection {
        used: chosen,
        excluded,
        groups,
        threshold,
    }
}

fn median(values: &[f64]) -> f64 {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return f64::INFINITY;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
