//! Inverse kinematics of a [`Chain`]'s tool frame: Levenberg–Marquardt with the adaptive
//! damping of Sugihara (2011), λ = μ·(½‖e‖² + λ̄), on the 6×6 system J Jᵀ + λI.
//!
//! What it adds over a plain damped-least-squares loop:
//! - joint limits as box constraints: steps are clamped, and joints that sit on a limit and are
//!   pushed further out are taken out of the step (their Jacobian column zeroed) so that the
//!   other joints carry the motion instead of the solver stalling on the limit;
//! - a nullspace bias toward a preferred posture, projected through the same damped system;
//! - warm starts (the seed is the previous point of a trajectory), then random restarts
//!   within the limits until a time budget runs out;
//! - a 5-DOF mode ([`Orientation::AxisFree`]) that constrains only a tool axis (the pen's) and
//!   leaves rotation about it free.

use std::time::{Duration, Instant};

use nalgebra::{Cholesky, IsometryMatrix3, Matrix6, Matrix6xX, Unit, Vector3, Vector6};

use crate::error::IkError;
use crate::geometry::kinematics::rotation_log;
use crate::geometry::model::{Chain, JointLimits, MAX_MOVING_JOINTS};

/// Which part of the target orientation is constrained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Orientation {
    /// The full 6-D pose.
    Full,
    /// Only the direction of `axis` (a unit vector in the tool frame, e.g. the pen's axis);
    /// rotation about it is free (5-DOF).
    AxisFree(Unit<Vector3<f64>>),
}

/// Settings of the solver.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSettings {
    /// Largest accepted position error of the tool point, m.
    pub position_tolerance_m: f64,
    /// Largest accepted orientation error, rad.
    pub rotation_tolerance_rad: f64,
    /// Wall-clock budget of one [`IkSolver::solve`] call, restarts included.
    pub time_budget: Duration,
    /// Iterations of one attempt before it counts as stuck and a restart is drawn.
    pub iterations_per_attempt: usize,
    /// Which part of the orientation is constrained.
    pub orientation: Orientation,
    /// Gain of the pull toward `preferred` in the nullspace (0 = off), per iteration.
    pub nullspace_gain: f64,
    /// Preferred posture for the nullspace bias; the middle of the range when `None`.
    pub preferred: Option<Vec<f64>>,
    /// Solutions stay this far inside every joint limit, rad (or m).
    pub limit_margin: f64,
    /// Seed of the restart generator (restarts are reproducible for a seed).
    pub seed: u64,
}

impl Default for IkSettings {
    fn default() -> Self {
        Self {
            position_tolerance_m: 1e-5,
            rotation_tolerance_rad: 1e-5,
            time_budget: Duration::from_millis(5),
            iterations_per_attempt: 60,
            orientation: Orientation::Full,
            nullspace_gain: 0.0,
            preferred: None,
            limit_margin: 0.0,
            seed: 0x5eed_1c0d_e5a1_7a11,
        }
    }
}

/// A solution and how it was found.
#[derive(Debug, Clone, PartialEq)]
pub struct IkSolution {
    /// Joint positions, within the limits (minus the margin).
    pub q: Vec<f64>,
    /// Remaining position error, m.
    pub position_error_m: f64,
    /// Remaining orientation error, rad.
    pub rotation_error_rad: f64,
    /// Iterations over all attempts.
    pub iterations: usize,
    /// Random restarts used (0 = solved from the seed).
    pub restarts: usize,
}

/// SplitMix64: a small, fast generator for restart postures (no external dependency).
#[derive(Debug, Clone)]
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The solver: a chain, its settings and reusable work space.
#[derive(Debug, Clone)]
pub struct IkSolver {
    chain: Chain,
    settings: IkSettings,
    bounds: Vec<JointLimits>,
    preferred: Vec<f64>,
    jacobian: Matrix6xX<f64>,
    random: SplitMix64,
}

/// Pose error: position (m) and orientation (rad), both in the base frame.
fn pose_error(
    current: &IsometryMatrix3<f64>,
    target: &IsometryMatrix3<f64>,
    orientation: Orientation,
) -> Vector6<f64> {
    let position = target.translation.vector - current.translation.vector;
    let rotation = match orientation {
        Orientation::Full => rotation_log(&(target.rotation * current.rotation.inverse())),
        Orientation::AxisFree(axis) => {
            let now = current.rotation * axis.into_inner();
            let want = target.rotation * axis.into_inner();
            let cross = now.cross(&want);
            let sine = cross.norm();
            let angle = sine.atan2(now.dot(&want));
            if sine > 1e-12 {
                cross * (angle / sine)
            } else if angle > 1.0 {
                // Exactly opposite: turn about any axis perpendicular to the current one.
                let helper = if now.x.abs() < 0.9 {
                    Vector3::x()
                } else {
                    Vector3::y()
                };
                now.cross(&helper).normalize() * angle
            } else {
                Vector3::zeros()
            }
        }
    };
    Vector6::new(
        position.x, position.y, position.z, rotation.x, rotation.y, rotation.z,
    )
}

fn split_norms(error: &Vector6<f64>) -> (f64, f64) {
    (
        error.fixed_rows::<3>(0).norm(),
        error.fixed_rows::<3>(3).norm(),
    )
}

impl IkSolver {
    /// A solver for `chain` (whose tool frame is the point solved for).
    pub fn new(chain: Chain, settings: IkSettings) -> Result<Self, IkError> {
        let dof = chain.dof();
        let bounds: Vec<JointLimits> = chain
            .limits()
            .iter()
            .map(|l| JointLimits {
                lower: l.lower + settings.limit_margin,
                upper: l.upper - settings.limit_margin,
                velocity: l.velocity,
            })
            .collect();
        if let Some((index, _)) = bounds.iter().enumerate().find(|(_, b)| b.lower > b.upper) {
            return Err(IkError::Settings(format!(
                "limit margin {} rad leaves no range for joint {}",
                settings.limit_margin,
                chain.joint_names()[index]
            )));
        }
        let preferred = match &settings.preferred {
            Some(p) if p.len() == dof && p.iter().all(|v| v.is_finite()) => p.clone(),
            Some(p) => {
                return Err(IkError::Settings(format!(
                    "preferred posture has {} finite values, the chain {dof} joints",
                    p.iter().filter(|v| v.is_finite()).count()
                )));
            }
            None => chain.mid_range(),
        };
        Ok(Self {
            jacobian: Matrix6xX::zeros(dof),
            random: SplitMix64(settings.seed),
            chain,
            settings,
            bounds,
            preferred,
        })
    }

    /// The chain solved for.
    pub fn chain(&self) -> &Chain {
        &self.chain
    }

    /// The settings.
    pub fn settings(&self) -> &IkSettings {
        &self.settings
    }

    /// Replaces the preferred posture of the nullspace bias.
    pub fn set_preferred(&mut self, preferred: &[f64]) {
        if preferred.len() == self.preferred.len() {
            self.preferred.copy_from_slice(preferred);
        }
    }

    /// Solves for the tool pose `target`, starting from `seed` (e.g. the previous point of
    /// a trajectory), then from random postures until the time budget is spent.
    pub fn solve(
        &mut self,
        target: &IsometryMatrix3<f64>,
        seed: &[f64],
    ) -> Result<IkSolution, IkError> {
        let dof = self.chain.dof();
        self.chain.check_positions(seed).map_err(IkError::Seed)?;
        if !target.to_homogeneous().iter().all(|v| v.is_finite()) {
            return Err(IkError::Target("the target pose is not finite".into()));
        }
        let started = Instant::now();
        let mut q = [0.0; MAX_MOVING_JOINTS];
        for (j, value) in seed.iter().enumerate() {
            q[j] = value.clamp(self.bounds[j].lower, self.bounds[j].upper);
        }
        let mut iterations = 0;
        let mut best = (f64::INFINITY, f64::INFINITY);
        for restart in 0.. {
            if restart > 0 {
                for (j, bound) in self.bounds.iter().enumerate() {
                    q[j] = bound.lower + (bound.upper - bound.lower) * self.random.next_unit();
                }
            }
            // The attempt from the seed always runs in full: a warm start next to the answer
            // must not fail because the thread was descheduled; restarts are what the
            // budget bounds.
            let deadline = if restart == 0 { None } else { Some(started) };
            let outcome = self.attempt(target, &mut q[..dof], &mut iterations, deadline);
            let (position, rotation) = outcome;
            if position <= self.settings.position_tolerance_m
                && rotation <= self.settings.rotation_tolerance_rad
            {
                return Ok(IkSolution {
                    q: q[..dof].to_vec(),
                    position_error_m: position,
                    rotation_error_rad: rotation,
                    iterations,
                    restarts: restart,
                });
            }
            if position + rotation < best.0 + best.1 {
                best = (position, rotation);
            }
            if started.elapsed() >= self.settings.time_budget {
                break;
            }
        }
        Err(IkError::NotFound {
            position_error_m: best.0,
            rotation_error_rad: best.1,
            iterations,
        })
    }

    /// One Levenberg–Marquardt descent from `q`; returns the final (position, rotation) error.
    fn attempt(
        &mut self,
        target: &IsometryMatrix3<f64>,
        q: &mut [f64],
        iterations: &mut usize,
        started: Option<Instant>,
    ) -> (f64, f64) {
        let dof = q.len();
        let orientation = self.settings.orientation;
        let tolerance = (
            self.settings.position_tolerance_m,
            self.settings.rotation_tolerance_rad,
        );
        // λ̄ of Sugihara's damping, in m²: small against Baxter's J Jᵀ eigenvalues (~0.01–1).
        let damping_floor = 1e-6;
        let mut multiplier = 1.0;
        let mut pose = self.chain.tool_pose_and_jacobian(q, &mut self.jacobian);
        let mut error = pose_error(&pose, target, orientation);
        let mut energy = 0.5 * error.norm_squared();
        let mut step = [0.0; MAX_MOVING_JOINTS];
        let mut trial = [0.0; MAX_MOVING_JOINTS];
        let mut free = [true; MAX_MOVING_JOINTS];
        // With a nullspace pull, every solve takes at least one step, so that the pull acts
        // at the same rate at every point of a trajectory; steps taken only when the task
        // error crosses the tolerance would move the redundant joints in irregular jerks.
        let pulling = self.settings.nullspace_gain > 0.0;
        let within = |(p, r): (f64, f64)| p <= tolerance.0 && r <= tolerance.1;
        for iteration in 0..self.settings.iterations_per_attempt {
            let (position, rotation) = split_norms(&error);
            if within((position, rotation)) && !(pulling && iteration == 0) {
                return (position, rotation);
            }
            let out_of_time = started.is_some_and(|s| s.elapsed() >= self.settings.time_budget);
            if out_of_time || multiplier > 1e8 {
                return (position, rotation);
            }
            *iterations += 1;
            if let Orientation::AxisFree(axis) = orientation {
                // Rotation about the free axis is no error: project it out of the Jacobian.
                let now = pose.rotation * axis.into_inner();
                for j in 0..dof {
                    let mut column = self.jacobian.column_mut(j);
                    let angular = Vector3::new(column[3], column[4], column[5]);
                    let projected = angular - now * now.dot(&angular);
                    column[3] = projected.x;
                    column[4] = projected.y;
                    column[5] = projected.z;
                }
            }
            free[..dof].fill(true);
            let lambda = multiplier * (energy + damping_floor);
            // Solve with every joint free, then again without the joints that the step pushes
            // through their limits.
            for _pass in 0..2 {
                if !self.damped_step(&error, lambda, &free[..dof], q, &mut step[..dof]) {
                    break;
                }
                let mut blocked = false;
                for j in 0..dof {
                    let b = &self.bounds[j];
                    if free[j]
                        && ((q[j] <= b.lower && step[j] < 0.0)
                            || (q[j] >= b.upper && step[j] > 0.0))
                    {
                        free[j] = false;
                        blocked = true;
                    }
                }
                if !blocked {
                    break;
                }
            }
            for j in 0..dof {
                trial[j] = (q[j] + step[j]).clamp(self.bounds[j].lower, self.bounds[j].upper);
            }
            let trial_pose = self.chain.tool_pose(&trial[..dof]);
            let trial_error = pose_error(&trial_pose, target, orientation);
            let trial_energy = 0.5 * trial_error.norm_squared();
            if trial_energy < energy || (pulling && within(split_norms(&trial_error))) {
                q.copy_from_slice(&trial[..dof]);
                pose = self.chain.tool_pose_and_jacobian(q, &mut self.jacobian);
                error = pose_error(&pose, target, orientation);
                energy = 0.5 * error.norm_squared();
                multiplier = (multiplier * 0.25).max(1e-3);
            } else {
                multiplier *= 8.0;
            }
        }
        split_norms(&error)
    }

    /// dq = Jᵀ (J Jᵀ + λI)⁻¹ e over the free joints, plus the projected nullspace pull.
    /// Returns false when the system cannot be factored.
    fn damped_step(
        &self,
        error: &Vector6<f64>,
        lambda: f64,
        free: &[bool],
        q: &[f64],
        step: &mut [f64],
    ) -> bool {
        let dof = q.len();
        let mut system = Matrix6::from_diagonal_element(lambda);
        for j in 0..dof {
            if !free[j] {
                continue;
            }
            let column = self.jacobian.column(j);
            for r in 0..6 {
                for c in r..6 {
                    system[(r, c)] += column[r] * column[c];
                }
            }
        }
        for r in 0..6 {
            for c in 0..r {
                system[(r, c)] = system[(c, r)];
            }
        }
        let Some(factor) = Cholesky::new(system) else {
            return false;
        };
        let weights = factor.solve(error);
        for j in 0..dof {
            step[j] = if free[j] {
                self.jacobian.column(j).dot(&weights)
            } else {
                0.0
            };
        }
        let gain = self.settings.nullspace_gain;
        if gain > 0.0 {
            // z − Jᵀ(J Jᵀ + λI)⁻¹ J z: the pull toward the preferred posture, minus what of it
            // would disturb the task.
            let mut pull = [0.0; MAX_MOVING_JOINTS];
            let mut task = Vector6::zeros();
            for j in 0..dof {
                if free[j] {
                    pull[j] = gain * (self.preferred[j] - q[j]);
                    task += self.jacobian.column(j) * pull[j];
                }
            }
            let back = factor.solve(&task);
            for j in 0..dof {
                if free[j] {
                    step[j] += pull[j] - self.jacobian.column(j).dot(&back);
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::model::Arm;

    fn random_configuration(chain: &Chain, random: &mut SplitMix64) -> Vec<f64> {
        chain
            .limits()
            .iter()
            .map(|l| l.lower + (l.upper - l.lower) * random.next_unit())
            .collect()
    }

    #[test]
    fn solves_random_reachable_poses_within_tolerance_and_limits() {
        let chain = Chain::baxter(Arm::Left).unwrap();
        let mut solver = IkSolver::new(chain.clone(), IkSettings::default()).unwrap();
        let mut random = SplitMix64(7);
        let seed = chain.mid_range();
        let mut solved = 0;
        for _ in 0..200 {
            let q = random_configuration(&chain, &mut random);
            let target = chain.tool_pose(&q);
            if let Ok(solution) = solver.solve(&target, &seed) {
                solved += 1;
                let reached = chain.tool_pose(&solution.q);
                assert!((reached.translation.vector - target.translation.vector).norm() <= 1e-5);
                let rotation = rotation_log(&(target.rotation * reached.rotation.inverse())).norm();
                assert!(rotation <= 1e-5);
                for (value, limit) in solution.q.iter().zip(chain.limits()) {
                    assert!(*value >= limit.lower && *value <= limit.upper);
                }
            }
        }
        assert!(solved >= 196, "solved {solved} of 200");
    }

    #[test]
    fn axis_free_mode_matches_position_and_pen_axis_only() {
        let tool = IsometryMatrix3::translation(0.0, 0.0, 0.12);
        let chain = Chain::baxter(Arm::Left).unwrap().with_tool(tool);
        let settings = IkSettings {
            orientation: Orientation::AxisFree(Vector3::z_axis()),
            ..IkSettings::default()
        };
        let mut solver = IkSolver::new(chain.clone(), settings).unwrap();
        // Pen straight down at a point on a table in front of the left arm.
        let down = nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        let target =
            IsometryMatrix3::from_parts(nalgebra::Translation3::new(0.65, 0.3, -0.05), down);
        let solution = solver.solve(&target, &chain.mid_range()).unwrap();
        let reached = chain.tool_pose(&solution.q);
        assert!((reached.translation.vector - target.translation.vector).norm() <= 1e-5);
        let pen = reached.rotation * Vector3::z();
        assert!((pen - Vector3::new(0.0, 0.0, -1.0)).norm() <= 2e-5, "{pen}");
    }

    #[test]
    fn unreachable_target_is_an_error_with_the_best_error() {
        let chain = Chain::baxter(Arm::Left).unwrap();
        let settings = IkSettings {
            time_budget: Duration::from_millis(2),
            ..IkSettings::default()
        };
        let mut solver = IkSolver::new(chain.clone(), settings).unwrap();
        let far = IsometryMatrix3::translation(3.0, 0.0, 0.0);
        match solver.solve(&far, &chain.mid_range()) {
            Err(IkError::NotFound {
                position_error_m, ..
            }) => assert!(position_error_m > 1.0),
            other => panic!("expected NotFound, got {other:?}"),
        }
    }

    #[test]
    fn bad_seeds_and_settings_are_rejected() {
        let chain = Chain::baxter(Arm::Left).unwrap();
        let mut solver = IkSolver::new(chain.clone(), IkSettings::default()).unwrap();
        let target = chain.tool_pose(&chain.mid_range());
        assert!(matches!(
            solver.solve(&target, &[0.0; 3]),
            Err(IkError::Seed(_))
        ));
        let settings = IkSettings {
            limit_margin: 5.0,
            ..IkSettings::default()
        };
        assert!(IkSolver::new(chain, settings).is_err());
    }
}
