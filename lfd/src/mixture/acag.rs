//! The active curve axis Gaussian (AcaG): a Gaussian bent along a parabola (acag-spec §3, §6,
//! §8.3, §9.2–9.5). In its local frame `y = Q(ξ − T)` the axis is `v = a u² + b`; a point is
//! described by the arc length `s` from the vertex to its nearest foot point and its signed
//! distance `d` from the axis, with `s ~ N(0, Σ1)` and `d ~ N(0, Σ2)` independent.

use serde::{Deserialize, Serialize};

use crate::mixture::gaussian::{Conditional, Moments, weighted_moments};
use crate::mixture::parabola::{
    arc_length, foot_points, inverse_arc_length, nearest_foot_point, scratch, tube_coordinates,
    tube_coordinates_many,
};

thread_local! {
    /// The local coordinates and tube coordinates of [`AcaG::project_into`] and of the GMR
    /// quadrature, kept between calls (projection runs for every AcaG in every EM
    /// iteration; fresh zeroed buffers each time showed in profiles, about 2 % of a learn).
    static PROJECTION: std::cell::RefCell<ProjectionBuffers> =
        const { std::cell::RefCell::new((Vec::new(), Vec::new())) };
}

/// Points in an AcaG's local frame, and their tube coordinates `(s, d)`.
type ProjectionBuffers = (Vec<[f64; 2]>, Vec<(f64, f64)>);

const LOG_TAU: f64 = 1.837_877_066_409_345_5; // ln(2π)

/// Responsibilities at or below this are left out of the AcaG's weighted sums (and their
/// points are not projected onto the axis): against a live component's total weight of at
/// least 3, even a million such points change a variance by less than 1e-6 of itself.
pub const NEGLIGIBLE_WEIGHT: f64 = 1e-12;

/// How the AcaG density treats several foot points (acag-spec §6.1–6.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DensityMode {
    /// Nearest foot point only (the default: integrates to 1 for tubes thin against their
    /// curvature).
    #[default]
    Nearest,
    /// The paper's sum over all foot points (integrates to `E|1 − κd| ≥ 1`).
    Sum,
}

/// Which test decides between an AcaG and a straight Gaussian (acag-spec §3.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum CurvatureTest {
    /// AcaG iff `|a|·sqrt(λ1) ≥ epsilon` (scale-free; default ε = 0.05).
    ScaleFree {
        /// ε_rel.
        epsilon: f64,
    },
    /// The paper's AcaG iff `|a| ≥ epsilon` (raw units; ε = 1e-3 in the reference code).
    Raw {
        /// ε.
        epsilon: f64,
    },
    /// AcaG iff its log-likelihood gain over the Gaussian beats the BIC penalty of its
    /// extra parameter: `(W/2) ln(det S / (Σ1 Σ2)) > ½ ln N`.
    Bic,
}

impl CurvatureTest {
    /// Whether the test reads the fitted variances (else the frame and curvature decide).
    pub fn needs_variances(self) -> bool {
        matches!(self, CurvatureTest::Bic)
    }
}

impl Default for CurvatureTest {
    fn default() -> Self {
        CurvatureTest::ScaleFree { epsilon: 0.05 }
    }
}

/// GMR treatment of AcaG components (acag-spec §9.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GmrMode {
    /// Tangent Gaussian at the crossing, exact quadrature where the time line misses the
    /// axis or crosses it nearly tangentially, blended in between (the default).
    #[default]
    Tangent,
    /// Exact 1-D quadrature for every AcaG (oracle; slower).
    Exact,
    /// The paper's reading (axis point as mean, `α N(s;0,Σ1)/sqrt(2πΣ2)` as weight, misses
    /// dropped); for comparison only.
    PaperLiteral,
}

/// A fitted AcaG (in the space the mixture is fitted in).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AcaG {
    /// Frame origin T (the weighted mean).
    pub origin: [f64; 2],
    /// Frame rows: e1 (major direction, forward in time) and e2 = e1 rotated +90°.
    pub axes: [[f64; 2]; 2],
    /// Curvature coefficient a of `v = a u² + b`.
    pub a: f64,
    /// Offset b of `v = a u² + b` (the vertex is at local (0, b)).
    pub b: f64,
    /// Variance of the arc length, Σ1.
    pub var_arc: f64,
    /// Variance of the normal distance, Σ2.
    pub var_normal: f64,
    /// Eigenvalues of the weighted scatter (λ1 ≥ λ2), kept for the curvature test and the
    /// turning-point warning.
    pub lambda: [f64; 2],
    log_normaliser: f64,
}

/// Weighted sums over points of their tube coordinates under one axis: all that the
/// nearest-foot-point log-likelihood and the variance update need (acag-spec §6.1, §8.3).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TubeMoments {
    /// `W = Σ w` over the points of weight above [`NEGLIGIBLE_WEIGHT`].
    pub weight: f64,
    /// `Σ w s²`.
    pub arc: f64,
    /// `Σ w d²`.
    pub normal: f64,
}

/// Weighted PCA frame (acag-spec §3.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Weighted mean T.
    pub origin: [f64; 2],
    /// Rows e1, e2 with det = +1 and `e1[0] ≥ 0`.
    pub axes: [[f64; 2]; 2],
    /// λ1 ≥ λ2.
    pub lambda: [f64; 2],
    /// Total weight W.
    pub weight: f64,
    /// The weighted scatter's determinant.
    pub det: f64,
}

impl Frame {
    /// The weighted PCA frame, or `None` when the weights vanish or the scatter is isotropic
    /// (direction undefined).
    pub fn fit(points: &[[f64; 2]], weights: &[f64]) -> Option<Frame> {
        Frame::from_moments(&weighted_moments(points, weights)?)
    }

    /// [`Frame::fit`] from the points' [`weighted_moments`].
    pub fn from_moments(moments: &Moments) -> Option<Frame> {
        let (weight, origin, s) = *moments;
        let theta = 0.5 * (2.0 * s.tx).atan2(s.tt - s.xx);
        let (mut e1, mut e2) = ([theta.cos(), theta.sin()], [-theta.sin(), theta.cos()]);
        if e1[0] < 0.0 || (e1[0] == 0.0 && e1[1] < 0.0) {
            e1 = [-e1[0], -e1[1]];
            e2 = [-e2[0], -e2[1]];
        }
        let tr = s.tt + s.xx;
        let det = s.det();
        let root = (0.25 * tr * tr - det).max(0.0).sqrt();
        let lambda = [0.5 * tr + root, 0.5 * tr - root];
        if !(lambda[0] - lambda[1] > 1e-9 * (lambda[0] + lambda[1])) {
            return None;
        }
        Some(Frame {
            origin,
            axes: [e1, e2],
            lambda,
            weight,
            det,
        })
    }

    /// Local coordinates `Q(ξ − T)`.
    #[inline]
    pub fn local(&self, p: &[f64; 2]) -> (f64, f64) {
        local_coordinates(&self.origin, &self.axes, p)
    }
}

/// `Q(ξ − T)` for a frame with origin T and rows Q.
#[inline]
fn local_coordinates(origin: &[f64; 2], axes: &[[f64; 2]; 2], p: &[f64; 2]) -> (f64, f64) {
    let (dt, dx) = (p[0] - origin[0], p[1] - origin[1]);
    (
        axes[0][0] * dt + axes[0][1] * dx,
        axes[1][0] * dt + axes[1][1] * dx,
    )
}

/// Weighted least squares of `v = a u² + b` in a frame (acag-spec §3.2); `None` when the
/// design is degenerate.
pub fn fit_parabola(frame: &Frame, points: &[[f64; 2]], weights: &[f64]) -> Option<(f64, f64)> {
    let (mut m2, mut m4, mut mv, mut c) = (0.0, 0.0, 0.0, 0.0);
    for (p, &w) in points.iter().zip(weights) {
        let (u, v) = frame.local(p);
        let u2 = u * u;
        m2 += w * u2;
        m4 += w * u2 * u2;
        mv += w * v;
        c += w * u2 * v;
    }
    let total = frame.weight;
    let (m2, m4, mv, c) = (m2 / total, m4 / total, mv / total, c / total);
    let den = m4 - m2 * m2;
    if !(den > 1e-12 * m2 * m2) {
        return None;
    }
    let a = (c - m2 * mv) / den;
    Some((a, mv - a * m2))
}

impl AcaG {
    /// An AcaG from its geometry and variances (which must be positive).
    pub fn new(frame: &Frame, a: f64, b: f64, var_arc: f64, var_normal: f64) -> Option<AcaG> {
        if !(var_arc > 0.0 && var_normal > 0.0 && a.is_finite() && b.is_finite()) {
            return None;
        }
        Some(AcaG {
            origin: frame.origin,
            axes: frame.axes,
            a,
            b,
            var_arc,
            var_normal,
            lambda: frame.lambda,
            log_normaliser: -LOG_TAU - 0.5 * (var_arc.ln() + var_normal.ln()),
        })
    }

    /// Whether `other` has exactly this axis (frame, `a`, `b`), whatever its variances.
    pub fn same_axis(&self, other: &AcaG) -> bool {
        self.origin == other.origin
            && self.axes == other.axes
            && self.a == other.a
            && self.b == other.b
    }

    /// The frame of this AcaG.
    pub fn frame(&self) -> Frame {
        Frame {
            origin: self.origin,
            axes: self.axes,
            lambda: self.lambda,
            weight: 1.0,
            det: self.lambda[0] * self.lambda[1],
        }
    }

    /// The vertex (the centre μ, origin of arc length): `T + Qᵀ[0, b]ᵀ` (acag-spec §5).
    pub fn vertex(&self) -> [f64; 2] {
        self.axis_point(0.0)
    }

    /// The axis point at local abscissa `u`: `T + Qᵀ (u, a u² + b)`.
    pub fn axis_point(&self, u: f64) -> [f64; 2] {
        let v = self.a * u * u + self.b;
        [
            self.origin[0] + self.axes[0][0] * u + self.axes[1][0] * v,
            self.origin[1] + self.axes[0][1] * u + self.axes[1][1] * v,
        ]
    }

    /// A point at arc length `s` along the axis and normal offset `d` from it (tube
    /// coordinates to data space; used to draw the bent outlines and to sample).
    pub fn tube_point(&self, s: f64, d: f64) -> [f64; 2] {
        let u = inverse_arc_length(self.a, s);
        let w = (1.0 + 4.0 * self.a * self.a * u * u).sqrt();
        let normal_local = [-2.0 * self.a * u / w, 1.0 / w];
        let p = self.axis_point(u);
        [
            p[0] + d * (self.axes[0][0] * normal_local[0] + self.axes[1][0] * normal_local[1]),
            p[1] + d * (self.axes[0][1] * normal_local[0] + self.axes[1][1] * normal_local[1]),
        ]
    }

    /// `(s, d)` of the nearest foot point of `p` (acag-spec §5).
    #[inline]
    pub fn tube_coordinates(&self, p: &[f64; 2]) -> (f64, f64) {
        let (u0, v0) = self.frame_local(p);
        let u = nearest_foot_point(self.a, self.b, u0, v0);
        tube_coordinates(self.a, self.b, u, u0, v0)
    }

    /// Projects `points[i]` for every `i` in `index` and writes its `(s, d)` into `tube[i]`,
    /// all at once: the same values as [`AcaG::tube_coordinates`], computed by the
    /// vectorised [`crate::mixture::parabola::tube_coordinates_many`].
    pub fn project_into(&self, points: &[[f64; 2]], index: &[usize], tube: &mut [(f64, f64)]) {
        PROJECTION.with_borrow_mut(|(local, found)| {
            local.clear();
            local.extend(index.iter().map(|&i| {
                let (u0, v0) = self.frame_local(&points[i]);
                [u0, v0]
            }));
            let found = scratch(found, local.len(), (0.0, 0.0));
            tube_coordinates_many(self.a, self.b, local, found);
            for (&i, &c) in index.iter().zip(found.iter()) {
                tube[i] = c;
            }
        });
    }

    #[inline]
    fn frame_local(&self, p: &[f64; 2]) -> (f64, f64) {
        local_coordinates(&self.origin, &self.axes, p)
    }

    /// An upper bound of the log-density at `p`, without projecting it onto the axis: with
    /// `r = |ξ − μ| ≤ |s| + |d|`, the least `s²/Σ1 + d²/Σ2` on `|s| + |d| = r` is
    /// `r²/(Σ1 + Σ2)`.
    #[inline]
    pub fn log_density_bound(&self, p: &[f64; 2]) -> f64 {
        let mu = self.vertex();
        let r2 = (p[0] - mu[0]).powi(2) + (p[1] - mu[1]).powi(2);
        self.log_normaliser - 0.5 * r2 / (self.var_arc + self.var_normal)
    }

    /// Log-density given tube coordinates (acag-spec §6.1).
    #[inline]
    pub fn log_density_at(&self, s: f64, d: f64) -> f64 {
        self.log_normaliser - 0.5 * (s * s / self.var_arc + d * d / self.var_normal)
    }

    /// Log-density at `p` (acag-spec §6.1, or the paper's sum over foot points).
    pub fn log_density(&self, p: &[f64; 2], mode: DensityMode) -> f64 {
        match mode {
            DensityMode::Nearest => {
                let (s, d) = self.tube_coordinates(p);
                self.log_density_at(s, d)
            }
            DensityMode::Sum => {
                let (u0, v0) = self.frame_local(p);
                let roots = foot_points(self.a, self.b, u0, v0);
                let terms: Vec<f64> = roots
                    .as_slice()
                    .iter()
                    .map(|&u| {
                        let (s, d) = tube_coordinates(self.a, self.b, u, u0, v0);
                        self.log_density_at(s, d)
                    })
                    .collect();
                let m = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                m + terms.iter().map(|t| (t - m).exp()).sum::<f64>().ln()
            }
        }
    }

    /// Whether the tube is too thick for its curvature (`2|a|·sqrt(Σ2) > 0.5`, acag-spec
    /// §6.2): the model is then poor and the density variants disagree.
    pub fn too_thick(&self) -> bool {
        2.0 * self.a.abs() * self.var_normal.sqrt() > 0.5
    }

    /// Free parameters (T: 2, θ, a, Σ1, Σ2), for BIC.
    pub const PARAMETERS: usize = 6;

    /// Fits the AcaG of acag-spec §8.3 with weights `weights`: weighted PCA, weighted LS
    /// parabola, then the variances from the squared arc lengths and distances of every
    /// point's nearest foot point. Returns the frame too, for the curvature test; `None` if
    /// the geometry is degenerate.
    pub fn fit(points: &[[f64; 2]], weights: &[f64], floor: f64) -> Option<(AcaG, Frame)> {
        let mut tube = Vec::new();
        Self::fit_with_tube(points, weights, floor, &mut tube).map(|(g, frame, _)| (g, frame))
    }

    /// Like [`AcaG::fit`], leaving every point's tube coordinates under the new geometry
    /// in `tube` (`(NaN, NaN)` for points of negligible weight, which are not projected),
    /// and their moments.
    pub fn fit_with_tube(
        points: &[[f64; 2]],
        weights: &[f64],
        floor: f64,
        tube: &mut Vec<(f64, f64)>,
    ) -> Option<(AcaG, Frame, TubeMoments)> {
        let frame = Frame::fit(points, weights)?;
        AcaG::axis_in(&frame, points, weights)?.with_tube(frame, points, weights, floor, tube)
    }

    /// [`AcaG::fit_with_tube`] when its result passes the curvature `test` (judged on
    /// `point_count` points), else `None`; `moments` are the points' [`weighted_moments`]
    /// under `weights`. A test that needs only the geometry (the scale-free and raw ones)
    /// is decided before the points are projected onto the axis, which is most of a fit's
    /// cost: most fresh fits of a component that stays a Gaussian fail it, and their
    /// projections were thrown away. The result is the same either way.
    pub fn fit_passing(
        points: &[[f64; 2]],
        weights: &[f64],
        moments: &Moments,
        floor: f64,
        tube: &mut Vec<(f64, f64)>,
        (test, point_count): (CurvatureTest, usize),
    ) -> Option<(AcaG, Frame, TubeMoments)> {
        let frame = Frame::from_moments(moments)?;
        let axis = AcaG::axis_in(&frame, points, weights)?;
        if !test.needs_variances() && !axis.passes(test, &frame, point_count) {
            return None;
        }
        axis.with_tube(frame, points, weights, floor, tube)
            .filter(|(acag, frame, _)| acag.passes(test, frame, point_count))
    }

    /// The weighted least-squares parabola axis in `frame` (acag-spec §8.3), with unit
    /// variances until [`AcaG::with_tube`] estimates them.
    fn axis_in(frame: &Frame, points: &[[f64; 2]], weights: &[f64]) -> Option<AcaG> {
        let (a, b) = fit_parabola(frame, points, weights)?;
        AcaG::new(frame, a, b, 1.0, 1.0)
    }

    /// This axis with the variances of the points' tube coordinates under it (left in
    /// `tube`), its frame and those coordinates' moments.
    fn with_tube(
        self,
        frame: Frame,
        points: &[[f64; 2]],
        weights: &[f64],
        floor: f64,
        tube: &mut Vec<(f64, f64)>,
    ) -> Option<(AcaG, Frame, TubeMoments)> {
        tube.clear();
        let moments = self.tube_moments(points, tube, weights);
        Some((self.with_moments(&moments, floor)?, frame, moments))
    }

    /// The same geometry with Σ1, Σ2 re-estimated from weighted squared arc lengths and
    /// distances (the exact maximiser for fixed geometry, acag-spec §8.3 step 5).
    pub fn with_variances(&self, points: &[[f64; 2]], weights: &[f64], floor: f64) -> Option<AcaG> {
        let mut tube = vec![(f64::NAN, f64::NAN); points.len()];
        self.with_moments(&self.tube_moments(points, &mut tube, weights), floor)
    }

    /// The moments of the points' tube coordinates under this axis. `tube` holds
    /// coordinates already computed for this axis, `(NaN, NaN)` where a point was not
    /// projected; those whose weight is not negligible are projected now (in one batch)
    /// and written into it. A `tube` of another length is taken as empty.
    pub fn tube_moments(
        &self,
        points: &[[f64; 2]],
        tube: &mut Vec<(f64, f64)>,
        weights: &[f64],
    ) -> TubeMoments {
        if tube.len() != points.len() {
            tube.clear();
            tube.resize(points.len(), (f64::NAN, f64::NAN));
        }
        let n = points.len().min(weights.len());
        let mut missing = Vec::new();
        crate::runtime::gather::indices_where(n, &mut missing, |i| {
            (weights[i] > NEGLIGIBLE_WEIGHT) & tube[i].0.is_nan()
        });
        self.project_into(points, &missing, tube);
        let mut moments = TubeMoments::default();
        for (&w, &(s, d)) in weights.iter().zip(tube.iter()) {
            if w > NEGLIGIBLE_WEIGHT {
                moments.weight += w;
                moments.arc += w * s * s;
                moments.normal += w * d * d;
            }
        }
        moments
    }

    /// This axis with the variances that maximise the weighted likelihood of points with
    /// `moments` (acag-spec §8.3 step 5), plus the variance floor.
    pub fn with_moments(&self, moments: &TubeMoments, floor: f64) -> Option<AcaG> {
        if !(moments.weight > 0.0) {
            return None;
        }
        AcaG::new(
            &self.frame(),
            self.a,
            self.b,
            moments.arc / moments.weight + floor,
            moments.normal / moments.weight + floor,
        )
    }

    /// `Σ_n w_n log p(ξ_n)` (nearest-foot-point density) of points with `moments` under this
    /// axis: `W ln c − ½(Σ w s²/Σ1 + Σ w d²/Σ2)`, no pass over the points.
    pub fn weighted_log_likelihood_of(&self, moments: &TubeMoments) -> f64 {
        moments.weight * self.log_normaliser
            - 0.5 * (moments.arc / self.var_arc + moments.normal / self.var_normal)
    }

    /// Whether the curvature test of acag-spec §3.3 keeps this fit as an AcaG.
    pub fn passes(&self, test: CurvatureTest, frame: &Frame, points: usize) -> bool {
        if frame.weight < 5.0 {
            return false;
        }
        match test {
            CurvatureTest::ScaleFree { epsilon } => {
                self.a.abs() * frame.lambda[0].sqrt() >= epsilon
            }
            CurvatureTest::Raw { epsilon } => self.a.abs() >= epsilon,
            CurvatureTest::Bic => {
                0.5 * frame.weight * (frame.det / (self.var_arc * self.var_normal)).ln()
                    > 0.5 * (points as f64).ln()
            }
        }
    }

    /// The crossing of the time line `t = t_q` with the axis on the vertex branch
    /// (acag-spec §9.2): the local abscissa, or `None` when the line misses the axis.
    pub fn crossing(&self, t_q: f64) -> Option<f64> {
        let (q00, q10) = (self.axes[0][0], self.axes[1][0]);
        let big_a = self.a * q10;
        let big_b = q00;
        let big_c = self.origin[0] + q10 * self.b - t_q;
        if big_a == 0.0 && big_b == 0.0 {
            return None;
        }
        let disc = big_b * big_b - 4.0 * big_a * big_c;
        if disc < 0.0 {
            return None;
        }
        // Stable for A → 0 too; B = q00 ≥ 0 by the frame's sign rule.
        let den = big_b + disc.sqrt();
        if den == 0.0 {
            return None;
        }
        Some(-2.0 * big_c / den)
    }

    /// The axis point where time turns back, `u_ext = −B/(2A)` (acag-spec §9.2); the vertex
    /// region when the axis never turns (A = 0).
    fn turning_point(&self) -> [f64; 2] {
        let (q00, q10) = (self.axes[0][0], self.axes[1][0]);
        let big_a = self.a * q10;
        let u_ext = if big_a != 0.0 {
            -q00 / (2.0 * big_a)
        } else {
            0.0
        };
        self.axis_point(u_ext)
    }

    /// Both real crossings of the time line with the whole axis (for the quadrature
    /// windows).
    fn all_crossings(&self, t_q: f64) -> impl Iterator<Item = f64> {
        let (q00, q10) = (self.axes[0][0], self.axes[1][0]);
        let (big_a, big_b, big_c) = (self.a * q10, q00, self.origin[0] + q10 * self.b - t_q);
        let disc = big_b * big_b - 4.0 * big_a * big_c;
        let far = (big_a != 0.0 && disc >= 0.0).then(|| (-big_b - disc.sqrt()) / (2.0 * big_a));
        self.crossing(t_q).into_iter().chain(far)
    }

    /// Unit tangent in data space at local abscissa `u`.
    fn tangent(&self, u: f64) -> [f64; 2] {
        let w = (1.0 + 4.0 * self.a * self.a * u * u).sqrt();
        let (l0, l1) = (1.0 / w, 2.0 * self.a * u / w);
        [
            self.axes[0][0] * l0 + self.axes[1][0] * l1,
            self.axes[0][1] * l0 + self.axes[1][1] * l1,
        ]
    }

    /// The tangent-Gaussian conditional where the time line crosses the axis (acag-spec
    /// §9.3) and `|τ_t|` there; `None` when it misses.
    pub fn tangent_at(&self, t_q: f64) -> Option<(Conditional, f64)> {
        self.crossing(t_q).map(|u| self.tangent_conditional(u))
    }

    /// The tangent-Gaussian conditional at the crossing `u` (acag-spec §9.3) and `|τ_t|`.
    fn tangent_conditional(&self, u: f64) -> (Conditional, f64) {
        let p = self.axis_point(u);
        let s = arc_length(self.a, u);
        let tau = self.tangent(u);
        let (s1, s2) = (self.var_arc, self.var_normal);
        let s_tt = s1 * tau[0] * tau[0] + s2 * tau[1] * tau[1];
        (
            Conditional {
                log_marginal: -0.5 * (LOG_TAU + s_tt.ln()) - 0.5 * s * s * tau[0] * tau[0] / s_tt,
                mean: p[1] - s * s2 * tau[1] / s_tt,
                variance: s1 * s2 / s_tt,
            },
            tau[0].abs(),
        )
    }

    /// The exact conditional by 1-D quadrature of the density along `t = t_q`
    /// (acag-spec §9.4), with the spec's node spacing `sqrt(min(Σ1, Σ2))/4`.
    pub fn exact_conditional(&self, t_q: f64, mode: DensityMode) -> Conditional {
        self.quadrature(t_q, mode, 0.25)
    }

    /// The quadrature with spacing `spacing · sqrt(min(Σ1, Σ2))` (the `Tangent` mode's
    /// fallback uses [`TANGENT_FALLBACK_SPACING`]).
    fn quadrature(&self, t_q: f64, mode: DensityMode, spacing: f64) -> Conditional {
        let (s1, s2) = (self.var_arc, self.var_normal);
        // At most two crossings, so two windows: kept on the stack (GMR runs this
        // quadrature for every AcaG at every grid time).
        let mut windows = [(0.0, 0.0); 2];
        let mut count = 0;
        for u in self.all_crossings(t_q) {
            let s = arc_length(self.a, u);
            if s.abs() > 10.0 * s1.sqrt() {
                continue;
            }
            let (c, _) = self.tangent_conditional(u);
            let p = self.axis_point(u);
            let shifted = c.mean;
            let pad = 8.0 * c.variance.sqrt() + 4.0 * s2.sqrt();
            windows[count] = (p[1].min(shifted) - pad, p[1].max(shifted) + pad);
            count += 1;
        }
        if count == 0 {
            // The line misses the axis (or only far arms cross it): integrate around the
            // time turning point.
            let p = self.turning_point();
            let half = 8.0 * s1.sqrt() + 8.0 * s2.sqrt();
            windows[0] = (p[1] - half, p[1] + half);
            count = 1;
        }
        windows[..count].sort_by(|a, b| a.0.total_cmp(&b.0));
        // Two windows that overlap are integrated as one.
        if count == 2 && windows[1].0 <= windows[0].1 {
            windows[0].1 = windows[0].1.max(windows[1].1);
            count = 1;
        }
        let merged = &windows[..count];
        let span: f64 = merged.iter().map(|w| w.1 - w.0).sum();
        let mut h = s1.min(s2).sqrt() * spacing;
        if span / h > 20_000.0 {
            h = span / 20_000.0;
        }
        let x_ref = 0.5 * (merged[0].0 + merged[merged.len() - 1].1);
        // Log-domain trapezoid: first the maximum, then the moments.
        let steps_of = |(lo, hi): &(f64, f64)| ((hi - lo) / h).ceil().max(1.0) as usize;
        let count: usize = merged.iter().map(|w| steps_of(w) + 1).sum();
        let mut nodes: Vec<(f64, f64, f64)> = Vec::with_capacity(count); // (x, log density, trapezoid weight)
        for window in merged {
            let (lo, hi) = window;
            let steps = steps_of(window);
            let step = (hi - lo) / steps as f64;
            for i in 0..=steps {
                let x = lo + step * i as f64;
                let weight = if i == 0 || i == steps {
                    0.5 * step
                } else {
                    step
                };
                nodes.push((x, 0.0, weight));
            }
        }
        if mode == DensityMode::Nearest {
            PROJECTION.with_borrow_mut(|(local, tube)| {
                local.clear();
                local.extend(nodes.iter().map(|n| {
                    let (u0, v0) = self.frame_local(&[t_q, n.0]);
                    [u0, v0]
                }));
                let tube = scratch(tube, local.len(), (0.0, 0.0));
                tube_coordinates_many(self.a, self.b, local, tube);
                for (n, &(s, d)) in nodes.iter_mut().zip(tube.iter()) {
                    n.1 = self.log_density_at(s, d);
                }
            });
        } else {
            for n in &mut nodes {
                n.1 = self.log_density(&[t_q, n.0], mode);
            }
        }
        let m = nodes.iter().map(|n| n.1).fold(f64::NEG_INFINITY, f64::max);
        let (mut z0, mut z1, mut z2) = (0.0, 0.0, 0.0);
        for (x, l, w) in &nodes {
            let e = w * (l - m).exp();
            let dx = x - x_ref;
            z0 += e;
            z1 += e * dx;
            z2 += e * dx * dx;
        }
        if !(z0 > 0.0) || !m.is_finite() {
            return Conditional {
                log_marginal: f64::NEG_INFINITY,
                mean: x_ref,
                variance: s2,
            };
        }
        let mean = z1 / z0;
        Conditional {
            log_marginal: m + z0.ln(),
            mean: x_ref + mean,
            variance: (z2 / z0 - mean * mean).max(0.0),
        }
    }

    /// When the time line `t = t_q` misses the axis: an upper bound of the log-marginal the
    /// quadrature of [`AcaG::exact_conditional`] would return, and the axis' turning point
    /// position. Every point of the line is at least `Δ = |t_q − t_ext|` from the axis, so
    /// the density on it is at most `e^{−Δ²/2Σ2} / (2π sqrt(Σ1Σ2))`, over a window of width
    /// `2(8√Σ1 + 8√Σ2)`.
    pub fn miss_bound(&self, t_q: f64) -> Option<(f64, f64)> {
        if self.crossing(t_q).is_some() {
            return None;
        }
        let turn = self.turning_point();
        let gap = t_q - turn[0];
        let width = 16.0 * (self.var_arc.sqrt() + self.var_normal.sqrt());
        Some((
            self.log_normaliser - 0.5 * gap * gap / self.var_normal + width.ln(),
            turn[1],
        ))
    }

    /// The GMR conditional of position given time (acag-spec §9.5).
    pub fn condition_on_time(&self, t_q: f64, gmr: GmrMode, density: DensityMode) -> Conditional {
        match gmr {
            GmrMode::Exact => self.exact_conditional(t_q, density),
            GmrMode::PaperLiteral => match self.crossing(t_q) {
                Some(u) => {
                    let s = arc_length(self.a, u);
                    Conditional {
                        log_marginal: -0.5 * (LOG_TAU + self.var_arc.ln())
                            - 0.5 * s * s / self.var_arc
                            - 0.5 * (LOG_TAU + self.var_normal.ln()),
                        mean: self.axis_point(u)[1],
                        variance: self.var_normal,
                    }
                }
                None => Conditional {
                    log_marginal: f64::NEG_INFINITY,
                    mean: 0.0,
                    variance: self.var_normal,
                },
            },
            GmrMode::Tangent => {
                let Some(u) = self.crossing(t_q) else {
                    return self.quadrature(t_q, density, TANGENT_FALLBACK_SPACING);
                };
                let (tangent, tau_t) = self.tangent_conditional(u);
                if tau_t >= 0.8 {
                    return tangent;
                }
                let exact = self.quadrature(t_q, density, TANGENT_FALLBACK_SPACING);
                if tau_t <= 0.5 {
                    return exact;
                }
                // Two-part mixture, continuous in t_q (the DMP differentiates the output).
                let omega = (tau_t - 0.5) / 0.3;
                let m = tangent.log_marginal.max(exact.log_marginal);
                let (pt, pe) = (
                    omega * (tangent.log_marginal - m).exp(),
                    (1.0 - omega) * (exact.log_marginal - m).exp(),
                );
                let p = pt + pe;
                let mean = (pt * tangent.mean + pe * exact.mean) / p;
                let second = (pt * (tangent.variance + tangent.mean * tangent.mean)
                    + pe * (exact.variance + exact.mean * exact.mean))
                    / p;
                Conditional {
                    log_marginal: m + p.ln(),
                    mean,
                    variance: (second - mean * mean).max(0.0),
                }
            }
        }
    }
}

/// Node spacing, in units of `sqrt(min(Σ1, Σ2))`, of the `Tangent` mode's quadrature
/// fallback (the spec's `Exact` oracle uses 1/4). The fallback runs only where the time line
/// misses the axis or crosses it at `|τ_t| < 0.8`, where the thin tube is at least
/// `1.25·sqrt(Σ2)` wide along the line, and the trapezoid rule on a Gaussian bump of width σ
/// with step 0.8σ errs by about `2e^{−2π²/0.64}` ≈ 1e-13 relative. The nearest-foot-point
/// density has a kink where the line crosses the medial axis, which the rule resolves to
/// O(h²) only; on the six shipped sets spacing 1 against 1/2 moves no GMR mean by more than
/// 1e-9 m and no variance by more than 3e-7 of itself, for half the density evaluations.
pub const TANGENT_FALLBACK_SPACING: f64 = 1.0;

/// Settings of the generalized mixture's AcaG components.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AcagSettings {
    /// AcaG-or-Gaussian test.
    pub curvature_test: CurvatureTest,
    /// Nearest foot point or the paper's sum.
    pub density: DensityMode,
    /// The generalized-EM safeguard (acag-spec §8.4): a component's new geometry is taken
    /// only if its weighted log-likelihood does not drop, so the log-likelihood never
    /// decreases. Off reproduces the paper's plain updates.
    pub safeguard: bool,
    /// GMR treatment of AcaG components.
    pub gmr: GmrMode,
}

impl Default for AcagSettings {
    fn default() -> Self {
        AcagSettings {
            curvature_test: CurvatureTest::default(),
            density: DensityMode::Nearest,
            safeguard: true,
            gmr: GmrMode::Tangent,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::random::Rng;

    fn rotation(theta: f64) -> [[f64; 2]; 2] {
        [[theta.cos(), theta.sin()], [-theta.sin(), theta.cos()]]
    }

    /// `x = T0 + Rᵀ y` with R's rows the rotated axes.
    fn place(t0: [f64; 2], theta: f64, y: [f64; 2]) -> [f64; 2] {
        let r = rotation(theta);
        [
            t0[0] + r[0][0] * y[0] + r[1][0] * y[1],
            t0[1] + r[0][1] * y[0] + r[1][1] * y[1],
        ]
    }

    fn frame_at(t0: [f64; 2], theta: f64) -> Frame {
        Frame {
            origin: t0,
            axes: rotation(theta),
            lambda: [1.0, 0.1],
            weight: 1.0,
            det: 0.1,
        }
    }

    #[test]
    fn recovers_an_exact_parabola_under_rigid_motion() {
        // acag-spec §12 item 3.
        let t0 = [1.5, -0.5];
        for a in [0.3, -1.2] {
            for theta in [0.0, 0.7, -2.0] {
                let points: Vec<[f64; 2]> = (0..61)
                    .map(|i| {
                        let u = -1.5 + 3.0 * i as f64 / 60.0;
                        place(t0, theta, [u, a * u * u])
                    })
                    .collect();
                let w = vec![1.0; points.len()];
                let floor = 1e-9;
                let (g, frame) = AcaG::fit(&points, &w, floor).expect("fits");
                assert!(
                    g.passes(CurvatureTest::default(), &frame, points.len()),
                    "a = {a}, θ = {theta}"
                );
                assert!(
                    (g.a.abs() - a.abs()).abs() < 1e-9,
                    "a = {a}, θ = {theta}: {}",
                    g.a
                );
                let v = g.vertex();
                assert!(
                    (v[0] - t0[0]).abs() < 1e-9 && (v[1] - t0[1]).abs() < 1e-9,
                    "vertex {v:?}"
                );
                assert!((g.var_normal - floor).abs() < 1e-12, "Σ2 {}", g.var_normal);
            }
        }
    }

    #[test]
    fn projecting_a_subset_writes_exactly_its_tube_coordinates() {
        // The projection's buffers are kept between calls: a shorter call after a longer
        // one must neither read nor write what the longer one left.
        let mut rng = Rng::new(31);
        let points: Vec<[f64; 2]> = (0..400)
            .map(|_| [2.0 * rng.normal(), 2.0 * rng.normal()])
            .collect();
        let subsets: [Vec<usize>; 4] = [
            (0..400).collect(),
            (0..400).step_by(7).collect(),
            vec![399, 3],
            (100..350).collect(),
        ];
        for (n, (a, index)) in [0.4, -1.3, 0.0, 2.5].into_iter().zip(&subsets).enumerate() {
            let g = AcaG::new(&frame_at([0.2, -0.1], 0.3 * n as f64), a, 0.1, 1.0, 0.05)
                .expect("valid");
            let unset = (f64::NAN, f64::NAN);
            let mut tube = vec![unset; points.len()];
            g.project_into(&points, index, &mut tube);
            for (i, got) in tube.iter().enumerate() {
                if index.contains(&i) {
                    assert_eq!(*got, g.tube_coordinates(&points[i]), "a = {a}, point {i}");
                } else {
                    assert!(got.0.is_nan() && got.1.is_nan(), "point {i} written");
                }
            }
        }
    }

    #[test]
    fn a_deep_u_and_a_straight_line_become_gaussians() {
        // acag-spec §12 items 4 and 5.
        let u: Vec<f64> = (0..61).map(|i| -1.5 + 3.0 * i as f64 / 60.0).collect();
        let deep: Vec<[f64; 2]> = u.iter().map(|&u| [u, 2.0 * u * u]).collect();
        let w = vec![1.0; 61];
        let (g, frame) = AcaG::fit(&deep, &w, 1e-9).expect("fits");
        assert!(g.a.is_finite() && g.var_arc.is_finite());
        assert!(
            !g.passes(CurvatureTest::default(), &frame, 61),
            "deep U kept as AcaG, a = {}",
            g.a
        );
        let mut rng = Rng::new(9);
        let line: Vec<[f64; 2]> = u
            .iter()
            .map(|&u| [u, 0.5 * u + 0.01 * rng.normal()])
            .collect();
        let (g, frame) = AcaG::fit(&line, &w, 1e-9).expect("fits");
        assert!(
            !g.passes(CurvatureTest::default(), &frame, 61),
            "line kept as AcaG, a = {}",
            g.a
        );
    }

    #[test]
    fn an_asymmetric_arc_underestimates_a_as_the_spec_says() {
        // acag-spec §12 item 6.
        let points: Vec<[f64; 2]> = (0..61)
            .map(|i| {
                let u = -0.5 + 2.0 * i as f64 / 60.0;
                [u, 0.3 * u * u]
            })
            .collect();
        let (g, _) = AcaG::fit(&points, &[1.0; 61], 1e-9).expect("fits");
        assert!((g.a.abs() - 0.2578).abs() < 1e-3, "{}", g.a);
    }

    fn sample(g: &AcaG, rng: &mut Rng) -> [f64; 2] {
        let s = g.var_arc.sqrt() * rng.normal();
        let d = g.var_normal.sqrt() * rng.normal();
        g.tube_point(s, d)
    }

    #[test]
    fn fit_passing_is_the_fit_the_test_keeps() {
        // Curved and straight clouds, under every test: the early answer of the geometric
        // tests must be the one the full fit and the test give.
        let mut rng = Rng::new(77);
        let tests = [
            CurvatureTest::default(),
            CurvatureTest::Raw { epsilon: 0.2 },
            CurvatureTest::Bic,
        ];
        let mut outcomes = [[false; 2]; 3];
        for a in [0.0, 0.02, 0.1, 0.4, 1.5] {
            let truth = AcaG::new(&frame_at([0.5, -1.0], 0.3), a, 0.0, 1.0, 0.02).expect("valid");
            let points: Vec<[f64; 2]> = (0..400).map(|_| sample(&truth, &mut rng)).collect();
            let weights: Vec<f64> = (0..400).map(|i| ((i % 7) as f64 + 0.5) / 7.0).collect();
            for (k, test) in tests.into_iter().enumerate() {
                let mut full_tube = Vec::new();
                let full = AcaG::fit_with_tube(&points, &weights, 1e-9, &mut full_tube)
                    .filter(|(g, frame, _)| g.passes(test, frame, 400));
                let mut tube = Vec::new();
                let moments = weighted_moments(&points, &weights).expect("weights");
                let judged = (test, 400);
                let early = AcaG::fit_passing(&points, &weights, &moments, 1e-9, &mut tube, judged);
                assert_eq!(early.map(|f| f.0), full.map(|f| f.0), "a {a}, {test:?}");
                if early.is_some() {
                    assert_eq!(tube.len(), full_tube.len());
                }
                outcomes[k][usize::from(early.is_some())] = true;
            }
        }
        assert_eq!(
            outcomes, [[true; 2]; 3],
            "every test both keeps and rejects a fit"
        );
    }

    #[test]
    fn fits_a_sampled_acag() {
        // acag-spec §12 item 7.
        let truth = AcaG::new(&frame_at([1.0, 2.0], 0.5), 0.4, 0.0, 1.0, 0.01).expect("valid");
        let mut rng = Rng::new(2024);
        let points: Vec<[f64; 2]> = (0..3000).map(|_| sample(&truth, &mut rng)).collect();
        let (g, frame) = AcaG::fit(&points, &vec![1.0; 3000], 1e-9).expect("fits");
        assert!(g.passes(CurvatureTest::default(), &frame, 3000));
        assert!((g.a.abs() / 0.4 - 1.0).abs() < 0.1, "a {}", g.a);
        assert!((g.var_arc - 1.0).abs() < 0.05, "Σ1 {}", g.var_arc);
        assert!(
            (g.var_normal / 0.01 - 1.0).abs() < 0.1,
            "Σ2 {}",
            g.var_normal
        );
        let v = g.vertex();
        assert!((v[0] - 1.0).hypot(v[1] - 2.0) < 0.05, "vertex {v:?}");
    }

    fn integral(g: &AcaG, mode: DensityMode) -> f64 {
        let h = 0.01;
        let mut total = 0.0;
        for i in 0..1400 {
            for j in 0..1200 {
                let p = [-7.0 + h * (i as f64 + 0.5), -4.0 + h * (j as f64 + 0.5)];
                total += g.log_density(&p, mode).exp();
            }
        }
        total * h * h
    }

    #[test]
    fn the_nearest_foot_point_density_integrates_to_one() {
        // acag-spec §12 item 8.
        for var_normal in [0.01, 0.25] {
            let g =
                AcaG::new(&frame_at([0.0, 0.0], 0.0), 0.5, 0.0, 1.0, var_normal).expect("valid");
            let nearest = integral(&g, DensityMode::Nearest);
            assert!((nearest - 1.0).abs() < 1e-3, "Σ2 = {var_normal}: {nearest}");
            let sum = integral(&g, DensityMode::Sum);
            assert!(sum >= 1.0 - 1e-3, "sum version {sum}");
            if var_normal == 0.25 {
                assert!((sum - 1.0014).abs() < 2e-3, "sum version {sum}");
            }
        }
        let thin = AcaG::new(&frame_at([0.0, 0.0], 0.0), 0.5, 0.0, 1.0, 0.01).expect("valid");
        assert!(!thin.too_thick());
        let thick = AcaG::new(&frame_at([0.0, 0.0], 0.0), 0.5, 0.0, 1.0, 0.36).expect("valid");
        assert!(thick.too_thick());
    }

    #[test]
    fn a_nearly_straight_acag_regresses_like_its_gaussian() {
        // acag-spec §12 item 12.
        let g = AcaG::new(&frame_at([1.0, 2.0], 0.4), 1e-13, 0.0, 0.8, 0.05).expect("valid");
        let q = rotation(0.4);
        // Σ = Qᵀ diag(Σ1, Σ2) Q.
        let cov = |i: usize, j: usize| 0.8 * q[0][i] * q[0][j] + 0.05 * q[1][i] * q[1][j];
        let gauss = crate::mixture::gaussian::Gaussian::new(
            [1.0, 2.0],
            crate::mixture::gaussian::Covariance2 {
                tt: cov(0, 0),
                tx: cov(0, 1),
                xx: cov(1, 1),
            },
        )
        .expect("valid");
        for t in [0.2, 1.0, 1.7] {
            let a = g.condition_on_time(t, GmrMode::Tangent, DensityMode::Nearest);
            let b = gauss.condition_on_time(t);
            assert!(
                (a.log_marginal.exp() - b.log_marginal.exp()).abs() < 1e-9,
                "t = {t}"
            );
            assert!(
                (a.mean - b.mean).abs() < 1e-9,
                "t = {t}: {} vs {}",
                a.mean,
                b.mean
            );
            assert!((a.variance - b.variance).abs() < 1e-9, "t = {t}");
        }
    }

    #[test]
    fn tangent_and_exact_conditionals_match_the_prototype() {
        // acag-spec §12 item 13: (p, x̂, σ̂²), tangent / exact.
        let g = AcaG::new(&frame_at([1.0, 2.0], 0.4), 0.6, -0.1, 0.8, 0.01).expect("valid");
        let cases = [
            (
                0.0,
                Some((0.23855, 2.00770, 0.01210)),
                (0.23791, 2.00896, 0.01204),
            ),
            (
                0.5,
                Some((0.37398, 1.85324, 0.01024)),
                (0.37374, 1.85350, 0.01023),
            ),
            (
                1.0,
                Some((0.47388, 1.89277, 0.01131)),
                (0.47567, 1.89553, 0.01149),
            ),
            (2.0, None, (0.08371, 3.55043, 0.18969)),
        ];
        for (t, tangent, exact) in cases {
            let e = g.exact_conditional(t, DensityMode::Nearest);
            assert!(
                (e.log_marginal.exp() - exact.0).abs() < 1e-4,
                "t = {t}: p {}",
                e.log_marginal.exp()
            );
            assert!((e.mean - exact.1).abs() < 1e-4, "t = {t}: x̂ {}", e.mean);
            assert!(
                (e.variance - exact.2).abs() < 1e-4,
                "t = {t}: σ̂² {}",
                e.variance
            );
            match (tangent, g.crossing(t)) {
                (Some(expected), Some(u)) => {
                    let (c, tau_t) = g.tangent_conditional(u);
                    assert!((c.log_marginal.exp() - expected.0).abs() < 1e-4, "t = {t}");
                    assert!((c.mean - expected.1).abs() < 1e-4, "t = {t}: {}", c.mean);
                    assert!((c.variance - expected.2).abs() < 1e-4, "t = {t}");
                    if tau_t > 0.9 {
                        assert!((c.mean - e.mean).abs() < 0.05 * e.variance.sqrt());
                        assert!((c.log_marginal.exp() / e.log_marginal.exp() - 1.0).abs() < 0.01);
                    }
                }
                (None, None) => {}
                (expected, found) => {
                    panic!("t = {t}: crossing expected {expected:?}, found {found:?}")
                }
            }
        }
    }

    #[test]
    fn the_tangent_mode_is_continuous_in_time() {
        let g = AcaG::new(&frame_at([1.0, 2.0], 0.9), 0.8, -0.2, 0.8, 0.02).expect("valid");
        let mut previous: Option<Conditional> = None;
        for i in 0..=400 {
            let t = -1.0 + 4.0 * i as f64 / 400.0;
            let c = g.condition_on_time(t, GmrMode::Tangent, DensityMode::Nearest);
            assert!(c.mean.is_finite() && c.variance.is_finite() && !c.log_marginal.is_nan());
            if let Some(p) = previous
                && p.log_marginal > -20.0
            {
                assert!(
                    (c.mean - p.mean).abs() < 0.1,
                    "jump at t = {t}: {} -> {}",
                    p.mean,
                    c.mean
                );
            }
            previous = Some(c);
        }
    }
}
