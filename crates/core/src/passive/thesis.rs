//! The thesis' method as printed (section 3.1), as a method strategy (`MethodStrategy`): each
//! camera detection becomes a vehicle-position pseudo-measurement from `d = f w / w_p` and the
//! linear-FOV bearing; radar objects pass the velocity filter `|rdot + v| < threshold` and are
//! associated to recent camera detections by nearest neighbour, each radar object fused once as a
//! position fix of its own;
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
        // Nearest-neighbour pairs of radar objects and camera observations (Mahalanobis with
        // the fixed spreads), gated at chi2(2), taken closest first with each radar object and
        // each sign used once: a radar return is one measurement and is fused once, however
        // many camera frames of its sign the window holds (fusing it once per buffered camera
        // observation, about 5 times per radar frame at 10 mph, is not in the thesis and made
        // the baseline over-confident).
        let (sr, sb) = (THESIS_RANGE_SPREAD_M, THESIS_BEARING_SPREAD_DEG.to_radians());
        let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
        for (oi, o) in self.recent_camera.iter().enumerate() {
            for (ci, c) in stationary.iter().enumerate() {
                let d2 = ((c.range_m - o.range_m) / sr).powi(2)
                    + (wrap_angle(c.azimuth_rad - o.bearing_rad) / sb).powi(2);
                if d2 <= fusion.gate2 {
                    pairs.push((d2, oi, ci));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut cluster_used = vec![false; stationary.len()];
        let mut signs_used: Vec<usize> = Vec::new();
        let ryaw = enu_from_sensor(&fusion.est.mean, &fusion.body_from_radar).yaw;
        for (_, oi, ci) in pairs {
            let sign = self.recent_camera[oi].sign;
            if cluster_used[ci] || signs_used.contains(&sign) {
                continue;
            }
            cluster_used[ci] = true;
            signs_used.push(sign);
            let c = stationary[ci];
            let landmark = fusion.map.signs()[sign].position.xy();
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
        fusion.stats.radar_unassociated += cluster_used.iter().filter(|u| !**u).count() as u64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::Point3;
    use crate::gaussian::Gaussian;
    use crate::linalg::Vector;
    use crate::passive::config::LocalizerConfig;
    use crate::passive::map::SignMap;
    use crate::passive::state::STATE_DIM;
    use crate::stream::SignLandmark;

    #[test]
    fn a_radar_return_is_fused_once_however_many_camera_frames_are_buffered() {
        let cfg = LocalizerConfig::example();
        let radar = cfg.radar.unwrap();
        let map =
            SignMap::new(vec![SignLandmark::square("c0de01", Point3::new(30.0, -4.0, 1.4), 0.37)])
                .unwrap();
        let est = Gaussian::new(
            Vector::<STATE_DIM>::zeros(),
            crate::linalg::Matrix::<STATE_DIM, STATE_DIM>::identity(),
        )
        .unwrap();
        let mut fusion = Fusion::new(cfg, map, est);
        let mut thesis = ThesisMethod::default();
        let t0 = Timestamp::from_secs_f64(10.0);
        // Five camera frames of the same sign in the last 0.5 s (a 10 Hz camera at 10 mph).
        for k in 0..5 {
            thesis.recent_camera.push(CameraObservation {
                stamp: Timestamp::from_secs_f64(10.0 - 0.08 * k as f64),
                sign: 0,
                range_m: 30.0,
                bearing_rad: -0.13,
            });
        }
        let cluster = RadarCluster {
            range_m: 30.1,
            azimuth_rad: -0.125,
            range_rate_mps: 0.0,
            snr_db: 20.0,
            points: 1,
        };
        thesis.radar(&mut fusion, &RadarFrame { ts: t0, clusters: &[cluster], radar: &radar });
        assert_eq!(fusion.stats.radar_fixes, 1);
        // A second, unrelated object stays unassociated and is counted.
        let far = RadarCluster { range_m: 70.0, azimuth_rad: 0.5, ..cluster };
        thesis.radar(&mut fusion, &RadarFrame { ts: t0, clusters: &[cluster, far], radar: &radar });
        assert_eq!(fusion.stats.radar_fixes, 2);
        assert_eq!(fusion.stats.radar_unassociated, 1);
    }
}
