//! The error types of the learning core: one for demonstration input, one for learning.

use thiserror::Error;

/// Why a demonstration set (or a single demonstration) was rejected.
///
/// Locations are written as JSON paths into the input (`demos[1].strokes[0].t[17]`, indices
/// from 0), so that a user can find the offending value whether the input came as JSON or CSV
/// (CSV errors also name the line).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DemoError {
    /// The JSON text could not be read as a demonstration set.
    #[error("invalid JSON at line {line}, column {column}: {message}")]
    Json {
        /// 1-based line of the problem.
        line: usize,
        /// 1-based column of the problem.
        column: usize,
        /// What the JSON reader found wrong.
        message: String,
    },
    /// The CSV text could not be read.
    #[error("invalid CSV at line {line}: {message}")]
    Csv {
        /// 1-based line of the problem.
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// The set holds no demonstration at all.
    #[error("the demonstration set is empty: give at least one demo")]
    NoDemos,
    /// A body that is neither a set nor one demonstration.
    #[error(
        "the body must be a demonstration set {{\"demos\": [...]}} or one demonstration {{\"strokes\": [...]}}"
    )]
    NotDemonstrations,
    /// A demonstration holds no stroke.
    #[error("{location}: the demo has no strokes")]
    NoStrokes {
        /// Where, e.g. `demos[2]`.
        location: String,
    },
    /// Demos of one set must have the same number of strokes, in the same order.
    #[error(
        "{location}: has {found} strokes but demos[0] has {expected}; every demo of a set must have the same strokes"
    )]
    StrokeCountMismatch {
        /// Where, e.g. `demos[2].strokes`.
        location: String,
        /// Stroke count of the first demo.
        expected: usize,
        /// Stroke count of this demo.
        found: usize,
    },
    /// `t` and `p` of a stroke have different lengths.
    #[error(
        "{location}: {times} time stamps but {positions} positions; `t` and `p` must have one entry per sample"
    )]
    LengthMismatch {
        /// Where, e.g. `demos[0].strokes[1]`.
        location: String,
        /// Number of time stamps.
        times: usize,
        /// Number of positions.
        positions: usize,
    },
    /// A stroke is too short to learn from.
    #[error("{location}: {found} samples, at least {minimum} are needed per stroke")]
    TooFewSamples {
        /// Where, e.g. `demos[0].strokes[1]`.
        location: String,
        /// Samples present.
        found: usize,
        /// Samples required.
        minimum: usize,
    },
    /// A value is NaN or infinite.
    #[error("{location}: value {value} is not finite")]
    NonFinite {
        /// Where, e.g. `demos[0].strokes[1].p[4][1]`.
        location: String,
        /// The offending value (as text, since it is not a number).
        value: String,
    },
    /// Time must increase strictly within a stroke.
    #[error(
        "{location}: time {current} s is not greater than the previous sample's {previous} s; time must increase strictly within a stroke"
    )]
    NonIncreasingTime {
        /// Where, e.g. `demos[0].strokes[1].t[9]`.
        location: String,
        /// The previous sample's time (s).
        previous: f64,
        /// This sample's time (s).
        current: f64,
    },
    /// Positions must all have the same dimension.
    #[error("{location}: position has {found} coordinates but the set's positions have {expected}")]
    DimensionMismatch {
        /// Where, e.g. `demos[0].strokes[1].p[4]`.
        location: String,
        /// The dimension of the first position of the set.
        expected: usize,
        /// This position's dimension.
        found: usize,
    },
    /// A position with no coordinate.
    #[error("{location}: position has no coordinates; positions need at least one")]
    EmptyPosition {
        /// Where, e.g. `demos[0].strokes[1].p[4]`.
        location: String,
    },
    /// A stroke without time stamps in a set that gives no sample rate.
    #[error(
        "{location}: the stroke has no time stamps `t`; give them, or the sample rate of untimed recordings as `rate_hz` on the set or demo"
    )]
    MissingTime {
        /// Where, e.g. `demos[0].strokes[1]`.
        location: String,
    },
    /// A sample rate that is not a positive number of at most 1 MHz.
    #[error(
        "{location}: {value} is not a sample rate; give a positive number of samples per second (at most 1000000)"
    )]
    InvalidRate {
        /// Where, e.g. `rate_hz` or `demos[2].rate_hz`.
        location: String,
        /// The rate given.
        value: f64,
    },
    /// A number beyond what any robot or recording reaches (architecture.md §1): a
    /// coordinate farther than [`crate::input::demo::MAX_POSITION_M`], a time beyond
    /// [`crate::input::demo::MAX_TIME_S`], a stroke longer than
    /// [`crate::input::demo::MAX_STROKE_DURATION_S`] or time steps shorter than
    /// [`crate::input::demo::MIN_TIME_STEP_S`].
    #[error("{location}: {what} {value:e} {unit} is {relation}{limit:e} {unit}; {hint}")]
    OutOfRange {
        /// Where, e.g. `demos[0].strokes[1].p[4][1]`.
        location: String,
        /// What the value is (`position`, `time`, `stroke duration`, `time step`).
        what: &'static str,
        /// The value found.
        value: f64,
        /// `beyond ±` for a magnitude bound, `below` for a least step.
        relation: &'static str,
        /// The bound.
        limit: f64,
        /// The unit (`m` or `s`).
        unit: &'static str,
        /// What the bound means and what to change.
        hint: &'static str,
    },
    /// `pressure` and `t` of a stroke have different lengths.
    #[error(
        "{location}: {found} pressures for {times} time stamps; give one per sample, or leave `pressure` out"
    )]
    PressureLength {
        /// Where, e.g. `demos[0].strokes[1].pressure`.
        location: String,
        /// Number of time stamps.
        times: usize,
        /// Number of pressures.
        found: usize,
    },
    /// A pen pressure that is not a number from 0 to 1.
    #[error(
        "{location}: pressure {value} is not between 0 and 1; give the device's pressure, from 0 (none) to 1 (full), or leave `pressure` out"
    )]
    InvalidPressure {
        /// Where, e.g. `demos[0].strokes[1].pressure[4]`.
        location: String,
        /// The value given.
        value: f64,
    },
    /// The input exceeds a configured limit.
    #[error("{what}: {found} exceeds the limit of {limit}")]
    TooLarge {
        /// What was counted (e.g. `samples in demos[0].strokes[1]`).
        what: String,
        /// The configured limit.
        limit: usize,
        /// What the input has.
        found: usize,
    },
}

/// `Err(LearnError::Config)` for `setting`, saying `reason`: what every settings check
/// returns for a value out of range.
pub(crate) fn bad_setting<T>(setting: &'static str, reason: &str) -> Result<T, LearnError> {
    Err(LearnError::Config {
        setting,
        reason: reason.to_string(),
    })
}

/// Why learning (or a rollout) failed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum LearnError {
    /// The demonstrations are invalid.
    #[error(transparent)]
    Demo(#[from] DemoError),
    /// A configuration value is out of range.
    #[error("invalid setting `{setting}`: {reason}")]
    Config {
        /// The setting's name as in the skill JSON `config` object.
        setting: &'static str,
        /// What is wrong and what is allowed.
        reason: String,
    },
    /// Mixture fitting could not produce a model.
    #[error("stroke {stroke}, coordinate {dim}: {reason}")]
    Mixture {
        /// Stroke index (from 0).
        stroke: usize,
        /// Output coordinate (from 0).
        dim: usize,
        /// What went wrong and which setting to change.
        reason: String,
    },
    /// The DMP cannot be fitted in the chosen form.
    #[error("DMP: {reason}")]
    Dmp {
        /// What went wrong and which setting to change.
        reason: String,
    },
    /// A rollout request cannot be served.
    #[error("rollout: {reason}")]
    Rollout {
        /// What is wrong with the request.
        reason: String,
    },
    /// The demonstrations are not one motion and the selection may not choose (`selection:
    /// "refuse"`), or no two of them are alike (`"largest"`).
    #[error("the demonstrations disagree: {reason}")]
    Disagreement {
        /// The groups of demonstrations that are one motion (indices in upload order),
        /// largest first.
        groups: Vec<Vec<usize>>,
        /// What disagrees, and what to do.
        reason: String,
    },
    /// The caller asked to stop.
    #[error("learning was cancelled")]
    Cancelled,
}

/// Why a stored skill document could not be read.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SkillError {
    /// The JSON text is not a skill.
    #[error("invalid skill JSON at line {line}, column {column}: {message}")]
    Json {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the reader found wrong.
        message: String,
    },
    /// The document parses but is inconsistent.
    #[error("invalid skill: {0}")]
    Invalid(String),
}

impl DemoError {
    pub(crate) fn from_json(text: &str, error: &serde_json::Error) -> Self {
        DemoError::Json {
            line: error.line(),
            column: error.column(),
            message: json_error_message(text.as_bytes(), error),
        }
    }
}

/// What is wrong with JSON `text`, said once: serde's message without the position it
/// appends (callers give the line and column themselves), and, where the text holds `NaN`
/// or an infinity at that place, that JSON has no such numbers.
pub fn json_error_message(text: &[u8], error: &serde_json::Error) -> String {
    let full = error.to_string();
    let suffix = format!(" at line {} column {}", error.line(), error.column());
    let message = full.strip_suffix(&suffix).unwrap_or(&full).to_string();
    let line = text
        .split(|&b| b == b'\n')
        .nth(error.line().saturating_sub(1))
        .unwrap_or_default();
    let from = error.column().saturating_sub(2).min(line.len());
    let to = (error.column() + 10).min(line.len());
    let near = String::from_utf8_lossy(&line[from..to]).to_ascii_lowercase();
    if near.contains("nan") || near.contains("inf") {
        format!(
            "{message}: NaN and infinities are not JSON numbers; send finite values (leave out a sample that has none)"
        )
    } else {
        message
    }
}
