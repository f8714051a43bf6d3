//! Demo selection through the server: a mixed set (LASA's Multi_Models_2, two motions) is
//! learned from its larger motion and the job, its events and the model say what was set
//! aside; demonstrations that are all different fail the job with a 422 problem naming the
//! groups.

use quill_wire::JobState;
use quill_wire::api::Job;

use std::time::Duration;

use crate::common::{Harness, skill_with_demos, wait_for_job};
use futures_util::StreamExt;
use reqwest::Method;

/// Starts a job with `overrides` and returns its final state and the text of its events.
async fn run_job(h: &Harness, skill: &str, overrides: &str) -> (Job, String) {
    let id = crate::common::submit_job(h, skill, overrides).await;
    let done = wait_for_job(&h.quill, &id, Duration::from_secs(60)).await;
    // The events of an ended job: its final state, with what the job's record keeps.
    let events = h.send(Method::GET, &format!("/v1/jobs/{id}/events")).await;
    let mut stream = events.bytes_stream();
    let mut text = String::new();
    let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
    while let Ok(Some(chunk)) = tokio::time::timeout_at(deadline, stream.next()).await {
        text += &String::from_utf8_lossy(&chunk.unwrap());
    }
    (done, text)
}

/// The selection a succeeded job learned from, as the skill's own type.
fn selection_of(job: &Job) -> lfd::Selection {
    let selection = job
        .progress
        .selection
        .clone()
        .expect("a succeeded job has a selection");
    serde_json::from_value(selection).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_mixed_set_is_learned_from_its_larger_motion() {
    let h = Harness::start("selection").await;
    let skill = skill_with_demos(&h.quill, "lasa_multi_models_2.json").await;
    let (done, events) = run_job(&h, &skill, "{}").await;
    assert_eq!(done.state, JobState::Succeeded, "{done:?}");
    let selection = selection_of(&done);
    assert_eq!(selection.used, [0, 1, 2, 3], "{done:?}");
    assert_eq!(selection.groups, [vec![0, 1, 2, 3], vec![4, 5, 6]]);
    let excluded = &selection.excluded;
    assert_eq!(excluded.len(), 3);
    assert!(
        excluded
            .iter()
            .all(|e| e.reason == lfd::input::selection::ExclusionReason::OtherMotion)
    );
    assert!(events.contains("\"selection\""), "events: {events}");
    assert!(events.contains("\"other_motion\""), "events: {events}");

    let model = lfd::Skill::from_json(&h.quill.model(&skill).await.unwrap()).unwrap();
    assert_eq!(model.selection, selection);
    assert_eq!(model.stats.demos, 4);

    // `all` learns every demonstration, as the paper does.
    let (done, _) = run_job(&h, &skill, r#"{"selection": "all"}"#).await;
    assert_eq!(done.state, JobState::Succeeded, "{done:?}");
    assert_eq!(selection_of(&done).used, [0, 1, 2, 3, 4, 5, 6]);
    // `refuse` fails, naming the groups.
    let (done, _) = run_job(&h, &skill, r#"{"selection": "refuse"}"#).await;
    assert_eq!(done.state, JobState::Failed, "{done:?}");
    let problem = done.progress.problem.as_ref().unwrap();
    assert_eq!(problem.status, 422);
    assert_eq!(problem.groups, [vec![0, 1, 2, 3], vec![4, 5, 6]]);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn demonstrations_that_all_differ_fail_with_a_422_problem() {
    let h = Harness::start("disagree").await;
    let file: serde_json::Value =
        serde_json::from_str(&crate::common::data("lasa_multi_models_2.json")).unwrap();
    // One drawing of each motion.
    let two = serde_json::json!({"demos": [file["demos"][0], file["demos"][5]]});
    let skill = h
        .quill
        .create_skill(&quill_wire::api::CreateSkill {
            name: "two motions".into(),
            ..Default::default()
        })
        .await
        .unwrap();
    let id = skill.id.as_str();
    h.quill.upload_demos(id, &two.to_string()).await.unwrap();
    let (done, events) = run_job(&h, id, "{}").await;
    assert_eq!(done.state, JobState::Failed, "{done:?}");
    let problem = done.progress.problem.as_ref().unwrap();
    assert_eq!(problem.status, 422, "{done:?}");
    assert_eq!(problem.title, "The demonstrations disagree");
    assert_eq!(problem.groups, [vec![0], vec![1]]);
    let error = done.error.as_deref().unwrap();
    assert!(error.contains("no two of the 2 demonstrations"), "{error}");
    assert!(events.contains("\"status\":422"), "events: {events}");
    // Nothing was learned, and nothing stored was lost.
    let model = h.quill.model(id).await;
    assert_eq!(model.unwrap_err().status(), Some(409));
    assert_eq!(h.quill.demos(id).await.unwrap().len(), 2);
}
