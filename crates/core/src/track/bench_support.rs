//! A deterministic multi-lane corridor for the tracker's benchmarks (`infraloc bench`'s
//! `tracker_scan_us` and the criterion bench `tracker`): `n` vehicles at constant velocity on
//! [`LANES`] lanes (half eastbound, half westbound) spaced about [`SPACING_M`] apart, one
//! position sensor seeing all of them at [`RATE_HZ`] with detection probability
//! [`DETECTION_PROBABILITY`] and noise [`NOISE_SIGMA_M`], plus [`CLUTTER_PER_100`] false
//! detections per scan per 100 targets, uniform over the road. The road is a ring: a vehicle
//! leaving one end comes back at the other (a new track there), so the load stays the same
//! however many scans run. Same seed, same scans, on every platform (the [`SplitMix64`]
//! generator).

use crate::assoc::bench_support::SplitMix64;
use crate::error::Error;
use crate::frames::Point2;
use crate::linalg::Matrix;
use crate::stream::SensorId;
use crate::time::Timestamp;
use crate::track::detection::{Detection, DetectionMeasurement, Scan};
use crate::track::{Tracker, TrackerConfig};

/// Scans run before timing starts: every vehicle's track is confirmed by then (3 of 4 looks
/// with detection probability 0.95).
pub const WARM_UP_SCANS: usize = 10;

/// Lanes of the corridor.
pub const LANES: usize = 8;
/// Lane width, m.
pub const LANE_WIDTH_M: f64 = 3.5;
/// Mean gap between vehicles along a lane, m (dense urban traffic).
pub const SPACING_M: f64 = 25.0;
/// Scan rate, Hz.
pub const RATE_HZ: f64 = 10.0;
/// Detection probability.
pub const DETECTION_PROBABILITY: f64 = 0.95;
/// Position noise sigma per axis, m.
pub const NOISE_SIGMA_M: f64 = 0.5;
/// False detections per scan per 100 targets.
pub const CLUTTER_PER_100: usize = 5;

/// The corridor's vehicles and sensor.
#[derive(Debug, Clone)]
pub struct Corridor {
    /// `[x, vx, y, vy]` of each vehicle.
    targets: Vec<[f64; 4]>,
    length_m: f64,
    rng: SplitMix64,
    scan: u64,
}

impl Corridor {
    /// `n` vehicles, seed `seed`.
    ///
    /// ```
    /// use infraloc_core::track::bench_support::Corridor;
    /// let mut c = Corridor::new(100, 1);
    /// let s = c.next_scan();
    /// assert!(s.detections.len() > 90 && s.detections.len() < 110);
    /// ```
    pub fn new(n: usize, seed: u64) -> Self {
        let mut rng = SplitMix64::new(seed);
        let per_lane = n.div_ceil(LANES).max(1);
        let length_m = per_lane as f64 * SPACING_M;
        let targets = (0..n)
            .map(|k| {
                let lane = k % LANES;
                let slot = (k / LANES) as f64;
                let dir = if lane < LANES / 2 { 1.0 } else { -1.0 };
                // Jitter within the slot keeps neighbours apart; speeds 10-20 m/s.
                let x = (slot + 0.25 + 0.5 * rng.next_f64()) * SPACING_M;
                let y = (lane as f64 + 0.5) * LANE_WIDTH_M;
                [x, dir * (10.0 + 10.0 * rng.next_f64()), y, 0.0]
            })
            .collect();
        Self { targets, length_m, rng, scan: 0 }
    }

    /// The next scan (the vehicles move one period first).
    pub fn next_scan(&mut self) -> Scan {
        let dt = 1.0 / RATE_HZ;
        let stamp = Timestamp::from_secs_f64(self.scan as f64 * dt);
        self.scan += 1;
        let sensor = SensorId::new("corridor");
        let cov = Matrix::<2, 2>::identity() * NOISE_SIGMA_M.powi(2);
        let det = |x: f64, y: f64| Detection {
            systematic_cov: None,
            stamp,
            sensor: sensor.clone(),
            class: "car".to_string(),
            score: 0.9,
            measurement: DetectionMeasurement::Position { position: Point2::new(x, y), cov },
        };
        let mut detections = Vec::with_capacity(self.targets.len() * 21 / 20);
        for t in &mut self.targets {
            t[0] = (t[0] + t[1] * dt).rem_euclid(self.length_m);
            t[2] += t[3] * dt;
            if self.rng.next_f64() < DETECTION_PROBABILITY {
                let (nx, ny) = (self.rng.next_normal(), self.rng.next_normal());
                detections.push(det(t[0] + NOISE_SIGMA_M * nx, t[2] + NOISE_SIGMA_M * ny));
            }
        }
        let clutter = self.targets.len() * CLUTTER_PER_100 / 100;
        let width = LANES as f64 * LANE_WIDTH_M;
        for _ in 0..clutter {
            let (u, v) = (self.rng.next_f64(), self.rng.next_f64());
            detections.push(det(u * self.length_m, v * width));
        }
        Scan { stamp, sensor, detections }
    }
}

/// A default tracker (method infraloc, GNN) that has run [`WARM_UP_SCANS`] scans of `corridor`,
/// so its tracks are confirmed.
///
/// ```
/// use infraloc_core::track::bench_support::{Corridor, confirmed_tracker};
/// let mut corridor = Corridor::new(100, 7);
/// let tracker = confirmed_tracker(&mut corridor).unwrap();
/// let confirmed = tracker.tracks().iter().filter(|t| t.status.is_confirmed()).count();
/// assert!(confirmed >= 98, "{confirmed}");
/// ```
pub fn confirmed_tracker(corridor: &mut Corridor) -> Result<Tracker, Error> {
    let mut tracker = Tracker::new(TrackerConfig::default())?;
    for _ in 0..WARM_UP_SCANS {
        tracker.step(&corridor.next_scan())?;
    }
    Ok(tracker)
}
