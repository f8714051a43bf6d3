//! Pinning a stroke's regression onto its demonstrated start and end before the DMP is
//! fitted (an extension of the paper's pipeline, not in acag-spec).
//!
//! GMR's mean at either end of a stroke is the boundary component's regression line
//! extrapolated to the edge of the data. Where a stroke has a feature shorter than one
//! component (the Kai-style entry tick, the closing hook), that line misses the place where
//! every demonstration starts by millimetres: on the shipped 7-demo 永 set the GMR of the
//! second stroke (`gmm`) started 3.9 mm from the reference where the demonstrations' own
//! mean start was 1.0 mm from it.
//! The skill should start where the demonstrations start, so the ends are moved onto the
//! aligned demonstrations' mean first and last positions, and the shift fades out over a
//! fraction of the stroke with a quintic smoothstep (C² at both ends of the fade, so the
//! DMP, which differentiates its target twice, sees no kink).

/// The quintic smoothstep `6x⁵ − 15x⁴ + 10x³` on `[0, 1]`, clamped outside.
fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (x * (6.0 * x - 15.0) + 10.0)
}

/// `mean` (one row per time in `t`, which runs from 0 to `duration` s) with its first row
/// moved onto `start` and its last onto `end`; each shift fades to nothing over
/// `width × duration` seconds from its end. `width` 0 returns `mean` unchanged.
pub fn pin_ends(
    t: &[f64],
    mean: &[Vec<f64>],
    start: &[f64],
    end: &[f64],
    duration: f64,
    width: f64,
) -> Vec<Vec<f64>> {
    let fade = width * duration;
    let (Some(first), Some(last)) = (mean.first(), mean.last()) else {
        return mean.to_vec();
    };
    if !(fade > 0.0) {
        return mean.to_vec();
    }
    let to_start: Vec<f64> = start.iter().zip(first).map(|(s, m)| s - m).collect();
    let to_end: Vec<f64> = end.iter().zip(last).map(|(e, m)| e - m).collect();
    t.iter()
        .zip(mean)
        .map(|(&time, row)| {
            let w_start = smoothstep(1.0 - time / fade);
            let w_end = smoothstep(1.0 - (duration - time) / fade);
            row.iter()
                .enumerate()
                .map(|(c, &x)| x + to_start[c] * w_start + to_end[c] * w_end)
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, duration: f64) -> Vec<f64> {
        (0..n)
            .map(|i| duration * i as f64 / (n - 1) as f64)
            .collect()
    }

    #[test]
    fn ends_land_on_the_targets_and_the_middle_is_untouched() {
        let t = grid(101, 2.0);
        let mean: Vec<Vec<f64>> = t.iter().map(|&s| vec![s, -s]).collect();
        let pinned = pin_ends(&t, &mean, &[0.5, 0.25], &[2.0, -3.0], 2.0, 0.2);
        assert_eq!(pinned[0], vec![0.5, 0.25]);
        assert!((pinned[100][0] - 2.0).abs() < 1e-15 && (pinned[100][1] + 3.0).abs() < 1e-15);
        // Beyond 0.2 × 2 s from either end nothing moves.
        for i in 21..80 {
            assert_eq!(pinned[i], mean[i], "row {i} moved");
        }
        // Inside the fade the shift lies strictly between none and all of it.
        let shift = pinned[10][0] - mean[10][0];
        assert!(shift > 0.0 && shift < 0.5, "shift {shift}");
    }

    #[test]
    fn the_fade_is_smooth() {
        let t = grid(2001, 1.0);
        let mean: Vec<Vec<f64>> = t.iter().map(|_| vec![0.0]).collect();
        let pinned = pin_ends(&t, &mean, &[1.0], &[0.0], 1.0, 0.3);
        // Second differences stay at the size a C² curve with this fade has (bounded by
        // max |smoothstep''| = 10/√3 ≈ 5.8 over the fade's length squared, times h²).
        let h = 1.0 / 2000.0;
        let bound = 5.8 / (0.3f64 * 0.3) * h * h * 1.01;
        for w in pinned.windows(3) {
            let second = w[2][0] - 2.0 * w[1][0] + w[0][0];
            assert!(
                second.abs() <= bound,
                "second difference {second} > {bound}"
            );
        }
    }

    #[test]
    fn zero_width_or_empty_input_changes_nothing() {
        let t = grid(5, 1.0);
        let mean: Vec<Vec<f64>> = t.iter().map(|&s| vec![s]).collect();
        assert_eq!(pin_ends(&t, &mean, &[9.0], &[9.0], 1.0, 0.0), mean);
        assert!(pin_ends(&[], &[], &[1.0], &[1.0], 1.0, 0.2).is_empty());
    }
}
