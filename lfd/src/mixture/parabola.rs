//! Geometry of the parabola axis `v = a u² + b` of an AcaG in its local frame: foot points
//! (acag-spec §4), arc length and its inverse, signed distance (acag-spec §5).

use std::f64::consts::PI;

use crate::runtime::fastmath::{ln_at_least_one, rough_cbrt};
use crate::runtime::vectorised::vectorised;

/// Below this |a| (in units of the data scale, which is 1 after preprocessing) the axis is
/// treated as a straight line (acag-spec §11.4).
pub const STRAIGHT_A: f64 = 1e-12;

/// The real roots of the foot-point cubic `2a²u³ + (1 − 2a(v0 − b))u − u0 = 0`, at most 3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootRoots {
    roots: [f64; 3],
    count: usize,
}

impl FootRoots {
    /// The roots found.
    pub fn as_slice(&self) -> &[f64] {
        &self.roots[..self.count]
    }
}

/// `f(u)` of the foot-point cubic and its derivative.
#[inline]
fn cubic(a: f64, c1: f64, u0: f64, u: f64) -> (f64, f64) {
    let a2 = a * a;
    (2.0 * a2 * u * u * u + c1 * u - u0, 6.0 * a2 * u * u + c1)
}

/// Up to three guarded Newton steps: a step is taken only when it reduces |f|.
#[inline]
fn polish(a: f64, c1: f64, u0: f64, mut u: f64) -> f64 {
    for _ in 0..3 {
        let (f, df) = cubic(a, c1, u0, u);
        if f == 0.0 || df == 0.0 || !df.is_finite() {
            break;
        }
        let next = u - f / df;
        if !next.is_finite() || cubic(a, c1, u0, next).0.abs() >= f.abs() {
            break;
        }
        u = next;
    }
    u
}

/// All real foot points of the local point `(u0, v0)` on `v = a u² + b`: the robust closed
/// form of acag-spec §4 (hyperbolic or trigonometric, never the cancelling Cardano sum),
/// polished by guarded Newton steps.
pub fn foot_points(a: f64, b: f64, u0: f64, v0: f64) -> FootRoots {
    let c1 = 1.0 - 2.0 * a * (v0 - b);
    let mut out = FootRoots {
        roots: [0.0; 3],
        count: 1,
    };
    if a.abs() < STRAIGHT_A {
        out.roots[0] = u0 / c1;
        return out;
    }
    let a2x2 = 2.0 * a * a;
    let p = c1 / a2x2;
    let q = -u0 / a2x2;
    if p > 0.0 {
        let r = (p / 3.0).sqrt();
        let arg = (1.5 * q / p) / r;
        out.roots[0] = -2.0 * r * (arg.asinh() / 3.0).sinh();
    } else if p == 0.0 {
        out.roots[0] = (-q).cbrt();
    } else {
        let r = (-p / 3.0).sqrt();
        let arg = (1.5 * q / p) / r;
        if 4.0 * p * p * p + 27.0 * q * q < 0.0 {
            let phi = arg.clamp(-1.0, 1.0).acos() / 3.0;
            for k in 0..3 {
                out.roots[k] = 2.0 * r * (phi - 2.0 * PI * k as f64 / 3.0).cos();
            }
            out.count = 3;
        } else {
            out.roots[0] = -2.0 * q.signum() * r * (arg.abs().acosh() / 3.0).cosh();
        }
    }
    for u in &mut out.roots[..out.count] {
        *u = polish(a, c1, u0, *u);
    }
    out
}

/// The nearest foot point as the outermost root of the foot-point cubic on `u0`'s side,
/// without branches, so that a loop over points vectorises.
///
/// Mirrored to `u0 ≥ 0` (`v = |u0|`, `A = 2a²`), `f(u) = A u³ + c1 u − v`. Any point of the
/// parabola with `u < 0` is farther from the point than its mirror image, so the nearest
/// foot point is the one positive root, which lies on `[S, ∞)` with `S = sqrt(max(−c1, 0)/A)`
/// (`f(S) = −v ≤ 0`; for `c1 < 0` the cubic's local minimum at `S/√3` is negative too).
/// There `f` is convex and rises with slope at least `f'(S) = c1 + 3AS² = |c1|`·(1 or 2),
/// so the root is simple and bounded by `S + v/f'(S)` (the tangent at S) and by
/// `S + cbrt(v/A)`. Three Halley steps (four for `c1 < 0`) from the smaller bound (the cube root taken roughly,
/// from its bits) reach rounding level: the start is within a factor 2 of the root's
/// offset from S and Halley converges cubically (unit tests sweep 40 decades of the problem's
/// shape parameter on both signs of `c1` against bisection). The Halley denominator
/// `2f'² − f f''` is `12A²u⁴ + 6A c1 u² + 2c1² + 6Auv`, positive for `u, v ≥ 0` whatever the
/// sign of `c1` (as a quadratic in `Au²` its discriminant is negative): no step divides by
/// zero (but when all underflows). Ties (`u0 = 0` with two nearest points, acag-spec §4)
/// go to the negative root.
#[inline(always)]
fn outer_foot_point(a2x2: f64, c1: f64, u0: f64) -> f64 {
    let v = u0.abs();
    let mut u = outer_root_three_steps(a2x2, c1, v);
    if c1 < 0.0 {
        u = halley_step(a2x2, c1, v, u);
    }
    signed_foot_point(u, u0)
}

vectorised! {
    /// [`outer_root_three_steps`] of every local point (a function of its own, so that its
    /// loop is compiled, and vectorised, on its own).
    #[inline(never)]
    fn outer_roots(a2x2: f64, a: f64, b: f64, local: &[[f64; 2]], roots: &mut [f64]) {
        for (r, &[u0, v0]) in roots.iter_mut().zip(local) {
            *r = outer_root_three_steps(a2x2, 1.0 - 2.0 * a * (v0 - b), u0.abs());
        }
    }
}

/// The mirrored root `u ≥ 0` after three Halley steps: at rounding level for `c1 ≥ 0`;
/// `c1 < 0` (points beyond the centre of curvature, a few per cent of them) needs a fourth.
#[inline(always)]
fn outer_root_three_steps(a2x2: f64, c1: f64, v: f64) -> f64 {
    let base = ((-c1).max(0.0) / a2x2).sqrt();
    let slope = c1 + 3.0 * a2x2 * base * base;
    // v/slope is NaN for v = slope = 0 (c1 = 0 at u0 = 0); `min` then takes the other.
    let mut u = base + (v / slope).min(rough_cbrt(v / a2x2));
    for _ in 0..3 {
        u = halley_step(a2x2, c1, v, u);
    }
    u
}

/// One Halley step on `A u³ + c1 u − v`.
#[inline(always)]
fn halley_step(a2x2: f64, c1: f64, v: f64, u: f64) -> f64 {
    let a2u2 = a2x2 * u * u;
    let f = (a2u2 + c1) * u - v;
    let df = 3.0 * a2u2 + c1;
    let ddf = 6.0 * a2x2 * u;
    // Zero only when everything underflows (u0 and c1 both ~0): then u is the root.
    let denominator = 2.0 * df * df - f * ddf;
    u - if denominator > 0.0 {
        2.0 * f * df / denominator
    } else {
        0.0
    }
}

/// The mirrored root back on `u0`'s side (ties at `u0 = 0` to the negative side).
#[inline(always)]
fn signed_foot_point(u: f64, u0: f64) -> f64 {
    if u0 > 0.0 { u } else { -u }
}

/// Tube coordinates `(s, d)` of the nearest foot point of every local point `(u0, v0)`:
/// the values [`nearest_foot_point`] and [`tube_coordinates`] give point by point (the same
/// arithmetic), in one pass that the compiler vectorises.
pub fn tube_coordinates_many(a: f64, b: f64, local: &[[f64; 2]], out: &mut [(f64, f64)]) {
    if a.abs() < STRAIGHT_A {
        for (o, &[u0, v0]) in out.iter_mut().zip(local) {
            *o = tube_coordinates(a, b, nearest_foot_point(a, b, u0, v0), u0, v0);
        }
        return;
    }
    let a2x2 = 2.0 * a * a;
    let c1 = |v0: f64| 1.0 - 2.0 * a * (v0 - b);
    ROOTS.with_borrow_mut(|roots| {
        let roots = scratch(roots, local.len(), 0.0);
        // Three passes, so that the rare fourth Halley step does not slow the common case.
        outer_roots(a2x2, a, b, local, roots);
        for (u, &[u0, v0]) in roots.iter_mut().zip(local) {
            let c1 = c1(v0);
            if c1 < 0.0 {
                *u = halley_step(a2x2, c1, u0.abs(), *u);
            }
        }
        tube_coordinates_at(a, b, local, roots, out);
    });
}

thread_local! {
    /// The mirrored roots of [`tube_coordinates_many`], kept between calls: EM projects
    /// every point onto every AcaG in each iteration, and allocating and zeroing a fresh
    /// buffer each time showed in profiles (about 1 % of a learn).
    static ROOTS: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The first `len` elements of a buffer kept between calls, grown with `fill` when too
/// short. What they hold on return is left over from the last call: the caller overwrites
/// them before reading.
pub(crate) fn scratch<T: Copy>(buffer: &mut Vec<T>, len: usize, fill: T) -> &mut [T] {
    if buffer.len() < len {
        buffer.resize(len, fill);
    }
    &mut buffer[..len]
}

vectorised! {
    /// [`tube_coordinates`] of every local point from its mirrored root (out of line, so
    /// that its loop is vectorised on its own).
    #[inline(never)]
    fn tube_coordinates_at(
        a: f64,
        b: f64,
        local: &[[f64; 2]],
        roots: &[f64],
        out: &mut [(f64, f64)],
    ) {
        for ((o, &[u0, v0]), &u) in out.iter_mut().zip(local).zip(roots) {
            *o = tube_coordinates(a, b, signed_foot_point(u, u0), u0, v0);
        }
    }
}

/// The foot point nearest to `(u0, v0)` (acag-spec §4; ties, on the medial axis, go to the
/// smaller u). [`foot_points`] gives all of them.
pub fn nearest_foot_point(a: f64, b: f64, u0: f64, v0: f64) -> f64 {
    let c1 = 1.0 - 2.0 * a * (v0 - b);
    if a.abs() < STRAIGHT_A {
        return u0 / c1;
    }
    outer_foot_point(2.0 * a * a, c1, u0)
}

/// Signed arc length from the vertex to `u` along `v = a u² + b` (acag-spec §5):
/// `(u/2)(sqrt(1 + Z²) + asinh(Z)/Z)`, `Z = 2|a|u`, with no division by |a|.
#[inline]
pub fn arc_length(a: f64, u: f64) -> f64 {
    let z = (2.0 * a * u).abs();
    arc_length_from(u, z, (1.0 + z * z).sqrt())
}

/// [`arc_length`] from `z = |2au|` and `w = sqrt(1 + z²)`.
#[inline(always)]
fn arc_length_from(u: f64, z: f64, w: f64) -> f64 {
    let z2 = z * z;
    // Beyond |Z| = 1e-3, ln(|Z| + sqrt(1 + Z²)) loses at most ~1e-13 relative (the argument
    // is at least 1.001), far inside what arc lengths need; below it the series is exact to
    // rounding. Both are computed and one is selected, so that loops over points vectorise.
    let series = 1.0 - z2 / 6.0 + 3.0 * z2 * z2 / 40.0;
    let log_form = ln_at_least_one(z + w) / z;
    let g = if z < 1e-3 { series } else { log_form };
    0.5 * u * (w + g)
}

/// The `u` whose arc length from the vertex is `s`: Newton on `s(u) − s` from `u = s`
/// (acag-spec §5; monotone convergence since |u| ≤ |s|).
pub fn inverse_arc_length(a: f64, s: f64) -> f64 {
    let mut u = s;
    for _ in 0..100 {
        let step = (arc_length(a, u) - s) / (1.0 + 4.0 * a * a * u * u).sqrt();
        u -= step;
        if step.abs() <= 1e-14 * u.abs().max(1.0) {
            break;
        }
    }
    u
}

/// Arc length `s` and signed normal distance `d` of the local point `(u0, v0)` from its
/// foot point `u` (acag-spec §5; `d > 0` on the side the normal at the vertex points to).
#[inline(always)]
pub fn tube_coordinates(a: f64, b: f64, u: f64, u0: f64, v0: f64) -> (f64, f64) {
    let z = (2.0 * a * u).abs();
    let w = (1.0 + z * z).sqrt();
    let d = (-2.0 * a * u * (u0 - u) + (v0 - a * u * u - b)) / w;
    (arc_length_from(u, z, w), d)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::Rng;

    #[test]
    fn roots_satisfy_the_cubic_and_the_nearest_is_the_closest_point() {
        // acag-spec §12 item 1.
        let mut rng = Rng::new(5);
        for case in 0..3000 {
            let a = (if rng.uniform() < 0.5 { -1.0 } else { 1.0 })
                * 10f64.powf(-6.0 + 7.0 * rng.uniform());
            let (b, u0, v0) = (3.0 * rng.normal(), 3.0 * rng.normal(), 3.0 * rng.normal());
            let roots = foot_points(a, b, u0, v0);
            let c1 = 1.0 - 2.0 * a * (v0 - b);
            let scale = 1.0 + u0.abs() + (a * a * u0.abs().powi(3)).abs();
            for &u in roots.as_slice() {
                let (f, _) = cubic(a, c1, u0, u);
                assert!(
                    f.abs() <= 1e-12 * scale.max(2.0 * a * a * u.abs().powi(3)),
                    "case {case}: f({u}) = {f}"
                );
            }
            let three = 2.0 * c1.powi(3) + 27.0 * a * a * u0 * u0 < 0.0;
            assert_eq!(
                roots.as_slice().len() == 3,
                three,
                "case {case}: root count"
            );
            // Dense search for the closest point of the parabola.
            let nearest = nearest_foot_point(a, b, u0, v0);
            let dist = |u: f64| (u - u0).powi(2) + (a * u * u + b - v0).powi(2);
            let span = 2.0 * (u0.abs() + (v0 - b).abs().sqrt() / a.abs().sqrt().max(1e-3) + 1.0);
            let mut best = f64::INFINITY;
            let steps = 20_000;
            let mut u_best = 0.0;
            for i in 0..=steps {
                let u = -span + 2.0 * span * i as f64 / steps as f64;
                if dist(u) < best {
                    best = dist(u);
                    u_best = u;
                }
            }
            // Refine the grid minimum locally.
            let mut h = 2.0 * span / steps as f64;
            for _ in 0..60 {
                for cand in [u_best - h, u_best + h] {
                    if dist(cand) < dist(u_best) {
                        u_best = cand;
                    }
                }
                h *= 0.7;
            }
            assert!(
                dist(nearest) <= dist(u_best) * (1.0 + 1e-9) + 1e-18,
                "case {case}: nearest {nearest} vs grid {u_best}"
            );
        }
    }

    /// The positive root of `A u³ + c u − v` (v > 0) by bisection to adjacent floats.
    fn bisected_root(a2x2: f64, c1: f64, v: f64) -> f64 {
        let base = ((-c1).max(0.0) / a2x2).sqrt();
        let f = |u: f64| a2x2 * u * u * u + c1 * u - v;
        let (mut lo, mut hi) = (base, base + (v / a2x2).cbrt() * 1.01);
        loop {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                return if f(hi).abs() < f(lo).abs() { hi } else { lo };
            }
            if f(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
    }

    #[test]
    fn halley_steps_reach_the_outer_root() {
        // With c1 > 0 the root depends on one shape parameter k = 2a²u0²/c1³ (u = (u0/c1)·y
        // with y + k y³ = 1), with c1 < 0 on k = 2a²u0²/|c1|³ likewise: sweep 40 decades of
        // it on both signs, at several scales of u0 and |c1|.
        let mut worst: f64 = 0.0;
        for i in 0..=4000 {
            let k = 10f64.powf(-20.0 + 40.0 * i as f64 / 4000.0);
            for (c1, u0) in [
                (1.0f64, 1.0f64),
                (1e-3, -2.5),
                (7.0, 1e-6),
                (0.3, -40.0),
                (-1.0, 1.0),
                (-1e-3, -2.5),
                (-7.0, 1e-6),
                (-0.3, -40.0),
            ] {
                let a2x2 = k * c1.abs().powi(3) / (u0 * u0);
                let u = outer_foot_point(a2x2, c1, u0);
                let reference = bisected_root(a2x2, c1, u0.abs()).copysign(u0);
                worst = worst.max(((u - reference) / reference).abs());
            }
        }
        assert!(worst <= 1e-15, "worst relative error {worst:e}");
        assert_eq!(outer_foot_point(2.0, 1.0, 0.0), 0.0);
        assert_eq!(outer_foot_point(2.0, 0.0, 0.0), 0.0);
        // On the medial axis the tie goes to the negative root.
        assert!((outer_foot_point(2.0, -8.0, 0.0) + 2.0).abs() < 1e-15);
    }

    #[test]
    fn many_points_at_once_match_one_at_a_time() {
        let mut rng = Rng::new(17);
        // Lengths that fall and rise, so that the kept root buffer is reused with values of
        // an earlier, longer call still in it.
        for (a, len) in [
            (0.0, 997),
            (1e-13, 5),
            (0.02, 997),
            (-0.7, 300),
            (3.0, 1),
            (3.0, 64),
        ] {
            let b = 0.3;
            let local: Vec<[f64; 2]> = (0..len)
                .map(|_| [3.0 * rng.normal(), 3.0 * rng.normal()])
                .collect();
            let mut many = vec![(0.0, 0.0); local.len()];
            tube_coordinates_many(a, b, &local, &mut many);
            for (&[u0, v0], &got) in local.iter().zip(&many) {
                let one = tube_coordinates(a, b, nearest_foot_point(a, b, u0, v0), u0, v0);
                assert_eq!(got, one, "a = {a}, point ({u0}, {v0})");
            }
        }
    }

    #[test]
    fn the_specs_three_root_example() {
        let roots = foot_points(1.0, 0.0, 5.0, 10.0);
        let mut r: Vec<f64> = roots.as_slice().to_vec();
        r.sort_by(f64::total_cmp);
        assert_eq!(r.len(), 3);
        for (x, y) in r.iter().zip([-2.95, -0.27, 3.21]) {
            assert!((x - y).abs() < 0.01, "{x} vs {y}");
        }
        assert!((nearest_foot_point(1.0, 0.0, 5.0, 10.0) - 3.21).abs() < 0.01);
    }

    fn quadrature(a: f64, u: f64) -> f64 {
        // Adaptive Simpson on sqrt(1 + 4a²x²).
        fn simpson(
            f: &dyn Fn(f64) -> f64,
            lo: f64,
            hi: f64,
            whole: f64,
            tol: f64,
            depth: u32,
        ) -> f64 {
            let mid = 0.5 * (lo + hi);
            let left = (mid - lo) / 6.0 * (f(lo) + 4.0 * f(0.5 * (lo + mid)) + f(mid));
            let right = (hi - mid) / 6.0 * (f(mid) + 4.0 * f(0.5 * (mid + hi)) + f(hi));
            if depth == 0 || (left + right - whole).abs() <= 15.0 * tol {
                return left + right + (left + right - whole) / 15.0;
            }
            simpson(f, lo, mid, left, tol / 2.0, depth - 1)
                + simpson(f, mid, hi, right, tol / 2.0, depth - 1)
        }
        let f = |x: f64| (1.0 + 4.0 * a * a * x * x).sqrt();
        let whole = u / 6.0 * (f(0.0) + 4.0 * f(0.5 * u) + f(u));
        simpson(&f, 0.0, u, whole, 1e-14, 40)
    }

    #[test]
    fn arc_length_matches_quadrature_and_inverts() {
        // acag-spec §12 item 2.
        for a in [1e-9, 1e-3, 0.5, -2.0, 7.0] {
            for u in [-3.0, -0.1, 0.0, 0.7, 2.5] {
                let s = arc_length(a, u);
                let q = quadrature(a, u);
                assert!(
                    (s - q).abs() <= 1e-9 * q.abs().max(1e-300),
                    "a = {a}, u = {u}: {s} vs {q}"
                );
                assert!(
                    (inverse_arc_length(a, s) - u).abs() <= 1e-10,
                    "a = {a}, u = {u}"
                );
            }
        }
        for u in [-3.0, 0.0, 1.5] {
            assert_eq!(arc_length(0.0, u), u);
        }
    }

    #[test]
    fn signed_distance_is_positive_on_the_vertex_normal_side() {
        let (s, d) = tube_coordinates(0.5, 1.0, 0.0, 0.0, 1.3);
        assert_eq!(s, 0.0);
        assert!((d - 0.3).abs() < 1e-15);
        let u = nearest_foot_point(0.5, 1.0, 1.0, 1.0);
        let (_, d) = tube_coordinates(0.5, 1.0, u, 1.0, 1.0);
        assert!(d < 0.0);
    }

    proptest::proptest! {
        #[test]
        fn geometry_never_gives_nan(a in -50.0f64..50.0, b in -10.0f64..10.0, u0 in -100.0f64..100.0, v0 in -100.0f64..100.0) {
            let roots = foot_points(a, b, u0, v0);
            let c1 = 1.0 - 2.0 * a * (v0 - b);
            for &u in roots.as_slice() {
                proptest::prop_assert!(u.is_finite());
                let (f, _) = cubic(a, c1, u0, u);
                let scale = 1.0 + u0.abs() + c1.abs() * u.abs() + 2.0 * a * a * u.abs().powi(3);
                proptest::prop_assert!(f.abs() <= 1e-10 * scale, "f = {}", f);
            }
            let u = nearest_foot_point(a, b, u0, v0);
            let (s, d) = tube_coordinates(a, b, u, u0, v0);
            proptest::prop_assert!(s.is_finite() && d.is_finite());
            let back = inverse_arc_length(a, s);
            proptest::prop_assert!((back - u).abs() <= 1e-8 * u.abs().max(1.0));
        }
    }
}
