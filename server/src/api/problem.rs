//! RFC 9457 problem details: every error the API returns is `application/problem+json` with a
//! `detail` that says what is wrong and where.

use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

/// A problem response.
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
pub struct Problem {
    /// A URI naming the kind of problem.
    #[serde(rename = "type")]
    pub kind: String,
    /// Short summary of the kind.
    pub title: String,
    /// HTTP status.
    pub status: u16,
    /// What exactly is wrong.
    pub detail: String,
}

/// An API error: status plus detail.
#[derive(Debug, Clone)]
pub struct ApiError {
    /// HTTP status.
    pub status: StatusCode,
    /// What exactly is wrong.
    pub detail: String,
}

impl ApiError {
    /// An error with `status` and `detail`.
    pub fn new(status: StatusCode, detail: impl Into<String>) -> Self {
        ApiError {
            status,
            detail: detail.into(),
        }
    }

    /// 404.
    pub fn not_found(what: &str, id: &str) -> Self {
        Self::new(StatusCode::NOT_FOUND, format!("no {what} with id `{id}`"))
    }

    /// 422: the request is well-formed but its content is invalid.
    pub fn invalid(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::UNPROCESSABLE_ENTITY, detail)
    }

    /// 400: the request cannot be read.
    pub fn bad_request(detail: impl Into<String>) -> Self {
        Self::new(StatusCode::BAD_REQUEST, detail)
    }
}

impl From<crate::store::StoreError> for ApiError {
    fn from(e: crate::store::StoreError) -> Self {
        tracing::error!(error = %e, "storage failure");
        ApiError::new(
            StatusCode::SERVICE_UNAVAILABLE,
            format!("storage is unavailable: {e}"),
        )
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let title = self
            .status
            .canonical_reason()
            .unwrap_or("Error")
            .to_string();
        let slug = title.to_lowercase().replace(' ', "-");
        let problem = Problem {
            kind: format!("https://quill.invalid/problems/{slug}"),
            title,
            status: self.status.as_u16(),
            detail: self.detail,
        };
        let body = serde_json::to_string(&problem).unwrap_or_default();
        let mut response = (self.status, body).into_response();
        response.headers_mut().insert(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/problem+json"),
        );
        if self.status == StatusCode::UNAUTHORIZED {
            response
                .headers_mut()
                .insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        }
        response
    }
}

/// Completes the generated OpenAPI document with what every route shares, so that the
/// document states every response the server can give (the API fuzzer checks exactly that):
/// errors are `application/problem+json`; a request body can be unreadable (400), too large
/// (413), of the wrong type (415) or invalid (422); the `/v1` routes need a bearer token
/// when the server has tokens (401, 403) and answer 503 when storage fails.
pub struct SharedResponses;

/// Operations whose body may be left out: an empty body means `{}` (all defaults).
const OPTIONAL_BODIES: &[&str] = &["start_job", "rollout"];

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
        use utoipa::openapi::security::{HttpAuthScheme, HttpBuilder, SecurityScheme};

        let components = openapi.components.get_or_insert_with(Default::default);
        components.add_security_scheme(
            "bearer",
            SecurityScheme::Http(HttpBuilder::new().scheme(HttpAuthScheme::Bearer).build()),
        );
        for (path, item) in openapi.paths.paths.iter_mut() {
            let guarded = !crate::auth::OPEN.contains(&path.as_str());
            for operation in [
                item.get.as_mut(),
                item.post.as_mut(),
                item.put.as_mut(),
                item.delete.as_mut(),
            ]
            .into_iter()
            .flatten()
            {
                complete_operation(operation, guarded);
            }
        }
    }
}

fn complete_operation(operation: &mut utoipa::openapi::path::Operation, guarded: bool) {
    use utoipa::openapi::{RefOr, Response, SecurityRequirement};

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
    if guarded {
        shared.extend([
            (
                401,
                "A bearer token is needed, or the one given is not valid",
            ),
            (403, "The token may only read"),
            (503, "Storage is unavailable"),
        ]);
        operation.security = Some(vec![SecurityRequirement::new(
            "bearer",
            Vec::<String>::new(),
        )]);
    }
    for (code, description) in shared {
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
