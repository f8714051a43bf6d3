//! IK benchmarks.
//!
//! 1. The TRAC-IK protocol on Baxter's left arm and on the Franka Emika Panda: 10,000 random
//!    joint configurations within the limits, their hand poses (`left_hand`, `panda_hand`)
//!    as targets, the full 6-D pose at 1e-5 (m and rad),
//!    the seed at mid-range, a 5 ms budget each. Success rate and mean time for Quill's solver
//!    and for the `k` crate (0.32, `JacobianIkSolver` at the same tolerances, its default step
//!    and iteration count, then 1000 iterations on the first 1000 targets) on the same
//!    targets. Printed as a table, and written to `$CARGO_TARGET_DIR/quill-bench/ik.json`.
//! 2. Criterion: one protocol solve, and one warm-started point while following the 永
//!    reference path on the default writing plane with the pen down (5-DOF).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::time::{Duration, Instant};

use criterion::Criterion;
use quill_bridge::{Arm, Chain, IkSettings, IkSolver, Orientation, PenTool, WritingPlane};

const TARGETS: usize = 10_000;

struct Rng(u64);
impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn targets(chain: &Chain) -> Vec<(Vec<f64>, nalgebra::IsometryMatrix3<f64>)> {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    (0..TARGETS)
        .map(|_| {
            let q: Vec<f64> = chain
                .limits()
                .iter()
                .map(|l| l.lower + (l.upper - l.lower) * rng.unit())
                .collect();
            let pose = chain.tip_pose(&q);
            (q, pose)
        })
        .collect()
}

fn within(pose: &nalgebra::IsometryMatrix3<f64>, target: &nalgebra::IsometryMatrix3<f64>) -> bool {
    let position = (pose.translation.vector - target.translation.vector).norm();
    let rotation =
        quill_bridge::kinematics::rotation_log(&(target.rotation * pose.rotation.inverse())).norm();
    position <= 1e-5 && rotation <= 1e-5
}

struct Row {
    solver: String,
    targets: usize,
    solved: usize,
    mean_ms: f64,
}

fn quill_protocol(chain: &Chain, cases: &[(Vec<f64>, nalgebra::IsometryMatrix3<f64>)]) -> Row {
    let mut solver = IkSolver::new(chain.clone(), IkSettings::default()).unwrap();
    let seed = chain.mid_range();
    let mut solved = 0;
    let started = Instant::now();
    for (_, target) in cases {
        if let Ok(solution) = solver.solve(target, &seed) {
            // Count only what an independent FK check confirms.
            if within(&chain.tip_pose(&solution.q), target) {
                solved += 1;
            }
        }
    }
    let elapsed = started.elapsed().as_secs_f64();
    Row {
        solver: "quill (LM, limits, restarts, 5 ms)".into(),
        targets: cases.len(),
        solved,
        mean_ms: 1e3 * elapsed / cases.len() as f64,
    }
}

fn k_protocol(
    arm_kind: Arm,
    cases: &[(Vec<f64>, nalgebra::IsometryMatrix3<f64>)],
    seed: &[f64],
    iterations: usize,
) -> Row {
    use k::nalgebra as kn;
    let (urdf, hand_joint) = match arm_kind {
        Arm::Panda => (
            concat!(env!("CARGO_MANIFEST_DIR"), "/robots/panda.urdf"),
            "panda_hand_joint",
        ),
        _ => (
            concat!(env!("CARGO_MANIFEST_DIR"), "/robots/baxter.urdf"),
            "left_hand",
        ),
    };
    let chain = k::Chain::<f64>::from_urdf_file(urdf).expect("k reads the URDF");
    let hand = chain.find(hand_joint).expect("the hand joint");
    let arm = k::SerialChain::from_end(hand);
    let solver = k::JacobianIkSolver::new(1e-5, 1e-5, 0.5, iterations);
    let mut solved = 0;
    let started = Instant::now();
    for (_, target) in cases {
        let t = target.translation.vector;
        let q = nalgebra::UnitQuaternion::from_rotation_matrix(&target.rotation);
        let goal = kn::Isometry3::from_parts(
            kn::Translation3::new(t.x, t.y, t.z),
            kn::UnitQuaternion::from_quaternion(kn::Quaternion::new(q.w, q.i, q.j, q.k)),
        );
        arm.set_joint_positions_clamped(seed);
        arm.update_transforms();
        if k::InverseKinematicsSolver::solve(&solver, &arm, &goal).is_ok() {
            let reached = arm.joint_positions();
            // Same independent check as for Quill: FK of the answer, within the limits.
            let ours = Chain::shipped(arm_kind).unwrap();
            let in_limits = reached
                .iter()
                .zip(ours.limits())
                .all(|(v, l)| *v >= l.lower && *v <= l.upper);
            if in_limits && within(&ours.tip_pose(&reached), target) {
                solved += 1;
            }
        }
    }
    let elapsed = started.elapsed().as_secs_f64();
    Row {
        solver: format!("k 0.32 JacobianIkSolver ({iterations} iterations)"),
        targets: cases.len(),
        solved,
        mean_ms: 1e3 * elapsed / cases.len() as f64,
    }
}

fn yong_path(plane: &quill_bridge::PlaneFrame) -> Vec<nalgebra::IsometryMatrix3<f64>> {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../data/u6c38_n3.json"
    ))
    .expect("the shipped 永 data");
    let value: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut poses = Vec::new();
    for stroke in value["reference"]["strokes"].as_array().unwrap() {
        for point in stroke["xy"].as_array().unwrap() {
            let xy = [point[0].as_f64().unwrap(), point[1].as_f64().unwrap()];
            poses.push(plane.pen_pose(xy, 0.0));
        }
    }
    poses
}

fn main() {
    let mut rows = Vec::new();
    for (arm, hand) in [
        (Arm::Left, "Baxter left_hand"),
        (Arm::Panda, "Panda panda_hand"),
    ] {
        let chain = Chain::shipped(arm).unwrap();
        let cases = targets(&chain);
        let seed = chain.mid_range();
        let arm_rows = vec![
            quill_protocol(&chain, &cases),
            k_protocol(arm, &cases, &seed, 10),
            k_protocol(arm, &cases[..1000], &seed, 1000),
        ];
        println!("\nTRAC-IK protocol, {hand}, full pose at 1e-5, seed mid-range:");
        println!("| solver | targets | solved | success | mean time per target |");
        println!("|---|---|---|---|---|");
        for row in &arm_rows {
            println!(
                "| {} | {} | {} | {:.2}% | {:.3} ms |",
                row.solver,
                row.targets,
                row.solved,
                100.0 * row.solved as f64 / row.targets as f64,
                row.mean_ms
            );
        }
        rows.extend(arm_rows.into_iter().map(|row| (arm, row)));
    }
    let chain = Chain::baxter(Arm::Left).unwrap();
    let cases = targets(&chain);
    let seed = chain.mid_range();
    let target_dir = std::env::var("CARGO_TARGET_DIR").unwrap_or_else(|_| "target".into());
    let out = std::path::Path::new(&target_dir).join("quill-bench");
    if std::fs::create_dir_all(&out).is_ok() {
        let json: Vec<_> = rows
            .iter()
            .map(|(arm, r)| {
                serde_json::json!({"arm": arm.name(), "solver": r.solver, "targets": r.targets,
                "solved": r.solved, "success": r.solved as f64 / r.targets as f64,
                "mean_ms": r.mean_ms})
            })
            .collect();
        let _ = std::fs::write(
            out.join("ik.json"),
            serde_json::to_string_pretty(&json).unwrap(),
        );
    }

    let mut criterion = Criterion::default()
        .configure_from_args()
        .measurement_time(Duration::from_secs(5));
    let mut solver = IkSolver::new(chain.clone(), IkSettings::default()).unwrap();
    let mut next = 0;
    criterion.bench_function("ik/protocol_solve", |b| {
        b.iter(|| {
            next = (next + 1) % cases.len();
            solver.solve(&cases[next].1, &seed).ok()
        })
    });

    let pen_chain = chain.clone().with_tool(PenTool::default().tool_frame());
    let plane = WritingPlane::default().frame().unwrap();
    let path = yong_path(&plane);
    let settings = IkSettings {
        orientation: Orientation::AxisFree(nalgebra::Vector3::z_axis()),
        nullspace_gain: 0.1,
        limit_margin: 0.05,
        ..IkSettings::default()
    };
    let mut follower = IkSolver::new(pen_chain.clone(), settings).unwrap();
    let start = follower.solve(&path[0], &pen_chain.mid_range()).unwrap().q;
    let mut group = criterion.benchmark_group("ik/follow_yong");
    group.throughput(criterion::Throughput::Elements(path.len() as u64));
    group.bench_function("whole_path_warm_started", |b| {
        b.iter(|| {
            let mut q = start.clone();
            for pose in &path {
                q = follower
                    .solve(pose, &q)
                    .expect("the 永 path is reachable")
                    .q;
            }
            q
        })
    });
    group.finish();
    println!("ik/follow_yong: {} points per iteration", path.len());
    criterion.final_summary();
}
