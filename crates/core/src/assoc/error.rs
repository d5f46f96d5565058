//! Error type shared by the gating and association routines.

use thiserror::Error;

/// Errors reported by [`crate::assoc`].
///
/// Only *invalid input* is an error. A pair that is gated out, a track left
/// without a measurement or an empty problem are ordinary outcomes and are
/// reported in the results, never through this type.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum AssocError {
    /// A probability argument was NaN or outside its admissible range
    /// (usually the open interval `(0, 1)`).
    #[error("invalid probability `{name}` = {value}: {expected}")]
    InvalidProbability {
        /// Name of the offending argument.
        name: &'static str,
        /// The value that was passed.
        value: f64,
        /// Human-readable description of the admissible range.
        expected: &'static str,
    },
    /// A chi-square distribution was requested with zero degrees of freedom.
    #[error("degrees of freedom must be at least 1, got {0}")]
    InvalidDof(usize),
    /// A scalar parameter (not a probability) was NaN or out of range.
    #[error("invalid parameter `{name}` = {value}: {expected}")]
    InvalidParameter {
        /// Name of the offending argument.
        name: &'static str,
        /// The value that was passed.
        value: f64,
        /// Human-readable description of the admissible range.
        expected: &'static str,
    },
    /// A matrix entry was NaN (or otherwise not admissible, e.g. `-inf` in a
    /// cost matrix or a negative likelihood).
    #[error("invalid matrix entry at (row {row}, col {col}): {value}")]
    InvalidEntry {
        /// Row (track) index of the entry.
        row: usize,
        /// Column (measurement) index of the entry.
        col: usize,
        /// The value found there.
        value: f64,
    },
    /// Two inputs that must have the same shape did not.
    #[error("shape mismatch: expected {expected_rows}x{expected_cols}, got {rows}x{cols}")]
    ShapeMismatch {
        /// Expected number of rows.
        expected_rows: usize,
        /// Expected number of columns.
        expected_cols: usize,
        /// Actual number of rows.
        rows: usize,
        /// Actual number of columns.
        cols: usize,
    },
    /// The length of a flat data buffer does not equal `rows * cols`
    /// (or `rows * cols` overflows `usize`).
    #[error("data length {len} does not match a {rows}x{cols} matrix")]
    LengthMismatch {
        /// Requested number of rows.
        rows: usize,
        /// Requested number of columns.
        cols: usize,
        /// Length of the buffer that was passed.
        len: usize,
    },
    /// An index was out of bounds.
    #[error("index (row {row}, col {col}) out of bounds for a {rows}x{cols} matrix")]
    OutOfBounds {
        /// Requested row.
        row: usize,
        /// Requested column.
        col: usize,
        /// Number of rows of the matrix.
        rows: usize,
        /// Number of columns of the matrix.
        cols: usize,
    },
}
