//! `quill-viewer record`: subscribes to the Zenoh key space and records what passes into an
//! `.rrd`, on a `time` timeline of seconds since the recording started.
//!
//! | key | entity | archetype |
//! |---|---|---|
//! | `{prefix}/skills/{skill}/rollouts` | `live/skills/{skill}/rollout` | `LineStrips2D` (pen-down runs) |
//! | `{prefix}/jobs/{job}/progress` | `live/jobs/{job}/log_likelihood`, `live/jobs/{job}/state` | `Scalars`, `TextLog` |
//! | `{prefix}/robots/{robot}/joint_command` | `live/robots/{robot}/command/{joint}` | `Scalars` |
//! | `{prefix}/robots/{robot}/joint_states` | `live/robots/{robot}/joints/{joint}` | `Scalars` |
//! | `{prefix}/robots/{robot}/status` | `live/robots/{robot}/status` | `TextLog` |
//! | (its `adjusted` events) | `live/robots/{robot}/splices`, `live/robots/{robot}/splice/checked_ms` | `TextLog`, `Scalars` |
//! | `{prefix}/robots/{robot}/pen` | `live/robots/{robot}/pen` | `Points2D` while the pen is down |
//! | `{prefix}/robots/{robot}/plane` | `live/robots/{robot}/plane` | `Arrows3D`: the sheet's x and y axes (10 cm) from its origin, m in the base frame |

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use rerun::{Arrows3D, LineStrips2D, Points2D, RecordingStream, Scalars, TextLog};
use tokio::sync::{mpsc, watch};

use quill_wire::keys::{ANY, RobotTopic};
use quill_wire::{
    JobEvent, JointCommand, JointState, Key, KeySpace, PenSample, PlanePose, StatusEvent,
    Trajectory,
};

use crate::error::ViewerError;

/// Messages recorded, per kind of key.
pub type Counts = BTreeMap<String, usize>;

/// Logs one received sample; returns the kind of key it was. A payload that is not what its
/// key carries is not logged.
pub fn log_sample(
    rec: &RecordingStream,
    prefix: &str,
    key: &str,
    payload: &[u8],
) -> Option<&'static str> {
    match KeySpace::new(prefix).parse(key)? {
        Key::Rollouts { skill } => {
            let trajectory = Trajectory::from_payload(payload).ok()?;
            let mut strips: Vec<Vec<[f32; 2]>> = Vec::new();
            let mut previous = false;
            for (i, down) in trajectory.pen_down.iter().enumerate() {
                if *down {
                    if !previous {
                        strips.push(Vec::new());
                    }
                    if let Some(s) = strips.last_mut() {
                        let [x, y] = trajectory.xy(i);
                        s.push([x as f32, y as f32]);
                    }
                }
                previous = *down;
            }
            rec.log(
                format!("live/skills/{skill}/rollout"),
                &LineStrips2D::new(strips),
            )
            .ok()?;
            Some("rollouts")
        }
        Key::JobProgress { job } => {
            let event: JobEvent = serde_json::from_slice(payload).ok()?;
            if let Some(ll) = event.progress.log_likelihood {
                rec.log(
                    format!("live/jobs/{job}/log_likelihood"),
                    &Scalars::new([ll]),
                )
                .ok()?;
            }
            rec.log(
                format!("live/jobs/{job}/state"),
                &TextLog::new(event.state.as_str()),
            )
            .ok()?;
            Some("progress")
        }
        Key::Robot {
            robot,
            topic: topic @ (RobotTopic::JointCommand | RobotTopic::JointStates),
        } => {
            let (names, positions, group, kind) = if topic == RobotTopic::JointCommand {
                let command: JointCommand = serde_json::from_slice(payload).ok()?;
                (command.names, command.positions, "command", "joint_command")
            } else {
                let state: JointState = serde_json::from_slice(payload).ok()?;
                (state.names, state.positions, "joints", "joint_states")
            };
            for (name, q) in names.iter().zip(&positions) {
                rec.log(
                    format!("live/robots/{robot}/{group}/{name}"),
                    &Scalars::new([*q]),
                )
                .ok()?;
            }
            Some(kind)
        }
        Key::Robot {
            robot,
            topic: RobotTopic::Status,
        } => {
            let event = StatusEvent::from_payload(payload)?;
            let text = format!(
                "{} {} {}",
                event.state.as_str(),
                event.trajectory,
                event.reason.unwrap_or_default()
            );
            rec.log(
                format!("live/robots/{robot}/status"),
                &TextLog::new(text.trim().to_string()),
            )
            .ok()?;
            // Every splice, on its own: what replaced the rest of the plan, and how fast.
            if let Some(splice) = &event.splice {
                let text = format!(
                    "{} {}: from {:.2} s, blend {:.2} s, stretch {:.2}, pace {:.2}, {} commands, checked in {:.1} ms (IK {:.1} ms)",
                    splice.cause,
                    event.trajectory,
                    splice.from_s,
                    splice.blend_s,
                    splice.stretch,
                    splice.pace,
                    splice.commands,
                    splice.checked_ms,
                    splice.ik_ms
                );
                rec.log(format!("live/robots/{robot}/splices"), &TextLog::new(text))
                    .ok()?;
                rec.log(
                    format!("live/robots/{robot}/splice/checked_ms"),
                    &Scalars::new([splice.checked_ms]),
                )
                .ok()?;
                return Some("splice");
            }
            Some("status")
        }
        Key::Robot {
            robot,
            topic: RobotTopic::Plane,
        } => {
            let pose: PlanePose = serde_json::from_slice(payload).ok()?;
            let finite = pose
                .origin_m
                .iter()
                .chain(&pose.x_axis)
                .chain(&pose.y_axis)
                .all(|v| v.is_finite());
            if !finite {
                return None;
            }
            let arrow = |axis: [f64; 3]| {
                let length = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
                let scale = if length > 0.0 { 0.1 / length } else { 0.0 };
                axis.map(|v| (v * scale) as f32)
            };
            let origin = pose.origin_m.map(|v| v as f32);
            rec.log(
                format!("live/robots/{robot}/plane"),
                &Arrows3D::from_vectors([arrow(pose.x_axis), arrow(pose.y_axis)])
                    .with_origins([origin, origin]),
            )
            .ok()?;
            Some("plane")
        }
        Key::Robot {
            robot,
            topic: RobotTopic::Pen,
        } => {
            let pen: PenSample = serde_json::from_slice(payload).ok()?;
            if pen.down {
                rec.log(
                    format!("live/robots/{robot}/pen"),
                    &Points2D::new([[pen.xy[0] as f32, pen.xy[1] as f32]]),
                )
                .ok()?;
            }
            Some("pen")
        }
        _ => None,
    }
}

/// Records the key space under `prefix` into `out` until `duration` passes or `stop` fires.
pub async fn record(
    zenoh_config: zenoh::Config,
    prefix: &str,
    out: &Path,
    duration: Option<Duration>,
    mut stop: watch::Receiver<bool>,
) -> Result<Counts, ViewerError> {
    let rec = rerun::RecordingStreamBuilder::new("quill").save(out)?;
    let session = zenoh::open(zenoh_config)
        .await
        .map_err(|e| ViewerError::Zenoh(e.to_string()))?;
    let _server = quill_bridge::server_watch::watch(&session, prefix, "quill-viewer record")
        .await
        .map_err(|e| ViewerError::Zenoh(e.to_string()))?;
    let (tx, mut rx) = mpsc::unbounded_channel::<(String, Vec<u8>)>();
    let mut subscribers = Vec::new();
    let keys = KeySpace::new(prefix);
    let robots = keys.robot(ANY);
    for key in [
        keys.rollouts(ANY),
        keys.job_progress(ANY),
        robots.joint_command(),
        robots.joint_states(),
        robots.status(),
        robots.pen(),
        robots.plane(),
    ] {
        let tx = tx.clone();
        let subscriber = session
            .declare_subscriber(key)
            .callback(move |sample| {
                let _ = tx.send((
                    sample.key_expr().as_str().to_string(),
                    sample.payload().to_bytes().into_owned(),
                ));
            })
            .await
            .map_err(|e| ViewerError::Zenoh(e.to_string()))?;
        subscribers.push(subscriber);
    }
    drop(tx);
    tracing::info!(out = %out.display(), prefix, "recording the key space");
    let started = Instant::now();
    // A duration past the clock's range (centuries) records until stopped.
    let deadline = duration.and_then(|d| tokio::time::Instant::now().checked_add(d));
    let mut counts = Counts::new();
    loop {
        let sleep = async {
            match deadline {
                Some(d) => tokio::time::sleep_until(d).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            _ = stop.changed() => break,
            _ = sleep => break,
            received = rx.recv() => {
                let Some((key, payload)) = received else { break };
                rec.set_duration_secs("time", started.elapsed().as_secs_f64());
                if let Some(kind) = log_sample(&rec, prefix, &key, &payload) {
                    *counts.entry(kind.to_string()).or_insert(0) += 1;
                }
            }
        }
    }
    drop(subscribers);
    let _ = session.close().await;
    rec.flush_blocking()
        .map_err(|e| ViewerError::Rerun(e.to_string()))?;
    Ok(counts)
}
