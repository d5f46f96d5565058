//! The pack config an integrator writes for a simulated scenario's poles (`MSSP.toml`): what
//! `infraloc simulate` writes beside the log and what [`super::run_active`] resolves in memory.
//! Datasheet and site-plan figures only; the simulator's as-built mounts and noise are not in it.

/// Datasheet figures the pack config states for the road-side sensors (never the simulator's
/// own noise): a YOLO-class detector's box-edge noise, px, and its score threshold.
pub(crate) const DATASHEET_EDGE_SIGMA_PX: f64 = 2.0;
const DETECTOR_MIN_SCORE: f64 = 0.3;
/// TI AWR1843 floors (docs/design.md 5): range m, azimuth degrees, range rate m/s.
const DATASHEET_RADAR_SIGMAS: (f64, f64, f64) = (0.10, 1.0, 0.10);
/// The cuboids of the object classes the cameras keep, as an integrator writes them (typical
/// sizes, not the simulator's boxes): class, length, width, height, length and width spread (m),
/// heading prior (`"road"`: along the road, `"any"`).
const CLASSES: [(&str, [f64; 5], &str); 5] = [
    ("car", [4.5, 1.8, 1.5, 0.4, 0.1], "road"),
    ("truck", [10.0, 2.5, 3.5, 2.0, 0.1], "road"),
    ("pedestrian", [0.5, 0.5, 1.7, 0.0, 0.0], "any"),
    ("cyclist", [1.8, 0.6, 1.7, 0.0, 0.0], "road"),
    ("base_station", [0.4, 0.4, 1.8, 0.0, 0.0], "any"),
];

/// How far the as-built camera centre may be from the site plan's, 1 sigma per axis (x, y, z),
/// m: the pole's foot surveyed with the RTK rover (about 2 cm, docs/design.md 5), the
/// camera's arm and mounting height from the installation drawing, built centimetres off it
/// (docs/design.md 6); 0.1 m per axis allows for a pole out of plumb and a bracket not drawn
/// (assumed).
pub const SITE_PLAN_CENTRE_SIGMA_M: [f64; 3] = [0.1, 0.1, 0.1];

/// The class of the drive-through's calibration vehicle (the rover: a car).
const CALIBRATION_CLASS: &str = "car";

/// Where the pack config of [`mssp_text`] finds a camera's intrinsics (`calibrate intrinsics
/// --out`), relative to the pack file.
pub fn intrinsics_file(calib_rel: &str, camera: &str) -> String {
    format!("{calib_rel}/{camera}.toml")
}

/// Where the pack config of [`mssp_text`] finds a camera's pose (`calibrate camera --out`),
/// relative to the pack file.
pub fn pose_file(calib_rel: &str, camera: &str) -> String {
    format!("{calib_rel}/pose_{camera}.toml")
}

/// Where the pack config of [`mssp_text`] finds a radar's extrinsics (`calibrate radar --out`),
/// relative to its directory.
pub fn radar_file(calib_rel: &str, radar: &str) -> String {
    format!("{calib_rel}/radar_{radar}.toml")
}

/// The pack config (MSSP.toml, the schema of `examples/config/mssp.toml`) an integrator writes
/// for `scenario`'s poles: the WGS84 origin, each unit at its pole's foot from the site plan,
/// each camera's intrinsics and pose as the files the calibration commands write from
/// `LOG.calib/` (`<calib>/<camera>.toml` from `calibrate intrinsics --out`,
/// `<calib>/pose_<camera>.toml` from `calibrate camera --out`, with `contact = "calibrated"`: the
/// poses come from the ego's box bottoms), each radar's extrinsics from
/// `<calib>/radar_<radar>.toml` (`calibrate radar --out`), and datasheet noise figures. The simulator's as-built mounts and noise
/// are not in it.
pub fn mssp_text(scenario: &infraloc_sim::Scenario, calib_rel: &str) -> String {
    mssp_text_of(
        scenario,
        calib_rel,
        &SiteSensors { calibrated: &|_| true, contact_corrected: &|_| false, pack: None },
    )
}

/// [`mssp_text`] of one pack of a corridor (`LOG.<pack>.mssp.toml`): the units of the poles
/// whose `pack` is `pack`, under that id.
pub fn pack_mssp_text(scenario: &infraloc_sim::Scenario, calib_rel: &str, pack: &str) -> String {
    mssp_text_of(
        scenario,
        calib_rel,
        &SiteSensors { calibrated: &|_| true, contact_corrected: &|_| false, pack: Some(pack) },
    )
}

/// Which sensors the pack config of [`mssp_text_of`] lists, and how their poses were made.
pub struct SiteSensors<'a> {
    /// Whether a sensor (camera or radar name) was calibrated: the others are left out.
    pub calibrated: &'a dyn Fn(&str) -> bool,
    /// Whether a camera's pose was fitted to box-bottom corrected control points
    /// ([`super::calibrate::contact_corrected`]): its camera gets `contact = "centre"` (the
    /// pose is the camera's own), the others `contact = "calibrated"` (the pose maps the
    /// calibration car's box bottom to its antenna).
    pub contact_corrected: &'a dyn Fn(&str) -> bool,
    /// Only the poles of this pack, and its id (`None`: every pole, under the scenario's name).
    pub pack: Option<&'a str>,
}

/// The calibration vehicle of `camera`'s drive-through as the integrator states it: the
/// rover's datasheet cuboid (the scenario's vehicle body), heading along the road at the pole.
pub fn calibration_vehicle(
    scenario: &infraloc_sim::Scenario,
    camera: &str,
) -> Option<super::calibrate::CalibrationVehicle> {
    let pole = scenario
        .config()
        .poles
        .iter()
        .find(|p| p.camera.as_ref().is_some_and(|c| c.name == camera))?;
    // The rover is the integrator's own car: its datasheet dimensions, not a class's typical
    // ones (a car 0.4 m longer than the class puts every control point 0.2 m off along the
    // line of sight, which a pose with a known centre absorbs as pitch).
    let v = &scenario.config().vehicle;
    let (_, road_yaw_rad) = infraloc_sim::road_at(scenario)(pole.s_m, pole.offset_m);
    Some(super::calibrate::CalibrationVehicle {
        size_m: (v.body_length_m, v.body_width_m, v.body_height_m),
        road_yaw_rad,
    })
}

/// The site plan's centre of `camera` (its pole's foot on the road's plane, the nominal mount
/// turned by the pole's yaw) with [`SITE_PLAN_CENTRE_SIGMA_M`]: the prior of its calibration
/// ([`infraloc_core::calib::pnp::PnpConfig::centre_prior`]). `None` for an unknown camera.
pub fn planned_centre(
    scenario: &infraloc_sim::Scenario,
    camera: &str,
) -> Option<infraloc_core::calib::pnp::CentrePrior> {
    let pole = scenario
        .config()
        .poles
        .iter()
        .find(|p| p.camera.as_ref().is_some_and(|c| c.name == camera))?;
    let mount = pole.camera.as_ref()?.mount;
    let ([x, y], _) = infraloc_sim::road_at(scenario)(pole.s_m, pole.offset_m);
    let (s, c) = pole.yaw_deg.to_radians().sin_cos();
    Some(infraloc_core::calib::pnp::CentrePrior {
        centre_m: [x + c * mount.x_m - s * mount.y_m, y + s * mount.x_m + c * mount.y_m, mount.z_m],
        sigma_m: SITE_PLAN_CENTRE_SIGMA_M,
    })
}

/// [`mssp_text`] for the sensors of `sensors`: what an integrator writes when a sensor could not
/// be calibrated (a pole without its camera keeps its radar; a pole left with neither is left
/// out).
pub fn mssp_text_of(
    scenario: &infraloc_sim::Scenario,
    calib_rel: &str,
    sensors: &SiteSensors<'_>,
) -> String {
    let calibrated = sensors.calibrated;
    let cfg = scenario.config();
    let o = &cfg.origin;
    let mut t = Vec::new();
    t.push(format!(
        "# Pack config of scenario `{}` written by `infraloc simulate`: what an",
        cfg.name
    ));
    t.push(
        "# integrator writes from the datasheets and the site plan. Camera intrinsics and poses"
            .into(),
    );
    t.push(format!(
        "# are the files `infraloc calibrate intrinsics|camera --out` write from {calib_rel}/;"
    ));
    t.push(
        "# the radars' are the files `infraloc calibrate radar --out` writes (from radar_<radar>.csv)."
            .into(),
    );
    t.push(format!("id = {:?}", sensors.pack.unwrap_or(&cfg.name)));
    t.push(format!("region = {:?}", format!("simulated: {}", cfg.description)));
    t.push(String::new());
    t.push("[origin]".into());
    t.push(format!("lat_deg = {:?}", o.lat_deg));
    t.push(format!("lon_deg = {:?}", o.lon_deg));
    t.push(format!("height_m = {:?}", o.height_m));
    for (class, [l, w, h, sl, sw], heading) in CLASSES {
        t.push(format!("[objects.{class}]"));
        t.push(format!("length_m = {l:?}"));
        t.push(format!("width_m = {w:?}"));
        t.push(format!("height_m = {h:?}"));
        t.push(format!("length_sigma_m = {sl:?}"));
        t.push(format!("width_sigma_m = {sw:?}"));
        t.push(format!("heading = {heading:?}"));
    }
    let classes: Vec<String> = CLASSES.iter().map(|(c, _, _)| format!("{c:?}")).collect();
    let road = infraloc_sim::road_at(scenario);
    for p in &cfg.poles {
        if sensors.pack.is_some_and(|k| scenario.pack_of(p) != k) {
            continue;
        }
        let camera = p.camera.as_ref().filter(|c| calibrated(&c.name));
        let radar = p.radar.as_ref().filter(|r| calibrated(&r.name));
        if camera.is_none() && radar.is_none() {
            continue;
        }
        let ([x, y], road_yaw) = road(p.s_m, p.offset_m);
        t.push(String::new());
        t.push("[[unit]]".into());
        t.push(format!("id = {:?}", p.id));
        t.push(format!("position_m = [{x:?}, {y:?}, 0.0]"));
        if let Some(c) = camera {
            t.push("[unit.camera]".into());
            t.push(format!("id = {:?}", c.name));
            t.push(format!("intrinsics_file = {:?}", intrinsics_file(calib_rel, &c.name)));
            t.push(format!("pose_file = {:?}", pose_file(calib_rel, &c.name)));
            t.push(format!("edge_sigma_px = {DATASHEET_EDGE_SIGMA_PX:?}"));
            t.push(format!("classes = [{}]", classes.join(", ")));
            t.push(format!("min_score = {DETECTOR_MIN_SCORE:?}"));
            t.push(format!("road_yaw_deg = {:?}", road_yaw.to_degrees()));
            if (sensors.contact_corrected)(&c.name) {
                // The pose is the camera's own: the contact model places every object.
                t.push("contact = \"centre\"".into());
            } else {
                // The pose comes from the drive-through's box bottoms paired with the ego's
                // RTK.
                t.push("contact = \"calibrated\"".into());
                t.push(format!("calibration_class = {CALIBRATION_CLASS:?}"));
            }
        }
        if let Some(r) = radar {
            let (rs, az, rr) = DATASHEET_RADAR_SIGMAS;
            t.push("[unit.radar]".into());
            t.push(format!("id = {:?}", r.name));
            t.push(format!("extrinsics_file = {:?}", radar_file(calib_rel, &r.name)));
            t.push(format!("fov_deg = {:?}", r.hfov_deg));
            t.push(format!("max_range_m = {:?}", r.max_range_m));
            t.push(format!("range_sigma_m = {rs:?}"));
            t.push(format!("azimuth_sigma_deg = {az:?}"));
            t.push(format!("range_rate_sigma_mps = {rr:?}"));
        }
    }
    t.push(String::new());
    t.join("\n")
}
