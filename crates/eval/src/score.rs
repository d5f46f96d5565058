//! **The** evaluation of an estimate stream against a reference trajectory.
//!
//! [`score`] takes position estimates (time, ENU position, its covariance when known), the
//! reference (ground truth, or a real drive's fused pose; interpolated at each estimate's time
//! by [`interpolate_truth`]) and the scoring window, and returns every compared sample's errors
//! along / across the reference heading, its horizontal error and NEES, with the statistics of
//! the window ([`ErrorStats`]: RMSE, maxima, mean NEES; [`HorizontalStats`]). `infraloc eval`,
//! the passive experiments, the real drive and its u-blox comparison all score through it.
//!
//! With the estimates' integrity (status, protection level), it also reports the availability
//! and the misleading-information rate ([`IntegrityStats`]).
//!
//! Errors are `estimate - reference`: longitudinal along the reference heading, lateral to its
//! left ([`infraloc_core::metrics::long_lat_error`]).

use infraloc_core::frames::{Enu, Point2};
use infraloc_core::linalg::{Matrix, Vector};
use infraloc_core::metrics::{
    ErrorAccumulator, ErrorStats, HorizontalStats, SampleError, interpolate_truth,
};
use infraloc_core::models::bicycle::{X, Y};
use infraloc_core::passive::PoseEstimate;
use infraloc_core::passive::integrity::{Integrity, Status};
use infraloc_core::stream::TruthState;
use infraloc_core::time::Timestamp;

/// One position estimate to score.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionSample {
    /// Time of the estimate.
    pub stamp: Timestamp,
    /// Estimated position (ENU, m).
    pub position: Point2<Enu>,
    /// Its 2x2 covariance, m^2 (`None`: a fix without one; it is scored without NEES).
    pub cov: Option<Matrix<2, 2>>,
    /// Its status and protection level (`None`: a source that reports none).
    pub integrity: Option<Integrity>,
}

impl From<&PoseEstimate> for PositionSample {
    fn from(e: &PoseEstimate) -> Self {
        Self {
            stamp: e.stamp,
            position: Point2::new(e.state.mean[X], e.state.mean[Y]),
            cov: Some(e.state.cov.fixed_view::<2, 2>(X, X).into_owned()),
            integrity: Some(Integrity { status: e.status, hpl_m: e.hpl_m }),
        }
    }
}

/// The scored samples: the estimates inside the window that have a reference to compare with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoredSample {
    /// Time of the estimate.
    pub stamp: Timestamp,
    /// Longitudinal, lateral and horizontal errors and the NEES.
    pub error: SampleError,
    /// The estimate's own sigma along and across the reference heading, m (with a covariance).
    pub sigma_long_lat_m: Option<(f64, f64)>,
    /// The estimate's status and protection level, if it has them.
    pub integrity: Option<Integrity>,
}

/// Availability and misleading information over the scored samples that carry a status.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct IntegrityStats {
    /// Scored samples with a status and protection level.
    pub integrity_epochs: usize,
    /// Of those, the samples whose status is `tracking`.
    pub tracking_epochs: usize,
    /// `tracking_epochs / integrity_epochs` (`None` without any).
    pub availability: Option<f64>,
    /// Samples `tracking` whose true horizontal error exceeds their protection level.
    pub misleading_epochs: usize,
    /// `misleading_epochs / integrity_epochs` (`None` without any).
    pub misleading_information_rate: Option<f64>,
    /// The largest horizontal error / protection level while `tracking`.
    pub max_error_over_hpl: Option<f64>,
}

impl IntegrityStats {
    fn add(&mut self, horizontal_m: f64, i: &Integrity) {
        self.integrity_epochs += 1;
        if i.status != Status::Tracking {
            return;
        }
        self.tracking_epochs += 1;
        if horizontal_m > i.hpl_m {
            self.misleading_epochs += 1;
        }
        let ratio = horizontal_m / i.hpl_m;
        if ratio.is_finite() {
            self.max_error_over_hpl = Some(self.max_error_over_hpl.map_or(ratio, |m| m.max(ratio)));
        }
    }

    fn finish(mut self) -> Self {
        let n = self.integrity_epochs as f64;
        if self.integrity_epochs > 0 {
            self.availability = Some(self.tracking_epochs as f64 / n);
            self.misleading_information_rate = Some(self.misleading_epochs as f64 / n);
        }
        self
    }
}

/// Everything [`score`] measured.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Score {
    /// Each compared sample, in input order.
    pub samples: Vec<ScoredSample>,
    /// RMSE along / across the heading, maxima, mean NEES and its band.
    pub stats: ErrorStats,
    /// RMS, largest and last horizontal error.
    pub horizontal: HorizontalStats,
    /// Availability and misleading-information rate.
    pub integrity: IntegrityStats,
}

impl Score {
    /// The NEES of each sample that has one, in time order (the input of
    /// [`infraloc_core::metrics::monte_carlo_nees`]).
    pub fn nees_series(&self) -> Vec<f64> {
        self.samples.iter().filter_map(|s| s.error.nees).collect()
    }

    /// `(s since t0, horizontal error m)` of each sample (for plots).
    pub fn horizontal_series(&self, t0: Timestamp) -> Vec<(f64, f64)> {
        self.samples.iter().map(|s| (s.stamp.secs_since(t0), s.error.horizontal_m)).collect()
    }
}

/// Sigma of a 2x2 ENU covariance along and across the heading `yaw_rad`, m.
pub fn sigma_along_across(cov: &Matrix<2, 2>, yaw_rad: f64) -> (f64, f64) {
    let (s, c) = yaw_rad.sin_cos();
    let along = Vector::<2>::new(c, s);
    let across = Vector::<2>::new(-s, c);
    let v = |e: &Vector<2>| (e.transpose() * cov * e)[(0, 0)].max(0.0).sqrt();
    (v(&along), v(&across))
}

/// Scores `estimates` against `reference` (sorted by time) from `start` on (estimates stamped
/// at or after it; all of them for `None`). Estimates outside the reference's time span are
/// skipped.
///
/// ```
/// use infraloc_core::frames::Point2;
/// use infraloc_core::linalg::Matrix;
/// use infraloc_core::stream::TruthState;
/// use infraloc_core::time::Timestamp;
/// use infraloc_eval::score::{PositionSample, score};
/// let at = |k: i64| Timestamp::from_nanos(k * 100_000_000);
/// let truth: Vec<TruthState> = (0..10)
///     .map(|k| TruthState { stamp: at(k), x_m: k as f64, y_m: 0.0, yaw_rad: 0.0,
///                           speed_mps: 10.0, yaw_rate_radps: 0.0 })
///     .collect();
/// use infraloc_core::passive::integrity::{Integrity, Status};
/// // 0.3 m ahead of the truth and 0.4 m to its left, sigma 0.3 / 0.4 m: NEES 2. Tracking from
/// // k = 7 on, with a protection level of 0.45 m (below the 0.5 m error) at k = 9.
/// let cov = Matrix::<2, 2>::new(0.09, 0.0, 0.0, 0.16);
/// let est = (0..12).map(|k| PositionSample {
///     stamp: at(k), position: Point2::new(k as f64 + 0.3, 0.4), cov: Some(cov),
///     integrity: Some(Integrity {
///         status: if k >= 7 { Status::Tracking } else { Status::Acquiring },
///         hpl_m: if k == 9 { 0.45 } else { 2.0 },
///     }) });
/// let s = score(est, &truth, Some(at(5)));
/// assert_eq!(s.samples.len(), 5); // 5..=9: the last two are past the truth
/// assert!((s.stats.rmse_long_m - 0.3).abs() < 1e-9 && (s.stats.rmse_lat_m - 0.4).abs() < 1e-9);
/// assert!((s.horizontal.rms_m - 0.5).abs() < 1e-9 && (s.stats.nees_mean - 2.0).abs() < 1e-9);
/// assert_eq!(s.integrity.availability, Some(3.0 / 5.0));
/// assert_eq!(s.integrity.misleading_information_rate, Some(1.0 / 5.0));
/// ```
pub fn score(
    estimates: impl IntoIterator<Item = PositionSample>,
    reference: &[TruthState],
    start: Option<Timestamp>,
) -> Score {
    let mut acc = ErrorAccumulator::default();
    let mut integrity = IntegrityStats::default();
    let mut samples = Vec::new();
    for e in estimates {
        if start.is_some_and(|s| e.stamp < s) {
            continue;
        }
        let Some(t) = interpolate_truth(reference, e.stamp) else { continue };
        let (x, y) = (e.position.x(), e.position.y());
        let error = acc.add_sample(x, y, e.cov.as_ref(), &t);
        let sigma_long_lat_m = e.cov.map(|c| sigma_along_across(&c, t.yaw_rad));
        if let Some(i) = &e.integrity {
            integrity.add(error.horizontal_m, i);
        }
        let integrity = e.integrity;
        samples.push(ScoredSample { stamp: e.stamp, error, sigma_long_lat_m, integrity });
    }
    let integrity = integrity.finish();
    Score { samples, stats: acc.stats(), horizontal: acc.horizontal(), integrity }
}

/// [`score`] of the localizer's estimates.
pub fn score_estimates(
    estimates: &[PoseEstimate],
    reference: &[TruthState],
    start: Option<Timestamp>,
) -> Score {
    score(estimates.iter().map(PositionSample::from), reference, start)
}
