//! Rests at a stroke's ends (an extension of the paper): a pen that sits still before it
//! starts or after it stops, or a mouse that did not move, records runs of repeated
//! samples. Their length is chance, not motion, yet it would stretch the stroke's mean
//! duration, pull the DTW time base and pile points on one spot for the mixture; so runs
//! of exactly repeated positions at a stroke's start and end are cut to one sample before
//! learning. Pauses inside a stroke are timing the demonstrator showed and are kept (DTW
//! absorbs them by matching many samples to one).

use std::borrow::Cow;

use crate::input::demo::{DemoSet, MIN_SAMPLES_PER_STROKE, Stroke};

/// The set with every stroke's leading and trailing rest cut to one sample (borrowed as it
/// is when no stroke has one). A stroke that would keep fewer than
/// [`MIN_SAMPLES_PER_STROKE`] samples is kept whole.
pub fn trim_rests(set: &DemoSet) -> Cow<'_, DemoSet> {
    let ranges: Vec<Vec<(usize, usize)>> = set
        .demos
        .iter()
        .map(|d| d.strokes.iter().map(moving_range).collect())
        .collect();
    let untouched = set.demos.iter().zip(&ranges).all(|(d, r)| {
        d.strokes
            .iter()
            .zip(r)
            .all(|(s, &(a, b))| a == 0 && b + 1 == s.len())
    });
    if untouched {
        return Cow::Borrowed(set);
    }
    let mut trimmed = set.clone();
    for (demo, ranges) in trimmed.demos.iter_mut().zip(&ranges) {
        for (stroke, &(a, b)) in demo.strokes.iter_mut().zip(ranges) {
            if a > 0 || b + 1 < stroke.len() {
                *stroke = stroke.slice(a, b + 1);
            }
        }
    }
    Cow::Owned(trimmed)
}

/// The first and last sample of `stroke` to keep: the last sample of a leading run of
/// equal positions and the first of a trailing one.
fn moving_range(stroke: &Stroke) -> (usize, usize) {
    let n = stroke.len();
    let mut a = 0;
    while a + 1 < n && stroke.point(a + 1) == stroke.point(0) {
        a += 1;
    }
    let mut b = n - 1;
    while b > a && stroke.point(b - 1) == stroke.point(n - 1) {
        b -= 1;
    }
    if b + 1 - a < MIN_SAMPLES_PER_STROKE {
        (0, n - 1)
    } else {
        (a, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::demo::Demo;

    fn stroke(rest_before: usize, rest_after: usize) -> Stroke {
        let mut p: Vec<Vec<f64>> = Vec::new();
        p.extend((0..rest_before).map(|_| vec![0.0, 0.0]));
        p.extend((0..20).map(|i| vec![i as f64 * 0.01, (i as f64 * 0.3).sin() * 0.01]));
        let last = p[p.len() - 1].clone();
        p.extend((0..rest_after).map(|_| last.clone()));
        let t = (0..p.len()).map(|i| i as f64 * 0.01).collect();
        Stroke::new(t, p).expect("valid")
    }

    #[test]
    fn rests_at_the_ends_are_cut_to_one_sample() {
        let set = DemoSet::new(
            "r",
            vec![
                Demo {
                    strokes: vec![stroke(30, 50)],
                },
                Demo {
                    strokes: vec![stroke(0, 0)],
                },
            ],
        )
        .expect("set");
        let trimmed = trim_rests(&set);
        let s = &trimmed.demos[0].strokes[0];
        assert_eq!(s.len(), 20);
        assert!(
            (s.times()[0] - 0.30).abs() < 1e-12,
            "the motion's own clock is kept"
        );
        assert_eq!(s.point(0), &[0.0, 0.0]);
        assert_eq!(trimmed.demos[1].strokes[0], set.demos[1].strokes[0]);
        let clean = DemoSet::new(
            "c",
            vec![Demo {
                strokes: vec![stroke(0, 0)],
            }],
        )
        .expect("set");
        assert!(matches!(trim_rests(&clean), Cow::Borrowed(_)));
    }

    #[test]
    fn a_stroke_that_barely_moves_is_kept_whole() {
        let p: Vec<Vec<f64>> = (0..40)
            .map(|i| vec![if (18..22).contains(&i) { 1.0 } else { 0.0 }])
            .collect();
        let t = (0..40).map(f64::from).collect();
        let s = Stroke::new(t, p).expect("valid");
        assert_eq!(moving_range(&s), (0, 39));
    }
}
