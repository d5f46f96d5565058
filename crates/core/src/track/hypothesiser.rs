//! The hypothesiser: gated squared Mahalanobis distances between the predicted tracks and a
//! scan's detections, as sparse candidate pairs, and the connected components (clusters) of the
//! gating graph, which the associator solves one by one.
//!
//! **Spatial gating.** A pair can pass the gate only if the detection's position lies within a
//! radius of the track's predicted position: with `S = H P H^T + R`, `d^2 = y^T S^-1 y >=
//! |y|^2 / lambda_max(S)` and `lambda_max(S) <= lambda_max(P_xy) + lambda_max(R_xy)`, so
//! `d^2 <= gamma` implies `|y| <= sqrt(gamma (lambda_max(P_xy) + max_j lambda_max(R_j)))`. (A
//! radar's range rate only adds to `d^2`; its position is the first-order one, so for a radar the
//! bound is first order too.) The detections are put in a uniform grid (sorted by cell, cell
//! size the median of those radii), each track visits only the cells its radius covers, and the
//! exact `d^2` is computed only for the detections found there: the work grows with the number
//! of targets times the (bounded) density around each, not with its square.

use std::ops::Range;

use crate::assoc::Gate;
use crate::error::Error;
use crate::track::measurement::Measurement;
use crate::track::track::{Track, max_eigenvalue_2x2};

/// One gated (track, detection) pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Index of the track in the tracker's list.
    pub track: usize,
    /// Index of the measurement in the scan's valid measurements.
    pub det: usize,
    /// Squared Mahalanobis distance of the innovation.
    pub d2: f64,
}

/// One connected component of the gating graph: its tracks, detections and candidate pairs, as
/// ranges into [`Hypotheses`]' flat lists.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Cluster {
    /// Range in [`Hypotheses::cluster_tracks`].
    pub tracks: Range<usize>,
    /// Range in [`Hypotheses::cluster_dets`].
    pub dets: Range<usize>,
    /// Range in [`Hypotheses::candidates`].
    pub candidates: Range<usize>,
}

/// What the hypothesiser found for one scan.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Hypotheses {
    /// Gated pairs, grouped by cluster.
    pub candidates: Vec<Candidate>,
    /// The clusters.
    pub clusters: Vec<Cluster>,
    /// Track indices of all clusters (each cluster a range).
    pub cluster_tracks: Vec<usize>,
    /// Measurement indices of all clusters (each cluster a range).
    pub cluster_dets: Vec<usize>,
    /// Pairs whose innovation could not be formed (numerical failure), left out.
    pub failed_fits: usize,
}

const NONE: usize = usize::MAX;

/// The smallest grid cell, m: below a typical detection spread nothing is gained by finer cells.
const MIN_CELL_M: f64 = 0.5;

/// Builds gated candidate pairs and their clusters; holds its scratch buffers between scans.
#[derive(Debug, Clone)]
pub struct Hypothesiser {
    /// Gates for 2 and 3 measurement dimensions.
    gates: [Gate; 2],
    cells: Vec<(i64, i64, usize)>,
    radius: Vec<f64>,
    scratch: Vec<f64>,
    parent: Vec<usize>,
    cluster_of: Vec<usize>,
    order: Vec<Candidate>,
    out: Hypotheses,
}

impl Hypothesiser {
    /// A hypothesiser gating at chi-square probability `gate_probability`.
    ///
    /// # Errors
    /// A probability outside (0, 1).
    pub fn new(gate_probability: f64) -> Result<Self, Error> {
        Ok(Self {
            gates: [Gate::new(2, gate_probability)?, Gate::new(3, gate_probability)?],
            cells: Vec::new(),
            radius: Vec::new(),
            scratch: Vec::new(),
            parent: Vec::new(),
            cluster_of: Vec::new(),
            order: Vec::new(),
            out: Hypotheses::default(),
        })
    }

    /// The gate of a measurement of `dof` dimensions (2 or 3).
    pub fn gate(&self, dof: usize) -> &Gate {
        if dof >= 3 { &self.gates[1] } else { &self.gates[0] }
    }

    /// The largest gate threshold (d^2) in use.
    pub fn max_threshold(&self) -> f64 {
        self.gates[1].threshold()
    }

    /// Gated pairs and clusters of the tracks `i` with `take[i]` (already predicted to the
    /// scan) against the measurements `j` with `free[j]`.
    pub(crate) fn hypothesise(
        &mut self,
        tracks: &[Track],
        take: &[bool],
        meas: &[Measurement],
        free: &[bool],
    ) -> &Hypotheses {
        let (n, m) = (tracks.len(), meas.len());
        self.out.candidates.clear();
        self.out.clusters.clear();
        self.out.cluster_tracks.clear();
        self.out.cluster_dets.clear();
        self.out.failed_fits = 0;
        let gamma = self.max_threshold();
        let r_spread = meas
            .iter()
            .zip(free)
            .filter(|(_, f)| **f)
            .map(|(z, _)| max_eigenvalue_2x2(&z.position_cov))
            .fold(0.0, f64::max);
        self.radius.clear();
        self.radius.extend(tracks.iter().zip(take).map(|(t, k)| {
            if *k {
                (gamma * (max_eigenvalue_2x2(&t.position_cov()) + r_spread)).sqrt()
            } else {
                f64::NAN
            }
        }));
        self.scratch.clear();
        self.scratch.extend(self.radius.iter().filter(|r| r.is_finite()));
        if self.scratch.is_empty() || !free.iter().any(|f| *f) {
            return &self.out;
        }
        let mid = self.scratch.len() / 2;
        let cell = self.scratch.select_nth_unstable_by(mid, f64::total_cmp).1.max(MIN_CELL_M);
        let key = |v: f64| (v / cell).floor() as i64;
        self.cells.clear();
        self.cells.extend(
            meas.iter()
                .enumerate()
                .filter(|(j, _)| free[*j])
                .map(|(j, z)| (key(z.position[0]), key(z.position[1]), j)),
        );
        self.cells.sort_unstable();
        let free_count = self.cells.len();
        for (i, t) in tracks.iter().enumerate() {
            let p = t.position();
            let r = self.radius[i];
            if !(r.is_finite() && p[0].is_finite() && p[1].is_finite()) {
                continue;
            }
            let (x0, x1, y0, y1) = (key(p[0] - r), key(p[0] + r), key(p[1] - r), key(p[1] + r));
            let columns = (x1 - x0 + 1).max(0) as usize;
            let visit = |j: usize, out: &mut Hypotheses| {
                let z = &meas[j];
                let dp = z.position - p;
                if dp.norm_squared() > r * r {
                    return;
                }
                match z.d2(&t.state) {
                    Ok((d2, dof)) if self.gates[usize::from(dof >= 3)].accepts(d2) => {
                        out.candidates.push(Candidate { track: i, det: j, d2 });
                    }
                    Ok(_) => {}
                    Err(_) => out.failed_fits += 1,
                }
            };
            if columns > free_count {
                // A huge gate: a linear pass over the detections is cheaper than the cells.
                for c in 0..free_count {
                    visit(self.cells[c].2, &mut self.out);
                }
                continue;
            }
            for cx in x0..=x1 {
                let lo = self.cells.partition_point(|c| (c.0, c.1) < (cx, y0));
                let hi = self.cells.partition_point(|c| (c.0, c.1) <= (cx, y1));
                for c in lo..hi {
                    visit(self.cells[c].2, &mut self.out);
                }
            }
        }
        self.cluster(n, m);
        &self.out
    }

    /// Connected components of the candidate graph (union-find over tracks `0..n` and
    /// detections `n..n+m`), candidates regrouped cluster by cluster.
    fn cluster(&mut self, n: usize, m: usize) {
        self.parent.clear();
        self.parent.extend(0..n + m);
        fn find(p: &mut [usize], mut a: usize) -> usize {
            while p[a] != a {
                p[a] = p[p[a]];
                a = p[a];
            }
            a
        }
        for c in &self.out.candidates {
            let (a, b) = (find(&mut self.parent, c.track), find(&mut self.parent, n + c.det));
            if a != b {
                self.parent[a.max(b)] = a.min(b);
            }
        }
        // Cluster ids in order of first candidate; count candidates per cluster.
        self.cluster_of.clear();
        self.cluster_of.resize(n + m, NONE);
        let mut counts: Vec<usize> = Vec::new();
        for c in &self.out.candidates {
            let root = find(&mut self.parent, c.track);
            if self.cluster_of[root] == NONE {
                self.cluster_of[root] = counts.len();
                counts.push(0);
            }
            counts[self.cluster_of[root]] += 1;
        }
        // Counting sort of the candidates by cluster (stable: track order kept inside).
        let mut start = Vec::with_capacity(counts.len() + 1);
        start.push(0);
        for k in &counts {
            start.push(start.last().copied().unwrap_or(0) + k);
        }
        self.order.clear();
        self.order.resize(self.out.candidates.len(), Candidate { track: 0, det: 0, d2: 0.0 });
        let mut fill = start.clone();
        for c in &self.out.candidates {
            let k = self.cluster_of[find(&mut self.parent, c.track)];
            self.order[fill[k]] = *c;
            fill[k] += 1;
        }
        std::mem::swap(&mut self.out.candidates, &mut self.order);
        // Tracks and detections of each cluster (a node belongs to one cluster: mark it once).
        let mut marked = vec![false; n + m];
        for k in 0..counts.len() {
            let (t0, d0) = (self.out.cluster_tracks.len(), self.out.cluster_dets.len());
            for c in &self.out.candidates[start[k]..start[k + 1]] {
                if !marked[c.track] {
                    marked[c.track] = true;
                    self.out.cluster_tracks.push(c.track);
                }
                if !marked[n + c.det] {
                    marked[n + c.det] = true;
                    self.out.cluster_dets.push(c.det);
                }
            }
            self.out.clusters.push(Cluster {
                tracks: t0..self.out.cluster_tracks.len(),
                dets: d0..self.out.cluster_dets.len(),
                candidates: start[k]..start[k + 1],
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assoc::bench_support::SplitMix64;
    use crate::frames::Point2;
    use crate::gaussian::Gaussian;
    use crate::linalg::{Matrix, Vector};
    use crate::stream::SensorId;
    use crate::time::Timestamp;
    use crate::track::detection::{Detection, DetectionMeasurement};
    use crate::track::state::TrackState;

    /// The grid finds exactly the pairs an all-pairs pass finds, on scenes with tracks of very
    /// different covariances (fresh and converged) and a few huge gates.
    #[test]
    fn spatial_gating_finds_every_pair_the_quadratic_pass_finds() {
        let mut rng = SplitMix64::new(3);
        for scene in 0..20 {
            let n = 50 + scene * 10;
            let side = 10.0 * (n as f64).sqrt();
            let tracks: Vec<Track> = (0..n)
                .map(|i| {
                    let (x, y) = (side * rng.next_f64(), side * rng.next_f64());
                    let sp = if i % 7 == 0 { 100.0 } else { 0.05 + 2.0 * rng.next_f64() };
                    let cov =
                        Matrix::<4, 4>::from_diagonal(&Vector::<4>::new(sp, 1.0, sp * 0.5, 1.0));
                    let g = Gaussian { mean: Vector::<4>::new(x, 0.0, y, 0.0), cov };
                    Track::new(i as u64, TrackState::Cv(g), Timestamp::ZERO, 0)
                })
                .collect();
            let meas: Vec<Measurement> = (0..n + 20)
                .map(|j| {
                    let (x, y) = if j < n {
                        let p = tracks[j].position();
                        (p[0] + 2.0 * rng.next_normal(), p[1] + 2.0 * rng.next_normal())
                    } else {
                        (side * rng.next_f64(), side * rng.next_f64())
                    };
                    let s = 0.1 + rng.next_f64();
                    let d = Detection {
                        systematic_cov: None,
                        stamp: Timestamp::ZERO,
                        sensor: SensorId::new("c"),
                        class: "car".into(),
                        score: 1.0,
                        measurement: DetectionMeasurement::Position {
                            position: Point2::new(x, y),
                            cov: Matrix::<2, 2>::new(s, 0.3 * s, 0.3 * s, 2.0 * s),
                        },
                    };
                    Measurement::new(j, &d, None).unwrap()
                })
                .collect();
            let mut h = Hypothesiser::new(0.99).unwrap();
            let take = vec![true; tracks.len()];
            let free = vec![true; meas.len()];
            let got = h.hypothesise(&tracks, &take, &meas, &free).clone();
            let mut want = Vec::new();
            for (i, t) in tracks.iter().enumerate() {
                for (j, z) in meas.iter().enumerate() {
                    let (d2, dof) = z.d2(&t.state).unwrap();
                    if h.gate(dof).accepts(d2) {
                        want.push((i, j));
                    }
                }
            }
            let mut found: Vec<(usize, usize)> =
                got.candidates.iter().map(|c| (c.track, c.det)).collect();
            found.sort_unstable();
            assert_eq!(found, want, "scene {scene}");
            // Clusters partition the candidates, and no pair crosses two clusters.
            let total: usize = got.clusters.iter().map(|c| c.candidates.len()).sum();
            assert_eq!(total, got.candidates.len());
            for c in &got.clusters {
                let ts = &got.cluster_tracks[c.tracks.clone()];
                let ds = &got.cluster_dets[c.dets.clone()];
                for p in &got.candidates[c.candidates.clone()] {
                    assert!(ts.contains(&p.track) && ds.contains(&p.det));
                }
            }
        }
    }
}
