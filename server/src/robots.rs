//! Which robots are there: the server watches the bridges' liveliness tokens
//! (`{prefix}/alive/bridge/{robot}`) and their status events (`{prefix}/robots/{robot}/status`)
//! so that `GET /v1/robots` can say which robots are connected, since when, when one went
//! away, and what it last reported. A bridge that is killed loses its token when its session
//! times out at the router; the server then reports the robot gone.

use std::collections::BTreeMap;
use std::sync::Mutex;

use quill_wire::keys::RobotTopic;
use quill_wire::{Key, KeySpace, StatusEvent};
use serde::Serialize;

/// What the server knows of one robot.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct RobotPresence {
    /// The robot's name, as in its Zenoh keys.
    pub robot: String,
    /// Whether its bridge's liveliness token is present now.
    pub alive: bool,
    /// When the token appeared (ms since the Unix epoch).
    pub since_ms: Option<i64>,
    /// When the token went away (ms since the Unix epoch), if it has.
    pub gone_ms: Option<i64>,
    /// The bridge's last status event (`{state, trajectory, progress, ...}`), if any.
    #[schema(value_type = Option<Object>)]
    pub status: Option<StatusEvent>,
    /// When that status arrived (ms since the Unix epoch).
    pub status_ms: Option<i64>,
}

impl RobotPresence {
    fn new(robot: &str) -> RobotPresence {
        RobotPresence {
            robot: robot.to_string(),
            alive: false,
            since_ms: None,
            gone_ms: None,
            status: None,
            status_ms: None,
        }
    }
}

/// Most robots remembered; beyond it, the longest-gone robot is forgotten first, so that a
/// stream of made-up names cannot grow the table without bound.
pub const MAX_ROBOTS: usize = 1024;

/// The robots seen on the bus, by name.
#[derive(Debug, Default)]
pub struct RobotRegistry {
    robots: Mutex<BTreeMap<String, RobotPresence>>,
}

impl RobotRegistry {
    /// Marks `robot` present (its token appeared) at `now_ms`.
    pub fn arrived(&self, robot: &str, now_ms: i64) {
        self.update(robot, |presence| {
            presence.alive = true;
            presence.since_ms = Some(now_ms);
            presence.gone_ms = None;
        });
    }

    /// Marks `robot` gone (its token went away) at `now_ms`.
    pub fn left(&self, robot: &str, now_ms: i64) {
        self.update(robot, |presence| {
            presence.alive = false;
            presence.gone_ms = Some(now_ms);
        });
    }

    /// Records the last status event of `robot`.
    pub fn status(&self, robot: &str, status: StatusEvent, now_ms: i64) {
        self.update(robot, |presence| {
            presence.status = Some(status);
            presence.status_ms = Some(now_ms);
        });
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

/// The robot name in `{prefix}/alive/bridge/{robot}` or `{prefix}/robots/{robot}/status`.
pub fn robot_of(key: &str, keys: &KeySpace) -> Option<String> {
    let name = match keys.parse(key)? {
        Key::AliveBridge { robot } => robot,
        Key::Robot {
            robot,
            topic: RobotTopic::Status,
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
        assert_eq!(robot_of_key("quill/robots/x/pen", "quill"), None);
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
        assert_eq!(registry.get("baxter-left").unwrap().gone_ms, None);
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
