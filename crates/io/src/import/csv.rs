//! Sensor logs as CSV, both ways: [`write_dir`] (`infraloc export csv LOG --out DIR`) writes one
//! CSV file per frame kind into a folder, [`read_dir`] (`infraloc import csv DIR --out LOG`)
//! reads such a folder, written by infraloc or by hand, back into frames. A log exported and
//! imported again gives the same frames (in stamp order).
//!
//! # Layout
//!
//! Every file has a header line with exactly these columns, in this order; `t_ns` is the frame's
//! stamp (integer nanoseconds on the log clock, 0 <= t < 2^31 s), `sensor` its sensor id.
//! Numbers are SI in the units their names end with, written in the shortest form that reads
//! back to the same `f64`. Only the files of kinds present are written; a folder may hold any
//! subset.
//!
//! | file | columns | one row is |
//! |---|---|---|
//! | `origin.csv` | `origin_lat_deg,origin_lon_deg,origin_height_m` | the log's ENU origin (WGS84; height above the ellipsoid); one row |
//! | `wheel_speed.csv` | `t_ns,sensor,speed_mps` | a frame (signed, negative reversing) |
//! | `steering.csv` | `t_ns,sensor,steering_wheel_angle_rad` | a frame (hand-wheel angle, left positive) |
//! | `imu.csv` | `t_ns,sensor,accel_x_mps2,accel_y_mps2,accel_z_mps2,gyro_x_radps,gyro_y_radps,gyro_z_radps` | a frame (body frame x forward, y left, z up; specific force) |
//! | `gnss.csv` | `t_ns,sensor,lat_deg,lon_deg,height_m,horizontal_sigma_m` | a frame (WGS84, height above the ellipsoid, 1-sigma horizontal) |
//! | `sign_detections.csv` | `t_ns,sensor,code_id,u_min_px,v_min_px,u_max_px,v_max_px` | a detection |
//! | `radar_points.csv` | `t_ns,sensor,range_m,azimuth_rad,range_rate_mps,snr_db` | a return (radar frame: azimuth left positive, range rate positive receding) |
//! | `radar_objects.csv` | `t_ns,sensor,object_id,range_m,azimuth_rad,range_rate_mps,snr_db` | an object of the radar's tracker |
//! | `camera_detections.csv` | `t_ns,sensor,class,score,u_min_px,v_min_px,u_max_px,v_max_px` | a box (pixels, u right, v down) |
//!
//! In the last four files (lists), consecutive rows with the same `t_ns` and `sensor` are one
//! frame, and a row whose columns after `sensor` are all empty is a frame with an empty list
//! (a scan that saw nothing). Other files in the folder are listed in the report as not mapped.
//!
//! # Errors
//!
//! A wrong header, a row with the wrong number of fields, a number that does not parse or is
//! not finite, a stamp outside the log's range, a negative sigma or an empty sensor id is an
//! [`IoError::Import`] naming the file, the line and the column. Memory: the frames of the
//! folder (the files are read row by row).

use std::path::{Path, PathBuf};

use infraloc_core::geo::Geodetic;
use infraloc_core::stream::{
    BoxDetection, FrameData, GnssFix, Imu, PixelBox, RadarObject, RadarPoint, SensorFrame,
    SensorId, SignDetection, Steering, WheelSpeed,
};
use infraloc_core::time::Timestamp;

use super::report::ImportReport;
use crate::IoError;
use crate::atomic::{AtomicFile, refuse_output_over_input};

/// The origin file.
pub const ORIGIN_FILE: &str = "origin.csv";
/// The origin file's columns.
pub const ORIGIN_COLUMNS: [&str; 3] = ["origin_lat_deg", "origin_lon_deg", "origin_height_m"];
/// Largest stamp a log holds, ns (`int32` seconds).
const MAX_STAMP_NS: i64 = (i32::MAX as i64 + 1) * 1_000_000_000 - 1;
/// Columns every frame file starts with.
const LEAD: usize = 2;

/// The frame kinds, one file each (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CsvKind {
    /// `wheel_speed.csv`.
    WheelSpeed,
    /// `steering.csv`.
    Steering,
    /// `imu.csv`.
    Imu,
    /// `gnss.csv`.
    Gnss,
    /// `sign_detections.csv`.
    SignDetections,
    /// `radar_points.csv`.
    RadarPoints,
    /// `radar_objects.csv`.
    RadarObjects,
    /// `camera_detections.csv`.
    CameraDetections,
}

impl CsvKind {
    /// Every kind, in the order [`read_dir`] merges files of equal stamps.
    pub const ALL: [CsvKind; 8] = [
        CsvKind::WheelSpeed,
        CsvKind::Steering,
        CsvKind::Imu,
        CsvKind::Gnss,
        CsvKind::SignDetections,
        CsvKind::RadarPoints,
        CsvKind::RadarObjects,
        CsvKind::CameraDetections,
    ];

    /// The file name.
    pub fn file(self) -> &'static str {
        match self {
            CsvKind::WheelSpeed => "wheel_speed.csv",
            CsvKind::Steering => "steering.csv",
            CsvKind::Imu => "imu.csv",
            CsvKind::Gnss => "gnss.csv",
            CsvKind::SignDetections => "sign_detections.csv",
            CsvKind::RadarPoints => "radar_points.csv",
            CsvKind::RadarObjects => "radar_objects.csv",
            CsvKind::CameraDetections => "camera_detections.csv",
        }
    }

    /// The header, `t_ns` and `sensor` included.
    pub fn columns(self) -> &'static [&'static str] {
        const BOX: [&str; 4] = ["u_min_px", "v_min_px", "u_max_px", "v_max_px"];
        match self {
            CsvKind::WheelSpeed => &["t_ns", "sensor", "speed_mps"],
            CsvKind::Steering => &["t_ns", "sensor", "steering_wheel_angle_rad"],
            CsvKind::Imu => &[
                "t_ns",
                "sensor",
                "accel_x_mps2",
                "accel_y_mps2",
                "accel_z_mps2",
                "gyro_x_radps",
                "gyro_y_radps",
                "gyro_z_radps",
            ],
            CsvKind::Gnss => {
                &["t_ns", "sensor", "lat_deg", "lon_deg", "height_m", "horizontal_sigma_m"]
            }
            CsvKind::SignDetections => {
                &["t_ns", "sensor", "code_id", BOX[0], BOX[1], BOX[2], BOX[3]]
            }
            CsvKind::RadarPoints => {
                &["t_ns", "sensor", "range_m", "azimuth_rad", "range_rate_mps", "snr_db"]
            }
            CsvKind::RadarObjects => &[
                "t_ns",
                "sensor",
                "object_id",
                "range_m",
                "azimuth_rad",
                "range_rate_mps",
                "snr_db",
            ],
            CsvKind::CameraDetections => {
                &["t_ns", "sensor", "class", "score", BOX[0], BOX[1], BOX[2], BOX[3]]
            }
        }
    }

    /// Whether one row is one element of a frame's list (module docs).
    fn is_list(self) -> bool {
        matches!(
            self,
            CsvKind::SignDetections
                | CsvKind::RadarPoints
                | CsvKind::RadarObjects
                | CsvKind::CameraDetections
        )
    }

    /// The kind a frame is written as, if any.
    pub fn of(data: &FrameData) -> Option<CsvKind> {
        Some(match data {
            FrameData::WheelSpeed(_) => CsvKind::WheelSpeed,
            FrameData::Steering(_) => CsvKind::Steering,
            FrameData::Imu(_) => CsvKind::Imu,
            FrameData::Gnss(_) => CsvKind::Gnss,
            FrameData::SignDetections(_) => CsvKind::SignDetections,
            FrameData::RadarPoints(_) => CsvKind::RadarPoints,
            FrameData::RadarObjects(_) => CsvKind::RadarObjects,
            FrameData::CameraDetections(_) => CsvKind::CameraDetections,
            _ => return None,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Export.

fn num(v: f64) -> String {
    format!("{v}")
}

fn box_fields(b: &PixelBox) -> [String; 4] {
    [num(b.u_min), num(b.v_min), num(b.u_max), num(b.v_max)]
}

/// The rows of one frame (without `t_ns` and `sensor`).
fn rows(data: &FrameData) -> Vec<Vec<String>> {
    let point = |p: &RadarPoint| {
        vec![num(p.range_m), num(p.azimuth_rad), num(p.range_rate_mps), num(p.snr_db)]
    };
    let list = |rows: Vec<Vec<String>>, width: usize| {
        if rows.is_empty() { vec![vec![String::new(); width]] } else { rows }
    };
    match data {
        FrameData::WheelSpeed(s) => vec![vec![num(s.speed_mps)]],
        FrameData::Steering(s) => vec![vec![num(s.steering_wheel_angle_rad)]],
        FrameData::Imu(i) => {
            vec![i.accel_mps2.iter().chain(&i.gyro_radps).map(|v| num(*v)).collect()]
        }
        FrameData::Gnss(g) => vec![vec![
            num(crate::log::msgs::degrees_round_trip(g.position.lat_rad)),
            num(crate::log::msgs::degrees_round_trip(g.position.lon_rad)),
            num(g.position.height_m),
            num(g.horizontal_sigma_m),
        ]],
        FrameData::SignDetections(d) => list(
            d.iter()
                .map(|s| std::iter::once(s.code_id.clone()).chain(box_fields(&s.bbox)).collect())
                .collect(),
            5,
        ),
        FrameData::RadarPoints(p) => list(p.iter().map(point).collect(), 4),
        FrameData::RadarObjects(o) => list(
            o.iter()
                .map(|o| std::iter::once(o.id.to_string()).chain(point(&o.point)).collect())
                .collect(),
            5,
        ),
        FrameData::CameraDetections(d) => list(
            d.iter()
                .map(|b| {
                    [b.class.clone(), num(b.score)].into_iter().chain(box_fields(&b.bbox)).collect()
                })
                .collect(),
            6,
        ),
        _ => Vec::new(),
    }
}

/// Writes `frames` and `origin` into the folder `dir` (module docs; created if missing) as one
/// set; `input` (the log read) is never overwritten. Returns the files written and the report
/// (frame kinds without a CSV layout are listed as not mapped).
///
/// Every file is first written in full to a temporary file beside its destination; only when
/// all of them succeeded are they renamed over the destinations, one by one. A failure while
/// writing (a full disk, a bad path, a refused output) leaves the folder's earlier files as they
/// were. After the renames, files of the kinds this log lacks that an earlier export left in
/// the folder are removed, so the folder reads back ([`read_dir`]) as exactly this log; other
/// files are not touched. A failure in the rename phase itself (the file system failing between
/// two renames) is reported as an error naming the file it could not replace.
pub fn write_dir(
    dir: &Path,
    input: &Path,
    origin: &Geodetic,
    frames: &[SensorFrame],
) -> Result<(Vec<PathBuf>, ImportReport), IoError> {
    write_dir_checked(dir, input, origin, frames, &mut |_| Ok(()))
}

/// [`write_dir`] with `after_each` called on each destination once its temporary file is
/// written (the tests inject a failure there).
fn write_dir_checked(
    dir: &Path,
    input: &Path,
    origin: &Geodetic,
    frames: &[SensorFrame],
    after_each: &mut dyn FnMut(&Path) -> Result<(), IoError>,
) -> Result<(Vec<PathBuf>, ImportReport), IoError> {
    std::fs::create_dir_all(dir)
        .map_err(|source| IoError::Io { path: dir.to_path_buf(), source })?;
    let mut report = ImportReport::default();
    let mut pending = Vec::new();
    let origin_row = vec![
        num(crate::log::msgs::degrees_round_trip(origin.lat_rad)),
        num(crate::log::msgs::degrees_round_trip(origin.lon_rad)),
        num(origin.height_m),
    ];
    let path = dir.join(ORIGIN_FILE);
    pending.push(write_file(&path, &[input], &ORIGIN_COLUMNS, std::iter::once(origin_row))?);
    after_each(&path)?;
    let mut stale = Vec::new();
    for kind in CsvKind::ALL {
        let path = dir.join(kind.file());
        let of_kind: Vec<&SensorFrame> =
            frames.iter().filter(|f| CsvKind::of(&f.data) == Some(kind)).collect();
        if of_kind.is_empty() {
            if path.is_file() {
                stale.push(path);
            }
            continue;
        }
        let all = frame_rows(of_kind.iter().copied());
        pending.push(write_file(&path, &[input], kind.columns(), all)?);
        after_each(&path)?;
        report.mapped(kind.file(), of_kind.len() as u64);
        report.frames_written += of_kind.len() as u64;
    }
    for f in frames.iter().filter(|f| CsvKind::of(&f.data).is_none()) {
        report.unmapped(f.data.kind(), 1);
    }
    // Every file is written: now (and only now) replace the destinations.
    let mut written = Vec::with_capacity(pending.len());
    for file in pending {
        written.push(file.path().to_path_buf());
        file.commit()?;
    }
    for path in stale {
        std::fs::remove_file(&path).map_err(|source| IoError::Io { path, source })?;
    }
    Ok((written, report))
}

/// The rows of `frames` (all of one kind), `t_ns` and `sensor` first.
fn frame_rows<'a>(
    frames: impl Iterator<Item = &'a SensorFrame>,
) -> impl Iterator<Item = Vec<String>> {
    frames.flat_map(|f| {
        rows(&f.data).into_iter().map(move |r| {
            [f.stamp.as_nanos().to_string(), f.sensor.as_str().to_string()]
                .into_iter()
                .chain(r)
                .collect::<Vec<_>>()
        })
    })
}

/// Writes the frames of one kind as the file `path` in that kind's layout (module docs), through
/// a temporary file renamed on success; `inputs` are never overwritten. Frames of other kinds
/// are an [`IoError::InvalidArgument`]. Returns the frames written.
///
/// `infraloc detect signs` writes its `sign_detections.csv` this way, for `import csv`.
pub fn write_frames(
    path: &Path,
    inputs: &[&Path],
    kind: CsvKind,
    frames: &[SensorFrame],
) -> Result<u64, IoError> {
    if let Some(f) = frames.iter().find(|f| CsvKind::of(&f.data) != Some(kind)) {
        return Err(IoError::InvalidArgument {
            name: "frames".into(),
            message: format!("a {} frame in a {} file", f.data.kind(), kind.file()),
        });
    }
    write_file(path, inputs, kind.columns(), frame_rows(frames.iter()))?.commit()?;
    Ok(frames.len() as u64)
}

/// Writes one CSV file to a temporary file beside `path`; the caller commits it.
fn write_file(
    path: &Path,
    inputs: &[&Path],
    columns: &[&str],
    rows: impl Iterator<Item = Vec<String>>,
) -> Result<AtomicFile, IoError> {
    refuse_output_over_input(path, inputs)?;
    let file = AtomicFile::create(path)?;
    let csv_err = |source| IoError::Csv { path: path.to_path_buf(), source };
    let mut w = ::csv::Writer::from_path(file.temp_path()).map_err(csv_err)?;
    w.write_record(columns).map_err(csv_err)?;
    for row in rows {
        w.write_record(&row).map_err(csv_err)?;
    }
    w.flush().map_err(|source| IoError::Io { path: path.to_path_buf(), source })?;
    drop(w);
    Ok(file)
}

// ---------------------------------------------------------------------------------------------
// Import.

/// One row being read: names the file, line and column of any problem.
struct Row<'a> {
    path: &'a Path,
    line: u64,
    columns: &'a [&'a str],
    record: &'a ::csv::StringRecord,
}

impl Row<'_> {
    fn err(&self, col: usize, message: impl std::fmt::Display) -> IoError {
        IoError::Import {
            path: self.path.to_path_buf(),
            line: Some(self.line),
            message: format!("column `{}`: {message}", self.columns.get(col).unwrap_or(&"?")),
        }
    }
    fn text(&self, col: usize) -> &str {
        self.record.get(col).unwrap_or("")
    }
    fn f64(&self, col: usize) -> Result<f64, IoError> {
        let s = self.text(col).trim();
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(v) => Err(self.err(col, format!("{v} is not finite"))),
            Err(_) => Err(self.err(col, format!("{s:?} is not a number"))),
        }
    }
    fn f64s<const N: usize>(&self, first: usize) -> Result<[f64; N], IoError> {
        let mut out = [0.0; N];
        for (k, v) in out.iter_mut().enumerate() {
            *v = self.f64(first + k)?;
        }
        Ok(out)
    }
    fn bbox(&self, first: usize) -> Result<PixelBox, IoError> {
        let [u_min, v_min, u_max, v_max] = self.f64s::<4>(first)?;
        Ok(PixelBox { u_min, v_min, u_max, v_max })
    }
    fn point(&self, first: usize) -> Result<RadarPoint, IoError> {
        let [range_m, azimuth_rad, range_rate_mps, snr_db] = self.f64s::<4>(first)?;
        Ok(RadarPoint { range_m, azimuth_rad, range_rate_mps, snr_db })
    }
    fn stamp(&self) -> Result<Timestamp, IoError> {
        let s = self.text(0).trim();
        let ns: i64 = s.parse().map_err(|_| self.err(0, format!("{s:?} is not an integer")))?;
        if !(0..=MAX_STAMP_NS).contains(&ns) {
            return Err(self.err(0, format!("{ns} ns is outside the log's 0 ..< 2^31 s")));
        }
        Ok(Timestamp::from_nanos(ns))
    }
    fn sensor(&self) -> Result<SensorId, IoError> {
        let s = self.text(1).trim();
        if s.is_empty() {
            return Err(self.err(1, "the sensor id is empty"));
        }
        Ok(SensorId::new(s))
    }
    fn is_empty_list(&self) -> bool {
        (LEAD..self.columns.len()).all(|c| self.text(c).trim().is_empty())
    }
}

/// The value of a non-list row, or one element of a list row (pushed onto `data`).
fn parse_row(kind: CsvKind, row: &Row<'_>, data: &mut FrameData) -> Result<(), IoError> {
    let c = LEAD;
    match (kind, data) {
        (CsvKind::WheelSpeed, d) => {
            *d = FrameData::WheelSpeed(WheelSpeed { speed_mps: row.f64(c)? })
        }
        (CsvKind::Steering, d) => {
            *d = FrameData::Steering(Steering { steering_wheel_angle_rad: row.f64(c)? })
        }
        (CsvKind::Imu, d) => {
            let v = row.f64s::<6>(c)?;
            *d = FrameData::Imu(Imu {
                accel_mps2: [v[0], v[1], v[2]],
                gyro_radps: [v[3], v[4], v[5]],
            })
        }
        (CsvKind::Gnss, d) => {
            let [lat, lon, h, sigma] = row.f64s::<4>(c)?;
            let position = Geodetic::from_degrees(lat, lon, h).map_err(|e| row.err(c, e))?;
            if sigma < 0.0 {
                return Err(row.err(c + 3, format!("{sigma} is negative")));
            }
            *d = FrameData::Gnss(GnssFix { position, horizontal_sigma_m: sigma })
        }
        (CsvKind::SignDetections, FrameData::SignDetections(list)) => list.push(SignDetection {
            code_id: row.text(c).trim().to_string(),
            bbox: row.bbox(c + 1)?,
        }),
        (CsvKind::RadarPoints, FrameData::RadarPoints(list)) => list.push(row.point(c)?),
        (CsvKind::RadarObjects, FrameData::RadarObjects(list)) => {
            let s = row.text(c).trim();
            let id = s.parse().map_err(|_| row.err(c, format!("{s:?} is not a uint32")))?;
            list.push(RadarObject { id, point: row.point(c + 1)? })
        }
        (CsvKind::CameraDetections, FrameData::CameraDetections(list)) => list.push(BoxDetection {
            class: row.text(c).trim().to_string(),
            score: row.f64(c + 1)?,
            bbox: row.bbox(c + 2)?,
        }),
        _ => return Err(row.err(0, "internal: row kind mismatch")),
    }
    Ok(())
}

fn empty_list(kind: CsvKind) -> FrameData {
    match kind {
        CsvKind::SignDetections => FrameData::SignDetections(Vec::new()),
        CsvKind::RadarPoints => FrameData::RadarPoints(Vec::new()),
        CsvKind::RadarObjects => FrameData::RadarObjects(Vec::new()),
        _ => FrameData::CameraDetections(Vec::new()),
    }
}

/// Reads one frame file held in memory (module docs); `path` names it in errors.
pub fn parse_file(kind: CsvKind, path: &Path, text: &[u8]) -> Result<Vec<SensorFrame>, IoError> {
    let columns = kind.columns();
    let mut reader =
        ::csv::ReaderBuilder::new().has_headers(false).flexible(true).from_reader(text);
    let mut frames: Vec<SensorFrame> = Vec::new();
    let mut record = ::csv::StringRecord::new();
    let mut line = 0u64;
    let mut open_list = false; // the last frame is a list that later rows may extend
    let mut header_seen = false;
    loop {
        match reader.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => {
                return Err(IoError::Import {
                    path: path.to_path_buf(),
                    line: Some(line + 1),
                    message: format!("not CSV: {e}"),
                });
            }
        }
        line = record.position().map_or(line + 1, |p| p.line());
        let row = Row { path, line, columns, record: &record };
        if !header_seen {
            header_seen = true;
            let header: Vec<&str> = record.iter().map(str::trim).collect();
            if header != columns {
                return Err(IoError::Import {
                    path: path.to_path_buf(),
                    line: Some(line),
                    message: format!(
                        "header is {header:?}; this file's columns are {}",
                        columns.join(",")
                    ),
                });
            }
            continue;
        }
        if record.len() != columns.len() {
            return Err(row.err(
                record.len().min(columns.len() - 1),
                format!("row has {} fields, the header {}", record.len(), columns.len()),
            ));
        }
        let (stamp, sensor) = (row.stamp()?, row.sensor()?);
        if kind.is_list() {
            let continues =
                open_list && frames.last().is_some_and(|f| f.stamp == stamp && f.sensor == sensor);
            if !continues {
                frames.push(SensorFrame { stamp, sensor, data: empty_list(kind) });
            }
            open_list = !row.is_empty_list();
            if open_list && let Some(last) = frames.last_mut() {
                parse_row(kind, &row, &mut last.data)?;
            }
        } else {
            let mut data = FrameData::WheelSpeed(WheelSpeed { speed_mps: 0.0 });
            parse_row(kind, &row, &mut data)?;
            frames.push(SensorFrame { stamp, sensor, data });
        }
    }
    Ok(frames)
}

/// Reads the origin file held in memory.
pub fn parse_origin(path: &Path, text: &[u8]) -> Result<Geodetic, IoError> {
    let mut reader = ::csv::ReaderBuilder::new().from_reader(text);
    let bad = |line: u64, message: String| IoError::Import {
        path: path.to_path_buf(),
        line: Some(line),
        message,
    };
    let header = reader.headers().map_err(|e| bad(1, format!("not CSV: {e}")))?.clone();
    if header.iter().map(str::trim).ne(ORIGIN_COLUMNS) {
        return Err(bad(1, format!("the header must be {}", ORIGIN_COLUMNS.join(","))));
    }
    let mut records = reader.records();
    let record = match records.next() {
        Some(Ok(r)) => r,
        Some(Err(e)) => return Err(bad(2, format!("not CSV: {e}"))),
        None => return Err(bad(2, "no origin row".into())),
    };
    let row = Row { path, line: 2, columns: &ORIGIN_COLUMNS, record: &record };
    let [lat, lon, h] = row.f64s::<3>(0)?;
    let origin = Geodetic::from_degrees(lat, lon, h).map_err(|e| row.err(0, e))?;
    if records.next().is_some() {
        return Err(bad(3, "one origin row only".into()));
    }
    Ok(origin)
}

/// What [`read_dir`] found.
#[derive(Debug, Clone)]
pub struct CsvLog {
    /// The origin from `origin.csv`, if the folder has one.
    pub origin: Option<Geodetic>,
    /// The frames of every file, in stamp order (equal stamps: in [`CsvKind::ALL`] order, then
    /// file order).
    pub frames: Vec<SensorFrame>,
}

/// Reads a folder of CSV files (module docs).
pub fn read_dir(dir: &Path) -> Result<(CsvLog, ImportReport), IoError> {
    let read = |path: &Path| {
        std::fs::read(path).map_err(|source| IoError::Io { path: path.to_path_buf(), source })
    };
    let entries =
        std::fs::read_dir(dir).map_err(|source| IoError::Io { path: dir.to_path_buf(), source })?;
    let mut report = ImportReport::default();
    let mut names: Vec<String> = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|source| IoError::Io { path: dir.to_path_buf(), source })?;
        names.push(entry.file_name().to_string_lossy().into_owned());
    }
    names.sort();
    for name in &names {
        let known = name == ORIGIN_FILE || CsvKind::ALL.iter().any(|k| k.file() == name);
        if !known {
            report.unmapped(&format!("file {name}"), 1);
        }
    }
    let origin_path = dir.join(ORIGIN_FILE);
    let origin = if origin_path.is_file() {
        Some(parse_origin(&origin_path, &read(&origin_path)?)?)
    } else {
        None
    };
    let mut frames = Vec::new();
    for kind in CsvKind::ALL {
        let path = dir.join(kind.file());
        if !path.is_file() {
            continue;
        }
        let of_kind = parse_file(kind, &path, &read(&path)?)?;
        report.mapped(kind.file(), of_kind.len() as u64);
        frames.extend(of_kind);
    }
    if frames.is_empty() && origin.is_none() {
        return Err(IoError::Import {
            path: dir.to_path_buf(),
            line: None,
            message: format!(
                "no infraloc CSV files here (expected {ORIGIN_FILE} and some of {})",
                CsvKind::ALL.map(CsvKind::file).join(", ")
            ),
        });
    }
    frames.sort_by_key(|f| f.stamp);
    Ok((CsvLog { origin, frames }, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(speed_mps: f64, with_imu: bool) -> Vec<SensorFrame> {
        let mut out = vec![SensorFrame {
            stamp: Timestamp::from_nanos(1_000),
            sensor: SensorId::new("can"),
            data: FrameData::WheelSpeed(WheelSpeed { speed_mps }),
        }];
        if with_imu {
            out.push(SensorFrame {
                stamp: Timestamp::from_nanos(2_000),
                sensor: SensorId::new("imu"),
                data: FrameData::Imu(Imu { accel_mps2: [0.0, 0.0, 9.8], gyro_radps: [0.0; 3] }),
            });
        }
        out
    }

    fn snapshot(dir: &Path) -> Vec<(String, String)> {
        let mut files: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .map(|p| {
                let name = p.file_name().unwrap().to_string_lossy().into_owned();
                (name, std::fs::read_to_string(&p).unwrap())
            })
            .collect();
        files.sort();
        files
    }

    #[test]
    fn a_failure_halfway_leaves_the_earlier_export_as_it_was() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("csv");
        let input = dir.path().join("run.mcap");
        let origin = Geodetic::from_degrees(48.0, 11.0, 500.0).unwrap();
        write_dir(&out, &input, &origin, &frames(3.0, true)).unwrap();
        let before = snapshot(&out);
        assert_eq!(before.len(), 3);
        // A new export fails after its second file (wheel speed) was written: nothing changes,
        // no temporary file is left.
        for fail_at in 1..=3 {
            let mut n = 0;
            let mut fault = |p: &Path| {
                n += 1;
                if n == fail_at {
                    return Err(IoError::Io {
                        path: p.to_path_buf(),
                        source: std::io::Error::other("injected: disk full"),
                    });
                }
                Ok(())
            };
            let err = write_dir_checked(&out, &input, &origin, &frames(7.0, true), &mut fault)
                .unwrap_err();
            assert!(err.to_string().contains("injected"), "{err}");
            assert_eq!(snapshot(&out), before, "failure at file {fail_at}");
        }
        // A successful export replaces the set; the stale imu.csv of the earlier log goes.
        let (files, _) = write_dir(&out, &input, &origin, &frames(7.0, false)).unwrap();
        assert_eq!(files.len(), 2);
        let after = snapshot(&out);
        assert_eq!(
            after.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
            ["origin.csv", "wheel_speed.csv"]
        );
        let (back, _) = read_dir(&out).unwrap();
        assert_eq!(back.frames, frames(7.0, false));
    }
}
