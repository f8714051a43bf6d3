//! Test harness of the server tests: a server on a loopback port with its own temporary
//! SQLite file (or a given database), a real HTTP client, and helpers for the flows.

#![allow(dead_code, unused_imports, clippy::expect_used, clippy::unwrap_used)]

use std::time::{Duration, Instant};

use quill_server::RunningServer;
use quill_server::config::ServerConfig;

pub use quill_testkit::http::{assert_problem, get, post, problem_of, typed};
pub use quill_testkit::postgres::{fresh_postgres, fresh_postgres_database, postgres_admin_url};
pub use quill_testkit::site::Api;
pub use quill_testkit::{TempDir, data, free_port};

/// A server started in this process.
pub struct Harness {
    pub server: Option<RunningServer>,
    pub base: String,
    pub client: reqwest::Client,
    /// The typed client of the same server: what a test reads a response through.
    pub quill: quill_client::Client,
    /// The same server as the other test binaries see one: skills learned from the shipped
    /// data, rollouts sent to a robot.
    pub api: Api,
    pub dir: Option<TempDir>,
}

pub fn config(dir: &TempDir) -> ServerConfig {
    ServerConfig {
        listen: "127.0.0.1:0".parse().unwrap(),
        data_dir: dir.0.clone(),
        // Tests that need Zenoh configure it on their own ports.
        zenoh: Some("off".into()),
        // The program that makes job recordings, built with the workspace's binaries.
        viewer: Some(quill_testkit::process::binary("quill-viewer")),
        ..ServerConfig::default()
    }
}

impl Harness {
    pub async fn start(tag: &str) -> Self {
        let dir = TempDir::new(tag);
        let config = config(&dir);
        Self::with_config(Some(dir), config).await
    }

    /// A server on `config`; `dir` (removed when the harness goes) may be `None` when the
    /// caller keeps the directory for a restart.
    pub async fn with_config(dir: Option<TempDir>, config: ServerConfig) -> Self {
        let server = quill_server::start(config).await.expect("server starts");
        let base = format!("http://{}", server.addr);
        let client = reqwest::Client::new();
        Harness {
            server: Some(server),
            quill: quill_client::Client::with_http(base.clone(), client.clone()),
            api: Api::new(base.clone(), client.clone()),
            base,
            client,
            dir,
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    /// Sends `method` to `path` without a body or a token.
    pub async fn send(&self, method: reqwest::Method, path: &str) -> reqwest::Response {
        let url = self.url(path);
        self.client.request(method, url).send().await.unwrap()
    }

    pub async fn stop(mut self) {
        if let Some(server) = self.server.take() {
            server.shutdown().await;
        }
    }
}

/// The HTML of the server's API reference page, `/docs`.
pub async fn docs_page(h: &Harness) -> String {
    match get(&h.client, &h.url("/docs")).await {
        (200, serde_json::Value::String(page)) => page,
        (status, body) => panic!("/docs answered {status}: {body}"),
    }
}

/// Submits a learning job with `body` on the skill `id`; asserts the 202 and returns the
/// job's id.
pub async fn submit_job(h: &Harness, id: &str, body: &str) -> String {
    let settings: serde_json::Value = serde_json::from_str(body).expect("settings are JSON");
    let job = h.quill.start_job_with(id, &settings).await;
    job.unwrap_or_else(|e| panic!("{e}")).id
}

/// How many demonstrations the skill `id` holds, read over HTTP.
pub async fn demo_count(h: &Harness, id: &str) -> usize {
    let demos = h.quill.demos(id).await;
    demos.unwrap_or_else(|e| panic!("{e}")).len()
}

/// Creates a skill and uploads a shipped demonstration set; returns the skill id.
pub async fn skill_with_demos(quill: &quill_client::Client, file: &str) -> String {
    let skill = quill
        .create_skill(&quill_wire::api::CreateSkill {
            name: "永".into(),
            ..Default::default()
        })
        .await
        .unwrap_or_else(|e| panic!("{e}"));
    let uploaded = quill.upload_demos(&skill.id, &data(file)).await;
    uploaded.unwrap_or_else(|e| panic!("{file}: {e}"));
    skill.id
}

/// Polls a job until it ends (or panics after `limit`).
pub async fn wait_for_job(
    quill: &quill_client::Client,
    job: &str,
    limit: Duration,
) -> quill_wire::api::Job {
    quill
        .wait_for_job(job, limit)
        .await
        .unwrap_or_else(|e| panic!("{e}"))
}
