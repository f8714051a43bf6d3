//! Teaching by demonstration (`quill-bridge teach`): record the robot's joint states while a
//! person drags the arm, map them through forward kinematics to the pen tip on the paper,
//! split strokes where the pen leaves the paper, and upload the demonstration to the server
//! through its `{prefix}/skills/{skill}/demos` queryable.

use std::time::{Duration, Instant};

use quill_wire::demo::{DemoUpload, StrokeUpload};
use tokio::sync::{mpsc, watch};
use zenoh::bytes::Encoding;

use crate::error::BridgeError;
use crate::geometry::model::Chain;
use crate::geometry::plane::PlaneFrame;
use crate::io::config::BridgeConfig;
use crate::io::sim::pen_sample;
use crate::planning::command::JointState;

/// How strokes are found in a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct TeachSettings {
    /// The pen counts as on the paper up to this height, m.
    pub contact_height_m: f64,
    /// Strokes with fewer samples are dropped (the server needs 8).
    pub min_stroke_samples: usize,
}

impl Default for TeachSettings {
    fn default() -> Self {
        Self {
            contact_height_m: 1e-3,
            min_stroke_samples: 8,
        }
    }
}

/// Turns joint states (stamp in s, positions) into a demonstration on the paper, as it is
/// uploaded (`{"strokes": [...]}`, architecture.md §1).
pub fn demo_from_states(
    states: &[(f64, Vec<f64>)],
    chain: &Chain,
    plane: &PlaneFrame,
    settings: &TeachSettings,
) -> Result<DemoUpload, BridgeError> {
    let Some((t0, _)) = states.first() else {
        return Err(BridgeError::Teach("no joint states were recorded".into()));
    };
    let mut strokes = Vec::new();
    let mut current: Option<StrokeUpload> = None;
    let mut dropped = 0;
    let mut last_t = f64::NEG_INFINITY;
    let finish =
        |stroke: Option<StrokeUpload>, strokes: &mut Vec<StrokeUpload>, dropped: &mut usize| {
            if let Some(stroke) = stroke {
                if stroke.t.len() >= settings.min_stroke_samples {
                    strokes.push(stroke);
                } else {
                    *dropped += 1;
                }
            }
        };
    for (stamp, q) in states {
        chain
            .check_positions(q)
            .map_err(|e| BridgeError::Teach(format!("joint state: {e}")))?;
        let t = stamp - t0;
        if !(t > last_t) {
            continue;
        }
        last_t = t;
        let pen = pen_sample(chain, plane, q, *stamp);
        if pen.height_m <= settings.contact_height_m {
            let stroke = current.get_or_insert_with(StrokeUpload::default);
            stroke.t.push(t);
            stroke.p.push(&pen.xy);
        } else {
            finish(current.take(), &mut strokes, &mut dropped);
        }
    }
    finish(current.take(), &mut strokes, &mut dropped);
    if dropped > 0 {
        tracing::warn!(
            dropped,
            "strokes shorter than {} samples were dropped",
            settings.min_stroke_samples
        );
    }
    if strokes.is_empty() {
        return Err(BridgeError::Teach(format!(
            "the pen never stayed on the paper (within {} m) for {} samples",
            settings.contact_height_m, settings.min_stroke_samples
        )));
    }
    Ok(DemoUpload {
        rate_hz: None,
        strokes,
    })
}

/// When a recording ends.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingLimits {
    /// Stop after this long, if set.
    pub duration: Option<Duration>,
    /// Stop when no joint state arrived for this long, after the first one.
    pub idle: Duration,
}

/// What a teaching session produced.
#[derive(Debug, Clone, PartialEq)]
pub struct TeachOutcome {
    /// Joint states recorded.
    pub samples: usize,
    /// Strokes uploaded.
    pub strokes: usize,
    /// The server's reply payload (`{"demos": [...]}`).
    pub reply: String,
}

/// Records joint states until a limit or `stop`, then uploads the demo to `skill`.
pub async fn teach(
    config: &BridgeConfig,
    zenoh_config: zenoh::Config,
    skill: &str,
    limits: RecordingLimits,
    settings: &TeachSettings,
    mut stop: watch::Receiver<bool>,
) -> Result<TeachOutcome, BridgeError> {
    let (chain, plane) = config.pen_chain_and_plane()?;
    let keys = config.keys();
    let session = zenoh::open(zenoh_config)
        .await
        .map_err(BridgeError::zenoh)?;
    let _server = crate::io::server_watch::watch(&session, &config.prefix, "quill-bridge teach")
        .await
        .map_err(BridgeError::zenoh)?;
    let (tx, mut rx) = mpsc::unbounded_channel();
    let names = chain.joint_names().to_vec();
    let subscriber = session
        .declare_subscriber(keys.joint_states())
        .callback(move |sample| {
            if let Ok(state) = JointState::positions_of(&sample.payload().to_bytes(), &names) {
                let _ = tx.send(state);
            }
        })
        .await
        .map_err(BridgeError::zenoh)?;
    tracing::info!(key = %keys.joint_states(), "recording; move the arm");
    let started = Instant::now();
    let mut states = Vec::new();
    loop {
        let remaining = limits.duration.map(|d| d.saturating_sub(started.elapsed()));
        if remaining == Some(Duration::ZERO) {
            break;
        }
        let wait = if states.is_empty() {
            remaining.unwrap_or(Duration::from_secs(3600))
        } else {
            limits.idle
        };
        let wait = remaining.map_or(wait, |r| wait.min(r));
        tokio::select! {
            _ = stop.changed() => break,
            received = tokio::time::timeout(wait, rx.recv()) => match received {
                Ok(Some(state)) => states.push(state),
                Ok(None) => break,
                Err(_) if !states.is_empty() => break,
                Err(_) => {}
            },
        }
    }
    drop(subscriber);
    let samples = states.len();
    let demo = match demo_from_states(&states, &chain, &plane, settings) {
        Ok(demo) => demo,
        Err(e) => {
            let _ = session.close().await;
            return Err(e);
        }
    };
    let body = serde_json::to_string(&demo).map_err(|e| BridgeError::Teach(e.to_string()))?;
    let replies = session
        .get(keys.demos(skill))
        .payload(body)
        .encoding(Encoding::APPLICATION_JSON)
        .timeout(Duration::from_secs(10))
        .await
        .map_err(BridgeError::zenoh)?;
    let answer = match replies.recv_async().await {
        Ok(reply) => match reply.result() {
            Ok(sample) => Ok(String::from_utf8_lossy(&sample.payload().to_bytes()).into_owned()),
            Err(error) => Err(BridgeError::Teach(format!(
                "the server refused the demo: {}",
                String::from_utf8_lossy(&error.payload().to_bytes())
            ))),
        },
        Err(_) => Err(BridgeError::Teach(format!(
            "no server answered on {} (is quill-server running with Zenoh on?)",
            keys.demos(skill)
        ))),
    };
    let _ = session.close().await;
    Ok(TeachOutcome {
        samples,
        strokes: demo.strokes.len(),
        reply: answer?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ik::{IkSettings, IkSolver, Orientation};
    use crate::geometry::model::Arm;
    use crate::geometry::plane::{PenTool, WritingPlane};

    #[test]
    fn strokes_split_where_the_pen_leaves_the_paper() {
        let chain = Chain::baxter(Arm::Left)
            .unwrap()
            .with_tool(PenTool::default().tool_frame());
        let plane = WritingPlane::default().frame().unwrap();
        let settings = IkSettings {
            orientation: Orientation::AxisFree(nalgebra::Vector3::z_axis()),
            ..IkSettings::default()
        };
        let mut solver = IkSolver::new(chain.clone(), settings).unwrap();
        let mut q = chain.mid_range();
        let mut states = Vec::new();
        // Down for 20 samples, up 2 cm for 10, down for 20, plus a 3-sample touch at the end.
        for k in 0..53 {
            let height = if (20..30).contains(&k) || (50..51).contains(&k) {
                0.02
            } else {
                0.0
            };
            let pose = plane.pen_pose([0.02 + 0.001 * k as f64, 0.05], height);
            q = solver.solve(&pose, &q).unwrap().q;
            states.push((100.0 + 0.01 * k as f64, q.clone()));
        }
        let demo = demo_from_states(&states, &chain, &plane, &TeachSettings::default()).unwrap();
        assert_eq!(demo.strokes.len(), 2, "the 2-sample touch is dropped");
        assert_eq!(demo.strokes[0].t.len(), 20);
        assert!((demo.strokes[1].t[0] - 0.30).abs() < 1e-9);
        assert!((demo.strokes[1].p.rows().next().unwrap()[0] - 0.05).abs() < 1e-5);
        assert!(demo_from_states(&[], &chain, &plane, &TeachSettings::default()).is_err());
    }
}
