//! Why the vehicle does not find itself among the road's tracks: for one seed of a combined
//! scenario, at every road-track frame holding a track of the ego, the ego track's position
//! NIS (2 dof) against the fused localizer's prediction, the localizer's position sigma and its
//! true error. Diagnostic only (reads the truth).
//!
//! `cargo run --release -p infraloc-eval --example combined_nis -- SEED [SCENARIO]`
use infraloc_core::geo::LocalTangentPlane;
use infraloc_core::method::Method;
use infraloc_core::passive::config::RoadTrackConfig;
use infraloc_core::passive::{Localizer, SignMap};
use infraloc_core::stream::FrameData;
use infraloc_core::track::TrackerConfig;
use infraloc_eval::active::combined::{
    MKZ_TRACK_POINT_X_M, ego_track_ids, merge_by_time, road_track_frames,
};
use infraloc_eval::active::{calibrate_scenario, run_calibrated};
use infraloc_eval::mot::TrackEvalOptions;
use infraloc_eval::passive::draw_prior;
use infraloc_sim::{Scenario, simulate};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    let seed: u64 = a.get(1).map_or(Ok(1), |s| s.parse())?;
    let name = a.get(2).cloned().unwrap_or_else(|| "combined-realistic".into());
    let scenario = Scenario::embedded(&name)?.with_seed(seed);
    let sim = simulate(&scenario);
    let cal = calibrate_scenario(&scenario)?;
    let active = run_calibrated(
        &scenario,
        &sim,
        &cal,
        &TrackerConfig::default(),
        &TrackEvalOptions::default(),
    )?;
    let ego = ego_track_ids(&active.tracks, &sim.targets);
    let road = road_track_frames(&active.tracks);
    let mut cfg = infraloc_eval::passive::default_config()?;
    let ltp = LocalTangentPlane::new(sim.origin);
    draw_prior(&mut cfg, &ltp, &sim.truth[0], seed)?;
    cfg.road_tracks = Some(RoadTrackConfig {
        track_point_x_m: MKZ_TRACK_POINT_X_M,
        kinematic_match: true,
        ..RoadTrackConfig::default()
    });
    let map = SignMap::new(sim.signs.clone()).map_err(|id| format!("duplicate {id}"))?;
    let mut loc = Localizer::new(cfg, map, &ltp, Method::Infraloc)?;
    let log = sim.frames.iter().cloned().map(Ok::<_, std::convert::Infallible>);
    let mut k = 0usize;
    for f in merge_by_time(log, road).filter_map(Result::ok) {
        if let FrameData::RoadTracks(tracks) = &f.data {
            let est = *loc.estimate();
            let i = sim.truth.partition_point(|s| s.stamp < f.stamp).min(sim.truth.len() - 1);
            let truth = &sim.truth[i];
            for t in tracks.iter().filter(|t| ego.contains(&t.track_id)) {
                let (c, s) = (est.mean[3].cos(), est.mean[3].sin());
                let px = est.mean[0] + c * MKZ_TRACK_POINT_X_M;
                let py = est.mean[1] + s * MKZ_TRACK_POINT_X_M;
                let d = [t.position.x() - px, t.position.y() - py];
                let sxx = est.cov[(0, 0)] + t.cov[(0, 0)];
                let sxy = est.cov[(0, 1)] + t.cov[(0, 1)];
                let syy = est.cov[(1, 1)] + t.cov[(1, 1)];
                let det = sxx * syy - sxy * sxy;
                let nis = (d[0] * d[0] * syy - 2.0 * d[0] * d[1] * sxy + d[1] * d[1] * sxx) / det;
                let own_err = (est.mean[0] - truth.x_m).hypot(est.mean[1] - truth.y_m);
                let trk_err = (t.position.x()
                    - truth.x_m
                    - truth.yaw_rad.cos() * MKZ_TRACK_POINT_X_M)
                    .hypot(t.position.y() - truth.y_m - truth.yaw_rad.sin() * MKZ_TRACK_POINT_X_M);
                if k.is_multiple_of(25) {
                    println!(
                        "t {:7.2} x {:6.1} | own sigma {:5.2} err {:5.2} | track {} {:?} sigma {:5.2} err {:5.2} | nis2 {:8.1} | v own {:5.2} trk {:5.2}",
                        f.stamp.as_secs_f64(),
                        truth.x_m,
                        (0.5 * (est.cov[(0, 0)] + est.cov[(1, 1)])).sqrt(),
                        own_err,
                        t.track_id,
                        t.status,
                        (0.5 * (t.cov[(0, 0)] + t.cov[(1, 1)])).sqrt(),
                        trk_err,
                        nis,
                        est.mean[2],
                        t.velocity.x().hypot(t.velocity.y())
                    );
                }
                k += 1;
            }
        }
        loc.push(f);
    }
    println!("{k} ego-track samples; stats {:?}", loc.stats());
    Ok(())
}
