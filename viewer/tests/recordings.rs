//! Recordings read back with rerun's own tools (`rerun rrd verify` and
//! `rerun.experimental.RrdReader` through `scripts/rrd-summary.py`, rerun-sdk 0.36.3 in the
//! virtualenv named by `QUILL_RERUN_PYTHON`, which `.ci/run` installs), figures checked pixel
//! by pixel, and the live recorder on real Zenoh sessions.
#![allow(clippy::expect_used, clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use lfd::{DemoSet, LearnConfig, RolloutRequest, Skill, learn};
use quill_bridge::{BridgeConfig, Chain, JointTrajectory, PlaneFrame, paper_trajectory};
use quill_testkit::{TempDir, client_config, free_port, open, router_config};

#[derive(Debug, serde::Deserialize)]
struct Entity {
    rows: usize,
    #[serde(rename = "static")]
    is_static: bool,
    timelines: Vec<String>,
}

/// `rerun rrd verify`, then the entity summary from rerun's reader (`None` outside CI when
/// rerun-sdk's Python is not named).
fn read_back(file: &Path) -> Option<BTreeMap<String, Entity>> {
    quill_testkit::rerun_read_back(file).map(|summary| serde_json::from_value(summary).unwrap())
}

fn data(name: &str) -> DemoSet {
    DemoSet::from_json(&quill_testkit::data(name)).unwrap()
}

/// 永 ×3 and the skill learned from it; its rollout planned for Baxter's left arm as
/// `quill-bridge ik` would write it, with the pen chain and the writing plane it was planned
/// on.
fn yong() -> (DemoSet, Skill, JointTrajectory, Chain, PlaneFrame) {
    let demos = data("u6c38_n3.json");
    let skill = learn(&demos, &LearnConfig::default()).unwrap();
    let trajectory = skill.rollout(&RolloutRequest::default()).unwrap();
    let paper = paper_trajectory(serde_json::to_string(&trajectory).unwrap().as_bytes()).unwrap();
    let config = BridgeConfig::default();
    let (chain, plane) = config.pen_chain_and_plane().unwrap();
    let neutral = &quill_bridge::sim::BAXTER_NEUTRAL;
    let plan = quill_bridge::plan(&chain, &plane, &paper, neutral, &config.plan).unwrap();
    let joints = JointTrajectory::from_plan("baxter", "left", plan);
    (demos, skill, joints, chain, plane)
}

#[test]
fn a_rendered_recording_has_the_documented_entities_with_the_expected_rows() {
    let (demos, skill, joints, chain, plane) = yong();
    let dir = TempDir::new("viewer-render");
    let file = dir.join("yong.rrd");
    let rec = rerun::RecordingStreamBuilder::new("quill")
        .save(&file)
        .unwrap();
    let summary = quill_viewer::log_all(
        &rec,
        Some(&skill),
        Some(&demos),
        Some((&joints, &chain, &plane)),
    )
    .unwrap();
    rec.flush_blocking().unwrap();
    drop(rec);
    let components = skill.component_count();
    assert_eq!(summary.components, components);
    assert_eq!(summary.demo_strokes, 15);
    let Some(entities) = read_back(&file) else {
        return;
    };
    let matching = |prefix: &str, suffix: &str| -> Vec<(&String, &Entity)> {
        entities
            .iter()
            .filter(|(k, _)| k.starts_with(prefix) && k.contains(suffix))
            .collect()
    };
    // One line strip per demo stroke.
    let strokes = matching("/paper/demos/demo_", "/stroke_");
    assert_eq!(
        strokes.len(),
        15,
        "{:?}",
        entities.keys().collect::<Vec<_>>()
    );
    assert!(strokes.iter().all(|(_, e)| e.rows == 1 && e.is_static));
    // One entity per fitted component.
    assert_eq!(matching("/mixtures/", "/component_").len(), components);
    // EM history on `step`, one row per iteration.
    let history = &entities["/mixtures/stroke_0/x/log_likelihood"];
    assert_eq!(history.rows, skill.strokes[0].mixtures[0].history.len());
    assert_eq!(history.timelines, vec!["step".to_string()]);
    // GMR band and rollout on `time`.
    let gmr = &entities["/series/gmr/stroke_2/y/upper"];
    assert_eq!(gmr.rows, skill.strokes[2].gmr.t.len());
    assert!(gmr.timelines.contains(&"time".to_string()));
    let rollout = skill.rollout(&RolloutRequest::default()).unwrap();
    assert_eq!(entities["/series/rollout/x"].rows, rollout.t.len());
    assert_eq!(matching("/paper/rollout/stroke_", "").len(), 5);
    // The robot: seven joints, one row per sample; the skeleton at 20 Hz; the trace.
    let joint_entities = matching("/robot/joints/left_", "");
    assert_eq!(joint_entities.len(), 7);
    assert!(joint_entities.iter().all(|(_, e)| e.rows == joints.t.len()));
    let arm = &entities["/robot/arm"];
    assert!(
        arm.rows >= joints.t.len() / 6 && arm.rows <= joints.t.len() / 4,
        "{} skeleton rows",
        arm.rows
    );
    assert!(entities["/robot/pen_trace"].is_static && entities["/paper/pen_trace"].rows == 1);
}

#[test]
fn demos_the_selection_set_aside_are_drawn_apart() {
    let demos = data("lasa_multi_models_2.json");
    let skill = learn(&demos, &LearnConfig::default()).unwrap();
    assert_eq!(skill.selection.used, vec![0, 1, 2, 3]);
    let dir = TempDir::new("viewer-excluded");
    let file = dir.join("mixed.rrd");
    let rec = rerun::RecordingStreamBuilder::new("quill")
        .save(&file)
        .unwrap();
    let summary = quill_viewer::log_all(&rec, Some(&skill), Some(&demos), None).unwrap();
    rec.flush_blocking().unwrap();
    drop(rec);
    assert_eq!(summary.demo_strokes, 7);
    let Some(entities) = read_back(&file) else {
        return;
    };
    let under = |prefix: &str| -> Vec<&String> {
        entities.keys().filter(|k| k.starts_with(prefix)).collect()
    };
    assert_eq!(
        under("/paper/excluded/"),
        vec![
            "/paper/excluded/demo_4/stroke_0",
            "/paper/excluded/demo_5/stroke_0",
            "/paper/excluded/demo_6/stroke_0"
        ]
    );
    assert_eq!(under("/paper/demos/").len(), 4);
}

fn pixel_stats(file: &Path) -> (u32, u32, f64, usize) {
    let image = image::open(file).unwrap().to_rgb8();
    let (w, h) = image.dimensions();
    let mut inked = 0usize;
    let mut colours = std::collections::HashSet::new();
    for pixel in image.pixels() {
        if pixel.0 != [255, 255, 255] {
            inked += 1;
        }
        colours.insert(pixel.0);
    }
    (w, h, inked as f64 / (w as f64 * h as f64), colours.len())
}

#[test]
fn figures_have_the_expected_sizes_and_are_not_blank() {
    let (demos, skill, joints, chain, plane) = yong();
    let requested = quill_viewer::record::requested_runs(&skill);
    let written = quill_viewer::record::pen_runs(&joints, &chain, &plane);
    assert_eq!(requested.len(), 5);
    assert_eq!(written.len(), 5, "the robot wrote five strokes");
    let dir = TempDir::new("viewer-figures");
    let files = quill_viewer::figures::write_figures(
        &dir.0,
        &skill,
        Some(&demos),
        Some((&requested, &written)),
    )
    .unwrap();
    let expected = [
        ("demos.png", 800, 800),
        ("mixtures.png", 1600, 440),
        ("components.png", 1000, 1500),
        ("gmr_dmp.png", 800, 800),
        ("pen_trace.png", 800, 800),
    ];
    assert_eq!(files.len(), expected.len());
    for (name, width, height) in expected {
        let (w, h, inked, colours) = pixel_stats(&dir.join(name));
        assert_eq!((w, h), (width, height), "{name}");
        assert!(
            inked > 0.01 && inked < 0.6,
            "{name}: {:.3} of the pixels inked",
            inked
        );
        assert!(colours > 8, "{name}: only {colours} colours");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_live_recorder_captures_the_key_space() {
    let port = free_port();
    let router = open(&router_config(port)).await;
    let client = client_config(port);
    let dir = TempDir::new("viewer-live");
    let file = dir.join("live.rrd");
    let (_stop, stop_rx) = tokio::sync::watch::channel(false);
    let recorder = {
        let config = zenoh::Config::from_json5(&client).unwrap();
        let file = file.clone();
        tokio::spawn(async move {
            quill_viewer::live::record(
                config,
                "quill",
                &file,
                Some(Duration::from_secs(4)),
                stop_rx,
            )
            .await
        })
    };
    let publisher = open(&client).await;
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let rollout = serde_json::json!({"format": "quill.trajectory/1", "skill": "s1", "rollout": "r1", "frame": "paper",
        "t": [0.0, 0.01, 0.02, 0.03], "p": [[0.0, 0.0], [0.001, 0.0], [0.002, 0.0], [0.003, 0.001]], "pen_down": [true, true, false, true]});
    let put = |key: &'static str, body: String| {
        let publisher = &publisher;
        async move { publisher.put(key, body).await.unwrap() }
    };
    put("quill/skills/s1/rollouts", rollout.to_string()).await;
    let progress = r#"{"job": "j1", "state": "running", "iteration": 3, "log_likelihood": -12.5}"#;
    put("quill/jobs/j1/progress", progress.to_string()).await;
    let pen = r#"{"stamp": 1.0, "xy": [0.01, 0.02], "height_m": 0.0, "down": true}"#;
    for k in 0..10 {
        let state = serde_json::json!({"stamp": k as f64 * 0.01, "names": ["left_s0", "left_s1"], "positions": [0.1 * k as f64, -0.5]});
        put("quill/robots/baxter-left/joint_states", state.to_string()).await;
        put("quill/robots/baxter-left/pen", pen.to_string()).await;
    }
    let plane =
        r#"{"origin_m": [0.6, 0.3, -0.1], "x_axis": [1.0, 0.0, 0.0], "y_axis": [0.0, 1.0, 0.0]}"#;
    put("quill/robots/baxter-left/plane", plane.to_string()).await;
    let adjusted = serde_json::json!({"state": "adjusted", "trajectory": "r1", "progress": 0.4,
        "splice": {"cause": "plane", "from_s": 9.9, "blend_s": 0.3, "stretch": 1.7, "pace": 0.58,
            "commands": 2504, "checked_ms": 22.5, "ik_ms": 13.3, "max_ik_error_m": 5.7e-7,
            "min_limit_distance_rad": 0.77, "peak_velocity_fraction": 0.24,
            "peak_acceleration_fraction": 0.88}});
    put("quill/robots/baxter-left/status", adjusted.to_string()).await;
    let done = r#"{"state": "done", "trajectory": "r1", "progress": 1.0}"#;
    put("quill/robots/baxter-left/status", done.to_string()).await;
    let counts = recorder.await.unwrap().unwrap();
    assert_eq!(counts.get("rollouts"), Some(&1), "{counts:?}");
    assert_eq!(counts.get("progress"), Some(&1));
    assert_eq!(counts.get("joint_states"), Some(&10));
    assert_eq!(counts.get("pen"), Some(&10));
    assert_eq!(counts.get("status"), Some(&1));
    assert_eq!(counts.get("splice"), Some(&1), "{counts:?}");
    assert_eq!(counts.get("plane"), Some(&1), "{counts:?}");
    publisher.close().await.unwrap();
    router.close().await.unwrap();
    if let Some(entities) = read_back(&file) {
        assert_eq!(entities["/live/robots/baxter-left/joints/left_s0"].rows, 10);
        assert!(
            entities["/live/robots/baxter-left/joints/left_s0"]
                .timelines
                .contains(&"time".to_string())
        );
        assert_eq!(entities["/live/skills/s1/rollout"].rows, 1);
        assert_eq!(entities["/live/robots/baxter-left/status"].rows, 2);
        assert_eq!(entities["/live/robots/baxter-left/splices"].rows, 1);
        assert_eq!(
            entities["/live/robots/baxter-left/splice/checked_ms"].rows,
            1
        );
        assert_eq!(entities["/live/robots/baxter-left/plane"].rows, 1);
        assert_eq!(entities["/live/jobs/j1/log_likelihood"].rows, 1);
    }
}

#[test]
fn record_refuses_a_duration_it_cannot_keep_before_connecting() {
    let out =
        std::env::temp_dir().join(format!("quill-viewer-duration-{}.rrd", std::process::id()));
    for (duration, expected) in [
        (
            "1e300",
            "--duration must be a finite number of seconds, got 1e300",
        ),
        ("-2", "--duration must be positive, got -2"),
        ("NaN", "--duration must be positive, got NaN"),
    ] {
        let stderr = quill_testkit::run_to_failure(
            std::process::Command::new(env!("CARGO_BIN_EXE_quill-viewer"))
                .args(["record", "--out"])
                .arg(&out)
                .arg(format!("--duration={duration}")),
        );
        assert!(stderr.contains(expected), "{duration}: {stderr}");
        assert!(!out.exists(), "{duration}: nothing is recorded");
    }
}

#[test]
fn a_rendered_writing_has_each_character_in_its_box_and_the_moves_apart() {
    let skills: Vec<(char, Skill)> = [
        ('永', "u6c38_n3.json"),
        ('口', "u53e3_n3.json"),
        ('人', "u4eba_n3.json"),
    ]
    .into_iter()
    .map(|(glyph, file)| (glyph, learn(&data(file), &LearnConfig::default()).unwrap()))
    .collect();
    let composition = lfd::writing::compose(
        "永口\n人",
        &lfd::writing::Layout::default(),
        |glyph| skills.iter().find(|(g, _)| *g == glyph).map(|(_, s)| s),
        lfd::writing::Timing::default(),
    )
    .unwrap();
    // As `POST /v1/writings` answers (no format, extra fields).
    let answer = serde_json::json!({
        "writing": "w1",
        "parts": composition.parts,
        "characters": composition.characters,
    })
    .to_string();
    let document = quill_viewer::writing::WritingDocument::from_json(&answer)
        .unwrap()
        .expect("a writing");
    let dir = TempDir::new("viewer-writing");
    let file = dir.join("writing.rrd");
    let rec = rerun::RecordingStreamBuilder::new("quill")
        .save(&file)
        .unwrap();
    let summary = quill_viewer::writing::log_writing(&rec, &document).unwrap();
    rec.flush_blocking().unwrap();
    drop(rec);
    // 永 has 5 strokes, 口 3, 人 2; a pen-up move before every stroke but the first.
    assert_eq!(summary.boxes, 3);
    assert_eq!(summary.strokes, 10);
    assert_eq!(summary.moves, 9);
    let Some(entities) = read_back(&file) else {
        return;
    };
    for index in [0, 1, 3] {
        let name = format!("/paper/writing/boxes/char_{index}");
        assert!(entities[&name].is_static, "{name}");
    }
    assert!(entities.contains_key("/paper/writing/part_0/strokes"));
    assert!(entities.contains_key("/paper/writing/part_0/moves"));
}
