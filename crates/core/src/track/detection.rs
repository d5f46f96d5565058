//! What the road-side front-ends give the tracker: one [`Detection`] per object a sensor saw,
//! already in the world frame (or, for a radar, with the sensor's world pose attached), with its
//! own covariance. A scan is the list of detections one sensor produced at one instant.

use crate::frames::{Enu, Point2, Pose2, Radar};
use crate::linalg::Matrix;
use crate::stream::SensorId;
use crate::time::Timestamp;

/// The measurement part of a [`Detection`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DetectionMeasurement {
    /// A ground-plane position, ENU metres, with its 2x2 covariance (m^2): a road-side camera's
    /// box contact point back-projected to the road plane.
    Position {
        /// The position on the road plane.
        position: Point2<Enu>,
        /// Its covariance, m^2 (symmetric positive definite).
        cov: Matrix<2, 2>,
    },
    /// A radar return in the radar's own polar coordinates (x boresight, y left, azimuth
    /// counter-clockwise from boresight), with the radar's calibrated pose in the world.
    Radar {
        /// The radar's pose in the world (calibrated extrinsics `P`, `theta`).
        enu_from_radar: Pose2<Enu, Radar>,
        /// Range, m.
        range_m: f64,
        /// Azimuth, rad, counter-clockwise (left) positive from boresight.
        azimuth_rad: f64,
        /// Radial velocity, m/s, positive moving away; `None` when the radar gives none.
        range_rate_mps: Option<f64>,
        /// Covariance of (range m, azimuth rad, range rate m/s); the range-rate row and column
        /// are unused when `range_rate_mps` is `None`.
        cov: Matrix<3, 3>,
    },
}

/// One object seen by one road-side sensor at one instant.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// Sample time of the sensor (its clock corrected to the pack's), ns.
    pub stamp: Timestamp,
    /// The sensor that saw it (a camera or radar id of the pack config).
    pub sensor: SensorId,
    /// Class label from the detector (`"car"`, `"pedestrian"`, ...; `"unknown"` for a radar).
    pub class: String,
    /// Detector confidence in [0, 1] (1 when the sensor gives none).
    pub score: f64,
    /// The measurement and its covariance.
    pub measurement: DetectionMeasurement,
    /// The part of the detection's ENU position covariance (m^2) that does not average out
    /// over one sensor's detections of one object: the sensor's calibration error, the
    /// object's unknown size. It is already inside the measurement's covariance; the tracker
    /// keeps a track it updates from falling below it (`TrackState::with_position_floor`),
    /// since averaging many detections removes their noise but not a bias they share. `None`:
    /// all noise.
    pub systematic_cov: Option<Matrix<2, 2>>,
}

/// The detections one sensor produced at one instant (possibly none: a scan with nothing in it
/// still tells the tracker that the sensor looked and missed).
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    /// Sample time, ns.
    pub stamp: Timestamp,
    /// The sensor.
    pub sensor: SensorId,
    /// What it saw.
    pub detections: Vec<Detection>,
}
