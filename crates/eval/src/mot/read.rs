//! The truth and tracks CSVs of `infraloc eval tracks`.
//!
//! Both files have a header; columns are found by name, others are ignored:
//!
//! | column | meaning |
//! |---|---|
//! | `t` | time, s (rows with equal `t` form one step, compared exactly as read) |
//! | `id`, `target_id` or `track_id` | the object's id, compared as text (exactly one of them) |
//! | `x`, `y` | position, ENU m |
//! | `p_xx`, `p_xy`, `p_yy` | optional, all three or none: the position covariance, m^2 (NEES) |
//! | `status` | optional: a row whose status is `tentative` never makes its track spurious |
//!
//! The multi-target truth CSV of the simulator (`t,target_id,class,x,y,vx,vy,yaw`), the tracks
//! CSV of `infraloc track` (`t,track_id,class,status,x,y,...,p_xx,p_xy,...,p_yy,...`) and Stone
//! Soup dumps (`track_id,scan,t,...,x,vx,y,vy,...`) all read as they are. Rows of different ids
//! may come in any order; each id's own rows must be in increasing time
//! ([`Sequence::new`]): an unsorted track file is an error naming the line, never silently
//! reordered.

use std::path::Path;

use infraloc_core::frames::Point2;
use infraloc_core::linalg::Matrix;

use super::data::{ObjectRow, Sequence, Side};
use crate::error::EvalError;

/// The time column.
const T: &str = "t";
/// The accepted spellings of the id column (exactly one must be present).
const ID_COLUMNS: [&str; 3] = ["id", "target_id", "track_id"];
/// The east position column, m.
const X: &str = "x";
/// The north position column, m.
const Y: &str = "y";
/// The position covariance columns (upper triangle), as the shared tracks CSV names them.
const COV_COLUMNS: [&str; 3] = ["p_xx", "p_xy", "p_yy"];
/// The track status column and the status that marks a tentative track.
const STATUS: &str = "status";
/// See [`STATUS`].
const TENTATIVE: &str = "tentative";

/// Where each needed column is.
struct Columns {
    t: usize,
    id: usize,
    x: usize,
    y: usize,
    cov: Option<[usize; 3]>,
    status: Option<usize>,
}

fn find_columns(path: &Path, headers: &csv::StringRecord) -> Result<Columns, EvalError> {
    let err = |message: String| EvalError::TrackCsv { path: path.to_path_buf(), message };
    let position = |name: &str| -> Result<Option<usize>, EvalError> {
        let mut found = headers.iter().enumerate().filter(|(_, h)| h.trim() == name);
        let first = found.next().map(|(k, _)| k);
        if found.next().is_some() {
            return Err(err(format!("column `{name}` appears twice in the header")));
        }
        Ok(first)
    };
    let required = |name: &str| -> Result<usize, EvalError> {
        position(name)?.ok_or_else(|| err(format!("no column `{name}` in the header")))
    };
    let mut ids = Vec::new();
    for name in ID_COLUMNS {
        if let Some(k) = position(name)? {
            ids.push((name, k));
        }
    }
    let id = match ids.as_slice() {
        [(_, k)] => *k,
        [] => {
            return Err(err("no id column (`id`, `target_id` or `track_id`) in the header".into()));
        }
        many => {
            let names: Vec<&str> = many.iter().map(|(n, _)| *n).collect();
            return Err(err(format!("more than one id column: {}", names.join(", "))));
        }
    };
    let cov: Vec<Option<usize>> =
        COV_COLUMNS.iter().map(|n| position(n)).collect::<Result<_, _>>()?;
    let cov = match cov.as_slice() {
        [Some(a), Some(b), Some(c)] => Some([*a, *b, *c]),
        [None, None, None] => None,
        _ => {
            return Err(err(format!(
                "the covariance columns {} must be all present or all absent",
                COV_COLUMNS.join(", ")
            )));
        }
    };
    Ok(Columns {
        t: required(T)?,
        id,
        x: required(X)?,
        y: required(Y)?,
        cov,
        status: position(STATUS)?,
    })
}

/// One CSV row's cells, with the file and line for error messages.
struct Cells<'a> {
    path: &'a Path,
    headers: &'a csv::StringRecord,
    record: &'a csv::StringRecord,
    line: u64,
}

impl Cells<'_> {
    fn error(&self, message: String) -> EvalError {
        EvalError::TrackRow { path: self.path.to_path_buf(), line: self.line, message }
    }

    fn text(&self, k: usize) -> &str {
        self.record.get(k).unwrap_or("").trim()
    }

    fn number(&self, k: usize) -> Result<f64, EvalError> {
        let name = self.headers.get(k).unwrap_or("?").trim();
        let text = self.text(k);
        let v: f64 = text
            .parse()
            .map_err(|_| self.error(format!("column `{name}`: `{text}` is not a number")))?;
        if !v.is_finite() {
            return Err(self.error(format!("column `{name}`: `{text}` is not finite")));
        }
        Ok(v)
    }
}

/// Reads one truth or tracks CSV. Returns the rows and each row's line.
///
/// # Errors
/// [`EvalError::File`] / [`EvalError::Csv`] when the file cannot be read;
/// [`EvalError::TrackCsv`] for a missing, doubled or ambiguous column;
/// [`EvalError::TrackRow`] naming the line and column for an empty id, a cell that is not a
/// number, NaN or infinite.
pub fn read_objects(path: &Path) -> Result<(Vec<ObjectRow>, Vec<u64>), EvalError> {
    let csv_err = |source| EvalError::Csv { path: path.to_path_buf(), source };
    let file = std::fs::File::open(path)
        .map_err(|source| EvalError::File { path: path.to_path_buf(), source })?;
    let mut reader = csv::Reader::from_reader(std::io::BufReader::new(file));
    let headers = reader.headers().map_err(csv_err)?.clone();
    let columns = find_columns(path, &headers)?;
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    for record in reader.records() {
        let record = record.map_err(csv_err)?;
        let line = record.position().map_or(0, csv::Position::line);
        let cells = Cells { path, headers: &headers, record: &record, line };
        let id = cells.text(columns.id);
        if id.is_empty() {
            return Err(cells.error(format!("column `{}`: empty id", &headers[columns.id])));
        }
        let position_cov = match columns.cov {
            Some([xx, xy, yy]) => {
                let (xx, xy, yy) = (cells.number(xx)?, cells.number(xy)?, cells.number(yy)?);
                Some(Matrix::<2, 2>::new(xx, xy, xy, yy))
            }
            None => None,
        };
        rows.push(ObjectRow {
            t_s: cells.number(columns.t)?,
            id: id.to_string(),
            position: Point2::new(cells.number(columns.x)?, cells.number(columns.y)?),
            position_cov,
            tentative: columns.status.is_some_and(|k| cells.text(k) == TENTATIVE),
        });
        lines.push(line);
    }
    Ok((rows, lines))
}

/// Reads the truth and tracks CSVs and groups them into a [`Sequence`].
///
/// # Errors
/// As [`read_objects`]; [`EvalError::TrackCsv`] when the truth file has no rows;
/// [`EvalError::TrackRow`] naming the file and line for a duplicate id within one time step,
/// an id whose time goes backwards or a covariance that is not positive definite.
pub fn read_sequence(truth: &Path, tracks: &Path) -> Result<Sequence, EvalError> {
    let (truth_rows, truth_lines) = read_objects(truth)?;
    if truth_rows.is_empty() {
        return Err(EvalError::TrackCsv {
            path: truth.to_path_buf(),
            message: "no rows: there is nothing to score against".into(),
        });
    }
    let (track_rows, track_lines) = read_objects(tracks)?;
    Sequence::new(&truth_rows, &track_rows).map_err(|e| match e {
        EvalError::ObjectRow { side, index, problem } => {
            let (path, lines) = match side {
                Side::Truth => (truth, &truth_lines),
                Side::Tracks => (tracks, &track_lines),
            };
            EvalError::TrackRow {
                path: path.to_path_buf(),
                line: lines.get(index).copied().unwrap_or(0),
                message: problem.to_string(),
            }
        }
        other => other,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(name: &str, text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        (dir, p)
    }

    const TRUTH: &str = "t,target_id,class,x,y\n0.0,1,car,0,0\n0.1,1,car,1,0\n";

    fn read_pair(tracks: &str) -> Result<Sequence, EvalError> {
        let (_d1, truth) = write("truth.csv", TRUTH);
        let (_d2, tr) = write("tracks.csv", tracks);
        read_sequence(&truth, &tr)
    }

    fn message(tracks: &str) -> String {
        read_pair(tracks).unwrap_err().to_string()
    }

    #[test]
    fn reads_columns_by_name_with_covariance_and_status() {
        let seq = read_pair(
            "track_id,status,y,x,t,p_xx,p_xy,p_yy,extra\n\
             5,tentative,0,0.5,0.0,1,0,1,zz\n\
             5,confirmed,0,1.5,0.1,2,0.5,1,zz\n",
        )
        .unwrap();
        assert_eq!(seq.steps.len(), 2);
        let tr = &seq.steps[1].tracks[0];
        assert_eq!(tr.position.x(), 1.5);
        assert_eq!(tr.position_cov.unwrap()[(0, 1)], 0.5);
        assert!(seq.steps[0].tracks[0].tentative && !tr.tentative);
        assert_eq!(seq.track_ids, vec!["5"]);
    }

    #[test]
    fn a_missing_column_is_named() {
        let m = message("track_id,t,x\n1,0.0,0\n");
        assert!(m.contains("tracks.csv") && m.contains("no column `y`"), "{m}");
        let m = message("t,x,y\n0.0,0,0\n");
        assert!(m.contains("no id column"), "{m}");
        let m = message("id,track_id,t,x,y\n1,1,0.0,0,0\n");
        assert!(m.contains("more than one id column"), "{m}");
        let m = message("id,t,x,y,p_xx\n1,0.0,0,0,1\n");
        assert!(m.contains("all present or all absent"), "{m}");
    }

    #[test]
    fn a_non_number_names_line_and_column() {
        let m = message("id,t,x,y\n1,0.0,0,0\n1,0.1,abc,0\n");
        assert!(m.contains("line 3") && m.contains("`x`") && m.contains("not a number"), "{m}");
        let m = message("id,t,x,y\n1,0.0,0,0\n1,0.1,0,\n");
        assert!(m.contains("line 3") && m.contains("`y`"), "{m}");
    }

    #[test]
    fn nan_and_inf_are_errors() {
        let m = message("id,t,x,y\n1,0.0,NaN,0\n");
        assert!(m.contains("line 2") && m.contains("not finite"), "{m}");
        let m = message("id,t,x,y\n1,inf,0,0\n");
        assert!(m.contains("line 2") && m.contains("`t`") && m.contains("not finite"), "{m}");
    }

    #[test]
    fn a_duplicate_id_within_a_step_names_the_line() {
        let m = message("id,t,x,y\n1,0.0,0,0\n2,0.0,0,0\n1,0.0,3,0\n");
        assert!(m.contains("line 4") && m.contains("twice"), "{m}");
    }

    #[test]
    fn unsorted_time_within_a_track_is_an_error() {
        let m = message("id,t,x,y\n1,0.1,0,0\n1,0.0,0,0\n");
        assert!(m.contains("tracks.csv: line 3") && m.contains("backwards"), "{m}");
    }

    #[test]
    fn a_bad_covariance_names_the_line() {
        let m = message("id,t,x,y,p_xx,p_xy,p_yy\n1,0.0,0,0,1,2,1\n");
        assert!(m.contains("line 2") && m.contains("positive definite"), "{m}");
    }

    #[test]
    fn an_empty_truth_file_and_missing_files_are_errors() {
        let (_d1, truth) = write("truth.csv", "t,id,x,y\n");
        let (_d2, tr) = write("tracks.csv", "t,id,x,y\n");
        let m = read_sequence(&truth, &tr).unwrap_err().to_string();
        assert!(m.contains("truth.csv") && m.contains("no rows"), "{m}");
        let missing = tr.with_file_name("nope.csv");
        assert!(matches!(read_sequence(&missing, &tr), Err(EvalError::File { .. })));
        // An empty tracks file is a valid (poor) tracker output.
        let (_d3, truth) = write("truth.csv", TRUTH);
        assert_eq!(read_sequence(&truth, &tr).unwrap().steps.len(), 2);
    }
}
