//! The sensor-frame encoding of live mode: one [`SensorFrame`] per Zenoh sample on
//! `infraloc/<region>/sensors/<sensor_id>` (see [`crate::keyexpr`]).
//!
//! A small, versioned, little-endian binary layout (every field fixed-size or length-prefixed):
//!
//! | Field | Type |
//! |---|---|
//! | magic | the 4 bytes `ILSF` |
//! | version | `u16` ([`FRAME_VERSION`]) |
//! | kind | `u8` (the table below) |
//! | stamp | `i64`, ns (sample time) |
//! | sensor id | string |
//! | payload | by kind |
//!
//! A string is a `u32` byte count then UTF-8; a sequence is a `u32` count then its items; an
//! `f64` is IEEE 754. Payloads (SI units, the sensor's own frame, as [`infraloc_core::stream`]):
//!
//! | kind | payload |
//! |---|---|
//! | 1 wheel speed | `speed_mps` |
//! | 2 steering | `steering_wheel_angle_rad` |
//! | 3 IMU | `accel_mps2[3]`, `gyro_radps[3]` |
//! | 4 sign detections | seq of (code id string, `u_min v_min u_max v_max`) |
//! | 5 radar points | seq of (`range_m azimuth_rad range_rate_mps snr_db`) |
//! | 6 radar objects | seq of (`u32` id, the four point fields) |
//! | 7 GNSS fix | `lat_rad lon_rad height_m horizontal_sigma_m` |
//! | 8 camera detections | seq of (class string, score, the four box edges) |
//! | 9 road tracks | seq of (`u64` id, class string, `u8` status 0 tentative 1 confirmed 2 coasting, `x y vx vy`, the 4x4 covariance row-major, `u8` 1 + string if an announced id else 0) |
//!
//! Decoding refuses a wrong magic, an unknown version or kind, a truncated or overlong message
//! and any non-finite number (as the log reader drops such frames), naming the field.

use infraloc_core::frames::{Point2, Vector2F};
use infraloc_core::geo::Geodetic;
use infraloc_core::linalg::Matrix;
use infraloc_core::stream::{
    BoxDetection, FrameData, GnssFix, Imu, PixelBox, RadarObject, RadarPoint, RoadTrack,
    SensorFrame, SensorId, SignDetection, Steering, TrackStatus, WheelSpeed,
};
use infraloc_core::time::Timestamp;

/// The first bytes of every encoded frame.
pub const FRAME_MAGIC: [u8; 4] = *b"ILSF";
/// The version of the layout this module writes and reads.
pub const FRAME_VERSION: u16 = 1;

const KIND_WHEEL_SPEED: u8 = 1;
const KIND_STEERING: u8 = 2;
const KIND_IMU: u8 = 3;
const KIND_SIGNS: u8 = 4;
const KIND_RADAR_POINTS: u8 = 5;
const KIND_RADAR_OBJECTS: u8 = 6;
const KIND_GNSS: u8 = 7;
const KIND_CAMERA: u8 = 8;
const KIND_ROAD_TRACKS: u8 = 9;

/// A frame that cannot be encoded or decoded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("sensor frame: {field}: {message}")]
pub struct CodecError {
    /// The field at fault (`magic`, `version`, `points[3].range_m`, ...).
    pub field: String,
    /// What is wrong.
    pub message: String,
}

fn err(field: impl Into<String>, message: impl Into<String>) -> CodecError {
    CodecError { field: field.into(), message: message.into() }
}

/// Encodes one frame.
pub fn encode(frame: &SensorFrame) -> Result<Vec<u8>, CodecError> {
    let mut w = Vec::with_capacity(64);
    w.extend_from_slice(&FRAME_MAGIC);
    w.extend_from_slice(&FRAME_VERSION.to_le_bytes());
    let kind = match &frame.data {
        FrameData::WheelSpeed(_) => KIND_WHEEL_SPEED,
        FrameData::Steering(_) => KIND_STEERING,
        FrameData::Imu(_) => KIND_IMU,
        FrameData::SignDetections(_) => KIND_SIGNS,
        FrameData::RadarPoints(_) => KIND_RADAR_POINTS,
        FrameData::RadarObjects(_) => KIND_RADAR_OBJECTS,
        FrameData::Gnss(_) => KIND_GNSS,
        FrameData::CameraDetections(_) => KIND_CAMERA,
        FrameData::RoadTracks(_) => KIND_ROAD_TRACKS,
        other => return Err(err("kind", format!("`{}` has no live encoding", other.kind()))),
    };
    w.push(kind);
    w.extend_from_slice(&frame.stamp.as_nanos().to_le_bytes());
    string(&mut w, frame.sensor.as_str())?;
    let f = |w: &mut Vec<u8>, v: f64| w.extend_from_slice(&v.to_le_bytes());
    let bbox = |w: &mut Vec<u8>, b: &PixelBox| {
        for v in [b.u_min, b.v_min, b.u_max, b.v_max] {
            f(w, v);
        }
    };
    let point = |w: &mut Vec<u8>, p: &RadarPoint| {
        for v in [p.range_m, p.azimuth_rad, p.range_rate_mps, p.snr_db] {
            f(w, v);
        }
    };
    match &frame.data {
        FrameData::WheelSpeed(s) => f(&mut w, s.speed_mps),
        FrameData::Steering(s) => f(&mut w, s.steering_wheel_angle_rad),
        FrameData::Imu(i) => {
            for v in i.accel_mps2.iter().chain(&i.gyro_radps) {
                f(&mut w, *v);
            }
        }
        FrameData::SignDetections(ds) => {
            seq_len(&mut w, ds.len())?;
            for d in ds {
                string(&mut w, &d.code_id)?;
                bbox(&mut w, &d.bbox);
            }
        }
        FrameData::RadarPoints(ps) => {
            seq_len(&mut w, ps.len())?;
            for p in ps {
                point(&mut w, p);
            }
        }
        FrameData::RadarObjects(os) => {
            seq_len(&mut w, os.len())?;
            for o in os {
                w.extend_from_slice(&o.id.to_le_bytes());
                point(&mut w, &o.point);
            }
        }
        FrameData::Gnss(g) => {
            let p = &g.position;
            for v in [p.lat_rad, p.lon_rad, p.height_m, g.horizontal_sigma_m] {
                f(&mut w, v);
            }
        }
        FrameData::CameraDetections(ds) => {
            seq_len(&mut w, ds.len())?;
            for d in ds {
                string(&mut w, &d.class)?;
                f(&mut w, d.score);
                bbox(&mut w, &d.bbox);
            }
        }
        FrameData::RoadTracks(ts) => {
            seq_len(&mut w, ts.len())?;
            for t in ts {
                w.extend_from_slice(&t.track_id.to_le_bytes());
                string(&mut w, &t.class)?;
                w.push(match t.status {
                    TrackStatus::Tentative => 0,
                    TrackStatus::Confirmed => 1,
                    TrackStatus::Coasting => 2,
                });
                for v in [t.position.x(), t.position.y(), t.velocity.x(), t.velocity.y()] {
                    f(&mut w, v);
                }
                for i in 0..4 {
                    for j in 0..4 {
                        f(&mut w, t.cov[(i, j)]);
                    }
                }
                match &t.announced_id {
                    Some(id) => {
                        w.push(1);
                        string(&mut w, id)?;
                    }
                    None => w.push(0),
                }
            }
        }
        _ => unreachable!("kinds without an encoding returned above"),
    }
    Ok(w)
}

fn string(w: &mut Vec<u8>, s: &str) -> Result<(), CodecError> {
    let n = u32::try_from(s.len()).map_err(|_| err("string", "longer than 4 GiB"))?;
    w.extend_from_slice(&n.to_le_bytes());
    w.extend_from_slice(s.as_bytes());
    Ok(())
}

fn seq_len(w: &mut Vec<u8>, n: usize) -> Result<(), CodecError> {
    let n = u32::try_from(n).map_err(|_| err("sequence", "more than 2^32 items"))?;
    w.extend_from_slice(&n.to_le_bytes());
    Ok(())
}

/// Reads the layout back, checking every bound.
struct Reader<'a> {
    b: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, field: &str) -> Result<&'a [u8], CodecError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.b.len());
        let Some(end) = end else {
            return Err(err(field, "truncated message"));
        };
        let s = &self.b[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn array<const N: usize>(&mut self, field: &str) -> Result<[u8; N], CodecError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N, field)?);
        Ok(a)
    }
    fn u8(&mut self, field: &str) -> Result<u8, CodecError> {
        Ok(self.array::<1>(field)?[0])
    }
    fn u32(&mut self, field: &str) -> Result<u32, CodecError> {
        Ok(u32::from_le_bytes(self.array(field)?))
    }
    fn f64(&mut self, field: &str) -> Result<f64, CodecError> {
        let v = f64::from_le_bytes(self.array(field)?);
        if !v.is_finite() {
            return Err(err(field, format!("not a finite number: {v}")));
        }
        Ok(v)
    }
    fn f64s<const N: usize>(
        &mut self,
        prefix: &str,
        names: [&str; N],
    ) -> Result<[f64; N], CodecError> {
        let mut out = [0.0; N];
        for (o, n) in out.iter_mut().zip(names) {
            *o = self.f64(&format!("{prefix}{n}"))?;
        }
        Ok(out)
    }
    fn string(&mut self, field: &str) -> Result<String, CodecError> {
        let n = self.u32(field)? as usize;
        let bytes = self.take(n, field)?;
        String::from_utf8(bytes.to_vec()).map_err(|_| err(field, "not UTF-8"))
    }
    /// A sequence count, refused if its items could not fit in what is left.
    fn seq(&mut self, field: &str, min_item_len: usize) -> Result<usize, CodecError> {
        let n = self.u32(field)? as usize;
        if n.saturating_mul(min_item_len) > self.b.len() - self.pos {
            return Err(err(field, format!("{n} items cannot fit in the message")));
        }
        Ok(n)
    }
    fn bbox(&mut self, p: &str) -> Result<PixelBox, CodecError> {
        let [u_min, v_min, u_max, v_max] = self.f64s(p, ["u_min", "v_min", "u_max", "v_max"])?;
        Ok(PixelBox { u_min, v_min, u_max, v_max })
    }
    fn point(&mut self, p: &str) -> Result<RadarPoint, CodecError> {
        let [range_m, azimuth_rad, range_rate_mps, snr_db] =
            self.f64s(p, ["range_m", "azimuth_rad", "range_rate_mps", "snr_db"])?;
        Ok(RadarPoint { range_m, azimuth_rad, range_rate_mps, snr_db })
    }
}

const F64: usize = 8;
const STR_MIN: usize = 4;

/// Decodes one frame.
pub fn decode(bytes: &[u8]) -> Result<SensorFrame, CodecError> {
    let mut r = Reader { b: bytes, pos: 0 };
    if r.array::<4>("magic")? != FRAME_MAGIC {
        return Err(err("magic", "not an infraloc sensor frame"));
    }
    let version = u16::from_le_bytes(r.array("version")?);
    if version != FRAME_VERSION {
        return Err(err("version", format!("{version} (this build reads {FRAME_VERSION})")));
    }
    let kind = r.u8("kind")?;
    let stamp = Timestamp::from_nanos(i64::from_le_bytes(r.array("stamp")?));
    let sensor = SensorId::new(r.string("sensor")?);
    let data = match kind {
        KIND_WHEEL_SPEED => FrameData::WheelSpeed(WheelSpeed { speed_mps: r.f64("speed_mps")? }),
        KIND_STEERING => FrameData::Steering(Steering {
            steering_wheel_angle_rad: r.f64("steering_wheel_angle_rad")?,
        }),
        KIND_IMU => {
            let accel_mps2 = r.f64s("accel_mps2.", ["x", "y", "z"])?;
            let gyro_radps = r.f64s("gyro_radps.", ["x", "y", "z"])?;
            FrameData::Imu(Imu { accel_mps2, gyro_radps })
        }
        KIND_SIGNS => {
            let n = r.seq("detections", STR_MIN + 4 * F64)?;
            let mut v = Vec::with_capacity(n);
            for i in 0..n {
                let code_id = r.string(&format!("detections[{i}].code_id"))?;
                let bbox = r.bbox(&format!("detections[{i}]."))?;
                v.push(SignDetection { code_id, bbox });
            }
            FrameData::SignDetections(v)
        }
        KIND_RADAR_POINTS => {
            let n = r.seq("points", 4 * F64)?;
            let mut v = Vec::with_capacity(n);
            for i in 0..n {
                v.push(r.point(&format!("points[{i}]."))?);
            }
            FrameData::RadarPoints(v)
        }
        KIND_RADAR_OBJECTS => {
            let n = r.seq("objects", 4 + 4 * F64)?;
            let mut v = Vec::with_capacity(n);
            for i in 0..n {
                let id = r.u32(&format!("objects[{i}].id"))?;
                let point = r.point(&format!("objects[{i}]."))?;
                v.push(RadarObject { id, point });
            }
            FrameData::RadarObjects(v)
        }
        KIND_GNSS => {
            let [lat_rad, lon_rad, height_m, sigma] =
                r.f64s("", ["lat_rad", "lon_rad", "height_m", "horizontal_sigma_m"])?;
            let lat_ok = lat_rad.abs() <= std::f64::consts::FRAC_PI_2;
            let lon_ok = lon_rad.abs() <= std::f64::consts::PI;
            if !lat_ok || !lon_ok {
                return Err(err("lat_rad / lon_rad", "outside the WGS84 ranges"));
            }
            let position = Geodetic { lat_rad, lon_rad, height_m };
            FrameData::Gnss(GnssFix { position, horizontal_sigma_m: sigma })
        }
        KIND_CAMERA => {
            let n = r.seq("detections", STR_MIN + 5 * F64)?;
            let mut v = Vec::with_capacity(n);
            for i in 0..n {
                let class = r.string(&format!("detections[{i}].class"))?;
                let score = r.f64(&format!("detections[{i}].score"))?;
                let bbox = r.bbox(&format!("detections[{i}]."))?;
                v.push(BoxDetection { class, score, bbox });
            }
            FrameData::CameraDetections(v)
        }
        KIND_ROAD_TRACKS => {
            let n = r.seq("tracks", 8 + STR_MIN + 1 + 20 * F64 + 1)?;
            let mut v = Vec::with_capacity(n);
            for i in 0..n {
                let p = format!("tracks[{i}].");
                let track_id = u64::from_le_bytes(r.array(&format!("{p}track_id"))?);
                let class = r.string(&format!("{p}class"))?;
                let status = match r.u8(&format!("{p}status"))? {
                    0 => TrackStatus::Tentative,
                    1 => TrackStatus::Confirmed,
                    2 => TrackStatus::Coasting,
                    s => return Err(err(format!("{p}status"), format!("unknown status {s}"))),
                };
                let [x, y, vx, vy] = r.f64s(&p, ["x", "y", "vx", "vy"])?;
                let mut cov = Matrix::<4, 4>::zeros();
                for i in 0..4 {
                    for j in 0..4 {
                        cov[(i, j)] = r.f64(&format!("{p}cov[{i}][{j}]"))?;
                    }
                }
                let announced_id = match r.u8(&format!("{p}announced"))? {
                    0 => None,
                    1 => Some(r.string(&format!("{p}announced_id"))?),
                    a => return Err(err(format!("{p}announced"), format!("{a} is not 0 or 1"))),
                };
                v.push(RoadTrack {
                    track_id,
                    class,
                    status,
                    position: Point2::new(x, y),
                    velocity: Vector2F::new(vx, vy),
                    cov,
                    announced_id,
                });
            }
            FrameData::RoadTracks(v)
        }
        k => return Err(err("kind", format!("unknown kind {k}"))),
    };
    if r.pos != bytes.len() {
        return Err(err("payload", format!("{} bytes after the frame", bytes.len() - r.pos)));
    }
    Ok(SensorFrame { stamp, sensor, data })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames() -> Vec<SensorFrame> {
        let bbox = PixelBox { u_min: 1.0, v_min: 2.0, u_max: 30.5, v_max: 40.25 };
        let point =
            RadarPoint { range_m: 12.5, azimuth_rad: -0.1, range_rate_mps: -4.0, snr_db: 20.0 };
        let mut cov = Matrix::<4, 4>::identity();
        cov[(0, 1)] = 0.25;
        cov[(1, 0)] = 0.25;
        let data = vec![
            FrameData::WheelSpeed(WheelSpeed { speed_mps: 4.47 }),
            FrameData::Steering(Steering { steering_wheel_angle_rad: -0.3 }),
            FrameData::Imu(Imu { accel_mps2: [0.1, 0.2, 9.8], gyro_radps: [0.0, 0.01, -0.02] }),
            FrameData::SignDetections(vec![SignDetection { code_id: "5c01".into(), bbox }]),
            FrameData::RadarPoints(vec![point, point]),
            FrameData::RadarObjects(vec![RadarObject { id: 4, point }]),
            FrameData::Gnss(GnssFix {
                position: Geodetic::from_degrees(30.6, -96.4, 53.0).unwrap(),
                horizontal_sigma_m: 0.015,
            }),
            FrameData::CameraDetections(vec![BoxDetection {
                class: "car".into(),
                score: 0.9,
                bbox,
            }]),
            FrameData::RoadTracks(vec![RoadTrack {
                track_id: 3,
                class: "car".into(),
                status: TrackStatus::Coasting,
                position: Point2::new(10.0, -1.5),
                velocity: Vector2F::new(4.4, 0.1),
                cov,
                announced_id: Some("ego".into()),
            }]),
            FrameData::RadarPoints(vec![]),
        ];
        data.into_iter()
            .enumerate()
            .map(|(i, data)| SensorFrame {
                stamp: Timestamp::from_nanos(1_000_000_007 * i as i64 - 5),
                sensor: SensorId::new(format!("s{i}")),
                data,
            })
            .collect()
    }

    #[test]
    fn every_kind_round_trips_exactly() {
        for f in frames() {
            let b = encode(&f).unwrap();
            assert_eq!(decode(&b).unwrap(), f, "{}", f.data.kind());
        }
    }

    #[test]
    fn damaged_messages_are_refused_naming_the_field() {
        let f = &frames()[4];
        let b = encode(f).unwrap();
        // Every truncation is an error, never a panic or a shorter frame.
        for n in 0..b.len() {
            assert!(decode(&b[..n]).is_err(), "truncated at {n}");
        }
        let mut extra = b.clone();
        extra.push(0);
        assert!(decode(&extra).unwrap_err().field.contains("payload"));
        let mut magic = b.clone();
        magic[0] = b'X';
        assert_eq!(decode(&magic).unwrap_err().field, "magic");
        let mut version = b.clone();
        version[4] = 9;
        assert_eq!(decode(&version).unwrap_err().field, "version");
        let mut kind = b.clone();
        kind[6] = 99;
        assert_eq!(decode(&kind).unwrap_err().field, "kind");
        // A NaN range in the second point.
        let mut nan = f.clone();
        if let FrameData::RadarPoints(p) = &mut nan.data {
            p[1].range_m = f64::NAN;
        }
        let e = decode(&encode(&nan).unwrap()).unwrap_err();
        assert_eq!(e.field, "points[1].range_m");
        // A count that cannot fit is refused before allocating.
        let mut huge =
            encode(&SensorFrame { data: FrameData::RadarPoints(vec![]), ..f.clone() }).unwrap();
        let n = huge.len();
        huge[n - 4..].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode(&huge).unwrap_err().message.contains("cannot fit"));
    }

    proptest::proptest! {
        #[test]
        fn garbage_never_panics(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..256)) {
            let _ = decode(&bytes);
        }

        #[test]
        fn any_radar_frame_round_trips(
            stamp in proptest::num::i64::ANY,
            pts in proptest::collection::vec((0.0..300.0f64, -3.0..3.0f64, -50.0..50.0f64, -10.0..60.0f64), 0..20),
        ) {
            let f = SensorFrame {
                stamp: Timestamp::from_nanos(stamp),
                sensor: SensorId::new("radar"),
                data: FrameData::RadarPoints(pts.into_iter().map(|(r, a, d, s)| RadarPoint {
                    range_m: r, azimuth_rad: a, range_rate_mps: d, snr_db: s,
                }).collect()),
            };
            proptest::prop_assert_eq!(decode(&encode(&f).unwrap()).unwrap(), f);
        }
    }
}
