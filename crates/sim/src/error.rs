//! The simulator's error type.

use std::path::PathBuf;

/// Why a scenario could not be loaded.
///
/// Every error that concerns one key of the scenario file names that key by its full dotted path
/// (e.g. `sensors.radar.rate_hz`), so a user can find it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The TOML text is malformed, has an unknown key, a missing key or a value of the wrong type.
    /// The message comes from the TOML parser and names the key and the line.
    #[error("scenario TOML: {0}")]
    Parse(String),
    /// A key has a value outside its valid range, or keys contradict each other.
    #[error("scenario key `{key}`: {reason}")]
    Invalid {
        /// Full dotted path of the offending key.
        key: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The scenario file could not be read.
    #[error("cannot read scenario file {path}: {source}")]
    Io {
        /// The path that was read.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// No embedded scenario has this name.
    #[error("no embedded scenario named `{name}` (available: {available})")]
    UnknownScenario {
        /// The name asked for.
        name: String,
        /// Comma-separated list of the embedded scenario names.
        available: String,
    },
}

impl SimError {
    pub(crate) fn invalid(key: impl Into<String>, reason: impl Into<String>) -> Self {
        SimError::Invalid { key: key.into(), reason: reason.into() }
    }
}

impl From<infraloc_core::Error> for SimError {
    /// A failed [`infraloc_core::config::Check`] (or renamed key) names its key; a TOML error is
    /// a parse error.
    fn from(e: infraloc_core::Error) -> Self {
        match e {
            infraloc_core::Error::Config { key, message } => {
                SimError::Invalid { key, reason: message }
            }
            infraloc_core::Error::ConfigParse(m) => SimError::Parse(m),
            other => SimError::Invalid { key: String::new(), reason: other.to_string() },
        }
    }
}
