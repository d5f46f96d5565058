//! The vehicle front-end: the held inputs `[a, delta]` of the bicycle from the steering, the
//! IMU (with the gyro bias learnt while standing) and the CAN wheel speed, fused as the primary
//! speed sensor.

use crate::linalg::Vector;
use crate::models::bicycle;
use crate::passive::config::YawSource;
use crate::passive::fusion::Fusion;
use crate::passive::state::{ScaledBicycle, V, WheelSpeedSensor};
use crate::stream::Imu;

/// The vehicle counts as standing (the gyro bias is learnt, the yaw rate taken as 0) while the
/// wheel speed reads below this, m/s ...
pub const STANDING_WHEEL_SPEED_MPS: f64 = 0.05;
/// ... and the estimated speed is below this, m/s.
pub const STANDING_SPEED_MPS: f64 = 0.1;
/// IMU axis of the forward acceleration (body x).
const FORWARD: usize = 0;
/// IMU axis of the yaw rate (body z, up).
const UP: usize = 2;

/// The zero-order-hold inputs and what the vehicle sensors taught about them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleInputs {
    /// Held input `[a, delta]` (m/s^2, rad).
    u: Vector<2>,
    /// Gyro yaw-rate bias learnt while standing: (mean rad/s, samples).
    gyro_bias: (f64, u64),
    /// Last wheel-speed reading, m/s (NaN before the first).
    last_wheel_speed: f64,
}

impl Default for VehicleInputs {
    fn default() -> Self {
        Self { u: Vector::<2>::zeros(), gyro_bias: (0.0, 0), last_wheel_speed: f64::NAN }
    }
}

impl VehicleInputs {
    /// The held input `[a, delta]`.
    pub fn held(&self) -> &Vector<2> {
        &self.u
    }

    /// Fuses a wheel-speed reading, m/s.
    pub fn wheel_speed(&mut self, fusion: &mut Fusion, v: f64) {
        if !v.is_finite() {
            fusion.stats.invalid_frames += 1;
            return;
        }
        self.last_wheel_speed = v;
        // The scale error is a state (`SCALE`), not noise: added to R as well it would be
        // counted twice and, at speed, drown the speed information in the reading.
        let var = fusion.cfg.can.speed_sigma_mps.powi(2);
        // The wheel speed is the primary speed sensor: always fused (not gated), so the filter
        // follows hard acceleration and braking that the held input does not predict.
        let _ = fusion.update(&WheelSpeedSensor { var }, &Vector::<1>::new(v), f64::INFINITY);
    }

    /// Holds the road-wheel angle of a steering-wheel reading, rad (with `yaw_source =
    /// "steering"`).
    pub fn steering(&mut self, fusion: &mut Fusion, steering_wheel_angle_rad: f64) {
        if !steering_wheel_angle_rad.is_finite() {
            fusion.stats.invalid_frames += 1;
        } else if fusion.cfg.filter.yaw_source == YawSource::Steering {
            self.u[bicycle::DELTA] = steering_wheel_angle_rad / fusion.cfg.vehicle.steering_ratio;
        }
    }

    /// Takes an IMU reading (body axes, m/s^2 and rad/s): the acceleration input with
    /// `imu.use_accel`, the steering equivalent of the yaw rate with `yaw_source = "gyro"`.
    pub fn imu(&mut self, fusion: &mut Fusion, model: &ScaledBicycle, sample: &Imu) {
        let (accel, gyro) = (sample.accel_mps2, sample.gyro_radps);
        if !accel.iter().chain(gyro.iter()).all(|v| v.is_finite()) {
            fusion.stats.invalid_frames += 1;
            return;
        }
        let standing = self.last_wheel_speed.abs() < STANDING_WHEEL_SPEED_MPS
            && fusion.est.mean[V].abs() < STANDING_SPEED_MPS;
        if standing {
            let (mean, n) = self.gyro_bias;
            let n1 = n + 1;
            self.gyro_bias = (mean + (gyro[UP] - mean) / n1 as f64, n1);
        }
        if let Some(imu) = &fusion.cfg.imu {
            if imu.use_accel {
                self.u[bicycle::A] = accel[FORWARD];
            }
            if fusion.cfg.filter.yaw_source == YawSource::Gyro {
                let rate = if standing { 0.0 } else { gyro[UP] - self.gyro_bias.0 };
                self.u[bicycle::DELTA] = model.bike.steering_for_yaw_rate(fusion.est.mean[V], rate);
            }
        }
    }
}
