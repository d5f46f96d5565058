//! IMU: specific force and angular rate in the IMU's axes (the body axes rotated by the mount
//! yaw), on a flat road (no roll, pitch or road grade).
//!
//! Specific force at the mount = the exact acceleration of the bicycle's centre of mass in the
//! body frame, `a_cm = (v' cos b - v (r + b') sin b, v' sin b + v (r + b') cos b)`, plus the
//! lever-arm terms `(-r' ly - r^2 lx, r' lx - r^2 ly)`, plus +g on z; then bias and white noise.
//! Gyro: `(0, 0, r)` + bias (initial value + random walk) + white noise.

use infraloc_core::stream::{FrameData, Imu};

use super::SimSensor;
use crate::config::ImuConfig;
use crate::rng::{self, SimRng};
use crate::world::World;

/// Standard gravity, m/s^2.
pub(crate) const G: f64 = 9.806_65;

/// The IMU (on the ego vehicle) as a [`SimSensor`]; its gyro bias walks between samples.
pub(crate) struct ImuSensor {
    cfg: ImuConfig,
    bias: [f64; 3],
    last_t: Option<f64>,
}

impl ImuSensor {
    pub(crate) fn new(cfg: &ImuConfig) -> Self {
        ImuSensor { cfg: cfg.clone(), bias: cfg.gyro_bias_radps, last_t: None }
    }
}

impl SimSensor for ImuSensor {
    /// The bias walks on through a dropout.
    fn advance(&mut self, t: f64, rng: &mut SimRng) {
        if let Some(t0) = self.last_t {
            let q = self.cfg.gyro_bias_walk_radps_per_sqrt_s * (t - t0).max(0.0).sqrt();
            for b in &mut self.bias {
                *b += rng::normal(rng, q);
            }
        }
        self.last_t = Some(t);
    }

    fn sample(&mut self, t: f64, world: &World, rng: &mut SimRng) -> Vec<FrameData> {
        let st = world.traj.sample(t);
        let (sb, cb) = st.beta.sin_cos();
        let w = st.r + st.beta_dot;
        let ax = st.a * cb - st.v * w * sb;
        let ay = st.a * sb + st.v * w * cb;
        let (lx, ly) = (self.cfg.mount.x_m, self.cfg.mount.y_m);
        let ax = ax - st.r_dot * ly - st.r * st.r * lx;
        let ay = ay + st.r_dot * lx - st.r * st.r * ly;
        // Into the IMU axes.
        let (sm, cm) = self.cfg.mount.yaw_deg.to_radians().sin_cos();
        let f = [cm * ax + sm * ay, -sm * ax + cm * ay, G];
        let g = [0.0, 0.0, st.r];
        let mut accel = [0.0; 3];
        let mut gyro = [0.0; 3];
        for i in 0..3 {
            accel[i] =
                f[i] + self.cfg.accel_bias_mps2[i] + rng::normal(rng, self.cfg.accel_sigma_mps2);
            gyro[i] = g[i] + self.bias[i] + rng::normal(rng, self.cfg.gyro_sigma_radps);
        }
        vec![FrameData::Imu(Imu { accel_mps2: accel, gyro_radps: gyro })]
    }
}
