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
use zenoh::sample::SampleKind;

use crate::intake::Intake;
use crate::jobs::JobEvent;
use crate::robots::{RobotRegistry, robot_of};
use crate::store::Store;

/// A Zenoh failure.
#[derive(Debug, Error)]
#[error("zenoh: {0}")]
pub struct BusError(pub String);

/// The server's Zenoh session and its declarations.
pub struct Bus {
    session: zenoh::Session,
    prefix: String,
    tasks: std::sync::Mutex<Vec<tokio::task::JoinHandle<()>>>,
    token: std::sync::Mutex<Option<zenoh::liveliness::LivelinessToken>>,
}

impl std::fmt::Debug for Bus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bus").field("prefix", &self.prefix).finish()
    }
}

fn err(e: impl std::fmt::Display) -> BusError {
    BusError(e.to_string())
}

/// The skill id in a key `{prefix}/skills/{id}/...`.
fn skill_of(key: &str, prefix: &str) -> Option<String> {
    let rest = key.strip_prefix(prefix)?.strip_prefix("/skills/")?;
    let id = rest.split('/').next()?;
    (!id.is_empty() && id != "*" && id != "**").then(|| id.to_string())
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
        let prefix = prefix.trim_end_matches('/').to_string();
        let mut tasks = Vec::new();

        let models = session
            .declare_queryable(format!("{prefix}/skills/*/model"))
            .await
            .map_err(err)?;
        let model_store: Store = intake.store.clone();
        let model_prefix = prefix.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(query) = models.recv_async().await {
                let key = query.key_expr().as_str().to_string();
                let answer = match skill_of(&key, &model_prefix) {
                    Some(skill) => model_store
                        .latest_model(&skill)
                        .await
                        .map_err(|e| e.to_string()),
                    None => Err("name one skill: {prefix}/skills/{id}/model".to_string()),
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
            .declare_queryable(format!("{prefix}/skills/*/demos"))
            .await
            .map_err(err)?;
        let demo_intake = intake;
        let demo_prefix = prefix.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(query) = demos.recv_async().await {
                let key = query.key_expr().as_str().to_string();
                let payload = query
                    .payload()
                    .map(|p| p.to_bytes().into_owned())
                    .unwrap_or_default();
                let result = upload(&demo_intake, skill_of(&key, &demo_prefix), &payload).await;
                let sent = match result {
                    Ok(ids) => {
                        let body = serde_json::json!({ "demos": ids }).to_string();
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
        let progress_prefix = prefix.clone();
        tasks.push(tokio::spawn(async move {
            while let Some(event) = progress.recv().await {
                let key = format!("{progress_prefix}/jobs/{}/progress", event.job);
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
            .declare_subscriber(format!("{prefix}/alive/bridge/*"))
            .history(true)
            .await
            .map_err(err)?;
        let alive_robots = Arc::clone(&robots);
        let alive_prefix = prefix.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(sample) = bridges.recv_async().await {
                let Some(robot) = robot_of(sample.key_expr().as_str(), &alive_prefix) else {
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
        let statuses = session
            .declare_subscriber(format!("{prefix}/robots/*/status"))
            .await
            .map_err(err)?;
        let status_robots = robots;
        let status_prefix = prefix.clone();
        tasks.push(tokio::spawn(async move {
            while let Ok(sample) = statuses.recv_async().await {
                let Some(robot) = robot_of(sample.key_expr().as_str(), &status_prefix) else {
                    continue;
                };
                // Status events are small; anything large or not JSON is not a bridge's.
                let bytes = sample.payload().to_bytes();
                if bytes.len() > 64 * 1024 {
                    continue;
                }
                if let Ok(status) = serde_json::from_slice::<serde_json::Value>(&bytes) {
                    status_robots.status(&robot, status, crate::store::now_ms());
                }
            }
        }));

        let token = session
            .liveliness()
            .declare_token(format!("{prefix}/alive/server/{server_id}"))
            .await
            .map_err(err)?;
        Ok(Bus {
            session,
            prefix,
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
        let mut keys = vec![format!("{}/skills/{skill}/rollouts", self.prefix)];
        if let Some(robot) = robot {
            keys.push(format!("{}/robots/{robot}/trajectory", self.prefix));
        }
        for key in keys {
            self.session
                .put(key, body.to_string())
                .encoding(Encoding::APPLICATION_JSON)
                .await
                .map_err(err)?;
        }
        Ok(())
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

fn problem(status: u16, detail: &str) -> String {
    serde_json::json!({ "status": status, "detail": detail }).to_string()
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
