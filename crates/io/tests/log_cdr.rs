//! CDR encoding against hand-computed bytes, and the embedded schemas checked by parsing them
//! back and decoding the written messages with a schema-driven decoder.

mod log_util;

use infraloc_core::stream::{FrameData, WheelSpeed};
use infraloc_io::log::cdr::{CdrReader, CdrWriter};
use infraloc_io::log::msgdef::{SEPARATOR, Schema, Value};
use infraloc_io::log::{LogMetadata, LogWriteOptions, LogWriter, MsgKind, TruthWriter};
use log_util::*;

#[test]
fn uint8_then_float64_pads_seven_bytes() {
    let mut w = CdrWriter::new();
    w.u8(0x07);
    w.f64(1.5);
    assert_eq!(
        w.as_bytes(),
        [
            0x00, 0x01, 0x00, 0x00, // encapsulation CDR_LE
            0x07, 0, 0, 0, 0, 0, 0, 0, // u8 + 7 bytes padding
            0, 0, 0, 0, 0, 0, 0xF8, 0x3F, // 1.5
        ]
    );
    let bytes = w.into_bytes();
    let mut r = CdrReader::new(&bytes).unwrap();
    assert_eq!(r.u8("a").unwrap(), 7);
    assert_eq!(r.f64("b").unwrap(), 1.5);
    r.finish().unwrap();
}

#[test]
fn alignment_is_relative_to_the_payload_after_the_header() {
    let mut w = CdrWriter::new();
    w.u8(1);
    w.u16(0x0203); // pad 1
    w.u8(4);
    w.u32(0x05060708); // pad 3
    w.i8(-1);
    w.f32(1.0); // pad 3
    w.u64(9); // f32 ends at offset 20 after the header: pad 4
    w.bool(true);
    w.i64(-2); // pad 7
    #[rustfmt::skip]
    let want = [
        0x00, 0x01, 0x00, 0x00,
        0x01, 0x00, 0x03, 0x02,
        0x04, 0x00, 0x00, 0x00, 0x08, 0x07, 0x06, 0x05,
        0xFF, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80, 0x3F,
        0x00, 0x00, 0x00, 0x00,
        0x09, 0, 0, 0, 0, 0, 0, 0,
        0x01, 0, 0, 0, 0, 0, 0, 0,
        0xFE, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF,
    ];
    assert_eq!(w.as_bytes(), want);
    let mut r = CdrReader::new(&want).unwrap();
    assert_eq!(r.u8("").unwrap(), 1);
    assert_eq!(r.u16("").unwrap(), 0x0203);
    assert_eq!(r.u8("").unwrap(), 4);
    assert_eq!(r.u32("").unwrap(), 0x05060708);
    assert_eq!(r.i8("").unwrap(), -1);
    assert_eq!(r.f32("").unwrap(), 1.0);
    assert_eq!(r.u64("").unwrap(), 9);
    assert!(r.bool("").unwrap());
    assert_eq!(r.i64("").unwrap(), -2);
    r.finish().unwrap();
}

#[test]
fn strings_count_the_nul_and_sequences_count_elements() {
    let mut w = CdrWriter::new();
    w.string("ab").unwrap();
    w.string("").unwrap();
    w.seq_len(2).unwrap();
    w.f64(-0.0);
    w.f64(2.0);
    #[rustfmt::skip]
    let want = [
        0x00, 0x01, 0x00, 0x00,
        0x03, 0x00, 0x00, 0x00, b'a', b'b', 0x00, // "ab": length 3 incl. NUL
        0x00,                                     // pad to 4
        0x01, 0x00, 0x00, 0x00, 0x00,             // "": length 1, just the NUL
        0x00, 0x00, 0x00,                         // pad to 4
        0x02, 0x00, 0x00, 0x00,                   // sequence count 2 (offset 16 after header)
        0x00, 0x00, 0x00, 0x00,                   // pad to 8 (offset 20 -> 24)
        0, 0, 0, 0, 0, 0, 0, 0x80,                // -0.0
        0, 0, 0, 0, 0, 0, 0, 0x40,                // 2.0
    ];
    assert_eq!(w.as_bytes(), want);
    let mut r = CdrReader::new(&want).unwrap();
    assert_eq!(r.string("s").unwrap(), "ab");
    assert_eq!(r.string("t").unwrap(), "");
    assert_eq!(r.seq_len("q", 8).unwrap(), 2);
    assert_eq!(r.f64("x").unwrap().to_bits(), (-0.0f64).to_bits());
    assert_eq!(r.f64("y").unwrap(), 2.0);
    r.finish().unwrap();
}

#[test]
fn big_endian_payloads_are_read() {
    let bytes =
        [0x00, 0x00, 0x00, 0x00, 0x01, 0x02, 0x03, 0x04, 0, 0, 0, 0, 0x3F, 0xF8, 0, 0, 0, 0, 0, 0];
    let mut r = CdrReader::new(&bytes).unwrap();
    assert_eq!(r.u32("").unwrap(), 0x01020304);
    assert_eq!(r.f64("").unwrap(), 1.5);
}

#[test]
fn malformed_payloads_are_errors_naming_field_and_offset() {
    // Too short for the header.
    assert!(CdrReader::new(&[0x00, 0x01]).is_err());
    // XCDR2 / unknown encapsulations are refused.
    assert!(CdrReader::new(&[0x00, 0x07, 0, 0]).unwrap_err().message.contains("encapsulation"));
    // A float64 with only 7 bytes left.
    let bytes = [0x00, 0x01, 0x00, 0x00, 1, 2, 3, 4, 5, 6, 7];
    let e = CdrReader::new(&bytes).unwrap().f64("speed").unwrap_err();
    assert!(e.message.contains("speed") && e.message.contains("too short"), "{e}");
    assert_eq!(e.offset, 4);
    // Padding cut off before an aligned float64.
    let bytes = [0x00, 0x01, 0x00, 0x00, 9, 0, 0];
    let mut r = CdrReader::new(&bytes).unwrap();
    r.u8("a").unwrap();
    assert!(r.f64("b").is_err());
    // A string without its NUL, or longer than the payload.
    let bytes = [0x00, 0x01, 0x00, 0x00, 2, 0, 0, 0, b'a', b'b'];
    assert!(CdrReader::new(&bytes).unwrap().string("id").unwrap_err().message.contains("NUL"));
    let bytes = [0x00, 0x01, 0x00, 0x00, 0xFF, 0xFF, 0xFF, 0xFF, b'a', 0];
    assert!(CdrReader::new(&bytes).unwrap().string("id").is_err());
    // Invalid UTF-8.
    let bytes = [0x00, 0x01, 0x00, 0x00, 2, 0, 0, 0, 0xFF, 0];
    assert!(CdrReader::new(&bytes).unwrap().string("id").unwrap_err().message.contains("UTF-8"));
    // A corrupt sequence count cannot make the reader allocate.
    let bytes = [0x00, 0x01, 0x00, 0x00, 0xFF, 0xFF, 0xFF, 0x7F, 0, 0, 0, 0];
    let e = CdrReader::new(&bytes).unwrap().seq_len("returns", 20).unwrap_err();
    assert!(e.message.contains("returns"), "{e}");
    // Non-finite where a finite number is required.
    let mut w = CdrWriter::new();
    w.f64(f64::NAN);
    let bytes = w.into_bytes();
    let e = CdrReader::new(&bytes).unwrap().finite_f64("speed").unwrap_err();
    assert!(e.message.contains("speed") && e.message.contains("NaN"), "{e}");
    // Left-over bytes mean a schema mismatch; up to 3 bytes of end padding are fine.
    let bytes = [0x00, 0x01, 0x00, 0x00, 1, 0, 0, 0];
    let mut r = CdrReader::new(&bytes).unwrap();
    r.u8("a").unwrap();
    r.finish().unwrap();
    let bytes = [0x00, 0x01, 0x00, 0x00, 1, 0, 0, 0, 0];
    let mut r = CdrReader::new(&bytes).unwrap();
    r.u8("a").unwrap();
    assert!(r.finish().is_err());
    // Bools are 0 or 1.
    assert!(CdrReader::new(&[0, 1, 0, 0, 2]).unwrap().bool("b").is_err());
    // The writer refuses NUL inside strings.
    assert!(CdrWriter::new().string("a\0b").is_err());
}

/// The payloads of the messages in a log, in file order, with their channel's schema.
fn messages(path: &std::path::Path) -> Vec<(String, String, String, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let s = m.channel.schema.as_ref().unwrap();
            (
                m.channel.topic.clone(),
                s.name.clone(),
                String::from_utf8(s.data.to_vec()).unwrap(),
                m.data.to_vec(),
            )
        })
        .collect()
}

#[test]
fn wheel_speed_message_bytes_are_as_hand_computed() {
    let file = temp_file("bytes");
    let mut w = LogWriter::create(&file.0, &LogMetadata::new(origin())).unwrap();
    w.write(&frame(1_500_000_000, "can", FrameData::WheelSpeed(WheelSpeed { speed_mps: 2.0 })))
        .unwrap();
    w.write(&frame(7, "imu_1", FrameData::WheelSpeed(WheelSpeed { speed_mps: -1.0 }))).unwrap();
    w.finish().unwrap();
    let msgs = messages(&file.0);
    #[rustfmt::skip]
    let want0 = [
        0x00, 0x01, 0x00, 0x00,
        0x01, 0x00, 0x00, 0x00,             // stamp.sec = 1
        0x00, 0x65, 0xCD, 0x1D,             // stamp.nanosec = 500_000_000
        0x04, 0x00, 0x00, 0x00, b'c', b'a', b'n', 0x00, // frame_id "can"
        0, 0, 0, 0, 0, 0, 0, 0x40,          // speed 2.0 (offset 16: aligned)
    ];
    assert_eq!(msgs[0].0, "/can/wheel_speed");
    assert_eq!(msgs[0].3, want0);
    #[rustfmt::skip]
    let want1 = [
        0x00, 0x01, 0x00, 0x00,
        0x00, 0x00, 0x00, 0x00,             // sec 0
        0x07, 0x00, 0x00, 0x00,             // nanosec 7
        0x06, 0x00, 0x00, 0x00, b'i', b'm', b'u', b'_', b'1', 0x00, // "imu_1"
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // offset 18 -> pad to 24
        0, 0, 0, 0, 0, 0, 0xF0, 0xBF,       // -1.0
    ];
    assert_eq!(msgs[1].0, "/imu_1/wheel_speed");
    assert_eq!(msgs[1].3, want1);
}

#[test]
fn schema_texts_are_well_formed_concatenations() {
    for kind in MsgKind::ALL {
        let text = kind.schema_text();
        let schema = Schema::parse(kind.schema_name(), &text)
            .unwrap_or_else(|e| panic!("{}: {e}", kind.schema_name()));
        // Separators are exactly 80 '=' followed by one `MSG: pkg/Type` line; every dependency
        // appears once; the root is not repeated.
        let lines: Vec<&str> = text.lines().collect();
        let mut deps = Vec::new();
        for (i, l) in lines.iter().enumerate() {
            if l.starts_with('=') {
                assert_eq!(*l, SEPARATOR);
                assert_eq!(l.len(), 80);
                let dep = lines[i + 1].strip_prefix("MSG: ").expect("MSG: line");
                assert_eq!(dep.split('/').count(), 2, "{dep} is pkg/Type");
                deps.push(dep.to_string());
            }
        }
        let mut unique = deps.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), deps.len(), "{}: duplicate dependency", kind.schema_name());
        assert_eq!(schema.defs.len(), deps.len() + 1);
        assert!(!text.starts_with('='));
        // Every message type that has a header starts with std_msgs/Header and defines it.
        assert!(
            text.starts_with("std_msgs/Header header") || text.contains("\nstd_msgs/Header header")
        );
        assert!(deps.contains(&"std_msgs/Header".to_string()));
        assert!(deps.contains(&"builtin_interfaces/Time".to_string()));
    }
}

#[test]
fn layouts_match_the_ros2_definitions() {
    let header = "header:{stamp:{sec:int32,nanosec:uint32},frame_id:string}";
    let layout =
        |k: MsgKind| Schema::parse(k.schema_name(), &k.schema_text()).unwrap().layout().unwrap();
    assert_eq!(layout(MsgKind::WheelSpeed), format!("{{{header},speed:float64}}"));
    assert_eq!(
        layout(MsgKind::SteeringAngle),
        format!("{{{header},steering_wheel_angle:float64}}")
    );
    let q = "{x:float64,y:float64,z:float64,w:float64}";
    let v = "{x:float64,y:float64,z:float64}";
    assert_eq!(
        layout(MsgKind::Imu),
        format!(
            "{{{header},orientation:{q},orientation_covariance:float64[9],angular_velocity:{v},\
             angular_velocity_covariance:float64[9],linear_acceleration:{v},\
             linear_acceleration_covariance:float64[9]}}"
        )
    );
    assert_eq!(
        layout(MsgKind::NavSatFix),
        format!(
            "{{{header},status:{{status:int8,service:uint16}},latitude:float64,longitude:float64,\
             altitude:float64,position_covariance:float64[9],position_covariance_type:uint8}}"
        )
    );
    assert_eq!(
        layout(MsgKind::RadarScan),
        format!(
            "{{{header},returns:{{range:float32,azimuth:float32,elevation:float32,\
             doppler_velocity:float32,amplitude:float32}}[]}}"
        )
    );
    let pose_cov = format!("{{pose:{{position:{v},orientation:{q}}},covariance:float64[36]}}");
    assert_eq!(
        layout(MsgKind::Detection2DArray),
        format!(
            "{{{header},detections:{{{header},results:{{hypothesis:{{class_id:string,score:float64}},\
             pose:{pose_cov}}}[],bbox:{{center:{{position:{{x:float64,y:float64}},theta:float64}},\
             size_x:float64,size_y:float64}},id:string}}[]}}"
        )
    );
    let twist_cov = format!("{{twist:{{linear:{v},angular:{v}}},covariance:float64[36]}}");
    assert_eq!(
        layout(MsgKind::Odometry),
        format!("{{{header},child_frame_id:string,pose:{pose_cov},twist:{twist_cov}}}")
    );
    let rp = "{range:float64,azimuth:float64,range_rate:float64,snr:float64}";
    assert_eq!(layout(MsgKind::RadarPointArray), format!("{{{header},points:{rp}[]}}"));
    assert_eq!(
        layout(MsgKind::RadarObjects),
        format!("{{{header},objects:{{id:uint32,point:{rp}}}[]}}")
    );
    assert_eq!(
        layout(MsgKind::SignDetections),
        format!(
            "{{{header},detections:{{code_id:string,u_min:float64,v_min:float64,u_max:float64,\
             v_max:float64}}[]}}"
        )
    );
}

fn float(v: &Value, path: &str) -> f64 {
    match v.path(path) {
        Some(Value::Float(x)) => *x,
        other => panic!("{path}: {other:?}"),
    }
}

/// Decodes every written message with a decoder driven by the embedded schema text alone: it
/// must consume the payload exactly and find the values where the schema says they are.
#[test]
fn written_messages_decode_with_their_embedded_schema() {
    for lossless in [false, true] {
        let file = temp_file("dyn");
        let opts = LogWriteOptions::default().lossless_radar_points(lossless);
        let mut w = LogWriter::create_with(&file.0, &LogMetadata::new(origin()), &opts).unwrap();
        let frames = every_kind();
        for f in &frames {
            w.write(f).unwrap();
        }
        w.finish().unwrap();
        let msgs = messages(&file.0);
        assert_eq!(msgs.len(), frames.len());
        for ((topic, name, text, payload), f) in msgs.iter().zip(&frames) {
            let schema = Schema::parse(name, text).unwrap();
            let v = schema.decode(payload).unwrap_or_else(|e| panic!("{topic}: {e}"));
            let stamp = f.stamp.as_nanos();
            assert_eq!(
                v.path("header.stamp.sec"),
                Some(&Value::Int(stamp.div_euclid(1_000_000_000)))
            );
            assert_eq!(
                v.path("header.stamp.nanosec"),
                Some(&Value::UInt(stamp.rem_euclid(1_000_000_000) as u64))
            );
            assert_eq!(v.path("header.frame_id"), Some(&Value::String(f.sensor.0.clone())));
            match &f.data {
                FrameData::WheelSpeed(s) => {
                    assert_eq!(float(&v, "speed").to_bits(), s.speed_mps.to_bits())
                }
                FrameData::Steering(s) => {
                    assert_eq!(float(&v, "steering_wheel_angle"), s.steering_wheel_angle_rad)
                }
                FrameData::Imu(imu) => {
                    assert_eq!(float(&v, "angular_velocity.z"), imu.gyro_radps[2]);
                    assert_eq!(float(&v, "linear_acceleration.x"), imu.accel_mps2[0]);
                    assert_eq!(float(&v, "orientation_covariance.0"), -1.0);
                    assert_eq!(float(&v, "orientation.w"), 1.0);
                }
                FrameData::SignDetections(d) => {
                    for (i, d) in d.iter().enumerate() {
                        assert_eq!(
                            v.path(&format!("detections.{i}.code_id")),
                            Some(&Value::String(d.code_id.clone()))
                        );
                        assert_eq!(float(&v, &format!("detections.{i}.v_max")), d.bbox.v_max);
                    }
                }
                FrameData::RadarPoints(p) => {
                    let (field, range, amp) = if lossless {
                        ("points", "range", "snr")
                    } else {
                        ("returns", "range", "amplitude")
                    };
                    assert_eq!(
                        name.as_str(),
                        if lossless {
                            "infraloc_msgs/msg/RadarPointArray"
                        } else {
                            "radar_msgs/msg/RadarScan"
                        }
                    );
                    for (i, p) in p.iter().enumerate() {
                        assert_eq!(float(&v, &format!("{field}.{i}.{range}")), p.range_m);
                        assert_eq!(float(&v, &format!("{field}.{i}.{amp}")), p.snr_db);
                        if !lossless {
                            assert_eq!(
                                float(&v, &format!("{field}.{i}.doppler_velocity")),
                                p.range_rate_mps
                            );
                            assert_eq!(float(&v, &format!("{field}.{i}.elevation")), 0.0);
                        }
                    }
                }
                FrameData::RadarObjects(o) => {
                    for (i, o) in o.iter().enumerate() {
                        assert_eq!(
                            v.path(&format!("objects.{i}.id")),
                            Some(&Value::UInt(o.id.into()))
                        );
                        assert_eq!(
                            float(&v, &format!("objects.{i}.point.range_rate")),
                            o.point.range_rate_mps
                        );
                    }
                }
                FrameData::Gnss(g) => {
                    assert!(
                        (float(&v, "latitude") - g.position.lat_rad.to_degrees()).abs() < 1e-12
                    );
                    assert!(
                        (float(&v, "longitude") - g.position.lon_rad.to_degrees()).abs() < 1e-12
                    );
                    assert_eq!(float(&v, "altitude"), g.position.height_m);
                    assert_eq!(float(&v, "position_covariance.0"), g.horizontal_sigma_m.powi(2));
                    assert_eq!(float(&v, "position_covariance.4"), g.horizontal_sigma_m.powi(2));
                    assert_eq!(v.path("position_covariance_type"), Some(&Value::UInt(2)));
                    assert_eq!(v.path("status.status"), Some(&Value::Int(0)));
                    assert_eq!(v.path("status.service"), Some(&Value::UInt(1)));
                }
                FrameData::CameraDetections(d) => {
                    for (i, d) in d.iter().enumerate() {
                        let p = format!("detections.{i}");
                        assert_eq!(
                            v.path(&format!("{p}.results.0.hypothesis.class_id")),
                            Some(&Value::String(d.class.clone()))
                        );
                        assert_eq!(float(&v, &format!("{p}.results.0.hypothesis.score")), d.score);
                        assert_eq!(
                            float(&v, &format!("{p}.bbox.center.position.x")),
                            d.bbox.center().0
                        );
                        assert_eq!(
                            float(&v, &format!("{p}.bbox.center.position.y")),
                            d.bbox.center().1
                        );
                        assert_eq!(float(&v, &format!("{p}.bbox.size_x")), d.bbox.width());
                        assert_eq!(float(&v, &format!("{p}.bbox.size_y")), d.bbox.height());
                        assert_eq!(float(&v, &format!("{p}.bbox.center.theta")), 0.0);
                        assert_eq!(
                            v.path(&format!("{p}.header.frame_id")),
                            Some(&Value::String(f.sensor.0.clone()))
                        );
                        assert_eq!(v.path(&format!("{p}.id")), Some(&Value::String(String::new())));
                    }
                }
                other => panic!("unexpected {other:?}"),
            }
        }
    }

    // Ground truth.
    let file = temp_file("dyn_truth");
    let mut w = TruthWriter::create(&file.0, &LogMetadata::new(origin())).unwrap();
    let s = truth(123);
    w.write(&s).unwrap();
    w.finish().unwrap();
    let msgs = messages(&file.0);
    let (topic, name, text, payload) = &msgs[0];
    assert_eq!((topic.as_str(), name.as_str()), ("/truth/odometry", "nav_msgs/msg/Odometry"));
    let v = Schema::parse(name, text).unwrap().decode(payload).unwrap();
    assert_eq!(v.path("header.frame_id"), Some(&Value::String("enu".into())));
    assert_eq!(v.path("child_frame_id"), Some(&Value::String("cog".into())));
    assert_eq!(float(&v, "pose.pose.position.x"), s.x_m);
    assert_eq!(float(&v, "pose.pose.position.y"), s.y_m);
    assert_eq!(float(&v, "pose.pose.orientation.z"), (0.5 * s.yaw_rad).sin());
    assert_eq!(float(&v, "pose.pose.orientation.w"), (0.5 * s.yaw_rad).cos());
    assert_eq!(float(&v, "twist.twist.linear.x"), s.speed_mps);
    assert_eq!(float(&v, "twist.twist.angular.z"), s.yaw_rate_radps);
}

#[test]
fn infraloc_msgs_files_are_the_embedded_roots() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../msgs/infraloc_msgs");
    for (kind, file) in [
        (MsgKind::WheelSpeed, "WheelSpeed.msg"),
        (MsgKind::SteeringAngle, "SteeringAngle.msg"),
        (MsgKind::SignDetections, "SignDetectionArray.msg"),
        (MsgKind::RadarPointArray, "RadarPointArray.msg"),
        (MsgKind::RadarObjects, "RadarObjectArray.msg"),
    ] {
        let text = std::fs::read_to_string(dir.join("msg").join(file)).unwrap();
        assert!(kind.schema_text().starts_with(&text), "{file}");
    }
    let cmake = std::fs::read_to_string(dir.join("CMakeLists.txt")).unwrap();
    for entry in std::fs::read_dir(dir.join("msg")).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        assert!(cmake.contains(&format!("\"msg/{name}\"")), "{name} missing from CMakeLists.txt");
    }
    let xml = std::fs::read_to_string(dir.join("package.xml")).unwrap();
    assert!(
        xml.contains("<name>infraloc_msgs</name>") && xml.contains("rosidl_interface_packages")
    );
}
