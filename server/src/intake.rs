//! Demonstration intake: an upload's body parsed and checked once, against the server's
//! upload limits; then checked against the skill's stored demonstrations (same strokes and
//! dimension) and its per-skill limits, and stored. It knows nothing of HTTP or Zenoh: the
//! API and the Zenoh queryable each map an [`IntakeError`] to their answer once.

use lfd::{Demo, DemoSet, Limits};
use thiserror::Error;

use crate::store::{Store, StoreError};

/// Why an upload was not stored. Nothing is stored when any part of it is refused.
#[derive(Debug, Error)]
pub enum IntakeError {
    /// The skill does not exist.
    #[error("no skill with id `{0}`")]
    NoSuchSkill(String),
    /// The body cannot be read (not UTF-8, not JSON or CSV).
    #[error("{0}")]
    Unreadable(String),
    /// The body is of a type the server does not take.
    #[error("{0}")]
    UnsupportedType(String),
    /// The upload, or the skill with it, would be over a limit.
    #[error("{0}")]
    TooLarge(String),
    /// The body is readable but its demonstrations are invalid.
    #[error("{0}")]
    Invalid(String),
    /// The demonstrations disagree with the skill's stored ones.
    #[error("{0}")]
    Mismatch(String),
    /// A stored demonstration cannot be read back.
    #[error("a stored demo is unreadable: {0}")]
    Corrupt(String),
    /// Storage failed.
    #[error(transparent)]
    Storage(#[from] StoreError),
}

impl IntakeError {
    /// The HTTP status that says it (the Zenoh queryable answers with it too).
    pub fn status(&self) -> u16 {
        match self {
            IntakeError::NoSuchSkill(_) => 404,
            IntakeError::Unreadable(_) => 400,
            IntakeError::UnsupportedType(_) => 415,
            IntakeError::TooLarge(_) => 413,
            IntakeError::Invalid(_) => 422,
            IntakeError::Mismatch(_) => 409,
            IntakeError::Corrupt(_) => 500,
            IntakeError::Storage(_) => 503,
        }
    }
}

impl From<lfd::DemoError> for IntakeError {
    fn from(e: lfd::DemoError) -> Self {
        match e {
            lfd::DemoError::Json { .. } | lfd::DemoError::Csv { .. } => {
                IntakeError::Unreadable(e.to_string())
            }
            lfd::DemoError::TooLarge { .. } => IntakeError::TooLarge(e.to_string()),
            _ => IntakeError::Invalid(e.to_string()),
        }
    }
}

/// Refuses a stroke whose every sample is at one place: a tap, or a pen held still, shows
/// no motion to learn (and a page or a recorder that sends one should say so to its user).
pub fn refuse_taps(demos: &[Demo]) -> Result<(), IntakeError> {
    for (i, demo) in demos.iter().enumerate() {
        for (k, stroke) in demo.strokes.iter().enumerate() {
            let first = stroke.point(0);
            if (1..stroke.len()).all(|j| stroke.point(j) == first) {
                let place = if demos.len() == 1 {
                    format!("demo.strokes[{k}]")
                } else {
                    format!("demos[{i}].strokes[{k}]")
                };
                return Err(IntakeError::Invalid(format!(
                    "{place}: the pen does not move: all {} samples are at {first:?}; a tap or a pen held still is not a stroke, so draw the stroke",
                    stroke.len()
                )));
            }
        }
    }
    Ok(())
}

/// Where demonstrations come in: the store and the two sets of limits.
#[derive(Debug, Clone)]
pub struct Intake {
    /// Storage.
    pub store: Store,
    /// What one upload may hold (`ServerConfig::upload_limits`).
    pub upload_limits: Limits,
    /// What a skill's demonstrations may hold together; the limits its jobs apply
    /// (`ServerConfig::skill_limits`).
    pub skill_limits: Limits,
}

impl Intake {
    /// Parses, checks and stores an upload to `skill`; returns the new demos' ids in order.
    pub async fn upload(
        &self,
        skill: &str,
        content_type: Option<&str>,
        bytes: &[u8],
    ) -> Result<Vec<String>, IntakeError> {
        if self.store.get_skill(skill).await?.is_none() {
            return Err(IntakeError::NoSuchSkill(skill.to_string()));
        }
        let demos = self.parse(content_type, bytes)?;
        self.store_demos(skill, demos).await
    }

    /// Parses an uploaded body as a demonstration set, a single demonstration, or CSV, in
    /// one pass, under the upload limits.
    pub fn parse(
        &self,
        content_type: Option<&str>,
        bytes: &[u8],
    ) -> Result<Vec<Demo>, IntakeError> {
        let text = std::str::from_utf8(bytes)
            .map_err(|e| IntakeError::Unreadable(format!("the body is not UTF-8: {e}")))?;
        let content_type = content_type.unwrap_or("application/json");
        let demos = if content_type.starts_with("text/csv") {
            DemoSet::from_csv_with_limits("upload", text, &self.upload_limits)
                .map(|set| set.demos)
                .map_err(|e| self.upload_error(e))?
        } else if content_type.starts_with("application/json") {
            lfd::demos_from_json(text, &self.upload_limits).map_err(|e| self.upload_error(e))?
        } else {
            return Err(IntakeError::UnsupportedType(format!(
                "content type `{content_type}` is not accepted; send application/json or text/csv"
            )));
        };
        // Here, not in `lfd`: a still stroke is valid data for the learner (a dwell), but
        // as an upload it is almost always a tap on a page or a recorder left running.
        refuse_taps(&demos)?;
        Ok(demos)
    }

    /// An upload's parse error; one over the upload's size limits says what they are, and
    /// that a larger set goes up in several uploads.
    fn upload_error(&self, e: lfd::DemoError) -> IntakeError {
        match e {
            lfd::DemoError::TooLarge { .. } => IntakeError::TooLarge(format!(
                "{e}; one upload holds at most {} samples (max_samples_per_upload) and {} \
                 demonstrations: send a larger set in several uploads",
                self.upload_limits.max_total_samples, self.upload_limits.max_demos
            )),
            other => other.into(),
        }
    }

    /// Checks demonstrations against the skill's stored ones (same strokes and dimension)
    /// and its limits, and stores them.
    pub async fn store_demos(
        &self,
        skill: &str,
        demos: Vec<Demo>,
    ) -> Result<Vec<String>, IntakeError> {
        let limits = &self.skill_limits;
        // The listing gives the counts; only the first stored body is read, as the reference
        // the new demos must agree with.
        let existing = self.store.list_demos(skill).await?;
        if existing.len() + demos.len() > limits.max_demos {
            return Err(IntakeError::TooLarge(format!(
                "the skill would hold {} demos; the limit is {} (max_demos_per_skill)",
                existing.len() + demos.len(),
                limits.max_demos
            )));
        }
        let stored: i64 = existing.iter().map(|d| d.samples).sum();
        let adding: usize = demos
            .iter()
            .flat_map(|d| &d.strokes)
            .map(lfd::Stroke::len)
            .sum();
        let total = usize::try_from(stored)
            .unwrap_or(usize::MAX)
            .saturating_add(adding);
        if total > limits.max_total_samples {
            return Err(IntakeError::TooLarge(format!(
                "the skill's demos would hold {total} samples; the limit is {} (max_samples_per_skill)",
                limits.max_total_samples
            )));
        }
        let first_body = match existing.first() {
            Some(first) => self.store.demo_body(skill, &first.id).await?,
            None => None,
        };
        let reference = match first_body {
            Some(body) => Some(
                Demo::from_json_with_limits(&body, &Limits::unbounded())
                    .map_err(|e| IntakeError::Corrupt(e.to_string()))?,
            ),
            None => None,
        };
        if let Some(first) = reference.as_ref().or(demos.first()) {
            for (i, d) in demos.iter().enumerate() {
                if d.strokes.len() != first.strokes.len() || d.dims() != first.dims() {
                    return Err(IntakeError::Mismatch(format!(
                        "demos[{i}] has {} strokes of dimension {}, but this skill's demos have {} strokes of dimension {}",
                        d.strokes.len(),
                        d.dims(),
                        first.strokes.len(),
                        first.dims()
                    )));
                }
            }
        }
        let rows: Vec<(String, usize, usize)> = demos
            .iter()
            .map(|d| {
                let samples = d.strokes.iter().map(lfd::Stroke::len).sum();
                (d.to_json(), d.strokes.len(), samples)
            })
            .collect();
        Ok(self.store.add_demos(skill, &rows).await?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(strokes: &str) -> Vec<Demo> {
        let text = format!(r#"{{"name": "tap", "demos": [{{"strokes": [{strokes}]}}]}}"#);
        match DemoSet::from_json(&text) {
            Ok(set) => set.demos,
            Err(e) => panic!("the test set is invalid: {e}"),
        }
    }

    fn moving() -> String {
        let t: Vec<String> = (0..10)
            .map(|i| format!("{}", f64::from(i) * 0.01))
            .collect();
        let p: Vec<String> = (0..10)
            .map(|i| format!("[{}, 0.05]", 0.01 + f64::from(i) * 0.002))
            .collect();
        format!(r#"{{"t": [{}], "p": [{}]}}"#, t.join(","), p.join(","))
    }

    fn held_still() -> String {
        let t: Vec<String> = (0..10)
            .map(|i| format!("{}", 1.0 + f64::from(i) * 0.01))
            .collect();
        let p = ["[0.04, 0.06]"; 10];
        format!(r#"{{"t": [{}], "p": [{}]}}"#, t.join(","), p.join(","))
    }

    #[test]
    fn a_pen_held_still_is_refused_naming_the_stroke_and_a_moving_one_passes() {
        assert!(refuse_taps(&set(&moving())).is_ok());
        let Err(IntakeError::Invalid(message)) =
            refuse_taps(&set(&format!("{}, {}", moving(), held_still())))
        else {
            panic!("a stroke without motion was accepted");
        };
        assert!(
            message.starts_with(
                "demo.strokes[1]: the pen does not move: all 10 samples are at [0.04, 0.06]"
            ),
            "{message}"
        );
    }
}
