//! Planar PnP against OpenCV's `solvePnPRansac` on the shared fixture
//! (`tests/data/opencv/pnp_seed42.json`, provenance in `tests/data/README.md`) and on seeded
//! road-side problems of other geometry, lens, noise and outlier rate.

mod calib_support;

use calib_support::{json, normal, rng, uniform};
use infraloc_core::calib::pnp::{ControlPoint, PnpConfig, PnpSolution, solve_planar_pnp};
use infraloc_core::frames::{Enu, Point3};
use infraloc_core::models::camera::{CameraModel, Distortion, Intrinsics};
use nalgebra::{Matrix3, Rotation3, Vector2, Vector3, Vector6};

fn vec3(v: &serde_json::Value) -> Vector3<f64> {
    Vector3::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap())
}

/// `[log(R_true R_est^T), C_true - C_est]`: the error in the covariance's parameters.
fn pose_error(sol: &PnpSolution, r_true: &Matrix3<f64>, c_true: &Vector3<f64>) -> Vector6<f64> {
    let w = Rotation3::from_matrix_unchecked(r_true * sol.rotation.transpose()).scaled_axis();
    let dc = c_true - sol.camera_centre.coords;
    Vector6::new(w.x, w.y, w.z, dc.x, dc.y, dc.z)
}

#[test]
fn no_worse_than_opencv_on_the_fixture() {
    let fx = json("opencv/pnp_seed42.json");
    let k = &fx["K"];
    let size = &fx["image_size"];
    let cam = CameraModel::pinhole(Intrinsics {
        fx: k[0][0].as_f64().unwrap(),
        fy: k[1][1].as_f64().unwrap(),
        cx: k[0][2].as_f64().unwrap(),
        cy: k[1][2].as_f64().unwrap(),
        width: size[0].as_u64().unwrap() as u32,
        height: size[1].as_u64().unwrap() as u32,
    });
    let pts = fx["points"].as_array().unwrap();
    let points: Vec<ControlPoint> = pts
        .iter()
        .map(|p| {
            let px = &p["pixel_observed"];
            ControlPoint {
                pixel: Vector2::new(px[0].as_f64().unwrap(), px[1].as_f64().unwrap()),
                world: Point3::from_coords(vec3(&p["world"])),
            }
        })
        .collect();
    let true_outliers: Vec<usize> =
        (0..pts.len()).filter(|&i| pts[i]["is_outlier"].as_bool().unwrap()).collect();
    let sol = solve_planar_pnp(&points, &cam, &PnpConfig::default()).unwrap();
    let c_true = vec3(&fx["true_pose"]["camera_centre"]);
    let r_rows = &fx["true_pose"]["R"];
    let r_true = Matrix3::from_fn(|i, j| r_rows[i][j].as_f64().unwrap());
    let err = (sol.camera_centre.coords - c_true).norm();
    let opencv_err = fx["opencv_ransac"]["position_error_m"].as_f64().unwrap();
    let rot_err = pose_error(&sol, &r_true, &c_true).fixed_rows::<3>(0).norm().to_degrees();
    let opencv_rot = fx["opencv_ransac"]["rotation_error_deg"].as_f64().unwrap();
    let s = sol.sigmas();
    eprintln!(
        "pnp fixture: centre error {err:.4} m (OpenCV {opencv_err:.4}), rotation error {rot_err:.4} deg \
         (OpenCV {opencv_rot:.4}); centre sigmas {:.3} {:.3} {:.3} m; rmse {:.3} px; {} inliers, outliers {:?} \
         (true {:?}); RANSAC draws {}",
        s[3],
        s[4],
        s[5],
        sol.reprojection_rmse_px,
        sol.inliers.len(),
        sol.outliers,
        true_outliers,
        sol.ransac_iterations
    );
    assert!(err <= opencv_err, "centre error {err} worse than OpenCV's {opencv_err}");
    assert!(rot_err <= opencv_rot * 1.05, "rotation error {rot_err} vs OpenCV's {opencv_rot}");
    let found = true_outliers.iter().filter(|i| sol.outliers.contains(i)).count();
    let wrong = sol.outliers.iter().filter(|i| !true_outliers.contains(i)).count();
    assert!(found + 1 >= true_outliers.len() && wrong <= 2, "found {found}, wrong {wrong}");
}

struct Scene {
    camera: CameraModel,
    r: Matrix3<f64>,
    c: Vector3<f64>,
    points: Vec<ControlPoint>,
    outliers: Vec<usize>,
    noise_px: f64,
}

/// A road-side camera on a pole looking along a road, control points driven through its view.
fn random_scene(seed: u64) -> Scene {
    let mut g = rng(seed);
    let (width, height) = (1920u32, 1080u32);
    let f = uniform(&mut g, 800.0, 2200.0);
    let camera = CameraModel {
        intrinsics: Intrinsics {
            fx: f,
            fy: f * uniform(&mut g, 0.99, 1.01),
            cx: 960.0 + uniform(&mut g, -20.0, 20.0),
            cy: 540.0 + uniform(&mut g, -20.0, 20.0),
            width,
            height,
        },
        distortion: Distortion {
            k1: uniform(&mut g, -0.3, 0.0),
            k2: uniform(&mut g, 0.0, 0.08),
            p1: uniform(&mut g, -5e-4, 5e-4),
            p2: uniform(&mut g, -5e-4, 5e-4),
            k3: 0.0,
        },
    };
    let c = Vector3::new(
        uniform(&mut g, -5.0, 5.0),
        -uniform(&mut g, 2.0, 8.0),
        uniform(&mut g, 4.0, 12.0),
    );
    let look_at = Vector3::new(uniform(&mut g, 20.0, 60.0), uniform(&mut g, -3.0, 7.0), 0.0);
    let rot = Rotation3::face_towards(&(look_at - c), &Vector3::new(0.0, 0.0, -1.0));
    let r = rot.matrix().transpose();
    let n = uniform(&mut g, 10.0, 80.0) as usize;
    let outlier_rate = uniform(&mut g, 0.0, 0.3);
    let noise_px = uniform(&mut g, 0.5, 3.0);
    let mut points = vec![];
    let mut outliers = vec![];
    let mut attempts = 0;
    while points.len() < n && attempts < 100 * n {
        attempts += 1;
        let world = Vector3::new(uniform(&mut g, 3.0, 90.0), uniform(&mut g, -7.0, 7.0), 0.0);
        let Ok(uv) = camera.project(Point3::from_coords(r * (world - c))) else { continue };
        // Well inside the image (the distortion model holds there).
        if !(40.0..f64::from(width) - 40.0).contains(&uv.x)
            || !(40.0..f64::from(height) - 40.0).contains(&uv.y)
        {
            continue;
        }
        let mut pixel = uv + Vector2::new(normal(&mut g), normal(&mut g)) * noise_px;
        if uniform(&mut g, 0.0, 1.0) < outlier_rate {
            let dir = uniform(&mut g, -std::f64::consts::PI, std::f64::consts::PI);
            pixel += Vector2::new(dir.cos(), dir.sin()) * uniform(&mut g, 30.0, 300.0);
            outliers.push(points.len());
        }
        points.push(ControlPoint { pixel, world: Point3::<Enu>::from_coords(world) });
    }
    Scene { camera, r, c, points, outliers, noise_px }
}

#[test]
fn unseen_road_side_cameras_are_within_their_sigmas() {
    let runs = 80;
    let mut nees = 0.0;
    let (mut missed, mut total) = (0, 0);
    for seed in 0..runs {
        let s = random_scene(7000 + seed);
        let cfg =
            PnpConfig { inlier_threshold_px: (4.0 * s.noise_px).max(6.0), ..PnpConfig::default() };
        let sol = solve_planar_pnp(&s.points, &s.camera, &cfg)
            .unwrap_or_else(|e| panic!("seed {seed} ({} points): {e}", s.points.len()));
        let e = pose_error(&sol, &s.r, &s.c);
        let d2 = (e.transpose() * sol.covariance.try_inverse().unwrap() * e)[(0, 0)];
        assert!(
            d2 < 40.0,
            "seed {seed}: normalised error {d2}, centre error {} m, {} points, noise {}, outliers {:?} found {:?}, rmse {}",
            e.fixed_rows::<3>(3).norm(),
            s.points.len(),
            s.noise_px,
            s.outliers,
            sol.outliers,
            sol.reprojection_rmse_px
        );
        nees += d2 / runs as f64;
        total += s.outliers.len();
        missed += s.outliers.iter().filter(|i| !sol.outliers.contains(i)).count();
    }
    eprintln!(
        "pnp Monte-Carlo: mean normalised error {nees:.2} (6 dof), missed {missed}/{total} outliers"
    );
    assert!((3.5..9.0).contains(&nees), "pose covariance inconsistent: mean NEES {nees}");
    assert!(missed * 20 <= total.max(1), "{missed} of {total} outliers kept");
}
