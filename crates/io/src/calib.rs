//! The calibration tables `infraloc calibrate` reads: CSV with a header row, columns found by
//! name (others ignored, a `#` line is a comment), every value a finite number. A missing
//! column or a bad value is an [`IoError::Import`] naming the file, the line and the column.
//!
//! | table | columns | reader |
//! |---|---|---|
//! | chessboard corners | `view,corner,u,v` (view and corner integers, pixels) | [`read_corners`] |
//! | camera control points | `u,v,x,y,z` (pixels; world ENU m) | [`read_control_points`] |
//! | radar pairs | `radar_x_m,radar_y_m` + `x_m,y_m` (without a track) + optional `t_s` | [`read_radar_pairs`] |
//! | rover RTK track | `t_s,x_m,y_m` | [`read_rtk_track`] |
//!
//! A value written by NumPy 2's `repr`, `np.float64(1.25)`, is read as `1.25` (some reference
//! scripts, including the shared fixtures', print values that way).
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("infraloc-calib-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let p = dir.join("cp.csv");
//! std::fs::write(&p, "u,v,x,y,z\n960.5,700.25,20.0,1.5,0.0\n").unwrap();
//! let points = infraloc_io::calib::read_control_points(&p).unwrap();
//! assert_eq!(points[0].world.y(), 1.5);
//! std::fs::write(&p, "u,v,x,y\n960.5,700.25,20.0,1.5\n").unwrap();
//! let e = infraloc_io::calib::read_control_points(&p).unwrap_err().to_string();
//! assert!(e.contains("cp.csv") && e.contains("missing column `z`"), "{e}");
//! # std::fs::remove_dir_all(&dir).unwrap();
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use infraloc_core::calib::pnp::ControlPoint;
use infraloc_core::calib::radar::RadarPair;
use infraloc_core::calib::zhang::BoardCorner;
use infraloc_core::frames::{Enu, Point2, Point3};
use nalgebra::Vector2;

use crate::error::IoError;

/// A CSV file being read: its path, column indices by name, and its records.
struct Table {
    path: PathBuf,
    headers: Vec<String>,
    records: Vec<(u64, csv::StringRecord)>,
}

impl Table {
    fn read(path: &Path) -> Result<Table, IoError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| IoError::Io { path: path.to_path_buf(), source })?;
        let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let csv_err = |source| IoError::Csv { path: path.to_path_buf(), source };
        let headers: Vec<String> =
            reader.headers().map_err(csv_err)?.iter().map(str::to_ascii_lowercase).collect();
        let mut records = vec![];
        for r in reader.records() {
            let r = r.map_err(csv_err)?;
            let line = r.position().map_or(0, csv::Position::line);
            records.push((line, r));
        }
        Ok(Table { path: path.to_path_buf(), headers, records })
    }

    fn error(&self, line: Option<u64>, message: impl Into<String>) -> IoError {
        IoError::Import { path: self.path.clone(), line, message: message.into() }
    }

    fn optional(&self, name: &str) -> Option<usize> {
        self.headers.iter().position(|h| h == name)
    }

    fn column(&self, name: &str) -> Result<usize, IoError> {
        self.optional(name).ok_or_else(|| {
            self.error(
                Some(1),
                format!(
                    "header: missing column `{name}` (the header has: {})",
                    self.headers.join(",")
                ),
            )
        })
    }

    /// The finite number in column `index` (named `name`) of record `k`.
    fn number(&self, k: usize, index: usize, name: &str) -> Result<f64, IoError> {
        let (line, record) = &self.records[k];
        let raw = record.get(index).unwrap_or("");
        let text = raw.strip_prefix("np.float64(").and_then(|s| s.strip_suffix(')')).unwrap_or(raw);
        let v: f64 = text.parse().map_err(|_| {
            self.error(Some(*line), format!("column `{name}`: not a number: {raw:?}"))
        })?;
        if !v.is_finite() {
            return Err(self.error(
                Some(*line),
                format!("column `{name}`: must be a finite number, got {raw}"),
            ));
        }
        Ok(v)
    }

    /// A non-negative integer in column `index`.
    fn index(&self, k: usize, index: usize, name: &str) -> Result<usize, IoError> {
        let v = self.number(k, index, name)?;
        if v < 0.0 || v.fract() != 0.0 || v > u32::MAX as f64 {
            return Err(self.error(
                Some(self.records[k].0),
                format!("column `{name}`: must be a non-negative integer, got {v}"),
            ));
        }
        Ok(v as usize)
    }

    fn non_empty(&self) -> Result<(), IoError> {
        if self.records.is_empty() {
            return Err(self.error(None, "no data rows"));
        }
        Ok(())
    }
}

/// Chessboard corners (`view,corner,u,v`), grouped into views in increasing view number.
/// Returns the view numbers and each view's corners.
pub fn read_corners(path: &Path) -> Result<(Vec<usize>, Vec<Vec<BoardCorner>>), IoError> {
    let t = Table::read(path)?;
    let cols = [t.column("view")?, t.column("corner")?, t.column("u")?, t.column("v")?];
    t.non_empty()?;
    let mut views: BTreeMap<usize, Vec<BoardCorner>> = BTreeMap::new();
    for k in 0..t.records.len() {
        let view = t.index(k, cols[0], "view")?;
        let corner = t.index(k, cols[1], "corner")?;
        let pixel = Vector2::new(t.number(k, cols[2], "u")?, t.number(k, cols[3], "v")?);
        views.entry(view).or_default().push(BoardCorner { corner, pixel });
    }
    Ok(views.into_iter().unzip())
}

/// Camera control points (`u,v,x,y,z`), in file order.
pub fn read_control_points(path: &Path) -> Result<Vec<ControlPoint>, IoError> {
    let t = Table::read(path)?;
    let names = ["u", "v", "x", "y", "z"];
    let cols = names.map(|n| t.column(n));
    let cols: Vec<usize> = cols.into_iter().collect::<Result<_, _>>()?;
    t.non_empty()?;
    (0..t.records.len())
        .map(|k| {
            let v: Vec<f64> =
                (0..5).map(|c| t.number(k, cols[c], names[c])).collect::<Result<_, _>>()?;
            Ok(ControlPoint {
                pixel: Vector2::new(v[0], v[1]),
                world: Point3::<Enu>::new(v[2], v[3], v[4]),
            })
        })
        .collect()
}

/// Radar pairs (`radar_x_m,radar_y_m` and `x_m,y_m`, optional `t_s`), in file order. With
/// `with_track` the world columns may be absent (the track gives the positions) and `t_s` is
/// required.
pub fn read_radar_pairs(path: &Path, with_track: bool) -> Result<Vec<RadarPair>, IoError> {
    let t = Table::read(path)?;
    let (rx, ry) = (t.column("radar_x_m")?, t.column("radar_y_m")?);
    let world = if with_track {
        t.optional("x_m").zip(t.optional("y_m"))
    } else {
        Some((t.column("x_m")?, t.column("y_m")?))
    };
    let time = if with_track { Some(t.column("t_s")?) } else { t.optional("t_s") };
    t.non_empty()?;
    (0..t.records.len())
        .map(|k| {
            let radar = Point2::new(t.number(k, rx, "radar_x_m")?, t.number(k, ry, "radar_y_m")?);
            let world = match world {
                Some((x, y)) => Some(Point2::new(t.number(k, x, "x_m")?, t.number(k, y, "y_m")?)),
                None => None,
            };
            let t_s = time.map(|c| t.number(k, c, "t_s")).transpose()?;
            Ok(RadarPair { radar, world, t_s })
        })
        .collect()
}

/// The rover's RTK track (`t_s,x_m,y_m`), in file order (the solver checks the order).
pub fn read_rtk_track(path: &Path) -> Result<Vec<(f64, Point2<Enu>)>, IoError> {
    let t = Table::read(path)?;
    let cols = [t.column("t_s")?, t.column("x_m")?, t.column("y_m")?];
    t.non_empty()?;
    (0..t.records.len())
        .map(|k| {
            Ok((
                t.number(k, cols[0], "t_s")?,
                Point2::new(t.number(k, cols[1], "x_m")?, t.number(k, cols[2], "y_m")?),
            ))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("infraloc-io-calib-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn corners_group_into_views_and_numpy_values_read() {
        let p = write(
            "corners.csv",
            "view,corner,u,v\n1,0,np.float64(10.5),20\n0,3,1,2\n1,1,11.5,np.float64(21.25)\n",
        );
        let (ids, views) = read_corners(&p).unwrap();
        assert_eq!(ids, [0, 1]);
        assert_eq!(views[1][1].pixel, Vector2::new(11.5, 21.25));
        assert_eq!(views[0][0].corner, 3);
    }

    #[test]
    fn bad_values_name_file_line_and_column() {
        let p = write("bad.csv", "u,v,x,y,z\n1,2,3,4,5\n1,NaN,3,4,5\n");
        let e = read_control_points(&p).unwrap_err().to_string();
        assert!(e.contains("bad.csv") && e.contains("line 3") && e.contains("`v`"), "{e}");
        let p = write("bad2.csv", "view,corner,u,v\n0,1.5,3,4\n");
        let e = read_corners(&p).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("`corner`") && e.contains("integer"), "{e}");
        let p = write("empty.csv", "u,v,x,y,z\n");
        assert!(read_control_points(&p).unwrap_err().to_string().contains("no data rows"));
        let p = write("radar.csv", "radar_x_m,radar_y_m,x_m,y_m\n1,2,3,4\n");
        assert_eq!(read_radar_pairs(&p, false).unwrap()[0].world.unwrap().y(), 4.0);
        let e = read_radar_pairs(&p, true).unwrap_err().to_string();
        assert!(e.contains("missing column `t_s`"), "{e}");
        let p = write("track.csv", "t_s,x_m\n0,1\n");
        assert!(read_rtk_track(&p).unwrap_err().to_string().contains("missing column `y_m`"));
        let p = write("short.csv", "u,v,x,y,z\n1,2,3\n");
        assert!(matches!(read_control_points(&p), Err(IoError::Csv { .. })));
    }
}
