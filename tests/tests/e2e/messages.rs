//! What the programs say when a newcomer gets something wrong: each message names what is
//! wrong and what to change, once, and no path inside the cargo registry.

use std::net::TcpListener;
use std::process::Command;

use quill_testkit::process::binary;
use quill_testkit::{TempDir, run_to_failure};

fn assert_no_registry_paths(message: &str) {
    assert!(
        !message.contains(".cargo/registry")
            && !message.contains("/src/")
            && !message.contains(".rs:"),
        "the message shows source locations: {message}"
    );
}

#[test]
fn a_port_in_use_names_the_address_and_the_option_to_change() {
    let dir = TempDir::new("port-in-use");
    let taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap();
    let stderr = run_to_failure(
        Command::new(binary("quill-server"))
            .args([
                "serve",
                "--listen",
                &addr.to_string(),
                "--zenoh",
                "off",
                "--data-dir",
            ])
            .arg(dir.join("data")),
    );
    let line = stderr.lines().last().unwrap_or_default();
    assert!(
        line.contains(&format!("cannot listen for HTTP on {addr}")) && line.contains("--listen"),
        "{stderr}"
    );
    assert_eq!(
        line.matches("in use").count(),
        1,
        "the cause is said once: {line}"
    );
    assert_no_registry_paths(line);

    // Zenoh's endpoint taken: the message says what to change there.
    let zenoh_taken = TcpListener::bind("127.0.0.1:0").unwrap();
    let zenoh_port = zenoh_taken.local_addr().unwrap().port();
    let config = dir.join("router.json5");
    std::fs::write(
        &config,
        format!(
            r#"{{ mode: "router", listen: {{ endpoints: ["tcp/127.0.0.1:{zenoh_port}"] }},
                 scouting: {{ multicast: {{ enabled: false }}, gossip: {{ enabled: false }} }} }}"#
        ),
    )
    .unwrap();
    let stderr = run_to_failure(
        Command::new(binary("quill-server"))
            .args(["serve", "--listen", "127.0.0.1:0", "--zenoh"])
            .arg(&config)
            .arg("--data-dir")
            .arg(dir.join("data2")),
    );
    let line = stderr.lines().last().unwrap_or_default();
    assert!(
        line.contains("--zenoh off") && line.contains(&zenoh_port.to_string()),
        "{stderr}"
    );
    assert_no_registry_paths(line);
    drop((taken, zenoh_taken));
}

#[test]
fn an_unknown_arm_lists_every_shipped_one() {
    let stderr =
        run_to_failure(Command::new(binary("quill-bridge")).args(["run", "--sim", "--arm", "foo"]));
    for arm in ["\"left\"", "\"right\"", "\"panda\"", "--urdf"] {
        assert!(stderr.contains(arm), "{arm} missing: {stderr}");
    }
    assert_no_registry_paths(&stderr);
}

#[test]
fn a_missing_zenoh_file_is_named_without_registry_paths() {
    let stderr = run_to_failure(Command::new(binary("quill-bridge")).args([
        "run",
        "--sim",
        "--zenoh",
        "no-such-client.json5",
    ]));
    assert!(stderr.contains("no-such-client.json5"), "{stderr}");
    assert_no_registry_paths(&stderr);
}
