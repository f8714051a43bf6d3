//! `deploy/`: every Zenoh configuration loads with zenoh's own parser, the example
//! `quill.toml` and `bridge-*.toml` load with the programs' parsers, and a router running the
//! deploy ACL (on a loopback TCP port instead of TLS, with the example credentials) lets a
//! bridge put on its own robot's keys and stops its put on another robot's.

use std::path::PathBuf;
use std::time::Duration;

use quill_testkit::free_port;

fn deploy(path: &str) -> PathBuf {
    PathBuf::from(format!(
        "{}/../deploy",
        std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").into())
    ))
    .join(path)
}

#[test]
fn every_deploy_config_loads_with_its_parser() {
    let mut zenoh_files = 0;
    for entry in std::fs::read_dir(deploy("zenoh")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "json5") {
            zenoh::Config::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            zenoh_files += 1;
        }
    }
    assert_eq!(
        zenoh_files, 6,
        "router, server, two bridges, recorder, and the one-machine client"
    );
    // The client the docs use connects where `quill-server serve` listens by default.
    let client = std::fs::read_to_string(deploy("zenoh").join("client.json5")).unwrap();
    assert!(
        client.contains("mode: \"client\"") && client.contains("tcp/127.0.0.1:7447"),
        "{client}"
    );
    let server = quill_server::config::ServerConfig::from_file(&deploy("quill.toml")).unwrap();
    assert!(
        server
            .database
            .as_deref()
            .unwrap()
            .starts_with("postgres://")
    );
    assert_eq!(server.tokens.len(), 2);
    let bridge = quill_bridge::BridgeConfig::from_file(&deploy("bridge-baxter-left.toml")).unwrap();
    assert_eq!(bridge.robot, "baxter-left");
    assert!(bridge.ros1.enabled);
    bridge.plane.frame().unwrap();
    bridge.plan.validate().unwrap();
    let ros2 = quill_bridge::BridgeConfig::from_file(&deploy("bridge-ros2.toml")).unwrap();
    assert!(ros2.ros2.enabled);
    assert_eq!(
        ros2.ros2,
        quill_bridge::config::Ros2Output {
            enabled: true,
            ..Default::default()
        },
        "the example shows the defaults"
    );
    ros2.ros2.validate().unwrap();
}

fn client(port: u16, user: &str) -> zenoh::Config {
    let mut config = zenoh::Config::from_file(deploy(&format!(
        "zenoh/{}.json5",
        match user {
            "quill-server" => "server",
            "baxter-left" => "bridge-baxter-left",
            _ => "bridge-baxter-right",
        }
    )))
    .unwrap();
    config
        .insert_json5("connect/endpoints", &format!(r#"["tcp/127.0.0.1:{port}"]"#))
        .unwrap();
    config
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_deploy_acl_confines_a_bridge_to_its_own_robot() {
    let port = free_port();
    let mut router = zenoh::Config::from_file(deploy("zenoh/router.json5")).unwrap();
    router
        .insert_json5("listen/endpoints", &format!(r#"["tcp/127.0.0.1:{port}"]"#))
        .unwrap();
    let credentials = deploy("zenoh/credentials.example");
    router
        .insert_json5(
            "transport/auth/usrpwd/dictionary_file",
            &format!("{:?}", credentials.display().to_string()),
        )
        .unwrap();
    let router = zenoh::open(router).await.unwrap();

    let server = zenoh::open(client(port, "quill-server")).await.unwrap();
    let left = zenoh::open(client(port, "baxter-left")).await.unwrap();
    let status = server
        .declare_subscriber("quill/robots/*/status")
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(1000)).await;

    left.put("quill/robots/baxter-left/status", r#"{"state":"done"}"#)
        .await
        .unwrap();
    let allowed = tokio::time::timeout(Duration::from_secs(5), status.recv_async()).await;
    let sample = allowed.expect("the allowed put arrives").unwrap();
    assert_eq!(
        sample.key_expr().as_str(),
        "quill/robots/baxter-left/status"
    );

    // The same bridge writing on the right arm's keys is dropped at the router.
    left.put("quill/robots/baxter-right/status", r#"{"state":"done"}"#)
        .await
        .unwrap();
    let denied = tokio::time::timeout(Duration::from_millis(1500), status.recv_async()).await;
    assert!(
        denied.is_err(),
        "the denied put arrived: {:?}",
        denied.map(|s| s.map(|s| s.key_expr().to_string()))
    );

    // A wrong password is refused at connection.
    let mut intruder = client(port, "baxter-left");
    intruder
        .insert_json5("transport/auth/usrpwd/password", r#""wrong""#)
        .unwrap();
    assert!(
        zenoh::open(intruder).await.is_err(),
        "a wrong password connects"
    );

    drop(status);
    left.close().await.unwrap();
    server.close().await.unwrap();
    router.close().await.unwrap();
}
