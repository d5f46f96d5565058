//! Where an object's footprint centre is, given the ground point under its box's bottom-centre
//! pixel (docs/design.md 3, "Road-side camera"; the camera front-end's step 4).
//!
//! A detector's box bounds the image of the object. Modelled as a `length x width x height`
//! cuboid standing on the road at centre `c` with heading `psi`, its box is the bounding box of
//! its eight projected corners, and the box's bottom-centre pixel back-projects to a ground
//! point `b(c, psi)`: the footprint corner nearest the camera sets the bottom row, and the
//! middle of the extreme bearings sets the column. For a measured bottom point `g`, the centre
//! is the `c` with `b(c, psi) = g`; since `b(c) - c` changes slowly with `c`, the fixed point
//! `c <- c + (g - b(c))` converges in a few steps.
//!
//! The heading is unknown: a class with `heading = "any"` averages over [`ANY_HEADINGS`]
//! headings spread evenly over a half turn (a footprint looks the same turned by pi); one with
//! `heading = "road"` over the 3-point Gauss-Hermite rule about the camera's `road_yaw_deg`
//! with `road_heading_sigma_deg` (either direction of travel: the same footprint). The mean of
//! the centres is the estimate, their spread its covariance; the class's size sigmas
//! (`length_sigma_m`, `width_sigma_m`) add `sigma^2 (dc/dL) (dc/dL)^T` (central differences at
//! the mean heading). When a corner cannot be projected (behind the camera) the analytic
//! far-field laws of [`crate::models::noise`] stand in (the caller's fallback).

use nalgebra::{Matrix2, Vector2, Vector3};

use super::config::ObjectClass;
use crate::error::Error;
use crate::frames::{Enu, Optical, Point3, Pose3};
use crate::models::camera::CameraModel;
use crate::stream::PixelBox;

/// Headings over a half turn for a class of unknown heading: 12 (every 15 degrees) puts the
/// quadrature error of the mean offset below 1 cm for a car (the offset is a smooth function of
/// the heading except at the corners' switch-overs).
pub const ANY_HEADINGS: usize = 12;

/// Gauss-Hermite nodes (in sigmas) and weights of the 3-point rule: exact for the mean and
/// variance of a polynomial offset of degree <= 5 in the heading.
const HERMITE_3: [(f64, f64); 3] =
    [(-1.732_050_807_568_877_2, 1.0 / 6.0), (0.0, 2.0 / 3.0), (1.732_050_807_568_877_2, 1.0 / 6.0)];

/// Most fixed-point steps of the centre; the offset's slope in `c` is a few percent, so 1 mm
/// is reached in 3-5.
const MAX_STEPS: usize = 12;

/// Convergence of the fixed point, m.
const TOLERANCE_M: f64 = 1e-3;

/// Relative step of the size sigmas' central differences.
const SIZE_STEP: f64 = 0.05;

/// The camera geometry the model projects through.
#[derive(Debug, Clone, Copy)]
pub(crate) struct View<'a> {
    pub model: &'a CameraModel,
    pub enu_from_optical: &'a Pose3<Enu, Optical>,
    pub optical_from_enu: Pose3<Optical, Enu>,
    pub road_height_m: f64,
}

/// The heading prior of one class, as used by the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Headings {
    /// Uniform over a half turn.
    Any,
    /// About a road direction, rad, with a sigma, rad.
    Road { yaw_rad: f64, sigma_rad: f64 },
}

impl Headings {
    fn nodes(self) -> Vec<(f64, f64)> {
        match self {
            Headings::Any => (0..ANY_HEADINGS)
                .map(|k| {
                    (
                        k as f64 * core::f64::consts::PI / ANY_HEADINGS as f64,
                        1.0 / ANY_HEADINGS as f64,
                    )
                })
                .collect(),
            Headings::Road { yaw_rad, sigma_rad } => {
                HERMITE_3.iter().map(|(x, w)| (yaw_rad + x * sigma_rad, *w)).collect()
            }
        }
    }
}

/// The footprint centres the bottom point `g` implies: their weighted mean and the covariance
/// of `c - reference` (`reference = None`: about the mean; `Some(g)` for the second moment
/// about the bottom point). `None` when a corner cannot be projected or the fixed point does
/// not converge.
pub(crate) fn centre_from_bottom(
    view: &View<'_>,
    g: Vector2<f64>,
    class: &ObjectClass,
    headings: Headings,
    about_bottom: bool,
) -> Option<(Vector2<f64>, Matrix2<f64>)> {
    let nodes = headings.nodes();
    let size = (class.length_m, class.width_m, class.height_m);
    let mut centres = Vec::with_capacity(nodes.len());
    for (psi, w) in &nodes {
        centres.push((solve(view, g, *psi, size)?, *w));
    }
    let mean = centres.iter().fold(Vector2::zeros(), |m, (c, w)| m + c * *w);
    let reference = if about_bottom { g } else { mean };
    let mut cov = centres
        .iter()
        .fold(Matrix2::zeros(), |s, (c, w)| s + (c - reference) * (c - reference).transpose() * *w);
    // Size uncertainty at the central heading.
    let psi0 = match headings {
        Headings::Road { yaw_rad, .. } => yaw_rad,
        Headings::Any => nodes[0].0,
    };
    for (sigma, which) in [(class.length_sigma_m, 0), (class.width_sigma_m, 1)] {
        if sigma > 0.0 {
            let base = if which == 0 { class.length_m } else { class.width_m };
            let h = SIZE_STEP * base;
            let at = |d: f64| {
                let (mut l, mut wd) = (class.length_m, class.width_m);
                if which == 0 {
                    l += d
                } else {
                    wd += d
                }
                solve(view, g, psi0, (l, wd, class.height_m))
            };
            let slope = (at(h)? - at(-h)?) / (2.0 * h);
            cov += slope * slope.transpose() * sigma * sigma;
        }
    }
    Some((mean, 0.5 * (cov + cov.transpose())))
}

/// The centre `c` with `bottom_point(c, psi) = g`, started from the far-field guess: `g` moved
/// away from the camera by the footprint's half-extent along the camera's forward axis,
/// `(L |cos b| + W |sin b|) / 2` with `b` the heading relative to that axis (1-3 steps then).
fn solve(
    view: &View<'_>,
    g: Vector2<f64>,
    psi: f64,
    size: (f64, f64, f64),
) -> Option<Vector2<f64>> {
    let camera = view.enu_from_optical.origin();
    let sight = g - Vector2::new(camera.x(), camera.y());
    let axis = view.enu_from_optical.rotation() * Vector3::z();
    let forward = Vector2::new(axis.x, axis.y);
    let mut c = g;
    if sight.norm() > 0.0 && forward.norm() > 0.0 {
        let (los, forward) = (sight.normalize(), forward.normalize());
        let b = psi - forward.y.atan2(forward.x);
        let extent = 0.5 * (size.0 * b.cos().abs() + size.1 * b.sin().abs());
        c += los * (extent / forward.dot(&los).max(0.5));
    }
    for _ in 0..MAX_STEPS {
        let step = g - bottom_point(view, c, psi, size)?;
        c += step;
        if step.norm() < TOLERANCE_M {
            return Some(c);
        }
    }
    None
}

/// The ground point under the bottom-centre pixel of the box of a cuboid at centre `c`.
pub(crate) fn bottom_point(
    view: &View<'_>,
    c: Vector2<f64>,
    psi: f64,
    size: (f64, f64, f64),
) -> Option<Vector2<f64>> {
    let b =
        cuboid_box(view.model, &view.optical_from_enu, c, psi, size, view.road_height_m).ok()?;
    let uv = Vector2::new(0.5 * (b.u_min + b.u_max), b.v_max);
    let gp = view.model.ground_intersection(view.enu_from_optical, uv, view.road_height_m).ok()?;
    Some(Vector2::new(gp.point.x(), gp.point.y()))
}

/// The image box of a `length x width x height` cuboid standing on the road plane
/// `z = road_height_m` at ground centre `centre` (ENU x, y) with heading `yaw_rad`: the bounding
/// box of its eight projected corners (lens distortion included, not clipped to the image).
/// The detector model the contact-point model inverts, for simulators and tests; an error when a
/// corner is at or behind the camera.
///
/// ```
/// use infraloc_core::frames::{Enu, Optical, Pose3};
/// use infraloc_core::models::camera::{camera_from_optical, CameraModel, Intrinsics};
/// use infraloc_core::pack::contact::cuboid_box;
/// use nalgebra::Vector2;
///
/// let cam = CameraModel::pinhole(Intrinsics { fx: 1400.0, fy: 1400.0, cx: 960.0, cy: 540.0, width: 1920, height: 1080 });
/// let enu_from_camera = Pose3::<Enu, _>::from_xyz_rpy(0.0, -4.5, 5.5, 0.0, 10f64.to_radians(), 0.0);
/// let optical_from_enu: Pose3<Optical, Enu> = (enu_from_camera * camera_from_optical()).inverse();
/// let b = cuboid_box(&cam, &optical_from_enu, Vector2::new(30.0, 0.0), 0.0, (4.5, 1.8, 1.5), 0.0).unwrap();
/// assert!(b.u_min < b.u_max && b.v_min < b.v_max && b.v_max < 1080.0);
/// ```
pub fn cuboid_box(
    model: &CameraModel,
    optical_from_enu: &Pose3<Optical, Enu>,
    centre: Vector2<f64>,
    yaw_rad: f64,
    (length_m, width_m, height_m): (f64, f64, f64),
    road_height_m: f64,
) -> Result<PixelBox, Error> {
    let (s, co) = yaw_rad.sin_cos();
    let along = Vector2::new(co, s) * (0.5 * length_m);
    let across = Vector2::new(-s, co) * (0.5 * width_m);
    let mut b = PixelBox {
        u_min: f64::INFINITY,
        v_min: f64::INFINITY,
        u_max: f64::NEG_INFINITY,
        v_max: f64::NEG_INFINITY,
    };
    for (a, w) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
        let xy = centre + along * a + across * w;
        for z in [0.0, height_m] {
            let p = Point3::<Enu>::from_coords(Vector3::new(xy.x, xy.y, road_height_m + z));
            let uv = model.project(*optical_from_enu * p)?;
            b.u_min = b.u_min.min(uv.x);
            b.v_min = b.v_min.min(uv.y);
            b.u_max = b.u_max.max(uv.x);
            b.v_max = b.v_max.max(uv.y);
        }
    }
    Ok(b)
}
