//! A uniform grid hash over the signs' local East-North positions.

use std::collections::HashMap;

/// Signs bucketed into square cells of side `cell_m`, keyed by cell index.
#[derive(Debug, Clone)]
pub(crate) struct GridIndex {
    cell_m: f64,
    cells: HashMap<(i64, i64), Vec<usize>>,
}

impl GridIndex {
    /// Index the points `(east_m, north_m)`; item `i` of the iterator gets index `i`.
    /// `cell_m` must be finite and > 0 (checked by the caller).
    pub(crate) fn new(cell_m: f64, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        let mut cells: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        for (i, (e, n)) in points.into_iter().enumerate() {
            cells.entry((cell_coord(e, cell_m), cell_coord(n, cell_m))).or_default().push(i);
        }
        Self { cell_m, cells }
    }

    /// Calls `visit(i)` for every indexed point that may lie within `radius_m`
    /// of `(east_m, north_m)` (a superset: the caller checks the distance).
    /// `radius_m` must be finite and >= 0.
    pub(crate) fn candidates(
        &self,
        east_m: f64,
        north_m: f64,
        radius_m: f64,
        mut visit: impl FnMut(usize),
    ) {
        let (e0, e1) = (
            cell_coord(east_m - radius_m, self.cell_m),
            cell_coord(east_m + radius_m, self.cell_m),
        );
        let (n0, n1) = (
            cell_coord(north_m - radius_m, self.cell_m),
            cell_coord(north_m + radius_m, self.cell_m),
        );
        // Number of cells to probe, computed in f64 so it cannot overflow.
        let probes = (e1 as f64 - e0 as f64 + 1.0) * (n1 as f64 - n0 as f64 + 1.0);
        if probes > self.cells.len() as f64 {
            // A huge radius: scanning the occupied cells is cheaper.
            for (&(ce, cn), members) in &self.cells {
                if (e0..=e1).contains(&ce) && (n0..=n1).contains(&cn) {
                    members.iter().copied().for_each(&mut visit);
                }
            }
            return;
        }
        for ce in e0..=e1 {
            for cn in n0..=n1 {
                if let Some(members) = self.cells.get(&(ce, cn)) {
                    members.iter().copied().for_each(&mut visit);
                }
            }
        }
    }
}

/// Cell index of a coordinate (saturating for coordinates far outside any
/// realistic range, so it never panics).
fn cell_coord(x: f64, cell_m: f64) -> i64 {
    // `as` saturates on overflow and maps NaN to 0.
    (x / cell_m).floor() as i64
}
