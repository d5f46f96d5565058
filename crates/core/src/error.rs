//! The error type of the estimation core: one [`Error`] enum for the whole crate.
//!
//! Only *invalid input* and *numerical failure* are errors. A measurement rejected by a gate is
//! *not* an error: gating returns an outcome. Likewise a pair that is gated out, a track left
//! without a measurement or an empty association problem are ordinary outcomes and are reported
//! in the results (and a gated-out localizer measurement is counted in its statistics), never
//! through this type.
//!
//! The variants come in groups, by the part of the crate that reports them:
//!
//! - filters and Gaussians ([`crate::filter`], [`crate::gaussian`]): [`Error::NotPositiveDefinite`],
//!   [`Error::NotSymmetric`], [`Error::NonFinite`], [`Error::BadTimeStep`],
//!   [`Error::BadParameter`];
//! - cameras ([`crate::models::camera`]): [`Error::Projection`];
//! - calibration ([`crate::calib`]): [`Error::CalibrationInput`], [`Error::NotConverged`]
//!   (and [`Error::NonFinite`] for NaN inputs);
//! - geodesy ([`crate::geo`]): [`Error::Latitude`], [`Error::Longitude`], [`Error::Height`];
//! - gating and association ([`crate::assoc`]): [`Error::InvalidProbability`],
//!   [`Error::InvalidDof`], [`Error::InvalidParameter`], [`Error::InvalidEntry`],
//!   [`Error::ShapeMismatch`], [`Error::LengthMismatch`], [`Error::OutOfBounds`];
//! - configuration ([`crate::config`]): [`Error::ConfigParse`], [`Error::Config`];
//! - the passive localizer ([`crate::passive`]): [`Error::Config`], [`Error::EmptyMap`],
//!   [`Error::Prior`];
//! - the multi-target tracker ([`crate::track`]): [`Error::Scan`].

/// What went wrong inside the estimation core. A measurement rejected by a gate is *not* an
/// error: gating returns an outcome.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    // Filters and Gaussians.
    /// A covariance (named by `what`) is not positive definite, so its Cholesky factor does not
    /// exist. Usually a sign of an inconsistent model or an overflowing filter.
    #[error("{what} is not positive definite")]
    NotPositiveDefinite {
        /// Which matrix: "innovation covariance S", "state covariance P", ...
        what: &'static str,
    },
    /// A covariance is not symmetric, so it is not a valid covariance (usually built by hand
    /// with a typo, or accumulated round-off).
    #[error("{what} is not symmetric")]
    NotSymmetric {
        /// Which matrix.
        what: &'static str,
    },
    /// NaN or infinity in an input or a result, so no finite estimate can be produced.
    #[error("{what} is not finite (NaN or infinity)")]
    NonFinite {
        /// Which quantity: "measurement", "state mean", "time step", ...
        what: &'static str,
    },
    /// A time step that is negative or not finite: a filter only predicts forward in time.
    #[error("time step {dt_s} s is negative or not finite")]
    BadTimeStep {
        /// The offending step, seconds.
        dt_s: f64,
    },
    /// Invalid filter parameters (e.g. UKF alpha <= 0); the message names the rule broken.
    #[error("invalid filter parameter: {0}")]
    BadParameter(&'static str),

    // Cameras.
    /// A pixel or point that the camera model cannot map: behind the camera, a ray that does
    /// not meet the road plane in front of the camera, or an undistortion that does not
    /// converge (a pixel far outside the distortion model's valid region).
    #[error("camera model: {what}")]
    Projection {
        /// What failed, in words.
        what: &'static str,
    },

    // Calibration.
    /// Calibration input that cannot determine the estimate: too few points or views, collinear
    /// control points, a degenerate homography or view. `input` names the input, `message`
    /// says what is wrong with it.
    #[error("calibration input {input}: {message}")]
    CalibrationInput {
        /// Which input: "control points", "view 3", "radar pairs", ...
        input: &'static str,
        /// What is wrong, in words (with the offending counts or indices).
        message: String,
    },
    /// A calibration solver that did not converge to a usable estimate.
    #[error("{what} did not converge: {message}")]
    NotConverged {
        /// Which solver: "radar calibration", "PnP refinement", ...
        what: &'static str,
        /// Why (iterations used, final cost, ...).
        message: String,
    },

    // Geodesy.
    /// Latitude outside [-90, 90] degrees or not finite, so it names no point on the ellipsoid.
    #[error("latitude {0} deg is outside [-90, 90] or not finite")]
    Latitude(f64),
    /// Longitude outside [-180, 180] degrees or not finite, so it names no point on the
    /// ellipsoid.
    #[error("longitude {0} deg is outside [-180, 180] or not finite")]
    Longitude(f64),
    /// Height not finite, so it names no point above the ellipsoid.
    #[error("height {0} m is not finite")]
    Height(f64),

    // Gating and association.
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
    /// A chi-square distribution was requested with zero degrees of freedom (or a number of
    /// degrees of freedom that overflows).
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

    // Configuration files (crate::config) and the passive localizer.
    /// A config file that is not valid TOML or does not match the expected keys and types
    /// (unknown key, wrong type): the parser's message, with line and column.
    #[error("config: {0}")]
    ConfigParse(String),
    /// A configuration value that fails validation: which key and why.
    #[error("config key `{key}`: {message}")]
    Config {
        /// Dotted key path, e.g. `radar.range_sigma_m`.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The sign map holds no signs, so the localizer has nothing to localize against.
    #[error("the sign map holds no signs: nothing to localize against")]
    EmptyMap,
    /// A tracker scan whose detection `index` does not belong to it (another stamp or sensor).
    #[error("scan detection {index}: {message}")]
    Scan {
        /// Index of the detection in the scan.
        index: usize,
        /// What is wrong.
        message: &'static str,
    },
    /// The prior is not a valid Gaussian; the inner error says why (e.g. a covariance that is
    /// not positive definite).
    #[error("prior: {0}")]
    Prior(Box<Error>),
}
