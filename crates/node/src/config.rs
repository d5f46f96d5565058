//! Reading node configuration files: plain serde TOML, unknown keys refused, paths inside a file
//! relative to that file's directory, errors naming the file.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use crate::error::NodeError;

/// Reads and parses `path` (TOML, the type's `deny_unknown_fields`).
pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<T, NodeError> {
    let text = std::fs::read_to_string(path)
        .map_err(|source| NodeError::Read { path: path.to_path_buf(), source })?;
    toml::from_str(&text).map_err(|e| NodeError::config(path, e.to_string()))
}

/// `p` as written in the file at `config`: relative to that file's directory.
pub fn resolve(config: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        config.parent().unwrap_or(Path::new(".")).join(p)
    }
}

/// Checks that a duration key is finite and positive.
pub fn positive_s(path: &Path, key: &str, v: f64) -> Result<(), NodeError> {
    if !(v.is_finite() && v > 0.0) {
        return Err(NodeError::config(
            path,
            format!("`{key}` must be a positive number of seconds, got {v}"),
        ));
    }
    Ok(())
}
