//! Self-calibration: what the real car hides and the estimator cannot know exactly, estimated
//! as states of the filter (as visual-inertial systems estimate the camera-IMU extrinsics).
//!
//! The unknowns ([`crate::passive::state::CALIBRATION`]) are static:
//! - **camera mount yaw** ([`CAMERA_YAW`]): the sign camera's boresight is the configured
//!   `sign_camera.mount.yaw_deg` plus this error. It enters only the camera bearing,
//!   `bearing = atan2(sign - sensor) - psi - (mount yaw + error)` ([`MountYawState`]).
//! - **radar mount yaw** ([`RADAR_YAW`]): the same for the radar's azimuth. The radar's range
//!   rate of a stationary reflector, `-v cos(angle between the motion and the line of sight)`,
//!   does not depend on where the boresight points, so only the azimuth row carries it.
//! - **steering-wheel offset** ([`STEERING_OFFSET`]): the CAN steering-wheel angle reads the
//!   true angle plus this offset; the road-wheel input is `swa / ratio - offset / ratio`
//!   ([`crate::passive::state::ScaledBicycle::steering_offset_gain`]).
//!
//! **Observability.** At a standstill none of them is observable: a sign's bearing fixes
//! `psi + camera yaw` and `psi + radar yaw`, never the parts. They become observable with
//! motion past signs:
//! - the heading `psi` is observed by the *motion*: the bicycle turns the speed into a
//!   displacement along `psi`, and the sign fixes at successive places measure that
//!   displacement, so the track of fixes fixes `psi` independently of any bearing;
//! - a camera yaw error then shows as a bearing residual that the position cannot explain: a
//!   position shift `d` moves a sign's bearing by `d / r` across the line of sight, which
//!   changes with the range `r` and the bearing while the car approaches and passes the sign
//!   (and the width-range does not move with the yaw at all), whereas the yaw error moves every
//!   bearing by the same angle. One sign passed at speed separates them; more signs and both
//!   sides of the road separate them better. The radar yaw is observed the same way by the
//!   radar azimuths;
//! - a steering offset turns into a constant yaw-rate error `v offset / (ratio L)`: a heading
//!   drift, so a lateral error growing with the square of the distance between fixes. It is
//!   told from a heading error (linear growth) by that curvature, so it needs fixes spread
//!   over distance at speed, not at a standstill. With `filter.yaw_source = "gyro"` the steering
//!   is not the yaw input and the offset is not estimated.
//!
//! **Not estimated: the sensors' stamp offsets.** A sign fix stamped `delta` late places the car
//! where it was `delta` earlier, `v delta` behind; at a constant speed that is the same as a
//! position error, which the sign fixes themselves define, so an offset common to the sensors
//! that see signs is unobservable from the log alone (it needs an outside time reference, such as
//! a GNSS receiver's pulse per second). Only the offsets between sensors are observable: camera
//! against radar by the signs both see, either against the CAN / IMU clock while the speed
//! changes. None of them is a state yet (issue 8 item 2).
//!
//! The priors come from `[self_calibration]` (every key documented in
//! `examples/config/passive.toml`); [`VehicleCalibrationFile`] (VEHICLE.toml, written by
//! `infraloc calibrate vehicle`) replaces the nominal mounts and the priors by a batch estimate.
//! The thesis' method has no such states: it runs with them inert.

use serde::{Deserialize, Serialize};

use crate::config::{Check, Config};
use crate::error::Error;
use crate::gaussian::Gaussian;
use crate::linalg::{Matrix, Vector};
use crate::models::SensorModel;
use crate::passive::config::{LocalizerConfig, YawSource};
pub use crate::passive::state::{CALIBRATION, CAMERA_YAW, RADAR_YAW, STATE_DIM, STEERING_OFFSET};

/// Prior variance of an unknown that is not calibrated (rad^2): it stays at this value, never
/// coupled to anything (its Jacobian columns are zero), only so the covariance stays definite.
pub const INERT_CALIBRATION_VAR: f64 = 1e-6;

/// `[self_calibration]`: which unknowns the localizer estimates online and their priors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SelfCalibrationConfig {
    /// Estimate the unknowns online (false: the configured mounts and a zero steering offset
    /// are taken as exact, as before self-calibration existed).
    pub enabled: bool,
    /// Prior sigma of the sign camera's mount-yaw error, deg.
    pub camera_mount_yaw_sigma_deg: f64,
    /// Prior sigma of the radar's mount-yaw error, deg.
    pub radar_mount_yaw_sigma_deg: f64,
    /// Prior mean of the steering-wheel offset (the CAN reading minus the true angle), deg at
    /// the steering wheel.
    pub steering_offset_deg: f64,
    /// Prior sigma of the steering-wheel offset, deg at the steering wheel.
    pub steering_offset_sigma_deg: f64,
    /// A VEHICLE.toml (`infraloc calibrate vehicle --out`) whose estimates replace the mount
    /// yaws and these priors; a relative path is relative to the configuration file. The
    /// caller that reads files resolves it ([`VehicleCalibrationFile::apply`]) before the
    /// localizer is built, which refuses an unresolved one.
    pub file: Option<String>,
    /// Hold the unknowns at their prior mean, with no uncertainty of their own, until the
    /// filter is `tracking` after its start or a re-initialisation (the integrity monitor's
    /// `acquire_fixes` accepted camera fixes), then release them with their prior sigmas
    /// ([`hold_calibration`], [`release_calibration`]). While the position is still uncertain by
    /// metres, a sign's bearing residuals are explained as well by a mount yaw as by the
    /// position, and what the unknowns learn then is the position's error. Default true.
    pub hold_until_tracking: bool,
}

impl Default for SelfCalibrationConfig {
    fn default() -> Self {
        SelfCalibrationConfig {
            enabled: false,
            camera_mount_yaw_sigma_deg: DEFAULT_MOUNT_YAW_SIGMA_DEG,
            radar_mount_yaw_sigma_deg: DEFAULT_MOUNT_YAW_SIGMA_DEG,
            steering_offset_deg: 0.0,
            steering_offset_sigma_deg: DEFAULT_STEERING_OFFSET_SIGMA_DEG,
            file: None,
            hold_until_tracking: true,
        }
    }
}

/// Default prior sigma of a mount-yaw error, deg: roof-rack mounts fitted by hand are off by a
/// few tenths of a degree (docs/design.md 6; issue 8 item 6 "yaw of order 0.5 deg").
pub const DEFAULT_MOUNT_YAW_SIGMA_DEG: f64 = 0.5;
/// Default prior sigma of the steering-wheel offset, deg at the steering wheel: a wheel
/// alignment centres the steering wheel to within a few degrees, and the angle sensor's zero is
/// set against that centre.
pub const DEFAULT_STEERING_OFFSET_SIGMA_DEG: f64 = 2.0;

impl SelfCalibrationConfig {
    /// Checks the keys (under `self_calibration`).
    pub fn validate(&self) -> Result<(), Error> {
        let c = Check::at("self_calibration");
        c.positive("camera_mount_yaw_sigma_deg", self.camera_mount_yaw_sigma_deg)?;
        c.positive("radar_mount_yaw_sigma_deg", self.radar_mount_yaw_sigma_deg)?;
        c.finite("steering_offset_deg", self.steering_offset_deg)?;
        c.positive("steering_offset_sigma_deg", self.steering_offset_sigma_deg)
    }
}

/// The error of a localizer built from a configuration whose `self_calibration.file` was not
/// resolved by the caller ([`VehicleCalibrationFile::apply`]).
pub fn unresolved_file() -> Error {
    Error::Config {
        key: "self_calibration.file".into(),
        message: "the VEHICLE.toml must be read and applied before the localizer is built \
                  (infraloc locate does; a library caller uses VehicleCalibrationFile::apply)"
            .into(),
    }
}

/// Which unknowns a localizer estimates: those enabled whose sensor feeds the filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Calibrated {
    /// The camera mount yaw (a sign camera is configured).
    pub camera_yaw: bool,
    /// The radar mount yaw (a radar is configured).
    pub radar_yaw: bool,
    /// The steering-wheel offset (the steering is the yaw input).
    pub steering_offset: bool,
}

impl Calibrated {
    /// What `cfg` calibrates when the method has the states (`method_has_states`: the thesis'
    /// method as printed has none).
    pub fn of(cfg: &LocalizerConfig, method_has_states: bool) -> Self {
        let on = cfg.self_calibration.enabled && method_has_states;
        Calibrated {
            camera_yaw: on && cfg.sign_camera.is_some(),
            radar_yaw: on && cfg.radar.is_some(),
            steering_offset: on && cfg.filter.yaw_source == YawSource::Steering,
        }
    }

    /// Whether the unknown at state index `i` ([`CALIBRATION`]) is estimated.
    pub fn at(&self, i: usize) -> bool {
        match i {
            CAMERA_YAW => self.camera_yaw,
            RADAR_YAW => self.radar_yaw,
            STEERING_OFFSET => self.steering_offset,
            _ => false,
        }
    }

    /// The prior mean and variance of each unknown ([`CALIBRATION`] order), rad and rad^2.
    pub fn prior(&self, cfg: &SelfCalibrationConfig) -> [(f64, f64); 3] {
        let var = |on: bool, sigma_deg: f64| {
            if on { sigma_deg.to_radians().powi(2) } else { INERT_CALIBRATION_VAR }
        };
        let steer_mean =
            if self.steering_offset { cfg.steering_offset_deg.to_radians() } else { 0.0 };
        [
            (0.0, var(self.camera_yaw, cfg.camera_mount_yaw_sigma_deg)),
            (0.0, var(self.radar_yaw, cfg.radar_mount_yaw_sigma_deg)),
            (steer_mean, var(self.steering_offset, cfg.steering_offset_sigma_deg)),
        ]
    }
}

/// Restarts the unknowns at their prior (mean into `mean`, variance into the otherwise zeroed
/// `cov`) on a re-initialisation: it happens because the filter was locked on a wrong position,
/// and whatever the unknowns learnt then explains that wrong position's residuals (on a seed of
/// passive-20mph with the mounts off, keeping them left the radar yaw 0.3 deg off at 8 sigma).
pub fn restart_calibration(
    calibrated: &Calibrated,
    cfg: &SelfCalibrationConfig,
    mean: &mut Vector<STATE_DIM>,
    cov: &mut Matrix<STATE_DIM, STATE_DIM>,
) {
    for (i, (m, v)) in CALIBRATION.into_iter().zip(calibrated.prior(cfg)) {
        mean[i] = m;
        cov[(i, i)] = v;
    }
}

/// Holds the estimated unknowns (`calibrated`) at their current mean with the inert variance
/// [`INERT_CALIBRATION_VAR`] and no correlation: the filter then takes them as known (module
/// docs: `hold_until_tracking`).
pub fn hold_calibration(calibrated: &Calibrated, cov: &mut Matrix<STATE_DIM, STATE_DIM>) {
    set_calibration_variance(calibrated, cov, |_| INERT_CALIBRATION_VAR);
}

/// Releases the held unknowns: each estimated one gets its prior variance from `cfg`, no
/// correlation with the rest of the state (the covariance stays positive definite: the rest is a
/// principal block of a positive-definite matrix).
pub fn release_calibration(
    calibrated: &Calibrated,
    cfg: &SelfCalibrationConfig,
    cov: &mut Matrix<STATE_DIM, STATE_DIM>,
) {
    let prior = calibrated.prior(cfg);
    set_calibration_variance(calibrated, cov, |k| prior[k].1);
}

fn set_calibration_variance(
    calibrated: &Calibrated,
    cov: &mut Matrix<STATE_DIM, STATE_DIM>,
    var: impl Fn(usize) -> f64,
) {
    for (k, i) in CALIBRATION.into_iter().enumerate() {
        if !calibrated.at(i) {
            continue;
        }
        for j in 0..STATE_DIM {
            cov[(i, j)] = 0.0;
            cov[(j, i)] = 0.0;
        }
        cov[(i, i)] = var(k);
    }
}

/// The bearing's row in the landmark measurements the localizer fuses (`RangeBearing`:
/// `[range, bearing]`; `RangeBearingRate`: `[range, bearing, range rate]`).
pub const LANDMARK_BEARING_ROW: usize = 1;

/// A landmark measurement whose sensor's mount yaw carries an error estimated in the state at
/// `index`: `inner` was built with the mount yaw `linearised_at + configured` (rad), and the
/// bearing row `bearing_row` is moved by `-(x[index] - linearised_at)`.
///
/// Exact for any model whose mount yaw enters only as `bearing = (...) - mount yaw` in that row
/// (every landmark model of [`crate::models`]: `RangeBearing`, `Bearing`, `RangeBearingRate`,
/// whose range rate depends on `bearing + mount yaw`, which the mount yaw leaves unchanged);
/// the Jacobian column of `index` is `-1` in the bearing row.
///
/// ```
/// use infraloc_core::frames::{BodyFromSensor, Point2};
/// use infraloc_core::linalg::{Matrix, Vector};
/// use infraloc_core::models::{PoseLayout, RangeBearing, SensorModel};
/// use infraloc_core::passive::selfcal::MountYawState;
/// let inner = RangeBearing { layout: PoseLayout::BICYCLE, mount: BodyFromSensor::identity(),
///                            landmark: Point2::new(10.0, 0.0), cov: Matrix::<2, 2>::identity() };
/// // State [x, y, v, psi, mount-yaw error]: the sensor really points 0.01 rad to the left.
/// let m = MountYawState { inner, index: 4, bearing_row: 1, linearised_at: 0.0 };
/// let x = Vector::<5>::from_column_slice(&[0.0, 0.0, 5.0, 0.0, 0.01]);
/// assert!((m.measure(&x)[1] + 0.01).abs() < 1e-12); // the sign appears 0.01 rad to the right
/// assert_eq!(m.jacobian(&x)[(1, 4)], -1.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MountYawState<S> {
    /// The landmark model at the mount yaw `configured + linearised_at`.
    pub inner: S,
    /// State index of the mount-yaw error, rad.
    pub index: usize,
    /// The bearing's row in the measurement.
    pub bearing_row: usize,
    /// The mount-yaw error `inner`'s mount already includes, rad.
    pub linearised_at: f64,
}

impl<const N: usize, const M: usize, S: SensorModel<N, M>> SensorModel<N, M> for MountYawState<S> {
    const ANGLES: &'static [usize] = S::ANGLES;
    fn measure(&self, x: &Vector<N>) -> Vector<M> {
        let mut z = self.inner.measure(x);
        z[self.bearing_row] =
            crate::angle::wrap_angle(z[self.bearing_row] - (x[self.index] - self.linearised_at));
        z
    }
    fn jacobian(&self, x: &Vector<N>) -> Matrix<M, N> {
        let mut h = self.inner.jacobian(x);
        h[(self.bearing_row, self.index)] -= 1.0;
        h
    }
    fn noise_covariance(&self, x: &Vector<N>) -> Matrix<M, M> {
        self.inner.noise_covariance(x)
    }
    fn residual(&self, z: &Vector<M>, z_pred: &Vector<M>) -> Vector<M> {
        self.inner.residual(z, z_pred)
    }
}

/// One unknown's estimate, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UnknownEstimate {
    /// The estimate, deg.
    pub value_deg: f64,
    /// Its standard deviation, deg.
    pub sigma_deg: f64,
}

/// What the filter has learnt about the car's sensors: each calibrated unknown's estimate and
/// sigma (`None`: not calibrated). The mount yaws are errors against the configured mounts.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CalibrationEstimate {
    /// Camera mount-yaw error (true minus configured), deg.
    pub camera_mount_yaw_error: Option<UnknownEstimate>,
    /// Radar mount-yaw error (true minus configured), deg.
    pub radar_mount_yaw_error: Option<UnknownEstimate>,
    /// Steering-wheel offset (reading minus true angle), deg at the steering wheel.
    pub steering_offset: Option<UnknownEstimate>,
}

impl CalibrationEstimate {
    /// The calibrated unknowns of `est`.
    pub fn of(est: &Gaussian<STATE_DIM>, calibrated: &Calibrated) -> Self {
        let get = |i: usize| {
            calibrated.at(i).then(|| UnknownEstimate {
                value_deg: est.mean[i].to_degrees(),
                sigma_deg: est.cov[(i, i)].max(0.0).sqrt().to_degrees(),
            })
        };
        CalibrationEstimate {
            camera_mount_yaw_error: get(CAMERA_YAW),
            radar_mount_yaw_error: get(RADAR_YAW),
            steering_offset: get(STEERING_OFFSET),
        }
    }

    /// The VEHICLE.toml of this estimate for the configuration `cfg` it was made with: the
    /// absolute mount yaws (configured plus the error) and the steering offset, with sigmas.
    pub fn to_file(&self, cfg: &LocalizerConfig) -> VehicleCalibrationFile {
        let abs = |e: Option<UnknownEstimate>, base: Option<f64>| {
            e.zip(base).map(|(e, b)| UnknownEstimate { value_deg: b + e.value_deg, ..e })
        };
        VehicleCalibrationFile {
            camera_mount_yaw: abs(
                self.camera_mount_yaw_error,
                cfg.sign_camera.map(|c| c.mount.yaw_deg),
            ),
            radar_mount_yaw: abs(self.radar_mount_yaw_error, cfg.radar.map(|r| r.mount.yaw_deg)),
            steering_offset: self.steering_offset,
        }
    }
}

/// VEHICLE.toml: a batch calibration of the car (`infraloc calibrate vehicle --out`), read
/// through `[self_calibration] file = "..."`. Each table is optional:
///
/// ```toml
/// [camera_mount_yaw]          # the sign camera's mount yaw, deg CCW from the body x axis
/// value_deg = 0.21
/// sigma_deg = 0.02
/// [radar_mount_yaw]           # the radar's
/// value_deg = -0.48
/// sigma_deg = 0.03
/// [steering_offset]           # CAN steering-wheel reading minus the true angle, deg
/// value_deg = 1.02
/// sigma_deg = 0.05
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleCalibrationFile {
    /// The sign camera's mount yaw, deg.
    pub camera_mount_yaw: Option<UnknownEstimate>,
    /// The radar's mount yaw, deg.
    pub radar_mount_yaw: Option<UnknownEstimate>,
    /// The steering-wheel offset, deg at the steering wheel.
    pub steering_offset: Option<UnknownEstimate>,
}

impl Config for VehicleCalibrationFile {
    fn validate(&self) -> Result<(), Error> {
        for (key, e) in [
            ("camera_mount_yaw", self.camera_mount_yaw),
            ("radar_mount_yaw", self.radar_mount_yaw),
            ("steering_offset", self.steering_offset),
        ] {
            if let Some(e) = e {
                let c = Check::at(key);
                c.in_range("value_deg", e.value_deg, -180.0, 180.0)?;
                c.positive("sigma_deg", e.sigma_deg)?;
            }
        }
        Ok(())
    }
}

impl VehicleCalibrationFile {
    /// Puts the file's estimates into `cfg`: the mount yaws replace the configured ones, the
    /// sigmas and the steering offset become the self-calibration priors (which go on being
    /// refined online when `self_calibration.enabled`); `self_calibration.file` is cleared (it
    /// is resolved). A table for a sensor `cfg` does not have is refused.
    pub fn apply(&self, cfg: &mut LocalizerConfig) -> Result<(), Error> {
        let missing = |key: &str, section: &str| Error::Config {
            key: format!("self_calibration.file: {key}"),
            message: format!("the configuration has no [{section}] for this estimate"),
        };
        let sc = &mut cfg.self_calibration;
        if let Some(e) = self.camera_mount_yaw {
            let cam = cfg
                .sign_camera
                .as_mut()
                .ok_or_else(|| missing("camera_mount_yaw", "sign_camera"))?;
            cam.mount.yaw_deg = e.value_deg;
            sc.camera_mount_yaw_sigma_deg = e.sigma_deg;
        }
        if let Some(e) = self.radar_mount_yaw {
            let radar = cfg.radar.as_mut().ok_or_else(|| missing("radar_mount_yaw", "radar"))?;
            radar.mount.yaw_deg = e.value_deg;
            sc.radar_mount_yaw_sigma_deg = e.sigma_deg;
        }
        if let Some(e) = self.steering_offset {
            sc.steering_offset_deg = e.value_deg;
            sc.steering_offset_sigma_deg = e.sigma_deg;
        }
        sc.file = None;
        cfg.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{Body, Point2, Pose2, Radar};
    use crate::models::{LandmarkOffset, PoseLayout, RangeBearingRate};
    use crate::passive::state::{FIRST_SIGN_OFFSET, LAYOUT, PSI, V, X, Y};

    #[test]
    fn held_unknowns_are_inert_and_released_ones_get_their_prior() {
        let calibrated = Calibrated { camera_yaw: true, radar_yaw: false, steering_offset: true };
        let cfg = SelfCalibrationConfig::default();
        // A correlated, positive-definite covariance.
        let a = Matrix::<STATE_DIM, STATE_DIM>::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 * 0.1);
        let mut cov = a * a.transpose() + Matrix::<STATE_DIM, STATE_DIM>::identity();
        let before = cov;
        hold_calibration(&calibrated, &mut cov);
        for i in [CAMERA_YAW, STEERING_OFFSET] {
            assert_eq!(cov[(i, i)], INERT_CALIBRATION_VAR);
            assert!((0..STATE_DIM).filter(|&j| j != i).all(|j| cov[(i, j)] == 0.0));
        }
        // What is not estimated is left alone.
        assert_eq!(cov[(RADAR_YAW, X)], before[(RADAR_YAW, X)]);
        release_calibration(&calibrated, &cfg, &mut cov);
        let prior = calibrated.prior(&cfg);
        assert_eq!(cov[(CAMERA_YAW, CAMERA_YAW)], prior[0].1);
        assert_eq!(cov[(STEERING_OFFSET, STEERING_OFFSET)], prior[2].1);
        assert!(cov.cholesky().is_some(), "still positive definite");
    }

    fn radar_model(yaw_at: f64) -> MountYawState<LandmarkOffset<RangeBearingRate<Radar>>> {
        let inner = RangeBearingRate {
            layout: LAYOUT,
            mount: Pose2::<Body, Radar>::new(0.35, -0.6, 0.1 + yaw_at),
            landmark: Point2::new(30.0, -4.0),
            cov: Matrix::<3, 3>::identity(),
        };
        let inner =
            LandmarkOffset { inner, layout: PoseLayout::BICYCLE, offset: FIRST_SIGN_OFFSET };
        MountYawState {
            inner,
            index: RADAR_YAW,
            bearing_row: LANDMARK_BEARING_ROW,
            linearised_at: yaw_at,
        }
    }

    #[test]
    fn the_mount_yaw_jacobian_matches_central_differences_and_the_true_mount() {
        let mut x = Vector::<STATE_DIM>::zeros();
        (x[X], x[Y], x[V], x[PSI]) = (2.0, 1.0, 9.0, 0.2);
        x[RADAR_YAW] = 0.008;
        x[FIRST_SIGN_OFFSET] = 0.05;
        let m = radar_model(0.003);
        // The wrapped model at error e equals the plain model built at the mount 0.1 + e.
        let exact = radar_model(x[RADAR_YAW]).inner.measure(&x);
        assert!((m.measure(&x) - exact).amax() < 1e-12, "{} vs {}", m.measure(&x), exact);
        let h = m.jacobian(&x);
        for c in 0..STATE_DIM {
            let mut e = Vector::<STATE_DIM>::zeros();
            e[c] = 1e-6;
            let num = (m.measure(&(x + e)) - m.measure(&(x - e))) / 2e-6;
            for r in 0..3 {
                assert!(
                    (num[r] - h[(r, c)]).abs() < 1e-6,
                    "row {r} col {c}: {} vs {}",
                    num[r],
                    h[(r, c)]
                );
            }
        }
        assert_eq!(h[(LANDMARK_BEARING_ROW, RADAR_YAW)], -1.0);
        assert_eq!(h[(0, RADAR_YAW)], 0.0, "the range does not depend on the boresight");
        assert_eq!(h[(2, RADAR_YAW)], 0.0, "nor does the range rate");
    }

    #[test]
    fn the_thesis_method_and_a_disabled_section_calibrate_nothing() {
        let mut cfg = LocalizerConfig::example();
        assert_eq!(Calibrated::of(&cfg, true), Calibrated::default(), "disabled by default");
        cfg.self_calibration.enabled = true;
        assert_eq!(Calibrated::of(&cfg, false), Calibrated::default());
        let on = Calibrated::of(&cfg, true);
        assert!(on.camera_yaw && on.radar_yaw && on.steering_offset);
        cfg.filter.yaw_source = YawSource::Gyro;
        cfg.radar = None;
        let on = Calibrated::of(&cfg, true);
        assert!(on.camera_yaw && !on.radar_yaw && !on.steering_offset);
        let prior = on.prior(&cfg.self_calibration);
        assert!((prior[0].1 - 0.5f64.to_radians().powi(2)).abs() < 1e-15);
        assert_eq!(prior[1].1, INERT_CALIBRATION_VAR);
    }

    #[test]
    fn a_vehicle_file_replaces_the_mounts_and_the_priors() {
        let mut cfg = LocalizerConfig::example();
        cfg.self_calibration.enabled = true;
        cfg.self_calibration.file = Some("VEHICLE.toml".into());
        let est = CalibrationEstimate {
            camera_mount_yaw_error: Some(UnknownEstimate { value_deg: 0.2, sigma_deg: 0.02 }),
            radar_mount_yaw_error: Some(UnknownEstimate { value_deg: -0.5, sigma_deg: 0.03 }),
            steering_offset: Some(UnknownEstimate { value_deg: 1.0, sigma_deg: 0.1 }),
        };
        let file = est.to_file(&cfg);
        let text = toml::to_string(&file).unwrap();
        let back: VehicleCalibrationFile = crate::config::load(&text).unwrap();
        assert_eq!(back, file);
        back.apply(&mut cfg).unwrap();
        assert!((cfg.sign_camera.unwrap().mount.yaw_deg - 0.2).abs() < 1e-12);
        assert!((cfg.radar.unwrap().mount.yaw_deg + 0.5).abs() < 1e-12);
        let sc = &cfg.self_calibration;
        assert_eq!((sc.steering_offset_deg, sc.steering_offset_sigma_deg), (1.0, 0.1));
        assert_eq!(sc.camera_mount_yaw_sigma_deg, 0.02);
        assert!(sc.file.is_none(), "resolved");
        // A sigma of 0 is refused naming its key; so is an estimate for a missing sensor.
        let bad = text.replace("sigma_deg = 0.02", "sigma_deg = 0.0");
        let err = crate::config::load::<VehicleCalibrationFile>(&bad).unwrap_err();
        assert!(err.to_string().contains("camera_mount_yaw.sigma_deg"), "{err}");
        cfg.radar = None;
        assert!(back.apply(&mut cfg).is_err());
    }
}
