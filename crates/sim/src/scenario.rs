//! Loading, validating and listing scenarios.

use std::path::Path;

use crate::config::ScenarioConfig;
use crate::error::SimError;

/// The embedded scenarios: `(name, TOML text)`.
static EMBEDDED: &[(&str, &str)] = &[
    ("passive-10mph", include_str!("../scenarios/passive-10mph.toml")),
    ("passive-20mph", include_str!("../scenarios/passive-20mph.toml")),
    ("passive-30mph", include_str!("../scenarios/passive-30mph.toml")),
    ("passive-40mph", include_str!("../scenarios/passive-40mph.toml")),
    ("passive-retroreflector", include_str!("../scenarios/passive-retroreflector.toml")),
    ("passive-curve", include_str!("../scenarios/passive-curve.toml")),
];

/// The scenarios compiled into the crate, as `(name, TOML text)` pairs: the thesis' passive
/// experiments (section 3.2) at 10, 20, 30 and 40 mph, the retro-reflector experiment of
/// Appendix A.3, and a curved road with a lane change, traffic, clutter and sensor latency.
///
/// ```
/// let names: Vec<&str> = infraloc_sim::embedded_scenarios().iter().map(|(n, _)| *n).collect();
/// assert!(names.contains(&"passive-40mph"));
/// ```
pub fn embedded_scenarios() -> &'static [(&'static str, &'static str)] {
    EMBEDDED
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    config: ScenarioConfig,
}

impl Scenario {
    /// Parses and validates a scenario from TOML text.
    ///
    /// ```
    /// let err = infraloc_sim::Scenario::from_toml_str("bogus = 1").unwrap_err();
    /// assert!(err.to_string().contains("bogus"));
    /// ```
    pub fn from_toml_str(text: &str) -> Result<Self, SimError> {
        let config: ScenarioConfig =
            toml::from_str(text).map_err(|e| SimError::Parse(e.to_string()))?;
        Self::from_config(config)
    }

    /// Reads, parses and validates a scenario file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, SimError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| SimError::Io { path: path.to_path_buf(), source })?;
        Self::from_toml_str(&text)
    }

    /// One of the [`embedded_scenarios`] by name.
    pub fn embedded(name: &str) -> Result<Self, SimError> {
        let text = EMBEDDED.iter().find(|(n, _)| *n == name).map(|(_, t)| *t).ok_or_else(|| {
            SimError::UnknownScenario {
                name: name.to_string(),
                available: EMBEDDED.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
            }
        })?;
        Self::from_toml_str(text)
    }

    /// Validates an already-built configuration (e.g. a parsed one with edited fields).
    pub fn from_config(config: ScenarioConfig) -> Result<Self, SimError> {
        config.validate()?;
        Ok(Scenario { config })
    }

    /// The same scenario with another seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.config.seed = seed;
        self
    }

    /// The validated configuration.
    pub fn config(&self) -> &ScenarioConfig {
        &self.config
    }

    /// The scenario's name.
    pub fn name(&self) -> &str {
        &self.config.name
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.config.seed
    }
}
