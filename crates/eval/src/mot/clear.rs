//! CLEAR-MOT (Bernardin and Stiefelhagen 2008) as py-motmetrics 1.4.0 computes it for point
//! targets: on squared Euclidean distances gated at `gate_m²` (motmetrics'
//! `norm2squared_matrix(..., max_d2 = gate_m²)`: a pair may match when `d² <= gate_m²`).
//!
//! Per time step:
//! 1. every true object that was matched before keeps its last track when that track is present
//!    and still within the gate (true objects in input order; a track serves one object);
//! 2. the remaining objects and tracks are matched by an optimal assignment: as many gated
//!    pairs as possible, then the smallest sum of squared distances
//!    ([`infraloc_core::assoc::gnn`] with an infinite unassigned cost, which is what
//!    motmetrics' solvers compute with their large finite cost on missing edges);
//! 3. a pair of step 2 is an **ID switch** when its object was matched before to another track
//!    (motmetrics' `SWITCH`, with no time limit), else a match;
//! 4. objects left are misses, tracks left are false positives.
//!
//! MOTA = 1 − (misses + switches + false positives) / true object rows. motmetrics' MOTP is the
//! mean of the matched pairs' costs, here m²; it is reported in metres as its square root
//! (the root-mean-square matched distance, switches included). An object is mostly tracked
//! when matched in at least 80 % of its rows, mostly lost when matched in less than 20 %.

use infraloc_core::assoc::{Assigner, Assignment, CostMatrix};

use super::data::Sequence;
use crate::error::EvalError;

/// Share of its rows in which an object must be matched to be mostly tracked (motmetrics).
const MOSTLY_TRACKED_RATIO: f64 = 0.8;
/// Share of its rows below which an object is mostly lost (motmetrics).
const MOSTLY_LOST_RATIO: f64 = 0.2;

/// One matched (true object, track) pair of a step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pair {
    /// Index of the true object in the step's `truths`.
    pub truth: usize,
    /// Index of the track in the step's `tracks`.
    pub track: usize,
    /// Their distance, m.
    pub distance_m: f64,
    /// Its square, m^2 (the assignment's cost).
    pub distance_squared_m2: f64,
    /// `true` when this pair is an ID switch.
    pub switch: bool,
}

/// The CLEAR-MOT figures of a sequence.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ClearMot {
    /// The gate, m.
    #[serde(rename = "mot_gate_m")]
    pub gate_m: f64,
    /// Multiple-object tracking accuracy, `1 - (misses + id_switches + false_positives) / objects`.
    pub mota: f64,
    /// Multiple-object tracking precision: the root of motmetrics' mean squared distance of the
    /// matched pairs, m (`None` when nothing matched).
    pub motp_m: Option<f64>,
    /// Matched pairs that are not switches.
    pub matches: usize,
    /// ID switches.
    pub id_switches: usize,
    /// True object rows left unmatched.
    pub misses: usize,
    /// Track rows left unmatched.
    pub false_positives: usize,
    /// True object rows (matches + switches + misses): MOTA's denominator.
    pub truth_rows: usize,
    /// True objects matched in at least 80 % of their rows.
    pub mostly_tracked: usize,
    /// True objects matched in less than 20 % of their rows.
    pub mostly_lost: usize,
}

/// CLEAR-MOT of `seq` with its per-step correspondences (the pairs of each step, in step order),
/// which the track-level figures reuse.
///
/// # Errors
/// [`EvalError::TrackOption`] when `gate_m` is not positive and finite; [`EvalError::Experiment`]
/// when the sequence has no true object.
///
/// # Example
/// ```rust
/// use infraloc_eval::mot::{ObjectRow, Sequence, clear_mot};
/// // Object "a" is tracked by "1", then by "2": one ID switch; "3" is a false positive.
/// let truth = [ObjectRow::new(0.0, "a", 0.0, 0.0), ObjectRow::new(1.0, "a", 1.0, 0.0)];
/// let tracks = [
///     ObjectRow::new(0.0, "1", 0.5, 0.0),
///     ObjectRow::new(1.0, "2", 1.5, 0.0),
///     ObjectRow::new(1.0, "3", 40.0, 0.0),
/// ];
/// let (m, pairs) = clear_mot(&Sequence::new(&truth, &tracks)?, 5.0)?;
/// assert_eq!((m.matches, m.id_switches, m.false_positives, m.misses), (1, 1, 1, 0));
/// assert_eq!(m.mota, 0.0);
/// assert_eq!(m.motp_m, Some(0.5));
/// assert!(pairs[1][0].switch);
/// # Ok::<(), infraloc_eval::EvalError>(())
/// ```
pub fn clear_mot(seq: &Sequence, gate_m: f64) -> Result<(ClearMot, Vec<Vec<Pair>>), EvalError> {
    check_gate(gate_m)?;
    let gate_m2 = gate_m * gate_m;
    let mut last_track: Vec<Option<usize>> = vec![None; seq.truth_ids.len()];
    let mut rows_of = vec![0usize; seq.truth_ids.len()];
    let mut matched_rows_of = vec![0usize; seq.truth_ids.len()];
    let mut m = ClearMot {
        gate_m,
        mota: 0.0,
        motp_m: None,
        matches: 0,
        id_switches: 0,
        misses: 0,
        false_positives: 0,
        truth_rows: 0,
        mostly_tracked: 0,
        mostly_lost: 0,
    };
    let mut cost_sum = 0.0;
    let mut solver = Assigner::new();
    let mut assignment = Assignment::default();
    let mut all_pairs = Vec::with_capacity(seq.steps.len());
    for step in &seq.steps {
        let (n, k) = (step.truths.len(), step.tracks.len());
        let mut truth_taken = vec![false; n];
        let mut track_taken = vec![false; k];
        let mut pairs = Vec::new();
        // 1. Keep the previous correspondences still within the gate.
        for (i, truth) in step.truths.iter().enumerate() {
            let Some(h) = last_track[truth.id] else { continue };
            let Some(j) = (0..k).find(|&j| !track_taken[j] && step.tracks[j].id == h) else {
                continue;
            };
            let d2 = step.distance_squared(i, j);
            if d2 <= gate_m2 {
                truth_taken[i] = true;
                track_taken[j] = true;
                pairs.push(pair(i, j, d2, false));
            }
        }
        // 2. Optimal assignment of the rest: most gated pairs, then least total cost.
        let cost = CostMatrix::from_fn(n, k, |i, j| {
            let d2 = step.distance_squared(i, j);
            if truth_taken[i] || track_taken[j] || d2 > gate_m2 { f64::INFINITY } else { d2 }
        })?;
        solver.solve_into(&cost, f64::INFINITY, &mut assignment)?;
        for (i, j) in assignment.pairs() {
            let (o, h) = (step.truths[i].id, step.tracks[j].id);
            let switch = last_track[o].is_some_and(|prev| prev != h);
            truth_taken[i] = true;
            track_taken[j] = true;
            pairs.push(pair(i, j, cost[(i, j)], switch));
        }
        for p in &pairs {
            let o = step.truths[p.truth].id;
            last_track[o] = Some(step.tracks[p.track].id);
            matched_rows_of[o] += 1;
            cost_sum += p.distance_squared_m2;
            if p.switch {
                m.id_switches += 1;
            } else {
                m.matches += 1;
            }
        }
        for t in &step.truths {
            rows_of[t.id] += 1;
        }
        m.misses += n - pairs.len();
        m.false_positives += k - pairs.len();
        m.truth_rows += n;
        pairs.sort_by_key(|p| p.truth);
        all_pairs.push(pairs);
    }
    if m.truth_rows == 0 {
        return Err(EvalError::Experiment(
            "CLEAR-MOT: the truth has no object, MOTA is undefined".into(),
        ));
    }
    m.mota = 1.0 - (m.misses + m.id_switches + m.false_positives) as f64 / m.truth_rows as f64;
    let detections = m.matches + m.id_switches;
    m.motp_m = (detections > 0).then(|| (cost_sum / detections as f64).sqrt());
    for (&rows, &matched) in rows_of.iter().zip(&matched_rows_of) {
        let ratio = matched as f64 / rows.max(1) as f64;
        m.mostly_tracked += usize::from(ratio >= MOSTLY_TRACKED_RATIO);
        m.mostly_lost += usize::from(ratio < MOSTLY_LOST_RATIO);
    }
    Ok((m, all_pairs))
}

fn pair(truth: usize, track: usize, distance_squared_m2: f64, switch: bool) -> Pair {
    Pair { truth, track, distance_m: distance_squared_m2.sqrt(), distance_squared_m2, switch }
}

/// The gate must be a positive, finite distance.
pub(crate) fn check_gate(gate_m: f64) -> Result<(), EvalError> {
    if gate_m.is_finite() && gate_m > 0.0 {
        Ok(())
    } else {
        Err(EvalError::TrackOption {
            name: "mot-gate-m",
            value: gate_m,
            expected: "positive and finite (m)",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mot::ObjectRow;
    use proptest::prelude::*;

    fn seq(truth: &[(f64, &str, f64)], tracks: &[(f64, &str, f64)]) -> Sequence {
        let rows = |v: &[(f64, &str, f64)]| -> Vec<ObjectRow> {
            v.iter().map(|&(t, id, x)| ObjectRow::new(t, id, x, 0.0)).collect()
        };
        Sequence::new(&rows(truth), &rows(tracks)).unwrap()
    }

    #[test]
    fn perfect_tracks_score_one() {
        let s = seq(
            &[(0.0, "a", 0.0), (0.0, "b", 10.0), (1.0, "a", 1.0), (1.0, "b", 11.0)],
            &[(0.0, "1", 0.0), (0.0, "2", 10.0), (1.0, "1", 1.0), (1.0, "2", 11.0)],
        );
        let (m, _) = clear_mot(&s, 5.0).unwrap();
        assert_eq!((m.mota, m.motp_m, m.matches, m.mostly_tracked), (1.0, Some(0.0), 4, 2));
    }

    #[test]
    fn previous_correspondences_are_kept_over_a_closer_track() {
        // At t = 1 track 2 is closer to "a", but "a" keeps track 1 (still gated): no switch.
        let s = seq(
            &[(0.0, "a", 0.0), (1.0, "a", 0.0)],
            &[(0.0, "1", 1.0), (1.0, "1", 4.0), (1.0, "2", 0.1)],
        );
        let (m, pairs) = clear_mot(&s, 5.0).unwrap();
        assert_eq!((m.id_switches, m.false_positives), (0, 1));
        assert_eq!(s.steps[1].tracks[pairs[1][0].track].id, 0);
        // With the gate below 4 m the correspondence breaks: a switch to track 2.
        let (m, _) = clear_mot(&s, 3.0).unwrap();
        assert_eq!(m.id_switches, 1);
    }

    #[test]
    fn the_gate_is_inclusive() {
        let s = seq(&[(0.0, "a", 0.0)], &[(0.0, "1", 5.0)]);
        assert_eq!(clear_mot(&s, 5.0).unwrap().0.matches, 1);
        assert_eq!(clear_mot(&s, 4.999).unwrap().0.misses, 1);
    }

    #[test]
    fn a_switch_counts_against_the_last_match_not_the_first() {
        // a: 1, 2, 2, 1 -> two switches (1->2 and 2->1).
        let s = seq(
            &[(0.0, "a", 0.0), (1.0, "a", 0.0), (2.0, "a", 0.0), (3.0, "a", 0.0)],
            &[(0.0, "1", 0.0), (1.0, "2", 0.0), (2.0, "2", 0.0), (3.0, "1", 0.0)],
        );
        let (m, _) = clear_mot(&s, 1.0).unwrap();
        assert_eq!((m.id_switches, m.matches), (2, 2));
    }

    #[test]
    fn maximum_cardinality_beats_smaller_distance() {
        // Greedy would pair a-1 (0.1 m) and leave b unmatched; two pairs are better.
        let s = seq(&[(0.0, "a", 0.0), (0.0, "b", 4.0)], &[(0.0, "1", 0.1), (0.0, "2", -4.0)]);
        let (m, _) = clear_mot(&s, 4.5).unwrap();
        assert_eq!((m.matches, m.misses), (2, 0));
    }

    #[test]
    fn the_assignment_minimises_squared_distances_as_motmetrics() {
        // A sum of distances prefers a-2, b-1 (1 + 2.9 = 3.9 m < 2 + 2 m); motmetrics' squared
        // distances prefer a-1, b-2 (8 m^2 < 1 + 8.41 m^2).
        let truth = [ObjectRow::new(0.0, "a", 0.0, 0.0), ObjectRow::new(0.0, "b", 0.235, 1.848)];
        let tracks = [ObjectRow::new(0.0, "1", -2.0, 0.0), ObjectRow::new(0.0, "2", 1.0, 0.0)];
        let s = Sequence::new(&truth, &tracks).unwrap();
        let (m, pairs) = clear_mot(&s, 5.0).unwrap();
        assert_eq!((pairs[0][0].track, pairs[0][1].track), (0, 1));
        assert!((pairs[0][1].distance_m - 2.0).abs() < 1e-3);
        // MOTP is the root of the mean squared distance: sqrt((4 + 4) / 2).
        assert!((m.motp_m.unwrap() - 2.0).abs() < 1e-3);
    }

    #[test]
    fn bad_options_and_empty_truth_are_errors() {
        let s = seq(&[], &[(0.0, "1", 0.0)]);
        assert!(matches!(clear_mot(&s, 5.0), Err(EvalError::Experiment(_))));
        let s = seq(&[(0.0, "a", 0.0)], &[]);
        assert!(matches!(clear_mot(&s, -1.0), Err(EvalError::TrackOption { .. })));
        let (m, _) = clear_mot(&s, 5.0).unwrap();
        assert_eq!((m.mota, m.motp_m, m.mostly_lost), (0.0, None, 1));
    }

    /// Over every partial one-to-one assignment of gated pairs: the largest number of pairs and,
    /// among those, the smallest sum of squared distances.
    fn brute_force(d2: &[Vec<f64>], gate2: f64) -> (usize, f64) {
        fn rec(i: usize, d2: &[Vec<f64>], gate2: f64, used: &mut [bool]) -> (usize, f64) {
            if i == d2.len() {
                return (0, 0.0);
            }
            let mut best = rec(i + 1, d2, gate2, used);
            for j in 0..used.len() {
                if !used[j] && d2[i][j] <= gate2 {
                    used[j] = true;
                    let (k, c) = rec(i + 1, d2, gate2, used);
                    used[j] = false;
                    let cand = (k + 1, c + d2[i][j]);
                    if cand.0 > best.0 || (cand.0 == best.0 && cand.1 < best.1) {
                        best = cand;
                    }
                }
            }
            best
        }
        let cols = d2.first().map_or(0, Vec::len);
        rec(0, d2, gate2, &mut vec![false; cols])
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        /// A first step (no history) is motmetrics' assignment: most gated pairs, then least
        /// sum of squared distances, against exhaustive search.
        #[test]
        fn first_step_matches_the_exhaustive_assignment(
            truth in proptest::collection::vec((-6.0f64..6.0, -6.0f64..6.0), 1..=5),
            tracks in proptest::collection::vec((-6.0f64..6.0, -6.0f64..6.0), 0..=5),
            gate in 0.5f64..6.0,
        ) {
            let rows = |v: &[(f64, f64)], p: &str| -> Vec<ObjectRow> {
                v.iter().enumerate().map(|(k, &(x, y))| ObjectRow::new(0.0, format!("{p}{k}"), x, y)).collect()
            };
            let s = Sequence::new(&rows(&truth, "t"), &rows(&tracks, "k")).unwrap();
            let (m, pairs) = clear_mot(&s, gate).unwrap();
            let step = &s.steps[0];
            let d2: Vec<Vec<f64>> = (0..truth.len())
                .map(|i| (0..tracks.len()).map(|j| step.distance_squared(i, j)).collect())
                .collect();
            let (k, cost) = brute_force(&d2, gate * gate);
            prop_assert_eq!(m.matches, k);
            prop_assert_eq!(m.id_switches, 0);
            let ours: f64 = pairs[0].iter().map(|p| p.distance_squared_m2).sum();
            prop_assert!((ours - cost).abs() < 1e-9, "{} vs {}", ours, cost);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]
        /// Invariants on random scenes: event counts add up to the rows, MOTA <= 1, MOTP inside
        /// the gate, and identical tracks (a copy of the truth) give MOTA = 1.
        #[test]
        fn invariants(
            truth in proptest::collection::vec((0u8..4, 0u8..4, -10.0f64..10.0), 1..20),
            tracks in proptest::collection::vec((0u8..4, 0u8..5, -10.0f64..10.0), 0..20),
            gate in 0.5f64..8.0,
        ) {
            let dedup = |v: &[(u8, u8, f64)]| {
                let mut seen = std::collections::HashSet::new();
                let mut rows: Vec<(u8, u8, f64)> =
                    v.iter().copied().filter(|(t, id, _)| seen.insert((*t, *id))).collect();
                rows.sort_by_key(|r| r.0);
                rows.into_iter()
                    .map(|(t, id, x)| ObjectRow::new(f64::from(t), id.to_string(), x, 0.0))
                    .collect::<Vec<_>>()
            };
            let (truth, tracks) = (dedup(&truth), dedup(&tracks));
            let s = Sequence::new(&truth, &tracks).unwrap();
            let (m, pairs) = clear_mot(&s, gate).unwrap();
            prop_assert_eq!(m.matches + m.id_switches + m.misses, truth.len());
            prop_assert_eq!(m.matches + m.id_switches + m.false_positives, tracks.len());
            prop_assert!(m.mota <= 1.0);
            prop_assert!(m.motp_m.is_none_or(|d| (0.0..=gate).contains(&d)));
            prop_assert!(pairs.iter().flatten().all(|p| p.distance_m <= gate));
            let copy = Sequence::new(&truth, &truth).unwrap();
            let (perfect, _) = clear_mot(&copy, gate).unwrap();
            prop_assert_eq!(perfect.mota, 1.0);
            prop_assert_eq!(perfect.id_switches, 0);
        }
    }
}
