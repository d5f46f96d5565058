//! The camera front-end: a road-side camera's detector boxes -> ground-plane positions with
//! their covariance (docs/design.md 3, "Road-side camera").
//!
//! For each box (`u_min, v_min, u_max, v_max`):
//!
//! 1. **Checks** (each failure a counted [`DropReason`], never an error): finite edges and score
//!    and a positive size ([`DropReason::InvalidBox`]); a kept class
//!    ([`DropReason::ClassNotKept`]); `score >= min_score` ([`DropReason::LowScore`]); some part
//!    inside the image ([`DropReason::OutsideImage`]).
//! 2. **Border.** A box whose left, right or bottom edge lies within `border_margin_px` of the
//!    image border is cut: the object goes on outside the image, so its bottom-centre pixel is
//!    not that of the object. `border = "drop"` drops it ([`DropReason::BorderCut`]);
//!    `"inflate"` keeps it with its position sigma multiplied by `border_inflation`. A cut top
//!    edge does not move the contact point and is ignored.
//! 3. **Back-projection.** The bottom-centre pixel `((u_min + u_max) / 2, v_max)` goes through
//!    [`CameraModel::ground_intersection`](crate::models::camera::CameraModel::ground_intersection)
//!    (lens distortion removed) to the road plane `z = road_height_m`; a ray that does not meet
//!    it in front of the camera (or a pixel the lens model cannot undistort) is
//!    [`DropReason::AboveHorizon`]. Its covariance is
//!    `J diag(su^2, sv^2) J^T` with `J = d(x, y) / d(u, v)` and `(su, sv)` from
//!    [`box_bottom_centre_sigma_px`]: `J` grows with the distance, mostly along the line of
//!    sight (a pixel of `v` spans more road the flatter the ray). When the pose file has a
//!    `pose_covariance`, its effect on the ground point (`J_pose P J_pose^T`,
//!    [`ground_point_pose_jacobian`]) is added: a far point of a poorly calibrated camera is
//!    uncertain along the line of sight by metres, and says so.
//! 4. **Contact point.** The box bottom is the image of the object's footprint corner nearest
//!    the camera, not of the footprint's centre (the tracker's state, the truth's reference),
//!    and its column the middle of the object's extreme bearings: the bottom-centre ground
//!    point falls short of the centre by about half the footprint's extent along the line of
//!    sight (~2 m for a car) and off it across by a perspective term. [`super::contact`] models
//!    the object as its class's cuboid (`objects.<class>`), finds the centres whose box would
//!    give this bottom point over the class's heading prior (`heading = "any"` or `"road"`
//!    about `road_yaw_deg`), and returns their mean and spread. With `contact = "centre"` the
//!    detection is that mean with the spread added to the covariance; with `"bottom"` it stays
//!    at the bottom point with the offsets' whole second moment added; with `"calibrated"` (a
//!    pose from a drive-through's box bottoms) it moves by the difference of its class's and
//!    the calibration vehicle's offsets, the spread added. Where the cuboid cannot
//!    be projected (a corner behind the camera), the far-field laws stand in:
//!    [`box_contact_offset_m`] along the line of sight (times `1 / cos(phi)`, `phi` the angle
//!    between the line of sight and the camera's forward axis: the image rows are ground lines
//!    across that axis) and [`box_centre_across_sigma_m`] across it.
//!
//! The `thesis` method ([`Method::Thesis`], the baseline as printed) keeps steps 1 and 3 but
//! has no border handling (cut boxes kept as they are) and no contact-point model, and gives
//! every detection the constant covariance `thesis_sigma_m^2 I`.

use std::collections::BTreeMap;

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

use super::config::{BorderPolicy, CameraSpec, ContactModel, HeadingPrior, ObjectClass};
use super::contact::{self, Headings, View};
use super::outcome::{DropReason, ScanOutcome};
use super::resolved::on_pack_clock;
use crate::error::Error;
use crate::frames::{Enu, Optical, Point2, Point3, Pose3};
use crate::linalg::Matrix;
use crate::models::noise::{
    box_bottom_centre_sigma_px, box_centre_across_sigma_m, box_contact_offset_m,
};
use crate::passive::Method;
use crate::stream::BoxDetection;
use crate::time::Timestamp;
use crate::track::{Detection, DetectionMeasurement, Scan};

/// Smallest `cos(phi)` between the line of sight and the camera's forward axis in the contact
/// offset's `1 / cos(phi)`: 60 degrees, beyond the half field of view of any road-side lens
/// this model is meant for (1920 px at fx = 1400 is 34 degrees), so the factor stays <= 2.
const CONTACT_COS_FLOOR: f64 = 0.5;

/// Nearest a ground point may be to the foot of the camera for its line of sight to have a
/// direction, m; nearer, the contact offset is added isotropically.
const MIN_LINE_OF_SIGHT_M: f64 = 0.01;

/// One kept class: its cuboid and heading prior, and the far-field offset laws' values (the
/// fallback when the cuboid cannot be projected).
#[derive(Debug, Clone, Copy, PartialEq)]
struct ContactOffset {
    mean_m: f64,
    sigma_m: f64,
    class: ObjectClass,
    headings: Headings,
}

/// Turns one configured camera's boxes into position detections (one verb: converts).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraFrontEnd {
    spec: CameraSpec,
    offsets: BTreeMap<String, ContactOffset>,
    /// The calibration vehicle's offset ([`ContactModel::Calibrated`]).
    reference: Option<ContactOffset>,
    /// The camera's forward axis on the ground (unit ENU), `None` when it looks straight down.
    forward: Option<Vector2<f64>>,
    /// The inverse of the calibrated pose, for projecting.
    optical_from_enu: Pose3<Optical, Enu>,
    method: Method,
}

impl CameraFrontEnd {
    /// The front-end of a resolved camera, infraloc's method.
    pub fn new(spec: CameraSpec) -> Self {
        Self::with_method(spec, Method::Infraloc)
    }

    /// The front-end of a resolved camera for `method`.
    pub fn with_method(spec: CameraSpec, method: Method) -> Self {
        let offset_of = |s: &ObjectClass| {
            let (mean_m, sigma_m) = box_contact_offset_m(s.length_m, s.width_m);
            let headings = match (s.heading, spec.road_yaw_rad) {
                (HeadingPrior::Road, Some(yaw_rad)) => {
                    Headings::Road { yaw_rad, sigma_rad: spec.road_heading_sigma_rad }
                }
                _ => Headings::Any,
            };
            ContactOffset { mean_m, sigma_m, class: *s, headings }
        };
        let offsets = spec.classes.iter().map(|(k, s)| (k.clone(), offset_of(s))).collect();
        let reference = match spec.contact {
            ContactModel::Calibrated => spec.calibration_class.as_ref().map(offset_of),
            _ => None,
        };
        let axis = spec.enu_from_optical.rotation() * Vector3::z();
        let forward = Vector2::new(axis.x, axis.y);
        let forward = (forward.norm() > MIN_LINE_OF_SIGHT_M).then(|| forward.normalize());
        let optical_from_enu = spec.enu_from_optical.inverse();
        CameraFrontEnd { spec, offsets, reference, forward, optical_from_enu, method }
    }

    /// The camera this front-end serves.
    pub fn spec(&self) -> &CameraSpec {
        &self.spec
    }

    /// Converts the boxes of one image taken at `stamp` (the camera's clock; the configured
    /// time offset is added) into a [`Scan`] of position detections and the drop counts.
    pub fn convert(&self, stamp: Timestamp, boxes: &[BoxDetection]) -> ScanOutcome {
        let stamp = on_pack_clock(stamp, self.spec.time_offset);
        let mut out = ScanOutcome::empty(Scan {
            stamp,
            sensor: self.spec.id.clone(),
            detections: Vec::with_capacity(boxes.len()),
        });
        for b in boxes {
            match self.position(b) {
                Ok(Ground { position, cov, systematic_cov, cut }) => {
                    out.inflated += usize::from(cut);
                    out.scan.detections.push(Detection {
                        stamp,
                        sensor: self.spec.id.clone(),
                        class: b.class.clone(),
                        score: b.score,
                        measurement: DetectionMeasurement::Position { position, cov },
                        systematic_cov,
                    });
                }
                Err(reason) => out.dropped.add(reason),
            }
        }
        out
    }

    /// One box's ground position, covariance, systematic part and whether it was inflated as
    /// cut.
    fn position(&self, b: &BoxDetection) -> Result<Ground, DropReason> {
        let s = &self.spec;
        if !b.bbox.is_valid() || !b.score.is_finite() {
            return Err(DropReason::InvalidBox);
        }
        let offset = *self.offsets.get(&b.class).ok_or(DropReason::ClassNotKept)?;
        if b.score < s.min_score {
            return Err(DropReason::LowScore);
        }
        let (w, h) = (f64::from(s.model.intrinsics.width), f64::from(s.model.intrinsics.height));
        let bb = &b.bbox;
        if bb.u_max <= 0.0 || bb.u_min >= w || bb.v_max <= 0.0 || bb.v_min >= h {
            return Err(DropReason::OutsideImage);
        }
        let m = s.border_margin_px;
        let thesis = self.method == Method::Thesis;
        let cut = !thesis && (bb.u_min <= m || bb.u_max >= w - m || bb.v_max >= h - m);
        if cut && s.border == BorderPolicy::Drop {
            return Err(DropReason::BorderCut);
        }
        let uv = Vector2::new(0.5 * (bb.u_min + bb.u_max), bb.v_max);
        let g =
            s.model.ground_intersection(&s.enu_from_optical, uv, s.road_height_m).map_err(|e| {
                match e {
                    Error::NonFinite { .. } => DropReason::InvalidBox,
                    _ => DropReason::AboveHorizon,
                }
            })?;
        if thesis {
            let cov = Matrix2::identity() * s.thesis_sigma_m.powi(2);
            let position = Point2::new(g.point.x(), g.point.y());
            return Ok(Ground { position, cov, systematic_cov: None, cut: false });
        }
        let (su, sv) = box_bottom_centre_sigma_px(s.edge_sigma_px);
        let j = g.jacobian;
        let noise = j * Matrix2::new(su * su, 0.0, 0.0, sv * sv) * j.transpose();
        // What one object's detections by this camera share: the pose's error and (below) the
        // object's unknown size.
        let mut systematic = Matrix2::zeros();
        if let Some(p) = &s.pose_covariance {
            let jp = ground_point_pose_jacobian(&s.enu_from_optical, &g.point)
                .ok_or(DropReason::AboveHorizon)?;
            systematic += jp * p * jp.transpose();
        }
        let mut position = Vector2::new(g.point.x(), g.point.y());
        let view = View {
            model: &s.model,
            enu_from_optical: &s.enu_from_optical,
            optical_from_enu: self.optical_from_enu,
            road_height_m: s.road_height_m,
        };
        let bottom = s.contact == ContactModel::Bottom;
        let centre_of = |o: &ContactOffset| {
            contact::centre_from_bottom(&view, position, &o.class, o.headings, bottom)
        };
        let reference = self.reference.as_ref().map(|r| (r, centre_of(r)));
        match (centre_of(&offset), reference) {
            (Some((centre, offset_cov)), None) => {
                if !bottom {
                    position = centre;
                }
                systematic += offset_cov;
            }
            // The pose maps the calibration vehicle's box bottom to its reference already.
            (Some((centre, offset_cov)), Some((_, Some((reference, _))))) => {
                position += centre - reference;
                systematic += offset_cov;
            }
            (_, reference) => {
                let shift = reference.map_or(0.0, |(r, _)| r.mean_m);
                self.far_field_offset(&offset, shift, &mut position, &mut systematic);
            }
        }
        let mut cov = noise + systematic;
        if cut {
            cov *= s.border_inflation.powi(2);
        }
        cov = 0.5 * (cov + cov.transpose());
        let systematic = 0.5 * (systematic + systematic.transpose());
        let finite =
            cov.iter().chain(position.iter()).chain(systematic.iter()).all(|v| v.is_finite());
        if !(finite && cov[(0, 0)] > 0.0 && cov.determinant() > 0.0) {
            return Err(DropReason::Degenerate);
        }
        Ok(Ground {
            position: Point2::from_coords(position),
            cov,
            systematic_cov: Some(systematic),
            cut,
        })
    }
}

/// One box on the road plane.
struct Ground {
    position: Point2<Enu>,
    cov: Matrix<2, 2>,
    /// The part of `cov` one object's detections by this camera share.
    systematic_cov: Option<Matrix<2, 2>>,
    cut: bool,
}

/// `d(x, y) / d(w, C)` of the ground point `ground` (ENU) a fixed pixel maps to, for the pose
/// perturbation of `POSE.toml`'s `pose_covariance` (`w` the camera-side rotation vector of
/// `R = exp([w]x) R0`, `C` the camera centre; the convention is stated in
/// [`crate::calib::files`]): `J = P [ [d]x R0^T | I ]` with `d = ground - C` and
/// `P = I - d e_z^T / d_z` (the change of the ray slid back onto the road plane), its x and y
/// rows. `None` for a ray parallel to the road plane.
///
/// Derivation: the world ray is `R^T d_o`; `R^T = R0^T exp(-[w]x)`, so it moves by
/// `R0^T [d_o]x w = [d]x R0^T w` (scaled to `d`), and `g = C + d (z_road - C_z) / d_z`.
pub fn ground_point_pose_jacobian(
    enu_from_optical: &Pose3<Enu, Optical>,
    ground: &Point3<Enu>,
) -> Option<Matrix<2, 6>> {
    let d = (*ground - enu_from_optical.origin()).coords;
    if d.z.abs() < f64::EPSILON * d.norm().max(1.0) {
        return None;
    }
    let p = Matrix3::identity() - d * Vector3::z().transpose() / d.z;
    let r0_t = enu_from_optical.rotation().to_rotation_matrix().into_inner();
    let dw = p * d.cross_matrix() * r0_t;
    let mut j = Matrix::<2, 6>::zeros();
    j.fixed_view_mut::<2, 3>(0, 0).copy_from(&dw.fixed_view::<2, 3>(0, 0));
    j.fixed_view_mut::<2, 3>(0, 3).copy_from(&p.fixed_view::<2, 3>(0, 0));
    Some(j)
}

impl CameraFrontEnd {
    /// The analytic far-field contact offset ([`box_contact_offset_m`] along the line of sight
    /// times `1 / cos(phi)`, [`box_centre_across_sigma_m`] across), for when the cuboid model
    /// cannot be projected (a corner behind the camera); `calibrated_m` is the calibration
    /// vehicle's mean offset, already in the pose ([`ContactModel::Calibrated`]).
    fn far_field_offset(
        &self,
        offset: &ContactOffset,
        calibrated_m: f64,
        position: &mut Vector2<f64>,
        cov: &mut Matrix2<f64>,
    ) {
        let s = &self.spec;
        let centre = s.enu_from_optical.origin();
        let sight = *position - Vector2::new(centre.x(), centre.y());
        let (shift, second_moment) = match s.contact {
            ContactModel::Centre => (offset.mean_m, offset.sigma_m.powi(2)),
            ContactModel::Calibrated => (offset.mean_m - calibrated_m, offset.sigma_m.powi(2)),
            ContactModel::Bottom => (0.0, offset.mean_m.powi(2) + offset.sigma_m.powi(2)),
        };
        if sight.norm() > MIN_LINE_OF_SIGHT_M {
            let los = sight.normalize();
            let across = Vector2::new(-los.y, los.x);
            let cos_phi = self.forward.map_or(1.0, |f| f.dot(&los).max(CONTACT_COS_FLOOR));
            let across_sigma = box_centre_across_sigma_m(
                offset.class.length_m,
                offset.class.width_m,
                sight.norm(),
            );
            *position += los * (shift / cos_phi);
            *cov += los * los.transpose() * (second_moment / (cos_phi * cos_phi))
                + across * across.transpose() * across_sigma.powi(2);
        } else {
            *cov += Matrix2::identity() * second_moment;
        }
    }
}

#[cfg(test)]
#[path = "camera_tests.rs"]
mod tests;
