//! The mean a stroke's DMP follows: GMR's conditional mean, blended with the demonstrations'
//! time-aligned pointwise mean (an extension of the paper, which fits the DMP to the GMR
//! mean alone; not in acag-spec).
//!
//! The two estimate the same path with errors of different kinds. The mixture's mean is
//! smooth but biased wherever its few components cannot follow a turn or a hook; the aligned
//! mean (one sample of every aligned demonstration per time bin, `capacity::pointwise`) has
//! no such bias but carries the demonstrations' own jitter. Their errors are largely
//! independent, so on average their mean lies closer to the path than either. Measured
//! with `bench/peers/score.py` against the generator's clean reference on 84 fresh
//! generator sets (seeds 2000–8000), weight 0 (GMR alone) / 0.5 / 1 (aligned mean alone):
//! 3 demos 0.586 / 0.580 / 0.581, 7 demos 0.385 / 0.379 / 0.383; 0.5 is better than 0 on
//! 51 sets and worse on 24. On LASA (spread ratio, 26 shapes) 0.664 → 0.662, the worst
//! shape 0.697 → 0.691, the mixed sets 0.628 → 0.617. All six shipped hanzi sets come out
//! below their demos' aligned mean (永, 7 demos: 0.258 against 0.261), which neither weight
//! 0 (0.268 there) nor weight 1 (0.307 on 人, 7 demos, against 0.295) does. The GMR
//! variance is left as it is.

use crate::align::{AlignedStroke, resample};
use crate::mixture::capacity::pointwise;

/// Moves `mean` (one row per time in `t`, s from the stroke's start) toward the aligned
/// demonstrations' pointwise mean by `weight`, in place: 0 leaves `mean` as it is, 1 makes
/// it the aligned mean at `t` (linear interpolation between its time bins, clamped at the
/// ends).
pub fn blend(t: &[f64], mean: &mut [Vec<f64>], stroke: &AlignedStroke, weight: f64) {
    if !(weight > 0.0) {
        return;
    }
    for d in 0..stroke.dims() {
        let aligned = pointwise(stroke, d);
        if aligned.t.is_empty() {
            continue;
        }
        let at_t = resample(&aligned.t, &aligned.mean, 1, t);
        for (row, m) in mean.iter_mut().zip(at_t) {
            if let Some(x) = row.get_mut(d) {
                *x += weight * (m - *x);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::align::{Alignment, align};
    use crate::input::demo::Stroke;

    fn stroke(offsets: &[f64]) -> AlignedStroke {
        // Straight strokes along x, each demo shifted in y: the aligned mean is the mean
        // shift, whatever the alignment.
        let strokes: Vec<Stroke> = offsets
            .iter()
            .map(|&o| {
                let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.02).collect();
                let p = t.iter().map(|&t| vec![0.1 * t, o]).collect();
                Stroke::new(t, p).expect("valid stroke")
            })
            .collect();
        let parts: Vec<&Stroke> = strokes.iter().collect();
        align(&parts, Alignment::Dtw, 0.2)
    }

    #[test]
    fn weight_zero_keeps_the_mean_and_one_gives_the_aligned_mean() {
        let s = stroke(&[0.01, 0.02, 0.06]);
        let t: Vec<f64> = (0..=20).map(|i| s.duration * i as f64 / 20.0).collect();
        let mean: Vec<Vec<f64>> = t.iter().map(|&t| vec![0.1 * t, 0.0]).collect();
        let blended = |weight| {
            let mut m = mean.clone();
            blend(&t, &mut m, &s, weight);
            m
        };
        assert_eq!(blended(0.0), mean);
        let aligned = blended(1.0);
        let half = blended(0.5);
        for ((a, h), m) in aligned.iter().zip(&half).zip(&mean) {
            assert!(
                (a[1] - 0.03).abs() < 1e-12,
                "aligned mean of the offsets: {}",
                a[1]
            );
            assert!((h[1] - 0.015).abs() < 1e-12, "half-way: {}", h[1]);
            assert!(
                (a[0] - m[0]).abs() < 1e-9,
                "x agrees along the line: {} {}",
                a[0],
                m[0]
            );
        }
    }
}
