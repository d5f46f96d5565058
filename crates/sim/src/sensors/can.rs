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

/// Which CAN message a [`CanSensor`] produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum CanMessage {
    /// The wheel speed.
    Speed,
    /// The steering-wheel angle.
    Steering,
}

/// One CAN message stream of the ego vehicle (each message has its own rate and stream).
pub(crate) struct CanSensor {
    cfg: CanConfig,
    message: CanMessage,
}

impl CanSensor {
    pub(crate) fn new(cfg: &CanConfig, message: CanMessage) -> Self {
        CanSensor { cfg: cfg.clone(), message }
    }
}

impl SimSensor for CanSensor {
    fn sample(&mut self, t: f64, world: &World, rng: &mut SimRng) -> Vec<FrameData> {
        let st = world.traj.sample(t);
        let c = &self.cfg;
        vec![match self.message {
            CanMessage::Speed => {
                let noise = rng::normal(rng, c.speed_sigma_mps);
                let speed = if st.v.abs() < STANDSTILL_MPS {
                    0.0
                } else {
                    quantize(st.v * (1.0 + c.speed_scale_error) + noise, c.speed_quantum_mps)
                };
                FrameData::WheelSpeed(WheelSpeed { speed_mps: speed })
            }
            CanMessage::Steering => {
                let swa_deg = st.delta.to_degrees() * world.steering_ratio
                    + c.steering_offset_deg
                    + rng::normal(rng, c.steering_sigma_deg);
                let swa_deg = quantize(swa_deg, c.steering_quantum_deg);
                FrameData::Steering(Steering { steering_wheel_angle_rad: swa_deg.to_radians() })
            }
        }]
    }
}
