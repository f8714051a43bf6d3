//! The trajectory document (architecture.md §5): what a rollout produces, what the server
//! publishes, and what a robot bridge executes.

use serde::{Deserialize, Serialize};

use crate::PayloadError;

/// The trajectory document's format tag.
pub const TRAJECTORY_FORMAT: &str = "quill.trajectory/1";

/// The most samples in one trajectory: over 16 minutes at 100 Hz. A rollout longer than this
/// is refused where it is made, and a received one where it arrives.
pub const MAX_TRAJECTORY_SAMPLES: usize = 100_000;

/// The longest trajectory, first to last sample (s): the sample limit at the bridge's default
/// 100 Hz control rate. A bridge resamples a trajectory on its control grid, so its work and
/// memory follow the duration, not the sample count: without this bound, two samples a
/// lifetime apart would ask it for more commands than it can hold.
pub const MAX_TRAJECTORY_DURATION_S: f64 = 1000.0;

/// The largest trajectory payload a reader takes, bytes.
pub const MAX_PAYLOAD_BYTES: usize = 16 * 1024 * 1024;

/// A timed path with pen state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Always [`TRAJECTORY_FORMAT`].
    pub format: String,
    /// The skill it came from (empty when unknown).
    #[serde(default)]
    pub skill: String,
    /// An identifier of this rollout, set by the server (empty when unknown).
    #[serde(default)]
    pub rollout: String,
    /// `paper`: metres on the writing plane.
    pub frame: String,
    /// Times (s), strictly increasing.
    pub t: Vec<f64>,
    /// Positions (m), one per time.
    pub p: Vec<Vec<f64>>,
    /// Whether the pen touches the paper at each sample; all down when absent.
    #[serde(default)]
    pub pen_down: Vec<bool>,
    /// The writing it is (part of); absent for a rollout.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub writing: Option<WritingPart>,
    /// The rollout this trajectory continues (its `rollout` is the same id), and from when:
    /// its first sample is at `continues.t` on that rollout's clock. A bridge splices it into
    /// the running plan from there; absent for a trajectory that starts afresh.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub continues: Option<crate::rollout::Continuation>,
}

/// The most parts one writing may have.
pub const MAX_WRITING_PARTS: usize = 64;

/// A trajectory that writes (part of) a text (`POST /v1/writings`). A bridge waits for
/// every part of a writing, checks them all before the first moves, writes them back to
/// back, and names the character when it refuses one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WritingPart {
    /// The writing's id (1 to 64 characters).
    pub writing: String,
    /// This part, from 0.
    pub part: usize,
    /// How many parts the writing has (1 to [`MAX_WRITING_PARTS`]).
    pub parts: usize,
    /// The characters this part writes, with their boxes.
    #[serde(default)]
    pub characters: Vec<CharacterBox>,
}

/// Where one character of a writing goes on the paper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CharacterBox {
    /// The character.
    pub glyph: String,
    /// Its position in the text (characters from 0).
    pub index: usize,
    /// Its box's lower-left corner on the paper (m).
    pub box_min: [f64; 2],
    /// Its box's upper-right corner (m).
    pub box_max: [f64; 2],
}

impl WritingPart {
    /// The character whose box is nearest the paper point `(x, y)` (m): the one a refusal
    /// at that point is about.
    pub fn character_at(&self, x: f64, y: f64) -> Option<&CharacterBox> {
        let distance = |c: &CharacterBox| {
            let dx = (c.box_min[0] - x).max(x - c.box_max[0]).max(0.0);
            let dy = (c.box_min[1] - y).max(y - c.box_max[1]).max(0.0);
            dx.hypot(dy)
        };
        self.characters
            .iter()
            .min_by(|a, b| distance(a).total_cmp(&distance(b)))
    }
}

impl Trajectory {
    /// Parses a received payload and checks it: size, format, at least 2 and at most
    /// [`MAX_TRAJECTORY_SAMPLES`] samples, matching lengths, finite values, increasing
    /// times over at most [`MAX_TRAJECTORY_DURATION_S`], one dimension throughout. The error
    /// names the sample.
    pub fn from_payload(bytes: &[u8]) -> Result<Self, PayloadError> {
        if bytes.len() > MAX_PAYLOAD_BYTES {
            return Err(PayloadError(format!(
                "payload of {} bytes is over the limit of {MAX_PAYLOAD_BYTES}",
                bytes.len()
            )));
        }
        let mut trajectory: Self = serde_json::from_slice(bytes)
            .map_err(|e| PayloadError(format!("not a {TRAJECTORY_FORMAT} payload: {e}")))?;
        if trajectory.pen_down.is_empty() {
            trajectory.pen_down = vec![true; trajectory.t.len()];
        }
        trajectory.validate()?;
        Ok(trajectory)
    }

    /// Checks format, lengths, finiteness, time order and size.
    pub fn validate(&self) -> Result<(), PayloadError> {
        if self.format != TRAJECTORY_FORMAT {
            return Err(PayloadError(format!(
                "format is {:?}, expected {TRAJECTORY_FORMAT:?}",
                self.format
            )));
        }
        let n = self.t.len();
        if n < 2 {
            return Err(PayloadError(format!(
                "t has {n} samples; at least 2 are needed"
            )));
        }
        if n > MAX_TRAJECTORY_SAMPLES {
            return Err(PayloadError(format!(
                "t has {n} samples, over the limit of {MAX_TRAJECTORY_SAMPLES}"
            )));
        }
        if self.p.len() != n || self.pen_down.len() != n {
            return Err(PayloadError(format!(
                "t has {n} samples but p has {} and pen_down {}",
                self.p.len(),
                self.pen_down.len()
            )));
        }
        let dims = self.p[0].len();
        for i in 0..n {
            if !self.t[i].is_finite() {
                return Err(PayloadError(format!("t[{i}] is not finite")));
            }
            if i > 0 && !(self.t[i] > self.t[i - 1]) {
                return Err(PayloadError(format!(
                    "t[{i}] = {} does not follow t[{}] = {}: times must increase",
                    self.t[i],
                    i - 1,
                    self.t[i - 1]
                )));
            }
            if self.p[i].len() != dims || dims == 0 {
                return Err(PayloadError(format!(
                    "p[{i}] has {} coordinates, p[0] has {dims}",
                    self.p[i].len()
                )));
            }
            if let Some(d) = self.p[i].iter().position(|v| !v.is_finite()) {
                return Err(PayloadError(format!("p[{i}][{d}] is not finite")));
            }
        }
        if let Some(part) = &self.writing {
            let id = part.writing.chars().count();
            let boxes_finite = part
                .characters
                .iter()
                .all(|c| c.box_min.iter().chain(&c.box_max).all(|v| v.is_finite()));
            if !(1..=64).contains(&id) || part.part >= part.parts || !boxes_finite {
                return Err(PayloadError(format!(
                    "writing: part {} of {} of writing {:?} is not a part (parts count from 0; the id has 1 to 64 characters; boxes are finite)",
                    part.part, part.parts, part.writing
                )));
            }
            if !(1..=MAX_WRITING_PARTS).contains(&part.parts) {
                return Err(PayloadError(format!(
                    "writing: {} parts; a writing has 1 to {MAX_WRITING_PARTS}",
                    part.parts
                )));
            }
        }
        if let Some(continues) = &self.continues {
            let id = continues.rollout.chars().count();
            if !(1..=64).contains(&id) || continues.rollout != self.rollout {
                return Err(PayloadError(format!(
                    "continues: rollout {:?} must be this trajectory's own id {:?} (1 to 64 characters)",
                    continues.rollout, self.rollout
                )));
            }
            if !((continues.t - self.t[0]).abs() <= 1e-9) {
                return Err(PayloadError(format!(
                    "continues: t = {} s must be the first sample's time, t[0] = {} s",
                    continues.t, self.t[0]
                )));
            }
        }
        let duration = self.duration_s();
        if !(duration <= MAX_TRAJECTORY_DURATION_S) {
            return Err(PayloadError(format!(
                "t[{}] - t[0] = {duration:.4e} s is over the limit of {MAX_TRAJECTORY_DURATION_S} s",
                n - 1
            )));
        }
        Ok(())
    }

    /// Duration from the first to the last sample, s (0 for an empty trajectory).
    pub fn duration_s(&self) -> f64 {
        match (self.t.first(), self.t.last()) {
            (Some(first), Some(last)) => last - first,
            _ => 0.0,
        }
    }

    /// The position at sample `i` in the plane: its first two coordinates (a 1-D position
    /// lies on the first axis).
    pub fn xy(&self, i: usize) -> [f64; 2] {
        let p = &self.p[i];
        [
            p.first().copied().unwrap_or(0.0),
            p.get(1).copied().unwrap_or(0.0),
        ]
    }

    /// The runs of samples with the pen down, in order: one per stroke of a rollout.
    pub fn pen_down_runs(&self) -> Vec<std::ops::Range<usize>> {
        let mut runs = Vec::new();
        let mut start = None;
        for (i, &down) in self.pen_down.iter().enumerate() {
            match (down, start) {
                (true, None) => start = Some(i),
                (false, Some(s)) => {
                    runs.push(s..i);
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(s) = start {
            runs.push(s..self.pen_down.len());
        }
        runs
    }

    /// The position in the plane at time `t`, s: read between the two samples it falls
    /// between, the first or the last outside them (`[0, 0]` for an empty trajectory).
    pub fn xy_at(&self, t: f64) -> [f64; 2] {
        let n = self.t.len().min(self.p.len());
        if n == 0 {
            return [0.0, 0.0];
        }
        let after = self.t[..n].partition_point(|&ti| ti <= t);
        if after == 0 {
            return self.xy(0);
        }
        if after >= n {
            return self.xy(n - 1);
        }
        let (a, b) = (self.xy(after - 1), self.xy(after));
        let span = self.t[after] - self.t[after - 1];
        let u = if span > 0.0 {
            ((t - self.t[after - 1]) / span).clamp(0.0, 1.0)
        } else {
            0.0
        };
        [a[0] + (b[0] - a[0]) * u, a[1] + (b[1] - a[1]) * u]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn payload(t: &str, p: &str, pen: &str) -> String {
        format!(
            r#"{{"format":"quill.trajectory/1","skill":"s","rollout":"r","frame":"paper","t":{t},"p":{p}{pen}}}"#
        )
    }

    #[test]
    fn a_good_trajectory_parses_with_the_pen_down_by_default() {
        let text = payload("[0,0.5,1]", "[[0,0],[0.1,0],[0.1,0.1]]", "");
        let trajectory = Trajectory::from_payload(text.as_bytes()).unwrap();
        assert_eq!(trajectory.pen_down, vec![true; 3]);
        assert_eq!(trajectory.duration_s(), 1.0);
        assert_eq!(trajectory.xy(2), [0.1, 0.1]);
    }

    #[test]
    fn bad_trajectories_name_what_is_wrong() {
        for (text, expected) in [
            (payload("[0]", "[[0,0]]", ""), "at least 2"),
            (payload("[0,0]", "[[0,0],[1,0]]", ""), "times must increase"),
            (payload("[0,1]", "[[0,0]]", ""), "p has 1"),
            (
                payload("[0,1]", "[[0,0],[1]]", ""),
                "p[1] has 1 coordinates",
            ),
            (
                payload("[0,1]", "[[0,0],[1,0]]", r#","pen_down":[true]"#),
                "pen_down 1",
            ),
            (
                r#"{"format":"other","frame":"paper","t":[0,1],"p":[[0],[1]]}"#.to_string(),
                "expected \"quill.trajectory/1\"",
            ),
            ("\u{0}garbage".to_string(), "not a quill.trajectory/1"),
        ] {
            let error = Trajectory::from_payload(text.as_bytes()).unwrap_err();
            assert!(error.to_string().contains(expected), "{text}: {error}");
        }
        let long = format!(
            r#"{{"format":"quill.trajectory/1","frame":"paper","t":[{}],"p":[{}]}}"#,
            (0..=MAX_TRAJECTORY_SAMPLES)
                .map(|i| i.to_string())
                .collect::<Vec<_>>()
                .join(","),
            vec!["[0]"; MAX_TRAJECTORY_SAMPLES + 1].join(",")
        );
        let error = Trajectory::from_payload(long.as_bytes()).unwrap_err();
        assert!(error.to_string().contains("over the limit"), "{error}");
    }

    #[test]
    fn a_trajectory_longer_than_the_duration_limit_is_refused() {
        // Found by the trajectory_payload fuzz target: two samples 8.9e86 s apart made the
        // bridge's planner try to allocate a command per control step.
        let error = Trajectory::from_payload(
            payload("[0,0.18,8.9e86]", "[[0,0],[0.1,0],[0.1,0.1]]", "").as_bytes(),
        )
        .unwrap_err();
        let message = error.to_string();
        assert!(message.contains("t[2] - t[0] = 8.9"), "{message}");
        assert!(message.contains("limit of 1000 s"), "{message}");
        let at_the_limit = format!("[0,{MAX_TRAJECTORY_DURATION_S}]");
        let text = payload(&at_the_limit, "[[0,0],[0.1,0]]", "");
        assert!(Trajectory::from_payload(text.as_bytes()).is_ok());
        let over = format!("[0,{}]", MAX_TRAJECTORY_DURATION_S * (1.0 + 1e-12));
        let text = payload(&over, "[[0,0],[0.1,0]]", "");
        assert!(Trajectory::from_payload(text.as_bytes()).is_err());
    }
}
