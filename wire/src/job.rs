//! A learning job's life and its progress events, as the server sends them over SSE and
//! publishes them on `{prefix}/jobs/{job}/progress`.

use serde::{Deserialize, Serialize};

/// Where a job is in its life. Stored as its lowercase name, which is also its JSON form.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JobState {
    /// Waiting for a worker.
    Queued,
    /// A worker is learning it.
    Running,
    /// Ended with a model.
    Succeeded,
    /// Ended without one (the error says why).
    Failed,
    /// Cancelled by a client.
    Cancelled,
}

impl JobState {
    /// Every state.
    pub const ALL: [JobState; 5] = [
        JobState::Queued,
        JobState::Running,
        JobState::Succeeded,
        JobState::Failed,
        JobState::Cancelled,
    ];

    /// The stored and JSON name.
    pub fn as_str(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Running => "running",
            JobState::Succeeded => "succeeded",
            JobState::Failed => "failed",
            JobState::Cancelled => "cancelled",
        }
    }

    /// The state of a stored name.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.as_str() == name)
    }

    /// Whether a job in this state has ended.
    pub fn is_final(self) -> bool {
        matches!(
            self,
            JobState::Succeeded | JobState::Failed | JobState::Cancelled
        )
    }
}

impl std::fmt::Display for JobState {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// How far a job has come: what a progress event says beside the job and its state, and
/// what a job keeps once it has ended (its selection, or the problem that failed it). Every
/// field is optional: an event carries the ones its moment has.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct JobProgress {
    /// Stage of learning (`align`, `mixture`, `gmr`, `dmp`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stage: Option<String>,
    /// Stroke being learned.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stroke: Option<usize>,
    /// Output coordinate of the mixture being fitted.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dim: Option<usize>,
    /// EM iteration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iteration: Option<usize>,
    /// Log-likelihood at that iteration (fitted space).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log_likelihood: Option<f64>,
    /// Mixtures finished so far (on every progress event while the job runs): with
    /// `mixtures_total`, what a progress bar shows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mixtures_done: Option<u64>,
    /// Mixtures the job fits in all: one per stroke and output coordinate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mixtures_total: Option<u64>,
    /// Strokes the job learns.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strokes_total: Option<usize>,
    /// The EM iteration cap (`iteration` runs up to it; most mixtures converge sooner).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations_max: Option<usize>,
    /// Why it failed or was cancelled.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// On success: which demonstrations were learned from and which were set aside
    /// (the skill's `selection`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(value_type = Option<Object>))]
    pub selection: Option<serde_json::Value>,
    /// On a failure that the demonstrations cause (they disagree): an RFC 9457 problem with
    /// status 422 and the `groups` of demonstrations that are one motion.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub problem: Option<crate::problem::Problem>,
}

/// A progress or state event of one job: the job, its state and its progress, side by side
/// in one JSON object.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct JobEvent {
    /// Job id.
    pub job: String,
    /// Where the job is in its life.
    pub state: JobState,
    /// How far it has come.
    #[serde(flatten)]
    pub progress: JobProgress,
}

impl JobEvent {
    /// An event carrying only a state.
    pub fn state(job: &str, state: JobState, error: Option<String>) -> Self {
        JobEvent {
            job: job.to_string(),
            state,
            progress: JobProgress {
                error,
                ..JobProgress::default()
            },
        }
    }

    /// The final event of a job that ended in `state` with its final `progress` (which keeps
    /// the selection or the problem, and on success what was done in all): the same whether
    /// it is sent as the job ends or read back from the store later.
    pub fn ended(
        job: &str,
        state: JobState,
        error: Option<String>,
        progress: &JobProgress,
    ) -> Self {
        JobEvent {
            job: job.to_string(),
            state,
            progress: JobProgress {
                error,
                ..progress.clone()
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn states_have_one_name_each_and_events_round_trip() {
        for state in JobState::ALL {
            assert_eq!(JobState::from_name(state.as_str()), Some(state));
            assert_eq!(
                serde_json::to_value(state).unwrap(),
                serde_json::json!(state.as_str())
            );
        }
        assert_eq!(JobState::from_name("done"), None);
        let event = JobEvent::ended(
            "j",
            JobState::Succeeded,
            None,
            &JobProgress {
                selection: Some(serde_json::json!({"used": [0, 1]})),
                ..JobProgress::default()
            },
        );
        let text = serde_json::to_string(&event).unwrap();
        assert!(!text.contains("problem"), "{text}");
        assert_eq!(serde_json::from_str::<JobEvent>(&text).unwrap(), event);
    }
}
