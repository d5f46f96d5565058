//! The true car: the ego vehicle's sensors as built, drawn (seeded) from their nominal sections
//! and the scenario's `[realism]` figures ([`crate::config::RealismConfig`]).
//!
//! The nominal sections are what the integrator knows and writes into an estimator's
//! configuration; the simulator's sensors sit where [`as_built`] puts them. Evaluation may read
//! the true figures ([`as_built`] is public, like [`crate::roadside_truth`]); nothing writes
//! them beside a log.
//!
//! Every draw comes from the scenario seed's `REALISM` stream in a fixed order (sign camera
//! mount, radar mount, IMU mount, steering offset, then the stamp offsets of the sign camera,
//! radar, CAN and IMU, then the sign camera's lens coefficients `[k1, k2, p1, p2, k3]`), whether
//! or not the sensor is present: turning one sensor off does not change another's truth.

use crate::config::{MountConfig, ScenarioConfig, SensorsConfig};
use crate::rng::{self, SimRng};

/// The ego vehicle's sensors as built: the sensor sections of `cfg` with the true mounts,
/// steering offset, stamp offsets, radar tracker and lens of `cfg.realism` (its nominal sections
/// unchanged when `realism.enabled` is false).
///
/// ```
/// use infraloc_sim::{Scenario, as_built};
/// let sc = Scenario::embedded("passive-10mph-realistic").unwrap();
/// let truth = as_built(sc.config());
/// let nominal = sc.config().sensors.radar.as_ref().unwrap().mount;
/// let true_mount = truth.radar.as_ref().unwrap().mount;
/// assert_ne!(true_mount, nominal); // the realistic world: the radar is off its nominal mount
/// assert!((true_mount.yaw_deg - nominal.yaw_deg).abs() < 5.0);
/// let ideal = as_built(Scenario::embedded("passive-10mph").unwrap().config());
/// assert_eq!(ideal.radar.unwrap().mount, nominal);
/// ```
pub fn as_built(cfg: &ScenarioConfig) -> SensorsConfig {
    let r = &cfg.realism;
    let mut s = cfg.sensors.clone();
    if !r.enabled {
        // The ideal world: the lens is exactly its calibration, as the estimator states it.
        return s;
    }
    let mut rng = rng::rng_for(cfg.seed, rng::stream::REALISM);
    let mut mount = |m: &mut MountConfig| {
        *m = true_mount(m, r.mount_yaw_sigma_deg, r.mount_lever_sigma_m, &mut rng);
    };
    let mut unused = MountConfig::default();
    mount(s.sign_camera.as_mut().map_or(&mut unused, |c| &mut c.mount));
    mount(s.radar.as_mut().map_or(&mut unused, |c| &mut c.mount));
    mount(s.imu.as_mut().map_or(&mut unused, |c| &mut c.mount));
    let steering_offset = rng::normal(&mut rng, r.steering_offset_sigma_deg);
    let mut stamp = || rng::normal(&mut rng, r.stamp_offset_sigma_s);
    let offsets = [stamp(), stamp(), stamp(), stamp()];
    if let Some(c) = s.sign_camera.as_mut() {
        c.clock_offset_s += offsets[0];
    }
    if let Some(c) = s.radar.as_mut() {
        c.clock_offset_s += offsets[1];
        c.object_lag_s += r.radar_object_lag_s;
        c.false_objects_per_frame += r.radar_false_objects_per_frame;
    }
    if let Some(c) = s.can.as_mut() {
        c.clock_offset_s += offsets[2];
        c.steering_offset_deg += steering_offset;
    }
    if let Some(c) = s.imu.as_mut() {
        c.clock_offset_s += offsets[3];
    }
    let lens_error = r.lens_dist_sigma.map(|sigma| rng::normal(&mut rng, sigma));
    if let Some(c) = s.sign_camera.as_mut() {
        for (d, e) in c.dist.iter_mut().zip(lens_error) {
            *d += e;
        }
    }
    s
}

/// A mount drawn around its nominal `m`: yaw + N(0, `yaw_sigma_deg`), each lever-arm axis +
/// N(0, `lever_sigma_m`) (always four draws, in the order yaw, x, y, z).
fn true_mount(
    m: &MountConfig,
    yaw_sigma_deg: f64,
    lever_sigma_m: f64,
    rng: &mut SimRng,
) -> MountConfig {
    let yaw = m.yaw_deg + rng::normal(rng, yaw_sigma_deg);
    let x = m.x_m + rng::normal(rng, lever_sigma_m);
    let y = m.y_m + rng::normal(rng, lever_sigma_m);
    let z = m.z_m + rng::normal(rng, lever_sigma_m);
    MountConfig::new(x, y, z, yaw)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scenario;

    /// The 10 mph thesis run with exactly these `[realism]` keys (the others at their defaults).
    fn scenario(realism: &str) -> Scenario {
        let mut cfg = Scenario::embedded("passive-10mph").unwrap().config().clone();
        cfg.realism = toml::from_str(realism).unwrap();
        Scenario::from_config(cfg).unwrap()
    }

    #[test]
    fn the_ideal_world_is_the_nominal_car_with_its_calibrated_lens() {
        let sc = scenario(
            "enabled = false\nmount_yaw_sigma_deg = 1.0\nstamp_offset_sigma_s = 0.1\n\
             lens_dist_sigma = [0.01, 0.01, 0.001, 0.001, 0.0]",
        );
        let nominal = sc.config().sensors.clone();
        assert_ne!(nominal.sign_camera.as_ref().unwrap().dist, [0.0; 5]);
        assert_eq!(as_built(sc.config()), nominal);
    }

    #[test]
    fn the_true_lens_is_drawn_around_its_calibration() {
        let sigma = [0.005, 0.01, 0.0005, 0.0005, 0.0];
        let sc = scenario(&format!("lens_dist_sigma = {sigma:?}"));
        let nominal = sc.config().sensors.sign_camera.as_ref().unwrap().dist;
        let mut sq = [0.0; 5];
        let n = 300;
        for seed in 0..n {
            let d = as_built(sc.clone().with_seed(seed).config()).sign_camera.unwrap().dist;
            for i in 0..5 {
                sq[i] += (d[i] - nominal[i]).powi(2);
            }
        }
        for i in 0..5 {
            let rms = (sq[i] / n as f64).sqrt();
            if sigma[i] == 0.0 {
                assert_eq!(rms, 0.0, "coefficient {i}");
            } else {
                // 300 draws: the sample sigma is within 12 % of the configured one (3 sigma).
                assert!((rms / sigma[i] - 1.0).abs() < 0.12, "coefficient {i}: {rms}");
            }
        }
    }

    #[test]
    fn mount_errors_have_the_configured_spread_and_are_seeded() {
        let (yaw_sigma, lever_sigma) = (0.5, 0.02);
        let sc = scenario(&format!(
            "mount_yaw_sigma_deg = {yaw_sigma}\nmount_lever_sigma_m = {lever_sigma}"
        ));
        let nominal = sc.config().sensors.clone();
        let (mut yaw2, mut lever2, mut n) = (0.0, 0.0, 0.0);
        for seed in 0..200 {
            let s = as_built(sc.clone().with_seed(seed).config());
            assert_eq!(s, as_built(sc.clone().with_seed(seed).config()), "seeded");
            for (t, m) in [
                (s.sign_camera.unwrap().mount, nominal.sign_camera.as_ref().unwrap().mount),
                (s.radar.unwrap().mount, nominal.radar.as_ref().unwrap().mount),
            ] {
                yaw2 += (t.yaw_deg - m.yaw_deg).powi(2);
                lever2 +=
                    (t.x_m - m.x_m).powi(2) + (t.y_m - m.y_m).powi(2) + (t.z_m - m.z_m).powi(2);
                n += 1.0;
            }
            // Nothing else moved.
            assert_eq!(s.can, nominal.can);
        }
        let yaw_rms = (yaw2 / n).sqrt();
        let lever_rms = (lever2 / (3.0 * n)).sqrt();
        // 400 draws: the sample sigma is within 10 % of the configured one (about 3 sigma).
        assert!((yaw_rms / yaw_sigma - 1.0).abs() < 0.1, "{yaw_rms}");
        assert!((lever_rms / lever_sigma - 1.0).abs() < 0.1, "{lever_rms}");
    }

    #[test]
    fn steering_stamp_and_radar_tracker_effects_land_on_their_sensors() {
        let sc = scenario(
            "steering_offset_sigma_deg = 2.0\nstamp_offset_sigma_s = 0.03\n\
             radar_object_lag_s = 0.1\nradar_false_objects_per_frame = 0.5",
        );
        let nominal = sc.config().sensors.clone();
        let s = as_built(sc.config());
        let (can, radar) = (s.can.unwrap(), s.radar.unwrap());
        let nominal_can = nominal.can.unwrap();
        assert_ne!(can.steering_offset_deg, nominal_can.steering_offset_deg);
        assert!((can.steering_offset_deg - nominal_can.steering_offset_deg).abs() < 10.0);
        for (true_offset, nominal_offset) in [
            (can.clock_offset_s, nominal_can.clock_offset_s),
            (radar.clock_offset_s, nominal.radar.as_ref().unwrap().clock_offset_s),
            (s.sign_camera.unwrap().clock_offset_s, 0.0),
            (s.imu.unwrap().clock_offset_s, 0.0),
        ] {
            let d = true_offset - nominal_offset;
            assert!(d != 0.0 && d.abs() < 0.2, "{d}");
        }
        assert_eq!(radar.object_lag_s, 0.1);
        assert_eq!(radar.false_objects_per_frame, 0.5);
        // Mounts untouched without their sigmas.
        assert_eq!(radar.mount, nominal.radar.unwrap().mount);
    }

    #[test]
    fn a_missing_sensor_does_not_change_another_sensors_truth() {
        let sc = scenario("mount_yaw_sigma_deg = 0.5\nstamp_offset_sigma_s = 0.02");
        let mut no_camera = sc.config().clone();
        no_camera.sensors.sign_camera = None;
        let a = as_built(sc.config());
        let b = as_built(&no_camera);
        assert_eq!(a.radar, b.radar);
        assert_eq!(a.can, b.can);
        assert!(b.sign_camera.is_none());
    }

    #[test]
    fn out_of_range_figures_are_refused_naming_the_key() {
        for (key, bad) in [
            ("mount_yaw_sigma_deg", "-0.1"),
            ("mount_lever_sigma_m", "2.0"),
            ("steering_offset_sigma_deg", "nan"),
            ("stamp_offset_sigma_s", "5.0"),
            ("radar_object_lag_s", "-1.0"),
            ("radar_false_objects_per_frame", "1e9"),
            ("lens_dist_sigma", "[0.0, -0.1, 0.0, 0.0, 0.0]"),
        ] {
            let text = format!("extends = \"passive-10mph\"\n[realism]\n{key} = {bad}\n");
            let e = Scenario::from_toml_str(&text).unwrap_err();
            assert!(e.to_string().contains(&format!("realism.{key}")), "{e}");
        }
        let e =
            Scenario::from_toml_str("extends = \"passive-10mph\"\n[realism]\nmount_yaw = 1.0\n")
                .unwrap_err();
        assert!(e.to_string().contains("mount_yaw"), "{e}");
    }
}
