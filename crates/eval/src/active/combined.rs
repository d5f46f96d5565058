//! The vehicle fusing the road's track of itself (issue 9 item 5; docs/design.md 6): on a road
//! with both coded signs and packs (`combined`), the ego vehicle's passive localizer runs three
//! ways on the same log:
//!
//! * **passive-only**: signs (camera + radar) with CAN and IMU;
//! * **road-only**: no signs (the sign camera and the radar left out of its configuration),
//!   CAN and IMU with the road's tracks (the pack's tracks CSV as road-track frames);
//! * **fused**: both.
//!
//! Each starts from the same coarse prior, drawn around the first true state with the
//! configuration's own sigmas ([`crate::passive::draw_prior`]: the last GNSS fix before the
//! outage, 3 m per axis in `examples/config/passive.toml`), and is scored over the same window
//! (from the first sign passed to the end, [`crate::passive::evaluation_start`]). The road's
//! tracks come from the active chain of the same log ([`super::run_calibrated`]).

use infraloc_core::geo::LocalTangentPlane;
use infraloc_core::method::Method;
use infraloc_core::metrics::ErrorStats;
use infraloc_core::passive::config::RoadTrackConfig;
use infraloc_core::passive::{Localizer, LocalizerConfig, LocalizerStats, SignMap};
use std::collections::{BTreeMap, BTreeSet};

use infraloc_core::stream::{FrameData, SensorFrame, SensorId};
use infraloc_core::time::Timestamp;
use infraloc_core::track::TrackerConfig;
use infraloc_io::tracks::TrackRow;
use infraloc_sim::{Scenario, SimOutput, TargetTruth, simulate};

use super::score::EGO_TARGET_ID;
use super::{calibrate_scenario, run_calibrated};
use crate::error::EvalError;
use crate::mot::TrackEvalOptions;
use crate::passive::{draw_prior, evaluation_start};
use crate::score::score_estimates;

/// The sensor id of the road-track frames made from a tracks CSV.
pub const ROAD_TRACKS_SENSOR: &str = "road_tracks";

/// The embedded scenarios with signs and packs on one road.
pub const COMBINED_SCENARIOS: [&str; 2] = ["combined", "combined-realistic"];

/// Farthest a track may lie (median over its rows) from its nearest true road user and still be
/// that road user's track, m: the far-field bias of the thesis' poorly calibrated cameras reaches
/// a few metres (up to 4.5 m measured beyond x = 200 m), a lane and a half more is no road
/// user's. Evaluation only: the localizer never sees it.
pub const TRACK_OF_NO_ONE_M: f64 = 10.0;

/// Where the road-side cameras' point (the box centre on the ground) lies ahead of the centre of
/// mass of the ego vehicle, m: a Lincoln MKZ's box centre is 0.32 m behind it (2017 MKZ
/// specifications; `active-base.toml`'s vehicle), a figure of the vehicle's spec sheet that the
/// integrator writes into `[road_tracks] track_point_x_m`.
pub const MKZ_TRACK_POINT_X_M: f64 = -0.32;

/// The rows of a tracks CSV (time order) as the stream's road-track frames: the rows of one
/// instant (equal `t`, consecutive) form one frame.
pub fn road_track_frames(rows: &[TrackRow]) -> Vec<SensorFrame> {
    let mut frames: Vec<SensorFrame> = Vec::new();
    for r in rows {
        let stamp = Timestamp::from_secs_f64(r.t);
        match frames.last_mut() {
            Some(SensorFrame { stamp: s, data: FrameData::RoadTracks(ts), .. }) if *s == stamp => {
                ts.push(r.to_road_track())
            }
            _ => frames.push(SensorFrame {
                stamp,
                sensor: SensorId::new(ROAD_TRACKS_SENSOR),
                data: FrameData::RoadTracks(vec![r.to_road_track()]),
            }),
        }
    }
    frames
}

/// Merges road-track frames (time order) into a log's frames (arrival order; each a `Result`,
/// as a log reader yields them) by time: each road frame goes before the first log frame stamped
/// at or after it, the rest at the end (what `infraloc locate --road-tracks` does). An error of
/// the log passes through in its place.
pub fn merge_by_time<E>(
    log: impl IntoIterator<Item = Result<SensorFrame, E>>,
    road: Vec<SensorFrame>,
) -> impl Iterator<Item = Result<SensorFrame, E>> {
    let mut road = road.into_iter().peekable();
    let mut log = log.into_iter();
    let mut pending: Option<Result<SensorFrame, E>> = None;
    std::iter::from_fn(move || {
        if pending.is_none() {
            pending = log.next();
        }
        let next_road = match &pending {
            Some(Ok(f)) => road.next_if(|r| r.stamp <= f.stamp),
            Some(Err(_)) => None,
            None => road.next(),
        };
        next_road.map(Ok).or_else(|| pending.take())
    })
}

/// A simulation's frames with the road's merged in ([`merge_by_time`] on frames that cannot
/// fail).
fn with_road(frames: &[SensorFrame], road: Vec<SensorFrame>) -> impl Iterator<Item = SensorFrame> {
    let log = frames.iter().cloned().map(Ok::<_, std::convert::Infallible>);
    merge_by_time(log, road).filter_map(Result::ok)
}

/// One localizer run's figures.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FusionFigures {
    /// Errors over the window.
    pub errors: ErrorStats,
    /// What the localizer counted (road frames fused, gated, ambiguous ...).
    pub stats: LocalizerStats,
    /// Frames matched to a track that is not the ego's (see [`ego_track_ids`]).
    pub wrong_matches: u64,
}

/// The three ways on one log.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CombinedRun {
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Signs with CAN and IMU.
    pub passive_only: FusionFigures,
    /// The road's tracks with CAN and IMU, no signs.
    pub road_only: FusionFigures,
    /// Both.
    pub fused: FusionFigures,
    /// Road-track frames offered (the pack's scans).
    pub road_frames: usize,
}

/// Runs the passive localizer (infraloc method) on `frames` with `cfg` and scores it.
fn localize(
    sim: &SimOutput,
    cfg: LocalizerConfig,
    frames: impl IntoIterator<Item = SensorFrame>,
    ego_tracks: &BTreeSet<u64>,
) -> Result<FusionFigures, EvalError> {
    let ltp = LocalTangentPlane::new(sim.origin);
    let map = SignMap::new(sim.signs.clone()).map_err(|id| EvalError::DuplicateSign { id })?;
    let mut loc = Localizer::new(cfg, map, &ltp, Method::Infraloc)?;
    let estimates = loc.run(frames);
    let start = evaluation_start(&sim.truth, &sim.signs);
    let errors = score_estimates(&estimates, &sim.truth, start).stats;
    let wrong_matches = loc
        .self_matchers()
        .values()
        .flat_map(|m| m.matches())
        .filter(|(id, _)| !ego_tracks.contains(id))
        .map(|(_, n)| n)
        .sum();
    Ok(FusionFigures { errors, stats: loc.stats().clone(), wrong_matches })
}

/// The track ids that are the ego's: the ego is the nearest true road user (box centre, the
/// multi-target truth at the nearest instant) to most of the track's rows, and the median
/// distance to it is within [`TRACK_OF_NO_ONE_M`]. A biased track of the ego (a poorly
/// calibrated camera's far field) is still the ego's; a neighbour's or a spurious one is not.
/// Evaluation only.
pub fn ego_track_ids(rows: &[TrackRow], targets: &[TargetTruth]) -> BTreeSet<u64> {
    // The truth instants, each with its road users.
    let mut instants: Vec<(Timestamp, Vec<&TargetTruth>)> = Vec::new();
    for t in targets {
        match instants.last_mut() {
            Some((stamp, users)) if *stamp == t.stamp => users.push(t),
            _ => instants.push((t.stamp, vec![t])),
        }
    }
    // Per track: rows nearest the ego, rows in all, distances to the ego.
    let mut per_track: BTreeMap<u64, (usize, usize, Vec<f64>)> = BTreeMap::new();
    for r in rows {
        let stamp = Timestamp::from_secs_f64(r.t);
        let i = instants.partition_point(|(s, _)| *s < stamp);
        let near = [i.checked_sub(1), Some(i)]
            .into_iter()
            .flatten()
            .filter_map(|k| instants.get(k))
            .min_by_key(|(s, _)| (s.as_nanos() - stamp.as_nanos()).abs());
        let Some((_, users)) = near else { continue };
        let d = |u: &TargetTruth| (r.state[0] - u.x_m).hypot(r.state[1] - u.y_m);
        let nearest = users.iter().min_by(|a, b| d(a).total_cmp(&d(b)));
        let entry = per_track.entry(r.track_id).or_default();
        entry.1 += 1;
        if let Some(u) = nearest.filter(|u| u.target_id == EGO_TARGET_ID) {
            entry.0 += 1;
            entry.2.push(d(u));
        }
    }
    per_track
        .into_iter()
        .filter(|(_, (ego_nearest, all, d))| {
            2 * ego_nearest > *all && crate::passive::median(&mut d.clone()) <= TRACK_OF_NO_ONE_M
        })
        .map(|(id, _)| id)
        .collect()
}

/// The three ways on `scenario` with `seed`; `base` is the passive configuration (its prior is
/// drawn anew), `tracker` the pack's tracker.
///
/// # Errors
/// As the active chain and the localizer's construction; [`EvalError::Experiment`] for a
/// simulation without truth.
pub fn run_combined(
    scenario: &Scenario,
    seed: u64,
    base: &LocalizerConfig,
    tracker: &TrackerConfig,
) -> Result<CombinedRun, EvalError> {
    let scenario = scenario.clone().with_seed(seed);
    let sim = simulate(&scenario);
    let calibrations = calibrate_scenario(&scenario)?;
    let active =
        run_calibrated(&scenario, &sim, &calibrations, tracker, &TrackEvalOptions::default())?;
    let road = road_track_frames(&active.tracks);
    let road_frames = road.len();
    let ego = ego_track_ids(&active.tracks, &sim.targets);
    let first = sim.truth.first().ok_or_else(|| {
        EvalError::Experiment(format!("{}: the simulation produced no truth", scenario.name()))
    })?;
    let mut cfg = base.clone();
    draw_prior(&mut cfg, &LocalTangentPlane::new(sim.origin), first, seed)?;
    cfg.road_tracks = None;
    let passive_only = localize(&sim, cfg.clone(), sim.frames.iter().cloned(), &ego)?;
    // The ego is the one moving road user the packs see here (the base station stands still):
    // the kinematic match cannot take another's track (see `RoadTrackConfig::kinematic_match`).
    cfg.road_tracks = Some(RoadTrackConfig {
        track_point_x_m: MKZ_TRACK_POINT_X_M,
        kinematic_match: true,
        ..cfg.road_tracks.clone().unwrap_or_default()
    });
    let fused = localize(&sim, cfg.clone(), with_road(&sim.frames, road.clone()), &ego)?;
    cfg.sign_camera = None;
    cfg.radar = None;
    let road_only = localize(&sim, cfg, with_road(&sim.frames, road), &ego)?;
    Ok(CombinedRun {
        scenario: scenario.name().to_string(),
        seed,
        passive_only,
        road_only,
        fused,
        road_frames,
    })
}

/// One way's medians over seeds.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct WayFigures {
    /// Median horizontal RMSE `sqrt(long^2 + lat^2)`, m.
    pub rmse_m: f64,
    /// Median longitudinal RMSE, m.
    pub rmse_long_m: f64,
    /// Median lateral RMSE, m.
    pub rmse_lat_m: f64,
    /// Median count of road-track frames fused.
    pub road_fixes: f64,
    /// Frames matched to another road user's track, summed over the seeds.
    pub wrong_matches: u64,
}

/// The three ways over seeds.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CombinedSummary {
    /// Scenario name.
    pub scenario: String,
    /// Seeds that ran.
    pub seeds: usize,
    /// Seeds that failed, with the reason.
    pub failed_seeds: Vec<(u64, String)>,
    /// Signs only.
    pub passive_only: WayFigures,
    /// The road's track only.
    pub road_only: WayFigures,
    /// Both.
    pub fused: WayFigures,
    /// Median road-track frames offered.
    pub road_frames: f64,
    /// `fused.rmse_m / min(passive_only.rmse_m, road_only.rmse_m)` (issue 9's target: at most
    /// 0.7).
    pub fused_over_best: f64,
}

impl CombinedSummary {
    /// The summary of each seed's run (or failure).
    pub fn of(scenario: &str, runs: &[(u64, Result<CombinedRun, EvalError>)]) -> Self {
        let ok: Vec<&CombinedRun> = runs.iter().filter_map(|(_, r)| r.as_ref().ok()).collect();
        let failed_seeds = runs
            .iter()
            .filter_map(|(seed, r)| r.as_ref().err().map(|e| (*seed, e.to_string())))
            .collect();
        let med = |f: &dyn Fn(&CombinedRun) -> f64| {
            crate::passive::median(&mut ok.iter().map(|r| f(r)).collect::<Vec<_>>())
        };
        let way = |w: fn(&CombinedRun) -> &FusionFigures| WayFigures {
            rmse_m: med(&|r| w(r).errors.rmse_long_m.hypot(w(r).errors.rmse_lat_m)),
            rmse_long_m: med(&|r| w(r).errors.rmse_long_m),
            rmse_lat_m: med(&|r| w(r).errors.rmse_lat_m),
            road_fixes: med(&|r| w(r).stats.road_fixes as f64),
            wrong_matches: ok.iter().map(|r| w(r).wrong_matches).sum(),
        };
        let (passive_only, road_only, fused) =
            (way(|r| &r.passive_only), way(|r| &r.road_only), way(|r| &r.fused));
        Self {
            scenario: scenario.to_string(),
            seeds: ok.len(),
            failed_seeds,
            passive_only,
            road_only,
            fused,
            road_frames: med(&|r| r.road_frames as f64),
            fused_over_best: fused.rmse_m / passive_only.rmse_m.min(road_only.rmse_m),
        }
    }
}

/// [`run_combined`] over seeds `1..=seeds` of each of [`COMBINED_SCENARIOS`] on `threads`
/// threads with the default passive configuration and tracker; `progress(done, total)`.
///
/// # Errors
/// [`EvalError::Sim`] or [`EvalError::Config`] if an embedded scenario or configuration does
/// not load (a failing seed is counted in its summary instead).
pub fn combined_monte_carlo(
    seeds: u64,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Vec<CombinedSummary>, EvalError> {
    let base = crate::passive::default_config()?;
    let tracker = TrackerConfig::default();
    let scenarios: Vec<Scenario> =
        COMBINED_SCENARIOS.iter().map(|n| Scenario::embedded(n)).collect::<Result<_, _>>()?;
    let jobs: Vec<(usize, u64)> =
        (0..scenarios.len()).flat_map(|i| (1..=seeds).map(move |s| (i, s))).collect();
    let runs = super::experiment::parallel_map(&jobs, threads, progress, |&(i, seed)| {
        run_combined(&scenarios[i], seed, &base, &tracker)
    });
    let mut per: Vec<Vec<(u64, Result<CombinedRun, EvalError>)>> =
        scenarios.iter().map(|_| Vec::new()).collect();
    for ((i, seed), r) in jobs.into_iter().zip(runs) {
        per[i].push((seed, r));
    }
    Ok(scenarios.iter().zip(per).map(|(s, runs)| CombinedSummary::of(s.name(), &runs)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use infraloc_core::stream::FrameData;

    fn frame(t_ms: i64, sensor: &str) -> SensorFrame {
        SensorFrame {
            stamp: Timestamp::from_nanos(t_ms * 1_000_000),
            sensor: SensorId::new(sensor),
            data: FrameData::RoadTracks(vec![]),
        }
    }

    #[test]
    fn road_frames_merge_before_the_first_later_log_frame() {
        let road = vec![frame(5, "r"), frame(10, "r"), frame(25, "r"), frame(40, "r")];
        let log: Vec<Result<SensorFrame, &str>> =
            vec![Ok(frame(10, "a")), Ok(frame(30, "a")), Err("bad"), Ok(frame(20, "a"))];
        let got: Vec<(i64, String)> = merge_by_time(log, road)
            .map(|f| match f {
                Ok(f) => (f.stamp.as_nanos() / 1_000_000, f.sensor.as_str().to_string()),
                Err(e) => (-1, e.to_string()),
            })
            .collect();
        let want = [
            (5, "r"),
            (10, "r"),
            (10, "a"),
            (25, "r"),
            (30, "a"),
            (-1, "bad"),
            (20, "a"),
            (40, "r"),
        ];
        let want: Vec<(i64, String)> = want.iter().map(|(t, s)| (*t, s.to_string())).collect();
        assert_eq!(got, want);
    }

    /// One seed of `combined`: the passive localizer finds itself from the signs, the road's
    /// tracks reach it, and every way gives finite figures scored over the same window.
    #[test]
    fn one_combined_seed_runs_three_ways() {
        let scenario = Scenario::embedded("combined").unwrap();
        let base = crate::passive::default_config().unwrap();
        let r = run_combined(&scenario, 1, &base, &TrackerConfig::default()).unwrap();
        for (way, w) in [("passive", &r.passive_only), ("road", &r.road_only), ("fused", &r.fused)]
        {
            let e = &w.errors;
            eprintln!(
                "{way}: long {:.3} lat {:.3} m; road fixes {} of {}, too uncertain {}, \
                 ambiguous {}, unmatched {}, wrong matches {}",
                e.rmse_long_m,
                e.rmse_lat_m,
                w.stats.road_fixes,
                r.road_frames,
                w.stats.road_too_uncertain,
                w.stats.road_ambiguous,
                w.stats.road_unmatched,
                w.wrong_matches
            );
        }
        assert!(r.road_frames > 100, "{}", r.road_frames);
        let p = &r.passive_only.errors;
        assert!(p.samples > 100 && p.rmse_long_m < 0.5 && p.rmse_lat_m < 0.5, "{p:?}");
        assert_eq!(r.passive_only.stats.road_frames, 0);
        assert_eq!(r.fused.stats.road_frames as usize, r.road_frames);
        // Without signs the vehicle finds itself on the road (kinematic signature) and fuses it,
        // never another road user's track.
        assert!(r.road_only.stats.road_fixes > 100, "{:?}", r.road_only.stats);
        for w in [&r.road_only, &r.fused] {
            assert_eq!(w.wrong_matches, 0);
            assert!(w.errors.samples > 100, "{:?}", w.errors);
            assert!(w.errors.rmse_long_m.is_finite() && w.errors.rmse_lat_m.is_finite());
        }
    }
}

#[cfg(test)]
mod medians {
    use super::*;

    /// The medians of issue 9 item 5 (not a test: a measurement, seconds per seed in the dev
    /// profile): `cargo test -p infraloc-eval --lib combined_medians -- --ignored --nocapture`,
    /// seeds `1..=INFRALOC_COMBINED_SEEDS` (default 20).
    #[test]
    #[ignore]
    fn combined_medians() {
        let seeds = std::env::var("INFRALOC_COMBINED_SEEDS").ok().and_then(|s| s.parse().ok());
        let threads = std::env::var("INFRALOC_COMBINED_THREADS").ok().and_then(|s| s.parse().ok());
        let summaries =
            combined_monte_carlo(seeds.unwrap_or(20), threads.unwrap_or(1), &|_, _| {}).unwrap();
        println!("{}", serde_json::to_string_pretty(&summaries).unwrap());
    }

    /// As [`combined_medians`] over the first `INFRALOC_COMBINED_SEEDS` seeds whose road-side
    /// calibration converges (main's `cam1` PnP fails on most seeds, issue 9; the seeds are
    /// chosen by the calibration alone, before any localizer runs). Each run printed as it ends.
    #[test]
    #[ignore]
    fn combined_medians_calibrated_seeds() {
        let want: usize = std::env::var("INFRALOC_COMBINED_SEEDS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(20);
        let threads = std::env::var("INFRALOC_COMBINED_THREADS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(1);
        let base = crate::passive::default_config().unwrap();
        let tracker = TrackerConfig::default();
        for name in COMBINED_SCENARIOS {
            let scenario = Scenario::embedded(name).unwrap();
            let seeds: Vec<u64> = (1..)
                .filter(|&s| calibrate_scenario(&scenario.clone().with_seed(s)).is_ok())
                .take(want)
                .collect();
            println!("{name}: seeds {seeds:?}");
            let runs = super::super::experiment::parallel_map(&seeds, threads, &|_, _| {}, |&s| {
                let r = run_combined(&scenario, s, &base, &tracker);
                if let Ok(r) = &r {
                    let f = |w: &FusionFigures| {
                        format!(
                            "{:.3}/{:.3} fixes {} wrong {}",
                            w.errors.rmse_long_m,
                            w.errors.rmse_lat_m,
                            w.stats.road_fixes,
                            w.wrong_matches
                        )
                    };
                    println!(
                        "RUN {name} {s}: passive {} | road {} | fused {}",
                        f(&r.passive_only),
                        f(&r.road_only),
                        f(&r.fused)
                    );
                }
                r
            });
            let runs: Vec<_> = seeds.iter().copied().zip(runs).collect();
            println!(
                "{}",
                serde_json::to_string_pretty(&CombinedSummary::of(name, &runs)).unwrap()
            );
        }
    }
}
