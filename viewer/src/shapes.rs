//! Outlines of mixture components in data units (s, m): Gaussian ellipses, and the AcaG's bent
//! principal axis and bent k-σ outlines (acag-spec §5: points at arc length s along the
//! parabola `v = a u² + b` and normal distance d from it, through the inverse arc length),
//! mapped from the fitted space through the mixture's scaling.

use lfd::mixture::parabola::inverse_arc_length;
use lfd::mixture::preprocess::Scaling;
use lfd::skill::{AcagFrame, ComponentReport};

/// The k-σ ellipse of a 2-D Gaussian, `n` points, closed (the first point repeated).
pub fn gaussian_ellipse(
    mean: [f64; 2],
    covariance: [[f64; 2]; 2],
    k: f64,
    n: usize,
) -> Vec<[f64; 2]> {
    let (a, b, c) = (covariance[0][0], covariance[0][1], covariance[1][1]);
    // Eigen-decomposition of the symmetric 2×2 covariance.
    let half_trace = 0.5 * (a + c);
    let radius = (0.25 * (a - c).powi(2) + b * b).sqrt();
    let (l1, l2) = (
        (half_trace + radius).max(0.0),
        (half_trace - radius).max(0.0),
    );
    let angle = 0.5 * (2.0 * b).atan2(a - c);
    let (cos, sin) = (angle.cos(), angle.sin());
    (0..=n)
        .map(|i| {
            let phi = std::f64::consts::TAU * i as f64 / n as f64;
            let (x, y) = (k * l1.sqrt() * phi.cos(), k * l2.sqrt() * phi.sin());
            [mean[0] + cos * x - sin * y, mean[1] + sin * x + cos * y]
        })
        .collect()
}

/// An AcaG as reported in the skill: geometry in the fitted space.
#[derive(Debug, Clone, Copy)]
pub struct AcagShape<'a> {
    /// Local frame.
    pub frame: &'a AcagFrame,
    /// Curvature.
    pub a: f64,
    /// Offset.
    pub b: f64,
    /// Variance of arc length.
    pub sigma1: f64,
    /// Variance of normal distance.
    pub sigma2: f64,
    /// Fitted space → data units.
    pub scaling: &'a Scaling,
}

/// A mixture component's geometry, as the figures and recordings draw it.
#[derive(Debug, Clone, Copy)]
pub enum ComponentShape<'a> {
    /// A conventional Gaussian: mean and covariance in data units.
    Gaussian {
        /// Mean `[t, x]`.
        mean: [f64; 2],
        /// Covariance.
        covariance: [[f64; 2]; 2],
    },
    /// An AcaG.
    Acag(AcagShape<'a>),
}

impl<'a> ComponentShape<'a> {
    /// The geometry of `component`, of a mixture fitted through `scaling`.
    pub fn of(component: &'a ComponentReport, scaling: &'a Scaling) -> Self {
        match component {
            ComponentReport::Gaussian {
                mean, covariance, ..
            } => ComponentShape::Gaussian {
                mean: *mean,
                covariance: *covariance,
            },
            ComponentReport::Acag {
                frame,
                a,
                b,
                sigma1,
                sigma2,
                ..
            } => ComponentShape::Acag(AcagShape {
                frame,
                a: *a,
                b: *b,
                sigma1: *sigma1,
                sigma2: *sigma2,
                scaling,
            }),
        }
    }
}

impl AcagShape<'_> {
    /// The point at arc length `s` and normal offset `d` (fitted space), in data units.
    pub fn tube_point(&self, s: f64, d: f64) -> [f64; 2] {
        let (a, q, origin) = (self.a, self.frame.axes, self.frame.origin);
        let u = inverse_arc_length(a, s);
        let v = a * u * u + self.b;
        let w = (1.0 + 4.0 * a * a * u * u).sqrt();
        let (nu, nv) = (-2.0 * a * u / w, 1.0 / w);
        let (lu, lv) = (u + d * nu, v + d * nv);
        // ξ = T + Qᵀ y: the rows of Q are the local axes in fitted space.
        let z = [
            origin[0] + q[0][0] * lu + q[1][0] * lv,
            origin[1] + q[0][1] * lu + q[1][1] * lv,
        ];
        self.scaling.from_z(z)
    }

    /// The bent principal axis from −k√Σ1 to +k√Σ1 of arc length.
    pub fn axis(&self, k: f64, n: usize) -> Vec<[f64; 2]> {
        let half = k * self.sigma1.sqrt();
        (0..=n)
            .map(|i| self.tube_point(-half + 2.0 * half * i as f64 / n as f64, 0.0))
            .collect()
    }

    /// The bent k-σ outline: along the axis at +k√Σ2, back at −k√Σ2, closed.
    pub fn outline(&self, k: f64, n: usize) -> Vec<[f64; 2]> {
        let half = k * self.sigma1.sqrt();
        let offset = k * self.sigma2.sqrt();
        let s = |i: usize| -half + 2.0 * half * i as f64 / n as f64;
        let mut points: Vec<[f64; 2]> = (0..=n).map(|i| self.tube_point(s(i), offset)).collect();
        points.extend((0..=n).rev().map(|i| self.tube_point(s(i), -offset)));
        points.push(points[0]);
        points
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipse_has_the_covariance_axes() {
        let points = gaussian_ellipse([1.0, 2.0], [[4.0, 0.0], [0.0, 1.0]], 1.0, 4);
        assert!((points[0][0] - 3.0).abs() < 1e-12 && (points[0][1] - 2.0).abs() < 1e-12);
        assert!((points[1][1] - 3.0).abs() < 1e-12);
        assert_eq!(points.len(), 5);
    }

    /// The identity frame and scaling: fitted space is data space.
    fn unit_frame_and_scaling() -> (AcagFrame, Scaling) {
        let frame = AcagFrame {
            origin: [0.0, 0.0],
            axes: [[1.0, 0.0], [0.0, 1.0]],
        };
        let scaling = Scaling {
            t_mean: 0.0,
            t_std: 1.0,
            x_mean: 0.0,
            x_std: 1.0,
            time_stretch: 1.0,
        };
        (frame, scaling)
    }

    #[test]
    fn a_straight_acag_outline_is_a_rectangle_around_its_axis() {
        let (frame, scaling) = unit_frame_and_scaling();
        let shape = AcagShape {
            frame: &frame,
            a: 1e-12,
            b: 0.0,
            sigma1: 4.0,
            sigma2: 1.0,
            scaling: &scaling,
        };
        let axis = shape.axis(1.0, 2);
        assert!((axis[0][0] + 2.0).abs() < 1e-9 && (axis[2][0] - 2.0).abs() < 1e-9);
        let outline = shape.outline(2.0, 2);
        assert!(outline.iter().all(|p| (p[1].abs() - 2.0).abs() < 1e-9));
    }

    #[test]
    fn a_bent_acag_axis_follows_the_parabola() {
        let (frame, scaling) = unit_frame_and_scaling();
        let shape = AcagShape {
            frame: &frame,
            a: 0.5,
            b: 0.1,
            sigma1: 1.0,
            sigma2: 0.01,
            scaling: &scaling,
        };
        for p in shape.axis(2.0, 10) {
            assert!((p[1] - (0.5 * p[0] * p[0] + 0.1)).abs() < 1e-9);
        }
    }
}
