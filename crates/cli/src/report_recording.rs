//! `infraloc report RUN_DIR` on a recording: the page of a user's own drive (or road-side
//! recording) and of what infraloc computed from it, so that a ROS bag, a ROS 2 MCAP, a Piksi
//! log or a TI radar capture goes to a report in three commands:
//!
//! ```sh
//! infraloc import rosbag drive.bag --out run/drive.mcap
//! infraloc locate run/drive.mcap --signs signs.gpkg --out run/estimates.csv
//! infraloc report run
//! ```
//!
//! The run directory is read by what its files are, not by their names:
//!
//! | file | read as |
//! |---|---|
//! | `*.mcap` an infraloc sensor log opens | the recording (exactly one per directory) |
//! | `*.truth.mcap` | its ground truth (optional; evaluation only) |
//! | `*.csv` with `locate`'s header (`t_ns,x_m,y_m,...`) | an estimate of the vehicle (any number: methods side by side) |
//! | `*.csv` with `track`'s header (`t,track_id,...,p_xx`) | a tracker's output (any number) |
//! | anything else | listed in the page as not read, with the reason |
//!
//! The page (`RUN_DIR/report.html`, self-contained as the demo's) holds: the files read; each
//! sensor channel of the log (kind, frames, time span, rate, largest gap) and the frames the
//! reader dropped; the map of the log's GNSS fixes under every estimate's trace; wheel speed
//! and yaw rate over time; detections per frame per sensor; radar returns in each radar's
//! frame; per estimate its status and protection level over time, and, against the truth when
//! there is one, its errors, NEES and Stanford diagram; without truth, its horizontal distance
//! to the log's GNSS fixes (labelled as such: a GNSS fix is not the truth); per tracker output
//! its tracks on the map and their counts over time. The figures are written beside the page
//! as `recording-*.png` (each atomically); one that cannot be drawn (nothing to draw, e.g. a
//! log without GNSS) is named on the page with the reason.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use infraloc_core::geo::LocalTangentPlane;
use infraloc_core::passive::integrity::Status;
use infraloc_core::stream::{FrameData, TrackStatus};
use infraloc_core::time::Timestamp;
use infraloc_io::log::LogReader;
use infraloc_io::tracks::{TrackRow, read_tracks};

use crate::commands::{EstimateRow, EvalPlots, eval_with_plot, read_estimates};
use crate::plot::{GREY, Layer, Mark, Series, layer_plot, series_plot};
use crate::report::{Figure, STYLE, embed_figure, esc, fig, table};

/// The figures' file-name prefix.
pub const FIGURE_PREFIX: &str = "recording-";
/// Most points drawn per curve (longer ones are decimated evenly).
const MAX_POINTS: usize = 5000;
/// GNSS fixes farther than this from an estimate's stamp are not compared with it, s.
const GNSS_MATCH_S: f64 = 0.5;

/// What a run directory holds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunFiles {
    /// The sensor log.
    pub log: Option<PathBuf>,
    /// Its ground truth.
    pub truth: Option<PathBuf>,
    /// Estimate CSVs (`locate`).
    pub estimates: Vec<PathBuf>,
    /// Tracks CSVs (`track`).
    pub tracks: Vec<PathBuf>,
    /// Files not read, with the reason.
    pub other: Vec<(PathBuf, String)>,
}

/// Sorts the files of `dir` (module docs); two sensor logs or two truth files are an error
/// naming them.
pub fn classify(dir: &Path) -> Result<RunFiles> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| anyhow::anyhow!("reading the run directory {}: {e}", dir.display()))?;
    let mut paths: Vec<PathBuf> =
        entries.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_file()).collect();
    paths.sort();
    let mut files = RunFiles::default();
    let mut logs = Vec::new();
    let mut truths = Vec::new();
    for p in paths {
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if name.starts_with(FIGURE_PREFIX) || name == crate::report::REPORT_HTML {
            continue; // this report's own outputs
        }
        if name.ends_with(".truth.mcap") {
            truths.push(p);
        } else if name.ends_with(".mcap") {
            match LogReader::open(&p) {
                Ok(_) => logs.push(p),
                Err(e) => files.other.push((p, format!("not an infraloc sensor log ({e})"))),
            }
        } else if name.ends_with(".csv") {
            // The header line only: the file itself is read once, by its reader below.
            let mut head = String::new();
            if let Ok(file) = std::fs::File::open(&p) {
                let _ = std::io::BufRead::read_line(&mut std::io::BufReader::new(file), &mut head);
            }
            let cols: BTreeSet<&str> = head.split(',').map(str::trim).collect();
            if ["t_ns", "x_m", "y_m", "var_x_m2"].iter().all(|c| cols.contains(c)) {
                files.estimates.push(p);
            } else if ["t", "track_id", "x", "y", "p_xx"].iter().all(|c| cols.contains(c)) {
                files.tracks.push(p);
            } else {
                files
                    .other
                    .push((p, "neither an estimate CSV (locate) nor a tracks CSV (track)".into()));
            }
        } else {
            files.other.push((p, "not a file the report reads".into()));
        }
    }
    let one = |mut v: Vec<PathBuf>, what: &str| -> Result<Option<PathBuf>> {
        if v.len() > 1 {
            let names: Vec<String> = v.iter().map(|p| p.display().to_string()).collect();
            bail!("{}: one {what} per run directory, found {}", dir.display(), names.join(", "));
        }
        Ok(v.pop())
    };
    files.log = one(logs, "sensor log")?;
    files.truth = one(truths, "truth file (.truth.mcap)")?;
    Ok(files)
}

/// One sensor channel of the log.
#[derive(Debug, Clone, Default)]
struct Channel {
    kind: &'static str,
    frames: u64,
    first: Option<Timestamp>,
    last: Option<Timestamp>,
    largest_gap_s: f64,
    /// `(t_s, items)` per frame of a list kind (detections, returns, objects).
    items: Vec<(f64, f64)>,
}

/// What the report draws from the log.
#[derive(Debug, Default)]
struct LogSummary {
    channels: BTreeMap<String, Channel>,
    gnss: Vec<(f64, f64, f64)>, // t_s, east, north
    wheel_speed: BTreeMap<String, Vec<(f64, f64)>>,
    yaw_rate_dps: BTreeMap<String, Vec<(f64, f64)>>,
    radar: BTreeMap<String, Vec<(f64, f64)>>, // radar frame x, y
    t0: Option<Timestamp>,
    dropped: u64,
    dropped_examples: Vec<String>,
    codes: BTreeSet<String>,
}

fn read_log(path: &Path) -> Result<LogSummary> {
    let mut reader = LogReader::open(path)?;
    let ltp = LocalTangentPlane::new(reader.metadata().origin);
    let mut s = LogSummary::default();
    for frame in reader.frames() {
        let f = frame?;
        let t0 = *s.t0.get_or_insert(f.stamp);
        let t = f.stamp.secs_since(t0);
        let ch = s.channels.entry(f.sensor.as_str().to_string()).or_default();
        ch.kind = f.data.kind();
        ch.frames += 1;
        if let Some(last) = ch.last {
            ch.largest_gap_s = ch.largest_gap_s.max(f.stamp.secs_since(last));
        }
        ch.first.get_or_insert(f.stamp);
        ch.last = Some(f.stamp);
        let sensor = f.sensor.as_str().to_string();
        match &f.data {
            FrameData::Gnss(g) => {
                let p = ltp.enu_from_geodetic(&g.position);
                s.gnss.push((t, p.x(), p.y()));
            }
            FrameData::WheelSpeed(w) => {
                s.wheel_speed.entry(sensor).or_default().push((t, w.speed_mps))
            }
            FrameData::Imu(i) => {
                s.yaw_rate_dps.entry(sensor).or_default().push((t, i.gyro_radps[2].to_degrees()))
            }
            FrameData::SignDetections(d) => {
                ch.items.push((t, d.len() as f64));
                s.codes.extend(d.iter().map(|d| d.code_id.clone()));
            }
            FrameData::CameraDetections(d) => ch.items.push((t, d.len() as f64)),
            FrameData::RadarPoints(p) => {
                ch.items.push((t, p.len() as f64));
                let r = s.radar.entry(sensor).or_default();
                r.extend(p.iter().map(|p| polar(p.range_m, p.azimuth_rad)));
            }
            FrameData::RadarObjects(o) => {
                ch.items.push((t, o.len() as f64));
                let r = s.radar.entry(sensor).or_default();
                r.extend(o.iter().map(|o| polar(o.point.range_m, o.point.azimuth_rad)));
            }
            _ => {}
        }
    }
    let skipped = reader.skipped();
    s.dropped = skipped.count;
    s.dropped_examples = skipped.examples.clone();
    Ok(s)
}

fn polar(range_m: f64, azimuth_rad: f64) -> (f64, f64) {
    (range_m * azimuth_rad.cos(), range_m * azimuth_rad.sin())
}

/// At most [`MAX_POINTS`] of `points`, evenly strided.
fn thin<T: Copy>(points: &[T]) -> Vec<T> {
    let step = points.len().div_ceil(MAX_POINTS).max(1);
    points.iter().step_by(step).copied().collect()
}

fn f(x: f64, digits: usize) -> String {
    if x.is_finite() { format!("{x:.digits$}") } else { "-".into() }
}

/// The `q` quantile (nearest rank) of `v`, NaN when empty.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn name_of(p: &Path) -> String {
    p.file_name().map_or_else(|| p.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// The figure `file` drawn by `draw` (into `dir`), or its failure recorded in `missing`.
fn draw(
    dir: &Path,
    file: String,
    caption: String,
    missing: &mut BTreeMap<String, String>,
    figures: &mut Vec<Figure>,
    draw: impl FnOnce(&Path) -> Result<()>,
) {
    if let Err(e) = draw(&dir.join(&file)) {
        missing.insert(file.clone(), format!("{e:#}"));
    }
    figures.push(fig(file, caption));
}

/// The horizontal distance of each estimate to the nearest GNSS fix within [`GNSS_MATCH_S`].
fn gnss_distance(rows: &[EstimateRow], t0: Timestamp, gnss: &[(f64, f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for r in rows {
        let t = Timestamp::from_nanos(r.t_ns).secs_since(t0);
        let i = gnss.partition_point(|g| g.0 < t);
        let best = [i.checked_sub(1), Some(i)]
            .into_iter()
            .flatten()
            .filter_map(|k| gnss.get(k))
            .filter(|g| (g.0 - t).abs() <= GNSS_MATCH_S)
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()));
        if let Some(g) = best {
            out.push((t, (r.x_m - g.1).hypot(r.y_m - g.2)));
        }
    }
    out
}

/// The page of a recording run directory (module docs); draws its figures into `dir`.
///
/// # Errors
/// A directory that holds no sensor log, estimate or tracks file (naming what `report`
/// reads), two logs or two truth files, or a file that does not parse (naming it).
pub fn render(dir: &Path) -> Result<String> {
    let files = classify(dir)?;
    if files.log.is_none() && files.estimates.is_empty() && files.tracks.is_empty() {
        bail!(
            "{}: nothing to report: no {} (written by `infraloc demo --out DIR`) and no sensor log \
             (.mcap), estimate CSV (`locate --out`) or tracks CSV (`track --out`)",
            dir.display(),
            crate::report::DEMO_JSON
        );
    }
    let log = files.log.as_deref().map(read_log).transpose()?;
    let estimates: Vec<(PathBuf, Vec<EstimateRow>)> = files
        .estimates
        .iter()
        .map(|p| Ok((p.clone(), read_estimates(p)?)))
        .collect::<Result<_>>()?;
    let tracks: Vec<(PathBuf, Vec<TrackRow>)> =
        files.tracks.iter().map(|p| Ok((p.clone(), read_tracks(p)?))).collect::<Result<_>>()?;
    // The time origin of every plot: the log's first frame, else the first estimate's.
    let t0 = log
        .as_ref()
        .and_then(|l| l.t0)
        .or_else(|| {
            estimates.iter().find_map(|(_, r)| r.first()).map(|r| Timestamp::from_nanos(r.t_ns))
        })
        .unwrap_or(Timestamp::ZERO);

    let mut out = String::new();
    let mut missing = BTreeMap::new();
    let _ = write!(
        out,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>infraloc report</title>\
         <style>{STYLE}</style></head><body><h1>infraloc report: a recording</h1><p>Run directory \
         <code>{}</code>, written by infraloc {}. Every figure is embedded in this page; times are \
         seconds from the log's first frame.</p>",
        esc(&dir.display().to_string()),
        env!("CARGO_PKG_VERSION")
    );
    // Files.
    out.push_str("<h2>Files</h2>");
    let mut rows = Vec::new();
    let mut add = |p: &Path, what: &str| rows.push(vec![name_of(p), what.to_string()]);
    if let Some(p) = &files.log {
        add(p, "sensor log");
    }
    if let Some(p) = &files.truth {
        add(p, "ground truth (evaluation only)");
    }
    for p in &files.estimates {
        add(p, "vehicle estimates (locate)");
    }
    for p in &files.tracks {
        add(p, "tracks (track)");
    }
    for (p, why) in &files.other {
        add(p, &format!("not read: {why}"));
    }
    table(&mut out, &["file", "read as"], &rows);

    let mut figures = Vec::new();
    // The log.
    if let Some(l) = &log {
        out.push_str("<h2>The log</h2>");
        let rows: Vec<Vec<String>> = l
            .channels
            .iter()
            .map(|(sensor, c)| {
                let span = match (c.first, c.last) {
                    (Some(a), Some(b)) => b.secs_since(a),
                    _ => f64::NAN,
                };
                let rate = if span > 0.0 { (c.frames - 1) as f64 / span } else { f64::NAN };
                let first = c.first.map_or(f64::NAN, |a| a.secs_since(t0));
                vec![
                    sensor.clone(),
                    c.kind.to_string(),
                    c.frames.to_string(),
                    f(first, 2),
                    f(first + span, 2),
                    f(rate, 1),
                    f(c.largest_gap_s, 3),
                ]
            })
            .collect();
        table(
            &mut out,
            &["sensor", "kind", "frames", "first (s)", "last (s)", "rate (Hz)", "largest gap (s)"],
            &rows,
        );
        let _ = write!(
            out,
            "<p>Frames dropped by the reader (a non-finite field): {}{}. Sign codes seen: {}.</p>",
            l.dropped,
            if l.dropped_examples.is_empty() {
                String::new()
            } else {
                format!(" (first: {})", esc(&l.dropped_examples.join("; ")))
            },
            if l.codes.is_empty() {
                "none".to_string()
            } else {
                esc(&l.codes.iter().cloned().collect::<Vec<_>>().join(", "))
            }
        );
    }
    // The map: GNSS, estimates, truth.
    let truth = files.truth.as_deref().map(crate::commands::read_truth).transpose()?;
    {
        let mut layers = Vec::new();
        if let Some(t) = &truth {
            let pts: Vec<(f64, f64)> = t.iter().map(|s| (s.x_m, s.y_m)).collect();
            layers.push(Layer::new("truth", thin(&pts), Mark::Line, GREY));
        }
        if let Some(l) = &log {
            let pts: Vec<(f64, f64)> = l.gnss.iter().map(|g| (g.1, g.2)).collect();
            if !pts.is_empty() {
                layers.push(Layer::new("the log's GNSS fixes", thin(&pts), Mark::Dots, GREY));
            }
        }
        for (k, (p, rows)) in estimates.iter().enumerate() {
            let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.x_m, r.y_m)).collect();
            layers.push(Layer::new(name_of(p), thin(&pts), Mark::Line, k));
        }
        draw(
            dir,
            format!("{FIGURE_PREFIX}map.png"),
            "Map (ENU about the log's origin): the log's GNSS fixes, the truth and every estimate's trace".into(),
            &mut missing,
            &mut figures,
            |path| {
                if layers.is_empty() {
                    bail!("no GNSS fix in the log, no truth and no estimate");
                }
                layer_plot(path, "map", ("east (m)", "north (m)"), &layers, true)
            },
        );
    }
    if let Some(l) = &log {
        let mut speed: Vec<Series> = l
            .wheel_speed
            .iter()
            .map(|(s, p)| Series { label: format!("{s} (wheel speed)"), points: thin(p) })
            .collect();
        for (p, rows) in &estimates {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .map(|r| (Timestamp::from_nanos(r.t_ns).secs_since(t0), r.speed_mps))
                .collect();
            speed.push(Series { label: format!("{} (estimated)", name_of(p)), points: thin(&pts) });
        }
        draw(
            dir,
            format!("{FIGURE_PREFIX}speed.png"),
            "Speed over time: the log's wheel-speed channels and each estimate's".into(),
            &mut missing,
            &mut figures,
            |path| {
                if speed.is_empty() {
                    bail!("the log has no wheel-speed channel and there is no estimate");
                }
                series_plot(path, "speed", ("time (s)", "speed (m/s)"), false, &speed)
            },
        );
        let yaw: Vec<Series> = l
            .yaw_rate_dps
            .iter()
            .map(|(s, p)| Series { label: s.clone(), points: thin(p) })
            .collect();
        draw(
            dir,
            format!("{FIGURE_PREFIX}yaw-rate.png"),
            "The IMUs' yaw rate (gyro z) over time".into(),
            &mut missing,
            &mut figures,
            |path| {
                if yaw.is_empty() {
                    bail!("the log has no IMU channel");
                }
                series_plot(path, "yaw rate", ("time (s)", "yaw rate (deg/s)"), false, &yaw)
            },
        );
        let counts: Vec<Series> = l
            .channels
            .iter()
            .filter(|(_, c)| !c.items.is_empty())
            .map(|(s, c)| Series { label: format!("{s} ({})", c.kind), points: thin(&c.items) })
            .collect();
        draw(
            dir,
            format!("{FIGURE_PREFIX}detections.png"),
            "Detections (signs, boxes, radar returns and objects) per frame, per sensor".into(),
            &mut missing,
            &mut figures,
            |path| {
                if counts.is_empty() {
                    bail!("the log has no sign-camera, road-side camera or radar channel");
                }
                series_plot(path, "detections per frame", ("time (s)", "count"), false, &counts)
            },
        );
        let radar: Vec<Layer> = l
            .radar
            .iter()
            .enumerate()
            .map(|(k, (s, p))| Layer::new(s.clone(), thin(p), Mark::Dots, k))
            .collect();
        draw(
            dir,
            format!("{FIGURE_PREFIX}radar.png"),
            "Radar returns and objects in each radar's own frame (x boresight, y left)".into(),
            &mut missing,
            &mut figures,
            |path| {
                if radar.is_empty() {
                    bail!("the log has no radar channel");
                }
                layer_plot(path, "radar", ("x, boresight (m)", "y, left (m)"), &radar, true)
            },
        );
    }
    out.push_str("<h2>The log and the map</h2>");
    for fg in figures.drain(..) {
        embed_figure(&mut out, dir, &fg, &missing);
    }

    // Estimates.
    if !estimates.is_empty() {
        out.push_str("<h2>The vehicle's estimates</h2>");
        let gnss = log.as_ref().map_or(&[][..], |l| l.gnss.as_slice());
        let mut rows = Vec::new();
        for (k, (p, est)) in estimates.iter().enumerate() {
            let mut count = BTreeMap::new();
            for r in est {
                *count.entry(r.status.as_ref().map_or("-", Status::name)).or_insert(0usize) += 1;
            }
            let share = |s: &str| {
                f(100.0 * *count.get(s).unwrap_or(&0) as f64 / est.len().max(1) as f64, 1)
            };
            let mut hpl: Vec<f64> = est.iter().filter_map(|r| r.hpl_m).collect();
            let to_gnss = gnss_distance(est, t0, gnss);
            let mut vs_gnss: Vec<f64> = to_gnss.iter().map(|d| d.1).collect();
            let (gnss50, gnss95) = (quantile(&mut vs_gnss, 0.5), quantile(&mut vs_gnss, 0.95));
            let span = match (est.first(), est.last()) {
                (Some(a), Some(b)) => (b.t_ns - a.t_ns) as f64 / 1e9,
                _ => f64::NAN,
            };
            let mut row = vec![
                name_of(p),
                est.len().to_string(),
                f(span, 1),
                share("tracking"),
                share("acquiring"),
                share("degraded"),
                share("lost"),
                f(quantile(&mut hpl, 0.5), 2),
                f(quantile(&mut hpl, 0.95), 2),
                f(gnss50, 2),
                f(gnss95, 2),
            ];
            // Against the truth: the errors, NEES and integrity, and their figures.
            let (mut long, mut lat, mut nees, mut avail, mut mi) =
                ("-".into(), "-".into(), "-".into(), "-".into(), "-".into());
            if let Some(tp) = &files.truth {
                let errors = format!("{FIGURE_PREFIX}est{k}-errors.png");
                let stanford = format!("{FIGURE_PREFIX}est{k}-stanford.png");
                let plots = EvalPlots {
                    errors: Some(dir.join(&errors)),
                    stanford: Some(dir.join(&stanford)),
                    alarm_limit_m: crate::report::ALARM_LIMIT_M,
                };
                match eval_with_plot(p, tp, None, &plots) {
                    Ok(r) => {
                        long = f(r.errors.rmse_long_m, 3);
                        lat = f(r.errors.rmse_lat_m, 3);
                        nees = f(r.errors.nees_mean, 2);
                        avail = r.integrity.availability.map_or("-".into(), |a| f(a, 3));
                        mi =
                            r.integrity.misleading_information_rate.map_or("-".into(), |m| f(m, 4));
                    }
                    Err(e) => {
                        missing.insert(errors.clone(), format!("{e:#}"));
                        missing.insert(stanford.clone(), format!("{e:#}"));
                    }
                }
                figures.push(fig(
                    errors,
                    format!(
                        "{}: errors along / across the true heading with the filter's ±2σ",
                        name_of(p)
                    ),
                ));
                figures.push(fig(
                    stanford,
                    format!("{}: Stanford diagram, true horizontal error against the protection level (alarm limit {} m)", name_of(p), crate::report::ALARM_LIMIT_M),
                ));
            }
            row.extend([long, lat, nees, avail, mi]);
            rows.push(row);
            // Trust over time: the protection level and the position sigma.
            let t = |r: &EstimateRow| Timestamp::from_nanos(r.t_ns).secs_since(t0);
            let sigma: Vec<(f64, f64)> = est
                .iter()
                .map(|r| {
                    let (a, b, c) = (r.var_x_m2, r.cov_xy_m2, r.var_y_m2);
                    let major = 0.5 * (a + c) + (0.25 * (a - c).powi(2) + b * b).sqrt();
                    (t(r), major.max(0.0).sqrt())
                })
                .collect();
            let hpl_t: Vec<(f64, f64)> =
                est.iter().filter_map(|r| r.hpl_m.map(|h| (t(r), h))).collect();
            let mut trust = vec![
                Series { label: "1σ, major axis (m)".into(), points: thin(&sigma) },
                Series { label: "protection level hpl_m (m)".into(), points: thin(&hpl_t) },
            ];
            if files.truth.is_none() && !to_gnss.is_empty() {
                trust.push(Series {
                    label: "distance to the log's GNSS fix (m; not a truth)".into(),
                    points: thin(&to_gnss),
                });
            }
            draw(
                dir,
                format!("{FIGURE_PREFIX}est{k}-trust.png"),
                format!(
                    "{}: how far to trust it over time — the position's 1σ (major axis), the protection level and, without a truth, the distance to the log's own GNSS",
                    name_of(p)
                ),
                &mut missing,
                &mut figures,
                |path| series_plot(path, &name_of(p), ("time (s)", "m (log scale)"), true, &trust),
            );
            let status: Vec<(f64, f64)> = est
                .iter()
                .map(|r| {
                    let level = match r.status {
                        Some(Status::Tracking) => 3.0,
                        Some(Status::Degraded) => 2.0,
                        Some(Status::Lost) => 1.0,
                        Some(Status::Acquiring) | None => 0.0,
                    };
                    (t(r), level)
                })
                .collect();
            draw(
                dir,
                format!("{FIGURE_PREFIX}est{k}-status.png"),
                format!(
                    "{}: status over time (3 tracking, 2 degraded, 1 lost, 0 acquiring)",
                    name_of(p)
                ),
                &mut missing,
                &mut figures,
                |path| {
                    let s = [Series { label: "status".into(), points: thin(&status) }];
                    series_plot(path, "status", ("time (s)", "status"), false, &s)
                },
            );
        }
        table(
            &mut out,
            &[
                "file",
                "rows",
                "span (s)",
                "tracking %",
                "acquiring %",
                "degraded %",
                "lost %",
                "hpl median (m)",
                "hpl 95 % (m)",
                "to GNSS median (m)",
                "to GNSS 95 % (m)",
                "RMSE long (m)",
                "RMSE lat (m)",
                "NEES",
                "availability",
                "MI rate",
            ],
            &rows,
        );
        out.push_str(
            "<p>\"To GNSS\": the horizontal distance to the log's own GNSS fix within 0.5 s, when \
             the log has one: a sanity check, not an error (a GNSS fix has its own error). The \
             RMSE, NEES and integrity columns need a truth file in the run directory.</p>",
        );
        for fg in figures.drain(..) {
            embed_figure(&mut out, dir, &fg, &missing);
        }
    }

    // Tracks.
    if !tracks.is_empty() {
        out.push_str("<h2>Road-side tracks</h2>");
        let mut rows = Vec::new();
        for (k, (p, tr)) in tracks.iter().enumerate() {
            let mut by_id: BTreeMap<u64, Vec<&TrackRow>> = BTreeMap::new();
            let mut per_step: BTreeMap<i64, (f64, f64)> = BTreeMap::new();
            for r in tr {
                by_id.entry(r.track_id).or_default().push(r);
                let key = (r.t * 1e3).round() as i64;
                let e = per_step.entry(key).or_insert((0.0, 0.0));
                if r.status == TrackStatus::Confirmed {
                    e.0 += 1.0;
                } else {
                    e.1 += 1.0;
                }
            }
            let confirmed: Vec<&Vec<&TrackRow>> = by_id
                .values()
                .filter(|v| v.iter().any(|r| r.status == TrackStatus::Confirmed))
                .collect();
            let mut life: Vec<f64> = confirmed
                .iter()
                .map(|v| v.last().map_or(0.0, |l| l.t) - v.first().map_or(0.0, |f| f.t))
                .collect();
            let most = per_step.values().map(|c| c.0).fold(0.0, f64::max);
            rows.push(vec![
                name_of(p),
                tr.len().to_string(),
                by_id.len().to_string(),
                confirmed.len().to_string(),
                f(quantile(&mut life, 0.5), 1),
                f(most, 0),
            ]);
            let t_of = |t: f64| t - t0.as_secs_f64();
            let mut layers: Vec<Layer> = Vec::new();
            if let Some(l) = &log {
                let pts: Vec<(f64, f64)> = l.gnss.iter().map(|g| (g.1, g.2)).collect();
                if !pts.is_empty() {
                    layers.push(Layer::new("the log's GNSS fixes", thin(&pts), Mark::Dots, GREY));
                }
            }
            for (j, v) in confirmed.iter().enumerate() {
                let pts: Vec<(f64, f64)> = v.iter().map(|r| (r.state[0], r.state[1])).collect();
                let label = if j == 0 { "confirmed tracks (one colour each)" } else { "" };
                layers.push(Layer::new(label, thin(&pts), Mark::Line, j % (GREY - 1)));
            }
            draw(
                dir,
                format!("{FIGURE_PREFIX}tracks{k}-map.png"),
                format!("{}: every confirmed track's path (ENU)", name_of(p)),
                &mut missing,
                &mut figures,
                |path| layer_plot(path, "tracks", ("east (m)", "north (m)"), &layers, true),
            );
            let counts = [
                Series {
                    label: "confirmed".into(),
                    points: thin(
                        &per_step
                            .iter()
                            .map(|(k, c)| (t_of(*k as f64 / 1e3), c.0))
                            .collect::<Vec<_>>(),
                    ),
                },
                Series {
                    label: "tentative or coasting".into(),
                    points: thin(
                        &per_step
                            .iter()
                            .map(|(k, c)| (t_of(*k as f64 / 1e3), c.1))
                            .collect::<Vec<_>>(),
                    ),
                },
            ];
            draw(
                dir,
                format!("{FIGURE_PREFIX}tracks{k}-count.png"),
                format!("{}: live tracks over time", name_of(p)),
                &mut missing,
                &mut figures,
                |path| series_plot(path, "tracks", ("time (s)", "tracks"), false, &counts),
            );
        }
        table(
            &mut out,
            &[
                "file",
                "rows",
                "tracks",
                "confirmed tracks",
                "median confirmed lifetime (s)",
                "most confirmed at once",
            ],
            &rows,
        );
        for fg in figures.drain(..) {
            embed_figure(&mut out, dir, &fg, &missing);
        }
    }
    out.push_str("</body></html>\n");
    Ok(out)
}
