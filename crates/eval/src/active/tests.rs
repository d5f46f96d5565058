// The consistency tallies below are (sensor, figures) tuples local to each test.
#![allow(clippy::type_complexity)]
use super::*;

/// One seed of the single-lane run through the whole chain: every camera calibrates (the
/// poorly surveyed cameras 1 and 4 on the looser threshold or better), the road users are
/// tracked, and every figure is finite and within loose bounds that a broken chain fails.
#[test]
fn one_single_lane_seed_runs_through_the_chain() {
    let spec = ActiveSpec::embedded("active-single-lane", 1, Method::Infraloc).unwrap();
    let run = run_active(&spec).unwrap();
    assert_eq!(run.calibrations.cameras.len(), 4);
    for c in &run.calibrations.cameras {
        assert!(c.intrinsics_rmse_px < 1.0 && c.inliers >= 6, "{c:?}");
    }
    // The radar under camera 1 calibrates from its pairs, its position known to decimetres.
    assert_eq!(run.calibrations.radars.len(), 1);
    let r = &run.calibrations.radars[0];
    assert!(r.inliers >= 10 && r.extrinsics.sigma_px_m.is_some_and(|s| s < 1.0), "{r:?}");
    assert!(run.chain.scans > 1000 && run.chain.late_frames == 0, "{:?}", run.chain);
    assert!(run.chain.confirmed_tracks >= 2, "{:?}", run.chain);
    let s = &run.score;
    eprintln!(
        "{:?}\nGOSPA {:.2} MOTA {:.3} HOTA {:.3} spurious {} base {:?}",
        s.ego,
        s.mot.gospa_mean,
        s.mot.clear.mota,
        s.mot.hota,
        s.mot.tracks.spurious_tracks,
        s.base_station_coverage
    );
    assert!(s.mot.hota > 0.3 && s.mot.hota <= 1.0, "HOTA {}", s.mot.hota);
    // GOSPA grows by c / 2 = 5 m per false track: bounded only by the clutter a broken chain
    // would confirm.
    assert!(s.mot.gospa_mean > 0.0 && s.mot.gospa_mean < 50.0, "{}", s.mot.gospa_mean);
    assert!(s.mot.clear.mota.is_finite() && s.mot.clear.mota <= 1.0);
    assert!(s.mot.clear.motp_m.is_some_and(|m| m < 3.0), "{:?}", s.mot.clear.motp_m);
    // The ego vehicle is matched most of the time it is in a camera's view, within metres.
    let (long, lat) = (s.ego.rmse_long_m.unwrap(), s.ego.rmse_lat_m.unwrap());
    assert!(long.is_finite() && long < 5.0 && lat < 2.0, "{:?}", s.ego);
    assert!(s.ego.matched_steps > s.ego.truth_steps / 4, "{:?}", s.ego);
    assert!(s.base_station_coverage.is_some_and(|c| (0.0..=1.0).contains(&c)));
    assert!(s.mot.nees_mean.is_some_and(f64::is_finite));
    assert!(!run.tracks.is_empty());
}

/// The in-memory pack refuses a camera that no calibration produced, naming its key.
#[test]
fn a_camera_without_calibration_is_named() {
    let scenario = Scenario::embedded("active-single-lane").unwrap();
    let mut cals = calibrate_scenario(&scenario).unwrap();
    cals.cameras.retain(|c| c.camera != "cam3");
    let e = calibrated_pack(&scenario, &cals, Method::Infraloc).unwrap_err().to_string();
    assert!(e.contains("unit[2].camera") && e.contains("cam3"), "{e}");
}

/// Per camera and seed: the calibrated centre's error and NEES (3 dof), and the NEES (2 dof) of
/// a car's detection at ranges along the road, end to end through the pack's front-end (its
/// covariance holds the pixel noise, the contact spread and the pose covariance) against the
/// car's true centre, its box made through the simulator's true camera. The truth is used only
/// here, to score.
fn calibration_consistency(
    scenario: &Scenario,
    seed: u64,
) -> Vec<(String, f64, f64, Vec<(f64, f64, f64)>)> {
    use infraloc_core::frames::Point3;
    use infraloc_core::pack::{FrameOutcome, contact::cuboid_box};
    use infraloc_core::stream::{BoxDetection, FrameData, SensorFrame, SensorId};
    use infraloc_core::time::Timestamp;
    use infraloc_core::track::DetectionMeasurement;
    use infraloc_sim::RoadsideTruth;
    use nalgebra::{Matrix3, Vector2};
    let scenario = scenario.clone().with_seed(seed);
    let cals = calibrate_scenario(&scenario).unwrap();
    let pack = calibrated_pack(&scenario, &cals, Method::Infraloc).unwrap();
    let truth = infraloc_sim::roadside_truth(&scenario);
    let road = infraloc_sim::road_at(&scenario);
    let mut out = Vec::new();
    for pole in &scenario.config().poles {
        let Some(cam) = &pole.camera else { continue };
        let Some(cal) = cals.cameras.iter().find(|c| c.camera == cam.name) else { continue };
        let Some((model, pose)) = truth.iter().find_map(|t| match t {
            RoadsideTruth::Camera { name, model, enu_from_optical } if *name == cam.name => {
                Some((*model, *enu_from_optical))
            }
            _ => None,
        }) else {
            continue;
        };
        let est = cal.pose.enu_from_optical();
        let cov = cal.pose.pose_covariance_matrix().unwrap();
        let e = est.origin().coords - pose.origin().coords;
        let pc = Matrix3::from_fn(|i, j| cov[(3 + i, 3 + j)]);
        let centre_nees = pc.try_inverse().map_or(f64::NAN, |i| (e.transpose() * i * e)[0]);
        let optical_from_enu = pose.inverse();
        let mut far = Vec::new();
        for d in
            [-250.0, -200.0, -150.0, -100.0, -60.0, -30.0, 30.0, 60.0, 100.0, 150.0, 200.0, 250.0]
        {
            let ([x, y], yaw) = road(pole.s_m + d, 0.0);
            let Ok(b) = cuboid_box(
                &model,
                &optical_from_enu,
                Vector2::new(x, y),
                yaw,
                (4.5, 1.8, 1.5),
                0.0,
            ) else {
                continue;
            };
            if !(model.contains(Vector2::new(b.u_min, b.v_min))
                && model.contains(Vector2::new(b.u_max, b.v_max)))
            {
                continue;
            }
            let det = BoxDetection { class: "car".into(), score: 0.9, bbox: b };
            let frame = SensorFrame {
                stamp: Timestamp::from_nanos(0),
                sensor: SensorId::new(cam.name.as_str()),
                data: FrameData::CameraDetections(vec![det]),
            };
            let FrameOutcome::Scan(o) = pack.scan(&frame) else { continue };
            let Some(det) = o.scan.detections.first() else { continue };
            let DetectionMeasurement::Position { position, cov } = &det.measurement else {
                continue;
            };
            let r = Vector2::new(position.x() - x, position.y() - y);
            let nees = cov.try_inverse().map_or(f64::NAN, |i| (r.transpose() * i * r)[0]);
            let range =
                (Point3::<infraloc_core::frames::Enu>::new(x, y, 0.0) - pose.origin()).norm();
            far.push((range, r.norm(), nees));
        }
        out.push((cam.name.clone(), e.norm(), centre_nees, far));
    }
    out
}

/// The calibration consistency over seeds (ignored: a measurement, `INFRALOC_MC_SEEDS` seeds,
/// default 10), printed per camera: median centre error, mean centre NEES (3 if consistent),
/// and per range band the median error and mean NEES (2 if consistent).
#[test]
#[ignore]
fn calibration_consistency_over_seeds() {
    let seeds: u64 =
        std::env::var("INFRALOC_MC_SEEDS").ok().and_then(|s| s.parse().ok()).unwrap_or(10);
    let scenario = Scenario::embedded("active-single-lane").unwrap();
    let mut by_cam: std::collections::BTreeMap<String, (Vec<f64>, Vec<f64>, Vec<(f64, f64, f64)>)> =
        Default::default();
    for seed in 1..=seeds {
        for (cam, err, nees, far) in calibration_consistency(&scenario, seed) {
            let e = by_cam.entry(cam).or_default();
            e.0.push(err);
            e.1.push(nees);
            e.2.extend(far);
        }
    }
    for (cam, (err, nees, far)) in by_cam {
        let mut err = err;
        let n = nees.len() as f64;
        println!(
            "{cam}: {} seeds, centre error median {:.3} m, centre NEES mean {:.2} (3)",
            err.len(),
            crate::passive::median(&mut err),
            nees.iter().sum::<f64>() / n
        );
        for (lo, hi) in [(0.0, 50.0), (50.0, 120.0), (120.0, 180.0), (180.0, 300.0)] {
            let band: Vec<&(f64, f64, f64)> =
                far.iter().filter(|f| f.0 >= lo && f.0 < hi).collect();
            if band.is_empty() {
                continue;
            }
            let mut e: Vec<f64> = band.iter().map(|f| f.1).collect();
            let mut nn: Vec<f64> = band.iter().map(|f| f.2).collect();
            println!(
                "  range {lo:>3}-{hi:<3} m: {:>3} samples, error median {:.2} m, NEES mean {:.1} median {:.1} (2)",
                band.len(),
                crate::passive::median(&mut e),
                nn.iter().sum::<f64>() / nn.len() as f64,
                crate::passive::median(&mut nn)
            );
        }
    }
}

/// A camera that does not calibrate is left out of the pack, its pole's radar kept (the
/// documented recovery of `calibrate_scenario`), and the run goes on with the others.
#[test]
fn an_uncalibrated_camera_is_left_out_and_reported() {
    let scenario = Scenario::embedded("active-single-lane").unwrap();
    let mut cals = calibrate_scenario(&scenario).unwrap();
    assert!(cals.uncalibrated.is_empty(), "{:?}", cals.uncalibrated);
    cals.cameras.retain(|c| c.camera != "cam1");
    cals.uncalibrated.push(Uncalibrated { sensor: "cam1".into(), reason: "test".into() });
    let pack = calibrated_pack(&scenario, &cals, Method::Infraloc).unwrap();
    assert_eq!(pack.cameras().len(), 3);
    assert!(!pack.cameras().keys().any(|k| k.as_str() == "cam1"));
    assert_eq!(cals.uncalibrated_sensors(), vec!["cam1".to_string()]);
    assert!(!cals.is_calibrated("cam1") && cals.is_calibrated("cam2"));
}

/// The box-bottom correction recovers the camera's pose from box bottoms paired with the
/// vehicle's centre, where the plain fit is pulled off by the contact offset (recovery test on
/// noise-free synthetic points of the thesis geometry).
#[test]
fn the_box_bottom_correction_recovers_the_pose() {
    use infraloc_core::calib::pnp::{ControlPoint, PnpConfig};
    use infraloc_core::frames::{Enu, Optical, Point3, Pose3};
    use infraloc_core::models::camera::{CameraModel, Intrinsics, camera_from_optical};
    use infraloc_core::pack::contact::cuboid_box;
    use nalgebra::Vector2;
    let cam = CameraModel::pinhole(Intrinsics {
        fx: 1400.0,
        fy: 1400.0,
        cx: 960.0,
        cy: 540.0,
        width: 1920,
        height: 1080,
    });
    let enu_from_camera =
        Pose3::<Enu, _>::from_xyz_rpy(0.0, -4.5, 5.5, 0.0, 10f64.to_radians(), 5f64.to_radians());
    let truth: Pose3<Enu, Optical> = enu_from_camera * camera_from_optical();
    let optical_from_enu = truth.inverse();
    let size = (4.5, 1.8, 1.5);
    // A cluster of positions 25-35 m ahead in two lanes, as a poorly surveyed camera's.
    let points: Vec<ControlPoint> = (0..8)
        .map(|i| {
            let c = Vector2::new(25.0 + 1.5 * f64::from(i), if i % 2 == 0 { 0.0 } else { 3.66 });
            let b = cuboid_box(&cam, &optical_from_enu, c, 0.0, size, 0.0).unwrap();
            ControlPoint {
                pixel: Vector2::new(0.5 * (b.u_min + b.u_max), b.v_max),
                world: Point3::new(c.x, c.y, 0.0),
            }
        })
        .collect();
    let vehicle = CalibrationVehicle { size_m: size, road_yaw_rad: 0.0 };
    let cfg = PnpConfig::default();
    let plain = calibrate::solve_camera_pose(&points, &cam, &cfg, None).unwrap();
    let fixed = calibrate::solve_camera_pose(&points, &cam, &cfg, Some(&vehicle)).unwrap();
    let err = |p: &Pose3<Enu, Optical>| (p.origin().coords - truth.origin().coords).norm();
    assert!(err(&plain.enu_from_optical) > 0.5, "plain {}", err(&plain.enu_from_optical));
    assert!(err(&fixed.enu_from_optical) < 0.02, "corrected {}", err(&fixed.enu_from_optical));
}
