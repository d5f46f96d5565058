//! YOLO-format detector output -> [`SensorFrame`]s of [`FrameData::CameraDetections`] for one
//! camera.
//!
//! ## Layout
//!
//! ```text
//! DIR/
//!   classes.txt      class names, one per line: line k (0-based, blank lines included) names
//!                    class k (YOLO's `classes.txt` / `obj.names`); or pass the names yourself
//!   timestamps.csv   optional: header `frame,t_ns`, one row per frame (its sample time, ns)
//!   000000.txt       one file per frame, named by its frame number (the trailing digits of the
//!   000001.txt       file stem: `000123.txt`, `frame_123.txt`); one line per box:
//!   ...              `class cx cy w h [conf]`, the class index, the box centre and size
//!                    normalised to the image width and height, the confidence in [0, 1]
//!                    (absent: 1); blank lines are skipped
//! ```
//!
//! Frame timing ([`FrameTiming`]) is either a rate and a start stamp (frame `n` at
//! `start + n / rate`; the frames are the files present, an empty file being a frame that saw
//! nothing) or a `timestamps.csv` (every row is a frame; a row without a file is a frame that
//! saw nothing, a file without a row is an error). Frames come out in time order.
//!
//! Every malformed line is an [`IoError::Import`] naming the file and line: a wrong field
//! count, a number that does not parse or is not finite, a class index without a name, a zero
//! or negative size, a confidence outside [0, 1]. Box centres outside [0, 1] are kept (a
//! detector may place a cut box's centre outside the image); the camera front-end handles
//! them.
//!
//! ```
//! use infraloc_core::stream::{FrameData, SensorId};
//! use infraloc_core::time::Timestamp;
//! use infraloc_io::import::yolo::{self, FrameTiming, YoloImport};
//!
//! let dir = tempfile::tempdir()?;
//! std::fs::write(dir.path().join("classes.txt"), "car\npedestrian\n")?;
//! std::fs::write(dir.path().join("000002.txt"), "0 0.5 0.5 0.1 0.2 0.9\n1 0.25 0.75 0.02 0.1\n")?;
//! let import = YoloImport {
//!     camera: SensorId::new("rsu1_camera"),
//!     image_width_px: 1920,
//!     image_height_px: 1080,
//!     classes: None, // read classes.txt
//!     timing: FrameTiming::Rate { rate_hz: 10.0, start: Timestamp::from_nanos(0) },
//! };
//! let frames = yolo::read_dir(dir.path(), &import)?;
//! assert_eq!(frames[0].stamp, Timestamp::from_nanos(200_000_000));
//! let FrameData::CameraDetections(boxes) = &frames[0].data else { unreachable!() };
//! assert_eq!((boxes[0].class.as_str(), boxes[0].bbox.u_min), ("car", 864.0));
//! assert_eq!((boxes[1].class.as_str(), boxes[1].score), ("pedestrian", 1.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use infraloc_core::stream::{BoxDetection, FrameData, PixelBox, SensorFrame, SensorId};
use infraloc_core::time::{Duration, Timestamp};

use crate::error::IoError;

/// The class-name file's name in the directory.
pub const CLASSES_FILE: &str = "classes.txt";
/// The timing table's usual name in the directory.
pub const TIMESTAMPS_FILE: &str = "timestamps.csv";

/// How frame numbers map to sample times.
#[derive(Debug, Clone, PartialEq)]
pub enum FrameTiming {
    /// Frame `n` at `start + n / rate_hz`.
    Rate {
        /// Frame rate, Hz.
        rate_hz: f64,
        /// Time of frame 0.
        start: Timestamp,
    },
    /// A `frame,t_ns` CSV (usually `DIR/timestamps.csv`).
    Csv(PathBuf),
}

/// What to import and how.
#[derive(Debug, Clone, PartialEq)]
pub struct YoloImport {
    /// The camera's sensor id (as the pack config names it).
    pub camera: SensorId,
    /// Image width, px (the normalisation of `cx`, `w`).
    pub image_width_px: u32,
    /// Image height, px (the normalisation of `cy`, `h`).
    pub image_height_px: u32,
    /// Class names by index; `None` reads `DIR/classes.txt`.
    pub classes: Option<Vec<String>>,
    /// Frame timing.
    pub timing: FrameTiming,
}

/// Reads a YOLO detection directory into camera-detection frames, in time order.
pub fn read_dir(dir: impl AsRef<Path>, import: &YoloImport) -> Result<Vec<SensorFrame>, IoError> {
    let dir = dir.as_ref();
    if import.image_width_px == 0 || import.image_height_px == 0 {
        return Err(IoError::InvalidArgument {
            name: "image size".into(),
            message: format!("{} x {} px", import.image_width_px, import.image_height_px),
        });
    }
    let classes = match &import.classes {
        Some(c) => c.clone(),
        None => read_class_names(dir.join(CLASSES_FILE))?,
    };
    let files = frame_files(dir)?;
    let stamps: BTreeMap<u64, (Timestamp, Option<PathBuf>)> = match &import.timing {
        FrameTiming::Rate { rate_hz, start } => {
            if !(rate_hz.is_finite() && *rate_hz > 0.0) {
                return Err(IoError::InvalidArgument {
                    name: "frame rate".into(),
                    message: format!("must be a finite number > 0 Hz, got {rate_hz}"),
                });
            }
            let mut out = BTreeMap::new();
            for (n, path) in files {
                let offset = Duration::from_secs_f64(n as f64 / rate_hz).as_nanos();
                let Some(ns) = start.as_nanos().checked_add(offset).filter(|_| offset < i64::MAX)
                else {
                    return Err(IoError::Import {
                        path,
                        line: None,
                        message: format!("frame {n} at {rate_hz} Hz is beyond the time range"),
                    });
                };
                out.insert(n, (Timestamp::from_nanos(ns), Some(path)));
            }
            out
        }
        FrameTiming::Csv(csv_path) => {
            let mut out: BTreeMap<u64, (Timestamp, Option<PathBuf>)> =
                read_timestamps(csv_path)?.into_iter().map(|(n, t)| (n, (t, None))).collect();
            for (n, path) in files {
                let Some(slot) = out.get_mut(&n) else {
                    return Err(IoError::Import {
                        path,
                        line: None,
                        message: format!("frame {n} has no row in {}", csv_path.display()),
                    });
                };
                slot.1 = Some(path);
            }
            out
        }
    };
    let (w, h) = (f64::from(import.image_width_px), f64::from(import.image_height_px));
    let mut frames = Vec::with_capacity(stamps.len());
    for (stamp, path) in stamps.into_values() {
        let boxes = match path {
            Some(p) => read_frame(&p, &classes, w, h)?,
            None => Vec::new(),
        };
        frames.push(SensorFrame {
            stamp,
            sensor: import.camera.clone(),
            data: FrameData::CameraDetections(boxes),
        });
    }
    frames.sort_by_key(|f| f.stamp);
    Ok(frames)
}

/// Class names, one per line (line k names class k; trailing whitespace trimmed; trailing
/// blank lines ignored). An empty name in the middle is an error naming its line.
pub fn read_class_names(path: impl AsRef<Path>) -> Result<Vec<String>, IoError> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let mut names: Vec<String> = text.lines().map(|l| l.trim().to_string()).collect();
    while names.last().is_some_and(String::is_empty) {
        names.pop();
    }
    if let Some(i) = names.iter().position(String::is_empty) {
        return Err(import_error(path, i + 1, "empty class name"));
    }
    if names.is_empty() {
        return Err(IoError::Import {
            path: path.into(),
            line: None,
            message: "no class names".into(),
        });
    }
    Ok(names)
}

/// A `frame,t_ns` timing table: frame number -> stamp.
pub fn read_timestamps(path: impl AsRef<Path>) -> Result<BTreeMap<u64, Timestamp>, IoError> {
    let path = path.as_ref();
    let text = read_text(path)?;
    let mut lines = text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    match lines.next() {
        Some((_, header)) if header.split(',').map(str::trim).eq(["frame", "t_ns"]) => {}
        _ => return Err(import_error(path, 1, "the header must be `frame,t_ns`")),
    }
    let mut out = BTreeMap::new();
    for (i, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let [frame, t] = fields[..] else {
            return Err(import_error(
                path,
                i + 1,
                format!("expected 2 fields, got {}", fields.len()),
            ));
        };
        let n: u64 = frame.parse().map_err(|_| {
            import_error(path, i + 1, format!("field `frame`: not a frame number: {frame:?}"))
        })?;
        let t: i64 = t.parse().map_err(|_| {
            import_error(path, i + 1, format!("field `t_ns`: not an integer: {t:?}"))
        })?;
        if out.insert(n, Timestamp::from_nanos(t)).is_some() {
            return Err(import_error(path, i + 1, format!("frame {n} is listed twice")));
        }
    }
    Ok(out)
}

fn read_text(path: &Path) -> Result<String, IoError> {
    std::fs::read_to_string(path).map_err(|source| IoError::Io { path: path.into(), source })
}

fn import_error(path: &Path, line: usize, message: impl Into<String>) -> IoError {
    IoError::Import { path: path.into(), line: Some(line as u64), message: message.into() }
}

/// The frame files of `dir` (every `.txt` but the class file) by frame number.
fn frame_files(dir: &Path) -> Result<BTreeMap<u64, PathBuf>, IoError> {
    let entries =
        std::fs::read_dir(dir).map_err(|source| IoError::Io { path: dir.into(), source })?;
    let mut out = BTreeMap::new();
    for entry in entries {
        let path = entry.map_err(|source| IoError::Io { path: dir.into(), source })?.path();
        let is_txt = path.extension().is_some_and(|e| e == "txt");
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        if !is_txt || name == CLASSES_FILE {
            continue;
        }
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
        let digits = &stem[stem.trim_end_matches(|c: char| c.is_ascii_digit()).len()..];
        let n: u64 = digits.parse().map_err(|_| IoError::Import {
            path: path.clone(),
            line: None,
            message: "not a frame file: its name must end in the frame number (`000123.txt`)"
                .into(),
        })?;
        if let Some(other) = out.insert(n, path.clone()) {
            return Err(IoError::Import {
                path,
                line: None,
                message: format!("frame {n} is also {}", other.display()),
            });
        }
    }
    Ok(out)
}

/// The boxes of one frame file.
fn read_frame(
    path: &Path,
    classes: &[String],
    w: f64,
    h: f64,
) -> Result<Vec<BoxDetection>, IoError> {
    parse_frame(&read_text(path)?, classes, w, h, path)
}

/// The boxes of one frame file's text (`class cx cy w h [conf]` per line, normalised to the
/// `w x h` px image; blank lines skipped); a malformed line is an error naming `path` and the
/// line. What [`read_dir`] does with each file, for in-memory input.
pub fn parse_frame(
    text: &str,
    classes: &[String],
    w: f64,
    h: f64,
    path: &Path,
) -> Result<Vec<BoxDetection>, IoError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        out.push(parse_line(line, classes, w, h).map_err(|m| import_error(path, i + 1, m))?);
    }
    Ok(out)
}

fn parse_line(line: &str, classes: &[String], w: f64, h: f64) -> Result<BoxDetection, String> {
    let fields: Vec<&str> = line.split_whitespace().collect();
    if !(5..=6).contains(&fields.len()) {
        return Err(format!("expected `class cx cy w h [conf]`, got {} fields", fields.len()));
    }
    let class: usize = fields[0]
        .parse()
        .map_err(|_| format!("field `class`: not a class index: {:?}", fields[0]))?;
    let name = classes.get(class).ok_or_else(|| {
        format!("field `class`: index {class} has no name ({} classes)", classes.len())
    })?;
    let mut v = [0.0; 5];
    for (k, (slot, field)) in v.iter_mut().zip(&fields[1..]).enumerate() {
        let key = ["cx", "cy", "w", "h", "conf"][k];
        *slot = field
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("field `{key}`: not a finite number: {field:?}"))?;
    }
    let [cx, cy, bw, bh, conf] = v;
    let score = if fields.len() == 6 { conf } else { 1.0 };
    if bw <= 0.0 || bh <= 0.0 {
        return Err(format!("fields `w`, `h`: the box size must be > 0, got {bw} x {bh}"));
    }
    if !(0.0..=1.0).contains(&score) {
        return Err(format!("field `conf`: must be in [0, 1], got {score}"));
    }
    Ok(BoxDetection {
        class: name.clone(),
        score,
        bbox: PixelBox {
            u_min: (cx - 0.5 * bw) * w,
            v_min: (cy - 0.5 * bh) * h,
            u_max: (cx + 0.5 * bw) * w,
            v_max: (cy + 0.5 * bh) * h,
        },
    })
}

#[cfg(test)]
#[path = "yolo_tests.rs"]
mod tests;
