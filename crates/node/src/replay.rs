//! `infraloc replay LOG.mcap`: publishes a sensor log's frames on
//! `infraloc/<region>/sensors/<sensor_id>` ([`crate::codec`] encoding) with their original
//! timing, or `rate` times faster, so any simulated or recorded run drives live nodes.
//!
//! Frames go out in the log's order (arrival order: a late sample stays late). Each waits until
//! its stamp's offset from the first frame, divided by `rate`, has elapsed since the start; a
//! frame stamped before an earlier one goes out at once.

use std::collections::BTreeMap;
use std::time::{Duration as StdDuration, Instant};

use infraloc_core::stream::{SensorFrame, SensorId};
use serde::Serialize;

use crate::error::NodeError;
use crate::keyexpr;
use crate::{Shutdown, codec};

/// How a replay runs.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayOptions {
    /// The region of the sensor keys.
    pub region: String,
    /// Speed-up over the log's own timing (1: real time); infinite: as fast as possible.
    pub rate: f64,
    /// Before the first frame, wait at most this long for every sensor's key to have a
    /// subscriber (Zenoh drops a sample nobody subscribed to), s.
    pub wait_s: f64,
}

/// What a replay did.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ReplayStats {
    /// Frames published, by sensor.
    pub published: BTreeMap<String, u64>,
    /// Frames whose kind has no live encoding (skipped).
    pub unencodable: u64,
    /// Sensors that had no subscriber when the replay started.
    pub unmatched: Vec<String>,
    /// Wall time from the first frame to the last, s.
    pub elapsed_s: f64,
}

/// Publishes `frames` (log order) on `session`; stops early when `shutdown` fires.
pub async fn replay(
    session: &zenoh::Session,
    frames: &[SensorFrame],
    opts: &ReplayOptions,
    shutdown: Shutdown,
) -> Result<ReplayStats, NodeError> {
    if opts.rate.is_nan() || opts.rate <= 0.0 {
        return Err(NodeError::Zenoh(format!("replay rate {} must be positive", opts.rate)));
    }
    let mut publishers = BTreeMap::new();
    for f in frames {
        if !publishers.contains_key(&f.sensor) {
            let k = keyexpr::sensor_key(&opts.region, f.sensor.as_str())?;
            publishers.insert(f.sensor.clone(), session.declare_publisher(k).await?);
        }
    }
    let mut stats = ReplayStats::default();
    let deadline = Instant::now() + StdDuration::from_secs_f64(opts.wait_s.max(0.0));
    loop {
        let mut unmatched: Vec<&SensorId> = Vec::new();
        for (s, p) in &publishers {
            if !p.matching_status().await?.matching() {
                unmatched.push(s);
            }
        }
        if unmatched.is_empty() || Instant::now() >= deadline || shutdown.is_triggered() {
            stats.unmatched = unmatched.iter().map(|s| s.to_string()).collect();
            break;
        }
        tokio::time::sleep(StdDuration::from_millis(WAIT_POLL_MS)).await;
    }
    let Some(first) = frames.first() else {
        return Ok(stats);
    };
    let t0 = first.stamp;
    let start = Instant::now();
    for f in frames {
        if shutdown.is_triggered() {
            break;
        }
        if opts.rate.is_finite() {
            let offset_s = f.stamp.secs_since(t0) / opts.rate;
            if offset_s > 0.0 {
                let due = start + StdDuration::from_secs_f64(offset_s);
                tokio::time::sleep_until(due.into()).await;
            }
        }
        let bytes = match codec::encode(f) {
            Ok(b) => b,
            Err(e) => {
                stats.unencodable += 1;
                tracing::warn!("replay: skipped a frame of {}: {e}", f.sensor);
                continue;
            }
        };
        if let Some(p) = publishers.get(&f.sensor) {
            p.put(bytes).await?;
            *stats.published.entry(f.sensor.to_string()).or_default() += 1;
        }
    }
    stats.elapsed_s = start.elapsed().as_secs_f64();
    Ok(stats)
}

/// Poll period while waiting for subscribers, ms.
const WAIT_POLL_MS: u64 = 50;
