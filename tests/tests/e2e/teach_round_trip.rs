//! Teaching round trip: a demo path (two strokes of 永's reference) is turned into Baxter joint
//! states by IK and played on `quill/robots/baxter-left/joint_states` at 100 Hz, as if a
//! person dragged the arm; `teach` records them, splits strokes where the pen leaves the
//! paper, and uploads the demo through the server's Zenoh queryable; the stored demo, read
//! back over HTTP, lies within 0.5 mm of the path.

use std::time::Duration;

use crate::rig::Rig;
use quill_bridge::command::{JointState, now_s};
use quill_bridge::teach::{RecordingLimits, TeachSettings, teach};
use quill_bridge::{IkSettings, IkSolver, Orientation};
use quill_testkit::{data, distance_to_polyline};
use quill_wire::api::DemoIds;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_dragged_demo_comes_back_from_the_server_within_half_a_millimetre() {
    let world = Rig::start(false).await;
    let skill = world.skill("永 taught").await;
    let config = world.bridge_config.clone();
    let chain = config.pen_chain().unwrap();
    let plane = config.plane.frame().unwrap();

    // The path: strokes 1 and 2 of the reference, every other point (1 mm apart).
    let file: serde_json::Value = serde_json::from_str(&data("u6c38_n3.json")).unwrap();
    let strokes: Vec<Vec<[f64; 2]>> = file["reference"]["strokes"].as_array().unwrap()[..2]
        .iter()
        .map(|s| {
            serde_json::from_value::<Vec<[f64; 2]>>(s["xy"].clone())
                .unwrap()
                .into_iter()
                .step_by(2)
                .collect()
        })
        .collect();
    // Pen poses: hover, descend, write, lift, move over, descend, write, lift.
    let mut poses = Vec::new();
    for stroke in &strokes {
        let (first, last) = (stroke[0], stroke[stroke.len() - 1]);
        for k in 0..30 {
            poses.push(plane.pen_pose(first, 0.02 * (1.0 - k as f64 / 29.0)));
        }
        poses.extend(stroke.iter().map(|p| plane.pen_pose(*p, 0.0)));
        for k in 1..30 {
            poses.push(plane.pen_pose(last, 0.02 * k as f64 / 29.0));
        }
    }
    let settings = IkSettings {
        orientation: Orientation::AxisFree(quill_bridge::nalgebra::Vector3::z_axis()),
        nullspace_gain: 0.1,
        ..IkSettings::default()
    };
    let mut solver = IkSolver::new(chain.clone(), settings).unwrap();
    let mut q = chain.mid_range();
    let mut postures = Vec::new();
    for pose in &poses {
        q = solver.solve(pose, &q).unwrap().q;
        postures.push(q.clone());
    }

    let (_stop, stop_rx) = tokio::sync::watch::channel(false);
    let teacher = {
        let config = config.clone();
        let skill = skill.clone();
        tokio::spawn(async move {
            let zenoh = config.zenoh_config().unwrap();
            let limits = RecordingLimits {
                duration: Some(Duration::from_secs(60)),
                idle: Duration::from_secs(1),
            };
            teach(
                &config,
                zenoh,
                &skill,
                limits,
                &TeachSettings::default(),
                stop_rx,
            )
            .await
        })
    };
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let key = config.keys().joint_states();
    let names = chain.joint_names().to_vec();
    let mut ticker = tokio::time::interval(Duration::from_millis(10));
    for posture in &postures {
        ticker.tick().await;
        let state = JointState {
            stamp: now_s(),
            names: names.clone(),
            positions: posture.clone(),
            velocities: vec![],
        };
        world
            .client
            .put(&key, serde_json::to_string(&state).unwrap())
            .await
            .unwrap();
    }
    let outcome = teacher.await.unwrap().expect("teach uploads the demo");
    assert_eq!(outcome.strokes, 2);
    assert!(
        outcome.samples >= postures.len() - 5,
        "{} of {} states recorded",
        outcome.samples,
        postures.len()
    );
    let reply: DemoIds = serde_json::from_str(&outcome.reply).unwrap();
    let stored = world.quill().demo(&skill, &reply.demos[0]).await.unwrap();
    assert_eq!(stored.strokes.len(), 2);
    for (stored, path) in stored.strokes.iter().zip(&strokes) {
        let points: Vec<[f64; 2]> = stored.p.rows().map(|r| [r[0], r[1]]).collect();
        assert!(
            points.len() >= path.len(),
            "{} points for a path of {}",
            points.len(),
            path.len()
        );
        let keep = vec![true; path.len()];
        for point in &points {
            let distance = distance_to_polyline(*point, path, &keep);
            assert!(
                distance < 5e-4,
                "stored point {point:?} is {distance} m off the path"
            );
        }
        assert!(stored.t.windows(2).all(|w| w[1] > w[0]));
    }
    world.stop().await;
}
