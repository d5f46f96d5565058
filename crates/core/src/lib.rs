//! # infraloc-core
//!
//! The pure, deterministic estimation core of infraloc: no I/O, no clocks, no threads.
//!
//! - [`time`]: nanosecond timestamps.
//! - [`config`]: loading and checking TOML configs (one vocabulary for every config file).
//! - [`angle`]: wrapping and heading conversion.
//! - [`frames`]: typed ENU / body / sensor points and poses (`enu_from_body`).
//! - [`geo`]: exact WGS84 <-> ECEF <-> ENU.
//! - [`gaussian`]: estimates, innovations (residual, S, NIS).
//! - [`models`]: motion models (CV, CA, CTRV, kinematic bicycle) and sensor models.
//! - [`filter`]: KF, EKF and UKF as stateless functions over the model traits.
//! - [`stream`]: the sensor-frame stream type shared by simulator, logs and live nodes.
//! - [`method`]: the thesis' method or infraloc's, the one choice every estimator offers.
//! - [`metrics`]: long/lat errors, RMSE, NEES, PCRB.
//! - [`reorder`]: bounded reorder window for late measurements.
//! - [`passive`]: the passive (sign-based) localizer.
//! - [`assoc`]: chi-square gates, nearest neighbour, GNN, JPDA.
//! - [`calib`]: road-side sensor calibration (files and solvers).
//! - [`track`]: the road-side multi-target tracker and the detections it takes.
//! - [`pack`]: the road-side sensor pack (MSSP) config and the front-ends that turn its camera
//!   and radar frames into the tracker's scans.
//!
//! ```
//! use infraloc_core::filter::kf;
//! use infraloc_core::{gaussian::Gaussian, linalg::{Matrix, Vector}};
//! use infraloc_core::models::{ConstantVelocity, PositionSensor};
//!
//! let cv = ConstantVelocity::new(1.0);
//! let gps = PositionSensor::new(0, 2, Matrix::<2, 2>::identity() * 0.25);
//! let mut est = Gaussian::new(Vector::<4>::zeros(), Matrix::<4, 4>::identity() * 10.0).unwrap();
//! for k in 1..=20 {
//!     est = kf::predict(&cv, &est, &Vector::<0>::zeros(), 0.1).unwrap();
//!     let z = Vector::<2>::new(1.0 * k as f64 * 0.1, 0.0); // moving east at 1 m/s
//!     est = kf::update(&gps, &est, &z).unwrap().posterior;
//! }
//! assert!((est.mean[1] - 1.0).abs() < 0.3);
//! ```

#![deny(missing_docs)]

pub mod angle;
pub mod assoc;
pub mod calib;
pub mod config;
pub mod error;
pub mod filter;
pub mod frames;
pub mod gaussian;
pub mod geo;
pub mod linalg;
pub mod method;
pub mod metrics;
pub mod models;
pub mod pack;
pub mod passive;
pub mod reorder;
pub mod stream;
pub mod time;
pub mod track;

pub use error::Error;
