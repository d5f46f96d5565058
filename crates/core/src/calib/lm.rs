//! One small dense Levenberg-Marquardt solver that every calibration reuses: Gauss-Newton with
//! damping, Marquardt's diagonal scaling (the damping is `mu diag(J^T J)`, the diagonal kept at
//! its running maximum as MINPACK does) and Nielsen's update of `mu` (H. B. Nielsen, "Damping
//! parameter in Marquardt's method", IMM DTU 1999). An optional robust loss is applied the way
//! SciPy's `least_squares` applies it: with `z = r_i^2` per residual and the loss
//! `rho(z) = C^2 rho0(z / C^2)` (`C = f_scale`), the cost is `0.5 sum rho(z_i)` and each step is a
//! Gauss-Newton step on residuals and Jacobian rows rescaled by
//! `s_i = sqrt(rho' + 2 z rho'')`: `r_i <- rho' r_i / s_i`, `J_i <- s_i J_i`.
//!
//! Parameters that live on a manifold (rotations) are updated through
//! [`LeastSquaresProblem::retract`]; the Jacobian is then the derivative with respect to the
//! step, and so is the covariance [`covariance`] returns.
//!
//! ```
//! use infraloc_core::calib::lm::{LeastSquaresProblem, LmConfig, minimise};
//! use infraloc_core::Error;
//! use nalgebra::{DMatrix, DVector};
//!
//! // Fit y = a exp(b t).
//! struct Exp { t: Vec<f64>, y: Vec<f64> }
//! impl LeastSquaresProblem for Exp {
//!     fn parameter_count(&self) -> usize { 2 }
//!     fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>, Error> {
//!         Ok(DVector::from_iterator(self.t.len(),
//!             self.t.iter().zip(&self.y).map(|(t, y)| x[0] * (x[1] * t).exp() - y)))
//!     }
//!     fn jacobian(&self, x: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
//!         let mut j = DMatrix::zeros(self.t.len(), 2);
//!         for (i, t) in self.t.iter().enumerate() {
//!             j[(i, 0)] = (x[1] * t).exp();
//!             j[(i, 1)] = x[0] * t * (x[1] * t).exp();
//!         }
//!         Ok(j)
//!     }
//! }
//! let t: Vec<f64> = (0..20).map(|i| i as f64 * 0.1).collect();
//! let y = t.iter().map(|t| 2.0 * (-1.5 * t).exp()).collect();
//! let sol = minimise(&Exp { t, y }, DVector::from_vec(vec![1.0, 0.0]), &LmConfig::default()).unwrap();
//! assert!((sol.x[0] - 2.0).abs() < 1e-8 && (sol.x[1] + 1.5).abs() < 1e-8);
//! ```

use nalgebra::{DMatrix, DVector};

use crate::error::Error;

/// SciPy's floor on the squared Jacobian scale of a robust loss (`EPS` in `least_squares`).
const ROBUST_SCALE_FLOOR: f64 = f64::EPSILON;
/// Smallest entry of the Marquardt scaling diagonal, relative to its largest: keeps the damped
/// system solvable when a parameter has (momentarily) no effect on the residuals.
const SCALING_FLOOR: f64 = 1e-12;
/// Damping beyond which no step can reduce the cost any more: the solver stops (at a minimum to
/// the precision of the arithmetic).
const MAX_DAMPING: f64 = 1e32;

/// A nonlinear least-squares problem `min 0.5 sum rho(r_i(x)^2)`.
pub trait LeastSquaresProblem {
    /// The number of parameters (the length of a step).
    fn parameter_count(&self) -> usize;
    /// The residuals at `x`; an error where the model cannot be evaluated (e.g. a point behind
    /// the camera), which the solver treats as a rejected step.
    fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>, Error>;
    /// `d r(retract(x, h)) / d h` at `h = 0`.
    fn jacobian(&self, x: &DVector<f64>) -> Result<DMatrix<f64>, Error>;
    /// `x` moved by the step `h` (default: `x + h`).
    fn retract(&self, x: &DVector<f64>, h: &DVector<f64>) -> DVector<f64> {
        x + h
    }
}

/// The loss applied to each squared residual, SciPy's definitions with `f_scale` `C`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RobustLoss {
    /// Ordinary least squares, `rho(z) = z`.
    Linear,
    /// `rho0(z) = 2 (sqrt(1 + z) - 1)`.
    SoftL1 {
        /// Residual size where the loss turns from quadratic to linear.
        f_scale: f64,
    },
    /// `rho0(z) = z` for `z <= 1`, else `2 sqrt(z) - 1`.
    Huber {
        /// Residual size where the loss turns from quadratic to linear.
        f_scale: f64,
    },
    /// `rho0(z) = ln(1 + z)`.
    Cauchy {
        /// Residual size where the loss turns from quadratic to logarithmic.
        f_scale: f64,
    },
}

impl RobustLoss {
    /// `[rho(z), rho'(z), rho''(z)]` of a squared residual `z`, `f_scale` applied.
    pub fn rho(&self, z: f64) -> [f64; 3] {
        let (c, raw): (f64, fn(f64) -> [f64; 3]) = match *self {
            RobustLoss::Linear => return [z, 1.0, 0.0],
            RobustLoss::SoftL1 { f_scale } => (f_scale, |z| {
                let s = (1.0 + z).sqrt();
                [2.0 * (s - 1.0), 1.0 / s, -0.5 / (s * s * s)]
            }),
            RobustLoss::Huber { f_scale } => (f_scale, |z| {
                if z <= 1.0 {
                    [z, 1.0, 0.0]
                } else {
                    let s = z.sqrt();
                    [2.0 * s - 1.0, 1.0 / s, -0.5 / (z * s)]
                }
            }),
            RobustLoss::Cauchy { f_scale } => (f_scale, |z| {
                let d = 1.0 + z;
                [d.ln(), 1.0 / d, -1.0 / (d * d)]
            }),
        };
        let c2 = c * c;
        let [r0, r1, r2] = raw(z / c2);
        [c2 * r0, r1, r2 / c2]
    }

    /// The cost `0.5 sum rho(r_i^2)`.
    pub fn cost(&self, r: &DVector<f64>) -> f64 {
        0.5 * r.iter().map(|ri| self.rho(ri * ri)[0]).sum::<f64>()
    }

    /// Checks `f_scale` (finite and positive).
    pub fn validate(&self) -> Result<(), Error> {
        let f = match *self {
            RobustLoss::Linear => return Ok(()),
            RobustLoss::SoftL1 { f_scale }
            | RobustLoss::Huber { f_scale }
            | RobustLoss::Cauchy { f_scale } => f_scale,
        };
        if f.is_finite() && f > 0.0 {
            Ok(())
        } else {
            Err(Error::InvalidParameter {
                name: "f_scale",
                value: f,
                expected: "a finite number > 0",
            })
        }
    }

    /// SciPy's rescaling of residuals and Jacobian rows (in place).
    fn rescale(&self, r: &mut DVector<f64>, j: &mut DMatrix<f64>) {
        if *self == RobustLoss::Linear {
            return;
        }
        for i in 0..r.len() {
            let z = r[i] * r[i];
            let [_, r1, r2] = self.rho(z);
            let s = (r1 + 2.0 * r2 * z).max(ROBUST_SCALE_FLOOR).sqrt();
            r[i] *= r1 / s;
            j.row_mut(i).scale_mut(s);
        }
    }
}

/// Stopping rules and the start of the damping.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LmConfig {
    /// Most iterations (accepted or rejected steps).
    pub max_iterations: usize,
    /// Stop when an accepted step reduces the cost by less than `ftol * cost`.
    pub ftol: f64,
    /// Stop when the step is shorter than `xtol * (|x| + xtol)`.
    pub xtol: f64,
    /// Stop when the largest gradient entry is below `gtol`.
    pub gtol: f64,
    /// Initial damping relative to the Marquardt scaling (Nielsen's `tau`).
    pub initial_damping: f64,
    /// The robust loss.
    pub loss: RobustLoss,
}

impl Default for LmConfig {
    /// Tight tolerances (calibration problems are small, and the estimate should be the
    /// minimum, not near it): 200 iterations, `ftol = xtol = 1e-12`, `gtol = 1e-12`,
    /// `tau = 1e-3`, no robust loss.
    fn default() -> Self {
        LmConfig {
            max_iterations: 200,
            ftol: 1e-12,
            xtol: 1e-12,
            gtol: 1e-12,
            initial_damping: 1e-3,
            loss: RobustLoss::Linear,
        }
    }
}

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// The gradient vanished (`gtol`).
    GradientSmall,
    /// The step became negligible (`xtol`), or no step could reduce the cost.
    StepSmall,
    /// The cost stopped decreasing (`ftol`).
    CostReductionSmall,
    /// `max_iterations` used up before any other rule held: not converged.
    MaxIterations,
}

/// How the solver went.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LmReport {
    /// Iterations (accepted and rejected steps).
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
    /// The cost `0.5 sum rho(r^2)` at the start.
    pub initial_cost: f64,
    /// The cost at the solution.
    pub final_cost: f64,
}

impl LmReport {
    /// Whether a convergence rule (not the iteration limit) stopped the solver.
    pub fn converged(&self) -> bool {
        self.termination != Termination::MaxIterations
    }
}

/// The minimiser, with residuals and (unscaled) Jacobian there.
#[derive(Debug, Clone, PartialEq)]
pub struct LmSolution {
    /// The parameters.
    pub x: DVector<f64>,
    /// The residuals at `x` (no loss applied).
    pub residuals: DVector<f64>,
    /// The Jacobian at `x` (no loss applied).
    pub jacobian: DMatrix<f64>,
    /// How it went.
    pub report: LmReport,
}

fn check_finite(r: &DVector<f64>, what: &'static str) -> Result<(), Error> {
    if r.iter().all(|v| v.is_finite()) { Ok(()) } else { Err(Error::NonFinite { what }) }
}

/// Minimises `0.5 sum rho(r_i(x)^2)` from `x0`. Errors: a start where the residuals cannot be
/// evaluated or are not finite, a Jacobian of the wrong shape. Hitting the iteration limit is
/// not an error here: the report says so (`Termination::MaxIterations`) and each solver decides.
pub fn minimise<P: LeastSquaresProblem>(
    problem: &P,
    x0: DVector<f64>,
    cfg: &LmConfig,
) -> Result<LmSolution, Error> {
    cfg.loss.validate()?;
    let n = problem.parameter_count();
    let mut x = x0;
    let mut r = problem.residuals(&x)?;
    check_finite(&r, "residuals at the start")?;
    let mut jac = problem.jacobian(&x)?;
    if jac.ncols() != n || jac.nrows() != r.len() {
        return Err(Error::ShapeMismatch {
            expected_rows: r.len(),
            expected_cols: n,
            rows: jac.nrows(),
            cols: jac.ncols(),
        });
    }
    check_finite(&DVector::from_column_slice(jac.as_slice()), "Jacobian at the start")?;
    let mut cost = cfg.loss.cost(&r);
    let initial_cost = cost;
    let normal_equations = |r: &DVector<f64>, j: &DMatrix<f64>| {
        let (mut rs, mut js) = (r.clone(), j.clone());
        cfg.loss.rescale(&mut rs, &mut js);
        let plain_diagonal = DVector::from_iterator(n, j.column_iter().map(|c| c.norm_squared()));
        (js.transpose() * &js, js.transpose() * rs, plain_diagonal)
    };
    let (mut a, mut g, mut scaling) = normal_equations(&r, &jac);
    let mut mu = cfg.initial_damping;
    let mut nu = 2.0;
    let mut termination = Termination::MaxIterations;
    let mut iterations = 0;
    while iterations < cfg.max_iterations {
        if g.amax() < cfg.gtol {
            termination = Termination::GradientSmall;
            break;
        }
        if mu > MAX_DAMPING {
            termination = Termination::StepSmall;
            break;
        }
        iterations += 1;
        let floor = SCALING_FLOOR * scaling.max().max(SCALING_FLOOR);
        let mut damped = a.clone();
        for k in 0..n {
            damped[(k, k)] += mu * scaling[k].max(floor);
        }
        let Some(chol) = damped.cholesky() else {
            mu *= nu;
            nu *= 2.0;
            continue;
        };
        let h = -chol.solve(&g);
        if h.norm() <= cfg.xtol * (x.norm() + cfg.xtol) {
            termination = Termination::StepSmall;
            break;
        }
        let x_new = problem.retract(&x, &h);
        let trial = problem.residuals(&x_new).ok().filter(|rn| rn.iter().all(|v| v.is_finite()));
        let predicted = -(g.dot(&h) + 0.5 * h.dot(&(&a * &h)));
        let accepted = trial.and_then(|r_new| {
            let cost_new = cfg.loss.cost(&r_new);
            let gain = (cost - cost_new) / predicted;
            (cost_new.is_finite() && predicted > 0.0 && gain > 0.0)
                .then_some((r_new, cost_new, gain))
        });
        match accepted {
            Some((r_new, cost_new, gain)) => {
                let j_new = problem.jacobian(&x_new)?;
                if j_new.iter().any(|v| !v.is_finite()) {
                    return Err(Error::NonFinite { what: "Jacobian" });
                }
                let reduction = cost - cost_new;
                let old_cost = cost;
                x = x_new;
                r = r_new;
                jac = j_new;
                cost = cost_new;
                let plain_diagonal;
                (a, g, plain_diagonal) = normal_equations(&r, &jac);
                scaling = scaling.zip_map(&plain_diagonal, f64::max);
                mu *= (1.0 - (2.0 * gain - 1.0).powi(3)).max(1.0 / 3.0);
                nu = 2.0;
                if reduction <= cfg.ftol * old_cost {
                    termination = Termination::CostReductionSmall;
                    break;
                }
            }
            None => {
                mu *= nu;
                nu *= 2.0;
            }
        }
    }
    Ok(LmSolution {
        x,
        residuals: r,
        jacobian: jac,
        report: LmReport { iterations, termination, initial_cost, final_cost: cost },
    })
}

/// The parameter covariance `(J^T J)^-1 s^2` with the residual variance
/// `s^2 = sum r^2 / (m - n)` (m residuals, n parameters), and `s^2`. Give it the rows of the
/// inliers only, unscaled. An error when the residuals leave no redundancy (`m <= n`) or the
/// parameters are not determined (`J^T J` singular).
pub fn covariance(j: &DMatrix<f64>, r: &DVector<f64>) -> Result<(DMatrix<f64>, f64), Error> {
    let (m, n) = (j.nrows(), j.ncols());
    if m <= n {
        return Err(Error::CalibrationInput {
            input: "residuals",
            message: format!("{m} residuals cannot estimate {n} parameters with their variance"),
        });
    }
    let s2 = r.norm_squared() / (m - n) as f64;
    let inv = (j.transpose() * j).cholesky().map(|c| c.inverse()).ok_or_else(|| {
        Error::CalibrationInput {
            input: "residuals",
            message: "the parameters are not determined by the data (J^T J is singular)".into(),
        }
    })?;
    let cov = inv * s2;
    check_finite(&DVector::from_column_slice(cov.as_slice()), "parameter covariance")?;
    Ok((cov, s2))
}

/// The covariance of an M-estimate (a robust loss) that also holds when the residuals' noise
/// differs between groups in a way the unweighted fit does not model (a radar's lateral noise
/// growing with range): the sandwich (Huber 1967; HC1 small-sample factor)
/// `A^-1 (sum_g s_g s_g^T) A^-1 m / (m - n)` with `A = sum_i (rho' + 2 z rho'') J_i^T J_i`
/// and `s_g = sum_{i in g} rho'(z_i) r_i J_i^T` over groups of `group` consecutive residuals
/// (2 for 2-D vector residuals; `z = r^2`). With [`RobustLoss::Linear`] it is the plain
/// heteroscedasticity-robust covariance. Give it the inlier rows. Same errors as [`covariance`].
pub fn sandwich_covariance(
    j: &DMatrix<f64>,
    r: &DVector<f64>,
    group: usize,
    loss: &RobustLoss,
) -> Result<DMatrix<f64>, Error> {
    let (m, n) = (j.nrows(), j.ncols());
    covariance(j, r)?; // the same checks: redundancy and a regular J^T J
    let mut bread = DMatrix::zeros(n, n);
    let mut meat = DMatrix::zeros(n, n);
    let group = group.max(1);
    for start in (0..m).step_by(group) {
        let mut s = DVector::zeros(n);
        for i in start..(start + group).min(m) {
            let z = r[i] * r[i];
            let [_, r1, r2] = loss.rho(z);
            let ji = j.row(i).transpose();
            bread += (r1 + 2.0 * r2 * z).max(0.0) * &ji * ji.transpose();
            s += r1 * r[i] * ji;
        }
        meat += &s * s.transpose();
    }
    let bread_inv =
        bread.cholesky().map(|c| c.inverse()).ok_or_else(|| Error::CalibrationInput {
            input: "residuals",
            message: "the parameters are not determined by the inliers (robust Hessian singular)"
                .into(),
        })?;
    let cov = &bread_inv * meat * &bread_inv * (m as f64 / (m - n) as f64);
    check_finite(&DVector::from_column_slice(cov.as_slice()), "parameter covariance")?;
    Ok(cov)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A line fit y = a + b t with some residuals far off.
    struct Line {
        t: Vec<f64>,
        y: Vec<f64>,
    }

    impl LeastSquaresProblem for Line {
        fn parameter_count(&self) -> usize {
            2
        }
        fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>, Error> {
            Ok(DVector::from_iterator(
                self.t.len(),
                self.t.iter().zip(&self.y).map(|(t, y)| x[0] + x[1] * t - y),
            ))
        }
        fn jacobian(&self, _x: &DVector<f64>) -> Result<DMatrix<f64>, Error> {
            Ok(DMatrix::from_fn(self.t.len(), 2, |i, k| if k == 0 { 1.0 } else { self.t[i] }))
        }
    }

    fn line_with_outliers() -> Line {
        let t: Vec<f64> = (0..40).map(f64::from).collect();
        let y = t
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let noise = 0.05 * ((i * 7919 % 13) as f64 / 6.0 - 1.0);
                let outlier = if i % 10 == 3 { 25.0 } else { 0.0 };
                1.0 + 0.5 * t + noise + outlier
            })
            .collect();
        Line { t, y }
    }

    #[test]
    fn the_loss_derivatives_match_differences() {
        for loss in [
            RobustLoss::Linear,
            RobustLoss::SoftL1 { f_scale: 0.3 },
            RobustLoss::Huber { f_scale: 1.5 },
            RobustLoss::Cauchy { f_scale: 2.0 },
        ] {
            for z in [0.01, 0.5, 3.0, 40.0] {
                let [_, r1, r2] = loss.rho(z);
                let h = 1e-6 * z;
                let d0 = (loss.rho(z + h)[0] - loss.rho(z - h)[0]) / (2.0 * h);
                let d1 = (loss.rho(z + h)[1] - loss.rho(z - h)[1]) / (2.0 * h);
                assert!((d0 - r1).abs() < 1e-6 * (1.0 + r1.abs()), "{loss:?} {z}");
                assert!((d1 - r2).abs() < 1e-5 * (1.0 + r2.abs()), "{loss:?} {z}");
            }
        }
    }

    #[test]
    fn a_robust_loss_ignores_outliers_that_pull_least_squares() {
        let p = line_with_outliers();
        let x0 = DVector::from_vec(vec![0.0, 0.0]);
        let ls = minimise(&p, x0.clone(), &LmConfig::default()).unwrap();
        assert!(ls.report.converged());
        assert!((ls.x[0] - 1.0).abs() > 1.0, "outliers should pull least squares: {}", ls.x);
        for loss in [
            RobustLoss::SoftL1 { f_scale: 0.1 },
            RobustLoss::Huber { f_scale: 0.1 },
            RobustLoss::Cauchy { f_scale: 0.1 },
        ] {
            let cfg = LmConfig { loss, ..LmConfig::default() };
            let sol = minimise(&p, x0.clone(), &cfg).unwrap();
            assert!(sol.report.converged() && sol.report.final_cost < sol.report.initial_cost);
            assert!(
                (sol.x[0] - 1.0).abs() < 0.1 && (sol.x[1] - 0.5).abs() < 0.01,
                "{loss:?} {} {:?}",
                sol.x,
                sol.report
            );
        }
    }

    #[test]
    fn covariance_matches_the_textbook_line_fit() {
        let mut p = line_with_outliers();
        p.y = p.t.iter().enumerate().map(|(i, t)| 1.0 + 0.5 * t + 0.1 * (i % 3) as f64).collect();
        let sol = minimise(&p, DVector::zeros(2), &LmConfig::default()).unwrap();
        let (cov, s2) = covariance(&sol.jacobian, &sol.residuals).unwrap();
        // var(b) = s^2 / sum (t - mean)^2.
        let mean = p.t.iter().sum::<f64>() / p.t.len() as f64;
        let sxx: f64 = p.t.iter().map(|t| (t - mean).powi(2)).sum();
        assert!((cov[(1, 1)] - s2 / sxx).abs() < 1e-12 * (1.0 + cov[(1, 1)]));
        let few = covariance(&DMatrix::zeros(2, 2), &DVector::zeros(2));
        assert!(matches!(few, Err(Error::CalibrationInput { .. })));
        let singular = covariance(&DMatrix::from_element(5, 2, 1.0), &DVector::zeros(5));
        assert!(matches!(singular, Err(Error::CalibrationInput { .. })));
    }

    #[test]
    fn a_nan_start_and_a_bad_f_scale_are_errors() {
        let mut p = line_with_outliers();
        p.y[0] = f64::NAN;
        let r = minimise(&p, DVector::zeros(2), &LmConfig::default());
        assert!(matches!(r, Err(Error::NonFinite { .. })));
        let cfg = LmConfig { loss: RobustLoss::SoftL1 { f_scale: 0.0 }, ..LmConfig::default() };
        let r = minimise(&line_with_outliers(), DVector::zeros(2), &cfg);
        assert!(matches!(r, Err(Error::InvalidParameter { name: "f_scale", .. })));
        let cfg = LmConfig { max_iterations: 1, ..LmConfig::default() };
        let r = minimise(
            &Line { t: vec![0.0, 1.0, 2.0], y: vec![0.0, 1.0, 4.0] },
            DVector::zeros(2),
            &cfg,
        );
        assert_eq!(r.unwrap().report.termination, Termination::MaxIterations);
    }
}
