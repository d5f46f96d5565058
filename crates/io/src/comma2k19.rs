//! Loader of a [comma2k19](https://github.com/commaai/comma2k19) segment folder: a real drive's
//! CAN, IMU and u-blox GNSS as [`SensorFrame`]s, and its fused reference pose as
//! [`TruthState`]s in a local ENU frame.
//!
//! A segment folder holds `.npy` arrays without extension (read with [`crate::npy`]):
//!
//! | file | becomes |
//! |---|---|
//! | `global_pose/frame_{times,positions,velocities,orientations}` | [`Comma2k19Segment::reference`] |
//! | `processed_log/CAN/speed/{t,value}` | [`FrameData::WheelSpeed`] (m/s) |
//! | `processed_log/CAN/steering_angle/{t,value}` | [`FrameData::Steering`] (degrees -> radians) |
//! | `processed_log/IMU/{gyro,accelerometer}/{t,value}` | [`FrameData::Imu`] |
//! | `processed_log/IMU/gyro_bias/{t,value}` | [`Comma2k19Segment::gyro_bias_radps`] |
//! | `processed_log/GNSS/live_gnss_ublox/{t,value}` | [`FrameData::Gnss`], kept apart in [`Comma2k19Segment::gnss`] |
//!
//! Conventions (docs/design.md 2):
//! - **Time**: every `t` (and `frame_times`) is the device's boot time in seconds; all frames
//!   and reference states are stamped with it, in ns ([`Timestamp::from_secs_f64`]). The
//!   loader checks that the reference pose spans the sensor data (one clock); on the shipped
//!   segment the CAN speed also lines up with the reference speed to within 0.05 s.
//! - **Frame**: ENU about the first reference position ([`Comma2k19Segment::origin`]). The
//!   reference positions are those of the comma device; they are taken as the vehicle's
//!   reference point (the "centre of mass" of [`TruthState`]).
//! - **Yaw** of the reference: the direction of the horizontal ENU velocity (CCW from East);
//!   below [`MIN_SPEED_FOR_VELOCITY_YAW_MPS`] the device's forward axis from the orientation
//!   quaternion is used instead. The quaternion's yaw is also kept
//!   ([`Comma2k19Segment::device_yaw_rad`]); on the shipped segment it differs from the
//!   velocity's by 0.5-1.4 degrees (the device's mounting yaw on the windscreen).
//!   **Speed**: the horizontal ENU speed. **Yaw rate**: central difference of the unwrapped
//!   yaw (one-sided at the ends).
//! - **Steering**: the CAN steering-wheel angle is in degrees, left (CCW) positive — the same
//!   sign as ours (on the shipped segment it correlates positively with the reference yaw
//!   rate) — and is converted to radians.
//! - **IMU**: the files' axes are [forward, right, down]; the ISO 8855 body frame is x forward,
//!   y left, z up, so y and z are negated (for gyro and accelerometer). `gyro` is comma's
//!   calibrated rate (`gyro_bias` already removed).
//! - **GNSS**: `value` rows are [lat deg, lon deg, speed m/s, UTC ms, altitude m, bearing deg];
//!   the fix is stamped with its log time `t` (on the shipped segment the fixes are logged
//!   about 0.1 s after the epoch they describe). Rows without a valid position are skipped
//!   (counted in [`Comma2k19Segment::gnss_invalid`]). The processed log carries no accuracy
//!   figure; [`UBLOX_HORIZONTAL_SIGMA_M`] is used.
//!
//! Non-finite values in the time arrays or the reference pose are errors; non-finite sensor
//! values are passed through (the estimators count and drop them).
//!
//! ```
//! use infraloc_io::comma2k19::load_segment;
//! let dir = concat!(
//!     env!("CARGO_MANIFEST_DIR"),
//!     "/../../tests/data/comma2k19/b0c9d2329ad1606b_2018-08-02--08-34-47_seg40"
//! );
//! let seg = load_segment(dir)?;
//! assert_eq!(seg.reference.len(), 1200); // 60 s at 20 Hz
//! assert_eq!(seg.sensor_frames().len(), 2 * 4974 + 6256); // CAN speed + steering, IMU
//! assert_eq!(seg.gnss.len(), 579);
//! // A missing folder is an error naming the file it looked for.
//! let err = load_segment("/nonexistent").unwrap_err();
//! assert!(err.to_string().contains("frame_times"));
//! # Ok::<(), infraloc_io::IoError>(())
//! ```

use std::path::{Path, PathBuf};

use infraloc_core::angle::wrap_angle;
use infraloc_core::geo::{Ecef, Geodetic, LocalTangentPlane};
use infraloc_core::stream::{
    FrameData, GnssFix, Imu, SensorFrame, SensorId, Steering, TruthState, WheelSpeed,
};
use infraloc_core::time::Timestamp;
use nalgebra::Vector3;

use crate::error::IoError;
use crate::npy::read_npy_f64;

/// Sensor id of the CAN frames (speed and steering).
pub const CAN_SENSOR: &str = "can";
/// Sensor id of the IMU frames.
pub const IMU_SENSOR: &str = "imu";
/// Sensor id of the u-blox fixes.
pub const GNSS_SENSOR: &str = "gnss_ublox";

/// 1-sigma horizontal accuracy given to the u-blox fixes, m: the processed log has no accuracy
/// field; this is the u-blox M8 datasheet's 2.5 m CEP (GPS only, open sky), used as a nominal
/// figure.
pub const UBLOX_HORIZONTAL_SIGMA_M: f64 = 2.5;

/// Below this horizontal speed the reference yaw comes from the orientation quaternion, m/s.
pub const MIN_SPEED_FOR_VELOCITY_YAW_MPS: f64 = 1.0;

/// How far (s) the sensor data may extend beyond the reference pose's time span before the
/// loader decides the files are not on one clock.
pub const CLOCK_TOLERANCE_S: f64 = 1.0;

/// One loaded segment.
#[derive(Debug, Clone, PartialEq)]
pub struct Comma2k19Segment {
    /// The folder it was read from.
    pub dir: PathBuf,
    /// WGS84 position of the first reference pose: the origin of the ENU frame.
    pub origin: Geodetic,
    /// The fused reference pose, ENU about [`Self::origin`], in time order (evaluation and
    /// synthetic sensors only — never an estimator's input).
    pub reference: Vec<TruthState>,
    /// Yaw of the device's forward axis (from the orientation quaternion), rad CCW from East,
    /// parallel to [`Self::reference`].
    pub device_yaw_rad: Vec<f64>,
    /// CAN speed and steering frames, in time order.
    pub can: Vec<SensorFrame>,
    /// IMU frames (ISO 8855 body axes), in time order.
    pub imu: Vec<SensorFrame>,
    /// The car's own u-blox fixes, in time order (kept apart: estimators run GPS-denied).
    pub gnss: Vec<SensorFrame>,
    /// u-blox rows skipped for want of a valid position (non-finite or out-of-range latitude,
    /// longitude or altitude).
    pub gnss_invalid: usize,
    /// The gyro bias comma's calibration removed from `gyro`, ISO 8855 body axes, rad/s (its
    /// mean over the segment).
    pub gyro_bias_radps: [f64; 3],
}

impl Comma2k19Segment {
    /// The tangent plane of [`Self::reference`].
    pub fn tangent_plane(&self) -> LocalTangentPlane {
        LocalTangentPlane::new(self.origin)
    }

    /// The CAN and IMU frames merged in stamp order (ties: CAN first), without the GNSS fixes.
    pub fn sensor_frames(&self) -> Vec<SensorFrame> {
        let mut all: Vec<SensorFrame> = self.can.iter().chain(&self.imu).cloned().collect();
        all.sort_by_key(|f| f.stamp); // stable: CAN before IMU at equal stamps
        all
    }
}

fn bad(path: &Path, message: impl Into<String>) -> IoError {
    IoError::Npy { path: path.to_path_buf(), message: message.into() }
}

/// A 1-D `<f8` array (an `(n, 1)` array is accepted as 1-D).
fn read_1d(path: &Path) -> Result<Vec<f64>, IoError> {
    let (shape, v) = read_npy_f64(path)?;
    match shape[..] {
        [_] | [_, 1] => Ok(v),
        _ => Err(bad(path, format!("expected a 1-D array, found shape {shape:?}"))),
    }
}

/// A 2-D `<f8` array with `cols` columns, as rows.
fn read_rows<const C: usize>(path: &Path) -> Result<Vec<[f64; C]>, IoError> {
    let (shape, v) = read_npy_f64(path)?;
    match shape[..] {
        [_, c] if c == C => Ok(v
            .chunks_exact(C)
            .map(|r| {
                let mut a = [0.0; C];
                a.copy_from_slice(r);
                a
            })
            .collect()),
        _ => Err(bad(path, format!("expected shape (n, {C}), found {shape:?}"))),
    }
}

/// A time array: finite and non-decreasing.
fn read_times(path: &Path) -> Result<Vec<f64>, IoError> {
    let t = read_1d(path)?;
    if let Some(i) = t.iter().position(|x| !x.is_finite()) {
        return Err(bad(path, format!("time [{i}] is {}", t[i])));
    }
    if let Some(i) = t.windows(2).position(|w| w[1] < w[0]) {
        return Err(bad(
            path,
            format!("times go backwards at [{}]: {} after {}", i + 1, t[i + 1], t[i]),
        ));
    }
    Ok(t)
}

fn same_len(path: &Path, what: &str, n: usize, t_path: &Path, nt: usize) -> Result<(), IoError> {
    if n == nt {
        Ok(())
    } else {
        Err(bad(path, format!("{n} {what} but {} holds {nt} times", t_path.display())))
    }
}

/// A `{t, value}` log directory: times and 1-D values.
fn read_log_1d(dir: &Path) -> Result<(Vec<f64>, Vec<f64>), IoError> {
    let (tp, vp) = (dir.join("t"), dir.join("value"));
    let t = read_times(&tp)?;
    let v = read_1d(&vp)?;
    same_len(&vp, "values", v.len(), &tp, t.len())?;
    Ok((t, v))
}

/// A `{t, value}` log directory: times and rows of `C` values.
fn read_log_rows<const C: usize>(dir: &Path) -> Result<(Vec<f64>, Vec<[f64; C]>), IoError> {
    let (tp, vp) = (dir.join("t"), dir.join("value"));
    let t = read_times(&tp)?;
    let v = read_rows::<C>(&vp)?;
    same_len(&vp, "rows", v.len(), &tp, t.len())?;
    Ok((t, v))
}

/// Rotates a device-frame vector by a Hamilton quaternion `[w, x, y, z]` (device -> ECEF).
fn quat_rotate(q: [f64; 4], v: [f64; 3]) -> Vector3<f64> {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let [w, x, y, z] = q.map(|c| c / n);
    let r = [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ];
    Vector3::from_fn(|i, _| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

/// The reference pose as loaded.
struct Reference {
    origin: Geodetic,
    states: Vec<TruthState>,
    device_yaw: Vec<f64>,
    /// `frame_times`, for messages.
    times_path: PathBuf,
    /// First and last time, s.
    span: (f64, f64),
}

/// Loads the reference pose of `dir/global_pose`.
fn load_reference(dir: &Path) -> Result<Reference, IoError> {
    let g = dir.join("global_pose");
    let tp = g.join("frame_times");
    let t = read_times(&tp)?;
    let pp = g.join("frame_positions");
    let pos = read_rows::<3>(&pp)?;
    let vp = g.join("frame_velocities");
    let vel = read_rows::<3>(&vp)?;
    let qp = g.join("frame_orientations");
    let quat = read_rows::<4>(&qp)?;
    same_len(&pp, "positions", pos.len(), &tp, t.len())?;
    same_len(&vp, "velocities", vel.len(), &tp, t.len())?;
    same_len(&qp, "orientations", quat.len(), &tp, t.len())?;
    if t.len() < 2 {
        return Err(bad(&tp, format!("{} reference poses: at least 2 are needed", t.len())));
    }
    for (path, rows) in [(&pp, &pos), (&vp, &vel)] {
        if let Some(i) = rows.iter().position(|r| !r.iter().all(|x| x.is_finite())) {
            return Err(bad(path, format!("row [{i}] is not finite: {:?}", rows[i])));
        }
    }
    if let Some(i) = quat.iter().position(|q| {
        let n2: f64 = q.iter().map(|c| c * c).sum();
        !(n2.is_finite() && n2 > 0.25)
    }) {
        return Err(bad(&qp, format!("row [{i}] is not a unit quaternion: {:?}", quat[i])));
    }
    let o = Vector3::new(pos[0][0], pos[0][1], pos[0][2]);
    let origin = Ecef(o).to_geodetic();
    let ltp = LocalTangentPlane::new(origin);
    // ENU direction of an ECEF vector: rotate it about the origin.
    let enu_dir = |v: Vector3<f64>| ltp.enu_from_ecef(&Ecef(o + v)).coords;
    let mut yaw = Vec::with_capacity(t.len());
    let mut device_yaw = Vec::with_capacity(t.len());
    let mut xy = Vec::with_capacity(t.len());
    let mut speed = Vec::with_capacity(t.len());
    for i in 0..t.len() {
        let p = ltp.enu_from_ecef(&Ecef(Vector3::new(pos[i][0], pos[i][1], pos[i][2])));
        xy.push((p.x(), p.y()));
        let v = enu_dir(Vector3::new(vel[i][0], vel[i][1], vel[i][2]));
        let fwd = enu_dir(quat_rotate(quat[i], [1.0, 0.0, 0.0]));
        let dev = fwd.y.atan2(fwd.x);
        device_yaw.push(dev);
        let s = v.x.hypot(v.y);
        speed.push(s);
        yaw.push(if s >= MIN_SPEED_FOR_VELOCITY_YAW_MPS { v.y.atan2(v.x) } else { dev });
    }
    // Unwrap, then differentiate (central differences, one-sided at the ends).
    let mut unwrapped = yaw.clone();
    for i in 1..unwrapped.len() {
        unwrapped[i] = unwrapped[i - 1] + wrap_angle(yaw[i] - yaw[i - 1]);
    }
    let n = t.len();
    let rate = |a: usize, b: usize| {
        let dt = t[b] - t[a];
        if dt > 0.0 { (unwrapped[b] - unwrapped[a]) / dt } else { 0.0 }
    };
    let reference = (0..n)
        .map(|i| TruthState {
            stamp: Timestamp::from_secs_f64(t[i]),
            x_m: xy[i].0,
            y_m: xy[i].1,
            yaw_rad: wrap_angle(yaw[i]),
            speed_mps: speed[i],
            yaw_rate_radps: rate(i.saturating_sub(1), (i + 1).min(n - 1)),
        })
        .collect();
    Ok(Reference { origin, states: reference, device_yaw, times_path: tp, span: (t[0], t[n - 1]) })
}

/// Checks that a sensor's time span lies within the reference's (one clock).
fn check_clock(
    t_path: &Path,
    t: &[f64],
    pose_path: &Path,
    span: (f64, f64),
) -> Result<(), IoError> {
    let (Some(&a), Some(&b)) = (t.first(), t.last()) else { return Ok(()) };
    if a < span.0 - CLOCK_TOLERANCE_S || b > span.1 + CLOCK_TOLERANCE_S {
        return Err(bad(
            t_path,
            format!(
                "times span [{a:.3}, {b:.3}] s but {} spans [{:.3}, {:.3}] s: the files are not \
                 on one clock",
                pose_path.display(),
                span.0,
                span.1
            ),
        ));
    }
    Ok(())
}

/// Loads a comma2k19 segment folder (the folder holding `global_pose/` and `processed_log/`).
///
/// Errors name the offending file: [`IoError::Io`] for a missing or unreadable file,
/// [`IoError::Npy`] for a malformed or truncated array, a wrong shape, mismatched lengths,
/// times going backwards, non-finite reference values, or sensor times outside the reference's
/// span.
pub fn load_segment(dir: impl AsRef<Path>) -> Result<Comma2k19Segment, IoError> {
    let dir = dir.as_ref();
    let Reference { origin, states: reference, device_yaw: device_yaw_rad, times_path, span } =
        load_reference(dir)?;
    let pose_t = times_path;
    let log = dir.join("processed_log");
    let can_id = SensorId::new(CAN_SENSOR);
    let imu_id = SensorId::new(IMU_SENSOR);

    let speed_dir = log.join("CAN").join("speed");
    let (ts, speed) = read_log_1d(&speed_dir)?;
    check_clock(&speed_dir.join("t"), &ts, &pose_t, span)?;
    let steer_dir = log.join("CAN").join("steering_angle");
    let (tst, steer) = read_log_1d(&steer_dir)?;
    check_clock(&steer_dir.join("t"), &tst, &pose_t, span)?;
    let mut can: Vec<SensorFrame> = ts
        .iter()
        .zip(&speed)
        .map(|(&t, &v)| SensorFrame {
            stamp: Timestamp::from_secs_f64(t),
            sensor: can_id.clone(),
            data: FrameData::WheelSpeed(WheelSpeed { speed_mps: v }),
        })
        .chain(tst.iter().zip(&steer).map(|(&t, &deg)| SensorFrame {
            stamp: Timestamp::from_secs_f64(t),
            sensor: can_id.clone(),
            data: FrameData::Steering(Steering { steering_wheel_angle_rad: deg.to_radians() }),
        }))
        .collect();
    can.sort_by_key(|f| f.stamp);

    let imu_dir = log.join("IMU");
    let (tg, gyro) = read_log_rows::<3>(&imu_dir.join("gyro"))?;
    let (ta, accel) = read_log_rows::<3>(&imu_dir.join("accelerometer"))?;
    check_clock(&imu_dir.join("gyro").join("t"), &tg, &pose_t, span)?;
    if ta != tg {
        return Err(bad(
            &imu_dir.join("accelerometer").join("t"),
            format!("the accelerometer times differ from {}", imu_dir.join("gyro/t").display()),
        ));
    }
    // [forward, right, down] -> ISO 8855 [forward, left, up].
    let iso = |v: [f64; 3]| [v[0], -v[1], -v[2]];
    let imu = tg
        .iter()
        .zip(gyro.iter().zip(&accel))
        .map(|(&t, (g, a))| SensorFrame {
            stamp: Timestamp::from_secs_f64(t),
            sensor: imu_id.clone(),
            data: FrameData::Imu(Imu { accel_mps2: iso(*a), gyro_radps: iso(*g) }),
        })
        .collect();
    let (_, bias) = read_log_rows::<3>(&imu_dir.join("gyro_bias"))?;
    let mut gyro_bias_radps = [0.0; 3];
    for b in &bias {
        let b = iso(*b);
        for k in 0..3 {
            gyro_bias_radps[k] += b[k] / bias.len() as f64;
        }
    }

    let gnss_dir = log.join("GNSS").join("live_gnss_ublox");
    let (tn, fixes) = read_log_rows::<6>(&gnss_dir)?;
    check_clock(&gnss_dir.join("t"), &tn, &pose_t, span)?;
    let gnss_id = SensorId::new(GNSS_SENSOR);
    let mut gnss = Vec::with_capacity(fixes.len());
    let mut gnss_invalid = 0;
    for (&t, r) in tn.iter().zip(&fixes) {
        // A row without a valid position (no fix: NaN or out-of-range coordinates) is skipped.
        let Ok(position) = Geodetic::from_degrees(r[0], r[1], r[4]) else {
            gnss_invalid += 1;
            continue;
        };
        gnss.push(SensorFrame {
            stamp: Timestamp::from_secs_f64(t),
            sensor: gnss_id.clone(),
            data: FrameData::Gnss(GnssFix {
                position,
                horizontal_sigma_m: UBLOX_HORIZONTAL_SIGMA_M,
            }),
        });
    }

    Ok(Comma2k19Segment {
        dir: dir.to_path_buf(),
        origin,
        reference,
        device_yaw_rad,
        can,
        imu,
        gnss,
        gnss_invalid,
        gyro_bias_radps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternion_rotation() {
        // Identity.
        let v = quat_rotate([1.0, 0.0, 0.0, 0.0], [1.0, 2.0, 3.0]);
        assert!((v - Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-12);
        // 90 degrees about z: x -> y (and a non-unit quaternion is normalised).
        let h = std::f64::consts::FRAC_1_SQRT_2 * 2.0;
        let v = quat_rotate([h, 0.0, 0.0, h], [1.0, 0.0, 0.0]);
        assert!((v - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
    }
}
