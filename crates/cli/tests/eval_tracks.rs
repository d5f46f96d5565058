//! `infraloc eval tracks` end to end: the binary on the Stone Soup fixture
//! (tests/data/stonesoup/mtt20_seed42), and the estimate form of `eval` beside it.

use std::path::PathBuf;
use std::process::Command;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/stonesoup/mtt20_seed42")
        .join(name)
}

fn infraloc(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_infraloc")).args(args).output().unwrap()
}

/// `infraloc eval tracks --truth <fixture truth> --tracks TRACKS EXTRA...`
fn eval_tracks(tracks: &std::path::Path, extra: &[&str]) -> std::process::Output {
    let truth = fixture("truth.csv");
    let mut args = vec!["eval", "tracks", "--truth", truth.to_str().unwrap()];
    args.extend(["--tracks", tracks.to_str().unwrap()]);
    args.extend(extra);
    infraloc(&args)
}

fn fixture_json(name: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(fixture(name)).unwrap()).unwrap()
}

#[test]
fn eval_tracks_json_on_the_stone_soup_fixture() {
    let out = eval_tracks(&fixture("tracks.csv"), &["--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let scenario = fixture_json("scenario.json");
    let hota = fixture_json("hota.json");
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    let gospa = &scenario["results"]["gospa"];
    let mot = &scenario["results"]["motmetrics"];
    assert!((num(&r["gospa_mean"]) - num(&gospa["distance"])).abs() < 1e-6);
    let per_step = r["gospa_per_step"].as_array().unwrap();
    let want = gospa["per_step"].as_array().unwrap();
    assert_eq!(per_step.len(), want.len());
    for (ours, theirs) in per_step.iter().zip(want) {
        assert!((num(ours) - num(&theirs["distance"])).abs() < 1e-6);
    }
    assert!((num(&r["mota"]) - num(&mot["mota"])).abs() < 1e-9);
    assert!((num(&r["motp_m"]) - num(&mot["motp_m"])).abs() < 1e-9);
    assert_eq!(r["id_switches"], mot["id_switches"]);
    for key in ["hota", "deta", "assa"] {
        assert!((num(&r[key]) - num(&hota[key])).abs() < 1e-9, "{key}");
    }
    for key in [
        "false_tracks",
        "missed_targets",
        "steps",
        "spurious_tracks",
        "spurious_track_duration_s",
        "gospa_localisation_mean",
        "gospa_missed_mean",
        "gospa_false_mean",
    ] {
        assert!(r[key].is_number(), "{key} missing: {r}");
    }
    assert_eq!(r["steps"], 200);
}

#[test]
fn eval_tracks_prints_a_table_and_names_bad_input() {
    let out = eval_tracks(&fixture("tracks.csv"), &["--mot-gate-m", "3"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("GOSPA") && text.contains("MOTA") && text.contains("HOTA"), "{text}");
    // A tracks file whose time goes backwards: an error naming the file and line.
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "track_id,t,x,y\n1,0.1,0,0\n1,0.0,0,0\n").unwrap();
    let out = eval_tracks(&bad, &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.csv: line 3") && err.contains("backwards"), "{err}");
    // A gate that is not positive.
    let out = eval_tracks(&fixture("tracks.csv"), &["--mot-gate-m", "0"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("mot-gate-m"));
}

#[test]
fn the_estimate_form_of_eval_still_requires_its_arguments() {
    let out = infraloc(&["eval", "est.csv"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--truth"));
}
