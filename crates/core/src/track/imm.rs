//! The interacting multiple model (Blom & Bar-Shalom 1988; Bar-Shalom, Li & Kirubarajan 2001,
//! section 11.6.6) of two modes: constant velocity (mode [`CV_MODE`]) and CTRV (mode
//! [`CTRV_MODE`], `models::CtrvCartesian`).
//!
//! **Common state.** Both modes live in CTRV's state `[x, vx, y, vy, omega]`: the constant-velocity
//! mode is CV extended with the turn rate, which it carries unchanged and unused (its
//! transition is CV's on the first four components and the identity on `omega`, no noise on
//! it). Mixing and combining are then plain moment matching in one space; the alternative, a
//! CV mode that resets `omega` to 0, needs a made-up variance for it and, at variance 0, a
//! singular covariance.
//!
//! **Cycle.** [`Imm::predict`] mixes (each mode's initial estimate the moment-matched mixture
//! of the modes' estimates under the mixing probabilities `mu_i|j = p_ij mu_i / c_j`,
//! `c_j = sum_i p_ij mu_i`) and predicts each mode with its own filter (KF for CV, EKF for
//! CTRV); the predicted mode probabilities are the `c_j`. `update` updates each mode with the
//! measurement and reweights the modes by their likelihoods `N(y_j; 0, S_j)`. The tracker's
//! hypothesiser, associator and deleter read [`ImmState::combined`] (the mixture's mean and
//! covariance, spread-of-means term included), kept with the modes.
//!
//! **Time.** The tracker's scans arrive at any interval, so the Markov chain is
//! continuous-time ([`MarkovChain`]): the configured transition matrix holds over its stated
//! interval and each step applies the chain over its own `dt`.

use crate::error::Error;
use crate::filter::{check_dt, ekf, kf};
use crate::gaussian::{Gaussian, symmetrize};
use crate::linalg::{Matrix, Vector};
use crate::models::ctrv_cartesian::{self, CtrvCartesian, OMEGA};
use crate::models::{ConstantVelocity, LinearMotionModel, MotionModel};
use crate::track::config::ImmConfig;
use crate::track::measurement::Measurement;
use crate::track::state::TrackState;

/// Number of modes.
pub const MODES: usize = 2;
/// Index of the constant-velocity mode.
pub const CV_MODE: usize = 0;
/// Index of the CTRV mode.
pub const CTRV_MODE: usize = 1;

/// The common state's dimension (`models::ctrv_cartesian::DIM`).
const N: usize = ctrv_cartesian::DIM;

/// A two-mode continuous-time Markov chain: mode 0 is left at rate `rates[0]` (1/s), mode 1 at
/// `rates[1]`. Over `dt` the probability of switching from mode 0 to 1 is
/// `rates[0] / r (1 - exp(-r dt))` with `r = rates[0] + rates[1]` (and symmetrically).
///
/// ```
/// use infraloc_core::track::imm::MarkovChain;
/// let chain = MarkovChain::from_matrix([[0.9, 0.1], [0.3, 0.7]], 0.5);
/// let p = chain.over(0.5); // the configured matrix over its own interval
/// assert!((p[0][1] - 0.1).abs() < 1e-12 && (p[1][0] - 0.3).abs() < 1e-12);
/// let twice = chain.over(1.0); // two intervals: the matrix squared
/// assert!((twice[0][1] - (0.9 * 0.1 + 0.1 * 0.7)).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkovChain {
    rates: [f64; MODES],
}

impl MarkovChain {
    /// The chain whose transition matrix over `interval_s` is `p` (rows sum to 1, the two
    /// switching probabilities sum to less than 1, `interval_s > 0`: as
    /// [`ImmConfig::check`] validates; a switching sum at or beyond 1 is taken just below it,
    /// a negative probability as 0, a non-positive interval as no switching).
    pub fn from_matrix(p: [[f64; MODES]; MODES], interval_s: f64) -> Self {
        let (a, b) = (p[0][1].max(0.0), p[1][0].max(0.0));
        let switching = a + b;
        if !(switching > 0.0 && interval_s > 0.0 && interval_s.is_finite()) {
            return Self { rates: [0.0; MODES] };
        }
        // 1 - a - b = exp(-r T): the chain's second eigenvalue over the interval.
        let stay = (1.0 - switching).max(f64::EPSILON);
        let r = -stay.ln() / interval_s;
        Self { rates: [a / switching * r, b / switching * r] }
    }

    /// The transition matrix over `dt` seconds (`p[i][j]`: mode `j` after given `i` before).
    pub fn over(&self, dt: f64) -> [[f64; MODES]; MODES] {
        let r = self.rates[0] + self.rates[1];
        if r <= 0.0 {
            return [[1.0, 0.0], [0.0, 1.0]];
        }
        // 1 - exp(-r dt) without cancellation at small dt.
        let moved = -(-r * dt).exp_m1();
        let (p01, p10) = (self.rates[0] / r * moved, self.rates[1] / r * moved);
        [[1.0 - p01, p01], [p10, 1.0 - p10]]
    }

    /// The stationary mode probabilities (equal when the chain never switches).
    pub fn stationary(&self) -> [f64; MODES] {
        let r = self.rates[0] + self.rates[1];
        if r <= 0.0 { [0.5, 0.5] } else { [self.rates[1] / r, self.rates[0] / r] }
    }
}

/// The IMM estimate of one track: each mode's estimate in the common state, the mode
/// probabilities, and their combination.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImmState {
    modes: [Gaussian<N>; MODES],
    probabilities: [f64; MODES],
    combined: Gaussian<N>,
}

impl ImmState {
    /// The state of mode estimates `modes` with probabilities `probabilities` (normalised here;
    /// `None` unless they are finite, non-negative and not all 0).
    pub fn new(modes: [Gaussian<N>; MODES], probabilities: [f64; MODES]) -> Option<Self> {
        let total: f64 = probabilities.iter().sum();
        if !(total > 0.0 && total.is_finite() && probabilities.iter().all(|p| *p >= 0.0)) {
            return None;
        }
        let probabilities = probabilities.map(|p| p / total);
        let combined =
            moment_match(&[(probabilities[0], &modes[0]), (probabilities[1], &modes[1])]);
        Some(Self { modes, probabilities, combined })
    }

    /// Each mode's estimate (`[CV_MODE]`, `[CTRV_MODE]`).
    pub fn modes(&self) -> &[Gaussian<N>; MODES] {
        &self.modes
    }

    /// The mode probabilities (sum 1).
    pub fn probabilities(&self) -> [f64; MODES] {
        self.probabilities
    }

    /// The combined estimate: `x = sum mu_i x_i`,
    /// `P = sum mu_i (P_i + (x_i - x)(x_i - x)^T)`.
    pub fn combined(&self) -> &Gaussian<N> {
        &self.combined
    }
}

/// The moment-matched Gaussian of a weighted mixture (weights normalised here; their sum must
/// be > 0): mean `sum w x`, covariance `sum w (P + (x - mean)(x - mean)^T)`, symmetrised.
pub fn moment_match<const D: usize>(parts: &[(f64, &Gaussian<D>)]) -> Gaussian<D> {
    let total: f64 = parts.iter().map(|p| p.0).sum();
    let mut mean = Vector::<D>::zeros();
    for (w, g) in parts {
        mean += g.mean * (*w / total);
    }
    let mut cov = Matrix::<D, D>::zeros();
    for (w, g) in parts {
        let e = g.mean - mean;
        cov += (g.cov + e * e.transpose()) * (*w / total);
    }
    Gaussian { mean, cov: symmetrize(&cov) }
}

/// The constant-velocity mode in the common state: CV on `[x, vx, y, vy]`, the turn rate
/// carried unchanged with no noise.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CvMode(ConstantVelocity);

impl MotionModel<N, 0> for CvMode {
    fn transition(&self, x: &Vector<N>, _u: &Vector<0>, dt: f64) -> Vector<N> {
        self.transition_matrix(dt) * x
    }
    fn jacobian_state(&self, _x: &Vector<N>, _u: &Vector<0>, dt: f64) -> Matrix<N, N> {
        self.transition_matrix(dt)
    }
    fn jacobian_input(&self, _x: &Vector<N>, _u: &Vector<0>, _dt: f64) -> Matrix<N, 0> {
        Matrix::<N, 0>::zeros()
    }
    fn process_noise(&self, x: &Vector<N>, u: &Vector<0>, dt: f64) -> Matrix<N, N> {
        let mut q = Matrix::<N, N>::zeros();
        let x4 = x.fixed_rows::<4>(0).into_owned();
        q.fixed_view_mut::<4, 4>(0, 0).copy_from(&self.0.process_noise(&x4, u, dt));
        q
    }
}

impl LinearMotionModel<N, 0> for CvMode {
    fn transition_matrix(&self, dt: f64) -> Matrix<N, N> {
        let mut f = Matrix::<N, N>::identity();
        f.fixed_view_mut::<4, 4>(0, 0).copy_from(&self.0.transition_matrix(dt));
        f
    }
    fn control_matrix(&self, _dt: f64) -> Matrix<N, 0> {
        Matrix::<N, 0>::zeros()
    }
}

/// The IMM's models: the two modes' motion and the mode chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Imm {
    cv: CvMode,
    ctrv: CtrvCartesian,
    chain: MarkovChain,
    initial_turn_rate_var: f64,
}

impl Imm {
    /// The IMM of a (validated) configuration.
    pub fn new(cfg: &ImmConfig) -> Self {
        Self {
            cv: CvMode(ConstantVelocity::new(cfg.cv_accel_sigma_mps2.powi(2))),
            ctrv: CtrvCartesian {
                accel_var: cfg.ctrv_accel_sigma_mps2.powi(2),
                turn_accel_var: cfg.ctrv_turn_accel_sigma_radps2.powi(2),
            },
            chain: MarkovChain::from_matrix(cfg.transition, cfg.transition_interval_s),
            initial_turn_rate_var: cfg.initial_turn_rate_sigma_radps.powi(2),
        }
    }

    /// The mode chain.
    pub fn chain(&self) -> &MarkovChain {
        &self.chain
    }

    /// A new track's state: both modes at `g` (its turn-rate variance set to the configured
    /// prior), the chain's stationary mode probabilities.
    pub fn initial_state(&self, mut g: Gaussian<N>) -> ImmState {
        g.cov[(OMEGA, OMEGA)] = self.initial_turn_rate_var;
        let p = self.chain.stationary();
        ImmState { modes: [g, g], probabilities: p, combined: g }
    }

    /// Mixing, then each mode predicted over `dt` seconds with its own filter.
    ///
    /// # Errors
    /// A negative or non-finite `dt`, or a mode's non-finite prediction.
    pub fn predict(&self, s: &ImmState, dt: f64) -> Result<ImmState, Error> {
        check_dt(dt)?;
        let p = self.chain.over(dt);
        let mu = s.probabilities;
        let mut c = [0.0; MODES];
        let mut mixed = s.modes;
        for j in 0..MODES {
            c[j] = (0..MODES).map(|i| p[i][j] * mu[i]).sum();
            if c[j] > 0.0 {
                let parts = [(p[0][j] * mu[0], &s.modes[0]), (p[1][j] * mu[1], &s.modes[1])];
                mixed[j] = moment_match(&parts);
            }
        }
        let u = Vector::<0>::zeros();
        let modes = [
            kf::predict(&self.cv, &mixed[CV_MODE], &u, dt)?,
            ekf::predict(&self.ctrv, &mixed[CTRV_MODE], &u, dt)?,
        ];
        ImmState::new(modes, c).ok_or(Error::NonFinite { what: "IMM mode probabilities" })
    }
}

/// Updates each mode with measurement `z` and reweights the modes by their likelihoods.
///
/// # Errors
/// A mode's failed update (innovation covariance not positive definite, non-finite result).
pub(crate) fn update(s: &ImmState, z: &Measurement) -> Result<ImmState, Error> {
    pda_update(s, &[(0, 1.0)], 0.0, std::slice::from_ref(z))
}

/// The IMM's update with probabilistic data association: measurement `meas[j]` is the
/// target's with probability `w_j` (`weights`, from the combined estimate) and none is with
/// `missed`. Given measurement `j`, mode `i` has probability `c_i L_ij / sum_k c_k L_kj`
/// (`L_ij` its likelihood); without a measurement, `c_i`. The posterior mode probabilities
/// are these averaged over the association events, and each mode's estimate is the
/// moment-matched mixture of its event-conditioned estimates under the joint
/// (event, mode) probabilities. With one measurement of weight 1 this is the IMM's update.
///
/// # Errors
/// A mode's failed update, or likelihoods that are not finite for any mode.
pub(crate) fn pda_update(
    s: &ImmState,
    weights: &[(usize, f64)],
    missed: f64,
    meas: &[Measurement],
) -> Result<ImmState, Error> {
    let total = missed + weights.iter().map(|w| w.1).sum::<f64>();
    if !(total > 0.0 && total.is_finite()) {
        return Err(Error::NonFinite { what: "association weights" });
    }
    let c = s.probabilities;
    // Per mode: (joint probability, estimate) of each association event.
    let mut events: [Vec<(f64, Gaussian<N>)>; MODES] =
        [Vec::with_capacity(weights.len() + 1), Vec::with_capacity(weights.len() + 1)];
    if missed > 0.0 {
        for i in 0..MODES {
            events[i].push((missed / total * c[i], s.modes[i]));
        }
    }
    for &(j, w) in weights {
        let mut log_l = [0.0; MODES];
        let mut post = s.modes;
        for i in 0..MODES {
            let as_state = TrackState::Ctrv(s.modes[i]);
            let fit = meas[j].fit(&as_state)?;
            log_l[i] = -0.5 * (fit.d2 + fit.ln_det_2pi_s);
            post[i] = meas[j].update_n(&s.modes[i], ctrv_cartesian::LAYOUT)?;
        }
        let given = mode_posterior(c, log_l)?;
        for i in 0..MODES {
            events[i].push((w / total * given[i], post[i]));
        }
    }
    let mut modes = s.modes;
    let mut mu = [0.0; MODES];
    for i in 0..MODES {
        mu[i] = events[i].iter().map(|e| e.0).sum();
        if mu[i] > 0.0 {
            let parts: Vec<(f64, &Gaussian<N>)> = events[i].iter().map(|(p, g)| (*p, g)).collect();
            modes[i] = moment_match(&parts);
        } else if let Some(e) = events[i].last() {
            // A mode of probability 0: its estimate carries no weight; keep the updated one.
            modes[i] = e.1;
        }
    }
    ImmState::new(modes, mu).ok_or(Error::NonFinite { what: "IMM mode probabilities" })
}

/// `c_i L_i / sum_k c_k L_k` from log-likelihoods (scaled by the largest, so no underflow).
fn mode_posterior(c: [f64; MODES], log_l: [f64; MODES]) -> Result<[f64; MODES], Error> {
    let top = log_l.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !top.is_finite() {
        return Err(Error::NonFinite { what: "IMM mode likelihoods" });
    }
    let un = [c[0] * (log_l[0] - top).exp(), c[1] * (log_l[1] - top).exp()];
    let sum = un[0] + un[1];
    if !(sum > 0.0 && sum.is_finite()) {
        return Err(Error::NonFinite { what: "IMM mode likelihoods" });
    }
    Ok([un[0] / sum, un[1] / sum])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chain_composes_over_time_and_keeps_its_stationary_law() {
        let chain = MarkovChain::from_matrix([[0.95, 0.05], [0.2, 0.8]], 1.0);
        let mul = |a: [[f64; 2]; 2], b: [[f64; 2]; 2]| {
            let mut c = [[0.0; 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    c[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
                }
            }
            c
        };
        let (a, b) = (chain.over(0.03), chain.over(0.07));
        let ab = mul(a, b);
        let direct = chain.over(0.1);
        for i in 0..2 {
            for j in 0..2 {
                assert!((ab[i][j] - direct[i][j]).abs() < 1e-15);
            }
        }
        let pi = chain.stationary();
        let p = chain.over(0.37);
        assert!((pi[0] * p[0][0] + pi[1] * p[1][0] - pi[0]).abs() < 1e-15);
        assert!((pi[0] - 0.8).abs() < 1e-12); // 0.2 / (0.05 + 0.2)
        assert_eq!(chain.over(0.0), [[1.0, 0.0], [0.0, 1.0]]);
        let never = MarkovChain::from_matrix([[1.0, 0.0], [0.0, 1.0]], 1.0);
        assert_eq!(never.over(5.0), [[1.0, 0.0], [0.0, 1.0]]);
    }

    #[test]
    fn the_combination_carries_the_spread_of_the_means() {
        let a = Gaussian { mean: Vector::<N>::zeros(), cov: Matrix::<N, N>::identity() };
        let mut b = a;
        b.mean[0] = 2.0;
        let s = ImmState::new([a, b], [3.0, 1.0]).unwrap();
        assert_eq!(s.probabilities(), [0.75, 0.25]);
        let g = s.combined();
        assert!((g.mean[0] - 0.5).abs() < 1e-15);
        // 1 + 0.75 * 0.5^2 + 0.25 * 1.5^2 = 1.75.
        assert!((g.cov[(0, 0)] - 1.75).abs() < 1e-15);
        assert!(ImmState::new([a, b], [0.0, 0.0]).is_none());
        assert!(ImmState::new([a, b], [f64::NAN, 1.0]).is_none());
    }

    #[test]
    fn the_cv_mode_is_cv_and_carries_the_turn_rate() {
        let cv = ConstantVelocity::new(0.7);
        let mode = CvMode(cv);
        let x = Vector::<N>::from_column_slice(&[1.0, 2.0, 3.0, 4.0, 0.3]);
        let u = Vector::<0>::zeros();
        let y = mode.transition(&x, &u, 0.5);
        let y4 = cv.transition(&x.fixed_rows::<4>(0).into_owned(), &u, 0.5);
        assert_eq!(y.fixed_rows::<4>(0).into_owned(), y4);
        assert_eq!(y[OMEGA], 0.3);
        let q = mode.process_noise(&x, &u, 0.5);
        assert_eq!(q.row(OMEGA).amax(), 0.0);
    }

    mod property {
        use super::*;
        use crate::frames::Point2;
        use crate::stream::SensorId;
        use crate::time::Timestamp;
        use crate::track::config::ImmConfig;
        use crate::track::detection::{Detection, DetectionMeasurement};
        use proptest::prelude::*;

        fn spd(entries: &[f64], floor: f64) -> Matrix<N, N> {
            let a = Matrix::<N, N>::from_fn(|i, j| entries[i * N + j]);
            a * a.transpose() + Matrix::<N, N>::identity() * floor
        }

        fn position(x: f64, y: f64, sigma: f64) -> Measurement {
            let d = Detection {
                systematic_cov: None,
                stamp: Timestamp::ZERO,
                sensor: SensorId::new("cam"),
                class: "car".into(),
                score: 1.0,
                measurement: DetectionMeasurement::Position {
                    position: Point2::new(x, y),
                    cov: Matrix::<2, 2>::identity() * sigma * sigma,
                },
            };
            Measurement::new(0, &d, None).unwrap()
        }

        fn check(s: &ImmState) -> Result<(), TestCaseError> {
            let mu = s.probabilities();
            prop_assert!(mu.iter().all(|p| p.is_finite() && (0.0..=1.0).contains(p)), "{mu:?}");
            prop_assert!((mu[0] + mu[1] - 1.0).abs() < 1e-12, "{mu:?}");
            for g in s.modes().iter().chain(std::iter::once(s.combined())) {
                prop_assert!(g.mean.iter().all(|v| v.is_finite()));
                prop_assert!((g.cov - g.cov.transpose()).amax() == 0.0, "not symmetric");
                prop_assert!(g.cov.cholesky().is_some(), "not positive definite\n{}", g.cov);
            }
            Ok(())
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(300))]

            /// Mode probabilities stay finite, in [0, 1] and summing to 1, and every
            /// covariance symmetric positive definite, over random states, probabilities,
            /// steps, measurements and association weights.
            #[test]
            fn probabilities_and_covariances_stay_valid(
                a in prop::collection::vec(-3.0f64..3.0, 2 * N * N),
                means in prop::collection::vec(-20.0f64..20.0, 2 * N),
                p0 in prop_oneof![Just(0.0), Just(1.0), 0.0f64..1.0],
                stay in (0.5f64..1.0, 0.5f64..1.0),
                steps in prop::collection::vec(
                    (0.0f64..2.0, -30.0f64..30.0, -30.0f64..30.0, 0.05f64..5.0, 0.0f64..1.0),
                    1..8,
                ),
            ) {
                let cfg = ImmConfig {
                    transition: [[stay.0, 1.0 - stay.0], [1.0 - stay.1, stay.1]],
                    ..ImmConfig::default()
                };
                prop_assume!(cfg.transition[0][1] + cfg.transition[1][0] < 1.0);
                let imm = Imm::new(&cfg);
                let mode = |k: usize| Gaussian {
                    mean: Vector::<N>::from_fn(|i, _| means[k * N + i] * if i == OMEGA { 0.02 } else { 1.0 }),
                    cov: spd(&a[k * N * N..(k + 1) * N * N], 1e-3),
                };
                let mut s = ImmState::new([mode(0), mode(1)], [p0, 1.0 - p0]).unwrap();
                check(&s)?;
                for (dt, zx, zy, sigma, w) in steps {
                    s = imm.predict(&s, dt).unwrap();
                    check(&s)?;
                    let z = [position(zx, zy, sigma), position(zy, zx, sigma)];
                    s = if w < 0.3 {
                        update(&s, &z[0]).unwrap()
                    } else {
                        pda_update(&s, &[(0, w), (1, 0.5 * w)], 1.0 - w, &z).unwrap()
                    };
                    check(&s)?;
                }
            }
        }
    }
}
