//! Prints statistics of the embedded scenarios (or of the scenario files given as arguments):
//! frame counts, camera detections, radar returns from signs and how many pass the thesis'
//! velocity filter (section 3.1.3), and the simulation time.
//!
//! `cargo run --release -p infraloc-sim --example sim_stats [scenario.toml ...]`

use std::collections::BTreeMap;
use std::time::Instant;

use infraloc_core::stream::{FrameData, TruthState};
use infraloc_sim::{Scenario, simulate};

fn truth_at(truth: &[TruthState], stamp_ns: i64) -> &TruthState {
    let i = truth.partition_point(|t| t.stamp.as_nanos() < stamp_ns);
    &truth[i.min(truth.len() - 1)]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scenarios: Vec<Scenario> = if args.is_empty() {
        infraloc_sim::embedded_scenarios()
            .iter()
            .map(|(n, _)| Scenario::embedded(n).expect("embedded scenario"))
            .collect()
    } else {
        args.iter().map(|p| Scenario::from_path(p).unwrap_or_else(|e| panic!("{p}: {e}"))).collect()
    };
    for sc in &scenarios {
        let t0 = Instant::now();
        let out = simulate(sc);
        let dt = t0.elapsed();
        let mut kinds: BTreeMap<&str, usize> = BTreeMap::new();
        for f in &out.frames {
            *kinds.entry(f.data.kind()).or_default() += 1;
        }
        let mut cam = 0usize;
        let mut cam_ids: BTreeMap<String, usize> = BTreeMap::new();
        let (mut obj_sign, mut obj_pass, mut obj_other) = (0usize, 0usize, 0usize);
        // Per map sign: radar detections and the closest / farthest detection range.
        let mut per_sign = vec![(0usize, f64::INFINITY, 0.0f64); out.signs.len()];
        let radar = sc.config().sensors.radar.as_ref();
        let sigma = radar.map_or(0.1, |r| r.range_rate_sigma_mps);
        for f in &out.frames {
            match &f.data {
                FrameData::SignDetections(d) => {
                    cam += d.len();
                    for x in d {
                        *cam_ids.entry(x.code_id.clone()).or_default() += 1;
                    }
                }
                FrameData::RadarObjects(objs) => {
                    let r = radar.expect("radar");
                    let tr = truth_at(&out.truth, f.stamp.as_nanos());
                    let (s, c) = tr.yaw_rad.sin_cos();
                    let (mx, my) = (r.mount.x_m, r.mount.y_m);
                    let px = tr.x_m + c * mx - s * my;
                    let py = tr.y_m + s * mx + c * my;
                    let yaw = tr.yaw_rad + r.mount.yaw_deg.to_radians();
                    for o in objs {
                        let p = o.point;
                        let ex = px + p.range_m * (yaw + p.azimuth_rad).cos();
                        let ey = py + p.range_m * (yaw + p.azimuth_rad).sin();
                        let near = out.signs.iter().position(|sg| {
                            (sg.position.x() - ex).hypot(sg.position.y() - ey) < 1.5
                        });
                        if let Some(k) = near {
                            let e = &mut per_sign[k];
                            e.0 += 1;
                            e.1 = e.1.min(p.range_m);
                            e.2 = e.2.max(p.range_m);
                            obj_sign += 1;
                            let gate = (p.range_rate_mps
                                + tr.speed_mps
                                    * (p.azimuth_rad + r.mount.yaw_deg.to_radians()).cos())
                            .abs();
                            if gate < 3.0 * sigma {
                                obj_pass += 1;
                            }
                        } else {
                            obj_other += 1;
                        }
                    }
                }
                _ => {}
            }
        }
        let end = out.info.end.as_secs_f64();
        let last = out.truth.last().expect("truth");
        println!(
            "{:24} {:6.1} s  end ({:7.1}, {:6.1}) v {:5.2}  frames {:6}  {:?}",
            sc.name(),
            end,
            last.x_m,
            last.y_m,
            last.speed_mps,
            out.frames.len(),
            kinds
        );
        println!(
            "{:24} camera detections {cam} {:?}; radar sign objects {obj_sign}, pass 3-sigma \
             Doppler gate {obj_pass} ({:.0} %), other objects {obj_other}; simulated in {:.1} ms",
            "",
            cam_ids,
            100.0 * obj_pass as f64 / obj_sign.max(1) as f64,
            dt.as_secs_f64() * 1e3
        );
        let ps: Vec<String> = out
            .signs
            .iter()
            .zip(&per_sign)
            .map(|(s, (n, lo, hi))| format!("{}: {n} in {lo:.1}-{hi:.1} m", s.id))
            .collect();
        println!("{:24} radar per sign: {}", "", ps.join(", "));
    }
}
