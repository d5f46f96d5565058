//! The tracks CSV (`infraloc track --out`, read by `eval tracks` and `locate --road-tracks`):
//! one row per track per scan, rows in time order.
//!
//! Header: `t,track_id,class,status,x,y,vx,vy,p_xx,p_xy,p_xvx,p_xvy,p_yy,p_yvx,p_yvy,p_vxvx,p_vxvy,p_vyvy`
//! — `t` seconds on the log clock, `track_id` u64, `class` a label, `status`
//! `tentative|confirmed|coasting`, ENU metres and m/s about the log origin, `p_*` the upper
//! triangle of the 4x4 covariance in state order (x, y, vx, vy).
//!
//! Both directions validate: time non-decreasing, every number finite, the covariance
//! symmetric (by construction from its upper triangle) positive semi-definite, a known status,
//! a non-empty class. Errors are [`IoError::Tracks`] naming the file and line. The writer is
//! atomic (a temporary file beside the target, renamed over it by [`TracksWriter::finish`]).
//!
//! ```
//! use infraloc_io::tracks::{TrackRow, read_tracks, write_tracks};
//! use infraloc_core::{linalg::Matrix, track::TrackStatus};
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("tracks.csv");
//! let row = TrackRow {
//!     t: 0.1, track_id: 7, class: "car".into(), status: TrackStatus::Confirmed,
//!     state: [1.0, 2.0, 10.0, 0.0], cov: Matrix::<4, 4>::identity() * 0.5,
//! };
//! write_tracks(&path, std::slice::from_ref(&row)).unwrap();
//! assert_eq!(read_tracks(&path).unwrap(), vec![row]);
//! ```

use std::path::{Path, PathBuf};

use infraloc_core::frames::{Point2, Vector2F};
use infraloc_core::linalg::Matrix;
use infraloc_core::stream::RoadTrack;
use infraloc_core::track::{Track, TrackStatus};

use crate::atomic::AtomicFile;
use crate::error::IoError;

/// The header of a tracks CSV, in column order.
pub const HEADER: [&str; 18] = [
    "t", "track_id", "class", "status", "x", "y", "vx", "vy", "p_xx", "p_xy", "p_xvx", "p_xvy",
    "p_yy", "p_yvx", "p_yvy", "p_vxvx", "p_vxvy", "p_vyvy",
];

/// The upper triangle of the covariance in header order, as (row, col) in (x, y, vx, vy).
const UPPER: [(usize, usize); 10] =
    [(0, 0), (0, 1), (0, 2), (0, 3), (1, 1), (1, 2), (1, 3), (2, 2), (2, 3), (3, 3)];

/// Relative tolerance of the positive semi-definite check (the smallest eigenvalue may be this
/// far below zero, relative to the largest: round-off of a singular covariance).
const PSD_TOLERANCE: f64 = 1e-9;

/// One row: a track at one scan.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackRow {
    /// Seconds on the log clock.
    pub t: f64,
    /// The tracker's id.
    pub track_id: u64,
    /// Class label (`car`, `truck`, `pedestrian`, `cyclist`, `unknown`, ...).
    pub class: String,
    /// `Tentative`, `Confirmed` or `Coasting`.
    pub status: TrackStatus,
    /// `[x, y, vx, vy]`, ENU m and m/s.
    pub state: [f64; 4],
    /// Covariance of `state` (symmetric positive semi-definite).
    pub cov: Matrix<4, 4>,
}

impl TrackRow {
    /// The row of `track` at time `t_s` (seconds on the log clock).
    pub fn from_track(t_s: f64, track: &Track) -> Self {
        let (mean, cov) = track.reported_xy_vxvy();
        Self {
            t: t_s,
            track_id: track.id,
            class: track.class().to_string(),
            status: track.status,
            state: [mean[0], mean[1], mean[2], mean[3]],
            cov,
        }
    }

    /// The row as the stream carries a road track (no announced identity; `t` is the frame's).
    pub fn to_road_track(&self) -> RoadTrack {
        RoadTrack {
            track_id: self.track_id,
            class: self.class.clone(),
            status: self.status,
            position: Point2::new(self.state[0], self.state[1]),
            velocity: Vector2F::new(self.state[2], self.state[3]),
            cov: self.cov,
            announced_id: None,
        }
    }

    /// What is wrong with this row, if anything.
    fn problem(&self) -> Option<String> {
        if !self.t.is_finite() {
            return Some(format!("`t` is not finite: {}", self.t));
        }
        if self.class.is_empty() {
            return Some("`class` is empty".into());
        }
        for (name, v) in HEADER[4..8].iter().zip(self.state) {
            if !v.is_finite() {
                return Some(format!("`{name}` is not finite: {v}"));
            }
        }
        for (name, &(i, j)) in HEADER[8..].iter().zip(&UPPER) {
            let v = self.cov[(i, j)];
            if !v.is_finite() {
                return Some(format!("`{name}` is not finite: {v}"));
            }
        }
        let scale = self.cov.amax().max(f64::MIN_POSITIVE);
        if (self.cov - self.cov.transpose()).amax() > PSD_TOLERANCE * scale {
            return Some("the covariance is not symmetric".into());
        }
        let min_eig = self.cov.symmetric_eigenvalues().min();
        if min_eig < -PSD_TOLERANCE * scale {
            return Some(format!(
                "the covariance is not positive semi-definite (smallest eigenvalue {min_eig})"
            ));
        }
        None
    }
}

/// Writes rows to a tracks CSV atomically: rows go to a temporary file beside the target,
/// which [`TracksWriter::finish`] renames over it (dropped unfinished, nothing is written).
pub struct TracksWriter {
    path: PathBuf,
    csv: csv::Writer<AtomicFile>,
    last_t: f64,
    line: u64,
}

impl TracksWriter {
    /// Starts a tracks file at `path` (the header is written now).
    ///
    /// # Errors
    /// The temporary file cannot be created or written.
    pub fn create(path: &Path) -> Result<Self, IoError> {
        let mut csv = csv::Writer::from_writer(AtomicFile::create(path)?);
        csv.write_record(HEADER)
            .map_err(|source| IoError::Csv { path: path.to_path_buf(), source })?;
        Ok(Self { path: path.to_path_buf(), csv, last_t: f64::NEG_INFINITY, line: 1 })
    }

    /// Appends one row.
    ///
    /// # Errors
    /// [`IoError::Tracks`] for an invalid row or one earlier than the previous (naming the line
    /// it would have had), or a write failure.
    pub fn write(&mut self, row: &TrackRow) -> Result<(), IoError> {
        self.line += 1;
        let fail =
            |message| IoError::Tracks { path: self.path.clone(), line: Some(self.line), message };
        if let Some(m) = row.problem() {
            return Err(fail(m));
        }
        if row.t < self.last_t {
            return Err(fail(format!(
                "`t` = {} is before the previous row's {}",
                row.t, self.last_t
            )));
        }
        self.last_t = row.t;
        let mut rec: Vec<String> = Vec::with_capacity(HEADER.len());
        rec.push(row.t.to_string());
        rec.push(row.track_id.to_string());
        rec.push(row.class.clone());
        rec.push(row.status.as_str().to_string());
        rec.extend(row.state.iter().map(f64::to_string));
        rec.extend(UPPER.iter().map(|&(i, j)| row.cov[(i, j)].to_string()));
        self.csv
            .write_record(&rec)
            .map_err(|source| IoError::Csv { path: self.path.clone(), source })
    }

    /// Flushes and renames the file into place.
    ///
    /// # Errors
    /// A flush or rename failure.
    pub fn finish(self) -> Result<(), IoError> {
        let path = self.path;
        let file =
            self.csv.into_inner().map_err(|e| IoError::Io { path, source: e.into_error() })?;
        file.commit()
    }
}

/// Writes `rows` to `path` atomically (see [`TracksWriter`]).
///
/// # Errors
/// As [`TracksWriter::write`] and [`TracksWriter::finish`]; on any error the target is untouched.
pub fn write_tracks(path: &Path, rows: &[TrackRow]) -> Result<(), IoError> {
    let mut w = TracksWriter::create(path)?;
    for r in rows {
        w.write(r)?;
    }
    w.finish()
}

/// Reads and validates a tracks CSV.
///
/// # Errors
/// [`IoError::Io`] when the file cannot be read; [`IoError::Tracks`] naming the line for a wrong
/// header, a malformed or invalid field, or time going backwards.
pub fn read_tracks(path: &Path) -> Result<Vec<TrackRow>, IoError> {
    let file = std::fs::File::open(path)
        .map_err(|source| IoError::Io { path: path.to_path_buf(), source })?;
    let mut reader = csv::ReaderBuilder::new().has_headers(false).from_reader(file);
    let fail = |line: u64, message: String| IoError::Tracks {
        path: path.to_path_buf(),
        line: Some(line),
        message,
    };
    let mut records = reader.records();
    let header = match records.next() {
        None => return Err(fail(1, "the file is empty (no header)".into())),
        Some(h) => h.map_err(|e| fail(1, e.to_string()))?,
    };
    if !header.iter().eq(HEADER.iter().copied()) {
        return Err(fail(1, format!("the header must be `{}`", HEADER.join(","))));
    }
    let mut rows = Vec::new();
    let mut last_t = f64::NEG_INFINITY;
    for rec in records {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            fail(line, e.to_string())
        })?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.len() != HEADER.len() {
            return Err(fail(
                line,
                format!("{} fields, the header has {}", rec.len(), HEADER.len()),
            ));
        }
        let num = |k: usize| -> Result<f64, IoError> {
            rec[k]
                .trim()
                .parse::<f64>()
                .map_err(|_| fail(line, format!("`{}` is not a number: {:?}", HEADER[k], &rec[k])))
        };
        let track_id = rec[1].trim().parse::<u64>().map_err(|_| {
            fail(line, format!("`track_id` is not an unsigned integer: {:?}", &rec[1]))
        })?;
        let status = match rec[3].trim() {
            "tentative" => TrackStatus::Tentative,
            "confirmed" => TrackStatus::Confirmed,
            "coasting" => TrackStatus::Coasting,
            other => {
                return Err(fail(
                    line,
                    format!("`status` must be tentative, confirmed or coasting, got {other:?}"),
                ));
            }
        };
        let mut cov = Matrix::<4, 4>::zeros();
        for (k, &(i, j)) in UPPER.iter().enumerate() {
            let v = num(8 + k)?;
            cov[(i, j)] = v;
            cov[(j, i)] = v;
        }
        let row = TrackRow {
            t: num(0)?,
            track_id,
            class: rec[2].trim().to_string(),
            status,
            state: [num(4)?, num(5)?, num(6)?, num(7)?],
            cov,
        };
        if let Some(m) = row.problem() {
            return Err(fail(line, m));
        }
        if row.t < last_t {
            return Err(fail(
                line,
                format!(
                    "`t` = {} is before the previous row's {last_t}: rows must be in time order",
                    row.t
                ),
            ));
        }
        last_t = row.t;
        rows.push(row);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use infraloc_core::gaussian::Gaussian;
    use infraloc_core::linalg::Vector;
    use proptest::prelude::*;

    fn row(t: f64, id: u64) -> TrackRow {
        let a = Matrix::<4, 4>::from_fn(|i, j| 0.1 * (i as f64 + 1.0) * ((j + 2 * i) % 3) as f64);
        TrackRow {
            t,
            track_id: id,
            class: "car".into(),
            status: TrackStatus::Coasting,
            state: [1.5, -2.25, 10.0, 0.1],
            cov: a * a.transpose() + Matrix::<4, 4>::identity() * 1e-3,
        }
    }

    proptest! {
        #[test]
        fn rows_round_trip_exactly(ts in prop::collection::vec(0.0f64..1e4, 1..20), seed in 0u64..1000) {
            let mut ts = ts;
            ts.sort_by(f64::total_cmp);
            let rows: Vec<TrackRow> = ts.iter().enumerate().map(|(k, t)| {
                let mut r = row(*t, seed + k as u64);
                r.state[0] = t * 1.000_000_1 + 1e-7 * seed as f64;
                r.class = ["car", "truck", "a,b \"quoted\""][k % 3].to_string();
                r
            }).collect();
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("t.csv");
            write_tracks(&path, &rows).unwrap();
            prop_assert_eq!(read_tracks(&path).unwrap(), rows);
        }
    }

    #[test]
    fn a_track_becomes_its_row_in_csv_order() {
        let mut cov = Matrix::<4, 4>::identity();
        cov[(0, 1)] = 0.2; // x-vx in the CV order [x, vx, y, vy]
        cov[(1, 0)] = 0.2;
        let g = Gaussian { mean: Vector::<4>::new(1.0, 2.0, 3.0, 4.0), cov };
        let r = TrackRow::from_track(0.5, &track_with(g));
        assert_eq!(r.state, [1.0, 3.0, 2.0, 4.0]);
        let road = r.to_road_track();
        assert_eq!((road.position.x(), road.velocity.x()), (1.0, 2.0));
        assert_eq!(road.cov, r.cov);
        assert_eq!(r.cov[(0, 2)], 0.2); // x-vx in the CSV order [x, y, vx, vy]
    }

    fn track_with(g: Gaussian<4>) -> Track {
        use infraloc_core::frames::Point2;
        use infraloc_core::stream::SensorId;
        use infraloc_core::time::Timestamp;
        use infraloc_core::track::{Detection, DetectionMeasurement, Scan, Tracker};
        let stamp = Timestamp::ZERO;
        let det = Detection {
            systematic_cov: None,
            stamp,
            sensor: SensorId::new("c"),
            class: "car".into(),
            score: 1.0,
            measurement: DetectionMeasurement::Position {
                position: Point2::new(0.0, 0.0),
                cov: Matrix::<2, 2>::identity(),
            },
        };
        let mut tracker = Tracker::new(Default::default()).unwrap();
        let mut t = tracker
            .step(&Scan { stamp, sensor: SensorId::new("c"), detections: vec![det] })
            .unwrap()
            .tracks[0]
            .clone();
        t.state = infraloc_core::track::TrackState::Cv(g);
        t
    }

    #[test]
    fn bad_files_name_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let good = format!("{}\n", HEADER.join(","));
        let line = |t: &str, status: &str, pxx: &str| {
            format!("{t},1,car,{status},0,0,0,0,{pxx},0,0,0,1,0,0,1,0,1\n")
        };
        let cases = [
            (
                format!("{good}{}{}", line("1.0", "confirmed", "1"), line("0.5", "confirmed", "1")),
                3,
                "time order",
            ),
            (format!("{good}{}", line("0.0", "deleted", "1")), 2, "status"),
            (format!("{good}{}", line("0.0", "confirmed", "NaN")), 2, "not finite"),
            (format!("{good}{}", line("0.0", "confirmed", "-1")), 2, "semi-definite"),
            (format!("{good}{}", line("0.0", "confirmed", "x")), 2, "not a number"),
            ("t,id,x,y\n".to_string(), 1, "header"),
        ];
        for (k, (text, at, what)) in cases.iter().enumerate() {
            let path = dir.path().join(format!("bad{k}.csv"));
            std::fs::write(&path, text).unwrap();
            match read_tracks(&path) {
                Err(IoError::Tracks { line: Some(l), message, path: p }) => {
                    assert_eq!(l, *at as u64, "case {k}: {message}");
                    assert!(message.contains(what), "case {k}: {message}");
                    assert_eq!(p, path);
                }
                other => panic!("case {k}: {other:?}"),
            }
        }
    }

    #[test]
    fn the_writer_refuses_bad_rows_and_leaves_the_target_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        std::fs::write(&path, "previous").unwrap();
        let mut bad = row(0.0, 1);
        bad.cov[(1, 1)] = -5.0;
        assert!(matches!(
            write_tracks(&path, &[row(0.0, 1), bad]),
            Err(IoError::Tracks { line: Some(3), .. })
        ));
        assert!(matches!(
            write_tracks(&path, &[row(1.0, 1), row(0.5, 2)]),
            Err(IoError::Tracks { line: Some(3), .. })
        ));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "previous");
        // Only the target remains in the directory (no temporary left behind).
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }
}
