//! The file-based subcommands: `simulate`, `locate`, `eval`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use infraloc_core::angle::{heading_deg_from_yaw, yaw_from_heading_deg};
use infraloc_core::frames::{Point2, Point3};
use infraloc_core::geo::LocalTangentPlane;
use infraloc_core::linalg::Matrix;
use infraloc_core::metrics::ErrorStats;
use infraloc_core::models::bicycle::{PSI, V, X, Y};
use infraloc_core::passive::config::RoadTrackConfig;
use infraloc_core::passive::integrity::{Integrity, Status};
use infraloc_core::passive::{Localizer, LocalizerConfig, LocalizerStats, Method, SignMap};
use infraloc_core::stream::TruthState;
use infraloc_core::time::Timestamp;
use infraloc_eval::active::combined::merge_by_time;
use infraloc_eval::score::{IntegrityStats, PositionSample, score};
use infraloc_io::atomic::{AtomicFile, refuse_output_over_input};
use infraloc_io::log::{LogMetadata, LogReader, LogWriter, TruthReader, TruthWriter, truth_path};
use infraloc_io::signs::{SignDatabase, landmark_from_record, record_from_landmark};
use infraloc_io::tracks::read_tracks;
use infraloc_sim::{Scenario, simulate};

/// Loads a scenario: an embedded name (`passive-10mph`, ...) or a TOML file.
pub fn load_scenario(spec: &str) -> Result<Scenario> {
    if Path::new(spec).exists() {
        Scenario::from_path(spec).with_context(|| format!("scenario file {spec}"))
    } else {
        Scenario::embedded(spec).with_context(|| {
            let names: Vec<&str> =
                infraloc_sim::embedded_scenarios().iter().map(|(n, _)| *n).collect();
            format!("`{spec}` is neither a file nor an embedded scenario ({})", names.join(", "))
        })
    }
}

/// Loads and validates a localizer configuration file (unknown keys are an error naming the
/// key and line; a renamed key names its new spelling).
pub fn load_config(path: Option<&Path>) -> Result<LocalizerConfig> {
    let Some(path) = path else { return Ok(infraloc_eval::passive::default_config()?) };
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut cfg = infraloc_core::config::load::<LocalizerConfig>(&text)
        .with_context(|| format!("in {}", path.display()))?;
    crate::calibrate_vehicle::resolve_vehicle_file(&mut cfg, path)?;
    Ok(cfg)
}

/// Reads the sign database `signs` into the map about `ltp` (a duplicate id is an error).
pub fn load_sign_map(signs: &Path, ltp: &LocalTangentPlane) -> Result<SignMap> {
    let db = SignDatabase::from_path(signs)?;
    let landmarks =
        db.records().iter().map(|r| landmark_from_record(r, ltp)).collect::<Result<Vec<_>, _>>()?;
    SignMap::new(landmarks)
        .map_err(|id| anyhow::anyhow!("{}: duplicate sign id {id}", signs.display()))
}

/// `infraloc simulate`: writes the sensor log, its ground truth beside it (`LOG.truth.mcap`),
/// the sign database (`LOG.signs.gpkg`), the multi-target truth (`LOG.targets.csv`) and, for a
/// scenario with `[calibration]`, the calibration sessions (`LOG.calib/`), and for one with
/// poles the pack config (`LOG.mssp.toml`), as one set
/// ([`crate::sim_outputs`]: nothing is replaced unless everything was written). Returns the
/// first three paths.
pub fn simulate_to(
    spec: &str,
    seed: Option<u64>,
    out: &Path,
) -> Result<(PathBuf, PathBuf, PathBuf)> {
    let mut scenario = load_scenario(spec)?;
    if let Some(s) = seed {
        scenario = scenario.with_seed(s);
    }
    let sim = simulate(&scenario);
    let meta = LogMetadata::new(sim.origin);
    let mut set = crate::sim_outputs::PendingSet::default();
    let mut w = LogWriter::create(set.temp_for(out)?, &meta)?;
    for f in &sim.frames {
        w.write(f)?;
    }
    w.finish()?;
    let tpath = truth_path(out);
    let mut tw = TruthWriter::create(set.temp_for(&tpath)?, &meta)?;
    for t in &sim.truth {
        tw.write(t)?;
    }
    tw.finish()?;
    let ltp = LocalTangentPlane::new(sim.origin);
    let db = SignDatabase::new(sim.signs.iter().map(|s| record_from_landmark(s, &ltp)).collect())?;
    let spath = out.with_extension("signs.gpkg");
    db.write_gpkg(set.temp_for(&spath)?)?;
    crate::sim_outputs::write_active(&mut set, out, &scenario, &sim)?;
    set.commit()?;
    Ok((out.to_path_buf(), tpath, spath))
}

/// `locate --prior LAT,LON,HEADING_DEG[,SIGMA_M]`: a pose prior on the command line (WGS84
/// degrees, compass heading in degrees clockwise from North, horizontal sigma in metres; without
/// it the configuration's `prior.position_sigma_m`; the heading's sigma is always the
/// configuration's `prior.yaw_sigma_deg`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PriorArg {
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Compass heading, degrees clockwise from North.
    pub heading_deg: f64,
    /// Horizontal position sigma, m.
    pub sigma_m: Option<f64>,
}

impl std::str::FromStr for PriorArg {
    type Err = anyhow::Error;

    /// ```
    /// use infraloc::commands::PriorArg;
    /// let p: PriorArg = "30.6325,-96.4815,45,2.5".parse().unwrap();
    /// assert_eq!((p.heading_deg, p.sigma_m), (45.0, Some(2.5)));
    /// assert!("30.6,-96.4".parse::<PriorArg>().is_err());
    /// assert!("30.6,-96.4,NaN".parse::<PriorArg>().is_err());
    /// ```
    fn from_str(s: &str) -> Result<Self> {
        let fields: Vec<&str> = s.split(',').map(str::trim).collect();
        if !(3..=4).contains(&fields.len()) {
            bail!("--prior `{s}`: expected LAT,LON,HEADING_DEG[,SIGMA_M]");
        }
        let mut v = Vec::with_capacity(fields.len());
        for (name, f) in ["LAT", "LON", "HEADING_DEG", "SIGMA_M"].iter().zip(&fields) {
            let x: f64 = f.parse().with_context(|| format!("--prior `{s}`: {name} `{f}`"))?;
            if !x.is_finite() {
                bail!("--prior `{s}`: {name} `{f}` is not a finite number");
            }
            v.push(x);
        }
        if v.get(3).is_some_and(|&sigma| sigma <= 0.0) {
            bail!("--prior `{s}`: SIGMA_M must be positive");
        }
        Ok(PriorArg { lat_deg: v[0], lon_deg: v[1], heading_deg: v[2], sigma_m: v.get(3).copied() })
    }
}

impl PriorArg {
    /// Writes the prior into the configuration's `[prior]` (validated with the rest of it).
    pub fn apply(&self, cfg: &mut LocalizerConfig) {
        cfg.prior.lat_deg = Some(self.lat_deg);
        cfg.prior.lon_deg = Some(self.lon_deg);
        cfg.prior.yaw_deg = Some(yaw_from_heading_deg(self.heading_deg).to_degrees());
        if let Some(sigma) = self.sigma_m {
            cfg.prior.position_sigma_m = sigma;
        }
    }
}

/// One row of the estimate CSV (`infraloc locate --out`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EstimateRow {
    /// Time, ns (the log's clock).
    pub t_ns: i64,
    /// East position of the centre of mass, m (ENU about the log origin).
    pub x_m: f64,
    /// North position, m.
    pub y_m: f64,
    /// Latitude, deg (WGS84).
    pub lat_deg: f64,
    /// Longitude, deg.
    pub lon_deg: f64,
    /// Yaw, deg counter-clockwise from East.
    pub yaw_deg: f64,
    /// Compass heading, deg clockwise from North.
    pub heading_deg: f64,
    /// Speed, m/s.
    pub speed_mps: f64,
    /// Position covariance xx, m^2.
    pub var_x_m2: f64,
    /// Position covariance xy, m^2.
    pub cov_xy_m2: f64,
    /// Position covariance yy, m^2.
    pub var_y_m2: f64,
    /// Speed variance, (m/s)^2.
    pub var_speed: f64,
    /// Yaw variance, rad^2.
    pub var_yaw_rad2: f64,
    /// Estimated wheel-speed scale (CAN / true speed).
    pub wheel_speed_scale: f64,
    /// `acquiring`, `tracking`, `degraded` or `lost` (absent in files written before it).
    #[serde(default)]
    pub status: Option<Status>,
    /// Horizontal protection level at the configured integrity risk, m.
    #[serde(default)]
    pub hpl_m: Option<f64>,
}

impl EstimateRow {
    /// The row of an estimate (ENU about `ltp`).
    pub fn from_estimate(
        e: &infraloc_core::passive::PoseEstimate,
        ltp: &LocalTangentPlane,
    ) -> Self {
        let m = &e.state.mean;
        let c = &e.state.cov;
        let g = ltp.geodetic_from_enu(&Point3::new(m[X], m[Y], 0.0));
        EstimateRow {
            t_ns: e.stamp.as_nanos(),
            x_m: m[X],
            y_m: m[Y],
            lat_deg: g.lat_deg(),
            lon_deg: g.lon_deg(),
            yaw_deg: m[PSI].to_degrees(),
            heading_deg: heading_deg_from_yaw(m[PSI]),
            speed_mps: m[V],
            var_x_m2: c[(X, X)],
            cov_xy_m2: c[(X, Y)],
            var_y_m2: c[(Y, Y)],
            var_speed: c[(V, V)],
            var_yaw_rad2: c[(PSI, PSI)],
            wheel_speed_scale: e.wheel_speed_scale,
            status: Some(e.status),
            hpl_m: Some(e.hpl_m),
        }
    }

    /// The row's time, position and position covariance, to score
    /// ([`infraloc_eval::score::score`]).
    pub fn position_sample(&self) -> PositionSample {
        let cov = Matrix::<2, 2>::new(self.var_x_m2, self.cov_xy_m2, self.cov_xy_m2, self.var_y_m2);
        let integrity = match (self.status, self.hpl_m) {
            (Some(status), Some(hpl_m)) => Some(Integrity { status, hpl_m }),
            _ => None,
        };
        PositionSample {
            stamp: Timestamp::from_nanos(self.t_ns),
            position: Point2::new(self.x_m, self.y_m),
            cov: Some(cov),
            integrity,
        }
    }
}

/// `infraloc locate`: reads the log (streaming), runs the localizer, writes the estimate CSV.
///
/// The CSV is written to a temporary file beside `out` and renamed over it only when the whole
/// run succeeded: a failed run leaves any earlier `out` untouched. An `out` that is one of the
/// inputs is refused before anything is read. Frames with a NaN or infinite field are dropped
/// by the log reader and counted in [`LocalizerStats::invalid_frames`] (the first few logged).
pub fn locate(
    log: &Path,
    signs: &Path,
    config: Option<&Path>,
    method: Method,
    out: &Path,
) -> Result<LocalizerStats> {
    locate_with_road_tracks(log, signs, config, method, None, None, out)
}

pub use infraloc_eval::active::combined::{ROAD_TRACKS_SENSOR, road_track_frames};

/// [`locate`], also fusing the road's tracks of the vehicle (`--road-tracks TRACKS.csv`, the
/// tracks CSV `infraloc track` writes): each instant's tracks become one road-track frame,
/// merged into the log's stream by time; the configuration's `[road_tracks]` section sets the
/// self-match and the fusion (its defaults when the section is absent).
pub fn locate_with_road_tracks(
    log: &Path,
    signs: &Path,
    config: Option<&Path>,
    method: Method,
    road_tracks: Option<&Path>,
    prior: Option<PriorArg>,
    out: &Path,
) -> Result<LocalizerStats> {
    let truth = truth_path(log);
    let mut inputs = vec![log, signs, truth.as_path()];
    inputs.extend(config);
    inputs.extend(road_tracks);
    refuse_output_over_input(out, &inputs)?;
    let mut cfg = load_config(config)?;
    if let Some(p) = prior {
        p.apply(&mut cfg);
    }
    let road = match road_tracks {
        Some(p) => {
            if cfg.road_tracks.is_none() {
                cfg.road_tracks = Some(RoadTrackConfig::default());
            }
            road_track_frames(&read_tracks(p)?)
        }
        None => Vec::new(),
    };
    let mut reader = LogReader::open(log)?;
    let ltp = LocalTangentPlane::new(reader.metadata().origin);
    let map = load_sign_map(signs, &ltp)?;
    let mut loc = Localizer::new(cfg, map, &ltp, method)?;
    let mut w = csv::Writer::from_writer(AtomicFile::create(out)?);
    let mut write = |e: &infraloc_core::passive::PoseEstimate| -> Result<()> {
        w.serialize(EstimateRow::from_estimate(e, &ltp))?;
        Ok(())
    };
    for frame in merge_by_time(reader.frames(), road) {
        for e in loc.push(frame?) {
            write(&e)?;
        }
        log_events(&mut loc);
    }
    for e in loc.finish() {
        write(&e)?;
    }
    log_events(&mut loc);
    let skipped = reader.skipped();
    for why in &skipped.examples {
        tracing::warn!("{}: dropped a frame with a non-finite field: {why}", log.display());
    }
    let file =
        w.into_inner().map_err(|e| anyhow::anyhow!("writing {}: {}", out.display(), e.error()))?;
    file.commit()?;
    let mut stats = loc.stats().clone();
    stats.invalid_frames += skipped.count;
    Ok(stats)
}

/// Logs what the localizer reported since the last call (core records, the edge logs).
fn log_events(loc: &mut Localizer) {
    for e in loc.take_events() {
        tracing::warn!("{e}");
    }
}

/// Reads an estimate CSV written by `locate`; errors name the file and line.
pub fn read_estimates(path: &Path) -> Result<Vec<EstimateRow>> {
    let mut r =
        csv::Reader::from_path(path).with_context(|| format!("opening {}", path.display()))?;
    let mut rows = Vec::new();
    let mut last: Option<i64> = None;
    for (i, rec) in r.deserialize::<EstimateRow>().enumerate() {
        let line = i + 2;
        let row = rec.with_context(|| format!("{}: line {line}", path.display()))?;
        if [row.x_m, row.y_m, row.var_x_m2, row.var_y_m2, row.cov_xy_m2]
            .iter()
            .any(|v| !v.is_finite())
        {
            bail!("{}: line {line}: a position or covariance field is not finite", path.display());
        }
        if last.is_some_and(|t| row.t_ns < t) {
            bail!(
                "{}: line {line}: time goes backwards ({} ns after {} ns)",
                path.display(),
                row.t_ns,
                last.unwrap_or(0)
            );
        }
        last = Some(row.t_ns);
        rows.push(row);
    }
    Ok(rows)
}

pub(crate) fn read_truth(path: &Path) -> Result<Vec<TruthState>> {
    let mut tr = TruthReader::open(path)?;
    let states: Vec<TruthState> = tr.states().collect::<Result<_, _>>()?;
    if states.is_empty() {
        bail!("{} holds no truth states", path.display());
    }
    Ok(states)
}

/// What `infraloc eval` reports (`--json`: one object with these fields, flattened).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EvalReport {
    /// RMSE, maxima, NEES.
    #[serde(flatten)]
    pub errors: ErrorStats,
    /// Availability and misleading-information rate (over the rows that carry `status` and
    /// `hpl_m`).
    #[serde(flatten)]
    pub integrity: IntegrityStats,
}

/// `infraloc eval`: errors of an estimate CSV against a truth file, from `from_s` on.
pub fn eval(est: &Path, truth: &Path, from_s: Option<f64>) -> Result<EvalReport> {
    eval_with_plot(est, truth, from_s, &EvalPlots::default())
}

/// The plots `infraloc eval` may draw besides its report.
#[derive(Debug, Clone, Default)]
pub struct EvalPlots {
    /// `--plot FILE`: the errors over time ([`crate::plot::error_plot`]).
    pub errors: Option<PathBuf>,
    /// `--stanford FILE`: the Stanford diagram ([`crate::plot::stanford_plot`]).
    pub stanford: Option<PathBuf>,
    /// The Stanford diagram's alarm limit, m.
    pub alarm_limit_m: f64,
}

/// [`eval`], also drawing `plots` (`.png` or `.svg`) of the same estimates from `from_s` on;
/// both files are read once.
pub fn eval_with_plot(
    est: &Path,
    truth: &Path,
    from_s: Option<f64>,
    plots: &EvalPlots,
) -> Result<EvalReport> {
    let rows = read_estimates(est)?;
    let truth = read_truth(truth)?;
    let start = from_s.map(Timestamp::from_secs_f64);
    let scored = score(rows.iter().map(EstimateRow::position_sample), &truth, start);
    let label = est.file_name().map_or("estimate".into(), |n| n.to_string_lossy().into_owned());
    if let Some(out) = &plots.errors {
        let trace = crate::plot::ErrorTrace::from_score(label.clone(), &scored);
        let title = format!("{}: error along / across the true heading", est.display());
        crate::plot::error_plot(out, &title, &[trace], None)?;
    }
    if let Some(out) = &plots.stanford {
        let points = crate::plot::stanford_points(&scored);
        let title = format!("{label}: Stanford diagram");
        crate::plot::stanford_plot(out, &title, &points, plots.alarm_limit_m)?;
    }
    if scored.stats.samples == 0 {
        bail!("no estimate of {} falls inside the truth's time span", est.display());
    }
    Ok(EvalReport { errors: scored.stats, integrity: scored.integrity })
}
