//! Nearest-neighbour association baselines.
//!
//! * [`nearest_neighbour`]: every track independently takes its nearest gated
//!   measurement. A measurement may be claimed by several tracks. This is the
//!   simple baseline of the original thesis.
//! * [`nearest_track_per_measurement`]: the transposed view: every
//!   measurement independently picks its nearest gated track.
//! * [`greedy_nearest_neighbour`]: one-to-one greedy: repeatedly take the
//!   globally smallest remaining gated pair and remove its row and column.
//!   Cheap (`O(k log k)` for `k` gated pairs) but not optimal. See
//!   [`crate::assoc::gnn_assign`] for the optimal assignment.
//!
//! Ties are broken deterministically by the smaller index (row, then column).

use super::{Assignment, CostMatrix, Gate};

/// For each track (row), the gated measurement (column) with the smallest
/// cost, or `None` if no measurement passes the gate. Measurements may be
/// shared between tracks.
///
/// A pair is a candidate if its cost is finite and `gate.accepts(cost)`.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::{CostMatrix, Gate, nearest_neighbour};
/// let gate = Gate::new(2, 0.99)?; // γ ≈ 9.21
/// let d2 = CostMatrix::from_row_slice(3, 2, &[
///     1.0, 4.0,
///     0.5, 2.0,   // also closest to measurement 0: shared
///     20.0, 15.0, // nothing inside the gate
/// ])?;
/// assert_eq!(nearest_neighbour(&d2, &gate), vec![Some(0), Some(0), None]);
/// # Ok::<(), infraloc_core::Error>(())
/// ```
pub fn nearest_neighbour(cost: &CostMatrix, gate: &Gate) -> Vec<Option<usize>> {
    (0..cost.rows()).map(|i| argmin_gated(cost.row(i).iter().copied(), gate)).collect()
}

/// For each measurement (column), the gated track (row) with the smallest
/// cost, or `None` if no track's gate contains it. Tracks may receive
/// several measurements.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::{CostMatrix, Gate, nearest_track_per_measurement};
/// let gate = Gate::new(2, 0.99)?;
/// let d2 = CostMatrix::from_row_slice(2, 3, &[1.0, 4.0, 50.0, 0.5, 2.0, 60.0])?;
/// assert_eq!(nearest_track_per_measurement(&d2, &gate), vec![Some(1), Some(1), None]);
/// # Ok::<(), infraloc_core::Error>(())
/// ```
pub fn nearest_track_per_measurement(cost: &CostMatrix, gate: &Gate) -> Vec<Option<usize>> {
    let data = cost.as_slice();
    let m = cost.cols();
    (0..m).map(|j| argmin_gated((0..cost.rows()).map(|i| data[i * m + j]), gate)).collect()
}

fn argmin_gated(values: impl Iterator<Item = f64>, gate: &Gate) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (k, v) in values.enumerate() {
        if v.is_finite() && gate.accepts(v) && best.is_none_or(|(_, b)| v < b) {
            best = Some((k, v));
        }
    }
    best.map(|(k, _)| k)
}

/// One-to-one greedy nearest neighbour: sort all gated pairs by cost, then
/// repeatedly accept the cheapest pair whose track and measurement are both
/// still free.
///
/// A pair is a candidate if its cost is finite and `gate.accepts(cost)`.
/// `total_cost` of the result is the sum of the accepted pair costs.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::{CostMatrix, Gate, greedy_nearest_neighbour};
/// let gate = Gate::new(2, 0.99)?;
/// let d2 = CostMatrix::from_row_slice(2, 2, &[1.0, 2.0, 1.5, f64::INFINITY])?;
/// let a = greedy_nearest_neighbour(&d2, &gate);
/// // Takes (0,0) first; track 1 then has nothing left.
/// assert_eq!(a.row_to_col, vec![Some(0), None]);
/// assert_eq!(a.total_cost, 1.0);
/// # Ok::<(), infraloc_core::Error>(())
/// ```
pub fn greedy_nearest_neighbour(cost: &CostMatrix, gate: &Gate) -> Assignment {
    let (n, m) = cost.shape();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for i in 0..n {
        for (j, &v) in cost.row(i).iter().enumerate() {
            if v.is_finite() && gate.accepts(v) {
                pairs.push((v, i, j));
            }
        }
    }
    pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut out = Assignment::unassigned(n, m);
    let mut remaining = n.min(m);
    for (v, i, j) in pairs {
        if remaining == 0 {
            break;
        }
        if out.row_to_col[i].is_none() && out.col_to_row[j].is_none() {
            out.row_to_col[i] = Some(j);
            out.col_to_row[j] = Some(i);
            out.total_cost += v;
            remaining -= 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const INF: f64 = f64::INFINITY;

    #[test]
    fn nn_shares_measurements_and_respects_gate() {
        let gate = Gate::with_threshold(2, 5.0).unwrap();
        let c = CostMatrix::from_row_slice(3, 3, &[3.0, 1.0, 2.0, 1.0, 1.0, INF, 5.0, 6.0, INF])
            .unwrap();
        // Row 1: tie between 0 and 1 -> smaller index. Row 2: 5.0 accepted (<=).
        assert_eq!(nearest_neighbour(&c, &gate), vec![Some(1), Some(0), Some(0)]);
        assert_eq!(nearest_track_per_measurement(&c, &gate), vec![Some(1), Some(0), Some(0)]);
        let empty = CostMatrix::filled(0, 4, 0.0).unwrap();
        assert!(nearest_neighbour(&empty, &gate).is_empty());
        assert_eq!(nearest_track_per_measurement(&empty, &gate), vec![None; 4]);
    }

    #[test]
    fn greedy_is_one_to_one() {
        let gate = Gate::with_threshold(2, 10.0).unwrap();
        let c = CostMatrix::from_row_slice(3, 2, &[1.0, 2.0, 0.5, 3.0, 11.0, 4.0]).unwrap();
        let a = greedy_nearest_neighbour(&c, &gate);
        // (1,0)=0.5 first, then (0,1)=2.0; row 2 has only 4.0 at col 1 (taken).
        assert_eq!(a.row_to_col, vec![Some(1), Some(0), None]);
        assert_eq!(a.col_to_row, vec![Some(1), Some(0)]);
        assert_eq!(a.total_cost, 2.5);
        let none = greedy_nearest_neighbour(&CostMatrix::filled(2, 2, INF).unwrap(), &gate);
        assert_eq!(none, Assignment::unassigned(2, 2));
    }
}
