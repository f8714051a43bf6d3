//! What Quill's tests share, so that every test site sets up the same real parts the same
//! way: free loopback ports, Zenoh router and client configurations (explicit `127.0.0.1`
//! endpoints, multicast and gossip scouting off), sessions, temporary directories removed on
//! drop, the shipped data files, a collector of JSON payloads on a key, path distances, and
//! reading a rerun recording back with rerun's own tools.
#![allow(clippy::expect_used, clippy::unwrap_used, missing_docs)]

use std::path::PathBuf;
use std::time::{Duration, Instant};

use tokio::sync::mpsc;

/// A free loopback port (bound and released).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// No scouting: every session finds its peers through explicit endpoints only.
const NO_SCOUTING: &str = "scouting: { multicast: { enabled: false }, gossip: { enabled: false } }";

/// A router listening on `port` of 127.0.0.1.
pub fn router_config(port: u16) -> String {
    format!(
        r#"{{ mode: "router", listen: {{ endpoints: ["tcp/127.0.0.1:{port}"] }}, {NO_SCOUTING} }}"#
    )
}

/// A client of the router on `port`.
pub fn client_config(port: u16) -> String {
    format!(
        r#"{{ mode: "client", connect: {{ endpoints: ["tcp/127.0.0.1:{port}"] }}, {NO_SCOUTING} }}"#
    )
}

/// A peer listening on `port` of 127.0.0.1.
pub fn peer_config(port: u16) -> String {
    format!(
        r#"{{ mode: "peer", listen: {{ endpoints: ["tcp/127.0.0.1:{port}"] }}, {NO_SCOUTING} }}"#
    )
}

/// Opens a session from a JSON5 configuration.
pub async fn open(json5: &str) -> zenoh::Session {
    zenoh::open(zenoh::Config::from_json5(json5).unwrap())
        .await
        .unwrap()
}

/// The workspace's root directory.
pub fn workspace_root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// The shipped data file `name` (in `data/`).
pub fn data(name: &str) -> String {
    let path = workspace_root().join("data").join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A temporary directory removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    /// A new empty directory named after `tag`.
    pub fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!(
            "quill-test-{tag}-{}",
            uuid::Uuid::new_v4().simple()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    /// A path inside the directory.
    pub fn join(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// One sample a [`Collector`] received.
#[derive(Debug, Clone)]
pub struct Received {
    /// When it arrived.
    pub at: Instant,
    /// Its key.
    pub key: String,
    /// Its payload as JSON (`null` when it is not JSON).
    pub value: serde_json::Value,
    /// Its payload's bytes.
    pub bytes: Vec<u8>,
}

/// What arrives on one key (or key expression), in order.
pub struct Collector {
    pub rx: mpsc::UnboundedReceiver<Received>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
}

impl Collector {
    /// Subscribes `session` to `key`.
    pub async fn subscribe(session: &zenoh::Session, key: &str) -> Collector {
        let (tx, rx) = mpsc::unbounded_channel();
        let subscriber = session
            .declare_subscriber(key)
            .callback(move |sample| {
                let bytes = sample.payload().to_bytes().into_owned();
                let _ = tx.send(Received {
                    at: Instant::now(),
                    key: sample.key_expr().as_str().to_string(),
                    value: serde_json::from_slice(&bytes).unwrap_or(serde_json::Value::Null),
                    bytes,
                });
            })
            .await
            .unwrap();
        Collector {
            rx,
            _subscriber: subscriber,
        }
    }

    /// Everything received so far.
    pub fn drain(&mut self) -> Vec<Received> {
        let mut out = Vec::new();
        while let Ok(item) = self.rx.try_recv() {
            out.push(item);
        }
        out
    }

    /// The JSON payloads received so far.
    pub fn values(&mut self) -> Vec<serde_json::Value> {
        self.drain().into_iter().map(|r| r.value).collect()
    }

    /// The next JSON payload within `timeout`.
    pub async fn next(&mut self, timeout: Duration) -> Option<serde_json::Value> {
        match tokio::time::timeout(timeout, self.rx.recv()).await {
            Ok(Some(received)) => Some(received.value),
            _ => None,
        }
    }

    /// Waits for a payload whose `state` is one of `states`; returns every payload seen.
    pub async fn until_state(
        &mut self,
        states: &[&str],
        timeout: Duration,
    ) -> Vec<serde_json::Value> {
        let deadline = Instant::now() + timeout;
        let mut seen = Vec::new();
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.next(left).await {
                Some(value) => {
                    let done = states.iter().any(|s| value["state"] == *s);
                    seen.push(value);
                    if done {
                        return seen;
                    }
                }
                None => panic!("no state in {states:?} within {timeout:?}; saw {seen:?}"),
            }
        }
    }

    /// Waits as [`Collector::until_state`] does; returns the `reason` of the payload that
    /// ended the wait (empty when it gives none).
    pub async fn reason_on(&mut self, states: &[&str], timeout: Duration) -> String {
        let seen = self.until_state(states, timeout).await;
        let reason = seen.last().and_then(|v| v["reason"].as_str());
        reason.unwrap_or_default().to_string()
    }
}

/// Distance from `point` to the nearest of `points`, m.
pub fn nearest_distance(point: [f64; 2], points: &[[f64; 2]]) -> f64 {
    points
        .iter()
        .map(|q| ((q[0] - point[0]).powi(2) + (q[1] - point[1]).powi(2)).sqrt())
        .fold(f64::INFINITY, f64::min)
}

/// Distance from `point` to the polyline through consecutive points of `path` for which
/// `keep` holds at both ends, m.
pub fn distance_to_polyline(point: [f64; 2], path: &[[f64; 2]], keep: &[bool]) -> f64 {
    let mut best = f64::INFINITY;
    for i in 1..path.len() {
        if !(keep[i] && keep[i - 1]) {
            continue;
        }
        let (a, b) = (path[i - 1], path[i]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let length2 = dx * dx + dy * dy;
        let u = if length2 > 0.0 {
            (((point[0] - a[0]) * dx + (point[1] - a[1]) * dy) / length2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (x, y) = (a[0] + u * dx, a[1] + u * dy);
        best = best.min(((point[0] - x).powi(2) + (point[1] - y).powi(2)).sqrt());
    }
    best
}

/// `rerun rrd verify` on `file`, then its entity summary (`{path: {rows, static,
/// timelines}}`) from rerun's own reader, with the rerun-sdk Python that `QUILL_RERUN_PYTHON`
/// names (`.ci/run` installs it). `None` outside CI when it is not set.
pub fn rerun_read_back(file: &std::path::Path) -> Option<serde_json::Value> {
    let python = match std::env::var("QUILL_RERUN_PYTHON") {
        Ok(p) if !p.is_empty() => PathBuf::from(p),
        _ => {
            assert!(
                std::env::var("CI").is_err(),
                "QUILL_RERUN_PYTHON must name rerun-sdk's Python under CI"
            );
            eprintln!("QUILL_RERUN_PYTHON is not set: the recording is not read back");
            return None;
        }
    };
    let verify = std::process::Command::new(python.with_file_name("rerun"))
        .args(["rrd", "verify"])
        .arg(file)
        .output()
        .unwrap();
    assert!(
        verify.status.success(),
        "rerun rrd verify: {}",
        String::from_utf8_lossy(&verify.stderr)
    );
    let out = std::process::Command::new(&python)
        .arg(format!(
            "{}/scripts/rrd-summary.py",
            workspace_root().display()
        ))
        .arg(file)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "rrd-summary: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).unwrap())
}

/// The README's examples, compiled by `cargo test` so that the front door stays true. They
/// live here, where nothing else depends on the README, so that editing it rebuilds only this.
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
pub struct ReadmeExamples;
