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
//! - **Box contact point** (a road-side camera's object box): the bottom-centre pixel
//!   `(u, v) = ((u_min + u_max) / 2, v_max)` of a box whose edges carry independent
//!   `N(0, edge_sigma_px)` noise has sigmas `(edge_sigma_px / sqrt 2, edge_sigma_px)`,
//!   uncorrelated ([`box_bottom_centre_sigma_px`]).
//! - **Box bottom vs contact point** (an object box from an elevated camera): the box's bottom
//!   edge is the image of the object's footprint corner nearest the camera, not of the
//!   footprint's centre, so the bottom-centre pixel back-projects to a ground point short of the
//!   centre along the line of sight by `e = (L |cos b| + W |sin b|) / 2` (`L x W` the footprint,
//!   `b` the object's heading relative to the line of sight). With the heading unknown
//!   (uniform), `E[e] = (L + W) / pi` and `E[e^2] = (L^2 + W^2) / 8 + L W / (2 pi)`
//!   ([`box_contact_offset_m`]). Across the line of sight, the box's horizontal centre is the
//!   middle of the bearings of the two footprint corners of extreme bearing, which lie at
//!   different depths: with `a` their half-extent across and `t` the depth of one relative to
//!   the centre, the middle bearing is off by `a t / d^2`, i.e. `a t / d` metres at distance
//!   `d`; over a uniform heading `E[a t] = 0` and
//!   `E[(a t)^2] = (((l^2 - w^2) / 2)^2 + (l w)^2) / 2` (`l, w` the half-length and
//!   half-width; [`box_centre_across_sigma_m`]). The object's height does not enter: the bottom corners are
//!   lower in the image than the top ones from any camera above the object.
//! - **Radar** (road-side or on a vehicle): the azimuth sigma grows toward the edges of the field
//!   of view as the array's effective aperture shrinks with `cos(azimuth)`,
//!   `sigma_az = boresight_sigma / max(cos az, RADAR_EDGE_COS_FLOOR)`
//!   ([`radar_azimuth_sigma_rad`]); the range sigma is a floor plus a part proportional to range
//!   ([`radar_range_sigma_m`]); every sigma grows at low SNR by
//!   `sqrt(1 + knee / snr)` (linear powers; [`radar_low_snr_factor`]).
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

/// Sigmas `(sigma_u, sigma_v)` of a box's bottom-centre pixel when each edge carries
/// independent `N(0, edge_sigma_px)` noise: the centre of two edges, `edge_sigma_px / sqrt 2`,
/// and the bottom edge itself, `edge_sigma_px`, px.
///
/// ```
/// use infraloc_core::models::noise::box_bottom_centre_sigma_px;
/// let (su, sv) = box_bottom_centre_sigma_px(2.0);
/// assert!((su - 2f64.sqrt()).abs() < 1e-15 && sv == 2.0);
/// ```
pub fn box_bottom_centre_sigma_px(edge_sigma_px: f64) -> (f64, f64) {
    (edge_sigma_px / SQRT_2, edge_sigma_px)
}

/// Mean and standard deviation, m, of the distance along the line of sight from the ground
/// point under a box's bottom-centre pixel to the centre of the object's `length_m x width_m`
/// footprint, its heading relative to the line of sight unknown (uniform):
/// `mean = (L + W) / pi`, `sigma^2 = (L^2 + W^2) / 8 + L W / (2 pi) - mean^2`.
///
/// ```
/// use infraloc_core::models::noise::box_contact_offset_m;
/// let (mean, sigma) = box_contact_offset_m(4.5, 1.8); // a car
/// assert!((mean - 2.005).abs() < 1e-3 && (sigma - 0.452).abs() < 1e-3);
/// // A square footprint: between half its side (face on) and half its diagonal.
/// let (m, _) = box_contact_offset_m(1.0, 1.0);
/// assert!(m > 0.5 && m < 0.5 * 2f64.sqrt());
/// ```
pub fn box_contact_offset_m(length_m: f64, width_m: f64) -> (f64, f64) {
    use core::f64::consts::PI;
    let mean = (length_m + width_m) / PI;
    let second = (length_m.powi(2) + width_m.powi(2)) / 8.0 + length_m * width_m / (2.0 * PI);
    (mean, (second - mean * mean).max(0.0).sqrt())
}

/// Sigma, m, of the across-line-of-sight error of a box's horizontal centre at horizontal
/// distance `distance_m` from the camera, for a `length_m x width_m` footprint of unknown
/// heading: `sqrt((((l^2 - w^2) / 2)^2 + (l w)^2) / 2) / d` with `l, w` the half-length and
/// half-width and `d` the distance, no less than the half-diagonal (the law is a far-field
/// approximation).
///
/// ```
/// use infraloc_core::models::noise::box_centre_across_sigma_m;
/// let near = box_centre_across_sigma_m(4.5, 1.8, 14.0); // a car 14 m away: ~0.15 m
/// assert!((near - 0.148).abs() < 1e-3);
/// assert!((box_centre_across_sigma_m(4.5, 1.8, 28.0) - near / 2.0).abs() < 1e-12);
/// ```
pub fn box_centre_across_sigma_m(length_m: f64, width_m: f64, distance_m: f64) -> f64 {
    let (l, w) = (0.5 * length_m, 0.5 * width_m);
    let d = distance_m.max(l.hypot(w));
    ((((l * l - w * w) / 2.0).powi(2) + (l * w).powi(2)) / 2.0).sqrt() / d
}

/// Smallest `cos(azimuth)` in [`radar_azimuth_sigma_rad`]: the azimuth sigma stops growing at
/// 5 x its boresight value (78.5 degrees off boresight), where a real array's angle estimate is
/// dominated by its side lobes and the field of view has ended anyway; without the floor the law
/// diverges at 90 degrees.
pub const RADAR_EDGE_COS_FLOOR: f64 = 0.2;

/// Sigma of a radar azimuth at `azimuth_rad` off boresight, from its boresight sigma:
/// `boresight_sigma_rad / max(cos(azimuth), RADAR_EDGE_COS_FLOOR)`, rad. The effective aperture
/// of a linear array seen from `azimuth` is `cos(azimuth)` of its boresight aperture, and the
/// angle sigma scales with the inverse aperture.
///
/// ```
/// use infraloc_core::models::noise::{radar_azimuth_sigma_rad, RADAR_EDGE_COS_FLOOR};
/// let s0 = 1f64.to_radians();
/// assert_eq!(radar_azimuth_sigma_rad(0.0, s0), s0);
/// assert!((radar_azimuth_sigma_rad(60f64.to_radians(), s0) - 2.0 * s0).abs() < 1e-12);
/// assert_eq!(radar_azimuth_sigma_rad(1.55, s0), s0 / RADAR_EDGE_COS_FLOOR);
/// ```
pub fn radar_azimuth_sigma_rad(azimuth_rad: f64, boresight_sigma_rad: f64) -> f64 {
    boresight_sigma_rad / azimuth_rad.cos().max(RADAR_EDGE_COS_FLOOR)
}

/// Sigma of a radar range: a floor plus a fraction of the range,
/// `floor_m + per_m * range_m`, m.
///
/// ```
/// use infraloc_core::models::noise::radar_range_sigma_m;
/// assert!((radar_range_sigma_m(50.0, 0.1, 0.002) - 0.2).abs() < 1e-15);
/// ```
pub fn radar_range_sigma_m(range_m: f64, floor_m: f64, per_m: f64) -> f64 {
    floor_m + per_m * range_m
}

/// Factor on a radar return's sigmas at `snr_db`: `sqrt(1 + 10^(knee_db / 10) / 10^(snr_db / 10))`
/// (noise-limited estimation: the variance grows as 1 / SNR; at the knee the sigmas are
/// `sqrt 2` times their floors, far above it they are the floors).
///
/// ```
/// use infraloc_core::models::noise::radar_low_snr_factor;
/// assert!((radar_low_snr_factor(15.0, 15.0) - 2f64.sqrt()).abs() < 1e-12);
/// assert!((radar_low_snr_factor(60.0, 15.0) - 1.0).abs() < 1e-4);
/// ```
pub fn radar_low_snr_factor(snr_db: f64, knee_db: f64) -> f64 {
    (1.0 + 10f64.powf((knee_db - snr_db) / 10.0)).sqrt()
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

    /// Monte-Carlo over the heading: the contact offset's mean and sigma.
    #[test]
    fn contact_offset_matches_a_monte_carlo_over_heading() {
        let (l, w) = (4.5, 1.8);
        let n = 100_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for k in 0..n {
            let b = (k as f64 + 0.5) / n as f64 * core::f64::consts::TAU;
            let e = 0.5 * (l * b.cos().abs() + w * b.sin().abs());
            s1 += e;
            s2 += e * e;
        }
        let mean = s1 / n as f64;
        let sigma = (s2 / n as f64 - mean * mean).sqrt();
        let (m, s) = box_contact_offset_m(l, w);
        assert!((m - mean).abs() < 1e-6 && (s - sigma).abs() < 1e-6, "{m} {s} vs {mean} {sigma}");
    }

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
