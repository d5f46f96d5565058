//! The active system's experiments (issue 9; thesis sections 4.4-4.5, Table 4.1;
//! docs/design.md 4): one run is a (scenario, seed, method) taken through the whole chain in
//! memory, exactly as a user runs it through the CLI:
//!
//! 1. simulate (`infraloc_sim::simulate`): the sensor frames, the multi-target truth and the
//!    calibration sessions;
//! 2. calibrate every road-side camera and radar from its sessions ([`calibrate`]: Zhang's
//!    intrinsics from the chessboard, planar PnP in RANSAC from the drive-through's control
//!    points, the radar's extrinsics from its pairs; never the simulator's true poses). A
//!    sensor that does not calibrate is a documented recovery, not a lost run: it is left out of
//!    the pack (its frames counted as unconfigured) and reported in
//!    [`Calibrations::uncalibrated`];
//! 3. resolve the pack config of [`site::mssp_text_of`] (the calibrated sensors) with those
//!    calibrations ([`calibrate::CalibratedFiles`]) and build the pack (`core::pack`);
//! 4. run the front-ends and the tracker over the frames in time order ([`chain`]);
//! 5. score the tracks against the multi-target truth ([`score`]).
//!
//! [`run_active`] does one run.
//!
//! ```no_run
//! use infraloc_core::method::Method;
//! use infraloc_eval::active::{ActiveSpec, run_active};
//! let run = run_active(&ActiveSpec::embedded("active-single-lane", 1, Method::Infraloc)?)?;
//! println!("ego long {:?} m, MOTA {:.3}", run.score.ego.rmse_long_m, run.score.mot.clear.mota);
//! # Ok::<(), infraloc_eval::EvalError>(())
//! ```

pub mod calibrate;
pub mod chain;
pub mod combined;
pub mod experiment;
pub mod score;
pub mod site;

use infraloc_core::config::load;
use infraloc_core::method::Method;
use infraloc_core::pack::config::MAX_CAMERA_FROM_UNIT_M;
use infraloc_core::pack::{Pack, PackConfig};
use infraloc_core::track::{Tracker, TrackerConfig};
use infraloc_io::tracks::TrackRow;
use infraloc_sim::{Scenario, SimOutput, simulate};

pub use calibrate::{
    CalibratedFiles, CalibrationVehicle, Calibrations, CameraCalibration, RadarCalibration,
    SiteCamera, Uncalibrated, calibrate_cameras, calibrate_radar_session,
};
pub use chain::{ChainStats, TrackChain, track_frames};
pub use combined::{CombinedRun, run_combined};
pub use experiment::{ActiveSummary, MonteCarlo, run_methods};
pub use score::{ActiveScore, EgoFigures, score_active};

use crate::error::EvalError;
use crate::mot::TrackEvalOptions;

/// The directory name the in-memory pack config refers to for its calibration files (as
/// `infraloc simulate` names `LOG.calib/` relative to the pack file).
const CALIB_DIR: &str = "calib";

/// One active run to make.
#[derive(Debug, Clone)]
pub struct ActiveSpec {
    /// The scenario (its seed is replaced by `seed`).
    pub scenario: Scenario,
    /// The simulation seed.
    pub seed: u64,
    /// The tracker configuration (its `method` says which method runs).
    pub tracker: TrackerConfig,
    /// The scoring options (GOSPA's cut-off, the match gate).
    pub options: TrackEvalOptions,
}

impl ActiveSpec {
    /// An embedded scenario with the default tracker of `method` and the default scoring.
    ///
    /// # Errors
    /// [`EvalError::Sim`] for an unknown scenario.
    pub fn embedded(name: &str, seed: u64, method: Method) -> Result<Self, EvalError> {
        Ok(Self {
            scenario: Scenario::embedded(name)?,
            seed,
            tracker: TrackerConfig { method, ..TrackerConfig::default() },
            options: TrackEvalOptions::default(),
        })
    }
}

/// What one run gave.
#[derive(Debug, Clone)]
pub struct ActiveRun {
    /// The scenario's name.
    pub scenario: String,
    /// The seed.
    pub seed: u64,
    /// The method that ran.
    pub method: Method,
    /// Each camera's and radar's calibration.
    pub calibrations: Calibrations,
    /// What the chain did.
    pub chain: ChainStats,
    /// The scores.
    pub score: ActiveScore,
    /// Every track row, in scan order (the tracks CSV's rows: the road's tracks the vehicle
    /// can fuse).
    pub tracks: Vec<TrackRow>,
}

/// The pack a user builds for `scenario` from the calibrations of its cameras and radars: the
/// sensors of [`Calibrations::uncalibrated`] are left out of the pack config.
///
/// # Errors
/// [`EvalError::Core`] for a pack config that does not resolve (a camera without
/// calibration that is not listed as uncalibrated, a calibrated centre far from its pole, no
/// sensor left).
pub fn calibrated_pack(
    scenario: &Scenario,
    calibrations: &Calibrations,
    method: Method,
) -> Result<Pack, EvalError> {
    calibrated_pack_of(scenario, calibrations, method, None)
}

/// [`calibrated_pack`] of one pack of a corridor (`pack`: the poles whose `pack` it is), or of
/// every pole (`None`).
pub fn calibrated_pack_of(
    scenario: &Scenario,
    calibrations: &Calibrations,
    method: Method,
    pack: Option<&str>,
) -> Result<Pack, EvalError> {
    let skipped = |name: &str| calibrations.uncalibrated.iter().any(|u| u.sensor == name);
    let corrected =
        |name: &str| calibrations.cameras.iter().any(|c| c.camera == name && c.contact_corrected);
    let text = site::mssp_text_of(
        scenario,
        CALIB_DIR,
        &site::SiteSensors {
            calibrated: &|name| !skipped(name),
            contact_corrected: &corrected,
            pack,
        },
    );
    let cfg: PackConfig = load(&text)?;
    let resolved = cfg.resolve(&mut CalibratedFiles::new(CALIB_DIR, calibrations))?;
    Ok(Pack::with_method(resolved, method))
}

/// Calibrates `scenario`'s cameras and radars from its simulated sessions (the image sizes of
/// the cameras' datasheets, as the scenario's poles state them). A sensor that does not
/// calibrate goes to [`Calibrations::uncalibrated`] with its error.
///
/// # Errors
/// [`EvalError::Experiment`] for a scenario without a `[calibration]`, or when no sensor
/// calibrates.
pub fn calibrate_scenario(scenario: &Scenario) -> Result<Calibrations, EvalError> {
    let data = infraloc_sim::calibration_data(scenario).ok_or_else(|| {
        EvalError::Experiment(format!("scenario `{}` has no [calibration]", scenario.name()))
    })?;
    let cfg = scenario.config();
    let road = infraloc_sim::road_at(scenario);
    let cameras = calibrate_cameras(&data, |name| {
        let pole = cfg.poles.iter().find(|p| p.camera.as_ref().is_some_and(|c| c.name == name))?;
        let c = pole.camera.as_ref()?;
        let (foot, _) = road(pole.s_m, pole.offset_m);
        Some(SiteCamera {
            image_size: (c.image_width_px, c.image_height_px),
            vehicle: site::calibration_vehicle(scenario, name),
            pole: Some((foot, MAX_CAMERA_FROM_UNIT_M)),
            centre: Some(site::planned_centre(scenario, name)?),
        })
    });
    // The site plan's pole foot of a camera: a calibrated centre farther than the pack config
    // accepts (`MAX_CAMERA_FROM_UNIT_M`) is a calibration that failed (a wrong consensus), not
    // a pose to run on.
    let off_pole = |c: &CameraCalibration| {
        let pole =
            cfg.poles.iter().find(|p| p.camera.as_ref().is_some_and(|k| k.name == c.camera))?;
        let ([x, y], _) = road(pole.s_m, pole.offset_m);
        let o = c.pose.enu_from_optical().origin();
        let off = (o.x() - x).hypot(o.y() - y);
        (off > MAX_CAMERA_FROM_UNIT_M).then(|| {
            format!(
                "camera `{}`: the calibrated centre is {off:.1} m from its pole (at most \
                 {MAX_CAMERA_FROM_UNIT_M} m): a wrong consensus of the control points",
                c.camera
            )
        })
    };
    let mut out = Calibrations::default();
    for (session, r) in data.cameras.iter().zip(cameras) {
        let r = r.and_then(|c| match off_pole(&c) {
            Some(why) => Err(EvalError::Experiment(why)),
            None => Ok(c),
        });
        match r {
            Ok(c) => out.cameras.push(c),
            Err(e) => out
                .uncalibrated
                .push(Uncalibrated { sensor: session.camera.clone(), reason: e.to_string() }),
        }
    }
    for session in &data.radars {
        match calibrate_radar_session(session) {
            Ok(r) => out.radars.push(r),
            Err(e) => out
                .uncalibrated
                .push(Uncalibrated { sensor: session.radar.clone(), reason: e.to_string() }),
        }
    }
    if out.cameras.is_empty() && out.radars.is_empty() {
        let why: Vec<String> = out.uncalibrated.iter().map(|u| u.reason.clone()).collect();
        return Err(EvalError::Experiment(format!(
            "scenario `{}`: no road-side sensor calibrated: {}",
            scenario.name(),
            why.join("; ")
        )));
    }
    Ok(out)
}

/// One (scenario, seed, method) through simulation, calibration, tracking and scoring.
///
/// # Errors
/// As [`calibrate_scenario`], [`calibrated_pack`], the tracker's configuration and steps, and
/// [`score_active`].
pub fn run_active(spec: &ActiveSpec) -> Result<ActiveRun, EvalError> {
    let scenario = spec.scenario.clone().with_seed(spec.seed);
    let sim = simulate(&scenario);
    run_on(&scenario, &sim, spec)
}

/// [`run_active`] on a simulation already made (`sim` of `scenario`).
///
/// # Errors
/// As [`run_active`].
pub fn run_on(
    scenario: &Scenario,
    sim: &SimOutput,
    spec: &ActiveSpec,
) -> Result<ActiveRun, EvalError> {
    let calibrations = calibrate_scenario(scenario)?;
    run_calibrated(scenario, sim, &calibrations, &spec.tracker, &spec.options)
}

/// One method (`tracker.method`) on `sim` with the cameras calibrated already.
///
/// # Errors
/// As [`calibrated_pack`], the tracker's configuration and steps, and [`score_active`].
pub fn run_calibrated(
    scenario: &Scenario,
    sim: &SimOutput,
    calibrations: &Calibrations,
    tracker: &TrackerConfig,
    options: &TrackEvalOptions,
) -> Result<ActiveRun, EvalError> {
    let method = tracker.method;
    let pack = calibrated_pack(scenario, calibrations, method)?;
    let (tracks, chain) = track_frames(pack, Tracker::new(*tracker)?, &sim.frames)?;
    let score = score_active(&sim.targets, &tracks, options)?;
    Ok(ActiveRun {
        scenario: scenario.name().to_string(),
        seed: scenario.seed(),
        method,
        calibrations: calibrations.clone(),
        chain,
        score,
        tracks,
    })
}

#[cfg(test)]
mod tests;
