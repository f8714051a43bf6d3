//! The trajectory payload the bridge accepts (architecture.md §5), parsed and planned for
//! Baxter's left arm as the bridge does before anything moves. A plan it accepts must keep
//! every joint inside its limits and under its velocity limit; a payload it refuses gets a
//! clear reason.
#![no_main]

use libfuzzer_sys::fuzz_target;
use quill_bridge::{BridgeConfig, paper_trajectory, plan};

struct Robot {
    config: BridgeConfig,
    chain: quill_bridge::Chain,
    plane: quill_bridge::PlaneFrame,
}

fn robot() -> &'static Robot {
    static ROBOT: std::sync::OnceLock<Robot> = std::sync::OnceLock::new();
    ROBOT.get_or_init(|| {
        let config = BridgeConfig::default();
        let chain = config.pen_chain().expect("Baxter's pen chain");
        let plane = config.plane.frame().expect("the default writing plane");
        Robot {
            config,
            chain,
            plane,
        }
    })
}

fuzz_target!(|data: &[u8]| {
    let trajectory = match paper_trajectory(data) {
        Ok(t) => t,
        Err(e) => return quill_fuzz::assert_clear_error(&e.to_string()),
    };
    let robot = robot();
    let start = quill_bridge::sim::BAXTER_NEUTRAL.to_vec();
    match plan(
        &robot.chain,
        &robot.plane,
        &trajectory,
        &start,
        &robot.config.plan,
    ) {
        Ok(joint_plan) => {
            let limits = robot.chain.limits();
            for (k, q) in joint_plan.positions.iter().enumerate() {
                for (j, (x, limit)) in q.iter().zip(limits).enumerate() {
                    assert!(
                        *x >= limit.lower && *x <= limit.upper,
                        "command {k} joint {j} at {x} outside [{}, {}]",
                        limit.lower,
                        limit.upper
                    );
                }
                for (j, (v, limit)) in joint_plan.velocity(k).iter().zip(limits).enumerate() {
                    assert!(
                        v.abs() <= limit.velocity * (1.0 + 1e-9),
                        "command {k} joint {j} at {v} rad/s over {}",
                        limit.velocity
                    );
                }
            }
        }
        Err(rejection) => quill_fuzz::assert_clear_error(&rejection.to_string()),
    }
});
