//! GOSPA, the generalised optimal sub-pattern assignment metric (Rahmathullah,
//! García-Fernández, Svensson 2017), with `p = 1` and `alpha = 2`, per time step.
//!
//! With `alpha = 2` GOSPA is an optimal assignment between the true objects `X` and the tracks
//! `Y` of one step:
//!
//! ```text
//!   d(X, Y) = min over partial assignments g of
//!             Σ_{(x, y) ∈ g} min(d(x, y), c)^p  +  c^p / 2 · (|X| + |Y| − 2 |g|)
//! ```
//!
//! (`p = 1` here, so the `p`-th root is the identity). It splits into localisation (the
//! assigned pairs' distances), missed (`c^p / 2` per unassigned true object) and false
//! (`c^p / 2` per unassigned track). Pairs at `d ≥ c` cost as much assigned as not, so they are
//! left unassigned and count as one missed and one false. The assignment is solved exactly with
//! [`infraloc_core::assoc::gnn`], whose objective is exactly this one.

use infraloc_core::assoc::{Assigner, Assignment, CostMatrix};

use super::data::{Sequence, Step};
use super::mean_of;
use crate::error::EvalError;

/// GOSPA's order `p` (fixed: the decomposition into localisation, missed and false is then in
/// metres).
pub const GOSPA_P: f64 = 1.0;
/// GOSPA's cardinality factor `alpha` (fixed: 2 is the only value for which GOSPA is an
/// assignment between objects, giving the decomposition).
pub const GOSPA_ALPHA: f64 = 2.0;

/// GOSPA of one time step and its decomposition, m.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GospaStep {
    /// Time, s.
    pub t_s: f64,
    /// GOSPA: `localisation + missed + false`.
    pub distance: f64,
    /// Sum of the assigned pairs' distances.
    pub localisation: f64,
    /// `c / 2` per true object left unassigned.
    pub missed: f64,
    /// `c / 2` per track left unassigned.
    pub false_tracks: f64,
}

/// GOSPA over a sequence: every step and the means over the steps.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Gospa {
    /// The cut-off `c`, m.
    pub c_m: f64,
    /// Each step, in time order.
    pub per_step: Vec<GospaStep>,
    /// Mean of the steps' GOSPA, m.
    pub mean: f64,
    /// Mean localisation part, m.
    pub localisation_mean: f64,
    /// Mean missed part, m.
    pub missed_mean: f64,
    /// Mean false part, m.
    pub false_mean: f64,
}

/// GOSPA of one step (the assigner is scratch space reused across steps).
///
/// # Errors
/// [`EvalError::Core`] only if the assigner rejects its input (it cannot for finite `c`).
pub fn gospa_step(step: &Step, c: f64, solver: &mut Assigner) -> Result<GospaStep, EvalError> {
    let (n, m) = (step.truths.len(), step.tracks.len());
    let cost = CostMatrix::from_fn(n, m, |i, j| step.distance(i, j).min(c).powf(GOSPA_P))?;
    let unassigned = c.powf(GOSPA_P) / GOSPA_ALPHA;
    let mut a = Assignment::default();
    solver.solve_into(&cost, unassigned, &mut a)?;
    let k = a.assigned_count();
    let localisation = a.total_cost;
    let missed = unassigned * (n - k) as f64;
    let false_tracks = unassigned * (m - k) as f64;
    Ok(GospaStep {
        t_s: step.t_s,
        distance: (localisation + missed + false_tracks).powf(1.0 / GOSPA_P),
        localisation,
        missed,
        false_tracks,
    })
}

/// GOSPA with cut-off `c` (m) at every step of `seq`, and its means.
///
/// # Errors
/// [`EvalError::TrackOption`] when `c` is not positive and finite;
/// [`EvalError::Experiment`] when the sequence has no step.
///
/// # Example
/// ```rust
/// use infraloc_eval::mot::{ObjectRow, Sequence, gospa};
/// // One true object, one track 1 m off and one false track: 1 + 10 / 2.
/// let truth = [ObjectRow::new(0.0, "a", 0.0, 0.0)];
/// let tracks = [ObjectRow::new(0.0, "1", 1.0, 0.0), ObjectRow::new(0.0, "2", 50.0, 0.0)];
/// let g = gospa(&Sequence::new(&truth, &tracks)?, 10.0)?;
/// assert!((g.mean - 6.0).abs() < 1e-12);
/// assert_eq!((g.per_step[0].localisation, g.per_step[0].false_tracks), (1.0, 5.0));
/// # Ok::<(), infraloc_eval::EvalError>(())
/// ```
pub fn gospa(seq: &Sequence, c: f64) -> Result<Gospa, EvalError> {
    if !(c.is_finite() && c > 0.0) {
        return Err(EvalError::TrackOption {
            name: "gospa-c",
            value: c,
            expected: "positive and finite (m)",
        });
    }
    if seq.steps.is_empty() {
        return Err(EvalError::Experiment("GOSPA: the sequence has no time step".into()));
    }
    let mut solver = Assigner::new();
    let per_step: Vec<GospaStep> =
        seq.steps.iter().map(|s| gospa_step(s, c, &mut solver)).collect::<Result<_, _>>()?;
    Ok(Gospa {
        c_m: c,
        mean: mean_of(&per_step, |s| s.distance),
        localisation_mean: mean_of(&per_step, |s| s.localisation),
        missed_mean: mean_of(&per_step, |s| s.missed),
        false_mean: mean_of(&per_step, |s| s.false_tracks),
        per_step,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mot::ObjectRow;
    use proptest::prelude::*;

    /// GOSPA by exhaustive search over every partial one-to-one assignment (the definition).
    fn brute_force(truth: &[(f64, f64)], tracks: &[(f64, f64)], c: f64) -> f64 {
        fn rec(
            i: usize,
            truth: &[(f64, f64)],
            tracks: &[(f64, f64)],
            used: &mut Vec<bool>,
            c: f64,
        ) -> f64 {
            if i == truth.len() {
                let free = used.iter().filter(|u| !**u).count();
                return c / 2.0 * free as f64;
            }
            // Leave truth i unassigned...
            let mut best = c / 2.0 + rec(i + 1, truth, tracks, used, c);
            // ... or assign it to any free track (at cost min(d, c)).
            for j in 0..tracks.len() {
                if !used[j] {
                    used[j] = true;
                    let d = ((truth[i].0 - tracks[j].0).powi(2)
                        + (truth[i].1 - tracks[j].1).powi(2))
                    .sqrt()
                    .min(c);
                    best = best.min(d + rec(i + 1, truth, tracks, used, c));
                    used[j] = false;
                }
            }
            best
        }
        rec(0, truth, tracks, &mut vec![false; tracks.len()], c)
    }

    fn rows(points: &[(f64, f64)], prefix: &str) -> Vec<ObjectRow> {
        points
            .iter()
            .enumerate()
            .map(|(k, &(x, y))| ObjectRow::new(0.0, format!("{prefix}{k}"), x, y))
            .collect()
    }

    #[test]
    fn empty_sides_cost_half_c_per_object() {
        let seq = Sequence::new(&rows(&[(0.0, 0.0), (1.0, 1.0)], "t"), &[]).unwrap();
        let g = gospa(&seq, 10.0).unwrap();
        assert_eq!((g.mean, g.missed_mean, g.false_mean), (10.0, 10.0, 0.0));
        let seq = Sequence::new(&[], &rows(&[(0.0, 0.0)], "k")).unwrap();
        assert_eq!(gospa(&seq, 4.0).unwrap().per_step[0].false_tracks, 2.0);
        assert!(gospa(&Sequence::new(&[], &[]).unwrap(), 1.0).is_err());
        assert!(matches!(gospa(&seq, 0.0), Err(EvalError::TrackOption { .. })));
        assert!(gospa(&seq, f64::NAN).is_err());
    }

    #[test]
    fn a_pair_beyond_c_counts_as_missed_and_false() {
        let seq = Sequence::new(&rows(&[(0.0, 0.0)], "t"), &rows(&[(12.0, 0.0)], "k")).unwrap();
        let s = gospa(&seq, 10.0).unwrap().per_step[0];
        assert_eq!((s.distance, s.localisation, s.missed, s.false_tracks), (10.0, 0.0, 5.0, 5.0));
    }

    fn point() -> impl Strategy<Value = (f64, f64)> {
        (-15.0f64..15.0, -15.0f64..15.0)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        #[test]
        fn matches_the_exhaustive_definition(
            truth in proptest::collection::vec(point(), 0..=5),
            tracks in proptest::collection::vec(point(), 0..=5),
            c in 0.5f64..20.0,
        ) {
            let seq = Sequence::new(&rows(&truth, "t"), &rows(&tracks, "k")).unwrap();
            if seq.steps.is_empty() {
                return Ok(());
            }
            let s = gospa(&seq, c).unwrap().per_step[0];
            let want = brute_force(&truth, &tracks, c);
            prop_assert!((s.distance - want).abs() < 1e-9, "{} vs {}", s.distance, want);
            prop_assert!((s.localisation + s.missed + s.false_tracks - s.distance).abs() < 1e-9);
            // Symmetric in its arguments.
            let swapped = Sequence::new(&rows(&tracks, "t"), &rows(&truth, "k")).unwrap();
            let s2 = gospa(&swapped, c).unwrap().per_step[0];
            prop_assert!((s2.distance - s.distance).abs() < 1e-9);
            prop_assert!((s2.missed - s.false_tracks).abs() < 1e-9);
        }
    }
}
