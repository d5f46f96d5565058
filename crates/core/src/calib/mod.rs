//! Calibration of road-side sensors (docs/design.md 3, "Camera calibration", "Radar
//! calibration"), in f64 on nalgebra, each solver returning the estimate, its covariance and
//! residual statistics, with typed errors ([`crate::Error::CalibrationInput`],
//! [`crate::Error::NotConverged`], [`crate::Error::NonFinite`]) for input that cannot determine
//! it:
//!
//! - [`files`]: the calibration files (`CAM.toml`, `POSE.toml`, `RADAR.toml`);
//! - [`collect`](mod@collect): control points and radar pairs from a drive-through log (detections paired
//!   with the rover's interpolated RTK track);
//! - [`lm`]: the one Levenberg-Marquardt solver (robust losses as SciPy's `least_squares`
//!   defines them) and the parameter covariance;
//! - [`homography`]: the normalised DLT homography with its degeneracy checks;
//! - [`pnp`]: planar PnP (homography decomposition in seeded RANSAC, LM on the reprojection
//!   error, the pose covariance) for road-side camera extrinsics from RTK control points;
//! - [`radar`]: radar extrinsics `world = P + R(theta) r` (and the radar-to-RTK time offset)
//!   from rover pairs;
//! - [`zhang`]: camera intrinsics and Brown-Conrady distortion from chessboard views (Zhang's
//!   method, refined by LM over all views).

pub mod collect;
pub mod files;
pub(crate) mod geometry;
pub mod homography;
pub mod lm;
pub mod pnp;
pub mod radar;
pub mod zhang;

pub use collect::{CollectConfig, CollectStats, Collected, collect};
pub use homography::{Homography, fit_homography};
pub use lm::{LeastSquaresProblem, LmConfig, LmReport, LmSolution, RobustLoss, Termination};
pub use pnp::{ControlPoint, InlierScale, PnpConfig, PnpSolution, solve_planar_pnp};
pub use radar::{RadarCalibConfig, RadarCalibration, RadarPair, RtkTrack, calibrate_radar};
pub use zhang::{
    Board, BoardCorner, IntrinsicsCalibration, ViewPose, ZhangConfig, calibrate_intrinsics,
};
