//! The OpenAPI document: generated from the handlers, completed with what every route
//! shares (problem responses, links between operations), and with bearer security declared
//! exactly when the server has tokens.

use utoipa::OpenApi;

/// The OpenAPI 3.1 document of this API, generated from the handlers. Its schemas are
/// collected from the types the handlers' bodies and responses name (and the types those
/// contain), so that no list here can fall out of step with them.
#[derive(utoipa::OpenApi)]
#[openapi(
    info(
        title = "Quill skill server",
        description = "Learn robot skills from demonstrations and serve them."
    ),
    paths(
        super::skills::create_skill,
        super::skills::list_skills,
        super::skills::get_skill,
        super::skills::update_skill,
        super::skills::delete_skill,
        super::demos::add_demos,
        super::demos::list_demos,
        super::demos::get_demo,
        super::demos::delete_demo,
        super::jobs::start_job,
        super::jobs::get_job,
        super::jobs::cancel_job,
        super::jobs::job_events,
        super::jobs::job_recording,
        super::skills::get_model,
        super::skills::rollout,
        super::writings::create_writing,
        super::writings::get_writing,
        super::robots::list_robots,
        super::robots::get_robot,
        super::robots::get_rollout_outcome,
        super::robots::stop_robot,
        super::robots::adjust_robot,
        super::robots::robot_events,
        super::operations::health,
        super::operations::ready,
        super::operations::metrics,
        super::operations::openapi_json
    ),
    modifiers(&SharedResponses)
)]
pub struct ApiDoc;

/// Completes the generated OpenAPI document with what every route shares, so that the
/// document states every response the server can give (the API fuzzer checks exactly that):
/// errors are `application/problem+json`; a request body can be unreadable (400), too large
/// (413), of the wrong type (415) or invalid (422); the routes that use storage answer 503
/// when it fails. Bearer security is added by [`document`], which knows the server's tokens.
pub struct SharedResponses;

/// Operations whose body may be left out: an empty body means `{}` (all defaults).
const OPTIONAL_BODIES: &[&str] = &["start_job", "rollout"];

/// Operations that reach a robot over Zenoh by the name in their path (`RobotName`): 409
/// when Zenoh is off on the server, 422 when the name is not a robot's.
const TO_A_ROBOT: &[&str] = &["stop_robot", "adjust_robot", "robot_events"];

/// An OpenAPI link: from an operation's response (operation id, status) to the operation
/// that uses what it created, with that operation's parameters as runtime expressions.
type Link = (
    &'static str,
    &'static str,
    &'static str,
    &'static [(&'static str, &'static str)],
);

/// The links, so that a client or the API fuzzer can follow a created resource to the
/// routes that use it.
const LINKS: &[Link] = &[
    (
        "start_job",
        "202",
        "get_job",
        &[("job", "$response.body#/id")],
    ),
    (
        "start_job",
        "202",
        "cancel_job",
        &[("job", "$response.body#/id")],
    ),
    (
        "start_job",
        "202",
        "job_recording",
        &[("job", "$response.body#/id")],
    ),
    (
        "create_skill",
        "201",
        "get_skill",
        &[("id", "$response.body#/id")],
    ),
    (
        "create_skill",
        "201",
        "delete_skill",
        &[("id", "$response.body#/id")],
    ),
    (
        "create_skill",
        "201",
        "add_demos",
        &[("id", "$response.body#/id")],
    ),
    (
        "create_skill",
        "201",
        "list_demos",
        &[("id", "$response.body#/id")],
    ),
    (
        "create_skill",
        "201",
        "start_job",
        &[("id", "$response.body#/id")],
    ),
    (
        "create_skill",
        "201",
        "get_model",
        &[("id", "$response.body#/id")],
    ),
    (
        "create_skill",
        "201",
        "rollout",
        &[("id", "$response.body#/id")],
    ),
    (
        "list_robots",
        "200",
        "get_robot",
        &[("robot", "$response.body#/robots/0/robot")],
    ),
    (
        "list_robots",
        "200",
        "stop_robot",
        &[("robot", "$response.body#/robots/0/robot")],
    ),
    (
        "create_writing",
        "200",
        "get_writing",
        &[("writing", "$response.body#/writing")],
    ),
    (
        "create_writing",
        "202",
        "get_writing",
        &[("writing", "$response.body#/writing")],
    ),
    (
        "add_demos",
        "201",
        "get_demo",
        &[
            ("id", "$request.path.id"),
            ("demo", "$response.body#/demos/0"),
        ],
    ),
    (
        "add_demos",
        "201",
        "delete_demo",
        &[
            ("id", "$request.path.id"),
            ("demo", "$response.body#/demos/0"),
        ],
    ),
];

impl utoipa::Modify for SharedResponses {
    fn modify(&self, openapi: &mut utoipa::openapi::OpenApi) {
        for (path, operation) in operations(openapi) {
            let stored = !crate::auth::OPEN.contains(&path);
            complete_operation(operation, stored);
        }
    }
}

/// Every operation of `openapi` with its path.
fn operations(
    openapi: &mut utoipa::openapi::OpenApi,
) -> impl Iterator<Item = (&str, &mut utoipa::openapi::path::Operation)> {
    openapi.paths.paths.iter_mut().flat_map(|(path, item)| {
        [
            item.get.as_mut(),
            item.post.as_mut(),
            item.put.as_mut(),
            item.patch.as_mut(),
            item.delete.as_mut(),
        ]
        .into_iter()
        .flatten()
        .map(move |operation| (path.as_str(), operation))
    })
}

/// This API's document as the server serves it: bearer security is declared, with its 401
/// and 403 answers, only when the server has tokens; an open server's document requires
/// nothing, so that a generic client does not send, or a checker expect, what it ignores.
pub fn document(guarded: bool) -> utoipa::openapi::OpenApi {
    use utoipa::openapi::SecurityRequirement;
    use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};

    let mut openapi = ApiDoc::openapi();
    if !guarded {
        return openapi;
    }
    openapi
        .components
        .get_or_insert_with(Default::default)
        .add_security_scheme(
            "bearer",
            SecurityScheme::Http(HttpBuilder::new().scheme(HttpAuthScheme::Bearer).build()),
        );
    for (path, operation) in operations(&mut openapi) {
        if crate::auth::OPEN.contains(&path) {
            continue;
        }
        add_problems(
            operation,
            &[
                (
                    401,
                    "A bearer token is needed, or the one given is not valid",
                ),
                (403, "The token may only read"),
            ],
        );
        operation.security = Some(vec![SecurityRequirement::new(
            "bearer",
            Vec::<String>::new(),
        )]);
    }
    openapi
}

/// Completes one operation with what it shares with the others; `stored` operations read
/// or write storage and can answer 503.
fn complete_operation(operation: &mut utoipa::openapi::path::Operation, stored: bool) {
    use utoipa::openapi::RefOr;

    let id = operation.operation_id.clone().unwrap_or_default();
    if OPTIONAL_BODIES.contains(&id.as_str())
        && let Some(RefOr::T(body)) = operation.request_body.as_mut()
    {
        body.required = Some(utoipa::openapi::Required::False);
    }
    for (from, status, to, parameters) in LINKS {
        if *from != id {
            continue;
        }
        if let Some(RefOr::T(response)) = operation.responses.responses.get_mut(*status) {
            let mut link = utoipa::openapi::link::LinkBuilder::new().operation_id(*to);
            for (name, expression) in *parameters {
                link = link.parameter(*name, *expression);
            }
            response
                .links
                .insert((*to).to_string(), RefOr::T(link.build()));
        }
    }
    let mut shared: Vec<(u16, &str)> = Vec::new();
    if operation.request_body.is_some() {
        shared.extend([
            (400, "The request cannot be read"),
            (413, "The request body is over the server's limit"),
            (415, "Unsupported content type"),
            (422, "Invalid content"),
        ]);
    }
    if TO_A_ROBOT.contains(&id.as_str()) {
        shared.extend([
            (409, "Zenoh is off on this server (`--zenoh off`)"),
            (
                422,
                "The robot's name is not 1 to 64 letters, digits, `-` or `_`",
            ),
        ]);
    }
    if stored {
        shared.push((503, "Storage is unavailable"));
    }
    add_problems(operation, &shared);
    for (code, response) in operation.responses.responses.iter_mut() {
        if code.starts_with('2') {
            continue;
        }
        if let RefOr::T(response) = response
            && let Some(content) = response.content.shift_remove("application/json")
        {
            response
                .content
                .insert("application/problem+json".into(), content);
        }
    }
}

/// Adds problem responses (`application/problem+json`) for the statuses an operation does
/// not state yet.
fn add_problems(operation: &mut utoipa::openapi::path::Operation, problems: &[(u16, &str)]) {
    use utoipa::openapi::{RefOr, Response};

    for &(code, description) in problems {
        operation
            .responses
            .responses
            .entry(code.to_string())
            .or_insert_with(|| {
                let mut response = Response::new(description);
                response.content.insert(
                    "application/problem+json".into(),
                    RefOr::T(
                        utoipa::openapi::ContentBuilder::new()
                            .schema(Some(utoipa::openapi::Ref::from_schema_name("Problem")))
                            .build(),
                    ),
                );
                RefOr::T(response)
            });
    }
}
