//! The vehicle fusing the road's track of itself (`[road_tracks]`): recovery from a poor prior,
//! no pull toward another road user, nothing fused while the match is ambiguous.

use infraloc_core::frames::{Point2, Point3, Vector2F};
use infraloc_core::geo::{Geodetic, LocalTangentPlane};
use infraloc_core::linalg::Matrix;
use infraloc_core::passive::config::{RoadFusion, RoadTrackConfig};
use infraloc_core::passive::{Localizer, LocalizerConfig, Method, PoseEstimate, SignMap};
use infraloc_core::stream::{
    FrameData, RoadTrack, SensorFrame, SensorId, SignLandmark, Steering, TrackStatus, WheelSpeed,
};
use infraloc_core::time::Timestamp;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const SPEED_MPS: f64 = 5.0;
/// The road track's position sigmas (along, across the road) and velocity sigma: a road-side
/// camera's longitudinal error dominates (docs/design.md 3).
const TRACK_SIGMA_M: (f64, f64) = (0.5, 0.2);
const TRACK_VEL_SIGMA_MPS: f64 = 0.3;
const NEXT_LANE_M: f64 = 3.66;

struct Run {
    estimates: Vec<PoseEstimate>,
    fixes: u64,
    too_uncertain: u64,
    ambiguous: u64,
}

/// The ego drives east along y = 0 at 5 m/s for `duration_s`; the pack reports the ego (unless
/// `own_track` is false) and a car in the next lane at the same speed, at 10 Hz.
fn run(prior_offset_m: (f64, f64), prior_sigma_m: f64, own_track: bool, seed: u64) -> Run {
    run_with(prior_offset_m, prior_sigma_m, own_track, seed, RoadFusion::CovarianceIntersection)
}

fn run_with(
    prior_offset_m: (f64, f64),
    prior_sigma_m: f64,
    own_track: bool,
    seed: u64,
    fusion: RoadFusion,
) -> Run {
    run_full(prior_offset_m, prior_sigma_m, own_track, seed, fusion, SPEED_MPS, false)
}

/// As [`run_with`], the car in the next lane at `other_mps`.
fn run_full(
    prior_offset_m: (f64, f64),
    prior_sigma_m: f64,
    own_track: bool,
    seed: u64,
    fusion: RoadFusion,
    other_mps: f64,
    kinematic_match: bool,
) -> Run {
    let mut cfg = LocalizerConfig::example();
    cfg.sign_camera = None;
    cfg.radar = None;
    cfg.imu = None;
    cfg.prior.position_sigma_m = prior_sigma_m;
    cfg.prior.speed_mps = SPEED_MPS;
    cfg.road_tracks =
        Some(RoadTrackConfig { fusion, kinematic_match, ..RoadTrackConfig::default() });
    let origin =
        Geodetic::from_degrees(cfg.prior.lat_deg.unwrap(), cfg.prior.lon_deg.unwrap(), 100.0)
            .unwrap();
    let ltp = LocalTangentPlane::new(origin);
    // Shift the prior by moving the tangent plane's notion of where the prior is: the prior is
    // at the origin, the truth at -offset.
    let (ox, oy) = prior_offset_m;
    let far_sign = SignLandmark::square("c0de01", Point3::new(5000.0, 5000.0, 1.4), 0.37);
    let map = SignMap::new(vec![far_sign]).unwrap();
    let mut loc = Localizer::new(cfg, map, &ltp, Method::Infraloc).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let along = Normal::new(0.0, TRACK_SIGMA_M.0).unwrap();
    let across = Normal::new(0.0, TRACK_SIGMA_M.1).unwrap();
    let vel = Normal::new(0.0, TRACK_VEL_SIGMA_MPS).unwrap();
    let mut cov = Matrix::<4, 4>::zeros();
    cov[(0, 0)] = TRACK_SIGMA_M.0.powi(2);
    cov[(1, 1)] = TRACK_SIGMA_M.1.powi(2);
    cov[(2, 2)] = TRACK_VEL_SIGMA_MPS.powi(2);
    cov[(3, 3)] = TRACK_VEL_SIGMA_MPS.powi(2);
    let mut estimates = Vec::new();
    let duration_s = 20.0;
    let n = (duration_s * 100.0) as i64;
    for k in 0..=n {
        let t = k as f64 * 0.01;
        let stamp = Timestamp::from_secs_f64(t);
        let frame = |sensor: &str, data| SensorFrame { stamp, sensor: SensorId::new(sensor), data };
        estimates.extend(
            loc.push(frame("can", FrameData::WheelSpeed(WheelSpeed { speed_mps: SPEED_MPS }))),
        );
        estimates.extend(
            loc.push(frame("can", FrameData::Steering(Steering { steering_wheel_angle_rad: 0.0 }))),
        );
        if k % 10 == 0 {
            let x_true = -ox + SPEED_MPS * t;
            let y_true = -oy;
            let mut track = |id: u64, x: f64, y: f64, speed: f64| RoadTrack {
                track_id: id,
                class: "car".into(),
                status: TrackStatus::Confirmed,
                position: Point2::new(x + along.sample(&mut rng), y + across.sample(&mut rng)),
                velocity: Vector2F::new(speed + vel.sample(&mut rng), vel.sample(&mut rng)),
                cov,
                announced_id: None,
            };
            let x_other = -ox + other_mps * t;
            let mut tracks = vec![track(2, x_other, y_true + NEXT_LANE_M, other_mps)];
            if own_track {
                tracks.push(track(1, x_true, y_true, SPEED_MPS));
            }
            if rng.random_bool(0.5) {
                tracks.reverse();
            }
            estimates.extend(loc.push(frame("pack", FrameData::RoadTracks(tracks))));
        }
    }
    estimates.extend(loc.finish());
    let stats = loc.stats();
    Run {
        estimates,
        fixes: stats.road_fixes,
        too_uncertain: stats.road_too_uncertain,
        ambiguous: stats.road_ambiguous,
    }
}

/// Horizontal error of the last estimates against the truth of `run`.
fn final_error(r: &Run, prior_offset_m: (f64, f64)) -> f64 {
    let last = r.estimates.last().unwrap();
    let t = last.stamp.as_secs_f64();
    let (x, y) = (-prior_offset_m.0 + SPEED_MPS * t, -prior_offset_m.1);
    ((last.state.mean[0] - x).powi(2) + (last.state.mean[1] - y).powi(2)).sqrt()
}

#[test]
fn a_good_prior_recovers_from_the_road_track_without_joining_the_next_lane() {
    let seeds = 8;
    let offset = (0.8, -0.4);
    let one_fix_rms = (TRACK_SIGMA_M.0.powi(2) + TRACK_SIGMA_M.1.powi(2)).sqrt();
    let mut sum = [0.0; 2];
    for seed in 0..seeds {
        for (m, fusion) in
            [RoadFusion::CovarianceIntersection, RoadFusion::Independent].into_iter().enumerate()
        {
            let r = run_with(offset, 0.5, true, seed, fusion);
            assert!(r.fixes > 150, "seed {seed} {fusion:?}: {} fixes", r.fixes);
            let e = final_error(&r, offset);
            assert!(e < 3.0 * one_fix_rms, "seed {seed} {fusion:?}: final error {e} m");
            // The filter is honest about it: the error within 3 sigma of its own covariance.
            let last = r.estimates.last().unwrap();
            let sd = last.state.cov[(0, 0)].max(last.state.cov[(1, 1)]).sqrt();
            assert!(e < 3.0 * sd + 0.05, "seed {seed} {fusion:?}: error {e} m vs sigma {sd} m");
            sum[m] += e / seeds as f64;
        }
    }
    // Covariance intersection never counts the road's errors as independent: the vehicle is
    // about as good as one road fix. These simulated errors are white, so the plain update
    // (right for independent errors) averages them and does much better.
    assert!(sum[0] < 1.2 * one_fix_rms, "covariance intersection: mean error {} m", sum[0]);
    assert!(sum[1] < 0.6 * sum[0], "independent {} m vs intersection {} m", sum[1], sum[0]);
}

#[test]
fn a_vague_prior_between_two_lanes_fuses_nothing() {
    // Half-way between the lanes with 3 m of sigma: the two tracks are about equally likely.
    let offset = (0.0, -0.5 * NEXT_LANE_M);
    // Both at the same speed, straight ahead: their kinematic signatures are alike too.
    let r = run_full(offset, 3.0, true, 1, RoadFusion::CovarianceIntersection, SPEED_MPS, true);
    assert_eq!(r.fixes, 0);
    assert!(r.too_uncertain + r.ambiguous > 150, "{} {}", r.too_uncertain, r.ambiguous);
}

#[test]
fn without_a_position_the_vehicle_finds_itself_by_its_motion() {
    // Road-only, no signs: a prior 3 m off with 3 m of sigma, the car in the next lane 1 m/s
    // slower (3.3 track speed sigmas). The vehicle's CAN speed tells its own track apart within
    // a few seconds, and it then localizes from the road; never from the other car.
    let one_fix_rms = (TRACK_SIGMA_M.0.powi(2) + TRACK_SIGMA_M.1.powi(2)).sqrt();
    for seed in 0..4 {
        for offset in [(2.0, 2.0), (-2.5, -1.5)] {
            let fusion = RoadFusion::CovarianceIntersection;
            let r = run_full(offset, 3.0, true, seed, fusion, SPEED_MPS - 1.0, true);
            assert!(r.fixes > 20, "seed {seed} {offset:?}: {} fixes", r.fixes);
            let e = final_error(&r, offset);
            assert!(e < 3.0 * one_fix_rms, "seed {seed} {offset:?}: final error {e} m");
        }
    }
}

#[test]
fn without_a_position_a_missed_vehicle_is_not_pulled_onto_a_slower_car() {
    // The pack misses the ego; the only track is a car 1 m/s slower in the next lane: its
    // kinematic signature excludes it once it has been seen for a window, so nothing is fused.
    let offset = (1.0, 1.0);
    let fusion = RoadFusion::CovarianceIntersection;
    let r = run_full(offset, 3.0, false, 2, fusion, SPEED_MPS - 1.5, true);
    assert_eq!(r.fixes, 0, "{} fixes", r.fixes);
}

#[test]
fn the_kinematic_match_takes_a_same_speed_neighbour_when_the_pack_misses_the_vehicle() {
    // Why `kinematic_match` is off by default: the pack misses the ego, the car in the next
    // lane has the same motion, and once dead reckoning has made the own position vague the
    // neighbour's track is the one plausible match. Without the option nothing is fused.
    let offset = (0.2, 0.1);
    let fusion = RoadFusion::CovarianceIntersection;
    let on = run_full(offset, 0.3, false, 3, fusion, SPEED_MPS, true);
    assert!(on.fixes > 0 && final_error(&on, offset) > 0.5 * NEXT_LANE_M);
    let off = run_full(offset, 0.3, false, 3, fusion, SPEED_MPS, false);
    assert_eq!(off.fixes, 0);
}

#[test]
fn another_road_user_alone_does_not_pull_the_vehicle() {
    // The pack misses the ego; only the car in the next lane is reported. With a prior good to
    // 0.3 m it is outside the gate and the vehicle stays where dead reckoning puts it.
    let offset = (0.2, 0.1);
    let r = run(offset, 0.3, false, 3);
    assert_eq!(r.fixes, 0);
    let e = final_error(&r, offset);
    assert!(e < 1.0, "final error {e} m");
}

#[test]
fn the_documented_road_tracks_section_parses_to_the_defaults() {
    // The example config documents `[road_tracks]` commented out; uncommented it must load and
    // give the defaults (plus the example `own_id`), so the documentation cannot drift.
    let text = include_str!("../../../examples/config/passive.toml");
    let start = text.find("# [road_tracks]").expect("documented section");
    let mut doc = String::from(&text[..start]);
    for line in text[start..].lines() {
        let uncommented = line.strip_prefix("# ").unwrap_or(line);
        // Continuation comment lines ("#      ...") stay comments.
        if uncommented.trim_start().starts_with('#') || uncommented.starts_with(' ') {
            continue;
        }
        doc.push_str(uncommented);
        doc.push('\n');
    }
    let cfg: LocalizerConfig = infraloc_core::config::load(&doc).unwrap();
    let expected = RoadTrackConfig { own_id: Some("ego".into()), ..RoadTrackConfig::default() };
    assert_eq!(cfg.road_tracks, Some(expected));
}
