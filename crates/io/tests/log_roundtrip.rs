//! Round trips through the sensor log and the truth file.

mod log_util;

use infraloc_core::geo::Geodetic;
use infraloc_core::stream::{BoxDetection, FrameData, GnssFix};
use infraloc_io::IoError;
use infraloc_io::log::{
    self, LogCompression, LogMetadata, LogReader, LogWriteOptions, LogWriter, TruthReader,
    TruthWriter,
};
use log_util::*;
use proptest::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI};

fn write_log(
    path: &std::path::Path,
    opts: &LogWriteOptions,
    frames: &[infraloc_core::stream::SensorFrame],
) {
    let mut meta = LogMetadata::new(origin());
    meta.extra.insert("scenario".into(), "passive_30mph".into());
    meta.extra.insert("seed".into(), "42".into());
    let mut w = LogWriter::create_with(path, &meta, opts).unwrap();
    for f in frames {
        w.write(f).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn every_frame_kind_round_trips_bitwise() {
    for opts in [
        LogWriteOptions::default(),
        LogWriteOptions::default().compression(LogCompression::None),
        LogWriteOptions::default().lossless_radar_points(true),
        LogWriteOptions::default().chunk_size(4096),
    ] {
        let file = temp_file("kinds");
        let frames = every_kind();
        write_log(&file.0, &opts, &frames);
        let (meta, back) = log::read_all(&file.0).unwrap();
        assert_bitwise_eq(&meta.origin, &origin());
        assert_eq!(meta.format_version, log::FORMAT_VERSION);
        assert_eq!(meta.extra["scenario"], "passive_30mph");
        assert_eq!(meta.extra["seed"], "42");
        assert_eq!(back.len(), frames.len());
        for (got, want) in back.iter().zip(&frames) {
            assert_bitwise_eq(got, want);
        }
    }
}

#[test]
fn default_radar_scan_rounds_to_float32_and_lossless_option_does_not() {
    let exact = 1.0 / 3.0;
    let frames = vec![frame(
        5,
        "radar_front",
        FrameData::RadarPoints(vec![point(exact, -exact, 0.1, 1e-3)]),
    )];
    let file = temp_file("radar32");
    write_log(&file.0, &LogWriteOptions::default(), &frames);
    let (_, back) = log::read_all(&file.0).unwrap();
    let FrameData::RadarPoints(p) = &back[0].data else { panic!("kind") };
    assert_eq!(p[0].range_m, f64::from(exact as f32));
    assert_eq!(p[0].azimuth_rad, f64::from(-exact as f32));
    assert_eq!(p[0].range_rate_mps, f64::from(0.1_f32));
    assert_eq!(p[0].snr_db, f64::from(1e-3_f32));
    assert!((p[0].range_m - exact).abs() < 1e-7);

    let file = temp_file("radar64");
    write_log(&file.0, &LogWriteOptions::default().lossless_radar_points(true), &frames);
    let (_, back) = log::read_all(&file.0).unwrap();
    assert_bitwise_eq(&back, &frames);
}

#[test]
fn topics_are_per_sensor_and_kind() {
    let file = temp_file("topics");
    write_log(&file.0, &LogWriteOptions::default(), &every_kind());
    let bytes = std::fs::read(&file.0).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut topics: Vec<(String, String, String)> = summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().unwrap();
            (c.topic.clone(), s.name.clone(), format!("{}/{}", s.encoding, c.message_encoding))
        })
        .collect();
    topics.sort();
    let want = [
        ("/can/steering", "infraloc_msgs/msg/SteeringAngle"),
        ("/can/wheel_speed", "infraloc_msgs/msg/WheelSpeed"),
        ("/gnss/fix", "sensor_msgs/msg/NavSatFix"),
        ("/imu/imu", "sensor_msgs/msg/Imu"),
        ("/radar_front/objects", "infraloc_msgs/msg/RadarObjectArray"),
        ("/radar_front/points", "radar_msgs/msg/RadarScan"),
        ("/rsu1_camera/detections", "vision_msgs/msg/Detection2DArray"),
        ("/sign_camera/signs", "infraloc_msgs/msg/SignDetectionArray"),
    ];
    assert_eq!(topics.len(), want.len());
    for ((topic, schema, enc), (wt, ws)) in topics.iter().zip(want) {
        assert_eq!((topic.as_str(), schema.as_str(), enc.as_str()), (wt, ws, "ros2msg/cdr"));
    }
    // MCAP log time = publish time = the stamp; the header says profile ros2.
    let mut stream = mcap::MessageStream::new(&bytes).unwrap();
    let first = stream.next().unwrap().unwrap();
    assert_eq!(first.log_time, 0);
    let times: Vec<(u64, u64)> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.map(|m| (m.log_time, m.publish_time)).unwrap())
        .collect();
    let stamps: Vec<u64> = every_kind().iter().map(|f| f.stamp.as_nanos() as u64).collect();
    assert_eq!(times.iter().map(|t| t.0).collect::<Vec<_>>(), stamps);
    assert!(times.iter().all(|(l, p)| l == p));
    assert_eq!(&bytes[0..8], mcap::MAGIC);
}

#[test]
fn truth_round_trips() {
    let file = temp_file("truth");
    let meta = LogMetadata::new(origin());
    let mut w = TruthWriter::create(&file.0, &meta).unwrap();
    let states: Vec<_> = (0..2000).map(truth).collect();
    for s in &states {
        w.write(s).unwrap();
    }
    w.finish().unwrap();
    let (meta_back, back) = log::read_all_truth(&file.0).unwrap();
    assert_bitwise_eq(&meta_back.origin, &meta.origin);
    assert_eq!(back.len(), states.len());
    for (g, s) in back.iter().zip(&states) {
        assert_eq!(g.stamp, s.stamp);
        assert_bitwise_eq(
            &(g.x_m, g.y_m, g.speed_mps, g.yaw_rate_radps),
            &(s.x_m, s.y_m, s.speed_mps, s.yaw_rate_radps),
        );
        let d = infraloc_core::angle::wrap_angle(g.yaw_rad - s.yaw_rad);
        assert!(d.abs() < 2e-15, "yaw {} vs {}", g.yaw_rad, s.yaw_rad);
        assert!(g.yaw_rad > -std::f64::consts::PI && g.yaw_rad <= std::f64::consts::PI);
    }
}

#[test]
fn reader_is_lazy_and_exposes_metadata_before_frames() {
    let file = temp_file("lazy");
    write_log(&file.0, &LogWriteOptions::default(), &every_kind());
    let mut r = LogReader::open(&file.0).unwrap();
    assert_eq!(r.path(), file.0.as_path());
    assert_bitwise_eq(&r.metadata().origin, &origin());
    let mut it = r.frames();
    let first = it.next().unwrap().unwrap();
    assert_bitwise_eq(&first, &every_kind()[0]);
    assert_eq!(it.count(), every_kind().len() - 1);
    // Fused: nothing after the end.
    assert!(r.next_frame().is_none());
}

#[test]
fn writer_refuses_bad_frames_and_keeps_going() {
    let file = temp_file("refuse");
    let mut w = LogWriter::create(&file.0, &LogMetadata::new(origin())).unwrap();
    let nan = frame(
        10,
        "can",
        FrameData::WheelSpeed(infraloc_core::stream::WheelSpeed { speed_mps: f64::NAN }),
    );
    let e = w.write(&nan).unwrap_err();
    let IoError::Log { channel, message, .. } = &e else { panic!("{e:?}") };
    assert_eq!(channel.as_deref(), Some("/can/wheel_speed"));
    assert!(message.contains("speed") && message.contains("NaN"), "{message}");
    assert!(e.to_string().contains(file.0.to_str().unwrap()));

    let inf_box = frame(
        11,
        "cam",
        FrameData::CameraDetections(vec![BoxDetection {
            class: "car".into(),
            score: 0.5,
            bbox: pbox(0.0, 0.0, f64::INFINITY, 1.0),
        }]),
    );
    assert!(w.write(&inf_box).unwrap_err().to_string().contains("u_max"));
    let negative = frame(
        -1,
        "can",
        FrameData::WheelSpeed(infraloc_core::stream::WheelSpeed { speed_mps: 1.0 }),
    );
    assert!(w.write(&negative).unwrap_err().to_string().contains("negative"));
    let too_late = frame(
        i64::MAX,
        "can",
        FrameData::WheelSpeed(infraloc_core::stream::WheelSpeed { speed_mps: 1.0 }),
    );
    assert!(w.write(&too_late).unwrap_err().to_string().contains("int32"));
    let bad_id = frame(1, "front radar", FrameData::RadarPoints(vec![]));
    assert!(w.write(&bad_id).unwrap_err().to_string().contains("sensor id"));
    let huge = frame(1, "radar", FrameData::RadarPoints(vec![point(1e300, 0.0, 0.0, 0.0)]));
    assert!(w.write(&huge).unwrap_err().to_string().contains("float32"));
    let nan_third = frame(
        1,
        "radar",
        FrameData::RadarPoints(vec![
            point(1.0, 0.0, 0.0, 0.0),
            point(1.0, 0.0, 0.0, 0.0),
            point(1.0, 0.0, f64::NAN, 0.0),
        ]),
    );
    let text = w.write(&nan_third).unwrap_err().to_string();
    assert!(text.contains("field `returns[2].doppler_velocity`"), "{text}");
    let neg_sigma =
        frame(1, "gnss", FrameData::Gnss(GnssFix { position: origin(), horizontal_sigma_m: -1.0 }));
    assert!(w.write(&neg_sigma).is_err());
    let nul = frame(
        1,
        "cam",
        FrameData::CameraDetections(vec![BoxDetection {
            class: "a\0b".into(),
            score: 0.5,
            bbox: pbox(0.0, 0.0, 1.0, 1.0),
        }]),
    );
    assert!(w.write(&nul).unwrap_err().to_string().contains("NUL"));

    let good = every_kind();
    for f in &good {
        w.write(f).unwrap();
    }
    w.finish().unwrap();
    let (_, back) = log::read_all(&file.0).unwrap();
    assert_bitwise_eq(&back, &good);
    // Refused frames left no channel behind.
    let bytes = std::fs::read(&file.0).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let topics: Vec<&str> = summary.channels.values().map(|c| c.topic.as_str()).collect();
    assert_eq!(topics.len(), 8, "{topics:?}");
    assert!(
        !topics.contains(&"/cam/detections") && !topics.contains(&"/radar/points"),
        "{topics:?}"
    );
}

#[test]
fn missing_file_is_an_error_naming_it() {
    let file = temp_file("missing");
    let e = LogReader::open(&file.0).unwrap_err();
    assert!(e.to_string().contains(file.0.to_str().unwrap()), "{e}");
    assert!(
        matches!(&e, IoError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound),
        "{e:?}"
    );
    assert_eq!(e.path(), Some(file.0.as_path()));
    let dir = std::env::temp_dir().join("infraloc-no-such-dir").join("x.mcap");
    assert!(matches!(
        LogWriter::create(&dir, &LogMetadata::new(origin())),
        Err(IoError::Io { .. })
    ));
    assert!(TruthReader::open(&file.0).is_err());
}

#[test]
fn truth_path_convention() {
    assert_eq!(
        log::truth_path(std::path::Path::new("/x/run_30mph.mcap")),
        std::path::Path::new("/x/run_30mph.truth.mcap")
    );
}

fn f64_any() -> impl Strategy<Value = f64> {
    prop_oneof![-1e6..1e6_f64, any::<f64>().prop_filter("finite", |v| v.is_finite()),]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// GNSS latitude/longitude are stored in degrees: exact when a degree value maps back to
    /// the radians, always within 1 ulp; height and sigma are exact.
    #[test]
    fn gnss_round_trip_within_one_ulp(lat in -FRAC_PI_2..FRAC_PI_2, lon in -PI..PI,
                                      h in -500.0..9000.0_f64, s in 0.0..100.0_f64) {
        let fix = GnssFix { position: Geodetic { lat_rad: lat, lon_rad: lon, height_m: h }, horizontal_sigma_m: s };
        let file = temp_file("gnss");
        write_log(&file.0, &LogWriteOptions::default(), &[frame(0, "gnss", FrameData::Gnss(fix))]);
        let (_, back) = log::read_all(&file.0).unwrap();
        let FrameData::Gnss(g) = back[0].data else { panic!("kind") };
        prop_assert!(ulps(g.position.lat_rad, lat) <= 1);
        prop_assert!(ulps(g.position.lon_rad, lon) <= 1);
        prop_assert_eq!(g.position.height_m.to_bits(), h.to_bits());
        prop_assert_eq!(g.horizontal_sigma_m.to_bits(), s.to_bits());
    }

    /// Camera boxes are stored as centre + size: arbitrary f64 edges come back within a few
    /// ulps of the box's scale; all other fields exact.
    #[test]
    fn camera_box_round_trip_close(u0 in f64_any(), v0 in -1e4..1e4_f64, w in 0.0..1e4_f64, h in 0.0..1e4_f64,
                                  score in 0.0..1.0_f64) {
        prop_assume!((u0 + w).is_finite() && (u0.abs() < 1e300));
        let b = pbox(u0, v0, u0 + w, v0 + h);
        let det = BoxDetection { class: "car".into(), score, bbox: b };
        let file = temp_file("box");
        write_log(&file.0, &LogWriteOptions::default(), &[frame(0, "cam", FrameData::CameraDetections(vec![det]))]);
        let (_, back) = log::read_all(&file.0).unwrap();
        let FrameData::CameraDetections(d) = &back[0].data else { panic!("kind") };
        prop_assert_eq!(d[0].score.to_bits(), score.to_bits());
        let scale = u0.abs().max(w).max(1.0);
        prop_assert!((d[0].bbox.u_min - b.u_min).abs() <= 4.0 * f64::EPSILON * scale);
        prop_assert!((d[0].bbox.u_max - b.u_max).abs() <= 4.0 * f64::EPSILON * scale);
        let vscale = v0.abs().max(h).max(1.0);
        prop_assert!((d[0].bbox.v_min - b.v_min).abs() <= 4.0 * f64::EPSILON * vscale);
        prop_assert!((d[0].bbox.v_max - b.v_max).abs() <= 4.0 * f64::EPSILON * vscale);
    }
}
