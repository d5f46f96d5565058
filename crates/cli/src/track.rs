//! `infraloc track`: a log's road-side detections through a pack's front-ends and the
//! multi-target tracker, to a tracks CSV (`infraloc_io::tracks`).

use std::path::Path;

use anyhow::{Context, Result, bail};
use infraloc_core::geo::LocalTangentPlane;
use infraloc_core::pack::{FrameOutcome, Pack, PackStats};
use infraloc_core::reorder::ReorderBuffer;
use infraloc_core::stream::SensorFrame;
use infraloc_core::time::Duration;
use infraloc_core::track::{Method, Tracker, TrackerConfig};
use infraloc_io::atomic::refuse_output_over_input;
use infraloc_io::log::LogReader;
use infraloc_io::tracks::{TrackRow, TracksWriter};

/// Detections later than this behind the newest are reordered into time order before the
/// tracker, s: road-side sensors stamp at sample time and arrive after their latency (tens of
/// ms) and clock offsets (docs/design.md 6), in file order.
pub const REORDER_WINDOW_S: f64 = 0.5;
/// The pack's ENU origin may differ from the log's by at most this, m: tracks are written in the
/// log's ENU frame, and a different origin would need a frame change the command does not do.
pub const MAX_ORIGIN_OFFSET_M: f64 = 0.01;

/// What `infraloc track` did.
#[derive(Debug, Clone, Default)]
pub struct TrackSummary {
    /// Scans given to the tracker.
    pub scans: u64,
    /// Rows written (one per live track per scan).
    pub rows: u64,
    /// Distinct tracks ever confirmed.
    pub confirmed_tracks: usize,
    /// Frames older than the reorder window (dropped).
    pub late_frames: u64,
    /// Frames the log reader dropped for a NaN or infinite field.
    pub invalid_frames: u64,
    /// The front-ends' counts.
    pub pack: PackStats,
}

/// Loads a tracker configuration (`examples/config/tracker.toml` documents every key; absent:
/// the defaults), with `method` overriding its `method` key.
pub fn load_tracker_config(path: Option<&Path>, method: Option<Method>) -> Result<TrackerConfig> {
    let mut cfg = match path {
        None => TrackerConfig::default(),
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            infraloc_core::config::load::<TrackerConfig>(&text)
                .with_context(|| format!("in {}", p.display()))?
        }
    };
    if let Some(m) = method
        && m != cfg.method
    {
        cfg.method = m;
        // The association default follows the method; an explicit one stays (and is checked).
        if m == Method::Thesis {
            cfg.association = None;
        }
    }
    Ok(cfg)
}

/// `infraloc track LOG --mssp MSSP.toml [--config TRACKER.toml] [--method M] --out TRACKS.csv`.
/// The CSV is written atomically; an output that is one of the inputs is refused.
pub fn track(
    log: &Path,
    mssp: &Path,
    config: Option<&Path>,
    method: Option<Method>,
    out: &Path,
) -> Result<TrackSummary> {
    let mut inputs = vec![log, mssp];
    inputs.extend(config);
    refuse_output_over_input(out, &inputs)?;
    let cfg = load_tracker_config(config, method)?;
    let pack = Pack::with_method(infraloc_io::pack::load(mssp)?, cfg.method);
    let mut tracker = Tracker::new(cfg).with_context(|| "tracker configuration")?;
    let mut reader = LogReader::open(log)?;
    let log_origin = reader.metadata().origin;
    let offset = LocalTangentPlane::new(log_origin).enu_from_geodetic(&pack.origin()).coords.norm();
    if offset > MAX_ORIGIN_OFFSET_M {
        bail!(
            "{}: the pack's origin is {offset:.2} m from the origin of {} (tracks are written in the \
             log's ENU frame; give the pack the log's origin)",
            mssp.display(),
            log.display()
        );
    }
    let mut w = TracksWriter::create(out)?;
    let mut summary = TrackSummary::default();
    let mut confirmed = std::collections::BTreeSet::new();
    let mut reorder: ReorderBuffer<SensorFrame> =
        ReorderBuffer::new(Duration::from_secs_f64(REORDER_WINDOW_S));
    let mut step = |f: SensorFrame, s: &mut TrackSummary| -> Result<()> {
        let outcome = pack.scan(&f);
        s.pack.record(&outcome);
        if let FrameOutcome::Scan(o) = outcome {
            let report = tracker.step(&o.scan)?;
            s.scans += 1;
            let t_s = report.stamp.as_secs_f64();
            for t in report.tracks {
                if t.status.is_confirmed() {
                    confirmed.insert(t.id);
                }
                w.write(&TrackRow::from_track(t_s, t))?;
                s.rows += 1;
            }
        }
        Ok(())
    };
    for frame in reader.frames() {
        let frame = frame?;
        if reorder.push(frame.stamp, frame).is_err() {
            summary.late_frames += 1;
        }
        while let Some((_, f)) = reorder.pop_ready() {
            step(f, &mut summary)?;
        }
    }
    while let Some((_, f)) = reorder.pop() {
        step(f, &mut summary)?;
    }
    w.finish()?;
    summary.confirmed_tracks = confirmed.len();
    summary.invalid_frames = reader.skipped().count;
    Ok(summary)
}
