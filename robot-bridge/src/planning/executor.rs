//! Execution of one checked plan as a stream of joint commands, one per control period: a
//! plain state machine (no clock, no network), so that what it sends can be tested exactly.
//! The runtime calls [`Executor::tick`] once per period and publishes what it returns.

use crate::error::Rejection;
use crate::geometry::model::JointLimits;
use crate::planning::command::{JointCommand, POSITION_MODE};
use crate::planning::plan::JointPlan;
use crate::planning::safety::CommandGuard;
use crate::planning::splice::Splice;

/// The bridge's state and its status events are the wire contract's.
pub use quill_wire::{BridgeState as State, StatusEvent};

/// What one period produces.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Tick {
    /// The command to send, if any (none while idle).
    pub command: Option<JointCommand>,
    /// Status events to publish.
    pub events: Vec<StatusEvent>,
}

struct Running {
    id: String,
    plan: JointPlan,
    next: usize,
}

/// Streams a plan, one command per tick, through the [`CommandGuard`].
pub struct Executor {
    names: Vec<String>,
    guard: CommandGuard,
    running: Option<Running>,
    stop_requested: Option<String>,
    seq: u64,
    progress_every: usize,
}

impl Executor {
    /// An idle executor for joints `names` with `limits`, commands `period_s` apart, the
    /// robot at `posture`.
    pub fn new(names: Vec<String>, limits: &[JointLimits], period_s: f64, posture: &[f64]) -> Self {
        // About ten progress events per second.
        let progress_every = ((0.1 / period_s).round() as usize).max(1);
        Self {
            names,
            guard: CommandGuard::new(limits, period_s, posture),
            running: None,
            stop_requested: None,
            seq: 0,
            progress_every,
        }
    }

    /// Whether a plan is executing.
    pub fn is_busy(&self) -> bool {
        self.running.is_some()
    }

    /// The id of the executing plan.
    pub fn running_id(&self) -> Option<&str> {
        self.running.as_ref().map(|r| r.id.as_str())
    }

    /// The last commanded positions.
    pub fn last_command(&self) -> &[f64] {
        self.guard.last()
    }

    /// Starts `plan`; refused while another one runs. The plan's first posture is where the
    /// robot was when it was planned, and becomes the guard's reference.
    pub fn start(&mut self, id: &str, plan: JointPlan) -> Result<StatusEvent, Rejection> {
        if let Some(running) = &self.running {
            return Err(Rejection::Busy(running.id.clone()));
        }
        if let Some(first) = plan.positions.first() {
            self.guard.reset(first);
        }
        let event = StatusEvent {
            report: Some(plan.report.clone()),
            ..StatusEvent::new(State::Accepted, id, 0.0)
        };
        self.running = Some(Running {
            id: id.to_string(),
            plan,
            next: 0,
        });
        Ok(event)
    }

    /// The executing plan, its id and the next command it will send: what a splice starts
    /// from.
    pub fn running_plan(&self) -> Option<(&str, &JointPlan, usize)> {
        self.running
            .as_ref()
            .map(|r| (r.id.as_str(), &r.plan, r.next))
    }

    /// Switches the executing plan `id` to `splice` from its first command on: refused
    /// (and nothing changed) when another plan runs, or when that command has already been
    /// sent (the splice came too late to blend from where the arm is).
    pub fn splice(&mut self, id: &str, splice: Splice) -> Result<StatusEvent, Rejection> {
        let Some(running) = self.running.as_mut().filter(|r| r.id == id) else {
            return Err(Rejection::Adjust(format!(
                "trajectory {id} is no longer executing"
            )));
        };
        if running.next > splice.from {
            return Err(Rejection::Adjust(format!(
                "the switch at command {} came after command {} was sent",
                splice.from, running.next
            )));
        }
        let report = splice.report.clone();
        let plan = &mut running.plan;
        plan.splice_in(splice)?;
        let total = plan.positions.len();
        Ok(StatusEvent {
            splice: Some(report),
            ..StatusEvent::new(State::Adjusted, id, running.next as f64 / total as f64)
        })
    }

    /// Asks to hold position: the next tick sends the hold command.
    pub fn request_stop(&mut self, reason: &str) {
        self.stop_requested = Some(reason.to_string());
    }

    fn command(&mut self, positions: Vec<f64>, velocities: Vec<f64>) -> JointCommand {
        let command = JointCommand {
            seq: self.seq,
            names: self.names.clone(),
            positions,
            velocities,
            mode: POSITION_MODE,
        };
        self.seq += 1;
        command
    }

    /// One control period.
    pub fn tick(&mut self) -> Tick {
        if let Some(reason) = self.stop_requested.take() {
            let hold = self.guard.last().to_vec();
            let zeros = vec![0.0; hold.len()];
            let (id, progress) = match self.running.take() {
                Some(r) => (r.id, r.next as f64 / r.plan.positions.len().max(1) as f64),
                None => (String::new(), 0.0),
            };
            let event = StatusEvent {
                reason: Some(reason),
                ..StatusEvent::new(State::Stopped, &id, progress)
            };
            return Tick {
                command: Some(self.command(hold, zeros)),
                events: vec![event],
            };
        }
        let Some(running) = self.running.as_mut() else {
            return Tick::default();
        };
        let k = running.next;
        let wanted = running.plan.positions[k].clone();
        let velocities = running.plan.velocity(k);
        running.next += 1;
        let total = running.plan.positions.len();
        let mut events = Vec::new();
        let id = running.id.clone();
        let finished = running.next >= total;
        if !finished && k % self.progress_every == 0 {
            events.push(StatusEvent::new(
                State::Executing,
                &id,
                k as f64 / total as f64,
            ));
        }
        if finished {
            self.running = None;
            events.push(StatusEvent::new(State::Done, &id, 1.0));
        }
        let guarded = self.guard.admit(&wanted);
        if guarded.limited {
            tracing::error!(
                command = k,
                "the guard limited a planned command; the planner let something through"
            );
        }
        let velocities = if guarded.limited {
            vec![0.0; velocities.len()]
        } else {
            velocities
        };
        Tick {
            command: Some(self.command(guarded.positions, velocities)),
            events,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::plan::PlanReport;
    use crate::planning::splice::SpliceReport;

    fn plan(rows: usize) -> JointPlan {
        JointPlan {
            names: vec!["a".into()],
            period_s: 0.01,
            positions: (0..rows).map(|k| vec![0.001 * k as f64]).collect(),
            pen_down: vec![true; rows],
            path_start: 0,
            paper: vec![[0.0; 3]; rows],
            trajectory_t: (0..rows).map(|k| 0.01 * k as f64).collect(),
            pace: 1.0,
            report: PlanReport {
                trajectory_samples: rows,
                points: rows,
                min_limit_distance_rad: vec![1.0],
                slowdown: 1.0,
                duration_s: rows as f64 * 0.01,
                ..PlanReport::default()
            },
        }
    }

    fn executor() -> Executor {
        let limits = [JointLimits {
            lower: -1.0,
            upper: 1.0,
            velocity: 1.0,
        }];
        Executor::new(vec!["a".into()], &limits, 0.01, &[0.0])
    }

    #[test]
    fn a_plan_streams_every_position_then_reports_done() {
        let mut executor = executor();
        let accepted = executor.start("r1", plan(30)).unwrap();
        assert_eq!(accepted.state, State::Accepted);
        assert!(matches!(
            executor.start("r2", plan(3)),
            Err(Rejection::Busy(_))
        ));
        let mut sent = Vec::new();
        let mut states = Vec::new();
        for _ in 0..40 {
            let tick = executor.tick();
            if let Some(command) = tick.command {
                sent.push(command.positions[0]);
            }
            states.extend(tick.events.into_iter().map(|e| e.state));
        }
        assert_eq!(sent.len(), 30);
        assert!((sent[29] - 0.029).abs() < 1e-12);
        assert_eq!(states.last(), Some(&State::Done));
        assert!(states.contains(&State::Executing));
        assert!(!executor.is_busy());
    }

    /// An executor running a plan of `rows` as `r1`, `ticks` commands in.
    fn running(rows: usize, ticks: usize) -> Executor {
        let mut executor = executor();
        executor.start("r1", plan(rows)).unwrap();
        for _ in 0..ticks {
            executor.tick();
        }
        executor
    }

    #[test]
    fn a_splice_replaces_the_rest_unless_it_comes_too_late() {
        let mut executor = running(30, 10);
        let (id, running, next) = executor.running_plan().unwrap();
        assert_eq!((id, next, running.positions.len()), ("r1", 10, 30));
        let splice = |from: usize| Splice {
            from,
            positions: vec![vec![0.5]; 30 - from],
            pen_down: vec![true; 30 - from],
            paper: vec![[0.0; 3]; 30 - from],
            trajectory_t: vec![0.0; 30 - from],
            report: SpliceReport {
                pace: 1.0,
                ..SpliceReport::default()
            },
        };
        assert!(matches!(
            executor.splice("r1", splice(5)),
            Err(Rejection::Adjust(_))
        ));
        assert!(executor.splice("other", splice(12)).is_err());
        let event = executor.splice("r1", splice(12)).unwrap();
        assert_eq!(event.state, State::Adjusted);
        assert!(event.splice.is_some());
        let sent: Vec<f64> = (0..20)
            .filter_map(|_| executor.tick().command.map(|c| c.positions[0]))
            .collect();
        assert!(
            (sent[1] - 0.011).abs() < 1e-12,
            "the old plan up to the switch"
        );
        // The guard's velocity limit (1 rad/s, 0.01 rad a tick) still holds after it.
        assert!((sent[2] - 0.021).abs() < 1e-9, "{sent:?}");
    }

    #[test]
    fn stop_holds_the_last_position_on_the_very_next_tick() {
        let mut executor = running(100, 10);
        let last = executor.last_command()[0];
        executor.request_stop("requested");
        let tick = executor.tick();
        let command = tick.command.unwrap();
        assert_eq!(command.positions[0], last);
        assert_eq!(command.velocities[0], 0.0);
        assert_eq!(tick.events[0].state, State::Stopped);
        assert!(!executor.is_busy());
        assert!(executor.tick().command.is_none());
    }
}
