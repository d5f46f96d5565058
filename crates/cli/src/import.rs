//! `infraloc import KIND INPUT --out LOG.mcap`: foreign recordings to an infraloc sensor log.
//! What was mapped, not mapped and skipped is returned as an [`ImportReport`] (printed by the
//! binary); an unmappable message is never fatal.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use infraloc_core::geo::Geodetic;
use infraloc_core::stream::FrameData;
use infraloc_core::stream::SensorId;
use infraloc_core::time::{Duration, Timestamp};
use infraloc_io::import::report::{ImportReport, write_log};
use infraloc_io::import::sbp;
use infraloc_io::import::ti_radar::{self, TiRadarOptions};
use infraloc_io::log::LogMetadata;

/// 0 N 0 E, 0 m: the origin of a log whose input has no position.
const NULL_ISLAND: Geodetic = Geodetic { lat_rad: 0.0, lon_rad: 0.0, height_m: 0.0 };

/// The ENU origin written in the log's metadata: given in full, or the importer's default
/// (`ti-radar`: 0 N 0 E 0 m, set it to the site's; `sbp`: the first written fix).
#[derive(Debug, Clone, clap::Args)]
pub struct OriginArgs {
    /// Latitude of the log's ENU origin, degrees.
    #[arg(long, allow_negative_numbers = true, requires_all = ["origin_lon_deg", "origin_height_m"])]
    pub origin_lat_deg: Option<f64>,
    /// Longitude of the log's ENU origin, degrees.
    #[arg(long, allow_negative_numbers = true, requires_all = ["origin_lat_deg", "origin_height_m"])]
    pub origin_lon_deg: Option<f64>,
    /// Height of the log's ENU origin above the WGS84 ellipsoid, m.
    #[arg(long, allow_negative_numbers = true, requires_all = ["origin_lat_deg", "origin_lon_deg"])]
    pub origin_height_m: Option<f64>,
}

impl OriginArgs {
    fn metadata(&self, kind: &str, input: &Path, default: Geodetic) -> Result<LogMetadata> {
        let origin = match (self.origin_lat_deg, self.origin_lon_deg, self.origin_height_m) {
            (Some(lat), Some(lon), Some(h)) => Geodetic::from_degrees(lat, lon, h)
                .context("invalid --origin-lat-deg / --origin-lon-deg / --origin-height-m")?,
            _ => default,
        };
        let mut meta = LogMetadata::new(origin);
        meta.extra.insert("imported_from".into(), kind.into());
        meta.extra.insert(
            "source_file".into(),
            input.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        );
        Ok(meta)
    }
}

/// The importers.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum ImportCommand {
    /// TI mmWave SDK 3.x out-of-box demo UART capture (raw bytes of the data port): detected
    /// points (TLV 1) with their SNR (TLV 7) as radar scans.
    TiRadar {
        /// The capture (binary, as read from the data UART).
        input: PathBuf,
        /// Output sensor log (MCAP).
        #[arg(long)]
        out: PathBuf,
        /// The chirp configuration's frame period (`frameCfg` periodicity), ms: packet k after
        /// the first is stamped start + k x period.
        #[arg(long)]
        frame_period_ms: f64,
        /// Stamp of the first packet, s.
        #[arg(long, default_value_t = 0.0)]
        start_s: f64,
        /// Sensor id of the scans.
        #[arg(long, default_value = "radar")]
        sensor: String,
        /// SNR written for points of a packet without side info, dB.
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        snr_db_without_side_info: f64,
        #[command(flatten)]
        origin: OriginArgs,
    },
    /// Swift Navigation SBP log (Piksi / Duro): MSG_POS_LLH and MSG_POS_LLH_COV as GNSS fixes
    /// stamped in GPS time; other messages listed as not mapped.
    Sbp {
        /// The SBP log (raw frames, as written by the receiver or `sbp2json`'s input).
        input: PathBuf,
        /// Output sensor log (MCAP).
        #[arg(long)]
        out: PathBuf,
        /// Sensor id of the fixes.
        #[arg(long, default_value = "gnss")]
        sensor: String,
        #[command(flatten)]
        origin: OriginArgs,
    },
}

/// Runs an import; returns what it did.
pub fn run(command: &ImportCommand) -> Result<ImportReport> {
    match command {
        ImportCommand::TiRadar {
            input,
            out,
            frame_period_ms,
            start_s,
            sensor,
            snr_db_without_side_info,
            origin,
        } => {
            anyhow::ensure!(
                frame_period_ms.is_finite() && *frame_period_ms > 0.0,
                "--frame-period-ms must be a positive number of milliseconds, got {frame_period_ms}"
            );
            anyhow::ensure!(start_s.is_finite() && *start_s >= 0.0, "--start-s must be >= 0");
            let mut options = TiRadarOptions::new(Duration::from_secs_f64(frame_period_ms / 1e3));
            options.start = Timestamp::from_secs_f64(*start_s);
            options.sensor = SensorId::new(sensor.as_str());
            options.snr_db_without_side_info = *snr_db_without_side_info;
            let (frames, mut report) = ti_radar::read_file(input, &options)?;
            let meta = origin.metadata("ti-radar", input, NULL_ISLAND)?;
            report.frames_written = write_log(out, input, &meta, frames)?;
            Ok(report)
        }
        ImportCommand::Sbp { input, out, sensor, origin } => {
            let (log, mut report) = sbp::read_file(input, &SensorId::new(sensor.as_str()))?;
            let first_fix = log.frames.iter().find_map(|f| match &f.data {
                FrameData::Gnss(fix) => Some(fix.position),
                _ => None,
            });
            let meta = origin.metadata("sbp", input, first_fix.unwrap_or(NULL_ISLAND))?;
            report.frames_written = write_log(out, input, &meta, log.frames)?;
            Ok(report)
        }
    }
}
