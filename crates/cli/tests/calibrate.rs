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
    let corners = data("opencv/intrinsics_seed42/corners.csv");
    let out = infraloc(&[
        "calibrate",
        "intrinsics",
        "--corners",
        s(&corners),
        "--rows",
        "6",
        "--cols",
        "9",
        "--square-m",
        "0.05",
        "--width",
        "1280",
        "--height",
        "1024",
        "--out",
        s(&out_path),
        "--json",
    ]);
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
    let sp = &problem["scipy"];
    for k in ["px_m", "py_m", "theta_deg"] {
        assert!((f(&j[k]) - f(&sp[k])).abs() < 1e-4, "{k}: {} vs SciPy {}", j[k], sp[k]);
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
