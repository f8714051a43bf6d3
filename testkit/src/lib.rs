//! What Quill's tests share, so that every test site sets up the same real parts the same
//! way: free loopback ports, Zenoh router and client configurations (explicit `127.0.0.1`
//! endpoints, multicast and gossip scouting off), sessions, temporary directories removed on
//! drop, the shipped data files, a collector of JSON payloads on a key, a test circle, path
//! distances, and reading a rerun recording back with rerun's own tools; Quill's programs as
//! child processes ([`process`]) and a loopback site of them ([`site`]). It links no program's
//! library but `lfd`'s, so that no crate's own tests link a second copy of that crate.
#![allow(clippy::expect_used, clippy::unwrap_used, missing_docs)]

pub mod http;
pub mod postgres;
pub mod process;
pub mod site;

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

/// Puts `body` on `key` as the server publishes rollouts: waiting for room in the transmit
/// queue (`CongestionControl::Block`) instead of dropping it, since a trajectory is often
/// larger than the queue (docs/architecture.md, §Zenoh).
pub async fn put_whole(session: &zenoh::Session, key: &str, body: String) -> zenoh::Result<()> {
    session
        .put(key, body)
        .congestion_control(zenoh::qos::CongestionControl::Block)
        .await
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

/// The JSON file at `path`, read and parsed (a panic names the file).
pub fn json_file(path: impl AsRef<std::path::Path>) -> serde_json::Value {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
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

/// A circle of `radius` m around (0.05, 0.05) on the paper, pen down, `samples` over
/// `duration` s.
pub fn circle(samples: usize, radius: f64, duration: f64) -> quill_wire::Trajectory {
    let t: Vec<f64> = (0..samples)
        .map(|i| duration * i as f64 / (samples - 1) as f64)
        .collect();
    let p = t
        .iter()
        .map(|&t| {
            let a = std::f64::consts::TAU * t / duration;
            vec![0.05 + radius * a.cos(), 0.05 + radius * a.sin()]
        })
        .collect();
    quill_wire::Trajectory {
        format: quill_wire::TRAJECTORY_FORMAT.into(),
        skill: "test".into(),
        rollout: format!("circle-{samples}"),
        frame: "paper".into(),
        pen_down: vec![true; samples],
        writing: None,
        continues: None,
        t,
        p,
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
    (1..path.len())
        .filter(|&i| keep[i] && keep[i - 1])
        .map(|i| lfd::geometry::distance_to_segment(point, path[i - 1], path[i]))
        .fold(f64::INFINITY, f64::min)
}

/// Runs `command` to its end and returns its output, asserting that it succeeded (a failure
/// shows the command and its standard error).
pub fn run_to_success(command: &mut std::process::Command) -> std::process::Output {
    let output = command.output().unwrap();
    assert!(
        output.status.success(),
        "{command:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

/// Runs `command` to its end and returns its standard error, asserting that it failed, and
/// failed with an error of its own rather than a panic (a success or a panic shows the
/// command and its standard error).
pub fn run_to_failure(command: &mut std::process::Command) -> String {
    let output = command.output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(!output.status.success(), "{command:?} succeeded: {stderr}");
    assert!(
        !stderr.contains("panicked"),
        "{command:?} panicked: {stderr}"
    );
    stderr
}

/// The Python that the environment variable `var` names (`.ci/run` sets each one to the
/// virtualenv it installs). Under CI (`CI` set) its absence fails the test, so that nothing
/// is skipped there; elsewhere the test says what it leaves out (`skipped`) and goes on
/// without it. `what` says what the Python must have.
pub fn python_from_env(var: &str, what: &str, skipped: &str) -> Option<PathBuf> {
    match std::env::var(var) {
        Ok(p) if !p.is_empty() => Some(PathBuf::from(p)),
        _ => {
            assert!(
                std::env::var("CI").is_err(),
                "{var} must name {what} under CI (.ci/run sets it)"
            );
            eprintln!("{var} is not set: {skipped}");
            None
        }
    }
}

/// `rerun rrd verify` on `file`, then its entity summary (`{path: {rows, static,
/// timelines}}`) from rerun's own reader, with the rerun-sdk Python that `QUILL_RERUN_PYTHON`
/// names (`.ci/run` installs it). `None` outside CI when it is not set.
pub fn rerun_read_back(file: &std::path::Path) -> Option<serde_json::Value> {
    let python = python_from_env(
        "QUILL_RERUN_PYTHON",
        "rerun-sdk's Python",
        "the recording is not read back",
    )?;
    run_to_success(
        std::process::Command::new(python.with_file_name("rerun"))
            .args(["rrd", "verify"])
            .arg(file),
    );
    let script = workspace_root().join("scripts/rrd-summary.py");
    let out = run_to_success(std::process::Command::new(&python).arg(script).arg(file));
    Some(serde_json::from_slice(&out.stdout).unwrap())
}

/// The README's examples, compiled by `cargo test` so that the front door stays true. They
/// live here, where nothing else depends on the README, so that editing it rebuilds only this.
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
pub struct ReadmeExamples;
