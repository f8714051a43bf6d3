//! Skills: create, list, read, delete; the latest learned model; rollouts.

use std::sync::Arc;
use std::sync::atomic::Ordering;

use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use lfd::Skill;
use quill_wire::rollout::RolloutRequest;
use serde::Deserialize;

use super::request::{JsonBody, StoredSkill, bus_or_conflict, check_robot_field};
use crate::problem::{self, ApiError};
use crate::sent::SentRollout;
use crate::state::AppState;
use crate::state::Shared;
use quill_wire::api::{self, CreateSkill, UpdateSkill};

/// Create a skill
#[utoipa::path(post, path = "/v1/skills", tag = "skills", request_body = CreateSkill,
    responses((status = 201, description = "Created", body = api::Skill),
              (status = 400, description = "The request cannot be read", body = problem::Problem), (status = 415, description = "Unsupported content type", body = problem::Problem), (status = 422, description = "Invalid content", body = problem::Problem)))]
pub(crate) async fn create_skill(
    State(state): Shared,
    JsonBody(request): JsonBody<CreateSkill>,
) -> Result<Response, ApiError> {
    if request.config.as_ref().is_some_and(|c| !c.is_object()) {
        return Err(ApiError::invalid(
            "`config` must be a JSON object of learning settings",
        ));
    }
    let name = request.name.trim();
    if name.is_empty() || name.chars().count() > 200 {
        return Err(ApiError::invalid("`name` must have 1 to 200 characters"));
    }
    let glyph = request.glyph.as_deref().map(str::trim);
    if let Some(glyph) = glyph
        && !is_glyph(glyph)
    {
        return Err(ApiError::invalid(
            "`glyph` must have 1 to 16 characters (the character the skill writes, like \"永\"), none of them a control character",
        ));
    }
    let config = lfd::CheckedConfig::default()
        .with_overrides(request.config.as_ref().unwrap_or(&serde_json::json!({})))
        .map_err(|e| ApiError::invalid(e.to_string()))?;
    let skill = state.store.create_skill(name, glyph, &config).await?;
    let location = format!("/v1/skills/{}", skill.id);
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        Json(api::Skill::from(skill)),
    )
        .into_response())
}

/// Whether `glyph` can name what a skill writes: 1 to 16 characters, no control character.
pub(crate) fn is_glyph(glyph: &str) -> bool {
    let count = glyph.chars().count();
    (1..=16).contains(&count) && !glyph.chars().any(char::is_control)
}

/// `?glyph=永` on the skills list.
#[derive(Debug, Deserialize, utoipa::IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub(crate) struct SkillFilter {
    /// Only the skills that write this glyph.
    glyph: Option<String>,
}

/// List skills
#[utoipa::path(get, path = "/v1/skills", tag = "skills", params(SkillFilter),
    responses((status = 200, description = "The skills, oldest first (with `glyph`, only those that write it)", body = Vec<api::Skill>),
              (status = 422, description = "Invalid content", body = problem::Problem)))]
pub(crate) async fn list_skills(
    State(state): Shared,
    filter: Result<axum::extract::Query<SkillFilter>, axum::extract::rejection::QueryRejection>,
) -> Result<Response, ApiError> {
    let axum::extract::Query(filter) = filter.map_err(|e| {
        ApiError::invalid(format!("{}; the only parameter is `glyph`", e.body_text()))
    })?;
    let mut skills = state.store.list_skills().await?;
    if let Some(glyph) = &filter.glyph {
        skills.retain(|s| s.glyph.as_deref() == Some(glyph.as_str()));
    }
    Ok(Json(skills.into_iter().map(api::Skill::from).collect::<Vec<_>>()).into_response())
}

/// A skill
#[utoipa::path(get, path = "/v1/skills/{id}", tag = "skills", params(("id" = String, Path, description = "skill id")),
    responses((status = 200, description = "OK", body = api::Skill), (status = 404, description = "Not found", body = problem::Problem)))]
pub(crate) async fn get_skill(StoredSkill(skill): StoredSkill) -> Json<api::Skill> {
    Json(api::Skill::from(skill))
}

/// Set the glyph a skill writes
#[utoipa::path(patch, path = "/v1/skills/{id}", tag = "skills", params(("id" = String, Path, description = "skill id")), request_body = UpdateSkill,
    responses((status = 200, description = "The skill as it now is", body = api::Skill),
              (status = 400, description = "The request cannot be read", body = problem::Problem), (status = 404, description = "Not found", body = problem::Problem), (status = 415, description = "Unsupported content type", body = problem::Problem), (status = 422, description = "Invalid content", body = problem::Problem)))]
pub(crate) async fn update_skill(
    State(state): Shared,
    Path(id): Path<String>,
    JsonBody(request): JsonBody<UpdateSkill>,
) -> Result<Response, ApiError> {
    let glyph = request.glyph.as_deref().map(str::trim);
    if let Some(glyph) = glyph
        && !is_glyph(glyph)
    {
        return Err(ApiError::invalid(
            "`glyph` must have 1 to 16 characters (the character the skill writes, like \"永\"), none of them a control character; null clears it",
        ));
    }
    let skill = state.store.set_skill_glyph(&id, glyph).await?;
    Ok(Json(api::Skill::from(ApiError::found(skill, "skill", &id)?)).into_response())
}

/// Delete a skill
#[utoipa::path(delete, path = "/v1/skills/{id}", tag = "skills", params(("id" = String, Path, description = "skill id")),
    responses((status = 204, description = "Deleted with its demos, jobs and models"), (status = 404, description = "Not found", body = problem::Problem)))]
pub(crate) async fn delete_skill(
    State(state): Shared,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    if let Ok(mut cache) = state.models.lock() {
        cache.remove(&id);
    }
    if state.store.delete_skill(&id).await? {
        Ok(StatusCode::NO_CONTENT.into_response())
    } else {
        Err(ApiError::not_found("skill", &id))
    }
}

/// The learned skill
#[utoipa::path(get, path = "/v1/skills/{id}/model", tag = "skills", params(("id" = String, Path, description = "skill id")),
    responses((status = 200, description = "The latest learned skill (quill.skill/1); `Link` names the job that learned it (`rel=\"job\"`) and its rerun recording (`rel=\"recording\"`)", body = Object,
                headers(("Link" = String, description = "`</v1/jobs/JOB>; rel=\"job\", </v1/jobs/JOB/recording>; rel=\"recording\"`"))), (status = 404, description = "Not found", body = problem::Problem),
              (status = 409, description = "The skill has no learned model yet", body = problem::Problem)))]
pub(crate) async fn get_model(
    State(state): Shared,
    StoredSkill(skill): StoredSkill,
) -> Result<Response, ApiError> {
    let id = skill.id;
    // 409 like a rollout of such a skill: the skill exists, its state does not allow this yet.
    let model = state.store.latest_model(&id).await?.ok_or_else(|| {
        ApiError::new(
            StatusCode::CONFLICT,
            "the skill has no learned model yet; start a job",
        )
    })?;
    let mut response = ([(header::CONTENT_TYPE, "application/json")], model).into_response();
    // Where the model came from, so that a client that did not start the job (a page loaded
    // later) can still fetch its recording. A model and its job are written together, but a
    // job deleted in between only loses the link.
    if let Some(job) = state.store.latest_model_job(&id).await?
        && let Ok(link) = header::HeaderValue::from_str(&format!(
            "</v1/jobs/{job}>; rel=\"job\", </v1/jobs/{job}/recording>; rel=\"recording\""
        ))
    {
        response.headers_mut().insert(header::LINK, link);
    }
    Ok(response)
}

/// Roll the skill out, or send it to a robot
#[utoipa::path(post, path = "/v1/skills/{id}/rollouts", tag = "skills", params(("id" = String, Path, description = "skill id")),
    request_body = RolloutRequest,
    responses((status = 200, description = "The trajectory (quill.trajectory/1), also published on Zenoh", body = Object),
              (status = 202, description = "Sent to `robot`: the trajectory, with `Location: /v1/robots/{robot}/rollouts/{rollout}`, where the bridge's verdict (`accepted` with its report, or `rejected` with its reason) can be read, or waited for with `?wait=S`. With `continue`: the continuation of that running rollout, sent to its robot under the same id (the bridge reports `adjusted` or `adjust_refused`)", body = Object),
              (status = 404, description = "Not found", body = problem::Problem), (status = 409, description = "Conflicts with the stored state", body = problem::Problem), (status = 422, description = "Invalid content", body = problem::Problem), (status = 503, description = "Unavailable", body = problem::Problem)))]
pub(crate) async fn rollout(
    State(state): Shared,
    StoredSkill(stored): StoredSkill,
    JsonBody(request): JsonBody<RolloutRequest>,
) -> Result<Response, ApiError> {
    check_robot_field(request.robot.as_deref())?;
    let id = stored.id;
    if let Some(continuation) = request.continue_from.clone() {
        return continue_rollout(&state, &id, continuation, request).await;
    }
    // Before any work: a rollout for a robot that no bus can reach is not computed (nor
    // counted) at all.
    if request.robot.is_some() {
        bus_or_conflict(
            &state,
            "the rollout cannot reach a robot; leave `robot` out for the trajectory alone",
        )?;
    }
    let skill = latest_skill(&state, &id).await?;
    // A rollout is a millisecond of arithmetic (bounded by MAX_ROLLOUT_SAMPLES): cheaper on
    // this worker than a hop to the blocking pool.
    let mut trajectory = skill
        .rollout(&request)
        .map_err(|e| ApiError::invalid(e.to_string()))?;
    trajectory.skill = id.clone();
    trajectory.rollout = crate::store::new_id();
    state.rollouts.fetch_add(1, Ordering::Relaxed);
    let body = serde_json::to_string(&trajectory)
        .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?;
    let bus = state.bus.get();
    if let Some(robot) = &request.robot {
        // Noted before it is published, so that the bridge's answer always finds it.
        state
            .robots
            .sent(robot, &trajectory.rollout, crate::store::now_ms());
        state.sent.insert(
            &trajectory.rollout,
            SentRollout {
                skill_id: id.clone(),
                skill: Arc::clone(&skill),
                robot: robot.clone(),
                request: RolloutRequest {
                    robot: None,
                    ..request.clone()
                },
                changes: Vec::new(),
            },
        );
    }
    if let Some(bus) = bus
        && let Err(e) = bus
            .publish_rollout(&id, request.robot.as_deref(), &body)
            .await
    {
        return Err(ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!("the rollout was computed but could not be published: {e}"),
        ));
    }
    match &request.robot {
        // The robot's verdict comes later: 202, and where to read it.
        Some(robot) => Ok(sent_to_robot(robot, &trajectory.rollout, body)),
        None => Ok(([(header::CONTENT_TYPE, "application/json")], body).into_response()),
    }
}

/// `continue: {rollout, t}`: the running rollout rolled on from its state at `t` under the
/// request's goals (or origin, scale, rotation), sent to its robot as a replacement under the
/// same rollout id, which the bridge splices in (`adjusted`, or `adjust_refused` with the
/// reason, in the rollout's status events).
async fn continue_rollout(
    state: &AppState,
    id: &str,
    continuation: quill_wire::rollout::Continuation,
    request: RolloutRequest,
) -> Result<Response, ApiError> {
    // 422, not 404: the skill in the path exists; what is wrong is the body's rollout.
    let sent = state.sent.get(&continuation.rollout).ok_or_else(|| {
        ApiError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            format!(
                "rollout {:?} was not sent to a robot by this server, or is forgotten (it \
                 remembers the latest {} since it started)",
                continuation.rollout,
                crate::sent::MAX_SENT
            ),
        )
    })?;
    if sent.skill_id != id {
        return Err(ApiError::invalid(format!(
            "rollout {} is of skill {}, not {id}",
            continuation.rollout, sent.skill_id
        )));
    }
    if let Some(robot) = &request.robot
        && *robot != sent.robot
    {
        return Err(ApiError::invalid(format!(
            "rollout {} runs on {}, not {robot}; leave `robot` out",
            continuation.rollout, sent.robot
        )));
    }
    let bus = bus_or_conflict(state, "a continuation cannot reach the robot")?;
    let change = RolloutRequest {
        robot: None,
        continue_from: None,
        ..request
    };
    let mut changes = sent.changes.clone();
    changes.push((continuation.t, change.clone()));
    let mut trajectory = sent
        .skill
        .continue_rollout(&sent.request, &changes)
        .map_err(|e| ApiError::invalid(e.to_string()))?;
    trajectory.skill = id.to_string();
    trajectory.rollout.clone_from(&continuation.rollout);
    if let Some(continues) = trajectory.continues.as_mut() {
        continues.rollout.clone_from(&continuation.rollout);
    }
    state.rollouts.fetch_add(1, Ordering::Relaxed);
    let body = serde_json::to_string(&trajectory)
        .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?;
    // Noted as sent: a later continuation rolls on from this one.
    state
        .sent
        .changed(&continuation.rollout, continuation.t, change);
    bus.publish_rollout(id, Some(&sent.robot), &body)
        .await
        .map_err(|e| {
            ApiError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                format!("the continuation was computed but could not be published: {e}"),
            )
        })?;
    Ok(sent_to_robot(&sent.robot, &continuation.rollout, body))
}

/// 202 with the trajectory `body` sent to `robot` as `rollout`, and where the robot's verdict
/// is read.
fn sent_to_robot(robot: &str, rollout: &str, body: String) -> Response {
    (
        StatusCode::ACCEPTED,
        [
            (header::CONTENT_TYPE, "application/json".to_string()),
            (
                header::LOCATION,
                format!("/v1/robots/{robot}/rollouts/{rollout}"),
            ),
        ],
        body,
    )
        .into_response()
}

/// The latest learned skill of `id`, parsed (cached per model).
pub(crate) async fn latest_skill(state: &AppState, id: &str) -> Result<Arc<Skill>, ApiError> {
    let model_id = state.store.latest_model_id(id).await?.ok_or_else(|| {
        ApiError::new(
            StatusCode::CONFLICT,
            "the skill has no learned model yet; start a job",
        )
    })?;
    if let Ok(cache) = state.models.lock()
        && let Some((cached, skill)) = cache.get(id)
        && *cached == model_id
    {
        return Ok(Arc::clone(skill));
    }
    let body = state
        .store
        .model_body(&model_id)
        .await?
        .ok_or_else(|| ApiError::new(StatusCode::CONFLICT, "the model was just deleted"))?;
    let skill = Arc::new(Skill::from_json(&body).map_err(|e| {
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            format!("stored model: {e}"),
        )
    })?);
    if let Ok(mut cache) = state.models.lock() {
        cache.insert(id.to_string(), (model_id, Arc::clone(&skill)));
    }
    Ok(skill)
}
