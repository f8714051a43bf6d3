//! Learning settings (`LearnConfig`): what the CLI flags, the server's per-job overrides and
//! the skill JSON's `config` object all mean. Defaults follow acag-spec §16.

use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize, Serializer};

use crate::align::Alignment;
use crate::dmp::DmpSettings;
use crate::error::LearnError;
use crate::input::selection::SelectionMode;
use crate::mixture::acag::AcagSettings;
use crate::mixture::capacity::CapacitySettings;
use crate::mixture::coreset::CoresetSettings;
use crate::regression::gmr::VarianceMode;

/// Which mixture model is fitted per output coordinate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// Conventional Gaussian mixture.
    Gmm,
    /// Generalized mixture of Gaussians and active curve axis Gaussians (AcaG): the default.
    #[default]
    Ggmm,
}

impl ModelKind {
    /// Lower-case name as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Gmm => "gmm",
            ModelKind::Ggmm => "ggmm",
        }
    }
}

/// The number of mixture components: from the data (the default), fixed, or chosen by BIC
/// over `1..=max_components`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ComponentCount {
    /// Exactly this many (fewer if components die during EM).
    Fixed(usize),
    /// The K in `1..=max_components` with the lowest BIC, per mixture.
    Auto,
    /// As many as the demonstrations resolve, per mixture (`capacity`, see
    /// [`crate::mixture::capacity`]): the default.
    #[default]
    Data,
}

impl std::str::FromStr for ComponentCount {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "auto" => return Ok(ComponentCount::Auto),
            "data" => return Ok(ComponentCount::Data),
            _ => {}
        }
        s.parse()
            .map(ComponentCount::Fixed)
            .map_err(|_| format!("`{s}` is neither a whole number nor `data` or `auto`"))
    }
}

impl std::fmt::Display for ComponentCount {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ComponentCount::Fixed(k) => write!(f, "{k}"),
            ComponentCount::Auto => f.write_str("auto"),
            ComponentCount::Data => f.write_str("data"),
        }
    }
}

impl Serialize for ComponentCount {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ComponentCount::Fixed(k) => s.serialize_u64(*k as u64),
            other => s.serialize_str(&other.to_string()),
        }
    }
}

impl<'de> Deserialize<'de> for ComponentCount {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct CountVisitor;
        impl Visitor<'_> for CountVisitor {
            type Value = ComponentCount;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a positive whole number, \"data\" or \"auto\"")
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
                Ok(ComponentCount::Fixed(
                    usize::try_from(v).map_err(E::custom)?,
                ))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
                usize::try_from(v)
                    .map(ComponentCount::Fixed)
                    .map_err(|_| E::custom("components must be positive"))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
                v.parse().map_err(E::custom)
            }
        }
        d.deserialize_any(CountVisitor)
    }
}

/// Every setting of a learning run. Serialized as the skill's `config`; unknown fields are
/// rejected so that a misspelt override is an error, not silently ignored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnConfig {
    /// `gmm` or `ggmm`.
    pub model: ModelKind,
    /// Components per mixture: `data` (from the demonstrations, see `capacity`), a number,
    /// or `auto` (BIC).
    pub components: ComponentCount,
    /// How the data-driven component and DMP basis counts are chosen.
    pub capacity: CapacitySettings,
    /// When a mixture is fitted to a weighted coreset of its points, and how fine it is.
    pub coreset: CoresetSettings,
    /// Which demonstrations are learned from when they are not all one motion.
    pub selection: SelectionMode,
    /// Largest K tried by `auto`.
    pub max_components: usize,
    /// EM iteration cap (the paper used a fixed 10).
    pub iterations: usize,
    /// EM absolute tolerance per point (acag-spec §8.5).
    pub tolerance_abs: f64,
    /// EM relative tolerance (acag-spec §8.5).
    pub tolerance_rel: f64,
    /// k-means++ restarts of the whole EM, keeping the best log-likelihood.
    pub restarts: usize,
    /// Over-relaxed EM steps where EM crawls (`lfd::overrelax`, a deviation from
    /// acag-spec §7 for speed); `false` runs plain EM, as the paper does.
    pub overrelaxed_em: bool,
    /// Seed of the first restart.
    pub seed: u64,
    /// The working rate (Hz): strokes recorded faster are averaged down to it by a whole
    /// factor before learning (see `rate`).
    pub max_rate_hz: f64,
    /// Time alignment of the demonstrations.
    pub align: Alignment,
    /// DTW band as a fraction of normalised time.
    pub dtw_band: f64,
    /// Time stretch γ after z-scoring (acag-spec §2).
    pub time_stretch: f64,
    /// Variance floor relative to the data's variance (acag-spec §7).
    pub regularization: f64,
    /// GMR grid step (s).
    pub gmr_dt: f64,
    /// How the GMR variance is formed.
    pub variance: VarianceMode,
    /// AcaG settings of the generalized mixture.
    pub acag: AcagSettings,
    /// Fraction of each stroke's duration over which the GMR mean's ends are moved onto the
    /// aligned demonstrations' mean start and end before the DMP fit (`end_pin`); 0 fits the
    /// DMP to the GMR mean as it is.
    pub end_pin: f64,
    /// Weight of the demonstrations' time-aligned pointwise mean in the mean the DMP
    /// follows (`lfd::aligned_mean`), in `[0, 1]`: 0 follows GMR's conditional mean alone,
    /// as the paper does; 1 the aligned mean alone. `gmr.mean` reports the blend.
    pub aligned_mean_weight: f64,
    /// DMP settings.
    pub dmp: DmpSettings,
    /// Sample step of rollouts (s).
    pub rollout_dt: f64,
}

impl Default for LearnConfig {
    fn default() -> Self {
        LearnConfig {
            model: ModelKind::Ggmm,
            components: ComponentCount::Data,
            capacity: CapacitySettings::default(),
            coreset: CoresetSettings::default(),
            selection: SelectionMode::Largest,
            max_components: 10,
            iterations: 200,
            tolerance_abs: 1e-4,
            tolerance_rel: 1e-10,
            restarts: 3,
            overrelaxed_em: true,
            seed: 0,
            max_rate_hz: 250.0,
            align: Alignment::Dtw,
            dtw_band: 0.2,
            time_stretch: 3.0,
            regularization: 1e-6,
            gmr_dt: 0.01,
            variance: VarianceMode::Total,
            acag: AcagSettings::default(),
            end_pin: 0.2,
            aligned_mean_weight: 0.5,
            dmp: DmpSettings::default(),
            rollout_dt: 0.01,
        }
    }
}

impl LearnConfig {
    /// Checks every range, naming the setting at fault.
    pub fn check(&self) -> Result<(), LearnError> {
        use crate::error::bad_setting as bad;
        let positive = |x: f64| x.is_finite() && x > 0.0;
        match self.components {
            ComponentCount::Fixed(k) if !(1..=64).contains(&k) => {
                return bad(
                    "components",
                    "must be between 1 and 64, \"data\" or \"auto\"",
                );
            }
            _ => {}
        }
        if !(1..=64).contains(&self.max_components) {
            return bad("max_components", "must be between 1 and 64");
        }
        if !(1..=10_000).contains(&self.iterations) {
            return bad("iterations", "must be between 1 and 10000");
        }
        if !(self.tolerance_abs >= 0.0 && self.tolerance_abs.is_finite()) {
            return bad("tolerance_abs", "must be a non-negative number");
        }
        if !(self.tolerance_rel >= 0.0 && self.tolerance_rel.is_finite()) {
            return bad("tolerance_rel", "must be a non-negative number");
        }
        if !(1..=100).contains(&self.restarts) {
            return bad("restarts", "must be between 1 and 100");
        }
        if !(self.max_rate_hz >= 10.0 && self.max_rate_hz <= 100_000.0) {
            return bad("max_rate_hz", "must lie in [10, 100000] Hz");
        }
        if !(self.dtw_band > 0.0 && self.dtw_band <= 1.0) {
            return bad("dtw_band", "must lie in (0, 1]");
        }
        if !(positive(self.time_stretch) && self.time_stretch <= 100.0) {
            return bad("time_stretch", "must lie in (0, 100]");
        }
        if !(positive(self.regularization) && self.regularization < 1.0) {
            return bad("regularization", "must lie in (0, 1)");
        }
        if !(self.gmr_dt >= 1e-4 && self.gmr_dt <= 1.0) {
            return bad("gmr_dt", "must lie in [0.0001, 1] s");
        }
        if !(self.end_pin >= 0.0 && self.end_pin <= 0.5) {
            return bad(
                "end_pin",
                "must lie in [0, 0.5] (a fraction of the stroke's duration)",
            );
        }
        if !(self.aligned_mean_weight >= 0.0 && self.aligned_mean_weight <= 1.0) {
            return bad("aligned_mean_weight", "must lie in [0, 1]");
        }
        if !(self.rollout_dt >= 1e-4 && self.rollout_dt <= 1.0) {
            return bad("rollout_dt", "must lie in [0.0001, 1] s");
        }
        match self.acag.curvature_test {
            crate::mixture::acag::CurvatureTest::ScaleFree { epsilon }
            | crate::mixture::acag::CurvatureTest::Raw { epsilon }
                if !(epsilon >= 0.0 && epsilon.is_finite()) =>
            {
                return bad(
                    "acag.curvature_test.epsilon",
                    "must be a non-negative number",
                );
            }
            _ => {}
        }
        self.capacity.check()?;
        self.coreset.check()?;
        self.dmp.check()
    }

    /// Parses a (partial) JSON config over the defaults, e.g. a job's overrides.
    pub fn from_json(text: &str) -> Result<Self, LearnError> {
        let config: LearnConfig = serde_json::from_str(text).map_err(|e| LearnError::Config {
            setting: "config",
            reason: e.to_string(),
        })?;
        config.check()?;
        Ok(config)
    }

    /// Applies the fields of `overrides` (a JSON object) on top of `self`.
    pub fn with_overrides(&self, overrides: &serde_json::Value) -> Result<Self, LearnError> {
        let mut base = serde_json::to_value(self).map_err(|e| LearnError::Config {
            setting: "config",
            reason: e.to_string(),
        })?;
        merge(&mut base, overrides);
        let config = read_settings(base)?;
        config.check()?;
        Ok(config)
    }
}

/// A [`LearnConfig`] that passed [`LearnConfig::check`]. It is made only by checking, so a
/// value of this type is the proof: a server checks a skill's or a job's settings once, when
/// they arrive, and stores, queues and learns with this type, never with an unchecked one.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
#[serde(transparent)]
pub struct CheckedConfig(LearnConfig);

impl CheckedConfig {
    /// Checks `config`.
    pub fn new(config: LearnConfig) -> Result<Self, LearnError> {
        config.check()?;
        Ok(CheckedConfig(config))
    }

    /// Applies `overrides` (a JSON object of settings) and checks the result.
    pub fn with_overrides(&self, overrides: &serde_json::Value) -> Result<Self, LearnError> {
        self.0.with_overrides(overrides).map(CheckedConfig)
    }

    /// Reads a stored config (a complete `LearnConfig` as JSON) and checks it again: what
    /// comes back from storage is data from outside this process.
    pub fn from_stored(stored: &serde_json::Value) -> Result<Self, LearnError> {
        let config = read_settings(stored.clone())?;
        Self::new(config)
    }

    /// The settings.
    pub fn get(&self) -> &LearnConfig {
        &self.0
    }

    /// The settings as the JSON object that is stored and shown.
    pub fn to_value(&self) -> serde_json::Value {
        serde_json::to_value(&self.0).unwrap_or(serde_json::Value::Null)
    }
}

impl std::ops::Deref for CheckedConfig {
    type Target = LearnConfig;

    fn deref(&self) -> &LearnConfig {
        &self.0
    }
}

/// Reads settings from JSON; a value of the wrong type is an error that names the setting
/// by its path (`dmp.basis`), which serde's own message does not.
fn read_settings(value: serde_json::Value) -> Result<LearnConfig, LearnError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        LearnError::Config {
            setting: "config",
            reason: if path.is_empty() || path == "." {
                inner.to_string()
            } else {
                format!("`{path}`: {inner}")
            },
        }
    })
}

fn merge(base: &mut serde_json::Value, overrides: &serde_json::Value) {
    match (base, overrides) {
        (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
            for (key, value) in o {
                match b.get_mut(key) {
                    Some(slot) if slot.is_object() && value.is_object() => merge(slot, value),
                    _ => {
                        b.insert(key.clone(), value.clone());
                    }
                }
            }
        }
        (b, o) => *b = o.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_checked_config_is_only_made_by_checking() {
        let defaults = CheckedConfig::default();
        assert_eq!(defaults.get(), &LearnConfig::default());
        assert!(CheckedConfig::new(LearnConfig::default()).is_ok());
        let stored = defaults.to_value();
        assert_eq!(
            CheckedConfig::from_stored(&stored).ok(),
            Some(defaults.clone())
        );
        let mut bad = stored.clone();
        bad["iterations"] = 0.into();
        assert!(CheckedConfig::from_stored(&bad).is_err());
        assert!(
            defaults
                .with_overrides(&serde_json::json!({"components": 0}))
                .is_err()
        );
        let five = defaults
            .with_overrides(&serde_json::json!({"components": 5}))
            .ok();
        assert_eq!(five.map(|c| c.components), Some(ComponentCount::Fixed(5)));
    }

    #[test]
    fn defaults_are_valid_and_round_trip() {
        let c = LearnConfig::default();
        c.check().expect("valid defaults");
        let text = serde_json::to_string(&c).expect("serializes");
        assert_eq!(LearnConfig::from_json(&text).expect("parses"), c);
    }

    #[test]
    fn components_accept_numbers_and_auto() {
        let c = LearnConfig::from_json(r#"{"components": "auto"}"#).expect("auto");
        assert_eq!(c.components, ComponentCount::Auto);
        assert_eq!(LearnConfig::default().components, ComponentCount::Data);
        let c = LearnConfig::from_json(r#"{"components": "data", "dmp": {"basis": "data"}}"#)
            .expect("data");
        assert_eq!(c.components, ComponentCount::Data);
        assert_eq!(c.dmp.basis, crate::dmp::BasisCount::Data);
        let c = LearnConfig::from_json(r#"{"components": 7, "dmp": {"basis": 12}}"#).expect("7");
        assert_eq!(c.components, ComponentCount::Fixed(7));
        assert_eq!(c.dmp.basis, crate::dmp::BasisCount::Fixed(12));
        assert!(LearnConfig::from_json(r#"{"components": 0}"#).is_err());
        assert!(LearnConfig::from_json(r#"{"components": "many"}"#).is_err());
    }

    #[test]
    fn unknown_and_out_of_range_settings_are_named() {
        let e = LearnConfig::from_json(r#"{"componets": 3}"#).expect_err("typo");
        assert!(e.to_string().contains("componets"), "{e}");
        let e = LearnConfig::default()
            .with_overrides(&serde_json::json!({"time_stretch": -1.0}))
            .expect_err("negative");
        assert!(e.to_string().contains("time_stretch"), "{e}");
        for weight in [-0.1, 1.5] {
            let e = LearnConfig::default()
                .with_overrides(&serde_json::json!({"aligned_mean_weight": weight}))
                .expect_err("outside [0, 1]");
            assert!(e.to_string().contains("aligned_mean_weight"), "{e}");
        }
        let c = LearnConfig::default()
            .with_overrides(&serde_json::json!({"dmp": {"form": "ijspeert"}}))
            .expect("nested override");
        assert_eq!(c.dmp.form, crate::dmp::DmpForm::Ijspeert);
        assert_eq!(c.dmp.basis, DmpSettings::default().basis);
        // A value of the wrong type names its setting, nested ones by their path.
        let e = LearnConfig::default()
            .with_overrides(&serde_json::json!({"iterations": -1}))
            .expect_err("negative count");
        assert!(
            e.to_string()
                .contains("`iterations`: invalid value: integer `-1`"),
            "{e}"
        );
        let e = LearnConfig::default()
            .with_overrides(&serde_json::json!({"dmp": {"stiffness": "stiff"}}))
            .expect_err("a string");
        assert!(e.to_string().contains("`dmp.stiffness`"), "{e}");
    }
}
