//! The road-side camera: an object detector's boxes of every road user, made the hard way.
//!
//! Per frame, each road user's 3-D box (length, width, height, heading; on the ground) is
//! projected through the true camera ([`CameraModel`]: pinhole + Brown-Conrady distortion) by its
//! 8 corners; the pixel box is their bounding box, so its bottom edge is not the ground contact
//! point (it depends on the user's size and its yaw relative to the camera). Road users are then
//! taken nearest first: the visible part of a box is what lies inside the image and outside the
//! boxes of nearer road users, measured on a [`VISIBILITY_GRID`] x [`VISIBILITY_GRID`] grid of
//! cells over the box. Less than `min_visible_fraction` visible, or a visible part lower than
//! `min_box_height_px`, or beyond `max_range_m`: missed. Otherwise, with probability
//! `detection_probability`, the detector reports the bounding box of the visible part (a box cut
//! by the image border ends at the border), with N(0, edge_sigma_px) on each edge (kept inside
//! the image), the user's class and a score. Then `false_positives_per_frame` (Poisson) random
//! plausible boxes (a car or a pedestrian below the horizon) are added.
//!
//! A road user with a corner at or behind the camera plane (under or behind the pole) is not
//! detected. Corners far outside the image (beyond [`DISTORTION_VALID_SCALE`] times the image's
//! undistorted extent, where a distortion polynomial may fold back into the image) are
//! projected without distortion: they are clipped at the border anyway.

use infraloc_core::frames::{Camera, Enu, Optical, Point3, Pole, Pose3};
use infraloc_core::models::camera::{CameraModel, Distortion, Intrinsics, camera_from_optical};
use infraloc_core::stream::{BoxDetection, FrameData, PixelBox};
use nalgebra::Vector2;

use super::SimSensor;
use super::camera::noisy_box;
use crate::config::RoadsideCameraConfig;
use crate::rng::{self, SimRng};
use crate::world::{RoadUser, World};

/// Cells per side of the grid on which a box's visible share is measured (1/400 of the area).
pub(crate) const VISIBILITY_GRID: usize = 20;
/// Corners farther out than this multiple of the image's undistorted half-extent are projected
/// without distortion (a fitted polynomial is only valid over the image).
pub(crate) const DISTORTION_VALID_SCALE: f64 = 1.5;
/// Nearest depth (optical z) of a box corner the camera images, m.
const MIN_CORNER_DEPTH_M: f64 = 0.1;
/// Score of a fully visible true detection; a partly hidden one scores less.
const TRUE_SCORE_MAX: f64 = 0.95;
/// Lowest score of a true detection (a box at `min_visible_fraction`).
const TRUE_SCORE_MIN: f64 = 0.5;
/// A true detection's score varies by up to this share of its value from image to image.
const TRUE_SCORE_JITTER: f64 = 0.1;
/// False boxes score uniformly in [FALSE_SCORE_MIN, FALSE_SCORE_MAX).
const FALSE_SCORE_MIN: f64 = 0.3;
const FALSE_SCORE_MAX: f64 = 0.7;
/// Share of false boxes labelled `car` (the others `pedestrian`).
const FALSE_CAR_SHARE: f64 = 0.7;
/// A false car box is 30-250 px tall with width/height 1.2-2.2; a false pedestrian 40-200 px
/// with 0.3-0.5 (the shapes a detector fires on).
const FALSE_CAR_HEIGHT_PX: (f64, f64) = (30.0, 250.0);
const FALSE_CAR_ASPECT: (f64, f64) = (1.2, 2.2);
const FALSE_PEDESTRIAN_HEIGHT_PX: (f64, f64) = (40.0, 200.0);
const FALSE_PEDESTRIAN_ASPECT: (f64, f64) = (0.3, 0.5);

/// The box that contains nothing (the start of a hull).
const EMPTY_BOX: PixelBox = PixelBox {
    u_min: f64::INFINITY,
    v_min: f64::INFINITY,
    u_max: f64::NEG_INFINITY,
    v_max: f64::NEG_INFINITY,
};

/// `b` grown to contain the u range `(u0, u1)` and the v range `(v0, v1)`.
fn grow(b: PixelBox, (u0, u1): (f64, f64), (v0, v1): (f64, f64)) -> PixelBox {
    PixelBox {
        u_min: b.u_min.min(u0),
        v_min: b.v_min.min(v0),
        u_max: b.u_max.max(u1),
        v_max: b.v_max.max(v1),
    }
}

/// The true camera of a road-side camera section on a pole at `pole` (`enu_from_pole`):
/// its model and its pose `enu_from_optical`.
pub(crate) fn true_camera(
    cfg: &RoadsideCameraConfig,
    enu_from_pole: &Pose3<Enu, Pole>,
) -> (CameraModel, Pose3<Enu, Optical>) {
    let model = CameraModel {
        intrinsics: Intrinsics {
            fx: cfg.fx_px,
            fy: cfg.fy_px,
            cx: cfg.cx_px,
            cy: cfg.cy_px,
            width: cfg.image_width_px,
            height: cfg.image_height_px,
        },
        distortion: Distortion::from_array(cfg.dist),
    };
    let m = &cfg.mount;
    let pole_from_camera = Pose3::<Pole, Camera>::from_xyz_rpy(
        m.x_m,
        m.y_m,
        m.z_m,
        cfg.roll_deg.to_radians(),
        cfg.pitch_deg.to_radians(),
        m.yaw_deg.to_radians(),
    );
    (model, *enu_from_pole * pole_from_camera * camera_from_optical())
}

/// A road user's box in one image before occlusion: its pixel box (not clipped) and its
/// distance from the camera centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ImageBox {
    /// The projected 3-D box's bounding box, px (may extend beyond the image).
    pub bbox: PixelBox,
    /// Camera centre to the box centre, m.
    pub range_m: f64,
}

/// A box after occlusion and clipping: what a perfect detector would report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct VisibleBox {
    /// Bounding box of the visible part, px (inside the image).
    pub bbox: PixelBox,
    /// Visible share of the whole box's area.
    pub fraction: f64,
}

/// A camera that projects 3-D boxes: the model, the pose, and the distortion's valid radius.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BoxProjector {
    pub model: CameraModel,
    pub enu_from_optical: Pose3<Enu, Optical>,
    optical_from_enu: Pose3<Optical, Enu>,
    /// Squared normalised radius beyond which corners are projected without distortion.
    r2_valid: f64,
}

impl BoxProjector {
    pub(crate) fn new(model: CameraModel, enu_from_optical: Pose3<Enu, Optical>) -> Self {
        let k = &model.intrinsics;
        let (w, h) = (f64::from(k.width), f64::from(k.height));
        let mut r2_max: f64 = 0.0;
        for (u, v) in [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)] {
            let d = Vector2::new((u - k.cx) / k.fx, (v - k.cy) / k.fy);
            let xn = model.normalised_from_pixel(Vector2::new(u, v)).unwrap_or(d);
            r2_max = r2_max.max(xn.norm_squared()).max(d.norm_squared());
        }
        BoxProjector {
            model,
            enu_from_optical,
            optical_from_enu: enu_from_optical.inverse(),
            r2_valid: r2_max * DISTORTION_VALID_SCALE * DISTORTION_VALID_SCALE,
        }
    }

    /// The pixel of a world point (distortion applied inside its valid radius); `None` at or
    /// behind the camera.
    pub(crate) fn pixel(&self, p: Point3<Enu>) -> Option<Vector2<f64>> {
        let q = self.optical_from_enu * p;
        if q.z() < MIN_CORNER_DEPTH_M {
            return None;
        }
        let xn = Vector2::new(q.x() / q.z(), q.y() / q.z());
        if xn.norm_squared() <= self.r2_valid {
            Some(self.model.pixel_from_normalised(xn))
        } else {
            let k = &self.model.intrinsics;
            Some(Vector2::new(k.fx * xn.x + k.cx, k.fy * xn.y + k.cy))
        }
    }

    /// The image box of a road user (by its 8 corners); `None` when a corner is at or behind
    /// the camera.
    pub(crate) fn project(&self, user: &RoadUser<'_>) -> Option<ImageBox> {
        let [l, w, h] = user.size;
        let (s, c) = user.state.yaw.sin_cos();
        let [x0, y0] = user.state.center;
        let mut b = EMPTY_BOX;
        for (a, bb) in [(0.5, 0.5), (0.5, -0.5), (-0.5, 0.5), (-0.5, -0.5)] {
            let (dx, dy) = (a * l, bb * w);
            let (x, y) = (x0 + c * dx - s * dy, y0 + s * dx + c * dy);
            for z in [0.0, h] {
                let uv = self.pixel(Point3::new(x, y, z))?;
                b = grow(b, (uv.x, uv.x), (uv.y, uv.y));
            }
        }
        let centre = self.enu_from_optical.origin();
        let range_m = (x0 - centre.x()).hypot(y0 - centre.y()).hypot(0.5 * h - centre.z());
        Some(ImageBox { bbox: b, range_m })
    }

    /// The visible part of `own` given the boxes of the road users nearer the camera.
    pub(crate) fn visible(&self, own: &PixelBox, nearer: &[PixelBox]) -> Option<VisibleBox> {
        let k = &self.model.intrinsics;
        let (w, h) = (f64::from(k.width), f64::from(k.height));
        let n = VISIBILITY_GRID;
        let (du, dv) = (own.width() / n as f64, own.height() / n as f64);
        if !(du > 0.0 && dv > 0.0) {
            return None;
        }
        let mut seen = 0usize;
        let mut vb = EMPTY_BOX;
        for i in 0..n {
            let u = own.u_min + (i as f64 + 0.5) * du;
            if !(0.0..=w).contains(&u) {
                continue;
            }
            for j in 0..n {
                let v = own.v_min + (j as f64 + 0.5) * dv;
                if !(0.0..=h).contains(&v) {
                    continue;
                }
                let hidden = nearer
                    .iter()
                    .any(|o| u >= o.u_min && u <= o.u_max && v >= o.v_min && v <= o.v_max);
                if hidden {
                    continue;
                }
                seen += 1;
                vb = grow(vb, (u - 0.5 * du, u + 0.5 * du), (v - 0.5 * dv, v + 0.5 * dv));
            }
        }
        if seen == 0 {
            return None;
        }
        let bbox = PixelBox {
            u_min: vb.u_min.max(0.0),
            v_min: vb.v_min.max(0.0),
            u_max: vb.u_max.min(w),
            v_max: vb.v_max.min(h),
        };
        Some(VisibleBox { bbox, fraction: seen as f64 / (n * n) as f64 })
    }

    /// Every road user's visible box at time `t`, nearest first, with the user's index in
    /// `users` (users out of view or entirely hidden are left out).
    pub(crate) fn visible_boxes(
        &self,
        users: &[RoadUser<'_>],
    ) -> Vec<(usize, ImageBox, VisibleBox)> {
        let mut boxes: Vec<(usize, ImageBox)> =
            users.iter().enumerate().filter_map(|(i, u)| Some((i, self.project(u)?))).collect();
        boxes.sort_by(|a, b| a.1.range_m.total_cmp(&b.1.range_m));
        let mut out = Vec::with_capacity(boxes.len());
        for (k, (i, ib)) in boxes.iter().enumerate() {
            let nearer: Vec<PixelBox> = boxes[..k].iter().map(|(_, b)| b.bbox).collect();
            if let Some(v) = self.visible(&ib.bbox, &nearer) {
                out.push((*i, *ib, v));
            }
        }
        out
    }
}

/// The road-side camera as a [`SimSensor`] on a pole (a fixed platform, so its pose, built
/// from the pole's body pose and the camera's mount, pitch and roll, is computed once).
pub(crate) struct RoadsideCameraSensor {
    cfg: RoadsideCameraConfig,
    projector: BoxProjector,
}

impl RoadsideCameraSensor {
    /// The camera of `cfg` on a pole whose body is `enu_from_pole` (level, yawed).
    pub(crate) fn new(cfg: &RoadsideCameraConfig, enu_from_pole: Pose3<Enu, Pole>) -> Self {
        let (model, enu_from_optical) = true_camera(cfg, &enu_from_pole);
        RoadsideCameraSensor {
            cfg: cfg.clone(),
            projector: BoxProjector::new(model, enu_from_optical),
        }
    }

    fn image_size(&self) -> (f64, f64) {
        (f64::from(self.cfg.image_width_px), f64::from(self.cfg.image_height_px))
    }

    /// A random plausible false box.
    fn false_box(&self, rng: &mut SimRng) -> BoxDetection {
        let (w, h) = self.image_size();
        let car = rng::chance(rng, FALSE_CAR_SHARE);
        let (hr, ar) = if car {
            (FALSE_CAR_HEIGHT_PX, FALSE_CAR_ASPECT)
        } else {
            (FALSE_PEDESTRIAN_HEIGHT_PX, FALSE_PEDESTRIAN_ASPECT)
        };
        let between = |r: (f64, f64), rng: &mut SimRng| r.0 + (r.1 - r.0) * rng::uniform(rng);
        let bh = between(hr, rng);
        let bw = bh * between(ar, rng);
        let uc = rng::uniform(rng) * w;
        // The bottom below the principal point: on the road, not in the sky.
        let cy = self.cfg.cy_px;
        let vb = cy + rng::uniform(rng) * (h - cy);
        let bbox = PixelBox {
            u_min: (uc - 0.5 * bw).max(0.0),
            v_min: (vb - bh).max(0.0),
            u_max: (uc + 0.5 * bw).min(w),
            v_max: vb,
        };
        let score = between((FALSE_SCORE_MIN, FALSE_SCORE_MAX), rng);
        BoxDetection { class: if car { "car" } else { "pedestrian" }.to_string(), score, bbox }
    }
}

impl SimSensor for RoadsideCameraSensor {
    fn sample(&mut self, t: f64, world: &World, rng: &mut SimRng) -> Vec<FrameData> {
        let users = world.road_users(t);
        let c = &self.cfg;
        let size = self.image_size();
        let mut dets = Vec::new();
        for (i, ib, vis) in self.projector.visible_boxes(&users) {
            if vis.fraction < c.min_visible_fraction
                || vis.bbox.height() < c.min_box_height_px
                || ib.range_m > c.max_range_m
            {
                continue;
            }
            if !rng::chance(rng, c.detection_probability) {
                continue;
            }
            let bbox = noisy_box(&vis.bbox, c.edge_sigma_px, size, rng);
            let share = (vis.fraction - c.min_visible_fraction) / (1.0 - c.min_visible_fraction);
            let score = TRUE_SCORE_MIN
                + (TRUE_SCORE_MAX - TRUE_SCORE_MIN)
                    * share.clamp(0.0, 1.0)
                    * (1.0 - TRUE_SCORE_JITTER * rng::uniform(rng));
            dets.push(BoxDetection { class: users[i].class.to_string(), score, bbox });
        }
        for _ in 0..rng::poisson(rng, c.false_positives_per_frame) {
            dets.push(self.false_box(rng));
        }
        vec![FrameData::CameraDetections(dets)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::UserState;

    /// Camera 1 of active-base: 5.5 m up a pole at (0, -8.16), looking 20 deg left of East and
    /// 14 deg down.
    fn projector() -> BoxProjector {
        let cfg = RoadsideCameraConfig {
            mount: crate::config::MountConfig::new(0.0, 0.0, 5.5, 20.0),
            pitch_deg: 14.0,
            dist: [-0.12, 0.03, 0.0005, -0.0003, 0.0],
            ..RoadsideCameraConfig::default()
        };
        let pole = Pose3::<Enu, Pole>::from_planar(0.0, -8.16, 0.0, 0.0);
        let (model, pose) = true_camera(&cfg, &pole);
        BoxProjector::new(model, pose)
    }

    fn car(id: u64, x: f64, y: f64) -> RoadUser<'static> {
        RoadUser {
            id,
            class: "car",
            state: UserState { center: [x, y], velocity: [5.0, 0.0], yaw: 0.0 },
            size: [4.5, 1.8, 1.5],
        }
    }

    #[test]
    fn the_box_bottom_is_below_the_contact_point_and_the_box_is_the_corners_hull() {
        let p = projector();
        let c = car(1, 30.0, -1.83);
        let b = p.project(&c).unwrap().bbox;
        // The centre's ground point projects above the box bottom (the near bottom edge).
        let centre = p.pixel(Point3::new(30.0, -1.83, 0.0)).unwrap();
        assert!(b.v_max > centre.y + 10.0, "{b:?} vs {centre:?}");
        assert!(centre.x > b.u_min && centre.x < b.u_max);
        // Every corner is inside the box, and the box touches corners on all four sides.
        let mut touched = [false; 4];
        for (dx, dy) in [(2.25, 0.9), (2.25, -0.9), (-2.25, 0.9), (-2.25, -0.9)] {
            for z in [0.0, 1.5] {
                let uv = p.pixel(Point3::new(30.0 + dx, -1.83 + dy, z)).unwrap();
                assert!(uv.x >= b.u_min - 1e-9 && uv.x <= b.u_max + 1e-9);
                assert!(uv.y >= b.v_min - 1e-9 && uv.y <= b.v_max + 1e-9);
                touched[0] |= (uv.x - b.u_min).abs() < 1e-9;
                touched[1] |= (uv.x - b.u_max).abs() < 1e-9;
                touched[2] |= (uv.y - b.v_min).abs() < 1e-9;
                touched[3] |= (uv.y - b.v_max).abs() < 1e-9;
            }
        }
        assert!(touched.iter().all(|t| *t));
        // Through the core model: the same pixel as CameraModel::project.
        let q = p.enu_from_optical.inverse() * Point3::new(32.25, -0.93, 1.5);
        let uv = p.model.project(q).unwrap();
        assert!((uv - p.pixel(Point3::new(32.25, -0.93, 1.5)).unwrap()).norm() < 1e-9);
    }

    #[test]
    fn a_car_behind_another_is_hidden_and_a_partly_hidden_one_reports_its_visible_part() {
        let p = projector();
        // A car in the right lane 1.5 m behind a box truck (8.5 x 2.5 x 3.4 m).
        let near = RoadUser { size: [8.5, 2.5, 3.4], class: "truck", ..car(1, 25.0, -1.83) };
        let far = car(2, 32.0, -1.83);
        let users = [far, near];
        let boxes = p.visible_boxes(&users);
        assert_eq!(users[boxes[0].0].id, 1, "nearest first");
        assert!((boxes[0].2.fraction - 1.0).abs() < 1e-12);
        let hidden = boxes.iter().find(|(i, _, _)| users[*i].id == 2).map_or(0.0, |b| b.2.fraction);
        assert!(hidden < 0.4, "the far car is mostly hidden: {hidden}");
        // A car in the next lane is partly hidden (a corner of its box, behind the near car):
        // its visible box lies inside its box.
        let beside = car(3, 31.0, 1.83);
        let users = [car(1, 25.0, -1.83), beside];
        let boxes = p.visible_boxes(&users);
        let (_, ib, vis) = boxes.iter().find(|(i, _, _)| users[*i].id == 3).unwrap();
        assert!(vis.fraction > 0.3 && vis.fraction < 1.0, "{}", vis.fraction);
        let b = ib.bbox;
        assert!(vis.bbox.u_min >= b.u_min - 1e-9 && vis.bbox.u_max <= b.u_max + 1e-9);
        assert!(vis.bbox.v_min >= b.v_min - 1e-9 && vis.bbox.v_max <= b.v_max + 1e-9);
    }

    #[test]
    fn boxes_are_clipped_at_the_image_border() {
        let p = projector();
        let w = f64::from(p.model.intrinsics.width);
        let h = f64::from(p.model.intrinsics.height);
        // Near the bottom of the image, a car entering the view: its box extends beyond the
        // bottom border; the visible part ends at the border.
        let mut cut = None;
        for k in 0..200 {
            let x = 4.0 + 0.1 * f64::from(k);
            let u = car(1, x, -3.0);
            let ib = p.project(&u).unwrap();
            if ib.bbox.v_max > h + 20.0 && ib.bbox.v_min < h - 100.0 {
                cut = Some((ib, p.visible(&ib.bbox, &[]).unwrap()));
                break;
            }
        }
        let (ib, vis) = cut.expect("a car cut by the bottom border");
        assert_eq!(vis.bbox.v_max, h);
        assert!(vis.fraction < 1.0 && vis.bbox.u_max <= w && vis.bbox.u_min >= 0.0);
        assert!((vis.bbox.v_min - ib.bbox.v_min).abs() < ib.bbox.height() / 20.0 + 1e-9);
        // Entirely outside (behind the camera's view): nothing.
        assert!(
            p.project(&car(1, -30.0, -1.83)).is_none()
                || p.visible(&p.project(&car(1, -30.0, -1.83)).unwrap().bbox, &[]).is_none()
        );
    }
}
