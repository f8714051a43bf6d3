//! A kinematic Baxter for `--sim`: it follows joint commands within each joint's velocity and
//! position limits, publishes `joint_states` at the control rate, and publishes the pen tip's
//! place on the paper on `{prefix}/robots/{robot}/pen`, so that what the robot "wrote" can be
//! compared with what was asked.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::sync::watch;
use zenoh::bytes::Encoding;

use crate::error::BridgeError;
use crate::geometry::model::Chain;
use crate::geometry::plane::PlaneFrame;
use crate::io::config::BridgeConfig;
use crate::io::runtime::Bridge;
use crate::io::stoppable::Stoppable;
use crate::planning::command::{JointCommand, JointState, now_s};

/// Where the simulated Baxter starts (its posture lives with its model).
pub use crate::geometry::model::BAXTER_NEUTRAL;

/// Pen tips closer to the paper than this count as writing, m.
pub const CONTACT_HEIGHT_M: f64 = 5e-4;

/// The pen sample the simulator publishes is the wire contract's.
pub use quill_wire::PenSample;

/// One step of the simulated arm: each joint moves toward its target by at most its velocity
/// limit × `period_s`, and stays inside its limits.
pub fn follow(chain: &Chain, q: &mut [f64], target: &[f64], period_s: f64) {
    for ((value, goal), limit) in q.iter_mut().zip(target).zip(chain.limits()) {
        if !goal.is_finite() {
            continue;
        }
        let reach = limit.velocity * period_s;
        *value = (*value + (goal - *value).clamp(-reach, reach)).clamp(limit.lower, limit.upper);
    }
}

/// A running simulator.
pub struct Simulator {
    running: Stoppable,
}

impl Simulator {
    /// A simulated arm for the robot of `config` at the neutral posture, and a bridge driving
    /// it, both on `session` (the caller closes it). Sharing the bridge's session, the
    /// commands reach the simulator whatever the Zenoh topology.
    pub async fn with_bridge(
        config: &BridgeConfig,
        session: zenoh::Session,
    ) -> Result<(Simulator, Bridge), BridgeError> {
        let simulator = Simulator::start(config, session.clone(), None).await?;
        let bridge = Bridge::start(config.clone(), session).await?;
        Ok((simulator, bridge))
    }

    /// Starts a simulated arm for the robot of `config` on `session` (the caller closes it),
    /// at `initial` (or the neutral posture).
    pub async fn start(
        config: &BridgeConfig,
        session: zenoh::Session,
        initial: Option<Vec<f64>>,
    ) -> Result<Self, BridgeError> {
        let (chain, plane) = config.pen_chain_and_plane()?;
        // The sheet as a tracker reports it: the simulated one moves with it, and the pen
        // samples stay in its own coordinates.
        let sheet = Arc::new(Mutex::new(plane));
        let sheet_sink = Arc::clone(&sheet);
        let sheet_config = config.plane.clone();
        let poses = session
            .declare_subscriber(config.keys().plane())
            .callback(move |sample| {
                let bytes = sample.payload().to_bytes();
                let frame = sheet_config.placed_by(&bytes).ok().map(|(_, frame)| frame);
                if let (Some(frame), Ok(mut sheet)) = (frame, sheet_sink.lock()) {
                    *sheet = frame;
                }
            })
            .await
            .map_err(BridgeError::zenoh)?;
        let initial = match initial {
            Some(q) => q,
            None if chain.dof() == BAXTER_NEUTRAL.len() => config.model.arm.neutral().to_vec(),
            None => chain.mid_range(),
        };
        chain
            .check_positions(&initial)
            .map_err(|e| BridgeError::Config(e.to_string()))?;
        let keys = config.keys();
        let target = Arc::new(Mutex::new(initial.clone()));
        let names = chain.joint_names().to_vec();
        let sink = Arc::clone(&target);
        let wanted = names.clone();
        let commands = session
            .declare_subscriber(keys.joint_command())
            .callback(move |sample| {
                let bytes = sample.payload().to_bytes();
                let Ok(command) = serde_json::from_slice::<JointCommand>(&bytes) else {
                    return;
                };
                if command.names.len() != command.positions.len() {
                    return;
                }
                if let Ok(mut target) = sink.lock() {
                    for (j, name) in wanted.iter().enumerate() {
                        if let Some(k) = command.names.iter().position(|n| n == name) {
                            target[j] = command.positions[k];
                        }
                    }
                }
            })
            .await
            .map_err(BridgeError::zenoh)?;
        let period = Duration::from_secs_f64(1.0 / config.plan.control_rate_hz);
        let (shutdown, mut stop) = watch::channel(false);
        let task = tokio::spawn(async move {
            let mut q = initial;
            let mut ticker = tokio::time::interval(period);
            ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            loop {
                tokio::select! {
                    _ = stop.changed() => break,
                    _ = ticker.tick() => {
                        let goal = target.lock().map(|t| t.clone()).unwrap_or_else(|_| q.clone());
                        let before = q.clone();
                        follow(&chain, &mut q, &goal, period.as_secs_f64());
                        let stamp = now_s();
                        let velocities = q.iter().zip(&before).map(|(a, b)| (a - b) / period.as_secs_f64()).collect();
                        let state = JointState { stamp, names: names.clone(), positions: q.clone(), velocities };
                        let body = serde_json::to_string(&state).unwrap_or_default();
                        let _ = session.put(keys.joint_states(), body).encoding(Encoding::APPLICATION_JSON).await;
                        let plane = sheet.lock().map(|s| *s).ok();
                        let Some(plane) = plane else { continue };
                        let pen = pen_sample(&chain, &plane, &q, stamp);
                        let body = serde_json::to_string(&pen).unwrap_or_default();
                        let _ = session.put(keys.pen(), body).encoding(Encoding::APPLICATION_JSON).await;
                    }
                }
            }
            drop((commands, poses));
            Ok(())
        });
        let running = Stoppable::new(shutdown, task);
        Ok(Self { running })
    }

    /// Stops the simulator.
    pub async fn shutdown(self) -> Result<(), BridgeError> {
        self.running.stop().await
    }

    /// A sender that shuts the simulator down.
    pub fn shutdown_handle(&self) -> watch::Sender<bool> {
        self.running.handle()
    }
}

/// The pen tip of the arm at `q`, on the paper.
pub fn pen_sample(chain: &Chain, plane: &PlaneFrame, q: &[f64], stamp: f64) -> PenSample {
    let tip = chain.tool_pose(q);
    let (xy, height_m) = plane.to_paper(&nalgebra::Point3::from(tip.translation.vector));
    PenSample {
        stamp,
        xy,
        height_m,
        down: height_m.abs() <= CONTACT_HEIGHT_M,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::model::Arm;

    #[test]
    fn the_simulated_arm_moves_at_most_its_velocity_limit() {
        let chain = Chain::baxter(Arm::Left).unwrap();
        // Far beyond one step in the first joint, and past the upper limit in the last.
        let target = [1.0, -0.55, 0.0, 0.75, 0.0, 1.26, 5.0];
        let mut q = BAXTER_NEUTRAL.to_vec();
        follow(&chain, &mut q, &target, 0.01);
        assert!((q[0] - 0.015).abs() < 1e-12);
        assert!((q[6] - 0.04).abs() < 1e-12);
        for _ in 0..1000 {
            follow(&chain, &mut q, &target, 0.01);
        }
        assert!((q[0] - 1.0).abs() < 1e-12);
        assert_eq!(q[6], 3.059, "stays inside the limit");
    }
}
