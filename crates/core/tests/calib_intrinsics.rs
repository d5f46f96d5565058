//! Zhang's method against OpenCV's `calibrateCamera` on the shared fixture
//! (`tests/data/opencv/intrinsics_seed42/`, provenance in `tests/data/README.md`) and on seeded
//! boards and cameras of other size, lens and noise.

mod calib_support;

use calib_support::{json, normal, numeric_csv, rng, uniform};
use infraloc_core::calib::zhang::{Board, BoardCorner, ZhangConfig, calibrate_intrinsics};
use infraloc_core::frames::Point3;
use infraloc_core::models::camera::{CameraModel, Distortion, Intrinsics};
use nalgebra::{Rotation3, SVector, Vector2, Vector3};

fn params(cam: &CameraModel) -> [f64; 9] {
    let k = &cam.intrinsics;
    let d = cam.distortion.to_array();
    [k.fx, k.fy, k.cx, k.cy, d[0], d[1], d[2], d[3], d[4]]
}

#[test]
fn as_accurate_as_opencv_on_the_fixture() {
    let problem = json("opencv/intrinsics_seed42/problem.json");
    let (header, rows) = numeric_csv("opencv/intrinsics_seed42/corners.csv");
    assert_eq!(header, ["view", "corner", "u", "v"]);
    let n_views = rows.iter().map(|r| r[0] as usize).max().unwrap() + 1;
    let mut views = vec![vec![]; n_views];
    for r in &rows {
        views[r[0] as usize]
            .push(BoardCorner { corner: r[1] as usize, pixel: Vector2::new(r[2], r[3]) });
    }
    let board = Board {
        rows: problem["rows"].as_u64().unwrap() as usize,
        cols: problem["cols"].as_u64().unwrap() as usize,
        square_m: problem["square_m"].as_f64().unwrap(),
    };
    let size = &problem["image_size"];
    let (w, h) = (size[0].as_u64().unwrap() as u32, size[1].as_u64().unwrap() as u32);
    let cal = calibrate_intrinsics(&board, &views, w, h, &ZhangConfig::default()).unwrap();
    let get = |v: &serde_json::Value| -> [f64; 9] {
        let d: Vec<f64> =
            v["dist"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let f = |k: &str| v[k].as_f64().unwrap();
        [f("fx"), f("fy"), f("cx"), f("cy"), d[0], d[1], d[2], d[3], d[4]]
    };
    let truth = get(&problem["true"]);
    let opencv = get(&problem["opencv_calibrate"]);
    let ours = params(&cal.camera);
    let sig = cal.sigmas();
    let names = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"];
    for q in 0..9 {
        let (e, eo) = ((ours[q] - truth[q]).abs(), (opencv[q] - truth[q]).abs());
        eprintln!(
            "intrinsics fixture {}: ours {:.6e} (error {e:.4e}, sigma {:.3e}), OpenCV {:.6e} (error {eo:.4e})",
            names[q], ours[q], sig[q], opencv[q]
        );
        assert!(e <= 1.05 * eo + 0.05 * sig[q], "{}: error {e} vs OpenCV's {eo}", names[q]);
    }
    let rms_cv = problem["opencv_calibrate"]["reprojection_rmse_px"].as_f64().unwrap();
    eprintln!(
        "intrinsics fixture RMSE {:.6} px (OpenCV {rms_cv:.6}); {} iterations",
        cal.reprojection_rmse_px, cal.report.iterations
    );
    assert!((cal.reprojection_rmse_px - rms_cv).abs() < 1e-3);
    assert_eq!(cal.views.len(), n_views);
}

/// A camera and several views of a board in front of it.
fn random_problem(seed: u64) -> (Board, CameraModel, Vec<Vec<BoardCorner>>, f64) {
    let mut g = rng(seed);
    let board = Board {
        rows: uniform(&mut g, 4.0, 9.0) as usize,
        cols: uniform(&mut g, 5.0, 12.0) as usize,
        square_m: uniform(&mut g, 0.02, 0.1),
    };
    let (w, h) = if seed.is_multiple_of(2) { (1920u32, 1080u32) } else { (1280, 1024) };
    let hfov = uniform(&mut g, 45f64, 90.0).to_radians();
    let f = 0.5 * f64::from(w) / (0.5 * hfov).tan();
    let cam = CameraModel {
        intrinsics: Intrinsics {
            fx: f,
            fy: f * uniform(&mut g, 0.99, 1.01),
            cx: 0.5 * f64::from(w) + uniform(&mut g, -30.0, 30.0),
            cy: 0.5 * f64::from(h) + uniform(&mut g, -30.0, 30.0),
            width: w,
            height: h,
        },
        distortion: Distortion {
            k1: uniform(&mut g, -0.35, 0.05),
            k2: uniform(&mut g, -0.05, 0.15),
            p1: uniform(&mut g, -1e-3, 1e-3),
            p2: uniform(&mut g, -1e-3, 1e-3),
            k3: 0.0,
        },
    };
    let noise = uniform(&mut g, 0.1, 0.6);
    let n_views = uniform(&mut g, 8.0, 20.0) as usize;
    let (bw, bh) =
        ((board.cols - 1) as f64 * board.square_m, (board.rows - 1) as f64 * board.square_m);
    let mut views = vec![];
    while views.len() < n_views {
        // The board's centre somewhere in the view, tilted up to 45 degrees.
        let size = bw.max(bh);
        let depth = size * f / (f64::from(w) * uniform(&mut g, 0.25, 0.6));
        let centre = Vector3::new(
            uniform(&mut g, -0.3, 0.3) * depth * f64::from(w) / f,
            uniform(&mut g, -0.3, 0.3) * depth * f64::from(h) / f,
            depth,
        );
        let tilt = Rotation3::from_euler_angles(
            uniform(&mut g, -0.8, 0.8),
            uniform(&mut g, -0.8, 0.8),
            uniform(&mut g, -0.5, 0.5),
        );
        let t = centre - tilt * Vector3::new(0.5 * bw, 0.5 * bh, 0.0);
        let mut corners = vec![];
        let mut ok = true;
        for c in 0..board.corners() {
            let p = tilt * board.point(c) + t;
            match cam.project(Point3::from_coords(p)) {
                Ok(uv) if cam.contains(uv) => corners.push(BoardCorner {
                    corner: c,
                    pixel: uv + Vector2::new(normal(&mut g), normal(&mut g)) * noise,
                }),
                _ => ok = false,
            }
        }
        if ok {
            views.push(corners);
        }
    }
    (board, cam, views, noise)
}

#[test]
fn unseen_boards_and_cameras_are_within_their_sigmas() {
    let runs = 16;
    let mut nees = 0.0;
    for seed in 0..runs {
        let (board, cam, views, noise) = random_problem(300 + seed);
        let (w, h) = (cam.intrinsics.width, cam.intrinsics.height);
        let cal = calibrate_intrinsics(&board, &views, w, h, &ZhangConfig::default())
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let e =
            SVector::<f64, 9>::from(params(&cal.camera)) - SVector::<f64, 9>::from(params(&cam));
        let d2 = (e.transpose() * cal.covariance.try_inverse().unwrap() * e)[(0, 0)];
        // Noise n per axis: the RMS length of the error vector is sqrt(2) n, less the degrees of
        // freedom the fit takes.
        let m = 2 * views.iter().map(Vec::len).sum::<usize>();
        let p = 9 + 6 * views.len();
        let rms_expected = noise * (2.0 * (m - p) as f64 / m as f64).sqrt();
        let ratio = cal.reprojection_rmse_px / rms_expected;
        assert!(
            (ratio - 1.0).abs() < 0.1,
            "seed {seed}: rmse {} vs {rms_expected}",
            cal.reprojection_rmse_px
        );
        assert!(
            d2 < 40.0,
            "seed {seed}: normalised error {d2}: {:?} vs {:?}",
            params(&cal.camera),
            params(&cam)
        );
        nees += d2 / runs as f64;
    }
    eprintln!("intrinsics Monte-Carlo: mean normalised error {nees:.2} (9 dof)");
    assert!((5.0..14.0).contains(&nees), "covariance inconsistent: {nees}");
}
