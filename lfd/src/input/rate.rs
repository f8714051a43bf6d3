//! The working rate (an extension of the paper, whose demonstrations were short and sparse):
//! robots record joint and pen states at 500 Hz–1 kHz, ten times what a hand's motion holds
//! (handwriting has no content above about 15 Hz). Learning at the recorded rate would only
//! multiply the DTW work (quadratic in a stroke's length) and the mixture's points, so a
//! stroke recorded faster than `max_rate_hz` is averaged down by a whole factor first: every
//! run of `f` consecutive interior samples becomes one sample at their mean time and mean
//! position (a box filter, so no noise is aliased in), and the first and last samples are
//! kept exactly, so that durations, starts and goals do not move.
//!
//! The factor is whole and taken from the stroke's median sample step: a set at or below the
//! working rate (the shipped 100 Hz sets, LASA at about 400 Hz under the default 250 Hz) is
//! learned exactly as recorded.

use std::borrow::Cow;

use crate::input::demo::{DemoSet, MIN_SAMPLES_PER_STROKE, Stroke};

/// The averaging factor for `stroke` at `max_rate_hz`: `⌊rate / max_rate_hz⌋` for the rate of
/// its median sample step, 1 when it is recorded at or below the working rate.
pub fn averaging_factor(stroke: &Stroke, max_rate_hz: f64) -> usize {
    let t = stroke.times();
    if t.len() < 3 || !(max_rate_hz > 0.0) {
        return 1;
    }
    let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let middle = steps.len() / 2;
    let (_, median, _) = steps.select_nth_unstable_by(middle, f64::total_cmp);
    let median = *median;
    if !(median > 0.0) {
        return 1;
    }
    // A hair of slack so that exactly 4 × 250 Hz is a factor of 4, not 3 by rounding.
    let factor = (1.0 / median / max_rate_hz * (1.0 + 1e-9)).floor();
    if factor < 2.0 {
        return 1;
    }
    // Never below the samples a stroke needs.
    let most = ((t.len() - 2) / MIN_SAMPLES_PER_STROKE.max(1)).max(1);
    (factor as usize).min(most)
}

/// `stroke` averaged down by `factor` (see the module's text); the stroke itself when the
/// factor is 1.
pub fn average_down(stroke: &Stroke, factor: usize) -> Stroke {
    let n = stroke.len();
    if factor < 2 || n < 3 {
        return stroke.clone();
    }
    let dims = stroke.dims();
    let (t, p) = (stroke.times(), stroke.positions_flat());
    let interior = n - 2;
    let runs = interior.div_ceil(factor);
    let mut times = Vec::with_capacity(runs + 2);
    let mut positions = Vec::with_capacity((runs + 2) * dims);
    times.push(t[0]);
    positions.extend_from_slice(&p[..dims]);
    for run in 0..runs {
        let start = 1 + run * factor;
        let end = (start + factor).min(n - 1);
        let count = (end - start) as f64;
        times.push(t[start..end].iter().sum::<f64>() / count);
        for c in 0..dims {
            let sum: f64 = (start..end).map(|i| p[i * dims + c]).sum();
            positions.push(sum / count);
        }
    }
    times.push(t[n - 1]);
    positions.extend_from_slice(&p[(n - 1) * dims..]);
    // Means of consecutive runs of increasing times increase, and lie strictly between the
    // kept first and last samples: the result is a valid stroke.
    Stroke::from_checked_parts(times, positions, dims)
}

/// The set with every stroke recorded faster than `max_rate_hz` averaged down to the working
/// rate (borrowed as it is when none is).
pub fn to_working_rate(set: &DemoSet, max_rate_hz: f64) -> Cow<'_, DemoSet> {
    let factors: Vec<Vec<usize>> = set
        .demos
        .iter()
        .map(|d| {
            d.strokes
                .iter()
                .map(|s| averaging_factor(s, max_rate_hz))
                .collect()
        })
        .collect();
    if factors.iter().flatten().all(|&f| f == 1) {
        return Cow::Borrowed(set);
    }
    let mut averaged = set.clone();
    for (demo, factors) in averaged.demos.iter_mut().zip(&factors) {
        for (stroke, &factor) in demo.strokes.iter_mut().zip(factors) {
            if factor > 1 {
                *stroke = average_down(stroke, factor);
            }
        }
    }
    Cow::Owned(averaged)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::demo::Demo;

    fn stroke(rate_hz: f64, seconds: f64) -> Stroke {
        let n = (seconds * rate_hz) as usize + 1;
        let t: Vec<f64> = (0..n).map(|i| i as f64 / rate_hz).collect();
        let p = t.iter().map(|&t| vec![t.sin(), (2.0 * t).cos()]).collect();
        Stroke::new(t, p).expect("valid")
    }

    #[test]
    fn a_stroke_at_or_below_the_working_rate_is_untouched() {
        let s = stroke(100.0, 2.0);
        assert_eq!(averaging_factor(&s, 250.0), 1);
        let lasa_like = stroke(408.0, 2.4);
        assert_eq!(averaging_factor(&lasa_like, 250.0), 1);
        let set = DemoSet::new("s", vec![Demo { strokes: vec![s] }]).expect("valid");
        assert!(matches!(to_working_rate(&set, 250.0), Cow::Borrowed(_)));
    }

    #[test]
    fn a_kilohertz_stroke_is_averaged_to_the_working_rate_keeping_its_ends() {
        let s = stroke(1000.0, 2.0);
        assert_eq!(averaging_factor(&s, 250.0), 4);
        let a = average_down(&s, 4);
        assert_eq!(a.len(), 2 + (s.len() - 2).div_ceil(4));
        assert_eq!(a.point(0), s.point(0));
        assert_eq!(a.point(a.len() - 1), s.point(s.len() - 1));
        assert_eq!(a.duration(), s.duration());
        assert!(a.times().windows(2).all(|w| w[1] > w[0]));
        // A smooth motion is unchanged to within the box filter's smoothing.
        for i in 1..a.len() - 1 {
            let t = a.times()[i];
            let x = a.point(i);
            assert!((x[0] - t.sin()).abs() < 1e-5, "at {t}: {}", x[0]);
            assert!((x[1] - (2.0 * t).cos()).abs() < 1e-5, "at {t}: {}", x[1]);
        }
    }
}
