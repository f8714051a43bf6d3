//! `quill learn` and `quill rollout` as a user runs them: a real process, real files, exit
//! codes and the one-line errors. (`quill-server learn` runs the same code; the server's
//! tests check that it is wired to it.)

#![allow(clippy::expect_used, clippy::unwrap_used)]

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_quill"))
}

fn data(name: &str) -> String {
    format!(
        "{}/../data/{name}",
        std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").into())
    )
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("quill-cli-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// Fails the test with what the run said unless it succeeded.
fn assert_succeeded(output: &std::process::Output) {
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

/// Runs `quill learn` on the shipped `set` with `options` into `dir/skill.json`, which it
/// must write; that path, and what the run printed.
fn learn_into(
    dir: &std::path::Path,
    set: &str,
    options: &[&str],
) -> (std::path::PathBuf, std::process::Output) {
    let skill_path = dir.join("skill.json");
    let output = bin()
        .args(["learn", &data(set)])
        .args(options)
        .arg("--out")
        .arg(&skill_path)
        .output()
        .expect("runs");
    assert_succeeded(&output);
    (skill_path, output)
}

/// What a run that must fail said on standard error.
fn refusal(command: &mut Command) -> String {
    let output = command.output().expect("runs");
    assert!(!output.status.success(), "{command:?} succeeded");
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// The skill a successful `learn` wrote on standard output.
fn skill_on_stdout(output: &std::process::Output) -> lfd::Skill {
    assert_succeeded(output);
    lfd::Skill::from_json(&String::from_utf8_lossy(&output.stdout)).expect("a skill on stdout")
}

/// The trajectory that a successful `rollout` of `skill` with `options` wrote on standard
/// output.
fn rollout_on_stdout(skill: &std::path::Path, options: &[&str]) -> serde_json::Value {
    let output = bin()
        .arg("rollout")
        .arg(skill)
        .args(options)
        .output()
        .expect("runs");
    assert_succeeded(&output);
    serde_json::from_slice(&output.stdout).expect("a trajectory on stdout")
}

#[test]
fn learns_the_shipped_demos_to_a_file_and_to_stdout() {
    let dir = temp_dir("ok");
    let out = dir.join("skill.json");
    let status = bin()
        .args(["learn", &data("u6c38_n3.json"), "--out"])
        .arg(&out)
        .args([
            "--model",
            "gmm",
            "--components",
            "4",
            "--iterations",
            "50",
            "--align",
            "normalize",
            "-q",
        ])
        .status()
        .expect("runs");
    assert!(status.success());
    let skill =
        lfd::Skill::from_json(&std::fs::read_to_string(&out).expect("written")).expect("a skill");
    assert_eq!(skill.strokes.len(), 5);
    assert_eq!(skill.config.components, lfd::ComponentCount::Fixed(4));
    assert_eq!(skill.config.iterations, 50);
    assert_eq!(skill.config.align, lfd::Alignment::Normalize);
    assert!(
        skill
            .strokes
            .iter()
            .flat_map(|s| &s.mixtures)
            .all(|m| m.components.len() <= 4)
    );

    let output = bin()
        .args([
            "learn",
            &data("u4eba_n3.json"),
            "--components",
            "auto",
            "--config",
            r#"{"dmp": {"basis": 12}}"#,
        ])
        .output()
        .expect("runs");
    let skill = skill_on_stdout(&output);
    assert_eq!(skill.config.components, lfd::ComponentCount::Auto);
    assert_eq!(skill.strokes[0].dmp.weights[0].len(), 12);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn learns_from_csv() {
    let dir = temp_dir("csv");
    let csv = dir.join("line.csv");
    let mut text = String::from("demo,stroke,t,x,y\n");
    for d in 0..3 {
        for i in 0..50 {
            let u = i as f64 / 49.0;
            text += &format!(
                "{d},0,{},{},{}\n",
                i as f64 * 0.02,
                0.05 * u + 0.001 * d as f64,
                0.02 * (3.0 * u).sin()
            );
        }
    }
    std::fs::write(&csv, text).expect("write");
    let output = bin()
        .args(["learn", "-q"])
        .arg(&csv)
        .output()
        .expect("runs");
    let skill = skill_on_stdout(&output);
    assert_eq!(skill.name, "line");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_input_fails_with_one_line_naming_the_sample() {
    let dir = temp_dir("bad");
    let bad = dir.join("bad.json");
    std::fs::write(
        &bad,
        r#"{"demos": [{"strokes": [{"t": [0,1,2,3,4,5,6,7], "p": [[0,0],[1,0],[2,0],[3,0],[4,0],[5,0],[6,0],[7,0]]}]},
                      {"strokes": [{"t": [0,1,2,2,4,5,6,7], "p": [[0,0],[1,0],[2,0],[3,0],[4,0],[5,0],[6,0],[7,0]]}]}]}"#,
    )
    .expect("write");
    let stderr = refusal(bin().args(["learn"]).arg(&bad));
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");
    assert!(stderr.contains("demos[1].strokes[0].t[3]"), "{stderr}");

    for args in [
        vec!["learn", "/nonexistent/demos.json"],
        vec!["learn", "--components", "zero", "x.json"],
    ] {
        refusal(bin().args(&args));
    }
    let stderr = refusal(bin().args([
        "learn",
        &data("u4eba_n3.json"),
        "--config",
        r#"{"time_stretch": -3}"#,
    ]));
    assert!(stderr.contains("time_stretch"), "{stderr}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn learns_what_the_library_learns_and_rolls_it_out() {
    let dir = temp_dir("rollout");
    let (skill_path, _) = learn_into(&dir, "u4eba_n3.json", &["-q"]);
    let written = lfd::Skill::from_json(&std::fs::read_to_string(&skill_path).expect("written"))
        .expect("a skill");
    let set =
        lfd::DemoSet::from_json(&std::fs::read_to_string(data("u4eba_n3.json")).expect("data"))
            .expect("demos");
    let mut learned = lfd::learn(&set, &lfd::LearnConfig::default()).expect("learns");
    learned.stats.learn_ms = written.stats.learn_ms;
    assert_eq!(
        written.to_json(),
        learned.to_json(),
        "the binary learns what the library does"
    );

    let trajectory = rollout_on_stdout(&skill_path, &["--scale", "2", "--dt", "0.02"]);
    assert_eq!(trajectory["rollout"], "offline");
    let expected = learned
        .rollout(&lfd::RolloutRequest {
            scale: Some(2.0),
            dt: Some(0.02),
            ..lfd::RolloutRequest::default()
        })
        .expect("rolls out");
    assert_eq!(trajectory["t"], serde_json::json!(expected.t));
    assert_eq!(trajectory["p"], serde_json::json!(expected.p));

    let stderr = refusal(bin().args(["rollout", "/nonexistent/skill.json"]));
    assert!(
        stderr.starts_with("quill: ") && stderr.contains("/nonexistent/skill.json"),
        "{stderr}"
    );
    assert_eq!(stderr.trim().lines().count(), 1, "{stderr}");

    // The lean binary has the offline commands only.
    refusal(bin().args(["serve"]));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn learn_says_what_it_made_and_rollout_takes_negative_numbers() {
    let dir = temp_dir("summary");
    let (skill_path, output) = learn_into(&dir, "u6c38_n3.json", &[]);
    assert!(output.stdout.is_empty(), "the skill went to the file");
    let stderr = String::from_utf8_lossy(&output.stderr);
    let line = stderr.lines().last().expect("a summary line");
    let skill = lfd::Skill::from_json(&std::fs::read_to_string(&skill_path).expect("written"))
        .expect("a skill");
    let components = skill.component_count();
    assert!(
        line.starts_with(&format!(
            "learned \"永\": 5 strokes, {components} components ("
        )) && line.contains(" AcaG), from 3 of 3 demos, in ")
            && line.ends_with(&format!("ms -> {}", skill_path.display())),
        "{line}"
    );

    // Negative values are numbers, not options.
    let trajectory =
        rollout_on_stdout(&skill_path, &["--origin", "-0.1,0.2", "--rotation", "-0.5"]);
    let expected = skill
        .rollout(&lfd::RolloutRequest {
            origin: Some(vec![-0.1, 0.2]),
            rotation: Some(-0.5),
            ..lfd::RolloutRequest::default()
        })
        .expect("rolls out");
    assert_eq!(trajectory["p"], serde_json::json!(expected.p));
    // A negative scale reaches the skill's own check, which says what is allowed.
    let stderr = refusal(
        bin()
            .args(["rollout"])
            .arg(&skill_path)
            .args(["--scale", "-2"]),
    );
    assert!(stderr.contains("scale"), "{stderr}");
    assert!(!stderr.contains("tip:"), "{stderr}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn writes_a_text_from_a_folder_of_learned_characters() {
    let dir = temp_dir("write");
    let skills = dir.join("skills");
    std::fs::create_dir_all(&skills).unwrap();
    for set in ["u6c38_n3", "u53e3_n3", "u4eba_n3"] {
        let status = bin()
            .args(["learn", &data(&format!("{set}.json")), "-q", "--out"])
            .arg(skills.join(format!("{set}.json")))
            .status()
            .expect("runs");
        assert!(status.success(), "learning {set}");
    }
    let out = dir.join("text.json");
    let output = bin()
        .args([
            "write",
            "永口人",
            "--box",
            "0.03",
            "--origin",
            "-0.05,0.2",
            "--skills",
        ])
        .arg(&skills)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("runs");
    let said = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{said}");
    assert!(
        said.contains("3 characters on 1 line(s), 1 part(s)"),
        "{said}"
    );
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(written["format"], "quill.writing/1");
    let parts = written["parts"].as_array().unwrap();
    assert_eq!(parts.len(), 1);
    // The part is a trajectory any bridge takes.
    let trajectory = lfd::Trajectory::from_payload(parts[0].to_string().as_bytes()).unwrap();
    let characters = written["characters"].as_array().unwrap();
    let glyphs: String = characters
        .iter()
        .map(|c| c["glyph"].as_str().unwrap())
        .collect();
    assert_eq!(glyphs, "永口人");
    // The first box's top-left corner is the origin (a negative x taken as a number).
    assert!((characters[0]["box_min"][0].as_f64().unwrap() + 0.05).abs() < 1e-12);
    assert!((characters[0]["box_max"][1].as_f64().unwrap() - 0.2).abs() < 1e-12);
    // Pen up between characters, down inside each.
    let last_of_first = characters[0]["t_end"].as_f64().unwrap();
    let first_of_second = characters[1]["t_start"].as_f64().unwrap();
    let between: Vec<bool> = trajectory
        .t
        .iter()
        .zip(&trajectory.pen_down)
        .filter(|(t, _)| **t > last_of_first && **t < first_of_second)
        .map(|(_, down)| *down)
        .collect();
    assert!(!between.is_empty() && between.iter().all(|down| !down));

    // A character with no skill: every missing one named, exit 1, nothing written.
    let missing = dir.join("missing.json");
    let output = bin()
        .args(["write", "永a口b", "--skills"])
        .arg(&skills)
        .arg("--out")
        .arg(&missing)
        .output()
        .expect("runs");
    assert_eq!(output.status.code(), Some(1));
    let said = String::from_utf8_lossy(&output.stderr);
    assert!(said.contains("'a', 'b'"), "{said}");
    assert!(!missing.exists());
}
