//! CAN bus: vehicle speed and steering-wheel angle.
//!
//! Speed: `v (1 + speed_scale_error) + N(0, speed_sigma_mps)`, quantised, and exactly 0 at
//! standstill (a stopped car reads 0, not noise). Steering-wheel angle:
//! `delta * steering_ratio + steering_offset + N(0, steering_sigma)`, quantised.

use infraloc_core::stream::{FrameData, SensorFrame, SensorId, Steering, WheelSpeed};

use super::{Arrived, Clock, quantize};
use crate::config::CanConfig;
use crate::rng::{self, SimRng};
use crate::world::World;

/// Below this true speed the CAN speed reads exactly 0, m/s.
const STANDSTILL_MPS: f64 = 1e-3;

pub(crate) struct CanSpeedGen {
    pub(crate) clock: Clock,
    id: SensorId,
    cfg: CanConfig,
    rng: SimRng,
}

impl CanSpeedGen {
    pub(crate) fn new(cfg: &CanConfig, end_s: f64, seed: u64) -> Self {
        let tag = rng::stream::CAN_SPEED;
        CanSpeedGen {
            clock: super::sensor_clock!(cfg, cfg.speed_rate_hz, end_s, seed, tag),
            id: SensorId::new(cfg.name.clone()),
            cfg: cfg.clone(),
            rng: rng::rng_for(seed, tag),
        }
    }

    pub(crate) fn step(&mut self, world: &World, out: &mut Vec<Arrived>) -> bool {
        let Some((t, stamp, dropped)) = self.clock.tick() else {
            return false;
        };
        if dropped {
            return true;
        }
        let v = world.traj.sample(t).v;
        let noise = rng::normal(&mut self.rng, self.cfg.speed_sigma_mps);
        let speed = if v.abs() < STANDSTILL_MPS {
            0.0
        } else {
            quantize(v * (1.0 + self.cfg.speed_scale_error) + noise, self.cfg.speed_quantum_mps)
        };
        let arrival = self.clock.arrival(stamp);
        out.push((
            arrival,
            SensorFrame {
                stamp,
                sensor: self.id.clone(),
                data: FrameData::WheelSpeed(WheelSpeed { speed_mps: speed }),
            },
        ));
        true
    }
}

pub(crate) struct CanSteeringGen {
    pub(crate) clock: Clock,
    id: SensorId,
    cfg: CanConfig,
    rng: SimRng,
}

impl CanSteeringGen {
    pub(crate) fn new(cfg: &CanConfig, end_s: f64, seed: u64) -> Self {
        let tag = rng::stream::CAN_STEERING;
        CanSteeringGen {
            clock: super::sensor_clock!(cfg, cfg.steering_rate_hz, end_s, seed, tag),
            id: SensorId::new(cfg.name.clone()),
            cfg: cfg.clone(),
            rng: rng::rng_for(seed, tag),
        }
    }

    pub(crate) fn step(&mut self, world: &World, out: &mut Vec<Arrived>) -> bool {
        let Some((t, stamp, dropped)) = self.clock.tick() else {
            return false;
        };
        if dropped {
            return true;
        }
        let delta = world.traj.sample(t).delta;
        let swa_deg = delta.to_degrees() * world.steering_ratio
            + self.cfg.steering_offset_deg
            + rng::normal(&mut self.rng, self.cfg.steering_sigma_deg);
        let swa_deg = quantize(swa_deg, self.cfg.steering_quantum_deg);
        let arrival = self.clock.arrival(stamp);
        out.push((
            arrival,
            SensorFrame {
                stamp,
                sensor: self.id.clone(),
                data: FrameData::Steering(Steering {
                    steering_wheel_angle_rad: swa_deg.to_radians(),
                }),
            },
        ));
        true
    }
}
