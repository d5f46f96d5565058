//! The multi-target data model: true objects and tracks grouped into time steps.
//!
//! Rows with equal time form one step; the steps are the union of the truth's and the tracks'
//! times, compared exactly as the `f64` values given (`-0.0` and `0.0` are one time). Each id's
//! own rows must come in strictly increasing time (two rows of one id at one time are a
//! duplicate); rows of different ids may come in any order (time-ordered as `infraloc track`
//! writes them, or grouped per id as Stone Soup dumps them).

use std::collections::HashMap;

use infraloc_core::frames::{Enu, Point2};
use infraloc_core::linalg::{Chol, Matrix};

use crate::error::EvalError;

/// Which of the two inputs a row belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The true objects.
    Truth,
    /// The tracker's output.
    Tracks,
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Side::Truth => "truth",
            Side::Tracks => "tracks",
        })
    }
}

/// One input row: an object (true object or track) at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectRow {
    /// Time, s (any clock shared by both inputs).
    pub t_s: f64,
    /// The object's id (compared as text).
    pub id: String,
    /// Position, ENU m.
    pub position: Point2<Enu>,
    /// The position's 2x2 covariance, m^2, when known (tracks; used for NEES).
    pub position_cov: Option<Matrix<2, 2>>,
    /// `true` for a tentative (not yet confirmed) track state; such states are scored by every
    /// metric but never make a track spurious.
    pub tentative: bool,
}

impl ObjectRow {
    /// A row without covariance, not tentative.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_eval::mot::ObjectRow;
    /// let r = ObjectRow::new(0.1, "7", 3.0, 4.0);
    /// assert_eq!((r.id.as_str(), r.position.x()), ("7", 3.0));
    /// ```
    pub fn new(t_s: f64, id: impl Into<String>, x: f64, y: f64) -> Self {
        Self {
            t_s,
            id: id.into(),
            position: Point2::new(x, y),
            position_cov: None,
            tentative: false,
        }
    }
}

/// An object at one step, its id replaced by a dense index.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectState {
    /// Index of the object's id in [`Sequence::truth_ids`] or [`Sequence::track_ids`].
    pub id: usize,
    /// Position, ENU m.
    pub position: Point2<Enu>,
    /// Position covariance, m^2, when known.
    pub position_cov: Option<Matrix<2, 2>>,
    /// A tentative track state.
    pub tentative: bool,
}

/// The objects present at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Time, s.
    pub t_s: f64,
    /// The true objects, in input order.
    pub truths: Vec<ObjectState>,
    /// The tracks, in input order.
    pub tracks: Vec<ObjectState>,
}

impl Step {
    /// Euclidean distance between true object `i` and track `j` of this step, m: the one
    /// distance every metric here uses (CLEAR-MOT through its square).
    pub fn distance(&self, i: usize, j: usize) -> f64 {
        self.distance_squared(i, j).sqrt()
    }

    /// Squared Euclidean distance between true object `i` and track `j`, m^2 (CLEAR-MOT's cost,
    /// as motmetrics' `norm2squared_matrix` computes it).
    pub fn distance_squared(&self, i: usize, j: usize) -> f64 {
        (self.truths[i].position - self.tracks[j].position).coords.norm_squared()
    }
}

/// A whole scored sequence: the steps in increasing time and the ids of both sides.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    /// The time steps, increasing.
    pub steps: Vec<Step>,
    /// Truth ids, in order of first appearance.
    pub truth_ids: Vec<String>,
    /// Track ids, in order of first appearance.
    pub track_ids: Vec<String>,
}

/// What is wrong with one input row (reported with its side and index, or by the CSV reader
/// with its file and line).
#[derive(Debug, Clone, PartialEq)]
pub enum RowProblem {
    /// A time, coordinate or covariance entry that is NaN or infinite.
    NotFinite(&'static str),
    /// A covariance that is not positive definite.
    CovarianceNotPositiveDefinite,
    /// A second row of the same id at the same time.
    DuplicateId {
        /// The id.
        id: String,
        /// The time, s.
        t_s: f64,
    },
    /// A row of an id earlier than that id's previous row.
    TimeBackwards {
        /// The id.
        id: String,
        /// This row's time, s.
        t_s: f64,
        /// The id's previous time, s.
        previous_t_s: f64,
    },
}

impl std::fmt::Display for RowProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RowProblem::NotFinite(what) => write!(f, "{what} is not finite"),
            RowProblem::CovarianceNotPositiveDefinite => {
                f.write_str("position covariance (p_xx, p_xy, p_yy) is not positive definite")
            }
            RowProblem::DuplicateId { id, t_s } => {
                write!(f, "id {id} appears twice at t = {t_s}")
            }
            RowProblem::TimeBackwards { id, t_s, previous_t_s } => write!(
                f,
                "time goes backwards for id {id}: t = {t_s} after t = {previous_t_s} (each id's rows must be in increasing time)"
            ),
        }
    }
}

/// Checks one row on its own: finite values, a positive-definite covariance.
fn check_row(row: &ObjectRow) -> Result<(), RowProblem> {
    let finite = [("t", row.t_s), ("x", row.position.x()), ("y", row.position.y())];
    if let Some((name, _)) = finite.iter().find(|(_, v)| !v.is_finite()) {
        return Err(RowProblem::NotFinite(name));
    }
    if let Some(p) = &row.position_cov {
        if p.iter().any(|v| !v.is_finite()) {
            return Err(RowProblem::NotFinite("position covariance"));
        }
        if Chol::new(p).is_none() {
            return Err(RowProblem::CovarianceNotPositiveDefinite);
        }
    }
    Ok(())
}

/// Interns one side's ids and checks every row; returns each row's dense id.
fn intern_side(rows: &[ObjectRow], side: Side) -> Result<(Vec<String>, Vec<usize>), EvalError> {
    let mut index: HashMap<&str, usize> = HashMap::new();
    let mut ids: Vec<String> = Vec::new();
    let mut last_t: Vec<f64> = Vec::new();
    let mut dense = Vec::with_capacity(rows.len());
    for (k, row) in rows.iter().enumerate() {
        let fail = |problem| EvalError::ObjectRow { side, index: k, problem };
        check_row(row).map_err(fail)?;
        let t = normalise_time(row.t_s);
        let next = ids.len();
        let id = *index.entry(row.id.as_str()).or_insert(next);
        if id == next {
            ids.push(row.id.clone());
            last_t.push(t);
        } else {
            let previous_t_s = last_t[id];
            if t == previous_t_s {
                return Err(fail(RowProblem::DuplicateId { id: row.id.clone(), t_s: t }));
            }
            if t < previous_t_s {
                return Err(fail(RowProblem::TimeBackwards {
                    id: row.id.clone(),
                    t_s: t,
                    previous_t_s,
                }));
            }
            last_t[id] = t;
        }
        dense.push(id);
    }
    Ok((ids, dense))
}

/// `-0.0` becomes `0.0`, so that one time has one bit pattern and sorts as one value.
fn normalise_time(t: f64) -> f64 {
    t + 0.0
}

impl Sequence {
    /// Groups the rows into time steps (the union of both sides' times, increasing).
    ///
    /// # Errors
    /// [`EvalError::ObjectRow`] naming the side and row index: a non-finite value, a covariance
    /// that is not positive definite, a second row of one id at one time, an id whose time goes
    /// backwards.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_eval::mot::{ObjectRow, Sequence};
    /// let truth = vec![ObjectRow::new(0.0, "a", 0.0, 0.0), ObjectRow::new(0.1, "a", 1.0, 0.0)];
    /// let tracks = vec![ObjectRow::new(0.1, "1", 1.2, 0.0), ObjectRow::new(0.2, "1", 2.2, 0.0)];
    /// let seq = Sequence::new(&truth, &tracks)?;
    /// assert_eq!(seq.steps.len(), 3);
    /// assert_eq!((seq.steps[1].truths.len(), seq.steps[1].tracks.len()), (1, 1));
    /// assert!((seq.steps[1].distance(0, 0) - 0.2).abs() < 1e-12);
    /// # Ok::<(), infraloc_eval::EvalError>(())
    /// ```
    pub fn new(truth: &[ObjectRow], tracks: &[ObjectRow]) -> Result<Self, EvalError> {
        let (truth_ids, truth_dense) = intern_side(truth, Side::Truth)?;
        let (track_ids, track_dense) = intern_side(tracks, Side::Tracks)?;
        let mut times: Vec<f64> =
            truth.iter().chain(tracks).map(|r| normalise_time(r.t_s)).collect();
        times.sort_by(f64::total_cmp);
        times.dedup();
        let mut steps: Vec<Step> =
            times.iter().map(|&t_s| Step { t_s, truths: Vec::new(), tracks: Vec::new() }).collect();
        let step_of = |t: f64| times.partition_point(|s| *s < normalise_time(t));
        for (row, &id) in truth.iter().zip(&truth_dense) {
            steps[step_of(row.t_s)].truths.push(state(row, id));
        }
        for (row, &id) in tracks.iter().zip(&track_dense) {
            steps[step_of(row.t_s)].tracks.push(state(row, id));
        }
        Ok(Self { steps, truth_ids, track_ids })
    }
}

fn state(row: &ObjectRow, id: usize) -> ObjectState {
    ObjectState {
        id,
        position: row.position,
        position_cov: row.position_cov,
        tentative: row.tentative,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_the_union_of_times_in_increasing_order() {
        let truth = vec![ObjectRow::new(0.2, "a", 0.0, 0.0), ObjectRow::new(-0.0, "b", 0.0, 0.0)];
        let tracks = vec![ObjectRow::new(0.0, "1", 1.0, 1.0), ObjectRow::new(0.1, "2", 1.0, 1.0)];
        let seq = Sequence::new(&truth, &tracks).unwrap();
        let t: Vec<f64> = seq.steps.iter().map(|s| s.t_s).collect();
        assert_eq!(t, vec![0.0, 0.1, 0.2]);
        assert_eq!(seq.steps[0].truths[0].id, 1);
        assert_eq!(seq.steps[0].tracks.len(), 1);
        assert_eq!(seq.steps[2].tracks.len(), 0);
        assert_eq!(seq.truth_ids, vec!["a", "b"]);
    }

    #[test]
    fn rows_grouped_per_id_are_accepted() {
        let tracks = vec![
            ObjectRow::new(0.0, "1", 0.0, 0.0),
            ObjectRow::new(0.1, "1", 0.0, 0.0),
            ObjectRow::new(0.0, "2", 0.0, 0.0),
            ObjectRow::new(0.1, "2", 0.0, 0.0),
        ];
        let seq = Sequence::new(&[], &tracks).unwrap();
        assert_eq!(seq.steps.len(), 2);
        assert!(seq.steps.iter().all(|s| s.tracks.len() == 2));
    }

    #[test]
    fn bad_rows_name_side_index_and_problem() {
        let dup = vec![ObjectRow::new(0.0, "1", 0.0, 0.0), ObjectRow::new(0.0, "1", 1.0, 0.0)];
        let e = Sequence::new(&[], &dup).unwrap_err();
        assert!(matches!(
            e,
            EvalError::ObjectRow {
                side: Side::Tracks,
                index: 1,
                problem: RowProblem::DuplicateId { .. }
            }
        ));
        let back = vec![ObjectRow::new(0.2, "a", 0.0, 0.0), ObjectRow::new(0.1, "a", 1.0, 0.0)];
        let e = Sequence::new(&back, &[]).unwrap_err();
        assert!(e.to_string().contains("backwards"), "{e}");
        assert!(matches!(e, EvalError::ObjectRow { side: Side::Truth, index: 1, .. }));
        let nan = vec![ObjectRow::new(0.0, "a", f64::NAN, 0.0)];
        assert!(matches!(
            Sequence::new(&nan, &[]),
            Err(EvalError::ObjectRow { problem: RowProblem::NotFinite("x"), .. })
        ));
        let mut cov = ObjectRow::new(0.0, "1", 0.0, 0.0);
        cov.position_cov = Some(Matrix::<2, 2>::new(1.0, 2.0, 2.0, 1.0));
        assert!(matches!(
            Sequence::new(&[], &[cov]),
            Err(EvalError::ObjectRow { problem: RowProblem::CovarianceNotPositiveDefinite, .. })
        ));
    }
}
