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
//!    it in front of the camera is [`DropReason::AboveHorizon`]. Its covariance is
//!    `J diag(su^2, sv^2) J^T` with `J = d(x, y) / d(u, v)` and `(su, sv)` from
//!    [`box_bottom_centre_sigma_px`]: `J` grows with the distance, mostly along the line of
//!    sight (a pixel of `v` spans more road the flatter the ray).
//! 4. **Contact point.** The box bottom is the image of the object's footprint corner nearest
//!    the camera, not of the footprint's centre (the tracker's state, the truth's reference).
//!    The bottom-centre ground point therefore falls short of the centre along the line of
//!    sight by `e / cos(phi)`, `e` the footprint's half-extent along the camera's horizontal
//!    forward axis ([`box_contact_offset_m`] over an unknown heading, from the class's
//!    `objects.<class>` footprint) and `phi` the angle between the line of sight and that axis
//!    (rows of the image are ground lines across the forward axis). With `contact = "centre"`
//!    the point is moved by the mean offset and the offset's variance is added along the line
//!    of sight; with `"bottom"` the point stays and the offset's second moment is added.
//!    Across the line of sight the box's horizontal centre is off the footprint centre by a
//!    perspective term falling as `1 / d` ([`box_centre_across_sigma_m`]), added as variance
//!    across the line of sight in both models. The
//!    model assumes the object's heading unknown; on a straight road seen along its axis the
//!    offset is nearer `L / 2` and the residual bias is below the offset's sigma.
//!
//! The `thesis` method ([`Method::Thesis`], the baseline as printed) keeps steps 1 and 3 but
//! has no border handling (cut boxes kept as they are) and no contact-point model, and gives
//! every detection the constant covariance `thesis_sigma_m^2 I`.

use std::collections::BTreeMap;

use nalgebra::{Matrix2, Vector2, Vector3};

use super::config::{BorderPolicy, CameraSpec, ContactModel, ObjectSize};
use super::outcome::{DropReason, ScanOutcome};
use crate::error::Error;
use crate::frames::{Enu, Point2};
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

/// The contact offset of one class: along the line of sight (before `1 / cos(phi)`), m, and
/// its footprint for the across term.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ContactOffset {
    mean_m: f64,
    sigma_m: f64,
    size: ObjectSize,
}

/// Turns one configured camera's boxes into position detections (one verb: converts).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraFrontEnd {
    spec: CameraSpec,
    offsets: BTreeMap<String, ContactOffset>,
    /// The camera's forward axis on the ground (unit ENU), `None` when it looks straight down.
    forward: Option<Vector2<f64>>,
    method: Method,
}

impl CameraFrontEnd {
    /// The front-end of a resolved camera, infraloc's method.
    pub fn new(spec: CameraSpec) -> Self {
        Self::with_method(spec, Method::Infraloc)
    }

    /// The front-end of a resolved camera for `method`.
    pub fn with_method(spec: CameraSpec, method: Method) -> Self {
        let offsets = spec
            .classes
            .iter()
            .map(|(k, s)| {
                let (mean_m, sigma_m) = box_contact_offset_m(s.length_m, s.width_m);
                (k.clone(), ContactOffset { mean_m, sigma_m, size: *s })
            })
            .collect();
        let axis = spec.enu_from_optical.rotation() * Vector3::z();
        let forward = Vector2::new(axis.x, axis.y);
        let forward = (forward.norm() > MIN_LINE_OF_SIGHT_M).then(|| forward.normalize());
        CameraFrontEnd { spec, offsets, forward, method }
    }

    /// The camera this front-end serves.
    pub fn spec(&self) -> &CameraSpec {
        &self.spec
    }

    /// Converts the boxes of one image taken at `stamp` (the camera's clock; the configured
    /// time offset is added) into a [`Scan`] of position detections and the drop counts.
    pub fn convert(&self, stamp: Timestamp, boxes: &[BoxDetection]) -> ScanOutcome {
        let stamp = stamp + self.spec.time_offset;
        let mut out = ScanOutcome::empty(Scan {
            stamp,
            sensor: self.spec.id.clone(),
            detections: Vec::with_capacity(boxes.len()),
        });
        for b in boxes {
            match self.position(b) {
                Ok((position, cov, cut)) => {
                    out.inflated += usize::from(cut);
                    out.scan.detections.push(Detection {
                        stamp,
                        sensor: self.spec.id.clone(),
                        class: b.class.clone(),
                        score: b.score,
                        measurement: DetectionMeasurement::Position { position, cov },
                    });
                }
                Err(reason) => out.dropped.add(reason),
            }
        }
        out
    }

    /// One box's ground position, covariance and whether it was inflated as cut.
    fn position(&self, b: &BoxDetection) -> Result<(Point2<Enu>, Matrix<2, 2>, bool), DropReason> {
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
            return Ok((Point2::new(g.point.x(), g.point.y()), cov, false));
        }
        let (su, sv) = box_bottom_centre_sigma_px(s.edge_sigma_px);
        let j = g.jacobian;
        let mut cov = j * Matrix2::new(su * su, 0.0, 0.0, sv * sv) * j.transpose();
        let mut position = Vector2::new(g.point.x(), g.point.y());
        let centre = s.enu_from_optical.origin();
        let sight = position - Vector2::new(centre.x(), centre.y());
        let (shift, second_moment) = match s.contact {
            ContactModel::Centre => (offset.mean_m, offset.sigma_m.powi(2)),
            ContactModel::Bottom => (0.0, offset.mean_m.powi(2) + offset.sigma_m.powi(2)),
        };
        if sight.norm() > MIN_LINE_OF_SIGHT_M {
            let los = sight.normalize();
            let across = Vector2::new(-los.y, los.x);
            let cos_phi = self.forward.map_or(1.0, |f| f.dot(&los).max(CONTACT_COS_FLOOR));
            let across_sigma =
                box_centre_across_sigma_m(offset.size.length_m, offset.size.width_m, sight.norm());
            position += los * (shift / cos_phi);
            cov += los * los.transpose() * (second_moment / (cos_phi * cos_phi))
                + across * across.transpose() * across_sigma.powi(2);
        } else {
            cov += Matrix2::identity() * second_moment;
        }
        if cut {
            cov *= s.border_inflation.powi(2);
        }
        cov = 0.5 * (cov + cov.transpose());
        let finite = cov.iter().chain(position.iter()).all(|v| v.is_finite());
        if !(finite && cov[(0, 0)] > 0.0 && cov.determinant() > 0.0) {
            return Err(DropReason::Degenerate);
        }
        Ok((Point2::from_coords(position), cov, cut))
    }
}

#[cfg(test)]
#[path = "camera_tests.rs"]
mod tests;
