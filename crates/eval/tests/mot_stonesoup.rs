//! Cross-check of the tracking metrics against the Stone Soup run `mtt20_seed42`
//! (tests/data/stonesoup/: Stone Soup 1.9.1's GOSPA per step, py-motmetrics 1.4.0's CLEAR-MOT,
//! TrackEval 1.3.0's HOTA, all on every row of tracks.csv).

use std::path::PathBuf;

use infraloc_eval::mot::{TrackEvalOptions, evaluate_files, gospa, read::read_sequence};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/stonesoup/mtt20_seed42")
        .join(name)
}

fn json(name: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(fixture(name)).unwrap()).unwrap()
}

fn number(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

#[test]
fn reproduces_stone_soup_motmetrics_and_trackeval() {
    let scenario = json("scenario.json");
    let hota_ref = json("hota.json");
    let gospa_ref = &scenario["results"]["gospa"];
    let mot_ref = &scenario["results"]["motmetrics"];
    let options = TrackEvalOptions {
        gospa_c_m: number(&gospa_ref["c"]),
        mot_gate_m: number(&mot_ref["gate_m"]),
    };
    assert_eq!(number(&hota_ref["gate_m"]), options.mot_gate_m);
    let r = evaluate_files(&fixture("truth.csv"), &fixture("tracks.csv"), &options).unwrap();

    // GOSPA per step (Stone Soup aligns truth and tracks on the scan times), to 1e-6.
    let per_step = gospa_ref["per_step"].as_array().unwrap();
    assert_eq!(r.steps, per_step.len());
    assert_eq!(r.steps, hota_ref["steps"].as_u64().unwrap() as usize);
    let mut max_diff = 0.0_f64;
    for (k, s) in per_step.iter().enumerate() {
        // scenario.json rounds the scan times (0.3 for 0.30000000000000004).
        assert!((r.step_times_s[k] - number(&s["t"])).abs() < 1e-9, "step {k}");
        max_diff = max_diff.max((r.gospa_per_step[k] - number(&s["distance"])).abs());
    }
    println!("GOSPA max per-step diff {max_diff:e}");
    assert!(max_diff < 1e-6, "GOSPA per step differs by {max_diff}");
    assert!((r.gospa_mean - number(&gospa_ref["distance"])).abs() < 1e-6);
    assert!((r.gospa_localisation_mean - number(&gospa_ref["localisation"])).abs() < 1e-6);
    assert!((r.gospa_missed_mean - number(&gospa_ref["missed"])).abs() < 1e-6);
    assert!((r.gospa_false_mean - number(&gospa_ref["false"])).abs() < 1e-6);

    // CLEAR-MOT, MOTA to 1e-9 (the counts exactly).
    println!("MOTA diff {:e}", (r.clear.mota - number(&mot_ref["mota"])).abs());
    assert!((r.clear.mota - number(&mot_ref["mota"])).abs() < 1e-9, "MOTA {}", r.clear.mota);
    assert_eq!(r.clear.id_switches as u64, mot_ref["id_switches"].as_u64().unwrap());
    assert_eq!(r.clear.misses as u64, mot_ref["misses"].as_u64().unwrap());
    assert_eq!(r.clear.false_positives as u64, mot_ref["false_positives"].as_u64().unwrap());
    assert_eq!(r.clear.mostly_tracked as u64, mot_ref["mostly_tracked"].as_u64().unwrap());
    // motmetrics ran on squared distances (max_d2 = 25): its MOTP is a mean of m^2, the
    // fixture's motp_m its root.
    assert!((r.clear.motp_m.unwrap() - number(&mot_ref["motp_m"])).abs() < 1e-9);

    // HOTA, DetA, AssA to 1e-9.
    for (name, ours) in [("hota", r.hota), ("deta", r.deta), ("assa", r.assa)] {
        let diff = (ours - number(&hota_ref[name])).abs();
        println!("{name} diff {diff:e}");
        assert!(diff < 1e-9, "{name}: {ours} vs {}", hota_ref[name]);
    }
    // Stone Soup's covariance columns are p00..p33, not p_xx/p_xy/p_yy: no NEES.
    assert_eq!((r.nees_mean, r.nees_samples), (None, 0));
}

#[test]
fn the_fixture_reads_as_200_scans_of_20_targets_with_stone_soups_decomposition() {
    let seq = read_sequence(&fixture("truth.csv"), &fixture("tracks.csv")).unwrap();
    assert_eq!((seq.steps.len(), seq.truth_ids.len(), seq.track_ids.len()), (200, 20, 26));
    assert!(seq.steps.iter().all(|s| s.truths.len() == 20));
    let scenario = json("scenario.json");
    let want = scenario["results"]["gospa"]["per_step"].as_array().unwrap();
    let g = gospa(&seq, 10.0).unwrap();
    for (ours, s) in g.per_step.iter().zip(want) {
        assert!((ours.localisation - number(&s["localisation"])).abs() < 1e-6);
        assert!((ours.missed - number(&s["missed"])).abs() < 1e-6);
        assert!((ours.false_tracks - number(&s["false"])).abs() < 1e-6);
    }
}
