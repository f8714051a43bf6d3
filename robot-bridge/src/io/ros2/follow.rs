//! Following a trajectory that a ROS 2 controller executes: the bridge has handed over the
//! whole plan, so it watches the robot's joint states instead of streaming. A plain state
//! machine (time passed in, no clock, no network) that reports `executing` about ten times a
//! second, `done` once the plan's time is up and the arm is at its last point, and `stopped`
//! when the arm has not got there within a grace period after that.

use crate::planning::executor::{State, StatusEvent};

/// How a followed trajectory ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// Still executing.
    Running,
    /// The arm reached the last point.
    Done,
    /// The arm did not get there in time (the reason says how far it was).
    Stopped(String),
}

/// Watches one trajectory's execution.
#[derive(Debug, Clone)]
pub struct Follower {
    id: String,
    last_point: Vec<f64>,
    duration_s: f64,
    reach_tolerance_rad: f64,
    grace_s: f64,
    next_progress_s: f64,
}

/// Seconds between `executing` events.
const PROGRESS_PERIOD_S: f64 = 0.1;

impl Follower {
    /// Follows trajectory `id`, which ends at `last_point` after `duration_s`; done when every
    /// joint is within `reach_tolerance_rad` of it, stopped when that has not happened
    /// `grace_s` after the end.
    pub fn new(
        id: &str,
        last_point: Vec<f64>,
        duration_s: f64,
        reach_tolerance_rad: f64,
        grace_s: f64,
    ) -> Self {
        Self {
            id: id.to_string(),
            last_point,
            duration_s,
            reach_tolerance_rad,
            grace_s,
            next_progress_s: 0.0,
        }
    }

    /// The trajectory's id.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// Fraction of the trajectory's time passed at `elapsed_s`.
    pub fn progress(&self, elapsed_s: f64) -> f64 {
        if self.duration_s > 0.0 {
            (elapsed_s / self.duration_s).clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// Largest joint distance from `measured` to the last point, rad.
    fn distance(&self, measured: &[f64]) -> f64 {
        self.last_point
            .iter()
            .zip(measured)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }

    /// One look at the robot `elapsed_s` after the trajectory was sent, the arm at `measured`.
    pub fn tick(&mut self, elapsed_s: f64, measured: &[f64]) -> (Outcome, Vec<StatusEvent>) {
        let distance = self.distance(measured);
        if elapsed_s >= self.duration_s && distance <= self.reach_tolerance_rad {
            return (
                Outcome::Done,
                vec![StatusEvent::new(State::Done, &self.id, 1.0)],
            );
        }
        if elapsed_s > self.duration_s + self.grace_s {
            let reason = format!(
                "the arm is still {distance:.3} rad from the trajectory's last point {:.1} s after its end (tolerance {} rad): is the controller executing it?",
                elapsed_s - self.duration_s,
                self.reach_tolerance_rad
            );
            let event = StatusEvent {
                reason: Some(reason.clone()),
                ..StatusEvent::new(State::Stopped, &self.id, self.progress(elapsed_s))
            };
            return (Outcome::Stopped(reason), vec![event]);
        }
        let mut events = Vec::new();
        if elapsed_s >= self.next_progress_s {
            events.push(StatusEvent::new(
                State::Executing,
                &self.id,
                self.progress(elapsed_s),
            ));
            self.next_progress_s = elapsed_s + PROGRESS_PERIOD_S;
        }
        (Outcome::Running, events)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn done_when_the_time_is_up_and_the_arm_has_arrived() {
        let mut follower = Follower::new("r1", vec![1.0, 2.0], 1.0, 0.01, 2.0);
        let mut executing = 0;
        for k in 0..100 {
            let t = k as f64 * 0.01;
            let (outcome, events) = follower.tick(t, &[t, 2.0 * t]);
            assert_eq!(outcome, Outcome::Running);
            executing += events.len();
        }
        assert!(
            (9..=11).contains(&executing),
            "{executing} executing events"
        );
        // On time but not there yet: still running; then there.
        assert_eq!(follower.tick(1.0, &[0.9, 1.8]).0, Outcome::Running);
        let (outcome, events) = follower.tick(1.05, &[0.995, 2.0]);
        assert_eq!(outcome, Outcome::Done);
        assert_eq!(events[0].state, State::Done);
    }

    #[test]
    fn an_arm_that_never_arrives_is_reported_after_the_grace() {
        let mut follower = Follower::new("r1", vec![1.0], 1.0, 0.01, 0.5);
        assert_eq!(follower.tick(1.4, &[0.0]).0, Outcome::Running);
        let (outcome, events) = follower.tick(1.6, &[0.0]);
        let Outcome::Stopped(reason) = outcome else {
            panic!("{outcome:?}")
        };
        assert!(reason.contains("1.000 rad"), "{reason}");
        assert_eq!(events[0].state, State::Stopped);
        assert_eq!(events[0].progress, 1.0);
    }
}
