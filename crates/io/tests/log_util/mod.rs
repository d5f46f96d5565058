//! Helpers shared by the `log_*` integration tests.
#![allow(dead_code)]

use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

use infraloc_core::geo::Geodetic;
use infraloc_core::stream::{
    BoxDetection, FrameData, GnssFix, Imu, PixelBox, RadarObject, RadarPoint, SensorFrame,
    SensorId, SignDetection, Steering, TruthState, WheelSpeed,
};
use infraloc_core::time::Timestamp;

/// A fresh path in the temp dir, removed when the guard drops.
pub struct TempFile(pub PathBuf);

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

pub fn temp_file(name: &str) -> TempFile {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    TempFile(
        std::env::temp_dir().join(format!("infraloc-test-{}-{name}-{n}.mcap", std::process::id())),
    )
}

pub fn origin() -> Geodetic {
    Geodetic {
        lat_rad: 30.618_f64.to_radians(),
        lon_rad: (-96.341_f64).to_radians(),
        height_m: 96.25,
    }
}

pub fn frame(ns: i64, sensor: &str, data: FrameData) -> SensorFrame {
    SensorFrame { stamp: Timestamp::from_nanos(ns), sensor: SensorId::new(sensor), data }
}

pub fn pbox(u_min: f64, v_min: f64, u_max: f64, v_max: f64) -> PixelBox {
    PixelBox { u_min, v_min, u_max, v_max }
}

pub fn point(range_m: f64, azimuth_rad: f64, range_rate_mps: f64, snr_db: f64) -> RadarPoint {
    RadarPoint { range_m, azimuth_rad, range_rate_mps, snr_db }
}

/// One frame of every kind (the golden files in `tests/data/log/` hold exactly these: do not
/// change them), with awkward values (thirds, -0.0, tiny and huge numbers, empty
/// lists, unicode ids). Radar points hold float32-representable values so that they also
/// round-trip through the default float32 `RadarScan`.
pub fn every_kind() -> Vec<SensorFrame> {
    let third = 1.0 / 3.0;
    vec![
        frame(0, "can", FrameData::WheelSpeed(WheelSpeed { speed_mps: 13.411_2 })),
        frame(1, "can", FrameData::WheelSpeed(WheelSpeed { speed_mps: -0.0 })),
        frame(
            999_999_999,
            "can",
            FrameData::Steering(Steering { steering_wheel_angle_rad: -third }),
        ),
        frame(
            1_000_000_000,
            "imu",
            FrameData::Imu(Imu {
                accel_mps2: [0.1, -1e-300, 9.806_65],
                gyro_radps: [f64::MAX, f64::MIN_POSITIVE, -third],
            }),
        ),
        frame(
            1_500_000_001,
            "sign_camera",
            FrameData::SignDetections(vec![
                SignDetection {
                    code_id: "0a1b2c".into(),
                    bbox: pbox(third, 0.1, 640.7, 480.123_456_789),
                },
                SignDetection { code_id: "".into(), bbox: pbox(-0.0, 1e-12, 1e9, 7.0) },
            ]),
        ),
        frame(1_600_000_000, "sign_camera", FrameData::SignDetections(vec![])),
        frame(
            1_700_000_000,
            "radar_front",
            FrameData::RadarPoints(vec![
                point(42.5, 0.125, -8.75, 21.5),
                point(f64::from(80.1_f32), f64::from(-0.6_f32), 0.0, f64::from(3.3_f32)),
            ]),
        ),
        frame(1_700_000_001, "radar_front", FrameData::RadarPoints(vec![])),
        frame(
            1_800_000_000,
            "radar_front",
            FrameData::RadarObjects(vec![
                RadarObject { id: 7, point: point(12.0 + third, -0.1, 3.0e-5, 15.0) },
                RadarObject { id: u32::MAX, point: point(0.0, -0.0, -third, -3.5) },
            ]),
        ),
        frame(
            2_000_000_000,
            "gnss",
            FrameData::Gnss(GnssFix {
                position: Geodetic { lat_rad: 0.5, lon_rad: -1.25, height_m: 96.123 },
                horizontal_sigma_m: 2.5,
            }),
        ),
        frame(
            2_100_000_000,
            "rsu1_camera",
            FrameData::CameraDetections(vec![
                BoxDetection {
                    class: "car".into(),
                    score: 0.875,
                    bbox: pbox(100.0, 200.5, 180.25, 260.0),
                },
                BoxDetection {
                    class: "pedestrian ü".into(),
                    score: third,
                    bbox: pbox(0.0, 0.0, 1919.0, 1079.0),
                },
            ]),
        ),
        frame(2_200_000_000, "rsu1_camera", FrameData::CameraDetections(vec![])),
        frame(
            i64::from(i32::MAX) * 1_000_000_000 + 999_999_999,
            "can",
            FrameData::WheelSpeed(WheelSpeed { speed_mps: 1.0 }),
        ),
    ]
}

pub fn truth(k: i64) -> TruthState {
    let t = k as f64 * 0.01;
    TruthState {
        stamp: Timestamp::from_nanos(k * 10_000_000),
        x_m: 8.94 * t + 1.0 / 3.0,
        y_m: -3.66 + 0.1 * t,
        yaw_rad: (0.3 * t).sin() * 3.1,
        speed_mps: 8.94,
        yaw_rate_radps: 0.93 * (0.3 * t).cos(),
    }
}

/// Bitwise equality of everything in two frames (distinguishes -0.0 from 0.0): `{:?}` of an f64
/// is its shortest round-trip text, unique per value.
pub fn assert_bitwise_eq<T: std::fmt::Debug>(got: &T, want: &T) {
    let (g, w) = (format!("{got:?}"), format!("{want:?}"));
    assert_eq!(g, w, "not bitwise equal");
}

/// ULP distance between two finite f64 of the same sign.
pub fn ulps(a: f64, b: f64) -> u64 {
    let (a, b) = (a.to_bits() as i64, b.to_bits() as i64);
    a.abs_diff(b)
}
