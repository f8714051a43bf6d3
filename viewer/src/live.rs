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
//! | `{prefix}/robots/{robot}/pen` | `live/robots/{robot}/pen` | `Points2D` while the pen is down |

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use rerun::{LineStrips2D, Points2D, RecordingStream, Scalars, TextLog};
use tokio::sync::{mpsc, watch};

use crate::error::ViewerError;

/// Messages recorded, per kind of key.
pub type Counts = BTreeMap<String, usize>;

fn segment(key: &str, index: usize) -> String {
    key.split('/').nth(index).unwrap_or("unknown").to_string()
}

/// Logs one received sample; returns the kind of key it was.
pub fn log_sample(
    rec: &RecordingStream,
    prefix: &str,
    key: &str,
    payload: &[u8],
) -> Option<&'static str> {
    let rest = key.strip_prefix(prefix)?.strip_prefix('/')?;
    let value: serde_json::Value = serde_json::from_slice(payload).ok()?;
    let depth = prefix.split('/').count();
    let part = |i: usize| segment(key, depth + i);
    let parts: Vec<&str> = rest.split('/').collect();
    match parts.as_slice() {
        ["skills", _, "rollouts"] => {
            let p: Vec<[f64; 2]> = serde_json::from_value(value["p"].clone()).ok()?;
            let down: Vec<bool> = serde_json::from_value(value["pen_down"].clone())
                .unwrap_or_else(|_| vec![true; p.len()]);
            let mut strips: Vec<Vec<[f32; 2]>> = Vec::new();
            let mut previous = false;
            for (point, d) in p.iter().zip(&down) {
                if *d {
                    if !previous {
                        strips.push(Vec::new());
                    }
                    if let Some(s) = strips.last_mut() {
                        s.push([point[0] as f32, point[1] as f32]);
                    }
                }
                previous = *d;
            }
            rec.log(
                format!("live/skills/{}/rollout", part(1)),
                &LineStrips2D::new(strips),
            )
            .ok()?;
            Some("rollouts")
        }
        ["jobs", _, "progress"] => {
            let job = part(1);
            if let Some(ll) = value["log_likelihood"].as_f64() {
                rec.log(
                    format!("live/jobs/{job}/log_likelihood"),
                    &Scalars::new([ll]),
                )
                .ok()?;
            }
            if let Some(state) = value["state"].as_str() {
                rec.log(
                    format!("live/jobs/{job}/state"),
                    &TextLog::new(state.to_string()),
                )
                .ok()?;
            }
            Some("progress")
        }
        ["robots", _, leaf @ ("joint_command" | "joint_states")] => {
            let robot = part(1);
            let names: Vec<String> = serde_json::from_value(value["names"].clone()).ok()?;
            let positions: Vec<f64> = serde_json::from_value(value["positions"].clone()).ok()?;
            let group = if *leaf == "joint_command" {
                "command"
            } else {
                "joints"
            };
            for (name, q) in names.iter().zip(&positions) {
                rec.log(
                    format!("live/robots/{robot}/{group}/{name}"),
                    &Scalars::new([*q]),
                )
                .ok()?;
            }
            Some(if *leaf == "joint_command" {
                "joint_command"
            } else {
                "joint_states"
            })
        }
        ["robots", _, "status"] => {
            let text = format!(
                "{} {} {}",
                value["state"].as_str().unwrap_or("?"),
                value["trajectory"].as_str().unwrap_or(""),
                value["reason"].as_str().unwrap_or("")
            );
            rec.log(
                format!("live/robots/{}/status", part(1)),
                &TextLog::new(text.trim().to_string()),
            )
            .ok()?;
            Some("status")
        }
        ["robots", _, "pen"] => {
            if value["down"] == true {
                let xy: [f64; 2] = serde_json::from_value(value["xy"].clone()).ok()?;
                rec.log(
                    format!("live/robots/{}/pen", part(1)),
                    &Points2D::new([[xy[0] as f32, xy[1] as f32]]),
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
    let (tx, mut rx) = mpsc::unbounded_channel::<(String, Vec<u8>)>();
    let mut subscribers = Vec::new();
    for pattern in [
        "skills/*/rollouts",
        "jobs/*/progress",
        "robots/*/joint_command",
        "robots/*/joint_states",
        "robots/*/status",
        "robots/*/pen",
    ] {
        let tx = tx.clone();
        let subscriber = session
            .declare_subscriber(format!("{prefix}/{pattern}"))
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
    let deadline = duration.map(|d| tokio::time::Instant::now() + d);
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
