//! Kinematic bicycle model (thesis eq. 2.14-2.18, corrected per docs/design.md 3).
//!
//! State `[x, y, v, psi]` at the centre of mass (ENU metres, m/s, yaw CCW from East), input
//! `u = [a, delta]` (longitudinal acceleration m/s^2, front-wheel steering angle rad).
//! Slip angle `beta = atan(lr / (lf + lr) * tan delta)`; Euler step
//! `x += v cos(psi + beta) dt; y += v sin(psi + beta) dt; v += a dt; psi += v / lr sin(beta) dt`.

use crate::angle::wrap_angle;
use crate::linalg::{Matrix, Vector};
use crate::models::motion::MotionModel;

/// State index: east position of the centre of mass, m.
pub const X: usize = 0;
/// State index: north position of the centre of mass, m.
pub const Y: usize = 1;
/// State index: speed of the centre of mass, m/s.
pub const V: usize = 2;
/// State index: yaw, rad, CCW from East.
pub const PSI: usize = 3;
/// Input index: longitudinal acceleration, m/s^2.
pub const A: usize = 0;
/// Input index: front-wheel steering angle, rad.
pub const DELTA: usize = 1;

/// The kinematic bicycle model with input noise.
///
/// Process noise `Q = B diag(sigma_a^2, sigma_delta^2) B^T + diag(q_floor) * dt`, with
/// `B = df/du` derived properly (docs/design.md 3; the thesis' eq. 2.18 drops d beta / d delta and
/// swaps the columns). The floor (0 allowed) keeps P positive definite at v = 0.
///
/// ```
/// use infraloc_core::models::{KinematicBicycle, MotionModel};
/// use infraloc_core::linalg::Vector;
/// let m = KinematicBicycle::new(1.4, 1.4, 0.5, 0.02);
/// let x = m.transition(&Vector::<4>::new(0.0, 0.0, 10.0, 0.0), &Vector::<2>::new(1.0, 0.0), 0.1);
/// assert!((x[0] - 1.0).abs() < 1e-12 && (x[2] - 10.1).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct KinematicBicycle {
    /// Distance from the centre of mass to the front axle, m.
    pub lf: f64,
    /// Distance from the centre of mass to the rear axle, m.
    pub lr: f64,
    /// Standard deviation of the acceleration input, m/s^2.
    pub sigma_a: f64,
    /// Standard deviation of the steering input, rad.
    pub sigma_delta: f64,
    /// Additive diagonal Q floor per second of dt, in each state component's units squared per
    /// second (`[x, y, v, psi]`). Zero allowed.
    pub q_floor: [f64; 4],
}

impl KinematicBicycle {
    /// A bicycle with axle distances `lf`, `lr` (m), input sigmas and no Q floor.
    pub fn new(lf: f64, lr: f64, sigma_a: f64, sigma_delta: f64) -> Self {
        Self { lf, lr, sigma_a, sigma_delta, q_floor: [0.0; 4] }
    }

    /// The same model with an additive Q floor.
    pub fn with_q_floor(mut self, q_floor: [f64; 4]) -> Self {
        self.q_floor = q_floor;
        self
    }

    /// `k = lr / (lf + lr)`.
    fn k(&self) -> f64 {
        self.lr / (self.lf + self.lr)
    }

    /// Slip angle beta(delta), rad.
    pub fn slip_angle(&self, delta: f64) -> f64 {
        (self.k() * delta.tan()).atan()
    }

    /// d beta / d delta = k sec^2(delta) / (1 + k^2 tan^2 delta).
    pub fn dslip_ddelta(&self, delta: f64) -> f64 {
        let k = self.k();
        let t = delta.tan();
        k * (1.0 + t * t) / (1.0 + k * k * t * t)
    }

    /// Yaw rate v / lr sin(beta), rad/s, at speed `v` and steering `delta`.
    pub fn yaw_rate(&self, v: f64, delta: f64) -> f64 {
        v / self.lr * self.slip_angle(delta).sin()
    }

    /// The front-wheel steering angle that gives `yaw_rate` (rad/s) at speed `v` (m/s): the
    /// inverse of [`Self::yaw_rate`]; 0 when |v| is below 0.1 m/s.
    pub fn steering_for_yaw_rate(&self, v: f64, yaw_rate: f64) -> f64 {
        if v.abs() < 0.1 {
            return 0.0;
        }
        let sb = (yaw_rate * self.lr / v).clamp(-0.99, 0.99);
        (sb.asin().tan() / self.k()).atan()
    }
}

impl MotionModel<4, 2> for KinematicBicycle {
    const ANGLES: &'static [usize] = &[PSI];

    fn transition(&self, x: &Vector<4>, u: &Vector<2>, dt: f64) -> Vector<4> {
        let beta = self.slip_angle(u[DELTA]);
        let (s, c) = (x[PSI] + beta).sin_cos();
        let v = x[V];
        Vector::<4>::new(
            x[X] + v * c * dt,
            x[Y] + v * s * dt,
            v + u[A] * dt,
            wrap_angle(x[PSI] + v / self.lr * beta.sin() * dt),
        )
    }

    fn jacobian_state(&self, x: &Vector<4>, u: &Vector<2>, dt: f64) -> Matrix<4, 4> {
        let beta = self.slip_angle(u[DELTA]);
        let (s, c) = (x[PSI] + beta).sin_cos();
        let v = x[V];
        let mut f = Matrix::<4, 4>::identity();
        f[(X, V)] = c * dt;
        f[(X, PSI)] = -v * s * dt;
        f[(Y, V)] = s * dt;
        f[(Y, PSI)] = v * c * dt;
        f[(PSI, V)] = beta.sin() / self.lr * dt;
        f
    }

    fn jacobian_input(&self, x: &Vector<4>, u: &Vector<2>, dt: f64) -> Matrix<4, 2> {
        let beta = self.slip_angle(u[DELTA]);
        let db = self.dslip_ddelta(u[DELTA]);
        let (s, c) = (x[PSI] + beta).sin_cos();
        let v = x[V];
        let mut b = Matrix::<4, 2>::zeros();
        b[(V, A)] = dt;
        b[(X, DELTA)] = -v * s * dt * db;
        b[(Y, DELTA)] = v * c * dt * db;
        b[(PSI, DELTA)] = v / self.lr * beta.cos() * dt * db;
        b
    }

    fn process_noise(&self, x: &Vector<4>, u: &Vector<2>, dt: f64) -> Matrix<4, 4> {
        let b = self.jacobian_input(x, u, dt);
        let m = Matrix::<2, 2>::new(self.sigma_a.powi(2), 0.0, 0.0, self.sigma_delta.powi(2));
        let mut q = b * m * b.transpose();
        for (i, f) in self.q_floor.iter().enumerate() {
            q[(i, i)] += f * dt;
        }
        q
    }
}
