//! `infraloc calibrate ...` end to end on the built binary: the reference fixtures
//! (`tests/data/opencv/`, `tests/data/scipy/`, provenance in `tests/data/README.md`) with
//! `--json` and `--out`, and bad input named in the error.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use infraloc_core::calib::files::{CameraIntrinsicsFile, CameraPoseFile, RadarExtrinsicsFile};
use serde_json::Value;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(rel)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("infraloc-calibrate-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn infraloc(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_infraloc")).args(args).output().unwrap()
}

/// `infraloc calibrate camera --points CP --intrinsics CAM EXTRA...`.
fn calibrate_camera(cp: &Path, cam: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["calibrate", "camera", "--points", s(cp), "--intrinsics", s(cam)];
    args.extend(extra);
    infraloc(&args)
}

/// `infraloc calibrate intrinsics` on the OpenCV fixture's corners for a `size` image.
fn fixture_intrinsics(size: [&str; 2], extra: &[&str]) -> Output {
    let corners = data("opencv/intrinsics_seed42/corners.csv");
    let mut args = vec!["calibrate", "intrinsics", "--corners", s(&corners), "--rows", "6"];
    args.extend(["--cols", "9", "--square-m", "0.05", "--width", size[0], "--height", size[1]]);
    args.extend(extra);
    infraloc(&args)
}

fn json_of(out: &Output) -> Value {
    assert!(out.status.success(), "failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn failure(out: &Output) -> String {
    assert!(!out.status.success(), "should fail: {}", String::from_utf8_lossy(&out.stdout));
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The PnP fixture as `calibrate camera` inputs: CP.csv and CAM.toml.
fn pnp_inputs(dir: &Path) -> (PathBuf, PathBuf, Value) {
    let fx: Value =
        serde_json::from_str(&std::fs::read_to_string(data("opencv/pnp_seed42.json")).unwrap())
            .unwrap();
    let mut csv = String::from("u,v,x,y,z\n");
    for p in fx["points"].as_array().unwrap() {
        let (px, w) = (&p["pixel_observed"], &p["world"]);
        csv += &format!("{},{},{},{},{}\n", px[0], px[1], w[0], w[1], w[2]);
    }
    let cp = dir.join("cp.csv");
    std::fs::write(&cp, csv).unwrap();
    let k = &fx["K"];
    let cam = dir.join("cam.toml");
    std::fs::write(
        &cam,
        format!(
            "fx = {}\nfy = {}\ncx = {}\ncy = {}\nwidth = {}\nheight = {}\n",
            k[0][0], k[1][1], k[0][2], k[1][2], fx["image_size"][0], fx["image_size"][1]
        ),
    )
    .unwrap();
    (cp, cam, fx)
}

#[test]
fn intrinsics_on_the_opencv_fixture() {
    let dir = tmp("intr");
    let out_path = dir.join("CAM.toml");
    let out = fixture_intrinsics(["1280", "1024"], &["--out", s(&out_path), "--json"]);
    let j = json_of(&out);
    let problem: Value = serde_json::from_str(
        &std::fs::read_to_string(data("opencv/intrinsics_seed42/problem.json")).unwrap(),
    )
    .unwrap();
    let cv = &problem["opencv_calibrate"];
    for k in ["fx", "fy", "cx", "cy"] {
        assert!((f(&j[k]) - f(&cv[k])).abs() < 0.01, "{k}: {} vs OpenCV {}", j[k], cv[k]);
        assert!(f(&j[&format!("sigma_{k}")]) > 0.0);
    }
    for q in 0..5 {
        assert!((f(&j["dist"][q]) - f(&cv["dist"][q])).abs() < 1e-4, "dist[{q}]");
    }
    assert!((f(&j["reprojection_rmse_px"]) - f(&cv["reprojection_rmse_px"])).abs() < 1e-3);
    assert_eq!(j["views"], 15);
    let cam: CameraIntrinsicsFile =
        infraloc_core::config::load(&std::fs::read_to_string(&out_path).unwrap()).unwrap();
    assert!((cam.fx - f(&j["fx"])).abs() < 1e-9 && cam.width == 1280 && cam.dist.is_some());
}

/// `--centre-m` / `--centre-sigma-m`: the true centre as the site plan keeps the fixture's
/// solution within its sigma and reports a small chi-square; a plan 5 m off is flagged in the
/// text output; one flag without the other, or a zero sigma, is refused by name.
#[test]
fn camera_with_the_site_plan_centre() {
    let dir = tmp("cam-centre");
    let (cp, cam, fx) = pnp_inputs(&dir);
    let t = &fx["true_pose"]["camera_centre"];
    let centre = format!("{},{},{}", f(&t[0]), f(&t[1]), f(&t[2]));
    let j = json_of(&calibrate_camera(
        &cp,
        &cam,
        &["--centre-m", &centre, "--centre-sigma-m", "0.1", "--json"],
    ));
    let c = &j["camera_centre_m"];
    let err = (0..3).map(|k| (f(&c[k]) - f(&t[k])).powi(2)).sum::<f64>().sqrt();
    assert!(err <= f(&fx["opencv_ransac"]["position_error_m"]), "centre error {err}");
    assert!(f(&j["centre_prior_chi2"]) < 16.27, "{}", j["centre_prior_chi2"]);
    let off = format!("{},{},{}", f(&t[0]) + 5.0, f(&t[1]), f(&t[2]));
    let text = calibrate_camera(&cp, &cam, &["--centre-m", &off, "--centre-sigma-m", "0.1"]);
    assert!(text.status.success(), "{}", String::from_utf8_lossy(&text.stderr));
    let stdout = String::from_utf8_lossy(&text.stdout);
    assert!(stdout.contains("disagree"), "{stdout}");
    let e = failure(&calibrate_camera(&cp, &cam, &["--centre-m", &centre]));
    assert!(e.contains("--centre-sigma-m"), "{e}");
    let e =
        failure(&calibrate_camera(&cp, &cam, &["--centre-m", &centre, "--centre-sigma-m", "0"]));
    assert!(e.contains("--centre-sigma-m") && e.contains("sigmas > 0"), "{e}");
}

#[test]
fn camera_on_the_opencv_fixture() {
    let dir = tmp("cam");
    let (cp, cam, fx) = pnp_inputs(&dir);
    let pose_path = dir.join("POSE.toml");
    let j = json_of(&calibrate_camera(&cp, &cam, &["--out", s(&pose_path), "--json"]));
    let c = &j["camera_centre_m"];
    let t = &fx["true_pose"]["camera_centre"];
    let err = ((f(&c[0]) - f(&t[0])).powi(2)
        + (f(&c[1]) - f(&t[1])).powi(2)
        + (f(&c[2]) - f(&t[2])).powi(2))
    .sqrt();
    assert!(err <= f(&fx["opencv_ransac"]["position_error_m"]), "centre error {err}");
    let true_outliers: Vec<u64> = fx["points"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .filter(|(_, p)| p["is_outlier"].as_bool().unwrap())
        .map(|(i, _)| i as u64)
        .collect();
    let outliers: Vec<u64> =
        j["outliers"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    assert_eq!(outliers, true_outliers);
    assert_eq!(j["inliers"].as_array().unwrap().len(), 40);
    assert_eq!(j["rotation"].as_array().unwrap().len(), 3);
    assert!(f(&j["reprojection_rmse_px"]) < 4.0 && f(&j["pose_sigma"]["centre_m"][0]) > 0.0);
    let pose: CameraPoseFile =
        infraloc_core::config::load(&std::fs::read_to_string(&pose_path).unwrap()).unwrap();
    assert_eq!(pose.pose_covariance.as_ref().map(Vec::len), Some(36));
    assert!((pose.camera_centre_m[2] - f(&c[2])).abs() < 1e-9);
}

#[test]
fn radar_on_the_scipy_fixture() {
    let dir = tmp("radar");
    let out_path = dir.join("RADAR.toml");
    let points = data("scipy/radar_calib_seed42/points.csv");
    let j = json_of(&infraloc(&[
        "calibrate",
        "radar",
        "--points",
        s(&points),
        "--out",
        s(&out_path),
        "--json",
    ]));
    let problem: Value = serde_json::from_str(
        &std::fs::read_to_string(data("scipy/radar_calib_seed42/problem.json")).unwrap(),
    )
    .unwrap();
    let (sp, truth) = (&problem["scipy"], &problem["true"]);
    let pos_err = (f(&j["px_m"]) - f(&truth["px_m"])).hypot(f(&j["py_m"]) - f(&truth["py_m"]));
    assert!(pos_err <= f(&sp["position_error_m"]), "{pos_err}");
    let theta_err = (f(&j["theta_deg"]) - f(&truth["theta_deg"])).abs();
    assert!(theta_err <= f(&sp["theta_error_deg"]), "{theta_err}");
    // --no-refit: SciPy's estimate itself.
    let all =
        json_of(&infraloc(&["calibrate", "radar", "--points", s(&points), "--no-refit", "--json"]));
    for k in ["px_m", "py_m", "theta_deg"] {
        assert!((f(&all[k]) - f(&sp[k])).abs() < 1e-4, "{k}: {} vs SciPy {}", all[k], sp[k]);
    }
    assert_eq!(j["outliers"], problem["outlier_rows"]);
    for k in ["sigma_px_m", "sigma_py_m", "sigma_theta_deg", "residual_rmse_m"] {
        assert!(f(&j[k]) > 0.0, "{k}");
    }
    assert!(j.get("time_offset_s").is_none());
    let file: RadarExtrinsicsFile =
        infraloc_core::config::load(&std::fs::read_to_string(&out_path).unwrap()).unwrap();
    assert!((file.theta_deg - f(&j["theta_deg"])).abs() < 1e-9);
}

#[test]
fn radar_with_a_track_reports_the_time_offset() {
    let dir = tmp("track");
    // The rover loops out and back in front of a radar at (2, 1) facing north-east; the radar
    // stamps each observation 0.2 s early.
    let (px, py, theta) = (2.0f64, 1.0f64, 0.8f64);
    let pos = |t: f64| (20.0 + 15.0 * (0.3 * t).sin(), 20.0 + 4.0 * (1.0 - (0.3 * t).cos()));
    let mut track = String::from("t_s,x_m,y_m\n");
    for k in 0..=220 {
        let t = k as f64 * 0.1;
        let (x, y) = pos(t);
        track += &format!("{t},{x},{y}\n");
    }
    let mut pairs = String::from("radar_x_m,radar_y_m,t_s\n");
    for k in 0..80 {
        let t = 0.5 + k as f64 * 0.25;
        let (x, y) = pos(t + 0.2);
        let (dx, dy) = (x - px, y - py);
        let (s, c) = theta.sin_cos();
        pairs += &format!("{},{},{t}\n", c * dx + s * dy, -s * dx + c * dy);
    }
    let (tp, pp) = (dir.join("track.csv"), dir.join("pairs.csv"));
    std::fs::write(&tp, track).unwrap();
    std::fs::write(&pp, pairs).unwrap();
    let j = json_of(&infraloc(&[
        "calibrate",
        "radar",
        "--points",
        s(&pp),
        "--track",
        s(&tp),
        "--json",
    ]));
    assert!((f(&j["time_offset_s"]) - 0.2).abs() < 0.01, "{j}");
    assert!(
        (f(&j["px_m"]) - px).abs() < 0.05 && (f(&j["theta_deg"]) - theta.to_degrees()).abs() < 0.1
    );
}

#[test]
fn bad_input_is_named() {
    let dir = tmp("bad");
    let (cp, cam, _) = pnp_inputs(&dir);
    let text = std::fs::read_to_string(&cp).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let write = |name: &str, body: &str| {
        let p = dir.join(name);
        std::fs::write(&p, body).unwrap();
        p
    };
    let camera = |points: &Path| failure(&calibrate_camera(points, &cam, &[]));
    // Missing column.
    let p = write("nocol.csv", &text.replace("u,v,x,y,z", "u,v,x,y,height"));
    let e = camera(&p);
    assert!(e.contains("nocol.csv") && e.contains("missing column `z`"), "{e}");
    // NaN value: file, line, column.
    let mut nan = lines.clone();
    let mut fields: Vec<&str> = nan[4].split(',').collect();
    fields[1] = "NaN";
    let bad_line = fields.join(",");
    nan[4] = &bad_line;
    let p = write("nan.csv", &(nan.join("\n") + "\n"));
    let e = camera(&p);
    assert!(e.contains("nan.csv") && e.contains("line 5") && e.contains("column `v`"), "{e}");
    // Too few control points.
    let p = write("few.csv", &(lines[..4].join("\n") + "\n"));
    let e = camera(&p);
    assert!(e.contains("control points") && e.contains("at least 4"), "{e}");
    // Collinear control points.
    let p = write(
        "line.csv",
        &(0..10).fold(String::from("u,v,x,y,z\n"), |acc, i| {
            acc + &format!("{},{},{},2.0,0.0\n", 500 + 40 * i, 600 + i, 10 + 3 * i)
        }),
    );
    let e = camera(&p);
    assert!(e.contains("one line"), "{e}");
    // A degenerate homography: a chessboard view whose corners are all on one line.
    let mut corners = String::from("view,corner,u,v\n");
    for v in 0..3 {
        for c in 0..12 {
            let (u, vv) = if v == 1 {
                (100.0 + 10.0 * c as f64, 200.0 + 5.0 * c as f64)
            } else {
                (
                    100.0 + 30.0 * (c % 4) as f64 + 7.0 * v as f64,
                    200.0 + 30.0 * (c / 4) as f64 + 3.0 * (c % 4) as f64 * v as f64,
                )
            };
            corners += &format!("{v},{c},{u},{vv}\n");
        }
    }
    let p = write("corners.csv", &corners);
    let e = failure(&infraloc(&[
        "calibrate",
        "intrinsics",
        "--corners",
        s(&p),
        "--rows",
        "3",
        "--cols",
        "4",
        "--square-m",
        "0.1",
        "--width",
        "640",
        "--height",
        "480",
    ]));
    assert!(e.contains("view 1") && e.contains("one line"), "{e}");
    // A principal point outside the image size given: no CAM.toml is written.
    let cam_out = dir.join("small.toml");
    let e = failure(&fixture_intrinsics(["600", "400"], &["--out", s(&cam_out)]));
    assert!(e.contains("does not fit a 600 x 400 image") && !cam_out.exists(), "{e}");
    // A radar calibration that does not converge: pairs with no common transform.
    let pairs = (0..40).fold(String::from("radar_x_m,radar_y_m,x_m,y_m\n"), |acc, i| {
        let a = i as f64;
        acc + &format!(
            "{},{},{},{}\n",
            10.0 + (a * 1.7).sin() * 20.0,
            (a * 2.3).cos() * 15.0,
            (a * 0.9).cos() * 30.0,
            (a * 3.1).sin() * 25.0
        )
    });
    let p = write("pairs.csv", &pairs);
    let e = failure(&infraloc(&["calibrate", "radar", "--points", s(&p)]));
    assert!(e.contains("pairs.csv") && e.contains("did not converge"), "{e}");
    // An output over an input is refused before anything is written.
    let e = failure(&calibrate_camera(&cp, &cam, &["--out", s(&cam)]));
    assert!(e.contains("cam.toml"), "{e}");
    assert!(std::fs::read_to_string(&cam).unwrap().starts_with("fx ="));
}

#[test]
fn collect_pairs_a_drive_through_log_and_the_pairs_calibrate() {
    use infraloc_core::frames::{Enu, Optical, Point3, Pose3};
    use infraloc_core::geo::{Geodetic, LocalTangentPlane};
    use infraloc_core::models::camera::{CameraModel, Intrinsics};
    use infraloc_core::stream::{
        BoxDetection, FrameData, GnssFix, PixelBox, RadarObject, RadarPoint, SensorFrame, SensorId,
    };
    use infraloc_core::time::Timestamp;
    use infraloc_io::log::{LogMetadata, LogWriter};
    use nalgebra::{Rotation3, UnitQuaternion, Vector3};

    let dir = tmp("collect");
    let origin = Geodetic::from_degrees(37.4, -122.1, 20.0).unwrap();
    let ltp = LocalTangentPlane::new(origin);
    let cam = CameraModel::pinhole(Intrinsics {
        fx: 1400.0,
        fy: 1400.0,
        cx: 960.0,
        cy: 540.0,
        width: 1920,
        height: 1080,
    });
    let look = Vector3::new(35.0, 7.0, 0.0) - Vector3::new(0.0, -4.5, 5.5);
    let rot = Rotation3::face_towards(&look, &Vector3::new(0.0, 0.0, -1.0));
    let enu_from_optical = Pose3::<Enu, Optical>::new(
        Vector3::new(0.0, -4.5, 5.5),
        UnitQuaternion::from_rotation_matrix(&rot),
    );
    let (antenna_m, radar_p, radar_theta) = (1.2f64, (0.0f64, -4.5f64), 0.2f64);
    // The rover weaves across two lanes at 4.5 m/s; a second car passes at t in [3, 4) s.
    let rover = |t: f64| (8.0 + 4.5 * t, 1.5 + 2.0 * (0.5 * t).sin());
    let mut frames = vec![];
    let stamp = Timestamp::from_secs_f64;
    for k in 0..150 {
        let t = k as f64 * 0.1;
        let (x, y) = rover(t);
        let position = ltp.ecef_from_enu(&Point3::new(x, y, antenna_m)).to_geodetic();
        frames.push(SensorFrame {
            stamp: stamp(t),
            sensor: SensorId::new("rover_rtk"),
            data: FrameData::Gnss(GnssFix { position, horizontal_sigma_m: 0.01 }),
        });
    }
    for k in 0..70 {
        let t = 0.05 + k as f64 * 0.2;
        let (x, y) = rover(t);
        let uv = cam.project(enu_from_optical.inverse() * Point3::new(x, y, 0.0)).unwrap();
        let bbox =
            PixelBox { u_min: uv.x - 30.0, v_min: uv.y - 50.0, u_max: uv.x + 30.0, v_max: uv.y };
        let mut dets = vec![BoxDetection { class: "car".into(), score: 0.9, bbox }];
        if (3.0..4.0).contains(&t) {
            dets.push(BoxDetection { class: "car".into(), score: 0.8, bbox });
        }
        frames.push(SensorFrame {
            stamp: stamp(t),
            sensor: SensorId::new("cam1"),
            data: FrameData::CameraDetections(dets),
        });
        let (dx, dy) = (x - radar_p.0, y - radar_p.1);
        let (s, c) = radar_theta.sin_cos();
        let (rx, ry) = (c * dx + s * dy, -s * dx + c * dy);
        let point = RadarPoint {
            range_m: rx.hypot(ry),
            azimuth_rad: ry.atan2(rx),
            range_rate_mps: 0.0,
            snr_db: 20.0,
        };
        frames.push(SensorFrame {
            stamp: stamp(t + 0.01),
            sensor: SensorId::new("radar1"), // stamped 10 ms after the rover was there
            data: FrameData::RadarObjects(vec![RadarObject { id: 3, point }]),
        });
    }
    frames.sort_by_key(|f| f.stamp);
    let log = dir.join("drive.mcap");
    let mut w = LogWriter::create(&log, &LogMetadata::new(origin)).unwrap();
    for f in &frames {
        w.write(f).unwrap();
    }
    w.finish().unwrap();
    let out_dir = dir.join("pairs");
    let j = json_of(&infraloc(&[
        "calibrate",
        "collect",
        s(&log),
        "--rover",
        "rover_rtk",
        "--antenna-height-m",
        "1.2",
        "--out-dir",
        s(&out_dir),
        "--json",
    ]));
    assert_eq!(j["stats"]["ambiguous"], 5, "{j}");
    assert_eq!(j["stats"]["paired"], 135, "{j}");
    // The control points calibrate the camera, the pairs the radar.
    let cam_toml = dir.join("cam.toml");
    std::fs::write(
        &cam_toml,
        "fx = 1400.0\nfy = 1400.0\ncx = 960.0\ncy = 540.0\nwidth = 1920\nheight = 1080\n",
    )
    .unwrap();
    let pose = json_of(&calibrate_camera(&out_dir.join("cam1.cp.csv"), &cam_toml, &["--json"]));
    let c = &pose["camera_centre_m"];
    assert!(
        (f(&c[0])).abs() < 0.01 && (f(&c[1]) + 4.5).abs() < 0.01 && (f(&c[2]) - 5.5).abs() < 0.01,
        "{pose}"
    );
    let radar = json_of(&infraloc(&[
        "calibrate",
        "radar",
        "--points",
        s(&out_dir.join("radar1.pairs.csv")),
        "--track",
        s(&out_dir.join("rover_rtk.track.csv")),
        "--json",
    ]));
    assert!(
        (f(&radar["px_m"]) - radar_p.0).abs() < 0.02
            && (f(&radar["py_m"]) - radar_p.1).abs() < 0.02,
        "{radar}"
    );
    assert!((f(&radar["theta_deg"]) - radar_theta.to_degrees()).abs() < 0.05, "{radar}");
    // The radar stamped its frames 10 ms late: the rover was at track(t - 0.01).
    assert!((f(&radar["time_offset_s"]) + 0.01).abs() < 0.002, "{radar}");
}
