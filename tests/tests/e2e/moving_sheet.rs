//! Live adaptation (issue 42) on the simulated Baxter: the sheet is moved while the arm
//! writes the learned 永, a tracker's pose arrives on `quill/robots/baxter-left/plane`, the
//! bridge splices the rest of the plan onto the moved sheet, and the simulated sheet moves
//! with the pose, so that the pen's trace, in the sheet's own coordinates, shows whether the
//! writing followed it.

use std::time::{Duration, Instant};

use crate::rig::{Rig, worst_distance};
use quill_bridge::{Chain, WritingPlane};
use quill_testkit::{Collector, Received};

/// Rolls the learned 永 out to `baxter-left`, and once the bridge reports `progress` of at
/// least 0.4 puts `pose` on the robot's plane key. Returns the rollout, every status event
/// (with when it came), and when the pose was sent.
async fn move_the_sheet_while_writing(
    world: &Rig,
    skill: &str,
    pose: &quill_wire::PlanePose,
    status: &mut Collector,
) -> (quill_wire::Trajectory, Vec<Received>, Instant) {
    let rollout = world
        .api()
        .send_rollout(skill, &world.bridge_config.robot)
        .await;
    let keys = world.bridge_config.keys();
    let mut seen: Vec<Received> = Vec::new();
    let mut sent = None;
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let (state, progress) = next_status(status, &mut seen, deadline, &[]).await;
        if sent.is_none() && state == "executing" && progress >= 0.4 {
            let body = serde_json::to_string(pose).unwrap();
            world.client.put(keys.plane(), body).await.unwrap();
            sent = Some(Instant::now());
        }
        if state == "done" {
            break;
        }
    }
    (
        rollout,
        seen,
        sent.expect("the pose was sent while the arm wrote"),
    )
}

/// The next status event, kept in `seen`: its state and progress. A `rejected`, `stopped` or
/// `also_refused` event fails the test, as does none before `deadline`.
async fn next_status(
    status: &mut Collector,
    seen: &mut Vec<Received>,
    deadline: Instant,
    also_refused: &[&str],
) -> (String, f64) {
    let left = deadline.saturating_duration_since(Instant::now());
    let received = tokio::time::timeout(left, status.rx.recv())
        .await
        .unwrap_or_else(|_| panic!("the rollout did not end; saw {:?}", values(seen)))
        .unwrap();
    let state = received.value["state"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    let progress = received.value["progress"].as_f64().unwrap_or_default();
    seen.push(received);
    let refused =
        ["rejected", "stopped"].contains(&state.as_str()) || also_refused.contains(&state.as_str());
    assert!(!refused, "{:?}", values(seen));
    (state, progress)
}

/// The first event of `seen` in `state`.
fn first_in<'a>(seen: &'a [Received], state: &str) -> &'a Received {
    seen.iter()
        .find(|r| r.value["state"] == state)
        .unwrap_or_else(|| panic!("no `{state}` event: {:?}", values(seen)))
}

/// The events seen, progress reports left out (a rollout sends hundreds).
fn values(seen: &[Received]) -> Vec<&serde_json::Value> {
    seen.iter()
        .map(|r| &r.value)
        .filter(|v| v["state"] != "executing")
        .collect()
}

/// Every joint command's step within the joint's velocity limit, and inside its limits, on
/// Baxter's left arm.
fn assert_within_limits(commands: &mut Collector) {
    assert_within_limits_of(&Chain::baxter(quill_bridge::Arm::Left).unwrap(), commands);
}

/// [`assert_within_limits`] on `chain`.
fn assert_within_limits_of(chain: &Chain, commands: &mut Collector) {
    let limits = chain.limits();
    let sent: Vec<Vec<f64>> = commands
        .values()
        .into_iter()
        .map(|c| serde_json::from_value(c["positions"].clone()).unwrap())
        .collect();
    assert!(sent.len() > 100, "{} commands", sent.len());
    for pair in sent.windows(2) {
        for ((a, b), l) in pair[0].iter().zip(&pair[1]).zip(limits) {
            assert!((l.lower..=l.upper).contains(b), "{b} outside {l:?}");
            // One control period (10 ms) apart, with 1 % for the stamp's jitter.
            assert!(
                (b - a).abs() <= l.velocity * 0.01 * 1.01,
                "step {} of {l:?}",
                b - a
            );
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sheet_moved_while_yong_is_written_is_followed_after_the_blend() {
    a_moved_sheet_is_followed_after_the_blend(quill_bridge::Arm::Left).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sheet_moved_while_a_simulated_panda_writes_yong_is_followed_after_the_blend() {
    a_moved_sheet_is_followed_after_the_blend(quill_bridge::Arm::Panda).await;
}

/// The first case on the simulated `arm`: the sheet moved by (2 cm, 1 cm) and 10° at
/// 40 % of 永, followed within 1 mm after the blend, no command over a limit.
async fn a_moved_sheet_is_followed_after_the_blend(arm: quill_bridge::Arm) {
    let on = (arm != quill_bridge::Arm::Left).then_some(arm);
    let (world, skill, mut watch) = Rig::watching_learned_yong_on(on).await;

    let moved = WritingPlane::for_arm(arm).moved([0.02, 0.01], 10f64.to_radians());
    let (rollout, seen, sent) =
        move_the_sheet_while_writing(&world, &skill, &moved.pose(), &mut watch.status).await;
    let adjusted = first_in(&seen, "adjusted");
    let splice: quill_wire::SpliceReport =
        serde_json::from_value(adjusted.value["splice"].clone()).unwrap();
    eprintln!(
        "{}: splice {splice:?}, adjusted {:?} after the pose",
        arm.name(),
        adjusted.at - sent
    );
    assert_eq!(adjusted.value["trajectory"], rollout.rollout.as_str());
    assert!(
        adjusted.at - sent < Duration::from_millis(200),
        "{:?}",
        adjusted.at - sent
    );
    assert!(splice.checked_ms < 100.0, "{splice:?}");
    assert!(splice.blend_s <= 0.45, "{splice:?}");
    tokio::time::sleep(Duration::from_millis(200)).await;

    // Before the pose the pen wrote on the sheet where it lay; from the end of the blend on
    // (the switch is 0.1 s after the splice was checked) it writes on the moved sheet, in
    // whose coordinates the simulator now reports it.
    let samples: Vec<(Instant, [f64; 2])> = watch
        .pen
        .drain()
        .into_iter()
        .filter(|p| p.value["down"] == true)
        .map(|p| (p.at, serde_json::from_value(p.value["xy"].clone()).unwrap()))
        .collect();
    let settled = adjusted.at + Duration::from_secs_f64(0.1 + splice.blend_s + 0.05);
    let before: Vec<[f64; 2]> = samples
        .iter()
        .filter(|(at, _)| *at < sent)
        .map(|s| s.1)
        .collect();
    let after: Vec<[f64; 2]> = samples
        .iter()
        .filter(|(at, _)| *at > settled)
        .map(|s| s.1)
        .collect();
    assert!(
        before.len() > 100 && after.len() > 100,
        "{} and {}",
        before.len(),
        after.len()
    );
    let (worst_before, worst_after) = (
        worst_distance(&before, &rollout),
        worst_distance(&after, &rollout),
    );
    eprintln!(
        "{}: worst before {worst_before} m, after the blend {worst_after} m",
        arm.name()
    );
    assert!(worst_before < 1e-3, "{worst_before} m before the move");
    assert!(worst_after < 1e-3, "{worst_after} m on the moved sheet");
    assert_within_limits_of(&Chain::shipped(arm).unwrap(), &mut watch.commands);
    world.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sheet_moved_out_of_reach_is_refused_and_the_writing_goes_on() {
    let (world, skill, mut watch) = Rig::watching_learned_yong().await;

    let far = WritingPlane::default().moved([1.5, 0.0], 0.0);
    let (rollout, seen, _) =
        move_the_sheet_while_writing(&world, &skill, &far.pose(), &mut watch.status).await;
    let refused = first_in(&seen, "adjust_refused");
    let reason = refused.value["reason"].as_str().unwrap();
    assert!(reason.contains("unreachable"), "{reason}");
    assert!(!seen.iter().any(|r| r.value["state"] == "adjusted"));
    let done = seen.last().unwrap();
    assert_eq!(done.value["trajectory"], rollout.rollout.as_str());
    assert_within_limits(&mut watch.commands);
    // The server's outcome of the rollout: accepted, and done.
    let outcome = world
        .quill()
        .rollout_outcome("baxter-left", &rollout.rollout, None)
        .await
        .unwrap();
    assert_eq!(
        outcome.state,
        Some(quill_wire::BridgeState::Done),
        "{outcome:?}"
    );
    world.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn half_then_double_speed_mid_writing_keeps_the_trace_and_the_limits() {
    let (world, skill, mut watch) = Rig::watching_learned_yong().await;
    let rollout = world.api().send_rollout(&skill, "baxter-left").await;
    let mut seen: Vec<Received> = Vec::new();
    let mut asked = 0;
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let (state, progress) =
            next_status(&mut watch.status, &mut seen, deadline, &["adjust_refused"]).await;
        // Half the pace at 30 % over HTTP, then twice the planned pace once that took hold.
        let adjusted = seen
            .iter()
            .filter(|r| r.value["state"] == "adjusted")
            .count();
        let ask = match (asked, adjusted) {
            (0, _) if state == "executing" && progress >= 0.3 => Some(0.5),
            (1, 1) if state == "executing" => Some(2.0),
            _ => None,
        };
        if let Some(speed) = ask {
            let sent = world
                .quill()
                .adjust("baxter-left", &quill_wire::Adjust { speed })
                .await
                .unwrap();
            assert!(sent.alive && sent.speed == speed, "{sent:?}");
            asked += 1;
        }
        if state == "done" {
            break;
        }
    }
    let splices: Vec<quill_wire::SpliceReport> = seen
        .iter()
        .filter(|r| r.value["state"] == "adjusted")
        .map(|r| serde_json::from_value(r.value["splice"].clone()).unwrap())
        .collect();
    eprintln!("splices: {splices:?}");
    assert_eq!(splices.len(), 2, "{:?}", values(&seen));
    assert!(splices.iter().all(|s| s.cause == "speed"));
    // Half the planned pace: the rest takes twice its time.
    assert!((splices[0].pace - 0.5).abs() < 1e-9, "{:?}", splices[0]);
    assert!((splices[0].stretch - 2.0).abs() < 1e-9, "{:?}", splices[0]);
    // Then twice the planned pace, or the fastest the joints allow, as the report says.
    let pace = splices[1].pace;
    assert!(pace > 0.5 && pace <= 2.0 + 1e-9, "{:?}", splices[1]);
    assert!(
        splices[1].peak_velocity_fraction <= 1.0 && splices[1].peak_acceleration_fraction <= 1.0
    );
    tokio::time::sleep(Duration::from_millis(200)).await;
    let trace: Vec<[f64; 2]> = crate::rig::pen_trace(&mut watch.pen);
    let worst = worst_distance(&trace, &rollout);
    eprintln!("worst {worst} m");
    assert!(
        worst < 2e-4,
        "the re-timed pen strays {worst} m from the path"
    );
    assert_within_limits(&mut watch.commands);
    world.stop().await;
}

/// How long the tracked sheet slides, s, how far (along its own x), m, and how often the
/// tracker reports its pose, Hz: the tracking case.
const SLIDE_S: f64 = 5.0;
const SLIDE_M: f64 = 0.05;
const TRACKER_HZ: f64 = 30.0;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sheet_tracked_at_30_hz_while_it_slides_5_cm_keeps_the_pen_within_3_mm_of_the_path() {
    let (world, skill, mut watch) = Rig::watching_learned_yong().await;
    let rollout = world.api().send_rollout(&skill, "baxter-left").await;
    let keys = world.bridge_config.keys();
    let mut seen: Vec<Received> = Vec::new();
    let mut tracker = None;
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        let (state, progress) = next_status(&mut watch.status, &mut seen, deadline, &[]).await;
        if tracker.is_none() && state == "executing" && progress >= 0.15 {
            // The tracker: the sheet's pose, 30 times a second, as it slides at 1 cm/s.
            let (client, key) = (world.client.clone(), keys.plane());
            tracker = Some(tokio::spawn(async move {
                let started = Instant::now();
                let mut sent = Vec::new();
                let mut ticks = tokio::time::interval(Duration::from_secs_f64(1.0 / TRACKER_HZ));
                let poses = (SLIDE_S * TRACKER_HZ).round() as usize;
                for k in 1..=poses {
                    ticks.tick().await;
                    let shift = SLIDE_M * k as f64 / poses as f64;
                    let pose = WritingPlane::default().moved([shift, 0.0], 0.0).pose();
                    client
                        .put(&key, serde_json::to_string(&pose).unwrap())
                        .await
                        .unwrap();
                    sent.push(Instant::now());
                }
                (started, sent)
            }));
        }
        if state == "done" {
            break;
        }
    }
    let (started, sent) = tracker
        .expect("the sheet slid while the arm wrote")
        .await
        .unwrap();
    let ended = *sent.last().unwrap();
    let splices: Vec<quill_wire::SpliceReport> = seen
        .iter()
        .filter(|r| r.value["state"] == "adjusted")
        .map(|r| serde_json::from_value(r.value["splice"].clone()).unwrap())
        .collect();
    let refused: Vec<_> = values(&seen)
        .into_iter()
        .filter(|v| v["state"] == "adjust_refused")
        .collect();
    let mut checked: Vec<f64> = splices.iter().map(|s| s.checked_ms).collect();
    checked.sort_by(f64::total_cmp);
    eprintln!(
        "{} poses in {:?}, {} splices, {} refused {refused:?}; checked_ms median {:.1}, max {:.1}; blends {:?}; stretches {:?}",
        sent.len(),
        ended - started,
        splices.len(),
        refused.len(),
        checked[checked.len() / 2],
        checked[checked.len() - 1],
        splices.iter().map(|s| s.blend_s).collect::<Vec<_>>(),
        splices.iter().map(|s| s.stretch).collect::<Vec<_>>(),
    );
    // Coalesced, the latest pose wins: far fewer splices than poses, but many of them.
    assert!(splices.len() >= 20, "{} splices", splices.len());
    assert!(refused.is_empty(), "{refused:?}");
    assert!(checked[checked.len() - 1] < 100.0, "{checked:?}");
    tokio::time::sleep(Duration::from_millis(200)).await;

    // The pen, in the coordinates of the sheet under it, all along: before, while and after
    // the sheet slid.
    let samples: Vec<(Instant, [f64; 2])> = watch
        .pen
        .drain()
        .into_iter()
        .filter(|p| p.value["down"] == true)
        .map(|p| (p.at, serde_json::from_value(p.value["xy"].clone()).unwrap()))
        .collect();
    let sliding: Vec<[f64; 2]> = samples
        .iter()
        .filter(|(at, _)| *at > started && *at <= ended)
        .map(|s| s.1)
        .collect();
    let all: Vec<[f64; 2]> = samples.iter().map(|s| s.1).collect();
    assert!(
        sliding.len() > 200,
        "{} samples while it slid",
        sliding.len()
    );
    let (worst_sliding, worst) = (
        worst_distance(&sliding, &rollout),
        worst_distance(&all, &rollout),
    );
    eprintln!("worst while sliding {worst_sliding} m, all along {worst} m");
    assert!(
        worst < 3e-3,
        "the pen strays {worst} m from the sliding path"
    );
    assert_within_limits(&mut watch.commands);
    world.stop().await;
}

/// The longest pen-down run of `rollout`: its stroke number and its samples.
fn longest_stroke(rollout: &quill_wire::Trajectory) -> (usize, std::ops::Range<usize>) {
    rollout
        .pen_down_runs()
        .into_iter()
        .enumerate()
        .max_by_key(|(_, r)| r.len())
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_goal_moved_3_cm_at_half_a_stroke_is_written_through_the_dmp() {
    let (world, skill, mut watch) = Rig::watching_learned_yong().await;
    let rollout = world.api().send_rollout(&skill, "baxter-left").await;
    let (k, stroke) = longest_stroke(&rollout);
    let half = stroke.start + stroke.len() / 2;
    let old_goal = rollout.xy(stroke.end - 1);
    let new_goal = [old_goal[0] + 0.03, old_goal[1]];
    let strokes = rollout
        .pen_down
        .windows(2)
        .filter(|w| !w[0] && w[1])
        .count()
        + 1;
    let mut goals = vec![serde_json::Value::Null; strokes];
    goals[k] = serde_json::json!(new_goal);
    let change = serde_json::json!({
        "continue": {"rollout": rollout.rollout, "t": rollout.t[half]},
        "goal": goals,
    });
    let mut seen: Vec<Received> = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(120);
    let mut continuation = None;
    loop {
        let (state, _) =
            next_status(&mut watch.status, &mut seen, deadline, &["adjust_refused"]).await;
        if continuation.is_none() && state == "executing" {
            let (status, body) = world
                .api()
                .post(&format!("/v1/skills/{skill}/rollouts"), &change.to_string())
                .await;
            assert_eq!(status, 202, "{body}");
            continuation = Some((
                Instant::now(),
                serde_json::from_value::<quill_wire::Trajectory>(body).unwrap(),
            ));
        }
        if state == "done" {
            break;
        }
    }
    let (posted, continuation) = continuation.unwrap();
    assert_eq!(continuation.rollout, rollout.rollout);
    assert_eq!(continuation.t[0], rollout.t[half]);
    assert_eq!(
        continuation.p[0], rollout.p[half],
        "it starts where the rollout is"
    );
    let adjusted = first_in(&seen, "adjusted");
    let splice: quill_wire::SpliceReport =
        serde_json::from_value(adjusted.value["splice"].clone()).unwrap();
    eprintln!(
        "continuation spliced {:?} after the request: {splice:?}",
        adjusted.at - posted
    );
    assert_eq!(splice.cause, "continue");
    assert_eq!(adjusted.value["trajectory"], rollout.rollout.as_str());
    tokio::time::sleep(Duration::from_millis(200)).await;

    let trace = crate::rig::pen_trace(&mut watch.pen);
    let nearest = |to: [f64; 2]| {
        trace
            .iter()
            .map(|p| (p[0] - to[0]).hypot(p[1] - to[1]))
            .fold(f64::INFINITY, f64::min)
    };
    let (at_new, at_old) = (nearest(new_goal), nearest(old_goal));
    // The path the arm was to write from the switch on, and the skill's own path to the new
    // goal (rolled out with it from the start).
    let (status, from_start) = world
        .api()
        .post(
            &format!("/v1/skills/{skill}/rollouts"),
            &serde_json::json!({"goal": goals}).to_string(),
        )
        .await;
    assert_eq!(status, 200);
    let from_start: quill_wire::Trajectory = serde_json::from_value(from_start).unwrap();
    let worst = worst_distance(&trace, &rollout);
    let late: Vec<[f64; 2]> = (stroke.end - stroke.len() / 6..stroke.end)
        .map(|i| continuation.xy(i - half))
        .collect();
    let shape = worst_distance(&late, &from_start);
    eprintln!(
        "stroke {k}: the trace comes {at_new:.2e} m from the new goal, {at_old:.2e} m from the \
         old; the continuation's last sixth lies within {shape:.2e} m of the skill's own path to \
         the new goal; the trace strays {worst:.2e} m from the old rollout"
    );
    assert!(
        at_new <= 1e-3,
        "the stroke ends {at_new} m from the new goal"
    );
    assert!(
        at_old > 5e-3,
        "the pen still went to the old goal ({at_old} m)"
    );
    assert!(shape <= 3e-3, "{shape} m from the skill's own path");
    // What was written from the switch on is the continuation.
    let written_after = trace
        .iter()
        .filter(|p| crate::rig::distance_to_path(**p, &continuation) < 1e-3)
        .count();
    assert!(
        written_after > 50,
        "{written_after} samples on the continuation"
    );
    assert_within_limits(&mut watch.commands);
    world.stop().await;
}
