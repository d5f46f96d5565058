//! Pack-level tests, and the inline pack text the module's tests share.

use super::*;
use crate::config;
use crate::stream::{BoxDetection, PixelBox, RadarObject, RadarPoint, WheelSpeed};
use crate::time::Timestamp;
use crate::track::DetectionMeasurement;

/// Two units of the thesis geometry (cameras 5.5 m up, 4.5 m south of the road, looking east
/// along it, 5 degrees toward it and 10 degrees down); a radar under the first camera.
pub(super) const TEXT: &str = r#"
id = "mssp1"
region = "test track"
origin = { lat_deg = 30.6185, lon_deg = -96.3365, height_m = 90.0 }

[objects.car]
length_m = 4.5
width_m = 1.8
height_m = 1.5
length_sigma_m = 0.0
width_sigma_m = 0.0
heading = "any"
[objects.pedestrian]
length_m = 0.5
width_m = 0.5
height_m = 1.7

[[unit]]
id = "rsu1"
position_m = [0.0, -4.5, 0.0]
[unit.camera]
id = "rsu1_camera"
intrinsics = { fx = 1400.0, fy = 1400.0, cx = 960.0, cy = 540.0, width = 1920, height = 1080, dist = [-0.12, 0.03, 0.0005, -0.0003, 0.0] }
pose = { rotation = [0.087155742748, -0.996194698092, 0.0, -0.172987393925, -0.015134435901, -0.984807753012, 0.981060262190, 0.085831651177, -0.173648177667], camera_centre_m = [0.0, -4.5, 5.5] }
edge_sigma_px = 2.0
border = "inflate"
border_margin_px = 2.0
border_inflation = 3.0
classes = ["car", "pedestrian"]
min_score = 0.3
road_height_m = 0.0
contact = "centre"
road_yaw_deg = 0.0
road_heading_sigma_deg = 5.0
time_offset_s = 0.0
thesis_sigma_m = 0.5
[unit.radar]
id = "rsu1_radar"
px_m = 0.0
py_m = -4.5
theta_deg = 0.0
fov_deg = 120.0
max_range_m = 80.0
range_sigma_m = 0.1
range_sigma_per_m = 0.001
azimuth_sigma_deg = 1.0
range_rate_sigma_mps = 0.1
low_snr_knee_db = 15.0
use_range_rate = true
time_offset_s = 0.0

[[unit]]
id = "rsu2"
lat_deg = 30.61845941
lon_deg = -96.33597853
height_m = 90.0
[unit.camera]
id = "rsu2_camera"
intrinsics = { fx = 1400.0, fy = 1400.0, cx = 960.0, cy = 540.0, width = 1920, height = 1080 }
pose = { rotation = [0.087155742748, -0.996194698092, 0.0, -0.172987393925, -0.015134435901, -0.984807753012, 0.981060262190, 0.085831651177, -0.173648177667], camera_centre_m = [50.0, -4.5, 5.5] }
edge_sigma_px = 2.0
classes = ["car"]
"#;

pub(super) fn pack() -> Pack {
    Pack::new(config::load::<PackConfig>(TEXT).unwrap().resolve_inline().unwrap())
}

fn frame(sensor: &str, data: FrameData) -> SensorFrame {
    SensorFrame { stamp: Timestamp::from_nanos(5), sensor: SensorId::new(sensor), data }
}

#[test]
fn frames_go_to_their_front_end_and_unknown_ids_are_counted() {
    let pack = pack();
    assert_eq!(pack.id(), "mssp1");
    assert_eq!(pack.cameras().len(), 2);
    assert_eq!(pack.radars().len(), 1);
    let car = BoxDetection {
        class: "car".into(),
        score: 0.9,
        bbox: PixelBox { u_min: 900.0, v_min: 600.0, u_max: 1000.0, v_max: 680.0 },
    };
    let ret = RadarPoint { range_m: 20.0, azimuth_rad: 0.1, range_rate_mps: -4.0, snr_db: 15.0 };
    let frames = [
        frame("rsu1_camera", FrameData::CameraDetections(vec![car.clone()])),
        frame("rsu2_camera", FrameData::CameraDetections(vec![car.clone(), car.clone()])),
        frame("rsu9_camera", FrameData::CameraDetections(vec![car])),
        frame("rsu1_radar", FrameData::RadarObjects(vec![RadarObject { id: 3, point: ret }])),
        frame("rsu1_radar", FrameData::RadarPoints(vec![ret, ret])),
        frame("rsu1_camera", FrameData::RadarPoints(vec![ret])),
        frame("can", FrameData::WheelSpeed(WheelSpeed { speed_mps: 3.0 })),
    ];
    let mut stats = PackStats::default();
    let outcomes: Vec<FrameOutcome> = frames.iter().map(|f| pack.scan(f)).collect();
    for o in &outcomes {
        stats.record(o);
    }
    let FrameOutcome::Scan(cam) = &outcomes[0] else { panic!("{:?}", outcomes[0]) };
    assert!(matches!(cam.scan.detections[0].measurement, DetectionMeasurement::Position { .. }));
    assert_eq!(cam.scan.stamp, Timestamp::from_nanos(5));
    assert_eq!(
        outcomes[2],
        FrameOutcome::Unconfigured {
            sensor: SensorId::new("rsu9_camera"),
            kind: "camera_detections"
        }
    );
    let FrameOutcome::Scan(radar) = &outcomes[3] else { panic!("{:?}", outcomes[3]) };
    assert!(matches!(
        radar.scan.detections[0].measurement,
        DetectionMeasurement::Radar { range_rate_mps: Some(v), .. } if v == -4.0
    ));
    assert!(matches!(outcomes[5], FrameOutcome::Unconfigured { kind: "radar_points", .. }));
    assert_eq!(outcomes[6], FrameOutcome::NotDetections);
    assert_eq!(stats.sensors[&SensorId::new("rsu1_camera")].detections, 1);
    assert_eq!(stats.sensors[&SensorId::new("rsu2_camera")].detections, 2);
    assert_eq!(stats.sensors[&SensorId::new("rsu1_radar")].frames, 2);
    assert_eq!(stats.sensors[&SensorId::new("rsu1_radar")].detections, 3);
    assert_eq!(stats.unconfigured.values().sum::<usize>(), 2);
    assert_eq!(stats.not_detections, 1);
    assert_eq!(stats.dropped().total(), 0);
}

#[test]
fn the_thesis_method_has_a_constant_covariance_and_no_border_handling() {
    let resolved = config::load::<PackConfig>(TEXT).unwrap().resolve_inline().unwrap();
    let thesis = Pack::with_method(resolved, crate::passive::Method::Thesis);
    let ours = pack();
    let cut = BoxDetection {
        class: "car".into(),
        score: 0.9,
        bbox: PixelBox { u_min: 0.0, v_min: 700.0, u_max: 200.0, v_max: 900.0 },
    };
    let f = frame("rsu1_camera", FrameData::CameraDetections(vec![cut]));
    let (FrameOutcome::Scan(t), FrameOutcome::Scan(o)) = (thesis.scan(&f), ours.scan(&f)) else {
        panic!("scans")
    };
    assert_eq!((t.inflated, o.inflated), (0, 1));
    let pos = |s: &ScanOutcome| match s.scan.detections[0].measurement {
        DetectionMeasurement::Position { position, cov } => (position, cov),
        DetectionMeasurement::Radar { .. } => panic!("radar"),
    };
    let ((pt, ct), (po, co)) = (pos(&t), pos(&o));
    assert_eq!(ct, crate::linalg::Matrix::<2, 2>::identity() * 0.25);
    assert!(co[(0, 0)] > ct[(0, 0)]);
    // No contact-point shift: the thesis' point is nearer the camera.
    let cam = crate::frames::Point2::<crate::frames::Enu>::new(0.0, -4.5);
    assert!((pt - cam).norm() < (po - cam).norm() - 0.5, "{pt:?} {po:?}");
}
