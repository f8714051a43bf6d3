//! From a paper trajectory to a checked joint plan at the control rate, before anything moves:
//! the pen path in the base frame (smooth lifts between strokes, approach from above and
//! retreat), IK for every point with warm starts, a joint-space move from where the robot
//! is, and the checks: every point reachable, joints inside their limits by a margin, no jump
//! between consecutive solutions, velocity and acceleration within limits (the whole
//! trajectory slowed down in time when it is too fast, or rejected with the reason).

use nalgebra::{IsometryMatrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::Rejection;
use crate::geometry::ik::{IkSettings, IkSolver, Orientation};
use crate::geometry::model::Chain;
use crate::geometry::plane::PlaneFrame;
use crate::planning::trajectory::{JOINTS_FORMAT, JointTrajectory, Trajectory};

/// Limits and choices of the planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanSettings {
    /// Joint commands per second, Hz (Baxter times out below 5 Hz).
    pub control_rate_hz: f64,
    /// Every planned position stays this far inside the URDF limits, rad.
    pub limit_margin_rad: f64,
    /// Fraction of each URDF velocity limit the plan may use.
    pub velocity_fraction: f64,
    /// Acceleration limit of every joint, rad/s² (URDF 1.0 files carry none).
    pub acceleration_limit_rad_s2: f64,
    /// Slow a too-fast trajectory down in time (true), or reject it (false).
    pub slow_down: bool,
    /// Largest slow-down factor accepted before the trajectory is rejected.
    pub max_slowdown: f64,
    /// Largest change of any joint between consecutive IK solutions of the path, rad: more
    /// means the arm would swing through a different posture between two nearby points.
    pub max_jump_rad: f64,
    /// Time budget of IK per point, ms.
    pub ik_budget_ms: f64,
    /// Position tolerance of IK, m.
    pub ik_tolerance_m: f64,
    /// Nullspace pull toward the preferred posture (0 = none).
    pub nullspace_gain: f64,
    /// Preferred posture for the nullspace pull, rad; mid-range when absent.
    pub preferred_posture: Option<Vec<f64>>,
    /// Shortest joint-space move from the robot's posture to the start, s.
    pub min_move_duration_s: f64,
    /// Time over which the pen lifts off or comes down between strokes, s.
    pub lift_duration_s: f64,
    /// Time over which the trajectory's own motion speeds up from rest and slows down to
    /// rest at its ends (the path is unchanged), s.
    pub ease_s: f64,
}

impl Default for PlanSettings {
    fn default() -> Self {
        Self {
            control_rate_hz: 100.0,
            limit_margin_rad: 0.05,
            velocity_fraction: 0.8,
            acceleration_limit_rad_s2: 4.0,
            slow_down: true,
            max_slowdown: 8.0,
            max_jump_rad: 0.2,
            ik_budget_ms: 5.0,
            ik_tolerance_m: 1e-5,
            nullspace_gain: 0.1,
            preferred_posture: None,
            min_move_duration_s: 1.0,
            lift_duration_s: 0.15,
            ease_s: 0.3,
        }
    }
}

/// The most joint commands one plan streams: 2,000,000 is over half an hour at the highest
/// control rate (1 kHz), five and a half hours at the default 100 Hz, and a few hundred MB of
/// positions, so that no accepted trajectory and settings can exhaust the bridge's memory.
pub const MAX_PLAN_COMMANDS: usize = 2_000_000;

impl PlanSettings {
    /// Checks that every number is usable: positive, and at most a bound that keeps a plan's
    /// time and memory bounded (a plan's length is its trajectory's, stretched by the
    /// slow-down, at the control rate; the IK budget becomes a `Duration`).
    pub fn validate(&self) -> Result<(), Rejection> {
        let positive = [
            // These two have ranges of their own, below.
            ("control_rate_hz", self.control_rate_hz, f64::INFINITY),
            ("velocity_fraction", self.velocity_fraction, f64::INFINITY),
            (
                "acceleration_limit_rad_s2",
                self.acceleration_limit_rad_s2,
                1000.0,
            ),
            ("max_slowdown", self.max_slowdown, 100.0),
            ("max_jump_rad", self.max_jump_rad, std::f64::consts::TAU),
            ("ik_budget_ms", self.ik_budget_ms, 10_000.0),
            ("ik_tolerance_m", self.ik_tolerance_m, 0.1),
            ("min_move_duration_s", self.min_move_duration_s, 60.0),
            ("lift_duration_s", self.lift_duration_s, 10.0),
            ("ease_s", self.ease_s, 10.0),
        ];
        for (name, value, most) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(Rejection::Settings(format!(
                    "{name} must be positive, got {value}"
                )));
            }
            if value > most {
                return Err(Rejection::Settings(format!(
                    "{name} is {}, over its limit of {most}",
                    crate::error::readable(value)
                )));
            }
        }
        if !(5.0..=1000.0).contains(&self.control_rate_hz) {
            return Err(Rejection::Settings(format!(
                "control_rate_hz {} is outside 5–1000 Hz (Baxter times out below 5 Hz)",
                self.control_rate_hz
            )));
        }
        if self.velocity_fraction > 1.0 {
            return Err(Rejection::Settings(format!(
                "velocity_fraction {} would exceed the URDF velocity limits",
                self.velocity_fraction
            )));
        }
        if !(self.limit_margin_rad.is_finite() && self.limit_margin_rad >= 0.0) {
            return Err(Rejection::Settings("limit_margin_rad must be ≥ 0".into()));
        }
        if !(self.nullspace_gain.is_finite() && (0.0..=1.0).contains(&self.nullspace_gain)) {
            return Err(Rejection::Settings(
                "nullspace_gain must be within 0–1".into(),
            ));
        }
        if self.max_slowdown < 1.0 {
            return Err(Rejection::Settings("max_slowdown must be ≥ 1".into()));
        }
        Ok(())
    }
}

/// What the checks found (sent with the `accepted` status) is the wire contract's.
pub use quill_wire::PlanReport;

/// A checked plan: joint positions at the control rate.
#[derive(Debug, Clone, PartialEq)]
pub struct JointPlan {
    /// Joint names.
    pub names: Vec<String>,
    /// Period of the commands, s.
    pub period_s: f64,
    /// Positions at each period, rad; the first is the robot's posture when planned.
    pub positions: Vec<Vec<f64>>,
    /// Pen on the paper at each period.
    pub pen_down: Vec<bool>,
    /// The first command on the pen's path (the approach included); those before it are
    /// the joint-space move from where the robot was.
    pub path_start: usize,
    /// The pen target of every command from `path_start` on, in the paper's coordinates:
    /// `[x, y, height above the paper]`, m. What a splice places on a moved sheet.
    pub paper: Vec<[f64; 3]>,
    /// The trajectory's own time (s) that every command from `path_start` on reads: where a
    /// continuation of the trajectory (`continues`) switches in.
    pub trajectory_t: Vec<f64>,
    /// The pace of the commands still to come as a factor of the planned one: 1 as planned,
    /// changed by a splice that re-times the rest.
    pub pace: f64,
    /// What the checks found.
    pub report: PlanReport,
}

// Defined here rather than beside the payload so that reading payloads (`trajectory`) does
// not depend on planning, nor planning on itself in a loop.
impl JointTrajectory {
    /// The commands of `plan` for `robot`'s `arm`, one sample per control period.
    pub fn from_plan(robot: &str, arm: &str, plan: JointPlan) -> Self {
        JointTrajectory {
            format: JOINTS_FORMAT.into(),
            robot: robot.into(),
            arm: arm.into(),
            t: (0..plan.positions.len())
                .map(|k| k as f64 * plan.period_s)
                .collect(),
            names: plan.names,
            positions: plan.positions,
            pen_down: plan.pen_down,
        }
    }
}

impl JointPlan {
    /// Velocity of command `k` (toward command k + 1; zero for the last), rad/s.
    pub fn velocity(&self, k: usize) -> Vec<f64> {
        match (self.positions.get(k), self.positions.get(k + 1)) {
            (Some(now), Some(next)) => now
                .iter()
                .zip(next)
                .map(|(a, b)| (b - a) / self.period_s)
                .collect(),
            (Some(now), None) => vec![0.0; now.len()],
            _ => Vec::new(),
        }
    }
}

/// One pen-tip target: time (s, before any slow-down), pose, the same point in the paper's
/// coordinates (x, y, height), pen state.
struct Waypoint {
    t: f64,
    pose: IsometryMatrix3<f64>,
    paper: [f64; 3],
    pen_down: bool,
    /// The trajectory's own time this point reads, s (its first for the approach, its last
    /// for the retreat).
    trajectory_t: f64,
}

impl Waypoint {
    fn new(
        (t, trajectory_t): (f64, f64),
        plane: &PlaneFrame,
        xy: [f64; 2],
        height: f64,
        pen_down: bool,
    ) -> Self {
        Waypoint {
            t,
            pose: plane.pen_pose(xy, height),
            paper: [xy[0], xy[1], height],
            pen_down,
            trajectory_t,
        }
    }
}

/// A time map that starts and ends a trajectory at rest without changing its path: the
/// trajectory's clock runs at speed `min_jerk(r / ease)` over the first `ease` seconds of real
/// time r, at speed 1 in the middle, and symmetrically slows to 0 at the end. Real time is
/// `ease` longer than the trajectory.
#[derive(Debug, Clone, Copy)]
struct EaseInOut {
    duration: f64,
    ease: f64,
}

impl EaseInOut {
    fn new(duration: f64, ease: f64) -> Self {
        Self {
            duration,
            ease: ease.min(0.5 * duration).max(0.0),
        }
    }

    fn real_duration(&self) -> f64 {
        self.duration + self.ease
    }

    /// ∫₀ˣ min_jerk(u) du.
    fn ramp_integral(x: f64) -> f64 {
        let x = x.clamp(0.0, 1.0);
        x.powi(4) * (2.5 - 3.0 * x + x * x)
    }

    /// Trajectory time at real time `r` (both from the trajectory's start).
    fn trajectory_time(&self, r: f64) -> f64 {
        let e = self.ease;
        if e <= 0.0 {
            return r.clamp(0.0, self.duration);
        }
        let end = self.real_duration();
        if r <= e {
            e * Self::ramp_integral(r / e)
        } else if r >= end - e {
            self.duration - e * Self::ramp_integral((end - r) / e)
        } else {
            0.5 * e + (r - e)
        }
    }
}

/// Minimum-jerk profile s(u) on [0, 1].
pub(crate) fn min_jerk(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
}

/// Peak velocity and acceleration of a minimum-jerk move, per unit distance and duration.
const MIN_JERK_PEAK_VELOCITY: f64 = 1.875;
const MIN_JERK_PEAK_ACCELERATION: f64 = 5.7735;

/// The pen's height above the paper at every sample: 0 while down, the lift height while up,
/// with minimum-jerk ramps of `ramp_s` at each lift-off and touch-down so that the pen never
/// jumps vertically.
fn pen_heights(trajectory: &Trajectory, lift_m: f64, ramp_s: f64) -> Vec<f64> {
    let n = trajectory.t.len();
    let mut heights = vec![0.0; n];
    let mut i = 0;
    while i < n {
        if trajectory.pen_down[i] {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && !trajectory.pen_down[i] {
            i += 1;
        }
        // Pen up on [start, i): ramps from the neighbouring pen-down samples.
        let before = if start > 0 {
            Some(trajectory.t[start - 1])
        } else {
            None
        };
        let after = if i < n { Some(trajectory.t[i]) } else { None };
        let span = match (before, after) {
            (Some(a), Some(b)) => b - a,
            _ => f64::INFINITY,
        };
        let ramp = ramp_s.min(0.5 * span);
        for (k, height) in heights.iter_mut().enumerate().take(i).skip(start) {
            let t = trajectory.t[k];
            let up = before.map_or(1.0, |a| min_jerk((t - a) / ramp));
            let down = after.map_or(1.0, |b| min_jerk((b - t) / ramp));
            *height = lift_m * up.min(down);
        }
    }
    heights
}

fn waypoints(
    trajectory: &Trajectory,
    plane: &PlaneFrame,
    settings: &PlanSettings,
) -> Vec<Waypoint> {
    let dt = 1.0 / settings.control_rate_hz;
    let heights = pen_heights(trajectory, plane.lift_height_m, settings.lift_duration_s);
    let mut points = Vec::with_capacity(trajectory.t.len() + 200);
    let t0 = trajectory.t[0];
    // Approach: straight down onto the first point, minimum jerk at the approach speed.
    let first = trajectory.xy(0);
    let drop = plane.approach_height_m - heights[0];
    let approach_s = (MIN_JERK_PEAK_VELOCITY * drop / plane.approach_speed_m_s).max(4.0 * dt);
    let approach_steps = (approach_s / dt).ceil() as usize;
    for k in 0..approach_steps {
        let u = k as f64 / approach_steps as f64;
        let height = plane.approach_height_m - drop * min_jerk(u);
        points.push(Waypoint::new(
            (k as f64 * dt, t0),
            plane,
            first,
            height,
            false,
        ));
    }
    let offset = approach_steps as f64 * dt;
    // The trajectory itself, resampled on the control grid through an ease-in/ease-out time
    // map: the path is exactly the requested one, but the pen starts and ends at rest, so
    // that joining the approach and the retreat needs no infinite acceleration.
    let duration = trajectory.duration_s();
    let ease = EaseInOut::new(duration, settings.ease_s);
    let steps = (ease.real_duration() / dt).ceil() as usize;
    let mut sample = 0;
    let mut previous_t = f64::NEG_INFINITY;
    for k in 0..=steps {
        let r = (k as f64 * dt).min(ease.real_duration());
        // The end can fall a rounding error after the last grid time (or on it): one point
        // there, not two a hair apart, whose step would need an all but infinite velocity (a
        // valid trajectory was refused as "too fast: needs inf× more time"). The pen is at
        // rest there (the ease-out), so the point left out is where the kept one is.
        if offset + r <= previous_t + 1e-6 * dt {
            continue;
        }
        previous_t = offset + r;
        let tau = t0 + ease.trajectory_time(r);
        while sample + 2 < trajectory.t.len() && trajectory.t[sample + 1] < tau {
            sample += 1;
        }
        let (ta, tb) = (trajectory.t[sample], trajectory.t[sample + 1]);
        let u = ((tau - ta) / (tb - ta)).clamp(0.0, 1.0);
        let (a, b) = (trajectory.xy(sample), trajectory.xy(sample + 1));
        let xy = [a[0] + (b[0] - a[0]) * u, a[1] + (b[1] - a[1]) * u];
        let height = heights[sample] + (heights[sample + 1] - heights[sample]) * u;
        let down = if u < 1.0 {
            trajectory.pen_down[sample]
        } else {
            trajectory.pen_down[sample + 1]
        };
        points.push(Waypoint::new(
            (offset + r, tau.min(trajectory.t[trajectory.t.len() - 1])),
            plane,
            xy,
            height,
            down && height == 0.0,
        ));
    }
    // Retreat: straight up from the last point.
    let last_index = trajectory.t.len() - 1;
    let last = trajectory.xy(last_index);
    let rise = plane.approach_height_m - heights[last_index];
    let retreat_s = (MIN_JERK_PEAK_VELOCITY * rise / plane.approach_speed_m_s).max(4.0 * dt);
    let retreat_steps = (retreat_s / dt).ceil() as usize;
    let end = offset + ease.real_duration();
    for k in 1..=retreat_steps {
        let u = k as f64 / retreat_steps as f64;
        let height = heights[last_index] + rise * min_jerk(u);
        points.push(Waypoint::new(
            (end + k as f64 * dt, trajectory.t[last_index]),
            plane,
            last,
            height,
            false,
        ));
    }
    points
}

/// Solves the first point and lets the nullspace pull settle there: re-solving from each
/// answer until the posture stops moving, so that the path starts at the posture the pull
/// keeps, instead of drifting toward it during the first points (which shows up as
/// acceleration).
fn settle(
    solver: &mut IkSolver,
    target: &IsometryMatrix3<f64>,
    seed: &[f64],
) -> Result<crate::geometry::ik::IkSolution, crate::error::IkError> {
    let mut solution = solver.solve(target, seed)?;
    for _ in 0..500 {
        let next = solver.solve(target, &solution.q)?;
        let change = next
            .q
            .iter()
            .zip(&solution.q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        solution = next;
        if change < 1e-7 {
            break;
        }
    }
    Ok(solution)
}

/// The IK solver of the pen's path under `settings`: the pen's axis along the tool's z, any
/// turn about it.
pub(crate) fn path_solver(chain: &Chain, settings: &PlanSettings) -> Result<IkSolver, Rejection> {
    let ik_settings = IkSettings {
        position_tolerance_m: settings.ik_tolerance_m,
        rotation_tolerance_rad: settings.ik_tolerance_m * 10.0,
        time_budget: std::time::Duration::from_secs_f64(settings.ik_budget_ms / 1e3),
        orientation: Orientation::AxisFree(Vector3::z_axis()),
        nullspace_gain: settings.nullspace_gain,
        preferred: settings.preferred_posture.clone(),
        limit_margin: settings.limit_margin_rad,
        ..IkSettings::default()
    };
    IkSolver::new(chain.clone(), ik_settings).map_err(|e| Rejection::Settings(e.to_string()))
}

/// Plans `trajectory` for the arm `chain` (whose tool frame is the pen tip), starting from
/// the robot's current joint positions `current`.
pub fn plan(
    chain: &Chain,
    plane: &PlaneFrame,
    trajectory: &Trajectory,
    current: &[f64],
    settings: &PlanSettings,
) -> Result<JointPlan, Rejection> {
    plan_within(
        chain,
        plane,
        trajectory,
        current,
        settings,
        MAX_PLAN_COMMANDS,
    )
}

/// [`plan`] with at most `max_commands` commands (apart from tests, [`MAX_PLAN_COMMANDS`]:
/// a plan that reaches that bound needs over a million IK solves first, so the tests check
/// the bound's arithmetic on a small one).
fn plan_within(
    chain: &Chain,
    plane: &PlaneFrame,
    trajectory: &Trajectory,
    current: &[f64],
    settings: &PlanSettings,
    max_commands: usize,
) -> Result<JointPlan, Rejection> {
    settings.validate()?;
    trajectory
        .validate()
        .map_err(|e| Rejection::Payload(e.to_string()))?;
    chain
        .check_positions(current)
        .map_err(|e| Rejection::Payload(format!("robot state: {e}")))?;
    let dof = chain.dof();
    let limits = chain.limits();
    let dt = 1.0 / settings.control_rate_hz;

    let mut solver = path_solver(chain, settings)?;

    // IK along the path, each point seeded by the one before.
    let targets = waypoints(trajectory, plane, settings);
    let mut solutions: Vec<Vec<f64>> = Vec::with_capacity(targets.len());
    let mut unreachable = Vec::new();
    let mut max_ik_error: f64 = 0.0;
    let mut seed = current.to_vec();
    for (index, target) in targets.iter().enumerate() {
        let solved = if index == 0 {
            settle(&mut solver, &target.pose, &seed)
        } else {
            solver.solve(&target.pose, &seed)
        };
        match solved {
            Ok(solution) => {
                max_ik_error = max_ik_error.max(solution.position_error_m);
                seed.clone_from(&solution.q);
                solutions.push(solution.q);
            }
            Err(error) => {
                let (xy, height) =
                    plane.to_paper(&nalgebra::Point3::from(target.pose.translation.vector));
                unreachable.push((index, xy, height, error.to_string()));
                solutions.push(seed.clone());
            }
        }
    }
    if let Some((index, xy, height, detail)) = unreachable.first() {
        return Err(Rejection::Unreachable {
            count: unreachable.len(),
            points: targets.len(),
            first_index: *index,
            first_point_m: [xy[0], xy[1], *height],
            detail: detail.clone(),
        });
    }

    // No jumps: consecutive solutions of nearby points must be nearby postures.
    let mut max_step: f64 = 0.0;
    for (i, pair) in solutions.windows(2).enumerate() {
        for j in 0..dof {
            let step = (pair[1][j] - pair[0][j]).abs();
            max_step = max_step.max(step);
            if step > settings.max_jump_rad {
                return Err(Rejection::Jump {
                    joint: chain.joint_names()[j].clone(),
                    from_index: i,
                    step_rad: step,
                    limit_rad: settings.max_jump_rad,
                });
            }
        }
    }

    // Velocity and acceleration of the path as requested; the slow-down factor s scales
    // velocities by 1/s and accelerations by 1/s².
    let times: Vec<f64> = targets.iter().map(|w| w.t).collect();
    let mut peak_velocity = vec![0.0f64; dof];
    let mut peak_acceleration = vec![0.0f64; dof];
    for i in 1..solutions.len() {
        let h = times[i] - times[i - 1];
        for j in 0..dof {
            let v = (solutions[i][j] - solutions[i - 1][j]) / h;
            peak_velocity[j] =
                peak_velocity[j].max(v.abs() / (settings.velocity_fraction * limits[j].velocity));
            if i + 1 < solutions.len() {
                let h2 = times[i + 1] - times[i];
                let v2 = (solutions[i + 1][j] - solutions[i][j]) / h2;
                let a = (v2 - v) / (0.5 * (h + h2));
                if a.abs() > settings.acceleration_limit_rad_s2 {
                    tracing::debug!(
                        point = i,
                        joint = j,
                        acceleration = a,
                        "over the acceleration limit"
                    );
                }
                peak_acceleration[j] =
                    peak_acceleration[j].max(a.abs() / settings.acceleration_limit_rad_s2);
            }
        }
    }
    let velocity_ratio = peak_velocity.iter().copied().fold(0.0, f64::max);
    let acceleration_ratio = peak_acceleration.iter().copied().fold(0.0, f64::max);
    let required = velocity_ratio.max(acceleration_ratio.sqrt()).max(1.0);
    if required > 1.0 + 1e-9 && (!settings.slow_down || required > settings.max_slowdown) {
        return Err(Rejection::TooFast {
            required_slowdown: required,
            max_slowdown: if settings.slow_down {
                settings.max_slowdown
            } else {
                1.0
            },
            velocity_fraction: velocity_ratio,
            acceleration_fraction: acceleration_ratio,
        });
    }
    // Round the factor up a little so that the resampled stream keeps a margin.
    let slowdown = if required > 1.0 { required * 1.01 } else { 1.0 };

    // The move from the robot's posture to the first point, minimum jerk, as long as the
    // slowest joint needs.
    let start = &solutions[0];
    let mut move_s: f64 = 0.0;
    for j in 0..dof {
        let distance = (start[j] - current[j]).abs();
        let by_velocity =
            MIN_JERK_PEAK_VELOCITY * distance / (settings.velocity_fraction * limits[j].velocity);
        let by_acceleration =
            (MIN_JERK_PEAK_ACCELERATION * distance / settings.acceleration_limit_rad_s2).sqrt();
        move_s = move_s.max(by_velocity).max(by_acceleration);
    }
    let needs_move = start.iter().zip(current).any(|(a, b)| (a - b).abs() > 1e-9);
    let move_s = if needs_move {
        move_s.max(settings.min_move_duration_s)
    } else {
        0.0
    };
    let move_steps = (move_s / dt).ceil() as usize;
    let commands = (move_s + (times[times.len() - 1] - times[0]) * slowdown) / dt;
    if commands > max_commands as f64 {
        return Err(Rejection::Payload(format!(
            "the plan would stream about {commands:.0} commands ({:.0} s at {} Hz), over the \
             limit of {max_commands}",
            commands * dt,
            settings.control_rate_hz
        )));
    }

    let mut positions =
        Vec::with_capacity(move_steps + (times[times.len() - 1] * slowdown / dt) as usize + 2);
    let mut pen_down = Vec::with_capacity(positions.capacity());
    let mut paper = Vec::with_capacity(positions.capacity());
    let mut trajectory_t = Vec::with_capacity(positions.capacity());
    for k in 0..move_steps {
        let s = min_jerk(k as f64 / move_steps as f64);
        positions.push(
            current
                .iter()
                .zip(start)
                .map(|(a, b)| a + (b - a) * s)
                .collect::<Vec<_>>(),
        );
        pen_down.push(false);
    }
    // The path, stretched by the slow-down and resampled at the control period.
    let t_first = times[0];
    let total = (times[times.len() - 1] - t_first) * slowdown;
    let steps = (total / dt).floor() as usize;
    let mut segment = 0;
    for k in 0..=steps {
        let t = t_first + (k as f64 * dt) / slowdown;
        while segment + 2 < times.len() && times[segment + 1] < t {
            segment += 1;
        }
        let (ta, tb) = (times[segment], times[segment + 1]);
        let u = ((t - ta) / (tb - ta)).clamp(0.0, 1.0);
        let (a, b) = (&solutions[segment], &solutions[segment + 1]);
        positions.push(a.iter().zip(b).map(|(x, y)| x + (y - x) * u).collect());
        pen_down.push(targets[segment].pen_down && (u < 1.0 || targets[segment + 1].pen_down));
        let (pa, pb) = (targets[segment].paper, targets[segment + 1].paper);
        paper.push(std::array::from_fn(|i| pa[i] + (pb[i] - pa[i]) * u));
        let (ta, tb) = (
            targets[segment].trajectory_t,
            targets[segment + 1].trajectory_t,
        );
        trajectory_t.push(ta + (tb - ta) * u);
    }
    if steps as f64 * dt < total - 1e-12 {
        positions.push(solutions[solutions.len() - 1].clone());
        pen_down.push(false);
        paper.push(targets[targets.len() - 1].paper);
        trajectory_t.push(targets[targets.len() - 1].trajectory_t);
    }

    // The stream itself, checked against the hard URDF limits: what is sent is what counts.
    let mut min_distance = vec![f64::INFINITY; dof];
    let mut stream_velocity = vec![0.0f64; dof];
    for (k, row) in positions.iter().enumerate() {
        for j in 0..dof {
            let l = &limits[j];
            if row[j] < l.lower || row[j] > l.upper {
                return Err(Rejection::JointLimit {
                    joint: chain.joint_names()[j].clone(),
                    index: k,
                    value_rad: row[j],
                    lower_rad: l.lower,
                    upper_rad: l.upper,
                });
            }
            min_distance[j] = min_distance[j].min((row[j] - l.lower).min(l.upper - row[j]));
            if k > 0 {
                let v = (row[j] - positions[k - 1][j]).abs() / dt;
                stream_velocity[j] = stream_velocity[j].max(v / l.velocity);
                if v > l.velocity {
                    return Err(Rejection::TooFast {
                        required_slowdown: v / l.velocity,
                        max_slowdown: settings.max_slowdown,
                        velocity_fraction: v / l.velocity,
                        acceleration_fraction: acceleration_ratio,
                    });
                }
            }
        }
    }
    let report = PlanReport {
        trajectory_samples: trajectory.t.len(),
        points: targets.len(),
        max_ik_error_m: max_ik_error,
        min_limit_distance_rad: min_distance,
        peak_velocity_fraction: stream_velocity,
        peak_acceleration_fraction: peak_acceleration
            .iter()
            .map(|a| a / (slowdown * slowdown))
            .collect(),
        max_step_rad: max_step,
        slowdown,
        move_duration_s: move_steps as f64 * dt,
        duration_s: (positions.len().saturating_sub(1)) as f64 * dt,
    };
    Ok(JointPlan {
        names: chain.joint_names().to_vec(),
        period_s: dt,
        positions,
        pen_down,
        path_start: move_steps,
        paper,
        trajectory_t,
        pace: 1.0,
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::model::Arm;
    use crate::geometry::plane::{PenTool, WritingPlane};
    use quill_testkit::circle;

    fn setup() -> (Chain, PlaneFrame, Vec<f64>) {
        let chain = Chain::baxter(Arm::Left)
            .unwrap()
            .with_tool(PenTool::default().tool_frame());
        let plane = WritingPlane::default().frame().unwrap();
        let current = vec![-0.6, -0.5, -0.2, 1.3, 0.2, 0.9, 0.0];
        (chain, plane, current)
    }

    #[test]
    fn the_control_grid_never_repeats_an_instant_whatever_the_duration() {
        let (_, plane, _) = setup();
        let settings = PlanSettings::default();
        // Durations on a 10 ms grid, as rollouts have them: some end where the last grid
        // time rounds up past the end (18.71 s, a composed 永口, was one).
        for centiseconds in 50..=2000 {
            let duration = f64::from(centiseconds) / 100.0;
            let points = waypoints(&circle(40, 0.02, duration), &plane, &settings);
            let repeated = points
                .windows(2)
                .position(|w| w[1].t - w[0].t < 1e-6 / settings.control_rate_hz);
            assert_eq!(repeated, None, "duration {duration} s: a time repeats");
        }
    }

    #[test]
    fn a_plan_longer_than_the_command_limit_is_refused_before_it_is_built() {
        let (chain, plane, current) = setup();
        let trajectory = circle(301, 0.03, 3.0);
        let settings = PlanSettings::default();
        let full = plan(&chain, &plane, &trajectory, &current, &settings).unwrap();
        let length = full.positions.len();
        // The estimate the guard uses is the plan's length to within its rounding.
        let within = plan_within(&chain, &plane, &trajectory, &current, &settings, length + 2)
            .expect("a limit just above the plan's length lets it through");
        assert_eq!(within.positions.len(), length);
        let limit = length - length / 10;
        match plan_within(&chain, &plane, &trajectory, &current, &settings, limit) {
            Err(Rejection::Payload(message)) => {
                assert!(
                    message.contains(&format!("over the limit of {limit}"))
                        && message.contains("100 Hz"),
                    "{message}"
                );
            }
            other => panic!("expected a payload rejection, got {other:?}"),
        }
    }

    #[test]
    fn a_circle_is_planned_on_the_paper_within_all_limits() {
        let (chain, plane, current) = setup();
        let trajectory = circle(301, 0.03, 3.0);
        let plan = plan(
            &chain,
            &plane,
            &trajectory,
            &current,
            &PlanSettings::default(),
        )
        .unwrap();
        assert_eq!(plan.positions[0], current);
        assert!(plan.report.slowdown == 1.0, "{:?}", plan.report);
        // Pen-down commands put the pen tip on the circle.
        let mut checked = 0;
        for (q, down) in plan.positions.iter().zip(&plan.pen_down) {
            if *down {
                let tip = chain.tool_pose(q);
                let (xy, height) = plane.to_paper(&nalgebra::Point3::from(tip.translation.vector));
                let radius = ((xy[0] - 0.05).powi(2) + (xy[1] - 0.05).powi(2)).sqrt();
                assert!((radius - 0.03).abs() < 1e-4, "radius {radius}");
                assert!(height.abs() < 1e-4);
                checked += 1;
            }
        }
        assert!(checked > 290);
        for j in 0..7 {
            assert!(plan.report.peak_velocity_fraction[j] <= 0.8 + 1e-9);
            assert!(plan.report.min_limit_distance_rad[j] >= 0.05 - 1e-9);
        }
    }

    #[test]
    fn a_too_fast_trajectory_is_slowed_down_or_rejected() {
        let (chain, plane, current) = setup();
        let fast = circle(61, 0.04, 0.6);
        let slowed = plan(&chain, &plane, &fast, &current, &PlanSettings::default()).unwrap();
        assert!(slowed.report.slowdown > 1.0);
        assert!(
            slowed
                .report
                .peak_velocity_fraction
                .iter()
                .all(|v| *v <= 1.0)
        );
        let strict = PlanSettings {
            slow_down: false,
            ..PlanSettings::default()
        };
        match plan(&chain, &plane, &fast, &current, &strict) {
            Err(Rejection::TooFast {
                required_slowdown, ..
            }) => assert!(required_slowdown > 1.0),
            other => panic!("expected TooFast, got {other:?}"),
        }
    }

    #[test]
    fn an_unreachable_point_rejects_the_whole_trajectory_and_names_it() {
        let (chain, plane, current) = setup();
        let mut trajectory = circle(101, 0.03, 2.0);
        trajectory.p[50] = vec![2.0, 2.0];
        match plan(
            &chain,
            &plane,
            &trajectory,
            &current,
            &PlanSettings::default(),
        ) {
            Err(Rejection::Unreachable {
                first_point_m,
                count,
                ..
            }) => {
                assert!(count >= 1);
                // Resampling puts the first unreachable point between the far one and its
                // neighbour: well off the reachable paper either way.
                assert!(first_point_m[0] > 0.5, "{first_point_m:?}");
            }
            other => panic!("expected Unreachable, got {other:?}"),
        }
    }

    #[test]
    fn settings_past_their_bounds_are_refused_before_anything_is_planned() {
        let (chain, plane, current) = setup();
        let trajectory = circle(31, 0.03, 1.0);
        for (settings, expected) in [
            (
                PlanSettings {
                    ik_budget_ms: 1e300,
                    ..PlanSettings::default()
                },
                "ik_budget_ms is 1e300, over its limit of 10000",
            ),
            (
                PlanSettings {
                    max_slowdown: 1e9,
                    ..PlanSettings::default()
                },
                "max_slowdown is 1e9, over its limit of 100",
            ),
            (
                PlanSettings {
                    min_move_duration_s: 1e300,
                    ..PlanSettings::default()
                },
                "min_move_duration_s is 1e300, over its limit of 60",
            ),
            (
                PlanSettings {
                    ik_budget_ms: -1.0,
                    ..PlanSettings::default()
                },
                "ik_budget_ms must be positive, got -1",
            ),
        ] {
            let message = plan(&chain, &plane, &trajectory, &current, &settings)
                .unwrap_err()
                .to_string();
            assert!(message.contains(expected), "{message}");
        }
    }

    #[test]
    fn the_ease_map_is_monotone_continuous_and_covers_the_trajectory() {
        let ease = EaseInOut::new(2.0, 0.3);
        assert_eq!(ease.trajectory_time(0.0), 0.0);
        assert!((ease.trajectory_time(ease.real_duration()) - 2.0).abs() < 1e-12);
        let mut previous = 0.0;
        for k in 1..=2300 {
            let t = ease.trajectory_time(k as f64 * 1e-3);
            assert!(t >= previous && t - previous <= 1e-3 + 1e-12);
            previous = t;
        }
        // Continuous where the pieces meet.
        for r in [0.3, 2.0] {
            assert!((ease.trajectory_time(r - 1e-9) - ease.trajectory_time(r + 1e-9)).abs() < 1e-8);
        }
    }

    #[test]
    fn pen_lifts_smoothly_between_strokes() {
        let mut trajectory = circle(101, 0.03, 2.0);
        for down in &mut trajectory.pen_down[40..60] {
            *down = false;
        }
        let heights = pen_heights(&trajectory, 0.015, 0.15);
        assert_eq!(heights[39], 0.0);
        assert!(heights[40] > 0.0 && heights[40] < 0.005);
        assert!((heights[50] - 0.015).abs() < 1e-12);
        for pair in heights.windows(2) {
            assert!((pair[1] - pair[0]).abs() < 0.004);
        }
    }
}
