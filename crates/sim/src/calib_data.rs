//! Calibration data made the real way: what an integrator collects to calibrate the poles'
//! sensors, never their true poses.
//!
//! - **Camera control points** (docs/design.md 3, "Camera calibration"): the ego vehicle with its
//!   RTK rover (`[sensors.gnss]`) drives the scenario's track once per lane of
//!   `calibration.drive_lanes` (same speed plan, no lane change). In every image in which the
//!   road-side camera's detector finds the rover fully visible ([`FULLY_VISIBLE`] of its box,
//!   after occlusion, inside the image, detected with `detection_probability`), the bottom
//!   centre of its noisy box is paired with the rover's RTK fix (the receiver's 10 Hz track with
//!   its noise, interpolated linearly at the image's stamp (the camera's clock, off by its
//!   `clock_offset_s`), as `calibrate collect` does) put on
//!   the road plane (`z = 0`). So a control point carries the real errors: the box bottom is
//!   not the antenna (the box's near bottom edge, lever arm, vehicle size and yaw), edge pixel
//!   noise, RTK noise. A share `camera_outlier_fraction` of the points takes the box of another
//!   detection (another road user in the image, or a false box) instead: a wrong pairing. With
//!   `camera_cluster_window_s` all points come from one window of the drive, every lane's pass
//!   through it (a badly calibrated camera's few, clustered points).
//! - **Chessboard sessions**: `chessboard_views` views of a `board_rows` x `board_cols` board of
//!   `board_square_m` squares, held 1.2-3 m in front of the camera, tilted up to 30 degrees,
//!   projected through the true camera with N(0, corner_sigma_px) per coordinate; views with a
//!   corner outside the image are not taken.
//! - **Radar control points**: the pole radar's object list (its own model: noise, misses,
//!   clutter, lag) during the same passes; the object nearest the rover (within
//!   [`RADAR_MATCH_M`]) is paired with the rover's RTK fix at the radar's stamp (its own clock;
//!   `t_s` is that stamp, so the radar-to-RTK offset can be estimated); a share
//!   `radar_outlier_fraction` takes another object of the frame (or a random point of the field of
//!   view) instead.
//!
//! Times of pass `k` are shifted by `k * (pass length + PASS_GAP_S)` so the whole session is
//! one clock.

use infraloc_core::frames::{Enu, Optical, Point3, Pose3};
use infraloc_core::models::camera::CameraModel;
use infraloc_core::stream::{FrameData, PixelBox};
use nalgebra::{UnitQuaternion, Vector2, Vector3};
use serde::Serialize;

use crate::config::{PoleConfig, RoadsideCameraConfig, ScenarioConfig};
use crate::poles::{InstalledPole, installed_poles};
use crate::rng::{self, SimRng};
use crate::scenario::Scenario;
use crate::sensors::roadside_camera::{BoxProjector, true_camera};
use crate::sensors::{Mount, Platform, SimSensor, radar::RadarSensor};
use crate::world::World;

/// Share of the rover's box that must be visible for a control point (a careful integrator
/// keeps only clean, whole boxes).
pub const FULLY_VISIBLE: f64 = 0.95;
/// Largest distance between the rover and the radar object paired with it, m.
pub const RADAR_MATCH_M: f64 = 3.0;
/// Gap between two drive-through passes on the session clock, s.
pub const PASS_GAP_S: f64 = 10.0;
/// Nearest and farthest distance of the chessboard from the camera, m.
const BOARD_DISTANCE_M: (f64, f64) = (1.2, 3.0);
/// Largest tilt of the chessboard about each axis, rad (30 degrees).
const BOARD_TILT_RAD: f64 = std::f64::consts::PI / 6.0;
/// Stream-tag stride between drive-through passes (more poles than this share streams).
const MAX_POLES: u64 = 1 << 12;
/// Attempts at a random board pose with every corner in the image, per view.
const BOARD_ATTEMPTS: usize = 200;

/// One chessboard corner seen in one view (a row of `corners_<cam>.csv`: `view,corner,u,v`,
/// `corner = row * cols + col`, board point `(col * S, row * S, 0)`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CornerObservation {
    /// View index.
    pub view: u32,
    /// Corner index, `row * cols + col`.
    pub corner: u32,
    /// Pixel u, px.
    pub u: f64,
    /// Pixel v, px.
    pub v: f64,
}

/// One camera control point (a row of `points_<cam>.csv`: `u,v,x,y,z`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControlPoint {
    /// Pixel u of the box's bottom centre, px.
    pub u: f64,
    /// Pixel v of the box's bottom centre, px.
    pub v: f64,
    /// The rover's RTK east position, m (ENU).
    pub x: f64,
    /// The rover's RTK north position, m.
    pub y: f64,
    /// On the road plane, m.
    pub z: f64,
}

/// One radar control point (a row of `radar_<radar>.csv`: `radar_x_m,radar_y_m,x_m,y_m,t_s`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RadarControlPoint {
    /// The radar object along the boresight, m (radar frame).
    pub radar_x_m: f64,
    /// The radar object to the left, m.
    pub radar_y_m: f64,
    /// The rover's RTK east position at the radar's stamp, m.
    pub x_m: f64,
    /// The rover's RTK north position, m.
    pub y_m: f64,
    /// The radar's stamp on the session clock, s.
    pub t_s: f64,
}

/// One RTK fix of the rover (a row of `rover_track.csv`: `t_s,x_m,y_m`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RoverFix {
    /// Time on the session clock, s.
    pub t_s: f64,
    /// East, m.
    pub x_m: f64,
    /// North, m.
    pub y_m: f64,
}

/// What one road-side camera's calibration sessions collected.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraSession {
    /// The camera's sensor name.
    pub camera: String,
    /// Chessboard inner corners per column and per row, square size m.
    pub board: (u32, u32, f64),
    /// The chessboard corners, view by view.
    pub corners: Vec<CornerObservation>,
    /// The control points, in time order.
    pub points: Vec<ControlPoint>,
}

/// What one road-side radar's drive-through collected.
#[derive(Debug, Clone, PartialEq)]
pub struct RadarSession {
    /// The radar's sensor name.
    pub radar: String,
    /// The control points, in time order.
    pub points: Vec<RadarControlPoint>,
}

/// Every calibration session of a scenario's poles.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationData {
    /// One per pole camera, in pole order.
    pub cameras: Vec<CameraSession>,
    /// One per pole radar, in pole order.
    pub radars: Vec<RadarSession>,
    /// The rover's RTK track over every pass.
    pub rover_track: Vec<RoverFix>,
}

/// The true calibration of one road-side sensor (for evaluation only: never written beside a
/// log for an estimator).
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum RoadsideTruth {
    /// A camera: its true model and pose.
    Camera {
        /// Sensor name.
        name: String,
        /// Intrinsics and distortion.
        model: CameraModel,
        /// `enu_from_optical`.
        enu_from_optical: Pose3<Enu, Optical>,
    },
    /// A radar: `world = P + R(theta) r` in the plane.
    Radar {
        /// Sensor name.
        name: String,
        /// P, ENU m.
        px_m: f64,
        /// P, ENU m.
        py_m: f64,
        /// theta, rad.
        theta_rad: f64,
    },
}

/// The true calibration of every road-side sensor of `scenario`, in pole order (camera, then
/// radar).
pub fn roadside_truth(scenario: &Scenario) -> Vec<RoadsideTruth> {
    let cfg = scenario.config();
    let world = World::build(cfg);
    let mut out = Vec::new();
    for p in installed_poles(cfg, &world) {
        let pose = p.enu_from_pole;
        if let Some(c) = &p.camera {
            let (model, enu_from_optical) = true_camera(c, &pose);
            out.push(RoadsideTruth::Camera { name: c.name.clone(), model, enu_from_optical });
        }
        if let Some(r) = &p.radar {
            let o = pose.origin();
            let (s, c) = pose.yaw().sin_cos();
            let m = &r.mount;
            out.push(RoadsideTruth::Radar {
                name: r.name.clone(),
                px_m: o.x() + c * m.x_m - s * m.y_m,
                py_m: o.y() + s * m.x_m + c * m.y_m,
                theta_rad: infraloc_core::angle::wrap_angle(pose.yaw() + m.yaw_deg.to_radians()),
            });
        }
    }
    out
}

/// One drive-through pass: its world, the rover's noisy RTK track (pass clock), the time shift
/// onto the session clock.
struct Pass {
    world: World,
    track: Vec<RoverFix>,
    shift: f64,
}

impl Pass {
    /// The RTK position interpolated at pass time `t` (`None` outside the track).
    fn rtk_at(&self, t: f64) -> Option<[f64; 2]> {
        let i = self.track.partition_point(|f| f.t_s <= t);
        if i == 0 || i >= self.track.len() {
            return None;
        }
        let (a, b) = (self.track[i - 1], self.track[i]);
        let f = (t - a.t_s) / (b.t_s - a.t_s);
        Some([a.x_m + f * (b.x_m - a.x_m), a.y_m + f * (b.y_m - a.y_m)])
    }
}

/// Sample times `offset + k / rate` up to `end`.
fn sample_times(offset: f64, rate: f64, end: f64) -> impl Iterator<Item = f64> {
    (0u64..).map(move |k| offset + k as f64 / rate).take_while(move |t| *t <= end + 1e-9)
}

fn drive_passes(cfg: &ScenarioConfig, lanes: &[u32], rng: &mut SimRng) -> Vec<Pass> {
    let Some(gnss) = &cfg.sensors.gnss else { return Vec::new() };
    let mut shift = 0.0;
    let mut passes = Vec::new();
    for &lane in lanes {
        let mut c = cfg.clone();
        c.vehicle.track.start_lane = lane;
        c.vehicle.track.lane_changes.clear();
        let world = World::build(&c);
        let mount = Mount::ego(gnss.mount);
        let end = world.traj.end_time;
        let track = sample_times(gnss.start_offset_s, gnss.rate_hz, end)
            .map(|t| {
                let p = crate::sensors::gnss::antenna_position(&world, &mount, t);
                let sigma = gnss.position_sigma_m;
                RoverFix {
                    t_s: t,
                    x_m: p.x() + rng::normal(rng, sigma),
                    y_m: p.y() + rng::normal(rng, sigma),
                }
            })
            .collect();
        passes.push(Pass { world, track, shift });
        shift += end + PASS_GAP_S;
    }
    passes
}

/// Picks `n` of `items` uniformly without replacement, keeping their order.
fn pick<T: Copy>(items: &[T], n: usize, rng: &mut SimRng) -> Vec<T> {
    let mut idx: Vec<usize> = (0..items.len()).collect();
    for i in 0..idx.len().min(n) {
        let j = i + ((rng::uniform(rng) * (idx.len() - i) as f64) as usize).min(idx.len() - i - 1);
        idx.swap(i, j);
    }
    let mut chosen: Vec<usize> = idx.into_iter().take(n).collect();
    chosen.sort_unstable();
    chosen.into_iter().map(|i| items[i]).collect()
}

/// The bottom centre of a box.
fn bottom_centre(b: &PixelBox) -> (f64, f64) {
    (0.5 * (b.u_min + b.u_max), b.v_max)
}

/// A candidate control point: session time, the rover's box pixel, a wrong box's pixel (if the
/// image had another detection), the RTK position.
#[derive(Clone, Copy)]
struct Candidate {
    t: f64,
    rover_px: (f64, f64),
    other_px: Option<(f64, f64)>,
    rtk: [f64; 2],
}

fn camera_session(
    cfg: &ScenarioConfig,
    pole: (&PoleConfig, &InstalledPole),
    cam: &RoadsideCameraConfig,
    passes: &[Pass],
    rng: &mut SimRng,
) -> CameraSession {
    let (pole, installed) = pole;
    let cal = cfg.calibration.clone().unwrap_or_default();
    let pc = &pole.calibration;
    let mut candidates = Vec::new();
    let size = (f64::from(cam.image_width_px), f64::from(cam.image_height_px));
    let (model, pose) = true_camera(cam, &installed.enu_from_pole);
    let projector = BoxProjector::new(model, pose);
    for pass in passes {
        for t in sample_times(cam.start_offset_s, cam.rate_hz, pass.world.traj.end_time) {
            let users = pass.world.road_users(t);
            let boxes = projector.visible_boxes(&users);
            let Some(rover) = boxes.iter().find(|(i, _, _)| users[*i].id == 0) else { continue };
            let (_, ib, vis) = rover;
            if vis.fraction < FULLY_VISIBLE
                || vis.bbox.height() < cam.min_box_height_px
                || ib.range_m > cam.max_range_m
                || !rng::chance(rng, cam.detection_probability)
            {
                continue;
            }
            // The collector pairs by the image's stamp (the camera's own clock).
            let Some(rtk) = pass.rtk_at(t + cam.clock_offset_s) else { continue };
            let noisy = crate::sensors::camera::noisy_box(&vis.bbox, cam.edge_sigma_px, size, rng);
            let other = boxes
                .iter()
                .find(|(i, _, v)| users[*i].id != 0 && v.fraction >= cam.min_visible_fraction)
                .map(|(_, _, v)| bottom_centre(&v.bbox));
            candidates.push(Candidate { t, rover_px: bottom_centre(&noisy), other_px: other, rtk });
        }
    }
    if let (Some(w), false) = (pc.camera_cluster_window_s, candidates.is_empty()) {
        let start = candidates
            [((rng::uniform(rng) * candidates.len() as f64) as usize).min(candidates.len() - 1)];
        // The window is a stretch of the drive, and every pass (one per lane) goes through it:
        // the points are few and clustered, but not all on one line, which would leave the
        // camera's rotation about that line unobservable (a degenerate calibration, not a poor
        // one).
        candidates.retain(|c| c.t >= start.t && c.t <= start.t + w);
    }
    let chosen = pick(&candidates, pc.camera_points as usize, rng);
    let (w, h) = size;
    let points = chosen
        .iter()
        .map(|c| {
            let (u, v) = if rng::chance(rng, pc.camera_outlier_fraction) {
                // A wrong pairing: another road user's box, or a false box somewhere on the road.
                c.other_px.unwrap_or_else(|| {
                    (rng::uniform(rng) * w, cam.cy_px + rng::uniform(rng) * (h - cam.cy_px))
                })
            } else {
                c.rover_px
            };
            ControlPoint { u, v, x: c.rtk[0], y: c.rtk[1], z: 0.0 }
        })
        .collect();
    let corners = chessboard(cam, &cal, pc.chessboard_views, pc.corner_sigma_px, rng);
    CameraSession {
        camera: cam.name.clone(),
        board: (cal.board_rows, cal.board_cols, cal.board_square_m),
        corners,
        points,
    }
}

fn chessboard(
    cam: &RoadsideCameraConfig,
    cal: &crate::config::CalibrationConfig,
    views: u32,
    sigma: f64,
    rng: &mut SimRng,
) -> Vec<CornerObservation> {
    let (model, _) = true_camera(cam, &Pose3::identity());
    let (rows, cols, sq) = (cal.board_rows, cal.board_cols, cal.board_square_m);
    let centre = Vector3::new(0.5 * f64::from(cols - 1) * sq, 0.5 * f64::from(rows - 1) * sq, 0.0);
    let mut out = Vec::new();
    for view in 0..views {
        for _ in 0..BOARD_ATTEMPTS {
            let tilt = |rng: &mut SimRng| (2.0 * rng::uniform(rng) - 1.0) * BOARD_TILT_RAD;
            let rot = UnitQuaternion::from_euler_angles(tilt(rng), tilt(rng), tilt(rng));
            let (near, far) = BOARD_DISTANCE_M;
            let z = near + (far - near) * rng::uniform(rng);
            let k = &model.intrinsics;
            // The board centre somewhere in the middle 80 % of the image at that depth.
            let u = (0.1 + 0.8 * rng::uniform(rng)) * f64::from(k.width);
            let v = (0.1 + 0.8 * rng::uniform(rng)) * f64::from(k.height);
            let c_opt = Vector3::new((u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z);
            let t = c_opt - rot * centre;
            let mut seen = Vec::with_capacity((rows * cols) as usize);
            for r in 0..rows {
                for c in 0..cols {
                    let pb = Vector3::new(f64::from(c) * sq, f64::from(r) * sq, 0.0);
                    let p = rot * pb + t;
                    let Ok(uv) = model.project(Point3::<Optical>::from_coords(p)) else { break };
                    if model.contains(uv) {
                        seen.push((r * cols + c, uv));
                    }
                }
            }
            if seen.len() != (rows * cols) as usize {
                continue;
            }
            for (corner, uv) in seen {
                let uv: Vector2<f64> = uv;
                out.push(CornerObservation {
                    view,
                    corner,
                    u: uv.x + rng::normal(rng, sigma),
                    v: uv.y + rng::normal(rng, sigma),
                });
            }
            break;
        }
    }
    out
}

/// A candidate radar control point: session time, the rover's object (radar frame), the RTK
/// position, another object of the frame (radar frame) if there was one.
#[derive(Clone, Copy)]
struct RadarCandidate {
    t: f64,
    object: [f64; 2],
    rtk: [f64; 2],
    other: Option<[f64; 2]>,
}

fn radar_session(
    cfg: &ScenarioConfig,
    pole: (&PoleConfig, &InstalledPole),
    index: usize,
    passes: &[Pass],
    rng: &mut SimRng,
) -> Option<RadarSession> {
    let (pole, installed) = pole;
    let radar = installed.radar.as_ref()?;
    let pc = &pole.calibration;
    let mut candidates = Vec::new();
    for (k, pass) in passes.iter().enumerate() {
        let pose = installed.enu_from_pole;
        let platform = Platform::Static { origin: pose.origin(), yaw: pose.yaw() };
        let mount = Mount { platform, body_from_sensor: radar.mount };
        let sp = mount.pose_at(&pass.world, 0.0);
        let (s, c) = sp.yaw.sin_cos();
        let mut sensor = RadarSensor::new(radar, mount);
        // The radar's own noise in pass k: a stream of its own (odd tags; the poles' session
        // streams are even).
        let tag = rng::stream::CALIBRATION + 2 * (index as u64 + k as u64 * MAX_POLES) + 1;
        let mut srng = rng::rng_for(cfg.seed, tag);
        for t in sample_times(radar.start_offset_s, radar.rate_hz, pass.world.traj.end_time) {
            // Paired by the radar's stamp (its own clock): `calibrate radar --track` can find the
            // offset.
            let stamp = t + radar.clock_offset_s;
            let Some(rtk) = pass.rtk_at(stamp) else { continue };
            let ego = pass.world.ego_state(t);
            // The rover in the radar frame (truth, to find its object).
            let (dx, dy) = (ego.origin.x() - sp.position.x(), ego.origin.y() - sp.position.y());
            let truth = [c * dx + s * dy, -s * dx + c * dy];
            let objects: Vec<[f64; 2]> = sensor
                .sample(t, &pass.world, &mut srng)
                .into_iter()
                .filter_map(|f| match f {
                    FrameData::RadarObjects(o) => Some(o),
                    _ => None,
                })
                .flatten()
                .map(|o| {
                    let (r, a) = (o.point.range_m, o.point.azimuth_rad);
                    [r * a.cos(), r * a.sin()]
                })
                .collect();
            let dist = |p: &[f64; 2]| (p[0] - truth[0]).hypot(p[1] - truth[1]);
            let Some(best) = objects.iter().copied().min_by(|a, b| dist(a).total_cmp(&dist(b)))
            else {
                continue;
            };
            if dist(&best) > RADAR_MATCH_M {
                continue;
            }
            let other = objects.iter().copied().find(|o| dist(o) > RADAR_MATCH_M);
            candidates.push(RadarCandidate { t: stamp + pass.shift, object: best, rtk, other });
        }
    }
    let chosen = pick(&candidates, pc.radar_points as usize, rng);
    let half_fov = 0.5 * radar.hfov_deg.to_radians();
    let points = chosen
        .iter()
        .map(|c| {
            let r = if rng::chance(rng, pc.radar_outlier_fraction) {
                c.other.unwrap_or_else(|| {
                    let range = radar.min_range_m
                        + rng::uniform(rng) * (radar.max_range_m - radar.min_range_m);
                    let az = (2.0 * rng::uniform(rng) - 1.0) * half_fov;
                    [range * az.cos(), range * az.sin()]
                })
            } else {
                c.object
            };
            let [x_m, y_m] = c.rtk;
            RadarControlPoint { radar_x_m: r[0], radar_y_m: r[1], x_m, y_m, t_s: c.t }
        })
        .collect();
    Some(RadarSession { radar: radar.name.clone(), points })
}

/// The calibration sessions of `scenario`'s poles (`None` without a `[calibration]` section).
///
/// ```
/// let sc = infraloc_sim::Scenario::embedded("active-single-lane").unwrap();
/// let data = infraloc_sim::calibration_data(&sc).unwrap();
/// assert_eq!(data.cameras.len(), 4);
/// assert_eq!(data.cameras[1].points.len(), 40); // a well-calibrated camera
/// assert_eq!(data.cameras[0].points.len(), 8); // camera 1: poor control points
/// assert!(!data.radars[0].points.is_empty() && !data.rover_track.is_empty());
/// ```
pub fn calibration_data(scenario: &Scenario) -> Option<CalibrationData> {
    let cfg = scenario.config();
    let cal = cfg.calibration.as_ref()?;
    let mut rng = rng::rng_for(cfg.seed, rng::stream::CALIBRATION);
    let passes = drive_passes(cfg, &cal.drive_lanes, &mut rng);
    let mut cameras = Vec::new();
    let mut radars = Vec::new();
    let installed = installed_poles(cfg, &passes.first()?.world);
    for (i, (pole, built)) in cfg.poles.iter().zip(&installed).enumerate() {
        let mut prng = rng::rng_for(cfg.seed, rng::stream::CALIBRATION + 2 * i as u64 + 2);
        if let Some(cam) = &built.camera {
            cameras.push(camera_session(cfg, (pole, built), cam, &passes, &mut prng));
        }
        radars.extend(radar_session(cfg, (pole, built), i, &passes, &mut prng));
    }
    let rover_track = passes
        .iter()
        .flat_map(|p| p.track.iter().map(|f| RoverFix { t_s: f.t_s + p.shift, ..*f }))
        .collect();
    Some(CalibrationData { cameras, radars, rover_track })
}
