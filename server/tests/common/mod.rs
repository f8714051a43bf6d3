//! Test harness of the server tests: a server on a loopback port with its own temporary
//! SQLite file (or a given database), a real HTTP client, and helpers for the flows.

#![allow(dead_code, unused_imports, clippy::expect_used, clippy::unwrap_used)]

use std::time::{Duration, Instant};

use quill_server::RunningServer;
use quill_server::config::ServerConfig;

pub use quill_testkit::{TempDir, data, free_port};

/// A server started in this process.
pub struct Harness {
    pub server: Option<RunningServer>,
    pub base: String,
    pub client: reqwest::Client,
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
        Harness {
            server: Some(server),
            base,
            client: reqwest::Client::new(),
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

/// POSTs JSON, returning status and body.
pub async fn post(client: &reqwest::Client, url: &str, body: &str) -> (u16, serde_json::Value) {
    let response = client
        .post(url)
        .header("content-type", "application/json")
        .body(body.to_string())
        .send()
        .await
        .expect("request");
    let status = response.status().as_u16();
    let text = response.text().await.expect("body");
    (
        status,
        serde_json::from_str(&text).unwrap_or(serde_json::Value::String(text)),
    )
}

pub async fn get(client: &reqwest::Client, url: &str) -> (u16, serde_json::Value) {
    let response = client.get(url).send().await.expect("request");
    let status = response.status().as_u16();
    let text = response.text().await.expect("body");
    (
        status,
        serde_json::from_str(&text).unwrap_or(serde_json::Value::String(text)),
    )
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
    let (status, job) = post(&h.client, &h.url(&format!("/v1/skills/{id}/jobs")), body).await;
    assert_eq!(status, 202, "{job}");
    job["id"].as_str().expect("a job id").to_string()
}

/// How many demonstrations the skill `id` holds, read over HTTP.
pub async fn demo_count(h: &Harness, id: &str) -> usize {
    let demos = get(&h.client, &h.url(&format!("/v1/skills/{id}/demos")))
        .await
        .1;
    match demos.as_array() {
        Some(demos) => demos.len(),
        None => panic!("the demos of skill {id} are not a list: {demos}"),
    }
}

/// Asserts that a response is an RFC 9457 problem with `status` whose `detail` names `word`.
pub fn assert_problem(response: &(u16, serde_json::Value), status: u16, word: &str) {
    let (got, body) = response;
    assert_eq!(*got, status, "{body}");
    let detail = body["detail"].as_str().unwrap_or_default();
    assert!(detail.contains(word), "detail should name {word:?}: {body}");
}

/// Creates a skill and uploads a shipped demonstration set; returns the skill id.
pub async fn skill_with_demos(client: &reqwest::Client, base: &str, file: &str) -> String {
    let (status, skill) = post(client, &format!("{base}/v1/skills"), r#"{"name": "永"}"#).await;
    assert_eq!(status, 201, "{skill}");
    let id = skill["id"].as_str().expect("id").to_string();
    let (status, body) = post(client, &format!("{base}/v1/skills/{id}/demos"), &data(file)).await;
    assert_eq!(status, 201, "{body}");
    id
}

/// Polls a job until it ends (or panics after `limit`).
pub async fn wait_for_job(
    client: &reqwest::Client,
    base: &str,
    job: &str,
    limit: Duration,
) -> serde_json::Value {
    let started = Instant::now();
    loop {
        let (status, body) = get(client, &format!("{base}/v1/jobs/{job}")).await;
        assert_eq!(status, 200, "{body}");
        if matches!(
            body["state"].as_str(),
            Some("succeeded" | "failed" | "cancelled")
        ) {
            return body;
        }
        assert!(
            started.elapsed() < limit,
            "job {job} still {} after {limit:?}",
            body["state"]
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

/// The admin URL of the test PostgreSQL (`QUILL_TEST_POSTGRES`, started by
/// `scripts/postgres-test-cluster.sh`). Under CI its absence fails the test; elsewhere the
/// test says so and returns.
pub fn postgres_admin_url() -> Option<String> {
    match std::env::var("QUILL_TEST_POSTGRES") {
        Ok(url) => Some(url),
        Err(_) if std::env::var("CI").is_ok() => {
            panic!("CI must provide QUILL_TEST_POSTGRES (see scripts/postgres-test-cluster.sh)")
        }
        Err(_) => {
            eprintln!(
                "QUILL_TEST_POSTGRES is not set: start scripts/postgres-test-cluster.sh to run this test"
            );
            None
        }
    }
}

/// A fresh database on the test PostgreSQL, when there is one (see
/// [`postgres_admin_url`]); returns its URL.
pub async fn fresh_postgres() -> Option<String> {
    let admin = postgres_admin_url()?;
    Some(fresh_postgres_database(&admin).await)
}

/// A fresh database on the test server; returns its URL.
pub async fn fresh_postgres_database(admin: &str) -> String {
    sqlx::any::install_default_drivers();
    let name = format!("quill_test_{}", uuid::Uuid::new_v4().simple());
    let pool = sqlx::AnyPool::connect(admin)
        .await
        .expect("connect to the test PostgreSQL");
    sqlx::query(sqlx::AssertSqlSafe(format!("CREATE DATABASE {name}")))
        .execute(&pool)
        .await
        .expect("create database");
    pool.close().await;
    let base = admin.rsplit_once('/').map_or(admin, |(b, _)| b);
    format!("{base}/{name}")
}
