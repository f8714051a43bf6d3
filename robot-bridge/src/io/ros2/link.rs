//! The bridge's node in the robot's ROS 2 graph, on the bridge's Zenoh session: its
//! liveliness tokens (the node, its trajectory or command publisher, its joint-state
//! subscriber), the check that a controller listens, and the samples it publishes with their
//! rmw_zenoh attachments.

use std::time::Duration;

use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;

use crate::error::BridgeError;
use crate::io::ros2::graph::{Endpoint, EntityKind, Node, attachment, gid, token_type_hash};
use crate::io::ros2::messages::{
    Float64MultiArrayMessage, Header, JointTrajectoryMessage, JointTrajectoryPoint, Stamp,
};
use crate::io::ros2::settings::{Ros2Mode, Ros2Output};
use crate::io::ros2::type_hash::{FLOAT64_MULTI_ARRAY, JOINT_STATE, JOINT_TRAJECTORY, type_hash};
use crate::planning::plan::JointPlan;

/// How long the bridge asks the graph for the controller's subscription before sending.
const DISCOVERY_TIMEOUT: Duration = Duration::from_millis(800);

/// What the graph says about the controller's topic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Listeners {
    /// At least one subscriber with this bridge's type hash.
    Present(usize),
    /// Nobody subscribes.
    None,
    /// Subscribers exist, but none expects this type hash (another ROS distribution or a
    /// different message definition): they would not receive what the bridge sends.
    OtherHashes(Vec<String>),
}

/// The bridge's ROS 2 node on one Zenoh session.
pub struct Ros2Link {
    node: Node,
    /// Where plans go: the trajectory topic, or in stream mode the command topic.
    output: Endpoint,
    output_gid: [u8; 16],
    states: Endpoint,
    sequence: i64,
    _tokens: Vec<zenoh::liveliness::LivelinessToken>,
}

fn hash_of(type_name: &str) -> Result<String, BridgeError> {
    type_hash(type_name).map_err(|e| BridgeError::Config(e.to_string()))
}

impl Ros2Link {
    /// Declares the node and its endpoints on `session`.
    pub async fn declare(
        session: &zenoh::Session,
        settings: &Ros2Output,
    ) -> Result<Self, BridgeError> {
        settings.validate().map_err(BridgeError::Config)?;
        let zid = session.zid().to_string();
        let node = Node {
            domain_id: settings.domain_id,
            zid: zid.clone(),
            node_id: 0,
            namespace: "/".into(),
            name: settings.node_name.clone(),
        };
        let (topic, type_name) = match settings.mode {
            Ros2Mode::Trajectory => (&settings.trajectory_topic, JOINT_TRAJECTORY),
            Ros2Mode::Stream => (&settings.command_topic, FLOAT64_MULTI_ARRAY),
        };
        let output = Endpoint {
            kind: EntityKind::Publisher,
            entity_id: 1,
            topic: topic.clone(),
            type_name: type_name.into(),
            type_hash: hash_of(type_name)?,
        };
        let states = Endpoint {
            kind: EntityKind::Subscriber,
            entity_id: 2,
            topic: settings.joint_states_topic.clone(),
            type_name: JOINT_STATE.into(),
            type_hash: hash_of(JOINT_STATE)?,
        };
        let mut tokens = Vec::new();
        for key in [node.token(), output.token(&node), states.token(&node)] {
            tokens.push(
                session
                    .liveliness()
                    .declare_token(key)
                    .await
                    .map_err(BridgeError::zenoh)?,
            );
        }
        Ok(Self {
            output_gid: gid(&zid, output.entity_id),
            node,
            output,
            states,
            sequence: 0,
            _tokens: tokens,
        })
    }

    /// The node's liveliness token.
    pub fn node_token(&self) -> String {
        self.node.token()
    }

    /// The ROS domain id.
    pub fn domain_id(&self) -> u32 {
        self.node.domain_id
    }

    /// The topic plans go to.
    pub fn output_topic(&self) -> &str {
        &self.output.topic
    }

    /// The key the robot's joint states arrive on (any type hash).
    pub fn joint_states_key(&self) -> String {
        self.states.any_hash_key(self.node.domain_id)
    }

    /// The joint-state topic.
    pub fn joint_states_topic(&self) -> &str {
        &self.states.topic
    }

    /// Who subscribes to the output topic, from the graph's liveliness tokens.
    pub async fn listeners(&self, session: &zenoh::Session) -> Result<Listeners, BridgeError> {
        let replies = session
            .liveliness()
            .get(self.output.subscribers_selector(self.node.domain_id))
            .timeout(DISCOVERY_TIMEOUT)
            .await
            .map_err(BridgeError::zenoh)?;
        let mut matching = 0;
        let mut others = Vec::new();
        while let Ok(reply) = replies.recv_async().await {
            let Ok(sample) = reply.result() else { continue };
            match token_type_hash(sample.key_expr().as_str()) {
                Some(hash) if hash == self.output.type_hash => matching += 1,
                Some(hash) => others.push(hash.to_string()),
                None => {}
            }
        }
        Ok(if matching > 0 {
            Listeners::Present(matching)
        } else if others.is_empty() {
            Listeners::None
        } else {
            others.sort();
            others.dedup();
            Listeners::OtherHashes(others)
        })
    }

    /// This bridge's type hash of the output topic.
    pub fn output_type_hash(&self) -> &str {
        &self.output.type_hash
    }

    async fn publish(
        &mut self,
        session: &zenoh::Session,
        payload: Vec<u8>,
        congestion: CongestionControl,
    ) -> Result<(), BridgeError> {
        self.sequence += 1;
        let now_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as i64)
            .unwrap_or(0);
        session
            .put(self.output.key(&self.node), payload)
            .encoding(Encoding::from("application/cdr"))
            .attachment(attachment(self.sequence, now_ns, &self.output_gid))
            .congestion_control(congestion)
            .await
            .map_err(BridgeError::zenoh)
    }

    /// Publishes a whole trajectory on the trajectory topic (an error in stream mode: the
    /// output topic carries positions there).
    pub async fn send_trajectory(
        &mut self,
        session: &zenoh::Session,
        message: &JointTrajectoryMessage,
    ) -> Result<(), BridgeError> {
        self.expect_output(JOINT_TRAJECTORY)?;
        // A whole plan is sent once and is often larger than Zenoh's transmit queue (two
        // 64 KB batches): under `Drop` a busy link would lose it silently, so wait for room.
        self.publish(session, message.to_cdr(), CongestionControl::Block)
            .await
    }

    /// Refuses to publish one message type on a topic declared with another.
    fn expect_output(&self, type_name: &str) -> Result<(), BridgeError> {
        if self.output.type_name == type_name {
            Ok(())
        } else {
            Err(BridgeError::Config(format!(
                "{} carries {}, not {type_name}",
                self.output.topic, self.output.type_name
            )))
        }
    }

    /// Publishes one position command on the command topic.
    pub async fn send_positions(
        &mut self,
        session: &zenoh::Session,
        positions: &[f64],
    ) -> Result<(), BridgeError> {
        self.expect_output(FLOAT64_MULTI_ARRAY)?;
        let message = Float64MultiArrayMessage {
            data: positions.to_vec(),
        };
        // A stream command is stale by the next tick: dropping one beats delaying the rest.
        self.publish(session, message.to_cdr(), CongestionControl::Drop)
            .await
    }
}

/// A checked plan as one `JointTrajectory`: every planned posture at the control rate, its
/// velocities, and `time_from_start` one period after the previous point (the first one
/// period after receipt, at the robot's posture when planned); a zero stamp, so that the
/// controller starts it on receipt. Velocities are central differences (zero at both ends):
/// the controller's splines pass through each point with that slope, and a central
/// difference lies between the two steps around the point, so within the plan's checked
/// velocity limit.
pub fn trajectory_message(plan: &JointPlan) -> JointTrajectoryMessage {
    replacement_message(plan, 0, plan.period_s)
}

/// The rest of `plan` from command `from` on, as a trajectory that replaces the one the
/// controller executes (`joint_trajectory_controller` takes a newer trajectory from its
/// first point on): command `from` at `first_at_s` after receipt, each later one a period
/// after the one before; velocities as in [`trajectory_message`], central differences over
/// the whole plan (zero at its two ends), so that the replacement passes each point with the
/// slope the old trajectory had there.
pub fn replacement_message(
    plan: &JointPlan,
    from: usize,
    first_at_s: f64,
) -> JointTrajectoryMessage {
    let n = plan.positions.len();
    let velocity = |k: usize| -> Vec<f64> {
        if k == 0 || k + 1 >= n {
            return vec![0.0; plan.positions[k].len()];
        }
        plan.positions[k + 1]
            .iter()
            .zip(&plan.positions[k - 1])
            .map(|(next, previous)| (next - previous) / (2.0 * plan.period_s))
            .collect()
    };
    let points = (from.min(n)..n)
        .map(|k| JointTrajectoryPoint {
            positions: plan.positions[k].clone(),
            velocities: velocity(k),
            accelerations: Vec::new(),
            effort: Vec::new(),
            // Written so that a whole plan (`first_at_s` one period) keeps the times it
            // always had, to the bit.
            time_from_start: Stamp::from_seconds(
                (first_at_s - plan.period_s) + (k - from + 1) as f64 * plan.period_s,
            ),
        })
        .collect();
    JointTrajectoryMessage {
        header: Header::default(),
        joint_names: plan.names.clone(),
        points,
    }
}

/// The trajectory that stops the arm where it is: one point at `positions` with zero
/// velocities, 0.1 s from receipt. It replaces whatever the controller executes.
pub fn hold_message(names: &[String], positions: &[f64]) -> JointTrajectoryMessage {
    JointTrajectoryMessage {
        header: Header::default(),
        joint_names: names.to_vec(),
        points: vec![JointTrajectoryPoint {
            positions: positions.to_vec(),
            velocities: vec![0.0; positions.len()],
            accelerations: Vec::new(),
            effort: Vec::new(),
            time_from_start: Stamp::from_seconds(0.1),
        }],
    }
}
