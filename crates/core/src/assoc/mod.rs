//! Gating and data association.
//!
//! Everything here works on a dense [`CostMatrix`] whose entry `(i, j)` is a
//! cost (usually the squared Mahalanobis distance `d²`) of pairing track `i`
//! (row) with measurement `j` (column). `f64::INFINITY` marks an infeasible,
//! *gated-out* pair; gating is an outcome, never an error. Errors
//! ([`Error`]) are reserved for invalid input: NaN entries, shape
//! mismatches, invalid probabilities.
//!
//! * [`chi2`]: chi-square CDF/quantile, [`Gate`], NEES consistency bands.
//! * [`nn`]: nearest-neighbour baselines ([`nearest_neighbour`],
//!   [`greedy_nearest_neighbour`]).
//! * [`gnn`]: optimal one-to-one global nearest neighbour ([`gnn_assign`],
//!   reusable [`Assigner`]) with a rectangular shortest-augmenting-path
//!   (Jonker–Volgenant style) solver that may leave rows/columns unassigned.
//! * [`jpda`]: joint probabilistic data association marginals ([`Jpda`]),
//!   exact per cluster, loopy belief propagation for large clusters.
//! * [`bench_support`]: deterministic random problem generators for
//!   benchmarks.
//!
//! # Example
//! ```rust
//! use infraloc_core::assoc::{CostMatrix, Gate, gnn_assign};
//!
//! let gate = Gate::new(2, 0.99)?;
//! // d² for 2 tracks x 3 measurements; +inf = outside the gate.
//! let mut d2 = CostMatrix::from_row_slice(2, 3, &[
//!     1.0, 4.0, f64::INFINITY,
//!     2.0, 30.0, 0.5,
//! ])?;
//! d2.apply_gate(&gate); // 30.0 > 9.21 becomes +inf
//! // Leaving a track or a measurement unassigned costs γ/2, so any gated
//! // pair is worth assigning.
//! let a = gnn_assign(&d2, gate.threshold() / 2.0)?;
//! assert_eq!(a.row_to_col, vec![Some(0), Some(2)]);
//! # Ok::<(), infraloc_core::Error>(())
//! ```

pub mod bench_support;
pub mod chi2;
pub mod gnn;
pub mod jpda;
pub mod nn;

pub use chi2::{Gate, chi2_cdf, chi2_quantile, chi2_sf, nees_mean_band};
pub use gnn::{Assigner, Assignment, gnn_assign};
pub use jpda::{Jpda, JpdaCluster, JpdaMethod, JpdaOptions, JpdaParams, JpdaResult, LnDetS};
pub use nn::{greedy_nearest_neighbour, nearest_neighbour, nearest_track_per_measurement};

use crate::error::Error;

/// Dense, row-major matrix of association costs: rows are tracks, columns
/// are measurements.
///
/// Invariant (checked by every constructor and setter): no entry is NaN or
/// `-∞`. `+∞` means "infeasible / gated out". Entries are usually squared
/// Mahalanobis distances (dimensionless), but any additive cost works for
/// [`gnn_assign`]; [`Jpda`] reuses the type for likelihoods.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::CostMatrix;
/// let c = CostMatrix::from_fn(2, 3, |i, j| (i + j) as f64)?;
/// assert_eq!((c.rows(), c.cols()), (2, 3));
/// assert_eq!(c.get(1, 2), Some(3.0));
/// assert_eq!(c[(1, 2)], 3.0);
/// # Ok::<(), infraloc_core::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CostMatrix {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

fn check_entry(row: usize, col: usize, value: f64) -> Result<(), Error> {
    if value.is_nan() || value == f64::NEG_INFINITY {
        Err(Error::InvalidEntry { row, col, value })
    } else {
        Ok(())
    }
}

impl CostMatrix {
    /// Builds a matrix from a row-major buffer of length `rows * cols`.
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] if `data.len() != rows * cols`;
    /// [`Error::InvalidEntry`] for NaN or `-∞` entries.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::CostMatrix;
    /// let c = CostMatrix::new(1, 2, vec![0.5, f64::INFINITY])?;
    /// assert!(!c.is_feasible(0, 1));
    /// assert!(CostMatrix::new(1, 2, vec![f64::NAN, 0.0]).is_err());
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn new(rows: usize, cols: usize, data: Vec<f64>) -> Result<Self, Error> {
        let len = data.len();
        if rows.checked_mul(cols) != Some(len) {
            return Err(Error::LengthMismatch { rows, cols, len });
        }
        if let Some(k) = data.iter().position(|v| v.is_nan() || *v == f64::NEG_INFINITY) {
            // `cols > 0` because the buffer is non-empty.
            return Err(Error::InvalidEntry {
                row: k / cols.max(1),
                col: k % cols.max(1),
                value: data[k],
            });
        }
        Ok(Self { rows, cols, data })
    }

    /// Builds a matrix by copying a row-major slice.
    ///
    /// # Errors
    /// As [`CostMatrix::new`].
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::CostMatrix;
    /// let c = CostMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, 4.0])?;
    /// assert_eq!(c.row(1), &[3.0, 4.0]);
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn from_row_slice(rows: usize, cols: usize, data: &[f64]) -> Result<Self, Error> {
        Self::new(rows, cols, data.to_vec())
    }

    /// Builds a `rows x cols` matrix with every entry equal to `value`
    /// (e.g. `f64::INFINITY` for "everything gated out").
    ///
    /// # Errors
    /// [`Error::LengthMismatch`] if `rows * cols` overflows;
    /// [`Error::InvalidEntry`] if `value` is NaN or `-∞`.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::CostMatrix;
    /// let c = CostMatrix::filled(3, 0, 1.0)?;
    /// assert!(c.is_empty());
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn filled(rows: usize, cols: usize, value: f64) -> Result<Self, Error> {
        let len = rows.checked_mul(cols).ok_or(Error::LengthMismatch { rows, cols, len: 0 })?;
        if len > 0 {
            check_entry(0, 0, value)?;
        }
        Ok(Self { rows, cols, data: vec![value; len] })
    }

    /// Builds a matrix from `f(row, col)`.
    ///
    /// # Errors
    /// As [`CostMatrix::new`].
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::CostMatrix;
    /// // Squared distance between 1-D track and measurement positions (σ = 1).
    /// let tracks = [0.0_f64, 10.0];
    /// let meas = [0.5, 9.0, 20.0];
    /// let c = CostMatrix::from_fn(2, 3, |i, j| (tracks[i] - meas[j]).powi(2))?;
    /// assert_eq!(c[(1, 1)], 1.0);
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn from_fn(
        rows: usize,
        cols: usize,
        mut f: impl FnMut(usize, usize) -> f64,
    ) -> Result<Self, Error> {
        let len = rows.checked_mul(cols).ok_or(Error::LengthMismatch { rows, cols, len: 0 })?;
        let mut data = Vec::with_capacity(len);
        for i in 0..rows {
            for j in 0..cols {
                let v = f(i, j);
                check_entry(i, j, v)?;
                data.push(v);
            }
        }
        Ok(Self { rows, cols, data })
    }

    /// Copies a `nalgebra::DMatrix` (rows = tracks, columns = measurements).
    ///
    /// # Errors
    /// [`Error::InvalidEntry`] for NaN or `-∞` entries.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::CostMatrix;
    /// use nalgebra::DMatrix;
    /// let m = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, 4.0]);
    /// let c = CostMatrix::from_dmatrix(&m)?;
    /// assert_eq!(c[(0, 1)], 2.0);
    /// assert_eq!(c.to_dmatrix(), m);
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn from_dmatrix(m: &nalgebra::DMatrix<f64>) -> Result<Self, Error> {
        Self::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
    }

    /// Copies the matrix into a `nalgebra::DMatrix`.
    pub fn to_dmatrix(&self) -> nalgebra::DMatrix<f64> {
        nalgebra::DMatrix::from_row_slice(self.rows, self.cols, &self.data)
    }

    /// Number of rows (tracks).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of columns (measurements).
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// `(rows, cols)`.
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    /// `true` if the matrix has no entries (zero rows or zero columns).
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Entry `(row, col)`, or `None` when out of bounds.
    pub fn get(&self, row: usize, col: usize) -> Option<f64> {
        if row < self.rows && col < self.cols {
            Some(self.data[row * self.cols + col])
        } else {
            None
        }
    }

    /// `true` if `(row, col)` is in bounds and finite (not gated out).
    pub fn is_feasible(&self, row: usize, col: usize) -> bool {
        self.get(row, col).is_some_and(f64::is_finite)
    }

    /// Sets entry `(row, col)`.
    ///
    /// # Errors
    /// [`Error::OutOfBounds`] for a bad index,
    /// [`Error::InvalidEntry`] for NaN or `-∞`.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::CostMatrix;
    /// let mut c = CostMatrix::filled(2, 2, 0.0)?;
    /// c.set(0, 1, f64::INFINITY)?;
    /// assert!(!c.is_feasible(0, 1));
    /// assert!(c.set(0, 0, f64::NAN).is_err());
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn set(&mut self, row: usize, col: usize, value: f64) -> Result<(), Error> {
        if row >= self.rows || col >= self.cols {
            return Err(Error::OutOfBounds { row, col, rows: self.rows, cols: self.cols });
        }
        check_entry(row, col, value)?;
        self.data[row * self.cols + col] = value;
        Ok(())
    }

    /// Row `row` as a slice of length `cols`.
    ///
    /// # Panics
    /// If `row >= rows` (like slice indexing).
    pub fn row(&self, row: usize) -> &[f64] {
        &self.data[row * self.cols..(row + 1) * self.cols]
    }

    /// The row-major data buffer.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// Consumes the matrix and returns its row-major buffer.
    pub fn into_vec(self) -> Vec<f64> {
        self.data
    }

    /// Replaces every entry the gate does not accept (`d² > γ`) by `+∞`.
    pub fn apply_gate(&mut self, gate: &Gate) {
        for v in &mut self.data {
            if !gate.accepts(*v) {
                *v = f64::INFINITY;
            }
        }
    }

    /// Number of finite (feasible) entries.
    pub fn feasible_count(&self) -> usize {
        self.data.iter().filter(|v| v.is_finite()).count()
    }

    /// Transposed copy (rows = measurements).
    pub fn transpose(&self) -> CostMatrix {
        let mut data = Vec::with_capacity(self.data.len());
        for j in 0..self.cols {
            for i in 0..self.rows {
                data.push(self.data[i * self.cols + j]);
            }
        }
        CostMatrix { rows: self.cols, cols: self.rows, data }
    }
}

impl std::ops::Index<(usize, usize)> for CostMatrix {
    type Output = f64;

    /// Entry `(row, col)`; panics when out of bounds (use
    /// [`CostMatrix::get`] for a checked access).
    fn index(&self, (row, col): (usize, usize)) -> &f64 {
        assert!(
            row < self.rows && col < self.cols,
            "CostMatrix index ({row}, {col}) out of bounds for {}x{}",
            self.rows,
            self.cols
        );
        &self.data[row * self.cols + col]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constructors_validate() {
        assert!(matches!(CostMatrix::new(2, 2, vec![0.0; 3]), Err(Error::LengthMismatch { .. })));
        assert!(matches!(
            CostMatrix::new(usize::MAX, 2, vec![]),
            Err(Error::LengthMismatch { .. })
        ));
        assert!(matches!(
            CostMatrix::from_fn(2, 2, |i, j| if i == 1 && j == 0 { f64::NAN } else { 0.0 }),
            Err(Error::InvalidEntry { row: 1, col: 0, .. })
        ));
        assert!(CostMatrix::filled(2, 2, f64::NEG_INFINITY).is_err());
        assert!(CostMatrix::filled(0, 2, f64::NAN).is_ok());
        let mut c = CostMatrix::filled(2, 3, 1.0).unwrap();
        assert!(matches!(c.set(2, 0, 1.0), Err(Error::OutOfBounds { .. })));
        assert_eq!(c.get(0, 3), None);
        c.set(1, 2, 5.0).unwrap();
        let t = c.transpose();
        assert_eq!(t.shape(), (3, 2));
        assert_eq!(t[(2, 1)], 5.0);
        assert_eq!(CostMatrix::from_dmatrix(&c.to_dmatrix()).unwrap(), c);
    }

    #[test]
    fn gate_application() {
        let gate = Gate::new(2, 0.99).unwrap();
        let mut c = CostMatrix::from_row_slice(1, 3, &[1.0, 9.21, 9.22]).unwrap();
        c.apply_gate(&gate);
        assert_eq!(c.as_slice(), &[1.0, 9.21, f64::INFINITY]);
        assert_eq!(c.feasible_count(), 2);
    }
}
