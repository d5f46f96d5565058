//! The file-based pipeline `simulate -> locate -> eval`, and its errors on bad files.

use std::path::PathBuf;

use infraloc::commands::{
    EvalPlots, eval, eval_with_plot, load_config, locate, read_estimates, simulate_to,
};
use infraloc_core::passive::Method;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("infraloc-cmd-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn simulate_locate_eval_round_trip() {
    let dir = tmp("rt");
    let log = dir.join("run.mcap");
    let (log, truth, signs) = simulate_to("passive-40mph", Some(7), &log).unwrap();
    let est = dir.join("est.csv");
    let stats = locate(&log, &signs, None, Method::Infraloc, &est).unwrap();
    assert!(stats.camera_fixes > 100 && stats.late_frames == 0, "{stats:?}");
    let rows = read_estimates(&est).unwrap();
    assert!(rows.len() > 300);
    // Score the sign section only (the config's prior starts 3 m sigma around the origin).
    let report = eval(&est, &truth, Some(18.0)).unwrap();
    let s = report.errors;
    assert!(s.rmse_long_m < 0.15 && s.rmse_lat_m < 0.1, "{s:?}");
    // Every row carries its status and protection level; the sign section is tracked and
    // bounded.
    assert!(rows.iter().all(|r| r.status.is_some() && r.hpl_m.is_some_and(|h| h > 0.0)));
    let i = report.integrity;
    assert!(i.availability.is_some_and(|a| a > 0.9), "{i:?}");
    assert_eq!(i.misleading_epochs, 0, "{i:?}");
    // ... and its plots.
    let (png, svg) = (dir.join("errors.png"), dir.join("stanford.svg"));
    let plots =
        EvalPlots { errors: Some(png.clone()), stanford: Some(svg.clone()), alarm_limit_m: 1.0 };
    eval_with_plot(&est, &truth, Some(18.0), &plots).unwrap();
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    assert!(std::fs::read_to_string(&svg).unwrap().contains("protection level"));
    // The same log through the thesis method is worse longitudinally.
    let est_t = dir.join("est_thesis.csv");
    locate(&log, &signs, None, Method::Thesis, &est_t).unwrap();
    let t = eval(&est_t, &truth, Some(18.0)).unwrap().errors;
    assert!(t.rmse_long_m > 2.0 * s.rmse_long_m, "thesis {t:?} vs infraloc {s:?}");
}

#[test]
fn a_config_with_an_old_key_spelling_names_the_new_key_and_the_file() {
    let dir = tmp("renamed");
    let p = dir.join("old.toml");
    let text =
        infraloc_eval::passive::PASSIVE_CONFIG_TOML.replace("range_sigma_m =", "sigma_range_m =");
    assert_ne!(text, infraloc_eval::passive::PASSIVE_CONFIG_TOML);
    std::fs::write(&p, text).unwrap();
    let msg = format!("{:#}", load_config(Some(&p)).unwrap_err());
    assert!(
        msg.contains("radar.sigma_range_m")
            && msg.contains("radar.range_sigma_m")
            && msg.contains("old.toml"),
        "{msg}"
    );
}

#[test]
fn an_unknown_config_key_names_the_key_and_the_file() {
    let dir = tmp("cfg");
    let p = dir.join("bad.toml");
    let text = infraloc_eval::passive::PASSIVE_CONFIG_TOML
        .replace("edge_sigma_px = 1.0", "edge_sigma_pixels = 1.0");
    std::fs::write(&p, text).unwrap();
    let msg = format!("{:#}", load_config(Some(&p)).unwrap_err());
    assert!(msg.contains("sigma_pixels") && msg.contains("bad.toml"), "{msg}");
    let p2 = dir.join("neg.toml");
    std::fs::write(
        &p2,
        infraloc_eval::passive::PASSIVE_CONFIG_TOML.replace("lr_m = 1.65", "lr_m = -1.65"),
    )
    .unwrap();
    let msg = format!("{:#}", load_config(Some(&p2)).unwrap_err());
    assert!(msg.contains("vehicle.lr_m"), "{msg}");
}

#[test]
fn a_truncated_log_is_an_error_naming_the_file_not_a_panic() {
    let dir = tmp("trunc");
    let (log, _, signs) = simulate_to("passive-40mph", Some(1), &dir.join("run.mcap")).unwrap();
    let bytes = std::fs::read(&log).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let err = locate(&cut, &signs, None, Method::Infraloc, &dir.join("e.csv")).unwrap_err();
    assert!(format!("{err:#}").contains("cut.mcap"), "{err:#}");
}

#[test]
fn an_empty_sign_database_is_a_clear_error() {
    let dir = tmp("empty");
    let (log, _, _) = simulate_to("passive-40mph", Some(1), &dir.join("run.mcap")).unwrap();
    let db = dir.join("empty.csv");
    std::fs::write(
        &db,
        "id,lat_deg,lon_deg,height_m,code_width_m,code_height_m,facing,sign_type,retroreflector\n",
    )
    .unwrap();
    let err = locate(&log, &db, None, Method::Infraloc, &dir.join("e.csv")).unwrap_err();
    let msg = format!("{err:#}");
    assert!(msg.contains("empty.csv") && msg.contains("no signs"), "{msg}");
}

#[test]
fn a_malformed_estimate_csv_names_the_line() {
    let dir = tmp("csv");
    let p = dir.join("e.csv");
    std::fs::write(
        &p,
        "t_ns,x_m,y_m,lat_deg,lon_deg,yaw_deg,heading_deg,speed_mps,var_x_m2,cov_xy_m2,var_y_m2,var_speed,var_yaw_rad2,wheel_speed_scale\n\
         10,1,2,30,-96,0,90,1,1,0,1,1,1,1\n\
         5,1,2,30,-96,0,90,1,1,0,1,1,1,1\n",
    )
    .unwrap();
    let msg = format!("{:#}", read_estimates(&p).unwrap_err());
    assert!(msg.contains("line 3") && msg.contains("backwards"), "{msg}");
}
