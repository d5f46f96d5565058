use super::*;
use crate::frames::Point3;
use crate::models::camera::Distortion;
use crate::pack::config::{HeadingPrior, ObjectClass};
use crate::stream::PixelBox;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// The first camera of the shared pack (thesis geometry, with lens distortion).
fn spec() -> CameraSpec {
    crate::pack::tests::pack().cameras()[&crate::stream::SensorId::new("rsu1_camera")]
        .spec()
        .clone()
}

/// A camera keeping only a point-like class, so that only pixel noise is left.
fn point_spec() -> CameraSpec {
    let mut s = spec();
    s.classes = BTreeMap::from([(
        "point".to_string(),
        ObjectClass {
            length_m: 1e-3,
            width_m: 1e-3,
            height_m: 1e-3,
            length_sigma_m: 0.0,
            width_sigma_m: 0.0,
            // A point's heading does not matter; the road prior's 3 headings are the cheapest.
            heading: HeadingPrior::Road,
        },
    )]);
    s.min_score = 0.0;
    s
}

fn pixel(s: &CameraSpec, p: Point3<Enu>) -> Vector2<f64> {
    s.model.project(s.enu_from_optical.inverse() * p).unwrap()
}

fn boxed(class: &str, score: f64, u_min: f64, v_min: f64, u_max: f64, v_max: f64) -> BoxDetection {
    BoxDetection { class: class.into(), score, bbox: PixelBox { u_min, v_min, u_max, v_max } }
}

/// A 60 x 40 px box whose bottom centre is `uv`.
fn box_at(class: &str, uv: Vector2<f64>) -> BoxDetection {
    boxed(class, 0.9, uv.x - 30.0, uv.y - 40.0, uv.x + 30.0, uv.y)
}

fn one(fe: &CameraFrontEnd, b: BoxDetection) -> (Point2<Enu>, Matrix<2, 2>) {
    let out = fe.convert(Timestamp::ZERO, &[b]);
    assert_eq!(out.dropped.total(), 0, "{:?}", out.dropped);
    match out.scan.detections[0].measurement {
        DetectionMeasurement::Position { position, cov } => (position, cov),
        DetectionMeasurement::Radar { .. } => panic!("radar"),
    }
}

fn nees(e: Vector2<f64>, cov: &Matrix<2, 2>) -> f64 {
    e.dot(&(cov.try_inverse().unwrap() * e))
}

/// Monte-Carlo over ground points across the view: pixel noise on the box edges, back-projected
/// through the distorting camera, gives errors whose NEES averages 2 (chi-square(2)).
#[test]
fn pixel_noise_back_projects_with_a_consistent_covariance() {
    let s = point_spec();
    let fe = CameraFrontEnd::new(s.clone());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let edge = Normal::new(0.0, s.edge_sigma_px).unwrap();
    let n = 2000;
    let mut total = 0.0;
    for k in 0..n {
        let truth = Point3::<Enu>::new(10.0 + (k % 50) as f64 * 1.2, -3.0 + (k % 7) as f64, 0.0);
        let uv = pixel(&s, truth);
        let b = box_at("point", uv);
        let noisy = boxed(
            "point",
            0.9,
            b.bbox.u_min + edge.sample(&mut rng),
            b.bbox.v_min + edge.sample(&mut rng),
            b.bbox.u_max + edge.sample(&mut rng),
            b.bbox.v_max + edge.sample(&mut rng),
        );
        let (p, cov) = one(&fe, noisy);
        total += nees(p.coords - truth.xy().coords, &cov);
    }
    let mean = total / n as f64;
    // chi-square(2) mean 2, standard error sqrt(4 / n) = 0.045.
    assert!((1.82..2.18).contains(&mean), "mean NEES {mean}");
}

/// The covariance is mostly along the line of sight and grows with distance; the empirical
/// spread along the line of sight matches it.
#[test]
fn ground_noise_grows_along_the_line_of_sight() {
    let s = point_spec();
    let fe = CameraFrontEnd::new(s.clone());
    let centre = s.enu_from_optical.origin().xy();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let edge = Normal::new(0.0, s.edge_sigma_px).unwrap();
    let mut major = Vec::new();
    for x in [15.0, 60.0] {
        let truth = Point3::<Enu>::new(x, 1.5, 0.0);
        let uv = pixel(&s, truth);
        let (p0, cov) = one(&fe, box_at("point", uv));
        assert!((p0.coords - truth.xy().coords).norm() < 1e-3);
        let eig = cov.symmetric_eigen();
        let i = eig.eigenvalues.imax();
        let los = (truth.xy() - centre).coords.normalize();
        let cos = eig.eigenvectors.column(i).dot(&los).abs();
        assert!(
            cos > (10f64).to_radians().cos(),
            "major axis {cos} off the line of sight at {x} m"
        );
        assert!(eig.eigenvalues[i] > 10.0 * eig.eigenvalues[1 - i], "{:?}", eig.eigenvalues);
        let mut sq = 0.0;
        let n = 1000;
        for _ in 0..n {
            let b = box_at("point", uv);
            let noisy = boxed(
                "point",
                0.9,
                b.bbox.u_min + edge.sample(&mut rng),
                b.bbox.v_min,
                b.bbox.u_max + edge.sample(&mut rng),
                b.bbox.v_max + edge.sample(&mut rng),
            );
            let (p, _) = one(&fe, noisy);
            sq += ((p.coords - truth.xy().coords).dot(&los)).powi(2);
        }
        let empirical = (sq / n as f64).sqrt();
        let predicted = los.dot(&(cov * los)).sqrt();
        assert!((empirical / predicted - 1.0).abs() < 0.08, "{x} m: {empirical} vs {predicted}");
        major.push(predicted);
    }
    assert!(major[1] > 8.0 * major[0], "{major:?}");
}

/// The eight corners of a car at `centre` with heading `yaw`, their bounding box in the image
/// (`None` when a corner leaves the image).
fn car_box(
    s: &CameraSpec,
    centre: Point2<Enu>,
    yaw: f64,
    size: (f64, f64, f64),
) -> Option<PixelBox> {
    let (l, w, h) = size;
    let (sn, cs) = yaw.sin_cos();
    let mut b = PixelBox { u_min: f64::MAX, v_min: f64::MAX, u_max: f64::MIN, v_max: f64::MIN };
    for (dl, dw, z) in [(-1.0, -1.0, 0.0), (-1.0, 1.0, 0.0), (1.0, -1.0, 0.0), (1.0, 1.0, 0.0)]
        .into_iter()
        .flat_map(|(a, c, _)| [(a, c, 0.0), (a, c, h)])
    {
        let (a, c) = (0.5 * l * dl, 0.5 * w * dw);
        let p = Point3::new(centre.x() + a * cs - c * sn, centre.y() + a * sn + c * cs, z);
        let uv = pixel(s, p);
        if !s.model.contains(uv) {
            return None;
        }
        b = PixelBox {
            u_min: b.u_min.min(uv.x),
            v_min: b.v_min.min(uv.y),
            u_max: b.u_max.max(uv.x),
            v_max: b.v_max.max(uv.y),
        };
    }
    Some(b)
}

/// Cars projected the hard way (the box of their 3-D corners, noisy edges) at `count` places
/// across the view with headings from `yaw_of(k, rng)`, through `fe`: the mean error along the
/// line of sight and the mean NEES.
fn car_monte_carlo(
    fe: &CameraFrontEnd,
    count: usize,
    rng: &mut rand_chacha::ChaCha8Rng,
    mut yaw_of: impl FnMut(usize, &mut rand_chacha::ChaCha8Rng) -> f64,
) -> (f64, f64) {
    let s = fe.spec();
    let centre_cam = s.enu_from_optical.origin().xy();
    let edge = Normal::new(0.0, s.edge_sigma_px).unwrap();
    let (mut bias, mut total, mut n) = (0.0, 0.0, 0);
    for k in 0..count {
        let centre = Point2::<Enu>::new(14.0 + (k % 41) as f64, -2.0 + (k % 5) as f64);
        let yaw = yaw_of(k, rng);
        let Some(b) = car_box(s, centre, yaw, (4.5, 1.8, 1.5)) else { continue };
        let noisy = boxed(
            "car",
            0.9,
            b.u_min + edge.sample(rng),
            b.v_min + edge.sample(rng),
            b.u_max + edge.sample(rng),
            b.v_max + edge.sample(rng),
        );
        let (p, cov) = one(fe, noisy);
        let e = p.coords - centre.coords;
        bias += e.dot(&(centre - centre_cam).coords.normalize());
        total += nees(e, &cov);
        n += 1;
    }
    assert!(n > count * 2 / 3, "{n}");
    (bias / n as f64, total / n as f64)
}

/// Cars of any heading: with `contact = "centre"` the front-end recovers the footprint centre
/// without the box-bottom bias and with a consistent covariance; with `"bottom"` the bias
/// (~2 m short along the line of sight) is there but covered by the covariance.
#[test]
fn the_box_bottom_bias_is_modelled_for_3d_boxes() {
    let mut s = spec();
    s.min_score = 0.0;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    for (contact, count, bias_range, nees_range) in [
        (ContactModel::Centre, 1000, (-0.25, 0.25), (1.5, 2.6)),
        (ContactModel::Bottom, 500, (-2.4, -1.6), (0.5, 2.6)),
    ] {
        s.contact = contact;
        let fe = CameraFrontEnd::new(s.clone());
        let (bias, mean_nees) = car_monte_carlo(&fe, count, &mut rng, |k, _| {
            (k as f64 * 0.618_034 % 1.0) * std::f64::consts::TAU
        });
        assert!(
            (bias_range.0..bias_range.1).contains(&bias),
            "{contact:?}: bias along the line of sight {bias}"
        );
        assert!(
            (nees_range.0..nees_range.1).contains(&mean_nees),
            "{contact:?}: mean NEES {mean_nees}"
        );
    }
}

/// Road-aligned cars (either direction, heading within a few degrees of the road): a
/// `heading = "road"` prior removes the bias an unknown-heading prior leaves (it averages the
/// offset over all headings, while a car along the road shows its length).
#[test]
fn a_road_heading_prior_fits_road_aligned_traffic() {
    let mut s = spec();
    s.min_score = 0.0;
    let yaw_noise = Normal::new(0.0, 3f64.to_radians()).unwrap();
    let mut results = Vec::new();
    for (heading, count) in [(HeadingPrior::Any, 600), (HeadingPrior::Road, 1500)] {
        s.classes.get_mut("car").unwrap().heading = heading;
        let fe = CameraFrontEnd::new(s.clone());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        results.push(car_monte_carlo(&fe, count, &mut rng, |k, rng| {
            (k % 2) as f64 * std::f64::consts::PI + yaw_noise.sample(rng)
        }));
    }
    let ((bias_any, _), (bias_road, nees_road)) = (results[0], results[1]);
    assert!(bias_any < -0.15, "an unknown heading leaves the cars short: {bias_any}");
    assert!(bias_road.abs() < 0.05, "road prior bias {bias_road}");
    assert!((1.5..2.6).contains(&nees_road), "road prior NEES {nees_road}");
}

/// Lens distortion is removed: a noiseless box near the image corner comes back exactly, and a
/// front-end that ignored the distortion would be far off there.
#[test]
fn distortion_is_included() {
    let s = point_spec();
    assert!(s.model.distortion != Distortion::NONE);
    let fe = CameraFrontEnd::new(s.clone());
    let truth = Point3::<Enu>::new(11.0, 3.0, 0.0);
    let uv = pixel(&s, truth);
    assert!(uv.x < 300.0 && uv.y > 850.0, "{uv:?} not near the corner");
    let (p, _) = one(&fe, box_at("point", uv));
    assert!((p.coords - truth.xy().coords).norm() < 1e-3, "{p:?}");
    let mut naive = s;
    naive.model.distortion = Distortion::NONE;
    let (q, _) = one(&CameraFrontEnd::new(naive), box_at("point", uv));
    assert!((q.coords - truth.xy().coords).norm() > 0.3, "{q:?}");
}

#[test]
fn border_cut_boxes_are_dropped_or_inflated() {
    let mut s = spec();
    let cut_left = boxed("car", 0.9, 1.0, 600.0, 120.0, 700.0);
    let cut_bottom = boxed("car", 0.9, 800.0, 900.0, 950.0, 1079.0);
    let cut_top = boxed("car", 0.9, 800.0, 0.0, 950.0, 700.0);
    s.border = BorderPolicy::Drop;
    let out = CameraFrontEnd::new(s.clone())
        .convert(Timestamp::ZERO, &[cut_left.clone(), cut_bottom.clone(), cut_top.clone()]);
    assert_eq!(out.dropped.get(DropReason::BorderCut), 2);
    assert_eq!(out.scan.detections.len(), 1, "a cut top does not move the contact point");
    s.border = BorderPolicy::Inflate;
    let inflate = CameraFrontEnd::new(s.clone());
    let out = inflate.convert(Timestamp::ZERO, &[cut_left.clone(), cut_bottom, cut_top]);
    assert_eq!((out.scan.detections.len(), out.inflated), (3, 2));
    s.border_margin_px = 0.0;
    let (p0, c0) = one(&CameraFrontEnd::new(s.clone()), cut_left.clone());
    let (p1, c1) = one(&inflate, cut_left);
    assert_eq!(p0, p1);
    assert!((c1 - c0 * s.border_inflation.powi(2)).abs().max() < 1e-9 * c1.abs().max());
}

#[test]
fn each_drop_reason_is_counted() {
    let fe = CameraFrontEnd::new(spec());
    let good = boxed("car", 0.9, 900.0, 560.0, 1020.0, 700.0);
    let boxes = [
        good.clone(),
        boxed("car", 0.9, f64::NAN, 560.0, 1020.0, 700.0),
        boxed("car", 0.9, 900.0, 560.0, 900.0, 700.0),
        boxed("car", 0.9, 900.0, 700.0, 1020.0, 560.0),
        boxed("car", f64::NAN, 900.0, 560.0, 1020.0, 700.0),
        boxed("bus", 0.9, 900.0, 560.0, 1020.0, 700.0),
        boxed("car", 0.1, 900.0, 560.0, 1020.0, 700.0),
        boxed("car", 0.9, 2000.0, 560.0, 2100.0, 700.0),
        boxed("car", 0.9, 900.0, 100.0, 1020.0, 200.0),
    ];
    let out = fe.convert(Timestamp::from_nanos(7), &boxes);
    let d = &out.dropped;
    assert_eq!(d.get(DropReason::InvalidBox), 4);
    assert_eq!(d.get(DropReason::ClassNotKept), 1);
    assert_eq!(d.get(DropReason::LowScore), 1);
    assert_eq!(d.get(DropReason::OutsideImage), 1);
    assert_eq!(d.get(DropReason::AboveHorizon), 1);
    assert_eq!(d.total(), 8);
    assert_eq!(out.scan.detections.len(), 1);
    let det = &out.scan.detections[0];
    assert_eq!((det.class.as_str(), det.score, det.stamp), ("car", 0.9, Timestamp::from_nanos(7)));
    assert_eq!(out.scan.sensor.as_str(), "rsu1_camera");
    let names: Vec<&str> = d.iter().filter(|(_, n)| *n > 0).map(|(r, _)| r.name()).collect();
    assert_eq!(
        names,
        ["invalid_box", "class_not_kept", "low_score", "outside_image", "above_horizon"]
    );
}

#[test]
fn the_time_offset_moves_the_stamp() {
    let mut s = spec();
    s.time_offset = crate::time::Duration::from_millis(-40);
    let out = CameraFrontEnd::new(s).convert(Timestamp::from_nanos(1_000_000_000), &[]);
    assert_eq!(out.scan.stamp, Timestamp::from_nanos(960_000_000));
    assert!(out.scan.detections.is_empty());
    // A corrupt stamp at the end of the range saturates rather than overflowing.
    let fe = CameraFrontEnd::new({
        let mut s = spec();
        s.time_offset = crate::time::Duration::from_millis(40);
        s
    });
    assert_eq!(fe.convert(Timestamp::from_nanos(i64::MAX), &[]).scan.stamp.as_nanos(), i64::MAX);
}

/// Draws from a pose covariance (camera-side rotation vector, centre): the Monte-Carlo spread
/// of the ground point a fixed pixel maps to matches `J P J^T`
/// ([`ground_point_pose_jacobian`]), and the world-side reading of the same rotation vector
/// does not (the test tells the two conventions apart).
#[test]
fn the_pose_covariance_propagates_to_the_ground_point() {
    use crate::calib::geometry::rotation_matrix;
    use nalgebra::{Matrix6, UnitQuaternion, Vector6};
    let s = point_spec();
    let r0 = s.enu_from_optical.inverse().rotation().to_rotation_matrix().into_inner();
    let c0 = s.enu_from_optical.origin().coords;
    // Anisotropic: the tilt about the optical x axis is the least known (as from control points
    // along the road), with a tilt-height correlation.
    let sig = [0.006, 0.0003, 0.0003, 0.01, 0.01, 0.02];
    let mut p = Matrix6::from_diagonal(&Vector6::from_fn(|i, _| sig[i] * sig[i]));
    p[(0, 5)] = 0.5 * sig[0] * sig[5];
    p[(5, 0)] = p[(0, 5)];
    let l = p.cholesky().unwrap().l();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let unit = Normal::new(0.0, 1.0).unwrap();
    let n = 1500;
    for truth in [Point3::<Enu>::new(15.0, 0.0, 0.0), Point3::<Enu>::new(40.0, 3.0, 0.0)] {
        let uv = pixel(&s, truth);
        let g0 = s.model.ground_intersection(&s.enu_from_optical, uv, 0.0).unwrap().point;
        let j = ground_point_pose_jacobian(&s.enu_from_optical, &g0).unwrap();
        let cov = j * p * j.transpose();
        let (mut camera_side, mut world_side) = (0.0, 0.0);
        for _ in 0..n {
            let x = l * Vector6::from_fn(|_, _| unit.sample(&mut rng));
            let w = Vector3::new(x[0], x[1], x[2]);
            let c = c0 + Vector3::new(x[3], x[4], x[5]);
            for (r, acc) in [
                (rotation_matrix(&w) * r0, &mut camera_side),
                (r0 * rotation_matrix(&w), &mut world_side),
            ] {
                let rot = UnitQuaternion::from_matrix(&r.transpose());
                let pose = Pose3::<Enu, Optical>::new(c, rot);
                let g = s.model.ground_intersection(&pose, uv, 0.0).unwrap().point;
                *acc += nees(g.xy().coords - g0.xy().coords, &cov);
            }
        }
        let (camera_side, world_side) = (camera_side / n as f64, world_side / n as f64);
        // chi-square(2) mean 2, standard error sqrt(4 / n) = 0.05 (plus the linearisation).
        assert!((1.8..2.2).contains(&camera_side), "camera-side NEES {camera_side} at {truth:?}");
        assert!(!(1.6..2.4).contains(&world_side), "world-side NEES {world_side} at {truth:?}");
    }
}

/// A camera with a pose covariance gives the same position and a larger covariance than
/// without, by exactly the propagated pose term.
#[test]
fn the_front_end_adds_the_pose_covariance() {
    let mut s = point_spec();
    let uv = pixel(&s, Point3::new(25.0, 1.0, 0.0));
    let (p0, c0) = one(&CameraFrontEnd::new(s.clone()), box_at("point", uv));
    let pose =
        Matrix::<6, 6>::from_diagonal(&nalgebra::Vector6::new(1e-5, 1e-6, 1e-6, 0.01, 0.01, 0.02));
    s.pose_covariance = Some(pose);
    let (p1, c1) = one(&CameraFrontEnd::new(s.clone()), box_at("point", uv));
    assert!((p1.coords - p0.coords).norm() < 1e-12);
    let g = s.model.ground_intersection(&s.enu_from_optical, uv, 0.0).unwrap().point;
    let j = ground_point_pose_jacobian(&s.enu_from_optical, &g).unwrap();
    assert!((c1 - c0 - j * pose * j.transpose()).norm() < 1e-9 * c1.norm());
    assert!(c1.determinant() > c0.determinant());
}

/// `contact = "calibrated"`: a box of the calibration vehicle's class stays at its bottom
/// ground point (the pose maps it to the vehicle's reference already), another class moves by
/// the difference of the two classes' offsets, and the covariance keeps only the spread.
#[test]
fn a_drive_through_calibration_is_not_offset_twice() {
    let base = spec();
    let uv = pixel(&base, Point3::new(30.0, -1.8, 0.0));
    let at = |contact: ContactModel, class: &str| {
        let mut s = base.clone();
        s.contact = contact;
        s.calibration_class = Some(s.classes["car"]);
        one(&CameraFrontEnd::new(s), boxed(class, 0.9, uv.x - 40.0, uv.y - 60.0, uv.x + 40.0, uv.y))
    };
    let ground = base.model.ground_intersection(&base.enu_from_optical, uv, 0.0).unwrap().point;
    let (car, car_cov) = at(ContactModel::Calibrated, "car");
    assert!((car.coords - ground.xy().coords).norm() < 1e-9, "{car:?} vs {ground:?}");
    let (bottom, bottom_cov) = at(ContactModel::Bottom, "car");
    assert!((bottom.coords - car.coords).norm() < 1e-9);
    assert!(car_cov.trace() < bottom_cov.trace(), "only the spread, not the mean offset");
    let (ped, _) = at(ContactModel::Calibrated, "pedestrian");
    let (ped_centre, _) = at(ContactModel::Centre, "pedestrian");
    let (car_centre, _) = at(ContactModel::Centre, "car");
    let expected = ground.xy().coords + (ped_centre.coords - car_centre.coords);
    assert!((ped.coords - expected).norm() < 1e-9, "{ped:?} vs {expected:?}");
    assert!((ped.coords - ground.xy().coords).norm() > 0.5, "a pedestrian is not a car");
}

/// The systematic part of a detection (`Detection::systematic_cov`): with a pose covariance it
/// is the propagated pose term plus the contact spread, the rest of the covariance is the pixel
/// noise (positive definite), and the thesis method states none.
#[test]
fn the_systematic_part_is_the_pose_and_the_contact_spread() {
    let mut s = spec();
    let uv = pixel(&s, Point3::new(30.0, -1.8, 0.0));
    let b = boxed("car", 0.9, uv.x - 40.0, uv.y - 60.0, uv.x + 40.0, uv.y);
    let first = |fe: &CameraFrontEnd| {
        fe.convert(Timestamp::ZERO, std::slice::from_ref(&b)).scan.detections[0].clone()
    };
    let plain = first(&CameraFrontEnd::new(s.clone()));
    let pose =
        Matrix::<6, 6>::from_diagonal(&nalgebra::Vector6::new(1e-5, 1e-6, 1e-6, 0.01, 0.01, 0.02));
    s.pose_covariance = Some(pose);
    let with = first(&CameraFrontEnd::new(s.clone()));
    let (sys0, sys1) = (plain.systematic_cov.unwrap(), with.systematic_cov.unwrap());
    let cov = |d: &Detection| match d.measurement {
        DetectionMeasurement::Position { cov, .. } => cov,
        DetectionMeasurement::Radar { .. } => unreachable!(),
    };
    // The pose adds to the systematic part exactly what it adds to the covariance.
    assert!(((sys1 - sys0) - (cov(&with) - cov(&plain))).norm() < 1e-9 * cov(&with).norm());
    assert!(sys0.trace() > 0.0, "the car's unknown size is systematic");
    // What is left is the pixel noise: positive definite.
    assert!((cov(&with) - sys1).determinant() > 0.0 && (cov(&with) - sys1).trace() > 0.0);
    let thesis = CameraFrontEnd::with_method(s, Method::Thesis);
    assert!(first(&thesis).systematic_cov.is_none());
}
