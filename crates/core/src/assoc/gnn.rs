//! Global nearest neighbour (GNN): optimal one-to-one assignment.
//!
//! # Problem
//! Given a `rows x cols` [`CostMatrix`] `c` (tracks x measurements) and an
//! *unassigned cost* `c_u`, find a partial one-to-one assignment (each row
//! gets at most one column and vice versa) minimising the **objective**
//!
//! ```text
//!   Σ_{(i,j) assigned} c_ij  +  c_u · (#unassigned rows + #unassigned cols)
//! ```
//!
//! Rules that follow from it (and are enforced exactly):
//! * a pair with `c_ij = +∞` (gated out) is never assigned;
//! * pairing `(i, j)` instead of leaving both alone changes the objective by
//!   `c_ij − 2 c_u`, so **a pair is assigned only if `c_ij < 2·c_u`**
//!   (strictly; pairs with `c_ij ≥ 2 c_u` are treated as infeasible). For
//!   squared Mahalanobis distances gated at `γ`, `c_u = γ/2` makes every
//!   gated pair eligible while still preferring the cheapest overall
//!   matching;
//! * `c_u = +∞` means "assign as many pairs as possible, then minimise the
//!   cost" (maximum-cardinality minimum-cost matching); internally a finite
//!   penalty larger than any possible cost difference is used;
//! * `c_u` may be negative or zero (then only pairs with `c_ij < 2 c_u` are
//!   eligible).
//!
//! [`Assignment::total_cost`] is the sum of the assigned pair costs only;
//! [`Assignment::objective`] adds the unassigned penalty.
//!
//! # Algorithm
//! The problem is the rectangular linear assignment problem on the
//! `rows x (cols + rows)` matrix `[c − 2c_u | D]`, where column `cols + i`
//! is a private zero-cost "unassigned" dummy of row `i`. It is solved with the
//! shortest-augmenting-path method of Jonker–Volgenant in the rectangular
//! form of Crouse (2016, *On implementing 2D rectangular assignment
//! algorithms*, IEEE TAES), i.e. successive Dijkstra searches on reduced
//! costs with row/column dual potentials. The dummy columns are never
//! materialised: every scanned row offers its free dummy as an alternative
//! sink, so searches stop early when leaving a row unassigned is cheaper.
//! Only eligible entries (`c_ij < 2 c_u`) are stored (CSR), so strongly
//! gated, sparse problems are much faster than dense ones. Worst case is
//! `O(rows² · cols)`; all scratch memory lives in [`Assigner`] and is reused.

use super::CostMatrix;
use crate::error::Error;

const NONE: usize = usize::MAX;

/// Result of a one-to-one assignment.
///
/// `row_to_col[i] = Some(j)` iff `col_to_row[j] = Some(i)`.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Assignment {
    /// For each row (track), the assigned column (measurement), if any.
    pub row_to_col: Vec<Option<usize>>,
    /// For each column (measurement), the assigned row (track), if any.
    pub col_to_row: Vec<Option<usize>>,
    /// Sum of the costs of the assigned pairs (unassigned rows and columns
    /// contribute nothing here; see [`Assignment::objective`]).
    pub total_cost: f64,
}

impl Assignment {
    /// An assignment of `rows` rows and `cols` columns with nothing assigned.
    pub fn unassigned(rows: usize, cols: usize) -> Self {
        Self { row_to_col: vec![None; rows], col_to_row: vec![None; cols], total_cost: 0.0 }
    }

    /// Assigned `(row, col)` pairs in increasing row order.
    pub fn pairs(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.row_to_col.iter().enumerate().filter_map(|(i, c)| c.map(|j| (i, j)))
    }

    /// Number of assigned pairs.
    pub fn assigned_count(&self) -> usize {
        self.row_to_col.iter().filter(|c| c.is_some()).count()
    }

    /// Rows (tracks) left without a column.
    pub fn unassigned_rows(&self) -> impl Iterator<Item = usize> + '_ {
        self.row_to_col.iter().enumerate().filter_map(|(i, c)| c.is_none().then_some(i))
    }

    /// Columns (measurements) left without a row.
    pub fn unassigned_cols(&self) -> impl Iterator<Item = usize> + '_ {
        self.col_to_row.iter().enumerate().filter_map(|(j, r)| r.is_none().then_some(j))
    }

    /// The GNN objective `total_cost + c_u · (#unassigned rows + #unassigned cols)`.
    ///
    /// Returns `total_cost` when nothing is unassigned, even for `c_u = ∞`.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::{CostMatrix, gnn_assign};
    /// let c = CostMatrix::from_row_slice(1, 2, &[1.0, 3.0])?;
    /// let a = gnn_assign(&c, 5.0)?;
    /// assert_eq!(a.total_cost, 1.0);
    /// assert_eq!(a.objective(5.0), 6.0); // column 1 left unassigned
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn objective(&self, unassigned_cost: f64) -> f64 {
        let k = self.assigned_count();
        let free = (self.row_to_col.len() - k) + (self.col_to_row.len() - k);
        if free == 0 { self.total_cost } else { self.total_cost + unassigned_cost * free as f64 }
    }

    fn reset(&mut self, rows: usize, cols: usize) {
        self.row_to_col.clear();
        self.row_to_col.resize(rows, None);
        self.col_to_row.clear();
        self.col_to_row.resize(cols, None);
        self.total_cost = 0.0;
    }
}

/// Reusable GNN solver holding all scratch buffers, so repeated solves of
/// similar sizes (one per scan in a tracker) do not allocate.
///
/// See the [module documentation](self) for the exact objective.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::{Assigner, Assignment, CostMatrix};
/// let mut solver = Assigner::new();
/// let mut out = Assignment::default();
/// for scan in 0..3 {
///     let c = CostMatrix::from_fn(3, 3, |i, j| ((i + 2 * j + scan) % 3) as f64)?;
///     solver.solve_into(&c, 10.0, &mut out)?;
///     assert_eq!(out.assigned_count(), 3);
///     assert_eq!(out.total_cost, 0.0);
/// }
/// # Ok::<(), infraloc_core::Error>(())
/// ```
#[derive(Debug, Clone, Default)]
pub struct Assigner {
    // Eligible edges in CSR form: row i owns edges row_start[i]..row_start[i+1].
    row_start: Vec<usize>,
    edge_col: Vec<usize>,
    edge_w: Vec<f64>,
    // Dual potentials.
    u: Vec<f64>,
    v: Vec<f64>,
    // Dijkstra state, per column.
    spc: Vec<f64>,
    path: Vec<usize>,
    popped: Vec<bool>,
    // Current matching (NONE = unassigned / own dummy).
    col4row: Vec<usize>,
    row4col: Vec<usize>,
    // Work lists.
    frontier: Vec<usize>,
    visited: Vec<usize>,
    scanned: Vec<usize>,
}

impl Assigner {
    /// Creates a solver with empty scratch buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Solves the GNN problem and returns a fresh [`Assignment`].
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if `unassigned_cost` is NaN or `-∞`,
    /// or if `unassigned_cost = +∞` and the finite costs are so large that
    /// no finite equivalent penalty exists.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::{Assigner, CostMatrix};
    /// let c = CostMatrix::from_row_slice(2, 2, &[4.0, 1.0, 2.0, 8.0])?;
    /// let a = Assigner::new().solve(&c, f64::INFINITY)?;
    /// assert_eq!(a.row_to_col, vec![Some(1), Some(0)]);
    /// assert_eq!(a.total_cost, 3.0);
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn solve(&mut self, cost: &CostMatrix, unassigned_cost: f64) -> Result<Assignment, Error> {
        let mut out = Assignment::default();
        self.solve_into(cost, unassigned_cost, &mut out)?;
        Ok(out)
    }

    /// Like [`Assigner::solve`] but writes into `out`, reusing its buffers.
    ///
    /// # Errors
    /// As [`Assigner::solve`]. On error `out` is left unassigned.
    pub fn solve_into(
        &mut self,
        cost: &CostMatrix,
        unassigned_cost: f64,
        out: &mut Assignment,
    ) -> Result<(), Error> {
        let (n, m) = cost.shape();
        out.reset(n, m);
        let penalty = effective_penalty(cost, unassigned_cost)?;
        if n == 0 || m == 0 {
            return Ok(());
        }
        let bound = 2.0 * penalty;
        self.build_edges(cost, bound);
        self.prepare(n, m);
        for cur in 0..n {
            if self.row_start[cur] != self.row_start[cur + 1] {
                self.augment(cur);
            }
        }
        let data = cost.as_slice();
        let mut total = 0.0;
        for (i, &j) in self.col4row.iter().enumerate() {
            if j != NONE {
                out.row_to_col[i] = Some(j);
                out.col_to_row[j] = Some(i);
                total += data[i * m + j];
            }
        }
        out.total_cost = total;
        Ok(())
    }

    fn build_edges(&mut self, cost: &CostMatrix, bound: f64) {
        let n = cost.rows();
        self.row_start.clear();
        self.edge_col.clear();
        self.edge_w.clear();
        self.row_start.reserve(n + 1);
        self.row_start.push(0);
        for i in 0..n {
            for (j, &c) in cost.row(i).iter().enumerate() {
                // Strict: pairs with c >= 2 c_u (and +inf) are never worth it.
                if c < bound {
                    self.edge_col.push(j);
                    self.edge_w.push(c - bound);
                }
            }
            self.row_start.push(self.edge_col.len());
        }
    }

    fn prepare(&mut self, n: usize, m: usize) {
        fn fill<T: Clone>(v: &mut Vec<T>, len: usize, x: T) {
            v.clear();
            v.resize(len, x);
        }
        fill(&mut self.u, n, 0.0);
        fill(&mut self.v, m, 0.0);
        fill(&mut self.spc, m, f64::INFINITY);
        fill(&mut self.path, m, NONE);
        fill(&mut self.popped, m, false);
        fill(&mut self.col4row, n, NONE);
        fill(&mut self.row4col, m, NONE);
        self.frontier.clear();
        self.visited.clear();
        self.scanned.clear();
    }

    /// One shortest-augmenting-path step from the unassigned row `cur`.
    fn augment(&mut self, cur: usize) {
        let mut min_val = 0.0_f64;
        let mut i = cur;
        let mut best_dummy = f64::INFINITY;
        let mut best_dummy_row = NONE;
        // Sink: a free real column, or NONE meaning "dummy of best_dummy_row".
        let sink_col;
        loop {
            self.scanned.push(i);
            let ui = self.u[i];
            // Private dummy column of row i (cost 0, potential 0, always free
            // while row i is assigned to a real column).
            let dv = min_val - ui;
            if dv < best_dummy {
                best_dummy = dv;
                best_dummy_row = i;
            }
            let base = min_val - ui;
            for e in self.row_start[i]..self.row_start[i + 1] {
                let j = self.edge_col[e];
                if self.popped[j] {
                    continue;
                }
                let r = base + self.edge_w[e] - self.v[j];
                if r < self.spc[j] {
                    if self.spc[j] == f64::INFINITY {
                        self.frontier.push(j);
                        self.visited.push(j);
                    }
                    self.spc[j] = r;
                    self.path[j] = i;
                }
            }
            // Cheapest frontier column (prefer free columns on ties).
            let mut lowest = f64::INFINITY;
            let mut best_k = NONE;
            for (k, &j) in self.frontier.iter().enumerate() {
                let s = self.spc[j];
                if s < lowest || (s == lowest && self.row4col[j] == NONE) {
                    lowest = s;
                    best_k = k;
                }
            }
            if best_dummy <= lowest || best_k == NONE {
                min_val = best_dummy;
                sink_col = NONE;
                break;
            }
            let j = self.frontier.swap_remove(best_k);
            self.popped[j] = true;
            min_val = lowest;
            if self.row4col[j] == NONE {
                sink_col = j;
                break;
            }
            i = self.row4col[j];
        }

        // Dual update (before augmenting: uses the old matching).
        self.u[cur] += min_val;
        for &r in &self.scanned[1..] {
            self.u[r] += min_val - self.spc[self.col4row[r]];
        }
        for &j in &self.visited {
            if self.popped[j] {
                self.v[j] -= min_val - self.spc[j];
            }
        }

        // Augment along the alternating path.
        let mut j = sink_col;
        if sink_col == NONE {
            // Row `best_dummy_row` ends up unassigned (on its dummy); its old
            // column, if any, is handed down the path.
            let r = best_dummy_row;
            j = self.col4row[r];
            self.col4row[r] = NONE;
        }
        // `j == NONE` here only when `cur` itself stays unassigned.
        while j != NONE {
            let r = self.path[j];
            self.row4col[j] = r;
            let prev = self.col4row[r];
            self.col4row[r] = j;
            if r == cur {
                break;
            }
            j = prev;
        }

        // Reset per-search scratch.
        for &j in &self.visited {
            self.spc[j] = f64::INFINITY;
            self.popped[j] = false;
        }
        self.visited.clear();
        self.frontier.clear();
        self.scanned.clear();
    }
}

/// The finite per-item penalty actually used by the solver.
fn effective_penalty(cost: &CostMatrix, unassigned_cost: f64) -> Result<f64, Error> {
    if unassigned_cost.is_nan() || unassigned_cost == f64::NEG_INFINITY {
        return Err(Error::InvalidParameter {
            name: "unassigned_cost",
            value: unassigned_cost,
            expected: "not NaN and not -inf",
        });
    }
    if (2.0 * unassigned_cost).is_finite() {
        return Ok(unassigned_cost);
    }
    // Max-cardinality mode: any penalty M with 2M > K (|c_max| + |c_min|)
    // makes every larger matching beat every smaller one.
    let mut max_abs = 0.0_f64;
    for &c in cost.as_slice() {
        if c.is_finite() {
            max_abs = max_abs.max(c.abs());
        }
    }
    let k = cost.rows().min(cost.cols()) as f64;
    let big = 2.0 * k * max_abs + 1.0;
    if (4.0 * big).is_finite() {
        Ok(big)
    } else {
        Err(Error::InvalidParameter {
            name: "unassigned_cost",
            value: unassigned_cost,
            expected: "finite when costs are this large (overflow)",
        })
    }
}

/// Solves the global-nearest-neighbour assignment: the partial one-to-one
/// assignment minimising `Σ assigned c_ij + unassigned_cost · (#free rows +
/// #free cols)`; a pair is assigned only if `c_ij` is finite and
/// `c_ij < 2·unassigned_cost`. See the [module documentation](self) for the
/// rules and the algorithm.
///
/// Convenience wrapper around [`Assigner::solve`] (which reuses buffers).
///
/// # Errors
/// [`Error::InvalidParameter`] if `unassigned_cost` is NaN or `-∞`.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::{CostMatrix, gnn_assign};
/// let inf = f64::INFINITY;
/// // Greedy would give track 0 measurement 0 (cost 1) and leave track 1
/// // alone; GNN pairs both tracks.
/// let c = CostMatrix::from_row_slice(2, 2, &[1.0, 2.0, 1.5, inf])?;
/// let a = gnn_assign(&c, 5.0)?;
/// assert_eq!(a.row_to_col, vec![Some(1), Some(0)]);
/// assert_eq!(a.total_cost, 3.5);
/// # Ok::<(), infraloc_core::Error>(())
/// ```
pub fn gnn_assign(cost: &CostMatrix, unassigned_cost: f64) -> Result<Assignment, Error> {
    Assigner::new().solve(cost, unassigned_cost)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assoc::bench_support::random_cost_matrix;
    use crate::assoc::greedy_nearest_neighbour;
    use proptest::prelude::*;

    const INF: f64 = f64::INFINITY;

    fn cm(rows: usize, cols: usize, d: &[f64]) -> CostMatrix {
        CostMatrix::from_row_slice(rows, cols, d).unwrap()
    }

    fn check_consistent(c: &CostMatrix, a: &Assignment, cu: f64) {
        assert_eq!(a.row_to_col.len(), c.rows());
        assert_eq!(a.col_to_row.len(), c.cols());
        let mut total = 0.0;
        for (i, j) in a.pairs() {
            assert_eq!(a.col_to_row[j], Some(i));
            let v = c[(i, j)];
            assert!(v.is_finite());
            if (2.0 * cu).is_finite() {
                assert!(v < 2.0 * cu, "pair ({i},{j}) cost {v} not < 2*{cu}");
            }
            total += v;
        }
        for (j, r) in a.col_to_row.iter().enumerate() {
            if let Some(i) = *r {
                assert_eq!(a.row_to_col[i], Some(j));
            }
        }
        assert!((total - a.total_cost).abs() < 1e-12 * (1.0 + total.abs()));
    }

    /// Best `(assigned count, Σ cost)` objective by exhaustive search over all
    /// partial one-to-one assignments. Returns `(objective, best_count,
    /// best_sum)`; with `cu = inf` the objective is lexicographic
    /// (max count, min sum) and reported as the sum.
    fn brute_force(c: &CostMatrix, cu: f64) -> (f64, usize, f64) {
        fn rec(
            c: &CostMatrix,
            i: usize,
            used: &mut Vec<bool>,
            k: usize,
            sum: f64,
            best: &mut Vec<(usize, f64)>,
        ) {
            if i == c.rows() {
                best.push((k, sum));
                return;
            }
            rec(c, i + 1, used, k, sum, best);
            for j in 0..c.cols() {
                if !used[j] && c[(i, j)].is_finite() {
                    used[j] = true;
                    rec(c, i + 1, used, k + 1, sum + c[(i, j)], best);
                    used[j] = false;
                }
            }
        }
        let mut all = Vec::new();
        rec(c, 0, &mut vec![false; c.cols()], 0, 0.0, &mut all);
        let (n, m) = c.shape();
        if cu.is_finite() {
            let mut best = (f64::INFINITY, 0, 0.0);
            for (k, s) in all {
                let obj = s + cu * (n + m - 2 * k) as f64;
                if obj < best.0 {
                    best = (obj, k, s);
                }
            }
            best
        } else {
            let kmax = all.iter().map(|x| x.0).max().unwrap_or(0);
            let s = all.iter().filter(|x| x.0 == kmax).map(|x| x.1).fold(f64::INFINITY, f64::min);
            (s, kmax, s)
        }
    }

    #[test]
    fn two_by_two() {
        let c = cm(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        let a = gnn_assign(&c, 100.0).unwrap();
        // 1+4 = 5 vs 2+2 = 4.
        assert_eq!(a.row_to_col, vec![Some(1), Some(0)]);
        assert_eq!(a.total_cost, 4.0);
        check_consistent(&c, &a, 100.0);
    }

    #[test]
    fn classic_three_by_three() {
        // Rows: workers, cols: jobs (all 3! permutations checked by hand).
        let c = cm(3, 3, &[25.0, 40.0, 35.0, 40.0, 60.0, 35.0, 20.0, 40.0, 25.0]);
        let a = gnn_assign(&c, INF).unwrap();
        // Optimal: (0,1)=40, (1,2)=35, (2,0)=20 -> 95.
        assert_eq!(a.row_to_col, vec![Some(1), Some(2), Some(0)]);
        assert_eq!(a.total_cost, 95.0);
        let c = cm(3, 3, &[1500.0, 4000.0, 4500.0, 2000.0, 6000.0, 3500.0, 2000.0, 4000.0, 2500.0]);
        let a = gnn_assign(&c, INF).unwrap();
        // (1,0,2): 4000 + 2000 + 2500.
        assert_eq!(a.total_cost, 8500.0);
        assert_eq!(a.row_to_col, vec![Some(1), Some(0), Some(2)]);
    }

    #[test]
    fn rectangular() {
        let c = cm(2, 3, &[4.0, 1.0, 3.0, 2.0, 0.0, 5.0]);
        let a = gnn_assign(&c, INF).unwrap();
        // Options: (0,1)+(1,0)=3, (0,0)+(1,1)=4, (0,2)+(1,1)=3, (0,2)+(1,0)=5 ...
        assert_eq!(a.total_cost, 3.0);
        assert_eq!(a.assigned_count(), 2);
        check_consistent(&c, &a, INF);
        let ct = c.transpose();
        let at = gnn_assign(&ct, INF).unwrap();
        assert_eq!(at.total_cost, 3.0);
        assert_eq!(at.assigned_count(), 2);
        assert_eq!(at.unassigned_rows().count(), 1);
        check_consistent(&ct, &at, INF);
    }

    #[test]
    fn empty_and_infeasible() {
        for (n, m) in [(0, 0), (0, 5), (5, 0)] {
            let c = CostMatrix::filled(n, m, 1.0).unwrap();
            let a = gnn_assign(&c, 1.0).unwrap();
            assert_eq!(a.row_to_col.len(), n);
            assert_eq!(a.col_to_row.len(), m);
            assert_eq!(a.total_cost, 0.0);
        }
        let c = CostMatrix::filled(4, 3, INF).unwrap();
        for cu in [0.0, 1.0, INF] {
            let a = gnn_assign(&c, cu).unwrap();
            assert_eq!(a, Assignment::unassigned(4, 3));
        }
    }

    #[test]
    fn unassigned_cost_threshold_is_strict() {
        let c = cm(1, 1, &[4.0]);
        assert_eq!(gnn_assign(&c, 2.0).unwrap().assigned_count(), 0);
        assert_eq!(gnn_assign(&c, 2.0 + 1e-9).unwrap().assigned_count(), 1);
        // Negative unassigned cost: only sufficiently negative pairs.
        let c = cm(1, 2, &[-1.0, -3.0]);
        let a = gnn_assign(&c, -1.0).unwrap();
        assert_eq!(a.row_to_col, vec![Some(1)]);
        assert!(gnn_assign(&c, f64::NAN).is_err());
        assert!(gnn_assign(&c, f64::NEG_INFINITY).is_err());
    }

    #[test]
    fn one_infeasible_forces_non_greedy() {
        // Track 0 is close to both, track 1 only sees measurement 0.
        let gate = crate::assoc::Gate::new(2, 0.99).unwrap();
        let c = cm(2, 2, &[1.0, 2.0, 1.5, INF]);
        let g = greedy_nearest_neighbour(&c, &gate);
        assert_eq!(g.row_to_col, vec![Some(0), None]);
        let a = gnn_assign(&c, gate.threshold() / 2.0).unwrap();
        assert_eq!(a.row_to_col, vec![Some(1), Some(0)]);
        let cu = gate.threshold() / 2.0;
        assert!(a.objective(cu) < g.objective(cu));
    }

    #[test]
    fn unassigning_an_earlier_row_via_dummy() {
        // Row 0 prefers col 0, row 1 wants col 0 much more and has nothing
        // else; row 0 must be dropped (its alternative costs too much).
        let c = cm(2, 2, &[1.0, 9.0, 0.0, INF]);
        let a = gnn_assign(&c, 2.0).unwrap();
        // Options: nothing: 4*2 = 8; (0,0) alone: 1 + 2*2 = 5;
        // (1,0) alone: 0 + 2*2 = 4; (0,1) = 9 is not < 4 -> ineligible.
        assert_eq!(a.row_to_col, vec![None, Some(0)]);
        assert_eq!(a.objective(2.0), 4.0);
    }

    #[test]
    fn solver_reuse_gives_same_answers() {
        let mut s = Assigner::new();
        let mut out = Assignment::default();
        for (k, (n, m)) in [(30, 40), (40, 30), (5, 5), (50, 50), (0, 3)].into_iter().enumerate() {
            let c = random_cost_matrix(n, m, k as u64);
            s.solve_into(&c, 12.0, &mut out).unwrap();
            let fresh = gnn_assign(&c, 12.0).unwrap();
            assert_eq!(out, fresh);
            check_consistent(&c, &out, 12.0);
        }
    }

    /// Independent reference: textbook O(N³) Hungarian (potentials + Dijkstra
    /// on columns) on the explicit square `(n+m) x (n+m)` dummy
    /// formulation `[[C, diag(c_u)], [diag(c_u), 0]]`, with `+∞` replaced by
    /// a large finite cost. Returns the optimal objective.
    fn reference_objective(c: &CostMatrix, cu: f64) -> f64 {
        let (n, m) = c.shape();
        let size = n + m;
        let big = 1e9;
        let a = |i: usize, j: usize| -> f64 {
            match (i < n, j < m) {
                (true, true) => {
                    let v = c[(i, j)];
                    if v.is_finite() { v } else { big }
                }
                (true, false) => {
                    if j - m == i {
                        cu
                    } else {
                        big
                    }
                }
                (false, true) => {
                    if i - n == j {
                        cu
                    } else {
                        big
                    }
                }
                (false, false) => 0.0,
            }
        };
        // 1-based e-maxx formulation.
        let mut u = vec![0.0; size + 1];
        let mut v = vec![0.0; size + 1];
        let mut p = vec![0usize; size + 1];
        let mut way = vec![0usize; size + 1];
        for i in 1..=size {
            p[0] = i;
            let mut j0 = 0;
            let mut minv = vec![f64::INFINITY; size + 1];
            let mut used = vec![false; size + 1];
            loop {
                used[j0] = true;
                let i0 = p[j0];
                let mut delta = f64::INFINITY;
                let mut j1 = 0;
                for j in 1..=size {
                    if !used[j] {
                        let cur = a(i0 - 1, j - 1) - u[i0] - v[j];
                        if cur < minv[j] {
                            minv[j] = cur;
                            way[j] = j0;
                        }
                        if minv[j] < delta {
                            delta = minv[j];
                            j1 = j;
                        }
                    }
                }
                for j in 0..=size {
                    if used[j] {
                        u[p[j]] += delta;
                        v[j] -= delta;
                    } else {
                        minv[j] -= delta;
                    }
                }
                j0 = j1;
                if p[j0] == 0 {
                    break;
                }
            }
            loop {
                let j1 = way[j0];
                p[j0] = p[j1];
                j0 = j1;
                if j0 == 0 {
                    break;
                }
            }
        }
        (1..=size).map(|j| a(p[j] - 1, j - 1)).sum()
    }

    #[test]
    fn matches_reference_hungarian_on_medium_problems() {
        use crate::assoc::bench_support::random_scene;
        let mut seed = 0;
        for (n, m) in [(25, 35), (35, 25), (40, 40), (1, 30), (30, 1)] {
            for cu in [0.5, 3.0, 8.0, 15.0, 40.0] {
                seed += 1;
                for c in [random_cost_matrix(n, m, seed), random_scene(n, m, seed)] {
                    let a = gnn_assign(&c, cu).unwrap();
                    check_consistent(&c, &a, cu);
                    let r = reference_objective(&c, cu);
                    assert!(
                        (a.objective(cu) - r).abs() < 1e-9,
                        "{n}x{m} cu={cu}: {} vs reference {r}",
                        a.objective(cu)
                    );
                }
            }
        }
    }

    #[test]
    fn infinite_unassigned_cost_maximises_cardinality() {
        // Feasible rectangular problems: every row (or column) gets assigned.
        for (n, m) in [(10, 15), (15, 10)] {
            let c = CostMatrix::from_fn(n, m, |i, j| ((i * 7 + j * 3) % 11) as f64).unwrap();
            let a = gnn_assign(&c, INF).unwrap();
            assert_eq!(a.assigned_count(), n.min(m));
            // Same as a huge finite penalty.
            let b = gnn_assign(&c, 1e6).unwrap();
            assert_eq!(a.total_cost, b.total_cost);
        }
        // Cardinality beats cost: (0,0)+(1,1) = 100 + 100 beats (0,1) = 1 alone.
        let c = cm(2, 2, &[100.0, 1.0, INF, 100.0]);
        let a = gnn_assign(&c, INF).unwrap();
        assert_eq!(a.row_to_col, vec![Some(0), Some(1)]);
    }

    #[test]
    fn medium_random_not_worse_than_greedy() {
        let gate = crate::assoc::Gate::with_threshold(2, 1e9).unwrap();
        for seed in 0..4 {
            let c = random_cost_matrix(120, 100, seed);
            let cu = 15.0;
            let a = gnn_assign(&c, cu).unwrap();
            check_consistent(&c, &a, cu);
            let g = greedy_nearest_neighbour(&c, &gate);
            // Greedy pairs may exceed 2cu; compare on the objective with
            // those dropped.
            let mut gobj = cu * (c.rows() + c.cols()) as f64;
            for (i, j) in g.pairs() {
                gobj += (c[(i, j)] - 2.0 * cu).min(0.0);
            }
            assert!(a.objective(cu) <= gobj + 1e-9);
        }
    }

    fn small_problem() -> impl Strategy<Value = (CostMatrix, f64)> {
        (0usize..=5, 0usize..=5)
            .prop_flat_map(|(n, m)| {
                (
                    Just(n),
                    Just(m),
                    proptest::collection::vec(
                        prop_oneof![3 => -5.0f64..20.0, 1 => Just(f64::INFINITY), 1 => (0i32..6).prop_map(f64::from)],
                        n * m,
                    ),
                    prop_oneof![
                        4 => -2.0f64..15.0,
                        1 => Just(f64::INFINITY),
                        1 => (0i32..8).prop_map(|x| f64::from(x) * 0.5)
                    ],
                )
            })
            .prop_map(|(n, m, d, cu)| (CostMatrix::new(n, m, d).unwrap(), cu))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]
        #[test]
        fn matches_brute_force((c, cu) in small_problem()) {
            let a = gnn_assign(&c, cu).unwrap();
            check_consistent(&c, &a, cu);
            let (obj, kmax, _) = brute_force(&c, cu);
            if cu.is_finite() {
                prop_assert!((a.objective(cu) - obj).abs() < 1e-9,
                    "objective {} vs brute force {}", a.objective(cu), obj);
            } else {
                prop_assert_eq!(a.assigned_count(), kmax);
                prop_assert!((a.total_cost - obj).abs() < 1e-9,
                    "total {} vs brute force {}", a.total_cost, obj);
            }
            // Transposed problem has the same optimum.
            let at = gnn_assign(&c.transpose(), cu).unwrap();
            prop_assert!((at.total_cost - a.total_cost).abs() < 1e-9
                || (cu.is_finite() && (at.objective(cu) - a.objective(cu)).abs() < 1e-9));
        }
    }
}
