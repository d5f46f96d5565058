//! The road-side camera path end to end: YOLO detector output -> `CameraDetections` frames ->
//! an MCAP log (`vision_msgs/Detection2DArray`) -> read back -> the example pack's front-ends.

use std::path::Path;

use infraloc_core::pack::{FrameOutcome, Pack, PackStats};
use infraloc_core::stream::{FrameData, RadarObject, RadarPoint, SensorFrame, SensorId};
use infraloc_core::time::Timestamp;
use infraloc_core::track::DetectionMeasurement;
use infraloc_io::import::yolo::{self, FrameTiming, YoloImport};
use infraloc_io::log::{self, LogMetadata, LogWriter};

#[test]
fn yolo_boxes_survive_the_log_and_become_ground_positions() {
    let resolved = infraloc_io::pack::load(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/config/mssp.toml"),
    )
    .unwrap();
    let origin = resolved.origin;
    let pack = Pack::new(resolved);

    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("classes.txt"), "car\nbus\n").unwrap();
    // A car low in the image (near), one mid-image, a bus (not kept), one cut by the bottom.
    std::fs::write(
        dir.path().join("000000.txt"),
        "0 0.5 0.8 0.1 0.1 0.9\n0 0.55 0.6 0.04 0.04 0.8\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("000001.txt"),
        "1 0.5 0.7 0.1 0.1 0.9\n0 0.5 0.95 0.1 0.1 0.9\n",
    )
    .unwrap();
    let import = YoloImport {
        camera: SensorId::new("rsu1_camera"),
        image_width_px: 1920,
        image_height_px: 1080,
        classes: None,
        timing: FrameTiming::Rate { rate_hz: 15.0, start: Timestamp::from_nanos(1_000_000) },
    };
    let mut frames = yolo::read_dir(dir.path(), &import).unwrap();
    let ret = RadarPoint { range_m: 30.0, azimuth_rad: 0.05, range_rate_mps: -4.5, snr_db: 18.0 };
    frames.push(SensorFrame {
        stamp: Timestamp::from_nanos(90_000_000),
        sensor: SensorId::new("rsu1_radar"),
        data: FrameData::RadarObjects(vec![RadarObject { id: 7, point: ret }]),
    });

    let log_path = dir.path().join("road.mcap");
    let mut w = LogWriter::create(&log_path, &LogMetadata::new(origin)).unwrap();
    for f in &frames {
        w.write(f).unwrap();
    }
    w.finish().unwrap();
    let (_, back) = log::read_all(&log_path).unwrap();
    assert_eq!(back.len(), frames.len());
    for (a, b) in frames.iter().zip(&back) {
        assert_eq!((a.stamp, &a.sensor), (b.stamp, &b.sensor));
        if let (FrameData::CameraDetections(x), FrameData::CameraDetections(y)) = (&a.data, &b.data)
        {
            assert_eq!(x.len(), y.len());
            for (p, q) in x.iter().zip(y) {
                assert_eq!((&p.class, p.score.to_bits()), (&q.class, q.score.to_bits()));
                for (e, f) in [
                    (p.bbox.u_min, q.bbox.u_min),
                    (p.bbox.v_min, q.bbox.v_min),
                    (p.bbox.u_max, q.bbox.u_max),
                    (p.bbox.v_max, q.bbox.v_max),
                ] {
                    assert!((e - f).abs() < 1e-9, "{e} vs {f}");
                }
            }
        } else {
            assert_eq!(a.data, b.data);
        }
    }

    let mut stats = PackStats::default();
    let mut positions = Vec::new();
    for f in &back {
        let outcome = pack.scan(f);
        stats.record(&outcome);
        if let FrameOutcome::Scan(o) = outcome {
            for d in o.scan.detections {
                if let DetectionMeasurement::Position { position, cov } = d.measurement {
                    positions.push((position, cov));
                }
            }
        }
    }
    let cam = &stats.sensors[&SensorId::new("rsu1_camera")];
    assert_eq!((cam.frames, cam.detections, cam.inflated), (2, 3, 1), "the cut box inflated");
    assert_eq!(cam.dropped.total(), 1, "the bus");
    assert_eq!(stats.sensors[&SensorId::new("rsu1_radar")].detections, 1);
    // The nearer box (lower in the image) is nearer the camera and better known.
    let (near, far) = (positions[0], positions[1]);
    assert!(near.0.x() > 5.0 && near.0.x() < far.0.x(), "{near:?} {far:?}");
    let major = |c: &infraloc_core::linalg::Matrix<2, 2>| c.symmetric_eigenvalues().max();
    assert!(major(&near.1) < major(&far.1), "{near:?} {far:?}");
}
