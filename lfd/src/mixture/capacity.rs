//! Capacity from the data (an extension of the paper, whose component count is set by
//! hand): how many mixture components one coordinate of an aligned stroke supports, and how
//! many DMP basis functions its regression needs.
//!
//! GMR with K components is, between the components' centres, a blend of K local regression
//! lines in time (acag-spec §9), so K is the number of pieces of a piecewise-linear curve in
//! time. The demonstrations say how finely that curve can be resolved: their mean at a time
//! is known only to within its standard error, the pointwise spread over `√m`. So K is the
//! fewest pieces (Douglas–Peucker on the pointwise mean) that follow the mean within
//! `tolerance` standard errors. A short straight stroke needs a few (its speed profile
//! still bends x(t)), a long looped one many, and more demonstrations resolve more detail.
//! Unlike a likelihood criterion (BIC) it measures what the regression must follow, not how
//! well the density fits the point cloud, which on short strokes prefers too few components
//! and on long ones pays for its penalty with squashed loops.

use serde::{Deserialize, Serialize};

use crate::align::AlignedStroke;
use crate::error::LearnError;

/// Settings of the data-driven capacity (`components: "data"`, `dmp.basis: "data"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CapacitySettings {
    /// How many standard errors of the demonstrations' mean a piece may deviate from it.
    pub tolerance: f64,
    /// Fewest components per mixture.
    pub min_components: usize,
    /// Most components per mixture.
    pub max_components: usize,
    /// The DMP reproduction's RMS deviation from its target allowed, as a fraction of the
    /// demonstrations' RMS spread about their mean.
    pub dmp_tolerance: f64,
    /// Fewest DMP basis functions.
    pub min_basis: usize,
    /// Most DMP basis functions.
    pub max_basis: usize,
    /// Whether EM also starts from one component per piece (beside its k-means restarts;
    /// the most likely start after screening is kept).
    pub piece_start: bool,
}

impl Default for CapacitySettings {
    fn default() -> Self {
        CapacitySettings {
            tolerance: 2.0,
            min_components: 4,
            max_components: 48,
            dmp_tolerance: 0.05,
            min_basis: 15,
            max_basis: 600,
            piece_start: true,
        }
    }
}

impl CapacitySettings {
    /// Checks ranges, naming the setting at fault.
    pub fn check(&self) -> Result<(), LearnError> {
        use crate::error::bad_setting;
        /// `value` in (0, `top`].
        fn up_to(setting: &'static str, value: f64, top: f64) -> Result<(), LearnError> {
            if value > 0.0 && value <= top {
                Ok(())
            } else {
                bad_setting(setting, &format!("must lie in (0, {top}]"))
            }
        }
        /// `value` in `low..=high`, where the message calls `low` `low_name`.
        fn between(
            setting: &'static str,
            value: usize,
            (low, low_name): (usize, &str),
            high: usize,
        ) -> Result<(), LearnError> {
            if (low..=high).contains(&value) {
                Ok(())
            } else {
                bad_setting(setting, &format!("must be between {low_name} and {high}"))
            }
        }
        let (min_components, min_basis) = (self.min_components, self.min_basis);
        up_to("capacity.tolerance", self.tolerance, 100.0)?;
        between("capacity.min_components", min_components, (1, "1"), 64)?;
        let named = (min_components, "capacity.min_components");
        between("capacity.max_components", self.max_components, named, 64)?;
        up_to("capacity.dmp_tolerance", self.dmp_tolerance, 10.0)?;
        between("capacity.min_basis", min_basis, (2, "2"), 1000)?;
        let named = (min_basis, "capacity.min_basis");
        between("capacity.max_basis", self.max_basis, named, 1000)
    }
}

/// The demonstrations' pointwise mean and spread of one coordinate, on time bins.
#[derive(Debug, Clone, PartialEq)]
pub struct PointwiseSpread {
    /// Bin centres (s).
    pub t: Vec<f64>,
    /// Mean of the coordinate in each bin.
    pub mean: Vec<f64>,
    /// Standard error of that mean (spread over √count).
    pub standard_error: Vec<f64>,
    /// RMS over bins of the spread (standard deviation) of the coordinate.
    pub rms_spread: f64,
}

/// Bins the aligned demonstrations' coordinate `d` in time (as many bins as the longest
/// demonstration has samples, so that DTW-aligned demos, which share one grid, put one
/// sample of each demo in each bin).
pub fn pointwise(stroke: &AlignedStroke, d: usize) -> PointwiseSpread {
    let dims = stroke.dims();
    let bins = stroke.grid_len();
    let duration = stroke.duration.max(f64::MIN_POSITIVE);
    let mut sum = vec![0.0; bins];
    let mut sum_sq = vec![0.0; bins];
    let mut count = vec![0usize; bins];
    for a in &stroke.demos {
        for (i, &t) in a.t.iter().enumerate() {
            let b = ((t / duration * (bins - 1) as f64).round().max(0.0) as usize).min(bins - 1);
            let x = a.p[i * dims + d];
            sum[b] += x;
            sum_sq[b] += x * x;
            count[b] += 1;
        }
    }
    let mut t = Vec::with_capacity(bins);
    let mut mean = Vec::with_capacity(bins);
    let mut standard_error = Vec::with_capacity(bins);
    let mut spread_sq = 0.0;
    let mut spread_bins = 0usize;
    for b in 0..bins {
        if count[b] == 0 {
            continue;
        }
        let n = count[b] as f64;
        let m = sum[b] / n;
        let var = if count[b] > 1 {
            ((sum_sq[b] - n * m * m) / (n - 1.0)).max(0.0)
        } else {
            0.0
        };
        t.push(duration * b as f64 / (bins - 1) as f64);
        mean.push(m);
        standard_error.push((var / n).sqrt());
        if count[b] > 1 {
            spread_sq += var;
            spread_bins += 1;
        }
    }
    PointwiseSpread {
        t,
        mean,
        standard_error,
        rms_spread: (spread_sq / spread_bins.max(1) as f64).sqrt(),
    }
}

/// The number of components coordinate `d` of `stroke` supports (see the module docs).
pub fn components_for(stroke: &AlignedStroke, d: usize, settings: &CapacitySettings) -> usize {
    components_of(&piece_breaks(stroke, d, settings), settings)
}

/// The component count of the pieces that meet at `breaks` (see [`piece_breaks`]): one per
/// piece, within the settings' bounds (a stroke too short to split still gets
/// `min_components`).
pub fn components_of(breaks: &[f64], settings: &CapacitySettings) -> usize {
    (breaks.len() + 1).clamp(settings.min_components, settings.max_components)
}

/// The times (s) where the pieces behind [`components_for`] meet, in order: as many as
/// the components less one, unless the stroke is too short to split. EM starts from one
/// component per piece (see `em::EmSettings::time_breaks`), so that components meet where
/// the mean turns.
pub fn piece_breaks(stroke: &AlignedStroke, d: usize, settings: &CapacitySettings) -> Vec<f64> {
    let curve = pointwise(stroke, d);
    let se = &curve.standard_error;
    let rms_se = (se.iter().map(|s| s * s).sum::<f64>() / se.len().max(1) as f64).sqrt();
    // A floor of a millionth of the coordinate's range keeps exact copies (zero spread) from
    // asking for a piece per sample.
    let (lo, hi) = curve
        .mean
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let tolerance = (settings.tolerance * rms_se).max(1e-6 * (hi - lo).abs());
    splits(
        &curve.t,
        &curve.mean,
        tolerance,
        settings.min_components,
        settings.max_components,
    )
    .into_iter()
    .map(|i| curve.t[i])
    .collect()
}

/// The fewest chords (Douglas–Peucker, splitting the worst piece first) that follow
/// `(t, x)` within `tolerance` in x, at most `max`.
pub fn pieces(t: &[f64], x: &[f64], tolerance: f64, max: usize) -> usize {
    splits(t, x, tolerance, 1, max).len() + 1
}

/// The sample indices where the chords of [`pieces`] meet, in order, for between `min` and
/// `max` chords (below `min`, the worst chord is split even when it is within tolerance).
fn splits(t: &[f64], x: &[f64], tolerance: f64, min: usize, max: usize) -> Vec<usize> {
    if t.len() < 3 {
        return Vec::new();
    }
    // (worst deviation, its index, start, end) of each piece.
    let worst = |a: usize, b: usize| {
        let (ta, tb, xa, xb) = (t[a], t[b], x[a], x[b]);
        let slope = if tb > ta { (xb - xa) / (tb - ta) } else { 0.0 };
        // A piece that is a straight line splits in the middle (where `min` asks for more).
        let mut best = (0.0, (a + b) / 2);
        for i in a + 1..b {
            let dev = (x[i] - (xa + slope * (t[i] - ta))).abs();
            if dev > best.0 {
                best = (dev, i);
            }
        }
        (best.0, best.1, a, b)
    };
    let mut open = vec![worst(0, t.len() - 1)];
    let mut breaks = Vec::new();
    while breaks.len() + 1 < max {
        // A piece too short to split (its worst point is its start) is never chosen.
        let Some((k, &(deviation, split, a, b))) = open
            .iter()
            .enumerate()
            .filter(|(_, p)| p.1 > p.2)
            .max_by(|p, q| {
                p.1.0
                    .total_cmp(&q.1.0)
                    .then((p.1.3 - p.1.2).cmp(&(q.1.3 - q.1.2)))
            })
        else {
            break;
        };
        if deviation <= tolerance && breaks.len() + 1 >= min {
            break;
        }
        open.swap_remove(k);
        open.push(worst(a, split));
        open.push(worst(split, b));
        breaks.push(split);
    }
    breaks.sort_unstable();
    breaks
}

/// The RMS over time of the demonstrations' spread about their pointwise mean, all
/// coordinates together (the scale the DMP's reproduction error is judged against).
pub fn rms_spread(stroke: &AlignedStroke) -> f64 {
    (0..stroke.dims())
        .map(|d| pointwise(stroke, d).rms_spread.powi(2))
        .sum::<f64>()
        .sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::align::AlignedDemo;

    fn stroke(curves: &[Vec<f64>], duration: f64) -> AlignedStroke {
        let n = curves[0].len();
        let t: Vec<f64> = (0..n)
            .map(|i| duration * i as f64 / (n - 1) as f64)
            .collect();
        AlignedStroke {
            duration,
            demos: curves
                .iter()
                .map(|c| AlignedDemo {
                    t: t.clone(),
                    p: c.clone(),
                })
                .collect(),
            reference: None,
        }
    }

    #[test]
    fn a_line_is_one_piece_and_a_zigzag_one_per_leg() {
        let t: Vec<f64> = (0..101).map(|i| i as f64 / 100.0).collect();
        let line: Vec<f64> = t.iter().map(|&u| 2.0 * u + 1.0).collect();
        assert_eq!(pieces(&t, &line, 1e-9, 50), 1);
        let zigzag: Vec<f64> = t
            .iter()
            .map(|&u| {
                let v = (u * 4.0).fract();
                if ((u * 4.0) as usize).is_multiple_of(2) {
                    v
                } else {
                    1.0 - v
                }
            })
            .collect();
        assert_eq!(pieces(&t, &zigzag, 0.01, 50), 4);
        assert_eq!(pieces(&t, &zigzag, 0.01, 3), 3, "the cap holds");
    }

    #[test]
    fn pieces_break_where_the_mean_turns() {
        let t: Vec<f64> = (0..=40).map(|i| i as f64 / 40.0).collect();
        // Up until t = 0.25, down until 0.75, up again: breaks at samples 10 and 30.
        let zigzag: Vec<f64> = t
            .iter()
            .map(|&x| {
                if x < 0.25 {
                    x
                } else if x < 0.75 {
                    0.5 - x
                } else {
                    x - 1.0
                }
            })
            .collect();
        assert_eq!(splits(&t, &zigzag, 1e-9, 1, 50), vec![10, 30]);
        // Below `min`, pieces within tolerance are split too, never into nothing.
        assert_eq!(splits(&t, &zigzag, 1e-9, 5, 50).len(), 4);
        let two = [0.0, 1.0];
        assert!(splits(&two, &two, 0.0, 4, 50).is_empty());
    }

    #[test]
    fn more_turns_and_more_demonstrations_ask_for_more_components() {
        let settings = CapacitySettings::default();
        let noisy = |turns: f64, demos: usize, n: usize| -> AlignedStroke {
            let curves: Vec<Vec<f64>> = (0..demos)
                .map(|j| {
                    (0..n)
                        .map(|i| {
                            let u = i as f64 / (n - 1) as f64;
                            let wobble = 0.02 * ((j as f64 + 1.0) * 7.3 + u * 13.0).sin();
                            (std::f64::consts::TAU * turns * u).sin() + wobble
                        })
                        .collect()
                })
                .collect();
            stroke(&curves, 2.0 * turns)
        };
        let short = components_for(&noisy(0.5, 3, 200), 0, &settings);
        let long = components_for(&noisy(4.0, 3, 1600), 0, &settings);
        assert!(long >= 3 * short, "short {short}, long {long}");
        let few = components_for(&noisy(2.0, 3, 800), 0, &settings);
        let many = components_for(&noisy(2.0, 12, 800), 0, &settings);
        assert!(many > few, "3 demos {few}, 12 demos {many}");
    }

    #[test]
    fn identical_demonstrations_do_not_ask_for_a_piece_per_sample() {
        let c: Vec<f64> = (0..300).map(|i| (i as f64 * 0.05).sin()).collect();
        let k = components_for(
            &stroke(&[c.clone(), c.clone(), c], 3.0),
            0,
            &CapacitySettings::default(),
        );
        assert!(k <= CapacitySettings::default().max_components);
        let spread = pointwise(&stroke(&[vec![0.0; 10], vec![1.0; 10]], 1.0), 0);
        assert!((spread.rms_spread - 0.5f64.sqrt()).abs() < 1e-12);
        assert!((spread.mean[3] - 0.5).abs() < 1e-12);
    }
}
