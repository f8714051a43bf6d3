//! Discrete dynamic movement primitives (acag-spec §13): Park/Pastor form by default, the
//! seed's Ijspeert form as an option; LWR weights; one canonical phase shared by all
//! dimensions; semi-implicit Euler with the exact canonical update; rollout to a new start,
//! goal and duration; and a step-by-step runner for online use.

use serde::{Deserialize, Serialize};

use crate::error::LearnError;

/// Which transformation system (acag-spec §13.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DmpForm {
    /// Park et al. 2008 / Pastor et al. 2009: `τv̇ = k(g−x) − dv − k(g−x0)s + k f(s)`. New
    /// goals translate the shape; no division by `g − x0`.
    #[default]
    Pastor,
    /// Ijspeert et al. 2013 (the seed's eqs. 1–9): `τv̇ = k(g−x) − dv + f(s)(g−x0)`. Refuses
    /// to fit when `|g − x0|` is tiny.
    Ijspeert,
}

/// The number of DMP basis functions per dimension: fixed, or as many as the regression
/// needs for the reproduction to follow it (`capacity.dmp_tolerance`): the default.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BasisCount {
    /// Exactly this many.
    Fixed(usize),
    /// The fewest of 15, 30, 60, ... (up to `capacity.max_basis`) whose reproduction follows
    /// the target within `capacity.dmp_tolerance` of the demonstrations' spread.
    Data,
}

impl Serialize for BasisCount {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            BasisCount::Fixed(n) => s.serialize_u64(*n as u64),
            BasisCount::Data => s.serialize_str("data"),
        }
    }
}

impl<'de> Deserialize<'de> for BasisCount {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct CountVisitor;
        impl serde::de::Visitor<'_> for CountVisitor {
            type Value = BasisCount;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a positive whole number or \"data\"")
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Self::Value, E> {
                usize::try_from(v).map(BasisCount::Fixed).map_err(E::custom)
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Self::Value, E> {
                usize::try_from(v)
                    .map(BasisCount::Fixed)
                    .map_err(|_| E::custom("dmp.basis must be positive"))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Self::Value, E> {
                match v {
                    "data" => Ok(BasisCount::Data),
                    _ => Err(E::custom(format!(
                        "`{v}` is neither a whole number nor `data`"
                    ))),
                }
            }
        }
        d.deserialize_any(CountVisitor)
    }
}

/// The basis count of a DMP fitted without a data-driven choice (the seed's 30).
pub const DEFAULT_BASIS: usize = 30;

/// DMP hyper-parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DmpSettings {
    /// Transformation system.
    pub form: DmpForm,
    /// Number of basis functions per dimension, or `data`.
    pub basis: BasisCount,
    /// Spring constant `k` (acag-spec §13.1 default 156.25).
    pub stiffness: f64,
    /// Damping `d`; critical at `2 sqrt(k)` (default 25).
    pub damping: f64,
    /// Phase at the end of the demonstration, `s(τ)`; `α = −ln(phase_end)` (default 0.01).
    pub phase_end: f64,
    /// Start rollouts at rest instead of with the demonstration's start velocity.
    pub start_at_rest: bool,
    /// How the forcing weights are fitted.
    pub fit: WeightFit,
    /// How rollouts integrate the transformation system.
    pub integration: Integration,
}

/// How a rollout integrates the transformation system over a substep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integration {
    /// Exactly for the spring and damper, with the forcing term linear over the substep
    /// (the default; a deviation from acag-spec §13.6). Semi-implicit Euler lags the
    /// forcing by about half a substep, which at 10 ms pulls a fast hook or corner off the
    /// path the DMP was fitted to; this integrator has no such lag, at the same cost.
    #[default]
    Exact,
    /// Semi-implicit Euler (acag-spec §13.6); what skills written before this setting
    /// existed use.
    SemiImplicitEuler,
}

impl Integration {
    /// The integration of a skill file that does not name one (written before it existed).
    fn of_older_skills() -> Self {
        Integration::SemiImplicitEuler
    }
}

/// How a DMP's forcing weights are fitted to the target's forcing term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WeightFit {
    /// One least-squares problem over all weights of a dimension (the default; a deviation
    /// from acag-spec §13, see [`Dmp::fit_with_basis`]).
    #[default]
    LeastSquares,
    /// Locally weighted regression, one weight at a time (acag-spec §13, Ijspeert et al.).
    LocallyWeighted,
}

impl Default for DmpSettings {
    fn default() -> Self {
        DmpSettings {
            form: DmpForm::Pastor,
            basis: BasisCount::Data,
            stiffness: 156.25,
            damping: 25.0,
            phase_end: 0.01,
            start_at_rest: false,
            fit: WeightFit::LeastSquares,
            integration: Integration::Exact,
        }
    }
}

impl DmpSettings {
    /// Checks ranges.
    pub fn check(&self) -> Result<(), LearnError> {
        use crate::error::bad_setting as bad;
        if let BasisCount::Fixed(n) = self.basis
            && !(2..=1000).contains(&n)
        {
            return bad("dmp.basis", "must be between 2 and 1000, or \"data\"");
        }
        if !(self.stiffness.is_finite() && self.stiffness > 0.0) {
            return bad("dmp.stiffness", "must be a positive number");
        }
        if !(self.damping.is_finite() && self.damping > 0.0) {
            return bad("dmp.damping", "must be a positive number");
        }
        if !(self.phase_end > 0.0 && self.phase_end < 1.0) {
            return bad("dmp.phase_end", "must lie strictly between 0 and 1");
        }
        Ok(())
    }
}

/// A learned multi-dimensional DMP.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dmp {
    /// Transformation system.
    pub form: DmpForm,
    /// Duration of the demonstration, τ (s).
    pub tau: f64,
    /// Start of the demonstration.
    pub start: Vec<f64>,
    /// Goal of the demonstration.
    pub goal: Vec<f64>,
    /// Velocity of the demonstration at its start (units/s). A rollout starts with it, as
    /// the demonstration did: starting at rest instead makes the DMP lag and then overshoot
    /// on strokes that begin briskly (acag-spec §13.7 notes the mismatch).
    #[serde(default)]
    pub start_velocity: Vec<f64>,
    /// Spring constant.
    pub stiffness: f64,
    /// Damping.
    pub damping: f64,
    /// Canonical decay `α` (`s = exp(−α t/τ)`).
    pub alpha: f64,
    /// Basis centres in phase.
    pub centres: Vec<f64>,
    /// Basis widths `h_i`.
    pub widths: Vec<f64>,
    /// Weights, one row per dimension.
    pub weights: Vec<Vec<f64>>,
    /// How rollouts integrate it.
    #[serde(default = "Integration::of_older_skills")]
    pub integration: Integration,
}

impl Dmp {
    /// Fits a DMP to a trajectory sampled at times `t` (uniformly spaced, increasing) with
    /// positions `y[i]` (one row per sample): acag-spec §13.2–13.5, the weights by
    /// `settings.fit`. Derivatives come from central differences, one-sided at the ends.
    /// A `data` basis count fits [`DEFAULT_BASIS`] functions here; `learn` chooses the count
    /// itself and calls [`Dmp::fit_with_basis`].
    pub fn fit(t: &[f64], y: &[Vec<f64>], settings: &DmpSettings) -> Result<Dmp, LearnError> {
        let basis = match settings.basis {
            BasisCount::Fixed(n) => n,
            BasisCount::Data => DEFAULT_BASIS,
        };
        Self::fit_with_basis(t, y, settings, basis)
    }

    /// [`Dmp::fit`] with `basis` functions per dimension (2 to 1000).
    pub fn fit_with_basis(
        t: &[f64],
        y: &[Vec<f64>],
        settings: &DmpSettings,
        basis: usize,
    ) -> Result<Dmp, LearnError> {
        settings.check()?;
        if !(2..=1000).contains(&basis) {
            return Err(LearnError::Config {
                setting: "dmp.basis",
                reason: "must be between 2 and 1000".into(),
            });
        }
        let p = t.len();
        if p < 3 || y.len() != p {
            return Err(LearnError::Dmp {
                reason: format!(
                    "need at least 3 samples with one position each, got {p} times and {} positions",
                    y.len()
                ),
            });
        }
        let dims = y[0].len();
        let tau = t[p - 1] - t[0];
        if !(tau > 0.0) || y.iter().any(|r| r.len() != dims) {
            return Err(LearnError::Dmp {
                reason: "the trajectory must have positive duration and one dimension".into(),
            });
        }
        let alpha = -settings.phase_end.ln();
        let n = basis;
        let centres: Vec<f64> = (0..n)
            .map(|i| (-alpha * i as f64 / (n - 1) as f64).exp())
            .collect();
        let mut widths: Vec<f64> = centres
            .windows(2)
            .map(|c| 4.0 * std::f64::consts::LN_2 / (c[1] - c[0]).powi(2))
            .collect();
        widths.push(widths[n - 2]);
        let phases: Vec<f64> = t
            .iter()
            .map(|ti| (-alpha * (ti - t[0]) / tau).exp())
            .collect();
        let (k, d) = (settings.stiffness, settings.damping);
        let start = y[0].clone();
        let goal = y[p - 1].clone();
        let mut weights = Vec::with_capacity(dims);
        let mut start_velocity = Vec::with_capacity(dims);
        // The basis activations depend on the phase only: computed once for all dimensions.
        let activations: Vec<f64> = phases
            .iter()
            .flat_map(|&s| {
                centres
                    .iter()
                    .zip(&widths)
                    .map(move |(c, w)| (-w * (s - c).powi(2)).exp())
            })
            .collect();
        for j in 0..dims {
            let x: Vec<f64> = y.iter().map(|r| r[j]).collect();
            let (velocity, acceleration) = derivatives(t, &x);
            start_velocity.push(if settings.start_at_rest {
                0.0
            } else {
                velocity[0]
            });
            let span = x.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - x.iter().copied().fold(f64::INFINITY, f64::min);
            let (g, x0) = (goal[j], start[j]);
            if settings.form == DmpForm::Ijspeert && (g - x0).abs() < 1e-6 * span.max(1e-300) {
                return Err(LearnError::Dmp {
                    reason: format!(
                        "dimension {j}: goal and start coincide (|g − x0| = {:.3e}), so the \
                         Ijspeert form's forcing term vanishes and its weights explode; use \
                         `dmp.form = \"pastor\"`",
                        (g - x0).abs()
                    ),
                });
            }
            let mut regressors = Vec::with_capacity(p);
            let mut targets = Vec::with_capacity(p);
            for i in 0..p {
                let s = phases[i];
                let drive = tau * tau * acceleration[i] + d * tau * velocity[i];
                let (target, regressor) = match settings.form {
                    DmpForm::Pastor => (drive / k - (g - x[i]) + (g - x0) * s, s),
                    DmpForm::Ijspeert => (drive - k * (g - x[i]), s * (g - x0)),
                };
                regressors.push(regressor);
                targets.push(target);
            }
            weights.push(match settings.fit {
                WeightFit::LeastSquares => {
                    least_squares_weights(&activations, n, &regressors, &targets)
                }
                WeightFit::LocallyWeighted => {
                    locally_weighted_weights(&activations, n, &regressors, &targets)
                }
            });
        }
        Ok(Dmp {
            form: settings.form,
            tau,
            start,
            goal,
            start_velocity,
            stiffness: k,
            damping: d,
            alpha,
            centres,
            widths,
            weights,
            integration: settings.integration,
        })
    }

    /// Position dimension.
    pub fn dims(&self) -> usize {
        self.start.len()
    }

    /// Starts an online run from `start` to `goal` lasting `duration` seconds (the
    /// demonstration's when `None`).
    pub fn runner(&self, start: &[f64], goal: &[f64], duration: Option<f64>) -> DmpRunner<'_> {
        let tau = duration.unwrap_or(self.tau);
        DmpRunner {
            dmp: self,
            start: start.to_vec(),
            goal: goal.to_vec(),
            tau,
            phase: 1.0,
            time: 0.0,
            position: start.to_vec(),
            // Internal velocity is τ·ẋ; the demonstration's start velocity belongs to its τ.
            velocity: (0..start.len())
                .map(|j| self.start_velocity.get(j).copied().unwrap_or(0.0) * self.tau)
                .collect(),
            psi: vec![0.0; self.centres.len()],
            forcing: Vec::with_capacity(start.len()),
            next_forcing: Vec::with_capacity(start.len()),
            forcing_phase: f64::NAN,
            transition: None,
        }
    }

    /// Rolls the DMP out from `start` to `goal` over `duration` seconds, sampled every `dt`
    /// seconds (the last sample is at exactly `duration`). Returns times and positions.
    pub fn rollout(
        &self,
        start: &[f64],
        goal: &[f64],
        duration: f64,
        dt: f64,
    ) -> (Vec<f64>, Vec<Vec<f64>>) {
        let mut runner = self.runner(start, goal, Some(duration));
        let steps = ((duration / dt) - 1e-9).ceil().max(1.0) as usize;
        let mut times = Vec::with_capacity(steps + 1);
        let mut positions = Vec::with_capacity(steps + 1);
        times.push(0.0);
        positions.push(runner.position().to_vec());
        for i in 1..=steps {
            let target = if i == steps { duration } else { i as f64 * dt };
            runner.step(target - runner.time());
            times.push(target);
            positions.push(runner.position().to_vec());
        }
        (times, positions)
    }

    /// Rolls out with the learned start, goal and duration.
    pub fn reproduce(&self, dt: f64) -> (Vec<f64>, Vec<Vec<f64>>) {
        self.rollout(&self.start, &self.goal, self.tau, dt)
    }
}

/// An online DMP run: advance it with [`DmpRunner::step`], read [`DmpRunner::position`],
/// move the goal with [`DmpRunner::set_goal`].
#[derive(Debug, Clone)]
pub struct DmpRunner<'a> {
    dmp: &'a Dmp,
    start: Vec<f64>,
    goal: Vec<f64>,
    tau: f64,
    phase: f64,
    time: f64,
    position: Vec<f64>,
    velocity: Vec<f64>,
    psi: Vec<f64>,
    /// The forcing term of every dimension at `forcing_phase` (for the exact substep, the
    /// phase a substep ended at is the next one's start), and room for the next one.
    forcing: Vec<f64>,
    next_forcing: Vec<f64>,
    forcing_phase: f64,
    /// The exact substep's transition for a substep length: `(h, E)`, see [`transition`].
    transition: Option<(f64, [[f64; 4]; 2])>,
}

impl DmpRunner<'_> {
    /// Current position.
    pub fn position(&self) -> &[f64] {
        &self.position
    }

    /// Current velocity (units per second).
    pub fn velocity(&self) -> Vec<f64> {
        self.velocity.iter().map(|v| v / self.tau).collect()
    }

    /// Time since the start (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Canonical phase `s`.
    pub fn phase(&self) -> f64 {
        self.phase
    }

    /// Changes the goal while running.
    pub fn set_goal(&mut self, goal: &[f64]) {
        self.goal = goal.to_vec();
    }

    /// Advances by `dt` seconds, sub-stepping so that `h·sqrt(k)/τ ≤ 0.05` (acag-spec §13.6).
    pub fn step(&mut self, dt: f64) -> &[f64] {
        if !(dt > 0.0) {
            return &self.position;
        }
        let h_max = 0.05 * self.tau / self.dmp.stiffness.sqrt();
        let substeps = (dt / h_max).ceil().max(1.0) as usize;
        let h = dt / substeps as f64;
        let decay = (-self.dmp.alpha * h / self.tau).exp();
        for _ in 0..substeps {
            match self.dmp.integration {
                Integration::Exact => self.exact_substep(h, decay),
                Integration::SemiImplicitEuler => self.substep(h),
            }
            self.phase *= decay;
        }
        self.time += dt;
        &self.position
    }

    fn substep(&mut self, h: f64) {
        let dmp = self.dmp;
        let s = self.phase;
        forcing_at(dmp, s, &mut self.psi, &mut self.forcing);
        let (k, d) = (dmp.stiffness, dmp.damping);
        let dims = self.position.iter_mut().zip(&mut self.velocity);
        let inputs = self.goal.iter().zip(&self.start);
        for (((x, v), (&g, &x0)), &f) in dims.zip(inputs).zip(&self.forcing) {
            let accel = match dmp.form {
                DmpForm::Pastor => k * (g - *x) - d * *v - k * (g - x0) * s + k * f,
                DmpForm::Ijspeert => k * (g - *x) - d * *v + f * (g - x0),
            };
            *v += h / self.tau * accel;
            *x += h / self.tau * *v;
        }
    }

    /// One substep of length `h` (s) integrated exactly: the system `τ ẋ = v`,
    /// `τ v̇ = −k x − d v + u(t)` is linear, and its input `u` (the goal's pull and the
    /// forcing term) is taken linear between the substep's start and end phases.
    fn exact_substep(&mut self, h: f64, decay: f64) {
        let dmp = self.dmp;
        let (s0, s1) = (self.phase, self.phase * decay);
        let e = match self.transition {
            Some((length, e)) if length == h => e,
            _ => {
                let e = transition(dmp.stiffness, dmp.damping, self.tau, h);
                self.transition = Some((h, e));
                e
            }
        };
        if self.forcing_phase.to_bits() != s0.to_bits() {
            forcing_at(dmp, s0, &mut self.psi, &mut self.forcing);
        }
        forcing_at(dmp, s1, &mut self.psi, &mut self.next_forcing);
        let k = dmp.stiffness;
        let dims = self.position.iter_mut().zip(&mut self.velocity);
        let inputs = self.goal.iter().zip(&self.start);
        let forcing = self.forcing.iter().zip(&self.next_forcing);
        for (((x, v), (&g, &x0)), (&f0, &f1)) in dims.zip(inputs).zip(forcing) {
            let input = |s: f64, f: f64| match dmp.form {
                DmpForm::Pastor => k * g - k * (g - x0) * s + k * f,
                DmpForm::Ijspeert => k * g + f * (g - x0),
            };
            let u0 = input(s0, f0);
            let rate = (input(s1, f1) - u0) / h;
            let (x_start, v_start) = (*x, *v);
            *x = e[0][0] * x_start + e[0][1] * v_start + e[0][2] * u0 + e[0][3] * rate;
            *v = e[1][0] * x_start + e[1][1] * v_start + e[1][2] * u0 + e[1][3] * rate;
        }
        // The substep's end phase is the next one's start.
        std::mem::swap(&mut self.forcing, &mut self.next_forcing);
        self.forcing_phase = s1;
    }
}

/// The forcing term `Σ ψ w / Σ ψ · s` of every dimension of `dmp` at phase `s`, into
/// `forcing` (`psi` is scratch space, one entry per basis function).
fn forcing_at(dmp: &Dmp, s: f64, psi: &mut [f64], forcing: &mut Vec<f64>) {
    let mut psi_sum = 0.0;
    for (p, (c, w)) in psi.iter_mut().zip(dmp.centres.iter().zip(&dmp.widths)) {
        *p = (-w * (s - c).powi(2)).exp();
        psi_sum += *p;
    }
    forcing.clear();
    for weights in &dmp.weights {
        let weighted: f64 = psi.iter().zip(weights).map(|(p, w)| p * w).sum();
        forcing.push(if psi_sum > 0.0 {
            weighted / psi_sum * s
        } else {
            0.0
        });
    }
}

/// The first two rows of `exp(M h)` for the system augmented with its input and the input's
/// rate, `M = [[0, 1/τ, 0, 0], [−k/τ, −d/τ, 1/τ, 0], [0, 0, 0, 1], [0, 0, 0, 0]]`: over a
/// substep with input `u0 + r σ`, `(x, v)` becomes `E · (x, v, u0, r)`. Scaling and
/// squaring with a Taylor series (‖M h‖ is scaled below 1/4, where 14 terms are exact to
/// rounding).
fn transition(stiffness: f64, damping: f64, tau: f64, h: f64) -> [[f64; 4]; 2] {
    let mut m = [[0.0; 4]; 4];
    m[0][1] = h / tau;
    m[1][0] = -stiffness * h / tau;
    m[1][1] = -damping * h / tau;
    m[1][2] = h / tau;
    m[2][3] = h;
    let norm = m
        .iter()
        .map(|row| row.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let mut squarings = 0;
    let mut scale = 1.0;
    while norm * scale > 0.25 && squarings < 64 {
        scale *= 0.5;
        squarings += 1;
    }
    for row in &mut m {
        for x in row.iter_mut() {
            *x *= scale;
        }
    }
    let multiply = |a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]| {
        let mut c = [[0.0; 4]; 4];
        for i in 0..4 {
            for l in 0..4 {
                c[i][l] = (0..4).map(|j| a[i][j] * b[j][l]).sum();
            }
        }
        c
    };
    let mut e = [[0.0; 4]; 4];
    let mut term = [[0.0; 4]; 4];
    for i in 0..4 {
        e[i][i] = 1.0;
        term[i][i] = 1.0;
    }
    for n in 1..=14 {
        term = multiply(&term, &m);
        for row in &mut term {
            for x in row.iter_mut() {
                *x /= n as f64;
            }
        }
        for i in 0..4 {
            for l in 0..4 {
                e[i][l] += term[i][l];
            }
        }
    }
    for _ in 0..squarings {
        e = multiply(&e, &e);
    }
    [e[0], e[1]]
}

/// Velocity and acceleration by central differences (one-sided at the ends).
fn derivatives(t: &[f64], x: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let p = x.len();
    let mut v = vec![0.0; p];
    let mut a = vec![0.0; p];
    for (i, (vi, ai)) in v.iter_mut().zip(a.iter_mut()).enumerate() {
        let (lo, hi) = (i.saturating_sub(1), (i + 1).min(p - 1));
        *vi = (x[hi] - x[lo]) / (t[hi] - t[lo]);
        let c = i.clamp(1, p - 2);
        let (h0, h1) = (t[c] - t[c - 1], t[c + 1] - t[c]);
        *ai = 2.0 * (h0 * x[c + 1] - (h0 + h1) * x[c] + h1 * x[c - 1]) / (h0 * h1 * (h0 + h1));
    }
    (v, a)
}

/// Locally weighted regression: each weight on its own, `Σ ψ r f / Σ ψ r²` over the
/// samples (acag-spec §13).
fn locally_weighted_weights(
    activations: &[f64],
    n: usize,
    regressors: &[f64],
    targets: &[f64],
) -> Vec<f64> {
    let mut numerator = vec![0.0; n];
    let mut denominator = vec![0.0; n];
    for (i, (&regressor, &target)) in regressors.iter().zip(targets).enumerate() {
        let row = &activations[i * n..(i + 1) * n];
        for ((num, den), &psi) in numerator.iter_mut().zip(&mut denominator).zip(row) {
            *num += psi * regressor * target;
            *den += psi * regressor * regressor;
        }
    }
    numerator
        .iter()
        .zip(&denominator)
        .map(|(a, b)| if *b > 0.0 { a / b } else { 0.0 })
        .collect()
}

/// Neighbouring basis functions (on each side) whose overlap the least-squares fit keeps: at
/// half-maximum spacing, the activation of a basis this many centres away is below 1e-20.
const BAND: usize = 8;

/// The weights that make the forcing term the rollout evaluates, `Σ ψ w / Σ ψ · r`, closest
/// to `targets` in least squares, with a ridge of 1e-9 of the largest normal-matrix diagonal
/// so that a basis few samples reach stays defined. Locally weighted regression fits each
/// weight as if its basis were alone, which blurs the forcing term wherever it changes
/// within a basis width (a hook, a corner): the reproduction then leaves its target. The
/// normal matrix is banded (`BAND`), solved by a banded Cholesky factorisation.
fn least_squares_weights(
    activations: &[f64],
    n: usize,
    regressors: &[f64],
    targets: &[f64],
) -> Vec<f64> {
    let width = BAND.min(n.saturating_sub(1));
    // Row j holds the normal matrix's entries (j, j..=j + width).
    let mut normal = vec![0.0; n * (width + 1)];
    let mut right = vec![0.0; n];
    let mut phi = vec![0.0; n];
    for (i, (&regressor, &target)) in regressors.iter().zip(targets).enumerate() {
        let row = &activations[i * n..(i + 1) * n];
        let sum: f64 = row.iter().sum();
        if !(sum > 0.0) {
            continue;
        }
        for (f, &psi) in phi.iter_mut().zip(row) {
            *f = psi / sum * regressor;
        }
        for j in 0..n {
            if phi[j] == 0.0 {
                continue;
            }
            right[j] += phi[j] * target;
            for l in j..(j + width + 1).min(n) {
                normal[j * (width + 1) + (l - j)] += phi[j] * phi[l];
            }
        }
    }
    let largest = (0..n).map(|j| normal[j * (width + 1)]).fold(0.0, f64::max);
    let ridge = 1e-9 * largest.max(f64::MIN_POSITIVE);
    for j in 0..n {
        normal[j * (width + 1)] += ridge;
    }
    banded_cholesky_solve(&mut normal, n, width, &mut right);
    right
}

/// Solves `A x = b` in place (`b` becomes `x`) for a symmetric positive definite band matrix
/// stored as rows of its upper band (`a[j * (width + 1) + k]` is `A[j][j + k]`).
fn banded_cholesky_solve(a: &mut [f64], n: usize, width: usize, b: &mut [f64]) {
    let stride = width + 1;
    // Factor A = Uᵀ U, U upper triangular with the same band, overwriting a.
    for j in 0..n {
        let mut diagonal = a[j * stride];
        for i in j.saturating_sub(width)..j {
            let u = a[i * stride + (j - i)];
            diagonal -= u * u;
        }
        let diagonal = diagonal.max(f64::MIN_POSITIVE).sqrt();
        a[j * stride] = diagonal;
        for l in j + 1..(j + width + 1).min(n) {
            let mut value = a[j * stride + (l - j)];
            for i in l.saturating_sub(width)..j {
                value -= a[i * stride + (j - i)] * a[i * stride + (l - i)];
            }
            a[j * stride + (l - j)] = value / diagonal;
        }
    }
    // Uᵀ y = b, then U x = y.
    for j in 0..n {
        let mut value = b[j];
        for i in j.saturating_sub(width)..j {
            value -= a[i * stride + (j - i)] * b[i];
        }
        b[j] = value / a[j * stride];
    }
    for j in (0..n).rev() {
        let mut value = b[j];
        for l in j + 1..(j + width + 1).min(n) {
            value -= a[j * stride + (l - j)] * b[l];
        }
        b[j] = value / a[j * stride];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The largest difference between the first coordinates of two rollouts.
    fn largest_difference(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(a, b)| (a[0] - b[0]).abs())
            .fold(0.0, f64::max)
    }

    /// The spec's prototype started every rollout at rest.
    fn settings(form: DmpForm, basis: usize) -> DmpSettings {
        DmpSettings {
            form,
            basis: BasisCount::Fixed(basis),
            start_at_rest: true,
            ..DmpSettings::default()
        }
    }

    fn grid(duration: f64, dt: f64) -> Vec<f64> {
        let n = (duration / dt).round() as usize;
        (0..=n).map(|i| i as f64 * dt).collect()
    }

    fn zero_weight_dmp(form: DmpForm, tau: f64) -> Dmp {
        let t = grid(tau, 1e-3);
        let y: Vec<Vec<f64>> = t.iter().map(|&ti| vec![ti / tau]).collect();
        let mut dmp = Dmp::fit(&t, &y, &settings(form, 20)).expect("fits");
        dmp.weights = vec![vec![0.0; 20]];
        dmp
    }

    #[test]
    fn zero_weights_reach_the_goal_without_overshoot() {
        // acag-spec §12 item 16.
        // Run for 2τ with τ = 1 s.
        let run = |form| {
            let dmp = zero_weight_dmp(form, 1.0);
            let mut runner = dmp.runner(&[0.0], &[1.0], Some(1.0));
            let mut peak = f64::NEG_INFINITY;
            for _ in 0..2000 {
                peak = peak.max(runner.step(1e-3)[0]);
            }
            (peak, runner.position()[0])
        };
        let (peak, end) = run(DmpForm::Ijspeert);
        assert!(peak <= 1.0 + 1e-9, "overshoot {peak}");
        assert!((end - 1.0).abs() < 1e-6, "{end}");
        let (peak, _) = run(DmpForm::Pastor);
        assert!(peak <= 1.0 + 1e-9, "overshoot {peak}");
    }

    #[test]
    fn exact_integration_is_the_spring_and_dampers_own_solution() {
        // Without forcing, the critically damped spring from rest at 0 to the goal 1 is
        // x(t) = 1 − (1 + ω t) e^{−ω t}, ω = sqrt(k)/τ; the exact substep has it to
        // rounding at any step length, where Euler at 10 ms is off in the third digit.
        let dmp = zero_weight_dmp(DmpForm::Ijspeert, 1.0);
        let omega = dmp.stiffness.sqrt() / dmp.tau;
        let truth = |t: f64| 1.0 - (1.0 + omega * t) * (-omega * t).exp();
        let error = |integration| {
            let dmp = Dmp {
                integration,
                ..dmp.clone()
            };
            let (t, x) = dmp.rollout(&[0.0], &[1.0], 1.0, 1e-2);
            t.iter()
                .zip(&x)
                .map(|(&t, x)| (x[0] - truth(t)).abs())
                .fold(0.0, f64::max)
        };
        assert!(
            error(Integration::Exact) < 1e-12,
            "{}",
            error(Integration::Exact)
        );
        assert!(
            error(Integration::SemiImplicitEuler) > 1e-3,
            "{}",
            error(Integration::SemiImplicitEuler)
        );
    }

    #[test]
    fn a_skill_file_without_integration_keeps_euler() {
        let dmp = zero_weight_dmp(DmpForm::Pastor, 1.0);
        assert_eq!(dmp.integration, Integration::Exact);
        let mut json = serde_json::to_value(&dmp).expect("serialises");
        json.as_object_mut()
            .expect("an object")
            .remove("integration");
        let older: Dmp = serde_json::from_value(json).expect("reads");
        assert_eq!(older.integration, Integration::SemiImplicitEuler);
    }

    fn demo_curve(t: f64) -> f64 {
        use std::f64::consts::PI;
        1.5 * (PI * t / 4.0).sin().powi(2) + 0.3 * (3.0 * PI * t / 2.0).sin() * (PI * t / 2.0).sin()
    }

    fn rms(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
        let s: f64 = a.iter().zip(b).map(|(x, y)| (x[0] - y[0]).powi(2)).sum();
        (s / a.len() as f64).sqrt()
    }

    #[test]
    fn reproduces_a_demonstration_and_forms_agree() {
        // acag-spec §12 item 17.
        let t = grid(2.0, 1e-3);
        let y: Vec<Vec<f64>> = t.iter().map(|&ti| vec![demo_curve(ti)]).collect();
        for (basis, bound) in [(30, 1e-2), (60, 3e-3)] {
            let dmp = Dmp::fit(&t, &y, &settings(DmpForm::Pastor, basis)).expect("fits");
            let (_, x) = dmp.reproduce(1e-3);
            let e = rms(&x, &y);
            assert!(e < bound, "N = {basis}: RMS {e}");
            let ijspeert = Dmp::fit(&t, &y, &settings(DmpForm::Ijspeert, basis)).expect("fits");
            let (_, xi) = ijspeert.reproduce(1e-3);
            let diff = largest_difference(&x, &xi);
            // The same least-squares problem up to the factor g − x0 of every regressor:
            // equal up to the rounding of the solve.
            assert!(diff < 1e-6, "forms differ by {diff}");
        }
    }

    #[test]
    fn least_squares_weights_follow_a_fast_turn_closer_than_locally_weighted() {
        // A hook: a quick reversal in the last fifth, where one weight's basis spans it.
        let t = grid(1.0, 1e-2);
        let y: Vec<Vec<f64>> = t
            .iter()
            .map(|&ti| vec![ti - 0.6 * (-((ti - 0.9) / 0.04).powi(2)).exp()])
            .collect();
        let fit = |fit| {
            let settings = DmpSettings {
                fit,
                ..settings(DmpForm::Pastor, 30)
            };
            let dmp = Dmp::fit(&t, &y, &settings).expect("fits");
            rms(&dmp.reproduce(1e-2).1, &y)
        };
        let (least_squares, locally_weighted) = (
            fit(WeightFit::LeastSquares),
            fit(WeightFit::LocallyWeighted),
        );
        assert!(
            least_squares < 0.5 * locally_weighted,
            "least squares {least_squares}, locally weighted {locally_weighted}"
        );
    }

    #[test]
    fn coinciding_start_and_goal() {
        // acag-spec §12 item 18.
        let t = grid(1.0, 1e-3);
        let y: Vec<Vec<f64>> = t
            .iter()
            .map(|&ti| vec![0.8 * (std::f64::consts::PI * ti).sin()])
            .collect();
        let err = Dmp::fit(&t, &y, &settings(DmpForm::Ijspeert, 30));
        assert!(matches!(err, Err(LearnError::Dmp { .. })), "{err:?}");
        let dmp = Dmp::fit(&t, &y, &settings(DmpForm::Pastor, 30)).expect("fits");
        let max_w = dmp.weights[0].iter().fold(0.0f64, |m, w| m.max(w.abs()));
        assert!(max_w.is_finite() && max_w < 1e3, "{max_w}");
        let (_, x) = dmp.rollout(&[0.0], &[0.05], 1.0, 1e-3);
        let peak = x.iter().map(|r| r[0].abs()).fold(0.0, f64::max);
        assert!(peak > 0.5 && peak < 1.0, "peak {peak}");
    }

    #[test]
    fn slower_rollout_is_the_same_path_in_stretched_time() {
        // acag-spec §12 item 19.
        let t = grid(2.0, 1e-3);
        let y: Vec<Vec<f64>> = t.iter().map(|&ti| vec![demo_curve(ti)]).collect();
        let dmp = Dmp::fit(&t, &y, &settings(DmpForm::Pastor, 30)).expect("fits");
        let (_, fast) = dmp.rollout(&[0.0], &[y[y.len() - 1][0]], 2.0, 1e-3);
        let (_, slow) = dmp.rollout(&[0.0], &[y[y.len() - 1][0]], 4.0, 2e-3);
        let diff = largest_difference(&fast, &slow);
        assert!(diff < 1e-2, "{diff}");
    }

    #[test]
    fn starting_with_the_demonstrations_velocity_follows_a_brisk_start() {
        let t = grid(1.0, 1e-3);
        let y: Vec<Vec<f64>> = t.iter().map(|&ti| vec![(2.0 * ti).sin()]).collect();
        let at_rest = Dmp::fit(&t, &y, &settings(DmpForm::Pastor, 30)).expect("fits");
        let moving = Dmp::fit(
            &t,
            &y,
            &DmpSettings {
                start_at_rest: false,
                ..settings(DmpForm::Pastor, 30)
            },
        )
        .expect("fits");
        assert!((moving.start_velocity[0] - 2.0).abs() < 1e-2);
        let (_, a) = at_rest.reproduce(1e-3);
        let (_, b) = moving.reproduce(1e-3);
        let (ea, eb) = (rms(&a, &y), rms(&b, &y));
        assert!(eb < 0.5 * ea, "with start velocity {eb}, from rest {ea}");
    }

    #[test]
    fn a_new_goal_translates_the_end_and_the_runner_matches_rollout() {
        let t = grid(2.0, 1e-3);
        let y: Vec<Vec<f64>> = t
            .iter()
            .map(|&ti| vec![demo_curve(ti), -demo_curve(ti)])
            .collect();
        let dmp = Dmp::fit(&t, &y, &settings(DmpForm::Pastor, 40)).expect("fits");
        let (_, x) = dmp.rollout(&[0.5, 0.5], &[2.0, -1.0], 2.0, 0.01);
        let end = &x[x.len() - 1];
        assert!(
            (end[0] - 2.0).abs() < 0.02 && (end[1] + 1.0).abs() < 0.02,
            "{end:?}"
        );
        let mut runner = dmp.runner(&[0.5, 0.5], &[2.0, -1.0], Some(2.0));
        for _ in 0..100 {
            runner.step(0.01);
        }
        let (_, y100) = dmp.rollout(&[0.5, 0.5], &[2.0, -1.0], 2.0, 0.01);
        assert!((runner.position()[0] - y100[100][0]).abs() < 1e-9);
    }
}
