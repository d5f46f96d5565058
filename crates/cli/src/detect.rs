//! `infraloc detect signs IMAGES... --out sign_detections.csv` (feature `detect`): reads the
//! AprilTag codes in grayscale IR images ([`infraloc_detect`]) and writes them as the sign-code
//! detections the localizer consumes, in the `sign_detections.csv` layout of `infraloc export
//! csv`, so that `infraloc import csv DIR` puts them in a log beside the car's other sensors.
//!
//! Each image is one frame of the sign camera: an image with no code is written as a frame with
//! an empty list (the camera looked and saw nothing, which is not the same as a silent camera).
//! Stamps: with `--period-ms P`, image k (in the order given) is stamped `--start-s` + k·P;
//! without it each file's stem must be its stamp in integer nanoseconds (the usual name of an
//! image dumped from a ROS bag, `1533843634123456789.png`), and the images must be given in
//! time order. `--json` also prints every detection with its corners, Hamming distance and
//! decision margin.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use infraloc_core::stream::{FrameData, SensorFrame, SensorId};
use infraloc_core::time::Timestamp;
use infraloc_detect::{ReaderConfig, SignReader, TagDetection, read_gray};
use infraloc_io::import::csv::{CsvKind, write_frames};

/// `infraloc detect ...`.
#[derive(clap::Subcommand)]
pub enum DetectCommand {
    /// Read the AprilTag codes in grayscale images (PNG or PGM) and write them as sign-code
    /// detections (`sign_detections.csv`, for `infraloc import csv`).
    Signs(SignsArgs),
}

/// `infraloc detect signs`.
#[derive(clap::Args)]
pub struct SignsArgs {
    /// The images, in time order (PNG or PGM, converted to grayscale).
    #[arg(required = true)]
    pub images: Vec<PathBuf>,
    /// Output CSV (the `sign_detections.csv` layout; name it so inside a CSV folder for
    /// `infraloc import csv`).
    #[arg(long)]
    pub out: PathBuf,
    /// The sign camera's sensor id (the one the passive configuration names).
    #[arg(long, default_value = "ir_camera")]
    pub sensor: String,
    /// The tag family (tag36h11, tag25h9, tag16h5, tagstandard41h12, ...).
    #[arg(long, default_value = infraloc_detect::DEFAULT_FAMILY)]
    pub family: String,
    /// Bit errors corrected (at most the family's safe limit).
    #[arg(long, default_value_t = infraloc_detect::DEFAULT_MAX_HAMMING)]
    pub max_hamming: u8,
    /// Smallest decision margin reported, grey levels.
    #[arg(long, default_value_t = infraloc_detect::DEFAULT_MIN_DECISION_MARGIN)]
    pub min_decision_margin: f64,
    /// Decimation before quad detection (1: full resolution).
    #[arg(long, default_value_t = infraloc_detect::DEFAULT_DOWNSCALE)]
    pub downscale: usize,
    /// Stamp the images `--start-s` + k · this period (ms) instead of by their file names.
    #[arg(long)]
    pub period_ms: Option<f64>,
    /// The first image's stamp with `--period-ms`, s on the log clock.
    #[arg(long, default_value_t = 0.0)]
    pub start_s: f64,
    /// Also print every detection as JSON (one object per image).
    #[arg(long)]
    pub json: bool,
}

/// What `detect signs` read.
#[derive(Debug, Clone, PartialEq)]
pub struct SignsSummary {
    /// Images read.
    pub images: usize,
    /// Images with at least one code.
    pub with_codes: usize,
    /// Codes read.
    pub codes: usize,
}

/// Runs a `detect` subcommand.
pub fn run(command: DetectCommand) -> Result<()> {
    match command {
        DetectCommand::Signs(args) => {
            let (summary, per_image) = signs(&args)?;
            if args.json {
                println!("{}", serde_json::Value::Array(per_image));
            }
            eprintln!(
                "read {} codes in {} of {} images; wrote {}",
                summary.codes,
                summary.with_codes,
                summary.images,
                args.out.display()
            );
            Ok(())
        }
    }
}

/// The stamp of image `k` at `path` (module docs).
fn stamp(args: &SignsArgs, k: usize, path: &Path) -> Result<Timestamp> {
    match args.period_ms {
        Some(p) => {
            if !(p.is_finite() && p > 0.0) {
                bail!("--period-ms: must be > 0 and finite, got {p}");
            }
            let s = args.start_s + k as f64 * p / 1e3;
            if !(s.is_finite() && s >= 0.0) {
                bail!("--start-s: the stamps must be >= 0 s, got {s} s for image {k}");
            }
            Ok(Timestamp::from_secs_f64(s))
        }
        None => {
            let stem =
                path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let ns: i64 = stem.parse().with_context(|| {
                format!(
                    "{}: the file name is not a stamp in integer nanoseconds; give --period-ms \
                     (and --start-s) to stamp the images in order",
                    path.display()
                )
            })?;
            if ns < 0 {
                bail!("{}: a negative stamp ({ns} ns)", path.display());
            }
            Ok(Timestamp::from_nanos(ns))
        }
    }
}

fn detection_json(d: &TagDetection) -> serde_json::Value {
    serde_json::json!({
        "id": d.id,
        "code_id": d.code_id,
        "corners_px": d.corners_px,
        "bbox_px": [d.bbox.u_min, d.bbox.v_min, d.bbox.u_max, d.bbox.v_max],
        "hamming": d.hamming,
        "decision_margin": d.decision_margin,
    })
}

/// `infraloc detect signs`: reads every image, writes the CSV atomically (the images are never
/// overwritten) and returns the summary and one JSON object per image.
pub fn signs(args: &SignsArgs) -> Result<(SignsSummary, Vec<serde_json::Value>)> {
    let config = ReaderConfig {
        family: args.family.clone(),
        max_hamming: args.max_hamming,
        min_decision_margin: args.min_decision_margin,
        downscale: args.downscale,
    };
    let sensor = SensorId::new(args.sensor.trim());
    if sensor.as_str().is_empty() {
        bail!("--sensor: the sensor id is empty");
    }
    let bar = indicatif::ProgressBar::new(args.images.len() as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} images {msg}")
    {
        bar.set_style(style);
    }
    let mut reader: Option<(usize, usize, SignReader)> = None;
    let mut frames = Vec::with_capacity(args.images.len());
    let mut per_image = Vec::with_capacity(args.images.len());
    let mut summary = SignsSummary { images: 0, with_codes: 0, codes: 0 };
    let mut last: Option<(Timestamp, &Path)> = None;
    for (k, path) in args.images.iter().enumerate() {
        let t = stamp(args, k, path)?;
        if let Some((before, prev)) = last
            && t <= before
        {
            bail!(
                "{}: its stamp ({} ns) is not after {}'s ({} ns); give the images in time order",
                path.display(),
                t.as_nanos(),
                prev.display(),
                before.as_nanos()
            );
        }
        last = Some((t, path));
        let image = read_gray(path)?;
        let same_size =
            matches!(&reader, Some((w, h, _)) if *w == image.width && *h == image.height);
        if !same_size {
            let r = SignReader::new(&config, image.width, image.height)
                .with_context(|| format!("{}", path.display()))?;
            reader = Some((image.width, image.height, r));
        }
        let Some((_, _, r)) = reader.as_mut() else { bail!("internal: no code reader") };
        let found = r.read(&image.pixels).with_context(|| format!("{}", path.display()))?;
        summary.images += 1;
        summary.codes += found.len();
        summary.with_codes += usize::from(!found.is_empty());
        per_image.push(serde_json::json!({
            "image": path.display().to_string(),
            "t_ns": t.as_nanos(),
            "detections": found.iter().map(detection_json).collect::<Vec<_>>(),
        }));
        frames.push(SensorFrame {
            stamp: t,
            sensor: sensor.clone(),
            data: FrameData::SignDetections(
                found.iter().map(TagDetection::sign_detection).collect(),
            ),
        });
        bar.inc(1);
    }
    bar.finish_and_clear();
    let inputs: Vec<&Path> = args.images.iter().map(PathBuf::as_path).collect();
    write_frames(&args.out, &inputs, CsvKind::SignDetections, &frames)?;
    Ok((summary, per_image))
}
