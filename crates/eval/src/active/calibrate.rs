//! The road-side cameras calibrated from a scenario's simulated calibration sessions, as a user
//! does with `infraloc calibrate intrinsics` and `infraloc calibrate camera`: Zhang's method on
//! the chessboard corners, then planar PnP in RANSAC on the drive-through's control points.
//! Only what those sessions collected is used (corners, control points, the image size of the
//! camera's datasheet), never the simulator's true poses. The results are held as the files
//! the commands write ([`CameraIntrinsicsFile`], [`CameraPoseFile`]) and handed to the pack
//! config's resolution in memory ([`CalibratedFiles`], a [`PackFiles`]). The radars are
//! calibrated from their pairs as `infraloc calibrate radar` does without `--track` (the
//! drive-through runs at one speed in one direction, so a time offset cannot be told apart from
//! a shift along the road: the radar's offset is not fitted).

use std::collections::BTreeMap;

use infraloc_core::calib::files::{CameraIntrinsicsFile, CameraPoseFile, RadarExtrinsicsFile};
use infraloc_core::calib::pnp::{
    CentrePrior, ControlPoint, InlierScale, PnpConfig, PnpSolution, solve_planar_pnp,
};
use infraloc_core::calib::radar::{RadarCalibConfig, RadarPair, calibrate_radar};
use infraloc_core::calib::zhang::{Board, BoardCorner, ZhangConfig, calibrate_intrinsics};
use infraloc_core::config::Config;
use infraloc_core::frames::{Enu, Optical, Point2, Point3, Pose3, Radar};
use infraloc_core::models::camera::CameraModel;
use infraloc_core::pack::PackFiles;
use infraloc_core::pack::config::FileRef;
use infraloc_core::pack::contact::cuboid_box;
use infraloc_sim::RoadsideTruth;
use infraloc_sim::calib_data::{CalibrationData, CameraSession, RadarSession};
use nalgebra::Vector2;

use super::site::{intrinsics_file, pose_file, radar_file};
use crate::error::EvalError;

/// The RANSAC settings of the camera calibrations: `calibrate camera --threshold-px auto`, the
/// inlier threshold estimated from the control points' own error scale (least median of
/// squares, [`InlierScale::Estimated`]), never below OpenCV's 8 px default. The error scale of a
/// drive-through's control points is not known beforehand: a box bottom is not the rover's
/// antenna, by 10-25 px for the thesis' poorly surveyed cameras 1 and 4 (section 4.5), where a
/// fixed 8 px finds no consensus.
/// The prior pixel sigma is the detector's box-edge sigma of the pack config's datasheet.
pub fn pnp_config() -> PnpConfig {
    PnpConfig {
        scale: InlierScale::Estimated,
        prior_sigma_px: super::site::DATASHEET_EDGE_SIGMA_PX,
        ..PnpConfig::default()
    }
}

/// Rounds of the box-bottom correction of the control points ([`contact_corrected`]): the
/// predicted box bottom moves by centimetres when the pose moves by decimetres, so the second
/// round changes the pose by millimetres; the third is a margin.
pub const CONTACT_ROUNDS: usize = 3;

/// The drive-through's calibration vehicle as the integrator states it (the pack config's
/// calibration class): its cuboid and its heading, along the road at the camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationVehicle {
    /// Cuboid length, width, height, m.
    pub size_m: (f64, f64, f64),
    /// The road's direction at the camera, rad counter-clockwise from East (the vehicle drives
    /// along it, either way: a cuboid's box is the same turned by pi).
    pub road_yaw_rad: f64,
}

/// The control points with their world point moved from the rover's RTK position to the
/// ground point under its box's bottom-centre pixel, as the camera `pose` sees the vehicle's
/// cuboid there (the box's bottom is the image of the footprint corner nearest the camera, about
/// half a car length short of the antenna along the line of sight: thesis 4.5, the "box bottom
/// 10-25 px below the antenna"). Fitted to the uncorrected points, a pose absorbs that offset
/// near its points and extrapolates it wrongly far away (the offset is rigid on the ground, a
/// pose error is not); fitted to the corrected points, it is the camera's pose, and the pack's
/// contact model (`contact = "centre"`) places each object. A point whose cuboid cannot be
/// projected keeps its RTK position.
pub fn contact_corrected(
    points: &[ControlPoint],
    model: &CameraModel,
    pose: &Pose3<Enu, Optical>,
    vehicle: &CalibrationVehicle,
) -> Vec<ControlPoint> {
    let optical_from_enu = pose.inverse();
    points
        .iter()
        .map(|p| {
            let z = p.world.z();
            let c = Vector2::new(p.world.x(), p.world.y());
            let bottom =
                cuboid_box(model, &optical_from_enu, c, vehicle.road_yaw_rad, vehicle.size_m, z)
                    .ok()
                    .and_then(|b| {
                        let px = Vector2::new(0.5 * (b.u_min + b.u_max), b.v_max);
                        model.ground_intersection(pose, px, z).ok()
                    });
            match bottom {
                Some(g) => ControlPoint { world: Point3::new(g.point.x(), g.point.y(), z), ..*p },
                None => *p,
            }
        })
        .collect()
}

/// Planar PnP on `points` with `cfg`, then, for a calibration `vehicle`, [`CONTACT_ROUNDS`]
/// rounds of PnP on the points [`contact_corrected`] through the previous pose (what
/// `calibrate camera --vehicle-m L,W,H --road-yaw-deg Y` does).
///
/// # Errors
/// The first PnP's error; a later round that fails keeps the previous round's pose.
pub fn solve_camera_pose(
    points: &[ControlPoint],
    model: &CameraModel,
    cfg: &PnpConfig,
    vehicle: Option<&CalibrationVehicle>,
) -> Result<PnpSolution, infraloc_core::Error> {
    let mut sol = solve_planar_pnp(points, model, cfg)?;
    if let Some(v) = vehicle {
        for _ in 0..CONTACT_ROUNDS {
            let corrected = contact_corrected(points, model, &sol.enu_from_optical, v);
            match solve_planar_pnp(&corrected, model, cfg) {
                Ok(next) => sol = next,
                Err(_) => break,
            }
        }
    }
    Ok(sol)
}

/// One camera's calibration: the files the commands write and how the pose was found.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraCalibration {
    /// The camera's sensor name.
    pub camera: String,
    /// What `calibrate intrinsics --out` writes.
    pub intrinsics: CameraIntrinsicsFile,
    /// What `calibrate camera --out` writes (with its covariance and reprojection RMSE).
    pub pose: CameraPoseFile,
    /// The chessboard's reprojection RMSE, px.
    pub intrinsics_rmse_px: f64,
    /// The RANSAC inlier threshold the control points' error scale gave, px ([`pnp_config`]).
    pub threshold_px: f64,
    /// Control points kept as inliers.
    pub inliers: usize,
    /// Control points rejected as outliers.
    pub outliers: usize,
    /// Whether the control points were corrected for the calibration vehicle's box bottom
    /// ([`contact_corrected`]): the pose is then the camera's own, for `contact = "centre"`.
    pub contact_corrected: bool,
}

/// One radar's calibration: the file `calibrate radar --out` writes and its inlier counts.
#[derive(Debug, Clone, PartialEq)]
pub struct RadarCalibration {
    /// The radar's sensor name.
    pub radar: String,
    /// What `calibrate radar --out` writes.
    pub extrinsics: RadarExtrinsicsFile,
    /// Pairs kept as inliers.
    pub inliers: usize,
    /// Pairs rejected as outliers.
    pub outliers: usize,
}

/// A road-side sensor that could not be calibrated, and why.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Uncalibrated {
    /// The sensor's name.
    pub sensor: String,
    /// Why (the calibration's error).
    pub reason: String,
}

/// Every road-side sensor's calibration of one scenario.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Calibrations {
    /// One per pole camera that calibrated.
    pub cameras: Vec<CameraCalibration>,
    /// One per pole radar that calibrated.
    pub radars: Vec<RadarCalibration>,
    /// The sensors that did not calibrate (documented recovery: the pack runs without them,
    /// their frames counted as unconfigured; [`super::calibrated_pack`]).
    pub uncalibrated: Vec<Uncalibrated>,
}

impl Calibrations {
    /// Whether `sensor` (a camera or radar name) was calibrated.
    pub fn is_calibrated(&self, sensor: &str) -> bool {
        self.cameras.iter().any(|c| c.camera == sensor)
            || self.radars.iter().any(|r| r.radar == sensor)
    }

    /// The names of the sensors that did not calibrate.
    pub fn uncalibrated_sensors(&self) -> Vec<String> {
        self.uncalibrated.iter().map(|u| u.sensor.clone()).collect()
    }
}

/// The calibrated files of every sensor, by the paths the pack config of
/// [`super::site::mssp_text`] names them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CalibratedFiles {
    intrinsics: BTreeMap<String, CameraIntrinsicsFile>,
    poses: BTreeMap<String, CameraPoseFile>,
    radars: BTreeMap<String, RadarExtrinsicsFile>,
}

impl CalibratedFiles {
    /// The files of `calibrations`, under `calib_rel` (the directory the pack config refers
    /// to).
    pub fn new(calib_rel: &str, calibrations: &Calibrations) -> Self {
        let mut files = Self::default();
        for c in &calibrations.cameras {
            files.intrinsics.insert(intrinsics_file(calib_rel, &c.camera), c.intrinsics);
            files.poses.insert(pose_file(calib_rel, &c.camera), c.pose.clone());
        }
        for r in &calibrations.radars {
            files.radars.insert(radar_file(calib_rel, &r.radar), r.extrinsics);
        }
        files
    }
}

/// A file the pack refers to that no calibration produced: an error naming the key.
fn missing(file: &FileRef<'_>) -> infraloc_core::Error {
    infraloc_core::Error::Config {
        key: file.key.clone(),
        message: format!("no calibration produced `{}`", file.path),
    }
}

impl PackFiles for CalibratedFiles {
    type Error = infraloc_core::Error;
    fn intrinsics(
        &mut self,
        file: &FileRef<'_>,
    ) -> Result<CameraIntrinsicsFile, infraloc_core::Error> {
        self.intrinsics.get(file.path).cloned().ok_or_else(|| missing(file))
    }
    fn pose(&mut self, file: &FileRef<'_>) -> Result<CameraPoseFile, infraloc_core::Error> {
        self.poses.get(file.path).cloned().ok_or_else(|| missing(file))
    }
    fn radar(&mut self, file: &FileRef<'_>) -> Result<RadarExtrinsicsFile, infraloc_core::Error> {
        self.radars.get(file.path).copied().ok_or_else(|| missing(file))
    }
}

/// The pose file `calibrate camera --out` writes for a solution: the pose, its 6x6 covariance
/// row-major and the reprojection RMSE.
pub fn pose_file_of(sol: &PnpSolution) -> CameraPoseFile {
    let mut file = CameraPoseFile::from_pose(&sol.enu_from_optical);
    file.pose_covariance = Some((0..36).map(|k| sol.covariance[(k / 6, k % 6)]).collect());
    file.reprojection_rmse_px = Some(sol.reprojection_rmse_px);
    file
}

/// Calibrates one camera from its sessions; `image_size` is the camera's (width, height), px.
///
/// # Errors
/// [`EvalError::Experiment`] naming the camera when Zhang's method or the PnP fails, or the
/// intrinsics do not fit the image.
pub fn calibrate_camera(
    session: &CameraSession,
    image_size: (u32, u32),
    vehicle: Option<&CalibrationVehicle>,
    pole: Option<([f64; 2], f64)>,
    centre_prior: Option<CentrePrior>,
) -> Result<CameraCalibration, EvalError> {
    let fail = |what: &str, e: &dyn std::fmt::Display| {
        EvalError::Experiment(format!("camera `{}`: {what}: {e}", session.camera))
    };
    let (rows, cols, square_m) = session.board;
    let board = Board { rows: rows as usize, cols: cols as usize, square_m };
    let mut views: BTreeMap<u32, Vec<BoardCorner>> = BTreeMap::new();
    for c in &session.corners {
        views
            .entry(c.view)
            .or_default()
            .push(BoardCorner { corner: c.corner as usize, pixel: Vector2::new(c.u, c.v) });
    }
    let views: Vec<Vec<BoardCorner>> = views.into_values().collect();
    let (width, height) = image_size;
    let cal = calibrate_intrinsics(&board, &views, width, height, &ZhangConfig::default())
        .map_err(|e| fail("intrinsics from the chessboard", &e))?;
    let intrinsics = CameraIntrinsicsFile::from_model(&cal.camera);
    intrinsics.validate().map_err(|e| fail("intrinsics", &e))?;
    let points: Vec<ControlPoint> = session
        .points
        .iter()
        .map(|p| ControlPoint {
            pixel: Vector2::new(p.u, p.v),
            world: Point3::<Enu>::new(p.x, p.y, p.z),
        })
        .collect();
    let cfg = PnpConfig { centre_near: pole, centre_prior, ..pnp_config() };
    let sol = solve_camera_pose(&points, &intrinsics.model(), &cfg, vehicle)
        .map_err(|e| fail("pose from the control points", &e))?;
    let pose = pose_file_of(&sol);
    pose.validate().map_err(|e| fail("pose", &e))?;
    Ok(CameraCalibration {
        camera: session.camera.clone(),
        intrinsics,
        pose,
        intrinsics_rmse_px: cal.reprojection_rmse_px,
        threshold_px: sol.threshold_px,
        inliers: sol.inliers.len(),
        outliers: sol.outliers.len(),
        contact_corrected: vehicle.is_some(),
    })
}

/// What the site plan says of a camera for its calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SiteCamera {
    /// Image width, height, px (the datasheet).
    pub image_size: (u32, u32),
    /// The calibration vehicle (for the box-bottom correction), if known.
    pub vehicle: Option<CalibrationVehicle>,
    /// The pole's foot (ENU x, y, m) and how far the camera centre may be from it, m
    /// ([`PnpConfig::centre_near`]).
    pub pole: Option<([f64; 2], f64)>,
    /// The site plan's camera centre and its sigma ([`PnpConfig::centre_prior`]), if the
    /// plan states one.
    pub centre: Option<CentrePrior>,
}

/// Calibrates every camera of `data`; `camera(name)` gives what the site plan says of each.
/// Each camera's result, in session order.
pub fn calibrate_cameras(
    data: &CalibrationData,
    camera: impl Fn(&str) -> Option<SiteCamera>,
) -> Vec<Result<CameraCalibration, EvalError>> {
    data.cameras
        .iter()
        .map(|s| {
            let site = camera(&s.camera).ok_or_else(|| {
                EvalError::Experiment(format!("camera `{}`: image size unknown", s.camera))
            })?;
            calibrate_camera(s, site.image_size, site.vehicle.as_ref(), site.pole, site.centre)
        })
        .collect()
}

/// Calibrates one radar from its drive-through pairs as `calibrate radar` does without
/// `--track` (the command's defaults: soft-L1 loss, inliers refitted).
///
/// # Errors
/// [`EvalError::Experiment`] naming the radar when the calibration fails (too few pairs, no
/// convergence).
pub fn calibrate_radar_session(session: &RadarSession) -> Result<RadarCalibration, EvalError> {
    let pairs: Vec<RadarPair> = session
        .points
        .iter()
        .map(|p| RadarPair {
            radar: Point2::<Radar>::new(p.radar_x_m, p.radar_y_m),
            world: Some(Point2::<Enu>::new(p.x_m, p.y_m)),
            t_s: None,
        })
        .collect();
    let cal = calibrate_radar(&pairs, None, &RadarCalibConfig::default()).map_err(|e| {
        EvalError::Experiment(format!("radar `{}`: extrinsics from the pairs: {e}", session.radar))
    })?;
    Ok(RadarCalibration {
        radar: session.radar.clone(),
        extrinsics: RadarExtrinsicsFile::from_calibration(&cal),
        inliers: cal.inliers.len(),
        outliers: cal.outliers.len(),
    })
}

/// The simulator's as-built calibration of `scenario`'s cameras and radars as the calibration
/// files (no covariance): for evaluation only (what the tracker does without calibration
/// error), never for an estimator.
pub fn true_calibrations(scenario: &infraloc_sim::Scenario) -> Calibrations {
    let mut c = Calibrations::default();
    for t in infraloc_sim::roadside_truth(scenario) {
        match t {
            RoadsideTruth::Camera { name, model, enu_from_optical } => {
                c.cameras.push(CameraCalibration {
                    camera: name,
                    intrinsics: CameraIntrinsicsFile::from_model(&model),
                    pose: CameraPoseFile::from_pose(&enu_from_optical),
                    intrinsics_rmse_px: 0.0,
                    threshold_px: 0.0,
                    inliers: 0,
                    outliers: 0,
                    contact_corrected: true,
                })
            }
            RoadsideTruth::Radar { name, px_m, py_m, theta_rad } => {
                c.radars.push(RadarCalibration {
                    radar: name,
                    extrinsics: RadarExtrinsicsFile {
                        px_m,
                        py_m,
                        theta_deg: theta_rad.to_degrees(),
                        sigma_px_m: None,
                        sigma_py_m: None,
                        sigma_theta_deg: None,
                        time_offset_s: None,
                        residual_rmse_m: None,
                    },
                    inliers: 0,
                    outliers: 0,
                })
            }
            _ => {}
        }
    }
    c
}
