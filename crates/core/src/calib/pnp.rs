//! Camera extrinsics from control points on the road plane (docs/design.md 3, "Camera
//! calibration"): DLT cannot be used for coplanar points, so
//!
//! 1. the pixels are undistorted (the camera's Brown-Conrady model) and a plane is fitted to
//!    the world points (z = 0 everywhere, or any plane); collinear points are an error;
//! 2. inside a **seeded RANSAC** (4-point samples, adaptive iteration count, an inlier
//!    threshold in pixels), the plane-to-image homography ([`super::homography`]) is decomposed
//!    into a pose (`[r1 r2 t] ~ H`, the rotation made orthonormal, the points put in front of the
//!    camera) and scored (MSAC: the squared error truncated at the threshold) by the
//!    reprojection error of every point through
//!    [`CameraModel::project`]. With [`InlierScale::Estimated`] the threshold comes from the
//!    data instead (the scale of the control points' errors is rarely known: a box bottom is
//!    not the surveyed point, and how far it is depends on the vehicle and the view): each draw
//!    is refined by LM on the `h` points it fits best (locally optimised RANSAC, Chum et al.
//!    2003: a pose from 4 clustered points extrapolates badly) and scored by its `h`-th
//!    smallest error, `h = max(floor(n / 2) + 1, 5)` (least median of squares, Rousseeuw 1984:
//!    up to just under half the points may be wrong); the best draw's scale is
//!    `sigma = sqrt(2h / (2h - 6)) e_(h) / sqrt(-2 ln(1 - h / n))` (the error's length is
//!    Rayleigh distributed for isotropic Gaussian pixel noise; the fit to the `h` points used 6
//!    of their `2h` degrees of freedom), and the threshold is the
//!    [`ESTIMATED_INLIER_PROBABILITY`] quantile of that length,
//!    `sigma sqrt(-2 ln(1 - P))`, never below `inlier_threshold_px`;
//! 3. Levenberg-Marquardt ([`super::lm`]) refines the rotation and the camera centre on the
//!    reprojection error, first over all points with a Cauchy loss (scale half the threshold),
//!    then over the inliers (distortion included), re-classifying the points
//!    until the inlier set is stable;
//!    With a [`CentrePrior`] (the site plan's camera position: the pole's surveyed foot and
//!    the mounting height), three more residuals `(C - C_plan) / sigma` (scaled to pixels by
//!    the pixel sigma) join every refinement, RANSAC's local optimisation included: a few
//!    clustered points fix the rays to themselves but hardly the centre along them, and a
//!    centre a decimetre low, with its rotation compensating, puts a point 90 m away metres
//!    off;
//! 4. the pose covariance is `(J^T J)^-1 max(s^2, prior^2)` over the inliers
//!    ([`PnpConfig::prior_sigma_px`]), 6x6 over (the rotation vector
//!    `w` of a camera-side perturbation `R = exp([w]x) R0`, the camera centre), as `POSE.toml`
//!    stores it (the convention: [`super::files`]).
//!
//! ```
//! use infraloc_core::calib::pnp::{ControlPoint, PnpConfig, solve_planar_pnp};
//! use infraloc_core::frames::{Enu, Optical, Point3, Pose3};
//! use infraloc_core::models::camera::{CameraModel, Intrinsics};
//! use nalgebra::{Rotation3, UnitQuaternion, Vector3};
//!
//! let cam = CameraModel::pinhole(Intrinsics { fx: 1400.0, fy: 1400.0, cx: 960.0, cy: 540.0, width: 1920, height: 1080 });
//! let look = Vector3::new(0.94, 0.31, -0.15);
//! let rot = Rotation3::face_towards(&look, &Vector3::new(0.0, 0.0, -1.0));
//! let truth = Pose3::<Enu, Optical>::new(Vector3::new(0.0, -4.5, 5.5), UnitQuaternion::from_rotation_matrix(&rot));
//! let points: Vec<ControlPoint> = (0..30)
//!     .map(|i| {
//!         let world = Point3::<Enu>::new(10.0 + 2.0 * i as f64, -3.0 + (i % 5) as f64 * 2.5, 0.0);
//!         ControlPoint { pixel: cam.project(truth.inverse() * world).unwrap(), world }
//!     })
//!     .collect();
//! let sol = solve_planar_pnp(&points, &cam, &PnpConfig::default()).unwrap();
//! assert!((sol.camera_centre.coords - truth.origin().coords).norm() < 1e-6);
//! assert!(sol.outliers.is_empty() && sol.reprojection_rmse_px < 1e-6);
//! ```

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, UnitQuaternion, Vector2, Vector3};

use crate::error::Error;
use crate::frames::{Enu, Optical, Point3, Pose3};
use crate::models::camera::CameraModel;

use super::geometry::{
    PlaneFit, SplitMix64, fit_plane, nearest_rotation, ransac_iterations, rotation_matrix,
    rotation_vector, skew,
};
use super::homography::{MIN_HOMOGRAPHY_POINTS, fit_homography};
use super::lm::{self, LeastSquaresProblem, LmConfig, LmReport, RobustLoss};

/// Fewest control points: a homography needs 4 (and 4 give 8 residuals for 6 pose parameters).
pub const MIN_PNP_POINTS: usize = MIN_HOMOGRAPHY_POINTS;
/// Smallest ratio of the control points' spread across their main direction to along it: below,
/// they are (nearly) on one line and the pose about that line is not determined.
const COLLINEAR_RATIO: f64 = 1e-3;
/// Most rounds of refine -> re-classify before the inlier set must have settled.
const MAX_REFINE_ROUNDS: usize = 5;
/// The scale of the robust (Cauchy) refinement that follows RANSAC, as a fraction of the
/// inlier threshold: a point at the threshold weighs 1 / (1 + 2^2) = 0.2 of an exact one.
const ROBUST_SCALE_OF_THRESHOLD: f64 = 0.5;
/// RANSAC's minimal sample.
const SAMPLE_SIZE: usize = 4;
/// With [`InlierScale::Estimated`], the probability that an inlier's reprojection error lies
/// within the threshold (the chi-square quantile with 2 degrees of freedom of the scale the
/// data give): 99 %, so that a point is rejected only when it is very unlikely under the
/// inliers' own spread.
pub const ESTIMATED_INLIER_PROBABILITY: f64 = 0.99;
/// The outlier share the least-median-of-squares search is sized for (its breakdown point):
/// the draws needed to find an all-inlier 4-point sample when half the points are wrong.
const LMEDS_DESIGN_INLIER_RATIO: f64 = 0.5;
/// The pose's parameters (rotation vector, centre).
const POSE_PARAMETERS: usize = 6;

/// How RANSAC tells inliers from outliers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InlierScale {
    /// The threshold is [`PnpConfig::inlier_threshold_px`] (OpenCV's `solvePnPRansac` way).
    #[default]
    Fixed,
    /// The threshold is estimated from the data's own error scale (least median of squares;
    /// module docs), never below [`PnpConfig::inlier_threshold_px`]: for control points whose
    /// error scale is not known beforehand.
    Estimated,
}

/// A prior on the camera centre: where the site plan puts the camera (the pole's foot surveyed
/// with the rover, the mounting height and arm from the installation drawing) and how far the
/// as-built camera may be from it, 1 sigma per ENU axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentrePrior {
    /// The planned centre, ENU m.
    pub centre_m: [f64; 3],
    /// Its standard deviation per axis (x, y, z), m; each > 0.
    pub sigma_m: [f64; 3],
}

/// A control point: a pixel and the surveyed world point it shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlPoint {
    /// Observed pixel `(u, v)` (distorted, as the image shows it).
    pub pixel: Vector2<f64>,
    /// The point in the world (ENU about the pack origin), m.
    pub world: Point3<Enu>,
}

/// RANSAC and refinement settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PnpConfig {
    /// A point whose reprojection error is below this (px) is an inlier.
    pub inlier_threshold_px: f64,
    /// Probability that RANSAC draws at least one all-inlier sample (sets the draw count).
    pub confidence: f64,
    /// Most RANSAC draws.
    pub ransac_max_iterations: usize,
    /// Seed of RANSAC's draws (the same seed gives the same result).
    pub seed: u64,
    /// The Levenberg-Marquardt iteration limit per refinement.
    pub max_iterations: usize,
    /// Fixed threshold or one estimated from the data.
    pub scale: InlierScale,
    /// The a-priori sigma of a control point's pixel, per coordinate, px (0: none). The pose
    /// covariance is `(J^T J)^-1 max(s^2, prior^2)`: the a-posteriori variance factor `s^2`
    /// (the inliers' reprojection chi-square per degree of freedom) when it exceeds the prior,
    /// the prior otherwise (from few points, `s^2` is itself uncertain: with 6 degrees of freedom
    /// it falls below a quarter of the true variance one time in twenty).
    pub prior_sigma_px: f64,
    /// Where the camera is known to be, horizontally (the site plan's pole: ENU x, y, m) and
    /// how far from it its centre may be, m: RANSAC draws whose pose puts the camera farther
    /// away are not scored. A few clustered, distant points fit two mirror poses about equally
    /// well (the planar pose ambiguity); the site plan tells them apart. `None`: no prior.
    pub centre_near: Option<([f64; 2], f64)>,
    /// The site plan's camera centre as a prior of the refinements (module docs, step 3).
    /// `None`: the control points alone.
    pub centre_prior: Option<CentrePrior>,
}

impl Default for PnpConfig {
    /// 8 px threshold (OpenCV's `solvePnPRansac` default), 99.9 % confidence, at most 2000 draws,
    /// seed 42, 100 LM iterations, [`InlierScale::Fixed`], no prior pixel sigma, no centre
    /// prior.
    fn default() -> Self {
        PnpConfig {
            inlier_threshold_px: 8.0,
            confidence: 0.999,
            ransac_max_iterations: 2000,
            seed: 42,
            max_iterations: 100,
            scale: InlierScale::Fixed,
            prior_sigma_px: 0.0,
            centre_near: None,
            centre_prior: None,
        }
    }
}

/// The estimated camera pose.
#[derive(Debug, Clone, PartialEq)]
pub struct PnpSolution {
    /// The camera in the world (optical frame -> ENU).
    pub enu_from_optical: Pose3<Enu, Optical>,
    /// World -> camera rotation (OpenCV's `x_cam = R X + t`).
    pub rotation: Matrix3<f64>,
    /// World -> camera translation `t = -R C`, m.
    pub translation: Vector3<f64>,
    /// Camera centre `C`, ENU m.
    pub camera_centre: Point3<Enu>,
    /// Covariance over (rotation vector of `R = exp([w]x) R0`, rad x 3; centre, m x 3).
    pub covariance: Matrix6<f64>,
    /// RMS over the inliers of the reprojection error's length, px.
    pub reprojection_rmse_px: f64,
    /// Indices of the points within the threshold of the final pose.
    pub inliers: Vec<usize>,
    /// Indices of the others.
    pub outliers: Vec<usize>,
    /// The inlier threshold used, px: [`PnpConfig::inlier_threshold_px`], or the one estimated
    /// from the data ([`InlierScale::Estimated`]).
    pub threshold_px: f64,
    /// RANSAC draws made.
    pub ransac_iterations: usize,
    /// The last refinement's report.
    pub report: LmReport,
    /// With [`PnpConfig::centre_prior`]: the chi-square of the centre the control points give
    /// alone (solved without the prior) against the prior, over the sum of both covariances
    /// (3 degrees of freedom): above about 16 (99.9 %), the points and the site plan disagree
    /// (a wrong plan, points in another frame, or a wrong consensus of the points). `None`
    /// without a prior, or when the points alone give no pose.
    pub centre_prior_chi2: Option<f64>,
}

impl PnpSolution {
    /// Standard deviations of the rotation vector (rad) and the centre (m).
    pub fn sigmas(&self) -> [f64; 6] {
        std::array::from_fn(|k| self.covariance[(k, k)].max(0.0).sqrt())
    }
}

/// Reprojection of the points on the inlier rows for a pose `x = [rotation vector, centre]`.
struct ReprojectionProblem<'a> {
    camera: &'a CameraModel,
    points: &'a [ControlPoint],
    rows: &'a [usize],
    /// The centre prior's rows: the planned centre and each axis' weight (pixel sigma /
    /// centre sigma, so that its residuals are pixels).
    prior: Option<(Vector3<f64>, Vector3<f64>)>,
}

/// The prior rows of `cfg.centre_prior` for pixels of sigma `pixel_sigma_px`.
fn prior_rows(cfg: &PnpConfig, pixel_sigma_px: f64) -> Option<(Vector3<f64>, Vector3<f64>)> {
    cfg.centre_prior
        .map(|p| (Vector3::from(p.centre_m), Vector3::from(p.sigma_m.map(|s| pixel_sigma_px / s))))
}

impl ReprojectionProblem<'_> {
    fn pose(x: &DVector<f64>) -> (Matrix3<f64>, Vector3<f64>) {
        (rotation_matrix(&Vector3::new(x[0], x[1], x[2])), Vector3::new(x[3], x[4], x[5]))
    }
}

impl LeastSquaresProblem for ReprojectionProblem<'_> {
    fn parameter_count(&self) -> usize {
        6
    }

    fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>, Error> {
        let (r, c) = Self::pose(x);
        let m = 2 * self.rows.len();
        let mut out = DVector::zeros(m + if self.prior.is_some() { 3 } else { 0 });
        for (k, &i) in self.rows.iter().enumerate() {
            let p = self.points[i];
            let uv = self.camera.project(Point3::from_coords(r * (p.world.coords - c)))?;
            out[2 * k] = uv.x - p.pixel.x;
            out[2 * k + 1] = uv.y - p.pixel.y;
        }
        if let Some((planned, weight)) = &self.prior {
            for k in 0..3 {
                out[m + k] = weight[k] * (c[k] - planned[k]);
            }
        }
        Ok(out)
    }

    fn jacobian(&self, x: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        let (r, c) = Self::pose(x);
        let m = 2 * self.rows.len();
        let mut j = DMatrix::zeros(m + if self.prior.is_some() { 3 } else { 0 }, 6);
        if let Some((_, weight)) = &self.prior {
            for k in 0..3 {
                j[(m + k, 3 + k)] = weight[k];
            }
        }
        for (k, &i) in self.rows.iter().enumerate() {
            let q = r * (self.points[i].world.coords - c);
            let (_, duv_dq) = self.camera.project_with_jacobian(Point3::from_coords(q))?;
            // q(w) = exp([w]x) q: dq/dw = -[q]x; dq/dC = -R.
            let dw = duv_dq * (-skew(&q));
            let dc = duv_dq * (-r);
            j.view_mut((2 * k, 0), (2, 3)).copy_from(&dw);
            j.view_mut((2 * k, 3), (2, 3)).copy_from(&dc);
        }
        Ok(j)
    }

    fn retract(&self, x: &DVector<f64>, h: &DVector<f64>) -> DVector<f64> {
        let (r, c) = Self::pose(x);
        let w = rotation_vector(&(rotation_matrix(&Vector3::new(h[0], h[1], h[2])) * r));
        let c = c + Vector3::new(h[3], h[4], h[5]);
        DVector::from_vec(vec![w.x, w.y, w.z, c.x, c.y, c.z])
    }
}

fn reprojection_errors(
    camera: &CameraModel,
    points: &[ControlPoint],
    r: &Matrix3<f64>,
    c: &Vector3<f64>,
) -> Vec<f64> {
    points
        .iter()
        .map(|p| {
            camera
                .project(Point3::from_coords(r * (p.world.coords - c)))
                .map_or(f64::INFINITY, |uv| (uv - p.pixel).norm())
        })
        .collect()
}

/// The pose `(R world -> camera, C)` of a homography from plane coordinates to undistorted
/// normalised image coordinates, the plane being `X = centroid + basis [a, b, 0]`.
fn pose_from_homography(
    h: &Matrix3<f64>,
    centroid: &Vector3<f64>,
    basis: &Matrix3<f64>,
) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    let (h1, h2, h3) = (h.column(0), h.column(1), h.column(2));
    let scale = 2.0 / (h1.norm() + h2.norm());
    // The plane's origin (a, b) = (0, 0) is at camera point scale * h3: in front of the camera.
    let scale = if h3.z < 0.0 { -scale } else { scale };
    let (r1, r2) = (h1 * scale, h2 * scale);
    let rp = nearest_rotation(&Matrix3::from_columns(&[r1, r2, r1.cross(&r2)])).ok()?;
    let tp: Vector3<f64> = h3 * scale;
    // x_cam = Rp B^T (X - centroid) + tp = R X + t.
    let r = rp * basis.transpose();
    let c = centroid - r.transpose() * tp;
    (r.iter().all(|v| v.is_finite()) && c.iter().all(|v| v.is_finite())).then_some((r, c))
}

fn check_input(points: &[ControlPoint], cfg: &PnpConfig) -> Result<(), Error> {
    if !(cfg.inlier_threshold_px.is_finite() && cfg.inlier_threshold_px > 0.0) {
        return Err(Error::InvalidParameter {
            name: "inlier_threshold_px",
            value: cfg.inlier_threshold_px,
            expected: "a finite number > 0",
        });
    }
    if !(cfg.prior_sigma_px.is_finite() && cfg.prior_sigma_px >= 0.0) {
        return Err(Error::InvalidParameter {
            name: "prior_sigma_px",
            value: cfg.prior_sigma_px,
            expected: "a finite number >= 0",
        });
    }
    if let Some(([x, y], r)) = cfg.centre_near
        && !(x.is_finite() && y.is_finite() && r.is_finite() && r > 0.0)
    {
        return Err(Error::InvalidParameter {
            name: "centre_near",
            value: r,
            expected: "a finite position and a radius > 0",
        });
    }
    if let Some(p) = cfg.centre_prior
        && !(p.centre_m.iter().all(|v| v.is_finite())
            && p.sigma_m.iter().all(|s| s.is_finite() && *s > 0.0))
    {
        return Err(Error::InvalidParameter {
            name: "centre_prior",
            value: p.sigma_m.iter().copied().fold(f64::INFINITY, f64::min),
            expected: "a finite centre and sigmas > 0",
        });
    }
    if !(cfg.confidence > 0.0 && cfg.confidence < 1.0) {
        return Err(Error::InvalidProbability {
            name: "confidence",
            value: cfg.confidence,
            expected: "in (0, 1)",
        });
    }
    if points.len() < MIN_PNP_POINTS {
        return Err(Error::CalibrationInput {
            input: "control points",
            message: format!("{} points, planar PnP needs at least {MIN_PNP_POINTS}", points.len()),
        });
    }
    for p in points {
        let w = p.world.coords;
        if !(p.pixel.x.is_finite() && p.pixel.y.is_finite() && w.iter().all(|v| v.is_finite())) {
            return Err(Error::NonFinite { what: "control point" });
        }
    }
    Ok(())
}

/// Solves the camera pose from control points on a plane (module docs). Errors: fewer than
/// [`MIN_PNP_POINTS`] points, NaN values, collinear points, pixels the distortion model cannot
/// undistort, no consensus (fewer than [`MIN_PNP_POINTS`] inliers for any pose RANSAC
/// drew), a refinement that hits its iteration limit, a pose the inliers do not determine.
pub fn solve_planar_pnp(
    points: &[ControlPoint],
    camera: &CameraModel,
    cfg: &PnpConfig,
) -> Result<PnpSolution, Error> {
    check_input(points, cfg)?;
    let n = points.len();
    let world: Vec<Vector3<f64>> = points.iter().map(|p| p.world.coords).collect();
    let plane = fit_plane(&world);
    if plane.spread[1] < COLLINEAR_RATIO * plane.spread[0] {
        return Err(Error::CalibrationInput {
            input: "control points",
            message: format!("the {n} world points are (nearly) all on one line"),
        });
    }
    let ab: Vec<Vector2<f64>> = world
        .iter()
        .map(|w| {
            let d = plane.basis.transpose() * (w - plane.centroid);
            Vector2::new(d.x, d.y)
        })
        .collect();
    let normalised = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            camera.normalised_from_pixel(p.pixel).map_err(|e| Error::CalibrationInput {
                input: "control points",
                message: format!(
                    "point {i}: pixel ({}, {}) cannot be undistorted: {e}",
                    p.pixel.x, p.pixel.y
                ),
            })
        })
        .collect::<Result<Vec<_>, _>>()?;

    let (count, threshold, mut r, mut c, draws) = match cfg.scale {
        InlierScale::Fixed => {
            let (count, r, c, draws) =
                msac(points, camera, &plane, &ab, &normalised, cfg, cfg.inlier_threshold_px)?;
            (count, cfg.inlier_threshold_px, r, c, draws)
        }
        InlierScale::Estimated => lmeds(points, camera, &plane, &ab, &normalised, cfg)?,
    };
    if count < MIN_PNP_POINTS {
        return Err(Error::NotConverged {
            what: "PnP RANSAC",
            message: format!(
                "the best pose has {count} inliers within {threshold:.1} px of {n} points"
            ),
        });
    }

    // A robust refinement over every point first: a minimal sample's pose is noisy, and an
    // outlier near the threshold would otherwise hold the inlier set where that pose put it.
    let all: Vec<usize> = (0..n).collect();
    let prior = prior_rows(cfg, cfg.prior_sigma_px.max(threshold / inlier_quantile_sigmas()));
    let robust = LmConfig {
        max_iterations: cfg.max_iterations,
        loss: RobustLoss::Cauchy { f_scale: ROBUST_SCALE_OF_THRESHOLD * threshold },
        ..LmConfig::default()
    };
    let w = rotation_vector(&r);
    let x0 = DVector::from_vec(vec![w.x, w.y, w.z, c.x, c.y, c.z]);
    if let Ok(sol) =
        lm::minimise(&ReprojectionProblem { camera, points, rows: &all, prior }, x0, &robust)
    {
        (r, c) = ReprojectionProblem::pose(&sol.x);
    }

    // Refine on the inliers, re-classify, until the inlier set settles.
    let lm_cfg = LmConfig { max_iterations: cfg.max_iterations, ..LmConfig::default() };
    let mut inliers: Vec<usize> = classify(camera, points, &r, &c, threshold);
    let mut solution = None;
    for _ in 0..MAX_REFINE_ROUNDS {
        if inliers.len() < MIN_PNP_POINTS {
            return Err(Error::NotConverged {
                what: "PnP refinement",
                message: format!("only {} inliers left after refinement", inliers.len()),
            });
        }
        let problem = ReprojectionProblem { camera, points, rows: &inliers, prior };
        let w = rotation_vector(&r);
        let x0 = DVector::from_vec(vec![w.x, w.y, w.z, c.x, c.y, c.z]);
        let sol = lm::minimise(&problem, x0, &lm_cfg)?;
        if !sol.report.converged() {
            return Err(Error::NotConverged {
                what: "PnP refinement",
                message: format!("no convergence in {} iterations", sol.report.iterations),
            });
        }
        (r, c) = ReprojectionProblem::pose(&sol.x);
        let next = classify(camera, points, &r, &c, threshold);
        let settled = next == inliers;
        solution = Some((sol, inliers.clone()));
        if settled {
            break;
        }
        inliers = next;
    }
    let (sol, inliers) = solution.ok_or(Error::NotConverged {
        what: "PnP refinement",
        message: "no refinement ran".into(),
    })?;
    let (cov, s2) = lm::covariance(&sol.jacobian, &sol.residuals)?;
    let prior2 = cfg.prior_sigma_px.powi(2);
    let factor = if s2 > 0.0 && prior2 > s2 { prior2 / s2 } else { 1.0 };
    let covariance = Matrix6::from_fn(|i, j| cov[(i, j)] * factor);
    let outliers: Vec<usize> = (0..n).filter(|i| !inliers.contains(i)).collect();
    let pixel_rows = sol.residuals.rows(0, 2 * inliers.len());
    let reprojection_rmse_px = (pixel_rows.norm_squared() / inliers.len() as f64).sqrt();
    let enu_from_optical = Pose3::new(
        c,
        UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
            r.transpose(),
        )),
    );
    Ok(PnpSolution {
        enu_from_optical,
        rotation: r,
        translation: -r * c,
        camera_centre: Point3::from_coords(c),
        covariance,
        reprojection_rmse_px,
        inliers,
        outliers,
        threshold_px: threshold,
        ransac_iterations: draws,
        report: sol.report,
        centre_prior_chi2: cfg
            .centre_prior
            .and_then(|p| prior_consistency(points, camera, cfg, &p)),
    })
}

/// The chi-square (3 degrees of freedom) of the control points' own centre (the pose solved
/// without the prior) against the prior, over the sum of the two covariances: whether the data
/// and the site plan agree. (The solution with the prior sits near the prior whatever the
/// data say, so its own distance tells nothing.) `None` when the points alone give no pose.
fn prior_consistency(
    points: &[ControlPoint],
    camera: &CameraModel,
    cfg: &PnpConfig,
    prior: &CentrePrior,
) -> Option<f64> {
    let own = solve_planar_pnp(points, camera, &PnpConfig { centre_prior: None, ..*cfg }).ok()?;
    let d = own.camera_centre.coords - Vector3::from(prior.centre_m);
    let s = own.covariance.fixed_view::<3, 3>(3, 3).into_owned()
        + Matrix3::from_diagonal(&Vector3::from(prior.sigma_m.map(|v| v * v)));
    s.try_inverse().map(|i| (d.transpose() * i * d)[0])
}

/// The [`ESTIMATED_INLIER_PROBABILITY`] quantile of a reprojection error's length in pixel
/// sigmas (Rayleigh): a threshold divided by it is the pixel sigma it stands for.
fn inlier_quantile_sigmas() -> f64 {
    (-2.0 * (1.0 - ESTIMATED_INLIER_PROBABILITY).ln()).sqrt()
}

/// A pose drawn from a 4-point sample: the homography of the sample decomposed (`None` for a
/// degenerate sample).
fn draw_pose(
    sample: &[usize; SAMPLE_SIZE],
    plane: &PlaneFit,
    ab: &[Vector2<f64>],
    normalised: &[Vector2<f64>],
) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    let src = sample.map(|i| ab[i]);
    let dst = sample.map(|i| normalised[i]);
    let h = fit_homography(&src, &dst).ok()?;
    pose_from_homography(&h.0, &plane.centroid, &plane.basis)
}

/// Whether a pose's centre `c` is where `cfg.centre_near` allows.
fn centre_allowed(cfg: &PnpConfig, c: &Vector3<f64>) -> bool {
    cfg.centre_near.is_none_or(|([x, y], r)| (c.x - x).hypot(c.y - y) <= r)
}

/// No sample gave a pose.
fn degenerate() -> Error {
    Error::CalibrationInput {
        input: "control points",
        message: "no 4-point sample gave a homography (degenerate point layout) with the camera \
                  where the centre prior allows"
            .into(),
    }
}

/// Seeded RANSAC over 4-point homographies, scored as MSAC (truncated squared error) at
/// `threshold`: the best pose's inlier count, pose and the draws made.
fn msac(
    points: &[ControlPoint],
    camera: &CameraModel,
    plane: &PlaneFit,
    ab: &[Vector2<f64>],
    normalised: &[Vector2<f64>],
    cfg: &PnpConfig,
    threshold: f64,
) -> Result<(usize, Matrix3<f64>, Vector3<f64>, usize), Error> {
    let n = points.len();
    let t2 = threshold.powi(2);
    let mut rng = SplitMix64::new(cfg.seed);
    let mut best: Option<(usize, f64, Matrix3<f64>, Vector3<f64>)> = None;
    let (mut needed, mut draws) = (cfg.ransac_max_iterations, 0);
    while draws < needed {
        draws += 1;
        let Some((r, c)) = draw_pose(&rng.sample(n), plane, ab, normalised) else { continue };
        if !centre_allowed(cfg, &c) {
            continue;
        }
        let errors = reprojection_errors(camera, points, &r, &c);
        let count = errors.iter().filter(|&&e| e < threshold).count();
        let score: f64 = errors.iter().map(|e| (e * e).min(t2)).sum();
        if best.as_ref().is_none_or(|(_, bs, _, _)| score < *bs) {
            needed = needed.min(ransac_iterations(
                cfg.confidence,
                count as f64 / n as f64,
                SAMPLE_SIZE as i32,
                cfg.ransac_max_iterations,
            ));
            best = Some((count, score, r, c));
        }
    }
    let (count, _, r, c) = best.ok_or_else(degenerate)?;
    Ok((count, r, c, draws))
}

/// The inlier threshold of an error scale estimated from the `h`-th smallest of `n` points'
/// reprojection errors, `e_h`, of a pose fitted (6 parameters) to those `h` points (module
/// docs), never below `floor`.
pub fn estimated_threshold_px(e_h: f64, h: usize, n: usize, floor: f64) -> f64 {
    // The Rayleigh quantile of h / n in sigmas; at h = n (every point kept) the order
    // statistic is the largest error: taken as the 1 - 1 / (2 n) quantile.
    let q = (h as f64 / n as f64).min(1.0 - 0.5 / n as f64);
    let sigmas = (-2.0 * (1.0 - q).ln()).sqrt();
    // The fit to the h points shrinks their residuals by the degrees of freedom it used.
    let residuals = 2 * h;
    let dof = residuals.saturating_sub(POSE_PARAMETERS).max(1);
    let small_sample = (residuals as f64 / dof as f64).sqrt();
    let sigma = small_sample * e_h / sigmas;
    (sigma * inlier_quantile_sigmas()).max(floor)
}

/// The order statistic the least-median-of-squares search scores: the median point, but at
/// least one beyond the minimal sample (so that a draw is scored by a point it did not fit).
fn lmeds_order(n: usize) -> usize {
    (n / 2 + 1).max(SAMPLE_SIZE + 1).min(n)
}

/// What [`lmeds`] finds: the inlier count, the threshold its scale gives (px), the pose
/// (rotation, centre) and the draws made.
type LmedsOutcome = (usize, f64, Matrix3<f64>, Vector3<f64>, usize);

/// Seeded least-median-of-squares search, locally optimised (module docs): each draw's pose is
/// refined (LM) on the `h` points it fits best, then scored by its `h`-th smallest error. The
/// best draw's inlier count at the threshold its scale gives, that threshold, the pose and the
/// draws made.
fn lmeds(
    points: &[ControlPoint],
    camera: &CameraModel,
    plane: &PlaneFit,
    ab: &[Vector2<f64>],
    normalised: &[Vector2<f64>],
    cfg: &PnpConfig,
) -> Result<LmedsOutcome, Error> {
    let n = points.len();
    let h = lmeds_order(n);
    let mut rng = SplitMix64::new(cfg.seed);
    let mut best: Option<(f64, Matrix3<f64>, Vector3<f64>)> = None;
    let needed = ransac_iterations(
        cfg.confidence,
        LMEDS_DESIGN_INLIER_RATIO,
        SAMPLE_SIZE as i32,
        cfg.ransac_max_iterations,
    );
    let lm_cfg = LmConfig { max_iterations: cfg.max_iterations, ..LmConfig::default() };
    let prior =
        prior_rows(cfg, cfg.prior_sigma_px.max(cfg.inlier_threshold_px / inlier_quantile_sigmas()));
    let h_th = |r: &Matrix3<f64>, c: &Vector3<f64>| {
        let mut e: Vec<(f64, usize)> =
            reprojection_errors(camera, points, r, c).into_iter().zip(0..).collect();
        e.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        e.truncate(h);
        e
    };
    for _ in 0..needed {
        let Some((r, c)) = draw_pose(&rng.sample(n), plane, ab, normalised) else { continue };
        // Local optimisation: the minimal sample's pose refined on the h points it fits best
        // (a pose from 4 clustered points extrapolates badly to the others).
        let rows: Vec<usize> = h_th(&r, &c).into_iter().map(|(_, i)| i).collect();
        let w = rotation_vector(&r);
        let x0 = DVector::from_vec(vec![w.x, w.y, w.z, c.x, c.y, c.z]);
        let (r, c) = match lm::minimise(
            &ReprojectionProblem { camera, points, rows: &rows, prior },
            x0,
            &lm_cfg,
        ) {
            Ok(sol) => ReprojectionProblem::pose(&sol.x),
            Err(_) => (r, c),
        };
        if !centre_allowed(cfg, &c) {
            continue;
        }
        let Some(&(e_h, _)) = h_th(&r, &c).last() else { continue };
        if e_h.is_finite() && best.as_ref().is_none_or(|(b, _, _)| e_h < *b) {
            best = Some((e_h, r, c));
        }
    }
    let (e_h, r, c) = best.ok_or_else(degenerate)?;
    let threshold = estimated_threshold_px(e_h, h, n, cfg.inlier_threshold_px);
    let count =
        reprojection_errors(camera, points, &r, &c).iter().filter(|&&e| e < threshold).count();
    Ok((count, threshold, r, c, needed))
}

fn classify(
    camera: &CameraModel,
    points: &[ControlPoint],
    r: &Matrix3<f64>,
    c: &Vector3<f64>,
    threshold: f64,
) -> Vec<usize> {
    reprojection_errors(camera, points, r, c)
        .iter()
        .enumerate()
        .filter(|(_, e)| **e < threshold)
        .map(|(i, _)| i)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::models::camera::{Distortion, Intrinsics};

    fn camera() -> CameraModel {
        CameraModel {
            intrinsics: Intrinsics {
                fx: 1200.0,
                fy: 1210.0,
                cx: 950.0,
                cy: 530.0,
                width: 1920,
                height: 1080,
            },
            distortion: Distortion { k1: -0.12, k2: 0.03, p1: 4e-4, p2: -3e-4, k3: 0.0 },
        }
    }

    fn truth() -> (Matrix3<f64>, Vector3<f64>) {
        let look = Vector3::new(0.9, 0.3, -0.2).normalize();
        let rot = nalgebra::Rotation3::face_towards(&look, &Vector3::new(0.0, 0.0, -1.0));
        (rot.matrix().transpose(), Vector3::new(1.0, -4.5, 6.0))
    }

    #[test]
    fn the_jacobian_matches_differences() {
        let (r, c) = truth();
        let cam = camera();
        let points: Vec<ControlPoint> = (0..6)
            .map(|i| ControlPoint {
                pixel: Vector2::new(900.0, 600.0),
                world: Point3::new(15.0 + 3.0 * i as f64, (i % 3) as f64, 0.2),
            })
            .collect();
        let rows: Vec<usize> = (0..6).collect();
        let p = ReprojectionProblem { camera: &cam, points: &points, rows: &rows, prior: None };
        let w = rotation_vector(&r);
        let x = DVector::from_vec(vec![w.x, w.y, w.z, c.x, c.y, c.z]);
        let j = p.jacobian(&x).unwrap();
        for k in 0..6 {
            let mut h = DVector::zeros(6);
            h[k] = 1e-6;
            let num = (p.residuals(&p.retract(&x, &h)).unwrap()
                - p.residuals(&p.retract(&x, &(-&h))).unwrap())
                / 2e-6;
            assert!((j.column(k) - &num).amax() < 1e-4 * (1.0 + num.amax()), "column {k}");
        }
    }

    /// Eight clustered points with 6 px noise and two wrong pairings: the fixed 8 px threshold
    /// finds no consensus of the true pose's points, the estimated scale does, rejects the
    /// wrong pairings and keeps the others, over seeds.
    #[test]
    fn an_estimated_scale_finds_the_consensus_a_fixed_one_misses() {
        let (r, c) = truth();
        let cam = camera();
        let mut estimated_ok = 0;
        for seed in 0..20u64 {
            let mut rng = SplitMix64::new(seed + 100);
            let mut gauss = || {
                // Box-Muller from two uniforms.
                let (a, b) = (rng.below(1 << 30) as f64 + 0.5, rng.below(1 << 30) as f64 + 0.5);
                let (a, b) = (a / (1u64 << 30) as f64, b / (1u64 << 30) as f64);
                (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
            };
            let mut points: Vec<ControlPoint> = (0..8)
                .map(|i| {
                    let world =
                        Point3::<Enu>::new(20.0 + 1.5 * i as f64, -2.0 + 1.2 * (i % 3) as f64, 0.0);
                    let uv = cam.project(Point3::from_coords(r * (world.coords - c))).unwrap();
                    ControlPoint { pixel: uv + Vector2::new(6.0 * gauss(), 6.0 * gauss()), world }
                })
                .collect();
            points[2].pixel += Vector2::new(150.0, -90.0);
            points[5].pixel += Vector2::new(-200.0, 60.0);
            let cfg = PnpConfig { scale: InlierScale::Estimated, ..PnpConfig::default() };
            let Ok(sol) = solve_planar_pnp(&points, &cam, &cfg) else { continue };
            assert!(sol.threshold_px >= cfg.inlier_threshold_px, "{}", sol.threshold_px);
            assert!(sol.outliers.contains(&2) && sol.outliers.contains(&5), "{:?}", sol.outliers);
            estimated_ok += 1;
        }
        assert!(estimated_ok >= 18, "{estimated_ok} of 20 seeds");
    }

    /// Eight points clustered 20-30 m away with 2 px noise: they fix the rays to themselves but
    /// hardly the centre along them. The site plan's centre (drawn within its sigma of the
    /// true one) as a prior brings a ground point 90 m away closer to its true pixel, over
    /// seeds; its chi-square is reported and stays near its 3 degrees of freedom; a bad prior
    /// is an error naming it.
    #[test]
    fn a_centre_prior_steadies_the_far_field_of_clustered_points() {
        let (r, c) = truth();
        let cam = camera();
        let far = Vector3::new(c.x + 90.0 * 0.95, c.y + 90.0 * 0.3, 0.0);
        let far_px = |r: &Matrix3<f64>, c: &Vector3<f64>| {
            cam.project(Point3::from_coords(r * (far - c))).unwrap()
        };
        let truth_px = far_px(&r, &c);
        let sigma = 0.1;
        let (mut with, mut without, mut chi2_sum, mut n) = (0.0, 0.0, 0.0, 0);
        for seed in 0..20u64 {
            let mut rng = SplitMix64::new(seed + 500);
            let mut gauss = || {
                let (a, b) = (rng.below(1 << 30) as f64 + 0.5, rng.below(1 << 30) as f64 + 0.5);
                let (a, b) = (a / (1u64 << 30) as f64, b / (1u64 << 30) as f64);
                (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
            };
            let points: Vec<ControlPoint> = (0..8)
                .map(|i| {
                    let world =
                        Point3::<Enu>::new(20.0 + 1.5 * i as f64, -2.0 + 1.2 * (i % 3) as f64, 0.0);
                    let uv = cam.project(Point3::from_coords(r * (world.coords - c))).unwrap();
                    ControlPoint { pixel: uv + Vector2::new(2.0 * gauss(), 2.0 * gauss()), world }
                })
                .collect();
            let planned = [c.x + sigma * gauss(), c.y + sigma * gauss(), c.z + sigma * gauss()];
            let prior = CentrePrior { centre_m: planned, sigma_m: [sigma; 3] };
            let base = PnpConfig {
                scale: InlierScale::Estimated,
                prior_sigma_px: 2.0,
                ..PnpConfig::default()
            };
            let (a, b) = (
                solve_planar_pnp(&points, &cam, &PnpConfig { centre_prior: Some(prior), ..base }),
                solve_planar_pnp(&points, &cam, &base),
            );
            let (Ok(a), Ok(b)) = (a.as_ref(), b.as_ref()) else { continue };
            assert!(b.centre_prior_chi2.is_none());
            chi2_sum += a.centre_prior_chi2.unwrap();
            with += (far_px(&a.rotation, &a.camera_centre.coords) - truth_px).norm_squared();
            without += (far_px(&b.rotation, &b.camera_centre.coords) - truth_px).norm_squared();
            n += 1;
        }
        assert!(n >= 18, "{n} of 20 seeds solved");
        let (with, without) = ((with / n as f64).sqrt(), (without / n as f64).sqrt());
        // Measured: 4.9 px with, 7.7 px without.
        assert!(
            with < 0.75 * without,
            "far point RMS {with:.2} px with the prior, {without:.2} without"
        );
        let chi2 = chi2_sum / n as f64;
        assert!(chi2 < 9.0, "mean centre chi-square {chi2:.2}");
        let bad = CentrePrior { centre_m: [0.0; 3], sigma_m: [0.1, 0.0, 0.1] };
        let points: Vec<ControlPoint> = (0..6)
            .map(|i| ControlPoint {
                pixel: Vector2::new(900.0 + 10.0 * i as f64, 600.0 + (i % 2) as f64 * 20.0),
                world: Point3::new(15.0 + 3.0 * i as f64, (i % 3) as f64, 0.0),
            })
            .collect();
        let e = solve_planar_pnp(
            &points,
            &cam,
            &PnpConfig { centre_prior: Some(bad), ..PnpConfig::default() },
        )
        .unwrap_err();
        assert!(e.to_string().contains("centre_prior"), "{e}");
    }

    /// The threshold of a scale: at least the floor, growing with the order statistic, and
    /// the small-sample factor larger for fewer points.
    #[test]
    fn the_estimated_threshold_is_monotone_and_floored() {
        assert_eq!(estimated_threshold_px(0.0, 6, 8, 8.0), 8.0);
        let a = estimated_threshold_px(5.0, 6, 8, 1.0);
        let b = estimated_threshold_px(10.0, 6, 8, 1.0);
        assert!(b > a && (b - 2.0 * a).abs() < 1e-9);
        // The same 75 % quantile from 40 points: a smaller small-sample factor.
        assert!(estimated_threshold_px(5.0, 30, 40, 1.0) < a);
        assert_eq!((lmeds_order(8), lmeds_order(40), lmeds_order(4)), (5, 21, 4));
        assert!(estimated_threshold_px(5.0, 8, 8, 1.0).is_finite());
    }

    #[test]
    fn a_tilted_plane_and_bad_input() {
        let (r, c) = truth();
        let cam = camera();
        // Points on a plane sloping 5 % along x and 2 % across.
        let points: Vec<ControlPoint> = (0..25)
            .map(|i| {
                let (x, y) = (12.0 + 2.5 * (i / 5) as f64, -3.0 + 2.0 * (i % 5) as f64);
                let world = Point3::<Enu>::new(x, y, 0.05 * x + 0.02 * y);
                ControlPoint {
                    pixel: cam.project(Point3::from_coords(r * (world.coords - c))).unwrap(),
                    world,
                }
            })
            .collect();
        let sol = solve_planar_pnp(&points, &cam, &PnpConfig::default()).unwrap();
        assert!((sol.camera_centre.coords - c).norm() < 1e-6 && (sol.rotation - r).norm() < 1e-8);
        let e = solve_planar_pnp(&points[..3], &cam, &PnpConfig::default()).unwrap_err();
        assert!(e.to_string().contains("at least 4"), "{e}");
        let line: Vec<ControlPoint> = (0..10)
            .map(|i| ControlPoint {
                pixel: Vector2::new(100.0 * i as f64, 500.0 + i as f64),
                world: Point3::new(10.0 + i as f64, 2.0, 0.0),
            })
            .collect();
        let e = solve_planar_pnp(&line, &cam, &PnpConfig::default()).unwrap_err();
        assert!(e.to_string().contains("one line"), "{e}");
        let mut nan = points.clone();
        nan[3].pixel.x = f64::NAN;
        assert!(matches!(
            solve_planar_pnp(&nan, &cam, &PnpConfig::default()),
            Err(Error::NonFinite { .. })
        ));
    }
}
