//! `infraloc eval tracks`: a multi-target tracker's output against the true objects
//! ([`infraloc_eval::mot`]), printed as a short table or one JSON object.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Result;
use infraloc_eval::mot::{TrackEvalOptions, TrackReport, evaluate_files};

/// Scores `tracks` against `truth` (the CSVs `infraloc_eval::mot::read` documents).
pub fn run(truth: &Path, tracks: &Path, options: &TrackEvalOptions) -> Result<TrackReport> {
    Ok(evaluate_files(truth, tracks, options)?)
}

/// The human table of a report.
pub fn table(r: &TrackReport) -> String {
    let mut s = String::new();
    // Writing into a String cannot fail.
    let _ = writeln!(
        s,
        "steps       {} (true objects {}, tracks {})",
        r.steps, r.truth_ids, r.track_ids
    );
    let _ = writeln!(
        s,
        "GOSPA       mean {:.3} m (c {} m): localisation {:.3}, missed {:.3}, false {:.3}",
        r.gospa_mean,
        r.gospa_c_m,
        r.gospa_localisation_mean,
        r.gospa_missed_mean,
        r.gospa_false_mean
    );
    let motp = r.clear.motp_m.map_or_else(|| "-".to_string(), |m| format!("{m:.3} m"));
    let _ = writeln!(
        s,
        "CLEAR-MOT   MOTA {:.4}, MOTP {motp} (gate {} m): matches {}, ID switches {}, misses {}, false positives {}, mostly tracked {}, mostly lost {}",
        r.clear.mota,
        r.clear.gate_m,
        r.clear.matches,
        r.clear.id_switches,
        r.clear.misses,
        r.clear.false_positives,
        r.clear.mostly_tracked,
        r.clear.mostly_lost
    );
    let _ = writeln!(
        s,
        "HOTA        {:.4}: DetA {:.4}, AssA {:.4}, LocA {:.4}",
        r.hota, r.deta, r.assa, r.loca
    );
    let _ = writeln!(
        s,
        "tracks      spurious {} ({:.1} s), false tracks {}, missed targets {}",
        r.tracks.spurious_tracks,
        r.tracks.spurious_track_duration_s,
        r.tracks.false_tracks,
        r.tracks.missed_targets
    );
    let _ = match r.nees_mean {
        Some(n) => writeln!(
            s,
            "NEES        mean {n:.2} over {} matched states (2 if consistent)",
            r.nees_samples
        ),
        None => writeln!(s, "NEES        - (no p_xx, p_xy, p_yy columns)"),
    };
    s
}
