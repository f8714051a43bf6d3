//! Sets at the scale the defaults admit, over real HTTP against a real SQLite file: 100
//! demonstrations of 永 (110,000 samples, 4 MB of JSON) go up in one request and in 100,
//! are learned from, and the upload and skill limits refuse what lies beyond them with 413s
//! that name the limit, keeping what was stored. (The time from submission to `succeeded`
//! is measured by `bench/scale.sh`, not here.)

use crate::common::problem_of;

use crate::common::{Harness, assert_problem, data, get, post};
use serde_json::{Value, json};

/// `count` demonstrations of 永: the shipped 7, each repeated with its pen moved by a few
/// tenths of a millimetre per copy (as many people writing the same character would).
fn demos_of_yong(count: usize) -> Vec<Value> {
    let set: Value = serde_json::from_str(&data("u6c38_n7.json")).unwrap();
    let shipped = set["demos"].as_array().unwrap();
    (0..count)
        .map(|i| {
            let mut demo = shipped[i % shipped.len()].clone();
            let shift = 2e-4 * (i / shipped.len()) as f64;
            for stroke in demo["strokes"].as_array_mut().unwrap() {
                for point in stroke["xy"].as_array_mut().unwrap() {
                    let x = point[0].as_f64().unwrap();
                    point[0] = json!(x + shift);
                }
            }
            json!({"strokes": demo["strokes"]})
        })
        .collect()
}

/// `demo` recorded twice as densely: a sample midway between every two.
fn denser(demo: &Value) -> Value {
    let mut demo = demo.clone();
    for stroke in demo["strokes"].as_array_mut().unwrap() {
        let t: Vec<f64> = stroke["t"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let xy: Vec<[f64; 2]> = stroke["xy"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
            .collect();
        let (mut dense_t, mut dense_xy) = (vec![t[0]], vec![json!(xy[0])]);
        for i in 1..t.len() {
            let mid = [
                0.5 * (xy[i - 1][0] + xy[i][0]),
                0.5 * (xy[i - 1][1] + xy[i][1]),
            ];
            dense_t.extend([0.5 * (t[i - 1] + t[i]), t[i]]);
            dense_xy.extend([json!(mid), json!(xy[i])]);
        }
        stroke["t"] = json!(dense_t);
        stroke["xy"] = json!(dense_xy);
    }
    demo
}

fn upload_body(demos: &[Value]) -> String {
    json!({"name": "永", "demos": demos}).to_string()
}

async fn new_skill(h: &Harness) -> String {
    let (status, skill) = post(&h.client, &h.url("/v1/skills"), r#"{"name": "永 ×100"}"#).await;
    assert_eq!(status, 201, "{skill}");
    crate::common::typed::<quill_wire::api::Skill>(&skill).id
}

async fn stored_demos(h: &Harness, id: &str) -> usize {
    let (status, listed) = get(&h.client, &h.url(&format!("/v1/skills/{id}/demos"))).await;
    assert_eq!(status, 200, "{listed}");
    listed.as_array().unwrap().len()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_hundred_demos_in_one_request_are_stored_and_learned_from() {
    let h = Harness::start("scale-one").await;
    let id = new_skill(&h).await;
    let demos = demos_of_yong(100);
    let body = upload_body(&demos);
    assert!(
        body.len() > 2 << 20,
        "a realistic body: {} bytes",
        body.len()
    );
    let url = h.url(&format!("/v1/skills/{id}/demos"));
    let (status, created) = post(&h.client, &url, &body).await;
    assert_eq!(status, 201, "{created}");
    assert_eq!(stored_demos(&h, &id).await, 100);

    h.api.learn(&id, "{}").await;
    let model = lfd::Skill::from_json(&h.quill.model(&id).await.unwrap()).unwrap();
    assert_eq!(
        model.selection.used.len(),
        100,
        "one motion: every demo used: {:?}",
        model.selection
    );
    assert_eq!(model.stats.demos, 100);
    h.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_hundred_requests_of_one_demo_fill_a_skill_up_to_its_limits() {
    let h = Harness::start("scale-many").await;
    let id = new_skill(&h).await;
    let url = h.url(&format!("/v1/skills/{id}/demos"));
    let demos = demos_of_yong(200);
    for (i, demo) in demos[..100].iter().enumerate() {
        let (status, body) = post(&h.client, &url, &demo.to_string()).await;
        assert_eq!(status, 201, "upload {i}: {body}");
    }
    assert_eq!(stored_demos(&h, &id).await, 100);

    // A hundred and one more would make 201 demos.
    assert_problem(
        &post(&h.client, &url, &upload_body(&demos[99..])).await,
        413,
        "max_demos_per_skill",
    );
    // The second hundred in one request brings the skill to its 200 demos ...
    let (status, body) = post(&h.client, &url, &upload_body(&demos[100..])).await;
    assert_eq!(status, 201, "{body}");
    assert_eq!(stored_demos(&h, &id).await, 200);
    // ... and one more is refused, naming the limit.
    assert_problem(
        &post(&h.client, &url, &demos[0].to_string()).await,
        413,
        "max_demos_per_skill",
    );
    // 120 demos recorded twice as densely are 205,000 samples, over one upload's 200,000:
    // refused, saying so and how to send them.
    let dense: Vec<Value> = demos[..120].iter().map(denser).collect();
    let fresh = new_skill(&h).await;
    let fresh_url = h.url(&format!("/v1/skills/{fresh}/demos"));
    let refused = post(&h.client, &fresh_url, &upload_body(&dense)).await;
    assert_problem(&refused, 413, "max_samples_per_upload");
    assert_problem(&refused, 413, "several uploads");
    // In two uploads they go up.
    for half in dense.chunks(60) {
        let (status, body) = post(&h.client, &fresh_url, &upload_body(half)).await;
        assert_eq!(status, 201, "{body}");
    }
    assert_eq!(stored_demos(&h, &fresh).await, 120);
    // A body over 16 MiB is refused before it is read.
    let huge = format!("{}{}", upload_body(&demos[..1]), " ".repeat(16 << 20));
    assert_problem(&post(&h.client, &url, &huge).await, 413, "max_body_bytes");
    // A broken demo among many is a 422 that says where.
    let mut broken = demos[..100].to_vec();
    broken[57]["strokes"][2]["t"][3] = json!(-1.0);
    let other = new_skill(&h).await;
    let (status, body) = post(
        &h.client,
        &h.url(&format!("/v1/skills/{other}/demos")),
        &upload_body(&broken),
    )
    .await;
    assert_eq!(status, 422, "{body}");
    assert!(problem_of(&body).detail.contains("demos[57]"), "{body}");
    assert_eq!(stored_demos(&h, &other).await, 0);
    // Nothing refused was stored, nothing stored was lost.
    assert_eq!(stored_demos(&h, &id).await, 200);
    h.stop().await;
}
