//! A small typed client of Quill's HTTP API (architecture.md §4): each call sends one
//! request of [`quill_wire::api`] and reads its typed answer, or the server's RFC 9457
//! [`Problem`] as [`ClientError::Api`]. `quill-demo` and the tests use it, so that nothing
//! outside the server reads a response field by name.
//!
//! ```no_run
//! # async fn run() -> Result<(), quill_client::ClientError> {
//! let quill = quill_client::Client::new("http://127.0.0.1:8080");
//! let skill = quill.create_skill(&quill_wire::api::CreateSkill {
//!     name: "永".into(),
//!     ..Default::default()
//! }).await?;
//! quill.upload_demos(&skill.id, include_str!("../../data/u6c38_n3.json")).await?;
//! let job = quill.start_job(&skill.id).await?;
//! let job = quill.wait_for_job(&job.id, std::time::Duration::from_secs(60)).await?;
//! assert_eq!(job.state, quill_wire::JobState::Succeeded);
//! # Ok(()) }
//! ```

use std::time::{Duration, Instant};

use quill_wire::Trajectory;
use quill_wire::api::{
    Composed, CreateSkill, DemoIds, DemoSummary, Job, Problem, RobotList, RobotPresence,
    RolloutOutcome, Skill, StopSent, UpdateSkill, WritingStatus,
};
use quill_wire::demo::DemoUpload;
use serde::de::DeserializeOwned;
use thiserror::Error;

/// What went wrong with a call.
#[derive(Debug, Error)]
pub enum ClientError {
    /// The server could not be reached, or the answer not read off the connection.
    #[error("{method} {path}: {source}")]
    Transport {
        /// The request's method.
        method: &'static str,
        /// The request's path.
        path: String,
        /// What the HTTP client said.
        source: reqwest::Error,
    },
    /// The server answered with an error: its problem document.
    #[error("{method} {path}: {} {}", problem.status, problem.detail)]
    Api {
        /// The request's method.
        method: &'static str,
        /// The request's path.
        path: String,
        /// The server's problem (its `status` is the HTTP status).
        problem: Box<Problem>,
    },
    /// The server answered something that is not what this call expects.
    #[error("{method} {path}: unexpected answer ({status}): {detail}")]
    Unexpected {
        /// The request's method.
        method: &'static str,
        /// The request's path.
        path: String,
        /// The HTTP status.
        status: u16,
        /// What could not be read, and the start of the body.
        detail: String,
    },
    /// A wait ran out.
    #[error("{what} did not happen within {seconds} s")]
    Timeout {
        /// What was waited for.
        what: String,
        /// How long.
        seconds: f64,
    },
}

impl ClientError {
    /// The server's problem, when the server answered with one.
    pub fn problem(&self) -> Option<&Problem> {
        match self {
            ClientError::Api { problem, .. } => Some(problem),
            _ => None,
        }
    }

    /// The HTTP status of an answer, when there was one.
    pub fn status(&self) -> Option<u16> {
        match self {
            ClientError::Api { problem, .. } => Some(problem.status),
            ClientError::Unexpected { status, .. } => Some(*status),
            _ => None,
        }
    }
}

/// A typed answer and its HTTP status (where a route has more than one success status,
/// like a rollout's 200 or 202).
#[derive(Debug, Clone)]
pub struct Answer<T> {
    /// The HTTP status.
    pub status: u16,
    /// The `Location` header, where the server gave one.
    pub location: Option<String>,
    /// The body.
    pub body: T,
}

/// A client of one Quill server.
#[derive(Debug, Clone)]
pub struct Client {
    base: String,
    http: reqwest::Client,
    token: Option<String>,
}

impl Client {
    /// A client of the server at `base` (`http://host:port`, no trailing slash needed).
    pub fn new(base: impl Into<String>) -> Self {
        Self::with_http(base, reqwest::Client::new())
    }

    /// A client that sends its requests through `http` (its time-outs, its pool).
    pub fn with_http(base: impl Into<String>, http: reqwest::Client) -> Self {
        let base = base.into().trim_end_matches('/').to_string();
        Client {
            base,
            http,
            token: None,
        }
    }

    /// The same client, sending `Authorization: Bearer TOKEN` with every request.
    pub fn with_token(mut self, token: impl Into<String>) -> Self {
        self.token = Some(token.into());
        self
    }

    /// The server's base URL.
    pub fn base(&self) -> &str {
        &self.base
    }

    /// Sends `method path` with an optional body of `content_type`, and returns the status,
    /// the `Location` header and the body text of a success; an error answer as
    /// [`ClientError::Api`].
    pub async fn send(
        &self,
        method: reqwest::Method,
        path: &str,
        body: Option<(&'static str, String)>,
    ) -> Result<Answer<String>, ClientError> {
        self.send_with_query(method, path, &[], body).await
    }

    /// [`Client::send`] with a query string, each pair encoded.
    async fn send_with_query(
        &self,
        method: reqwest::Method,
        path: &str,
        query: &[(&str, &str)],
        body: Option<(&'static str, String)>,
    ) -> Result<Answer<String>, ClientError> {
        let name = method_name(&method);
        let transport = |source| ClientError::Transport {
            method: name,
            path: path.to_string(),
            source,
        };
        let mut request = self
            .http
            .request(method, format!("{}{path}", self.base))
            .query(query);
        if let Some(token) = &self.token {
            request = request.bearer_auth(token);
        }
        if let Some((content_type, body)) = body {
            request = request.header("content-type", content_type).body(body);
        }
        let response = request.send().await.map_err(transport)?;
        let status = response.status().as_u16();
        let location = response
            .headers()
            .get("location")
            .and_then(|v| v.to_str().ok())
            .map(str::to_string);
        let text = response.text().await.map_err(transport)?;
        if status >= 400 {
            return Err(match serde_json::from_str::<Problem>(&text) {
                Ok(problem) => ClientError::Api {
                    method: name,
                    path: path.to_string(),
                    problem: Box::new(problem),
                },
                Err(_) => ClientError::Unexpected {
                    method: name,
                    path: path.to_string(),
                    status,
                    detail: start_of(&text),
                },
            });
        }
        Ok(Answer {
            status,
            location,
            body: text,
        })
    }

    async fn call<T: DeserializeOwned>(
        &self,
        method: reqwest::Method,
        path: &str,
        body: Option<(&'static str, String)>,
    ) -> Result<Answer<T>, ClientError> {
        let name = method_name(&method);
        decoded(self.send(method, path, body).await?, name, path)
    }

    async fn get<T: DeserializeOwned>(&self, path: &str) -> Result<T, ClientError> {
        Ok(self.call(reqwest::Method::GET, path, None).await?.body)
    }

    async fn post_nothing<T: DeserializeOwned>(&self, path: &str) -> Result<T, ClientError> {
        Ok(self.call(reqwest::Method::POST, path, None).await?.body)
    }

    async fn post_json<T: DeserializeOwned>(
        &self,
        path: &str,
        body: String,
    ) -> Result<Answer<T>, ClientError> {
        self.call(
            reqwest::Method::POST,
            path,
            Some(("application/json", body)),
        )
        .await
    }

    /// `POST /v1/skills`.
    pub async fn create_skill(&self, skill: &CreateSkill) -> Result<Skill, ClientError> {
        Ok(self.post_json("/v1/skills", to_json(skill)).await?.body)
    }

    /// `GET /v1/skills`, or with a glyph only the skills that write it.
    pub async fn skills(&self, glyph: Option<&str>) -> Result<Vec<Skill>, ClientError> {
        let query = glyph.map(|glyph| ("glyph", glyph));
        let answer =
            self.send_with_query(reqwest::Method::GET, "/v1/skills", query.as_slice(), None);
        Ok(decoded(answer.await?, "GET", "/v1/skills")?.body)
    }

    /// `GET /v1/skills/{id}`.
    pub async fn skill(&self, id: &str) -> Result<Skill, ClientError> {
        self.get(&format!("/v1/skills/{id}")).await
    }

    /// `PATCH /v1/skills/{id}`: sets (or with `None` clears) the glyph the skill writes.
    pub async fn set_glyph(&self, id: &str, glyph: Option<&str>) -> Result<Skill, ClientError> {
        let change = UpdateSkill {
            glyph: glyph.map(str::to_string),
        };
        Ok(self
            .call(
                reqwest::Method::PATCH,
                &format!("/v1/skills/{id}"),
                Some(("application/json", to_json(&change))),
            )
            .await?
            .body)
    }

    /// `DELETE /v1/skills/{id}`, with its demonstrations, jobs and models.
    pub async fn delete_skill(&self, id: &str) -> Result<(), ClientError> {
        self.send(reqwest::Method::DELETE, &format!("/v1/skills/{id}"), None)
            .await
            .map(drop)
    }

    /// `POST /v1/skills/{id}/demos` with a JSON upload (a set or one demonstration), sent
    /// as it is, so that a file or a deliberately broken upload goes over unchanged.
    pub async fn upload_demos(&self, skill: &str, json: &str) -> Result<DemoIds, ClientError> {
        Ok(self
            .post_json(&format!("/v1/skills/{skill}/demos"), json.to_string())
            .await?
            .body)
    }

    /// `POST /v1/skills/{id}/demos` with a CSV upload (`demo,stroke,t,x,y`).
    pub async fn upload_csv(&self, skill: &str, csv: &str) -> Result<DemoIds, ClientError> {
        Ok(self
            .call(
                reqwest::Method::POST,
                &format!("/v1/skills/{skill}/demos"),
                Some(("text/csv", csv.to_string())),
            )
            .await?
            .body)
    }

    /// `GET /v1/skills/{id}/demos`.
    pub async fn demos(&self, skill: &str) -> Result<Vec<DemoSummary>, ClientError> {
        self.get(&format!("/v1/skills/{skill}/demos")).await
    }

    /// `GET /v1/skills/{id}/demos/{demo}`: one demonstration as stored (`{"strokes": [...]}`).
    pub async fn demo(&self, skill: &str, demo: &str) -> Result<DemoUpload, ClientError> {
        self.get(&format!("/v1/skills/{skill}/demos/{demo}")).await
    }

    /// `POST /v1/skills/{id}/jobs` with the skill's own settings.
    pub async fn start_job(&self, skill: &str) -> Result<Job, ClientError> {
        self.start_job_with(skill, &serde_json::json!({})).await
    }

    /// `POST /v1/skills/{id}/jobs` with learning settings over the skill's.
    pub async fn start_job_with(
        &self,
        skill: &str,
        settings: &serde_json::Value,
    ) -> Result<Job, ClientError> {
        Ok(self
            .post_json(&format!("/v1/skills/{skill}/jobs"), settings.to_string())
            .await?
            .body)
    }

    /// `GET /v1/jobs/{id}`.
    pub async fn job(&self, id: &str) -> Result<Job, ClientError> {
        self.get(&format!("/v1/jobs/{id}")).await
    }

    /// `POST /v1/jobs/{id}/cancel`: asks a job to stop (it answers the job as it then is).
    pub async fn cancel_job(&self, id: &str) -> Result<Job, ClientError> {
        self.post_nothing(&format!("/v1/jobs/{id}/cancel")).await
    }

    /// Polls a job every 20 ms until it has ended (succeeded, failed or cancelled), for at
    /// most `timeout`; `on_progress` sees it each time.
    pub async fn wait_for_job_with(
        &self,
        id: &str,
        timeout: Duration,
        mut on_progress: impl FnMut(&Job),
    ) -> Result<Job, ClientError> {
        let deadline = Instant::now() + timeout;
        loop {
            let job = self.job(id).await?;
            on_progress(&job);
            if job.state.is_final() {
                return Ok(job);
            }
            if Instant::now() > deadline {
                return Err(ClientError::Timeout {
                    what: format!("job {id} ending (it is {})", job.state),
                    seconds: timeout.as_secs_f64(),
                });
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// [`Client::wait_for_job_with`] without a progress callback.
    pub async fn wait_for_job(&self, id: &str, timeout: Duration) -> Result<Job, ClientError> {
        self.wait_for_job_with(id, timeout, |_| {}).await
    }

    /// `GET /v1/skills/{id}/model`: the latest learned skill, as the server stores it
    /// (`quill.skill/1` JSON, which `lfd::Skill::from_json` reads).
    pub async fn model(&self, skill: &str) -> Result<String, ClientError> {
        let path = format!("/v1/skills/{skill}/model");
        Ok(self.send(reqwest::Method::GET, &path, None).await?.body)
    }

    /// `POST /v1/skills/{id}/rollouts` with a rollout request (a `RolloutRequest`, or any
    /// JSON object, `{"origin": ..., "robot": ...}`): the trajectory, with status 200, or 202 and the outcome's `location` when it
    /// was sent to a robot.
    pub async fn rollout(
        &self,
        skill: &str,
        request: &impl serde::Serialize,
    ) -> Result<Answer<Trajectory>, ClientError> {
        self.post_json(&format!("/v1/skills/{skill}/rollouts"), to_json(request))
            .await
    }

    /// `POST /v1/writings` with a writing request (a `CreateWriting`, or any JSON object).
    pub async fn write(
        &self,
        request: &impl serde::Serialize,
    ) -> Result<Answer<Composed>, ClientError> {
        self.post_json("/v1/writings", to_json(request)).await
    }

    /// `GET /v1/writings/{id}`.
    pub async fn writing(&self, id: &str) -> Result<WritingStatus, ClientError> {
        self.get(&format!("/v1/writings/{id}")).await
    }

    /// `GET /v1/robots`.
    pub async fn robots(&self) -> Result<RobotList, ClientError> {
        self.get("/v1/robots").await
    }

    /// `GET /v1/robots/{robot}`.
    pub async fn robot(&self, robot: &str) -> Result<RobotPresence, ClientError> {
        self.get(&format!("/v1/robots/{robot}")).await
    }

    /// `GET /v1/robots/{robot}/rollouts/{rollout}`, waiting up to `wait` for the bridge's
    /// verdict when it is still pending.
    pub async fn rollout_outcome(
        &self,
        robot: &str,
        rollout: &str,
        wait: Option<Duration>,
    ) -> Result<RolloutOutcome, ClientError> {
        let query = wait.map_or(String::new(), |w| format!("?wait={}", w.as_secs_f64()));
        self.get(&format!("/v1/robots/{robot}/rollouts/{rollout}{query}"))
            .await
    }

    /// `POST /v1/robots/{robot}/stop`.
    pub async fn stop(&self, robot: &str) -> Result<StopSent, ClientError> {
        self.post_nothing(&format!("/v1/robots/{robot}/stop")).await
    }

    /// `POST /v1/robots/{robot}/adjust`: a change of pace for the robot's running plan.
    pub async fn adjust(
        &self,
        robot: &str,
        adjust: &quill_wire::Adjust,
    ) -> Result<quill_wire::api::AdjustSent, ClientError> {
        let path = format!("/v1/robots/{robot}/adjust");
        Ok(self.post_json(&path, to_json(adjust)).await?.body)
    }
}

/// A success's body read as `T`; a body that is not one is [`ClientError::Unexpected`].
fn decoded<T: DeserializeOwned>(
    answer: Answer<String>,
    method: &'static str,
    path: &str,
) -> Result<Answer<T>, ClientError> {
    let body = serde_json::from_str(&answer.body).map_err(|e| ClientError::Unexpected {
        method,
        path: path.to_string(),
        status: answer.status,
        detail: format!("{e}: {}", start_of(&answer.body)),
    })?;
    Ok(Answer {
        status: answer.status,
        location: answer.location,
        body,
    })
}

fn method_name(method: &reqwest::Method) -> &'static str {
    match *method {
        reqwest::Method::GET => "GET",
        reqwest::Method::POST => "POST",
        reqwest::Method::PATCH => "PATCH",
        reqwest::Method::PUT => "PUT",
        reqwest::Method::DELETE => "DELETE",
        _ => "request",
    }
}

fn to_json<T: serde::Serialize>(value: &T) -> String {
    // The API's request types are plain data: serialising them cannot fail.
    serde_json::to_string(value).unwrap_or_default()
}

/// The first 200 characters of a body, for an error message.
fn start_of(text: &str) -> String {
    text.chars().take(200).collect()
}
