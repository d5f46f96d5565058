//! `infraloc import` end to end: the binary writes a log that `LogReader` reads back, and prints
//! what it mapped and what it did not.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use infraloc_core::stream::FrameData;
use infraloc_io::import::ti_radar::TiLayout;
use infraloc_io::import::ti_radar::testing::PacketBuilder;
use infraloc_io::log::LogReader;

/// Runs `infraloc import KIND INPUT --out OUT EXTRA...`.
fn import(kind: &str, input: &Path, out: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_infraloc"))
        .args(["import", kind])
        .arg(input)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("infraloc-import-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// One SDK 3.5 out-of-box packet of frame `frame`: a point 20 m ahead and 20 m left of the
/// radar (TI x = -20, y = 20), SNR 25.0 dB, and a statistics TLV (type 6, not mapped).
fn ti_packet(frame: u32) -> Vec<u8> {
    PacketBuilder::new(TiLayout::OutOfBox, frame)
        .points(&[[-20.0, 20.0, 0.0, -3.0]])
        .side_info(&[[250, 30]])
        .tlv(6, vec![0; 24])
        .bytes()
}

#[test]
fn ti_radar_capture_becomes_a_log() {
    let dir = tmp("ti");
    let input = dir.join("capture.bin");
    let mut bytes = vec![0x55; 5]; // noise before the first packet
    for k in 0..10 {
        bytes.extend(ti_packet(100 + k));
    }
    std::fs::write(&input, &bytes).unwrap();
    let out = dir.join("radar.mcap");
    let run = import(
        "ti-radar",
        &input,
        &out,
        &[
            "--frame-period-ms",
            "50",
            "--start-s",
            "2",
            "--sensor",
            "radar_mast",
            "--origin-lat-deg",
            "30.6",
            "--origin-lon-deg",
            "-96.3",
            "--origin-height-m",
            "0",
        ],
    );
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(stderr.contains("frames written: 10"), "{stderr}");
    assert!(stderr.contains("TLV 6 (statistics)"), "{stderr}");
    assert!(stderr.contains("5  bytes outside packets"), "{stderr}");

    let mut reader = LogReader::open(&out).unwrap();
    assert!((reader.metadata().origin.lat_rad.to_degrees() - 30.6).abs() < 1e-12);
    let frames: Vec<_> = reader.frames().collect::<Result<_, _>>().unwrap();
    assert_eq!(frames.len(), 10);
    assert_eq!(frames[3].stamp.as_nanos(), 2_150_000_000);
    assert_eq!(frames[3].sensor.as_str(), "radar_mast");
    let FrameData::RadarPoints(points) = &frames[3].data else { panic!("{:?}", frames[3]) };
    // float32 in RadarScan: compare to float32 precision.
    assert!((points[0].range_m - 20.0 * 2f64.sqrt()).abs() < 1e-5);
    assert!((points[0].azimuth_rad - std::f64::consts::FRAC_PI_4).abs() < 1e-6);
    assert!((points[0].range_rate_mps + 3.0).abs() < 1e-6);
    assert!((points[0].snr_db - 25.0).abs() < 1e-5);
}

#[test]
fn ti_radar_traffic_monitoring_targets_become_object_lists() {
    let dir = tmp("ti-tm");
    let input = dir.join("capture.bin");
    let mut bytes = Vec::new();
    for k in 0..5 {
        // A car 40 m ahead, 3.5 m left, approaching at 15 m/s.
        bytes.extend(
            PacketBuilder::new(TiLayout::TrafficMonitoring, k)
                .targets(&[(9, [-3.5, 40.0 - 1.5 * k as f32, 1.0], [0.0, -15.0, 0.0])])
                .target_index(&[9, 9, 255])
                .bytes(),
        );
    }
    std::fs::write(&input, &bytes).unwrap();
    let out = dir.join("objects.mcap");
    let run = import(
        "ti-radar",
        &input,
        &out,
        &["--frame-period-ms", "100", "--layout", "traffic-monitoring"],
    );
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(stderr.contains("frames written: 5"), "{stderr}");
    let mut reader = LogReader::open(&out).unwrap();
    let frames: Vec<_> = reader.frames().collect::<Result<_, _>>().unwrap();
    let FrameData::RadarObjects(objects) = &frames[2].data else { panic!("{:?}", frames[2]) };
    assert_eq!(objects[0].id, 9);
    assert!((objects[0].point.range_m - 37.0f64.hypot(3.5)).abs() < 1e-4);
    assert!(objects[0].point.azimuth_rad > 0.0);
    assert!((objects[0].point.range_rate_mps + 15.0 * 37.0 / 37.0f64.hypot(3.5)).abs() < 1e-4);
    // The same capture read with the other layout yields nothing and says why.
    let run = import("ti-radar", &input, &dir.join("wrong.mcap"), &["--frame-period-ms", "100"]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("frames written: 0"), "{stderr}");
}

#[test]
fn ti_radar_refuses_a_missing_period_and_writes_nothing_on_error() {
    let dir = tmp("ti-err");
    let input = dir.join("capture.bin");
    std::fs::write(&input, ti_packet(1)).unwrap();
    let out = dir.join("radar.mcap");
    let run = import("ti-radar", &input, &out, &["--frame-period-ms", "0"]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("--frame-period-ms"));
    assert!(!out.exists());
    // An output that is the input is refused.
    let run = import("ti-radar", &input, &input, &["--frame-period-ms", "100"]);
    assert!(!run.status.success());
    assert_eq!(std::fs::read(&input).unwrap(), ti_packet(1));
}

#[test]
fn sbp_log_becomes_a_log_of_fixes() {
    let dir = tmp("sbp");
    let input =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/libsbp/roundtrip.sbp");
    let out = dir.join("gnss.mcap");
    let run = import("sbp", &input, &out, &[]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(stderr.contains("frames written: 466"), "{stderr}");
    assert!(stderr.contains("466  MSG_VEL_NED (526)"), "{stderr}");
    let mut reader = LogReader::open(&out).unwrap();
    // The origin defaults to the first fix (37.83124 N, -122.28651 E).
    assert!((reader.metadata().origin.lat_rad.to_degrees() - 37.831235254413826).abs() < 1e-12);
    let frames: Vec<_> = reader.frames().collect::<Result<_, _>>().unwrap();
    assert_eq!(frames.len(), 466);
    let FrameData::Gnss(fix) = &frames[0].data else { panic!("{:?}", frames[0]) };
    assert!((fix.position.lon_rad.to_degrees() + 122.28650677009367).abs() < 1e-12);
    assert!((fix.horizontal_sigma_m - 0.513).abs() < 1e-12);
}

fn repo(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..").join(rel)
}

#[test]
fn rosbag_with_the_example_topic_map_becomes_a_sensor_log() {
    let dir = tmp("rosbag");
    let out = dir.join("husky.mcap");
    let map = repo("examples/config/import-map.toml");
    let bag = repo("tests/data/robot_localization/test1.bag");
    let run = import("rosbag", &bag, &out, &["--map", map.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    assert!(stderr.contains("frames written: 16806"), "{stderr}");
    let mut reader = LogReader::open(&out).unwrap();
    // The origin defaults to the first fix.
    assert!((reader.metadata().origin.lat_rad.to_degrees() - 42.375812).abs() < 1e-9);
    let frames: Vec<_> = reader.frames().collect::<Result<_, _>>().unwrap();
    let sensors: std::collections::BTreeSet<&str> =
        frames.iter().map(|f| f.sensor.as_str()).collect();
    assert_eq!(sensors.into_iter().collect::<Vec<_>>(), ["can", "gnss", "imu"]);
    // The example map rolls the Husky's IMU so that gravity is on body z.
    let FrameData::Imu(imu) = &frames.iter().find(|f| f.sensor.as_str() == "imu").unwrap().data
    else {
        panic!()
    };
    assert!((imu.accel_mps2[2] - 9.608219431498647).abs() < 1e-9, "{imu:?}");
}

#[test]
fn export_csv_then_import_csv_gives_the_same_frames_and_comma2k19_imports_with_truth() {
    let dir = tmp("csv");
    let seg = repo("tests/data/comma2k19/b0c9d2329ad1606b_2018-08-02--08-34-47_seg40");
    let log = dir.join("comma.mcap");
    let run = import("comma2k19", &seg, &log, &[]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stderr}");
    // 4974 CAN speed + 4974 steering + 6256 IMU + 579 u-blox fixes (the loader's doc test).
    assert!(stderr.contains("frames written: 16783"), "{stderr}");
    let (_, truth) = infraloc_io::log::read_all_truth(dir.join("comma.truth.mcap")).unwrap();
    assert_eq!(truth.len(), 1200);

    let csv_dir = dir.join("csv");
    let run = Command::new(env!("CARGO_BIN_EXE_infraloc"))
        .args(["export", "csv"])
        .arg(&log)
        .arg("--out")
        .arg(&csv_dir)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let back = dir.join("back.mcap");
    let run = import("csv", &csv_dir, &back, &[]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let (meta_a, a) = infraloc_io::log::read_all(&log).unwrap();
    let (meta_b, b) = infraloc_io::log::read_all(&back).unwrap();
    assert_eq!(meta_a.origin, meta_b.origin);
    // Both logs are in stamp order; equal stamps may order differently across kinds.
    let key =
        |f: &infraloc_core::stream::SensorFrame| (f.stamp, f.sensor.clone(), format!("{f:?}"));
    let mut a: Vec<_> = a.iter().map(key).collect();
    let mut b: Vec<_> = b.iter().map(key).collect();
    a.sort();
    b.sort();
    assert_eq!(a, b);
}
