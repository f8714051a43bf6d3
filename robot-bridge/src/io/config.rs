//! The bridge's configuration (`bridge.toml`, every field optional) and its Zenoh keys.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::error::{BridgeError, ModelError};
use crate::geometry::model::{Arm, Chain};
use crate::geometry::plane::{PenTool, PlaneFrame, WritingPlane};
pub use crate::io::ros2::settings::{Ros2Mode, Ros2Output};
use crate::planning::plan::PlanSettings;

/// Zenoh configuration for a single machine: a peer that connects to the server (or a
/// router) on 127.0.0.1:7447 and listens on loopback only, with multicast scouting off.
/// Gossip, which goes over the router's links, tells it of the other peers there (the
/// recorder, `teach`), so that they hear each other directly; without it a peer hears only
/// the router's own publications.
pub const DEFAULT_ZENOH_CONFIG: &str = r#"{
  mode: "peer",
  connect: { endpoints: ["tcp/127.0.0.1:7447"] },
  listen: { endpoints: ["tcp/127.0.0.1:0"] },
  scouting: { multicast: { enabled: false }, gossip: { enabled: true } },
}"#;

/// What to do with a trajectory that arrives while another one executes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BusyPolicy {
    /// Reject it with `busy`.
    #[default]
    Reject,
    /// Run it when the current one is done (planned then, from where the robot is).
    Queue,
}

/// The robot model: the shipped Baxter, or any URDF with named base and tip links.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotModel {
    /// A URDF file; the shipped Baxter model when absent.
    pub urdf: Option<PathBuf>,
    /// Base link; `base` for Baxter.
    pub base_link: Option<String>,
    /// Tip link; `{arm}_hand` for Baxter.
    pub tip_link: Option<String>,
    /// The arm (names Baxter's links and the ROS1 topic).
    pub arm: Arm,
    /// Model name reported in joint trajectories.
    pub name: String,
}

impl Default for RobotModel {
    fn default() -> Self {
        Self {
            urdf: None,
            base_link: None,
            tip_link: None,
            arm: Arm::Left,
            name: "baxter".into(),
        }
    }
}

impl RobotModel {
    /// The arm's chain, without the pen.
    pub fn chain(&self) -> Result<Chain, ModelError> {
        let (shipped, shipped_base, shipped_tip) = self.arm.model();
        let base = self
            .base_link
            .clone()
            .unwrap_or_else(|| shipped_base.into());
        let tip = self.tip_link.clone().unwrap_or(shipped_tip);
        match &self.urdf {
            Some(path) => Chain::from_urdf_file(path, &base, &tip),
            None => Chain::from_urdf_str(shipped, &base, &tip),
        }
    }
}

/// Output of `baxter_core_msgs/JointCommand` for `zenoh-bridge-ros1`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ros1Output {
    /// Publish the ROS1 bytes as well as the JSON command.
    pub enabled: bool,
    /// The `zenoh-bridge-ros1` bridge namespace in the key (`*` matches any bridge).
    pub namespace: String,
}

impl Default for Ros1Output {
    fn default() -> Self {
        Self {
            enabled: false,
            namespace: "*".into(),
        }
    }
}

/// Everything the bridge needs; `bridge.toml` holds any subset.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BridgeConfig {
    /// The robot's name in the key space (`{prefix}/robots/{robot}/...`).
    pub robot: String,
    /// Key prefix.
    pub prefix: String,
    /// The robot model.
    pub model: RobotModel,
    /// Where the paper is.
    pub plane: WritingPlane,
    /// The pen on the hand.
    pub pen: PenTool,
    /// Planner limits, including the control rate.
    pub plan: PlanSettings,
    /// Trajectories arriving while busy.
    pub busy: BusyPolicy,
    /// ROS1 output for a real Baxter.
    pub ros1: Ros1Output,
    /// A ROS 2 arm over rmw_zenoh.
    pub ros2: Ros2Output,
    /// While executing, stop when the robot's joint state is older than this, s.
    pub state_timeout_s: f64,
    /// A Zenoh configuration file (JSON5); the loopback default when absent.
    pub zenoh: Option<PathBuf>,
    /// A Zenoh configuration as JSON5 text, before `zenoh` (for tests and embedding).
    #[serde(skip)]
    pub zenoh_json5: Option<String>,
}

impl Default for BridgeConfig {
    fn default() -> Self {
        Self {
            robot: "baxter-left".into(),
            prefix: "quill".into(),
            model: RobotModel::default(),
            plane: WritingPlane::default(),
            pen: PenTool::default(),
            plan: PlanSettings::default(),
            busy: BusyPolicy::Reject,
            ros1: Ros1Output::default(),
            ros2: Ros2Output::default(),
            state_timeout_s: 0.5,
            zenoh: None,
            zenoh_json5: None,
        }
    }
}

impl BridgeConfig {
    /// Reads a TOML file. A file that names the Panda (`[model] arm = "panda"`) without a
    /// `[plane]` gets the Panda's writing plane, and without a `robot` the name `panda`.
    pub fn from_file(path: &std::path::Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut config: Self =
            toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        let document: toml::Table =
            toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        if !document.contains_key("plane") {
            config.plane = WritingPlane::for_arm(config.model.arm);
        }
        if !document.contains_key("robot") {
            config.robot = config.model.arm.default_robot_name();
        }
        let names_the_model = document
            .get("model")
            .is_some_and(|m| m.get("name").is_some());
        if config.model.urdf.is_none() && !names_the_model {
            config.model.name = config.model.arm.robot().into();
        }
        Ok(config)
    }

    /// The defaults for a shipped arm: its robot name, model and writing plane.
    pub fn for_arm(arm: Arm) -> Self {
        let mut config = Self {
            robot: arm.default_robot_name(),
            plane: WritingPlane::for_arm(arm),
            ..Self::default()
        };
        config.model.arm = arm;
        config.model.name = arm.robot().into();
        config
    }

    /// The arm's chain with the pen as its tool.
    pub fn pen_chain(&self) -> Result<Chain, ModelError> {
        Ok(self.model.chain()?.with_tool(self.pen.tool_frame()))
    }

    /// The pen chain and the writing plane's frame, each checked, as the bridge, the
    /// simulator and teaching all need them; a failure is a configuration error.
    pub fn pen_chain_and_plane(&self) -> Result<(Chain, PlaneFrame), BridgeError> {
        let chain = self
            .pen_chain()
            .map_err(|e| BridgeError::Config(e.to_string()))?;
        let plane = self
            .plane
            .frame()
            .map_err(|e| BridgeError::Config(e.to_string()))?;
        Ok((chain, plane))
    }

    /// The Zenoh configuration: the file if given, else the loopback default.
    pub fn zenoh_config(&self) -> Result<zenoh::Config, String> {
        if let Some(text) = &self.zenoh_json5 {
            return zenoh::Config::from_json5(text).map_err(|e| e.to_string());
        }
        match &self.zenoh {
            Some(path) => read_zenoh_file(path),
            None => zenoh::Config::from_json5(DEFAULT_ZENOH_CONFIG).map_err(|e| e.to_string()),
        }
    }

    /// The keys of this robot.
    pub fn keys(&self) -> Keys {
        Keys {
            prefix: self.prefix.clone(),
            robot: self.robot.clone(),
        }
    }
}

/// A Zenoh configuration file (JSON5), read here so that a missing or unreadable file is
/// reported by its own path, and a bad one by what Zenoh found wrong (without the place in
/// Zenoh's sources).
pub fn read_zenoh_file(path: &std::path::Path) -> Result<zenoh::Config, String> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        format!(
            "cannot read the Zenoh configuration {}: {e} (deploy/zenoh/ ships examples: client.json5 reaches a server on this machine)",
            path.display()
        )
    })?;
    zenoh::Config::from_json5(&text).map_err(|e| {
        format!(
            "{} is not a Zenoh configuration: {}",
            path.display(),
            quill_process::without_source_locations(&e.to_string())
        )
    })
}

/// The robot's keys (architecture.md §5), built by the wire contract.
pub use quill_wire::RobotKeys as Keys;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_file_is_the_default_and_unknown_fields_are_errors() {
        let config: BridgeConfig = toml::from_str("").unwrap();
        assert_eq!(config, BridgeConfig::default());
        let config: BridgeConfig = toml::from_str(
            "robot = \"baxter-right\"\n[model]\narm = \"right\"\n[plan]\ncontrol_rate_hz = 50.0\n",
        )
        .unwrap();
        assert_eq!(config.model.chain().unwrap().joint_names()[0], "right_s0");
        assert_eq!(config.plan.control_rate_hz, 50.0);
        assert!(toml::from_str::<BridgeConfig>("robt = 1").is_err());
        assert!(config.zenoh_config().is_ok());
    }

    #[test]
    fn the_ros2_section_reads_the_documented_keys() {
        let config: BridgeConfig = toml::from_str(
            "robot = \"baxter-left\"\nzenoh = \"client.json5\"\n[ros2]\nenabled = true\ndomain_id = 0\ntrajectory_topic = \"/joint_trajectory_controller/joint_trajectory\"\njoint_states_topic = \"/joint_states\"\n",
        )
        .unwrap();
        assert!(config.ros2.enabled);
        assert_eq!(config.ros2.mode, Ros2Mode::Trajectory);
        assert!(config.ros2.validate().is_ok());
        let stream: BridgeConfig = toml::from_str(
            "[ros2]\nenabled = true\nmode = \"stream\"\ncommand_topic = \"/fpc/commands\"\n",
        )
        .unwrap();
        assert_eq!(stream.ros2.mode, Ros2Mode::Stream);
        for bad in [
            "[ros2]\njoint_states_topic = \"joint_states\"\n",
            "[ros2]\nnode_name = \"bridge\"\n",
            "[ros2]\ndomain_id = 300\n",
        ] {
            let config: BridgeConfig = toml::from_str(bad).unwrap();
            assert!(config.ros2.validate().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_file_naming_the_panda_gets_its_plane_robot_name_and_model() {
        let dir = std::env::temp_dir().join(format!("quill-panda-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("bridge.toml");
        std::fs::write(&file, "[model]\narm = \"panda\"\n").unwrap();
        let config = BridgeConfig::from_file(&file).unwrap();
        assert_eq!(config, BridgeConfig::for_arm(Arm::Panda));
        assert_eq!(config.robot, "panda");
        assert_eq!(config.plane, WritingPlane::for_arm(Arm::Panda));
        assert_eq!(config.pen_chain().unwrap().joint_names()[0], "panda_joint1");
        // What the file says stays.
        std::fs::write(
            &file,
            "robot = \"fr3\"\n[model]\narm = \"panda\"\n[plane]\norigin_m = [0.5, 0.0, 0.1]\n",
        )
        .unwrap();
        let config = BridgeConfig::from_file(&file).unwrap();
        assert_eq!(config.robot, "fr3");
        assert_eq!(config.plane.origin_m, [0.5, 0.0, 0.1]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn keys_follow_the_architecture() {
        let keys = BridgeConfig::default().keys();
        assert_eq!(keys.trajectory(), "quill/robots/baxter-left/trajectory");
        assert_eq!(keys.alive(), "quill/alive/bridge/baxter-left");
        assert_eq!(keys.demos("s1"), "quill/skills/s1/demos");
    }
}
