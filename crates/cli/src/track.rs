//! `infraloc track`: a log's road-side detections through a pack's front-ends and the
//! multi-target tracker, to a tracks CSV (`infraloc_io::tracks`).

use std::path::Path;

use anyhow::{Context, Result, bail};
use infraloc_core::geo::LocalTangentPlane;
use infraloc_core::pack::{Pack, PackStats};
use infraloc_core::track::{Method, Tracker, TrackerConfig};
use infraloc_eval::active::TrackChain;
use infraloc_io::atomic::refuse_output_over_input;
use infraloc_io::log::LogReader;
use infraloc_io::tracks::{TrackRow, TracksWriter};

/// Detections later than this behind the newest are reordered into time order before the
/// tracker, s (the chain's window, one fact in one place).
pub use infraloc_eval::active::chain::REORDER_WINDOW_S;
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
    let tracker = Tracker::new(cfg).with_context(|| "tracker configuration")?;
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
    // The chain (reorder window, front-ends, tracker) as the experiments run it; each frame's
    // rows are written before the next frame is read (a write error stops the run).
    let mut chain = TrackChain::new(pack, tracker);
    let mut rows: Vec<TrackRow> = Vec::new();
    for frame in reader.frames() {
        chain.push(frame?, &mut |r| rows.push(r))?;
        for r in rows.drain(..) {
            w.write(&r)?;
        }
    }
    let stats = chain.finish(&mut |r| rows.push(r))?;
    for r in rows.drain(..) {
        w.write(&r)?;
    }
    w.finish()?;
    let summary = TrackSummary {
        scans: stats.scans,
        rows: stats.rows,
        confirmed_tracks: stats.confirmed_tracks,
        late_frames: stats.late_frames,
        invalid_frames: reader.skipped().count,
        pack: stats.pack,
    };
    Ok(summary)
}
