//! `observe_along` is the simulator's own sensor code: replaying a simulated truth past the
//! simulated signs reproduces the simulator's camera and radar frames.

use infraloc_core::stream::{Facing, FrameData, SensorFrame, SignLandmark};
use infraloc_core::time::{Duration, Timestamp};
use infraloc_sim::observe::{ObserveConfig, observe_along};
use infraloc_sim::{Scenario, simulate};

/// passive-10mph with exact signs (no survey or installation error) and no clutter, so that
/// the map the simulator writes is the truth the replay needs.
fn exact_scenario() -> Scenario {
    let text = include_str!("data/passive-10mph.toml");
    let text = text
        .replace("survey_sigma_m = 0.01", "survey_sigma_m = 0.0")
        .replace("facing_error_deg = 1.0", "facing_error_deg = 0.0");
    let text = &text[..text.find("[[clutter.rows]]").unwrap()];
    Scenario::from_toml_str(text).unwrap()
}

fn observe_config(sc: &Scenario) -> ObserveConfig {
    let c = sc.config();
    let mut cfg = ObserveConfig::new(c.vehicle.lf_m, c.vehicle.lr_m, c.vehicle.cg_height_m);
    cfg.rcs = c.signs.rcs;
    cfg.sign_camera = c.sensors.sign_camera.clone();
    cfg.radar = c.sensors.radar.clone();
    cfg
}

fn map_facing_road(signs: &[SignLandmark]) -> Vec<SignLandmark> {
    // The road runs due East: perpendicular signs face West.
    signs
        .iter()
        .map(|s| SignLandmark { facing: Facing::from_yaw_rad(std::f64::consts::PI), ..s.clone() })
        .collect()
}

fn camera_and_radar(frames: &[SensorFrame]) -> Vec<&SensorFrame> {
    frames
        .iter()
        .filter(|f| {
            matches!(
                f.data,
                FrameData::SignDetections(_)
                    | FrameData::RadarPoints(_)
                    | FrameData::RadarObjects(_)
            )
        })
        .collect()
}

fn assert_close(a: &SensorFrame, b: &SensorFrame, shift: Duration) {
    assert_eq!(a.stamp + shift, b.stamp);
    assert_eq!(a.sensor, b.sensor);
    match (&a.data, &b.data) {
        (FrameData::SignDetections(x), FrameData::SignDetections(y)) => {
            assert_eq!(x.len(), y.len(), "at {}", a.stamp);
            for (p, q) in x.iter().zip(y) {
                assert_eq!(p.code_id, q.code_id);
                for (u, v) in [
                    (p.bbox.u_min, q.bbox.u_min),
                    (p.bbox.u_max, q.bbox.u_max),
                    (p.bbox.v_min, q.bbox.v_min),
                    (p.bbox.v_max, q.bbox.v_max),
                ] {
                    assert!((u - v).abs() < 1e-3, "box edge {u} vs {v} at {}", a.stamp);
                }
            }
        }
        (FrameData::RadarPoints(x), FrameData::RadarPoints(y)) => {
            assert_eq!(x.len(), y.len(), "at {}", a.stamp);
            for (p, q) in x.iter().zip(y) {
                assert!((p.range_m - q.range_m).abs() < 1e-4);
                assert!((p.azimuth_rad - q.azimuth_rad).abs() < 1e-5);
                assert!((p.range_rate_mps - q.range_rate_mps).abs() < 1e-3);
            }
        }
        (FrameData::RadarObjects(x), FrameData::RadarObjects(y)) => {
            assert_eq!(x.len(), y.len(), "at {}", a.stamp);
            for (p, q) in x.iter().zip(y) {
                assert_eq!(p.id, q.id);
                assert!((p.point.range_m - q.point.range_m).abs() < 1e-4);
            }
        }
        _ => panic!("frame kinds differ at {}", a.stamp),
    }
}

/// The exact scenario simulated, its observation config, and its map with the road's facing.
fn simulated_run() -> (Scenario, infraloc_sim::SimOutput, ObserveConfig, Vec<SignLandmark>) {
    let sc = exact_scenario();
    let out = simulate(&sc);
    let cfg = observe_config(&sc);
    let map = map_facing_road(&out.signs);
    (sc, out, cfg, map)
}

#[test]
fn replaying_the_simulated_truth_reproduces_the_simulated_frames() {
    let (sc, out, cfg, map) = simulated_run();
    let replay = observe_along(&out.truth, &map, &cfg, sc.seed()).unwrap();
    let sim = camera_and_radar(&out.frames);
    assert_eq!(sim.len(), replay.len());
    let detections: usize = replay
        .iter()
        .map(|f| match &f.data {
            FrameData::SignDetections(d) => d.len(),
            _ => 0,
        })
        .sum();
    assert!(detections > 500, "{detections}");
    for (a, b) in sim.iter().zip(&replay) {
        assert_close(a, b, Duration::ZERO);
    }
}

#[test]
fn stamps_follow_the_truth_clock_and_output_is_deterministic() {
    let (_, out, cfg, map) = simulated_run();
    // The same drive on a clock that reads 46408.5 s at its start.
    let shift = Duration::from_secs_f64(46408.5);
    let shifted: Vec<_> = out
        .truth
        .iter()
        .map(|t| infraloc_core::stream::TruthState { stamp: t.stamp + shift, ..*t })
        .collect();
    let a = observe_along(&shifted, &map, &cfg, 3).unwrap();
    let b = observe_along(&shifted, &map, &cfg, 3).unwrap();
    assert_eq!(a, b);
    let unshifted = observe_along(&out.truth, &map, &cfg, 3).unwrap();
    assert_eq!(a.len(), unshifted.len());
    for (x, y) in unshifted.iter().zip(&a) {
        assert_close(x, y, shift);
    }
    assert!(a.iter().all(|f| f.stamp >= Timestamp::ZERO + shift));
    // Another seed: other noise.
    let c = observe_along(&shifted, &map, &cfg, 4).unwrap();
    assert_ne!(a, c);
}
