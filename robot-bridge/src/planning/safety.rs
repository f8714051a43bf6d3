//! The last gate before the robot: every outgoing command passes a [`CommandGuard`], which
//! keeps each joint inside its position limits and within its velocity limit of the last
//! command, whatever the planner or a caller produced. Planned trajectories are already
//! within both, so the guard only ever acts on a bug; when it acts, it says so.

use crate::geometry::model::JointLimits;

/// Guards a stream of commands sent one period apart.
#[derive(Debug, Clone)]
pub struct CommandGuard {
    limits: Vec<JointLimits>,
    period_s: f64,
    last: Vec<f64>,
}

/// A command after the guard.
#[derive(Debug, Clone, PartialEq)]
pub struct Guarded {
    /// Positions to send, rad.
    pub positions: Vec<f64>,
    /// Whether the guard had to change anything.
    pub limited: bool,
}

impl CommandGuard {
    /// A guard whose first reference is the robot's current posture `start` (clamped into
    /// the limits).
    pub fn new(limits: &[JointLimits], period_s: f64, start: &[f64]) -> Self {
        let last = limits
            .iter()
            .zip(start.iter().copied().chain(std::iter::repeat(f64::NAN)))
            .map(|(l, v)| {
                if v.is_finite() {
                    v.clamp(l.lower, l.upper)
                } else {
                    l.mid()
                }
            })
            .collect();
        Self {
            limits: limits.to_vec(),
            period_s,
            last,
        }
    }

    /// The last position sent.
    pub fn last(&self) -> &[f64] {
        &self.last
    }

    /// Moves the reference to a measured posture (between trajectories, when the robot has
    /// been moved by hand).
    pub fn reset(&mut self, posture: &[f64]) {
        *self = Self::new(&self.limits, self.period_s, posture);
    }

    /// Admits `wanted`: non-finite or missing values hold the last position; each joint is
    /// clamped into its limits and to at most its velocity limit × period from the last.
    pub fn admit(&mut self, wanted: &[f64]) -> Guarded {
        let mut limited = wanted.len() != self.last.len();
        for (j, limit) in self.limits.iter().enumerate() {
            let target = wanted.get(j).copied().unwrap_or(f64::NAN);
            let target = if target.is_finite() {
                target
            } else {
                limited = true;
                self.last[j]
            };
            let reach = limit.velocity * self.period_s;
            let stepped = target.clamp(self.last[j] - reach, self.last[j] + reach);
            let bounded = stepped.clamp(limit.lower, limit.upper);
            if bounded != target {
                limited = true;
            }
            self.last[j] = bounded;
        }
        Guarded {
            positions: self.last.clone(),
            limited,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn limits() -> Vec<JointLimits> {
        vec![
            JointLimits {
                lower: -1.0,
                upper: 1.0,
                velocity: 1.5,
            },
            JointLimits {
                lower: -0.05,
                upper: 2.6,
                velocity: 4.0,
            },
        ]
    }

    #[test]
    fn within_limits_commands_pass_unchanged() {
        let mut guard = CommandGuard::new(&limits(), 0.01, &[0.0, 1.0]);
        let out = guard.admit(&[0.01, 1.02]);
        assert_eq!(out.positions, vec![0.01, 1.02]);
        assert!(!out.limited);
    }

    #[test]
    fn nan_holds_and_far_targets_are_rate_limited() {
        let mut guard = CommandGuard::new(&limits(), 0.01, &[0.0, 1.0]);
        let out = guard.admit(&[f64::NAN, 2.5]);
        assert!(out.limited);
        assert_eq!(out.positions[0], 0.0);
        assert!((out.positions[1] - 1.04).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn no_output_ever_leaves_the_limits_or_exceeds_the_velocity(
            start in prop::collection::vec(-5.0f64..5.0, 2),
            wanted in prop::collection::vec(prop::collection::vec(prop_oneof![
                -10.0f64..10.0, Just(f64::NAN), Just(f64::INFINITY)], 0..4), 1..200),
        ) {
            let limits = limits();
            let mut guard = CommandGuard::new(&limits, 0.01, &start);
            let mut previous = guard.last().to_vec();
            for row in &wanted {
                let out = guard.admit(row);
                for (j, l) in limits.iter().enumerate() {
                    prop_assert!(out.positions[j] >= l.lower && out.positions[j] <= l.upper);
                    prop_assert!((out.positions[j] - previous[j]).abs() <= l.velocity * 0.01 + 1e-12);
                }
                previous = out.positions;
            }
        }
    }
}
