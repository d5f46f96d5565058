//! The plane-to-image homography by the normalised DLT (Hartley & Zisserman, "Multiple View
//! Geometry", 2nd ed., alg. 4.2): both point sets moved to their centroid and scaled to a mean
//! distance of sqrt(2), the 2n x 9 design matrix solved by its SVD, the result denormalised.
//! Degenerate input is an error, not a meaningless matrix: fewer than 4 pairs, points all on
//! one line (in either set), a solution that is not unique, a singular homography.
//!
//! ```
//! use infraloc_core::calib::homography::{Homography, fit_homography};
//! use nalgebra::{Matrix3, Vector2};
//!
//! let h = Matrix3::new(2.0, 0.1, 30.0, -0.2, 1.5, 12.0, 1e-3, 2e-3, 1.0);
//! let plane = [Vector2::new(0.0, 0.0), Vector2::new(5.0, 0.0), Vector2::new(5.0, 3.0),
//!              Vector2::new(0.0, 3.0), Vector2::new(2.0, 1.0)];
//! let image: Vec<_> = plane.iter().map(|p| Homography(h).apply(p).unwrap()).collect();
//! let fit = fit_homography(&plane, &image).unwrap();
//! assert!((fit.apply(&plane[4]).unwrap() - image[4]).norm() < 1e-9);
//! ```

use nalgebra::{DMatrix, Matrix3, Vector2, Vector3};

use crate::error::Error;

use super::geometry::null_vector;

/// Fewest point pairs that determine a homography (8 degrees of freedom, 2 equations a pair).
pub const MIN_HOMOGRAPHY_POINTS: usize = 4;
/// Smallest ratio of the minor to the major spread of a point set (after normalisation) for it
/// to count as not collinear: 1e-6 of a 100 m control-point field is 0.1 mm off the line.
const COLLINEAR_RATIO: f64 = 1e-6;
/// Smallest ratio of the second-smallest to the largest singular value of the normalised
/// design matrix: below, the null space is two-dimensional (the homography is not unique).
const UNIQUE_SOLUTION_RATIO: f64 = 1e-9;
/// Smallest `|det H| / |H|^3` of the normalised homography: below, H maps the plane onto a
/// line (a degenerate homography).
const SINGULAR_HOMOGRAPHY_RATIO: f64 = 1e-9;
/// Smallest `|w|` of a mapped point relative to the homography's scale: nearer zero the point
/// maps to infinity (the plane's horizon line).
const MIN_HOMOGENEOUS_W: f64 = 1e-12;

/// A homography `x' ~ H x` (3x3, defined up to scale; stored with unit Frobenius norm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography(pub Matrix3<f64>);

impl Homography {
    /// `H x` dehomogenised; `None` for a point that maps to infinity.
    pub fn apply(&self, p: &Vector2<f64>) -> Option<Vector2<f64>> {
        let q = self.0 * Vector3::new(p.x, p.y, 1.0);
        (q.z.abs() > MIN_HOMOGENEOUS_W * self.0.norm()).then(|| Vector2::new(q.x / q.z, q.y / q.z))
    }
}

/// The similarity that moves points to their centroid and scales them to a mean distance of
/// sqrt(2) from it, or an error for points that are all (nearly) on one line.
fn hartley_normalisation(
    points: &[Vector2<f64>],
    input: &'static str,
) -> Result<Matrix3<f64>, Error> {
    let n = points.len() as f64;
    let c = points.iter().sum::<Vector2<f64>>() / n;
    let mean_dist = points.iter().map(|p| (p - c).norm()).sum::<f64>() / n;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let d = (p - c) / mean_dist.max(f64::MIN_POSITIVE);
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    // Eigenvalues of the 2x2 scatter.
    let half_trace = 0.5 * (sxx + syy);
    let disc = (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
    let (major, minor) = (half_trace + disc, (half_trace - disc).max(0.0));
    if mean_dist.is_nan() || mean_dist <= 0.0 || minor < COLLINEAR_RATIO * COLLINEAR_RATIO * major {
        return Err(Error::CalibrationInput {
            input,
            message: format!("the {} points are all on one line (or coincide)", points.len()),
        });
    }
    let s = std::f64::consts::SQRT_2 / mean_dist;
    Ok(Matrix3::new(s, 0.0, -s * c.x, 0.0, s, -s * c.y, 0.0, 0.0, 1.0))
}

/// The homography mapping `src` (plane points) to `dst` (image points), by the normalised
/// DLT: an algebraic fit, exact for exact data; refine on reprojection error where it matters.
pub fn fit_homography(src: &[Vector2<f64>], dst: &[Vector2<f64>]) -> Result<Homography, Error> {
    if src.len() != dst.len() {
        return Err(Error::CalibrationInput {
            input: "homography points",
            message: format!("{} plane points but {} image points", src.len(), dst.len()),
        });
    }
    if src.len() < MIN_HOMOGRAPHY_POINTS {
        return Err(Error::CalibrationInput {
            input: "homography points",
            message: format!(
                "{} point pairs, a homography needs at least {MIN_HOMOGRAPHY_POINTS}",
                src.len()
            ),
        });
    }
    if src.iter().chain(dst).any(|p| !(p.x.is_finite() && p.y.is_finite())) {
        return Err(Error::NonFinite { what: "homography points" });
    }
    let ts = hartley_normalisation(src, "plane points")?;
    let td = hartley_normalisation(dst, "image points")?;
    let mut a = DMatrix::zeros(2 * src.len(), 9);
    for (i, (p, q)) in src.iter().zip(dst).enumerate() {
        let p = ts * Vector3::new(p.x, p.y, 1.0);
        let q = td * Vector3::new(q.x, q.y, 1.0);
        let (x, y, u, v) = (p.x, p.y, q.x, q.y);
        let row0 = [x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y, -u];
        let row1 = [0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y, -v];
        for k in 0..9 {
            a[(2 * i, k)] = row0[k];
            a[(2 * i + 1, k)] = row1[k];
        }
    }
    let (h, [_, second]) = null_vector(&a)?;
    let largest = a.norm(); // >= the largest singular value; a safe scale for the ratio
    if second < UNIQUE_SOLUTION_RATIO * largest {
        return Err(Error::CalibrationInput {
            input: "homography points",
            message: "the points do not determine a unique homography (three or more of a \
                      minimal set on one line)"
                .into(),
        });
    }
    let hn = Matrix3::from_row_slice(h.as_slice());
    if hn.determinant().abs() < SINGULAR_HOMOGRAPHY_RATIO * hn.norm().powi(3) {
        return Err(Error::CalibrationInput {
            input: "homography points",
            message: "the fitted homography is singular (maps the plane onto a line)".into(),
        });
    }
    let td_inv = td.try_inverse().ok_or(Error::CalibrationInput {
        input: "image points",
        message: "normalisation is singular".into(),
    })?;
    let h = td_inv * hn * ts;
    Ok(Homography(h / h.norm()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Vec<Vector2<f64>> {
        (0..12)
            .map(|i| Vector2::new((i % 4) as f64 * 3.0, (i / 4) as f64 * 2.0 + 0.1 * i as f64))
            .collect()
    }

    #[test]
    fn recovers_a_homography_from_noisy_points() {
        let h = Homography(Matrix3::new(800.0, -30.0, 600.0, 10.0, 20.0, 700.0, 0.01, 0.4, 1.0));
        let src = grid();
        let dst: Vec<_> = src
            .iter()
            .enumerate()
            .map(|(i, p)| {
                h.apply(p).unwrap()
                    + Vector2::new(0.3 * (i % 3) as f64 - 0.3, 0.2 * (i % 2) as f64 - 0.1)
            })
            .collect();
        let fit = fit_homography(&src, &dst).unwrap();
        let rms = (src
            .iter()
            .zip(&dst)
            .map(|(p, q)| (fit.apply(p).unwrap() - q).norm_squared())
            .sum::<f64>()
            / src.len() as f64)
            .sqrt();
        assert!(rms < 0.5, "{rms}");
    }

    #[test]
    fn degenerate_input_is_an_error() {
        let line: Vec<_> = (0..6).map(|i| Vector2::new(i as f64, 2.0 * i as f64)).collect();
        let img = grid()[..6].to_vec();
        let e = fit_homography(&line, &img).unwrap_err();
        assert!(matches!(e, Error::CalibrationInput { input: "plane points", .. }), "{e}");
        assert!(e.to_string().contains("one line"), "{e}");
        let e = fit_homography(&grid()[..3], &grid()[..3]).unwrap_err();
        assert!(e.to_string().contains("at least 4"), "{e}");
        // Three of four on a line: not unique.
        let src = [
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(2.0, 0.0),
            Vector2::new(0.0, 1.0),
        ];
        let e = fit_homography(&src, &src).unwrap_err();
        assert!(matches!(e, Error::CalibrationInput { .. }), "{e}");
        let mut bad = grid();
        bad[2].x = f64::NAN;
        assert!(matches!(fit_homography(&bad, &grid()), Err(Error::NonFinite { .. })));
    }
}
