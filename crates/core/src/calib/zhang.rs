//! Camera intrinsics from a chessboard seen in several views: Zhang's method (Z. Zhang, "A
//! flexible new technique for camera calibration", IEEE TPAMI 22(11), 2000) with Brown-Conrady
//! distortion (`k1 k2 p1 p2 k3`, OpenCV's model and order):
//!
//! 1. per view, the board-to-image homography ([`super::homography`]);
//! 2. the closed form `B = K^-T K^-1` from the homographies (two constraints per view plus zero
//!    skew), then `K` from `B` (Zhang's appendix B); if the views do not determine it (e.g. all
//!    nearly fronto-parallel), the focal lengths with the principal point at the image centre
//!    instead (the start OpenCV uses);
//! 3. per view, the board pose from `K^-1 H`;
//! 4. Levenberg-Marquardt ([`super::lm`]) over `fx, fy, cx, cy`, the distortion and every view's
//!    pose on the reprojection error of all corners;
//! 5. the covariance `(J^T J)^-1 s^2` of the nine intrinsic parameters.
//!
//! The board has `rows x cols` inner corners, corner `row * cols + col` at `(col S, row S, 0)`
//! (OpenCV's object-point convention). The reprojection RMSE is OpenCV's: the RMS over corners
//! of the error vector's length.

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector2, Vector3};

use crate::error::Error;
use crate::frames::Point3;
use crate::models::camera::{CameraModel, Distortion, Intrinsics};

use super::geometry::{nearest_rotation, null_vector, rotation_matrix, rotation_vector, skew};
use super::homography::{MIN_HOMOGRAPHY_POINTS, fit_homography};
use super::lm::{self, LeastSquaresProblem, LmConfig, LmReport};

/// Fewest views: two constraints on `B` per view plus zero skew determine its 5 unknowns with
/// 3 views with redundancy.
pub const MIN_VIEWS: usize = 3;
/// The intrinsic parameters: `fx, fy, cx, cy, k1, k2, p1, p2, k3`.
pub const INTRINSIC_PARAMETERS: usize = 9;
/// Parameters of one view's pose (rotation vector, translation).
const VIEW_PARAMETERS: usize = 6;
/// Smallest ratio of the second-smallest to the largest singular value of the `B` system:
/// below, the views do not determine `B` (all nearly parallel to the image).
const B_DETERMINED_RATIO: f64 = 1e-9;

/// Covariance of the intrinsic parameters, in [`INTRINSIC_PARAMETERS`] order.
pub type IntrinsicsCovariance = SMatrix<f64, INTRINSIC_PARAMETERS, INTRINSIC_PARAMETERS>;

/// A chessboard: `rows x cols` inner corners `square_m` apart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Board {
    /// Inner corners along the board's y (rows).
    pub rows: usize,
    /// Inner corners along the board's x (columns).
    pub cols: usize,
    /// Corner spacing, m.
    pub square_m: f64,
}

impl Board {
    /// Board coordinates of corner `row * cols + col`: `(col S, row S, 0)`.
    pub fn point(&self, corner: usize) -> Vector3<f64> {
        let (row, col) = (corner / self.cols, corner % self.cols);
        Vector3::new(col as f64 * self.square_m, row as f64 * self.square_m, 0.0)
    }

    /// The number of inner corners.
    pub fn corners(&self) -> usize {
        self.rows * self.cols
    }
}

/// One detected corner of one view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardCorner {
    /// Index `row * cols + col`.
    pub corner: usize,
    /// Its pixel (distorted, as detected).
    pub pixel: Vector2<f64>,
}

/// A view's board pose, OpenCV's convention (`x_cam = R X_board + t`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewPose {
    /// Board -> camera rotation.
    pub rotation: Matrix3<f64>,
    /// Board origin in the camera, m.
    pub translation: Vector3<f64>,
}

/// The calibrated intrinsics.
#[derive(Debug, Clone, PartialEq)]
pub struct IntrinsicsCalibration {
    /// The camera (image size as given).
    pub camera: CameraModel,
    /// Covariance of `fx, fy, cx, cy, k1, k2, p1, p2, k3`.
    pub covariance: IntrinsicsCovariance,
    /// RMS over all corners of the reprojection error's length, px.
    pub reprojection_rmse_px: f64,
    /// The same per view, px.
    pub view_rmse_px: Vec<f64>,
    /// Each view's board pose.
    pub views: Vec<ViewPose>,
    /// The refinement's report.
    pub report: LmReport,
}

impl IntrinsicsCalibration {
    /// Standard deviations of `fx, fy, cx, cy, k1, k2, p1, p2, k3`.
    pub fn sigmas(&self) -> [f64; INTRINSIC_PARAMETERS] {
        std::array::from_fn(|k| self.covariance[(k, k)].max(0.0).sqrt())
    }
}

/// Settings of the refinement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZhangConfig {
    /// The Levenberg-Marquardt iteration limit.
    pub max_iterations: usize,
}

impl Default for ZhangConfig {
    /// 200 iterations (the 15-view fixture converges in about 10).
    fn default() -> Self {
        ZhangConfig { max_iterations: 200 }
    }
}

struct ZhangProblem<'a> {
    board: &'a Board,
    views: &'a [Vec<BoardCorner>],
    size: (u32, u32),
    residual_count: usize,
}

fn camera_of(x: &DVector<f64>, size: (u32, u32)) -> CameraModel {
    CameraModel {
        intrinsics: Intrinsics {
            fx: x[0],
            fy: x[1],
            cx: x[2],
            cy: x[3],
            width: size.0,
            height: size.1,
        },
        distortion: Distortion { k1: x[4], k2: x[5], p1: x[6], p2: x[7], k3: x[8] },
    }
}

fn view_pose(x: &DVector<f64>, v: usize) -> (Matrix3<f64>, Vector3<f64>) {
    let o = INTRINSIC_PARAMETERS + VIEW_PARAMETERS * v;
    (
        rotation_matrix(&Vector3::new(x[o], x[o + 1], x[o + 2])),
        Vector3::new(x[o + 3], x[o + 4], x[o + 5]),
    )
}

impl LeastSquaresProblem for ZhangProblem<'_> {
    fn parameter_count(&self) -> usize {
        INTRINSIC_PARAMETERS + VIEW_PARAMETERS * self.views.len()
    }

    fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>, Error> {
        let cam = camera_of(x, self.size);
        let mut r = DVector::zeros(self.residual_count);
        let mut k = 0;
        for (v, corners) in self.views.iter().enumerate() {
            let (rot, t) = view_pose(x, v);
            for c in corners {
                let uv = cam.project(Point3::from_coords(rot * self.board.point(c.corner) + t))?;
                r[k] = uv.x - c.pixel.x;
                r[k + 1] = uv.y - c.pixel.y;
                k += 2;
            }
        }
        Ok(r)
    }

    fn jacobian(&self, x: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        let cam = camera_of(x, self.size);
        let (fx, fy) = (x[0], x[1]);
        let mut j = DMatrix::zeros(self.residual_count, self.parameter_count());
        let mut k = 0;
        for (v, corners) in self.views.iter().enumerate() {
            let (rot, t) = view_pose(x, v);
            let o = INTRINSIC_PARAMETERS + VIEW_PARAMETERS * v;
            for c in corners {
                let rx = rot * self.board.point(c.corner);
                let p = rx + t;
                let (_, duv_dp) = cam.project_with_jacobian(Point3::from_coords(p))?;
                let (xn, yn) = (p.x / p.z, p.y / p.z);
                let xd = cam.distortion.distort(Vector2::new(xn, yn));
                let r2 = xn * xn + yn * yn;
                let (r4, r6) = (r2 * r2, r2 * r2 * r2);
                let du = [
                    xd.x,
                    0.0,
                    1.0,
                    0.0,
                    fx * xn * r2,
                    fx * xn * r4,
                    fx * 2.0 * xn * yn,
                    fx * (r2 + 2.0 * xn * xn),
                    fx * xn * r6,
                ];
                let dv = [
                    0.0,
                    xd.y,
                    0.0,
                    1.0,
                    fy * yn * r2,
                    fy * yn * r4,
                    fy * (r2 + 2.0 * yn * yn),
                    fy * 2.0 * xn * yn,
                    fy * yn * r6,
                ];
                for q in 0..INTRINSIC_PARAMETERS {
                    j[(k, q)] = du[q];
                    j[(k + 1, q)] = dv[q];
                }
                // p(w) = exp([w]x) R X + t: dp/dw = -[R X]x; dp/dt = I.
                j.view_mut((k, o), (2, 3)).copy_from(&(duv_dp * (-skew(&rx))));
                j.view_mut((k, o + 3), (2, 3)).copy_from(&duv_dp);
                k += 2;
            }
        }
        Ok(j)
    }

    fn retract(&self, x: &DVector<f64>, h: &DVector<f64>) -> DVector<f64> {
        let mut out = x + h;
        for v in 0..self.views.len() {
            let o = INTRINSIC_PARAMETERS + VIEW_PARAMETERS * v;
            let (rot, _) = view_pose(x, v);
            let w =
                rotation_vector(&(rotation_matrix(&Vector3::new(h[o], h[o + 1], h[o + 2])) * rot));
            out.rows_mut(o, 3).copy_from(&w);
        }
        out
    }
}

/// Zhang's `v_ij` of a homography (columns `h_i`, `h_j`).
fn v_ij(h: &Matrix3<f64>, i: usize, j: usize) -> [f64; 6] {
    let (a, b) = (h.column(i), h.column(j));
    [
        a[0] * b[0],
        a[0] * b[1] + a[1] * b[0],
        a[1] * b[1],
        a[2] * b[0] + a[0] * b[2],
        a[2] * b[1] + a[1] * b[2],
        a[2] * b[2],
    ]
}

/// `K` from the homographies by Zhang's closed form (zero skew imposed); `None` when the views
/// do not determine it or it is not a valid camera.
fn closed_form_k(hs: &[Matrix3<f64>]) -> Option<Matrix3<f64>> {
    let mut a = DMatrix::zeros(2 * hs.len() + 1, 6);
    for (k, h) in hs.iter().enumerate() {
        let v12 = v_ij(h, 0, 1);
        let (v11, v22) = (v_ij(h, 0, 0), v_ij(h, 1, 1));
        for q in 0..6 {
            a[(2 * k, q)] = v12[q];
            a[(2 * k + 1, q)] = v11[q] - v22[q];
        }
    }
    a[(2 * hs.len(), 1)] = 1.0; // zero skew: B12 = 0
    let (b, [_, second]) = null_vector(&a).ok()?;
    if second < B_DETERMINED_RATIO * a.norm() {
        return None;
    }
    let b = if b[0] < 0.0 { -b } else { b };
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha = (lambda / b11).sqrt();
    let beta = (lambda * b11 / den).sqrt();
    let u0 = -b13 * alpha * alpha / lambda;
    let k = Matrix3::new(alpha, 0.0, u0, 0.0, beta, v0, 0.0, 0.0, 1.0);
    (k.iter().all(|v| v.is_finite()) && alpha > 0.0 && beta > 0.0).then_some(k)
}

/// Focal lengths with the principal point at `(cx, cy)` (OpenCV's start), in the same
/// normalised pixel units as the homographies.
fn centred_k(hs: &[Matrix3<f64>], cx: f64, cy: f64) -> Option<Matrix3<f64>> {
    let shift = Matrix3::new(1.0, 0.0, -cx, 0.0, 1.0, -cy, 0.0, 0.0, 1.0);
    // Unknowns (1/fx^2, 1/fy^2): r1 . r2 = 0 and |r1| = |r2| per view.
    let mut a = DMatrix::zeros(2 * hs.len(), 2);
    let mut rhs = DVector::zeros(2 * hs.len());
    for (k, h) in hs.iter().enumerate() {
        let h = shift * h;
        a[(2 * k, 0)] = h[(0, 0)] * h[(0, 1)];
        a[(2 * k, 1)] = h[(1, 0)] * h[(1, 1)];
        rhs[2 * k] = -h[(2, 0)] * h[(2, 1)];
        a[(2 * k + 1, 0)] = h[(0, 0)].powi(2) - h[(0, 1)].powi(2);
        a[(2 * k + 1, 1)] = h[(1, 0)].powi(2) - h[(1, 1)].powi(2);
        rhs[2 * k + 1] = -(h[(2, 0)].powi(2) - h[(2, 1)].powi(2));
    }
    let sol = (a.transpose() * &a).cholesky()?.solve(&(a.transpose() * rhs));
    let (fx, fy) = (1.0 / sol[0].sqrt(), 1.0 / sol[1].sqrt());
    (fx.is_finite() && fy.is_finite())
        .then(|| Matrix3::new(fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0))
}

/// The board pose of a view from `K` and its homography.
fn pose_from_homography(
    k_inv: &Matrix3<f64>,
    h: &Matrix3<f64>,
) -> Result<(Matrix3<f64>, Vector3<f64>), Error> {
    let m = k_inv * h;
    let (m1, m2, m3) =
        (m.column(0).into_owned(), m.column(1).into_owned(), m.column(2).into_owned());
    let mut s = 2.0 / (m1.norm() + m2.norm());
    if m3.z < 0.0 {
        s = -s;
    }
    let (r1, r2) = (m1 * s, m2 * s);
    let r = nearest_rotation(&Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]))?;
    Ok((r, m3 * s))
}

fn check_input(board: &Board, views: &[Vec<BoardCorner>], size: (u32, u32)) -> Result<(), Error> {
    if board.rows < 2 || board.cols < 2 || !(board.square_m.is_finite() && board.square_m > 0.0) {
        return Err(Error::CalibrationInput {
            input: "board",
            message: format!(
                "{} x {} inner corners of {} m: need at least 2 x 2 and a square > 0",
                board.rows, board.cols, board.square_m
            ),
        });
    }
    if size.0 == 0 || size.1 == 0 {
        return Err(Error::CalibrationInput {
            input: "image size",
            message: format!("{} x {} px", size.0, size.1),
        });
    }
    if views.len() < MIN_VIEWS {
        return Err(Error::CalibrationInput {
            input: "views",
            message: format!("{} views, Zhang's method needs at least {MIN_VIEWS}", views.len()),
        });
    }
    for (v, corners) in views.iter().enumerate() {
        if corners.len() < MIN_HOMOGRAPHY_POINTS {
            return Err(Error::CalibrationInput {
                input: "views",
                message: format!(
                    "view {v}: {} corners, need at least {MIN_HOMOGRAPHY_POINTS}",
                    corners.len()
                ),
            });
        }
        let mut seen = vec![false; board.corners()];
        for c in corners {
            if c.corner >= board.corners() {
                return Err(Error::CalibrationInput {
                    input: "views",
                    message: format!(
                        "view {v}: corner {} is not on a {} x {} board",
                        c.corner, board.rows, board.cols
                    ),
                });
            }
            if std::mem::replace(&mut seen[c.corner], true) {
                return Err(Error::CalibrationInput {
                    input: "views",
                    message: format!("view {v}: corner {} appears twice", c.corner),
                });
            }
            if !(c.pixel.x.is_finite() && c.pixel.y.is_finite()) {
                return Err(Error::NonFinite { what: "corner pixel" });
            }
        }
    }
    Ok(())
}

/// Calibrates intrinsics and distortion from the corners of each view, for an image of
/// `width x height` px (module docs). Errors: a bad board, fewer than [`MIN_VIEWS`] views, a view
/// with fewer than 4 corners, corners off the board or repeated, NaN pixels, a view whose
/// corners are degenerate (collinear: the error names the view), views that determine no
/// camera, a refinement that hits its iteration limit.
pub fn calibrate_intrinsics(
    board: &Board,
    views: &[Vec<BoardCorner>],
    width: u32,
    height: u32,
    cfg: &ZhangConfig,
) -> Result<IntrinsicsCalibration, Error> {
    let size = (width, height);
    check_input(board, views, size)?;
    // Pixels scaled to about unit size about the image centre, for a well-conditioned B.
    let (w, h) = (f64::from(width), f64::from(height));
    let scale = w.max(h);
    let norm = Matrix3::new(
        1.0 / scale,
        0.0,
        -0.5 * w / scale,
        0.0,
        1.0 / scale,
        -0.5 * h / scale,
        0.0,
        0.0,
        1.0,
    );
    let mut hs = Vec::with_capacity(views.len());
    for (v, corners) in views.iter().enumerate() {
        let src: Vec<Vector2<f64>> = corners.iter().map(|c| board.point(c.corner).xy()).collect();
        let dst: Vec<Vector2<f64>> = corners.iter().map(|c| c.pixel).collect();
        let hv = fit_homography(&src, &dst).map_err(|e| Error::CalibrationInput {
            input: "views",
            message: format!("view {v}: {e}"),
        })?;
        hs.push(norm * hv.0);
    }
    let k_norm = closed_form_k(&hs).or_else(|| centred_k(&hs, 0.0, 0.0)).ok_or_else(|| {
        Error::CalibrationInput {
            input: "views",
            message: "the views do not determine the focal length (all parallel to the image?)"
                .into(),
        }
    })?;
    let norm_inv = Matrix3::new(scale, 0.0, 0.5 * w, 0.0, scale, 0.5 * h, 0.0, 0.0, 1.0);
    let k = norm_inv * k_norm;
    let k_norm_inv = k_norm.try_inverse().ok_or(Error::CalibrationInput {
        input: "views",
        message: "the initial camera matrix is singular".into(),
    })?;
    let mut x0 = DVector::zeros(INTRINSIC_PARAMETERS + VIEW_PARAMETERS * views.len());
    x0[0] = k[(0, 0)];
    x0[1] = k[(1, 1)];
    x0[2] = k[(0, 2)];
    x0[3] = k[(1, 2)];
    for (v, hv) in hs.iter().enumerate() {
        let (r, t) = pose_from_homography(&k_norm_inv, hv)?;
        let o = INTRINSIC_PARAMETERS + VIEW_PARAMETERS * v;
        x0.rows_mut(o, 3).copy_from(&rotation_vector(&r));
        x0.rows_mut(o + 3, 3).copy_from(&t);
    }
    let residual_count = 2 * views.iter().map(Vec::len).sum::<usize>();
    let problem = ZhangProblem { board, views, size, residual_count };
    let lm_cfg = LmConfig { max_iterations: cfg.max_iterations, ..LmConfig::default() };
    let sol = lm::minimise(&problem, x0, &lm_cfg)?;
    if !sol.report.converged() {
        return Err(Error::NotConverged {
            what: "intrinsics calibration",
            message: format!(
                "no convergence in {} iterations (cost {:.4e})",
                sol.report.iterations, sol.report.final_cost
            ),
        });
    }
    let (cov, _) = lm::covariance(&sol.jacobian, &sol.residuals)?;
    let covariance = IntrinsicsCovariance::from_fn(|i, j| cov[(i, j)]);
    let mut view_rmse_px = Vec::with_capacity(views.len());
    let mut k = 0;
    for corners in views {
        let n = corners.len();
        let ss = sol.residuals.rows(k, 2 * n).norm_squared();
        view_rmse_px.push((ss / n as f64).sqrt());
        k += 2 * n;
    }
    let reprojection_rmse_px = (sol.residuals.norm_squared() / (residual_count / 2) as f64).sqrt();
    let poses = (0..views.len())
        .map(|v| {
            let (rotation, translation) = view_pose(&sol.x, v);
            ViewPose { rotation, translation }
        })
        .collect();
    Ok(IntrinsicsCalibration {
        camera: camera_of(&sol.x, size),
        covariance,
        reprojection_rmse_px,
        view_rmse_px,
        views: poses,
        report: sol.report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_jacobian_matches_differences() {
        let board = Board { rows: 3, cols: 4, square_m: 0.1 };
        let views: Vec<Vec<BoardCorner>> = (0..2)
            .map(|_| {
                (0..12)
                    .map(|c| BoardCorner { corner: c, pixel: Vector2::new(600.0, 500.0) })
                    .collect()
            })
            .collect();
        let p =
            ZhangProblem { board: &board, views: &views, size: (1280, 1024), residual_count: 48 };
        let mut x = DVector::zeros(21);
        let head = [1100.0, 1110.0, 640.0, 520.0, -0.25, 0.08, 5e-4, -3e-4, 0.01];
        x.rows_mut(0, 9).copy_from_slice(&head);
        x.rows_mut(9, 6).copy_from_slice(&[0.2, -0.3, 0.1, -0.1, -0.1, 1.0]);
        x.rows_mut(15, 6).copy_from_slice(&[-0.4, 0.2, 0.05, 0.05, -0.15, 0.8]);
        let j = p.jacobian(&x).unwrap();
        for k in 0..21 {
            let step = if k < 4 { 1e-3 } else { 1e-7 };
            let mut h = DVector::zeros(21);
            h[k] = step;
            let num = (p.residuals(&p.retract(&x, &h)).unwrap()
                - p.residuals(&p.retract(&x, &(-&h))).unwrap())
                / (2.0 * step);
            assert!((j.column(k) - &num).amax() < 1e-5 * (1.0 + num.amax()), "column {k}");
        }
    }

    #[test]
    fn bad_boards_and_views_are_named() {
        let board = Board { rows: 3, cols: 4, square_m: 0.1 };
        let view: Vec<BoardCorner> = (0..12)
            .map(|c| BoardCorner { corner: c, pixel: Vector2::new(c as f64, (c * c) as f64) })
            .collect();
        let cfg = ZhangConfig::default();
        let e = calibrate_intrinsics(&board, &[view.clone(), view.clone()], 1280, 1024, &cfg)
            .unwrap_err();
        assert!(e.to_string().contains("at least 3"), "{e}");
        let mut off = view.clone();
        off[2].corner = 12;
        let e = calibrate_intrinsics(&board, &[view.clone(), view.clone(), off], 1280, 1024, &cfg)
            .unwrap_err();
        assert!(e.to_string().contains("view 2: corner 12"), "{e}");
        let line: Vec<BoardCorner> = (0..12)
            .map(|c| BoardCorner { corner: c, pixel: Vector2::new(c as f64, 2.0 * c as f64) })
            .collect();
        let e = calibrate_intrinsics(&board, &[view.clone(), line, view.clone()], 1280, 1024, &cfg)
            .unwrap_err();
        assert!(e.to_string().contains("view 1") && e.to_string().contains("one line"), "{e}");
        let e = calibrate_intrinsics(
            &Board { rows: 1, ..board },
            &[view.clone(), view.clone(), view],
            1280,
            1024,
            &cfg,
        );
        assert!(matches!(e, Err(Error::CalibrationInput { input: "board", .. })));
    }
}
