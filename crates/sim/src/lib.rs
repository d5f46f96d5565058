//! # infraloc-sim
//!
//! A seeded, deterministic scenario simulator that produces **the same frame stream a real log
//! would** ([`SensorFrame`]s from a sign camera, an FMCW radar, the CAN bus and an IMU, in arrival
//! order), plus the ground truth ([`TruthState`] at `truth_rate_hz`) and the sign database
//! ([`SignLandmark`]s in ENU, with the WGS84 origin so a WGS84 database can be written).
//!
//! Same scenario + same seed gives bit-identical output.
//!
//! - A scenario is a TOML file ([`config`] documents every key; `crates/sim/scenarios/README.md`
//!   is a commented reference). Load it with [`Scenario::from_toml_str`], [`Scenario::from_path`]
//!   or [`Scenario::embedded`] (see [`embedded_scenarios`]).
//! - [`simulate`] runs it to completion into a [`SimOutput`]; [`Simulation`] is the same thing as
//!   a lazy iterator of [`LoggedFrame`]s.
//!
//! What is modelled (details in each module):
//! - the true motion: a kinematic bicycle following the lane centre (pure pursuit), from rest,
//!   with acceleration, cruise, lane changes; CAN and IMU are derived from it exactly;
//! - the sign camera: pinhole projection of the code's corners, 1 px edge noise, decoding
//!   limits, misreads;
//! - the radar (TI AWR1843-like): radar equation with incidence-dependent sign RCS (flat plate vs
//!   trihedral retro-reflector), Swerling-I detection, SNR- and FOV-dependent noise, several
//!   points per target and tracker objects, clutter, false alarms, other cars, and the speed
//!   effects of the thesis' Appendix A (Doppler error growing with speed, detections thinning
//!   out at 30-40 mph, Doppler aliasing above the chirp's unambiguous speed);
//! - latency / jitter (frames out of stamp order), unsynchronised sensor clocks and sensor
//!   dropouts;
//! - the true car behind its nominal description (`[realism]`, [`as_built`]): sensor mounts off
//!   their nominal yaw and lever arm, a steering-wheel offset, stamp offsets per sensor, the
//!   vehicle radar tracker's lag and ghost objects, all unknown to an estimator; `enabled =
//!   false` is the ideal world;
//! - the active system: road-side units on poles (`[[poles]]`, installed off their nominal
//!   mounts) with a road-side camera (each road user's 3-D box through the true camera with
//!   distortion, occlusion, border clipping, misses, false boxes) and a traffic radar (the radar
//!   model on a fixed platform, with its tracker's lag and ghost objects); road users of every
//!   class ([`config::TrafficConfig`]: cars, trucks, cyclists, pedestrians, a stationary RTK base
//!   station; lane changes, crossings); the ego vehicle's RTK rover; the multi-target truth
//!   ([`SimOutput::targets`]); and the calibration sessions made the real way
//!   ([`calibration_data`]).
//!
//! Every sensor has one shape: a measurement model (`SimSensor`: sample at time t from the
//! world, with the sensor's own seeded random stream) inside one stream skeleton (clock from its
//! [`config::SensorTiming`], drop, arrival), mounted on a platform (the ego vehicle, a vehicle of
//! the traffic, a fixed road-side pole) by a lever arm and boresight yaw. A new sensor model is a
//! new `SimSensor`; a road-side sensor is an existing model on a fixed platform.
//!
//! [`bound_schedule`] lists the measurements the sensors could deliver along the true trajectory,
//! with the simulator's own noise model and detection probabilities: the ingredients of a
//! posterior Cramer-Rao bound ([`bound`]).
//!
//! [`observe::observe_along`] runs the same sign-camera and radar models along a given
//! trajectory (e.g. a real drive's reference pose).
//!
//! ```
//! use infraloc_core::stream::FrameData;
//! use infraloc_sim::{Scenario, simulate};
//!
//! let scenario = Scenario::embedded("passive-20mph").unwrap().with_seed(1);
//! let out = simulate(&scenario);
//! let radar_frames = out
//!     .frames
//!     .iter()
//!     .filter(|f| matches!(f.data, FrameData::RadarObjects(_)))
//!     .count();
//! assert!(radar_frames > 100);
//! assert!(out.truth.windows(2).all(|w| w[0].stamp < w[1].stamp));
//! ```
//!
//! [`SensorFrame`]: infraloc_core::stream::SensorFrame
//! [`TruthState`]: infraloc_core::stream::TruthState
//! [`SignLandmark`]: infraloc_core::stream::SignLandmark

#![deny(missing_docs)]

pub mod bound;
pub mod calib_data;
pub mod config;
mod error;
pub mod observe;
pub mod placement;
mod poles;
mod realism;
pub mod render;
mod rng;
mod road;
mod scenario;
mod sensors;
mod sim;
mod trajectory;
mod world;

pub use bound::{
    BoundOptions, BoundSchedule, BoundStep, MeasurementKind, PossibleMeasurement, RangeRatePolicy,
    bound_schedule,
};
pub use calib_data::{CalibrationData, RoadsideTruth, calibration_data, roadside_truth};
pub use config::ScenarioConfig;
pub use error::SimError;
pub use poles::road_at;
pub use realism::as_built;
pub use scenario::{Scenario, embedded_scenarios};
pub use sim::{LogInfo, LoggedFrame, SimOutput, Simulation, TargetTruth, simulate};
