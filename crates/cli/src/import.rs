//! `infraloc import KIND INPUT --out LOG.mcap`: foreign recordings to an infraloc sensor log.
//! What was mapped, not mapped and skipped is returned as an [`ImportReport`] (printed by the
//! binary); an unmappable message is never fatal.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use infraloc_core::geo::Geodetic;
use infraloc_core::stream::FrameData;
use infraloc_core::stream::SensorFrame;
use infraloc_core::stream::SensorId;
use infraloc_core::time::{Duration, Timestamp};
use infraloc_io::atomic::{AtomicFile, refuse_output_over_input};
use infraloc_io::import::report::{ImportReport, write_log};
use infraloc_io::import::ros::TopicMap;
use infraloc_io::import::ti_radar::{self, TiLayout, TiRadarOptions};
use infraloc_io::import::{comma2k19, csv, mcap_ros2, rosbag, sbp};
use infraloc_io::log::{self, LogMetadata, TruthWriter};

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

/// The arguments of the ROS importers (`rosbag`, `mcap`).
#[derive(Debug, Clone, clap::Args)]
pub struct RosArgs {
    /// The recording (a ROS 1 bag, or an MCAP file).
    pub input: PathBuf,
    /// Output sensor log (MCAP).
    #[arg(long)]
    pub out: PathBuf,
    /// Topic map (TOML, examples/config/import-map.toml): topic -> sensor id and mount
    /// rotation; without it every mappable topic is imported under a name made from it.
    #[arg(long)]
    pub map: Option<PathBuf>,
    #[command(flatten)]
    pub origin: OriginArgs,
}

/// The importers.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum ImportCommand {
    /// ROS 1 bag (format 2.0): sensor_msgs/Imu, NavSatFix, nav_msgs/Odometry and
    /// geometry_msgs/Twist(WithCovariance)Stamped as IMU, GNSS and wheel-speed frames; other
    /// topics listed as not mapped. Origin: the first fix unless given.
    Rosbag(RosArgs),
    /// Any ROS 2 MCAP (uncompressed, zstd or lz4 chunks): the standard types as for `rosbag`,
    /// and every type of infraloc's own logs (RadarScan, Detection2DArray, infraloc_msgs).
    /// Origin: the file's `infraloc` metadata, else the first fix, unless given.
    Mcap(RosArgs),
    /// A folder of CSV files, one per frame kind (the layouts of `infraloc export csv`,
    /// documented in infraloc_io::import::csv). Origin: origin.csv unless given.
    Csv {
        /// The folder.
        input: PathBuf,
        /// Output sensor log (MCAP).
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        origin: OriginArgs,
    },
    /// A comma2k19 segment folder (.npy arrays): CAN speed and steering, IMU and u-blox fixes
    /// to the log, the fused reference pose to the ground-truth file beside it
    /// (LOG.truth.mcap). Origin: the first reference position.
    Comma2k19 {
        /// The segment folder.
        input: PathBuf,
        /// Output sensor log (MCAP); the truth goes beside it.
        #[arg(long)]
        out: PathBuf,
    },
    /// TI mmWave UART capture (raw bytes of the data port): the SDK 3.x out-of-box demo's
    /// detected points (TLV 1) with their SNR (TLV 7) as radar scans, and the tracking labs'
    /// target lists (TLV 1010, or 7 with `--layout traffic-monitoring`) as object lists.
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
        /// SNR written for points of a packet without side info and for tracker objects, dB.
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        snr_db_without_side_info: f64,
        /// Packet layout: `out-of-box` (40-byte header: the SDK 3.x out-of-box demo and the
        /// Industrial Toolbox 4.x tracking labs) or `traffic-monitoring` (52-byte header: the
        /// Traffic Monitoring lab).
        #[arg(long, value_enum, default_value_t = TiLayoutArg::OutOfBox)]
        layout: TiLayoutArg,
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

/// `--layout` of `import ti-radar` (see [`TiLayout`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TiLayoutArg {
    /// 40-byte header, TLV length of the payload.
    OutOfBox,
    /// 52-byte header, TLV length including its header.
    TrafficMonitoring,
}

impl From<TiLayoutArg> for TiLayout {
    fn from(arg: TiLayoutArg) -> Self {
        match arg {
            TiLayoutArg::OutOfBox => TiLayout::OutOfBox,
            TiLayoutArg::TrafficMonitoring => TiLayout::TrafficMonitoring,
        }
    }
}

/// The exporters.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum ExportCommand {
    /// A sensor log as a folder of CSV files, one per frame kind, and origin.csv (the layouts
    /// `infraloc import csv` reads back to the same frames).
    Csv {
        /// The sensor log (MCAP).
        input: PathBuf,
        /// Output folder (created if missing; each file written atomically).
        #[arg(long)]
        out: PathBuf,
    },
}

/// Runs an export; returns what it did.
pub fn export(command: &ExportCommand) -> Result<ImportReport> {
    match command {
        ExportCommand::Csv { input, out } => {
            let (meta, frames) = log::read_all(input)?;
            let (files, report) = csv::write_dir(out, input, &meta.origin, &frames)?;
            for f in files {
                eprintln!("wrote {}", f.display());
            }
            Ok(report)
        }
    }
}

fn topic_map(path: Option<&Path>) -> Result<TopicMap> {
    let Some(path) = path else { return Ok(TopicMap::default()) };
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading the topic map {}", path.display()))?;
    infraloc_core::config::load(&text).with_context(|| format!("topic map {}", path.display()))
}

fn first_fix(frames: &[SensorFrame]) -> Option<Geodetic> {
    frames.iter().find_map(|f| match &f.data {
        FrameData::Gnss(fix) => Some(fix.position),
        _ => None,
    })
}

/// Runs an import; returns what it did.
pub fn run(command: &ImportCommand) -> Result<ImportReport> {
    match command {
        ImportCommand::Rosbag(RosArgs { input, out, map, origin }) => {
            let (frames, mut report) = rosbag::read_file(input, &topic_map(map.as_deref())?)?;
            let default = first_fix(&frames).unwrap_or(NULL_ISLAND);
            let meta = origin.metadata("rosbag", input, default)?;
            report.frames_written = write_log(out, input, &meta, frames)?;
            Ok(report)
        }
        ImportCommand::Mcap(RosArgs { input, out, map, origin }) => {
            let (import, mut report) = mcap_ros2::read_file(input, &topic_map(map.as_deref())?)?;
            let default = import.origin.or(first_fix(&import.frames)).unwrap_or(NULL_ISLAND);
            let meta = origin.metadata("mcap", input, default)?;
            report.frames_written = write_log(out, input, &meta, import.frames)?;
            Ok(report)
        }
        ImportCommand::Csv { input, out, origin } => {
            let (log, mut report) = csv::read_dir(input)?;
            let default = log.origin.or(first_fix(&log.frames));
            anyhow::ensure!(
                default.is_some() || origin.origin_lat_deg.is_some(),
                "{}: no origin.csv and no fix: give --origin-lat-deg / --origin-lon-deg / \
                 --origin-height-m",
                input.display()
            );
            let meta = origin.metadata("csv", input, default.unwrap_or(NULL_ISLAND))?;
            report.frames_written = write_log(out, input, &meta, log.frames)?;
            Ok(report)
        }
        ImportCommand::Comma2k19 { input, out } => {
            let import = comma2k19::read_segment(input)?;
            let mut report = import.report;
            let truth_out = log::truth_path(out);
            refuse_output_over_input(&truth_out, &[input.as_path()])?;
            let truth_file = AtomicFile::create(&truth_out)?;
            let mut writer = TruthWriter::create(truth_file.temp_path(), &import.metadata)?;
            for state in &import.truth {
                writer.write(state)?;
            }
            writer.finish()?;
            report.frames_written = write_log(out, input, &import.metadata, import.frames)?;
            truth_file.commit()?;
            eprintln!("wrote {} truth states to {}", import.truth.len(), truth_out.display());
            Ok(report)
        }
        ImportCommand::TiRadar {
            input,
            out,
            frame_period_ms,
            start_s,
            sensor,
            snr_db_without_side_info,
            layout,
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
            options.layout = (*layout).into();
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
