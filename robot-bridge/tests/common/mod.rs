//! Test harness: a Zenoh router on a free loopback port, client sessions, a bridge with a
//! simulated Baxter on one shared session, and collectors for the bridge's keys.
#![allow(dead_code, clippy::expect_used, clippy::unwrap_used)]

use std::time::{Duration, Instant};

use quill_bridge::{Bridge, BridgeConfig, Simulator, Trajectory};
use tokio::sync::mpsc;

pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

pub fn router_config(port: u16) -> String {
    format!(
        r#"{{ mode: "router", listen: {{ endpoints: ["tcp/127.0.0.1:{port}"] }},
             scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }} }}"#
    )
}

pub fn client_config(port: u16) -> String {
    format!(
        r#"{{ mode: "client", connect: {{ endpoints: ["tcp/127.0.0.1:{port}"] }},
             scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }} }}"#
    )
}

pub async fn open(json5: &str) -> zenoh::Session {
    zenoh::open(zenoh::Config::from_json5(json5).unwrap())
        .await
        .unwrap()
}

/// A router, a test client, and a bridge + simulator sharing one client session.
pub struct Rig {
    pub router: zenoh::Session,
    pub client: zenoh::Session,
    pub robot_session: zenoh::Session,
    pub bridge: Option<Bridge>,
    pub simulator: Option<Simulator>,
    pub config: BridgeConfig,
}

impl Rig {
    pub async fn start(adjust: impl FnOnce(&mut BridgeConfig)) -> Rig {
        let port = free_port();
        let router = open(&router_config(port)).await;
        let client = open(&client_config(port)).await;
        let mut config = BridgeConfig {
            zenoh_json5: Some(client_config(port)),
            ..BridgeConfig::default()
        };
        adjust(&mut config);
        let robot_session = open(&client_config(port)).await;
        let simulator = Simulator::start(&config, robot_session.clone(), None)
            .await
            .unwrap();
        let bridge = Bridge::start(config.clone(), robot_session.clone())
            .await
            .unwrap();
        Rig {
            router,
            client,
            robot_session,
            bridge: Some(bridge),
            simulator: Some(simulator),
            config,
        }
    }

    /// Collects JSON payloads on `key` with their arrival times.
    pub async fn collect(&self, key: &str) -> Collector {
        Collector::subscribe(&self.client, key).await
    }

    /// Waits until the bridge has seen joint states and subscriptions have propagated.
    pub async fn settle(&self) {
        tokio::time::sleep(Duration::from_millis(1200)).await;
    }

    pub async fn send(&self, trajectory: &Trajectory) {
        let body = serde_json::to_string(trajectory).unwrap();
        self.client
            .put(self.config.keys().trajectory(), body)
            .await
            .unwrap();
    }

    pub async fn stop(mut self) {
        self.bridge.take().unwrap().shutdown().await.unwrap();
        self.simulator.take().unwrap().shutdown().await.unwrap();
        self.robot_session.close().await.unwrap();
        self.client.close().await.unwrap();
        self.router.close().await.unwrap();
    }
}

pub struct Collector {
    pub rx: mpsc::UnboundedReceiver<(Instant, String, serde_json::Value, Vec<u8>)>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
}

impl Collector {
    /// Subscribes `session` to `key`.
    pub async fn subscribe(session: &zenoh::Session, key: &str) -> Collector {
        let (tx, rx) = mpsc::unbounded_channel();
        let subscriber = session
            .declare_subscriber(key)
            .callback(move |sample| {
                let value: serde_json::Value = serde_json::from_slice(&sample.payload().to_bytes())
                    .unwrap_or(serde_json::Value::Null);
                let _ = tx.send((
                    Instant::now(),
                    sample.key_expr().as_str().to_string(),
                    value,
                    sample.payload().to_bytes().into_owned(),
                ));
            })
            .await
            .unwrap();
        Collector {
            rx,
            _subscriber: subscriber,
        }
    }

    /// Everything received so far.
    pub fn drain(&mut self) -> Vec<(Instant, String, serde_json::Value, Vec<u8>)> {
        let mut out = Vec::new();
        while let Ok(item) = self.rx.try_recv() {
            out.push(item);
        }
        out
    }

    /// Waits for a status whose state is one of `states`, returning every status seen.
    pub async fn until_state(
        &mut self,
        states: &[&str],
        timeout: Duration,
    ) -> Vec<serde_json::Value> {
        let deadline = Instant::now() + timeout;
        let mut seen = Vec::new();
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match tokio::time::timeout(left, self.rx.recv()).await {
                Ok(Some((_, _, value, _))) => {
                    let state = value["state"].as_str().unwrap_or("").to_string();
                    seen.push(value);
                    if states.contains(&state.as_str()) {
                        return seen;
                    }
                }
                _ => panic!("no status in {states:?} within {timeout:?}; saw {seen:?}"),
            }
        }
    }
}

/// A circle of `radius` m around (0.05, 0.05) on the paper, pen down, `samples` over
/// `duration` s.
pub fn circle(samples: usize, radius: f64, duration: f64) -> Trajectory {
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
    Trajectory {
        format: "quill.trajectory/1".into(),
        skill: "test".into(),
        rollout: format!("circle-{samples}"),
        frame: "paper".into(),
        pen_down: vec![true; samples],
        t,
        p,
    }
}

/// Distance from `point` to the polyline through the pen-down samples of `path`.
pub fn distance_to_path(point: [f64; 2], path: &Trajectory) -> f64 {
    let mut best = f64::INFINITY;
    for i in 1..path.p.len() {
        if !(path.pen_down[i] && path.pen_down[i - 1]) {
            continue;
        }
        let (a, b) = (path.xy(i - 1), path.xy(i));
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
