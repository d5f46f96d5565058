//! Decoding: CDR payloads of the log's messages back to sensor frames and truth states, every
//! error naming the field and byte offset.

use super::*;

// ---------------------------------------------------------------------------------------------
// Decoding.

fn read_pixel_box(r: &mut CdrReader<'_>) -> Result<PixelBox, CdrError> {
    let [u_min, v_min, u_max, v_max] = r.finite_f64s(["u_min", "v_min", "u_max", "v_max"])?;
    Ok(PixelBox { u_min, v_min, u_max, v_max })
}

fn read_sign(r: &mut CdrReader<'_>) -> Result<SignDetection, CdrError> {
    Ok(SignDetection { code_id: r.string("code_id")?, bbox: read_pixel_box(r)? })
}

fn read_radar_point(r: &mut CdrReader<'_>) -> Result<RadarPoint, CdrError> {
    let [range_m, azimuth_rad, range_rate_mps, snr_db] =
        r.finite_f64s(["range", "azimuth", "range_rate", "snr"])?;
    Ok(RadarPoint { range_m, azimuth_rad, range_rate_mps, snr_db })
}

fn finite_f32(r: &mut CdrReader<'_>, field: &str) -> Result<f64, CdrError> {
    let at = r.position();
    let v = r.f32(field)?;
    if v.is_finite() {
        Ok(f64::from(v))
    } else {
        Err(CdrError {
            offset: at,
            message: format!("field `{field}`: {v} where a finite number is required"),
            non_finite: true,
        })
    }
}

fn read_radar_return(r: &mut CdrReader<'_>) -> Result<RadarPoint, CdrError> {
    let range_m = finite_f32(r, "range")?;
    let azimuth_rad = finite_f32(r, "azimuth")?;
    r.f32("elevation")?;
    let range_rate_mps = finite_f32(r, "doppler_velocity")?;
    let snr_db = finite_f32(r, "amplitude")?;
    Ok(RadarPoint { range_m, azimuth_rad, range_rate_mps, snr_db })
}

fn read_radar_object(r: &mut CdrReader<'_>) -> Result<RadarObject, CdrError> {
    let id = r.u32("id")?;
    let point = read_radar_point(r).map_err(|mut e| {
        e.message = e.message.replacen("field `", "field `point.", 1);
        e
    })?;
    Ok(RadarObject { id, point })
}

fn skip_f64s(r: &mut CdrReader<'_>, n: usize, field: &str) -> Result<(), CdrError> {
    for _ in 0..n {
        r.f64(field)?;
    }
    Ok(())
}

fn bad(r: &CdrReader<'_>, message: String) -> CdrError {
    CdrError { offset: r.position(), message, non_finite: false }
}

/// Minimum CDR sizes of sequence elements, bytes (guards pre-allocation against corrupt counts).
const MIN_SIGN_DETECTION: usize = 4 + 32;
const MIN_RADAR_RETURN: usize = 20;
const MIN_RADAR_POINT: usize = 32;
const MIN_RADAR_OBJECT: usize = 4 + 32;
const MIN_DETECTION_2D: usize = 12 + 4 + 40 + 4;
const MIN_HYPOTHESIS_WITH_POSE: usize = 4 + 8 + 8 * 43;

fn read_detection_2d(r: &mut CdrReader<'_>) -> Result<BoxDetection, CdrError> {
    read_header(r)?;
    let nres = r.seq_len("results", MIN_HYPOTHESIS_WITH_POSE)?;
    let mut best: Option<(String, f64)> = None;
    for j in 0..nres {
        let (class, score) = (|| {
            let class = r.string("hypothesis.class_id")?;
            let score = r.finite_f64("hypothesis.score")?;
            skip_f64s(r, 7 + 36, "pose")?;
            Ok::<_, CdrError>((class, score))
        })()
        .map_err(|e| e.within("results", j))?;
        if best.as_ref().is_none_or(|(_, s)| score > *s) {
            best = Some((class, score));
        }
    }
    let cx = r.finite_f64("bbox.center.position.x")?;
    let cy = r.finite_f64("bbox.center.position.y")?;
    let theta = r.finite_f64("bbox.center.theta")?;
    let sx = r.finite_f64("bbox.size_x")?;
    let sy = r.finite_f64("bbox.size_y")?;
    r.string("id")?;
    let Some((class, score)) = best else {
        return Err(bad(r, "field `results` is empty".into()));
    };
    if theta != 0.0 {
        return Err(bad(
            r,
            format!("field `bbox.center.theta` is {theta}; only axis-aligned boxes are supported"),
        ));
    }
    Ok(BoxDetection {
        class,
        score,
        bbox: PixelBox {
            u_min: cx - 0.5 * sx,
            v_min: cy - 0.5 * sy,
            u_max: cx + 0.5 * sx,
            v_max: cy + 0.5 * sy,
        },
    })
}

/// Reads a sequence of `T`, naming the element of any error.
fn read_seq<T>(
    r: &mut CdrReader<'_>,
    field: &str,
    min_element_size: usize,
    mut read: impl FnMut(&mut CdrReader<'_>) -> Result<T, CdrError>,
) -> Result<Vec<T>, CdrError> {
    let n = r.seq_len(field, min_element_size)?;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        out.push(read(r).map_err(|e| e.within(field, i))?);
    }
    Ok(out)
}

/// Decodes one sensor-log payload of `kind`. The sensor id is the header's `frame_id`.
pub(crate) fn decode_frame(kind: MsgKind, payload: &[u8]) -> Result<SensorFrame, CdrError> {
    let mut r = CdrReader::new(payload)?;
    let (stamp, frame_id) = read_header(&mut r)?;
    let data = match kind {
        MsgKind::WheelSpeed => {
            FrameData::WheelSpeed(WheelSpeed { speed_mps: r.finite_f64("speed")? })
        }
        MsgKind::SteeringAngle => FrameData::Steering(Steering {
            steering_wheel_angle_rad: r.finite_f64("steering_wheel_angle")?,
        }),
        MsgKind::Imu => {
            skip_f64s(&mut r, 4 + 9, "orientation")?;
            let gyro = [
                r.finite_f64("angular_velocity.x")?,
                r.finite_f64("angular_velocity.y")?,
                r.finite_f64("angular_velocity.z")?,
            ];
            skip_f64s(&mut r, 9, "angular_velocity_covariance")?;
            let accel = [
                r.finite_f64("linear_acceleration.x")?,
                r.finite_f64("linear_acceleration.y")?,
                r.finite_f64("linear_acceleration.z")?,
            ];
            skip_f64s(&mut r, 9, "linear_acceleration_covariance")?;
            FrameData::Imu(Imu { accel_mps2: accel, gyro_radps: gyro })
        }
        MsgKind::SignDetections => FrameData::SignDetections(read_seq(
            &mut r,
            "detections",
            MIN_SIGN_DETECTION,
            read_sign,
        )?),
        MsgKind::RadarScan => FrameData::RadarPoints(read_seq(
            &mut r,
            "returns",
            MIN_RADAR_RETURN,
            read_radar_return,
        )?),
        MsgKind::RadarPointArray => {
            FrameData::RadarPoints(read_seq(&mut r, "points", MIN_RADAR_POINT, read_radar_point)?)
        }
        MsgKind::RadarObjects => FrameData::RadarObjects(read_seq(
            &mut r,
            "objects",
            MIN_RADAR_OBJECT,
            read_radar_object,
        )?),
        MsgKind::NavSatFix => {
            r.i8("status.status")?;
            r.u16("status.service")?;
            let lat_deg = r.finite_f64("latitude")?;
            let lon_deg = r.finite_f64("longitude")?;
            let height_m = r.finite_f64("altitude")?;
            let cov: [f64; 9] = r.f64_array("position_covariance")?;
            let at = r.position();
            let cov_type = r.u8("position_covariance_type")?;
            if cov_type == 0 {
                return Err(CdrError {
                    offset: at,
                    message: "field `position_covariance_type`: UNKNOWN; infraloc needs the \
                              horizontal accuracy"
                        .into(),
                    non_finite: false,
                });
            }
            let var = 0.5 * (cov[0] + cov[4]);
            if !(var.is_finite() && var >= 0.0) {
                return Err(bad(
                    &r,
                    format!(
                        "field `position_covariance`: east/north variances {} / {} are not a \
                         finite non-negative number",
                        cov[0], cov[4]
                    ),
                ));
            }
            FrameData::Gnss(GnssFix {
                position: Geodetic {
                    lat_rad: lat_deg.to_radians(),
                    lon_rad: lon_deg.to_radians(),
                    height_m,
                },
                horizontal_sigma_m: var.sqrt(),
            })
        }
        MsgKind::Detection2DArray => FrameData::CameraDetections(read_seq(
            &mut r,
            "detections",
            MIN_DETECTION_2D,
            read_detection_2d,
        )?),
        MsgKind::Odometry => {
            return Err(bad(
                &r,
                "nav_msgs/msg/Odometry is ground truth, not a sensor frame".into(),
            ));
        }
    };
    r.finish()?;
    Ok(SensorFrame { stamp, sensor: SensorId(frame_id), data })
}

/// Decodes a `nav_msgs/msg/Odometry` ground-truth payload.
pub(crate) fn decode_truth(payload: &[u8]) -> Result<TruthState, CdrError> {
    let mut r = CdrReader::new(payload)?;
    let (stamp, _frame) = read_header(&mut r)?;
    r.string("child_frame_id")?;
    let x_m = r.finite_f64("pose.pose.position.x")?;
    let y_m = r.finite_f64("pose.pose.position.y")?;
    r.f64("pose.pose.position.z")?;
    let q: [f64; 4] = r.f64_array("pose.pose.orientation")?;
    if !(q[2].is_finite() && q[3].is_finite()) || (q[2] == 0.0 && q[3] == 0.0) {
        return Err(bad(
            &r,
            format!("field `pose.pose.orientation`: z = {}, w = {} is not a valid yaw", q[2], q[3]),
        ));
    }
    skip_f64s(&mut r, 36, "pose.covariance")?;
    let speed_mps = r.finite_f64("twist.twist.linear.x")?;
    skip_f64s(&mut r, 4, "twist.twist")?;
    let yaw_rate_radps = r.finite_f64("twist.twist.angular.z")?;
    skip_f64s(&mut r, 36, "twist.covariance")?;
    r.finish()?;
    let mut yaw_rad = 2.0 * q[2].atan2(q[3]);
    if yaw_rad <= -std::f64::consts::PI {
        yaw_rad += 2.0 * std::f64::consts::PI;
    } else if yaw_rad > std::f64::consts::PI {
        yaw_rad -= 2.0 * std::f64::consts::PI;
    }
    Ok(TruthState { stamp, x_m, y_m, yaw_rad, speed_mps, yaw_rate_radps })
}
