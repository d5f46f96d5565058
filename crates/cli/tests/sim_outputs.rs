//! `infraloc simulate` of an active scenario: the multi-target truth, the calibration sessions
//! and the pack config beside the log, written as one set.

use std::path::PathBuf;

use infraloc::commands::simulate_to;
use infraloc::sim_outputs::{calib_dir, mssp_path, pack_mssp_path, targets_path};
use infraloc_core::calib::files::{CameraIntrinsicsFile, CameraPoseFile};
use infraloc_sim::{RoadsideTruth, Scenario};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("infraloc-simout-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn header(path: &std::path::Path) -> String {
    std::fs::read_to_string(path).unwrap().lines().next().unwrap().to_string()
}

#[test]
fn simulate_writes_targets_calibration_sessions_and_a_pack_config_that_loads() {
    let dir = tmp("set");
    let log = dir.join("run.mcap");
    simulate_to("active-single-lane", Some(2), &log).unwrap();
    let targets = std::fs::read_to_string(targets_path(&log)).unwrap();
    assert!(targets.starts_with("t,target_id,class,x,y,vx,vy,yaw\n"));
    assert!(targets.lines().skip(1).all(|l| l.split(',').count() == 8));
    assert!(targets.contains(",base_station,"));
    let calib = calib_dir(&log);
    for cam in ["cam1", "cam2", "cam3", "cam4"] {
        assert_eq!(header(&calib.join(format!("corners_{cam}.csv"))), "view,corner,u,v");
        assert_eq!(header(&calib.join(format!("points_{cam}.csv"))), "u,v,x,y,z");
    }
    assert_eq!(header(&calib.join("radar_radar1.csv")), "radar_x_m,radar_y_m,x_m,y_m,t_s");
    assert_eq!(header(&calib.join("rover_track.csv")), "t_s,x_m,y_m");
    // The pack config references the calibration commands' outputs: write them (here from the
    // truth, as a perfect calibration would) and the pack loads.
    let sc = Scenario::embedded("active-single-lane").unwrap().with_seed(2);
    for t in infraloc_sim::roadside_truth(&sc) {
        if let RoadsideTruth::Camera { name, model, enu_from_optical } = &t {
            let cam = toml::to_string(&CameraIntrinsicsFile::from_model(model)).unwrap();
            std::fs::write(calib.join(format!("{name}.toml")), cam).unwrap();
            let pose = toml::to_string(&CameraPoseFile::from_pose(enu_from_optical)).unwrap();
            std::fs::write(calib.join(format!("pose_{name}.toml")), pose).unwrap();
        }
        if let RoadsideTruth::Radar { name, px_m, py_m, theta_rad } = t {
            let radar =
                format!("px_m = {px_m}\npy_m = {py_m}\ntheta_deg = {}\n", theta_rad.to_degrees());
            std::fs::write(calib.join(format!("radar_{name}.toml")), radar).unwrap();
        }
    }
    let pack = infraloc_io::pack::load(mssp_path(&log)).unwrap();
    assert_eq!(pack.units.len(), 4);
    assert_eq!(pack.units[0].camera.as_ref().unwrap().id.as_str(), "cam1");
    assert!(pack.units[0].radar.is_some() && pack.units[1].radar.is_none());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_corridor_gets_one_pack_config_per_pack_with_its_own_poles() {
    let dir = tmp("corridor");
    let log = dir.join("run.mcap");
    simulate_to("corridor", Some(1), &log).unwrap();
    let all: infraloc_core::pack::PackConfig =
        infraloc_core::config::load(&std::fs::read_to_string(mssp_path(&log)).unwrap()).unwrap();
    assert_eq!(all.unit.len(), 6);
    for (pack, units) in
        [("mssp1", ["rsu1", "rsu2"]), ("mssp2", ["rsu3", "rsu4"]), ("mssp3", ["rsu5", "rsu6"])]
    {
        let path = pack_mssp_path(&log, pack);
        assert!(path.ends_with(format!("run.{pack}.mssp.toml")), "{}", path.display());
        let cfg: infraloc_core::pack::PackConfig =
            infraloc_core::config::load(&std::fs::read_to_string(&path).unwrap()).unwrap();
        assert_eq!(cfg.id, pack);
        let ids: Vec<&str> = cfg.unit.iter().map(|u| u.id.as_str()).collect();
        assert_eq!(ids, units);
        assert!(cfg.unit[0].radar.is_some(), "{pack}: the radar under its first camera");
    }
    // A one-pack scenario writes no per-pack file.
    let one = dir.join("one.mcap");
    simulate_to("active-single-lane", Some(1), &one).unwrap();
    assert!(!pack_mssp_path(&one, "active-single-lane").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failing_output_leaves_every_earlier_output_untouched() {
    let dir = tmp("atomic");
    let log = dir.join("run.mcap");
    std::fs::write(&log, "old log").unwrap();
    std::fs::write(targets_path(&log), "old targets").unwrap();
    // LOG.calib is a file: the calibration sessions cannot be written, so nothing is.
    std::fs::write(calib_dir(&log), "in the way").unwrap();
    let err = simulate_to("active-single-lane", Some(2), &log).unwrap_err();
    assert!(format!("{err:#}").contains("run.calib"), "{err:#}");
    assert_eq!(std::fs::read_to_string(&log).unwrap(), "old log");
    assert_eq!(std::fs::read_to_string(targets_path(&log)).unwrap(), "old targets");
    assert!(!log.with_extension("truth.mcap").exists() && !mssp_path(&log).exists());
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}
