//! Radar extrinsics from rover pairs (docs/design.md 3, "Radar calibration"; thesis 4.3, eq.
//! 4.4-4.9 corrected): `world = P + R(theta) r`, `r` the rover in the radar's frame (x along the
//! boresight, y to the left), `world` its RTK position (ENU), `beta = [px, py, theta]`.
//!
//! 1. Start: a 2-D Procrustes / Kabsch fit, inside a seeded 2-pair RANSAC so that wrong radar
//!    objects (metres off) do not pull it (with an RTK track, repeated over a grid of time
//!    offsets, the best kept).
//! 2. Levenberg-Marquardt ([`super::lm`]) on the 2-D vector residuals (two per pair, not the
//!    norm of eq. 4.6) with a robust loss (default soft-L1, `f_scale` 0.3 m, SciPy's) and, with
//!    a track, the radar-to-RTK time offset `dt`: the rover's position is the track interpolated
//!    at `t + dt`.
//! 3. Pairs whose residual is improbable under the radar's noise (chi-square, 2 dof, with range
//!    and azimuth sigmas, the range noise growing with range and the azimuth noise growing as
//!    `1 / cos(azimuth)` toward the edges of the field of view) are outliers; the fit is
//!    repeated on the inliers (same loss, so that the outliers' bounded pull goes too) and every
//!    pair re-classified, until the inlier set settles; the covariance is over the inliers, in the heteroscedasticity-robust sandwich form ([`lm::sandwich_covariance`]: the fit is
//!    unweighted while the radar's lateral noise grows with range).
//!
//! ```
//! use infraloc_core::calib::radar::{RadarCalibConfig, RadarPair, calibrate_radar};
//! use infraloc_core::frames::{Point2, Pose2, Enu, Radar};
//!
//! let truth = Pose2::<Enu, Radar>::new(10.0, -1.0, 2.2);
//! let pairs: Vec<RadarPair> = (0..30)
//!     .map(|i| {
//!         let r = Point2::<Radar>::new(8.0 + 1.5 * i as f64, -10.0 + 0.7 * i as f64);
//!         RadarPair { radar: r, world: Some(truth * r), t_s: None }
//!     })
//!     .collect();
//! let cal = calibrate_radar(&pairs, None, &RadarCalibConfig::default()).unwrap();
//! assert!((cal.px_m - 10.0).abs() < 1e-6 && (cal.theta_rad - 2.2).abs() < 1e-8);
//! assert!(cal.outliers.is_empty());
//! ```

use nalgebra::{DMatrix, DVector, Matrix2, Rotation2, Vector2};

use crate::angle::wrap_angle;
use crate::assoc::chi2_quantile;
use crate::error::Error;
use crate::frames::{Enu, Point2, Pose2, Radar};

use super::geometry::{SplitMix64, ransac_iterations};
use super::lm::{self, LeastSquaresProblem, LmConfig, LmReport, RobustLoss};

/// Fewest pairs: 3 parameters (4 with the time offset) need 2 pairs, one more leaves redundancy
/// for the residual variance.
pub const MIN_RADAR_PAIRS: usize = 3;
/// Fewest inliers, as a fraction of the pairs, for a calibration to count as converged: below,
/// the data do not agree on one transform (wrong pairing, a moved radar).
const MIN_INLIER_FRACTION: f64 = 0.5;
/// Most rounds of refit -> re-classify before the inlier set must have settled.
const MAX_REFIT_ROUNDS: usize = 5;
/// Radar points closer together than this (m, RMS about their centroid) cannot fix the rotation.
const MIN_RADAR_SPREAD_M: f64 = 0.5;
/// Parameter indices.
const PX: usize = 0;
const PY: usize = 1;
const THETA: usize = 2;
const OFFSET: usize = 3;

/// One rover observation: where the radar saw it and where RTK put it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadarPair {
    /// The rover in the radar's frame, m (x along the boresight, y left).
    pub radar: Point2<Radar>,
    /// The rover's RTK position, ENU m (needed without a track; ignored with one).
    pub world: Option<Point2<Enu>>,
    /// The radar's time of the observation, s (needed with a track).
    pub t_s: Option<f64>,
}

/// The rover's RTK track, `(t, x, y)` samples in strictly increasing time, linearly
/// interpolated (held at its ends).
#[derive(Debug, Clone, PartialEq)]
pub struct RtkTrack {
    t_s: Vec<f64>,
    xy: Vec<Vector2<f64>>,
}

impl RtkTrack {
    /// A track from `(t_s, position)` samples; an error for fewer than 2, non-finite values or
    /// times that do not strictly increase (naming the sample).
    pub fn new(samples: &[(f64, Point2<Enu>)]) -> Result<Self, Error> {
        if samples.len() < 2 {
            return Err(Error::CalibrationInput {
                input: "RTK track",
                message: format!("{} samples, need at least 2", samples.len()),
            });
        }
        for (i, (t, p)) in samples.iter().enumerate() {
            if !(t.is_finite() && p.x().is_finite() && p.y().is_finite()) {
                return Err(Error::NonFinite { what: "RTK track sample" });
            }
            if i > 0 && *t <= samples[i - 1].0 {
                return Err(Error::CalibrationInput {
                    input: "RTK track",
                    message: format!(
                        "sample {i}: time {t} s does not increase (previous {} s)",
                        samples[i - 1].0
                    ),
                });
            }
        }
        Ok(RtkTrack {
            t_s: samples.iter().map(|s| s.0).collect(),
            xy: samples.iter().map(|s| s.1.coords).collect(),
        })
    }

    /// The first and last sample times, s.
    pub fn span_s(&self) -> (f64, f64) {
        (self.t_s[0], self.t_s[self.t_s.len() - 1])
    }

    /// Position and velocity (of the segment) at time `t`; held (zero velocity) outside the span.
    pub fn at(&self, t: f64) -> (Vector2<f64>, Vector2<f64>) {
        let n = self.t_s.len();
        if t <= self.t_s[0] {
            return (self.xy[0], Vector2::zeros());
        }
        if t >= self.t_s[n - 1] {
            return (self.xy[n - 1], Vector2::zeros());
        }
        let k = self.t_s.partition_point(|&s| s <= t).clamp(1, n - 1);
        let (t0, t1) = (self.t_s[k - 1], self.t_s[k]);
        let v = (self.xy[k] - self.xy[k - 1]) / (t1 - t0);
        (self.xy[k - 1] + v * (t - t0), v)
    }
}

/// How the radar calibration runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadarCalibConfig {
    /// Robust loss of the refinement (default soft-L1 with `f_scale` 0.3 m, SciPy's reference).
    pub loss: RobustLoss,
    /// Radar range sigma at zero range, m (for the outlier test).
    pub range_sigma_m: f64,
    /// Growth of the range sigma with range (0.002 = 0.2 % of the range).
    pub range_sigma_fraction: f64,
    /// Radar azimuth sigma on the boresight, deg (grows as `1 / cos(azimuth)`).
    pub azimuth_sigma_deg: f64,
    /// RTK position sigma per axis, m.
    pub rtk_sigma_m: f64,
    /// Probability mass of the chi-square inlier gate (2 dof).
    pub inlier_probability: f64,
    /// A residual shorter than this (m) is always an inlier, whatever the noise model says.
    pub min_outlier_m: f64,
    /// With a track: the time offsets searched for the start, `[-max, max]` s.
    pub max_time_offset_s: f64,
    /// With a track: the step of that search, s.
    pub time_offset_step_s: f64,
    /// RANSAC draws of 2 pairs at most, and their seed.
    pub ransac_max_iterations: usize,
    /// Seed of RANSAC's draws (the same seed gives the same result).
    pub seed: u64,
    /// The Levenberg-Marquardt iteration limit.
    pub max_iterations: usize,
    /// Refit on the inliers once the outliers are known (same loss). Without it the estimate
    /// is the robust fit over every pair (SciPy's `least_squares` on the same data), which the
    /// outliers still pull by their bounded influence.
    pub refit_inliers: bool,
}

impl Default for RadarCalibConfig {
    /// Soft-L1 (0.3 m); 0.1 m + 0.2 % range and 1 deg azimuth sigmas (a 77 GHz road-side radar), 1 cm
    /// RTK; a 99.9 % gate and 0.5 m floor; offsets within +-1 s in 10 ms steps; 500 RANSAC draws,
    /// seed 42; 200 LM iterations; refit on the inliers.
    fn default() -> Self {
        RadarCalibConfig {
            loss: RobustLoss::SoftL1 { f_scale: 0.3 },
            range_sigma_m: 0.1,
            range_sigma_fraction: 0.002,
            azimuth_sigma_deg: 1.0,
            rtk_sigma_m: 0.01,
            inlier_probability: 0.999,
            min_outlier_m: 0.5,
            max_time_offset_s: 1.0,
            time_offset_step_s: 0.01,
            ransac_max_iterations: 500,
            seed: 42,
            max_iterations: 200,
            refit_inliers: true,
        }
    }
}

/// The estimated radar extrinsics.
#[derive(Debug, Clone, PartialEq)]
pub struct RadarCalibration {
    /// Radar -> ENU.
    pub enu_from_radar: Pose2<Enu, Radar>,
    /// Radar position east, m.
    pub px_m: f64,
    /// Radar position north, m.
    pub py_m: f64,
    /// Boresight yaw (counter-clockwise from east), rad, wrapped to (-pi, pi].
    pub theta_rad: f64,
    /// Radar-to-RTK time offset, s (with a track): the rover is at `track(t + offset)`.
    pub time_offset_s: Option<f64>,
    /// Covariance over `[px, py, theta(, offset)]` (m, rad, s).
    pub covariance: DMatrix<f64>,
    /// RMS of the residual vector length over the inliers, m.
    pub residual_rmse_m: f64,
    /// Indices of the pairs that agree with the estimate.
    pub inliers: Vec<usize>,
    /// Indices of the pairs that do not (wrong radar objects).
    pub outliers: Vec<usize>,
    /// The refinement's report.
    pub report: LmReport,
}

impl RadarCalibration {
    /// Standard deviation of parameter `k` (0 px, 1 py, 2 theta rad, 3 offset s).
    pub fn sigma(&self, k: usize) -> f64 {
        self.covariance[(k, k)].max(0.0).sqrt()
    }
}

/// The world positions of the pairs under a time offset (from the track, or as given).
struct Pairs<'a> {
    radar: Vec<Vector2<f64>>,
    world: Vec<Vector2<f64>>,
    times: Vec<f64>,
    track: Option<&'a RtkTrack>,
}

impl Pairs<'_> {
    fn world_at(&self, i: usize, offset: f64) -> (Vector2<f64>, Vector2<f64>) {
        match self.track {
            Some(track) => track.at(self.times[i] + offset),
            None => (self.world[i], Vector2::zeros()),
        }
    }
}

/// The least-squares problem on a subset of the pairs.
struct RadarProblem<'a, 'b> {
    pairs: &'b Pairs<'a>,
    rows: &'b [usize],
}

impl LeastSquaresProblem for RadarProblem<'_, '_> {
    fn parameter_count(&self) -> usize {
        if self.pairs.track.is_some() { 4 } else { 3 }
    }

    fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>, Error> {
        let rot = Rotation2::new(x[THETA]);
        let offset = if self.pairs.track.is_some() { x[OFFSET] } else { 0.0 };
        let mut r = DVector::zeros(2 * self.rows.len());
        for (k, &i) in self.rows.iter().enumerate() {
            let (w, _) = self.pairs.world_at(i, offset);
            let e = w - Vector2::new(x[PX], x[PY]) - rot * self.pairs.radar[i];
            r[2 * k] = e.x;
            r[2 * k + 1] = e.y;
        }
        Ok(r)
    }

    fn jacobian(&self, x: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
        let (s, c) = x[THETA].sin_cos();
        let offset = if self.pairs.track.is_some() { x[OFFSET] } else { 0.0 };
        let mut j = DMatrix::zeros(2 * self.rows.len(), self.parameter_count());
        for (k, &i) in self.rows.iter().enumerate() {
            let r = self.pairs.radar[i];
            j[(2 * k, PX)] = -1.0;
            j[(2 * k + 1, PY)] = -1.0;
            // -d(R r)/d(theta).
            j[(2 * k, THETA)] = s * r.x + c * r.y;
            j[(2 * k + 1, THETA)] = -(c * r.x - s * r.y);
            if self.pairs.track.is_some() {
                let (_, v) = self.pairs.world_at(i, offset);
                j[(2 * k, OFFSET)] = v.x;
                j[(2 * k + 1, OFFSET)] = v.y;
            }
        }
        Ok(j)
    }
}

/// 2-D Procrustes / Kabsch: the `(P, theta)` minimising `sum |w - P - R(theta) r|^2`.
fn kabsch(radar: &[Vector2<f64>], world: &[Vector2<f64>]) -> (Vector2<f64>, f64) {
    let n = radar.len() as f64;
    let rc = radar.iter().sum::<Vector2<f64>>() / n;
    let wc = world.iter().sum::<Vector2<f64>>() / n;
    let h = radar
        .iter()
        .zip(world)
        .fold(Matrix2::zeros(), |acc, (r, w)| acc + (r - rc) * (w - wc).transpose());
    let theta = (h[(0, 1)] - h[(1, 0)]).atan2(h[(0, 0)] + h[(1, 1)]);
    (wc - Rotation2::new(theta) * rc, theta)
}

/// The 2x2 covariance of pair `i`'s residual under the noise model, in the world frame.
fn residual_covariance(cfg: &RadarCalibConfig, r: &Vector2<f64>, theta: f64) -> Matrix2<f64> {
    let range = r.norm();
    let az = r.y.atan2(r.x);
    let az_sigma = cfg.azimuth_sigma_deg.to_radians() / az.cos().abs().max(f64::EPSILON);
    let range_sigma = cfg.range_sigma_m + cfg.range_sigma_fraction * range;
    let polar = Matrix2::new(range_sigma.powi(2), 0.0, 0.0, (range * az_sigma).powi(2));
    let rot = Rotation2::new(theta + az);
    rot.matrix() * polar * rot.matrix().transpose() + Matrix2::identity() * cfg.rtk_sigma_m.powi(2)
}

fn validate(cfg: &RadarCalibConfig) -> Result<(), Error> {
    cfg.loss.validate()?;
    let positive = [
        ("range_sigma_m", cfg.range_sigma_m),
        ("azimuth_sigma_deg", cfg.azimuth_sigma_deg),
        ("rtk_sigma_m", cfg.rtk_sigma_m),
        ("time_offset_step_s", cfg.time_offset_step_s),
    ];
    for (name, value) in positive {
        if !(value.is_finite() && value > 0.0) {
            return Err(Error::InvalidParameter { name, value, expected: "a finite number > 0" });
        }
    }
    for (name, value) in
        [("min_outlier_m", cfg.min_outlier_m), ("max_time_offset_s", cfg.max_time_offset_s)]
    {
        if !(value.is_finite() && value >= 0.0) {
            return Err(Error::InvalidParameter { name, value, expected: "a finite number >= 0" });
        }
    }
    chi2_quantile(cfg.inlier_probability, 2).map(|_| ())
}

/// Gathers and checks the pairs (finite values, enough of them, spread, times inside the track).
fn gather<'a>(pairs: &[RadarPair], track: Option<&'a RtkTrack>) -> Result<Pairs<'a>, Error> {
    if pairs.len() < MIN_RADAR_PAIRS {
        return Err(Error::CalibrationInput {
            input: "radar pairs",
            message: format!("{} pairs, need at least {MIN_RADAR_PAIRS}", pairs.len()),
        });
    }
    let mut out = Pairs { radar: vec![], world: vec![], times: vec![], track };
    for (i, p) in pairs.iter().enumerate() {
        let r = p.radar.coords;
        if !(r.x.is_finite() && r.y.is_finite()) {
            return Err(Error::NonFinite { what: "radar pair position in the radar frame" });
        }
        out.radar.push(r);
        match track {
            Some(track) => {
                let t = p.t_s.ok_or_else(|| Error::CalibrationInput {
                    input: "radar pairs",
                    message: format!("pair {i} has no time (t_s), needed with an RTK track"),
                })?;
                if !t.is_finite() {
                    return Err(Error::NonFinite { what: "radar pair time" });
                }
                let (t0, t1) = track.span_s();
                if t < t0 || t > t1 {
                    return Err(Error::CalibrationInput {
                        input: "radar pairs",
                        message: format!(
                            "pair {i} at {t} s is outside the RTK track ({t0} to {t1} s)"
                        ),
                    });
                }
                out.times.push(t);
            }
            None => {
                let w = p.world.ok_or_else(|| Error::CalibrationInput {
                    input: "radar pairs",
                    message: format!("pair {i} has no world position and no RTK track is given"),
                })?;
                if !(w.x().is_finite() && w.y().is_finite()) {
                    return Err(Error::NonFinite { what: "radar pair world position" });
                }
                out.world.push(w.coords);
            }
        }
    }
    let c = out.radar.iter().sum::<Vector2<f64>>() / out.radar.len() as f64;
    let spread = (out.radar.iter().map(|r| (r - c).norm_squared()).sum::<f64>()
        / out.radar.len() as f64)
        .sqrt();
    if spread < MIN_RADAR_SPREAD_M {
        return Err(Error::CalibrationInput {
            input: "radar pairs",
            message: format!(
                "the rover positions in the radar frame span only {spread:.3} m (RMS): the \
                 rotation is not determined"
            ),
        });
    }
    Ok(out)
}

/// The seeded 2-pair RANSAC start at one time offset: `(P, theta, robust cost)`.
fn ransac_start(
    pairs: &Pairs<'_>,
    offset: f64,
    cfg: &RadarCalibConfig,
    rng: &mut SplitMix64,
) -> (Vector2<f64>, f64, f64) {
    let n = pairs.radar.len();
    let world: Vec<Vector2<f64>> = (0..n).map(|i| pairs.world_at(i, offset).0).collect();
    let residual = |p: &Vector2<f64>, theta: f64, i: usize| {
        (world[i] - p - Rotation2::new(theta) * pairs.radar[i]).norm()
    };
    let threshold = 3.0 * cfg.min_outlier_m.max(cfg.range_sigma_m);
    let mut best: Option<(usize, Vec<usize>)> = None;
    let mut needed = cfg.ransac_max_iterations;
    let mut draws = 0;
    while draws < needed {
        draws += 1;
        let [a, b] = rng.sample::<2>(n);
        if (pairs.radar[a] - pairs.radar[b]).norm() < MIN_RADAR_SPREAD_M {
            continue;
        }
        let (p, theta) = kabsch(&[pairs.radar[a], pairs.radar[b]], &[world[a], world[b]]);
        let inliers: Vec<usize> = (0..n).filter(|&i| residual(&p, theta, i) < threshold).collect();
        if best.as_ref().is_none_or(|(count, _)| inliers.len() > *count) {
            needed = ransac_iterations(
                0.999,
                inliers.len() as f64 / n as f64,
                2,
                cfg.ransac_max_iterations,
            );
            best = Some((inliers.len(), inliers));
        }
    }
    let rows: Vec<usize> = match best {
        Some((count, rows)) if count >= 2 => rows,
        _ => (0..n).collect(),
    };
    let (sub_r, sub_w): (Vec<_>, Vec<_>) = rows.iter().map(|&i| (pairs.radar[i], world[i])).unzip();
    let (p, theta) = kabsch(&sub_r, &sub_w);
    let cost = (0..n).map(|i| cfg.loss.rho(residual(&p, theta, i).powi(2))[0]).sum::<f64>();
    (p, theta, cost)
}

/// Calibrates a radar from rover pairs, with the RTK `track` (and each pair's `t_s`) also its
/// time offset. Errors: fewer than [`MIN_RADAR_PAIRS`] pairs, NaN values, rover positions that
/// do not span the field, pair times outside the track, a refinement that hits its iteration
/// limit or ends with fewer than half the pairs agreeing ([`Error::NotConverged`]), parameters
/// the data do not determine (a rover standing still cannot reveal a time offset).
pub fn calibrate_radar(
    pairs: &[RadarPair],
    track: Option<&RtkTrack>,
    cfg: &RadarCalibConfig,
) -> Result<RadarCalibration, Error> {
    validate(cfg)?;
    let data = gather(pairs, track)?;
    let n = pairs.len();
    let mut rng = SplitMix64::new(cfg.seed);
    let offsets: Vec<f64> = if track.is_some() {
        let steps = (cfg.max_time_offset_s / cfg.time_offset_step_s).floor() as i64;
        (-steps..=steps).map(|k| k as f64 * cfg.time_offset_step_s).collect()
    } else {
        vec![0.0]
    };
    let (mut start, mut start_cost) =
        (DVector::zeros(if track.is_some() { 4 } else { 3 }), f64::INFINITY);
    for &offset in &offsets {
        let (p, theta, cost) = ransac_start(&data, offset, cfg, &mut rng);
        if cost < start_cost {
            start_cost = cost;
            start[PX] = p.x;
            start[PY] = p.y;
            start[THETA] = theta;
            if track.is_some() {
                start[OFFSET] = offset;
            }
        }
    }
    let all: Vec<usize> = (0..n).collect();
    let problem = RadarProblem { pairs: &data, rows: &all };
    let lm_cfg =
        LmConfig { loss: cfg.loss, max_iterations: cfg.max_iterations, ..LmConfig::default() };
    let sol = lm::minimise(&problem, start, &lm_cfg)?;
    if !sol.report.converged() {
        return Err(Error::NotConverged {
            what: "radar calibration",
            message: format!(
                "no convergence in {} iterations (cost {:.4e})",
                sol.report.iterations, sol.report.final_cost
            ),
        });
    }
    let gate = chi2_quantile(cfg.inlier_probability, 2)?;
    let classify = |x: &DVector<f64>| -> Result<Vec<usize>, Error> {
        let r = problem.residuals(x)?;
        Ok((0..n)
            .filter(|&i| {
                let e = Vector2::new(r[2 * i], r[2 * i + 1]);
                let cov = residual_covariance(cfg, &data.radar[i], x[THETA]);
                let d2 = cov
                    .try_inverse()
                    .map_or(f64::INFINITY, |inv| (e.transpose() * inv * e)[(0, 0)]);
                d2 <= gate || e.norm() < cfg.min_outlier_m
            })
            .collect())
    };
    let not_converged =
        |message: String| Error::NotConverged { what: "radar calibration", message };
    // Classify, refit on the inliers, re-classify every pair, until the inlier set settles.
    let mut inliers = classify(&sol.x)?;
    let mut fit = sol;
    let mut rows: Vec<usize> = all.clone();
    for _ in 0..MAX_REFIT_ROUNDS {
        if !cfg.refit_inliers || inliers == rows || inliers.len() < MIN_RADAR_PAIRS {
            break;
        }
        rows = inliers;
        let refit =
            lm::minimise(&RadarProblem { pairs: &data, rows: &rows }, fit.x.clone(), &lm_cfg)?;
        if !refit.report.converged() {
            return Err(not_converged(format!(
                "the refit on the inliers used {} iterations",
                refit.report.iterations
            )));
        }
        fit = refit;
        inliers = classify(&fit.x)?;
    }
    // Unsettled after the last round (rare): the inliers are those the last fit used.
    let inliers: Vec<usize> = inliers.into_iter().filter(|i| rows.contains(i)).collect();
    if (inliers.len() as f64) < MIN_INLIER_FRACTION * n as f64 {
        return Err(not_converged(format!(
            "only {} of {n} pairs agree with the estimate (wrong pairing or a moved radar?)",
            inliers.len()
        )));
    }
    let outliers: Vec<usize> = (0..n).filter(|i| !inliers.contains(i)).collect();
    // The residuals and Jacobian of the inliers at the final fit (rows of `fit`'s subset).
    let keep: Vec<usize> = rows
        .iter()
        .enumerate()
        .filter(|(_, i)| inliers.contains(i))
        .flat_map(|(k, _)| [2 * k, 2 * k + 1])
        .collect();
    let (x, report) = (fit.x, fit.report);
    let (j_in, r_in) = (fit.jacobian.select_rows(&keep), fit.residuals.select_rows(&keep));
    // The least-squares sandwich over the inliers. Measured over 200 seeded problems (the
    // Monte-Carlo test's): mean normalised error 3.0 (3 expected) with the refit, with or
    // without 20 % outliers; without the refit the outliers' bounded pull biases the estimate
    // (4.7 at 20 %). The M-estimator form (with the loss' curvature) gave 3.7 even without
    // outliers, and (J^T J)^-1 s^2 4.2 (the radar's lateral noise grows with range).
    let covariance = lm::sandwich_covariance(&j_in, &r_in, 2, &RobustLoss::Linear)?;
    let residual_rmse_m = (r_in.norm_squared() / inliers.len() as f64).sqrt();
    let theta = wrap_angle(x[THETA]);
    Ok(RadarCalibration {
        enu_from_radar: Pose2::new(x[PX], x[PY], theta),
        px_m: x[PX],
        py_m: x[PY],
        theta_rad: theta,
        time_offset_s: track.map(|_| x[OFFSET]),
        covariance,
        residual_rmse_m,
        inliers,
        outliers,
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn track_pairs(offset: f64) -> (RtkTrack, Vec<RadarPair>) {
        let truth = Pose2::<Enu, Radar>::new(3.0, 2.0, 0.4);
        // A rover driving a curve at ~5 m/s, sampled at 10 Hz.
        let pos = |t: f64| Point2::<Enu>::new(10.0 + 5.0 * t, 5.0 + 0.15 * t * t);
        let samples: Vec<(f64, Point2<Enu>)> =
            (0..120).map(|k| (k as f64 * 0.1, pos(k as f64 * 0.1))).collect();
        let track = RtkTrack::new(&samples).unwrap();
        let inv = truth.inverse();
        // The radar stamps its observation `offset` early: the rover is at track(t + offset).
        let pairs = (5..100)
            .step_by(3)
            .map(|k| {
                let t = k as f64 * 0.1 + 0.013;
                RadarPair { radar: inv * pos(t + offset), world: None, t_s: Some(t) }
            })
            .collect();
        (track, pairs)
    }

    #[test]
    fn recovers_a_time_offset_from_a_track() {
        let (track, pairs) = track_pairs(0.23);
        let cal = calibrate_radar(&pairs, Some(&track), &RadarCalibConfig::default()).unwrap();
        let dt = cal.time_offset_s.unwrap();
        assert!((dt - 0.23).abs() < 0.01, "{dt}");
        assert!((cal.px_m - 3.0).abs() < 0.05 && (cal.theta_rad - 0.4).abs() < 0.005, "{cal:?}");
    }

    #[test]
    fn bad_input_is_named() {
        let (track, mut pairs) = track_pairs(0.0);
        let e =
            calibrate_radar(&pairs[..2], Some(&track), &RadarCalibConfig::default()).unwrap_err();
        assert!(e.to_string().contains("at least 3"), "{e}");
        pairs[1].t_s = Some(100.0);
        let e = calibrate_radar(&pairs, Some(&track), &RadarCalibConfig::default()).unwrap_err();
        assert!(e.to_string().contains("pair 1") && e.to_string().contains("outside"), "{e}");
        pairs[1].t_s = None;
        let e = calibrate_radar(&pairs, Some(&track), &RadarCalibConfig::default()).unwrap_err();
        assert!(e.to_string().contains("pair 1 has no time"), "{e}");
        let e = calibrate_radar(&pairs, None, &RadarCalibConfig::default()).unwrap_err();
        assert!(e.to_string().contains("no world position"), "{e}");
        pairs[1].t_s = Some(f64::NAN);
        let e = calibrate_radar(&pairs, Some(&track), &RadarCalibConfig::default()).unwrap_err();
        assert!(matches!(e, Error::NonFinite { .. }), "{e}");
        let same: Vec<RadarPair> = (0..5)
            .map(|_| RadarPair {
                radar: Point2::new(10.0, 1.0),
                world: Some(Point2::new(1.0, 1.0)),
                t_s: None,
            })
            .collect();
        let e = calibrate_radar(&same, None, &RadarCalibConfig::default()).unwrap_err();
        assert!(e.to_string().contains("rotation is not determined"), "{e}");
        let t = RtkTrack::new(&[(0.0, Point2::new(0.0, 0.0)), (0.0, Point2::new(1.0, 0.0))]);
        assert!(t.unwrap_err().to_string().contains("sample 1"));
    }

    #[test]
    fn unrelated_pairs_do_not_converge() {
        // Radar and world positions with no common transform.
        let pairs: Vec<RadarPair> = (0..40)
            .map(|i| {
                let a = i as f64;
                RadarPair {
                    radar: Point2::new(10.0 + (a * 1.7).sin() * 20.0, (a * 2.3).cos() * 15.0),
                    world: Some(Point2::new((a * 0.9).cos() * 30.0, (a * 3.1).sin() * 25.0)),
                    t_s: None,
                }
            })
            .collect();
        let e = calibrate_radar(&pairs, None, &RadarCalibConfig::default()).unwrap_err();
        assert!(matches!(e, Error::NotConverged { what: "radar calibration", .. }), "{e}");
        let (track, pairs) = track_pairs(0.137);
        let cfg = RadarCalibConfig { max_iterations: 1, ..RadarCalibConfig::default() };
        let e = calibrate_radar(&pairs, Some(&track), &cfg).unwrap_err();
        assert!(e.to_string().contains("did not converge"), "{e}");
    }
}
