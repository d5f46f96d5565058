//! Sensor noise laws: the one place where a sensor's raw noise turns into the sigma of what an
//! estimator measures. The simulator's bound (`infraloc_sim::bound`), the estimators and the
//! tests all call these, so a law cannot drift between them.
//!
//! - **Box camera** (a sign or object seen as a pixel box): independent `N(0, edge_sigma_px)`
//!   noise on each box edge. The width `w_p = u_max - u_min` then has sigma
//!   `sqrt(2) edge_sigma_px` and the centre `edge_sigma_px / sqrt(2)`, uncorrelated. A range
//!   from the width, `d = k / w_p`, has sigma `d sqrt(2) edge_sigma_px / w_p`
//!   ([`box_width_range_sigma_m`]; it grows as `d^2`), and the bearing of the centre,
//!   `theta = atan2(cx - u_c, fx)`, has sigma `(edge_sigma_px / sqrt 2) cos^2(theta) / fx`
//!   ([`box_center_bearing_sigma_rad`]).
//! - **Quantised readings** (CAN speed, steering): rounding to a quantum `q` adds the uniform
//!   variance `q^2 / 12` ([`quantisation_variance`]).

use core::f64::consts::SQRT_2;

/// Sigma of a range taken from a box width: `range_m sqrt(2) edge_sigma_px / width_px`, m.
///
/// ```
/// use infraloc_core::models::noise::box_width_range_sigma_m;
/// // A 0.374 m code 40 m away at fx = 1100 px spans ~10 px; 1 px edge noise gives ~5.6 m.
/// let s = box_width_range_sigma_m(40.0, 10.0, 1.0);
/// assert!((s - 40.0 * 2f64.sqrt() / 10.0).abs() < 1e-12);
/// ```
pub fn box_width_range_sigma_m(range_m: f64, width_px: f64, edge_sigma_px: f64) -> f64 {
    range_m * SQRT_2 * edge_sigma_px / width_px
}

/// Sigma of the bearing of a box centre, `(edge_sigma_px / sqrt 2) cos^2(bearing) / fx`, rad.
///
/// ```
/// use infraloc_core::models::noise::box_center_bearing_sigma_rad;
/// let on_axis = box_center_bearing_sigma_rad(0.0, 1000.0, 1.0);
/// assert!((on_axis - 1.0 / 2f64.sqrt() / 1000.0).abs() < 1e-15);
/// assert!(box_center_bearing_sigma_rad(0.5, 1000.0, 1.0) < on_axis);
/// ```
pub fn box_center_bearing_sigma_rad(bearing_rad: f64, fx_px: f64, edge_sigma_px: f64) -> f64 {
    edge_sigma_px / SQRT_2 * bearing_rad.cos().powi(2) / fx_px
}

/// Variance added by rounding a reading to multiples of `quantum`: `quantum^2 / 12`.
///
/// ```
/// use infraloc_core::models::noise::quantisation_variance;
/// assert_eq!(quantisation_variance(0.0), 0.0);
/// assert!((quantisation_variance(0.01) - 1e-4 / 12.0).abs() < 1e-18);
/// ```
pub fn quantisation_variance(quantum: f64) -> f64 {
    quantum.powi(2) / 12.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// Monte-Carlo: noisy box edges give the width-range and centre-bearing sigmas above.
    #[test]
    fn box_laws_match_a_monte_carlo_of_noisy_edges() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (fx, cx, sigma) = (1000.0, 640.0, 1.5);
        let (u_min, u_max): (f64, f64) = (700.0, 740.0); // a 40 px box right of centre
        let k = 40.0 * 30.0; // range 30 m at 40 px
        let noise = Normal::new(0.0, sigma).unwrap();
        let n = 200_000;
        let (mut sr, mut sb) = (0.0, 0.0);
        let theta0 = (cx - 0.5 * (u_min + u_max)).atan2(fx);
        for _ in 0..n {
            let (a, b) = (u_min + noise.sample(&mut rng), u_max + noise.sample(&mut rng));
            let r: f64 = k / (b - a) - 30.0;
            let th = (cx - 0.5 * (a + b)).atan2(fx) - theta0;
            sr += r * r;
            sb += th * th;
        }
        let (sr, sb) = ((sr / n as f64).sqrt(), (sb / n as f64).sqrt());
        let want_r = box_width_range_sigma_m(30.0, 40.0, sigma);
        let want_b = box_center_bearing_sigma_rad(theta0, fx, sigma);
        assert!((sr / want_r - 1.0).abs() < 0.02, "range sigma {sr} vs {want_r}");
        assert!((sb / want_b - 1.0).abs() < 0.02, "bearing sigma {sb} vs {want_b}");
    }
}
