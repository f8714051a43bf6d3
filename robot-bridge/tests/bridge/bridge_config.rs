//! A bridge refuses to start on settings it could not keep, on a real Zenoh session on
//! loopback, naming the setting: nothing is declared and nothing moves.

use quill_bridge::{Bridge, BridgeConfig};
use quill_testkit::{free_port, open, router_config};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn settings_a_bridge_cannot_keep_are_refused_at_start_with_the_setting_named() {
    let session = open(&router_config(free_port())).await;
    let long_timeout = BridgeConfig {
        state_timeout_s: 1e300,
        ..BridgeConfig::default()
    };
    let mut crawl = BridgeConfig::default();
    crawl.plane.approach_speed_m_s = 1e-9;
    let mut slow = BridgeConfig::default();
    slow.plan.max_slowdown = 1e6;
    for (config, expected) in [
        (
            long_timeout,
            "state_timeout_s is 1e300, over its limit of 60 s",
        ),
        (crawl, "approach_speed_m_s is 1e-9, outside 0.005–2"),
        (slow, "max_slowdown is 1000000, over its limit of 100"),
    ] {
        let error = match Bridge::start(config, session.clone()).await {
            Ok(_) => panic!("a bridge started where it should refuse: {expected}"),
            Err(error) => error.to_string(),
        };
        assert!(error.contains(expected), "{error}");
    }
    // The defaults start.
    let bridge = Bridge::start(BridgeConfig::default(), session.clone())
        .await
        .expect("the defaults start");
    bridge.shutdown().await.expect("shuts down");
    session.close().await.unwrap();
}

#[test]
fn teach_refuses_a_recording_limit_it_cannot_keep_before_connecting() {
    for (flag, expected) in [
        (
            "--duration=1e300",
            "--duration must be a finite number of seconds, got 1e300",
        ),
        ("--idle=0", "--idle must be positive, got 0"),
        ("--idle=inf", "--idle must be positive, got inf"),
    ] {
        let stderr = quill_testkit::run_to_failure(
            std::process::Command::new(env!("CARGO_BIN_EXE_quill-bridge"))
                .args(["teach", "--skill", "s", flag]),
        );
        assert!(stderr.contains(expected), "{flag}: {stderr}");
    }
}
