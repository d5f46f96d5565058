//! CAN bus: vehicle speed and steering-wheel angle.
//!
//! Speed: `v (1 + speed_scale_error) + N(0, speed_sigma_mps)`, quantised, and exactly 0 at
//! standstill (a stopped car reads 0, not noise). Steering-wheel angle:
//! `delta * steering_ratio + steering_offset + N(0, steering_sigma)`, quantised.

use infraloc_core::stream::{FrameData, Steering, WheelSpeed};

use super::{SimSensor, quantize};
use crate::config::CanConfig;
use crate::rng::{self, SimRng};
use crate::world::World;

/// Below this true speed the CAN speed reads exactly 0, m/s.
const STANDSTILL_MPS: f64 = 1e-3;

/// The CAN wheel-speed message (of the ego vehicle).
pub(crate) struct CanSpeedSensor {
    cfg: CanConfig,
}

impl CanSpeedSensor {
    pub(crate) fn new(cfg: &CanConfig) -> Self {
        CanSpeedSensor { cfg: cfg.clone() }
    }
}

impl SimSensor for CanSpeedSensor {
    fn sample(&mut self, t: f64, world: &World, rng: &mut SimRng) -> Vec<FrameData> {
        let v = world.traj.sample(t).v;
        let noise = rng::normal(rng, self.cfg.speed_sigma_mps);
        let speed = if v.abs() < STANDSTILL_MPS {
            0.0
        } else {
            quantize(v * (1.0 + self.cfg.speed_scale_error) + noise, self.cfg.speed_quantum_mps)
        };
        vec![FrameData::WheelSpeed(WheelSpeed { speed_mps: speed })]
    }
}

/// The CAN steering-wheel-angle message (of the ego vehicle).
pub(crate) struct CanSteeringSensor {
    cfg: CanConfig,
}

impl CanSteeringSensor {
    pub(crate) fn new(cfg: &CanConfig) -> Self {
        CanSteeringSensor { cfg: cfg.clone() }
    }
}

impl SimSensor for CanSteeringSensor {
    fn sample(&mut self, t: f64, world: &World, rng: &mut SimRng) -> Vec<FrameData> {
        let delta = world.traj.sample(t).delta;
        let swa_deg = delta.to_degrees() * world.steering_ratio
            + self.cfg.steering_offset_deg
            + rng::normal(rng, self.cfg.steering_sigma_deg);
        let swa_deg = quantize(swa_deg, self.cfg.steering_quantum_deg);
        vec![FrameData::Steering(Steering { steering_wheel_angle_rad: swa_deg.to_radians() })]
    }
}
