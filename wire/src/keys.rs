//! The Zenoh key space (architecture.md §5), built and parsed in one place. Every key lives
//! under one prefix (`quill` by default):
//!
//! | key | what |
//! |---|---|
//! | `{prefix}/skills/{skill}/rollouts` | every rollout of a skill |
//! | `{prefix}/skills/{skill}/model` | queryable: the latest learned skill |
//! | `{prefix}/skills/{skill}/demos` | queryable: store the demonstration sent |
//! | `{prefix}/jobs/{job}/progress` | a job's progress and final state |
//! | `{prefix}/robots/{robot}/{trajectory,joint_command,joint_states,status,pen,stop}` | one robot |
//! | `{prefix}/alive/server/{id}`, `{prefix}/alive/bridge/{robot}` | liveliness tokens |

/// Zenoh's wildcard for one chunk of a key.
pub const ANY: &str = "*";

/// The keys of one deployment, under its prefix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KeySpace {
    prefix: String,
}

impl KeySpace {
    /// The key space under `prefix` (a trailing `/` is ignored).
    pub fn new(prefix: &str) -> Self {
        KeySpace {
            prefix: prefix.trim_end_matches('/').to_string(),
        }
    }

    /// The prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// Every rollout of `skill` ([`ANY`] for all skills).
    pub fn rollouts(&self, skill: &str) -> String {
        format!("{}/skills/{skill}/rollouts", self.prefix)
    }

    /// The model queryable of `skill`.
    pub fn model(&self, skill: &str) -> String {
        format!("{}/skills/{skill}/model", self.prefix)
    }

    /// The demonstration-upload queryable of `skill`.
    pub fn demos(&self, skill: &str) -> String {
        format!("{}/skills/{skill}/demos", self.prefix)
    }

    /// The progress of `job`.
    pub fn job_progress(&self, job: &str) -> String {
        format!("{}/jobs/{job}/progress", self.prefix)
    }

    /// The keys of `robot` ([`ANY`] for every robot).
    pub fn robot(&self, robot: &str) -> RobotKeys {
        RobotKeys {
            prefix: self.prefix.clone(),
            robot: robot.to_string(),
        }
    }

    /// The liveliness token of server `id`.
    pub fn alive_server(&self, id: &str) -> String {
        format!("{}/alive/server/{id}", self.prefix)
    }

    /// Everything under the prefix.
    pub fn everything(&self) -> String {
        format!("{}/**", self.prefix)
    }

    /// What a key of this space names; `None` for a key outside it or of no known kind.
    pub fn parse<'a>(&self, key: &'a str) -> Option<Key<'a>> {
        let rest = key.strip_prefix(self.prefix.as_str())?.strip_prefix('/')?;
        let parts: Vec<&str> = rest.split('/').collect();
        let name = |s: &'a str| (!s.is_empty() && s != ANY && s != "**").then_some(s);
        Some(match parts.as_slice() {
            ["skills", skill, "rollouts"] => Key::Rollouts {
                skill: name(skill)?,
            },
            ["skills", skill, "model"] => Key::Model {
                skill: name(skill)?,
            },
            ["skills", skill, "demos"] => Key::Demos {
                skill: name(skill)?,
            },
            ["jobs", job, "progress"] => Key::JobProgress { job: name(job)? },
            ["robots", robot, leaf] => Key::Robot {
                robot: name(robot)?,
                topic: RobotTopic::from_leaf(leaf)?,
            },
            ["alive", "server", id] => Key::AliveServer { id: name(id)? },
            ["alive", "bridge", robot] => Key::AliveBridge {
                robot: name(robot)?,
            },
            _ => return None,
        })
    }
}

/// What one robot's keys carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotTopic {
    /// Trajectories for the robot (server → bridge).
    Trajectory,
    /// Joint commands (bridge → robot).
    JointCommand,
    /// Measured joints (robot or simulator → bridge, viewer).
    JointStates,
    /// Bridge status events.
    Status,
    /// The simulated pen tip.
    Pen,
    /// Stop requests.
    Stop,
    /// The paper's pose in the robot's base frame, from a tracker ([`crate::PlanePose`]).
    Plane,
    /// A change of pace for the running plan ([`crate::Adjust`]).
    Adjust,
}

impl RobotTopic {
    /// The key's last chunk.
    pub fn leaf(self) -> &'static str {
        match self {
            RobotTopic::Trajectory => "trajectory",
            RobotTopic::JointCommand => "joint_command",
            RobotTopic::JointStates => "joint_states",
            RobotTopic::Status => "status",
            RobotTopic::Pen => "pen",
            RobotTopic::Stop => "stop",
            RobotTopic::Plane => "plane",
            RobotTopic::Adjust => "adjust",
        }
    }

    fn from_leaf(leaf: &str) -> Option<Self> {
        [
            RobotTopic::Trajectory,
            RobotTopic::JointCommand,
            RobotTopic::JointStates,
            RobotTopic::Status,
            RobotTopic::Pen,
            RobotTopic::Stop,
            RobotTopic::Plane,
            RobotTopic::Adjust,
        ]
        .into_iter()
        .find(|t| t.leaf() == leaf)
    }
}

/// A parsed key of the space.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key<'a> {
    /// `skills/{skill}/rollouts`.
    Rollouts {
        /// The skill.
        skill: &'a str,
    },
    /// `skills/{skill}/model`.
    Model {
        /// The skill.
        skill: &'a str,
    },
    /// `skills/{skill}/demos`.
    Demos {
        /// The skill.
        skill: &'a str,
    },
    /// `jobs/{job}/progress`.
    JobProgress {
        /// The job.
        job: &'a str,
    },
    /// `robots/{robot}/{topic}`.
    Robot {
        /// The robot.
        robot: &'a str,
        /// Which of its keys.
        topic: RobotTopic,
    },
    /// `alive/server/{id}`.
    AliveServer {
        /// The server's id.
        id: &'a str,
    },
    /// `alive/bridge/{robot}`.
    AliveBridge {
        /// The robot.
        robot: &'a str,
    },
}

/// A method per robot topic, `name => RobotTopic variant`, each the key [`RobotKeys::topic`]
/// builds for it.
macro_rules! topic_keys {
    ($($(#[$doc:meta])* $name:ident => $topic:ident,)*) => {
        $(
            $(#[$doc])*
            pub fn $name(&self) -> String {
                self.topic(RobotTopic::$topic)
            }
        )*
    };
}

/// One robot's keys.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RobotKeys {
    /// Prefix.
    pub prefix: String,
    /// Robot name ([`ANY`] for every robot).
    pub robot: String,
}

impl RobotKeys {
    /// The key of `topic`.
    pub fn topic(&self, topic: RobotTopic) -> String {
        format!("{}/robots/{}/{}", self.prefix, self.robot, topic.leaf())
    }
    topic_keys! {
        /// Incoming trajectories.
        trajectory => Trajectory,
        /// Outgoing joint commands.
        joint_command => JointCommand,
        /// The robot's (or simulator's) joint states.
        joint_states => JointStates,
        /// Bridge status events.
        status => Status,
        /// Stop requests.
        stop => Stop,
        /// The simulator's pen-tip trace.
        pen => Pen,
        /// The paper's pose, from a tracker.
        plane => Plane,
        /// Changes of pace for the running plan.
        adjust => Adjust,
    }
    /// The bridge's liveliness token.
    pub fn alive(&self) -> String {
        format!("{}/alive/bridge/{}", self.prefix, self.robot)
    }
    /// The teaching queryable of `skill` (where a bridge uploads a recorded demonstration).
    pub fn demos(&self, skill: &str) -> String {
        KeySpace::new(&self.prefix).demos(skill)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_built_key_parses_back_to_what_built_it() {
        let space = KeySpace::new("site/quill/");
        let robot = space.robot("baxter-left");
        let cases = [
            (space.rollouts("s1"), Key::Rollouts { skill: "s1" }),
            (space.model("s1"), Key::Model { skill: "s1" }),
            (space.demos("s1"), Key::Demos { skill: "s1" }),
            (space.job_progress("j1"), Key::JobProgress { job: "j1" }),
            (space.alive_server("a"), Key::AliveServer { id: "a" }),
            (
                robot.alive(),
                Key::AliveBridge {
                    robot: "baxter-left",
                },
            ),
            (
                robot.status(),
                Key::Robot {
                    robot: "baxter-left",
                    topic: RobotTopic::Status,
                },
            ),
            (
                robot.joint_states(),
                Key::Robot {
                    robot: "baxter-left",
                    topic: RobotTopic::JointStates,
                },
            ),
        ];
        for (key, expected) in cases {
            assert!(key.starts_with("site/quill/"), "{key}");
            assert_eq!(space.parse(&key), Some(expected), "{key}");
        }
        assert_eq!(
            robot.trajectory(),
            "site/quill/robots/baxter-left/trajectory"
        );
        assert_eq!(robot.demos("s"), "site/quill/skills/s/demos");
    }

    #[test]
    fn keys_outside_the_space_or_with_wildcards_name_nothing() {
        let space = KeySpace::new("quill");
        for key in [
            "other/robots/a/status",
            "quill/robots/a/b/status",
            "quill/robots/x/unknown",
            "quill/robots/*/status",
            "quill/skills//model",
            "quillx/skills/s/model",
        ] {
            assert_eq!(space.parse(key), None, "{key}");
        }
    }
}
