//! Loading, validating and listing scenarios, and the `extends` mechanism (a scenario file
//! written as a base plus its differences).

use std::path::{Path, PathBuf};

use crate::config::ScenarioConfig;
use crate::error::SimError;

/// The embedded scenarios: `(name, TOML text)`.
static EMBEDDED: &[(&str, &str)] = &[
    ("passive-10mph", include_str!("../scenarios/passive-10mph.toml")),
    ("passive-20mph", include_str!("../scenarios/passive-20mph.toml")),
    ("passive-30mph", include_str!("../scenarios/passive-30mph.toml")),
    ("passive-40mph", include_str!("../scenarios/passive-40mph.toml")),
    ("passive-10mph-realistic", include_str!("../scenarios/passive-10mph-realistic.toml")),
    ("passive-20mph-realistic", include_str!("../scenarios/passive-20mph-realistic.toml")),
    ("passive-30mph-realistic", include_str!("../scenarios/passive-30mph-realistic.toml")),
    ("passive-40mph-realistic", include_str!("../scenarios/passive-40mph-realistic.toml")),
    ("passive-retroreflector", include_str!("../scenarios/passive-retroreflector.toml")),
    ("passive-curve", include_str!("../scenarios/passive-curve.toml")),
    ("active-single-lane", include_str!("../scenarios/active-single-lane.toml")),
    ("active-lane-change", include_str!("../scenarios/active-lane-change.toml")),
    ("active-traffic", include_str!("../scenarios/active-traffic.toml")),
    ("combined", include_str!("../scenarios/combined.toml")),
    ("combined-realistic", include_str!("../scenarios/combined-realistic.toml")),
    ("corridor", include_str!("../scenarios/corridor.toml")),
];

/// Embedded bases: scenarios that others extend, not complete on their own (not listed by
/// [`embedded_scenarios`]).
static EMBEDDED_BASES: &[(&str, &str)] = &[
    ("passive-base", include_str!("../scenarios/passive-base.toml")),
    ("active-base", include_str!("../scenarios/active-base.toml")),
];

/// The key naming the scenario a file extends.
pub const EXTENDS_KEY: &str = "extends";

/// The scenarios compiled into the crate, as `(name, TOML text)` pairs: the thesis' passive
/// experiments (section 3.2) at 10, 20, 30 and 40 mph, the retro-reflector experiment of
/// Appendix A.3, and a curved road with a lane change, traffic, clutter and sensor latency.
/// A text may start with `extends = "<name>"` (see [`Scenario::from_path`]).
///
/// ```
/// let names: Vec<&str> = infraloc_sim::embedded_scenarios().iter().map(|(n, _)| *n).collect();
/// assert!(names.contains(&"passive-40mph"));
/// ```
pub fn embedded_scenarios() -> &'static [(&'static str, &'static str)] {
    EMBEDDED
}

fn embedded_text(name: &str) -> Option<&'static str> {
    EMBEDDED.iter().chain(EMBEDDED_BASES).find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// Where a scenario text came from: what its `extends` is relative to.
#[derive(Debug, Clone)]
enum Origin {
    /// An embedded scenario or a string: `extends` names an embedded scenario.
    Embedded(String),
    /// A file: `extends` ending in `.toml` is a path relative to its directory.
    File(PathBuf),
}

impl Origin {
    fn label(&self) -> String {
        match self {
            Origin::Embedded(n) => n.clone(),
            Origin::File(p) => p.display().to_string(),
        }
    }
}

fn parse_table(text: &str) -> Result<toml::Table, SimError> {
    toml::from_str(text).map_err(|e| SimError::Parse(e.to_string()))
}

/// Deep merge: tables merge key by key (recursively), any other value of `child` (numbers,
/// strings, arrays, arrays of tables) replaces the base's.
fn merge(base: &mut toml::Table, child: toml::Table) {
    for (k, v) in child {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(c)) => merge(b, c),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// The table of `text` with its `extends` chain resolved (`chain`: the scenarios being resolved,
/// outermost first, to refuse cycles).
fn resolve(text: &str, origin: Origin, chain: &mut Vec<String>) -> Result<toml::Table, SimError> {
    let label = origin.label();
    if chain.contains(&label) {
        chain.push(label);
        return Err(SimError::invalid(
            EXTENDS_KEY,
            format!("scenarios extend each other in a cycle: {}", chain.join(" -> ")),
        ));
    }
    chain.push(label);
    let mut table = parse_table(text)?;
    let Some(parent) = table.remove(EXTENDS_KEY) else {
        chain.pop();
        return Ok(table);
    };
    let Some(parent) = parent.as_str() else {
        return Err(SimError::invalid(EXTENDS_KEY, "must be a string (a name or a .toml path)"));
    };
    let (parent_text, parent_origin) = if parent.ends_with(".toml") {
        let Origin::File(child_path) = &origin else {
            return Err(SimError::invalid(
                EXTENDS_KEY,
                format!("`{parent}`: a file path is only allowed in a scenario file"),
            ));
        };
        let path = child_path.parent().unwrap_or(Path::new(".")).join(parent);
        let text = std::fs::read_to_string(&path)
            .map_err(|source| SimError::Io { path: path.clone(), source })?;
        (text, Origin::File(path))
    } else {
        let text = embedded_text(parent).ok_or_else(|| {
            SimError::invalid(
                EXTENDS_KEY,
                format!("`{parent}` is neither an embedded scenario nor a .toml path"),
            )
        })?;
        (text.to_string(), Origin::Embedded(parent.to_string()))
    };
    let mut base = resolve(&parent_text, parent_origin, chain)?;
    merge(&mut base, table);
    chain.pop();
    Ok(base)
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    config: ScenarioConfig,
}

impl Scenario {
    fn from_text(text: &str, origin: Origin) -> Result<Self, SimError> {
        if parse_table(text)?.contains_key(EXTENDS_KEY) {
            let table = resolve(text, origin, &mut Vec::new())?;
            Self::from_config(ScenarioConfig::from_table(table)?)
        } else {
            // A file on its own is read from its text, so errors carry its line and column.
            Self::from_config(ScenarioConfig::from_text(text)?)
        }
    }

    /// Parses and validates a scenario from TOML text (an `extends` names an embedded
    /// scenario).
    ///
    /// ```
    /// let err = infraloc_sim::Scenario::from_toml_str("bogus = 1").unwrap_err();
    /// assert!(err.to_string().contains("bogus"));
    /// let fast = infraloc_sim::Scenario::from_toml_str(
    ///     "extends = \"passive-base\"\nname = \"fast\"\nvehicle.track.cruise_speed_mph = 50.0",
    /// )
    /// .unwrap();
    /// assert_eq!(fast.config().vehicle.track.cruise_speed_mph, Some(50.0));
    /// ```
    pub fn from_toml_str(text: &str) -> Result<Self, SimError> {
        Self::from_text(text, Origin::Embedded("<string>".into()))
    }

    /// Reads, parses and validates a scenario file.
    ///
    /// A file may start with `extends = "<base>"`: the base is an embedded scenario name (e.g.
    /// `"passive-base"`), or, when it ends in `.toml`, a file path relative to the extending
    /// file's directory. The base's TOML tables are deep-merged with the file's (the file's
    /// keys win; arrays, including arrays of tables, are replaced whole); a base may extend
    /// another; a cycle is an error naming the chain.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, SimError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|source| SimError::Io { path: path.to_path_buf(), source })?;
        Self::from_text(&text, Origin::File(path.to_path_buf()))
    }

    /// One of the [`embedded_scenarios`] by name.
    pub fn embedded(name: &str) -> Result<Self, SimError> {
        let text = EMBEDDED.iter().find(|(n, _)| *n == name).map(|(_, t)| *t).ok_or_else(|| {
            SimError::UnknownScenario {
                name: name.to_string(),
                available: EMBEDDED.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", "),
            }
        })?;
        Self::from_text(text, Origin::Embedded(name.to_string()))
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

    /// The pack a pole belongs to: its `pack`, else the scenario's one pack (its name).
    pub fn pack_of<'a>(&'a self, pole: &'a crate::config::PoleConfig) -> &'a str {
        pole.pack.as_deref().unwrap_or(&self.config.name)
    }

    /// The scenario's packs, in the order of their first pole (empty without poles).
    pub fn packs(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for p in &self.config.poles {
            let name = self.pack_of(p);
            if !out.iter().any(|o| o == name) {
                out.push(name.to_string());
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merge_is_deep_and_the_child_wins() {
        let mut base = parse_table("a = 1\n[t]\nx = 1\ny = [1, 2]\n[t.u]\nz = 3").unwrap();
        merge(&mut base, parse_table("[t]\ny = [5]\n[t.u]\nw = 4").unwrap());
        let want = parse_table("a = 1\n[t]\nx = 1\ny = [5]\n[t.u]\nz = 3\nw = 4").unwrap();
        assert_eq!(base, want);
    }

    #[test]
    fn a_standalone_file_reports_an_unknown_key_with_its_line() {
        let text = embedded_text("passive-base").unwrap().replacen("\n", "\nbogus_key = 1\n", 1);
        let msg = Scenario::from_toml_str(&text).unwrap_err().to_string();
        assert!(msg.contains("bogus_key") && msg.contains("line 2"), "{msg}");
    }

    #[test]
    fn cycles_and_unknown_bases_are_refused() {
        let dir = std::env::temp_dir().join(format!("infraloc-extends-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("a.toml"), "extends = \"b.toml\"").unwrap();
        std::fs::write(dir.join("b.toml"), "extends = \"a.toml\"").unwrap();
        let e = Scenario::from_path(dir.join("a.toml")).unwrap_err();
        assert!(e.to_string().contains("cycle") && e.to_string().contains("a.toml"), "{e}");
        std::fs::write(
            dir.join("c.toml"),
            "extends = \"passive-base\"\nseed = 9\n[vehicle.track]\ncruise_speed_mph = 15.0",
        )
        .unwrap();
        let c = Scenario::from_path(dir.join("c.toml")).unwrap();
        assert_eq!(
            (c.seed(), c.config().vehicle.track.cruise_speed()),
            (9, 15.0 * crate::config::MPH)
        );
        std::fs::remove_dir_all(&dir).unwrap();
        let e = Scenario::from_toml_str("extends = \"nope\"").unwrap_err();
        assert!(e.to_string().contains("extends") && e.to_string().contains("nope"), "{e}");
        let e = Scenario::from_toml_str("extends = \"x.toml\"").unwrap_err();
        assert!(e.to_string().contains("only allowed in a scenario file"), "{e}");
    }
}
