//! One vocabulary for configuration files, shared by the estimator config
//! ([`crate::passive::LocalizerConfig`]) and the simulator's scenarios: TOML text in, a
//! validated value out, every problem an [`Error::Config`] naming its dotted key.
//!
//! - [`Check`]: the value checks (`finite`, `positive`, `non_negative`, `in_range`, ...), each
//!   reporting the full dotted key (`radar.range_sigma_m`) and the offending value.
//! - [`Config`] + [`load`]: parse, refuse renamed keys with a message naming the new spelling,
//!   refuse unknown keys (`#[serde(deny_unknown_fields)]` on the types), then validate once.
//!
//! ```
//! use infraloc_core::config::{self, Check, Config};
//! use infraloc_core::Error;
//!
//! #[derive(serde::Deserialize)]
//! #[serde(deny_unknown_fields)]
//! struct Radar { range_sigma_m: f64 }
//! #[derive(serde::Deserialize)]
//! #[serde(deny_unknown_fields)]
//! struct File { radar: Radar }
//! impl Config for File {
//!     const RENAMED: &'static [(&'static str, &'static str)] =
//!         &[("radar.sigma_range_m", "radar.range_sigma_m")];
//!     fn validate(&self) -> Result<(), Error> {
//!         Check::at("radar").positive("range_sigma_m", self.radar.range_sigma_m)
//!     }
//! }
//!
//! let ok: File = config::load("[radar]\nrange_sigma_m = 0.1").unwrap();
//! assert_eq!(ok.radar.range_sigma_m, 0.1);
//! let old = config::load::<File>("[radar]\nsigma_range_m = 0.1").err().unwrap();
//! assert!(old.to_string().contains("radar.range_sigma_m"), "{old}");
//! let bad = config::load::<File>("[radar]\nrange_sigma_m = -1").err().unwrap();
//! assert!(matches!(bad, Error::Config { ref key, .. } if key == "radar.range_sigma_m"));
//! ```

use serde::de::DeserializeOwned;

use crate::error::Error;

/// A configuration file type: plain serde data with its renamed keys and its validation.
pub trait Config: DeserializeOwned {
    /// Keys that were renamed, as `(old dotted key, new dotted key)`. A file that still uses an
    /// old spelling is refused with an error naming the new key (never silently ignored).
    const RENAMED: &'static [(&'static str, &'static str)] = &[];

    /// Checks every value once; the first problem is returned naming its dotted key.
    fn validate(&self) -> Result<(), Error>;
}

/// Parses TOML text into a validated `T`: renamed keys refused first (naming the new key),
/// then unknown keys and type errors (the parser's message, with line and column), then
/// [`Config::validate`].
pub fn load<T: Config>(text: &str) -> Result<T, Error> {
    let table: toml::Table = toml::from_str(text).map_err(|e| Error::ConfigParse(e.to_string()))?;
    check_renamed(&table, T::RENAMED)?;
    // From the text, not the table: only the text's parser knows the line and column.
    let value: T = toml::from_str(text).map_err(|e| Error::ConfigParse(e.to_string()))?;
    value.validate()?;
    Ok(value)
}

/// Refuses any old spelling in `renamed` (`(old, new)` dotted keys) present in `table`.
/// Array-of-table sections (`[[sensors.camera]]`) are searched element by element.
pub fn check_renamed(table: &toml::Table, renamed: &[(&str, &str)]) -> Result<(), Error> {
    for (old, new) in renamed {
        let path: Vec<&str> = old.split('.').collect();
        if has_path(table, &path) {
            return Err(Error::Config {
                key: (*old).to_string(),
                message: format!("this key was renamed: write `{new}` instead"),
            });
        }
    }
    Ok(())
}

fn has_path(table: &toml::Table, path: &[&str]) -> bool {
    let Some((first, rest)) = path.split_first() else { return false };
    match (table.get(*first), rest.is_empty()) {
        (Some(_), true) => true,
        (Some(toml::Value::Table(t)), false) => has_path(t, rest),
        (Some(toml::Value::Array(items)), false) => {
            items.iter().any(|v| matches!(v, toml::Value::Table(t) if has_path(t, rest)))
        }
        _ => false,
    }
}

/// Value checks under a dotted key prefix; each failure is an [`Error::Config`] naming the full
/// key and the value.
///
/// ```
/// use infraloc_core::config::Check;
/// let radar = Check::at("sensors.radar[0]");
/// assert!(radar.positive("rate_hz", 20.0).is_ok());
/// let e = radar.in_range("mount.yaw_deg", 270.0, -180.0, 180.0).unwrap_err();
/// assert_eq!(e.to_string(), "config key `sensors.radar[0].mount.yaw_deg`: must be in [-180, 180], got 270");
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Check {
    prefix: String,
}

impl Check {
    /// Checks of the keys below `prefix` (`""` for the top level).
    pub fn at(prefix: impl Into<String>) -> Self {
        Check { prefix: prefix.into() }
    }

    /// Checks of the keys of the sub-section `name` (`"mount"`, `"dropouts[2]"`).
    pub fn child(&self, name: &str) -> Self {
        Check { prefix: self.key(name) }
    }

    /// The full dotted key of `k`.
    pub fn key(&self, k: &str) -> String {
        if self.prefix.is_empty() { k.to_string() } else { format!("{}.{k}", self.prefix) }
    }

    /// An error at key `k` with this message.
    pub fn fail(&self, k: &str, message: impl Into<String>) -> Error {
        Error::Config { key: self.key(k), message: message.into() }
    }

    /// `x` is finite.
    pub fn finite(&self, k: &str, x: f64) -> Result<(), Error> {
        self.require(x.is_finite(), k, || format!("must be finite, got {x}"))
    }

    /// `x` is finite and > 0.
    pub fn positive(&self, k: &str, x: f64) -> Result<(), Error> {
        self.require(x.is_finite() && x > 0.0, k, || {
            format!("must be a finite number > 0, got {x}")
        })
    }

    /// `x` is finite and >= 0.
    pub fn non_negative(&self, k: &str, x: f64) -> Result<(), Error> {
        self.require(x.is_finite() && x >= 0.0, k, || {
            format!("must be a finite number >= 0, got {x}")
        })
    }

    /// `lo <= x <= hi`.
    pub fn in_range(&self, k: &str, x: f64, lo: f64, hi: f64) -> Result<(), Error> {
        self.require(x.is_finite() && (lo..=hi).contains(&x), k, || {
            format!("must be in [{lo}, {hi}], got {x}")
        })
    }

    /// `lo < x < hi`.
    pub fn in_open_range(&self, k: &str, x: f64, lo: f64, hi: f64) -> Result<(), Error> {
        self.require(x.is_finite() && x > lo && x < hi, k, || {
            format!("must be in ({lo}, {hi}), got {x}")
        })
    }

    /// `lo < x <= hi`.
    pub fn in_left_open_range(&self, k: &str, x: f64, lo: f64, hi: f64) -> Result<(), Error> {
        self.require(x.is_finite() && x > lo && x <= hi, k, || {
            format!("must be in ({lo}, {hi}], got {x}")
        })
    }

    /// An integer count `n >= min`.
    pub fn at_least(&self, k: &str, n: usize, min: usize) -> Result<(), Error> {
        self.require(n >= min, k, || format!("must be >= {min}, got {n}"))
    }

    fn require(&self, ok: bool, k: &str, message: impl FnOnce() -> String) -> Result<(), Error> {
        if ok { Ok(()) } else { Err(self.fail(k, message())) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renamed_keys_are_found_in_nested_tables_and_arrays_of_tables() {
        let t: toml::Table = toml::from_str(
            "[[sensors.radar]]\nname = \"a\"\n[[sensors.radar]]\ndoppler_sigma_mps = 1",
        )
        .unwrap();
        let e = check_renamed(
            &t,
            &[("sensors.radar.doppler_sigma_mps", "sensors.radar.range_rate_sigma_mps")],
        )
        .unwrap_err();
        assert!(e.to_string().contains("range_rate_sigma_mps"), "{e}");
        assert!(check_renamed(&t, &[("sensors.radar.x", "sensors.radar.y")]).is_ok());
        assert!(check_renamed(&t, &[("sensors.camera.x", "sensors.camera.y")]).is_ok());
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Tiny {
        #[allow(dead_code)]
        rate_hz: f64,
    }
    impl Config for Tiny {
        fn validate(&self) -> Result<(), Error> {
            Ok(())
        }
    }

    #[test]
    fn an_unknown_key_is_reported_with_its_line() {
        let e = load::<Tiny>("rate_hz = 1.0\nrate_hertz = 2.0\n").unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("rate_hertz") && msg.contains("line 2"), "{msg}");
    }

    #[test]
    fn checks_name_the_full_key_and_refuse_nan() {
        let c = Check::at("filter").child("q_floor[2]");
        let e = c.positive("", f64::NAN).unwrap_err();
        assert!(matches!(e, Error::Config { .. }));
        let e = Check::at("a").non_negative("b", -1.0).unwrap_err();
        assert_eq!(
            e,
            Error::Config {
                key: "a.b".into(),
                message: "must be a finite number >= 0, got -1".into()
            }
        );
        assert!(Check::default().in_open_range("p", 1.0, 0.0, 1.0).is_err());
        assert!(Check::default().in_left_open_range("p", 1.0, 0.0, 1.0).is_ok());
        assert!(Check::default().at_least("n", 0, 1).is_err());
    }
}
