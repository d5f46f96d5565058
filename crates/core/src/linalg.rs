//! Small fixed-size Cholesky factorisation with fully unrollable loops.
//!
//! nalgebra's generic `Cholesky` works for any size but its triangular solves are not inlined
//! for tiny matrices; the innovation covariance S of a filter update is 1x1 to 6x6, and this
//! factorisation keeps a Kalman step allocation-free and a few times faster. It is checked
//! against nalgebra's in the tests below.

use nalgebra::{SMatrix, SVector};

/// A column vector of `N` f64s (nalgebra `SVector`).
pub type Vector<const N: usize> = SVector<f64, N>;
/// An `R` x `C` f64 matrix (nalgebra `SMatrix`).
pub type Matrix<const R: usize, const C: usize> = SMatrix<f64, R, C>;

/// The lower-triangular Cholesky factor `L` of a symmetric positive-definite `A = L L^T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chol<const M: usize> {
    l: Matrix<M, M>,
    /// 1 / L_ii.
    inv_diag: [f64; M],
}

impl<const M: usize> Chol<M> {
    /// Factorises `a` (only its lower triangle is read); `None` when `a` is not positive
    /// definite (or holds NaN).
    ///
    /// ```
    /// use infraloc_core::linalg::Chol;
    /// use infraloc_core::linalg::{Matrix, Vector};
    /// let a = Matrix::<2, 2>::new(4.0, 2.0, 2.0, 3.0);
    /// let x = Chol::new(&a).unwrap().solve_vec(&Vector::<2>::new(2.0, 1.0));
    /// assert!((a * x - Vector::<2>::new(2.0, 1.0)).norm() < 1e-12);
    /// assert!(Chol::new(&-a).is_none());
    /// ```
    #[inline]
    pub fn new(a: &Matrix<M, M>) -> Option<Self> {
        let mut l = Matrix::<M, M>::zeros();
        let mut inv_diag = [0.0; M];
        for j in 0..M {
            let mut d = a[(j, j)];
            for k in 0..j {
                d -= l[(j, k)] * l[(j, k)];
            }
            if d.is_nan() || d <= 0.0 || !d.is_finite() {
                return None;
            }
            let ljj = d.sqrt();
            l[(j, j)] = ljj;
            inv_diag[j] = 1.0 / ljj;
            for i in (j + 1)..M {
                let mut s = a[(i, j)];
                for k in 0..j {
                    s -= l[(i, k)] * l[(j, k)];
                }
                l[(i, j)] = s * inv_diag[j];
            }
        }
        Some(Self { l, inv_diag })
    }

    /// The factor L.
    pub fn l(&self) -> &Matrix<M, M> {
        &self.l
    }

    /// Solves `A x = b` for a vector.
    #[inline]
    pub fn solve_vec(&self, b: &Vector<M>) -> Vector<M> {
        let mut x = *b;
        self.solve_in_place(&mut x);
        x
    }

    /// Solves `A X = B` column by column.
    #[inline]
    pub fn solve<const C: usize>(&self, b: &Matrix<M, C>) -> Matrix<M, C> {
        let mut x = *b;
        for c in 0..C {
            let mut col: Vector<M> = x.column(c).into_owned();
            self.solve_in_place(&mut col);
            x.set_column(c, &col);
        }
        x
    }

    #[inline]
    fn solve_in_place(&self, x: &mut Vector<M>) {
        // Forward: L y = b.
        for i in 0..M {
            let mut s = x[i];
            for k in 0..i {
                s -= self.l[(i, k)] * x[k];
            }
            x[i] = s * self.inv_diag[i];
        }
        // Backward: L^T x = y.
        for i in (0..M).rev() {
            let mut s = x[i];
            for k in (i + 1)..M {
                s -= self.l[(k, i)] * x[k];
            }
            x[i] = s * self.inv_diag[i];
        }
    }

    /// `b^T A^-1 b` (a squared Mahalanobis distance).
    #[inline]
    pub fn mahalanobis2(&self, b: &Vector<M>) -> f64 {
        // ||L^-1 b||^2.
        let mut y = *b;
        let mut acc = 0.0;
        for i in 0..M {
            let mut s = y[i];
            for k in 0..i {
                s -= self.l[(i, k)] * y[k];
            }
            y[i] = s * self.inv_diag[i];
            acc += y[i] * y[i];
        }
        acc
    }

    /// ln det A = 2 sum ln L_ii.
    pub fn ln_det(&self) -> f64 {
        (0..M).map(|i| 2.0 * self.l[(i, i)].ln()).sum()
    }
}

/// `a * b` for small fixed sizes with loops LLVM unrolls and vectorises (nalgebra's generic
/// product is not inlined for these sizes). Column-major: `c[:, j] = sum_k a[:, k] b[k, j]`.
///
/// ```
/// use infraloc_core::linalg::mul;
/// use infraloc_core::linalg::Matrix;
/// let a = Matrix::<2, 3>::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0);
/// let b = Matrix::<3, 2>::new(1.0, 0.0, 0.0, 1.0, 1.0, 1.0);
/// assert_eq!(mul(&a, &b), a * b);
/// ```
#[inline(always)]
pub fn mul<const R: usize, const K: usize, const C: usize>(
    a: &Matrix<R, K>,
    b: &Matrix<K, C>,
) -> Matrix<R, C> {
    // Column-major storage: `as_slice()[i + k * R]` is `a[(i, k)]`. Plain array indexing with
    // constant bounds lets LLVM drop the checks and vectorise the inner loop.
    let (a, b) = (a.as_slice(), b.as_slice());
    let mut c = Matrix::<R, C>::zeros();
    let cs = c.as_mut_slice();
    for j in 0..C {
        for k in 0..K {
            let bkj = b[k + j * K];
            for i in 0..R {
                cs[i + j * R] += a[i + k * R] * bkj;
            }
        }
    }
    c
}

/// `a * b^T` (see [`mul`]).
#[inline(always)]
pub fn mul_t<const R: usize, const K: usize, const C: usize>(
    a: &Matrix<R, K>,
    b: &Matrix<C, K>,
) -> Matrix<R, C> {
    mul(a, &b.transpose())
}

/// `a * b * a^T`, the congruence every covariance propagation uses.
#[inline(always)]
pub fn sandwich<const R: usize, const K: usize>(
    a: &Matrix<R, K>,
    b: &Matrix<K, K>,
) -> Matrix<R, R> {
    mul_t(&mul(a, b), a)
}

/// `a * v`.
#[inline(always)]
pub fn mul_vec<const R: usize, const K: usize>(a: &Matrix<R, K>, v: &Vector<K>) -> Vector<R> {
    let mut c = Vector::<R>::zeros();
    for k in 0..K {
        for i in 0..R {
            c[i] += a[(i, k)] * v[k];
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn matches_nalgebra(entries in prop::array::uniform16(-3.0f64..3.0), b in prop::array::uniform4(-5.0f64..5.0)) {
            let g = Matrix::<4, 4>::from_column_slice(&entries);
            let a = g * g.transpose() + Matrix::<4, 4>::identity() * 0.1;
            let ours = Chol::new(&a).unwrap();
            let theirs = a.cholesky().unwrap();
            let bv = Vector::<4>::from(b);
            prop_assert!((ours.solve_vec(&bv) - theirs.solve(&bv)).amax() < 1e-9 * (1.0 + theirs.solve(&bv).amax()));
            prop_assert!((ours.l() - theirs.l()).amax() < 1e-9);
            prop_assert!((ours.mahalanobis2(&bv) - bv.dot(&theirs.solve(&bv))).abs() < 1e-8 * (1.0 + bv.dot(&theirs.solve(&bv))));
            let bm = Matrix::<4, 2>::from_fn(|i, j| b[i] * (j as f64 + 1.0));
            prop_assert!((ours.solve(&bm) - theirs.solve(&bm)).amax() < 1e-8 * (1.0 + theirs.solve(&bm).amax()));
        }
    }

    #[test]
    fn rejects_indefinite_and_nan() {
        assert!(Chol::new(&Matrix::<2, 2>::new(1.0, 2.0, 2.0, 1.0)).is_none());
        assert!(Chol::new(&Matrix::<1, 1>::new(f64::NAN)).is_none());
    }
}
