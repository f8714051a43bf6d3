//! Continuing a running rollout (`Skill::continue_rollout`): nothing changed gives the same
//! tail, a goal moved mid-stroke through the DMP is reached with the velocity continuous and
//! the skill's shape kept, later strokes follow the new request, and changes that cannot be
//! taken are refused with the reason.

use lfd::{LearnConfig, RolloutRequest, Skill, Trajectory};

fn skill() -> Skill {
    lfd::learn(
        &crate::common::demos("u6c38_n3.json"),
        &LearnConfig::default(),
    )
    .expect("learns")
}

/// The longest stroke's index and its samples' range in a plain rollout.
fn longest_stroke(rollout: &Trajectory) -> (usize, std::ops::Range<usize>) {
    rollout
        .pen_down_runs()
        .into_iter()
        .enumerate()
        .max_by_key(|(_, r)| r.len())
        .expect("a stroke")
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn a_continuation_that_changes_nothing_is_the_rollout_from_the_switch_on() {
    let skill = skill();
    let plain = skill.rollout(&RolloutRequest::default()).unwrap();
    let (_, stroke) = longest_stroke(&plain);
    let at = plain.t[stroke.start + stroke.len() / 2] - 0.004;
    let tail = skill
        .continue_rollout(
            &RolloutRequest::default(),
            &[(at, RolloutRequest::default())],
        )
        .unwrap();
    let from = plain.t.partition_point(|&t| t < at);
    assert_eq!(tail.continues.as_ref().map(|c| c.t), Some(plain.t[from]));
    assert_eq!(tail.t[..], plain.t[from..]);
    assert_eq!(tail.p[..], plain.p[from..]);
    assert_eq!(tail.pen_down[..], plain.pen_down[from..]);
}

#[test]
fn a_goal_moved_3_cm_at_half_a_stroke_is_reached_smoothly_in_the_skills_shape() {
    let skill = skill();
    let plain = skill.rollout(&RolloutRequest::default()).unwrap();
    let (k, stroke) = longest_stroke(&plain);
    let half = stroke.start + stroke.len() / 2;
    let at = plain.t[half];
    let old_goal = plain.p[stroke.end - 1].clone();
    let new_goal = vec![old_goal[0] + 0.03, old_goal[1]];
    let mut goals = vec![None; skill.strokes.len()];
    goals[k] = Some(new_goal.clone());
    let moved = RolloutRequest {
        goal: Some(goals),
        ..RolloutRequest::default()
    };
    let tail = skill
        .continue_rollout(&RolloutRequest::default(), &[(at, moved.clone())])
        .unwrap();
    assert_eq!(tail.t[0], at);
    assert_eq!(tail.p[0], plain.p[half], "the switch is where the arm is");
    let end = stroke.end - half;
    assert!(tail.pen_down[..end].iter().all(|&d| d) && !tail.pen_down[end]);
    let reached = distance(&tail.p[end - 1], &new_goal);
    let from_start_end = {
        let fresh = skill.rollout(&moved).unwrap();
        distance(&fresh.p[stroke.end - 1], &new_goal)
    };
    eprintln!(
        "stroke {k}: ends {reached:.2e} m from the new goal (rolled out with it from the start: {from_start_end:.2e} m; the plain rollout ends {:.2e} m from its DMP goal)",
        distance(&plain.p[stroke.end - 1], &skill.strokes[k].dmp.goal)
    );
    assert!(
        reached <= 1e-3,
        "the stroke ends {reached} m from the new goal"
    );

    // Velocity and acceleration at the switch, from the samples either side.
    let dt = plain.t[half] - plain.t[half - 1];
    let velocity =
        |a: &[f64], b: &[f64]| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| (y - x) / dt).collect() };
    let before = velocity(&plain.p[half - 1], &plain.p[half]);
    let after = velocity(&tail.p[0], &tail.p[1]);
    let old_after = velocity(&plain.p[half], &plain.p[half + 1]);
    let speed = before.iter().map(|v| v * v).sum::<f64>().sqrt();
    let jump = distance(&before, &after);
    let planned_change = distance(&before, &old_after);
    eprintln!(
        "stroke {k}: switch at {at:.3} s, speed {speed:.4} m/s; velocity change over the \
         switch {jump:.2e} m/s (the old path's {planned_change:.2e}); end {reached:.2e} m from \
         the new goal"
    );
    assert!(
        jump <= 2.0 * planned_change + 1e-4,
        "the velocity changes by {jump} m/s over the switch (the path's own change is {planned_change})"
    );
    let acceleration = |i: usize, p: &[Vec<f64>]| -> Vec<f64> {
        (0..2)
            .map(|d| (p[i + 1][d] - 2.0 * p[i][d] + p[i - 1][d]) / (dt * dt))
            .collect()
    };
    let joined: Vec<Vec<f64>> = plain.p[half - 2..half]
        .iter()
        .chain(&tail.p[..3])
        .cloned()
        .collect();
    let (a_before, a_at, a_after) = (
        acceleration(1, &joined),
        acceleration(2, &joined),
        acceleration(3, &joined),
    );
    eprintln!("acceleration around the switch {a_before:?} {a_at:?} {a_after:?} m/s²");

    // The shape: the tail against the rollout made with the new goal from the start.
    let from_start = skill.rollout(&moved).unwrap();
    let gaps: Vec<f64> = (0..end)
        .map(|i| distance(&tail.p[i], &from_start.p[half + i]))
        .collect();
    let rms = (gaps.iter().map(|g| g * g).sum::<f64>() / gaps.len() as f64).sqrt();
    let last_third = &gaps[2 * end / 3..];
    let late = last_third.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "tail vs the from-start rollout with the new goal: at the switch {:.4} m, rms {rms:.4} m, \
         worst over the last third {late:.4} m, at the end {:.2e} m",
        gaps[0],
        gaps[end - 1]
    );
    assert!(gaps[end - 1] <= 1e-3);
    assert!(late <= 0.25 * 0.03, "{late} m apart over the last third");
}

#[test]
fn the_strokes_after_a_change_are_those_of_the_new_request() {
    let skill = skill();
    let plain = skill.rollout(&RolloutRequest::default()).unwrap();
    let (k, stroke) = longest_stroke(&plain);
    assert!(k + 1 < skill.strokes.len(), "a stroke follows");
    let at = plain.t[stroke.start + stroke.len() / 3];
    let shifted = RolloutRequest {
        origin: Some(vec![0.01, -0.005]),
        ..RolloutRequest::default()
    };
    let tail = skill
        .continue_rollout(&RolloutRequest::default(), &[(at, shifted.clone())])
        .unwrap();
    let fresh = skill.rollout(&shifted).unwrap();
    // The next stroke's samples, on the same clock, are the shifted rollout's own.
    let next_start = plain.t[stroke.end..]
        .iter()
        .zip(&plain.pen_down[stroke.end..])
        .find(|(_, d)| **d)
        .map(|(t, _)| *t)
        .unwrap();
    let in_tail = tail.t.iter().position(|&t| t == next_start).unwrap();
    let in_fresh = fresh.t.iter().position(|&t| t == next_start).unwrap();
    let n = (tail.t.len() - in_tail).min(fresh.t.len() - in_fresh);
    assert_eq!(
        tail.p[in_tail..in_tail + n],
        fresh.p[in_fresh..in_fresh + n]
    );
    // Nowhere a jump: the largest step is a few millimetres.
    let longest = tail
        .p
        .windows(2)
        .map(|w| distance(&w[0], &w[1]))
        .fold(0.0, f64::max);
    assert!(longest < 0.004, "largest step {longest} m");
}

#[test]
fn changes_that_cannot_be_taken_are_refused_with_the_reason() {
    let skill = skill();
    let plain = skill.rollout(&RolloutRequest::default()).unwrap();
    let base = RolloutRequest::default();
    let refused = |changes: &[(f64, RolloutRequest)]| -> String {
        skill
            .continue_rollout(&base, changes)
            .unwrap_err()
            .to_string()
    };
    let pen_up = plain.t[plain.pen_down.iter().position(|d| !d).unwrap() + 1];
    assert!(refused(&[(pen_up, base.clone())]).contains("pen-up move"));
    let end = plain.t[plain.t.len() - 1];
    assert!(refused(&[(end + 1.0, base.clone())]).contains("nothing is left"));
    assert!(refused(&[(f64::NAN, base.clone())]).contains("rollout's clock"));
    let slower = RolloutRequest {
        duration: Some(2.0),
        ..base.clone()
    };
    assert!(refused(&[(0.1, slower)]).contains("cannot change"));
    assert!(refused(&[(0.2, base.clone()), (0.1, base.clone())]).contains("does not follow"));
    assert!(refused(&[]).contains("needs a change"));
}
