use super::*;
use crate::config;
use crate::pack::resolved::no_files;
use crate::pack::tests::TEXT;

fn load(text: &str) -> Result<PackConfig, Error> {
    config::load::<PackConfig>(text)
}

/// The key of the config error `text` gives (panics on success or another error kind).
fn key_of(text: &str) -> String {
    match load(text).and_then(|c| c.resolve_inline().map(|_| c)) {
        Err(Error::Config { key, .. }) => key,
        other => panic!("expected a config error, got {other:?}"),
    }
}

#[test]
fn the_shared_text_loads_and_resolves() {
    let cfg = load(TEXT).unwrap();
    assert_eq!(cfg.region, "test track");
    assert!(cfg.file_references().is_empty());
    let pack = cfg.resolve_inline().unwrap();
    assert_eq!(pack.units.len(), 2);
    // The second unit's WGS84 foot is 50 m east and 4.5 m south of the origin.
    let p = pack.units[1].position;
    assert!((p.x() - 50.0).abs() < 0.01 && (p.y() + 4.5).abs() < 0.01, "{p:?}");
    let cam = pack.units[0].camera.as_ref().unwrap();
    assert_eq!(cam.model.distortion.k1, -0.12);
    assert!((cam.enu_from_optical.origin().z() - 5.5).abs() < 1e-12);
    assert_eq!(cam.classes.len(), 2);
    let radar = pack.units[0].radar.as_ref().unwrap();
    assert!((radar.half_fov_rad - 60f64.to_radians()).abs() < 1e-15);
    assert!(pack.units[1].radar.is_none());
    // Defaults of the second camera.
    let c2 = pack.units[1].camera.as_ref().unwrap();
    assert_eq!(
        (c2.border, c2.border_margin_px, c2.border_inflation),
        (BorderPolicy::Inflate, 2.0, 3.0)
    );
    assert_eq!((c2.min_score, c2.road_height_m, c2.contact), (0.0, 0.0, ContactModel::Centre));
}

#[test]
fn every_impossible_value_names_its_key() {
    let cases: &[(&str, &str, &str)] = &[
        ("edge_sigma_px = 2.0", "edge_sigma_px = -2.0", "unit[0].camera.edge_sigma_px"),
        ("fx = 1400.0", "fx = -1400.0", "unit[0].camera.intrinsics.fx"),
        ("cx = 960.0", "cx = 2500.0", "unit[0].camera.intrinsics.cx"),
        ("cy = 540.0", "cy = -1.0", "unit[0].camera.intrinsics.cy"),
        ("width = 1920", "width = 0", "unit[0].camera.intrinsics.width"),
        ("dist = [-0.12", "dist = [nan", "unit[0].camera.intrinsics.dist[0] (k1)"),
        ("0.087155742748", "0.5", "unit[0].camera.pose.rotation"),
        ("camera_centre_m = [0.0", "camera_centre_m = [inf", "unit[0].camera.pose.camera_centre_m"),
        ("fov_deg = 120.0", "fov_deg = 200.0", "unit[0].radar.fov_deg"),
        ("fov_deg = 120.0", "fov_deg = 0.0", "unit[0].radar.fov_deg"),
        ("max_range_m = 80.0", "max_range_m = 0.0", "unit[0].radar.max_range_m"),
        ("range_sigma_m = 0.1", "range_sigma_m = -0.1", "unit[0].radar.range_sigma_m"),
        (
            "range_sigma_per_m = 0.001",
            "range_sigma_per_m = -0.001",
            "unit[0].radar.range_sigma_per_m",
        ),
        ("azimuth_sigma_deg = 1.0", "azimuth_sigma_deg = 0.0", "unit[0].radar.azimuth_sigma_deg"),
        (
            "range_rate_sigma_mps = 0.1",
            "range_rate_sigma_mps = 0.0",
            "unit[0].radar.range_rate_sigma_mps",
        ),
        ("theta_deg = 0.0", "theta_deg = 400.0", "unit[0].radar.theta_deg"),
        ("contact = \"centre\"", "contact = \"calibrated\"", "unit[0].camera.calibration_class"),
        (
            "contact = \"centre\"",
            "contact = \"calibrated\"\ncalibration_class = \"bus\"",
            "unit[0].camera.calibration_class",
        ),
        ("contact = \"centre\"", "calibration_class = \"car\"", "unit[0].camera.calibration_class"),
        ("low_snr_knee_db = 15.0", "low_snr_knee_db = nan", "unit[0].radar.low_snr_knee_db"),
        ("px_m = 0.0", "px_m = nan", "unit[0].radar.px_m"),
        ("border_inflation = 3.0", "border_inflation = 0.5", "unit[0].camera.border_inflation"),
        ("border_margin_px = 2.0", "border_margin_px = -1.0", "unit[0].camera.border_margin_px"),
        ("min_score = 0.3", "min_score = 1.5", "unit[0].camera.min_score"),
        ("road_height_m = 0.0", "road_height_m = nan", "unit[0].camera.road_height_m"),
        ("time_offset_s = 0.0", "time_offset_s = inf", "unit[0].camera.time_offset_s"),
        ("time_offset_s = 0.0", "time_offset_s = 1e12", "unit[0].camera.time_offset_s"),
        ("thesis_sigma_m = 0.5", "thesis_sigma_m = 0.0", "unit[0].camera.thesis_sigma_m"),
        ("\"car\", \"pedestrian\"", "\"car\", \"bus\"", "unit[0].camera.classes"),
        ("classes = [\"car\"]", "classes = []", "unit[1].camera.classes"),
        ("length_m = 4.5", "length_m = -4.5", "objects.car.length_m"),
        ("height_m = 1.5", "height_m = 0.0", "objects.car.height_m"),
        ("length_sigma_m = 0.0", "length_sigma_m = 3.0", "objects.car.length_sigma_m"),
        ("width_sigma_m = 0.0", "width_sigma_m = -0.1", "objects.car.width_sigma_m"),
        ("heading = \"any\"", "heading = \"road\"", "unit[1].camera.road_yaw_deg"),
        (
            "road_heading_sigma_deg = 5.0",
            "road_heading_sigma_deg = 50.0",
            "unit[0].camera.road_heading_sigma_deg",
        ),
        ("lat_deg = 30.6185", "lat_deg = 95.0", "origin.lat_deg"),
        ("lon_deg = -96.3365", "lon_deg = -196.0", "origin.lon_deg"),
        ("lat_deg = 30.61845941", "lat_deg = 100.0", "unit[1].lat_deg"),
        ("position_m = [0.0, -4.5", "position_m = [nan, -4.5", "unit[0].position_m"),
        ("id = \"rsu2_camera\"", "id = \"rsu1_camera\"", "unit[1].camera.id"),
        ("id = \"rsu2_camera\"", "id = \"rsu1_radar\"", "unit[1].camera.id"),
        ("id = \"rsu2\"", "id = \"rsu1\"", "unit[1].id"),
        ("id = \"mssp1\"", "id = \" \"", "id"),
        ("id = \"rsu2\"", "id = \"rsu2\"\nposition_m = [50.0, -4.5, 0.0]", "unit[1].position_m"),
        ("lat_deg = 30.61845941\n", "", "unit[1].position_m"),
        // A camera centre 30 m from its unit: another unit's pose.
        (
            "camera_centre_m = [50.0",
            "camera_centre_m = [80.0",
            "unit[1].camera.pose.camera_centre_m",
        ),
    ];
    for (from, to, key) in cases {
        assert!(TEXT.contains(from), "{from}");
        assert_eq!(&key_of(&TEXT.replacen(from, to, 1)), key, "{from} -> {to}");
    }
}

#[test]
fn intrinsics_and_pose_are_inline_or_a_file_but_not_both_nor_neither() {
    let second_intrinsics = "intrinsics = { fx = 1400.0, fy = 1400.0, cx = 960.0, cy = 540.0, width = 1920, height = 1080 }\npose";
    assert!(TEXT.contains(second_intrinsics));
    let neither = TEXT.replacen(second_intrinsics, "pose", 1);
    assert_eq!(key_of(&neither), "unit[1].camera.intrinsics_file");
    let both = TEXT.replacen(
        second_intrinsics,
        &format!("intrinsics_file = \"c.toml\"\n{second_intrinsics}"),
        1,
    );
    assert_eq!(key_of(&both), "unit[1].camera.intrinsics_file");
    let both_poses = TEXT.replacen(
        "edge_sigma_px = 2.0\nclasses",
        "pose_file = \"p.toml\"\nedge_sigma_px = 2.0\nclasses",
        1,
    );
    assert_eq!(key_of(&both_poses), "unit[1].camera.pose_file");
    // File references load (validation needs no file) but core cannot resolve them.
    let files = neither.replacen(
        "id = \"rsu2_camera\"",
        "id = \"rsu2_camera\"\nintrinsics_file = \"cams/c2.toml\"",
        1,
    );
    let cfg = load(&files).unwrap();
    let refs = cfg.file_references();
    assert_eq!(
        refs,
        vec![FileRef { key: "unit[1].camera.intrinsics_file".into(), path: "cams/c2.toml" }]
    );
    let e = cfg.resolve_inline().unwrap_err();
    assert!(
        matches!(&e, Error::Config { key, message } if key == "unit[1].camera.intrinsics_file" && message.contains("cams/c2.toml")),
        "{e}"
    );
}

#[test]
fn unknown_and_mistyped_keys_are_refused_with_their_line() {
    for (from, to, word) in [
        ("edge_sigma_px = 2.0", "edge_sigma_px = 2.0\ncolour = \"red\"", "colour"),
        ("region = ", "regions = \"x\"\nregion = ", "regions"),
        ("fov_deg = 120.0", "fov_deg = 120.0\nfov_vertical_deg = 10.0", "fov_vertical_deg"),
        ("fx = 1400.0", "fx = 1400.0, k1 = 0.1", "k1"),
        ("width = 1920", "width = -1920", "width"),
        ("border = \"inflate\"", "border = \"clip\"", "clip"),
    ] {
        let e = load(&TEXT.replacen(from, to, 1)).unwrap_err();
        let Error::ConfigParse(msg) = &e else { panic!("{from}: {e:?}") };
        assert!(msg.contains(word) && msg.contains("line"), "{msg}");
    }
}

#[test]
fn a_pack_without_units_is_refused() {
    let mut cfg = load(TEXT).unwrap();
    cfg.unit.clear();
    assert!(matches!(cfg.validate(), Err(Error::Config { key, .. }) if key == "unit"));
}

/// A loader serving files from memory, as the I/O layer does from disk.
struct Memory(BTreeMap<&'static str, &'static str>);

impl PackFiles for Memory {
    type Error = Error;
    fn intrinsics(&mut self, file: &FileRef<'_>) -> Result<CameraIntrinsicsFile, Error> {
        config::load(self.0.get(file.path).ok_or_else(|| no_files(file))?)
    }
    fn pose(&mut self, file: &FileRef<'_>) -> Result<CameraPoseFile, Error> {
        config::load(self.0.get(file.path).ok_or_else(|| no_files(file))?)
    }
    fn radar(&mut self, file: &FileRef<'_>) -> Result<RadarExtrinsicsFile, Error> {
        config::load(self.0.get(file.path).ok_or_else(|| no_files(file))?)
    }
}

/// A radar's `extrinsics_file` (RADAR.toml) gives its pose, its sigmas as the extrinsics'
/// covariance and its time offset (unless the pack sets one); mixing it with inline keys, or
/// giving neither, is an error naming the key.
#[test]
fn a_radar_calibration_file_resolves() {
    let inline = "px_m = 0.0\npy_m = -4.5\ntheta_deg = 0.0\n";
    assert!(TEXT.contains(inline), "the shared pack's radar keys moved");
    let text = TEXT.replacen(inline, "extrinsics_file = \"radar.toml\"\n", 1).replacen(
        "use_range_rate = true\ntime_offset_s = 0.0\n",
        "use_range_rate = true\n",
        1,
    );
    let cfg = load(&text).unwrap();
    assert!(cfg.file_references().iter().any(|f| f.key == "unit[0].radar.extrinsics_file"));
    let mut files = Memory(BTreeMap::from([(
        "radar.toml",
        "px_m = 0.3\npy_m = -4.4\ntheta_deg = 19.5\nsigma_px_m = 0.05\nsigma_py_m = 0.04\n\
         sigma_theta_deg = 0.2\ntime_offset_s = -0.245\n",
    )]));
    let pack = cfg.resolve(&mut files).unwrap();
    let r = pack.units[0].radar.as_ref().unwrap();
    assert!((r.enu_from_radar.rotation().angle() - 19.5f64.to_radians()).abs() < 1e-12);
    let e = r.extrinsics_cov.unwrap();
    assert!(
        (e[(0, 0)] - 0.0025).abs() < 1e-15
            && (e[(2, 2)] - 0.2f64.to_radians().powi(2)).abs() < 1e-15
    );
    assert_eq!(r.time_offset.as_nanos(), -245_000_000);
    // The pack's own offset wins over the file's.
    let own = load(&text.replacen("extrinsics_file", "time_offset_s = 0.01\nextrinsics_file", 1))
        .unwrap();
    assert_eq!(
        own.resolve(&mut files).unwrap().units[0].radar.as_ref().unwrap().time_offset.as_nanos(),
        10_000_000
    );
    // Both, or neither.
    let both = TEXT.replacen(inline, "extrinsics_file = \"radar.toml\"\npx_m = 0.0\n", 1);
    let e = load(&both).unwrap_err();
    assert!(
        matches!(&e, Error::Config { key, .. } if key == "unit[0].radar.extrinsics_file"),
        "{e}"
    );
    let neither = TEXT.replacen(inline, "px_m = 0.0\n", 1);
    let e = load(&neither).unwrap_err();
    assert!(
        matches!(&e, Error::Config { key, .. } if key == "unit[0].radar.extrinsics_file"),
        "{e}"
    );
    // A file that is not there names the key.
    let e = cfg.resolve(&mut Memory(BTreeMap::new())).unwrap_err();
    assert!(
        matches!(&e, Error::Config { key, .. } if key == "unit[0].radar.extrinsics_file"),
        "{e}"
    );
}

#[test]
fn file_references_resolve_through_the_loader() {
    let text = TEXT
        .replacen(
            "intrinsics = { fx = 1400.0, fy = 1400.0, cx = 960.0, cy = 540.0, width = 1920, height = 1080 }\npose = { rotation = [0.087155742748, -0.996194698092, 0.0, -0.172987393925, -0.015134435901, -0.984807753012, 0.981060262190, 0.085831651177, -0.173648177667], camera_centre_m = [50.0, -4.5, 5.5] }",
            "intrinsics_file = \"cam.toml\"\npose_file = \"pose.toml\"",
            1,
        );
    let cfg = load(&text).unwrap();
    assert_eq!(cfg.file_references().len(), 2);
    let mut files = Memory(BTreeMap::from([
        (
            "cam.toml",
            "fx = 1000.0\nfy = 1000.0\ncx = 640.0\ncy = 360.0\nwidth = 1280\nheight = 720\n",
        ),
        (
            "pose.toml",
            "rotation = [0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0]\ncamera_centre_m = [50.0, -4.0, 5.0]\n",
        ),
    ]));
    let pack = cfg.resolve(&mut files).unwrap();
    assert_eq!(pack.units[1].camera.as_ref().unwrap().model.intrinsics.width, 1280);
    assert!(
        (pack.units[1].camera.as_ref().unwrap().enu_from_optical.origin().y() + 4.0).abs() < 1e-12
    );
    // A pose file of another unit is caught at resolution, naming the key.
    files.0.insert("pose.toml", "rotation = [0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0]\ncamera_centre_m = [0.0, -4.0, 5.0]\n");
    let e = cfg.resolve(&mut files).unwrap_err();
    assert!(matches!(&e, Error::Config { key, .. } if key == "unit[1].camera.pose_file"), "{e}");
}

/// A config written back to TOML (as a simulator writing the pack of its scenario would) loads
/// to the same value.
#[test]
fn a_config_round_trips_through_toml() {
    let cfg = load(TEXT).unwrap();
    let text = toml::to_string(&cfg).unwrap();
    assert_eq!(load(&text).unwrap(), cfg);
}
