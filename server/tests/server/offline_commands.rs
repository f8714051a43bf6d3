//! `quill-server learn` and `quill-server rollout` are `quill_cli`'s commands (the lean `quill`
//! binary's tests cover them in full): the server's binary must run them as `quill` does.

use std::process::Command;

fn data(name: &str) -> String {
    format!(
        "{}/../data/{name}",
        std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").into())
    )
}

/// What a command printed on standard output, after checking that it succeeded.
fn stdout_of(command: &mut Command) -> String {
    let output = command.output().expect("runs");
    assert!(
        output.status.success(),
        "{command:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8(output.stdout).expect("UTF-8")
}

/// The skill JSON without its learn time, which differs between runs.
fn without_time(text: &str) -> serde_json::Value {
    let mut skill: serde_json::Value = serde_json::from_str(text).expect("skill JSON");
    skill["stats"]["learn_ms"] = serde_json::Value::Null;
    skill
}

#[test]
fn server_learn_and_rollout_match_the_lean_binary() {
    let server = env!("CARGO_BIN_EXE_quill-server");
    let quill = quill_testkit::process::binary("quill");
    let demos = data("u6c38_n3.json");
    let from_server = stdout_of(Command::new(server).args(["learn", &demos, "-q"]));
    let from_quill = stdout_of(Command::new(&quill).args(["learn", &demos, "-q"]));
    assert_eq!(without_time(&from_server), without_time(&from_quill));

    let dir = std::env::temp_dir().join(format!("quill-offline-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let skill = dir.join("skill.json");
    std::fs::write(&skill, &from_quill).expect("write");
    let rollout = |program: &std::path::Path| {
        stdout_of(
            Command::new(program)
                .arg("rollout")
                .arg(&skill)
                .args(["--duration", "1.5"]),
        )
    };
    let (a, b) = (rollout(server.as_ref()), rollout(&quill));
    assert_eq!(a, b);
    assert!(a.contains("\"rollout\":\"offline\""), "{a}");
    let _ = std::fs::remove_dir_all(dir);
}
