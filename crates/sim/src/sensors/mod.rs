//! Sensor models. Each sensor is a generator that produces its frames in stamp order; the
//! [`crate::Simulation`] merges them by arrival time.

pub(crate) mod camera;
pub(crate) mod can;
pub(crate) mod imu;
pub(crate) mod radar;

use infraloc_core::stream::SensorFrame;
use infraloc_core::time::{Duration, Timestamp};

use crate::config::{DropoutConfig, MountConfig};
use crate::rng::{self, SimRng};
use crate::trajectory::VehicleState;
use crate::world::World;

/// A [`Clock`] at `rate_hz` from a sensor config's shared timing keys (`start_offset_s`,
/// `latency_s`, `jitter_s`, `dropouts`).
macro_rules! sensor_clock {
    ($cfg:expr, $rate_hz:expr, $end_s:expr, $seed:expr, $tag:expr) => {
        $crate::sensors::Clock::new(
            $rate_hz,
            $cfg.start_offset_s,
            $cfg.latency_s,
            $cfg.jitter_s,
            &$cfg.dropouts,
            $end_s,
            $seed,
            $tag,
        )
    };
}
pub(crate) use sensor_clock;

/// Sampling clock of one sensor stream: stamps, dropouts, arrival delay.
#[derive(Debug, Clone)]
pub(crate) struct Clock {
    rate_hz: f64,
    offset_s: f64,
    latency: Duration,
    jitter_s: f64,
    dropouts: Vec<(f64, f64)>,
    end_s: f64,
    next: u64,
    rng: SimRng,
}

impl Clock {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        rate_hz: f64,
        offset_s: f64,
        latency_s: f64,
        jitter_s: f64,
        dropouts: &[DropoutConfig],
        end_s: f64,
        seed: u64,
        tag: u64,
    ) -> Self {
        Clock {
            rate_hz,
            offset_s,
            latency: Duration::from_secs_f64(latency_s),
            jitter_s,
            dropouts: dropouts.iter().map(|d| (d.start_s, d.start_s + d.duration_s)).collect(),
            end_s,
            next: 0,
            rng: rng::rng_for(seed, tag + rng::stream::TIMING),
        }
    }

    fn time_of(&self, k: u64) -> f64 {
        self.offset_s + k as f64 / self.rate_hz
    }

    /// Time of the next sample (dropped or not), s; `None` after the end of the run.
    fn peek(&self) -> Option<f64> {
        let t = self.time_of(self.next);
        (t <= self.end_s + 1e-9).then_some(t)
    }

    /// A lower bound of the arrival time of every frame this clock has yet to produce.
    pub(crate) fn lower_bound(&self) -> Option<Timestamp> {
        self.peek().map(|t| Timestamp::from_secs_f64(t) + self.latency)
    }

    /// Advances to the next sample: `(time s, stamp, dropped)`.
    pub(crate) fn tick(&mut self) -> Option<(f64, Timestamp, bool)> {
        let t = self.peek()?;
        self.next += 1;
        let dropped = self.dropouts.iter().any(|&(a, b)| t >= a && t < b);
        Some((t, Timestamp::from_secs_f64(t), dropped))
    }

    /// The arrival time of a frame stamped `stamp` (always draws one jitter sample).
    pub(crate) fn arrival(&mut self, stamp: Timestamp) -> Timestamp {
        let j = rng::uniform(&mut self.rng) * self.jitter_s;
        stamp + self.latency + Duration::from_nanos((j * 1e9) as i64)
    }
}

/// A frame with its arrival time.
pub(crate) type Arrived = (Timestamp, SensorFrame);

/// A sensor position and boresight in the world.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SensorPose {
    /// ENU position (z above the ground), m.
    pub pos: [f64; 3],
    /// Boresight yaw, rad.
    pub yaw: f64,
    /// ENU velocity of the sensor (horizontal), m/s.
    pub vel: [f64; 2],
}

/// Where a sensor mounted at `m` is when the vehicle is in state `st`.
pub(crate) fn sensor_pose(st: &VehicleState, m: &MountConfig, cg_height: f64) -> SensorPose {
    let (s, c) = st.psi.sin_cos();
    let lx = c * m.x_m - s * m.y_m;
    let ly = s * m.x_m + c * m.y_m;
    let v = st.velocity();
    SensorPose {
        pos: [st.x + lx, st.y + ly, cg_height + m.z_m],
        yaw: st.psi + m.yaw_deg.to_radians(),
        vel: [v[0] - st.r * ly, v[1] + st.r * lx],
    }
}

/// One sensor generator.
pub(crate) enum Generator {
    Camera(camera::CameraGen),
    Radar(Box<radar::RadarGen>),
    CanSpeed(can::CanSpeedGen),
    CanSteering(can::CanSteeringGen),
    Imu(imu::ImuGen),
}

impl Generator {
    pub(crate) fn clock(&self) -> &Clock {
        match self {
            Generator::Camera(g) => &g.clock,
            Generator::Radar(g) => &g.clock,
            Generator::CanSpeed(g) => &g.clock,
            Generator::CanSteering(g) => &g.clock,
            Generator::Imu(g) => &g.clock,
        }
    }

    /// Produces the frames of the next sample (none for a dropped sample) into `out`; returns
    /// false when the sensor has finished.
    pub(crate) fn step(&mut self, world: &World, out: &mut Vec<Arrived>) -> bool {
        match self {
            Generator::Camera(g) => g.step(world, out),
            Generator::Radar(g) => g.step(world, out),
            Generator::CanSpeed(g) => g.step(world, out),
            Generator::CanSteering(g) => g.step(world, out),
            Generator::Imu(g) => g.step(world, out),
        }
    }
}

/// Rounds `x` to a multiple of `q` (no-op for `q == 0`).
pub(crate) fn quantize(x: f64, q: f64) -> f64 {
    if q > 0.0 { (x / q).round() * q } else { x }
}
