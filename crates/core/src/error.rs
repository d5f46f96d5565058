//! The error type of the estimation core.

/// What went wrong inside a filter. A measurement rejected by a gate is *not* an error: gating
/// returns an outcome.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FilterError {
    /// A covariance (named by `what`) is not positive definite, so its Cholesky factor does not
    /// exist. Usually a sign of an inconsistent model or an overflowing filter.
    #[error("{what} is not positive definite")]
    NotPositiveDefinite {
        /// Which matrix: "innovation covariance S", "state covariance P", ...
        what: &'static str,
    },
    /// A covariance is not symmetric.
    #[error("{what} is not symmetric")]
    NotSymmetric {
        /// Which matrix.
        what: &'static str,
    },
    /// NaN or infinity in an input or a result.
    #[error("{what} is not finite (NaN or infinity)")]
    NonFinite {
        /// Which quantity: "measurement", "state mean", "time step", ...
        what: &'static str,
    },
    /// A time step that is negative or not finite.
    #[error("time step {dt_s} s is negative or not finite")]
    BadTimeStep {
        /// The offending step, seconds.
        dt_s: f64,
    },
    /// Invalid filter parameters (e.g. UKF alpha <= 0).
    #[error("invalid filter parameter: {0}")]
    BadParameter(&'static str),
}
