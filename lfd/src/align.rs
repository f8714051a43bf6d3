//! Time alignment of the demonstrations of one stroke: `none` (time from the stroke's start,
//! as the paper), `normalize` (linear rescaling to the mean duration) or `dtw` (dynamic time
//! warping onto the medoid demonstration, then a common time base of the mean duration).
//! The paper names misaligned demonstrations as its main limitation; this module lifts it.

use serde::{Deserialize, Serialize};

use crate::input::demo::Stroke;
use crate::runtime::vectorised::vectorised;

/// Alignment method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Alignment {
    /// Time from the stroke's first sample, unchanged (the paper's layout).
    None,
    /// Each demonstration's stroke rescaled linearly to the mean duration.
    Normalize,
    /// Dynamic time warping onto the medoid demonstration (the default).
    #[default]
    Dtw,
}

/// One demonstration's stroke after alignment.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignedDemo {
    /// Times on the common time base (s, from 0), non-decreasing.
    pub t: Vec<f64>,
    /// Positions, row-major.
    pub p: Vec<f64>,
}

/// The demonstrations of one stroke on a common time base.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignedStroke {
    /// The common duration (s): the mean of the demonstrations' durations.
    pub duration: f64,
    /// The aligned demonstrations, in input order.
    pub demos: Vec<AlignedDemo>,
    /// The DTW reference (medoid) demonstration, if DTW was used.
    pub reference: Option<usize>,
}

impl AlignedStroke {
    /// The number of position coordinates (1 when there is no demonstration to tell).
    pub fn dims(&self) -> usize {
        self.demos
            .first()
            .map_or(1, |a| a.p.len() / a.t.len().max(1))
    }

    /// Samples of the longest aligned demonstration, at least 2: the length of the grid that
    /// DTW-aligned demonstrations share.
    pub fn grid_len(&self) -> usize {
        self.demos
            .iter()
            .map(|a| a.t.len())
            .max()
            .unwrap_or(2)
            .max(2)
    }

    /// The mean of the aligned demonstrations' first positions and of their last ones.
    pub fn mean_endpoints(&self) -> (Vec<f64>, Vec<f64>) {
        let n = self.demos.len().max(1) as f64;
        let dims = self.dims();
        let mut start = vec![0.0; dims];
        let mut end = vec![0.0; dims];
        for d in self.demos.iter().filter(|d| !d.t.is_empty()) {
            let last = d.t.len() - 1;
            for c in 0..dims {
                start[c] += d.p[c] / n;
                end[c] += d.p[last * dims + c] / n;
            }
        }
        (start, end)
    }
}

/// Aligns the same stroke of several demonstrations. `band` is the Sakoe–Chiba band of
/// DTW as a fraction of the normalised time (0 < band ≤ 1).
pub fn align(strokes: &[&Stroke], method: Alignment, band: f64) -> AlignedStroke {
    align_with(strokes, method, band, &mut |_, _| None)
}

/// The DTW result of the pair `(i, j)` of the strokes being aligned, if the caller already
/// has it (see [`align_with`]): the distance, and the path as `(index in i, index in j)`
/// when it was found at full rate.
pub type KnownPair<'a> =
    &'a mut dyn FnMut(usize, usize) -> Option<(f64, Option<Vec<(usize, usize)>>)>;

/// [`align`], taking the DTW of a pair from `known` where it was already computed (the demo
/// selection compares the same features with the same band).
pub fn align_with(
    strokes: &[&Stroke],
    method: Alignment,
    band: f64,
    known: KnownPair<'_>,
) -> AlignedStroke {
    let duration = strokes.iter().map(|s| s.duration()).sum::<f64>() / strokes.len().max(1) as f64;
    let shifted = |s: &Stroke, factor: f64| AlignedDemo {
        t: s.times()
            .iter()
            .map(|t| (t - s.times()[0]) * factor)
            .collect(),
        p: s.positions_flat().to_vec(),
    };
    match method {
        Alignment::None => AlignedStroke {
            duration,
            demos: strokes.iter().map(|s| shifted(s, 1.0)).collect(),
            reference: None,
        },
        Alignment::Normalize => AlignedStroke {
            duration,
            demos: strokes
                .iter()
                .map(|s| shifted(s, duration / s.duration()))
                .collect(),
            reference: None,
        },
        Alignment::Dtw => dtw_align(strokes, duration, band, known),
    }
}

/// DTW features: positions centred on the path's centroid weighted by arc length and divided
/// by the path length, so that a demonstration's offset and size do not pull the warping
/// path. (A plain sample mean would depend on the speed profile: a demo that lingers
/// somewhere shifts its mean there.)
pub(crate) fn shape_features(s: &Stroke) -> Vec<f64> {
    let d = s.dims();
    let mut centroid = vec![0.0; d];
    let mut length = 0.0;
    for i in 1..s.len() {
        let (a, b) = (s.point(i - 1), s.point(i));
        let l = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt();
        length += l;
        for c in 0..d {
            centroid[c] += l * 0.5 * (a[c] + b[c]);
        }
    }
    if length > 0.0 {
        centroid.iter_mut().for_each(|c| *c /= length);
    } else {
        centroid.copy_from_slice(s.point(0));
        length = 1.0;
    }
    s.positions_flat()
        .iter()
        .enumerate()
        .map(|(i, x)| (x - centroid[i % d]) / length)
        .collect()
}

fn dtw_align(strokes: &[&Stroke], duration: f64, band: f64, known: KnownPair<'_>) -> AlignedStroke {
    let m = strokes.len();
    // Features only where a pair must still be warped here.
    let features: Vec<std::cell::OnceCell<Vec<f64>>> =
        (0..m).map(|_| std::cell::OnceCell::new()).collect();
    let feature = |i: usize| features[i].get_or_init(|| shape_features(strokes[i]));
    let warp = |a: usize, b: usize| dtw(feature(a), feature(b), dims_of(strokes), band);
    let mut compared = |a: usize, b: usize| {
        known(a, b).unwrap_or_else(|| {
            let (distance, path) = warp(a, b);
            (distance, Some(path))
        })
    };
    let dims = dims_of(strokes);
    // The medoid: least total DTW distance to the others. Beyond 16 demonstrations compare
    // against 16 evenly spread ones to keep this quadratic step bounded.
    let probes: Vec<usize> = if m <= 16 {
        (0..m).collect()
    } else {
        (0..16).map(|i| i * m / 16).collect()
    };
    let mut reference = 0;
    // Warping paths computed while looking for the medoid, kept for the alignment itself.
    let mut paths = std::collections::HashMap::new();
    if m > 1 {
        let mut best = f64::INFINITY;
        for i in 0..m {
            let mut total = 0.0;
            for &j in &probes {
                if i != j {
                    let key = (i.min(j), i.max(j));
                    total += paths.entry(key).or_insert_with(|| compared(key.0, key.1)).0;
                }
            }
            if total < best {
                best = total;
                reference = i;
            }
        }
    }
    let r = strokes[reference];
    let n_ref = r.len();
    // For each reference sample: each demonstration's mean position and mean normalised
    // time over the samples the warping path matches to it.
    let mut positions = Vec::with_capacity(m);
    let mut time_base = vec![0.0; n_ref];
    for (i, s) in strokes.iter().enumerate() {
        let path: Vec<(usize, usize)> = if i == reference {
            (0..n_ref).map(|j| (j, j)).collect()
        } else if let Some((_, Some(p))) = paths.remove(&(reference.min(i), reference.max(i))) {
            // Stored as (smaller index, larger index); put the reference first.
            if reference < i {
                p
            } else {
                p.into_iter().map(|(a, b)| (b, a)).collect()
            }
        } else {
            warp(reference, i).1
        };
        let mut sum = vec![0.0; n_ref * dims];
        let mut time = vec![0.0; n_ref];
        let mut count = vec![0usize; n_ref];
        let t0 = s.times()[0];
        let scale = duration / s.duration();
        for &(j, q) in &path {
            for c in 0..dims {
                sum[j * dims + c] += s.point(q)[c];
            }
            time[j] += (s.times()[q] - t0) * scale;
            count[j] += 1;
        }
        for j in 0..n_ref {
            let c = count[j].max(1) as f64;
            for v in &mut sum[j * dims..(j + 1) * dims] {
                *v /= c;
            }
            time_base[j] += time[j] / count[j].max(1) as f64 / m as f64;
        }
        positions.push(sum);
    }
    // Averaging the matched times pulls the ends inward where a demonstration lingers at
    // them; stretch the base back onto exactly [0, duration].
    let (first, last) = (time_base[0], time_base[n_ref - 1]);
    if last > first {
        for t in &mut time_base {
            *t = (*t - first) / (last - first) * duration;
        }
    }
    // The mean warp is uneven where the reference lingers (a pause crowds many of its
    // samples into a short stretch of mean time): resample every demonstration onto a
    // uniform grid, so that the mixture sees evenly spread time and no component is drawn
    // to a crowd of near-equal time stamps.
    let n_out = n_ref.max(2);
    let grid: Vec<f64> = (0..n_out)
        .map(|i| duration * i as f64 / (n_out - 1) as f64)
        .collect();
    let demos = positions
        .into_iter()
        .map(|p| AlignedDemo {
            t: grid.clone(),
            p: resample(&time_base, &p, dims, &grid),
        })
        .collect();
    AlignedStroke {
        duration,
        demos,
        reference: Some(reference),
    }
}

fn dims_of(strokes: &[&Stroke]) -> usize {
    strokes.first().map_or(1, |s| s.dims())
}

/// Linear interpolation of `dims`-dimensional samples at increasing times `t` onto `grid`
/// (clamped at the ends).
pub(crate) fn resample(t: &[f64], p: &[f64], dims: usize, grid: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(grid.len() * dims);
    let mut j = 0;
    for &g in grid {
        while j + 2 < t.len() && t[j + 1] < g {
            j += 1;
        }
        let (t0, t1) = (t[j], t[(j + 1).min(t.len() - 1)]);
        let u = if t1 > t0 {
            ((g - t0) / (t1 - t0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let k = (j + 1).min(t.len() - 1);
        for c in 0..dims {
            out.push(p[j * dims + c] * (1.0 - u) + p[k * dims + c] * u);
        }
    }
    out
}

/// Dynamic time warping of two sequences of `dims`-dimensional points (row-major) under a
/// Sakoe–Chiba band on normalised time, with the symmetric step pattern (diagonal steps
/// count the local distance twice, so no path shape is favoured). Returns the normalised
/// distance and the warping path as `(index in a, index in b)` pairs from `(0, 0)` to the
/// ends.
///
/// Two sequences longer than [`MULTISCALE_FROM`] samples are warped in two passes (an
/// extension for long, densely recorded strokes, whose full band grows with the square of
/// their length): both are averaged down to about [`COARSE_SAMPLES`], warped in the band,
/// and the coarse path, widened by [`COARSE_RADIUS`] coarse samples, is the window of the
/// full-rate warping. Where the optimal path lies in that window, as for two drawings of
/// one motion, the result is the exact one.
pub fn dtw(a: &[f64], b: &[f64], dims: usize, band: f64) -> (f64, Vec<(usize, usize)>) {
    let (n, m) = (a.len() / dims, b.len() / dims);
    if n == 0 || m == 0 {
        return (f64::INFINITY, Vec::new());
    }
    if n.min(m) > MULTISCALE_FROM {
        let factor = n.max(m).div_ceil(COARSE_SAMPLES);
        let (coarse_a, coarse_b) = (average(a, dims, factor), average(b, dims, factor));
        let (_, coarse_path) = dtw(&coarse_a, &coarse_b, dims, band);
        let windows = refined_windows(&coarse_path, factor, n, m);
        return dtw_in_windows(a, b, dims, &windows);
    }
    dtw_in_windows(a, b, dims, &band_windows(n, m, band))
}

/// The Sakoe–Chiba column window of each of `n` rows against `m` columns (both at least 1):
/// |i/(n−1) − j/(m−1)| ≤ band, widened so the windows always admit a connected path from
/// (0,0) to (n−1,m−1).
fn band_windows(n: usize, m: usize, band: f64) -> Vec<(usize, usize)> {
    let band = band.clamp(0.0, 1.0);
    let ratio = if n > 1 {
        (m - 1) as f64 / (n - 1) as f64
    } else {
        0.0
    };
    let half = band * (m - 1) as f64 + ratio.max(1.0);
    (0..n)
        .map(|i| {
            let centre = i as f64 * ratio;
            let lo = (centre - half).floor().max(0.0) as usize;
            let hi = ((centre + half).ceil() as usize).min(m - 1);
            (lo, hi)
        })
        .collect()
}

/// Both sequences of a pair are warped in two passes beyond this many samples (see [`dtw`]).
pub const MULTISCALE_FROM: usize = 512;

/// About how many samples the coarse pass of a two-pass warping has.
pub const COARSE_SAMPLES: usize = 256;

/// How many coarse samples the coarse path is widened by, each side, for the full pass.
pub const COARSE_RADIUS: usize = 2;

/// Means of consecutive runs of `factor` points (the last run may be shorter).
pub(crate) fn average(x: &[f64], dims: usize, factor: usize) -> Vec<f64> {
    let n = x.len() / dims;
    let mut out = Vec::with_capacity(n.div_ceil(factor) * dims);
    for start in (0..n).step_by(factor) {
        let end = (start + factor).min(n);
        for c in 0..dims {
            let sum: f64 = (start..end).map(|i| x[i * dims + c]).sum();
            out.push(sum / (end - start) as f64);
        }
    }
    out
}

/// The full-rate column window of each of `n` rows from a coarse warping path of runs of
/// `factor` samples: the columns of the coarse path's cells within [`COARSE_RADIUS`] coarse
/// rows, each coarse column standing for its `factor` full columns. The coarse path is
/// connected from corner to corner, so the windows admit a connected full path too.
fn refined_windows(
    coarse_path: &[(usize, usize)],
    factor: usize,
    n: usize,
    m: usize,
) -> Vec<(usize, usize)> {
    let coarse_rows = n.div_ceil(factor);
    let mut span = vec![(usize::MAX, 0usize); coarse_rows];
    for &(i, j) in coarse_path {
        let (lo, hi) = &mut span[i];
        *lo = (*lo).min(j);
        *hi = (*hi).max(j);
    }
    let widened: Vec<(usize, usize)> = (0..coarse_rows)
        .map(|ci| {
            let rows = ci.saturating_sub(COARSE_RADIUS)..=(ci + COARSE_RADIUS).min(coarse_rows - 1);
            let lo = rows.clone().map(|r| span[r].0).min().unwrap_or(0);
            let hi = rows.map(|r| span[r].1).max().unwrap_or(0);
            (lo.saturating_sub(COARSE_RADIUS), hi + COARSE_RADIUS)
        })
        .collect();
    (0..n)
        .map(|i| {
            let (lo, hi) = widened[i / factor];
            (
                (lo * factor).min(m - 1),
                ((hi + 1) * factor).saturating_sub(1).min(m - 1),
            )
        })
        .collect()
}

/// Buffers of one row of the DTW recurrence, reused from row to row.
struct RowScratch {
    /// Local distances of the row's columns.
    local: Vec<f64>,
    /// The row above at columns `lo − 1 ..= hi` (infinite outside its window).
    above: Vec<f64>,
    /// The best cost into each column from the row above (diagonal or vertical step).
    from_above: Vec<f64>,
    /// [`dtw_row_pair`]'s local distances, steps from above and costs of its two rows, over
    /// the union of their windows (infinite outside each row's own).
    pair: [Vec<f64>; 5],
}

vectorised! {
    /// Row `i` of the DTW recurrence over the columns `lo..=hi` into `row`, given the row
    /// above and its window. Two passes: the local distances and the steps from above have
    /// no dependence between columns (and vectorise); only the horizontal steps run column
    /// after column. `min` is exact, so the costs are those of one pass taking the three
    /// steps in any order.
    #[allow(clippy::too_many_arguments)]
    fn dtw_row(
        a: &[f64],
        b: &[f64],
        dims: usize,
        i: usize,
        window: (usize, usize),
        above: Option<(&[f64], (usize, usize))>,
        row: &mut [f64],
        scratch: &mut RowScratch,
    ) {
        let (lo, hi) = window;
        let width = hi + 1 - lo;
        let local = &mut scratch.local[..width];
        local_distances(a, b, dims, i, lo, local);
        let Some((above_row, (above_lo, above_hi))) = above else {
            // The first row: only horizontal steps, from (0, 0).
            let mut left = f64::INFINITY;
            for (k, (slot, &d)) in row.iter_mut().zip(local.iter()).enumerate() {
                let c = if lo + k == 0 { d } else { left + d };
                *slot = c;
                left = c;
            }
            return;
        };
        let from_above = &mut scratch.from_above[..width];
        steps_from_above(
            (above_row, (above_lo, above_hi)),
            window,
            local,
            &mut scratch.above,
            from_above,
        );
        let mut left = f64::INFINITY;
        for ((slot, &f), &d) in row.iter_mut().zip(from_above.iter()).zip(local.iter()) {
            let c = f.min(left + d);
            *slot = c;
            left = c;
        }
    }
}

/// The local distances of row `i` of `a` to the columns `lo..lo + out.len()` of `b`.
#[inline(always)]
fn local_distances(a: &[f64], b: &[f64], dims: usize, i: usize, lo: usize, out: &mut [f64]) {
    let hi = lo + out.len();
    if dims == 2 {
        // The plane's case, unrolled (the same sum: 0 + x = x for the squares).
        let (p0, p1) = (a[2 * i], a[2 * i + 1]);
        for (d, q) in out.iter_mut().zip(b[2 * lo..2 * hi].chunks_exact(2)) {
            *d = ((p0 - q[0]).powi(2) + (p1 - q[1]).powi(2)).sqrt();
        }
    } else {
        for (k, d) in out.iter_mut().enumerate() {
            let j = lo + k;
            let mut s = 0.0;
            for c in 0..dims {
                s += (a[i * dims + c] - b[j * dims + c]).powi(2);
            }
            *d = s.sqrt();
        }
    }
}

/// The best cost into each column `lo..=hi` of a row from the row above (a diagonal step,
/// whose local distance counts twice, or a vertical one), given the row above and its
/// window and the row's local distances; `padded` is room for the row above on the columns
/// `lo − 1 ..= hi`.
#[inline(always)]
fn steps_from_above(
    (above_row, (above_lo, above_hi)): (&[f64], (usize, usize)),
    (lo, hi): (usize, usize),
    local: &[f64],
    padded: &mut Vec<f64>,
    from_above: &mut [f64],
) {
    let width = hi + 1 - lo;
    if padded.len() < width + 1 {
        padded.resize(width + 1, f64::INFINITY);
    }
    // Slot k is column lo − 1 + k: the overlap with the window above is copied, the rest is
    // infinite.
    let padded = &mut padded[..width + 1];
    padded.fill(f64::INFINITY);
    let first = above_lo.max(lo.saturating_sub(1));
    let last = above_hi.min(hi);
    if first <= last {
        let slot = first + 1 - lo;
        padded[slot..slot + last + 1 - first]
            .copy_from_slice(&above_row[first - above_lo..last + 1 - above_lo]);
    }
    for (k, f) in from_above.iter_mut().enumerate() {
        let d = local[k];
        *f = (padded[k] + 2.0 * d).min(padded[k + 1] + d);
    }
}

vectorised! {
    /// Rows `i` and `i + 1` (not the first row) of the DTW recurrence into `rows`, the
    /// same costs as [`dtw_row`] twice. Each cost waits for the one to its left, so one row
    /// is a chain of dependent additions; here row `i + 1` follows row `i` one column behind,
    /// in the same loop, and the two chains run side by side. Both rows are computed over
    /// the union of their windows with infinite distances and steps outside each row's own,
    /// which keeps every cost outside a window infinite, as [`dtw_row`] takes it.
    #[allow(clippy::too_many_arguments)]
    fn dtw_row_pair(
        a: &[f64],
        b: &[f64],
        dims: usize,
        i: usize,
        windows: [(usize, usize); 2],
        above: (&[f64], (usize, usize)),
        rows: [&mut [f64]; 2],
        scratch: &mut RowScratch,
    ) {
        let [(lo0, hi0), (lo1, hi1)] = windows;
        let first = lo0.min(lo1);
        let width = hi0.max(hi1) + 1 - first;
        for buffer in &mut scratch.pair {
            buffer.clear();
            buffer.resize(width, f64::INFINITY);
        }
        let [local0, local1, from_above0, costs0, costs1] = &mut scratch.pair;
        let (w0, w1) = (lo0 - first..hi0 + 1 - first, lo1 - first..hi1 + 1 - first);
        local_distances(a, b, dims, i, lo0, &mut local0[w0.clone()]);
        local_distances(a, b, dims, i + 1, lo1, &mut local1[w1.clone()]);
        steps_from_above(
            above,
            (lo0, hi0),
            &local0[w0.clone()],
            &mut scratch.above,
            &mut from_above0[w0.clone()],
        );
        let (mut left0, mut left1) = (f64::INFINITY, f64::INFINITY);
        // Row i's costs at the two columns before the one it reaches next.
        let (mut before_last0, mut last0) = (f64::INFINITY, f64::INFINITY);
        let cost1 = |before_last0: f64, last0: f64, d: f64, left1: f64| {
            let from_above = (before_last0 + 2.0 * d).min(last0 + d);
            from_above.min(left1 + d)
        };
        for j in 0..width {
            let c0 = from_above0[j].min(left0 + local0[j]);
            costs0[j] = c0;
            left0 = c0;
            if j > 0 {
                let c1 = cost1(before_last0, last0, local1[j - 1], left1);
                costs1[j - 1] = c1;
                left1 = c1;
            }
            before_last0 = last0;
            last0 = c0;
        }
        costs1[width - 1] = cost1(before_last0, last0, local1[width - 1], left1);
        let [row0, row1] = rows;
        row0.copy_from_slice(&costs0[w0]);
        row1.copy_from_slice(&costs1[w1]);
    }
}

/// DTW (see [`dtw`]) with row `i` of the cost matrix restricted to the columns
/// `windows[i].0..=windows[i].1`; the windows admit a connected path from `(0, 0)` to the
/// ends.
fn dtw_in_windows(
    a: &[f64],
    b: &[f64],
    dims: usize,
    windows: &[(usize, usize)],
) -> (f64, Vec<(usize, usize)>) {
    let (n, m) = (a.len() / dims, b.len() / dims);
    // The backtracking below compares costs with the local distances the rows were built
    // from, so it takes them from the same function.
    let local = |i: usize, j: usize| {
        let mut d = [0.0];
        local_distances(a, b, dims, i, j, &mut d);
        d[0]
    };
    // Only the windows are stored: row i holds columns lo(i)..=hi(i) from offsets[i] on
    // (the full n×m matrix was mostly never touched, but filled and paged in all the same).
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0usize);
    for &(lo, hi) in windows {
        offsets.push(offsets[offsets.len() - 1] + hi + 1 - lo);
    }
    let mut band_cost = vec![f64::INFINITY; offsets[n]];
    let cost = |band_cost: &[f64], i: usize, j: usize| {
        let (lo, hi) = windows[i];
        if (lo..=hi).contains(&j) {
            band_cost[offsets[i] + j - lo]
        } else {
            f64::INFINITY
        }
    };
    let widest = windows
        .iter()
        .map(|(lo, hi)| hi + 1 - lo)
        .max()
        .unwrap_or(0);
    let mut scratch = RowScratch {
        local: vec![0.0; widest],
        above: vec![f64::INFINITY; widest + 1],
        from_above: vec![0.0; widest],
        pair: Default::default(),
    };
    let mut i = 0;
    while i < n {
        let (done, rest) = band_cost.split_at_mut(offsets[i]);
        let above = i
            .checked_sub(1)
            .map(|p| (&done[offsets[p]..offsets[i]], windows[p]));
        match above {
            Some(above) if i + 1 < n => {
                let (row0, rest) = rest.split_at_mut(offsets[i + 1] - offsets[i]);
                let row1 = &mut rest[..offsets[i + 2] - offsets[i + 1]];
                let pair = [windows[i], windows[i + 1]];
                dtw_row_pair(a, b, dims, i, pair, above, [row0, row1], &mut scratch);
                i += 2;
            }
            _ => {
                let row = &mut rest[..offsets[i + 1] - offsets[i]];
                dtw_row(a, b, dims, i, windows[i], above, row, &mut scratch);
                i += 1;
            }
        }
    }
    let mut path = Vec::with_capacity(n + m);
    let (mut i, mut j) = (n - 1, m - 1);
    path.push((i, j));
    while i > 0 || j > 0 {
        // Follow the predecessor that produced cost[i][j] (diagonal steps count d twice).
        let d = local(i, j);
        let diag = if i > 0 && j > 0 {
            cost(&band_cost, i - 1, j - 1) + d
        } else {
            f64::INFINITY
        };
        let up = if i > 0 {
            cost(&band_cost, i - 1, j)
        } else {
            f64::INFINITY
        };
        let left = if j > 0 {
            cost(&band_cost, i, j - 1)
        } else {
            f64::INFINITY
        };
        if diag <= up && diag <= left {
            i -= 1;
            j -= 1;
        } else if up <= left {
            i -= 1;
        } else {
            j -= 1;
        }
        path.push((i, j));
    }
    path.reverse();
    (cost(&band_cost, n - 1, m - 1) / (n + m) as f64, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(u: f64) -> [f64; 2] {
        let a = std::f64::consts::TAU * u;
        [a.cos() + 0.3 * u, (2.0 * a).sin()]
    }

    fn stroke(times: &[f64], warp: impl Fn(f64) -> f64) -> Stroke {
        let total = times[times.len() - 1] - times[0];
        let p = times
            .iter()
            .map(|t| curve(warp((t - times[0]) / total)).to_vec())
            .collect();
        Stroke::new(times.to_vec(), p).expect("valid stroke")
    }

    /// The curve sampled every `dt` s, and the same path warped in time (smoothstep) over
    /// `samples.1` samples.
    fn warped_pair(samples: (usize, usize), dt: f64) -> (Stroke, Stroke) {
        let times = |n: usize| (0..n).map(|i| i as f64 * dt).collect::<Vec<f64>>();
        let original = stroke(&times(samples.0), |u| u);
        let warped = stroke(&times(samples.1), |u| u * u * (3.0 - 2.0 * u));
        (original, warped)
    }

    #[test]
    fn dtw_aligns_a_time_warped_copy_back_onto_the_original() {
        // The warped copy is 30 % longer.
        let (original, warped) = warped_pair((200, 260), 0.01);
        let aligned = align(&[&original, &warped], Alignment::Dtw, 0.3);
        // After alignment both demonstrations sit on the same points at the same times.
        let a = &aligned.demos[0];
        let b = &aligned.demos[1];
        assert_eq!(a.t, b.t);
        let worst =
            a.p.chunks(2)
                .zip(b.p.chunks(2))
                .map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1]))
                .fold(0.0, f64::max);
        assert!(worst < 0.05, "largest gap after DTW {worst}");
        // Linear normalisation leaves them far apart in the middle.
        let lin = align(&[&original, &warped], Alignment::Normalize, 0.3);
        let mid = |d: &AlignedDemo, tq: f64| {
            let i = d.t.iter().position(|&t| t >= tq).expect("in range");
            [d.p[2 * i], d.p[2 * i + 1]]
        };
        let (x, y) = (mid(&lin.demos[0], 0.6), mid(&lin.demos[1], 0.6));
        assert!((x[0] - y[0]).hypot(x[1] - y[1]) > 0.2);
        assert!((aligned.duration - 2.29).abs() < 1e-9);
        assert!(a.t.windows(2).all(|w| w[1] > w[0]));
        assert!((a.t[a.t.len() - 1] - aligned.duration).abs() < 1e-9);
    }

    #[test]
    fn normalize_rescales_to_the_mean_duration_and_none_keeps_time() {
        let t1: Vec<f64> = (0..100).map(|i| 5.0 + i as f64 * 0.01).collect();
        let t2: Vec<f64> = (0..300).map(|i| i as f64 * 0.01).collect();
        let (a, b) = (stroke(&t1, |u| u), stroke(&t2, |u| u));
        let n = align(&[&a, &b], Alignment::Normalize, 0.2);
        assert!((n.duration - 1.99).abs() < 1e-12);
        for d in &n.demos {
            assert!(d.t[0].abs() < 1e-12 && (d.t[d.t.len() - 1] - 1.99).abs() < 1e-9);
        }
        let none = align(&[&a, &b], Alignment::None, 0.2);
        assert!((none.demos[0].t[99] - 0.99).abs() < 1e-9);
        assert!((none.demos[1].t[299] - 2.99).abs() < 1e-9);
    }

    #[test]
    fn long_pairs_warped_in_two_passes_find_the_exact_warping() {
        // 1,500 and 1,900 samples: past MULTISCALE_FROM, so warped coarse first.
        let (a, b) = warped_pair((1500, 1900), 0.002);
        let (fa, fb) = (shape_features(&a), shape_features(&b));
        let (distance, path) = dtw(&fa, &fb, 2, 0.2);
        // The exact warping: the whole band at full rate.
        let (n, m) = (1500, 1900);
        let windows = band_windows(n, m, 0.2);
        let (exact, exact_path) = dtw_in_windows(&fa, &fb, 2, &windows);
        assert!(
            (distance - exact).abs() <= 1e-12 * exact,
            "{distance} against {exact}"
        );
        assert_eq!(path, exact_path);
        assert_eq!(path[0], (0, 0));
        assert_eq!(path[path.len() - 1], (n - 1, m - 1));
    }

    /// The DTW recurrence cell by cell over the windows, row after row: what the row and
    /// row-pair passes must give to the bit.
    fn cell_by_cell(
        a: &[f64],
        b: &[f64],
        dims: usize,
        windows: &[(usize, usize)],
    ) -> (f64, Vec<Vec<f64>>) {
        let (n, m) = (a.len() / dims, b.len() / dims);
        let d = |i: usize, j: usize| {
            (0..dims)
                .fold(0.0, |s, c| s + (a[i * dims + c] - b[j * dims + c]).powi(2))
                .sqrt()
        };
        let mut cost = vec![vec![f64::INFINITY; m]; n];
        for i in 0..n {
            let (lo, hi) = windows[i];
            for j in lo..=hi {
                let dij = d(i, j);
                let at = |cost: &Vec<Vec<f64>>, i: Option<usize>, j: Option<usize>| match (i, j) {
                    (Some(i), Some(j)) => cost[i][j],
                    _ => f64::INFINITY,
                };
                let diag = at(&cost, i.checked_sub(1), j.checked_sub(1)) + 2.0 * dij;
                let up = at(&cost, i.checked_sub(1), Some(j)) + dij;
                let left = at(&cost, Some(i), j.checked_sub(1)) + dij;
                cost[i][j] = if i == 0 && j == 0 {
                    dij
                } else {
                    diag.min(up).min(left)
                };
            }
        }
        (cost[n - 1][m - 1] / (n + m) as f64, cost)
    }

    #[test]
    fn rows_warped_in_pairs_give_the_cell_by_cell_costs_to_the_bit() {
        let mut rng = crate::random::Rng::new(11);
        // Odd and even row counts (a last row alone), narrow and full bands, 1 to 3 dims.
        for (n, m) in [(2, 2), (3, 9), (9, 3), (40, 41), (57, 31), (30, 64)] {
            for dims in 1..=3 {
                let a: Vec<f64> = (0..n * dims).map(|_| rng.normal()).collect();
                let b: Vec<f64> = (0..m * dims).map(|_| rng.normal()).collect();
                // Sakoe–Chiba bands, and the windows a coarse pass leaves for the full one.
                let factor = 4;
                let (coarse_a, coarse_b) = (average(&a, dims, factor), average(&b, dims, factor));
                let (_, coarse_path) = dtw(&coarse_a, &coarse_b, dims, 0.2);
                let refined = refined_windows(&coarse_path, factor, n, m);
                let bands =
                    [0.05, 0.2, 1.0].map(|band| (format!("band {band}"), band_windows(n, m, band)));
                for (label, windows) in bands.into_iter().chain([("two-pass".to_string(), refined)])
                {
                    let (distance, path) = dtw_in_windows(&a, &b, dims, &windows);
                    let (expected, cost) = cell_by_cell(&a, &b, dims, &windows);
                    let case = format!("{n}x{m}, {dims} dims, {label}");
                    assert_eq!(distance.to_bits(), expected.to_bits(), "{case}");
                    assert_eq!(path[0], (0, 0), "{case}");
                    assert_eq!(path[path.len() - 1], (n - 1, m - 1), "{case}");
                    // Each step of the path leaves a cell for one whose cost led to it.
                    for pair in path.windows(2) {
                        let ((i0, j0), (i1, j1)) = (pair[0], pair[1]);
                        assert!(
                            i1 - i0 <= 1 && j1 - j0 <= 1 && (i1, j1) != (i0, j0),
                            "{case}"
                        );
                        assert!(cost[i0][j0].is_finite(), "{case}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_medoid_is_the_reference() {
        let t: Vec<f64> = (0..120).map(|i| i as f64 * 0.01).collect();
        let a = stroke(&t, |u| u);
        let b = stroke(&t, |u| u.powf(1.3));
        let c = stroke(&t, |u| u.powf(1.6));
        let aligned = align(&[&a, &c, &b], Alignment::Dtw, 0.3);
        assert_eq!(aligned.reference, Some(2));
    }
}
