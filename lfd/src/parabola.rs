//! Geometry of the parabola axis `v = a u² + b` of an AcaG in its local frame: foot points
//! (acag-spec §4), arc length and its inverse, signed distance (acag-spec §5).

use std::f64::consts::PI;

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

/// The single foot point when `c1 = 1 − 2a(v0 − b) > 0` (the cubic is then increasing, so
/// there is exactly one root), by Newton's method from the smaller of the two bounds
/// `|u| ≤ |u0|/c1` and `|u| ≤ cbrt(|u0|/(2a²))`. On the root's side of 0 the cubic is convex
/// (u0 > 0) or concave (u0 < 0), so from either bound Newton descends monotonically onto
/// the root, never crossing it: a few multiplications instead of the closed form's
/// `asinh` and `sinh`.
#[inline]
fn single_foot_point(a: f64, c1: f64, u0: f64) -> f64 {
    let a2x2 = 2.0 * a * a;
    let linear = u0.abs() / c1;
    // The cube root only when it is the smaller bound.
    let bound = if a2x2 * linear * linear * linear <= u0.abs() {
        linear
    } else {
        (u0.abs() / a2x2).cbrt()
    };
    let mut u = bound.copysign(u0);
    for _ in 0..60 {
        let f = a2x2 * u * u * u + c1 * u - u0;
        let df = 3.0 * a2x2 * u * u + c1;
        let step = f / df;
        // Monotone convergence: a step that does not shrink |u| means we have arrived.
        if !(step * u > 0.0) || step.abs() <= 1e-16 * u.abs() {
            if step * u > 0.0 {
                u -= step;
            }
            break;
        }
        u -= step;
    }
    u
}

/// The foot point nearest to `(u0, v0)` (ties, on the medial axis, go to the smaller u).
pub fn nearest_foot_point(a: f64, b: f64, u0: f64, v0: f64) -> f64 {
    let c1 = 1.0 - 2.0 * a * (v0 - b);
    if a.abs() < STRAIGHT_A {
        return u0 / c1;
    }
    if c1 > 0.0 {
        return single_foot_point(a, c1, u0);
    }
    let roots = foot_points(a, b, u0, v0);
    let mut best = roots.as_slice()[0];
    let mut best_d = f64::INFINITY;
    for &u in roots.as_slice() {
        let d = (u - u0).powi(2) + (a * u * u + b - v0).powi(2);
        if d < best_d || (d == best_d && u < best) {
            best = u;
            best_d = d;
        }
    }
    best
}

/// Signed arc length from the vertex to `u` along `v = a u² + b` (acag-spec §5):
/// `(u/2)(sqrt(1 + Z²) + asinh(Z)/Z)`, `Z = 2|a|u`, with no division by |a|.
#[inline]
pub fn arc_length(a: f64, u: f64) -> f64 {
    let z = 2.0 * a.abs() * u;
    let z2 = z * z;
    // Beyond |Z| = 1e-3, ln(|Z| + sqrt(1 + Z²)) loses at most ~1e-13 relative (the
    // argument is at least 1.001), far inside what arc lengths need, and `ln` is cheaper
    // than `ln_1p`; below it the series is exact to rounding.
    let g = if z.abs() < 1e-3 {
        1.0 - z2 / 6.0 + 3.0 * z2 * z2 / 40.0
    } else {
        (z.abs() + (1.0 + z2).sqrt()).ln() / z.abs()
    };
    0.5 * u * ((1.0 + z2).sqrt() + g)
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
#[inline]
pub fn tube_coordinates(a: f64, b: f64, u: f64, u0: f64, v0: f64) -> (f64, f64) {
    let w = (1.0 + 4.0 * a * a * u * u).sqrt();
    let d = (-2.0 * a * u * (u0 - u) + (v0 - a * u * u - b)) / w;
    (arc_length(a, u), d)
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
