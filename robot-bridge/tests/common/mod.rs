//! Test harness: a Zenoh router on a free loopback port, client sessions, a bridge with a
//! simulated Baxter on one shared session (the rig), on top of `quill_testkit`.
#![allow(dead_code, unused_imports, clippy::expect_used, clippy::unwrap_used)]

use std::time::Duration;

use quill_bridge::{Bridge, BridgeConfig, Simulator, Trajectory};
pub use quill_testkit::{Collector, Received, client_config, free_port, open, router_config};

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
    let xy: Vec<[f64; 2]> = (0..path.t.len()).map(|i| path.xy(i)).collect();
    quill_testkit::distance_to_polyline(point, &xy, &path.pen_down)
}
