//! Calibration of road-side sensors: the calibration files ([`files`]: `CAM.toml`,
//! `POSE.toml`) and (to come) the solvers — camera intrinsics (Zhang), planar PnP with RANSAC
//! and Levenberg-Marquardt, radar extrinsics — in f64 on nalgebra.

pub mod files;
