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
    // No pose prior (a cold start): estimates begin at the first sign.
    assert!(rows.len() > 150, "{} rows", rows.len());
    // Score the sign section only (the config's prior starts 3 m sigma around the origin).
    let report = eval(&est, &truth, Some(18.0)).unwrap();
    let s = report.errors;
    assert!(s.rmse_long_m < 0.15 && s.rmse_lat_m < 0.1, "{s:?}");
    // Every row carries its status and protection level; the sign section is tracked and
    // bounded.
    assert!(rows.iter().all(|r| r.status.is_some() && r.hpl_m.is_some_and(|h| h > 0.0)));
    let i = report.integrity;
    // From a cold start the estimate stays `acquiring` until a second sign resolves the
    // heading: 0.63 of the scored epochs are `tracking` here (0.76 without self-calibration,
    // which becomes `tracking` one sign earlier), short of issue 8's 0.9 (open).
    assert!(i.availability.is_some_and(|a| a > 0.6), "{i:?}");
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
    // An earlier good result at the output path survives the failed run, and no temporary
    // file is left beside it.
    let out = dir.join("e.csv");
    std::fs::write(&out, "earlier good result\n").unwrap();
    let before: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    let err = locate(&cut, &signs, None, Method::Infraloc, &out).unwrap_err();
    assert!(format!("{err:#}").contains("cut.mcap"), "{err:#}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "earlier good result\n");
    let after: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(before.len(), after.len(), "{after:?}");
}

#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let dir = tmp("outin");
    let (log, truth, signs) = simulate_to("passive-40mph", Some(2), &dir.join("run.mcap")).unwrap();
    for victim in [&log, &signs, &truth] {
        let bytes = std::fs::read(victim).unwrap();
        // Also through another spelling of the same path.
        let spelled = dir.join(".").join(victim.file_name().unwrap());
        let err = locate(&log, &signs, None, Method::Infraloc, &spelled).unwrap_err();
        assert!(format!("{err:#}").contains("also an input"), "{err:#}");
        assert_eq!(std::fs::read(victim).unwrap(), bytes, "{} changed", victim.display());
    }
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

#[test]
fn road_tracks_far_from_the_vehicle_are_counted_and_change_nothing() {
    use infraloc::commands::{ROAD_TRACKS_SENSOR, locate_with_road_tracks, road_track_frames};
    use infraloc_core::linalg::Matrix;
    use infraloc_core::stream::{FrameData, TrackStatus};
    use infraloc_io::tracks::{TrackRow, read_tracks, write_tracks};

    let dir = tmp("road");
    let (log, truth, signs) = simulate_to("passive-40mph", Some(3), &dir.join("run.mcap")).unwrap();
    // A pack's tracks of another car, 30 m to the side of the ego all along, at 10 Hz.
    let mut tr = infraloc_io::log::TruthReader::open(&truth).unwrap();
    let states: Vec<_> = tr.states().collect::<Result<_, _>>().unwrap();
    let rows: Vec<TrackRow> = states
        .iter()
        .step_by(50)
        .flat_map(|s| {
            let row = |id: u64, dy: f64| TrackRow {
                t: s.stamp.as_secs_f64(),
                track_id: id,
                class: "car".into(),
                status: TrackStatus::Confirmed,
                state: [s.x_m, s.y_m + dy, s.speed_mps, 0.0],
                cov: Matrix::<4, 4>::identity() * 0.25,
            };
            [row(7, 30.0), row(8, -30.0)]
        })
        .collect();
    let tracks = dir.join("tracks.csv");
    write_tracks(&tracks, &rows).unwrap();
    let frames = road_track_frames(&read_tracks(&tracks).unwrap());
    assert_eq!(frames.len(), rows.len() / 2);
    assert!(frames.iter().all(|f| f.sensor.as_str() == ROAD_TRACKS_SENSOR
        && matches!(&f.data, FrameData::RoadTracks(t) if t.len() == 2)));

    let plain = dir.join("plain.csv");
    let fused = dir.join("fused.csv");
    locate(&log, &signs, None, Method::Infraloc, &plain).unwrap();
    let stats =
        locate_with_road_tracks(&log, &signs, None, Method::Infraloc, Some(&tracks), None, &fused)
            .unwrap();
    assert_eq!(stats.road_frames, frames.len() as u64);
    assert_eq!(stats.road_fixes, 0, "{stats:?}");
    assert_eq!(stats.road_unmatched + stats.road_too_uncertain, stats.road_frames, "{stats:?}");
    assert_eq!(std::fs::read(&plain).unwrap(), std::fs::read(&fused).unwrap());
    // The tracks file is an input: writing over it is refused.
    let err =
        locate_with_road_tracks(&log, &signs, None, Method::Infraloc, Some(&tracks), None, &tracks)
            .unwrap_err();
    assert!(format!("{err:#}").contains("also an input"), "{err:#}");
}
