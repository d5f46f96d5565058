//! `[realism]`: what a real car adds to its datasheet description and nobody knows, so no
//! estimator configuration has it: the sensors' true mounts off their nominal ones, a
//! steering-wheel offset, the sensors' stamp offsets, the vehicle radar tracker's lag and ghost
//! objects. The sensor sections of a scenario describe the car as the integrator knows it (the
//! nominal mounts an estimator's configuration has); [`crate::as_built`] draws the true car from
//! them and these figures, seeded. `enabled = false` is the ideal world: the true car is the
//! nominal one, its sign camera's lens exactly the calibrated `dist`.

use serde::{Deserialize, Serialize};

use infraloc_core::config::Check;

use crate::error::SimError;

/// Largest mount yaw error sigma accepted, degrees (beyond it the mount is not "nominal").
pub const MAX_MOUNT_YAW_SIGMA_DEG: f64 = 10.0;
/// Largest lever-arm error sigma accepted, m.
pub const MAX_MOUNT_LEVER_SIGMA_M: f64 = 0.5;
/// Largest steering-wheel offset sigma accepted, degrees.
pub const MAX_STEERING_OFFSET_SIGMA_DEG: f64 = 20.0;
/// Largest stamp-offset sigma accepted, s (a third of the largest clock offset).
pub const MAX_STAMP_OFFSET_SIGMA_S: f64 = super::sensors::MAX_CLOCK_OFFSET_S / 3.0;

/// Largest lens-calibration sigma accepted per distortion coefficient (a tenth of the largest
/// coefficient accepted: beyond it the lens was not calibrated).
pub const MAX_LENS_DIST_SIGMA: f64 = super::sensors::MAX_DISTORTION_COEFFICIENT / 10.0;

/// `[realism]`: the hidden truth of the ego vehicle (module documentation). Every figure
/// defaults to 0 (no effect), `enabled` to true.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct RealismConfig {
    /// false: the ideal world: every key below is ignored, the true car is the nominal one
    /// (the sign camera's lens exactly its calibrated `dist`, as the estimator's configuration
    /// states it). Default true.
    pub enabled: bool,
    /// 1-sigma error of each ego sensor's mount yaw (sign camera, radar, IMU, GNSS antenna
    /// has none), degrees: the true yaw is the section's `mount.yaw_deg` plus a seeded
    /// N(0, sigma) draw. Default 0.
    pub mount_yaw_sigma_deg: f64,
    /// 1-sigma error of each ego sensor's lever arm, per axis (x, y, z), m. Default 0.
    pub mount_lever_sigma_m: f64,
    /// 1-sigma steering-wheel offset (a mis-centred wheel after an alignment), degrees: one
    /// draw per run, added to `sensors.can.steering_offset_deg`. Default 0.
    pub steering_offset_sigma_deg: f64,
    /// 1-sigma offset of each ego sensor's stamps from its true sample time (uncompensated
    /// latency and clock offset), s: one draw per sensor (sign camera, radar, CAN, IMU) added
    /// to its `clock_offset_s`. Default 0.
    pub stamp_offset_sigma_s: f64,
    /// Time constant of the vehicle radar's on-chip tracker, s, added to
    /// `sensors.radar.object_lag_s`. Default 0.
    pub radar_object_lag_s: f64,
    /// Ghost objects per frame of the vehicle radar's tracker (Poisson mean), added to
    /// `sensors.radar.false_objects_per_frame`. Default 0.
    pub radar_false_objects_per_frame: f64,
    /// 1-sigma error of the sign camera's lens calibration, per Brown-Conrady coefficient
    /// `[k1, k2, p1, p2, k3]`: the true lens is `sensors.sign_camera.dist` (the calibrated
    /// one, which the estimator's configuration states) plus a seeded N(0, sigma) draw per
    /// coefficient. Default zeros.
    pub lens_dist_sigma: [f64; 5],
    /// The truth's tyres (`[realism.tyres]`): with them the true motion is the dynamic bicycle
    /// with linear tyres (slip, understeer) instead of the kinematic one the estimator uses.
    /// Default none (kinematic).
    pub tyres: Option<TyreConfig>,
}

/// `[realism.tyres]`: the dynamic bicycle with linear tyres (Rajamani, Vehicle Dynamics and
/// Control, 2nd ed. 2012, section 2.3: `m v (beta' + r) = Fyf + Fyr`, `Iz r' = lf Fyf - lr
/// Fyr`, `Fyf = Cf (delta - beta - lf r / v)`, `Fyr = Cr (lr r / v - beta)`), with the axle
/// distances of `[vehicle]`. Below [`DYNAMIC_MIN_SPEED_MPS`] the kinematic bicycle (the limit of
/// the dynamic one at low speed, where its equations are stiff).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct TyreConfig {
    /// Vehicle mass, kg.
    pub mass_kg: f64,
    /// Yaw moment of inertia about the centre of mass, kg m^2.
    pub yaw_inertia_kgm2: f64,
    /// Cornering stiffness of the front axle (both tyres), N/rad.
    pub front_cornering_stiffness_npr: f64,
    /// Cornering stiffness of the rear axle (both tyres), N/rad.
    pub rear_cornering_stiffness_npr: f64,
}

/// Below this speed the truth is the kinematic bicycle even with `[realism.tyres]`, m/s: the
/// dynamic bicycle's slip dynamics have the rate `(Cf + Cr) / (m v)`, too fast for the 500 Hz
/// integration near standstill (222 /s at 0.5 m/s for a car).
pub const DYNAMIC_MIN_SPEED_MPS: f64 = 1.0;

impl Default for RealismConfig {
    fn default() -> Self {
        RealismConfig {
            enabled: true,
            mount_yaw_sigma_deg: 0.0,
            mount_lever_sigma_m: 0.0,
            steering_offset_sigma_deg: 0.0,
            stamp_offset_sigma_s: 0.0,
            radar_object_lag_s: 0.0,
            radar_false_objects_per_frame: 0.0,
            lens_dist_sigma: [0.0; 5],
            tyres: None,
        }
    }
}

impl RealismConfig {
    /// The ideal world: realism turned off.
    pub fn ideal() -> Self {
        RealismConfig { enabled: false, ..RealismConfig::default() }
    }

    /// Checks every key; the error names it (`realism.<key>`).
    pub(crate) fn check(&self) -> Result<(), SimError> {
        let v = Check::at("realism");
        v.in_range("mount_yaw_sigma_deg", self.mount_yaw_sigma_deg, 0.0, MAX_MOUNT_YAW_SIGMA_DEG)?;
        v.in_range("mount_lever_sigma_m", self.mount_lever_sigma_m, 0.0, MAX_MOUNT_LEVER_SIGMA_M)?;
        v.in_range(
            "steering_offset_sigma_deg",
            self.steering_offset_sigma_deg,
            0.0,
            MAX_STEERING_OFFSET_SIGMA_DEG,
        )?;
        v.in_range(
            "stamp_offset_sigma_s",
            self.stamp_offset_sigma_s,
            0.0,
            MAX_STAMP_OFFSET_SIGMA_S,
        )?;
        v.non_negative("radar_object_lag_s", self.radar_object_lag_s)?;
        v.in_range(
            "radar_false_objects_per_frame",
            self.radar_false_objects_per_frame,
            0.0,
            super::radar::MAX_FALSE_PER_FRAME,
        )?;
        for (i, d) in self.lens_dist_sigma.iter().enumerate() {
            v.in_range(&format!("lens_dist_sigma[{i}]"), *d, 0.0, MAX_LENS_DIST_SIGMA)?;
        }
        if let Some(t) = &self.tyres {
            let tv = v.child("tyres");
            tv.positive("mass_kg", t.mass_kg)?;
            tv.positive("yaw_inertia_kgm2", t.yaw_inertia_kgm2)?;
            tv.positive("front_cornering_stiffness_npr", t.front_cornering_stiffness_npr)?;
            tv.positive("rear_cornering_stiffness_npr", t.rear_cornering_stiffness_npr)?;
        }
        Ok(())
    }
}
