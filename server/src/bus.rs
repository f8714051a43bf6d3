//! The Zenoh side of the server (architecture.md §5): one session; rollouts published on
//! `{prefix}/skills/{skill}/rollouts` and, for a named robot, `{prefix}/robots/{robot}/
//! trajectory`; job progress on `{prefix}/jobs/{job}/progress`; queryables for a skill's model
//! and for uploading a demonstration; a liveliness token `{prefix}/alive/server/{id}`; and
//! watchers of the bridges' liveliness tokens and status events, which feed
//! [`crate::robots::RobotRegistry`].

use std::sync::Arc;

use thiserror::Error;
use tokio::sync::mpsc;
use zenoh::bytes::Encoding;
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;

use crate::intake::Intake;
use crate::jobs::JobEvent;
use crate::robots::{RobotRegistry, robot_of};
use crate::store::Store;
use quill_wire::{Key, KeySpace, PenSample, StatusEvent};

/// A Zenoh failure.
#[derive(Debug, Error)]
#[error("zenoh: {0}")]
pub struct BusError(pub String);

/// The server's Zenoh session and its declarations.
pub struct Bus {
    session: zenoh::Session,
    keys: KeySpace,
    tasks: std::sync::Mutex<Vec<tokio::task::JoinHandle<()>>>,
    token: std::sync::Mutex<Option<zenoh::liveliness::LivelinessToken>>,
}

impl std::fmt::Debug for Bus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bus")
            .field("prefix", &self.keys.prefix())
            .finish()
    }
}

fn err(e: impl std::fmt::Display) -> BusError {
    BusError(quill_process::without_source_locations(&e.to_string()))
}

impl Bus {
    /// Opens the session from a JSON5 configuration and declares the queryables and the
    /// liveliness token. `progress` receives job events to publish.
    pub async fn open(
        config_json5: &str,
        prefix: &str,
        server_id: &str,
        intake: Intake,
        robots: Arc<RobotRegistry>,
        mut progress: mpsc::UnboundedReceiver<JobEvent>,
    ) -> Result<Bus, BusError> {
        let config = zenoh::Config::from_json5(config_json5).map_err(err)?;
        let session = zenoh::open(config).await.map_err(err)?;
        let keys = KeySpace::new(prefix);
        let mut tasks = Vec::new();

        let models = session
            .declare_queryable(keys.model(quill_wire::keys::ANY))
            .await
            .map_err(err)?;
        let model_store: Store = intake.store.clone();
        let model_keys = keys.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(query) = models.recv_async().await {
                let key = query.key_expr().as_str().to_string();
                let answer = match model_keys.parse(&key) {
                    Some(Key::Model { skill }) => model_store
                        .latest_model(skill)
                        .await
                        .map_err(|e| e.to_string()),
                    _ => Err("name one skill: {prefix}/skills/{id}/model".to_string()),
                };
                let sent = match answer {
                    Ok(Some(model)) => {
                        query
                            .reply(&key, model)
                            .encoding(Encoding::APPLICATION_JSON)
                            .await
                    }
                    Ok(None) => {
                        query
                            .reply_err(problem(
                                404,
                                "the skill has no learned model (or does not exist)",
                            ))
                            .await
                    }
                    Err(e) => query.reply_err(problem(400, &e)).await,
                };
                if let Err(e) = sent {
                    tracing::warn!(error = %e, "could not answer a model query");
                }
            }
        }));

        let demos = session
            .declare_queryable(keys.demos(quill_wire::keys::ANY))
            .await
            .map_err(err)?;
        let demo_intake = intake;
        let demo_keys = keys.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(query) = demos.recv_async().await {
                let key = query.key_expr().as_str().to_string();
                let payload = query
                    .payload()
                    .map(|p| p.to_bytes().into_owned())
                    .unwrap_or_default();
                let result = upload(&demo_intake, skill_of(&demo_keys, &key), &payload).await;
                let sent = match result {
                    Ok(ids) => {
                        let body = serde_json::to_string(&quill_wire::api::DemoIds { demos: ids })
                            .unwrap_or_default();
                        query
                            .reply(&key, body)
                            .encoding(Encoding::APPLICATION_JSON)
                            .await
                    }
                    Err((status, detail)) => query.reply_err(problem(status, &detail)).await,
                };
                if let Err(e) = sent {
                    tracing::warn!(error = %e, "could not answer a demo upload");
                }
            }
        }));

        let publisher = session.clone();
        let progress_keys = keys.clone();
        tasks.push(tokio::spawn(async move {
            while let Some(event) = progress.recv().await {
                let key = progress_keys.job_progress(&event.job);
                let body = serde_json::to_string(&event).unwrap_or_default();
                if let Err(e) = publisher
                    .put(key, body)
                    .encoding(Encoding::APPLICATION_JSON)
                    .await
                {
                    tracing::debug!(error = %e, "progress not published");
                }
            }
        }));

        // Bridges: `history` reports the tokens already there when the server starts, so a
        // bridge started first is seen too.
        let bridges = session
            .liveliness()
            .declare_subscriber(keys.robot(quill_wire::keys::ANY).alive())
            .history(true)
            .await
            .map_err(err)?;
        let alive_robots = Arc::clone(&robots);
        let alive_keys = keys.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(sample) = bridges.recv_async().await {
                let Some(robot) = robot_of(sample.key_expr().as_str(), &alive_keys) else {
                    continue;
                };
                let now = crate::store::now_ms();
                match sample.kind() {
                    SampleKind::Put => {
                        tracing::info!(%robot, "robot bridge connected");
                        alive_robots.arrived(&robot, now);
                    }
                    SampleKind::Delete => {
                        tracing::warn!(%robot, "robot bridge gone");
                        alive_robots.left(&robot, now);
                    }
                }
            }
        }));
        let every = keys.robot(quill_wire::keys::ANY);
        let status_robots = Arc::clone(&robots);
        let on_status = move |robot: &str, payload: &[u8]| {
            // Anything that is not a status event is not a bridge's.
            if let Some(status) = StatusEvent::from_payload(payload) {
                status_robots.status(robot, status, crate::store::now_ms());
            }
        };
        follow_robots(&session, &mut tasks, every.status(), &keys, on_status).await?;
        // Pen samples, relayed to `GET /v1/robots/{robot}/events` (nothing is stored).
        let on_pen = move |robot: &str, payload: &[u8]| {
            if let Some(pen) = PenSample::from_payload(payload) {
                robots.pen(robot, pen);
            }
        };
        follow_robots(&session, &mut tasks, every.pen(), &keys, on_pen).await?;

        let token = session
            .liveliness()
            .declare_token(keys.alive_server(server_id))
            .await
            .map_err(err)?;
        Ok(Bus {
            session,
            keys,
            tasks: std::sync::Mutex::new(tasks),
            token: std::sync::Mutex::new(Some(token)),
        })
    }

    /// Publishes a rollout on the skill's key and, for a robot, on its trajectory key.
    pub async fn publish_rollout(
        &self,
        skill: &str,
        robot: Option<&str>,
        body: &str,
    ) -> Result<(), BusError> {
        // The robot's copy goes first. A rollout is often larger than Zenoh's transmit queue
        // (two 64 KB batches): two of them back to back under `Drop` can lose the second on a
        // busy machine, so both wait for room instead.
        let mut keys = Vec::new();
        if let Some(robot) = robot {
            keys.push(self.keys.robot(robot).trajectory());
        }
        keys.push(self.keys.rollouts(skill));
        for key in keys {
            self.put_trajectory(key, body).await?;
        }
        Ok(())
    }

    /// Sends one trajectory (a writing's part) to `robot`'s bridge, waiting for room like a
    /// rollout.
    pub async fn publish_trajectory(&self, robot: &str, body: &str) -> Result<(), BusError> {
        self.put_trajectory(self.keys.robot(robot).trajectory(), body)
            .await
    }

    /// Puts a trajectory payload on `key`, waiting for room in the transmit queue.
    async fn put_trajectory(&self, key: String, body: &str) -> Result<(), BusError> {
        self.session
            .put(key, body.to_string())
            .encoding(Encoding::APPLICATION_JSON)
            .congestion_control(CongestionControl::Block)
            .await
            .map_err(err)
    }

    /// Asks `robot`'s bridge to stop and hold position (`{prefix}/robots/{robot}/stop`).
    pub async fn publish_stop(&self, robot: &str) -> Result<(), BusError> {
        self.put_whole(self.keys.robot(robot).stop(), Vec::new())
            .await
    }

    /// Publishes a change of pace for `robot`'s running plan (`{prefix}/robots/{robot}/adjust`).
    pub async fn publish_adjust(
        &self,
        robot: &str,
        adjust: &quill_wire::Adjust,
    ) -> Result<(), BusError> {
        let body = serde_json::to_vec(adjust).map_err(err)?;
        self.put_whole(self.keys.robot(robot).adjust(), body).await
    }

    /// Puts `body` on `key`, waiting for room rather than dropping it: a stop or a change of
    /// pace is said once.
    async fn put_whole(&self, key: String, body: Vec<u8>) -> Result<(), BusError> {
        self.session
            .put(key, body)
            .congestion_control(CongestionControl::Block)
            .await
            .map_err(err)
    }

    /// Undeclares everything and closes the session.
    pub async fn close(&self) {
        let token = self.token.lock().map(|mut t| t.take()).unwrap_or(None);
        drop(token);
        let tasks: Vec<_> = self
            .tasks
            .lock()
            .map(|mut t| t.drain(..).collect())
            .unwrap_or_default();
        for task in tasks {
            task.abort();
        }
        if let Err(e) = self.session.close().await {
            tracing::warn!(error = %e, "zenoh session did not close cleanly");
        }
    }
}

/// The problem document (the HTTP API's, RFC 9457) that a queryable replies with.
fn problem(status: u16, detail: &str) -> String {
    let status = axum::http::StatusCode::from_u16(status)
        .unwrap_or(axum::http::StatusCode::INTERNAL_SERVER_ERROR);
    let problem = crate::problem::ApiError::new(status, detail).problem();
    serde_json::to_string(&problem).unwrap_or_default()
}

/// The skill a demo-upload query names.
fn skill_of(keys: &KeySpace, key: &str) -> Option<String> {
    match keys.parse(key)? {
        Key::Demos { skill } => Some(skill.to_string()),
        _ => None,
    }
}

async fn upload(
    intake: &Intake,
    skill: Option<String>,
    payload: &[u8],
) -> Result<Vec<String>, (u16, String)> {
    let skill = skill.ok_or((
        400,
        "name one skill: {prefix}/skills/{id}/demos".to_string(),
    ))?;
    intake
        .upload(&skill, Some("application/json"), payload)
        .await
        .map_err(|e| (e.status(), e.to_string()))
}

/// Subscribes to `key` (a key of every robot) and hands each sample's payload, with the
/// robot it came from, to `each`, on a task of its own (added to `tasks`).
async fn follow_robots(
    session: &zenoh::Session,
    tasks: &mut Vec<tokio::task::JoinHandle<()>>,
    key: String,
    keys: &KeySpace,
    each: impl Fn(&str, &[u8]) + Send + 'static,
) -> Result<(), BusError> {
    let subscriber = session.declare_subscriber(key).await.map_err(err)?;
    let keys = keys.clone();
    tasks.push(tokio::spawn(async move {
        while let Ok(sample) = subscriber.recv_async().await {
            if let Some(robot) = robot_of(sample.key_expr().as_str(), &keys) {
                each(&robot, &sample.payload().to_bytes());
            }
        }
    }));
    Ok(())
}
