//! Writings: a text composed from the learned characters (`lfd::writing`), sent to a robot
//! as one trajectory (or, when it is longer than one trajectory may hold, as consecutive
//! parts the bridge checks together and writes back to back), and where the robot stands in
//! it.

use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;
use std::sync::atomic::Ordering;

use axum::Json;
use axum::extract::{Path, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use lfd::Skill;
use lfd::writing::{PlacedCharacter, Timing, WritingError};
use quill_wire::api::{
    CharacterPlace, Composed, CreateWriting, PartStatus, WritingState, WritingStatus,
};
use quill_wire::{CharacterBox, WritingPart};

use super::request::{JsonBody, bus_or_conflict, check_robot_field};
use super::skills::latest_skill;
use crate::problem::{self, ApiError};
use crate::robots::{RolloutOutcome, Verdict};
use crate::state::{AppState, Shared};
use crate::writings::{SentPart, Writing};

/// The longest text one writing takes, in characters (line breaks and spaces included).
pub const MAX_TEXT_CHARS: usize = 2000;

/// A composed character as the API shows it, with the skill it was written with.
fn character_place(placed: &PlacedCharacter, skills: &[(char, String)]) -> CharacterPlace {
    CharacterPlace {
        placed: placed.clone(),
        skill: skills
            .iter()
            .find(|(g, _)| *g == placed.glyph)
            .map(|(_, s)| s.clone())
            .unwrap_or_default(),
    }
}

/// The skill each glyph of `text` is written with: the one `named` gives it, else the latest
/// learned skill that writes it. Every glyph without one is listed in a single 422.
async fn skills_for(
    state: &AppState,
    text: &str,
    named: &BTreeMap<String, String>,
) -> Result<Vec<(char, String, Arc<Skill>)>, ApiError> {
    let mut named_by_glyph: HashMap<char, &str> = HashMap::new();
    for (glyph, skill) in named {
        let mut chars = glyph.chars();
        match (chars.next(), chars.next()) {
            (Some(g), None) if !g.is_whitespace() => {
                named_by_glyph.insert(g, skill.as_str());
            }
            _ => {
                return Err(ApiError::invalid(format!(
                    "`skills` key {glyph:?} must be one character of the text (not a space)"
                )));
            }
        }
    }
    let mut glyphs: Vec<char> = Vec::new();
    for glyph in text.chars().filter(|c| !c.is_whitespace()) {
        if !glyphs.contains(&glyph) {
            glyphs.push(glyph);
        }
    }
    let mut found = Vec::with_capacity(glyphs.len());
    let mut missing = Vec::new();
    for glyph in glyphs {
        let id = match named_by_glyph.get(&glyph) {
            Some(id) => {
                // A storage failure stays a 503; only a skill that is not there is the
                // request's fault.
                if state.store.get_skill(id).await?.is_none() {
                    return Err(ApiError::invalid(format!(
                        "`skills` names skill `{id}` for {glyph:?}, and there is no such skill"
                    )));
                }
                state
                    .store
                    .latest_model_id(id)
                    .await?
                    .map(|_| id.to_string())
            }
            None => {
                state
                    .store
                    .latest_learned_skill_with_glyph(&glyph.to_string())
                    .await?
            }
        };
        match id {
            Some(id) => found.push((glyph, id)),
            None => missing.push(glyph),
        }
    }
    if !missing.is_empty() {
        return Err(ApiError::missing_glyphs(
            &missing,
            WritingError::MissingGlyphs(missing.clone()).to_string(),
        ));
    }
    let mut out = Vec::with_capacity(found.len());
    for (glyph, id) in found {
        let skill = latest_skill(state, &id).await?;
        out.push((glyph, id, skill));
    }
    Ok(out)
}

/// Write a text
#[utoipa::path(post, path = "/v1/writings", tag = "writings", request_body = CreateWriting,
    responses((status = 200, description = "The text composed from the learned characters: its parts and where each character went", body = Composed),
              (status = 202, description = "Sent to `robot`, with `Location: /v1/writings/{writing}`, where the robot's progress through it can be read", body = Composed),
              (status = 404, description = "Not found", body = problem::Problem),
              (status = 409, description = "Zenoh is off, so no robot can be reached", body = problem::Problem),
              (status = 422, description = "Invalid content; a text with characters that have no learned skill lists every one in `missing_glyphs`", body = problem::Problem),
              (status = 503, description = "Unavailable", body = problem::Problem)))]
pub(crate) async fn create_writing(
    State(state): Shared,
    JsonBody(request): JsonBody<CreateWriting>,
) -> Result<Response, ApiError> {
    let length = request.text.chars().count();
    if !(1..=MAX_TEXT_CHARS).contains(&length) {
        return Err(ApiError::invalid(format!(
            "`text` has {length} characters; a writing takes 1 to {MAX_TEXT_CHARS}"
        )));
    }
    check_robot_field(request.robot.as_deref())?;
    if request.robot.is_some() {
        bus_or_conflict(
            &state,
            "the writing cannot reach a robot; leave `robot` out for the trajectories alone",
        )?;
    }
    let skills = skills_for(&state, &request.text, &request.skills).await?;
    let timing = Timing {
        duration: request.duration,
        dt: request.dt,
    };
    let text = request.text.clone();
    let layout = request.layout.clone();
    let by_glyph: Vec<(char, Arc<Skill>)> =
        skills.iter().map(|(g, _, s)| (*g, Arc::clone(s))).collect();
    // Up to 2000 rollouts of about a millisecond each: off the async workers.
    let composed = tokio::task::spawn_blocking(move || {
        lfd::writing::compose(
            &text,
            &layout,
            |glyph| {
                by_glyph
                    .iter()
                    .find(|(g, _)| *g == glyph)
                    .map(|(_, s)| s.as_ref())
            },
            timing,
        )
    })
    .await
    .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?
    .map_err(|e| match &e {
        WritingError::MissingGlyphs(missing) => ApiError::missing_glyphs(missing, e.to_string()),
        _ => ApiError::invalid(e.to_string()),
    })?;
    if composed.parts.len() > quill_wire::MAX_WRITING_PARTS {
        return Err(ApiError::invalid(format!(
            "the text needs {} trajectories, over the limit of {}: write it in several requests, or raise `dt`",
            composed.parts.len(),
            quill_wire::MAX_WRITING_PARTS
        )));
    }
    let id = crate::store::new_id();
    let count = composed.parts.len();
    let mut parts = composed.parts;
    for (k, part) in parts.iter_mut().enumerate() {
        part.rollout = crate::store::new_id();
        part.writing = Some(WritingPart {
            writing: id.clone(),
            part: k,
            parts: count,
            characters: composed
                .characters
                .iter()
                .filter(|c| c.part == k)
                .map(|c| CharacterBox {
                    glyph: c.glyph.to_string(),
                    index: c.index,
                    box_min: c.box_min,
                    box_max: c.box_max,
                })
                .collect(),
        });
    }
    let glyph_skills: Vec<(char, String)> =
        skills.iter().map(|(g, s, _)| (*g, s.clone())).collect();
    let writing = Writing {
        id: id.clone(),
        text: request.text.clone(),
        robot: request.robot.clone(),
        created_ms: crate::store::now_ms(),
        parts: parts
            .iter()
            .map(|p| SentPart {
                rollout: p.rollout.clone(),
                samples: p.t.len(),
                duration_s: p.duration_s(),
            })
            .collect(),
        characters: composed.characters,
        skills: glyph_skills,
    };
    let characters = writing
        .characters
        .iter()
        .map(|c| character_place(c, &writing.skills))
        .collect();
    state.writings.insert(writing);
    state.rollouts.fetch_add(count as u64, Ordering::Relaxed);
    if let (Some(robot), Some(bus)) = (&request.robot, state.bus.get()) {
        // In order, each noted before it is published, so that the bridge's answer always
        // finds it; the bridge waits for every part before the first moves.
        for part in &parts {
            state
                .robots
                .sent(robot, &part.rollout, crate::store::now_ms());
            let body = serde_json::to_string(part)
                .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()))?;
            bus.publish_trajectory(robot, &body).await.map_err(|e| {
                ApiError::new(
                    StatusCode::SERVICE_UNAVAILABLE,
                    format!("the writing was composed but could not be published: {e}"),
                )
            })?;
        }
    }
    let response = Composed {
        writing: id.clone(),
        parts,
        characters,
    };
    Ok(match &request.robot {
        Some(_) => (
            StatusCode::ACCEPTED,
            [(header::LOCATION, format!("/v1/writings/{id}"))],
            Json(response),
        )
            .into_response(),
        None => Json(response).into_response(),
    })
}

fn state_of(parts: &[PartStatus], robot: bool) -> (WritingState, Option<usize>) {
    use quill_wire::BridgeState;
    if !robot {
        return (WritingState::Composed, None);
    }
    let outcomes: Vec<Option<&RolloutOutcome>> = parts.iter().map(|p| p.outcome.as_ref()).collect();
    if outcomes
        .iter()
        .any(|o| o.is_some_and(|o| o.verdict == Verdict::Rejected))
    {
        return (WritingState::Rejected, None);
    }
    if outcomes
        .iter()
        .any(|o| o.is_some_and(|o| o.state == Some(BridgeState::Stopped)))
    {
        return (WritingState::Stopped, None);
    }
    let done = |o: &Option<&RolloutOutcome>| o.is_some_and(|o| o.state == Some(BridgeState::Done));
    if outcomes.iter().all(done) {
        return (WritingState::Done, None);
    }
    let first_open = outcomes.iter().position(|o| !done(o));
    match first_open.and_then(|k| outcomes[k]) {
        Some(o)
            if matches!(
                o.state,
                Some(BridgeState::Executing | BridgeState::Accepted)
            ) =>
        {
            (WritingState::Writing, first_open)
        }
        _ if first_open.is_some_and(|k| k > 0) => (WritingState::Writing, first_open),
        _ => (WritingState::Pending, None),
    }
}

/// A writing and the robot's progress through it
#[utoipa::path(get, path = "/v1/writings/{writing}", tag = "writings", params(("writing" = String, Path, description = "writing id")),
    responses((status = 200, description = "The writing, which part the robot is writing, and the bridge's outcome for each part", body = WritingStatus),
              (status = 404, description = "Not found (or forgotten: the latest 1024 writings are kept)", body = problem::Problem)))]
pub(crate) async fn get_writing(
    State(state): Shared,
    Path(id): Path<String>,
) -> Result<Json<WritingStatus>, ApiError> {
    let writing = ApiError::found(state.writings.get(&id), "writing", &id)?;
    let parts: Vec<PartStatus> = writing
        .parts
        .iter()
        .map(|part| PartStatus {
            rollout: part.rollout.clone(),
            samples: part.samples,
            duration_s: part.duration_s,
            outcome: writing
                .robot
                .as_ref()
                .and_then(|robot| state.robots.outcome(robot, &part.rollout)),
        })
        .collect();
    let (writing_state, writing_part) = state_of(&parts, writing.robot.is_some());
    Ok(Json(WritingStatus {
        writing: writing.id.clone(),
        text: writing.text.clone(),
        robot: writing.robot.clone(),
        created_ms: writing.created_ms,
        state: writing_state,
        writing_part,
        characters: writing
            .characters
            .iter()
            .map(|c| character_place(c, &writing.skills))
            .collect(),
        parts,
    }))
}
