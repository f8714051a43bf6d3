//! Skill rollouts: the similarity transform, duration factor, explicit starts and goals,
//! pen-up moves, and rejected requests.

use lfd::{LearnConfig, RolloutRequest, Skill};

fn skill() -> Skill {
    lfd::learn(
        &crate::common::demos("u53e3_n3.json"),
        &LearnConfig::default(),
    )
    .expect("learns")
}

/// The skill's rollout at its demonstrated start, goal and speed.
fn default_rollout(skill: &Skill) -> lfd::Trajectory {
    skill
        .rollout(&RolloutRequest::default())
        .expect("rolls out")
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

#[test]
fn default_rollout_joins_the_strokes_with_pen_up_moves() {
    let skill = skill();
    let traj = default_rollout(&skill);
    assert_eq!(traj.format, "quill.trajectory/1");
    assert_eq!(traj.frame, "paper");
    assert_eq!(traj.t.len(), traj.p.len());
    assert_eq!(traj.t.len(), traj.pen_down.len());
    assert_eq!(traj.t[0], 0.0);
    assert!(
        traj.t.windows(2).all(|w| w[1] > w[0]),
        "time strictly increases"
    );
    // Exactly one pen-down run per stroke.
    let runs = traj.pen_down.windows(2).filter(|w| !w[0] && w[1]).count() + 1;
    assert_eq!(runs, skill.strokes.len());
    // The pen-down samples are the strokes' reproductions.
    let first = &skill.strokes[0].rollout;
    assert_eq!(traj.p[..first.p.len()], first.p[..]);
    // Pen-up moves are continuous: no step larger than a few mm between samples.
    let longest = traj
        .p
        .windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .fold(0.0, f64::max);
    assert!(longest < 0.004, "largest step {longest} m");
    let total = skill.strokes.iter().map(|s| s.duration).sum::<f64>()
        + skill.transitions.iter().map(|t| t.duration).sum::<f64>();
    assert!((traj.t[traj.t.len() - 1] - total).abs() < 0.02);
}

#[test]
fn similarity_transform_moves_scales_and_rotates_the_path() {
    let skill = skill();
    let base = default_rollout(&skill);
    let (scale, angle) = (1.5, 0.3f64);
    let request = RolloutRequest {
        origin: Some(vec![0.2, -0.1]),
        scale: Some(scale),
        rotation: Some(angle),
        ..RolloutRequest::default()
    };
    let moved = skill.rollout(&request).expect("rolls out");
    assert_eq!(moved.t, base.t);
    for (p, q) in base.p.iter().zip(&moved.p) {
        let expected = [
            0.2 + scale * (angle.cos() * p[0] - angle.sin() * p[1]),
            -0.1 + scale * (angle.sin() * p[0] + angle.cos() * p[1]),
        ];
        assert!(close(q, &expected, 1e-12), "{q:?} vs {expected:?}");
    }
}

#[test]
fn duration_factor_slows_the_same_path() {
    let skill = skill();
    let base = default_rollout(&skill);
    let slow = skill
        .rollout(&RolloutRequest {
            duration: Some(2.0),
            ..RolloutRequest::default()
        })
        .expect("rolls out");
    let end = |t: &lfd::Trajectory| t.t[t.t.len() - 1];
    assert!((end(&slow) - 2.0 * end(&base)).abs() < 0.03);
    // Same shape: every slow sample lies near the fast path.
    let worst = slow
        .p
        .iter()
        .map(|q| {
            base.p
                .iter()
                .map(|p| (p[0] - q[0]).hypot(p[1] - q[1]))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    assert!(worst < 5e-4, "slow path strays {worst} m");
}

#[test]
fn explicit_start_and_goal_are_reached() {
    let skill = skill();
    let base = default_rollout(&skill);
    let n = skill.strokes.len();
    let mut start = vec![None; n];
    let mut goal = vec![None; n];
    start[1] = Some(vec![0.031, 0.07]);
    goal[1] = Some(vec![0.075, 0.035]);
    let traj = skill
        .rollout(&RolloutRequest {
            start: Some(start),
            goal: Some(goal),
            origin: Some(vec![0.01, 0.0]),
            ..RolloutRequest::default()
        })
        .expect("rolls out");
    // Stroke 1 is the second pen-down run.
    let stroke = traj.pen_down_runs()[1].clone();
    let (a, b) = (stroke.start, stroke.end - 1);
    assert!(close(&traj.p[a], &[0.031, 0.07], 1e-12));
    assert!(close(&traj.p[b], &[0.075, 0.035], 2e-3), "{:?}", traj.p[b]);
    // The other strokes keep their learned (translated) start.
    assert!(close(
        &traj.p[0],
        &[base.p[0][0] + 0.01, base.p[0][1]],
        1e-12
    ));
}

/// Rollout requests a skill refuses, each with the word its error must name.
const BAD_ROLLOUTS: [(&str, &str); 8] = [
    (r#"{"scale": 0}"#, "scale"),
    (r#"{"scale": -2}"#, "scale"),
    (r#"{"duration": 1000}"#, "duration"),
    (r#"{"dt": 0}"#, "dt"),
    (r#"{"origin": [1, 2, 3]}"#, "origin"),
    (r#"{"start": [[0, 0]]}"#, "start"),
    (r#"{"goal": [null, [1], null]}"#, "goal[1]"),
    (r#"{"dt": 0.0001, "duration": 100}"#, "samples"),
];

#[test]
fn bad_requests_are_rejected_with_a_reason() {
    let skill = skill();
    for (json, word) in BAD_ROLLOUTS {
        let request: RolloutRequest = serde_json::from_str(json).expect("parses");
        let err = skill.rollout(&request).expect_err(json).to_string();
        assert!(err.contains(word), "{json}: {err}");
    }
    assert!(serde_json::from_str::<RolloutRequest>(r#"{"scael": 2}"#).is_err());
}

#[test]
fn rollouts_longer_than_a_bridge_accepts_are_refused_with_the_duration() {
    // A skill of 60 s strokes, slowed 20 times, would last 1,200 s in about 1,200 samples
    // at dt = 1 s: within the sample limit, over the duration limit.
    let mut slow = skill();
    let strokes = slow.strokes.len() as f64;
    for stroke in &mut slow.strokes {
        stroke.dmp.tau = 60.0 / strokes;
    }
    let request = RolloutRequest {
        duration: Some(20.0),
        dt: Some(1.0),
        ..RolloutRequest::default()
    };
    let err = slow.rollout(&request).expect_err("too long").to_string();
    assert!(err.contains("over the limit of 1000 s"), "{err}");
    assert!(err.contains("lower `duration`"), "{err}");
    // Half as slow is within the limit, and what it makes the bridge's contract accepts.
    let within = RolloutRequest {
        duration: Some(10.0),
        ..request
    };
    let trajectory = slow.rollout(&within).expect("rolls out");
    assert!(
        trajectory.duration_s() > 600.0,
        "{}",
        trajectory.duration_s()
    );
    trajectory.validate().expect("a bridge accepts it");
}

#[test]
fn a_skill_read_from_json_rolls_out_identically_and_bad_skills_are_refused() {
    let skill = skill();
    let back = Skill::from_json(&skill.to_json()).expect("reads back");
    assert_eq!(default_rollout(&back), default_rollout(&skill));
    let mut broken: serde_json::Value = serde_json::from_str(&skill.to_json()).expect("JSON");
    broken["strokes"][0]["dmp"]["weights"][0] = serde_json::json!([1.0]);
    assert!(Skill::from_json(&broken.to_string()).is_err());
    broken["format"] = serde_json::json!("other/1");
    assert!(Skill::from_json(&broken.to_string()).is_err());
    assert!(Skill::from_json("{").is_err());
}

#[test]
fn pen_up_moves_join_the_strokes_at_their_own_velocity() {
    let skill = skill();
    let trajectory = default_rollout(&skill);
    let velocity = |i: usize| -> Vec<f64> {
        let h = trajectory.t[i + 1] - trajectory.t[i];
        (0..2)
            .map(|d| (trajectory.p[i + 1][d] - trajectory.p[i][d]) / h)
            .collect()
    };
    let mut junctions = 0;
    for i in 1..trajectory.t.len() - 2 {
        if trajectory.pen_down[i] != trajectory.pen_down[i + 1] {
            junctions += 1;
            // The velocity on either side of a pen-state change differs by no more than it
            // does between neighbouring samples inside a stroke (no jump to rest).
            let (before, after) = (velocity(i - 1), velocity(i + 1));
            let jump = ((before[0] - after[0]).powi(2) + (before[1] - after[1]).powi(2)).sqrt();
            let speed = (before[0].powi(2) + before[1].powi(2)).sqrt().max(1e-3);
            assert!(
                jump < 0.25 * speed + 0.01,
                "velocity jumps {jump} m/s at sample {i} (speed {speed})"
            );
        }
    }
    assert_eq!(junctions, 2 * (skill.strokes.len() - 1));
}
