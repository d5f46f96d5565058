//! Where the spurious tracks are: for seeds 1..=N of an active scenario, every confirmed track
//! farther than the MOT gate from every true road user for more than 1 s, with where and when
//! it lived. Diagnostic only (reads the truth).
//!
//! `cargo run --release -p infraloc-eval --example spurious_tracks -- SEEDS [SCENARIO]`
use infraloc_core::stream::TrackStatus;
use infraloc_core::track::TrackerConfig;
use infraloc_eval::active::{calibrate_scenario, run_calibrated};
use infraloc_eval::mot::{DEFAULT_MOT_GATE_M, TrackEvalOptions};
use infraloc_sim::{Scenario, simulate};
use std::collections::BTreeMap;

/// One row of a track: time, x, y, distance to the nearest true road user, status.
type Row = (f64, f64, f64, f64, TrackStatus);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    let seeds: u64 = a.get(1).map_or(Ok(5), |s| s.parse())?;
    let name = a.get(2).cloned().unwrap_or_else(|| "active-single-lane".into());
    for seed in 1..=seeds {
        let sc = Scenario::embedded(&name)?.with_seed(seed);
        let sim = simulate(&sc);
        let cal = calibrate_scenario(&sc)?;
        let run = run_calibrated(
            &sc,
            &sim,
            &cal,
            &TrackerConfig::default(),
            &TrackEvalOptions::default(),
        )?;
        // The truth instants.
        let mut at: BTreeMap<i64, Vec<(f64, f64, u64)>> = BTreeMap::new();
        for t in &sim.targets {
            at.entry(t.stamp.as_nanos()).or_default().push((t.x_m, t.y_m, t.target_id));
        }
        let mut per: BTreeMap<u64, Vec<Row>> = BTreeMap::new();
        for r in &run.tracks {
            let ns = (r.t * 1e9).round() as i64;
            let near = at.range(..=ns).next_back().map(|(_, v)| v);
            let d = near.map_or(f64::INFINITY, |v| {
                v.iter()
                    .map(|u| (r.state[0] - u.0).hypot(r.state[1] - u.1))
                    .fold(f64::INFINITY, f64::min)
            });
            per.entry(r.track_id).or_default().push((r.t, r.state[0], r.state[1], d, r.status));
        }
        for (id, rows) in per {
            let far: Vec<_> = rows
                .iter()
                .filter(|r| r.4 == TrackStatus::Confirmed && r.3 > DEFAULT_MOT_GATE_M)
                .collect();
            if far.len() < 2 {
                continue;
            }
            let span = far.last().unwrap().0 - far.first().unwrap().0;
            if span <= 1.0 {
                continue;
            }
            let (f, l) = (far.first().unwrap(), far.last().unwrap());
            let life = (rows.first().unwrap().0, rows.last().unwrap().0);
            let class = run
                .tracks
                .iter()
                .find(|r| r.track_id == id)
                .map(|r| r.class.clone())
                .unwrap_or_default();
            println!(
                "seed {seed:2} track {id:4} {class:8} life {:6.1}-{:6.1} s | far {:6.1}-{:6.1} s ({span:4.1} s) from ({:6.1},{:5.1}) to ({:6.1},{:5.1}), nearest truth {:5.1}..{:5.1} m",
                life.0, life.1, f.0, l.0, f.1, f.2, l.1, l.2, f.3, l.3
            );
        }
    }
    Ok(())
}
