//! Control points from a drive-through log: the rover's RTK fixes (the [`FrameData::Gnss`]
//! frames of one sensor id) become a track in the local ENU frame, and every road-side camera
//! detection and radar object seen while the rover drove through is paired with the rover's
//! position interpolated at the detection's time:
//!
//! - a camera image with exactly one detection gives a control point: the box's bottom-centre
//!   pixel and the rover's ground point (antenna position lowered by the antenna height);
//! - a radar frame with exactly one object gives a radar pair: the object in the radar frame,
//!   the rover's position and the frame time (so `calibrate radar --track` can also estimate
//!   the time offset).
//!
//! Frames with several detections are ambiguous (another road user) and skipped, as are frames
//! outside the track or across a gap in it; [`CollectStats`] counts them. The calibration's
//! RANSAC and robust loss deal with the wrong pairs that remain.

use std::collections::BTreeMap;

use nalgebra::Vector2;

use crate::error::Error;
use crate::frames::{Enu, Point2, Point3, Radar};
use crate::geo::LocalTangentPlane;
use crate::stream::{FrameData, SensorFrame, SensorId};

use super::pnp::ControlPoint;
use super::radar::RadarPair;

/// How detections are paired with the rover.
#[derive(Debug, Clone, PartialEq)]
pub struct CollectConfig {
    /// The sensor id of the rover's RTK receiver (its `Gnss` frames).
    pub rover: SensorId,
    /// Height of the rover's antenna above the road, m (subtracted for the ground point).
    pub antenna_height_m: f64,
    /// Longest gap between two fixes the track is interpolated across, s.
    pub max_gap_s: f64,
}

impl CollectConfig {
    /// Rover `rover`, antenna on the road (0 m), gaps up to 0.5 s (five missed 10 Hz fixes).
    pub fn new(rover: SensorId) -> Self {
        CollectConfig { rover, antenna_height_m: 0.0, max_gap_s: 0.5 }
    }
}

/// How many frames were paired and why others were not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct CollectStats {
    /// Rover fixes used for the track.
    pub rover_fixes: usize,
    /// Camera images / radar frames paired.
    pub paired: usize,
    /// Frames with no detection.
    pub empty: usize,
    /// Frames with several detections (ambiguous).
    pub ambiguous: usize,
    /// Frames outside the rover's track or across a gap in it.
    pub off_track: usize,
}

/// The pairs found, per road-side sensor.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Collected {
    /// The rover's track, `(t_s, ENU position)` in time order (antenna position, horizontal).
    pub track: Vec<(f64, Point2<Enu>)>,
    /// Camera control points per camera sensor id, with their image times (s).
    pub cameras: BTreeMap<SensorId, Vec<(f64, ControlPoint)>>,
    /// Radar pairs per radar sensor id.
    pub radars: BTreeMap<SensorId, Vec<RadarPair>>,
    /// What happened to the frames.
    pub stats: CollectStats,
}

/// The rover's 3-D antenna positions in time order.
fn rover_track(
    frames: &[SensorFrame],
    ltp: &LocalTangentPlane,
    rover: &SensorId,
) -> Vec<(f64, Point3<Enu>)> {
    let mut track: Vec<(f64, Point3<Enu>)> = frames
        .iter()
        .filter(|f| &f.sensor == rover)
        .filter_map(|f| match &f.data {
            FrameData::Gnss(fix) => {
                Some((f.stamp.as_secs_f64(), ltp.enu_from_geodetic(&fix.position)))
            }
            _ => None,
        })
        .collect();
    track.sort_by(|a, b| a.0.total_cmp(&b.0));
    track.dedup_by(|a, b| a.0 == b.0);
    track
}

/// The rover at time `t`: linear interpolation between the two fixes around it, `None` outside
/// the track or across a gap longer than `max_gap_s`.
fn rover_at(track: &[(f64, Point3<Enu>)], t: f64, max_gap_s: f64) -> Option<Point3<Enu>> {
    let k = track.partition_point(|s| s.0 <= t);
    if k == 0 || k == track.len() {
        return (k > 0 && track[k - 1].0 == t).then(|| track[k - 1].1);
    }
    let ((t0, p0), (t1, p1)) = (track[k - 1], track[k]);
    if t1 - t0 > max_gap_s {
        return None;
    }
    let a = (t - t0) / (t1 - t0);
    Some(Point3::from_coords(p0.coords + (p1.coords - p0.coords) * a))
}

/// Pairs the road-side detections of a log with the rover (module docs). An error for a bad
/// config or a log without any fix of the rover.
pub fn collect(
    frames: &[SensorFrame],
    ltp: &LocalTangentPlane,
    cfg: &CollectConfig,
) -> Result<Collected, Error> {
    for (name, value) in [("antenna_height_m", cfg.antenna_height_m), ("max_gap_s", cfg.max_gap_s)]
    {
        if !(value.is_finite() && value >= 0.0) {
            return Err(Error::InvalidParameter { name, value, expected: "a finite number >= 0" });
        }
    }
    let track = rover_track(frames, ltp, &cfg.rover);
    if track.len() < 2 {
        return Err(Error::CalibrationInput {
            input: "rover track",
            message: format!(
                "the log holds {} GNSS fixes of sensor `{}`, need at least 2",
                track.len(),
                cfg.rover
            ),
        });
    }
    let mut out = Collected {
        track: track.iter().map(|(t, p)| (*t, p.xy())).collect(),
        stats: CollectStats { rover_fixes: track.len(), ..CollectStats::default() },
        ..Collected::default()
    };
    for f in frames {
        let count = match &f.data {
            FrameData::CameraDetections(d) => d.len(),
            FrameData::RadarObjects(o) => o.len(),
            _ => continue,
        };
        if count == 0 {
            out.stats.empty += 1;
            continue;
        }
        if count > 1 {
            out.stats.ambiguous += 1;
            continue;
        }
        let t = f.stamp.as_secs_f64();
        let Some(rover) = rover_at(&track, t, cfg.max_gap_s) else {
            out.stats.off_track += 1;
            continue;
        };
        match &f.data {
            FrameData::CameraDetections(d) => {
                let b = &d[0].bbox;
                let pixel = Vector2::new(0.5 * (b.u_min + b.u_max), b.v_max);
                let world = Point3::new(rover.x(), rover.y(), rover.z() - cfg.antenna_height_m);
                out.cameras
                    .entry(f.sensor.clone())
                    .or_default()
                    .push((t, ControlPoint { pixel, world }));
            }
            FrameData::RadarObjects(o) => {
                let p = &o[0].point;
                let radar = Point2::<Radar>::new(
                    p.range_m * p.azimuth_rad.cos(),
                    p.range_m * p.azimuth_rad.sin(),
                );
                out.radars.entry(f.sensor.clone()).or_default().push(RadarPair {
                    radar,
                    world: Some(rover.xy()),
                    t_s: Some(t),
                });
            }
            _ => continue,
        }
        out.stats.paired += 1;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::Geodetic;
    use crate::stream::{BoxDetection, GnssFix, PixelBox, RadarObject, RadarPoint};
    use crate::time::Timestamp;

    #[test]
    fn pairs_single_detections_and_skips_the_rest() {
        let ltp = LocalTangentPlane::new(Geodetic::from_degrees(37.0, -122.0, 10.0).unwrap());
        let fix = |t: f64, x: f64| SensorFrame {
            stamp: Timestamp::from_secs_f64(t),
            sensor: SensorId::new("rover"),
            data: FrameData::Gnss(GnssFix {
                position: ltp.ecef_from_enu(&Point3::new(x, 2.0, 1.5)).to_geodetic(),
                horizontal_sigma_m: 0.01,
            }),
        };
        let det = BoxDetection {
            class: "car".into(),
            score: 0.9,
            bbox: PixelBox { u_min: 100.0, v_min: 50.0, u_max: 140.0, v_max: 90.0 },
        };
        let obj = RadarObject {
            id: 1,
            point: RadarPoint {
                range_m: 10.0,
                azimuth_rad: 0.1,
                range_rate_mps: 0.0,
                snr_db: 20.0,
            },
        };
        let frame = |t: f64, sensor: &str, data: FrameData| SensorFrame {
            stamp: Timestamp::from_secs_f64(t),
            sensor: SensorId::new(sensor),
            data,
        };
        let frames = vec![
            fix(0.0, 0.0),
            fix(1.0, 5.0),
            frame(0.5, "cam1", FrameData::CameraDetections(vec![det.clone()])),
            frame(0.6, "cam1", FrameData::CameraDetections(vec![det.clone(), det])),
            frame(0.7, "radar1", FrameData::RadarObjects(vec![obj])),
            frame(2.0, "radar1", FrameData::RadarObjects(vec![obj])),
            frame(0.8, "cam1", FrameData::CameraDetections(vec![])),
        ];
        let cfg = CollectConfig {
            antenna_height_m: 1.5,
            max_gap_s: 2.0,
            ..CollectConfig::new(SensorId::new("rover"))
        };
        let c = collect(&frames, &ltp, &cfg).unwrap();
        assert_eq!(
            c.stats,
            CollectStats { rover_fixes: 2, paired: 2, empty: 1, ambiguous: 1, off_track: 1 }
        );
        let (t, cp) = c.cameras[&SensorId::new("cam1")][0];
        assert_eq!(t, 0.5);
        assert_eq!(cp.pixel, Vector2::new(120.0, 90.0));
        assert!((cp.world.x() - 2.5).abs() < 1e-6 && cp.world.z().abs() < 1e-6, "{cp:?}");
        let r = c.radars[&SensorId::new("radar1")][0];
        assert!(
            (r.world.unwrap().x() - 3.5).abs() < 1e-6
                && (r.radar.x() - 10.0 * 0.1f64.cos()).abs() < 1e-12
        );
        let none = collect(&frames, &ltp, &CollectConfig::new(SensorId::new("gps")));
        assert!(none.unwrap_err().to_string().contains("`gps`"));
    }
}
