//! `locate --foxglove` and `track --foxglove`: the written MCAP read back by an independent
//! reader (the Python `mcap` package, `tools/check_foxglove.py`), every channel decoded.
//!
//! The Python interpreter is `$INFRALOC_PYTHON`, else the venv `.ci/run` creates
//! (`target/ci-venv`). Without either the test prints a note and checks only what Rust can;
//! with `INFRALOC_CI=1` (set by `.ci/run`) a missing interpreter fails the test.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use infraloc::commands::{locate, read_estimates, simulate_to};
use infraloc::foxglove::{
    ESTIMATE_TOPIC, FIX_TOPIC, TF_TOPIC, TRACKS_TOPIC, write_estimates, write_tracks,
};
use infraloc_core::linalg::Matrix;
use infraloc_core::passive::Method;
use infraloc_core::stream::TrackStatus;
use infraloc_io::tracks::TrackRow;

const WORKSPACE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn python() -> Option<PathBuf> {
    let p = std::env::var_os("INFRALOC_PYTHON")
        .map(PathBuf::from)
        .or_else(|| Some(Path::new(WORKSPACE).join("target/ci-venv/bin/python")))
        .filter(|p| p.exists());
    if p.is_none() {
        assert!(
            std::env::var_os("INFRALOC_CI").is_none(),
            "INFRALOC_CI is set but no Python venv with `mcap` (set INFRALOC_PYTHON)"
        );
        eprintln!(
            "note: no Python venv with `mcap` (target/ci-venv or $INFRALOC_PYTHON): the \
             independent reader is skipped (.ci/run creates it)"
        );
    }
    p
}

/// Runs the independent reader; returns its per-topic message counts (`None`: skipped).
fn check(path: &Path) -> Option<BTreeMap<String, (String, u64)>> {
    let py = python()?;
    let out = Command::new(py)
        .arg(Path::new(WORKSPACE).join("tools/check_foxglove.py"))
        .arg(path)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut m = BTreeMap::new();
    for (topic, c) in v["channels"].as_object().unwrap() {
        let schema = c["schema"].as_str().unwrap().to_string();
        m.insert(topic.clone(), (schema, c["messages"].as_u64().unwrap()));
    }
    Some(m)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("infraloc-fox-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn locate_estimates_decode_on_every_channel() {
    let dir = tmp("locate");
    let (log, _truth, signs) =
        simulate_to("passive-40mph", Some(3), &dir.join("run.mcap")).unwrap();
    let est = dir.join("est.csv");
    locate(&log, &signs, None, Method::Infraloc, &est).unwrap();
    let rows = read_estimates(&est).unwrap();
    assert!(rows.len() > 100);
    let fox = dir.join("run.foxglove.mcap");
    // The output may not overwrite an input.
    assert!(write_estimates(&rows, &est, &[&log, &est]).is_err());
    let n = write_estimates(&rows, &fox, &[&log, &est]).unwrap();
    assert_eq!(n, 3 * rows.len() as u64, "one fix, transform and ellipse per estimate");
    if let Some(channels) = check(&fox) {
        let rows = rows.len() as u64;
        assert_eq!(channels[FIX_TOPIC], ("foxglove.LocationFix".into(), rows));
        assert_eq!(channels[TF_TOPIC], ("foxglove.FrameTransform".into(), rows));
        assert_eq!(channels[ESTIMATE_TOPIC], ("foxglove.SceneUpdate".into(), rows));
    }
    // A non-finite estimate is refused, naming its row, and nothing is written.
    let mut bad = rows.clone();
    bad[4].lat_deg = f64::NAN;
    let gone = dir.join("bad.mcap");
    let e = write_estimates(&bad, &gone, &[]).unwrap_err();
    assert!(e.to_string().contains("estimate row 5"), "{e}");
    assert!(!gone.exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn tracks_decode_with_one_scene_update_per_scan() {
    let dir = tmp("tracks");
    let row = |t: f64, id: u64, class: &str, status, x: f64| TrackRow {
        t,
        track_id: id,
        class: class.into(),
        status,
        state: [x, 2.0, 10.0, 0.0],
        cov: Matrix::<4, 4>::from_diagonal(&[0.3, 0.1, 1.0, 1.0].into()),
    };
    let mut rows = Vec::new();
    for k in 0..20 {
        let t = 0.1 * f64::from(k);
        rows.push(row(t, 1, "car", TrackStatus::Confirmed, t * 10.0));
        if k % 2 == 0 {
            rows.push(row(t, 2, "bicycle", TrackStatus::Tentative, 30.0 - t));
        }
    }
    let sizes = BTreeMap::from([("car".to_string(), [4.5, 1.8, 1.5])]);
    let fox = dir.join("tracks.mcap");
    let n = write_tracks(&rows, &sizes, &fox, &[]).unwrap();
    assert_eq!(n, 20 + rows.len() as u64, "one update per scan, one transform per row");
    if let Some(channels) = check(&fox) {
        assert_eq!(channels[TRACKS_TOPIC], ("foxglove.SceneUpdate".into(), 20));
        assert_eq!(channels[TF_TOPIC], ("foxglove.FrameTransform".into(), rows.len() as u64));
    }
    // A non-finite covariance is drawn without its ellipse, never as NaN: the reader refuses NaN.
    rows[0].cov[(0, 0)] = f64::NAN;
    write_tracks(&rows, &sizes, &fox, &[]).unwrap();
    check(&fox);
    std::fs::remove_dir_all(&dir).ok();
}
