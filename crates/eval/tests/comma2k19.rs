//! The `passive-comma2k19` experiment on the shipped real drive (tests/data/comma2k19/): a real
//! RAV4 on I-280, GPS-denied, with virtual coded signs every 42 m.

use std::path::{Path, PathBuf};

use infraloc_core::passive::Method;
use infraloc_core::passive::config::YawSource;
use infraloc_eval::comma::{SEGMENT, comma2k19_config, run_comma2k19};

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/comma2k19")
}

#[test]
fn real_drive_gps_denied_meets_the_target() {
    let r = run_comma2k19(&data_dir(), Method::Infraloc, 1).unwrap();
    let (w, dr) = (r.with_signs, r.dead_reckoning);
    eprintln!(
        "comma2k19 seed 1, {} signs over {:.0} m: infraloc {:.3} m (long {:.3}, lat {:.3}), \
         dead reckoning {:.2} m, u-blox {:.3} m",
        r.signs, r.distance_m, w.rmse_m, w.rmse_long_m, w.rmse_lat_m, dr.rmse_m, r.ublox.rmse_m
    );
    assert_eq!(r.yaw_source, YawSource::Gyro);
    assert_eq!(r.signs, 24);
    assert!((r.distance_m - 1011.0).abs() < 3.0, "{}", r.distance_m);
    assert_eq!(w.samples, 600); // 10 Hz over 60 s
    // The target: 0.3 m horizontal RMS over the whole drive, the acquisition from the
    // 2 m / 2 degree prior included (0.140 m measured with seed 1; 0.168 m mean over seeds 1-20).
    assert!(w.rmse_m <= 0.3, "horizontal RMSE {:.3} m", w.rmse_m);
    // Once the first sign is passed (3.9 s in): 0.061 m measured.
    let a = r.with_signs_after_first_sign;
    assert!((r.first_sign_passed_s - 3.9).abs() < 0.2, "{}", r.first_sign_passed_s);
    assert!(a.rmse_m <= 0.1, "after the first sign: {:.3} m", a.rmse_m);
    assert!(w.rmse_long_m.hypot(w.rmse_lat_m) - w.rmse_m < 1e-12);
    // The signs are what makes it work: dead reckoning from the same prior drifts by metres.
    assert!(dr.rmse_m > 10.0 * w.rmse_m, "dead reckoning {:.2} m", dr.rmse_m);
    // The car's own GNSS: 1.47 m RMS on this segment.
    assert!((1.3..=1.7).contains(&r.ublox.rmse_m), "u-blox {:.3} m", r.ublox.rmse_m);
    // Logged about 0.1 s after their epoch: with that latency removed the fixes are within a
    // metre (a consumer receiver's figure), and the fitted latency is a plausible one.
    let u = r.ublox;
    assert!((0.03..=0.2).contains(&u.latency_s), "u-blox latency {:.3} s", u.latency_s);
    assert!(
        u.latency_corrected_rmse_m < 0.7 * u.rmse_m && u.latency_corrected_rmse_m > 0.2,
        "u-blox latency-corrected {:.3} m vs {:.3} m",
        u.latency_corrected_rmse_m,
        u.rmse_m
    );
    assert_eq!(r.ublox.fixes, 579);
    // Nothing was lost or rejected on the way.
    let s = &r.stats;
    assert_eq!(s.late_frames + s.invalid_frames + s.filter_errors + s.reinitialisations, 0);
    assert!(s.camera_fixes > 1000 && s.radar_fixes > 300, "{s:?}");
    assert_eq!(s.gnss_ignored, 0); // the stream carries no GNSS at all
    // The result serialises.
    let json = serde_json::to_string(&r).unwrap();
    assert!(json.contains("\"dead_reckoning\"") && json.contains("\"ublox\""));
}

#[test]
fn the_thesis_method_runs_on_the_same_stream_and_is_worse() {
    let t = run_comma2k19(&data_dir(), Method::Thesis, 1).unwrap();
    eprintln!("comma2k19 seed 1: thesis method {:.3} m", t.with_signs.rmse_m);
    assert!(t.with_signs.rmse_m.is_finite());
    // The same dead reckoning and GNSS (they do not depend on the method).
    assert!((1.3..=1.7).contains(&t.ublox.rmse_m));
    // 0.564 m measured (seeds 1-20: 0.42 to 0.81 m); the infraloc method gets 0.140 m.
    assert!(t.with_signs.rmse_m > 0.3);
}

#[test]
fn embedded_configuration_parses() {
    let cfg = comma2k19_config().unwrap();
    assert_eq!(cfg.filter.yaw_source, YawSource::Gyro);
    assert!(cfg.sign_camera.is_some() && cfg.radar.is_some());
    assert!((cfg.vehicle.lf_m + cfg.vehicle.lr_m - 2.66).abs() < 1e-9);
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn a_truncated_file_is_rejected_with_an_error_naming_it() {
    let tmp = tempfile::tempdir().unwrap();
    let seg = tmp.path().join(SEGMENT);
    copy_dir(&data_dir().join(SEGMENT), &seg);
    let victim = seg.join("processed_log/CAN/speed/value");
    let bytes = std::fs::read(&victim).unwrap();
    std::fs::write(&victim, &bytes[..bytes.len() / 2]).unwrap();
    let err = run_comma2k19(tmp.path(), Method::Infraloc, 1).unwrap_err();
    let msg = format!("{err:#}");
    assert!(msg.contains(&victim.display().to_string()), "{msg}");
    assert!(msg.contains("truncated"), "{msg}");
    // A truncated header, too.
    let victim = seg.join("global_pose/frame_times");
    std::fs::write(&victim, &std::fs::read(&victim).unwrap()[..40]).unwrap();
    let msg = format!("{:#}", run_comma2k19(tmp.path(), Method::Infraloc, 1).unwrap_err());
    assert!(msg.contains("frame_times") && msg.contains("header truncated"), "{msg}");
}
