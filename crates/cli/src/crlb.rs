//! The posterior Cramer-Rao bound (PCRB) of the passive experiments, along the **true**
//! trajectory, with the **simulator's** noise model, and the `crlb_ratio` = RMSE / bound.
//!
//! Recursion (Tichavsky, Muravchik & Nehorai 1998; [`infraloc_core::metrics::pcrb_step`]):
//! `J_{k+1} = D22 - D21 (J_k + D11)^-1 D12`, the D terms evaluated at the true state (the
//! Jacobians of a nearly deterministic trajectory hardly vary over the posterior, so the
//! expectation is replaced by the value at the truth), started from
//! `J_0 = P_0^-1 + (measurement information at t = 0)` with `P_0` the estimator's prior covariance.
//! [`position_bound_riccati`] is the same recursion in covariance form (a numerical cross-check),
//! [`position_bound_augmented`] the covariance form with static nuisance parameters.
//!
//! - **State** `[x, y, v, psi]` (ENU m, m/s, rad). The localizer also estimates the wheel-speed
//!   scale; by default the bound takes it as *known* (`1 + speed_scale_error`, the simulator's
//!   value), and the signs' positions as known exactly: less to estimate, so the bound is lower,
//!   i.e. conservative for the ratio RMSE / bound. [`BoundConfig::for_estimator`] instead adds
//!   both as static unknowns ([`position_bound_augmented`]): the scale with the localizer's prior
//!   sigma and each sign's survey error with the scenario's `survey_sigma_m`. That bound is
//!   tighter and the one to read the ratios against: with 1 cm surveys the lateral bound is
//!   about the map's own error (section "Values" below).
//! - **Process**: the scenario's true kinematic bicycle ([`KinematicBicycle`] with the
//!   simulator's `lf`, `lr`), linearised at the truth with the true inputs: acceleration from the
//!   trajectory, steering from [`KinematicBicycle::steering_for_yaw_rate`] of the true speed and
//!   yaw rate. The process noise is the noise of the *measured* inputs, `Q = B diag(sa^2, sd^2)
//!   B^T`: a best estimator averages the `rate dt` input samples of a step, so
//!   `sa^2 = S_a / dt`, `sd^2 = S_d / dt` with the power spectral densities of
//!   [`InputNoise`] (accelerometer; CAN steering `sigma / steering_ratio`, with quantisation). With
//!   [`BoundConfig::use_gyro`] the gyro's yaw rate is combined with the steering as a second,
//!   independent measurement of the same input: `1 / S_d = 1 / S_steer + (dr/d delta)^2 / S_gyro`
//!   (biases taken as known). `B` has rank 2, so Q is made positive definite by the additive
//!   floor [`BoundConfig::q_floor`] (default `[1e-8 m^2, 1e-8 m^2, 1e-8 (m/s)^2, 1e-10 rad^2]`
//!   per second: over a 100 s run 1 mm of position, well below every bound here; the yaw floor
//!   is below the steering's own yaw noise at every speed above 0.35 m/s).
//! - **Measurements**: every possible measurement of [`infraloc_sim::bound_schedule`] (sign camera
//!   `[range, bearing]`, radar `[range, azimuth(, range rate)]`, CAN wheel speed) in the
//!   **information-reduction-factor** form: each contributes `q H^T R^-1 H` with `q` its
//!   detection probability (for the radar times the centroid factor of its point count). With
//!   measurement origin certain and no clutter the IRF is exactly `Pd`; the IRF bound is below
//!   the (tighter) bound that enumerates the detection sequences, so it stays a lower bound. `H`
//!   is the Jacobian of the localizer's own models ([`RangeBearing`], [`RangeBearingRate`]) at the
//!   true state.
//!
//! Not counted, each making the bound lower (conservative): gyro and accelerometer biases, the
//! signs' installation yaw errors (they bias the camera range through the foreshortening),
//! clutter, false alarms and association errors, the standstill reading of exactly 0 (counted as
//! an ordinary noisy reading), the box height as a second range cue; by default also the
//! wheel-speed scale and the survey errors (see above).
//!
//! **Ratio.** [`crlb_rms`] is the bound on the longitudinal / lateral RMSE over the evaluation
//! window: `sqrt(mean_k e^T C_k e)` over the grid steps (10 Hz, the localizer's output times) with
//! `C_k` the 2x2 position bound and `e` the unit vector along / across the true heading.
//! [`crlb_ratio`] divides each RMSE by its bound and combines them as the horizontal ratio
//! `sqrt(rmse_long^2 + rmse_lat^2) / sqrt(b_long^2 + b_lat^2)`: the ratio of the horizontal RMSE to
//! the bound on it (which the per-axis ratios can each exceed or undercut; a ratio of 1 is an
//! efficient estimator, below 1 is impossible up to the noise of one run).
//!
//! **Values** (seed 1, default [`BoundOptions`]; `cargo test -p infraloc --test crlb --
//! --ignored --nocapture` prints them): bound on the longitudinal / lateral RMSE, m, with the
//! default [`BoundConfig`] / with [`BoundConfig::for_estimator`]:
//!
//! | scenario      | default         | for_estimator   |
//! |---------------|-----------------|-----------------|
//! | passive-10mph | 0.0060 / 0.0018 | 0.0094 / 0.0071 |
//! | passive-20mph | 0.0057 / 0.0023 | 0.0102 / 0.0074 |
//! | passive-30mph | 0.0062 / 0.0027 | 0.0119 / 0.0078 |
//! | passive-40mph | 0.0063 / 0.0029 | 0.0130 / 0.0080 |

use anyhow::{Context, Result, bail};
use infraloc_core::frames::{BodyFromSensor, Point2};
use infraloc_core::linalg::{Matrix, Vector};
use infraloc_core::metrics::{ErrorStats, interpolate_truth, measurement_information, pcrb_step};
use infraloc_core::models::bicycle::{self, KinematicBicycle};
use infraloc_core::models::{MotionModel, PoseLayout, RangeBearing, RangeBearingRate, SensorModel};
use infraloc_core::passive::LocalizerConfig;
use infraloc_core::stream::TruthState;
use infraloc_core::time::Timestamp;
use infraloc_sim::bound::{BoundStep, InputNoise};
use infraloc_sim::config::MountConfig;
use infraloc_sim::{BoundOptions, BoundSchedule, MeasurementKind, Scenario, SimOutput};
use nalgebra::{DMatrix, DVector};

/// Tuning of the bound computation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundConfig {
    /// Additive process-noise floor per second of step, `[x m^2, y m^2, v (m/s)^2, psi rad^2]`
    /// per s, that makes Q positive definite.
    pub q_floor: [f64; 4],
    /// Combine the gyro's yaw rate with the CAN steering as the yaw input (default true: the bound
    /// then holds for estimators that use both; the localizer's default uses the steering only).
    pub use_gyro: bool,
    /// Acceleration-input PSD when the scenario has no IMU, (m/s^2)^2 s.
    pub accel_psd_without_imu: f64,
    /// Steering-input PSD when the scenario has neither CAN steering nor gyro, rad^2 s.
    pub steering_psd_without_sensor: f64,
    /// Count the map's survey errors ([`position_bound_augmented`]). Default false: the signs'
    /// positions are known exactly (a lower, looser bound).
    pub map_errors: bool,
    /// Estimate the wheel-speed scale with this prior sigma ([`position_bound_augmented`]; the
    /// localizer's `can.speed_scale_sigma`). Default `None`: the scale is known (lower bound).
    pub wheel_speed_scale_sigma: Option<f64>,
}

impl BoundConfig {
    /// The bound of the estimation problem the localizer with configuration `cfg` faces: the
    /// defaults plus the map's survey errors and the wheel-speed scale estimated with the
    /// localizer's own prior sigma (`can.speed_scale_sigma`). Tighter (higher) than the default,
    /// still a lower bound.
    pub fn for_estimator(cfg: &LocalizerConfig) -> Self {
        Self {
            map_errors: true,
            wheel_speed_scale_sigma: Some(cfg.can.speed_scale_sigma.max(1e-4)),
            ..Self::default()
        }
    }
}

impl Default for BoundConfig {
    fn default() -> Self {
        Self {
            q_floor: [1e-8, 1e-8, 1e-8, 1e-10],
            use_gyro: true,
            accel_psd_without_imu: 1.0,
            steering_psd_without_sensor: 1e-3,
            map_errors: false,
            wheel_speed_scale_sigma: None,
        }
    }
}

/// The bound at one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionBound {
    /// Time.
    pub stamp: Timestamp,
    /// Bound on the ENU position error covariance `[x, y]`, m^2.
    pub cov_xy: Matrix<2, 2>,
    /// Bound on the whole state error covariance `[x, y, v, psi]`.
    pub cov: Matrix<4, 4>,
    /// Whether the step is on the evaluation grid.
    pub on_grid: bool,
}

/// The estimator's prior covariance of `[x, y, v, psi]` from its configuration (the prior's
/// sigmas; the localizer draws its prior with them).
pub fn prior_covariance(cfg: &LocalizerConfig) -> Matrix<4, 4> {
    let p = &cfg.prior;
    Matrix::<4, 4>::from_diagonal(&Vector::<4>::new(
        p.position_sigma_m.powi(2),
        p.position_sigma_m.powi(2),
        p.speed_sigma_mps.powi(2),
        p.yaw_sigma_deg.to_radians().powi(2),
    ))
}

/// Runs the PCRB recursion from the information `j0` over `steps` of `(F, Q, measurement
/// information)` and returns `[J_0, J_1, ...]`.
///
/// ```
/// use infraloc::crlb::pcrb_sequence;
/// use infraloc_core::linalg::Matrix;
/// let one = Matrix::<1, 1>::new(1.0);
/// let j = pcrb_sequence(&one, std::iter::repeat_n((one, one, one), 50)).unwrap();
/// assert_eq!(j.len(), 51);
/// assert!((1.0 / j[50][(0, 0)] - (5f64.sqrt() - 1.0) / 2.0).abs() < 1e-9);
/// ```
pub fn pcrb_sequence<const N: usize>(
    j0: &Matrix<N, N>,
    steps: impl IntoIterator<Item = (Matrix<N, N>, Matrix<N, N>, Matrix<N, N>)>,
) -> Result<Vec<Matrix<N, N>>> {
    let mut out = vec![*j0];
    for (k, (f, q, info)) in steps.into_iter().enumerate() {
        let prev = out.last().expect("non-empty");
        let next = pcrb_step(prev, &f, &q, &info).with_context(|| {
            format!("PCRB step {}: Q or J + D11 is not positive definite", k + 1)
        })?;
        out.push(next);
    }
    Ok(out)
}

fn mount_pose(m: &MountConfig) -> BodyFromSensor {
    BodyFromSensor::new(m.x_m, m.y_m, m.yaw_deg.to_radians())
}

fn state_of(t: &TruthState) -> Vector<4> {
    Vector::<4>::new(t.x_m, t.y_m, t.speed_mps, t.yaw_rad)
}

/// One scalar measurement component: `z = h x + N(0, r)`, detected with probability `q`, of the
/// sign `sign` (every measurement model here has a diagonal noise covariance, so a measurement
/// is the sum of its independent components).
struct Row<'a> {
    h: Matrix<1, 4>,
    r: f64,
    q: f64,
    sign: Option<&'a str>,
    /// Derivative with respect to the wheel-speed scale (the true speed for the wheel speed).
    dscale: f64,
}

fn rows<'a>(step: &'a BoundStep, out: &mut Vec<Row<'a>>) {
    let x = state_of(&step.truth);
    let layout = PoseLayout::BICYCLE;
    out.clear();
    for m in &step.measurements {
        match &m.kind {
            MeasurementKind::Camera(c) => {
                let model = RangeBearing {
                    layout,
                    mount: mount_pose(&c.mount),
                    landmark: Point2::new(c.landmark_enu_m[0], c.landmark_enu_m[1]),
                    cov: Matrix::<2, 2>::identity(),
                };
                let h: Matrix<2, 4> = model.jacobian(&x);
                let sign = Some(c.sign_id.as_str());
                let q = c.detection_probability;
                out.push(Row {
                    h: h.fixed_rows::<1>(0).into_owned(),
                    r: c.sigma_range_m.powi(2),
                    q,
                    sign,
                    dscale: 0.0,
                });
                out.push(Row {
                    h: h.fixed_rows::<1>(1).into_owned(),
                    r: c.sigma_bearing_rad.powi(2),
                    q,
                    sign,
                    dscale: 0.0,
                });
            }
            MeasurementKind::Radar(r) => {
                let model = RangeBearingRate {
                    layout,
                    mount: mount_pose(&r.mount),
                    landmark: Point2::new(r.landmark_enu_m[0], r.landmark_enu_m[1]),
                    cov: Matrix::<3, 3>::identity(),
                };
                let h: Matrix<3, 4> = model.jacobian(&x);
                let sign = Some(r.sign_id.as_str());
                let q = r.detection_probability * r.centroid_information_factor;
                out.push(Row {
                    h: h.fixed_rows::<1>(0).into_owned(),
                    r: r.sigma_range_m.powi(2),
                    q,
                    sign,
                    dscale: 0.0,
                });
                out.push(Row {
                    h: h.fixed_rows::<1>(1).into_owned(),
                    r: r.sigma_azimuth_rad.powi(2),
                    q,
                    sign,
                    dscale: 0.0,
                });
                if r.range_rate_usable {
                    out.push(Row {
                        h: h.fixed_rows::<1>(2).into_owned(),
                        r: r.sigma_range_rate_mps.powi(2),
                        q,
                        sign,
                        dscale: 0.0,
                    });
                }
            }
            MeasurementKind::WheelSpeed(w) => {
                let mut h = Matrix::<1, 4>::zeros();
                h[(0, bicycle::V)] = w.scale;
                out.push(Row {
                    h,
                    r: w.sigma_mps.powi(2),
                    q: 1.0,
                    sign: None,
                    dscale: step.truth.speed_mps,
                });
            }
        }
    }
}

/// The information `sum_i q_i H_i^T R_i^-1 H_i` of the possible measurements of one step (IRF
/// form, [`measurement_information`]), with the Jacobians at the step's true state.
pub fn step_information(step: &BoundStep) -> Result<Matrix<4, 4>> {
    let mut info = Matrix::<4, 4>::zeros();
    let mut rs = Vec::new();
    rows(step, &mut rs);
    for row in &rs {
        info += measurement_information(&row.h, &Matrix::<1, 1>::new(row.r), row.q)
            .with_context(|| format!("measurement noise at {} is not positive", step.stamp))?;
    }
    Ok(info)
}

/// The true bicycle of the schedule with the input noise of a step of `dt` s at `truth`
/// (see the module docs), and the true input `[a, delta]`.
fn process_model(
    schedule: &BoundSchedule,
    cfg: &BoundConfig,
    step: &BoundStep,
    dt: f64,
) -> (KinematicBicycle, Vector<2>) {
    let nominal = KinematicBicycle::new(schedule.lf_m, schedule.lr_m, 0.0, 0.0);
    let t = &step.truth;
    let delta = nominal.steering_for_yaw_rate(t.speed_mps, t.yaw_rate_radps);
    let InputNoise { accel_psd, steering_psd, gyro_psd } = schedule.input_noise;
    let accel_psd = accel_psd.unwrap_or(cfg.accel_psd_without_imu);
    // Information about delta per unit time, from each source.
    let beta = nominal.slip_angle(delta);
    let dr_ddelta = t.speed_mps / schedule.lr_m * beta.cos() * nominal.dslip_ddelta(delta);
    let mut info = steering_psd.map_or(0.0, |s| 1.0 / s);
    if cfg.use_gyro
        && let Some(g) = gyro_psd
    {
        info += dr_ddelta * dr_ddelta / g;
    }
    let steering_psd = if info > 0.0 { 1.0 / info } else { cfg.steering_psd_without_sensor };
    let bike = KinematicBicycle::new(
        schedule.lf_m,
        schedule.lr_m,
        (accel_psd / dt).sqrt(),
        (steering_psd / dt).sqrt(),
    )
    .with_q_floor(cfg.q_floor);
    (bike, Vector::<2>::new(step.accel_mps2, delta))
}

/// `(F, Q)` of the step from `a` to `b`.
fn transition(
    schedule: &BoundSchedule,
    cfg: &BoundConfig,
    a: &BoundStep,
    b: &BoundStep,
) -> Result<(Matrix<4, 4>, Matrix<4, 4>)> {
    let dt = b.stamp.secs_since(a.stamp);
    if dt <= 0.0 {
        bail!("bound steps out of order at {}", b.stamp);
    }
    let (bike, u) = process_model(schedule, cfg, a, dt);
    let x = state_of(&a.truth);
    Ok((bike.jacobian_state(&x, &u, dt), bike.process_noise(&x, &u, dt)))
}

/// The `(F, Q, information)` of each step after the first, and the information of the first.
#[allow(clippy::type_complexity)]
fn assemble(
    schedule: &BoundSchedule,
    cfg: &BoundConfig,
) -> Result<(Matrix<4, 4>, Vec<(Matrix<4, 4>, Matrix<4, 4>, Matrix<4, 4>)>)> {
    let Some(first) = schedule.steps.first() else { bail!("the bound schedule has no steps") };
    let info0 = step_information(first)?;
    let mut steps = Vec::with_capacity(schedule.steps.len());
    for w in schedule.steps.windows(2) {
        let (f, q) = transition(schedule, cfg, &w[0], &w[1])?;
        steps.push((f, q, step_information(&w[1])?));
    }
    Ok((info0, steps))
}

fn inverse(j: &Matrix<4, 4>, stamp: Timestamp) -> Result<Matrix<4, 4>> {
    let c = j.cholesky().with_context(|| format!("PCRB information at {stamp} is singular"))?;
    Ok(c.inverse())
}

/// The PCRB at every step of `schedule` (see the module docs), from the estimator's prior
/// covariance `prior_cov` of `[x, y, v, psi]`. With [`BoundConfig::map_errors`] (and a
/// non-zero survey sigma) or [`BoundConfig::wheel_speed_scale_sigma`] this is
/// [`position_bound_augmented`].
pub fn position_bound(
    schedule: &BoundSchedule,
    prior_cov: &Matrix<4, 4>,
    cfg: &BoundConfig,
) -> Result<Vec<PositionBound>> {
    if (cfg.map_errors && schedule.survey_sigma_m > 0.0) || cfg.wheel_speed_scale_sigma.is_some() {
        return position_bound_augmented(schedule, prior_cov, cfg);
    }
    let prior_info = prior_cov.cholesky().context("the prior covariance is singular")?.inverse();
    let (info0, steps) = assemble(schedule, cfg)?;
    let js = pcrb_sequence(&(prior_info + info0), steps)?;
    schedule
        .steps
        .iter()
        .zip(&js)
        .map(|(s, j)| {
            let cov = inverse(j, s.stamp)?;
            Ok(PositionBound {
                stamp: s.stamp,
                cov_xy: cov.fixed_view::<2, 2>(0, 0).into_owned(),
                cov,
                on_grid: s.on_grid,
            })
        })
        .collect()
}

/// The same bound by the covariance (Riccati) form of the recursion, `P^- = F P F^T + Q`,
/// `P = ((P^-)^-1 + info)^-1`: identical to [`position_bound`] in exact arithmetic for additive
/// Gaussian noise (a cross-check of the information form's numerics).
pub fn position_bound_riccati(
    schedule: &BoundSchedule,
    prior_cov: &Matrix<4, 4>,
    cfg: &BoundConfig,
) -> Result<Vec<PositionBound>> {
    let prior_info = prior_cov.cholesky().context("the prior covariance is singular")?.inverse();
    let (info0, steps) = assemble(schedule, cfg)?;
    let mut p = inverse(&(prior_info + info0), schedule.steps[0].stamp)?;
    let mut out = Vec::with_capacity(schedule.steps.len());
    let push = |p: &Matrix<4, 4>, s: &BoundStep, out: &mut Vec<PositionBound>| {
        out.push(PositionBound {
            stamp: s.stamp,
            cov_xy: p.fixed_view::<2, 2>(0, 0).into_owned(),
            cov: *p,
            on_grid: s.on_grid,
        })
    };
    push(&p, &schedule.steps[0], &mut out);
    for ((f, q, info), s) in steps.iter().zip(&schedule.steps[1..]) {
        let pred = f * p * f.transpose() + q;
        let j = inverse(&pred, s.stamp)? + info;
        p = inverse(&j, s.stamp)?;
        p = (p + p.transpose()) * 0.5;
        push(&p, s, &mut out);
    }
    Ok(out)
}

/// The PCRB with static nuisance parameters added to the state: the wheel-speed scale
/// ([`BoundConfig::wheel_speed_scale_sigma`]: prior `N(true scale, sigma^2)`, measured through
/// `z = s v`) and / or the horizontal error of each observed sign's surveyed position
/// ([`BoundConfig::map_errors`]: prior `N(0, survey_sigma^2 I)`,
/// [`BoundSchedule::survey_sigma_m`]; an estimator that uses the map cannot locate itself better
/// relative to the world than the signs are known). Each measurement of a sign depends on the
/// vehicle position only through `landmark - sensor`, so its Jacobian with respect to the sign's
/// error is minus that with respect to `(x, y)`. Computed in covariance form with one scalar
/// update per measurement component (every noise covariance here is diagonal): exact for the
/// linearised model, and no inverse of the larger information matrix is needed.
pub fn position_bound_augmented(
    schedule: &BoundSchedule,
    prior_cov: &Matrix<4, 4>,
    cfg: &BoundConfig,
) -> Result<Vec<PositionBound>> {
    let mut ids: Vec<&str> = Vec::new();
    if cfg.map_errors {
        for m in schedule.steps.iter().flat_map(|s| &s.measurements) {
            let id = match &m.kind {
                MeasurementKind::Camera(c) => c.sign_id.as_str(),
                MeasurementKind::Radar(r) => r.sign_id.as_str(),
                MeasurementKind::WheelSpeed(_) => continue,
            };
            if !ids.contains(&id) {
                ids.push(id);
            }
        }
    }
    let scale = cfg.wheel_speed_scale_sigma.map(|_| 4usize);
    let first_sign = 4 + usize::from(scale.is_some());
    let n = first_sign + 2 * ids.len();
    let mut p = DMatrix::<f64>::zeros(n, n);
    p.view_mut((0, 0), (4, 4)).copy_from(prior_cov);
    if let (Some(i), Some(sd)) = (scale, cfg.wheel_speed_scale_sigma) {
        p[(i, i)] = sd * sd;
    }
    for i in first_sign..n {
        p[(i, i)] = schedule.survey_sigma_m.powi(2);
    }
    let mut out = Vec::with_capacity(schedule.steps.len());
    let mut rs = Vec::new();
    let mut h = DVector::<f64>::zeros(n);
    for (k, step) in schedule.steps.iter().enumerate() {
        if k > 0 {
            // The nuisance parameters are static: only the pose block and its cross-covariances
            // move.
            let (f, q) = transition(schedule, cfg, &schedule.steps[k - 1], step)?;
            let ppp: Matrix<4, 4> = p.fixed_view::<4, 4>(0, 0).into_owned();
            p.fixed_view_mut::<4, 4>(0, 0).copy_from(&(f * ppp * f.transpose() + q));
            for j in 4..n {
                let col: Vector<4> = f * p.fixed_view::<4, 1>(0, j);
                p.fixed_view_mut::<4, 1>(0, j).copy_from(&col);
                p.fixed_view_mut::<1, 4>(j, 0).copy_from(&col.transpose());
            }
        }
        rows(step, &mut rs);
        for row in rs.iter().filter(|r| r.q > 0.0) {
            if row.r.is_nan() || row.r <= 0.0 {
                bail!("measurement noise at {} is not positive", step.stamp);
            }
            h.fill(0.0);
            for i in 0..4 {
                h[i] = row.h[(0, i)];
            }
            if let Some(i) = scale {
                h[i] = row.dscale;
            }
            if let Some(i) = row.sign.and_then(|id| ids.iter().position(|x| *x == id)) {
                h[first_sign + 2 * i] = -row.h[(0, 0)];
                h[first_sign + 2 * i + 1] = -row.h[(0, 1)];
            }
            let ph = &p * &h;
            let s = h.dot(&ph) + row.r / row.q;
            p.ger(-1.0 / s, &ph, &ph, 1.0);
        }
        let sym = (&p + p.transpose()) * 0.5;
        p = sym;
        let cov: Matrix<4, 4> = p.fixed_view::<4, 4>(0, 0).into_owned();
        out.push(PositionBound {
            stamp: step.stamp,
            cov_xy: cov.fixed_view::<2, 2>(0, 0).into_owned(),
            cov,
            on_grid: step.on_grid,
        });
    }
    Ok(out)
}

/// The bound on the longitudinal and lateral RMSE (m) over the evaluation window: the square root
/// of the mean over the grid steps at or after `window_start` of the bound's variance along and
/// across the true heading (interpolated from `truth`). NaN when no grid step is in the window.
pub fn crlb_rms(
    truth: &[TruthState],
    bound: &[PositionBound],
    window_start: Option<Timestamp>,
) -> (f64, f64) {
    let (mut sl, mut st, mut n) = (0.0, 0.0, 0usize);
    for b in bound.iter().filter(|b| b.on_grid && window_start.is_none_or(|s| b.stamp >= s)) {
        let Some(t) = interpolate_truth(truth, b.stamp) else { continue };
        let (s, c) = t.yaw_rad.sin_cos();
        let along = Vector::<2>::new(c, s);
        let across = Vector::<2>::new(-s, c);
        sl += (along.transpose() * b.cov_xy * along)[(0, 0)];
        st += (across.transpose() * b.cov_xy * across)[(0, 0)];
        n += 1;
    }
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    ((sl / n as f64).sqrt(), (st / n as f64).sqrt())
}

/// RMSE / bound.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CrlbRatio {
    /// Longitudinal RMSE / longitudinal bound.
    pub long: f64,
    /// Lateral RMSE / lateral bound.
    pub lat: f64,
    /// `sqrt(rmse_long^2 + rmse_lat^2) / sqrt(b_long^2 + b_lat^2)`: the horizontal ratio, the
    /// headline `crlb_ratio`.
    pub horizontal: f64,
}

/// The ratios of a run's RMSE to the bound `(long_m, lat_m)` of [`crlb_rms`].
///
/// ```
/// use infraloc::crlb::crlb_ratio;
/// use infraloc_core::metrics::ErrorStats;
/// let e = ErrorStats { rmse_long_m: 0.3, rmse_lat_m: 0.4, ..Default::default() };
/// let r = crlb_ratio(&e, (0.1, 0.4));
/// assert!((r.long - 3.0).abs() < 1e-12 && (r.lat - 1.0).abs() < 1e-12);
/// assert!((r.horizontal - 0.5 / 0.17f64.sqrt()).abs() < 1e-12);
/// ```
pub fn crlb_ratio(errors: &ErrorStats, bound: (f64, f64)) -> CrlbRatio {
    let (bl, bt) = bound;
    CrlbRatio {
        long: errors.rmse_long_m / bl,
        lat: errors.rmse_lat_m / bt,
        horizontal: errors.rmse_long_m.hypot(errors.rmse_lat_m) / bl.hypot(bt),
    }
}

/// The bound of one simulated run.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioBound {
    /// The bound at every step.
    pub bound: Vec<PositionBound>,
    /// Start of the evaluation window ([`crate::passive::evaluation_start`]).
    pub eval_start: Option<Timestamp>,
    /// Bound on the longitudinal RMSE over the window, m.
    pub long_m: f64,
    /// Bound on the lateral RMSE over the window, m.
    pub lat_m: f64,
}

/// The bound of `scenario` (simulated into `out`, for the truth and the map) for an estimator
/// with prior covariance `prior_cov`, over the same evaluation window as
/// [`crate::passive::evaluate`].
pub fn scenario_bound(
    scenario: &Scenario,
    out: &SimOutput,
    prior_cov: &Matrix<4, 4>,
    opts: &BoundOptions,
    cfg: &BoundConfig,
) -> Result<ScenarioBound> {
    let schedule = infraloc_sim::bound_schedule(scenario, opts);
    let bound = position_bound(&schedule, prior_cov, cfg)?;
    let eval_start = crate::passive::evaluation_start(&out.truth, &out.signs);
    let (long_m, lat_m) = crlb_rms(&out.truth, &bound, eval_start);
    Ok(ScenarioBound { bound, eval_start, long_m, lat_m })
}

#[cfg(test)]
mod tests {
    use super::*;
    use infraloc_core::filter::kf;
    use infraloc_core::gaussian::Gaussian;
    use infraloc_core::models::{
        ConstantVelocity, LinearMotionModel, LinearSensorModel, PositionSensor,
    };

    /// Constant velocity with a positive definite Q (the piecewise-white block plus a floor).
    struct Cv(ConstantVelocity);
    impl MotionModel<4, 0> for Cv {
        fn transition(&self, x: &Vector<4>, u: &Vector<0>, dt: f64) -> Vector<4> {
            self.0.transition(x, u, dt)
        }
        fn jacobian_state(&self, x: &Vector<4>, u: &Vector<0>, dt: f64) -> Matrix<4, 4> {
            self.0.jacobian_state(x, u, dt)
        }
        fn jacobian_input(&self, x: &Vector<4>, u: &Vector<0>, dt: f64) -> Matrix<4, 0> {
            self.0.jacobian_input(x, u, dt)
        }
        fn process_noise(&self, x: &Vector<4>, u: &Vector<0>, dt: f64) -> Matrix<4, 4> {
            self.0.process_noise(x, u, dt) + Matrix::<4, 4>::identity() * 1e-3 * dt
        }
    }
    impl LinearMotionModel<4, 0> for Cv {
        fn transition_matrix(&self, dt: f64) -> Matrix<4, 4> {
            self.0.transition_matrix(dt)
        }
        fn control_matrix(&self, dt: f64) -> Matrix<4, 0> {
            self.0.control_matrix(dt)
        }
    }

    #[test]
    fn linear_gaussian_pcrb_is_the_kalman_covariance() {
        let cv = Cv(ConstantVelocity { accel_var_x: 0.5, accel_var_y: 2.0 });
        let gps = PositionSensor::new(0, 2, Matrix::<2, 2>::new(0.25, 0.05, 0.05, 0.5));
        let p0 = Matrix::<4, 4>::from_diagonal(&Vector::<4>::new(9.0, 1.0, 4.0, 0.25));
        let u = Vector::<0>::zeros();
        let x = Vector::<4>::zeros();
        // Irregular steps; a measurement on most of them.
        let dts: Vec<f64> = (0..300).map(|k| 0.05 + 0.1 * ((k * 7) % 5) as f64 / 4.0).collect();
        let measured = |k: usize| k % 4 != 3;
        let h = LinearSensorModel::<4, 2>::matrix(&gps);
        let info = measurement_information(&h, &gps.cov, 1.0).unwrap();
        let steps = dts.iter().enumerate().map(|(k, &dt)| {
            let i = if measured(k) { info } else { Matrix::<4, 4>::zeros() };
            (cv.transition_matrix(dt), cv.process_noise(&x, &u, dt), i)
        });
        let js = pcrb_sequence(&p0.cholesky().unwrap().inverse(), steps).unwrap();
        let mut est = Gaussian::new(x, p0).unwrap();
        for (k, &dt) in dts.iter().enumerate() {
            est = kf::predict(&cv, &est, &u, dt).unwrap();
            if measured(k) {
                est = kf::update(&gps, &est, &Vector::<2>::zeros()).unwrap().posterior;
            }
            let bound = js[k + 1].cholesky().unwrap().inverse();
            let rel = (bound - est.cov).norm() / est.cov.norm();
            assert!(rel < 1e-9, "step {k}: {rel:e}\n{bound}\n{}", est.cov);
        }
    }

    #[test]
    fn information_and_covariance_forms_agree_on_a_passive_run() {
        let sc = Scenario::embedded("passive-30mph").unwrap();
        let schedule = infraloc_sim::bound_schedule(&sc, &BoundOptions::default());
        let cfg = crate::passive::default_config().unwrap();
        let p0 = prior_covariance(&cfg);
        let a = position_bound(&schedule, &p0, &BoundConfig::default()).unwrap();
        let b = position_bound_riccati(&schedule, &p0, &BoundConfig::default()).unwrap();
        assert_eq!(a.len(), b.len());
        // The information form loses some digits while J is still the coarse prior (J + D11 is
        // then badly conditioned, ~1e-3 relative); within the evaluation window (after the first
        // sign) the two agree closely.
        let out = infraloc_sim::simulate(&sc);
        let start = crate::passive::evaluation_start(&out.truth, &out.signs);
        assert!(start.is_some());
        for (x, y) in a.iter().zip(&b) {
            let rel = (x.cov_xy - y.cov_xy).norm() / y.cov_xy.norm();
            let tol = if start.is_some_and(|s| x.stamp >= s) { 1e-6 } else { 1e-2 };
            assert!(rel < tol, "{}: {rel:e}", x.stamp);
        }
        // Positive definite throughout.
        assert!(a.iter().all(|p| p.cov_xy.cholesky().is_some()));
    }

    #[test]
    fn augmented_bound_reduces_to_the_pose_bound_without_nuisances() {
        let sc = Scenario::embedded("passive-20mph").unwrap();
        let mut schedule = infraloc_sim::bound_schedule(&sc, &BoundOptions::default());
        let p0 = prior_covariance(&crate::passive::default_config().unwrap());
        let base = position_bound(&schedule, &p0, &BoundConfig::default()).unwrap();
        let out = infraloc_sim::simulate(&sc);
        let start = crate::passive::evaluation_start(&out.truth, &out.signs).unwrap();
        let check = |a: &[PositionBound], tol: f64| {
            for (x, y) in a.iter().zip(&base).filter(|(x, _)| x.stamp >= start) {
                let rel = (x.cov_xy - y.cov_xy).norm() / y.cov_xy.norm();
                assert!(rel < tol, "{}: {rel:e}", x.stamp);
            }
        };
        // Map errors counted but the survey exact; the scale known to 1e-9.
        schedule.survey_sigma_m = 0.0;
        let cfg = BoundConfig { map_errors: true, ..Default::default() };
        let a = position_bound_augmented(&schedule, &p0, &cfg).unwrap();
        check(&a, 1e-6);
        let cfg = BoundConfig { wheel_speed_scale_sigma: Some(1e-9), ..Default::default() };
        check(&position_bound(&schedule, &p0, &cfg).unwrap(), 1e-4);
        // Unknowns only raise the bound.
        schedule.survey_sigma_m = 0.01;
        let cfg = BoundConfig { map_errors: true, wheel_speed_scale_sigma: Some(0.01), ..cfg };
        let full = position_bound(&schedule, &p0, &cfg).unwrap();
        for (x, y) in full.iter().zip(&base).filter(|(x, _)| x.stamp >= start) {
            assert!((x.cov_xy - y.cov_xy).symmetric_eigen().eigenvalues.min() > -1e-12);
        }
    }

    #[test]
    fn ratio_and_rms_of_a_constant_bound() {
        let truth: Vec<TruthState> = (0..11)
            .map(|k| TruthState {
                stamp: Timestamp::from_secs_f64(k as f64 * 0.1),
                x_m: 0.0,
                y_m: k as f64,
                yaw_rad: std::f64::consts::FRAC_PI_2, // heading North
                speed_mps: 10.0,
                yaw_rate_radps: 0.0,
            })
            .collect();
        // 0.04 m^2 east (lateral), 0.01 m^2 north (longitudinal).
        let c = Matrix::<2, 2>::new(0.04, 0.0, 0.0, 0.01);
        let bound: Vec<PositionBound> = truth
            .iter()
            .enumerate()
            .map(|(k, t)| PositionBound {
                stamp: t.stamp,
                cov_xy: c * if k < 5 { 100.0 } else { 1.0 },
                cov: Matrix::<4, 4>::identity(),
                on_grid: true,
            })
            .collect();
        let (l, t) = crlb_rms(&truth, &bound, Some(Timestamp::from_secs_f64(0.5)));
        assert!((l - 0.1).abs() < 1e-12 && (t - 0.2).abs() < 1e-12, "{l} {t}");
        let (l, _) = crlb_rms(&truth, &bound, Some(Timestamp::from_secs_f64(5.0)));
        assert!(l.is_nan());
    }
}
