//! Small geometric helpers the calibration solvers share: the skew matrix, the nearest
//! rotation, rotation vectors, the null vector of a design matrix, plane fits, and the seeded
//! sampler that RANSAC draws from.

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

use crate::error::Error;

/// SVD iteration cap (nalgebra's `try_new`); the small design matrices here converge in tens.
const SVD_MAX_ITERATIONS: usize = 1000;

/// `[v]x`: the matrix of the cross product `v x .`.
pub(crate) fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The rotation nearest a 3x3 matrix in the Frobenius norm (`U V^T` of its SVD, the sign of the
/// last singular direction flipped if needed so that the determinant is +1).
pub(crate) fn nearest_rotation(m: &Matrix3<f64>) -> Result<Matrix3<f64>, Error> {
    // nalgebra's sorted SVD panics on NaN.
    if m.iter().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite { what: "matrix to orthonormalise" });
    }
    let svd =
        m.try_svd(true, true, f64::EPSILON, SVD_MAX_ITERATIONS).ok_or(Error::NotConverged {
            what: "nearest rotation (SVD)",
            message: "the SVD did not converge".into(),
        })?;
    let (u, vt) = (svd.u.unwrap_or_default(), svd.v_t.unwrap_or_default());
    let mut d = Matrix3::identity();
    if (u * vt).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    Ok(u * d * vt)
}

/// The rotation vector (axis times angle, rad) of a rotation matrix.
pub(crate) fn rotation_vector(r: &Matrix3<f64>) -> Vector3<f64> {
    Rotation3::from_matrix_unchecked(*r).scaled_axis()
}

/// The rotation matrix of a rotation vector (Rodrigues).
pub(crate) fn rotation_matrix(w: &Vector3<f64>) -> Matrix3<f64> {
    *Rotation3::new(*w).matrix()
}

/// The unit vector `x` minimising `|A x|` and the two smallest singular values of `A`
/// (ascending), for DLT problems. `A` is padded with zero rows to at least square, so that the
/// null space of a minimal problem is in the decomposition.
pub(crate) fn null_vector(a: &DMatrix<f64>) -> Result<(DVector<f64>, [f64; 2]), Error> {
    let n = a.ncols();
    if a.iter().any(|v| !v.is_finite()) {
        return Err(Error::NonFinite { what: "DLT design matrix" });
    }
    let padded = if a.nrows() < n {
        let mut p = DMatrix::zeros(n, n);
        p.view_mut((0, 0), (a.nrows(), n)).copy_from(a);
        p
    } else {
        a.clone()
    };
    let svd = padded.try_svd(false, true, f64::EPSILON, SVD_MAX_ITERATIONS).ok_or(
        Error::NotConverged { what: "DLT (SVD)", message: "the SVD did not converge".into() },
    )?;
    let vt = svd.v_t.unwrap_or_default();
    let s = &svd.singular_values;
    Ok((vt.row(n - 1).transpose(), [s[n - 1], s[n - 2]]))
}

/// The best-fit plane through 3-D points: centroid, the orthonormal basis `[u1 u2 n]` (columns;
/// `u1`, `u2` in the plane, `n` its normal) and the singular values of the centred points
/// (descending: spread along `u1`, `u2`, off the plane).
pub(crate) fn fit_plane(points: &[Vector3<f64>]) -> PlaneFit {
    let centroid = points.iter().sum::<Vector3<f64>>() / points.len().max(1) as f64;
    let scatter = points.iter().fold(Matrix3::zeros(), |acc, p| {
        let d = p - centroid;
        acc + d * d.transpose()
    });
    let eig = scatter.symmetric_eigen();
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let u1: Vector3<f64> = eig.eigenvectors.column(order[0]).into();
    let u2: Vector3<f64> = eig.eigenvectors.column(order[1]).into();
    let normal = u1.cross(&u2);
    let spread = order.map(|k| eig.eigenvalues[k].max(0.0).sqrt());
    PlaneFit { centroid, basis: Matrix3::from_columns(&[u1, u2, normal]), spread }
}

/// A plane fitted to points ([`fit_plane`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PlaneFit {
    /// Mean of the points.
    pub centroid: Vector3<f64>,
    /// Columns `u1, u2` (in the plane) and the normal.
    pub basis: Matrix3<f64>,
    /// RMS-like spread along `u1`, `u2` and the normal (square roots of the scatter's
    /// eigenvalues, descending).
    pub spread: [f64; 3],
}

/// A small deterministic generator (SplitMix64, Steele et al. 2014) for RANSAC's samples: the
/// same seed draws the same samples on every platform.
#[derive(Debug, Clone)]
pub(crate) struct SplitMix64(u64);

impl SplitMix64 {
    pub(crate) fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A uniform index below `n` (> 0), by rejection (no modulo bias).
    pub(crate) fn below(&mut self, n: usize) -> usize {
        let n = n as u64;
        let zone = u64::MAX - u64::MAX % n;
        loop {
            let v = self.next_u64();
            if v < zone {
                return (v % n) as usize;
            }
        }
    }

    /// `K` distinct indices below `n` (`n >= K`).
    pub(crate) fn sample<const K: usize>(&mut self, n: usize) -> [usize; K] {
        let mut out = [0usize; K];
        let mut k = 0;
        while k < K {
            let i = self.below(n);
            if !out[..k].contains(&i) {
                out[k] = i;
                k += 1;
            }
        }
        out
    }
}

/// RANSAC's adaptive iteration count: the draws needed to pick at least one all-inlier sample of
/// `sample_size` with probability `confidence` when a fraction `inlier_ratio` are inliers,
/// capped at `max_iterations`.
pub(crate) fn ransac_iterations(
    confidence: f64,
    inlier_ratio: f64,
    sample_size: i32,
    max_iterations: usize,
) -> usize {
    let all_inliers = inlier_ratio.clamp(0.0, 1.0).powi(sample_size);
    if all_inliers >= 1.0 {
        return 1;
    }
    if all_inliers <= 0.0 {
        return max_iterations;
    }
    let n = (1.0 - confidence).ln() / (1.0 - all_inliers).ln();
    if n.is_finite() { (n.ceil() as usize).clamp(1, max_iterations) } else { max_iterations }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_helpers_round_trip() {
        let w = Vector3::new(0.3, -1.1, 2.0);
        let r = rotation_matrix(&w);
        assert!((rotation_vector(&r) - w).norm() < 1e-12);
        let noisy = r + Matrix3::from_element(1e-3);
        let back = nearest_rotation(&noisy).unwrap();
        assert!((back.transpose() * back - Matrix3::identity()).norm() < 1e-12);
        assert!((back.determinant() - 1.0).abs() < 1e-12 && (back - r).norm() < 1e-2);
        let nan = Matrix3::from_element(f64::NAN);
        assert!(matches!(nearest_rotation(&nan), Err(Error::NonFinite { .. })));
        let v = Vector3::new(1.0, 2.0, 3.0);
        assert!((skew(&w) * v - w.cross(&v)).norm() < 1e-15);
    }

    #[test]
    fn the_sampler_is_deterministic_and_distinct() {
        let mut a = SplitMix64::new(7);
        let mut b = SplitMix64::new(7);
        for _ in 0..100 {
            let s: [usize; 4] = a.sample(5);
            assert_eq!(s, b.sample::<4>(5));
            assert!(s.iter().all(|&i| i < 5) && (0..4).all(|i| !s[i + 1..].contains(&s[i])));
        }
        assert_eq!(ransac_iterations(0.99, 0.5, 4, 10_000), 72);
        assert_eq!(ransac_iterations(0.99, 1.0, 4, 10_000), 1);
        assert_eq!(ransac_iterations(0.99, 0.0, 4, 500), 500);
    }
}
