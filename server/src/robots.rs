//! Which robots are there: the server watches the bridges' liveliness tokens
//! (`{prefix}/alive/bridge/{robot}`) and their status events (`{prefix}/robots/{robot}/status`)
//! so that `GET /v1/robots` can say which robots are connected, since when, when one went
//! away, and what it last reported. A bridge that is killed loses its token when its session
//! times out at the router; the server then reports the robot gone.
//!
//! It also keeps the outcome of each rollout sent to a robot (the bridge's verdict:
//! `accepted` with its report, `queued`, `rejected` with its reason, then `done` or
//! `stopped`), which `GET /v1/robots/{robot}/rollouts/{rollout}` serves, and relays every
//! status event to whoever waits for one.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::sync::Mutex;

use quill_wire::keys::RobotTopic;
use quill_wire::{BridgeState, Key, KeySpace, PenSample, StatusEvent};
use tokio::sync::broadcast;

pub use quill_wire::api::{RobotPresence, RolloutOutcome, Verdict};

/// Takes the bridge's `event` about a rollout into its outcome.
fn apply(outcome: &mut RolloutOutcome, event: &StatusEvent, now_ms: i64) {
    match event.state {
        BridgeState::Accepted => {
            outcome.verdict = Verdict::Accepted;
            outcome.report.clone_from(&event.report);
        }
        BridgeState::Queued => outcome.verdict = Verdict::Queued,
        BridgeState::Rejected => {
            outcome.verdict = Verdict::Rejected;
            outcome.reason.clone_from(&event.reason);
        }
        // Executing (its rest replaced, or a replacement refused, it still runs) or ended: it
        // was accepted, whether or not that event was heard.
        BridgeState::Executing
        | BridgeState::Done
        | BridgeState::Adjusted
        | BridgeState::AdjustRefused => {
            if outcome.verdict != Verdict::Rejected {
                outcome.verdict = Verdict::Accepted;
            }
        }
        BridgeState::Stopped => {
            if outcome.verdict != Verdict::Rejected {
                outcome.verdict = Verdict::Accepted;
            }
            outcome.reason.clone_from(&event.reason);
        }
    }
    outcome.state = Some(event.state);
    outcome.progress = event.progress;
    outcome.updated_ms = Some(now_ms);
}

/// What a robot reported, as relayed to waiters and event streams.
#[derive(Debug, Clone)]
pub enum Report {
    /// A status event of its bridge (boxed: with its reports it is the far larger one).
    Status(Box<StatusEvent>),
    /// A pen sample of its simulator (or of a robot that publishes one).
    Pen(PenSample),
}

/// A robot's report, as relayed to waiters and event streams.
#[derive(Debug, Clone)]
pub struct RobotEvent {
    /// The robot.
    pub robot: String,
    /// What it reported.
    pub report: Report,
}

/// Most robots remembered; beyond it, the longest-gone robot is forgotten first, so that a
/// stream of made-up names cannot grow the table without bound.
pub const MAX_ROBOTS: usize = 1024;

/// Most rollout outcomes remembered; beyond it the oldest is forgotten.
pub const MAX_OUTCOMES: usize = 4096;

/// The rollouts sent to robots, by (robot, rollout), oldest first for eviction.
#[derive(Debug, Default)]
struct Outcomes {
    by_key: HashMap<(String, String), RolloutOutcome>,
    order: VecDeque<(String, String)>,
}

/// The robots seen on the bus, by name.
#[derive(Debug)]
pub struct RobotRegistry {
    robots: Mutex<BTreeMap<String, RobotPresence>>,
    outcomes: Mutex<Outcomes>,
    events: broadcast::Sender<RobotEvent>,
}

impl Default for RobotRegistry {
    fn default() -> Self {
        RobotRegistry {
            robots: Mutex::default(),
            outcomes: Mutex::default(),
            // A waiter that falls this far behind sees a lag and re-reads the outcome.
            events: broadcast::channel(256).0,
        }
    }
}

impl RobotRegistry {
    /// Marks `robot` present (its token appeared) at `now_ms`. A token that appears is a
    /// new bridge process: what the previous one reported is forgotten.
    pub fn arrived(&self, robot: &str, now_ms: i64) {
        self.update(robot, |presence| {
            presence.alive = true;
            presence.since_ms = Some(now_ms);
            presence.gone_ms = None;
            presence.status = None;
            presence.status_ms = None;
            presence.outcome = None;
            presence.outcome_ms = None;
        });
    }

    /// Marks `robot` gone (its token went away) at `now_ms`.
    pub fn left(&self, robot: &str, now_ms: i64) {
        self.update(robot, |presence| {
            presence.alive = false;
            presence.gone_ms = Some(now_ms);
        });
    }

    /// Records a status event of `robot`: its last status, its last outcome (unless it is
    /// `executing` progress), the outcome of the rollout it names, and relays it.
    pub fn status(&self, robot: &str, status: StatusEvent, now_ms: i64) {
        if let Ok(mut outcomes) = self.outcomes.lock()
            && let Some(outcome) = outcomes
                .by_key
                .get_mut(&(robot.to_string(), status.trajectory.clone()))
        {
            apply(outcome, &status, now_ms);
        }
        let event = RobotEvent {
            robot: robot.to_string(),
            report: Report::Status(Box::new(status.clone())),
        };
        self.update(robot, |presence| {
            if status.state != BridgeState::Executing {
                presence.outcome = Some(status.clone());
                presence.outcome_ms = Some(now_ms);
            }
            presence.status = Some(status);
            presence.status_ms = Some(now_ms);
        });
        // No receiver is no error: nobody waits.
        let _ = self.events.send(event);
    }

    /// Relays a pen sample of `robot` (nothing is kept: pen samples are a stream).
    pub fn pen(&self, robot: &str, sample: PenSample) {
        let _ = self.events.send(RobotEvent {
            robot: robot.to_string(),
            report: Report::Pen(sample),
        });
    }

    /// Notes that `rollout` was sent to `robot` at `now_ms`; its outcome is pending.
    pub fn sent(&self, robot: &str, rollout: &str, now_ms: i64) {
        let Ok(mut outcomes) = self.outcomes.lock() else {
            return;
        };
        let key = (robot.to_string(), rollout.to_string());
        if outcomes.by_key.contains_key(&key) {
            return;
        }
        while outcomes.order.len() >= MAX_OUTCOMES {
            if let Some(oldest) = outcomes.order.pop_front() {
                outcomes.by_key.remove(&oldest);
            }
        }
        outcomes.order.push_back(key.clone());
        outcomes.by_key.insert(
            key,
            RolloutOutcome {
                robot: robot.to_string(),
                rollout: rollout.to_string(),
                sent_ms: now_ms,
                verdict: Verdict::Pending,
                reason: None,
                report: None,
                state: None,
                progress: 0.0,
                updated_ms: None,
            },
        );
    }

    /// The outcome of `rollout` sent to `robot`, if it was sent (and not yet forgotten).
    pub fn outcome(&self, robot: &str, rollout: &str) -> Option<RolloutOutcome> {
        self.outcomes
            .lock()
            .ok()?
            .by_key
            .get(&(robot.to_string(), rollout.to_string()))
            .cloned()
    }

    /// Every report from now on, of every robot.
    pub fn subscribe(&self) -> broadcast::Receiver<RobotEvent> {
        self.events.subscribe()
    }

    /// The outcome of `rollout` on `robot` once its verdict is no longer pending, or as it
    /// stands after `wait`; `None` if it was never sent.
    pub async fn wait_for_verdict(
        &self,
        robot: &str,
        rollout: &str,
        wait: std::time::Duration,
    ) -> Option<RolloutOutcome> {
        // Subscribed before the first look, so that no event falls between the two.
        let mut events = self.subscribe();
        let deadline = tokio::time::Instant::now() + wait;
        loop {
            let outcome = self.outcome(robot, rollout)?;
            if outcome.verdict != Verdict::Pending {
                return Some(outcome);
            }
            match tokio::time::timeout_at(deadline, events.recv()).await {
                Err(_) | Ok(Err(broadcast::error::RecvError::Closed)) => return Some(outcome),
                Ok(Ok(_) | Err(broadcast::error::RecvError::Lagged(_))) => {}
            }
        }
    }

    /// Every robot, by name.
    pub fn list(&self) -> Vec<RobotPresence> {
        self.robots
            .lock()
            .map(|robots| robots.values().cloned().collect())
            .unwrap_or_default()
    }

    /// One robot.
    pub fn get(&self, robot: &str) -> Option<RobotPresence> {
        self.robots.lock().ok()?.get(robot).cloned()
    }

    fn update(&self, robot: &str, change: impl FnOnce(&mut RobotPresence)) {
        let Ok(mut robots) = self.robots.lock() else {
            return;
        };
        if !robots.contains_key(robot) && robots.len() >= MAX_ROBOTS {
            let oldest = robots
                .values()
                .filter(|p| !p.alive)
                .min_by_key(|p| p.gone_ms.or(p.status_ms).unwrap_or(i64::MIN))
                .map(|p| p.robot.clone());
            match oldest {
                Some(name) => {
                    robots.remove(&name);
                }
                None => return,
            }
        }
        change(
            robots
                .entry(robot.to_string())
                .or_insert_with(|| RobotPresence::new(robot)),
        );
    }
}

/// The robot name in `{prefix}/alive/bridge/{robot}`, `{prefix}/robots/{robot}/status` or
/// `{prefix}/robots/{robot}/pen`.
pub fn robot_of(key: &str, keys: &KeySpace) -> Option<String> {
    let name = match keys.parse(key)? {
        Key::AliveBridge { robot } => robot,
        Key::Robot {
            robot,
            topic: RobotTopic::Status | RobotTopic::Pen,
        } => robot,
        _ => return None,
    };
    is_robot_name(name).then(|| name.to_string())
}

/// Whether `name` can be a robot's name in the key space: 1 to 64 ASCII letters, digits, `-`
/// or `_` (no `/` or wildcard, so it names exactly one robot's keys).
pub fn is_robot_name(name: &str) -> bool {
    !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robot_of_key(key: &str, prefix: &str) -> Option<String> {
        robot_of(key, &KeySpace::new(prefix))
    }

    #[test]
    fn names_come_from_both_key_shapes_and_nothing_else() {
        assert_eq!(
            robot_of_key("quill/alive/bridge/baxter-left", "quill").as_deref(),
            Some("baxter-left")
        );
        assert_eq!(
            robot_of_key("quill/robots/baxter-right/status", "quill").as_deref(),
            Some("baxter-right")
        );
        assert_eq!(robot_of_key("quill/robots/a/b/status", "quill"), None);
        assert_eq!(
            robot_of_key("quill/robots/x/pen", "quill").as_deref(),
            Some("x")
        );
        assert_eq!(robot_of_key("quill/robots/x/joint_states", "quill"), None);
        assert_eq!(robot_of_key("other/alive/bridge/x", "quill"), None);
    }

    #[test]
    fn a_robot_arrives_reports_and_leaves() {
        let registry = RobotRegistry::default();
        registry.arrived("baxter-left", 10);
        registry.status(
            "baxter-left",
            StatusEvent::new(quill_wire::BridgeState::Done, "r", 1.0),
            20,
        );
        let presence = registry.get("baxter-left").unwrap();
        assert!(presence.alive);
        assert_eq!(presence.since_ms, Some(10));
        registry.left("baxter-left", 30);
        let presence = registry.get("baxter-left").unwrap();
        assert!(!presence.alive);
        assert_eq!(presence.gone_ms, Some(30));
        assert_eq!(
            presence.status.unwrap().state,
            quill_wire::BridgeState::Done
        );
        registry.arrived("baxter-left", 40);
        let presence = registry.get("baxter-left").unwrap();
        assert_eq!(presence.gone_ms, None);
        // A new bridge process does not inherit the old one's `done`.
        assert!(presence.status.is_none() && presence.outcome.is_none());
    }

    #[test]
    fn progress_does_not_hide_the_outcome_and_each_rollout_keeps_its_verdict() {
        let registry = RobotRegistry::default();
        registry.arrived("arm", 1);
        registry.sent("arm", "r1", 2);
        registry.sent("arm", "r2", 3);
        assert_eq!(
            registry.outcome("arm", "r1").unwrap().verdict,
            Verdict::Pending
        );
        assert!(registry.outcome("arm", "r3").is_none());
        assert!(registry.outcome("other", "r1").is_none());
        let mut accepted = StatusEvent::new(BridgeState::Accepted, "r1", 0.0);
        accepted.report = Some(quill_wire::PlanReport {
            trajectory_samples: 10,
            points: 12,
            duration_s: 3.0,
            ..quill_wire::PlanReport::default()
        });
        registry.status("arm", accepted, 4);
        registry.status("arm", StatusEvent::rejected("r2", "busy: r1 runs"), 5);
        registry.status(
            "arm",
            StatusEvent::new(BridgeState::Executing, "r1", 0.4),
            6,
        );
        let presence = registry.get("arm").unwrap();
        assert_eq!(presence.status.unwrap().state, BridgeState::Executing);
        let outcome = presence.outcome.unwrap();
        assert_eq!(
            (outcome.state, outcome.trajectory.as_str()),
            (BridgeState::Rejected, "r2")
        );
        let r1 = registry.outcome("arm", "r1").unwrap();
        assert_eq!(r1.verdict, Verdict::Accepted);
        assert_eq!(r1.report.unwrap().points, 12);
        assert_eq!((r1.state, r1.progress), (Some(BridgeState::Executing), 0.4));
        let r2 = registry.outcome("arm", "r2").unwrap();
        assert_eq!(r2.verdict, Verdict::Rejected);
        assert_eq!(r2.reason.as_deref(), Some("busy: r1 runs"));
        registry.status("arm", StatusEvent::new(BridgeState::Done, "r1", 1.0), 7);
        assert_eq!(
            registry.outcome("arm", "r1").unwrap().state,
            Some(BridgeState::Done)
        );
    }

    #[tokio::test]
    async fn a_waiter_wakes_on_the_verdict_or_at_its_bound() {
        let registry = std::sync::Arc::new(RobotRegistry::default());
        registry.sent("arm", "r1", 1);
        let waiting = {
            let registry = std::sync::Arc::clone(&registry);
            tokio::spawn(async move {
                registry
                    .wait_for_verdict("arm", "r1", std::time::Duration::from_secs(10))
                    .await
            })
        };
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
        registry.status("arm", StatusEvent::new(BridgeState::Queued, "r1", 0.0), 2);
        let outcome = waiting.await.unwrap().unwrap();
        assert_eq!(outcome.verdict, Verdict::Queued);
        registry.sent("arm", "r2", 3);
        let started = std::time::Instant::now();
        let pending = registry
            .wait_for_verdict("arm", "r2", std::time::Duration::from_millis(100))
            .await
            .unwrap();
        assert_eq!(pending.verdict, Verdict::Pending);
        assert!(started.elapsed() >= std::time::Duration::from_millis(100));
        assert!(
            registry
                .wait_for_verdict("arm", "nope", std::time::Duration::ZERO)
                .await
                .is_none()
        );
    }

    #[test]
    fn outcomes_are_bounded() {
        let registry = RobotRegistry::default();
        for i in 0..MAX_OUTCOMES + 5 {
            registry.sent("arm", &format!("r{i}"), i as i64);
        }
        assert!(registry.outcome("arm", "r0").is_none());
        assert!(registry.outcome("arm", "r5").is_some());
    }

    #[test]
    fn the_table_is_bounded_and_forgets_gone_robots_first() {
        let registry = RobotRegistry::default();
        for i in 0..MAX_ROBOTS {
            registry.arrived(&format!("r{i}"), i as i64);
        }
        // All alive: a newcomer is not recorded rather than evicting a live robot.
        registry.arrived("newcomer", 5000);
        assert!(registry.get("newcomer").is_none());
        registry.left("r7", 6000);
        registry.arrived("newcomer", 7000);
        assert!(registry.get("newcomer").is_some());
        assert!(registry.get("r7").is_none());
        assert_eq!(registry.list().len(), MAX_ROBOTS);
    }
}
