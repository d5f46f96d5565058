//! Evaluation against ground truth: errors split along the true heading, RMSE, NEES with its
//! chi-square band, and the posterior Cramer-Rao bound (PCRB) recursion.
//!
//! `e = p_est - p_true`; `e_long = e . (cos psi, sin psi)`, `e_lat = e . (-sin psi, cos psi)` with
//! psi the *true* yaw (docs/design.md 2).

use crate::assoc::nees_mean_band;
use crate::stream::TruthState;
use crate::time::Timestamp;
use crate::{
    gaussian::Gaussian,
    linalg::{Matrix, Vector},
};

/// Longitudinal and lateral error of an estimated position against the truth, m.
///
/// ```
/// use infraloc_core::metrics::long_lat_error;
/// // Truth heading North; the estimate is 1 m north and 0.5 m east of the truth.
/// let (lon, lat) = long_lat_error(0.5, 1.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2);
/// assert!((lon - 1.0).abs() < 1e-12 && (lat + 0.5).abs() < 1e-12); // east is to the right
/// ```
pub fn long_lat_error(
    x_est: f64,
    y_est: f64,
    x_true: f64,
    y_true: f64,
    yaw_true: f64,
) -> (f64, f64) {
    let (ex, ey) = (x_est - x_true, y_est - y_true);
    let (s, c) = yaw_true.sin_cos();
    (ex * c + ey * s, -ex * s + ey * c)
}

/// Linear interpolation of the truth at `t` (yaw interpolated on the circle); `None` outside
/// the truth's time span. `truth` must be sorted by time.
pub fn interpolate_truth(truth: &[TruthState], t: Timestamp) -> Option<TruthState> {
    let i = truth.partition_point(|s| s.stamp < t);
    if i < truth.len() && truth[i].stamp == t {
        return Some(truth[i]);
    }
    if i == 0 || i >= truth.len() {
        return None;
    }
    let (a, b) = (&truth[i - 1], &truth[i]);
    let span = b.stamp.secs_since(a.stamp);
    if span <= 0.0 {
        return Some(*a);
    }
    let w = t.secs_since(a.stamp) / span;
    let lerp = |p: f64, q: f64| p + w * (q - p);
    let dyaw = crate::angle::wrap_angle(b.yaw_rad - a.yaw_rad);
    Some(TruthState {
        stamp: t,
        x_m: lerp(a.x_m, b.x_m),
        y_m: lerp(a.y_m, b.y_m),
        yaw_rad: crate::angle::wrap_angle(a.yaw_rad + w * dyaw),
        speed_mps: lerp(a.speed_mps, b.speed_mps),
        yaw_rate_radps: lerp(a.yaw_rate_radps, b.yaw_rate_radps),
    })
}

/// Error statistics of a run.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct ErrorStats {
    /// Estimates compared.
    pub samples: usize,
    /// Longitudinal RMSE, m.
    pub rmse_long_m: f64,
    /// Lateral RMSE, m.
    pub rmse_lat_m: f64,
    /// Largest |longitudinal error|, m.
    pub max_long_m: f64,
    /// Largest |lateral error|, m.
    pub max_lat_m: f64,
    /// Mean position NEES (2 dof).
    pub nees_mean: f64,
    /// Two-sided 95 % band of the mean NEES for this many samples, assuming independent samples
    /// (time-correlated errors make the true band wider).
    pub nees_band: (f64, f64),
}

/// The error of one position estimate against the truth at its time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleError {
    /// Longitudinal error (estimate - truth, along the true heading), m.
    pub long_m: f64,
    /// Lateral error (to the left of the true heading), m.
    pub lat_m: f64,
    /// Horizontal distance between estimate and truth, m.
    pub horizontal_m: f64,
    /// Position NEES (2 dof); `None` without a covariance or when it is not positive definite.
    pub nees: Option<f64>,
}

/// Horizontal (distance) errors of a run ([`ErrorAccumulator::horizontal`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct HorizontalStats {
    /// Estimates compared.
    pub samples: usize,
    /// Root mean square of the horizontal distances, m; NaN without samples.
    pub rms_m: f64,
    /// Largest horizontal distance, m (0 without samples).
    pub max_m: f64,
    /// Horizontal distance of the last estimate, m; NaN without samples.
    pub final_m: f64,
}

/// Accumulates errors of position estimates `[x, y]` (with their 2x2 covariance, when known)
/// against truth.
#[derive(Debug, Clone)]
pub struct ErrorAccumulator {
    n: usize,
    se_long: f64,
    se_lat: f64,
    max_long: f64,
    max_lat: f64,
    nees: f64,
    nees_n: usize,
    se_horizontal: f64,
    max_horizontal: f64,
    last_horizontal: f64,
}

impl Default for ErrorAccumulator {
    fn default() -> Self {
        Self {
            n: 0,
            se_long: 0.0,
            se_lat: 0.0,
            max_long: 0.0,
            max_lat: 0.0,
            nees: 0.0,
            nees_n: 0,
            se_horizontal: 0.0,
            max_horizontal: 0.0,
            last_horizontal: f64::NAN,
        }
    }
}

impl ErrorAccumulator {
    /// Adds one estimate (position in ENU m, its covariance) against the truth at the same time
    /// and returns its errors.
    pub fn add(
        &mut self,
        x: f64,
        y: f64,
        cov_xy: &Matrix<2, 2>,
        truth: &TruthState,
    ) -> SampleError {
        self.add_sample(x, y, Some(cov_xy), truth)
    }

    /// Like [`ErrorAccumulator::add`], for an estimate with or without a covariance (without,
    /// it has no NEES: a GNSS fix compared by distance only).
    ///
    /// ```
    /// use infraloc_core::metrics::ErrorAccumulator;
    /// use infraloc_core::stream::TruthState;
    /// use infraloc_core::time::Timestamp;
    /// let truth = TruthState { stamp: Timestamp::from_nanos(0), x_m: 0.0, y_m: 0.0,
    ///                          yaw_rad: 0.0, speed_mps: 1.0, yaw_rate_radps: 0.0 };
    /// let mut acc = ErrorAccumulator::default();
    /// let e = acc.add_sample(3.0, 4.0, None, &truth);
    /// assert_eq!((e.long_m, e.lat_m, e.horizontal_m, e.nees), (3.0, 4.0, 5.0, None));
    /// assert_eq!(acc.horizontal().rms_m, 5.0);
    /// ```
    pub fn add_sample(
        &mut self,
        x: f64,
        y: f64,
        cov_xy: Option<&Matrix<2, 2>>,
        truth: &TruthState,
    ) -> SampleError {
        let (el, et) = long_lat_error(x, y, truth.x_m, truth.y_m, truth.yaw_rad);
        self.n += 1;
        self.se_long += el * el;
        self.se_lat += et * et;
        self.max_long = self.max_long.max(el.abs());
        self.max_lat = self.max_lat.max(et.abs());
        let nees = cov_xy.and_then(|cov| {
            let g = Gaussian { mean: Vector::<2>::new(x, y), cov: *cov };
            g.nees(&Vector::<2>::new(truth.x_m, truth.y_m), &[]).ok()
        });
        if let Some(v) = nees {
            self.nees += v;
            self.nees_n += 1;
        }
        let horizontal_m = (x - truth.x_m).hypot(y - truth.y_m);
        self.se_horizontal += horizontal_m * horizontal_m;
        self.max_horizontal = self.max_horizontal.max(horizontal_m);
        self.last_horizontal = horizontal_m;
        SampleError { long_m: el, lat_m: et, horizontal_m, nees }
    }

    /// The horizontal (distance) errors so far.
    pub fn horizontal(&self) -> HorizontalStats {
        HorizontalStats {
            samples: self.n,
            rms_m: if self.n > 0 { (self.se_horizontal / self.n as f64).sqrt() } else { f64::NAN },
            max_m: self.max_horizontal,
            final_m: self.last_horizontal,
        }
    }

    /// The statistics so far.
    pub fn stats(&self) -> ErrorStats {
        let n = self.n.max(1) as f64;
        let k = self.nees_n.max(1);
        ErrorStats {
            samples: self.n,
            rmse_long_m: (self.se_long / n).sqrt(),
            rmse_lat_m: (self.se_lat / n).sqrt(),
            max_long_m: self.max_long,
            max_lat_m: self.max_lat,
            nees_mean: self.nees / k as f64,
            nees_band: nees_mean_band(2, k, 0.95).unwrap_or((f64::NAN, f64::NAN)),
        }
    }
}

/// Monte-Carlo consistency of a filter ([`monte_carlo_nees`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct MonteCarloNees {
    /// Independent runs.
    pub runs: usize,
    /// Time steps compared (the shortest run's).
    pub steps: usize,
    /// Time average of the run-averaged NEES.
    pub mean: f64,
    /// Two-sided band of the run-averaged NEES at one time step: `chi2(runs dim) / runs` quantiles.
    pub band: (f64, f64),
    /// Fraction of the time steps whose run-averaged NEES lies inside `band` (about the band's
    /// probability for a consistent filter).
    pub in_band: f64,
}

/// The Monte-Carlo NEES test of Bar-Shalom, Li & Kirubarajan (2001, section 5.4.2): with `N`
/// independent runs, the NEES averaged over the runs at time `k` is `chi2(N dim) / N` for a
/// consistent filter, so each time step is checked against that band. The runs of one time step
/// are independent even when each run's errors are correlated in time, which is why this test,
/// and not a band for the time average of one run (whose samples are not independent), is the
/// one to read. `runs[i][k]` is the NEES of run `i` at step `k` (the runs on a common time grid);
/// steps beyond the shortest run are ignored. `None` without runs or steps.
///
/// ```
/// use infraloc_core::metrics::monte_carlo_nees;
/// let runs = vec![vec![2.0; 100]; 20];
/// let mc = monte_carlo_nees(2, &runs, 0.95).unwrap();
/// assert_eq!((mc.runs, mc.steps, mc.in_band), (20, 100, 1.0));
/// assert!(mc.band.0 < 2.0 && 2.0 < mc.band.1);
/// ```
pub fn monte_carlo_nees(dim: usize, runs: &[Vec<f64>], prob: f64) -> Option<MonteCarloNees> {
    let steps = runs.iter().map(Vec::len).min()?;
    if steps == 0 {
        return None;
    }
    let band = nees_mean_band(dim, runs.len(), prob).ok()?;
    let (mut sum, mut inside) = (0.0, 0usize);
    for k in 0..steps {
        let m = runs.iter().map(|r| r[k]).sum::<f64>() / runs.len() as f64;
        sum += m;
        inside += usize::from(band.0 <= m && m <= band.1);
    }
    Some(MonteCarloNees {
        runs: runs.len(),
        steps,
        mean: sum / steps as f64,
        band,
        in_band: inside as f64 / steps as f64,
    })
}

/// One step of the posterior Cramer-Rao bound recursion (Tichavsky, Muravchik & Nehorai 1998)
/// for additive Gaussian process noise, `x_{k+1} = f(x_k) + w`, `w ~ N(0, Q)`:
///
/// `J_{k+1} = D22 - D21 (J_k + D11)^-1 D12` with `D11 = F^T Q^-1 F`, `D12 = -F^T Q^-1`,
/// `D22 = Q^-1 + sum_i q_i H_i^T R_i^-1 H_i`,
///
/// evaluated along the true trajectory. Missed detections use the information-reduction-factor
/// form: each possible measurement `i` contributes with its detection probability `q_i`
/// (exact for measurement-origin-certain detections). Returns `None` when Q or
/// `J_k + D11` is singular.
///
/// ```
/// use infraloc_core::linalg::Matrix;
/// use infraloc_core::metrics::pcrb_step;
/// // Random walk x_{k+1} = x_k + w, w ~ N(0, 1), measured with variance 1, always detected:
/// // the bound converges to the steady-state KF posterior variance (sqrt(5) - 1) / 2.
/// let mut j = Matrix::<1, 1>::new(1.0);
/// let one = Matrix::<1, 1>::new(1.0);
/// for _ in 0..50 {
///     let info = one; // H^T R^-1 H
///     j = pcrb_step(&j, &one, &one, &info).unwrap();
/// }
/// assert!((1.0 / j[(0, 0)] - (5f64.sqrt() - 1.0) / 2.0).abs() < 1e-9);
/// ```
pub fn pcrb_step<const N: usize>(
    j: &Matrix<N, N>,
    f: &Matrix<N, N>,
    q: &Matrix<N, N>,
    measurement_info: &Matrix<N, N>,
) -> Option<Matrix<N, N>> {
    let q_inv = q.cholesky()?.inverse();
    let d11 = f.transpose() * q_inv * f;
    let d12 = -(f.transpose() * q_inv);
    let d22 = q_inv + measurement_info;
    let m = (j + d11).cholesky()?;
    let next = d22 - d12.transpose() * m.solve(&d12);
    Some((next + next.transpose()) * 0.5)
}

/// The information `q H^T R^-1 H` of one possible measurement with detection probability `q`.
pub fn measurement_information<const N: usize, const M: usize>(
    h: &Matrix<M, N>,
    r: &Matrix<M, M>,
    detection_probability: f64,
) -> Option<Matrix<N, N>> {
    let c = r.cholesky()?;
    Some(h.transpose() * c.solve(h) * detection_probability)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monte_carlo_nees_accepts_a_consistent_filter_and_rejects_a_conservative_one() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        // 20 runs x 2000 steps of a 2-D error: NEES = e^T P^-1 e with e ~ N(0, s^2 P).
        let draw = |s: f64, rng: &mut rand_chacha::ChaCha8Rng| -> Vec<Vec<f64>> {
            (0..20)
                .map(|_| {
                    (0..2000)
                        .map(|_| {
                            let a: f64 = StandardNormal.sample(rng);
                            let b: f64 = StandardNormal.sample(rng);
                            s * s * (a * a + b * b)
                        })
                        .collect()
                })
                .collect()
        };
        let ok = monte_carlo_nees(2, &draw(1.0, &mut rng), 0.95).unwrap();
        assert!((ok.mean - 2.0).abs() < 0.05, "{ok:?}");
        assert!((ok.in_band - 0.95).abs() < 0.02, "{ok:?}");
        // A filter whose covariance is twice too large (errors 1/sqrt 2 of what it claims).
        let wide = monte_carlo_nees(2, &draw(0.5f64.sqrt(), &mut rng), 0.95).unwrap();
        assert!((wide.mean - 1.0).abs() < 0.05 && wide.in_band < 0.2, "{wide:?}");
        // Ragged runs: the shortest sets the steps; no runs or no steps give None.
        let ragged = vec![vec![2.0; 5], vec![2.0; 3]];
        assert_eq!(monte_carlo_nees(2, &ragged, 0.95).unwrap().steps, 3);
        assert!(monte_carlo_nees(2, &[], 0.95).is_none());
        assert!(monte_carlo_nees(2, &[vec![]], 0.95).is_none());
    }

    fn ts(x: f64, yaw: f64, t: i64) -> TruthState {
        TruthState {
            stamp: Timestamp::from_nanos(t),
            x_m: x,
            y_m: 0.0,
            yaw_rad: yaw,
            speed_mps: 1.0,
            yaw_rate_radps: 0.0,
        }
    }

    #[test]
    fn interpolation_handles_ends_and_wraps_yaw() {
        let truth = [ts(0.0, 3.1, 0), ts(10.0, -3.1, 10)];
        let mid = interpolate_truth(&truth, Timestamp::from_nanos(5)).unwrap();
        assert!((mid.x_m - 5.0).abs() < 1e-12);
        assert!(mid.yaw_rad.abs() > 3.1); // across +-pi, not through 0
        assert!(interpolate_truth(&truth, Timestamp::from_nanos(11)).is_none());
        assert!(interpolate_truth(&truth, Timestamp::from_nanos(-1)).is_none());
    }

    #[test]
    fn accumulator_rmse_and_nees() {
        let mut acc = ErrorAccumulator::default();
        let t = ts(0.0, 0.0, 0);
        acc.add(1.0, 0.0, &Matrix::<2, 2>::identity(), &t);
        acc.add(-1.0, 2.0, &Matrix::<2, 2>::identity(), &t);
        let s = acc.stats();
        assert_eq!(s.samples, 2);
        assert!((s.rmse_long_m - 1.0).abs() < 1e-12);
        assert!((s.rmse_lat_m - 2f64.sqrt()).abs() < 1e-12);
        assert!((s.nees_mean - 3.0).abs() < 1e-12);
        assert!(s.nees_band.0 < 2.0 && s.nees_band.1 > 2.0);
    }
}
