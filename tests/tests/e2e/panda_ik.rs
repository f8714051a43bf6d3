//! The second arm: the learned 永, rolled out by `quill-server rollout`, planned for the
//! shipped Franka Emika Panda by `quill-bridge ik --arm panda` on its default writing plane,
//! and checked independently: the `k` crate's forward kinematics of `panda.urdf` puts the pen
//! tip (12 cm along the hand's z axis) on the paper within 0.5 mm of the rollout's pen-down
//! path, every position is inside the URDF's limits, and no joint moves faster than its
//! URDF velocity limit.

use std::process::Command;

use quill_bridge::WritingPlane;
use quill_testkit::process::binary;
use quill_testkit::{TempDir, distance_to_polyline, run_to_success, workspace_root};

fn run(program: &str, args: &[&str]) {
    run_to_success(Command::new(binary(program)).args(args));
}

#[test]
fn a_learned_yong_planned_for_the_panda_writes_the_rollout_within_half_a_millimetre() {
    let dir = TempDir::new("panda-ik");
    let file = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let (skill, rollout, joints) = (
        file("skill.json"),
        file("rollout.json"),
        file("joints.json"),
    );
    let data = workspace_root().join("data/u6c38_n3.json");
    let data = data.to_str().unwrap();
    run("quill-server", &["learn", data, "--out", &skill]);
    run("quill-server", &["rollout", &skill, "--out", &rollout]);
    run(
        "quill-bridge",
        &["ik", &rollout, "--arm", "panda", "--out", &joints],
    );
    let rollout: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&rollout).unwrap()).unwrap();
    let joints: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&joints).unwrap()).unwrap();
    assert_eq!(joints["robot"], "panda");
    let names: Vec<String> = serde_json::from_value(joints["names"].clone()).unwrap();
    assert_eq!(
        names,
        (1..=7)
            .map(|i| format!("panda_joint{i}"))
            .collect::<Vec<_>>()
    );
    let t: Vec<f64> = serde_json::from_value(joints["t"].clone()).unwrap();
    let positions: Vec<Vec<f64>> = serde_json::from_value(joints["positions"].clone()).unwrap();
    let pen_down: Vec<bool> = serde_json::from_value(joints["pen_down"].clone()).unwrap();

    // The k crate's chain of the same URDF file, with its own parser.
    let urdf = workspace_root().join("robot-bridge/robots/panda.urdf");
    let chain = k::Chain::<f64>::from_urdf_file(&urdf).unwrap();
    let arm = k::SerialChain::from_end(chain.find("panda_hand_joint").unwrap());
    let movable: Vec<(String, f64, f64, f64)> = {
        let robot = urdf_rs::read_file(&urdf).unwrap();
        arm.iter_joints()
            .filter(|j| j.is_movable())
            .map(|j| {
                let limit = &robot
                    .joints
                    .iter()
                    .find(|u| u.name == j.name)
                    .unwrap()
                    .limit;
                (j.name.clone(), limit.lower, limit.upper, limit.velocity)
            })
            .collect()
    };
    assert_eq!(
        movable.iter().map(|m| m.0.clone()).collect::<Vec<_>>(),
        names
    );

    // Limits, position and velocity.
    for (k, q) in positions.iter().enumerate() {
        for (j, (name, lower, upper, velocity)) in movable.iter().enumerate() {
            assert!(
                (*lower..=*upper).contains(&q[j]),
                "sample {k}: {name} = {} outside [{lower}, {upper}]",
                q[j]
            );
            if k > 0 {
                let speed = (q[j] - positions[k - 1][j]).abs() / (t[k] - t[k - 1]);
                assert!(speed <= *velocity, "sample {k}: {name} at {speed} rad/s");
            }
        }
    }

    // The pen tip on the paper, against the rollout's pen-down path.
    let plane = WritingPlane::for_arm(quill_bridge::Arm::Panda);
    let unit = |v: [f64; 3]| {
        let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / n, v[1] / n, v[2] / n]
    };
    let (x_axis, y_axis) = (unit(plane.x_axis), unit(plane.y_axis));
    let normal = [
        x_axis[1] * y_axis[2] - x_axis[2] * y_axis[1],
        x_axis[2] * y_axis[0] - x_axis[0] * y_axis[2],
        x_axis[0] * y_axis[1] - x_axis[1] * y_axis[0],
    ];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let path: Vec<[f64; 2]> = serde_json::from_value(rollout["p"].clone()).unwrap();
    let keep: Vec<bool> = serde_json::from_value(rollout["pen_down"].clone()).unwrap();
    let (mut worst, mut written, mut highest): (f64, usize, f64) = (0.0, 0, 0.0);
    for (q, _) in positions.iter().zip(&pen_down).filter(|(_, d)| **d) {
        arm.set_joint_positions(q).unwrap();
        let hand = arm.end_transform();
        let tip = hand * k::nalgebra::Point3::new(0.0, 0.0, 0.12);
        let d = [
            tip.x - plane.origin_m[0],
            tip.y - plane.origin_m[1],
            tip.z - plane.origin_m[2],
        ];
        highest = highest.max(dot(d, normal).abs());
        let on_paper = [dot(d, x_axis), dot(d, y_axis)];
        worst = worst.max(distance_to_polyline(on_paper, &path, &keep));
        written += 1;
    }
    assert!(written > 500, "{written} pen-down samples");
    assert!(highest < 5e-4, "the pen tip is {highest} m off the paper");
    assert!(worst < 5e-4, "the pen strays {worst} m from the rollout");
    eprintln!(
        "{written} pen-down samples: at most {:.1} µm from the path, {:.1} µm off the paper",
        worst * 1e6,
        highest * 1e6
    );
}
