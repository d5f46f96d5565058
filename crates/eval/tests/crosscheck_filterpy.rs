//! infraloc's KF and EKF reproduce FilterPy 2.0.0 on the shipped fixtures (copied from
//! `shared/fixtures/filterpy/`, provenance in `tests/data/README.md`).

use std::path::PathBuf;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/filterpy").join(name)
}

/// Replays fixture `name` (`<name>.csv` and `<name>.csv.json`) and checks it has `rows` rows and
/// matches FilterPy to 1e-6 in every state and covariance entry.
fn assert_matches_filterpy(name: &str, rows: usize) {
    let r = infraloc_eval::crosscheck::run(
        &data(&format!("{name}.csv")),
        &data(&format!("{name}.csv.json")),
    )
    .unwrap();
    assert_eq!(r.rows, rows, "{name}");
    assert!(r.max_abs_state_diff < 1e-6, "{name}: {r:?}");
    assert!(r.max_abs_cov_diff < 1e-6, "{name}: {r:?}");
}

#[test]
fn kf_cv_matches_filterpy() {
    assert_matches_filterpy("kf_cv_seed42", 2000);
}

#[test]
fn ekf_bicycle_matches_filterpy() {
    assert_matches_filterpy("ekf_bicycle_seed42", 2000);
}

#[test]
fn malformed_fixture_is_a_clear_error() {
    let dir = std::env::temp_dir().join(format!("infraloc-xc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("bad.csv");
    std::fs::write(&csv, "k,t,z_x,z_y\n1,0.1,abc,0\n").unwrap();
    let err = infraloc_eval::crosscheck::run(&csv, &data("kf_cv_seed42.csv.json")).unwrap_err();
    let msg = format!("{err:#}");
    assert!(msg.contains("line 2") && msg.contains("z_x"), "{msg}");
    let json = dir.join("bad.json");
    std::fs::write(&json, r#"{"state": ["a", "b"]}"#).unwrap();
    let err = infraloc_eval::crosscheck::run(&csv, &json).unwrap_err();
    assert!(format!("{err:#}").contains("unknown fixture state layout"));
}

/// Fixtures made by `tools/filterpy_fixtures.py` with another seed, step size and noise values
/// (and a time-varying steering input for the bicycle): the replay is not tuned to the shipped
/// pair.
#[test]
fn other_seeds_steps_and_noise_match_filterpy_too() {
    for name in ["kf_cv_seed7", "ekf_bicycle_seed7"] {
        assert_matches_filterpy(name, 300);
    }
}
