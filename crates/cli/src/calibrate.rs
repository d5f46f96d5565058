//! `infraloc calibrate ...`: camera intrinsics from a chessboard, camera extrinsics from road
//! control points, radar extrinsics from rover pairs. Each reads its CSV through
//! `infraloc_io::calib`, calls the solver in `infraloc_core::calib`, prints a table or (with
//! `--json`) one JSON object, and writes its calibration file atomically with `--out`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use infraloc_core::calib::RobustLoss;
use infraloc_core::calib::collect::{CollectConfig, CollectStats, collect as collect_pairs};
use infraloc_core::calib::files::{CameraIntrinsicsFile, RadarExtrinsicsFile};
use infraloc_core::calib::pnp::{CentrePrior, InlierScale, PnpConfig};
use infraloc_core::calib::radar::{RadarCalibConfig, RtkTrack, calibrate_radar};
use infraloc_core::calib::zhang::{Board, ZhangConfig, calibrate_intrinsics};
use infraloc_core::config::Config;
use infraloc_core::geo::LocalTangentPlane;
use infraloc_core::stream::SensorId;
use infraloc_eval::active::calibrate::{CalibrationVehicle, pose_file_of, solve_camera_pose};
use infraloc_io::atomic::{refuse_output_over_input, write_atomic};

/// A comma-separated list of numbers (an option's value).
fn numbers(s: &str) -> std::result::Result<Vec<f64>, String> {
    s.split(',').map(|x| x.trim().parse::<f64>().map_err(|e| format!("`{x}`: {e}"))).collect()
}

/// `--vehicle-m L,W,H`: three sizes > 0, m.
fn parse_size(s: &str) -> std::result::Result<(f64, f64, f64), String> {
    let v = numbers(s)?;
    match v[..] {
        [l, w, h] if v.iter().all(|x| x.is_finite() && *x > 0.0) => Ok((l, w, h)),
        _ => Err(format!("`{s}`: expected L,W,H, three sizes > 0 in metres")),
    }
}

/// `--centre-m X,Y,Z`: three finite coordinates, m.
fn parse_point(s: &str) -> std::result::Result<[f64; 3], String> {
    let v = numbers(s)?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok([x, y, z]),
        _ => Err(format!("`{s}`: expected X,Y,Z, three finite numbers in metres")),
    }
}

/// `--centre-sigma-m S` or `SX,SY,SZ`: sigmas > 0, m (one for every axis, or one per axis).
fn parse_sigmas(s: &str) -> std::result::Result<[f64; 3], String> {
    let v = numbers(s)?;
    let ok = v.iter().all(|x| x.is_finite() && *x > 0.0);
    match v[..] {
        [a] if ok => Ok([a; 3]),
        [a, b, c] if ok => Ok([a, b, c]),
        _ => Err(format!("`{s}`: expected S or SX,SY,SZ, sigmas > 0 in metres")),
    }
}

/// The chi-square (3 degrees of freedom) above which a calibrated centre and the site plan's
/// disagree: its 99.9 % quantile.
const CENTRE_PRIOR_CHI2_999: f64 = 16.27;

/// `calibrate camera --threshold-px`: a fixed threshold or `auto`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Threshold {
    /// A fixed inlier threshold, px.
    Px(f64),
    /// Estimated from the data ([`InlierScale::Estimated`]), never below the default.
    Auto,
}

impl std::fmt::Display for Threshold {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Threshold::Px(v) => write!(f, "{v}"),
            Threshold::Auto => f.write_str("auto"),
        }
    }
}

impl std::str::FromStr for Threshold {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        if s.eq_ignore_ascii_case("auto") {
            return Ok(Threshold::Auto);
        }
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(Threshold::Px(v)),
            _ => Err(format!("`{s}`: expected `auto` or a number of pixels > 0")),
        }
    }
}

impl Threshold {
    /// The PnP settings of this threshold with RANSAC seed `seed`.
    pub fn pnp_config(self, seed: u64) -> PnpConfig {
        match self {
            Threshold::Px(px) => {
                PnpConfig { inlier_threshold_px: px, seed, ..PnpConfig::default() }
            }
            Threshold::Auto => {
                PnpConfig { seed, scale: InlierScale::Estimated, ..PnpConfig::default() }
            }
        }
    }
}

/// The `calibrate` subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum CalibrateCommand {
    /// Camera intrinsics and Brown-Conrady distortion from chessboard corners in several views
    /// (Zhang's method). CSV header `view,corner,u,v`; corner = row * cols + col at
    /// (col * S, row * S, 0).
    Intrinsics {
        /// Corner CSV (`view,corner,u,v`).
        #[arg(long)]
        corners: PathBuf,
        /// Inner corners per column of the board (its rows).
        #[arg(long)]
        rows: usize,
        /// Inner corners per row of the board (its columns).
        #[arg(long)]
        cols: usize,
        /// Corner spacing, m.
        #[arg(long = "square-m")]
        square_m: f64,
        /// Image width, px (written to CAM.toml; the start falls back to its centre).
        #[arg(long)]
        width: u32,
        /// Image height, px.
        #[arg(long)]
        height: u32,
        /// Write the result as CAM.toml (what `calibrate camera --intrinsics` reads).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Camera extrinsics from control points on the road plane (planar PnP in seeded RANSAC,
    /// then Levenberg-Marquardt). CSV columns `u,v,x,y,z` (pixels, world ENU m).
    Camera {
        /// Control-point CSV (`u,v,x,y,z`).
        #[arg(long)]
        points: PathBuf,
        /// The camera's CAM.toml (`calibrate intrinsics --out`).
        #[arg(long)]
        intrinsics: PathBuf,
        /// RANSAC inlier threshold, px, or `auto`: estimated from the control points' own
        /// error scale (least median of squares), never below the 8 px default. Use `auto` for
        /// control points whose error is not known beforehand (box bottoms paired with a
        /// rover's antenna).
        #[arg(long = "threshold-px", default_value_t = Threshold::Px(PnpConfig::default().inlier_threshold_px))]
        threshold_px: Threshold,
        /// RANSAC seed.
        #[arg(long, default_value_t = PnpConfig::default().seed)]
        seed: u64,
        /// The a-priori sigma of a control point's pixel (the detector's box-edge sigma), px:
        /// the pose covariance is scaled by the larger of it and the a-posteriori variance
        /// factor (0: the a-posteriori factor alone).
        #[arg(long = "pixel-sigma-px", default_value_t = 0.0)]
        pixel_sigma_px: f64,
        /// The calibration vehicle's cuboid `L,W,H` (m) when the pixels are its box's
        /// bottom-centre and the world points its RTK positions (`calibrate collect`): each
        /// world point is moved to the ground point under the box bottom (iterated with the
        /// pose), so the pose is the camera's own; use it with `contact = "centre"` in the pack
        /// config (without this option: `contact = "calibrated"`). Needs `--road-yaw-deg`.
        #[arg(long = "vehicle-m", value_parser = parse_size, requires = "road_yaw_deg")]
        vehicle_m: Option<(f64, f64, f64)>,
        /// The road's direction at the camera (the calibration vehicle's heading, either way),
        /// degrees counter-clockwise from East (the pack config's `road_yaw_deg`).
        #[arg(long = "road-yaw-deg", requires = "vehicle_m", allow_hyphen_values = true)]
        road_yaw_deg: Option<f64>,
        /// The site plan's camera centre `X,Y,Z` (ENU m, the pack's origin): the pole's
        /// surveyed foot, the camera's arm and mounting height. A prior of the pose: a few
        /// clustered control points fix the rays to themselves but hardly the centre along
        /// them, and a centre a decimetre off puts far points metres off. Needs
        /// `--centre-sigma-m`.
        #[arg(long = "centre-m", value_parser = parse_point, requires = "centre_sigma_m", allow_hyphen_values = true)]
        centre_m: Option<[f64; 3]>,
        /// How far the built camera may be from `--centre-m`, 1 sigma: `S` for every axis or
        /// `SX,SY,SZ`, m.
        #[arg(long = "centre-sigma-m", value_parser = parse_sigmas, requires = "centre_m")]
        centre_sigma_m: Option<[f64; 3]>,
        /// Write the pose (with its covariance) as POSE.toml.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Control points and radar pairs from a drive-through log: each camera image / radar frame
    /// with exactly one detection paired with the rover's RTK track interpolated at its time.
    /// Writes `DIR/<rover>.track.csv` (`t_s,x_m,y_m`), `DIR/<camera>.cp.csv`
    /// (`u,v,x,y,z,t_s`, box bottom-centre pixel) and `DIR/<radar>.pairs.csv`
    /// (`radar_x_m,radar_y_m,x_m,y_m,t_s`).
    Collect {
        /// Sensor log (MCAP) of the drive-through.
        log: PathBuf,
        /// Sensor id of the rover's RTK receiver (its GNSS frames).
        #[arg(long)]
        rover: String,
        /// Height of the rover's antenna above the road, m.
        #[arg(long = "antenna-height-m", default_value_t = 0.0)]
        antenna_height_m: f64,
        /// Longest gap between rover fixes to interpolate across, s.
        #[arg(long = "max-gap-s", default_value_t = 0.5)]
        max_gap_s: f64,
        /// Output directory (created if missing).
        #[arg(long = "out-dir")]
        out_dir: PathBuf,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Radar extrinsics world = P + R(theta) r from rover pairs (robust LM from a Kabsch
    /// start); with `--track`, the radar-to-RTK time offset too. CSV header
    /// `radar_x_m,radar_y_m,x_m,y_m` and optional `t_s`.
    Radar {
        /// Pair CSV (`radar_x_m,radar_y_m,x_m,y_m[,t_s]`).
        #[arg(long)]
        points: PathBuf,
        /// The rover's RTK track (`t_s,x_m,y_m`): positions interpolated at each pair's `t_s`
        /// plus the estimated offset.
        #[arg(long)]
        track: Option<PathBuf>,
        /// Soft-L1 loss scale, m (SciPy's `f_scale`).
        #[arg(long = "f-scale-m", default_value_t = 0.3)]
        f_scale_m: f64,
        /// Keep the robust fit over every pair (SciPy's `least_squares` estimate) instead of
        /// refitting on the inliers.
        #[arg(long = "no-refit")]
        no_refit: bool,
        /// With `--track`: the time offsets searched for the start, within +- this, s.
        #[arg(long = "max-offset-s", default_value_t = RadarCalibConfig::default().max_time_offset_s)]
        max_offset_s: f64,
        /// Write the result as RADAR.toml (`px_m, py_m, theta_deg` and sigmas).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// The car's mount yaws and steering-wheel offset from a drive past surveyed signs.
    Vehicle(crate::calibrate_vehicle::VehicleArgs),
}

/// What `calibrate collect` reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CollectReport {
    /// Frames paired and skipped.
    pub stats: CollectStats,
    /// The files written: the rover track, then one per camera and radar.
    pub files: Vec<PathBuf>,
}

/// What `calibrate intrinsics` reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct IntrinsicsReport {
    /// Focal length u, px.
    pub fx: f64,
    /// Focal length v, px.
    pub fy: f64,
    /// Principal point u, px.
    pub cx: f64,
    /// Principal point v, px.
    pub cy: f64,
    /// `[k1, k2, p1, p2, k3]`.
    pub dist: [f64; 5],
    /// Sigmas of `fx, fy, cx, cy`, px.
    pub sigma_fx: f64,
    /// Sigma of fy, px.
    pub sigma_fy: f64,
    /// Sigma of cx, px.
    pub sigma_cx: f64,
    /// Sigma of cy, px.
    pub sigma_cy: f64,
    /// Sigmas of the distortion coefficients.
    pub sigma_dist: [f64; 5],
    /// RMS over corners of the reprojection error's length, px (OpenCV's figure).
    pub reprojection_rmse_px: f64,
    /// The views used.
    pub views: usize,
    /// RMSE per view, px, in view-number order.
    pub view_rmse_px: Vec<f64>,
    /// LM iterations.
    pub iterations: usize,
}

/// What `calibrate camera` reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CameraReport {
    /// Camera centre, ENU m.
    pub camera_centre_m: [f64; 3],
    /// World -> camera rotation, rows (OpenCV: x_cam = R X + t).
    pub rotation: [[f64; 3]; 3],
    /// t = -R C, m.
    pub translation_m: [f64; 3],
    /// RMS over the inliers of the reprojection error's length, px.
    pub reprojection_rmse_px: f64,
    /// Inlier rows (0-based, file order).
    pub inliers: Vec<usize>,
    /// Outlier rows.
    pub outliers: Vec<usize>,
    /// Sigmas of the rotation vector (rad) and the centre (m).
    pub pose_sigma: PoseSigma,
    /// The 6x6 covariance, row-major (as POSE.toml).
    pub pose_covariance: Vec<f64>,
    /// The RANSAC inlier threshold used, px (the one estimated with `--threshold-px auto`).
    pub threshold_px: f64,
    /// RANSAC draws.
    pub ransac_iterations: usize,
    /// LM iterations of the last refinement.
    pub iterations: usize,
    /// With `--centre-m`: the chi-square of the centre the control points give alone against
    /// the site plan's, over both covariances (3 degrees of freedom; above 16.27, the 99.9 %
    /// quantile, the two disagree and the text output warns). `null` without, or when the
    /// points alone give no pose.
    pub centre_prior_chi2: Option<f64>,
}

/// Pose sigmas.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PoseSigma {
    /// Of the rotation vector, rad.
    pub rotation_rad: [f64; 3],
    /// Of the camera centre, m.
    pub centre_m: [f64; 3],
}

/// What `calibrate radar` reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RadarReport {
    /// Radar position east, m.
    pub px_m: f64,
    /// Radar position north, m.
    pub py_m: f64,
    /// Boresight yaw, deg (counter-clockwise from east).
    pub theta_deg: f64,
    /// Sigma of px, m.
    pub sigma_px_m: f64,
    /// Sigma of py, m.
    pub sigma_py_m: f64,
    /// Sigma of theta, deg.
    pub sigma_theta_deg: f64,
    /// Radar-to-RTK time offset, s (with `--track`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_offset_s: Option<f64>,
    /// Its sigma, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_time_offset_s: Option<f64>,
    /// RMS of the residual length over the inliers, m.
    pub residual_rmse_m: f64,
    /// Inlier rows (0-based, file order).
    pub inliers: Vec<usize>,
    /// Outlier rows.
    pub outliers: Vec<usize>,
    /// LM iterations.
    pub iterations: usize,
}

fn check_out(out: Option<&Path>, inputs: &[&Path]) -> Result<()> {
    if let Some(out) = out {
        refuse_output_over_input(out, inputs)?;
    }
    Ok(())
}

fn write_toml<T: serde::Serialize>(out: &Path, value: &T) -> Result<()> {
    let text = toml::to_string(value).context("serialising the calibration file")?;
    write_atomic(out, text.as_bytes())?;
    Ok(())
}

/// `calibrate intrinsics`.
#[allow(clippy::too_many_arguments)]
pub fn intrinsics(
    corners: &Path,
    rows: usize,
    cols: usize,
    square_m: f64,
    width: u32,
    height: u32,
    out: Option<&Path>,
) -> Result<IntrinsicsReport> {
    check_out(out, &[corners])?;
    let (_, views) = infraloc_io::calib::read_corners(corners)?;
    let board = Board { rows, cols, square_m };
    let cal = calibrate_intrinsics(&board, &views, width, height, &ZhangConfig::default())
        .with_context(|| format!("calibrating from {}", corners.display()))?;
    let k = cal.camera.intrinsics;
    let s = cal.sigmas();
    if let Some(out) = out {
        let file = CameraIntrinsicsFile::from_model(&cal.camera);
        file.validate().with_context(|| {
            format!(
                "the calibration does not fit a {width} x {height} image; {} not written",
                out.display()
            )
        })?;
        write_toml(out, &file)?;
    }
    Ok(IntrinsicsReport {
        fx: k.fx,
        fy: k.fy,
        cx: k.cx,
        cy: k.cy,
        dist: cal.camera.distortion.to_array(),
        sigma_fx: s[0],
        sigma_fy: s[1],
        sigma_cx: s[2],
        sigma_cy: s[3],
        sigma_dist: [s[4], s[5], s[6], s[7], s[8]],
        reprojection_rmse_px: cal.reprojection_rmse_px,
        views: views.len(),
        view_rmse_px: cal.view_rmse_px,
        iterations: cal.report.iterations,
    })
}

/// How `calibrate camera` solves: its options besides the files.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraSolve {
    /// `--threshold-px`.
    pub threshold: Threshold,
    /// `--seed`.
    pub seed: u64,
    /// `--pixel-sigma-px`.
    pub pixel_sigma_px: f64,
    /// `--vehicle-m` with `--road-yaw-deg`.
    pub vehicle: Option<CalibrationVehicle>,
    /// `--centre-m` with `--centre-sigma-m`.
    pub centre_prior: Option<CentrePrior>,
}

/// `calibrate camera`.
pub fn camera(
    points: &Path,
    intrinsics: &Path,
    solve: CameraSolve,
    out: Option<&Path>,
) -> Result<CameraReport> {
    let CameraSolve { threshold, seed, pixel_sigma_px, vehicle, centre_prior } = solve;
    check_out(out, &[points, intrinsics])?;
    let text = std::fs::read_to_string(intrinsics)
        .with_context(|| format!("reading {}", intrinsics.display()))?;
    let cam: CameraIntrinsicsFile = infraloc_core::config::load(&text)
        .with_context(|| format!("in {}", intrinsics.display()))?;
    let cps = infraloc_io::calib::read_control_points(points)?;
    let cfg =
        PnpConfig { prior_sigma_px: pixel_sigma_px, centre_prior, ..threshold.pnp_config(seed) };
    let sol = solve_camera_pose(&cps, &cam.model(), &cfg, vehicle.as_ref()).with_context(|| {
        let hint = match threshold {
            Threshold::Px(_) => " (if the points' error scale is unknown, try --threshold-px auto)",
            Threshold::Auto => "",
        };
        format!("calibrating from the control points of {}{hint}", points.display())
    })?;
    let file = pose_file_of(&sol);
    let covariance = file.pose_covariance.clone().unwrap_or_default();
    if let Some(out) = out {
        write_toml(out, &file)?;
    }
    let s = sol.sigmas();
    Ok(CameraReport {
        camera_centre_m: sol.camera_centre.to_array(),
        rotation: std::array::from_fn(|i| std::array::from_fn(|j| sol.rotation[(i, j)])),
        translation_m: sol.translation.into(),
        reprojection_rmse_px: sol.reprojection_rmse_px,
        inliers: sol.inliers,
        outliers: sol.outliers,
        pose_sigma: PoseSigma { rotation_rad: [s[0], s[1], s[2]], centre_m: [s[3], s[4], s[5]] },
        pose_covariance: covariance,
        threshold_px: sol.threshold_px,
        ransac_iterations: sol.ransac_iterations,
        iterations: sol.report.iterations,
        centre_prior_chi2: sol.centre_prior_chi2,
    })
}

/// `calibrate radar`.
pub fn radar(
    points: &Path,
    track: Option<&Path>,
    f_scale_m: f64,
    max_offset_s: f64,
    refit_inliers: bool,
    out: Option<&Path>,
) -> Result<RadarReport> {
    let mut inputs = vec![points];
    inputs.extend(track);
    check_out(out, &inputs)?;
    let pairs = infraloc_io::calib::read_radar_pairs(points, track.is_some())?;
    let track = match track {
        Some(p) => Some(
            RtkTrack::new(&infraloc_io::calib::read_rtk_track(p)?)
                .with_context(|| format!("in {}", p.display()))?,
        ),
        None => None,
    };
    let cfg = RadarCalibConfig {
        loss: RobustLoss::SoftL1 { f_scale: f_scale_m },
        max_time_offset_s: max_offset_s,
        refit_inliers,
        ..Default::default()
    };
    let cal = calibrate_radar(&pairs, track.as_ref(), &cfg)
        .with_context(|| format!("calibrating from the pairs of {}", points.display()))?;
    if let Some(out) = out {
        write_toml(out, &RadarExtrinsicsFile::from_calibration(&cal))?;
    }
    let report = RadarReport {
        px_m: cal.px_m,
        py_m: cal.py_m,
        theta_deg: cal.theta_rad.to_degrees(),
        sigma_px_m: cal.sigma(0),
        sigma_py_m: cal.sigma(1),
        sigma_theta_deg: cal.sigma(2).to_degrees(),
        time_offset_s: cal.time_offset_s,
        sigma_time_offset_s: cal.time_offset_s.map(|_| cal.sigma(3)),
        residual_rmse_m: cal.residual_rmse_m,
        inliers: cal.inliers,
        outliers: cal.outliers,
        iterations: cal.report.iterations,
    };
    Ok(report)
}

/// A sensor id as a file-name part (anything but letters, digits, `-` and `_` becomes `_`).
fn file_part(id: &SensorId) -> String {
    id.as_str()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' })
        .collect()
}

/// `calibrate collect`.
pub fn collect(
    log: &Path,
    rover: &str,
    antenna_height_m: f64,
    max_gap_s: f64,
    out_dir: &Path,
) -> Result<CollectReport> {
    let (meta, frames) = infraloc_io::log::read_all(log)?;
    let ltp = LocalTangentPlane::new(meta.origin);
    let cfg =
        CollectConfig { antenna_height_m, max_gap_s, ..CollectConfig::new(SensorId::new(rover)) };
    let c = collect_pairs(&frames, &ltp, &cfg).with_context(|| format!("in {}", log.display()))?;
    std::fs::create_dir_all(out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let mut files = vec![];
    let mut write = |name: String, text: String| -> Result<()> {
        let path = out_dir.join(name);
        refuse_output_over_input(&path, &[log])?;
        write_atomic(&path, text.as_bytes())?;
        files.push(path);
        Ok(())
    };
    let mut track = String::from("t_s,x_m,y_m\n");
    for (t, p) in &c.track {
        track += &format!("{t},{},{}\n", p.x(), p.y());
    }
    write(format!("{}.track.csv", file_part(&cfg.rover)), track)?;
    for (id, points) in &c.cameras {
        let mut text = String::from("u,v,x,y,z,t_s\n");
        for (t, p) in points {
            let w = p.world;
            text += &format!("{},{},{},{},{},{t}\n", p.pixel.x, p.pixel.y, w.x(), w.y(), w.z());
        }
        write(format!("{}.cp.csv", file_part(id)), text)?;
    }
    for (id, pairs) in &c.radars {
        let mut text = String::from("radar_x_m,radar_y_m,x_m,y_m,t_s\n");
        for p in pairs {
            // collect() fills both; a pair without them would not have been paired.
            let (Some(w), Some(t)) = (p.world, p.t_s) else { continue };
            text += &format!("{},{},{},{},{t}\n", p.radar.x(), p.radar.y(), w.x(), w.y());
        }
        write(format!("{}.pairs.csv", file_part(id)), text)?;
    }
    Ok(CollectReport { stats: c.stats, files })
}

fn print_report<T: serde::Serialize>(json: bool, report: &T, table: impl FnOnce(&T)) -> Result<()> {
    if json {
        println!("{}", serde_json::to_string(report)?);
    } else {
        table(report);
    }
    Ok(())
}

fn wrote(out: Option<&Path>) {
    if let Some(p) = out {
        eprintln!("wrote {}", p.display());
    }
}

fn lm_line(iterations: usize) -> String {
    format!("{iterations} Levenberg-Marquardt iterations")
}

/// Runs one `calibrate` subcommand and prints its result.
pub fn run(command: CalibrateCommand) -> Result<()> {
    match command {
        CalibrateCommand::Vehicle(args) => crate::calibrate_vehicle::run(&args)?,
        CalibrateCommand::Intrinsics {
            corners,
            rows,
            cols,
            square_m,
            width,
            height,
            out,
            json,
        } => {
            let r = intrinsics(&corners, rows, cols, square_m, width, height, out.as_deref())?;
            print_report(json, &r, |r| {
                println!(
                    "fx {:.3} ± {:.3} px  fy {:.3} ± {:.3} px",
                    r.fx, r.sigma_fx, r.fy, r.sigma_fy
                );
                println!(
                    "cx {:.3} ± {:.3} px  cy {:.3} ± {:.3} px",
                    r.cx, r.sigma_cx, r.cy, r.sigma_cy
                );
                println!("dist [k1 k2 p1 p2 k3] = {:?}", r.dist);
                println!(
                    "reprojection RMSE {:.4} px over {} views; {}",
                    r.reprojection_rmse_px,
                    r.views,
                    lm_line(r.iterations)
                );
            })?;
            wrote(out.as_deref());
        }
        CalibrateCommand::Camera {
            points,
            intrinsics,
            threshold_px,
            seed,
            pixel_sigma_px,
            vehicle_m,
            road_yaw_deg,
            centre_m,
            centre_sigma_m,
            out,
            json,
        } => {
            let vehicle = vehicle_m
                .zip(road_yaw_deg)
                .map(|(size_m, yaw)| CalibrationVehicle { size_m, road_yaw_rad: yaw.to_radians() });
            let centre_prior = centre_m
                .zip(centre_sigma_m)
                .map(|(centre_m, sigma_m)| CentrePrior { centre_m, sigma_m });
            let solve = CameraSolve {
                threshold: threshold_px,
                seed,
                pixel_sigma_px,
                vehicle,
                centre_prior,
            };
            let r = camera(&points, &intrinsics, solve, out.as_deref())?;
            print_report(json, &r, |r| {
                let c = r.camera_centre_m;
                let s = r.pose_sigma.centre_m;
                println!(
                    "camera centre [{:.3}, {:.3}, {:.3}] m (sigma {:.3} {:.3} {:.3} m)",
                    c[0], c[1], c[2], s[0], s[1], s[2]
                );
                println!("rotation (world -> camera) {:?}", r.rotation);
                println!(
                    "reprojection RMSE {:.3} px; {} inliers, outliers {:?}; {} RANSAC draws, {}",
                    r.reprojection_rmse_px,
                    r.inliers.len(),
                    r.outliers,
                    r.ransac_iterations,
                    lm_line(r.iterations)
                );
                if let Some(chi2) = r.centre_prior_chi2 {
                    let verdict = if chi2 > CENTRE_PRIOR_CHI2_999 {
                        "WARNING: the control points and the site plan disagree (above 16.27, \
                         the 99.9 % quantile): check the centre, the points' world frame and \
                         the intrinsics"
                    } else {
                        "consistent"
                    };
                    println!("centre vs the site plan: chi-square {chi2:.2} (3 dof), {verdict}");
                }
            })?;
            wrote(out.as_deref());
        }
        CalibrateCommand::Collect { log, rover, antenna_height_m, max_gap_s, out_dir, json } => {
            let r = collect(&log, &rover, antenna_height_m, max_gap_s, &out_dir)?;
            print_report(json, &r, |r| {
                let s = r.stats;
                println!(
                    "{} rover fixes; {} frames paired, {} empty, {} ambiguous (several detections), {} off the track",
                    s.rover_fixes, s.paired, s.empty, s.ambiguous, s.off_track
                );
                for f in &r.files {
                    println!("wrote {}", f.display());
                }
            })?;
        }
        CalibrateCommand::Radar { points, track, f_scale_m, no_refit, max_offset_s, out, json } => {
            let r = radar(
                &points,
                track.as_deref(),
                f_scale_m,
                max_offset_s,
                !no_refit,
                out.as_deref(),
            )?;
            print_report(json, &r, |r| {
                println!(
                    "P = [{:.4}, {:.4}] m (sigma {:.4} {:.4} m), theta {:.4} deg (sigma {:.4} deg)",
                    r.px_m, r.py_m, r.sigma_px_m, r.sigma_py_m, r.theta_deg, r.sigma_theta_deg
                );
                if let (Some(dt), Some(s)) = (r.time_offset_s, r.sigma_time_offset_s) {
                    println!("time offset {dt:.4} s (sigma {s:.4} s)");
                }
                println!(
                    "residual RMSE {:.4} m; {} inliers, outliers {:?}; {}",
                    r.residual_rmse_m,
                    r.inliers.len(),
                    r.outliers,
                    lm_line(r.iterations)
                );
            })?;
            wrote(out.as_deref());
        }
    }
    Ok(())
}
