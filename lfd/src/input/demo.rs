//! Demonstrations: the input of learning (architecture.md §1), parsed from JSON or CSV and
//! validated once, so that everything downstream can rely on finite, strictly increasing time
//! and positions of one fixed dimension.

use quill_wire::demo::{DemoUpload, Positions, StrokeUpload, Upload};
use serde::{Deserialize, Serialize};

use crate::error::DemoError;

/// The fewest samples a stroke may have (architecture.md §1).
pub const MIN_SAMPLES_PER_STROKE: usize = 8;

/// The largest coordinate accepted, m: farther than any arm or tablet reaches, and far below
/// where squares and sums of positions stop being finite (about 1e154), which the
/// alignment and the mixtures compute.
pub const MAX_POSITION_M: f64 = 1000.0;

/// The largest time stamp accepted, s: Unix time stamps (about 1.8e9 s today) pass.
pub const MAX_TIME_S: f64 = 1e10;

/// The longest stroke accepted, s: an hour of one continuous motion, beyond any
/// demonstration, so that grids over a stroke's time stay bounded.
pub const MAX_STROKE_DURATION_S: f64 = 3600.0;

/// The shortest step between consecutive time stamps, s: one sample at the highest rate
/// accepted (`rate_hz` ≤ 10⁶).
pub const MIN_TIME_STEP_S: f64 = 1e-6;

/// A bound a recorded value must keep, and what its [`DemoError::OutOfRange`] says of it.
struct Bound {
    what: &'static str,
    relation: &'static str,
    limit: f64,
    unit: &'static str,
    hint: &'static str,
}

impl Bound {
    /// A finite value within the bound; the location is written only for an error, since
    /// this runs once per sample.
    #[inline]
    fn check(&self, value: f64, location: impl FnOnce() -> String) -> Result<(), DemoError> {
        if !value.is_finite() {
            return Err(DemoError::NonFinite {
                location: location(),
                value: value.to_string(),
            });
        }
        if value.abs() > self.limit {
            return Err(self.error(location(), value));
        }
        Ok(())
    }

    fn error(&self, location: String, value: f64) -> DemoError {
        DemoError::OutOfRange {
            location,
            what: self.what,
            value,
            relation: self.relation,
            limit: self.limit,
            unit: self.unit,
            hint: self.hint,
        }
    }
}

/// The bound on a time.
const TIME: Bound = Bound {
    what: "time",
    relation: "beyond ±",
    limit: MAX_TIME_S,
    unit: "s",
    hint: "times are in seconds (Unix time stamps fit)",
};

/// The bound on a time step.
const TIME_STEP: Bound = Bound {
    what: "time step",
    relation: "below ",
    limit: MIN_TIME_STEP_S,
    unit: "s",
    hint: "samples must be at least a microsecond apart (times are in seconds)",
};

/// The bound on a stroke duration.
const STROKE_DURATION: Bound = Bound {
    what: "stroke duration",
    relation: "beyond ±",
    limit: MAX_STROKE_DURATION_S,
    unit: "s",
    hint: "a stroke may last at most an hour (times are in seconds)",
};

/// The bound on a position.
const POSITION: Bound = Bound {
    what: "position",
    relation: "beyond ±",
    limit: MAX_POSITION_M,
    unit: "m",
    hint: "positions are in metres, and no robot or recording reaches farther",
};

/// Upper bounds on what one demonstration set may contain, so that no input can demand
/// unbounded memory or time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Limits {
    /// Most demonstrations in a set.
    pub max_demos: usize,
    /// Most strokes in a demonstration.
    pub max_strokes: usize,
    /// Most samples in one stroke.
    pub max_samples_per_stroke: usize,
    /// Most samples in the whole set.
    pub max_total_samples: usize,
    /// Largest position dimension.
    pub max_dims: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_demos: 1000,
            max_strokes: 64,
            max_samples_per_stroke: 20_000,
            max_total_samples: 500_000,
            max_dims: 8,
        }
    }
}

impl Limits {
    /// No size limits: only the structural rules apply.
    pub fn unbounded() -> Self {
        Limits {
            max_demos: usize::MAX,
            max_strokes: usize::MAX,
            max_samples_per_stroke: usize::MAX,
            max_total_samples: usize::MAX,
            max_dims: usize::MAX,
        }
    }
}

/// One continuous (pen-down) segment of a demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct Stroke {
    t: Vec<f64>,
    p: Vec<f64>,
    dims: usize,
    /// The pen's pressure per sample (0 to 1) where the recording has it, else empty.
    /// Learning does not use it; it is kept so that a stored demonstration says all that
    /// was recorded.
    pressure: Vec<f64>,
}

impl Stroke {
    /// Builds a stroke from time stamps (s) and positions (m), validating it as a stroke of
    /// demo 0.
    pub fn new(t: Vec<f64>, p: Vec<Vec<f64>>) -> Result<Self, DemoError> {
        let raw = StrokeUpload {
            t,
            p: Positions::from_rows(p.iter().map(Vec::as_slice)),
            pressure: Vec::new(),
        };
        raw.validate("strokes[0]", &mut Reading::new(&Limits::default()))
    }

    /// Time stamps in seconds, strictly increasing.
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Always false for a validated stroke (it has at least [`MIN_SAMPLES_PER_STROKE`]).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Position dimension.
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// Position of sample `i` (m).
    pub fn point(&self, i: usize) -> &[f64] {
        &self.p[i * self.dims..(i + 1) * self.dims]
    }

    /// Coordinate `dim` of every sample.
    pub fn coordinate(&self, dim: usize) -> impl Iterator<Item = f64> + '_ {
        self.p.iter().skip(dim).step_by(self.dims).copied()
    }

    /// All positions, row-major (`len() × dims()`).
    pub fn positions_flat(&self) -> &[f64] {
        &self.p
    }

    /// The pen's pressure per sample (0 to 1), where the recording gave it.
    pub fn pressure(&self) -> Option<&[f64]> {
        (!self.pressure.is_empty()).then_some(self.pressure.as_slice())
    }

    /// Duration from the first to the last sample (s).
    pub fn duration(&self) -> f64 {
        self.t[self.t.len() - 1] - self.t[0]
    }

    /// A stroke from parts the caller has made valid (strictly increasing finite times, at
    /// least [`MIN_SAMPLES_PER_STROKE`] samples of `dims` finite coordinates).
    pub(crate) fn from_checked_parts(t: Vec<f64>, p: Vec<f64>, dims: usize) -> Stroke {
        debug_assert_eq!(t.len() * dims, p.len());
        debug_assert!(t.windows(2).all(|w| w[1] > w[0]));
        Stroke {
            t,
            p,
            dims,
            pressure: Vec::new(),
        }
    }

    /// Samples `start..end` (a valid stroke stays valid: time still increases).
    pub(crate) fn slice(&self, start: usize, end: usize) -> Stroke {
        Stroke {
            t: self.t[start..end].to_vec(),
            p: self.p[start * self.dims..end * self.dims].to_vec(),
            dims: self.dims,
            pressure: self
                .pressure
                .get(start..end)
                .map_or_else(Vec::new, <[f64]>::to_vec),
        }
    }

    fn to_raw(&self) -> StrokeUpload {
        StrokeUpload {
            t: self.t.clone(),
            p: Positions::from_rows(self.p.chunks(self.dims)),
            pressure: self.pressure.clone(),
        }
    }
}

/// The two JSON readers of an upload's type, `from_json` (the default [`Limits`]) and
/// `from_json_with_limits`, over the function that validates its wire shape.
macro_rules! from_json_methods {
    ($what:literal, $validate:path) => {
        #[doc = concat!("Parses and validates ", $what, " under the default limits.")]
        pub fn from_json(text: &str) -> Result<Self, DemoError> {
            Self::from_json_with_limits(text, &Limits::default())
        }

        #[doc = concat!("Parses and validates ", $what, " under `limits`.")]
        pub fn from_json_with_limits(text: &str, limits: &Limits) -> Result<Self, DemoError> {
            let upload = serde_json::from_str(text).map_err(|e| DemoError::from_json(text, &e))?;
            $validate(upload, limits)
        }
    };
}

/// One demonstration: its strokes in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Demo {
    /// The strokes, in writing order.
    pub strokes: Vec<Stroke>,
}

impl Demo {
    from_json_methods!(
        "a single demonstration, `{\"strokes\": [...]}`",
        DemoUpload::validate_alone
    );

    /// Position dimension of the demo.
    pub fn dims(&self) -> usize {
        self.strokes.first().map_or(0, Stroke::dims)
    }

    /// Serializes the demo as `{"strokes": [...]}` with `p` arrays.
    pub fn to_json(&self) -> String {
        serde_json::to_string(&self.to_raw()).unwrap_or_default()
    }

    fn to_raw(&self) -> DemoUpload {
        DemoUpload {
            rate_hz: None,
            strokes: self.strokes.iter().map(Stroke::to_raw).collect(),
        }
    }
}

/// Parses and validates an upload in one pass: a demonstration set `{"demos": [...]}` or one
/// demonstration `{"strokes": [...]}`, under `limits`. What a server stores from a client.
pub fn demos_from_json(text: &str, limits: &Limits) -> Result<Vec<Demo>, DemoError> {
    DemoSet::from_json_with_limits(text, limits).map(|set| set.demos)
}

/// A set of demonstrations of one skill: every demo has the same strokes in the same order
/// and every position the same dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoSet {
    /// Name of the skill (e.g. "永").
    pub name: String,
    /// Units of the positions (metres unless said otherwise).
    pub units: String,
    /// The demonstrations.
    pub demos: Vec<Demo>,
}

impl DemoSet {
    /// Builds a set from already validated demonstrations, checking that they agree in
    /// stroke count and dimension.
    pub fn new(name: impl Into<String>, demos: Vec<Demo>) -> Result<Self, DemoError> {
        Self::with_limits(name, demos, &Limits::default())
    }

    /// Like [`DemoSet::new`] under explicit limits: a server that stores more than the
    /// default limits allow builds its jobs' sets under the limits it accepted them with.
    pub fn with_limits(
        name: impl Into<String>,
        demos: Vec<Demo>,
        limits: &Limits,
    ) -> Result<Self, DemoError> {
        let set = DemoSet {
            name: name.into(),
            units: "m".into(),
            demos,
        };
        set.check_consistency(limits)?;
        Ok(set)
    }

    from_json_methods!(
        "a demonstration set (architecture.md §1), `{\"demos\": [...]}`, or one demonstration \
         `{\"strokes\": [...]}` as a set of one,",
        Upload::validate
    );

    /// Position dimension of the set.
    pub fn dims(&self) -> usize {
        self.demos.first().map_or(0, Demo::dims)
    }

    /// Number of strokes of every demo.
    pub fn stroke_count(&self) -> usize {
        self.demos.first().map_or(0, |d| d.strokes.len())
    }

    /// Total number of samples.
    pub fn total_samples(&self) -> usize {
        self.demos
            .iter()
            .flat_map(|d| &d.strokes)
            .map(Stroke::len)
            .sum()
    }

    /// Serializes the set (architecture.md §1, with `p` arrays).
    pub fn to_json(&self) -> String {
        let raw = Upload {
            name: Some(self.name.clone()),
            units: Some(self.units.clone()),
            demos: Some(self.demos.iter().map(Demo::to_raw).collect()),
            ..Upload::default()
        };
        serde_json::to_string(&raw).unwrap_or_default()
    }

    /// Checks the cross-demo rules: at least one demo, equal stroke counts, one dimension,
    /// and the size limits.
    pub fn check_consistency(&self, limits: &Limits) -> Result<(), DemoError> {
        let first = self.demos.first().ok_or(DemoError::NoDemos)?;
        check_limit("demos in the set", self.demos.len(), limits.max_demos)?;
        let expected = first.strokes.len();
        let dims = first.dims();
        for (i, demo) in self.demos.iter().enumerate() {
            if demo.strokes.len() != expected {
                return Err(DemoError::StrokeCountMismatch {
                    location: format!("demos[{i}].strokes"),
                    expected,
                    found: demo.strokes.len(),
                });
            }
            if let Some((k, s)) = demo
                .strokes
                .iter()
                .enumerate()
                .find(|(_, s)| s.dims != dims)
            {
                return Err(DemoError::DimensionMismatch {
                    location: format!("demos[{i}].strokes[{k}].p[0]"),
                    expected: dims,
                    found: s.dims,
                });
            }
        }
        check_limit(
            "samples in the set",
            self.total_samples(),
            limits.max_total_samples,
        )
    }
}

/// A sample rate, if given, must be positive, finite and at most 1 MHz.
fn check_rate(location: &str, rate: Option<f64>) -> Result<Option<f64>, DemoError> {
    match rate {
        Some(r) if !(r > 0.0 && r <= 1e6) => Err(DemoError::InvalidRate {
            location: location.to_string(),
            value: r,
        }),
        other => Ok(other),
    }
}

fn check_limit(what: &str, found: usize, limit: usize) -> Result<(), DemoError> {
    if found > limit {
        return Err(DemoError::TooLarge {
            what: what.to_string(),
            limit,
            found,
        });
    }
    Ok(())
}

/// The rules of architecture.md §1 over the upload's shapes (`quill_wire::demo`), which
/// name the place of every fault.
trait SetRules {
    fn validate(self, limits: &Limits) -> Result<DemoSet, DemoError>;
}

trait DemoRules {
    fn validate_alone(self, limits: &Limits) -> Result<Demo, DemoError>;
    fn validate(self, location: &str, reading: &mut Reading) -> Result<Demo, DemoError>;
}

/// What a pass over one upload has read so far, and the limits it reads under.
pub(crate) struct Reading<'a> {
    /// The bounds of this upload.
    pub(crate) limits: &'a Limits,
    /// The position dimension, once the first sample has fixed it.
    pub(crate) dims: Option<usize>,
    /// Samples read so far in the set.
    pub(crate) samples: usize,
}

impl<'a> Reading<'a> {
    /// A pass that has read nothing yet.
    pub(crate) fn new(limits: &'a Limits) -> Self {
        Reading {
            limits,
            dims: None,
            samples: 0,
        }
    }
}

pub(crate) trait StrokeRules {
    fn validate(self, location: &str, reading: &mut Reading) -> Result<Stroke, DemoError>;
}

impl SetRules for Upload {
    /// A set when `demos` is given (it wins over `strokes`), else one demonstration as a set
    /// of one.
    fn validate(self, limits: &Limits) -> Result<DemoSet, DemoError> {
        let demos = match (self.demos, self.strokes) {
            (Some(uploads), _) => validate_demos(uploads, self.rate_hz, limits)?,
            (None, Some(strokes)) => vec![
                DemoUpload {
                    rate_hz: self.rate_hz,
                    strokes,
                }
                .validate_alone(limits)?,
            ],
            (None, None) => return Err(DemoError::NotDemonstrations),
        };
        let set = DemoSet {
            name: self.name.unwrap_or_else(|| "skill".into()),
            units: self.units.unwrap_or_else(|| "m".into()),
            demos,
        };
        set.check_consistency(limits)?;
        Ok(set)
    }
}

/// A set's demonstrations, each located as `demos[i]`, its untimed strokes at the set's
/// `rate_hz` unless it gives its own.
fn validate_demos(
    uploads: Vec<DemoUpload>,
    rate_hz: Option<f64>,
    limits: &Limits,
) -> Result<Vec<Demo>, DemoError> {
    if uploads.is_empty() {
        return Err(DemoError::NoDemos);
    }
    check_limit("demos in the set", uploads.len(), limits.max_demos)?;
    let mut reading = Reading::new(limits);
    let rate = check_rate("rate_hz", rate_hz)?;
    let mut demos = Vec::with_capacity(uploads.len());
    for (i, mut raw) in uploads.into_iter().enumerate() {
        let location = format!("demos[{i}]");
        if raw.rate_hz.is_none() {
            raw.rate_hz = rate;
        }
        demos.push(raw.validate(&location, &mut reading)?);
    }
    Ok(demos)
}

impl DemoRules for DemoUpload {
    /// Validates a demonstration that stands alone (not in a set), located as `demo`.
    fn validate_alone(self, limits: &Limits) -> Result<Demo, DemoError> {
        self.validate("demo", &mut Reading::new(limits))
    }

    fn validate(self, location: &str, reading: &mut Reading) -> Result<Demo, DemoError> {
        if self.strokes.is_empty() {
            return Err(DemoError::NoStrokes {
                location: location.to_string(),
            });
        }
        check_limit(
            &format!("strokes in {location}"),
            self.strokes.len(),
            reading.limits.max_strokes,
        )?;
        let rate = check_rate(&format!("{location}.rate_hz"), self.rate_hz)?;
        let mut strokes: Vec<Stroke> = Vec::with_capacity(self.strokes.len());
        for (k, mut raw) in self.strokes.into_iter().enumerate() {
            let here = format!("{location}.strokes[{k}]");
            if raw.t.is_empty() && !raw.p.is_empty() {
                // An untimed recording: one clock through the demo at the given rate, each
                // stroke one sample period after the previous one ends.
                let rate = rate.ok_or(DemoError::MissingTime {
                    location: here.clone(),
                })?;
                check_limit(
                    &format!("samples in {here}"),
                    raw.p.len(),
                    reading.limits.max_samples_per_stroke,
                )?;
                let t0 = strokes
                    .last()
                    .map_or(0.0, |s: &Stroke| s.t[s.t.len() - 1] + 1.0 / rate);
                raw.t = (0..raw.p.len()).map(|i| t0 + i as f64 / rate).collect();
            }
            reading.samples += raw.t.len();
            check_limit(
                "samples in the set",
                reading.samples,
                reading.limits.max_total_samples,
            )?;
            strokes.push(raw.validate(&here, reading)?);
        }
        Ok(Demo { strokes })
    }
}

impl StrokeRules for StrokeUpload {
    fn validate(self, location: &str, reading: &mut Reading) -> Result<Stroke, DemoError> {
        check_limit(
            &format!("samples in {location}"),
            self.t.len().max(self.p.len()),
            reading.limits.max_samples_per_stroke,
        )?;
        if self.t.len() != self.p.len() {
            return Err(DemoError::LengthMismatch {
                location: location.to_string(),
                times: self.t.len(),
                positions: self.p.len(),
            });
        }
        if self.t.len() < MIN_SAMPLES_PER_STROKE {
            return Err(DemoError::TooFewSamples {
                location: location.to_string(),
                found: self.t.len(),
                minimum: MIN_SAMPLES_PER_STROKE,
            });
        }
        for (j, &t) in self.t.iter().enumerate() {
            TIME.check(t, || format!("{location}.t[{j}]"))?;
            if j > 0 && t <= self.t[j - 1] {
                return Err(DemoError::NonIncreasingTime {
                    location: format!("{location}.t[{j}]"),
                    previous: self.t[j - 1],
                    current: t,
                });
            }
            if j > 0 && t - self.t[j - 1] < MIN_TIME_STEP_S {
                return Err(TIME_STEP.error(format!("{location}.t[{j}]"), t - self.t[j - 1]));
            }
        }
        let duration = self.t[self.t.len() - 1] - self.t[0];
        if duration > MAX_STROKE_DURATION_S {
            return Err(STROKE_DURATION.error(format!("{location}.t"), duration));
        }
        let expected = match reading.dims {
            Some(d) => d,
            None => {
                let d = self.p.rows().next().map_or(0, <[f64]>::len);
                if d == 0 {
                    return Err(DemoError::EmptyPosition {
                        location: format!("{location}.p[0]"),
                    });
                }
                check_limit("position dimension", d, reading.limits.max_dims)?;
                reading.dims = Some(d);
                d
            }
        };
        for (j, point) in self.p.rows().enumerate() {
            if point.len() != expected {
                return Err(if point.is_empty() {
                    DemoError::EmptyPosition {
                        location: format!("{location}.p[{j}]"),
                    }
                } else {
                    DemoError::DimensionMismatch {
                        location: format!("{location}.p[{j}]"),
                        expected,
                        found: point.len(),
                    }
                });
            }
            for (c, &x) in point.iter().enumerate() {
                POSITION.check(x, || format!("{location}.p[{j}][{c}]"))?;
            }
        }
        if !self.pressure.is_empty() {
            if self.pressure.len() != self.t.len() {
                return Err(DemoError::PressureLength {
                    location: format!("{location}.pressure"),
                    times: self.t.len(),
                    found: self.pressure.len(),
                });
            }
            if let Some(j) = self
                .pressure
                .iter()
                .position(|x| !(x.is_finite() && (0.0..=1.0).contains(x)))
            {
                return Err(DemoError::InvalidPressure {
                    location: format!("{location}.pressure[{j}]"),
                    value: self.pressure[j],
                });
            }
        }
        // Every row is `expected` long: the values are the stroke's, row after row.
        let flat = self.p.into_values();
        Ok(Stroke {
            t: self.t,
            p: flat,
            dims: expected,
            pressure: self.pressure,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stroke_json(n: usize, t0: f64) -> String {
        let t: Vec<String> = (0..n)
            .map(|i| format!("{}", t0 + i as f64 * 0.01))
            .collect();
        let p: Vec<String> = (0..n)
            .map(|i| format!("[{}, {}]", i as f64 * 0.001, 0.05))
            .collect();
        format!(r#"{{"t": [{}], "p": [{}]}}"#, t.join(","), p.join(","))
    }

    fn set_json(demos: &[Vec<String>]) -> String {
        let d: Vec<String> = demos
            .iter()
            .map(|s| format!(r#"{{"strokes": [{}]}}"#, s.join(",")))
            .collect();
        format!(r#"{{"name": "test", "demos": [{}]}}"#, d.join(","))
    }

    /// `assert!(matches!(error, pattern))` that prints the error when it does not match.
    macro_rules! assert_error {
        ($error:expr, $pattern:pat) => {
            assert!(matches!($error, $pattern), "{}", $error)
        };
    }

    fn error(text: &str) -> DemoError {
        DemoSet::from_json(text).expect_err("should be rejected")
    }

    #[test]
    fn an_upload_is_a_set_or_one_demo_told_apart_in_one_parse() {
        let set = set_json(&[vec![stroke_json(8, 0.0)], vec![stroke_json(9, 0.0)]]);
        let demos = demos_from_json(&set, &Limits::default()).expect("a set");
        assert_eq!(demos.len(), 2);
        assert_eq!(demos[1].strokes[0].len(), 9);
        let one = format!(r#"{{"strokes": [{}]}}"#, stroke_json(8, 0.0));
        let demos = demos_from_json(&one, &Limits::default()).expect("one demo");
        assert_eq!(demos, vec![Demo::from_json(&one).expect("valid")]);
        // Wherever a set is read, one demonstration is a set of one.
        let named = format!(r#"{{"name": "一", "strokes": [{}]}}"#, stroke_json(8, 0.0));
        let of_one = DemoSet::from_json(&named).expect("a set of one");
        assert_eq!((of_one.name.as_str(), of_one.demos.len()), ("一", 1));
        assert_eq!(of_one.demos[0], Demo::from_json(&named).expect("valid"));
        assert!(matches!(
            demos_from_json(r#"{"name": "x"}"#, &Limits::default()),
            Err(DemoError::NotDemonstrations)
        ));
        assert!(matches!(
            demos_from_json("[1, 2]", &Limits::default()),
            Err(DemoError::Json { .. })
        ));
        let small = Limits {
            max_total_samples: 10,
            ..Limits::default()
        };
        assert!(matches!(
            demos_from_json(&set, &small),
            Err(DemoError::TooLarge { .. })
        ));
        // Errors name the place as the single parsers do.
        let bad = format!(
            r#"{{"strokes": [{}, {}]}}"#,
            stroke_json(8, 0.0),
            stroke_json(3, 1.0)
        );
        let message = demos_from_json(&bad, &Limits::default())
            .expect_err("too short")
            .to_string();
        assert!(message.starts_with("demo.strokes[1]"), "{message}");
    }

    #[test]
    fn nan_is_said_to_be_no_json_and_the_position_is_given_once() {
        let text =
            r#"{"demos": [{"strokes": [{"t": [0, 1, 2, 3, 4, 5, 6, 7], "p": [[0, NaN]]}]}]}"#;
        let message = error(text).to_string();
        assert!(
            message.starts_with("invalid JSON at line 1, column "),
            "{message}"
        );
        assert!(
            message.contains("NaN and infinities are not JSON numbers"),
            "{message}"
        );
        assert_eq!(message.matches("line").count(), 1, "{message}");
        let message = error(r#"{"demos": [}"#).to_string();
        assert!(!message.contains("NaN"), "{message}");
        assert_eq!(message.matches("column").count(), 1, "{message}");
    }

    #[test]
    fn positions_times_and_steps_beyond_any_recording_are_refused_by_place() {
        let stroke = r#"{"t": [0, 1, 2, 3, 4, 5, 6, 7], "p": [[0, -2000], [1, 0], [2, 0], [3, 0], [4, 0], [5, 0], [6, 0], [7, 0]]}"#.to_string();
        let message = error(&set_json(&[vec![stroke]])).to_string();
        assert!(
            message.starts_with("demos[0].strokes[0].p[0][1]: position -2e3 m is beyond ±1e3 m"),
            "{message}"
        );
        let message = error(&set_json(&[vec![stroke_json(8, 1e11)]])).to_string();
        assert!(
            message.starts_with("demos[0].strokes[0].t[0]: time 1e11 s is beyond ±1e10 s"),
            "{message}"
        );
        let close = r#"{"demos": [{"strokes": [{"t": [0, 1e-7, 1, 2, 3, 4, 5, 6], "p": [[0],[1],[2],[3],[4],[5],[6],[7]]}]}]}"#;
        let message = error(close).to_string();
        assert!(
            message.starts_with("demos[0].strokes[0].t[1]: time step 1e-7 s is below 1e-6 s"),
            "{message}"
        );
        // At the bounds, accepted.
        let edge = r#"{"demos": [{"strokes": [{"t": [0, 1e-6, 1, 2, 3, 4, 5, 3600], "p": [[1000],[-1000],[2],[3],[4],[5],[6],[7]]}]}]}"#;
        assert!(DemoSet::from_json(edge).is_ok());
    }

    #[test]
    fn pressure_is_kept_where_given_and_checked() {
        let text = r#"{"strokes": [{"t": [0,1,2,3,4,5,6,7], "p": [[0],[1],[2],[3],[4],[5],[6],[7]], "pressure": [0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 1]}]}"#;
        let demo = Demo::from_json(text).expect("valid");
        assert_eq!(demo.strokes[0].pressure().map(<[f64]>::len), Some(8));
        assert_eq!(Demo::from_json(&demo.to_json()).expect("round trip"), demo);
        let without =
            r#"{"strokes": [{"t": [0,1,2,3,4,5,6,7], "p": [[0],[1],[2],[3],[4],[5],[6],[7]]}]}"#;
        let plain = Demo::from_json(without).expect("valid");
        assert_eq!(plain.strokes[0].pressure(), None);
        assert!(!plain.to_json().contains("pressure"));
        let short = text.replace("0.6, 1]", "0.6]");
        let message = Demo::from_json(&short).expect_err("7 of 8").to_string();
        assert!(
            message.starts_with("demo.strokes[0].pressure: 7 pressures for 8 time stamps"),
            "{message}"
        );
        let high = text.replace("0.6, 1]", "0.6, 1.5]");
        let message = Demo::from_json(&high).expect_err("above 1").to_string();
        assert!(
            message.starts_with("demo.strokes[0].pressure[7]: pressure 1.5 is not between 0 and 1"),
            "{message}"
        );
    }

    #[test]
    fn accepts_xy_alias_any_dimension_and_ignores_unknown_fields() {
        let text = r#"{"name": "永", "units": "m", "meta": {"x": 1}, "reference": {},
            "demos": [{"pen_up": [], "strokes": [{"t": [0,1,2,3,4,5,6,7], "xy": [[0,0],[1,0],[2,0],[3,0],[4,0],[5,0],[6,0],[7,1]], "extra": 3}]}]}"#;
        let set = DemoSet::from_json(text).expect("valid");
        assert_eq!(set.name, "永");
        assert_eq!(set.dims(), 2);
        assert_eq!(set.demos[0].strokes[0].point(7), &[7.0, 1.0]);
        let three = r#"{"demos": [{"strokes": [{"t": [0,1,2,3,4,5,6,7], "p": [[0,0,0],[1,0,0],[2,0,0],[3,0,0],[4,0,0],[5,0,0],[6,0,0],[7,1,2]]}]}]}"#;
        assert_eq!(DemoSet::from_json(three).expect("3-D").dims(), 3);
        let one = r#"{"demos": [{"strokes": [{"t": [0,1,2,3,4,5,6,7], "p": [[0],[1],[2],[3],[4],[5],[6],[7]]}]}]}"#;
        assert_eq!(DemoSet::from_json(one).expect("1-D").dims(), 1);
    }

    #[test]
    fn untimed_strokes_take_their_times_from_the_rate() {
        let p = "[[0,0],[1,0],[2,0],[3,0],[4,0],[5,0],[6,0],[7,1]]";
        let text = format!(
            r#"{{"rate_hz": 50, "demos": [{{"strokes": [{{"p": {p}}}, {{"p": {p}}}]}},
                {{"rate_hz": 10, "strokes": [{{"p": {p}}}, {{"t": [0,1,2,3,4,5,6,7], "p": {p}}}]}}]}}"#
        );
        let set = DemoSet::from_json(&text).expect("untimed set");
        let a = &set.demos[0].strokes;
        assert!((a[0].times()[7] - 7.0 / 50.0).abs() < 1e-12);
        assert!(
            (a[1].times()[0] - 8.0 / 50.0).abs() < 1e-12,
            "one clock through the demo"
        );
        assert!(
            (set.demos[1].strokes[0].times()[1] - 0.1).abs() < 1e-12,
            "the demo's rate"
        );
        assert_eq!(set.demos[1].strokes[1].times()[7], 7.0, "given times win");
        let e = error(&format!(r#"{{"demos": [{{"strokes": [{{"p": {p}}}]}}]}}"#));
        assert_eq!(
            e,
            DemoError::MissingTime {
                location: "demos[0].strokes[0]".into()
            }
        );
        let e = error(&format!(
            r#"{{"rate_hz": -3, "demos": [{{"strokes": [{{"p": {p}}}]}}]}}"#
        ));
        assert!(e.to_string().starts_with("rate_hz: -3 is not"), "{e}");
        let one = Demo::from_json(&format!(r#"{{"rate_hz": 100, "strokes": [{{"p": {p}}}]}}"#))
            .expect("one untimed demo");
        assert!((one.strokes[0].duration() - 0.07).abs() < 1e-12);
    }

    #[test]
    fn round_trips_through_json() {
        let text = set_json(&[vec![stroke_json(10, 0.0)], vec![stroke_json(12, 3.0)]]);
        let set = DemoSet::from_json(&text).expect("valid");
        assert_eq!(DemoSet::from_json(&set.to_json()).expect("again"), set);
        let demo = Demo::from_json(&set.demos[1].to_json()).expect("single demo");
        assert_eq!(demo, set.demos[1]);
    }

    #[test]
    fn rejects_invalid_json_with_its_position() {
        let e = error("{\n  \"demos\": [ oops ] }");
        assert_error!(e, DemoError::Json { line: 2, .. });
        assert!(matches!(
            error(r#"{"demos": [{"strokes": [{"t": [0, null]}]}]}"#),
            DemoError::Json { .. }
        ));
        // JSON has no NaN, and numbers beyond f64 are rejected by the reader.
        assert!(matches!(
            error(r#"{"demos": [{"strokes": [{"t": [1e400], "p": [[0]]}]}]}"#),
            DemoError::Json { .. }
        ));
    }

    #[test]
    fn rejects_an_empty_set_and_a_demo_without_strokes() {
        assert_eq!(error(r#"{"demos": []}"#), DemoError::NoDemos);
        let e = error(r#"{"demos": [{"strokes": []}]}"#);
        assert_eq!(e.to_string(), "demos[0]: the demo has no strokes");
    }

    #[test]
    fn rejects_mismatched_and_short_strokes_saying_where() {
        let two_and_one = set_json(&[
            vec![stroke_json(10, 0.0), stroke_json(10, 1.0)],
            vec![stroke_json(10, 0.0)],
        ]);
        let nine_times_eight_positions = r#"{"demos": [{"strokes": [{"t": [0,1,2,3,4,5,6,7,8], "p": [[0],[1],[2],[3],[4],[5],[6],[7]]}]}]}"#;
        let seven_samples = set_json(&[vec![stroke_json(7, 0.0)]]);
        type Kind = fn(&DemoError) -> bool;
        let cases: [(&str, Kind, &str); 3] = [
            (
                &two_and_one,
                |e| matches!(e, DemoError::StrokeCountMismatch { .. }),
                "demos[1].strokes: has 1 strokes but demos[0] has 2; every demo of a set must have the same strokes",
            ),
            (
                nine_times_eight_positions,
                |e| matches!(e, DemoError::LengthMismatch { .. }),
                "demos[0].strokes[0]: 9 time stamps but 8 positions; `t` and `p` must have one entry per sample",
            ),
            (
                &seven_samples,
                |e| matches!(e, DemoError::TooFewSamples { .. }),
                "demos[0].strokes[0]: 7 samples, at least 8 are needed per stroke",
            ),
        ];
        for (text, kind, said) in cases {
            let e = error(text);
            assert!(kind(&e), "{e:?}");
            assert_eq!(e.to_string(), said);
        }
    }

    #[test]
    fn rejects_non_increasing_time_naming_the_sample() {
        let e = error(
            r#"{"demos": [{"strokes": [{"t": [0,1,2,3,3,5,6,7], "p": [[0],[1],[2],[3],[4],[5],[6],[7]]}]}]}"#,
        );
        assert_eq!(
            e.to_string(),
            "demos[0].strokes[0].t[4]: time 3 s is not greater than the previous sample's 3 s; time must increase strictly within a stroke"
        );
    }

    #[test]
    fn rejects_non_finite_values_built_in_code() {
        let mut p: Vec<Vec<f64>> = (0..8).map(|i| vec![i as f64, 0.0]).collect();
        p[5][1] = f64::NAN;
        let e = Stroke::new((0..8).map(f64::from).collect(), p).expect_err("NaN");
        assert_eq!(e.to_string(), "strokes[0].p[5][1]: value NaN is not finite");
        let mut t: Vec<f64> = (0..8).map(f64::from).collect();
        t[2] = f64::INFINITY;
        let p: Vec<Vec<f64>> = (0..8).map(|i| vec![i as f64]).collect();
        let e = Stroke::new(t, p).expect_err("inf");
        assert_error!(e, DemoError::NonFinite { .. });
    }

    #[test]
    fn rejects_positions_that_are_not_rows_of_numbers() {
        let t = r#""t": [0,1,2,3,4,5,6,7]"#;
        for (p, said) in [
            (r#""p": [0,1,2,3,4,5,6,7]"#, "expected a sequence"),
            (
                r#""p": [[0,0],[1,"x"],[2,0],[3,0],[4,0],[5,0],[6,0],[7,0]]"#,
                "expected f64",
            ),
            (r#""p": 3"#, "expected a sequence"),
        ] {
            let e = error(&format!(r#"{{"demos": [{{"strokes": [{{{t}, {p}}}]}}]}}"#));
            assert_error!(e, DemoError::Json { .. });
            assert!(e.to_string().contains(said), "{p}: {e}");
        }
    }

    #[test]
    fn rejects_mixed_and_empty_dimensions() {
        let e = error(
            r#"{"demos": [{"strokes": [{"t": [0,1,2,3,4,5,6,7], "p": [[0,0],[1,0],[2,0],[3],[4,0],[5,0],[6,0],[7,0]]}]}]}"#,
        );
        assert_error!(e, DemoError::DimensionMismatch { .. });
        let said =
            "demos[0].strokes[0].p[3]: position has 1 coordinates but the set's positions have 2";
        assert_eq!(e.to_string(), said);
        let e = error(
            r#"{"demos": [{"strokes": [{"t": [0,1,2,3,4,5,6,7], "p": [[],[],[],[],[],[],[],[]]}]}]}"#,
        );
        assert_error!(e, DemoError::EmptyPosition { .. });
        // Across demos too.
        let a = stroke_json(10, 0.0);
        let b = r#"{"t": [0,1,2,3,4,5,6,7], "p": [[0],[1],[2],[3],[4],[5],[6],[7]]}"#.to_string();
        let e = error(&set_json(&[vec![a], vec![b]]));
        assert_error!(e, DemoError::DimensionMismatch { .. });
    }

    #[test]
    fn enforces_size_limits() {
        let limits = Limits {
            max_samples_per_stroke: 9,
            ..Limits::default()
        };
        let e = DemoSet::from_json_with_limits(&set_json(&[vec![stroke_json(10, 0.0)]]), &limits)
            .expect_err("too long");
        assert_error!(e, DemoError::TooLarge { .. });
        let said = "samples in demos[0].strokes[0]: 10 exceeds the limit of 9";
        assert_eq!(e.to_string(), said);
        let limits = Limits {
            max_demos: 1,
            ..Limits::default()
        };
        let text = set_json(&[vec![stroke_json(10, 0.0)], vec![stroke_json(10, 0.0)]]);
        let e = DemoSet::from_json_with_limits(&text, &limits).expect_err("too many");
        assert_error!(e, DemoError::TooLarge { .. });
        let limits = Limits {
            max_total_samples: 15,
            ..Limits::default()
        };
        let e = DemoSet::from_json_with_limits(&text, &limits).expect_err("too many samples");
        assert_error!(e, DemoError::TooLarge { .. });
    }

    #[test]
    fn reads_csv_with_named_and_numbered_columns() {
        let mut text = String::from("demo,stroke,t,x,y\n");
        for d in 0..2 {
            for k in 0..2 {
                for i in 0..9 {
                    text += &format!(
                        "{d},{k},{},{},{}\n",
                        i as f64 * 0.01,
                        i as f64 * 0.001,
                        k as f64
                    );
                }
            }
        }
        let set = DemoSet::from_csv("c", &text).expect("valid CSV");
        assert_eq!(set.demos.len(), 2);
        assert_eq!(set.stroke_count(), 2);
        assert_eq!(set.demos[1].strokes[1].point(8), &[0.008, 1.0]);
        let numbered = text.replacen("demo,stroke,t,x,y", "demo,stroke,t,p0,p1", 1);
        assert_eq!(DemoSet::from_csv("c", &numbered).expect("p0,p1"), set);
    }

    #[test]
    fn rejects_bad_csv_with_the_line() {
        let bad_header = DemoSet::from_csv("c", "demo,t,x\n0,0,0\n").expect_err("header");
        assert!(
            matches!(bad_header, DemoError::Csv { line: 1, .. }),
            "{bad_header}"
        );
        let mut text = String::from("demo,stroke,t,x\n");
        for i in 0..8 {
            text += &format!(
                "a,0,{i},{}\n",
                if i == 3 {
                    "abc".to_string()
                } else {
                    i.to_string()
                }
            );
        }
        let e = DemoSet::from_csv("c", &text).expect_err("not a number");
        assert_eq!(
            e.to_string(),
            "invalid CSV at line 5: column `x`: `abc` is not a number"
        );
        let e = DemoSet::from_csv("c", "demo,stroke,t,x\na,0,0\n").expect_err("short row");
        assert_error!(e, DemoError::Csv { line: 2, .. });
        let e = DemoSet::from_csv("c", "demo,stroke,t,x\na,0,0,NaN\n").expect_err("NaN");
        assert!(e.to_string().contains("not finite"), "{e}");
        let mut gap = String::from("demo,stroke,t,x\n");
        for i in 0..8 {
            gap += &format!("a,1,{i},{i}\n");
        }
        let e = DemoSet::from_csv("c", &gap).expect_err("no stroke 0");
        assert!(e.to_string().contains("no stroke 0"), "{e}");
        let mut backwards = String::from("demo,stroke,t,x\n");
        for i in (0..8).rev() {
            backwards += &format!("a,0,{i},{i}\n");
        }
        let e = DemoSet::from_csv("c", &backwards).expect_err("time");
        assert_error!(e, DemoError::NonIncreasingTime { .. });
    }
}
