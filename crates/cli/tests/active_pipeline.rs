//! The active system end to end on a simulated drive-through: `simulate` (road-side cameras,
//! radar, RTK rover, calibration data) -> `calibrate intrinsics` and `calibrate camera` from the
//! simulated chessboard sessions and control points (never the simulator's true poses) ->
//! `track` -> scored against the simulator's multi-target truth.

use std::path::{Path, PathBuf};
use std::process::Command;

use infraloc::commands::simulate_to;
use infraloc::sim_outputs::{calib_dir, mssp_path, targets_path};
use infraloc::track::track;
use infraloc_eval::mot::read::read_objects;
use infraloc_eval::mot::{Sequence, TrackEvalOptions, evaluate, resample_tracks};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("infraloc-active-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn infraloc(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_infraloc")).args(args).output().unwrap();
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn simulate_calibrate_track_and_score_the_single_lane_run() {
    let dir = tmp("single");
    let log = dir.join("run.mcap");
    simulate_to("active-single-lane", Some(1), &log).unwrap();
    let calib = calib_dir(&log);
    for cam in ["cam1", "cam2", "cam3", "cam4"] {
        let corners = calib.join(format!("corners_{cam}.csv"));
        let intr = calib.join(format!("{cam}.toml"));
        infraloc(&[
            "calibrate",
            "intrinsics",
            "--corners",
            s(&corners),
            "--rows",
            "6",
            "--cols",
            "9",
            "--square-m",
            "0.1",
            "--width",
            "1920",
            "--height",
            "1080",
            "--out",
            s(&intr),
        ]);
        let points = calib.join(format!("points_{cam}.csv"));
        let pose = calib.join(format!("pose_{cam}.toml"));
        // Cameras 1 and 4 have the thesis' poor control points: 8, clustered, a quarter wrong,
        // with the box bottom 10-25 px below the rover's antenna; the default 8 px RANSAC
        // threshold finds no consensus among so few biased points: the threshold is estimated
        // from the points' own error scale (as `infraloc_eval::active` calibrates).
        let threshold = "auto";
        infraloc(&[
            "calibrate",
            "camera",
            "--points",
            s(&points),
            "--intrinsics",
            s(&intr),
            "--threshold-px",
            threshold,
            "--out",
            s(&pose),
        ]);
    }
    // The radar from its drive-through pairs, without `--track`: every pass runs at one speed
    // in one direction, so a time offset is indistinguishable from a shift along the road
    // (fitted jointly, the offset and the boresight position trade metres for seconds).
    infraloc(&[
        "calibrate",
        "radar",
        "--points",
        s(&calib.join("radar_radar1.csv")),
        "--out",
        s(&calib.join("radar_radar1.toml")),
    ]);
    let tracks = dir.join("tracks.csv");
    let summary = track(&log, &mssp_path(&log), None, None, &tracks).unwrap();
    assert!(summary.scans > 1000 && summary.late_frames == 0, "{summary:?}");

    let (truth, _) = read_objects(&targets_path(&log)).unwrap();
    let (rows, _) = read_objects(&tracks).unwrap();
    let times: Vec<f64> = truth.iter().map(|r| r.t_s).collect();
    let resampled = resample_tracks(&rows, &times, 0.3);
    let seq = Sequence::new(&truth, &resampled).unwrap();
    let report = evaluate(&seq, &TrackEvalOptions::default()).unwrap();
    eprintln!(
        "{summary:?}\nGOSPA {:.2} MOTA {:.3} MOTP {:.2} m HOTA {:.3} ids {} spurious {} ({:.1} s)",
        report.gospa_mean,
        report.clear.mota,
        report.clear.motp_m.unwrap_or(f64::NAN),
        report.hota,
        report.clear.id_switches,
        report.tracks.spurious_tracks,
        report.tracks.spurious_track_duration_s
    );
    // The chain holds together: the road users are tracked from calibrated cameras. (The
    // issue's targets — ego RMSE <= 0.5 / 0.3 m, no spurious confirmed track over 1 s — are
    // not met yet: measured 2026-12-15, seed 1: MOTA -0.39, HOTA 0.47, MOTP 1.71 m, 7 spurious
    // tracks for 134 s in all. These bounds guard against regressions of the chain.)
    assert!(summary.confirmed_tracks >= 2, "{summary:?}");
    assert!(report.hota > 0.35, "HOTA {}", report.hota);
    assert!(report.clear.motp_m.is_some_and(|m| m < 3.0), "{:?}", report.clear.motp_m);
}
