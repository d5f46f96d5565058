//! The active system's simulation: road-side cameras and radars on poles, the RTK rover, the
//! multi-target truth, the calibration sessions.

use infraloc_core::frames::{Enu, Point3};
use infraloc_core::stream::{FrameData, PixelBox};
use infraloc_sim::{
    RoadsideTruth, Scenario, SimOutput, calibration_data, roadside_truth, simulate,
};

/// active-single-lane with perfect detection (Pd 1, no false boxes) on every camera.
fn perfect_detector() -> Scenario {
    let mut base = include_str!("../scenarios/active-base.toml").to_string();
    base = base.replace("detection_probability = 0.95", "detection_probability = 1.0");
    base = base.replace("false_positives_per_frame = 0.05", "false_positives_per_frame = 0.0");
    // Cameras 2-4 use the defaults: give them the same perfect detector.
    base = base.replace(
        "jitter_s = 0.01\ndist",
        "jitter_s = 0.01\ndetection_probability = 1.0\nfalse_positives_per_frame = 0.0\ndist",
    );
    Scenario::from_toml_str(&format!("name = \"perfect\"\n{base}")).unwrap().with_seed(3)
}

fn camera<'a>(truth: &'a [RoadsideTruth], name: &str) -> &'a RoadsideTruth {
    truth.iter().find(|t| matches!(t, RoadsideTruth::Camera { name: n, .. } if n == name)).unwrap()
}

/// The ego vehicle's box at time t projected through the true camera by the core camera model.
fn ego_box(out: &SimOutput, cam: &RoadsideTruth, sc: &Scenario, t: f64) -> Option<PixelBox> {
    let RoadsideTruth::Camera { model, enu_from_optical, .. } = cam else { return None };
    let v = &sc.config().vehicle;
    let st = out.truth_at(infraloc_core::time::Timestamp::from_secs_f64(t))?;
    let (s, c) = st.yaw_rad.sin_cos();
    let (cx, cy) = (st.x_m + v.body_center_x_m * c, st.y_m + v.body_center_x_m * s);
    let mut b = PixelBox {
        u_min: f64::INFINITY,
        v_min: f64::INFINITY,
        u_max: f64::NEG_INFINITY,
        v_max: f64::NEG_INFINITY,
    };
    for (a, w) in [(0.5, 0.5), (0.5, -0.5), (-0.5, 0.5), (-0.5, -0.5)] {
        let (dx, dy) = (a * v.body_length_m, w * v.body_width_m);
        for z in [0.0, v.body_height_m] {
            let p = Point3::<Enu>::new(cx + c * dx - s * dy, cy + s * dx + c * dy, z);
            let uv = model.project(enu_from_optical.inverse() * p).ok()?;
            if !model.contains(uv) {
                return None;
            }
            b.u_min = b.u_min.min(uv.x);
            b.u_max = b.u_max.max(uv.x);
            b.v_min = b.v_min.min(uv.y);
            b.v_max = b.v_max.max(uv.y);
        }
    }
    Some(b)
}

#[test]
fn pole_camera_boxes_reproject_from_truth_within_the_edge_noise() {
    let sc = perfect_detector();
    let out = simulate(&sc);
    let truth = roadside_truth(&sc);
    let cam = camera(&truth, "cam3");
    // The image was taken at its stamp minus the camera clock's offset.
    let pole = sc.config().poles.iter().find(|p| p.id == "rsu3").unwrap();
    let clock_offset = pole.camera.as_ref().unwrap().clock_offset_s;
    assert!(clock_offset != 0.0);
    let (mut n, mut sum, mut sum2) = (0usize, 0.0, 0.0);
    for f in out.frames_of("cam3") {
        let FrameData::CameraDetections(dets) = &f.data else { continue };
        let t = f.stamp.as_secs_f64() - clock_offset;
        // Only frames where the ego vehicle is the only road user in the image, whole.
        let Some(want) = ego_box(&out, cam, &sc, t) else { continue };
        if want.height() < 30.0 {
            continue; // far away: beyond the detector's range or too small
        }
        let cars: Vec<_> = dets.iter().filter(|d| d.class == "car").collect();
        assert_eq!(cars.len(), 1, "t = {t}: {dets:?}");
        let got = cars[0].bbox;
        for e in [
            got.u_min - want.u_min,
            got.v_min - want.v_min,
            got.u_max - want.u_max,
            got.v_max - want.v_max,
        ] {
            n += 1;
            sum += e;
            sum2 += e * e;
        }
    }
    assert!(n > 400, "{n} edges");
    let mean = sum / n as f64;
    let rms = (sum2 / n as f64).sqrt();
    eprintln!("cam3 box edges against the truth: mean {mean:.3} px, rms {rms:.3} px over {n}");
    // 2 px per edge (the scenario's edge_sigma_px).
    assert!(mean.abs() < 0.3 && rms > 1.8 && rms < 2.2, "mean {mean} px, rms {rms} px over {n}");
}

#[test]
fn the_base_station_is_seen_in_every_frame_it_is_in_view() {
    let sc = perfect_detector();
    let out = simulate(&sc);
    let (mut frames, mut seen) = (0, 0);
    for f in out.frames_of("cam1") {
        let FrameData::CameraDetections(dets) = &f.data else { continue };
        let ego = out.truth_at(f.stamp).unwrap();
        // The ego vehicle hides it only while it passes between camera 1 and the base station.
        if (-8.0..30.0).contains(&ego.x_m) {
            continue;
        }
        frames += 1;
        seen += usize::from(dets.iter().any(|d| d.class == "base_station"));
    }
    assert!(frames > 600);
    assert_eq!(seen, frames);
    // It is in the truth as a road user at rest.
    let bs: Vec<_> = out.targets.iter().filter(|t| t.class == "base_station").collect();
    assert!(bs.len() > 100);
    assert!(bs.iter().all(|t| t.vx_mps == 0.0 && t.vy_mps == 0.0 && (t.x_m - 20.0).abs() < 1e-9));
}

#[test]
fn multi_target_truth_has_every_road_user_at_its_rate() {
    let sc = Scenario::embedded("active-traffic").unwrap();
    let out = simulate(&sc);
    let users = 1 + sc.config().traffic.len();
    let steps = out.targets.len() / users;
    assert_eq!(out.targets.len(), steps * users);
    let end = out.info.end.as_secs_f64();
    assert_eq!(steps as u64, (end * 10.0 + 1e-9).floor() as u64 + 1);
    for w in out.targets.windows(2) {
        assert!(
            w[0].stamp < w[1].stamp
                || (w[0].stamp == w[1].stamp && w[0].target_id < w[1].target_id)
        );
    }
    // The ego vehicle's box centre is 0.32 m behind its centre of mass.
    let e = out.targets.iter().find(|t| t.target_id == 0 && t.stamp.as_secs_f64() > 30.0).unwrap();
    let st = out.truth_at(e.stamp).unwrap();
    assert!(((st.x_m - e.x_m) - 0.32 * st.yaw_rad.cos()).abs() < 1e-6);
    // The crossing pedestrian moves across the road at about 1.4 m/s mid-way.
    let crossing = sc
        .config()
        .traffic
        .iter()
        .position(|t| t.lateral_move.is_some() && t.class == "pedestrian")
        .unwrap();
    let p = out
        .targets
        .iter()
        .find(|t| t.target_id == crossing as u64 + 1 && (t.stamp.as_secs_f64() - 25.5).abs() < 1e-6)
        .unwrap();
    assert!(p.vy_mps > 1.5 && p.vx_mps.abs() < 1e-9, "{p:?}");
    // Pedestrians and cyclists are detected by the cameras with their class.
    for class in ["pedestrian", "cyclist", "truck"] {
        let n: usize = out
            .frames
            .iter()
            .filter_map(|f| match &f.data {
                FrameData::CameraDetections(d) => {
                    Some(d.iter().filter(|d| d.class == class).count())
                }
                _ => None,
            })
            .sum();
        assert!(n > 50, "{class}: {n}");
    }
}

#[test]
fn the_rtk_rover_reports_its_antenna_with_centimetre_noise() {
    let out = simulate(&Scenario::embedded("active-single-lane").unwrap());
    let ltp = infraloc_core::geo::LocalTangentPlane::new(out.origin);
    let (mut n, mut e2) = (0.0, 0.0);
    for f in out.frames_of("rtk") {
        let FrameData::Gnss(fix) = &f.data else { panic!("not a fix") };
        let p = ltp.enu_from_geodetic(&fix.position);
        let st = out.truth_at(f.stamp).unwrap();
        // The antenna is 0.5 m behind the centre of mass.
        let (s, c) = st.yaw_rad.sin_cos();
        let (ax, ay) = (st.x_m - 0.5 * c, st.y_m - 0.5 * s);
        e2 += (p.x() - ax).powi(2) + (p.y() - ay).powi(2);
        n += 2.0;
        assert_eq!(fix.horizontal_sigma_m, 0.015);
    }
    let rms = (e2 / n).sqrt();
    assert!(n > 1000.0 && (rms - 0.015).abs() < 0.002, "{rms} m per axis");
}

#[test]
fn control_points_carry_the_configured_errors() {
    let sc = Scenario::embedded("active-single-lane").unwrap();
    let data = calibration_data(&sc).unwrap();
    let truth = roadside_truth(&sc);
    let counts: Vec<usize> = data.cameras.iter().map(|c| c.points.len()).collect();
    assert_eq!(counts, vec![8, 40, 40, 8]);
    for session in &data.cameras {
        let RoadsideTruth::Camera { model, enu_from_optical, .. } = camera(&truth, &session.camera)
        else {
            unreachable!()
        };
        let (mut du, mut dv, mut outliers) = (Vec::new(), Vec::new(), 0);
        for p in &session.points {
            let uv = model
                .project(enu_from_optical.inverse() * Point3::<Enu>::new(p.x, p.y, p.z))
                .unwrap();
            let (a, b) = (p.u - uv.x, p.v - uv.y);
            if a.hypot(b) > 60.0 {
                outliers += 1;
            } else {
                du.push(a);
                dv.push(b);
            }
        }
        eprintln!(
            "{}: {} points, {outliers} outliers, du {:?}, dv {:?}",
            session.camera,
            session.points.len(),
            median(&du),
            median(&dv)
        );
        // The box bottom is the near edge of the box, below (in the image) the antenna's ground
        // point: a systematic positive v offset; across the image u scatters by a few px.
        assert!(median(&dv) > 2.0, "{}: dv {}", session.camera, median(&dv));
        assert!(median(&du).abs() < 15.0, "{}: du {}", session.camera, median(&du));
        let share = outliers as f64 / session.points.len() as f64;
        assert!(share <= 0.5, "{}: {share}", session.camera);
        // The chessboard session: 15 whole views of 54 corners.
        assert_eq!(session.corners.len(), 15 * 54);
    }
    // The radar pairs: within the radar's noise (and the antenna's 0.5 m from the radar target)
    // of the true extrinsics, with a few wrong objects.
    let RoadsideTruth::Radar { px_m, py_m, theta_rad, .. } =
        truth.iter().find(|t| matches!(t, RoadsideTruth::Radar { .. })).unwrap()
    else {
        unreachable!()
    };
    let radar = &data.radars[0];
    assert_eq!(radar.points.len(), 60);
    let (s, c) = theta_rad.sin_cos();
    let mut inl = Vec::new();
    let mut outliers = 0;
    for p in &radar.points {
        let (x, y) =
            (px_m + c * p.radar_x_m - s * p.radar_y_m, py_m + s * p.radar_x_m + c * p.radar_y_m);
        let e = (x - p.x_m).hypot(y - p.y_m);
        if e > 3.0 { outliers += 1 } else { inl.push(e) }
    }
    let rms = (inl.iter().map(|e| e * e).sum::<f64>() / inl.len() as f64).sqrt();
    eprintln!("radar: rms {rms}, outliers {outliers}");
    assert!(rms > 0.2 && rms < 1.5 && outliers <= 10, "rms {rms} m, {outliers} outliers");
    assert!(radar.points.windows(2).all(|w| w[0].t_s <= w[1].t_s));
    assert!(data.rover_track.windows(2).all(|w| w[0].t_s < w[1].t_s));
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

#[test]
fn unknown_active_keys_are_refused() {
    let base = include_str!("../scenarios/active-base.toml");
    for (anchor, bad) in [
        ("id = \"rsu2\"", "id = \"rsu2\"\nbogus_pole = 1"),
        ("name = \"cam2\"", "name = \"cam2\"\nbogus_camera = 1"),
        ("name = \"radar1\"", "name = \"radar1\"\nbogus_radar = 1"),
        ("name = \"rtk\"", "name = \"rtk\"\nbogus_gnss = 1"),
        ("drive_lanes = [1, 2]", "drive_lanes = [1, 2]\nbogus_calibration = 1"),
        ("camera_points = 8", "camera_points = 8\nbogus_pole_calibration = 1"),
        ("class = \"base_station\"", "class = \"base_station\"\nbogus_traffic = 1"),
        ("body_length_m = 4.93", "body_length_m = 4.93\nbogus_body = 1"),
    ] {
        let text = base.replacen(anchor, bad, 1);
        assert_ne!(text, base);
        let key = bad.rsplit('\n').next().unwrap().split(' ').next().unwrap();
        let e = Scenario::from_toml_str(&text).unwrap_err().to_string();
        assert!(e.contains(key), "{key}: {e}");
    }
    // Impossible values name their key.
    for (from, to, key) in [
        ("pitch_deg = 14.0", "pitch_deg = 140.0", "poles[0].camera.pitch_deg"),
        (
            "camera_outlier_fraction = 0.25",
            "camera_outlier_fraction = 1.5",
            "poles[0].calibration.camera_outlier_fraction",
        ),
        ("name = \"cam2\"", "name = \"cam1\"", "cam1"),
        ("drive_lanes = [1, 2]", "drive_lanes = [1, 3]", "calibration.drive_lanes[1]"),
        ("position_sigma_m = 0.015", "position_sigma_m = -1.0", "sensors.gnss.position_sigma_m"),
    ] {
        let text = format!("name = \"x\"\n{}", base.replacen(from, to, 1));
        let e = Scenario::from_toml_str(&text).unwrap_err().to_string();
        assert!(e.contains(key), "{key}: {e}");
    }
}

#[test]
fn unsynchronised_clocks_stamp_off_the_log_clock_and_latency_delays_arrival() {
    let out = simulate(&Scenario::embedded("active-single-lane").unwrap());
    // cam2: first sample at 0.037 s, 15 Hz, clock 35 ms ahead, 80 ms latency + up to 10 ms jitter.
    let mut n = 0;
    for (received, f) in out.logged().filter(|(_, f)| f.sensor.as_str() == "cam2") {
        let k = (f.stamp.as_secs_f64() - 0.037 - 0.035) * 15.0;
        assert!((k - k.round()).abs() < 1e-6, "stamp {}", f.stamp.as_secs_f64());
        let delay = received.secs_since(f.stamp);
        assert!((0.045 - 1e-6..0.055 + 1e-6).contains(&delay), "{delay}");
        n += 1;
    }
    assert!(n > 1000);
    assert!(out.frames.iter().all(|f| f.stamp <= out.info.end));
}

#[test]
fn the_corridor_has_three_packs_of_two_poles_each_seeing_the_ego() {
    let sc = Scenario::embedded("corridor").unwrap();
    assert_eq!(sc.packs(), vec!["mssp1", "mssp2", "mssp3"]);
    for pack in sc.packs() {
        let poles: Vec<_> = sc.config().poles.iter().filter(|p| sc.pack_of(p) == pack).collect();
        assert_eq!(poles.len(), 2, "{pack}");
        assert!(poles[0].radar.is_some(), "{pack}: a radar under its first camera");
    }
    // A scenario without `pack` keys is one pack named after it.
    let one = Scenario::embedded("combined").unwrap();
    assert_eq!(one.packs(), vec!["combined"]);
    // A pack name that is no key-expression chunk is refused, naming the key.
    let text =
        include_str!("../scenarios/corridor.toml").replace("pack = \"mssp2\"", "pack = \"a/b\"");
    let e = Scenario::from_toml_str(&text).unwrap_err().to_string();
    assert!(e.contains("poles[2].pack"), "{e}");
    // Every camera of the corridor sees the ego.
    let out = simulate(&sc.with_seed(1));
    for cam in ["cam1", "cam2", "cam3", "cam4", "cam5", "cam6"] {
        let seen = out.frames.iter().any(|f| {
            f.sensor.as_str() == cam
                && matches!(&f.data, FrameData::CameraDetections(d) if !d.is_empty())
        });
        assert!(seen, "{cam} detects nothing");
    }
}
