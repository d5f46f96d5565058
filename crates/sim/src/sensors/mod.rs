//! Sensor models: one shape for every simulated sensor.
//!
//! - [`SensorTiming`](crate::config::SensorTiming) (rate, start offset, latency, jitter,
//!   dropouts) drives a [`Clock`]: when samples are taken, which are dropped, when frames arrive.
//! - A [`SimSensor`] is a measurement model: given a sample time and the [`World`], it returns the
//!   frame payloads of that sample, drawing its noise from the random stream it is handed.
//! - A [`SensorStream`] is the one skeleton around any model: sensor id, clock, the sensor's own
//!   seeded stream; tick, advance, drop, sample, arrival. The [`crate::Simulation`] merges the
//!   streams by arrival time.
//! - A sensor sits on a [`Mount`]: a [`Platform`] (the ego vehicle, another vehicle of the
//!   world's traffic, a road-side pole) and the sensor's pose on that platform's body.
//!
//! A new sensor model (e.g. a road-side camera) is a type implementing [`SimSensor`] (usually
//! holding a [`Mount`]), wrapped in a [`SensorStream`] with its timing and its stream tag.

pub(crate) mod camera;
pub(crate) mod can;
pub(crate) mod gnss;
pub(crate) mod imu;
pub(crate) mod radar;
pub(crate) mod roadside_camera;

use infraloc_core::frames::{Body, Enu, Point3, Pose3, Sensor};
use infraloc_core::stream::{FrameData, SensorFrame, SensorId};
use infraloc_core::time::{Duration, Timestamp};

use crate::config::{MountConfig, SensorTiming};
use crate::rng::{self, SimRng};
use crate::world::World;

/// Sampling clock of one sensor stream: stamps, dropouts, arrival delay.
#[derive(Debug, Clone)]
pub(crate) struct Clock {
    rate_hz: f64,
    offset_s: f64,
    latency: Duration,
    jitter_s: f64,
    dropouts: Vec<(f64, f64)>,
    clock_offset_s: f64,
    end_s: f64,
    next: u64,
    rng: SimRng,
}

impl Clock {
    /// The clock of a sensor with this timing, for a run ending at `end_s`, jitter drawn from
    /// the timing stream of the sensor's stream `tag`.
    pub(crate) fn new(timing: &SensorTiming, end_s: f64, seed: u64, tag: u64) -> Self {
        Clock {
            rate_hz: timing.rate_hz,
            offset_s: timing.start_offset_s,
            latency: Duration::from_secs_f64(timing.latency_s),
            jitter_s: timing.jitter_s,
            dropouts: timing
                .dropouts
                .iter()
                .map(|d| (d.start_s, d.start_s + d.duration_s))
                .collect(),
            clock_offset_s: timing.clock_offset_s,
            end_s,
            next: 0,
            rng: rng::rng_for(seed, tag + rng::stream::TIMING),
        }
    }

    fn time_of(&self, k: u64) -> f64 {
        self.offset_s + k as f64 / self.rate_hz
    }

    /// Time of the next sample (dropped or not), s; `None` after the end of the run (by the log
    /// clock or by the sensor's stamp).
    fn peek(&self) -> Option<f64> {
        let t = self.time_of(self.next);
        (t.max(t + self.clock_offset_s) <= self.end_s + 1e-9).then_some(t)
    }

    /// A lower bound of the arrival time of every frame this clock has yet to produce.
    pub(crate) fn lower_bound(&self) -> Option<Timestamp> {
        self.peek().map(|t| Timestamp::from_secs_f64(t) + self.latency)
    }

    /// Advances to the next sample: `(time s, stamp, dropped)`; the stamp is the sensor clock's
    /// (`t + clock_offset_s`), and samples it would stamp before 0 are skipped.
    pub(crate) fn tick(&mut self) -> Option<(f64, Timestamp, bool)> {
        let mut t = self.peek()?;
        while t + self.clock_offset_s < 0.0 {
            self.next += 1;
            t = self.peek()?;
        }
        self.next += 1;
        let dropped = self.dropouts.iter().any(|&(a, b)| t >= a && t < b);
        Some((t, Timestamp::from_secs_f64(t + self.clock_offset_s), dropped))
    }

    /// The arrival time (log clock) of a frame sampled at `sampled` (log clock; always draws one
    /// jitter sample).
    pub(crate) fn arrival(&mut self, sampled: Timestamp) -> Timestamp {
        let j = rng::uniform(&mut self.rng) * self.jitter_s;
        sampled + self.latency + Duration::from_nanos((j * 1e9) as i64)
    }
}

/// A frame with its arrival time.
pub(crate) type Arrived = (Timestamp, SensorFrame);

/// A simulated sensor's measurement model.
pub(crate) trait SimSensor {
    /// Called at every sample time, dropped or not, before [`SimSensor::sample`]: for state that
    /// evolves with time whether or not a frame is sent (the IMU's bias walk).
    fn advance(&mut self, _t: f64, _rng: &mut SimRng) {}

    /// The frame payloads of the (not dropped) sample at time `t`, s (several frames share the
    /// stamp and the arrival time: the radar's points and objects).
    fn sample(&mut self, t: f64, world: &World, rng: &mut SimRng) -> Vec<FrameData>;
}

/// One sensor's frame stream: the skeleton every sensor shares around its model.
pub(crate) struct SensorStream {
    pub(crate) clock: Clock,
    id: SensorId,
    rng: SimRng,
    model: Box<dyn SimSensor>,
}

impl SensorStream {
    /// The stream of sensor `name` with this timing, its noise from stream `tag` of `seed`.
    pub(crate) fn new(
        name: &str,
        timing: &SensorTiming,
        end_s: f64,
        seed: u64,
        tag: u64,
        model: Box<dyn SimSensor>,
    ) -> Self {
        SensorStream {
            clock: Clock::new(timing, end_s, seed, tag),
            id: SensorId::new(name.to_string()),
            rng: rng::rng_for(seed, tag),
            model,
        }
    }

    /// Produces the frames of the next sample (none for a dropped sample) into `out`; returns
    /// false when the sensor has finished.
    pub(crate) fn step(&mut self, world: &World, out: &mut Vec<Arrived>) -> bool {
        let Some((t, stamp, dropped)) = self.clock.tick() else {
            return false;
        };
        self.model.advance(t, &mut self.rng);
        if dropped {
            return true;
        }
        let data = self.model.sample(t, world, &mut self.rng);
        let arrival = self.clock.arrival(Timestamp::from_secs_f64(t));
        for data in data {
            out.push((arrival, SensorFrame { stamp, sensor: self.id.clone(), data }));
        }
        true
    }
}

/// What a sensor is mounted on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Platform {
    /// The ego vehicle (body origin at its centre of mass, `cg_height_m` above the ground).
    Ego,
    /// Vehicle `i` of the world's traffic (body origin on the ground under its centre).
    Traffic(usize),
    /// A fixed platform, e.g. a road-side pole (`[[poles]]`): its body's ENU pose (origin,
    /// yaw).
    Static {
        /// Body origin, ENU m.
        origin: Point3<Enu>,
        /// Body yaw, rad.
        yaw: f64,
    },
}

/// A platform's motion at one instant, in the plane (the road is flat).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PlatformState {
    /// Body origin, ENU m (z above the ground).
    pub origin: Point3<Enu>,
    /// Body yaw, rad.
    pub yaw: f64,
    /// ENU velocity of the body origin (horizontal), m/s.
    pub velocity: [f64; 2],
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Speed of the platform, m/s (what speed-dependent sensor effects depend on).
    pub speed: f64,
}

impl PlatformState {
    /// The body's ENU pose, `enu_from_body`.
    #[cfg_attr(not(test), allow(dead_code))] // the typed view for new sensor models
    pub(crate) fn enu_from_body(&self) -> Pose3<Enu, Body> {
        let o = self.origin;
        Pose3::from_planar(o.x(), o.y(), o.z(), self.yaw)
    }
}

/// A sensor on a platform: `body_from_sensor` as the mount keys (lever arm, boresight yaw).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Mount {
    pub platform: Platform,
    pub body_from_sensor: MountConfig,
}

impl Mount {
    /// A sensor on the ego vehicle.
    pub(crate) fn ego(m: MountConfig) -> Self {
        Mount { platform: Platform::Ego, body_from_sensor: m }
    }

    /// `body_from_sensor` as a typed pose.
    #[cfg_attr(not(test), allow(dead_code))] // the typed view for new sensor models
    pub(crate) fn body_from_sensor(&self) -> Pose3<Body, Sensor> {
        let m = &self.body_from_sensor;
        Pose3::from_planar(m.x_m, m.y_m, m.z_m, m.yaw_deg.to_radians())
    }

    /// Where the sensor is at time `t`.
    pub(crate) fn pose_at(&self, world: &World, t: f64) -> SensorPose {
        SensorPose::compose(&world.platform_state(&self.platform, t), &self.body_from_sensor)
    }
}

/// A sensor position and boresight in the world (the planar part of `enu_from_sensor`, plus the
/// sensor's velocity).
#[derive(Debug, Clone, Copy)]
pub(crate) struct SensorPose {
    /// ENU position (z above the ground), m.
    pub position: Point3<Enu>,
    /// Boresight yaw, rad.
    pub yaw: f64,
    /// ENU velocity of the sensor (horizontal), m/s.
    pub velocity: [f64; 2],
}

impl SensorPose {
    /// `enu_from_sensor = enu_from_body * body_from_sensor` for a yaw-only mount on a level
    /// platform, with the sensor's velocity (platform velocity plus yaw rate x lever arm).
    ///
    /// The rotation is written out with `sin_cos` of the platform yaw rather than through
    /// [`Pose3`]'s quaternion composition, which rounds differently in the last bits: the
    /// simulator's output is bit-identical to what it always was. [`SensorPose::enu_from_sensor`]
    /// gives the typed pose (equal to `enu_from_body * body_from_sensor` to rounding).
    pub(crate) fn compose(p: &PlatformState, m: &MountConfig) -> SensorPose {
        let (s, c) = p.yaw.sin_cos();
        let lx = c * m.x_m - s * m.y_m;
        let ly = s * m.x_m + c * m.y_m;
        SensorPose {
            position: Point3::new(p.origin.x() + lx, p.origin.y() + ly, p.origin.z() + m.z_m),
            yaw: p.yaw + m.yaw_deg.to_radians(),
            velocity: [p.velocity[0] - p.yaw_rate * ly, p.velocity[1] + p.yaw_rate * lx],
        }
    }

    /// The typed pose of the sensor, `enu_from_sensor`.
    #[cfg_attr(not(test), allow(dead_code))] // the typed view for new sensor models
    pub(crate) fn enu_from_sensor(&self) -> Pose3<Enu, Sensor> {
        let o = self.position;
        Pose3::from_planar(o.x(), o.y(), o.z(), self.yaw)
    }
}

/// Rounds `x` to a multiple of `q` (no-op for `q == 0`).
pub(crate) fn quantize(x: f64, q: f64) -> f64 {
    if q > 0.0 { (x / q).round() * q } else { x }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sensor_pose_is_enu_from_body_times_body_from_sensor() {
        let p = PlatformState {
            origin: Point3::new(10.0, -3.0, 0.55),
            yaw: 0.7,
            velocity: [8.0, 6.0],
            yaw_rate: 0.2,
            speed: 10.0,
        };
        let mount = Mount::ego(MountConfig::new(1.9, -0.6, 1.2, 25.0));
        let pose = SensorPose::compose(&p, &mount.body_from_sensor);
        let typed = p.enu_from_body() * mount.body_from_sensor();
        let d = typed.origin() - pose.position;
        assert!(d.norm() < 1e-12, "{d:?}");
        assert!((typed.yaw() - pose.yaw).abs() < 1e-12);
        assert!((pose.enu_from_sensor().yaw() - pose.yaw).abs() < 1e-12);
        // A point on the boresight 5 m out.
        let ahead = typed * Point3::<Sensor>::new(5.0, 0.0, 0.0);
        let (s, c) = pose.yaw.sin_cos();
        assert!((ahead.x() - (pose.position.x() + 5.0 * c)).abs() < 1e-12);
        assert!((ahead.y() - (pose.position.y() + 5.0 * s)).abs() < 1e-12);
    }

    /// The road-side case is configuration plus a sensor model: the ego vehicle's radar model,
    /// mounted on a pole beside the road looking back along it, sees the ego vehicle drive
    /// towards it (range falling with the ego's distance, azimuth from the geometry).
    #[test]
    fn a_radar_on_a_pole_observes_the_ego_vehicle() {
        use crate::config::RadarConfig;
        use crate::world::World;
        use infraloc_core::stream::FrameData;

        let scenario = crate::Scenario::embedded("passive-20mph").unwrap();
        let world = World::build(scenario.config());
        // 300 m down the road (due East), 8 m right of the reference line, 4 m up, looking West.
        let pole =
            Platform::Static { origin: Point3::new(300.0, -8.0, 4.0), yaw: std::f64::consts::PI };
        let radar = RadarConfig { false_alarms_per_frame: 0.0, ..RadarConfig::default() };
        let mount = Mount { platform: pole, body_from_sensor: MountConfig::default() };
        let model = radar::RadarSensor::new(&radar, mount);
        let timing = radar.timing();
        let end = world.traj.end_time;
        let mut stream = SensorStream::new("pole_radar", &timing, end, 5, 99, Box::new(model));
        let mut out = Vec::new();
        while stream.step(&world, &mut out) {}
        assert!(out.len() > 100);
        let mut matched = 0;
        for (_, frame) in &out {
            let FrameData::RadarObjects(objects) = &frame.data else { continue };
            let t = frame.stamp.as_secs_f64();
            let ego = world.ego_state(t);
            let (dx, dy) = (ego.origin.x() - 300.0, ego.origin.y() + 8.0);
            let range = dx.hypot(dy);
            // The ego vehicle is the only moving target: it approaches the pole (negative range
            // rate) at its own speed projected on the line of sight.
            let approaching = dx < -5.0 && ego.speed > 5.0;
            if !approaching || range > 60.0 {
                continue;
            }
            let bearing = infraloc_core::angle::wrap_angle(dy.atan2(dx) - std::f64::consts::PI);
            let seen = objects.iter().any(|o| {
                (o.point.range_m - range).abs() < 3.0
                    && (o.point.azimuth_rad - bearing).abs() < 0.1
                    && o.point.range_rate_mps < -1.0
            });
            matched += usize::from(seen);
        }
        assert!(matched > 50, "the pole radar saw the ego vehicle in {matched} frames");
    }
}
