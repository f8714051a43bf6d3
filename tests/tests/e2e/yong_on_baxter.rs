//! The whole loop in one process over real Zenoh sessions and real HTTP: the shipped 永
//! demonstrations are uploaded to the server, learned, and rolled out for `baxter-left`; the
//! server publishes the rollout on `quill/robots/baxter-left/trajectory`; the bridge plans it
//! and the simulated Baxter writes it; the pen trace stays within 1 mm of the requested path.

use std::time::Duration;

use crate::rig::{Rig, pen_trace, worst_distance};
use quill_testkit::nearest_distance;
use quill_wire::api::{Composed, WritingState};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_learned_yong_rollout_is_written_by_the_simulated_baxter_within_a_millimetre() {
    let (world, skill, mut watch) = Rig::watching_learned_yong().await;
    let (status, pen) = (&mut watch.status, &mut watch.pen);

    let (rollout, seen) = world
        .api()
        .roll_out_done(&skill, "baxter-left", status)
        .await;
    let accepted = seen.iter().find(|s| s["state"] == "accepted").unwrap();
    eprintln!("plan report: {}", accepted["report"]);
    assert!(accepted["report"]["max_ik_error_m"].as_f64().unwrap() < 1e-4);
    tokio::time::sleep(Duration::from_millis(200)).await;

    let path: Vec<[f64; 2]> = (0..rollout.t.len()).map(|i| rollout.xy(i)).collect();
    let down = &rollout.pen_down;
    let trace = pen_trace(pen);
    assert!(trace.len() > 100, "{} pen-down samples", trace.len());
    let worst = worst_distance(&trace, &rollout);
    assert!(worst < 1e-3, "the pen strays {worst} m from the rollout");
    for (point, _) in path.iter().zip(down).filter(|(_, d)| **d) {
        let nearest = nearest_distance(*point, &trace);
        assert!(
            nearest < 1e-3,
            "rollout point {point:?} left unwritten ({nearest} m)"
        );
    }
    world.stop().await;
}

/// A rig with the simulated Baxter that has learned 永, 口 and 人 as the glyphs they write,
/// collecting its status events and pen samples, settled.
async fn writing_rig() -> (Rig, quill_testkit::Collector, quill_testkit::Collector) {
    let world = Rig::start(true).await;
    learn_three(&world).await;
    let keys = world.bridge_config.keys();
    let status = world.collect(&keys.status()).await;
    let pen = world.collect(&keys.pen()).await;
    world.settle().await;
    (world, status, pen)
}

/// Learns the shipped 永, 口 and 人 as skills that write those glyphs.
async fn learn_three(world: &Rig) {
    for (glyph, file) in [
        ("永", "u6c38_n3.json"),
        ("口", "u53e3_n3.json"),
        ("人", "u4eba_n3.json"),
    ] {
        world.api().learned_glyph(glyph, file).await;
    }
}

/// Writes `request` (a writing body without `robot`) on `baxter-left` and waits for every
/// part to be done; returns the server's answer and every status event of the writing.
async fn write_on_baxter(
    world: &Rig,
    request: serde_json::Value,
    status: &mut quill_testkit::Collector,
) -> (Composed, Vec<quill_testkit::Received>) {
    let mut request = request;
    request["robot"] = "baxter-left".into();
    let sent = world.quill().write(&request).await.unwrap();
    assert_eq!(sent.status, 202, "{:?}", sent.location);
    let written = sent.body;
    let parts: Vec<String> = written.parts.iter().map(|p| p.rollout.clone()).collect();
    let last = parts.last().unwrap().clone();
    let mut seen = Vec::new();
    let deadline = std::time::Instant::now() + Duration::from_secs(180);
    loop {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        let received = tokio::time::timeout(left, status.rx.recv())
            .await
            .unwrap_or_else(|_| panic!("the writing did not end; saw {seen:?}"))
            .unwrap();
        let state = received.value["state"]
            .as_str()
            .unwrap_or_default()
            .to_string();
        let about = received.value["trajectory"]
            .as_str()
            .unwrap_or_default()
            .to_string();
        assert!(
            !["rejected", "stopped"].contains(&state.as_str()),
            "{}",
            received.value
        );
        let ours = parts.contains(&about);
        if ours {
            seen.push(received);
        }
        if ours && state == "done" && about == last {
            break;
        }
    }
    // Every part was accepted and done, in order, and each started as the one before ended.
    let events = |state: &str| -> Vec<&quill_testkit::Received> {
        seen.iter().filter(|r| r.value["state"] == state).collect()
    };
    let order = |events: Vec<&quill_testkit::Received>| -> Vec<String> {
        events
            .iter()
            .map(|r| r.value["trajectory"].as_str().unwrap().to_string())
            .collect()
    };
    assert_eq!(order(events("accepted")), parts);
    assert_eq!(order(events("done")), parts);
    for (done, next) in events("done").iter().zip(events("accepted").iter().skip(1)) {
        let gap = next.at.saturating_duration_since(done.at);
        assert!(
            gap < Duration::from_millis(100),
            "the next part started {gap:?} after the one before ended"
        );
    }
    let stored = world.quill().writing(&written.writing).await.unwrap();
    assert_eq!(stored.state, WritingState::Done, "{stored:?}");
    (written, seen)
}

/// The pen-down trace of one writing lies in the characters' boxes (so the pen was up for
/// every move between them), at most 1 mm from the composed path on average, and every box
/// was written in; the boxes do not overlap.
fn check_written(written: &Composed, trace: &[[f64; 2]]) {
    let boxes: Vec<([f64; 2], [f64; 2])> = written
        .characters
        .iter()
        .map(|c| (c.placed.box_min, c.placed.box_max))
        .collect();
    for (i, a) in boxes.iter().enumerate() {
        for b in &boxes[i + 1..] {
            let apart =
                a.1[0] <= b.0[0] || b.1[0] <= a.0[0] || a.1[1] <= b.0[1] || b.1[1] <= a.0[1];
            assert!(apart, "boxes {a:?} and {b:?} overlap");
        }
    }
    assert!(trace.len() > 300, "{} pen-down samples", trace.len());
    // The pen follows the path to within a millimetre, so a pen-down sample half a
    // millimetre outside its box is already a stray.
    let inside = |p: &[f64; 2], (low, high): &([f64; 2], [f64; 2])| {
        (0..2).all(|d| p[d] >= low[d] - 5e-4 && p[d] <= high[d] + 5e-4)
    };
    for p in trace {
        assert!(
            boxes.iter().any(|b| inside(p, b)),
            "the pen is down at {p:?}, outside every box: down during a move"
        );
    }
    for b in &boxes {
        let written_in = trace.iter().filter(|p| inside(p, b)).count();
        assert!(
            written_in > 20,
            "box {b:?} has {written_in} pen-down samples"
        );
    }
    let path: Vec<Vec<[f64; 2]>> = written
        .parts
        .iter()
        .map(|p| (0..p.t.len()).map(|i| p.xy(i)).collect())
        .collect();
    let downs: Vec<&Vec<bool>> = written.parts.iter().map(|p| &p.pen_down).collect();
    let mean = trace
        .iter()
        .map(|p| {
            path.iter()
                .zip(&downs)
                .map(|(path, down)| quill_testkit::distance_to_polyline(*p, path, down))
                .fold(f64::INFINITY, f64::min)
        })
        .sum::<f64>()
        / trace.len() as f64;
    eprintln!("mean distance from the composed path: {:.3} mm", mean * 1e3);
    assert!(
        mean <= 1e-3,
        "the trace is {mean} m from the composed path on average"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn yong_kou_ren_is_written_in_its_boxes_across_down_and_wrapped_on_the_simulated_baxter() {
    let (world, mut status, mut pen) = writing_rig().await;

    for (what, request) in [
        (
            "horizontal",
            serde_json::json!({"text": "永口人", "layout": {"origin": [0.0, 0.1], "box": 0.03}}),
        ),
        (
            "vertical",
            serde_json::json!({"text": "永口人", "duration": 0.6,
                "layout": {"origin": [0.1, 0.11], "box": 0.03, "direction": "vertical"}}),
        ),
        (
            "wrapped",
            serde_json::json!({"text": "永口人", "duration": 0.6,
                "layout": {"origin": [0.0, 0.1], "box": 0.03, "max_width": 0.07}}),
        ),
    ] {
        pen.drain();
        let (written, _) = write_on_baxter(&world, request, &mut status).await;
        tokio::time::sleep(Duration::from_millis(200)).await;
        assert_eq!(written.parts.len(), 1, "{what}");
        let lines: Vec<usize> = written.characters.iter().map(|c| c.placed.line).collect();
        let expected: &[usize] = if what == "wrapped" {
            &[0, 0, 1]
        } else {
            &[0, 0, 0]
        };
        assert_eq!(lines, expected, "{what}");
        eprintln!("{what}:");
        check_written(&written, &pen_trace(&mut pen));
    }
    world.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_writing_cut_into_parts_is_checked_whole_and_written_back_to_back() {
    let (world, mut status, mut pen) = writing_rig().await;

    // A fine sample step makes four short lines more than one trajectory holds.
    let request = serde_json::json!({"text": "口人\n人口\n口人\n人口", "dt": 0.0001, "duration": 0.4,
        "layout": {"origin": [0.0, 0.12], "box": 0.025, "line_height": 0.03}});
    let (written, _) = write_on_baxter(&world, request, &mut status).await;
    let parts = &written.parts;
    assert!(parts.len() >= 2, "{} parts", parts.len());
    for (k, part) in parts.iter().enumerate() {
        let place = part.writing.as_ref().unwrap();
        assert_eq!(place.part, k);
        assert_eq!(place.parts, parts.len());
    }
    tokio::time::sleep(Duration::from_millis(200)).await;
    check_written(&written, &pen_trace(&mut pen));

    // A writing that reaches off the arm's reach is refused whole, naming the character.
    status.drain();
    let far = serde_json::json!({"text": "口人\n人口\n口人\n人口", "dt": 0.0001, "duration": 0.4,
        "robot": "baxter-left",
        "layout": {"origin": [0.0, 0.12], "box": 0.025, "line_height": 0.6}});
    let refused = world.quill().write(&far).await.unwrap();
    assert_eq!(refused.status, 202);
    let seen = status
        .until_state(&["rejected"], Duration::from_secs(60))
        .await;
    let reason = seen.last().unwrap()["reason"].as_str().unwrap().to_string();
    assert!(reason.contains("character"), "{reason}");
    tokio::time::sleep(Duration::from_millis(500)).await;
    let stored = world.quill().writing(&refused.body.writing).await.unwrap();
    assert_eq!(stored.state, WritingState::Rejected, "{stored:?}");
    assert!(
        status
            .values()
            .iter()
            .all(|s| s["state"] != "accepted" && s["state"] != "executing"),
        "a part of a refused writing moved"
    );
    world.stop().await;
}
