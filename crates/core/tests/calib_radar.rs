//! Radar extrinsics against SciPy's robust `least_squares` on the shared fixture
//! (`tests/data/scipy/radar_calib_seed42/`, provenance in `tests/data/README.md`) and on seeded
//! problems of other geometry, outlier rate and time offset.

mod calib_support;

use calib_support::{json, normal, numeric_csv, rng, uniform};
use infraloc_core::calib::radar::{RadarCalibConfig, RadarPair, RtkTrack, calibrate_radar};
use infraloc_core::frames::{Enu, Point2, Pose2, Radar};
use nalgebra::{DVector, Rotation2, Vector2};

#[test]
fn matches_scipy_soft_l1_on_the_fixture() {
    let (header, rows) = numeric_csv("scipy/radar_calib_seed42/points.csv");
    assert_eq!(header, ["radar_x_m", "radar_y_m", "x_m", "y_m"]);
    let problem = json("scipy/radar_calib_seed42/problem.json");
    let pairs: Vec<RadarPair> = rows
        .iter()
        .map(|r| RadarPair {
            radar: Point2::new(r[0], r[1]),
            world: Some(Point2::new(r[2], r[3])),
            t_s: None,
        })
        .collect();
    // Without the refit on the inliers: SciPy's minimum (the same loss over every pair).
    let all = RadarCalibConfig { refit_inliers: false, ..RadarCalibConfig::default() };
    let cal_all = calibrate_radar(&pairs, None, &all).unwrap();
    let cal = calibrate_radar(&pairs, None, &RadarCalibConfig::default()).unwrap();
    let truth = &problem["true"];
    let scipy = &problem["scipy"];
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    let pos_err = (cal.px_m - f(truth, "px_m")).hypot(cal.py_m - f(truth, "py_m"));
    let theta_err = (cal.theta_rad.to_degrees() - f(truth, "theta_deg")).abs();
    let gap = (cal_all.px_m - f(scipy, "px_m")).hypot(cal_all.py_m - f(scipy, "py_m"));
    let theta_gap = (cal_all.theta_rad.to_degrees() - f(scipy, "theta_deg")).abs();
    let refit_gap = (cal.px_m - f(scipy, "px_m")).hypot(cal.py_m - f(scipy, "py_m"));
    let refit_theta_gap = (cal.theta_rad - f(scipy, "theta_deg").to_radians()).abs();
    eprintln!(
        "radar fixture: position error {pos_err:.6} m (SciPy {:.6}), theta error {theta_err:.6} deg \
         (SciPy {:.6}); without the refit: gap to SciPy {gap:.2e} m, {theta_gap:.2e} deg; \
         with it {refit_gap:.4} m, {:.4} deg; sigmas {:.4} {:.4} m {:.4} deg; \
         rmse {:.4} m; outliers {:?}",
        f(scipy, "position_error_m"),
        f(scipy, "theta_error_deg"),
        refit_theta_gap.to_degrees(),
        cal.sigma(0),
        cal.sigma(1),
        cal.sigma(2).to_degrees(),
        cal.residual_rmse_m,
        cal.outliers
    );
    assert!(pos_err <= f(scipy, "position_error_m") * 1.01 + 1e-6);
    assert!(theta_err <= f(scipy, "theta_error_deg") * 1.01 + 1e-6);
    assert!(gap < 1e-4 && theta_gap < 1e-4, "not SciPy's minimum: {gap} m {theta_gap} deg");
    // The refit moves the estimate by a fraction of its sigma.
    assert!(
        refit_gap < 0.5 * cal.sigma(0).min(cal.sigma(1)) && refit_theta_gap < 0.5 * cal.sigma(2)
    );
    assert_eq!(cal_all.outliers, cal.outliers);
    let true_outliers: Vec<usize> = problem["outlier_rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    for o in &true_outliers {
        assert!(cal.outliers.contains(o), "true outlier {o} missed: {:?}", cal.outliers);
    }
    assert!(cal.outliers.len() <= true_outliers.len() + 2, "{:?}", cal.outliers);
    assert_eq!(cal.inliers.len() + cal.outliers.len(), pairs.len());
}

/// The fixture's noise model: range sigma 0.10 m + 0.2 %, azimuth 1 deg / cos(az), RTK 1 cm.
fn radar_noise(r: Vector2<f64>, rng: &mut rand_chacha::ChaCha8Rng) -> Vector2<f64> {
    let (range, az) = (r.norm(), r.y.atan2(r.x));
    let range_sigma = 0.10 + 0.002 * range;
    let az_sigma = 1f64.to_radians() / az.cos();
    let (nr, na) = (range + range_sigma * normal(rng), az + az_sigma * normal(rng));
    Vector2::new(nr * na.cos(), nr * na.sin())
}

struct Problem {
    truth: Pose2<Enu, Radar>,
    pairs: Vec<RadarPair>,
    outliers: Vec<usize>,
}

fn random_problem(seed: u64, outlier_rate: f64) -> Problem {
    let mut g = rng(seed);
    let truth = Pose2::<Enu, Radar>::new(
        uniform(&mut g, -50.0, 50.0),
        uniform(&mut g, -50.0, 50.0),
        uniform(&mut g, -3.1, 3.1),
    );
    let n = (uniform(&mut g, 20.0, 100.0)) as usize;
    let max_range = uniform(&mut g, 30.0, 80.0);
    let mut outliers = vec![];
    let pairs = (0..n)
        .map(|i| {
            let range = uniform(&mut g, 5.0, max_range);
            let az = uniform(&mut g, -50f64.to_radians(), 50f64.to_radians());
            let r_true = Point2::<Radar>::new(range * az.cos(), range * az.sin());
            let mut world = (truth * r_true).coords;
            world += Vector2::new(0.01 * normal(&mut g), 0.01 * normal(&mut g));
            let mut r = radar_noise(r_true.coords, &mut g);
            if uniform(&mut g, 0.0, 1.0) < outlier_rate {
                let off = uniform(&mut g, 2.0, 8.0);
                let dir = uniform(&mut g, -std::f64::consts::PI, std::f64::consts::PI);
                r += Rotation2::new(dir) * Vector2::new(off, 0.0);
                outliers.push(i);
            }
            RadarPair {
                radar: Point2::from_coords(r),
                world: Some(Point2::from_coords(world)),
                t_s: None,
            }
        })
        .collect();
    Problem { truth, pairs, outliers }
}

fn normalised_error(est: &DVector<f64>, truth: &DVector<f64>, cov: &nalgebra::DMatrix<f64>) -> f64 {
    let mut e = est - truth;
    e[2] = infraloc_core::angle::wrap_angle(e[2]);
    (e.transpose() * cov.clone().try_inverse().unwrap() * &e)[(0, 0)]
}

#[test]
fn unseen_geometries_and_outlier_rates_are_within_their_sigmas() {
    let runs = 60;
    let mut nees = 0.0;
    let (mut missed, mut total_outliers, mut false_alarms) = (0, 0, 0);
    for seed in 0..runs {
        let rate = [0.0, 0.1, 0.2, 0.3][seed as usize % 4];
        let p = random_problem(1000 + seed, rate);
        let cal = calibrate_radar(&p.pairs, None, &RadarCalibConfig::default()).unwrap();
        let est = DVector::from_vec(vec![cal.px_m, cal.py_m, cal.theta_rad]);
        let truth =
            DVector::from_vec(vec![p.truth.translation.x, p.truth.translation.y, p.truth.yaw]);
        let d2 = normalised_error(&est, &truth, &cal.covariance);
        assert!(d2 < 30.0, "seed {seed}: normalised error {d2}, {cal:?}");
        nees += d2 / runs as f64;
        // Outliers of more than 4 m are found; few good pairs are thrown away.
        let big: Vec<usize> = p
            .outliers
            .iter()
            .copied()
            .filter(|&i| {
                let r = p.pairs[i].radar;
                ((p.truth * r).coords - p.pairs[i].world.unwrap().coords).norm() > 4.0
            })
            .collect();
        total_outliers += big.len();
        missed += big.iter().filter(|i| !cal.outliers.contains(i)).count();
        false_alarms += cal.outliers.iter().filter(|i| !p.outliers.contains(i)).count();
    }
    eprintln!(
        "radar Monte-Carlo: mean normalised error {nees:.2} (3 dof), missed {missed}/{total_outliers} big outliers, {false_alarms} false alarms"
    );
    assert!((2.0..4.2).contains(&nees), "covariance inconsistent: mean NEES {nees}");
    assert!(missed * 20 <= total_outliers, "{missed} of {total_outliers}");
}

#[test]
fn the_time_offset_is_estimated_jointly() {
    let mut nees = 0.0;
    let runs = 12;
    for seed in 0..runs {
        let mut g = rng(500 + seed);
        let truth = Pose2::<Enu, Radar>::new(
            uniform(&mut g, -20.0, 20.0),
            uniform(&mut g, -20.0, 20.0),
            uniform(&mut g, -3.0, 3.0),
        );
        let offset = uniform(&mut g, -0.5, 0.5);
        let speed = uniform(&mut g, 3.0, 8.0);
        // The rover drives a loop through the field of view, out along the road and back in the
        // other lane (one direction alone confounds the offset with a shift along the road), RTK
        // at 10 Hz.
        let centre =
            truth * Point2::<Radar>::new(uniform(&mut g, 20.0, 35.0), uniform(&mut g, -5.0, 5.0));
        let heading = truth.yaw + uniform(&mut g, 1.2, 1.9);
        let (a, b) = (uniform(&mut g, 15.0, 25.0), uniform(&mut g, 3.0, 6.0));
        let omega = speed / a;
        let pos = |t: f64| {
            let (along, side) = (a * (omega * t).sin(), b * (1.0 - (omega * t).cos()));
            Point2::<Enu>::new(
                centre.x() + along * heading.cos() - side * heading.sin(),
                centre.y() + along * heading.sin() + side * heading.cos(),
            )
        };
        let duration = std::f64::consts::TAU / omega;
        let samples: Vec<(f64, Point2<Enu>)> = (0..=(duration * 10.0) as usize)
            .map(|k| (k as f64 * 0.1, pos(k as f64 * 0.1)))
            .collect();
        let track = RtkTrack::new(&samples).unwrap();
        let inv = truth.inverse();
        let mut pairs = vec![];
        let mut t = 1.0;
        while t < duration - 1.0 {
            let r_true = inv * pos(t + offset);
            if r_true.x() > 3.0 {
                let r = radar_noise(r_true.coords, &mut g);
                pairs.push(RadarPair { radar: Point2::from_coords(r), world: None, t_s: Some(t) });
            }
            t += 0.25;
        }
        let cal = calibrate_radar(&pairs, Some(&track), &RadarCalibConfig::default()).unwrap();
        let est =
            DVector::from_vec(vec![cal.px_m, cal.py_m, cal.theta_rad, cal.time_offset_s.unwrap()]);
        let tr =
            DVector::from_vec(vec![truth.translation.x, truth.translation.y, truth.yaw, offset]);
        let d2 = normalised_error(&est, &tr, &cal.covariance);
        assert!(
            (est[3] - offset).abs() < 5.0 * cal.sigma(3) + 1e-3,
            "seed {seed}: offset {} vs {offset} (sigma {})",
            est[3],
            cal.sigma(3)
        );
        nees += d2 / runs as f64;
    }
    eprintln!("radar time offset: mean normalised error {nees:.2} (4 dof)");
    assert!((1.5..9.0).contains(&nees), "{nees}");
}
