//! The comma2k19 loader on the shipped segment (`tests/data/comma2k19/`): shapes, the one clock,
//! the axis conventions (checked against the reference pose) and the u-blox error.

use std::path::PathBuf;

use infraloc_core::angle::wrap_angle;
use infraloc_core::metrics::interpolate_truth;
use infraloc_core::stream::{FrameData, TruthState};
use infraloc_core::time::Timestamp;
use infraloc_io::comma2k19::{Comma2k19Segment, load_segment};

fn segment_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/comma2k19/b0c9d2329ad1606b_2018-08-02--08-34-47_seg40")
}

fn load() -> Comma2k19Segment {
    load_segment(segment_dir()).expect("shipped segment loads")
}

/// Mean of `f(frame)` over the frames stamped in [t - h, t + h].
fn window_mean(
    frames: &[infraloc_core::stream::SensorFrame],
    t: Timestamp,
    h: f64,
    f: impl Fn(&FrameData) -> Option<f64>,
) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0.0);
    for fr in frames {
        if (fr.stamp.secs_since(t)).abs() <= h
            && let Some(v) = f(&fr.data)
        {
            s += v;
            n += 1.0;
        }
    }
    (n > 0.0).then(|| s / n)
}

fn corr(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

/// Yaw rate of the reference over +-0.5 s (less noisy than the per-sample difference).
fn smooth_yaw_rate(r: &[TruthState], i: usize) -> f64 {
    let (a, b) = (&r[i - 10], &r[i + 10]);
    wrap_angle(b.yaw_rad - a.yaw_rad) / b.stamp.secs_since(a.stamp)
}

#[test]
fn shapes_origin_and_clock() {
    let s = load();
    assert_eq!(s.reference.len(), 1200);
    assert_eq!(s.device_yaw_rad.len(), 1200);
    assert_eq!(s.can.len(), 2 * 4974);
    assert_eq!(s.imu.len(), 6256);
    assert_eq!(s.gnss.len(), 579);
    assert_eq!(s.gnss_invalid, 0);
    assert!(
        (s.origin.lat_deg() - 37.721).abs() < 1e-3 && (s.origin.lon_deg() + 122.4723).abs() < 1e-3
    );
    let r0 = s.reference[0];
    assert!(r0.x_m.abs() < 1e-6 && r0.y_m.abs() < 1e-6);
    // Northbound on I-280, about 1011 m in 60 s at 16.9 m/s on average.
    let last = s.reference.last().unwrap();
    assert!((last.x_m.hypot(last.y_m) - 1011.0).abs() < 3.0);
    let mean_v = s.reference.iter().map(|r| r.speed_mps).sum::<f64>() / 1200.0;
    assert!((mean_v - 16.86).abs() < 0.05, "{mean_v}");
    assert!((wrap_angle(r0.yaw_rad - 87.9f64.to_radians())).abs() < 0.5f64.to_radians());
    // Stamps are boot time in ns; every stream is time-ordered.
    assert!((r0.stamp.as_secs_f64() - 46408.5475).abs() < 1e-3);
    for frames in [&s.can, &s.imu, &s.gnss] {
        assert!(frames.windows(2).all(|w| w[0].stamp <= w[1].stamp));
    }
    let all = s.sensor_frames();
    assert_eq!(all.len(), s.can.len() + s.imu.len());
    assert!(all.windows(2).all(|w| w[0].stamp <= w[1].stamp));
    // The device's forward axis is within 2 degrees of the velocity direction.
    for (r, d) in s.reference.iter().zip(&s.device_yaw_rad) {
        assert!(wrap_angle(r.yaw_rad - d).abs() < 2f64.to_radians());
    }
}

#[test]
fn one_clock_can_speed_lines_up_with_the_reference() {
    // CAN speed (0.9 % low) against the reference speed at the same stamp, for time shifts:
    // the best shift is within 0.05 s of zero, i.e. both files share the boot-time clock.
    let s = load();
    let rms = |shift: f64| {
        let (mut se, mut n) = (0.0, 0.0);
        for f in &s.can {
            if let FrameData::WheelSpeed(w) = f.data
                && let Some(r) = interpolate_truth(
                    &s.reference,
                    f.stamp + infraloc_core::time::Duration::from_secs_f64(shift),
                )
            {
                se += (w.speed_mps * 1.009 - r.speed_mps).powi(2);
                n += 1.0;
            }
        }
        (se / n).sqrt()
    };
    let shifts: Vec<f64> = (-6..=6).map(|k| k as f64 * 0.05).collect();
    let best = shifts.iter().copied().min_by(|a, b| rms(*a).total_cmp(&rms(*b))).unwrap();
    assert!(best.abs() <= 0.05, "best shift {best} s");
    assert!(rms(best) < 0.1, "{}", rms(best));
}

#[test]
fn axis_and_sign_conventions_match_the_reference() {
    let s = load();
    let idx: Vec<usize> = (10..1190).step_by(5).collect();
    let yr: Vec<f64> = idx.iter().map(|&i| smooth_yaw_rate(&s.reference, i)).collect();
    let at = |frames: &[_], i: usize, f: &dyn Fn(&FrameData) -> Option<f64>| {
        window_mean(frames, s.reference[i].stamp, 0.5, f).unwrap()
    };
    // IMU z (up) yaw rate: positively correlated with the reference yaw rate, slope about 1.
    let gz: Vec<f64> = idx
        .iter()
        .map(|&i| {
            at(&s.imu, i, &|d| match d {
                FrameData::Imu(m) => Some(m.gyro_radps[2]),
                _ => None,
            })
        })
        .collect();
    let c = corr(&yr, &gz);
    assert!(c > 0.75, "gyro z vs reference yaw rate: corr {c}");
    // Steering-wheel angle, left positive: positively correlated too.
    let st: Vec<f64> = idx
        .iter()
        .map(|&i| {
            at(&s.can, i, &|d| match d {
                FrameData::Steering(x) => Some(x.steering_wheel_angle_rad),
                _ => None,
            })
        })
        .collect();
    let c = corr(&yr, &st);
    assert!(c > 0.7, "steering vs reference yaw rate: corr {c}");
    // Accelerometer: gravity reaction is +g on z up in the ISO frame.
    let az = window_mean(&s.imu, s.reference[600].stamp, 30.0, |d| match d {
        FrameData::Imu(m) => Some(m.accel_mps2[2]),
        _ => None,
    })
    .unwrap();
    assert!((az - 9.81).abs() < 0.3, "{az}");
}

#[test]
fn ublox_rms_is_about_1_47_m() {
    let s = load();
    let ltp = s.tangent_plane();
    let (mut se, mut n) = (0.0, 0.0);
    for f in &s.gnss {
        let FrameData::Gnss(fix) = f.data else { panic!("gnss frame") };
        let Some(r) = interpolate_truth(&s.reference, f.stamp) else { continue };
        let p = ltp.enu_from_geodetic(&fix.position);
        se += (p.x() - r.x_m).powi(2) + (p.y() - r.y_m).powi(2);
        n += 1.0;
    }
    let rms = (se / n).sqrt();
    assert!((rms - 1.47).abs() < 0.02, "{rms}");
}
