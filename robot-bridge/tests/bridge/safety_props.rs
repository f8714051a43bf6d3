//! Property tests: whatever trajectory comes in, the command stream the bridge would send
//! never leaves the joint limits and never exceeds a velocity limit; rejected trajectories
//! produce no command at all.

use proptest::prelude::*;
use quill_bridge::{Arm, Chain, Executor, PenTool, PlanSettings, Trajectory, WritingPlane, plan};

/// A random walk on the paper from (x0, y0): steps of up to 8 mm every 5–50 ms (fast ones
/// need slowing down), pen up or down at random, and now and then a far outlier (which must
/// be rejected or reached safely).
fn trajectory(x0: f64, y0: f64, steps: Vec<(f64, f64, f64, bool, bool)>) -> Trajectory {
    let mut t = 0.0;
    let (mut x, mut y) = (x0, y0);
    let mut out = Trajectory {
        format: "quill.trajectory/1".into(),
        skill: String::new(),
        rollout: "prop".into(),
        frame: "paper".into(),
        t: Vec::new(),
        p: Vec::new(),
        pen_down: Vec::new(),
        writing: None,
        continues: None,
    };
    for (dt, dx, dy, down, outlier) in steps {
        t += dt;
        x += dx;
        y += dy;
        out.t.push(t);
        out.p.push(if outlier {
            vec![x + 0.5, y - 0.4]
        } else {
            vec![x, y]
        });
        out.pen_down.push(down);
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    #[test]
    fn commands_stay_within_position_and_velocity_limits(
        x0 in 0.0f64..0.15,
        y0 in 0.0f64..0.15,
        steps in prop::collection::vec(
            (0.005f64..0.05, -0.008f64..0.008, -0.008f64..0.008, any::<bool>(), prop::bool::weighted(0.02)),
            2..80,
        ),
        start in prop::collection::vec(-1.0f64..1.0, 7),
        rate in prop_oneof![Just(100.0), Just(50.0), Just(20.0)],
    ) {
        let chain = Chain::baxter(Arm::Left).unwrap().with_tool(PenTool::default().tool_frame());
        let plane = WritingPlane::default().frame().unwrap();
        let limits = chain.limits().to_vec();
        let start: Vec<f64> = start.iter().zip(&limits).map(|(u, l)| l.mid() + 0.5 * u * (l.upper - l.lower) * 0.9).collect();
        let settings = PlanSettings { control_rate_hz: rate, ik_budget_ms: 1.0, ..PlanSettings::default() };
        let period = 1.0 / rate;
        let trajectory = trajectory(x0, y0, steps);
        let mut executor = Executor::new(chain.joint_names().to_vec(), &limits, period, &start);
        match plan(&chain, &plane, &trajectory, &start, &settings) {
            Err(_) => prop_assert!(executor.tick().command.is_none()),
            Ok(joint_plan) => {
                executor.start("prop", joint_plan).unwrap();
                let mut previous = start.clone();
                let mut sent = 0;
                while executor.is_busy() {
                    let command = executor.tick().command.unwrap();
                    for (j, l) in limits.iter().enumerate() {
                        let q = command.positions[j];
                        prop_assert!(q >= l.lower && q <= l.upper, "joint {} at {}", j, q);
                        prop_assert!((q - previous[j]).abs() <= l.velocity * period + 1e-12, "joint {} too fast", j);
                        prop_assert!(command.velocities[j].abs() <= l.velocity + 1e-9);
                    }
                    previous = command.positions;
                    sent += 1;
                    prop_assert!(sent < 10_000_000);
                }
            }
        }
    }
}
