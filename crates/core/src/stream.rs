//! The one sensor-frame stream type: the simulator, log replay and live subscribers all produce
//! [`SensorFrame`]s, and every estimator consumes them.
//!
//! Units are SI and frames are the project's (see [`crate::frames`]): radar azimuths and camera
//! pixels are in the sensor's own frame, IMU vectors in the body frame. Vendor conventions
//! (TI radar x right / y boresight, compass headings, mph) are converted by the driver that
//! produced the frame.

use crate::angle::{wrap_angle, wrap_deg};
use crate::frames::{Enu, Point2, Point3, Vector2F};
use crate::geo::Geodetic;
use crate::linalg::Matrix;
use crate::time::Timestamp;

/// The name of a sensor, as configured (e.g. `"sign_camera"`, `"radar_front"`, `"can"`).
#[derive(
    Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(transparent)]
pub struct SensorId(pub String);

impl SensorId {
    /// A sensor id from its name.
    pub fn new(name: impl Into<String>) -> Self {
        SensorId(name.into())
    }
    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl core::fmt::Display for SensorId {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(&self.0)
    }
}

/// One timestamped sensor message.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorFrame {
    /// Measurement time (when the sensor sampled, not when the message arrived), ns.
    pub stamp: Timestamp,
    /// Which sensor produced it.
    pub sensor: SensorId,
    /// The payload.
    pub data: FrameData,
}

/// The payload of a [`SensorFrame`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum FrameData {
    /// CAN vehicle speed.
    WheelSpeed(WheelSpeed),
    /// CAN steering-wheel angle.
    Steering(Steering),
    /// IMU sample (body frame).
    Imu(Imu),
    /// Coded-sign detections from the IR sign camera (one image).
    SignDetections(Vec<SignDetection>),
    /// Raw radar point cloud (one radar frame), sensor frame.
    RadarPoints(Vec<RadarPoint>),
    /// Radar object list from the radar's own on-chip tracker, sensor frame.
    RadarObjects(Vec<RadarObject>),
    /// A GNSS fix (reference or consumer receiver).
    Gnss(GnssFix),
    /// Object detections (bounding boxes) from a road-side camera's detector (one image).
    CameraDetections(Vec<BoxDetection>),
    /// The tracks a road-side pack published at one instant (every road user it tracks).
    RoadTracks(Vec<RoadTrack>),
}

impl FrameData {
    /// A short name of the payload kind, for messages and statistics.
    pub fn kind(&self) -> &'static str {
        match self {
            FrameData::WheelSpeed(_) => "wheel_speed",
            FrameData::Steering(_) => "steering",
            FrameData::Imu(_) => "imu",
            FrameData::SignDetections(_) => "sign_detections",
            FrameData::RadarPoints(_) => "radar_points",
            FrameData::RadarObjects(_) => "radar_objects",
            FrameData::Gnss(_) => "gnss",
            FrameData::CameraDetections(_) => "camera_detections",
            FrameData::RoadTracks(_) => "road_tracks",
        }
    }
}

/// Vehicle speed from the wheel-speed sensors / CAN, m/s (signed: negative when reversing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelSpeed {
    /// Speed, m/s.
    pub speed_mps: f64,
}

/// Steering-wheel angle from CAN, radians, positive counter-clockwise (left turn). Divide by the
/// steering ratio for the road-wheel angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steering {
    /// Steering-wheel angle, rad.
    pub steering_wheel_angle_rad: f64,
}

/// An IMU sample in the body frame (x forward, y left, z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Imu {
    /// Specific force, m/s^2, body frame `[x, y, z]`.
    pub accel_mps2: [f64; 3],
    /// Angular rate, rad/s, body frame `[x, y, z]` (z = yaw rate, CCW positive).
    pub gyro_radps: [f64; 3],
}

/// An axis-aligned pixel box, OpenCV image convention (u right, v down), pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelBox {
    /// Left edge, px.
    pub u_min: f64,
    /// Top edge, px.
    pub v_min: f64,
    /// Right edge, px.
    pub u_max: f64,
    /// Bottom edge, px.
    pub v_max: f64,
}

impl PixelBox {
    /// Width, px.
    pub fn width(&self) -> f64 {
        self.u_max - self.u_min
    }
    /// Height, px.
    pub fn height(&self) -> f64 {
        self.v_max - self.v_min
    }
    /// Centre (u, v), px.
    pub fn center(&self) -> (f64, f64) {
        (0.5 * (self.u_min + self.u_max), 0.5 * (self.v_min + self.v_max))
    }
    /// Whether all edges are finite and the box has positive width and height.
    pub fn is_valid(&self) -> bool {
        [self.u_min, self.v_min, self.u_max, self.v_max].iter().all(|v| v.is_finite())
            && self.width() > 0.0
            && self.height() > 0.0
    }
}

/// One decoded coded sign in a sign-camera image.
#[derive(Debug, Clone, PartialEq)]
pub struct SignDetection {
    /// The code id as decoded (hex string, lower case).
    pub code_id: String,
    /// The code's pixel box.
    pub bbox: PixelBox,
}

/// One raw radar detection, sensor frame (x boresight, y left): azimuth CCW from boresight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadarPoint {
    /// Range, m.
    pub range_m: f64,
    /// Azimuth, rad, counter-clockwise (left) positive from boresight.
    pub azimuth_rad: f64,
    /// Radial velocity, m/s, positive moving away.
    pub range_rate_mps: f64,
    /// Signal-to-noise ratio, dB.
    pub snr_db: f64,
}

/// One object from the radar's own tracker, sensor frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadarObject {
    /// The radar's track id.
    pub id: u32,
    /// The object's measurement (centroid).
    pub point: RadarPoint,
}

/// A GNSS position fix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GnssFix {
    /// WGS84 position of the antenna.
    pub position: Geodetic,
    /// 1-sigma horizontal accuracy, m (as the receiver reports it).
    pub horizontal_sigma_m: f64,
}

/// A 2-D object detection from a road-side camera's detector.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxDetection {
    /// Class label (e.g. "car", "pedestrian").
    pub class: String,
    /// Detector confidence in [0, 1].
    pub score: f64,
    /// Pixel box.
    pub bbox: PixelBox,
}

/// The life-cycle state of a road-side track as its pack reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackStatus {
    /// Not yet confirmed (M of N): may be clutter.
    Tentative,
    /// Confirmed and updated by the last scan.
    Confirmed,
    /// Confirmed but missed lately: predicted only.
    Coasting,
}

/// One road user as a road-side pack tracks it: a horizontal position and velocity in the
/// log's ENU frame with their joint covariance.
#[derive(Debug, Clone, PartialEq)]
pub struct RoadTrack {
    /// The pack's track id.
    pub track_id: u64,
    /// Class label (`"car"`, `"pedestrian"`, ...).
    pub class: String,
    /// Life-cycle state.
    pub status: TrackStatus,
    /// Position of the tracked point (the object's box centre on the ground), ENU m.
    pub position: Point2<Enu>,
    /// Velocity, ENU m/s.
    pub velocity: Vector2F<Enu>,
    /// Covariance of `(x, y, vx, vy)`, m^2, m^2/s, (m/s)^2.
    pub cov: Matrix<4, 4>,
    /// The identity a connected road user announced and the pack associated with this track
    /// (V2X), if any.
    pub announced_id: Option<String>,
}

/// Ground truth of the vehicle at one instant (written by the simulator or an RTK reference,
/// read only by evaluation — never by an estimator).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TruthState {
    /// Time, ns.
    pub stamp: Timestamp,
    /// Centre-of-mass east position, m (ENU).
    pub x_m: f64,
    /// Centre-of-mass north position, m (ENU).
    pub y_m: f64,
    /// Yaw, rad, CCW from East.
    pub yaw_rad: f64,
    /// Speed, m/s.
    pub speed_mps: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate_radps: f64,
}

/// A coded sign as the estimators use it: a known landmark in the local ENU frame (converted
/// from the WGS84 sign database at the I/O edge).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SignLandmark {
    /// Code id (lower-case hex).
    pub id: String,
    /// Centre of the code, ENU metres.
    pub position: Point3<Enu>,
    /// Code width, m.
    pub code_width_m: f64,
    /// Code height, m.
    pub code_height_m: f64,
    /// Which way the code faces: the yaw of its normal, or "perpendicular to the road",
    /// resolved by the user of the map from the road direction.
    pub facing: Facing,
    /// Whether the sign carries a radar retro-reflector (trihedral).
    pub retroreflector: bool,
}

impl SignLandmark {
    /// A square code of side `side_m` at `position`, perpendicular to the road (facing the
    /// oncoming vehicle), without a retro-reflector: the common case of a map entry.
    ///
    /// ```
    /// use infraloc_core::frames::Point3;
    /// use infraloc_core::stream::{Facing, SignLandmark};
    /// let s = SignLandmark::square("c0de01", Point3::new(42.0, -7.5, 1.4), 0.374);
    /// assert_eq!((s.code_width_m, s.code_height_m), (0.374, 0.374));
    /// assert_eq!(s.facing, Facing::PerpendicularToRoad);
    /// assert!(!s.retroreflector);
    /// ```
    pub fn square(id: impl Into<String>, position: Point3<Enu>, side_m: f64) -> Self {
        SignLandmark {
            id: id.into(),
            position,
            code_width_m: side_m,
            code_height_m: side_m,
            facing: Facing::PerpendicularToRoad,
            retroreflector: false,
        }
    }
}

/// How a sign faces: the horizontal direction of its outward normal.
///
/// SI inside: the yaw is stored in radians, counter-clockwise from East in the
/// local ENU frame, normalised to (-π, π]. Files read and write degrees.
///
/// With serde it is `{"kind": "yaw", "yaw_rad": 1.5707963267948966}` or
/// `{"kind": "perpendicular_to_road"}` (radians: serde sees the SI value).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Facing {
    /// The outward normal (the direction the printed face looks towards) has
    /// this yaw: radians, counter-clockwise from East (0 = East, π/2 = North).
    Yaw {
        /// Yaw of the normal in radians, in (-π, π].
        yaw_rad: f64,
    },
    /// The sign plate is perpendicular to the road axis, facing the traffic
    /// that reads it; the localizer resolves the yaw from road geometry.
    PerpendicularToRoad,
}

impl Facing {
    /// A yaw given in degrees counter-clockwise from East, normalised to
    /// (-180°, 180°] and stored in radians.
    ///
    /// ```
    /// use infraloc_core::stream::Facing;
    /// let f = Facing::from_yaw_deg(270.0);
    /// assert!((f.yaw_deg().unwrap() - -90.0).abs() < 1e-12);
    /// assert_eq!(Facing::PerpendicularToRoad.yaw_deg(), None);
    /// ```
    pub fn from_yaw_deg(yaw_deg: f64) -> Self {
        Facing::Yaw { yaw_rad: wrap_deg(yaw_deg).to_radians() }
    }

    /// A yaw given in radians counter-clockwise from East, normalised to (-π, π].
    ///
    /// ```
    /// use infraloc_core::stream::Facing;
    /// let f = Facing::from_yaw_rad(3.0 * std::f64::consts::PI);
    /// assert!((f.yaw_rad().unwrap() - std::f64::consts::PI).abs() < 1e-12);
    /// ```
    pub fn from_yaw_rad(yaw_rad: f64) -> Self {
        Facing::Yaw { yaw_rad: wrap_angle(yaw_rad) }
    }

    /// The yaw in radians, or `None` for [`Facing::PerpendicularToRoad`].
    pub fn yaw_rad(&self) -> Option<f64> {
        match *self {
            Facing::Yaw { yaw_rad } => Some(yaw_rad),
            Facing::PerpendicularToRoad => None,
        }
    }

    /// The yaw in degrees, or `None` for [`Facing::PerpendicularToRoad`].
    pub fn yaw_deg(&self) -> Option<f64> {
        self.yaw_rad().map(f64::to_degrees)
    }

    /// The unit outward normal `[east, north]` in the local ENU plane, or
    /// `None` for [`Facing::PerpendicularToRoad`].
    ///
    /// ```
    /// use infraloc_core::stream::Facing;
    /// let [e, n] = Facing::from_yaw_deg(90.0).normal_en().unwrap();
    /// assert!(e.abs() < 1e-12 && (n - 1.0).abs() < 1e-12); // faces North
    /// ```
    pub fn normal_en(&self) -> Option<[f64; 2]> {
        self.yaw_rad().map(|yaw| {
            let (s, c) = yaw.sin_cos();
            [c, s]
        })
    }
}
