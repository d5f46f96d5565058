//! The thesis' method as printed (section 3.1), as a method strategy (`MethodStrategy`): each
//! camera detection becomes a vehicle-position pseudo-measurement from `d = f w / w_p` and the
//! linear-FOV bearing; radar objects pass the velocity filter `|rdot + v| < threshold` and are
//! associated to recent camera detections by nearest neighbour, each a position fix of its own;
//! constant R.

use crate::angle::wrap_angle;
use crate::linalg::Matrix;
use crate::models::PositionSensor;
use crate::passive::frontend::{RadarCluster, thesis_camera_range_bearing};
use crate::passive::fusion::{Fusion, UpdateOutcome};
use crate::passive::method::{CameraOutcome, MethodStrategy, RadarFrame, Sighting};
use crate::passive::state::{V, X, Y, body_position_from_sighting, enu_from_sensor};
use crate::time::Timestamp;

/// The thesis' fixed association spread in range, m: a radar object is matched to a camera
/// observation by the Mahalanobis distance with these spreads.
pub const THESIS_RANGE_SPREAD_M: f64 = 2.0;
/// The thesis' fixed association spread in bearing, degrees.
pub const THESIS_BEARING_SPREAD_DEG: f64 = 3.0;

/// A recent camera observation, kept to pair with radar objects.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CameraObservation {
    stamp: Timestamp,
    /// Map index of the sign.
    sign: usize,
    range_m: f64,
    bearing_rad: f64,
}

/// The thesis' method; it remembers the camera observations young enough to confirm a radar
/// object (`radar.camera_confirm_window_s`).
#[derive(Debug, Clone, Default)]
pub struct ThesisMethod {
    recent_camera: Vec<CameraObservation>,
}

impl ThesisMethod {
    fn forget_older_than(&mut self, ts: Timestamp, window_s: f64) {
        self.recent_camera.retain(|o| ts.secs_since(o.stamp) <= window_s);
    }
}

impl MethodStrategy for ThesisMethod {
    fn camera(&mut self, fusion: &mut Fusion, s: &Sighting) -> CameraOutcome {
        let (ts, idx, d, cam) = (s.ts, s.idx, s.detection, s.cam);
        let sign = &fusion.map.signs()[idx];
        let landmark = sign.position.xy();
        let (range_m, bearing_rad) = thesis_camera_range_bearing(&d.bbox, sign, cam);
        // Keep only observations young enough to pair with a radar frame, so the list stays
        // bounded even when no radar frame arrives.
        let window = fusion.cfg.radar.map_or(0.0, |r| r.camera_confirm_window_s);
        self.forget_older_than(ts, window);
        self.recent_camera.push(CameraObservation { stamp: ts, sign: idx, range_m, bearing_rad });
        let z = body_position_from_sighting(
            &fusion.est.mean,
            &landmark,
            range_m,
            bearing_rad + s.enu_from_camera.yaw,
            &fusion.body_from_camera,
        );
        let sensor =
            PositionSensor::new(X, Y, Matrix::<2, 2>::identity() * cam.thesis_sigma_m.powi(2));
        let (nis, fused) = match fusion.gated_update(&sensor, &z.coords, fusion.gate2) {
            UpdateOutcome::Fused(i) => (Some(i.nis), true),
            UpdateOutcome::Gated { nis } => (Some(nis), false),
            UpdateOutcome::Failed => (None, false),
        };
        let var_pos = cam.thesis_sigma_m.powi(2);
        let var = (var_pos, var_pos / range_m.max(1.0).powi(2));
        CameraOutcome::Fix { range_m, bearing_rad, var, nis, fused }
    }

    fn adapts(&self) -> bool {
        false
    }

    fn radar(&mut self, fusion: &mut Fusion, f: &RadarFrame) {
        let (ts, clusters, radar) = (f.ts, f.clusters, f.radar);
        let v = fusion.est.mean[V];
        // Velocity filter as printed: stationary objects have "exact velocities negative of the
        // vehicle", |rdot + v| < threshold (no cos(azimuth) term).
        let stationary: Vec<&RadarCluster> = clusters
            .iter()
            .filter(|c| {
                let keep = (c.range_rate_mps + v).abs() < radar.thesis_velocity_threshold_mps;
                if !keep {
                    fusion.stats.radar_moving += 1;
                }
                keep
            })
            .collect();
        self.forget_older_than(ts, radar.camera_confirm_window_s);
        if stationary.is_empty() || self.recent_camera.is_empty() {
            fusion.stats.radar_unassociated += stationary.len() as u64;
            return;
        }
        // Nearest neighbour of each camera observation among the radar objects (Mahalanobis with
        // the fixed spreads), gated at chi2(2).
        let (sr, sb) = (THESIS_RANGE_SPREAD_M, THESIS_BEARING_SPREAD_DEG.to_radians());
        let ryaw = enu_from_sensor(&fusion.est.mean, &fusion.body_from_radar).yaw;
        for o in &self.recent_camera {
            let best = stationary
                .iter()
                .map(|c| {
                    let d2 = ((c.range_m - o.range_m) / sr).powi(2)
                        + (wrap_angle(c.azimuth_rad - o.bearing_rad) / sb).powi(2);
                    (d2, *c)
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((d2, c)) = best
                && d2 <= fusion.gate2
            {
                let landmark = fusion.map.signs()[o.sign].position.xy();
                let z = body_position_from_sighting(
                    &fusion.est.mean,
                    &landmark,
                    c.range_m,
                    c.azimuth_rad + ryaw,
                    &fusion.body_from_radar,
                );
                let s = PositionSensor::new(
                    X,
                    Y,
                    Matrix::<2, 2>::identity() * radar.thesis_sigma_m.powi(2),
                );
                if fusion.update(&s, &z.coords, fusion.gate2).is_some() {
                    fusion.stats.radar_fixes += 1;
                }
            }
        }
    }
}
