//! Diagnoses the active tracker's spurious confirmed tracks: for each (scenario, seed, method),
//! the run's figures and, with `detail`, each spurious track with the nearest true object at
//! its spurious rows and whether that object is held by another track then (a duplicate).
//!
//! `cargo run -p infraloc-eval --example tracker_diag -- SCENARIO FIRST_SEED LAST_SEED
//! [thesis|infraloc] [detail] [truecal] [TRACKER.toml]`
//!
//! `truecal` gives the pack the simulator's true calibration (evaluation only: the tracker's
//! own share of the track NEES, with no calibration error).

use std::collections::BTreeMap;

use infraloc_core::calib::files::{CameraIntrinsicsFile, CameraPoseFile, RadarExtrinsicsFile};
use infraloc_core::method::Method;
use infraloc_core::track::TrackerConfig;
use infraloc_eval::active::score::{RESAMPLE_MAX_GAP_S, track_rows, truth_rows};
use infraloc_eval::active::{
    ActiveSpec, Calibrations, CameraCalibration, RadarCalibration, calibrate_scenario,
    run_calibrated,
};
use infraloc_sim::RoadsideTruth;

/// The simulator's true calibration as the calibration files (no covariance).
fn true_calibrations(scenario: &infraloc_sim::Scenario) -> Calibrations {
    let mut c = Calibrations::default();
    for t in infraloc_sim::roadside_truth(scenario) {
        match t {
            RoadsideTruth::Camera { name, model, enu_from_optical } => {
                c.cameras.push(CameraCalibration {
                    camera: name,
                    intrinsics: CameraIntrinsicsFile::from_model(&model),
                    pose: CameraPoseFile::from_pose(&enu_from_optical),
                    intrinsics_rmse_px: 0.0,
                    threshold_px: 0.0,
                    inliers: 0,
                    outliers: 0,
                    contact_corrected: true,
                })
            }
            RoadsideTruth::Radar { name, px_m, py_m, theta_rad } => {
                c.radars.push(RadarCalibration {
                    radar: name,
                    extrinsics: RadarExtrinsicsFile {
                        px_m,
                        py_m,
                        theta_deg: theta_rad.to_degrees(),
                        sigma_px_m: None,
                        sigma_py_m: None,
                        sigma_theta_deg: None,
                        time_offset_s: None,
                        residual_rmse_m: None,
                    },
                    inliers: 0,
                    outliers: 0,
                })
            }
            _ => {}
        }
    }
    c
}
use infraloc_eval::mot::{Sequence, clear_mot, resample_tracks};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    let scenario = a.get(1).map_or("active-single-lane", String::as_str);
    let first: u64 = a.get(2).map_or(Ok(1), |s| s.parse())?;
    let last: u64 = a.get(3).map_or(Ok(first), |s| s.parse())?;
    let method = match a.get(4).map(String::as_str) {
        Some("thesis") => Method::Thesis,
        _ => Method::Infraloc,
    };
    let detail = a.iter().any(|s| s == "detail");
    let truecal = a.iter().any(|s| s == "truecal");
    let cfg_text = a.iter().find(|s| s.ends_with(".toml")).map(std::fs::read_to_string);
    let base: TrackerConfig = match cfg_text {
        Some(t) => infraloc_core::config::load(&t?)?,
        None => TrackerConfig::default(),
    };
    println!(
        "seed spur longest_s dur_s mota hota gospa nees nees_in_band ego_nees long_m lat_m base"
    );
    for seed in first..=last {
        let mut spec = ActiveSpec::embedded(scenario, seed, method)?;
        spec.tracker = TrackerConfig { method, ..base };
        let scenario = spec.scenario.clone().with_seed(seed);
        let sim = infraloc_sim::simulate(&scenario);
        let cal =
            if truecal { true_calibrations(&scenario) } else { calibrate_scenario(&scenario)? };
        let run = run_calibrated(&scenario, &sim, &cal, &spec.tracker, &spec.options)?;
        let s = &run.score;
        let m = &s.mot;
        println!(
            "{seed} {} {:.1} {:.1} {:.3} {:.3} {:.2} {:.1} {:.2} {:.1} {:.2} {:.2} {:?}",
            m.tracks.spurious_tracks,
            m.tracks.spurious_longest_s,
            m.tracks.spurious_track_duration_s,
            m.clear.mota,
            m.hota,
            m.gospa_mean,
            m.nees_mean.unwrap_or(f64::NAN),
            m.nees_in_band_fraction.unwrap_or(f64::NAN),
            s.ego.nees_mean.unwrap_or(f64::NAN),
            s.ego.rmse_long_m.unwrap_or(f64::NAN),
            s.ego.rmse_lat_m.unwrap_or(f64::NAN),
            s.base_station_coverage,
        );
        if a.iter().any(|s| s == "bias") {
            // Each sensor's detections of the stationary base station (within 5 m of it):
            // mean offset and spread, m (the front-ends' bias with this calibration).
            let base = sim.targets.iter().find(|t| t.class == "base_station");
            let pack = infraloc_eval::active::calibrated_pack(&scenario, &cal, method)?;
            let mut per: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
            for f in &sim.frames {
                let infraloc_core::pack::FrameOutcome::Scan(o) = pack.scan(f) else { continue };
                let Some(b) = base else { break };
                for d in &o.scan.detections {
                    let p = match d.measurement {
                        infraloc_core::track::DetectionMeasurement::Position {
                            position, ..
                        } => (position.x(), position.y()),
                        infraloc_core::track::DetectionMeasurement::Radar {
                            enu_from_radar,
                            range_m,
                            azimuth_rad,
                            ..
                        } => {
                            let q = enu_from_radar
                                * infraloc_core::frames::Point2::<infraloc_core::frames::Radar>::new(
                                    range_m * azimuth_rad.cos(),
                                    range_m * azimuth_rad.sin(),
                                );
                            (q.x(), q.y())
                        }
                    };
                    let e = (p.0 - b.x_m, p.1 - b.y_m);
                    if e.0.hypot(e.1) < 5.0 {
                        per.entry(d.sensor.to_string()).or_default().push(e);
                    }
                }
            }
            for (sensor, v) in per {
                let n = v.len() as f64;
                let (mx, my) = v.iter().fold((0.0, 0.0), |a, e| (a.0 + e.0 / n, a.1 + e.1 / n));
                let sd = (v.iter().map(|e| (e.0 - mx).powi(2) + (e.1 - my).powi(2)).sum::<f64>()
                    / n)
                    .sqrt();
                println!(
                    "  base station seen by {sensor}: {} dets, mean offset ({mx:.2}, {my:.2}) m, spread {sd:.2} m",
                    v.len()
                );
            }
        }
        if let Ok(id) = std::env::var("TRACE") {
            let mut last = -1.0;
            for r in run.tracks.iter().filter(|r| r.track_id.to_string() == id) {
                if r.t - last >= 0.5 {
                    println!(
                        "  trace {id} t {:.2} {:?} x {:.1} y {:.1} vx {:.2} sx {:.2}",
                        r.t,
                        r.status,
                        r.state[0],
                        r.state[1],
                        r.state[2],
                        r.cov[(0, 0)].sqrt()
                    );
                    last = r.t;
                }
            }
        }
        if !detail {
            continue;
        }
        let truth = truth_rows(&sim.targets);
        let times: Vec<f64> = truth.iter().map(|r| r.t_s).collect();
        let rows = resample_tracks(&track_rows(&run.tracks), &times, RESAMPLE_MAX_GAP_S);
        let seq = Sequence::new(&truth, &rows)?;
        let (_, pairs) = clear_mot(&seq, spec.options.mot_gate_m)?;
        let class: BTreeMap<String, String> =
            sim.targets.iter().map(|t| (t.target_id.to_string(), t.class.clone())).collect();
        let born: BTreeMap<u64, f64> = run.tracks.iter().rev().map(|r| (r.track_id, r.t)).collect();
        // Per track: its unmatched confirmed rows (t, nearest truth, distance, held by).
        let mut un: BTreeMap<usize, Vec<(f64, String, f64, Option<String>)>> = BTreeMap::new();
        for (step, sp) in seq.steps.iter().zip(&pairs) {
            for (k, tr) in step.tracks.iter().enumerate() {
                if tr.tentative || sp.iter().any(|p| p.track == k) {
                    continue;
                }
                let near = step
                    .truths
                    .iter()
                    .enumerate()
                    .map(|(i, o)| (i, (o.position.coords - tr.position.coords).norm()))
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                let (tid, d, held) = match near {
                    Some((i, d)) => {
                        let held = sp
                            .iter()
                            .find(|p| p.truth == i)
                            .map(|p| seq.track_ids[step.tracks[p.track].id].clone());
                        (seq.truth_ids[step.truths[i].id].clone(), d, held)
                    }
                    None => ("-".into(), f64::NAN, None),
                };
                un.entry(tr.id).or_default().push((step.t_s, tid, d, held));
            }
        }
        for (id, v) in un {
            let (t0, t1) = (v[0].0, v[v.len() - 1].0);
            if t1 - t0 <= 1.0 {
                continue;
            }
            let name = &seq.track_ids[id];
            let b = born.get(&name.parse::<u64>().unwrap_or(0)).copied().unwrap_or(f64::NAN);
            let last_row = run.tracks.iter().rfind(|r| r.track_id.to_string() == *name);
            println!(
                "  track {name} born {b:.1} unmatched {t0:.1}-{t1:.1} ({} rows) end {:?}",
                v.len(),
                last_row.map(|r| (r.t, r.class.clone(), r.state))
            );
            for (t, tid, d, held) in v.iter().step_by((v.len() / 4).max(1)) {
                let c = class.get(tid).map_or("-", String::as_str);
                // The two tracks' last rows at or before t: their d2 (4 dof) and sigmas.
                let row = |id: &str| {
                    run.tracks.iter().rfind(|r| r.t <= *t + 1e-9 && r.track_id.to_string() == id)
                };
                let pair = held.as_deref().and_then(|h| Some((row(name)?, row(h)?)));
                let extra = pair.map(|(a, b)| {
                    let d = infraloc_core::linalg::Vector::<4>::from_column_slice(&a.state)
                        - infraloc_core::linalg::Vector::<4>::from_column_slice(&b.state);
                    let s = a.cov + b.cov;
                    let d2 = s.try_inverse().map(|i| (d.transpose() * i * d)[0]);
                    let sig = |r: &infraloc_io::tracks::TrackRow| {
                        (r.cov[(0, 0)].sqrt(), r.cov[(1, 1)].sqrt(), r.cov[(2, 2)].sqrt())
                    };
                    format!(
                        "d2 {:?} dt {:.2} sig {:.2?} {:.2?} st {:?}/{:?}",
                        d2,
                        a.t - b.t,
                        sig(a),
                        sig(b),
                        a.status,
                        b.status
                    )
                });
                println!("    t {t:.1} nearest {tid} ({c}) {d:.1} m held by {held:?} {extra:?}");
            }
        }
    }
    Ok(())
}
