//! Where along the road the ego's track goes wrong: per seed, each camera's calibrated centre
//! error (and the radar's extrinsics error) against the simulator's as-built truth, and the
//! ego track's mean along-track error per 20 m of road; over the seeds, per bin, the mean and
//! RMS along-track error, the mean across-track error, the mean position NEES of the reported
//! covariance and its mean along-track sigma. The truth is used for scoring only.
//!
//! `cargo run --release -p infraloc-eval --example active_error_profile -- SEEDS SCENARIO
//! [truecal] [noradar]`: `truecal` gives the packs the simulator's true calibration (what the
//! tracker does without calibration error), `noradar` leaves the radars out.
use infraloc_core::track::TrackerConfig;
use infraloc_eval::active::experiment::parallel_map;
use infraloc_eval::active::score::track_rows;
use infraloc_eval::active::{calibrate_scenario, run_calibrated};
use infraloc_eval::mot::TrackEvalOptions;
use infraloc_eval::mot::resample::resample_tracks;
use infraloc_sim::{RoadsideTruth, Scenario, simulate};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    let seeds: u64 = a.get(1).map_or(Ok(5), |s| s.parse())?;
    let name = a.get(2).cloned().unwrap_or("active-single-lane".into());
    let scenario = Scenario::embedded(&name)?;
    let truecal = a.iter().any(|s| s == "truecal");
    let jobs: Vec<u64> = (1..=seeds).collect();
    const BIN: f64 = 20.0;
    const NB: usize = 16;
    let res = parallel_map(&jobs, 2, &|_, _| {}, |&seed| {
        let sc = scenario.clone().with_seed(seed);
        let sim = simulate(&sc);
        let cal = if truecal {
            infraloc_eval::active::calibrate::true_calibrations(&sc)
        } else {
            calibrate_scenario(&sc).map_err(|e| e.to_string())?
        };
        let mut cal = cal;
        if a.iter().any(|s| s == "noradar") {
            for r in std::mem::take(&mut cal.radars) {
                cal.uncalibrated.push(infraloc_eval::active::Uncalibrated {
                    sensor: r.radar,
                    reason: "off".into(),
                });
            }
        }
        // camera centre errors
        let mut cerr = Vec::new();
        for t in infraloc_sim::roadside_truth(&sc) {
            if let RoadsideTruth::Camera { ref name, enu_from_optical, .. } = t {
                if let Some(c) = cal.cameras.iter().find(|c| c.camera == *name) {
                    let o = c.pose.enu_from_optical().origin();
                    let p = enu_from_optical.origin();
                    cerr.push(format!(
                        "{name}:{:+.2},{:+.2},{:+.2}",
                        o.x() - p.x(),
                        o.y() - p.y(),
                        o.z() - p.z()
                    ));
                } else {
                    cerr.push(format!("{name}:uncal"));
                }
            }
            if let RoadsideTruth::Radar { name, px_m, py_m, theta_rad } = t
                && let Some(r) = cal.radars.iter().find(|r| r.radar == name)
            {
                cerr.push(format!(
                    "{name}:{:+.2},{:+.2},{:+.2}deg",
                    r.extrinsics.px_m - px_m,
                    r.extrinsics.py_m - py_m,
                    r.extrinsics.theta_deg - theta_rad.to_degrees()
                ));
            }
        }
        let run = run_calibrated(
            &sc,
            &sim,
            &cal,
            &TrackerConfig::default(),
            &TrackEvalOptions::default(),
        )
        .map_err(|e| e.to_string())?;
        let ego: Vec<_> = sim.targets.iter().filter(|t| t.target_id == 0).collect();
        let times: Vec<f64> = ego.iter().map(|t| t.stamp.as_secs_f64()).collect();
        let rs = resample_tracks(&track_rows(&run.tracks), &times, 0.3);
        let mut bins = vec![(0.0f64, 0.0f64, 0.0f64, 0usize, 0.0f64, 0.0f64); NB];
        for t in &ego {
            let ts = t.stamp.as_secs_f64();
            let best = rs
                .iter()
                .filter(|r| (r.t_s - ts).abs() < 1e-6 && !r.tentative)
                .map(|r| (r.position.x() - t.x_m, r.position.y() - t.y_m, r.position_cov))
                .min_by(|a, b| a.0.hypot(a.1).total_cmp(&b.0.hypot(b.1)));
            let Some((dx, dy, pc)) = best else { continue };
            if dx.hypot(dy) > 10.0 {
                continue;
            }
            let (c, s) = (t.yaw_rad.cos(), t.yaw_rad.sin());
            let long = dx * c + dy * s;
            let lat = -dx * s + dy * c;
            let b = ((t.x_m + 60.0) / BIN).floor();
            if b < 0.0 || b as usize >= NB {
                continue;
            }
            let e = &mut bins[b as usize];
            e.0 += long;
            e.1 += long * long;
            e.2 += lat;
            e.3 += 1;
            if let Some(p) = pc {
                let v = nalgebra::Vector2::new(dx, dy);
                if let Some(i) = p.try_inverse() {
                    e.4 += (v.transpose() * i * v)[0];
                }
                let dir = nalgebra::Vector2::new(c, s);
                e.5 += (dir.transpose() * p * dir)[0].sqrt();
            }
        }
        Ok::<_, String>((seed, cerr, run.score.ego, bins))
    });
    let mut tot = vec![(0.0f64, 0.0f64, 0.0f64, 0usize, 0.0f64, 0.0f64); NB];
    for r in &res {
        match r {
            Ok((seed, cerr, ego, bins)) => {
                println!(
                    "seed {seed}: long {:.2} lat {:.2} nees {:.1} | {}",
                    ego.rmse_long_m.unwrap_or(f64::NAN),
                    ego.rmse_lat_m.unwrap_or(f64::NAN),
                    ego.nees_mean.unwrap_or(f64::NAN),
                    cerr.join(" ")
                );
                let line: Vec<String> =
                    bins.iter()
                        .map(|b| {
                            if b.3 > 0 { format!("{:+.1}", b.0 / b.3 as f64) } else { "  .".into() }
                        })
                        .collect();
                println!("   mean long by x bin: {}", line.join(" "));
                for (t, b) in tot.iter_mut().zip(bins) {
                    t.0 += b.0;
                    t.1 += b.1;
                    t.2 += b.2;
                    t.3 += b.3;
                    t.4 += b.4;
                    t.5 += b.5;
                }
            }
            Err(e) => println!("failed: {e}"),
        }
    }
    println!("x from      mean_long  rms_long  mean_lat  nees  sigma_long n");
    for (k, b) in tot.iter().enumerate() {
        if b.3 == 0 {
            continue;
        }
        let n = b.3 as f64;
        println!(
            "{:6.0} {:10.2} {:9.2} {:9.2} {:6.1} {:6.2} {}",
            k as f64 * BIN - 60.0,
            b.0 / n,
            (b.1 / n).sqrt(),
            b.2 / n,
            b.4 / n,
            b.5 / n,
            b.3
        );
    }
    Ok(())
}
