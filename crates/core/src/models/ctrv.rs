//! Constant turn rate and velocity (CTRV / coordinated turn) model.

use crate::angle::wrap_angle;
use crate::linalg::{Matrix, Vector};
use crate::models::motion::MotionModel;

/// State index: east position, m.
pub const X: usize = 0;
/// State index: north position, m.
pub const Y: usize = 1;
/// State index: speed along the heading, m/s.
pub const V: usize = 2;
/// State index: yaw (CCW from East), rad.
pub const PSI: usize = 3;
/// State index: yaw rate, rad/s.
pub const OMEGA: usize = 4;

/// Below this |omega dt| the closed-form arc terms switch to their Taylor series (smooth
/// through omega = 0, truncation error ~ (omega dt)^3 / 24 relative).
const SMALL_TURN: f64 = 1e-3;

/// CTRV, state `[x, y, v, psi, omega]`, no input.
///
/// Noise: white longitudinal acceleration (`accel_var`, (m/s^2)^2) and white yaw acceleration
/// (`yaw_accel_var`, (rad/s^2)^2) held constant over a step, plus an additive diagonal floor.
///
/// ```
/// use infraloc_core::models::{Ctrv, MotionModel};
/// use infraloc_core::linalg::Vector;
/// let m = Ctrv::new(0.5, 0.1);
/// // Quarter circle of radius 10 m: v = 10 m/s, omega = pi/2 rad/s for 1 s.
/// let x = Vector::<5>::from_column_slice(&[0.0, 0.0, 10.0, 0.0, std::f64::consts::FRAC_PI_2]);
/// let y = m.transition(&x, &Vector::<0>::zeros(), 1.0);
/// let r = 10.0 / std::f64::consts::FRAC_PI_2;
/// assert!((y[0] - r).abs() < 1e-9 && (y[1] - r).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Ctrv {
    /// Longitudinal acceleration variance, (m/s^2)^2.
    pub accel_var: f64,
    /// Yaw acceleration variance, (rad/s^2)^2.
    pub yaw_accel_var: f64,
    /// Additive diagonal floor on Q per second of dt (units of each state component squared per
    /// second); keeps P positive definite when the noise Jacobian is rank deficient.
    pub q_floor: [f64; 5],
}

impl Ctrv {
    /// A CTRV model with the given acceleration variances and a 1e-9 floor.
    pub fn new(accel_var: f64, yaw_accel_var: f64) -> Self {
        Self { accel_var, yaw_accel_var, q_floor: [1e-9; 5] }
    }
}

/// Arc terms A = (sin(psi + w dt) - sin psi) / w, B = (cos psi - cos(psi + w dt)) / w and their
/// derivatives in w, all smooth through w = 0.
fn arc_terms(psi: f64, w: f64, dt: f64) -> (f64, f64, f64, f64) {
    let (s, c) = psi.sin_cos();
    if (w * dt).abs() < SMALL_TURN {
        let a = dt * c - 0.5 * w * dt * dt * s - w * w * dt.powi(3) / 6.0 * c;
        let b = dt * s + 0.5 * w * dt * dt * c - w * w * dt.powi(3) / 6.0 * s;
        let da = -0.5 * dt * dt * s - w * dt.powi(3) / 3.0 * c;
        let db = 0.5 * dt * dt * c - w * dt.powi(3) / 3.0 * s;
        (a, b, da, db)
    } else {
        let (s1, c1) = (psi + w * dt).sin_cos();
        let a = (s1 - s) / w;
        let b = (c - c1) / w;
        let da = (dt * c1 - a) / w;
        let db = (dt * s1 - b) / w;
        (a, b, da, db)
    }
}

impl MotionModel<5, 0> for Ctrv {
    const ANGLES: &'static [usize] = &[PSI];

    fn transition(&self, x: &Vector<5>, _u: &Vector<0>, dt: f64) -> Vector<5> {
        let (a, b, _, _) = arc_terms(x[PSI], x[OMEGA], dt);
        let mut y = *x;
        y[X] += x[V] * a;
        y[Y] += x[V] * b;
        y[PSI] = wrap_angle(x[PSI] + x[OMEGA] * dt);
        y
    }

    fn jacobian_state(&self, x: &Vector<5>, _u: &Vector<0>, dt: f64) -> Matrix<5, 5> {
        let (a, b, da, db) = arc_terms(x[PSI], x[OMEGA], dt);
        let v = x[V];
        let mut f = Matrix::<5, 5>::identity();
        f[(X, V)] = a;
        f[(X, PSI)] = -v * b;
        f[(X, OMEGA)] = v * da;
        f[(Y, V)] = b;
        f[(Y, PSI)] = v * a;
        f[(Y, OMEGA)] = v * db;
        f[(PSI, OMEGA)] = dt;
        f
    }

    fn jacobian_input(&self, _x: &Vector<5>, _u: &Vector<0>, _dt: f64) -> Matrix<5, 0> {
        Matrix::<5, 0>::zeros()
    }

    fn process_noise(&self, x: &Vector<5>, _u: &Vector<0>, dt: f64) -> Matrix<5, 5> {
        let (s, c) = x[PSI].sin_cos();
        let h = 0.5 * dt * dt;
        let mut g = Matrix::<5, 2>::zeros();
        g[(X, 0)] = h * c;
        g[(Y, 0)] = h * s;
        g[(V, 0)] = dt;
        g[(PSI, 1)] = h;
        g[(OMEGA, 1)] = dt;
        let qn = Matrix::<2, 2>::new(self.accel_var, 0.0, 0.0, self.yaw_accel_var);
        let mut q = g * qn * g.transpose();
        for (i, f) in self.q_floor.iter().enumerate() {
            q[(i, i)] += f * dt;
        }
        q
    }
}
