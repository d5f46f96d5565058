//! HOTA, higher-order tracking accuracy (Luiten et al. 2020, IJCV), as TrackEval 1.3.0's
//! `HOTA.eval_sequence` computes it from a similarity per step, here
//! `S = max(0, 1 − d / gate)` between true object and track positions.
//!
//! 1. **Global alignment.** For every (object id, track id) pair, accumulate over the sequence
//!    the step's similarity normalised like a soft intersection over union,
//!    `S_ij / (Σ_k S_ik + Σ_k S_kj − S_ij)`; the pair's alignment score is that sum `P` over
//!    `n_obj + n_trk − P` (`n_*`: how many steps each id is present in).
//! 2. **Matching per step**: the assignment maximising the sum of `alignment × S`.
//! 3. **Per threshold** `α ∈ {0.05, 0.10, …, 0.95}`: the matched pairs with `S ≥ α` are true
//!    positives (TP); objects left are FN, tracks left FP. `DetA = TP / (TP + FN + FP)`;
//!    `AssA = Σ_pairs c² / (n_obj + n_trk − c) / TP` (`c`: how many steps the pair is a TP);
//!    `HOTA_α = sqrt(DetA · AssA)`.
//! 4. HOTA, DetA, AssA (and LocA, the mean similarity of the TPs) are the means over the 19
//!    thresholds.

use std::collections::BTreeMap;

use infraloc_core::assoc::{Assigner, Assignment, CostMatrix};

use super::clear::check_gate;
use super::data::{Sequence, Step};
use super::mean_of;
use crate::error::EvalError;

/// Number of localisation thresholds `α` (0.05 to 0.95 in steps of 0.05).
pub const ALPHA_COUNT: usize = 19;
/// The first threshold and the step between thresholds.
const ALPHA_STEP: f64 = 0.05;
/// Slack on `S ≥ α` (TrackEval compares with `α − machine epsilon`).
const ALPHA_SLACK: f64 = f64::EPSILON;
/// Floor of LocA's numerator and denominator (TrackEval's, so LocA is 1 without any TP).
const LOCA_FLOOR: f64 = 1e-10;

/// The thresholds, computed as TrackEval's `np.arange(0.05, 0.99, 0.05)` (start + k · step).
pub fn alphas() -> [f64; ALPHA_COUNT] {
    std::array::from_fn(|k| ALPHA_STEP + k as f64 * ALPHA_STEP)
}

/// HOTA at one threshold.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HotaAtAlpha {
    /// The threshold on the similarity.
    pub alpha: f64,
    /// `sqrt(DetA · AssA)`.
    pub hota: f64,
    /// Detection accuracy.
    pub deta: f64,
    /// Association accuracy.
    pub assa: f64,
    /// Localisation accuracy: mean similarity of the true positives (1 without any).
    pub loca: f64,
    /// True positives.
    pub tp: usize,
    /// False negatives.
    pub fn_count: usize,
    /// False positives.
    pub fp: usize,
}

/// HOTA of a sequence: the means over the thresholds and each threshold.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Hota {
    /// The distance at which the similarity reaches 0, m.
    pub gate_m: f64,
    /// Mean of `HOTA_α`.
    pub hota: f64,
    /// Mean of `DetA_α`.
    pub deta: f64,
    /// Mean of `AssA_α`.
    pub assa: f64,
    /// Mean of `LocA_α`.
    pub loca: f64,
    /// Each threshold.
    pub per_alpha: Vec<HotaAtAlpha>,
}

/// The similarity matrix of one step (rows: true objects).
fn similarity(step: &Step, gate_m: f64) -> Vec<Vec<f64>> {
    (0..step.truths.len())
        .map(|i| {
            (0..step.tracks.len()).map(|j| (1.0 - step.distance(i, j) / gate_m).max(0.0)).collect()
        })
        .collect()
}

/// HOTA of `seq` with similarity `max(0, 1 − d / gate_m)`.
///
/// # Errors
/// [`EvalError::TrackOption`] when `gate_m` is not positive and finite.
///
/// # Example
/// ```rust
/// use infraloc_eval::mot::{ObjectRow, Sequence, hota};
/// // A perfect track scores 1; half a gate off, only the thresholds up to 0.5 match.
/// let truth = [ObjectRow::new(0.0, "a", 0.0, 0.0)];
/// let h = hota(&Sequence::new(&truth, &[ObjectRow::new(0.0, "1", 0.0, 0.0)])?, 5.0)?;
/// assert!((h.hota - 1.0).abs() < 1e-12);
/// let h = hota(&Sequence::new(&truth, &[ObjectRow::new(0.0, "1", 2.5, 0.0)])?, 5.0)?;
/// assert!((h.deta - 10.0 / 19.0).abs() < 1e-12);
/// # Ok::<(), infraloc_eval::EvalError>(())
/// ```
pub fn hota(seq: &Sequence, gate_m: f64) -> Result<Hota, EvalError> {
    check_gate(gate_m)?;
    let sims: Vec<Vec<Vec<f64>>> = seq.steps.iter().map(|s| similarity(s, gate_m)).collect();
    // How many steps each id is present in.
    let mut truth_count = vec![0.0_f64; seq.truth_ids.len()];
    let mut track_count = vec![0.0_f64; seq.track_ids.len()];
    // Soft IoU-normalised similarity summed over the sequence, per (truth id, track id).
    let mut potential: BTreeMap<(usize, usize), f64> = BTreeMap::new();
    for (step, sim) in seq.steps.iter().zip(&sims) {
        for t in &step.truths {
            truth_count[t.id] += 1.0;
        }
        for t in &step.tracks {
            track_count[t.id] += 1.0;
        }
        let row_sum: Vec<f64> = sim.iter().map(|r| r.iter().sum()).collect();
        let col_sum: Vec<f64> =
            (0..step.tracks.len()).map(|j| sim.iter().map(|r| r[j]).sum()).collect();
        for (i, row) in sim.iter().enumerate() {
            for (j, &s) in row.iter().enumerate() {
                let denom = row_sum[i] + col_sum[j] - s;
                if s > 0.0 && denom > 0.0 {
                    let key = (step.truths[i].id, step.tracks[j].id);
                    *potential.entry(key).or_insert(0.0) += s / denom;
                }
            }
        }
    }
    let alignment = |o: usize, h: usize| -> f64 {
        potential.get(&(o, h)).map_or(0.0, |&p| p / (truth_count[o] + track_count[h] - p))
    };
    let alphas = alphas();
    let mut tp = [0usize; ALPHA_COUNT];
    let mut fn_count = [0usize; ALPHA_COUNT];
    let mut fp = [0usize; ALPHA_COUNT];
    let mut loc_sum = [0.0_f64; ALPHA_COUNT];
    let mut pair_tp: Vec<BTreeMap<(usize, usize), f64>> = vec![BTreeMap::new(); ALPHA_COUNT];
    let mut solver = Assigner::new();
    let mut assignment = Assignment::default();
    for (step, sim) in seq.steps.iter().zip(&sims) {
        let (n, m) = (step.truths.len(), step.tracks.len());
        // Maximise Σ alignment · S: cost −score on the positive scores, zero-score pairs never
        // help and are left out (unassigned cost 0, so only negative costs are taken).
        let cost = CostMatrix::from_fn(n, m, |i, j| {
            let score = alignment(step.truths[i].id, step.tracks[j].id) * sim[i][j];
            if score > 0.0 { -score } else { f64::INFINITY }
        })?;
        solver.solve_into(&cost, 0.0, &mut assignment)?;
        for (a, &alpha) in alphas.iter().enumerate() {
            let mut matched = 0;
            for (i, j) in assignment.pairs() {
                if sim[i][j] >= alpha - ALPHA_SLACK {
                    matched += 1;
                    loc_sum[a] += sim[i][j];
                    let key = (step.truths[i].id, step.tracks[j].id);
                    *pair_tp[a].entry(key).or_insert(0.0) += 1.0;
                }
            }
            tp[a] += matched;
            fn_count[a] += n - matched;
            fp[a] += m - matched;
        }
    }
    let per_alpha: Vec<HotaAtAlpha> = (0..ALPHA_COUNT)
        .map(|a| {
            let tp_f = tp[a] as f64;
            let assa = pair_tp[a]
                .iter()
                .map(|(&(o, h), &c)| c * c / (truth_count[o] + track_count[h] - c).max(1.0))
                .sum::<f64>()
                / tp_f.max(1.0);
            let deta = tp_f / ((tp[a] + fn_count[a] + fp[a]) as f64).max(1.0);
            HotaAtAlpha {
                alpha: alphas[a],
                hota: (deta * assa).sqrt(),
                deta,
                assa,
                loca: loc_sum[a].max(LOCA_FLOOR) / tp_f.max(LOCA_FLOOR),
                tp: tp[a],
                fn_count: fn_count[a],
                fp: fp[a],
            }
        })
        .collect();
    Ok(Hota {
        gate_m,
        hota: mean_of(&per_alpha, |h| h.hota),
        deta: mean_of(&per_alpha, |h| h.deta),
        assa: mean_of(&per_alpha, |h| h.assa),
        loca: mean_of(&per_alpha, |h| h.loca),
        per_alpha,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mot::ObjectRow;
    use proptest::prelude::*;

    #[test]
    fn alphas_are_trackevals() {
        let a = alphas();
        assert_eq!((a[0], a[1], a[18]), (0.05, 0.1, 0.05 + 18.0 * 0.05));
        assert_eq!(a[2], 0.15000000000000002);
    }

    #[test]
    fn hand_computed_id_switch_halves_association() {
        // One object over 4 steps, at distance 0 from track 1 in steps 0-1, from track 2 in
        // steps 2-3. Each pair: P = 2 steps, alignment 2 / (4 + 2 - 2) = 0.5; at every alpha
        // TP = 4, FN = FP = 0 -> DetA = 1; AssA = (2·2/(4+2-2) + 2·2/(4+2-2)) / 4 = 0.5.
        let truth: Vec<ObjectRow> =
            (0..4).map(|k| ObjectRow::new(f64::from(k), "a", 0.0, 0.0)).collect();
        let tracks: Vec<ObjectRow> = (0..4)
            .map(|k| ObjectRow::new(f64::from(k), if k < 2 { "1" } else { "2" }, 0.0, 0.0))
            .collect();
        let h = hota(&Sequence::new(&truth, &tracks).unwrap(), 5.0).unwrap();
        assert!((h.deta - 1.0).abs() < 1e-12);
        assert!((h.assa - 0.5).abs() < 1e-12);
        assert!((h.hota - 0.5_f64.sqrt()).abs() < 1e-12);
        assert!((h.loca - 1.0).abs() < 1e-12);
    }

    #[test]
    fn hand_computed_false_track_and_miss() {
        // Step 0: object a, track 1 at 1 m (S = 0.8) and a far false track 2.
        // Step 1: object a alone (missed).
        // alpha <= 0.8: TP 1, FN 1, FP 1 -> DetA 1/3; AssA = 1·1/(2+1-1) / 1 = 0.5.
        // alpha > 0.8 (0.85 .. 0.95, 3 thresholds): TP 0 -> 0.
        let truth = [ObjectRow::new(0.0, "a", 0.0, 0.0), ObjectRow::new(1.0, "a", 0.0, 0.0)];
        let tracks = [ObjectRow::new(0.0, "1", 1.0, 0.0), ObjectRow::new(0.0, "2", 90.0, 0.0)];
        let h = hota(&Sequence::new(&truth, &tracks).unwrap(), 5.0).unwrap();
        let matched = 16.0; // thresholds 0.05 ..= 0.80
        assert!((h.deta - matched / 19.0 / 3.0).abs() < 1e-12, "{}", h.deta);
        assert!((h.assa - matched / 19.0 * 0.5).abs() < 1e-12);
        assert!((h.hota - matched / 19.0 * (0.5_f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(h.per_alpha[15].tp, 1);
        assert_eq!(h.per_alpha[16].tp, 0);
    }

    #[test]
    fn empty_tracks_score_zero() {
        let truth = [ObjectRow::new(0.0, "a", 0.0, 0.0)];
        let h = hota(&Sequence::new(&truth, &[]).unwrap(), 5.0).unwrap();
        assert_eq!((h.hota, h.deta, h.assa, h.loca), (0.0, 0.0, 0.0, 1.0));
        assert!(hota(&Sequence::new(&truth, &[]).unwrap(), 0.0).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(100))]
        /// Tracks identical to the truth (other ids) score exactly 1; any tracks stay in [0, 1].
        #[test]
        fn perfect_tracks_score_one_and_scores_are_bounded(
            truth in proptest::collection::vec((0u8..5, 0u8..4, -20.0f64..20.0, -5.0f64..5.0), 1..25),
            noise in proptest::collection::vec((-3.0f64..3.0, -3.0f64..3.0), 25),
        ) {
            let mut seen = std::collections::HashSet::new();
            let mut rows: Vec<(u8, u8, f64, f64)> =
                truth.into_iter().filter(|(t, id, _, _)| seen.insert((*t, *id))).collect();
            rows.sort_by_key(|r| r.0);
            let truth: Vec<ObjectRow> = rows.iter()
                .map(|&(t, id, x, y)| ObjectRow::new(f64::from(t), id.to_string(), x, y))
                .collect();
            let copy: Vec<ObjectRow> = rows.iter()
                .map(|&(t, id, x, y)| ObjectRow::new(f64::from(t), format!("trk{id}"), x, y))
                .collect();
            let h = hota(&Sequence::new(&truth, &copy).unwrap(), 5.0).unwrap();
            prop_assert!((h.hota - 1.0).abs() < 1e-12, "{}", h.hota);
            let noisy: Vec<ObjectRow> = rows.iter().zip(&noise)
                .map(|(&(t, id, x, y), &(dx, dy))| ObjectRow::new(f64::from(t), id.to_string(), x + dx, y + dy))
                .collect();
            let h = hota(&Sequence::new(&truth, &noisy).unwrap(), 5.0).unwrap();
            for v in [h.hota, h.deta, h.assa] {
                prop_assert!((0.0..=1.0).contains(&v), "{v}");
            }
            // HOTA is symmetric: the tracks scored against the truth as if they were the truth.
            let swapped = hota(&Sequence::new(&noisy, &truth).unwrap(), 5.0).unwrap();
            prop_assert!((swapped.hota - h.hota).abs() < 1e-12);
            prop_assert!((swapped.assa - h.assa).abs() < 1e-12);
        }
    }
}
