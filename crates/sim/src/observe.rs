//! Synthetic sign-camera and radar observations along a **given** trajectory (e.g. the reference
//! pose of a real drive), with exactly the simulator's sensor models: the same code projects the
//! codes, draws the radar detections and noise, and stamps the frames as in [`crate::simulate`]
//! (the trajectory is replayed in place of the simulated one).
//!
//! What the replayed world holds: the given signs (the truth *is* the map: no survey error, no
//! installation error), no clutter, no other traffic. Heights are above the (flat) ground, as
//! in the simulator: a sign's `position.z()` is the height of its code centre above the
//! road, and a sensor is at `cg_height_m + mount.z_m`.
//!
//! ```
//! use infraloc_core::frames::Point3;
//! use infraloc_core::stream::{Facing, FrameData, SignLandmark, TruthState};
//! use infraloc_core::time::Timestamp;
//! use infraloc_sim::config::CameraConfig;
//! use infraloc_sim::observe::{ObserveConfig, observe_along};
//!
//! // 10 s due East at 10 m/s, starting at an arbitrary clock reading of 1000 s.
//! let truth: Vec<TruthState> = (0..=100)
//!     .map(|k| TruthState {
//!         stamp: Timestamp::from_secs_f64(1000.0 + 0.1 * k as f64),
//!         x_m: k as f64,
//!         y_m: 0.0,
//!         yaw_rad: 0.0,
//!         speed_mps: 10.0,
//!         yaw_rate_radps: 0.0,
//!     })
//!     .collect();
//! let sign = SignLandmark {
//!     id: "c0de01".into(),
//!     position: Point3::new(80.0, -4.0, 1.4),
//!     code_width_m: 0.3734,
//!     code_height_m: 0.3734,
//!     facing: Facing::PerpendicularToRoad, // faces the oncoming vehicle
//!     retroreflector: false,
//! };
//! let mut cfg = ObserveConfig::new(1.2, 1.65, 0.55);
//! cfg.sign_camera = Some(CameraConfig::default());
//! let frames = observe_along(&truth, &[sign], &cfg, 7).unwrap();
//! assert!(frames.iter().all(|f| f.stamp >= truth[0].stamp));
//! let seen = frames
//!     .iter()
//!     .filter(|f| matches!(&f.data, FrameData::SignDetections(d) if !d.is_empty()))
//!     .count();
//! assert!(seen > 50); // decodable from about 52 m until it leaves the field of view
//! ```

use serde::{Deserialize, Serialize};

use infraloc_core::angle::wrap_angle;
use infraloc_core::config::Check;
use infraloc_core::geo::Geodetic;
use infraloc_core::stream::{SensorFrame, SignLandmark, TruthState};
use infraloc_core::time::{Duration, Timestamp};

use crate::config::{CameraConfig, RadarConfig, SignRcsConfig};
use crate::error::SimError;
use crate::sim::{LogInfo, Simulation, generators};
use crate::trajectory::Trajectory;
use crate::world::{SignTruth, World};

/// What the synthetic sensors need besides the trajectory and the signs: the vehicle geometry
/// (slip angle, sensor heights), the signs' radar cross-section model and the sensors. The
/// sensor sections are the simulator's own (`[sensors.sign_camera]` / `[sensors.radar]` of a
/// scenario file, every key documented in [`crate::config`]).
///
/// In TOML:
///
/// ```
/// let cfg = infraloc_sim::observe::ObserveConfig::from_toml_str(r#"
///     lf_m = 1.12
///     lr_m = 1.54
///     cg_height_m = 0.60
///     [sign_camera]
///     mount = { x_m = 0.4, y_m = -0.45, z_m = 1.05 }
///     [radar]
///     mount = { x_m = 0.45, y_m = -0.6, z_m = 0.95 }
/// "#).unwrap();
/// assert_eq!(cfg.radar.unwrap().max_range_m, 80.0); // defaults as in a scenario file
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct ObserveConfig {
    /// Centre of mass to front axle, m (for the slip angle of the replayed motion).
    pub lf_m: f64,
    /// Centre of mass to rear axle, m.
    pub lr_m: f64,
    /// Height of the body-frame origin (centre of mass) above the ground, m.
    pub cg_height_m: f64,
    /// Radar cross-section model of the signs. Default: the simulator's (flat plate, thesis
    /// appendix A.3).
    #[serde(default)]
    pub rcs: SignRcsConfig,
    /// The sign camera; `None`: no camera frames.
    #[serde(default)]
    pub sign_camera: Option<CameraConfig>,
    /// The radar; `None`: no radar frames.
    #[serde(default)]
    pub radar: Option<RadarConfig>,
}

impl ObserveConfig {
    /// Keys that were renamed, `(old, new)` (the radar's, under `radar.`).
    pub const RENAMED: &'static [(&'static str, &'static str)] = &[
        ("radar.doppler_sigma_mps", "radar.range_rate_sigma_mps"),
        ("radar.doppler_sigma_per_mps", "radar.range_rate_sigma_per_mps"),
    ];

    /// A configuration with this vehicle geometry, the default sign RCS model and no sensors
    /// (set [`Self::sign_camera`] / [`Self::radar`]).
    pub fn new(lf_m: f64, lr_m: f64, cg_height_m: f64) -> Self {
        ObserveConfig {
            lf_m,
            lr_m,
            cg_height_m,
            rcs: SignRcsConfig::default(),
            sign_camera: None,
            radar: None,
        }
    }

    /// Parses and validates a configuration from TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self, SimError> {
        let table: toml::Table =
            toml::from_str(text).map_err(|e| SimError::Parse(e.to_string()))?;
        infraloc_core::config::check_renamed(&table, Self::RENAMED)?;
        // From the text, not the table: only the text's parser knows the line and column.
        let cfg: ObserveConfig =
            toml::from_str(text).map_err(|e| SimError::Parse(e.to_string()))?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks every key once (the same checks as a scenario file's); the error names the key.
    pub fn validate(&self) -> Result<(), SimError> {
        let top = Check::at("");
        top.positive("lf_m", self.lf_m)?;
        top.positive("lr_m", self.lr_m)?;
        top.non_negative("cg_height_m", self.cg_height_m)?;
        self.rcs.check("rcs")?;
        if let Some(c) = &self.sign_camera {
            c.check("sign_camera")?;
        }
        if let Some(r) = &self.radar {
            r.check("radar")?;
        }
        if let (Some(c), Some(r)) = (&self.sign_camera, &self.radar)
            && c.name == r.name
        {
            return Err(SimError::invalid(
                "radar.name",
                format!("`{}` is the camera's name", r.name),
            ));
        }
        Ok(())
    }
}

fn check_truth(truth: &[TruthState]) -> Result<(), SimError> {
    if truth.len() < 2 {
        return Err(SimError::invalid(
            "truth",
            format!("{} states: at least 2 are needed", truth.len()),
        ));
    }
    for (i, s) in truth.iter().enumerate() {
        let v = [s.x_m, s.y_m, s.yaw_rad, s.speed_mps, s.yaw_rate_radps];
        if !v.iter().all(|x| x.is_finite()) {
            return Err(SimError::invalid(format!("truth[{i}]"), "a value is not finite"));
        }
        if i > 0 && s.stamp <= truth[i - 1].stamp {
            return Err(SimError::invalid(
                format!("truth[{i}].stamp"),
                "stamps must increase strictly",
            ));
        }
    }
    Ok(())
}

fn sign_truth(i: usize, s: &SignLandmark, truth: &[TruthState]) -> Result<SignTruth, SimError> {
    let key = |f: &str| format!("signs[{i}] (id {:?}).{f}", s.id);
    if s.id.trim().is_empty() {
        return Err(SimError::invalid(key("id"), "is empty"));
    }
    if !s.position.coords.iter().all(|x| x.is_finite()) {
        return Err(SimError::invalid(key("position"), "is not finite"));
    }
    for (f, v) in [("code_width_m", s.code_width_m), ("code_height_m", s.code_height_m)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(SimError::invalid(key(f), format!("{v} must be > 0")));
        }
    }
    let normal_yaw = match s.facing.yaw_rad() {
        Some(y) if y.is_finite() => wrap_angle(y),
        Some(y) => {
            return Err(SimError::invalid(key("facing"), format!("{y} is not finite")));
        }
        // "Perpendicular to the road": facing the vehicle that drives past it, i.e. against the
        // direction of travel at the nearest point of the trajectory.
        None => {
            let d2 = |t: &TruthState| {
                (t.x_m - s.position.x()).powi(2) + (t.y_m - s.position.y()).powi(2)
            };
            let nearest = truth.iter().min_by(|a, b| d2(a).total_cmp(&d2(b))).expect("checked");
            wrap_angle(nearest.yaw_rad + std::f64::consts::PI)
        }
    };
    Ok(SignTruth {
        id: s.id.trim().to_ascii_lowercase(),
        pos: s.position,
        normal_yaw,
        width: s.code_width_m,
        height: s.code_height_m,
        retro: s.retroreflector,
    })
}

/// The sign-camera and radar frames the simulator's sensor models produce when the vehicle
/// follows `truth` past `signs`, in arrival order, stamped on `truth`'s clock.
///
/// - `truth`: the trajectory of the body-frame origin (centre of mass), ENU, strictly
///   increasing stamps, `yaw_rad` the body yaw; it is replayed by linear interpolation (the
///   sensors sample it at their own rates, first sample at `truth[0].stamp + start_offset_s`).
/// - `signs`: the coded signs, which are also what the camera may misread an id as. A sign
///   with `Facing::PerpendicularToRoad` faces the vehicle (against its direction of travel at the
///   nearest trajectory point).
/// - `seed`: the random streams are the simulator's (camera and radar streams of this seed), so
///   the same inputs and seed give bit-identical frames.
///
/// Errors name the offending input (`truth[12].stamp`, `signs[3] (id "c0").code_width_m`,
/// `radar.rate_hz`, ...). See the [module documentation](self) for an example.
pub fn observe_along(
    truth: &[TruthState],
    signs: &[SignLandmark],
    cfg: &ObserveConfig,
    seed: u64,
) -> Result<Vec<SensorFrame>, SimError> {
    cfg.validate()?;
    check_truth(truth)?;
    let mut true_signs = Vec::with_capacity(signs.len());
    for (i, s) in signs.iter().enumerate() {
        let t = sign_truth(i, s, truth)?;
        if true_signs.iter().any(|o: &SignTruth| o.id == t.id) {
            return Err(SimError::invalid(
                format!("signs[{i}].id"),
                format!("duplicate id {:?}", t.id),
            ));
        }
        true_signs.push(t);
    }
    let map: Vec<SignLandmark> = signs
        .iter()
        .zip(&true_signs)
        .map(|(s, t)| SignLandmark { id: t.id.clone(), ..s.clone() })
        .collect();
    let epoch = truth[0].stamp;
    let samples: Vec<[f64; 6]> = truth
        .iter()
        .map(|s| {
            [s.stamp.secs_since(epoch), s.x_m, s.y_m, s.yaw_rad, s.speed_mps, s.yaw_rate_radps]
        })
        .collect();
    let end = samples.last().map_or(0.0, |s| s[0]);
    let traj = Trajectory::replay(&samples, cfg.lf_m, cfg.lr_m);
    // The origin is not used by the sensor models (the replayed world is already ENU).
    let origin = Geodetic::from_degrees(0.0, 0.0, 0.0).expect("valid");
    let world = World::replay(origin, traj, true_signs, map, cfg.rcs, cfg.cg_height_m);
    let (gens, sensors) =
        generators(None, None, cfg.sign_camera.as_ref(), cfg.radar.as_ref(), end, seed);
    let info = LogInfo {
        scenario: "observe_along".into(),
        seed,
        start: Timestamp::ZERO,
        end: Timestamp::from_secs_f64(end),
        sensors,
    };
    let sim = Simulation::from_world(world, gens, Vec::new(), info);
    Ok(sim
        .map(|lf| {
            let mut f = lf.frame;
            f.stamp = epoch + Duration::from_nanos(f.stamp.as_nanos());
            f
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use infraloc_core::frames::Point3;
    use infraloc_core::stream::Facing;

    fn straight(n: usize) -> Vec<TruthState> {
        (0..n)
            .map(|k| TruthState {
                stamp: Timestamp::from_secs_f64(0.1 * k as f64),
                x_m: k as f64,
                y_m: 0.0,
                yaw_rad: 0.0,
                speed_mps: 10.0,
                yaw_rate_radps: 0.0,
            })
            .collect()
    }

    #[test]
    fn bad_inputs_are_errors_naming_the_input() {
        let cfg = ObserveConfig::new(1.2, 1.6, 0.5);
        let e = observe_along(&straight(1), &[], &cfg, 1).unwrap_err();
        assert!(e.to_string().contains("truth"));
        let mut t = straight(5);
        t[3].stamp = t[2].stamp;
        let e = observe_along(&t, &[], &cfg, 1).unwrap_err();
        assert!(e.to_string().contains("truth[3].stamp"), "{e}");
        let sign = SignLandmark {
            id: "ab".into(),
            position: Point3::new(1.0, 2.0, 1.0),
            code_width_m: -1.0,
            code_height_m: 0.3,
            facing: Facing::PerpendicularToRoad,
            retroreflector: false,
        };
        let e = observe_along(&straight(5), std::slice::from_ref(&sign), &cfg, 1).unwrap_err();
        assert!(e.to_string().contains("signs[0] (id \"ab\").code_width_m"), "{e}");
        let ok = SignLandmark { code_width_m: 0.3, ..sign };
        let e = observe_along(&straight(5), &[ok.clone(), ok], &cfg, 1).unwrap_err();
        assert!(e.to_string().contains("duplicate"), "{e}");
        let mut bad = cfg.clone();
        bad.radar = Some(RadarConfig { rate_hz: -1.0, ..RadarConfig::default() });
        let e = observe_along(&straight(5), &[], &bad, 1).unwrap_err();
        assert!(e.to_string().contains("radar.rate_hz"), "{e}");
    }

    #[test]
    fn perpendicular_signs_face_the_oncoming_vehicle() {
        let truth = straight(50);
        let s = SignLandmark::square("AB", Point3::new(20.0, -4.0, 1.4), 0.3);
        let t = sign_truth(0, &s, &truth).unwrap();
        assert!((t.normal_yaw.abs() - std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(t.id, "ab");
    }
}
