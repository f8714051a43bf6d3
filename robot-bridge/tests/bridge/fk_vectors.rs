//! Forward kinematics of the shipped Baxter model against the reference vectors computed
//! from Rethink Robotics' URDF with three independent tools (tests/data/baxter_fk_vectors.json).

use quill_bridge::{Arm, Chain};

#[test]
fn forward_kinematics_matches_the_reference_vectors_to_1e6() {
    let reference = quill_testkit::json_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/baxter_fk_vectors.json"
    ));
    let chain = Chain::baxter(Arm::Left).unwrap();
    let vectors = reference["vectors"].as_array().unwrap();
    assert!(vectors.len() >= 10);
    let mut checked = 0;
    for vector in vectors {
        let q: Vec<f64> = serde_json::from_value(vector["q"].clone()).unwrap();
        let poses = chain.link_poses(&q);
        for frame in ["left_wrist", "left_hand"] {
            let expected = &vector["frames"][frame];
            let position: Vec<f64> = serde_json::from_value(expected["position"].clone()).unwrap();
            let rotation: Vec<Vec<f64>> =
                serde_json::from_value(expected["rotation_matrix_row_major"].clone()).unwrap();
            let pose = &poses.iter().find(|p| p.link == frame).unwrap().pose;
            for i in 0..3 {
                assert!(
                    (pose.translation.vector[i] - position[i]).abs() < 1e-6,
                    "{} {frame} position[{i}]: {} vs {}",
                    vector["name"],
                    pose.translation.vector[i],
                    position[i]
                );
                for j in 0..3 {
                    assert!(
                        (pose.rotation.matrix()[(i, j)] - rotation[i][j]).abs() < 1e-6,
                        "{} {frame} R[{i}][{j}]",
                        vector["name"]
                    );
                }
            }
            checked += 1;
        }
        // The fast tip path agrees with the per-link pass.
        let hand = chain.tip_pose(&q);
        let slow = &poses.iter().find(|p| p.link == "left_hand").unwrap().pose;
        assert!((hand.to_homogeneous() - slow.to_homogeneous()).amax() < 1e-12);
    }
    assert_eq!(checked, 2 * vectors.len());
}
