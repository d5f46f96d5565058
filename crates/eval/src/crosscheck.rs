//! Replays a FilterPy fixture (CSV of measurements, inputs and FilterPy's posteriors + JSON of
//! parameters) through infraloc's own filter and reports the largest differences.
//!
//! Two kinds of fixture are understood, recognised from the JSON's `state` list:
//! - `["x", "vx", "y", "vy"]`: linear constant-velocity KF. Uses `dt`, `q` (acceleration
//!   variance of `Q_discrete_white_noise`), `R`, `x0_hat`, `P0`; columns `t, z_x, z_y`,
//!   `est_*`, `p00..p33`.
//! - `["x", "y", "v", "psi"]` with `input: ["a", "delta"]`: kinematic-bicycle EKF. Uses `dt`,
//!   `lf`, `lr`, `sa`, `sd`, `R`, `x0_hat`, `P0`; columns `t, a_cmd, delta_cmd, z_x, z_y`,
//!   `est_*`, `p00..p33`. Row k's input drives the predict that precedes update(z_k).
//!
//! The step of row k is `t_k - t_{k-1}` (with `t_0 = t_1 - dt`), so fixtures with other step
//! sizes, seeds or noise values replay as well.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use infraloc_core::angle::wrap_angle;
use infraloc_core::filter::{ekf, kf};
use infraloc_core::models::bicycle::PSI;
use infraloc_core::models::{ConstantVelocity, KinematicBicycle, PositionSensor};
use infraloc_core::{
    gaussian::Gaussian,
    linalg::{Matrix, Vector},
};
use serde::Serialize;
use serde_json::Value;

use crate::{EvalError, Result};

/// The outcome of a replay.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct CrosscheckReport {
    /// Rows replayed.
    pub rows: usize,
    /// Largest |infraloc - FilterPy| over every state component and row (angles wrapped).
    pub max_abs_state_diff: f64,
    /// Largest |infraloc - FilterPy| over every covariance entry and row.
    pub max_abs_cov_diff: f64,
}

/// Which filter a fixture exercises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FixtureKind {
    /// Linear constant-velocity KF.
    KfCv,
    /// Kinematic-bicycle EKF.
    EkfBicycle,
}

/// A content error of the fixture file `path`.
fn fixture(path: &Path, message: impl Into<String>) -> EvalError {
    EvalError::Fixture { path: path.to_path_buf(), message: message.into() }
}

/// The parameter JSON of a fixture, with its path for error messages.
struct Params<'a> {
    json: &'a Value,
    path: &'a Path,
}

impl Params<'_> {
    fn num(&self, key: &str) -> Result<f64> {
        self.json
            .get(key)
            .and_then(Value::as_f64)
            .ok_or_else(|| fixture(self.path, format!("JSON key `{key}` missing or not a number")))
    }

    fn array(&self, key: &str) -> Result<&Vec<Value>> {
        self.json
            .get(key)
            .and_then(Value::as_array)
            .ok_or_else(|| fixture(self.path, format!("JSON key `{key}` missing or not an array")))
    }

    fn vector<const N: usize>(&self, key: &str) -> Result<Vector<N>> {
        let arr = self.array(key)?;
        if arr.len() != N {
            let msg = format!("JSON key `{key}` has {} entries, expected {N}", arr.len());
            return Err(fixture(self.path, msg));
        }
        let mut v = Vector::<N>::zeros();
        for (i, e) in arr.iter().enumerate() {
            v[i] = e
                .as_f64()
                .ok_or_else(|| fixture(self.path, format!("`{key}[{i}]` is not a number")))?;
        }
        Ok(v)
    }

    fn matrix<const R: usize, const C: usize>(&self, key: &str) -> Result<Matrix<R, C>> {
        let rows = self.array(key)?;
        if rows.len() != R {
            let msg = format!("JSON key `{key}` has {} rows, expected {R}", rows.len());
            return Err(fixture(self.path, msg));
        }
        let mut m = Matrix::<R, C>::zeros();
        for (i, row) in rows.iter().enumerate() {
            let row = row
                .as_array()
                .ok_or_else(|| fixture(self.path, format!("`{key}[{i}]` is not an array")))?;
            if row.len() != C {
                let msg = format!("`{key}[{i}]` has {} entries, expected {C}", row.len());
                return Err(fixture(self.path, msg));
            }
            for (j, e) in row.iter().enumerate() {
                m[(i, j)] = e.as_f64().ok_or_else(|| {
                    fixture(self.path, format!("`{key}[{i}][{j}]` is not a number"))
                })?;
            }
        }
        Ok(m)
    }
}

/// Tells the fixture kind from its parameter JSON (`path` names it in errors).
pub fn fixture_kind(json: &Value, path: &Path) -> Result<FixtureKind> {
    let state: Vec<&str> = json
        .get("state")
        .and_then(Value::as_array)
        .ok_or_else(|| fixture(path, "JSON key `state` missing"))?
        .iter()
        .filter_map(Value::as_str)
        .collect();
    match state.as_slice() {
        ["x", "vx", "y", "vy"] => Ok(FixtureKind::KfCv),
        ["x", "y", "v", "psi"] => Ok(FixtureKind::EkfBicycle),
        other => Err(fixture(
            path,
            format!(
                "unknown fixture state layout {other:?} (expected [x, vx, y, vy] or [x, y, v, psi])"
            ),
        )),
    }
}

/// One CSV row as named columns.
struct Row<'a> {
    cols: &'a HashMap<String, usize>,
    rec: csv::StringRecord,
    line: u64,
    path: &'a Path,
}

impl Row<'_> {
    fn error(&self, message: String) -> EvalError {
        fixture(self.path, format!("line {}: {message}", self.line))
    }

    fn get(&self, name: &str) -> Result<f64> {
        let idx = *self
            .cols
            .get(name)
            .ok_or_else(|| self.error(format!("CSV column `{name}` missing")))?;
        let s = self.rec.get(idx).ok_or_else(|| self.error(format!("column `{name}` missing")))?;
        let v: f64 = s
            .trim()
            .parse()
            .map_err(|_| self.error(format!("column `{name}` = {s:?} is not a number")))?;
        if !v.is_finite() {
            return Err(self.error(format!("column `{name}` is not finite")));
        }
        Ok(v)
    }

    fn state<const N: usize>(&self, names: &[&str]) -> Result<Vector<N>> {
        let mut v = Vector::<N>::zeros();
        for (i, n) in names.iter().enumerate() {
            v[i] = self.get(&format!("est_{n}"))?;
        }
        Ok(v)
    }

    fn cov<const N: usize>(&self) -> Result<Matrix<N, N>> {
        let mut m = Matrix::<N, N>::zeros();
        for i in 0..N {
            for j in 0..N {
                m[(i, j)] = self.get(&format!("p{i}{j}"))?;
            }
        }
        Ok(m)
    }
}

/// Replays the fixture `csv_path` with parameters `json_path`.
///
/// ```no_run
/// let r = infraloc_eval::crosscheck::run("tests/data/filterpy/kf_cv_seed42.csv".as_ref(),
///                                   "tests/data/filterpy/kf_cv_seed42.csv.json".as_ref()).unwrap();
/// assert!(r.max_abs_state_diff < 1e-6);
/// ```
pub fn run(csv_path: &Path, json_path: &Path) -> Result<CrosscheckReport> {
    let text = std::fs::read_to_string(json_path)
        .map_err(|source| EvalError::File { path: json_path.to_path_buf(), source })?;
    let json: Value = serde_json::from_str(&text)
        .map_err(|source| EvalError::Json { path: json_path.to_path_buf(), source })?;
    let params = Params { json: &json, path: json_path };
    let kind = fixture_kind(&json, json_path)?;
    let csv_err = |source| EvalError::Csv { path: PathBuf::from(csv_path), source };
    let mut rdr = csv::Reader::from_path(csv_path).map_err(csv_err)?;
    let cols: HashMap<String, usize> = rdr
        .headers()
        .map_err(csv_err)?
        .iter()
        .enumerate()
        .map(|(i, h)| (h.trim().to_string(), i))
        .collect();
    let dt = params.num("dt")?;
    let r = params.matrix::<2, 2>("R")?;
    let sensor_cv = PositionSensor::new(0, 2, r);
    let sensor_bike = PositionSensor::new(0, 1, r);
    let mut report = CrosscheckReport { rows: 0, max_abs_state_diff: 0.0, max_abs_cov_diff: 0.0 };
    let mut t_prev: Option<f64> = None;
    let p0 = params.matrix::<4, 4>("P0")?;
    let x0 = params.vector::<4>("x0_hat")?;
    let mut est =
        Gaussian::new(x0, p0).map_err(|e| fixture(json_path, format!("x0_hat / P0: {e}")))?;
    let cv = ConstantVelocity::new(if kind == FixtureKind::KfCv { params.num("q")? } else { 0.0 });
    let bike = if kind == FixtureKind::EkfBicycle {
        KinematicBicycle::new(
            params.num("lf")?,
            params.num("lr")?,
            params.num("sa")?,
            params.num("sd")?,
        )
    } else {
        KinematicBicycle::new(1.0, 1.0, 0.0, 0.0)
    };
    for (i, rec) in rdr.records().enumerate() {
        let line = i as u64 + 2;
        let rec = rec.map_err(csv_err)?;
        let row = Row { cols: &cols, rec, line, path: csv_path };
        let t = row.get("t")?;
        let step = t - t_prev.unwrap_or(t - dt);
        t_prev = Some(t);
        let z = Vector::<2>::new(row.get("z_x")?, row.get("z_y")?);
        let filter = |source| EvalError::Filter { path: csv_path.to_path_buf(), line, source };
        let (names, angle): (&[&str], Option<usize>) = match kind {
            FixtureKind::KfCv => {
                let pred = kf::predict(&cv, &est, &Vector::<0>::zeros(), step).map_err(filter)?;
                est = kf::update(&sensor_cv, &pred, &z).map_err(filter)?.posterior;
                (&["x", "vx", "y", "vy"], None)
            }
            FixtureKind::EkfBicycle => {
                let u = Vector::<2>::new(row.get("a_cmd")?, row.get("delta_cmd")?);
                let pred = ekf::predict(&bike, &est, &u, step).map_err(filter)?;
                est = ekf::update(&sensor_bike, &pred, &z).map_err(filter)?.posterior;
                (&["x", "y", "v", "psi"], Some(PSI))
            }
        };
        let mut d = est.mean - row.state::<4>(names)?;
        if let Some(a) = angle {
            d[a] = wrap_angle(d[a]);
        }
        report.max_abs_state_diff = report.max_abs_state_diff.max(d.amax());
        report.max_abs_cov_diff = report.max_abs_cov_diff.max((est.cov - row.cov::<4>()?).amax());
        report.rows += 1;
    }
    if report.rows == 0 {
        return Err(fixture(csv_path, "holds no rows"));
    }
    Ok(report)
}
