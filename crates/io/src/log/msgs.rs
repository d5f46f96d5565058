//! The ROS 2 message types of the logs: their schema text and the mapping between
//! [`SensorFrame`] / [`TruthState`] and CDR payloads. See the module docs of [`crate::log`] for
//! the table of topics and field mappings.

use std::collections::HashSet;

use infraloc_core::geo::Geodetic;
use infraloc_core::stream::{
    BoxDetection, FrameData, GnssFix, Imu, PixelBox, RadarObject, RadarPoint, SensorFrame,
    SensorId, SignDetection, Steering, TruthState, WheelSpeed,
};
use infraloc_core::time::Timestamp;

use super::cdr::{CdrError, CdrReader, CdrWriter};
mod decode;
pub(crate) use decode::{decode_frame, decode_truth};

use super::msgdef::{SEPARATOR, Schema, is_primitive, parse_definition};

/// Frame id written into the header of ground-truth odometry: the local ENU plane at the log's
/// origin.
pub const TRUTH_FRAME_ID: &str = "enu";
/// Child frame id of ground-truth odometry: the vehicle's centre of mass.
pub const TRUTH_CHILD_FRAME_ID: &str = "cog";
/// The topic of ground-truth odometry in a truth file.
pub const TRUTH_TOPIC: &str = "/truth/odometry";

/// `.msg` texts, by `package/Type`. infraloc's own come from `msgs/infraloc_msgs/msg/`; the
/// standard ones give the ROS 2 (Humble and later) field layout, without upstream comments.
const DEFINITIONS: &[(&str, &str)] = &[
    ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
    ("std_msgs/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"),
    ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n"),
    ("geometry_msgs/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"),
    ("geometry_msgs/Pose", "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n"),
    ("geometry_msgs/PoseWithCovariance", "geometry_msgs/Pose pose\nfloat64[36] covariance\n"),
    ("geometry_msgs/Twist", "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n"),
    ("geometry_msgs/TwistWithCovariance", "geometry_msgs/Twist twist\nfloat64[36] covariance\n"),
    (
        "sensor_msgs/Imu",
        "std_msgs/Header header\n\
         geometry_msgs/Quaternion orientation\n\
         float64[9] orientation_covariance\n\
         geometry_msgs/Vector3 angular_velocity\n\
         float64[9] angular_velocity_covariance\n\
         geometry_msgs/Vector3 linear_acceleration\n\
         float64[9] linear_acceleration_covariance\n",
    ),
    (
        "sensor_msgs/NavSatStatus",
        "int8 STATUS_NO_FIX = -1\n\
         int8 STATUS_FIX = 0\n\
         int8 STATUS_SBAS_FIX = 1\n\
         int8 STATUS_GBAS_FIX = 2\n\
         int8 status\n\
         uint16 SERVICE_GPS = 1\n\
         uint16 SERVICE_GLONASS = 2\n\
         uint16 SERVICE_COMPASS = 4\n\
         uint16 SERVICE_GALILEO = 8\n\
         uint16 service\n",
    ),
    (
        "sensor_msgs/NavSatFix",
        "std_msgs/Header header\n\
         sensor_msgs/NavSatStatus status\n\
         float64 latitude\n\
         float64 longitude\n\
         float64 altitude\n\
         float64[9] position_covariance\n\
         uint8 COVARIANCE_TYPE_UNKNOWN = 0\n\
         uint8 COVARIANCE_TYPE_APPROXIMATED = 1\n\
         uint8 COVARIANCE_TYPE_DIAGONAL_KNOWN = 2\n\
         uint8 COVARIANCE_TYPE_KNOWN = 3\n\
         uint8 position_covariance_type\n",
    ),
    (
        "radar_msgs/RadarReturn",
        "float32 range\nfloat32 azimuth\nfloat32 elevation\nfloat32 doppler_velocity\nfloat32 amplitude\n",
    ),
    ("radar_msgs/RadarScan", "std_msgs/Header header\nradar_msgs/RadarReturn[] returns\n"),
    ("vision_msgs/Point2D", "float64 x\nfloat64 y\n"),
    ("vision_msgs/Pose2D", "vision_msgs/Point2D position\nfloat64 theta\n"),
    ("vision_msgs/BoundingBox2D", "vision_msgs/Pose2D center\nfloat64 size_x\nfloat64 size_y\n"),
    ("vision_msgs/ObjectHypothesis", "string class_id\nfloat64 score\n"),
    (
        "vision_msgs/ObjectHypothesisWithPose",
        "vision_msgs/ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose\n",
    ),
    (
        "vision_msgs/Detection2D",
        "std_msgs/Header header\n\
         vision_msgs/ObjectHypothesisWithPose[] results\n\
         vision_msgs/BoundingBox2D bbox\n\
         string id\n",
    ),
    (
        "vision_msgs/Detection2DArray",
        "std_msgs/Header header\nvision_msgs/Detection2D[] detections\n",
    ),
    (
        "nav_msgs/Odometry",
        "std_msgs/Header header\n\
         string child_frame_id\n\
         geometry_msgs/PoseWithCovariance pose\n\
         geometry_msgs/TwistWithCovariance twist\n",
    ),
    ("infraloc_msgs/WheelSpeed", include_str!("../../../../msgs/infraloc_msgs/msg/WheelSpeed.msg")),
    (
        "infraloc_msgs/SteeringAngle",
        include_str!("../../../../msgs/infraloc_msgs/msg/SteeringAngle.msg"),
    ),
    (
        "infraloc_msgs/SignDetection",
        include_str!("../../../../msgs/infraloc_msgs/msg/SignDetection.msg"),
    ),
    (
        "infraloc_msgs/SignDetectionArray",
        include_str!("../../../../msgs/infraloc_msgs/msg/SignDetectionArray.msg"),
    ),
    ("infraloc_msgs/RadarPoint", include_str!("../../../../msgs/infraloc_msgs/msg/RadarPoint.msg")),
    (
        "infraloc_msgs/RadarPointArray",
        include_str!("../../../../msgs/infraloc_msgs/msg/RadarPointArray.msg"),
    ),
    (
        "infraloc_msgs/RadarObject",
        include_str!("../../../../msgs/infraloc_msgs/msg/RadarObject.msg"),
    ),
    (
        "infraloc_msgs/RadarObjectArray",
        include_str!("../../../../msgs/infraloc_msgs/msg/RadarObjectArray.msg"),
    ),
];

/// The message types a log can hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum MsgKind {
    /// `infraloc_msgs/msg/WheelSpeed` ([`FrameData::WheelSpeed`]).
    WheelSpeed,
    /// `infraloc_msgs/msg/SteeringAngle` ([`FrameData::Steering`]).
    SteeringAngle,
    /// `sensor_msgs/msg/Imu` ([`FrameData::Imu`]).
    Imu,
    /// `infraloc_msgs/msg/SignDetectionArray` ([`FrameData::SignDetections`]).
    SignDetections,
    /// `radar_msgs/msg/RadarScan` ([`FrameData::RadarPoints`], float32).
    RadarScan,
    /// `infraloc_msgs/msg/RadarPointArray` ([`FrameData::RadarPoints`], float64, lossless).
    RadarPointArray,
    /// `infraloc_msgs/msg/RadarObjectArray` ([`FrameData::RadarObjects`]).
    RadarObjects,
    /// `sensor_msgs/msg/NavSatFix` ([`FrameData::Gnss`]).
    NavSatFix,
    /// `vision_msgs/msg/Detection2DArray` ([`FrameData::CameraDetections`]).
    Detection2DArray,
    /// `nav_msgs/msg/Odometry` (ground truth, truth files only).
    Odometry,
}

impl MsgKind {
    /// Every kind.
    pub const ALL: [MsgKind; 10] = [
        MsgKind::WheelSpeed,
        MsgKind::SteeringAngle,
        MsgKind::Imu,
        MsgKind::SignDetections,
        MsgKind::RadarScan,
        MsgKind::RadarPointArray,
        MsgKind::RadarObjects,
        MsgKind::NavSatFix,
        MsgKind::Detection2DArray,
        MsgKind::Odometry,
    ];

    /// The ROS 2 type name, as written in the MCAP schema record (`pkg/msg/Type`).
    pub fn schema_name(self) -> &'static str {
        match self {
            MsgKind::WheelSpeed => "infraloc_msgs/msg/WheelSpeed",
            MsgKind::SteeringAngle => "infraloc_msgs/msg/SteeringAngle",
            MsgKind::Imu => "sensor_msgs/msg/Imu",
            MsgKind::SignDetections => "infraloc_msgs/msg/SignDetectionArray",
            MsgKind::RadarScan => "radar_msgs/msg/RadarScan",
            MsgKind::RadarPointArray => "infraloc_msgs/msg/RadarPointArray",
            MsgKind::RadarObjects => "infraloc_msgs/msg/RadarObjectArray",
            MsgKind::NavSatFix => "sensor_msgs/msg/NavSatFix",
            MsgKind::Detection2DArray => "vision_msgs/msg/Detection2DArray",
            MsgKind::Odometry => "nav_msgs/msg/Odometry",
        }
    }

    /// The last component of the topic `/<sensor id>/<suffix>`.
    pub fn topic_suffix(self) -> &'static str {
        match self {
            MsgKind::WheelSpeed => "wheel_speed",
            MsgKind::SteeringAngle => "steering",
            MsgKind::Imu => "imu",
            MsgKind::SignDetections => "signs",
            MsgKind::RadarScan | MsgKind::RadarPointArray => "points",
            MsgKind::RadarObjects => "objects",
            MsgKind::NavSatFix => "fix",
            MsgKind::Detection2DArray => "detections",
            MsgKind::Odometry => "odometry",
        }
    }

    /// The kind with this schema name (`pkg/msg/Type` or `pkg/Type`).
    pub fn from_schema_name(name: &str) -> Option<MsgKind> {
        let name = super::msgdef::normalize_type_name(name);
        MsgKind::ALL
            .into_iter()
            .find(|k| super::msgdef::normalize_type_name(k.schema_name()) == name)
    }

    /// The full `ros2msg` schema text: the root definition, then every dependency after a
    /// separator line and a `MSG: pkg/Type` line, each once, in depth-first order of first use.
    pub fn schema_text(self) -> String {
        concatenated_schema(&super::msgdef::normalize_type_name(self.schema_name()))
    }

    /// The canonical field layout of this kind (see [`Schema::layout`]).
    pub(crate) fn layout(self) -> String {
        Schema::parse(self.schema_name(), &self.schema_text())
            .and_then(|s| s.layout())
            .unwrap_or_default()
    }
}

fn definition(name: &str) -> Option<&'static str> {
    DEFINITIONS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

fn concatenated_schema(root: &str) -> String {
    fn visit(name: &str, seen: &mut HashSet<String>, order: &mut Vec<String>) {
        for dep in referenced_types(name) {
            if seen.insert(dep.clone()) {
                order.push(dep.clone());
                visit(&dep, seen, order);
            }
        }
    }
    let mut seen = HashSet::from([root.to_string()]);
    let mut order = Vec::new();
    visit(root, &mut seen, &mut order);
    let mut out = definition(root).unwrap_or_default().to_string();
    for dep in order {
        if !out.ends_with('\n') {
            out.push('\n');
        }
        out.push_str(SEPARATOR);
        out.push_str("\nMSG: ");
        out.push_str(&dep);
        out.push('\n');
        out.push_str(definition(&dep).unwrap_or_default());
    }
    out
}

/// Message-typed fields of one definition, in order, resolved to `pkg/Type`.
fn referenced_types(name: &str) -> Vec<String> {
    let Some(text) = definition(name) else {
        return Vec::new();
    };
    let lines: Vec<(usize, &str)> = text.lines().enumerate().collect();
    parse_definition(name, &lines)
        .map(|d| {
            d.fields
                .into_iter()
                .filter(|f| !is_primitive(&f.type_name))
                .map(|f| f.type_name)
                .collect()
        })
        .unwrap_or_default()
}

// ---------------------------------------------------------------------------------------------
// Encoding.

/// A field that cannot be encoded (not finite, stamp out of range, ...).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct EncodeError(pub String);

impl From<CdrError> for EncodeError {
    fn from(e: CdrError) -> Self {
        EncodeError(e.message)
    }
}

impl EncodeError {
    /// Places the error inside element `index` of `prefix` (see [`CdrError::within`]).
    fn within(self, prefix: &str, index: usize) -> Self {
        EncodeError(
            CdrError { offset: 0, message: self.0, non_finite: false }
                .within(prefix, index)
                .message,
        )
    }
}

fn finite(v: f64, field: &str) -> Result<f64, EncodeError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(EncodeError(format!("field `{field}` is {v}; a finite number is required")))
    }
}

/// ns since the epoch -> (`sec`, `nanosec`) of `builtin_interfaces/Time`.
pub(crate) fn split_stamp(stamp: Timestamp) -> Result<(i32, u32), EncodeError> {
    let ns = stamp.as_nanos();
    let sec = ns.div_euclid(1_000_000_000);
    let nanosec = ns.rem_euclid(1_000_000_000) as u32;
    let sec = i32::try_from(sec).map_err(|_| {
        EncodeError(format!(
            "field `header.stamp`: timestamp {ns} ns does not fit builtin_interfaces/Time \
             (int32 seconds)"
        ))
    })?;
    Ok((sec, nanosec))
}

fn join_stamp(sec: i32, nanosec: u32, at: usize) -> Result<Timestamp, CdrError> {
    if nanosec >= 1_000_000_000 {
        return Err(CdrError {
            offset: at,
            message: format!("field `header.stamp.nanosec`: {nanosec} is not below 1e9"),
            non_finite: false,
        });
    }
    Ok(Timestamp::from_nanos(i64::from(sec) * 1_000_000_000 + i64::from(nanosec)))
}

fn write_header(w: &mut CdrWriter, stamp: Timestamp, frame_id: &str) -> Result<(), EncodeError> {
    let (sec, nanosec) = split_stamp(stamp)?;
    w.i32(sec);
    w.u32(nanosec);
    w.string(frame_id)?;
    Ok(())
}

fn read_header(r: &mut CdrReader<'_>) -> Result<(Timestamp, String), CdrError> {
    let at = r.position();
    let sec = r.i32("header.stamp.sec")?;
    let nanosec = r.u32("header.stamp.nanosec")?;
    let stamp = join_stamp(sec, nanosec, at)?;
    let frame_id = r.string("header.frame_id")?;
    Ok((stamp, frame_id))
}

/// Degrees for `rad` such that `to_radians()` gives `rad` back bit for bit when such a
/// `float64` exists (it does for most values; otherwise the nearest, within 1 ulp).
pub(crate) fn degrees_round_trip(rad: f64) -> f64 {
    let d0 = rad.to_degrees();
    let mut up = d0;
    let mut down = d0;
    for _ in 0..3 {
        if up.to_radians() == rad {
            return up;
        }
        if down.to_radians() == rad {
            return down;
        }
        up = up.next_up();
        down = down.next_down();
    }
    d0
}

fn check_box(b: &PixelBox) -> Result<(), EncodeError> {
    finite(b.u_min, "u_min")?;
    finite(b.v_min, "v_min")?;
    finite(b.u_max, "u_max")?;
    finite(b.v_max, "v_max")?;
    Ok(())
}

fn write_sign(w: &mut CdrWriter, d: &SignDetection) -> Result<(), EncodeError> {
    check_box(&d.bbox).map_err(|e| EncodeError(e.0.replacen("field `", "field `bbox.", 1)))?;
    w.string(&d.code_id)?;
    w.f64(d.bbox.u_min);
    w.f64(d.bbox.v_min);
    w.f64(d.bbox.u_max);
    w.f64(d.bbox.v_max);
    Ok(())
}

fn write_radar_point(w: &mut CdrWriter, p: &RadarPoint) -> Result<(), EncodeError> {
    w.f64(finite(p.range_m, "range")?);
    w.f64(finite(p.azimuth_rad, "azimuth")?);
    w.f64(finite(p.range_rate_mps, "range_rate")?);
    w.f64(finite(p.snr_db, "snr")?);
    Ok(())
}

fn f32_finite(v: f64, field: &str) -> Result<f32, EncodeError> {
    let f = finite(v, field)? as f32;
    if f.is_finite() {
        Ok(f)
    } else {
        Err(EncodeError(format!("field `{field}` = {v} overflows float32")))
    }
}

fn write_radar_return(w: &mut CdrWriter, p: &RadarPoint) -> Result<(), EncodeError> {
    w.f32(f32_finite(p.range_m, "range")?);
    w.f32(f32_finite(p.azimuth_rad, "azimuth")?);
    w.f32(0.0); // elevation: 2-D radar
    w.f32(f32_finite(p.range_rate_mps, "doppler_velocity")?);
    w.f32(f32_finite(p.snr_db, "amplitude")?);
    Ok(())
}

const IDENTITY_QUATERNION: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

fn write_detection_2d(
    w: &mut CdrWriter,
    d: &BoxDetection,
    stamp: Timestamp,
    frame_id: &str,
) -> Result<(), EncodeError> {
    check_box(&d.bbox).map_err(|e| EncodeError(e.0.replacen("field `", "field `bbox.", 1)))?;
    write_header(w, stamp, frame_id)?;
    w.seq_len(1)?; // results
    w.string(&d.class)?;
    w.f64(finite(d.score, "results[0].hypothesis.score")?);
    w.f64_array(&[0.0; 3]); // pose.pose.position
    w.f64_array(&IDENTITY_QUATERNION); // pose.pose.orientation
    w.f64_array(&[0.0; 36]); // pose.covariance
    let (cx, cy) = d.bbox.center();
    w.f64(finite(cx, "bbox.center.position.x")?);
    w.f64(finite(cy, "bbox.center.position.y")?);
    w.f64(0.0); // theta: axis-aligned
    w.f64(finite(d.bbox.width(), "bbox.size_x")?);
    w.f64(finite(d.bbox.height(), "bbox.size_y")?);
    w.string("")?; // id
    Ok(())
}

/// Which kind of message a frame is written as.
pub(crate) fn kind_of(data: &FrameData, lossless_radar: bool) -> Result<MsgKind, EncodeError> {
    Ok(match data {
        FrameData::WheelSpeed(_) => MsgKind::WheelSpeed,
        FrameData::Steering(_) => MsgKind::SteeringAngle,
        FrameData::Imu(_) => MsgKind::Imu,
        FrameData::SignDetections(_) => MsgKind::SignDetections,
        FrameData::RadarPoints(_) if lossless_radar => MsgKind::RadarPointArray,
        FrameData::RadarPoints(_) => MsgKind::RadarScan,
        FrameData::RadarObjects(_) => MsgKind::RadarObjects,
        FrameData::Gnss(_) => MsgKind::NavSatFix,
        FrameData::CameraDetections(_) => MsgKind::Detection2DArray,
        other => {
            return Err(EncodeError(format!(
                "frame kind {} has no log message type",
                other.kind()
            )));
        }
    })
}

/// Writes a sequence of `T` (count, then each element with `write`), naming the element of any
/// error.
fn write_seq<T>(
    w: &mut CdrWriter,
    field: &str,
    items: &[T],
    mut write: impl FnMut(&mut CdrWriter, &T) -> Result<(), EncodeError>,
) -> Result<(), EncodeError> {
    w.seq_len(items.len())?;
    for (i, item) in items.iter().enumerate() {
        write(w, item).map_err(|e| e.within(field, i))?;
    }
    Ok(())
}

/// Encodes one sensor frame as the payload of `kind` (from [`kind_of`]).
pub(crate) fn encode_frame(
    w: &mut CdrWriter,
    kind: MsgKind,
    frame: &SensorFrame,
) -> Result<(), EncodeError> {
    let frame_id = frame.sensor.as_str();
    write_header(w, frame.stamp, frame_id)?;
    match (&frame.data, kind) {
        (FrameData::WheelSpeed(s), MsgKind::WheelSpeed) => {
            w.f64(finite(s.speed_mps, "speed")?);
        }
        (FrameData::Steering(s), MsgKind::SteeringAngle) => {
            w.f64(finite(s.steering_wheel_angle_rad, "steering_wheel_angle")?);
        }
        (FrameData::Imu(imu), MsgKind::Imu) => {
            w.f64_array(&IDENTITY_QUATERNION);
            let mut ocov = [0.0; 9];
            ocov[0] = -1.0; // "no orientation estimate"
            w.f64_array(&ocov);
            let [gx, gy, gz] = imu.gyro_radps;
            w.f64(finite(gx, "angular_velocity.x")?);
            w.f64(finite(gy, "angular_velocity.y")?);
            w.f64(finite(gz, "angular_velocity.z")?);
            w.f64_array(&[0.0; 9]);
            let [ax, ay, az] = imu.accel_mps2;
            w.f64(finite(ax, "linear_acceleration.x")?);
            w.f64(finite(ay, "linear_acceleration.y")?);
            w.f64(finite(az, "linear_acceleration.z")?);
            w.f64_array(&[0.0; 9]);
        }
        (FrameData::SignDetections(dets), MsgKind::SignDetections) => {
            write_seq(w, "detections", dets, write_sign)?;
        }
        (FrameData::RadarPoints(points), MsgKind::RadarScan) => {
            write_seq(w, "returns", points, write_radar_return)?;
        }
        (FrameData::RadarPoints(points), MsgKind::RadarPointArray) => {
            write_seq(w, "points", points, write_radar_point)?;
        }
        (FrameData::RadarObjects(objects), MsgKind::RadarObjects) => {
            write_seq(w, "objects", objects, |w, o| {
                w.u32(o.id);
                write_radar_point(w, &o.point)
                    .map_err(|e| EncodeError(e.0.replacen("field `", "field `point.", 1)))
            })?;
        }
        (FrameData::Gnss(fix), MsgKind::NavSatFix) => {
            w.i8(0); // status.status = STATUS_FIX
            w.u16(1); // status.service = SERVICE_GPS
            let lat = finite(fix.position.lat_rad, "latitude")?;
            let lon = finite(fix.position.lon_rad, "longitude")?;
            w.f64(degrees_round_trip(lat));
            w.f64(degrees_round_trip(lon));
            w.f64(finite(fix.position.height_m, "altitude")?);
            let sigma = finite(fix.horizontal_sigma_m, "horizontal_sigma")?;
            if sigma < 0.0 {
                return Err(EncodeError(format!(
                    "field `horizontal_sigma` is {sigma}; it must not be negative"
                )));
            }
            let var = sigma * sigma;
            let mut cov = [0.0; 9];
            cov[0] = var;
            cov[4] = var;
            cov[8] = 4.0 * var;
            w.f64_array(&cov);
            w.u8(2); // COVARIANCE_TYPE_DIAGONAL_KNOWN
        }
        (FrameData::CameraDetections(dets), MsgKind::Detection2DArray) => {
            write_seq(w, "detections", dets, |w, d| {
                write_detection_2d(w, d, frame.stamp, frame_id)
            })?;
        }
        (data, kind) => {
            return Err(EncodeError(format!(
                "internal: frame kind {} cannot be written as {}",
                data.kind(),
                kind.schema_name()
            )));
        }
    }
    Ok(())
}

/// Encodes a ground-truth state as `nav_msgs/msg/Odometry`.
pub(crate) fn encode_truth(w: &mut CdrWriter, t: &TruthState) -> Result<(), EncodeError> {
    write_header(w, t.stamp, TRUTH_FRAME_ID)?;
    w.string(TRUTH_CHILD_FRAME_ID)?;
    w.f64(finite(t.x_m, "pose.pose.position.x")?);
    w.f64(finite(t.y_m, "pose.pose.position.y")?);
    w.f64(0.0);
    let half = 0.5 * finite(t.yaw_rad, "yaw")?;
    w.f64_array(&[0.0, 0.0, half.sin(), half.cos()]);
    w.f64_array(&[0.0; 36]);
    w.f64(finite(t.speed_mps, "twist.twist.linear.x")?);
    w.f64_array(&[0.0; 2]);
    w.f64_array(&[0.0; 2]);
    w.f64(finite(t.yaw_rate_radps, "twist.twist.angular.z")?);
    w.f64_array(&[0.0; 36]);
    Ok(())
}
