//! The associator: per cluster of the gating graph, decides which detection updates which
//! track — GNN (optimal one-to-one, `assoc::gnn`), NN (each track its nearest gated detection,
//! possibly shared, `assoc::nn`) or JPDA (every gated detection with its marginal association
//! probability, `assoc::jpda`) — chosen once from the configuration.

use crate::assoc::{
    Assigner, Assignment, CostMatrix, Gate, Jpda, JpdaParams, LnDetS, nearest_neighbour,
};
use crate::error::Error;
use crate::track::config::Association;
use crate::track::hypothesiser::{Cluster, Hypotheses};
use crate::track::measurement::Measurement;
use crate::track::track::Track;

/// What the association decided for one track.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// No detection updates it (a miss).
    Missed,
    /// Detection (measurement index) `0` updates it.
    Hit(usize),
    /// JPDA: a mixture of updates with each gated detection, weights summing with `missed` to 1.
    Weighted {
        /// (measurement index, association probability).
        weights: Vec<(usize, f64)>,
        /// Probability that none of them is the track's.
        missed: f64,
    },
}

/// The association of one scan.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Associations {
    /// One outcome per track.
    pub per_track: Vec<Outcome>,
    /// Per measurement: taken by some track (so not a seed for a new one).
    pub used: Vec<bool>,
}

/// Solves each cluster with the configured association.
#[derive(Debug, Clone)]
pub struct Associator {
    kind: Association,
    jpda: Option<Jpda>,
    assigner: Assigner,
    assignment: Assignment,
    local_col: Vec<usize>,
    local_row: Vec<usize>,
    out: Associations,
}

const NONE: usize = usize::MAX;

impl Associator {
    /// An associator of `kind`; `jpda` holds JPDA's parameters (used only for
    /// [`Association::Jpda`]).
    ///
    /// # Errors
    /// Invalid JPDA parameters.
    pub fn new(kind: Association, jpda: JpdaParams) -> Result<Self, Error> {
        let jpda = match kind {
            Association::Jpda => Some(Jpda::new(jpda)?),
            _ => None,
        };
        Ok(Self {
            kind,
            jpda,
            assigner: Assigner::new(),
            assignment: Assignment::default(),
            local_col: Vec::new(),
            local_row: Vec::new(),
            out: Associations::default(),
        })
    }

    /// Starts a scan of `tracks` tracks and `meas` measurements: every track missed, every
    /// measurement free.
    pub(crate) fn reset(&mut self, tracks: usize, meas: usize) {
        self.out.per_track.clear();
        self.out.per_track.resize(tracks, Outcome::Missed);
        self.out.used.clear();
        self.out.used.resize(meas, false);
        self.local_col.resize(meas, NONE);
        self.local_row.resize(tracks, NONE);
    }

    /// The association so far.
    pub fn associations(&self) -> &Associations {
        &self.out
    }

    /// Associates the clusters of `hyp` (tracks `tracks`, measurements `meas`), recording the
    /// outcomes of their tracks and marking their measurements used; `gate` accepts every
    /// candidate of `hyp` (the widest gate in use).
    pub(crate) fn associate(
        &mut self,
        hyp: &Hypotheses,
        tracks: &[Track],
        meas: &[Measurement],
        gate: &Gate,
    ) -> Result<(), Error> {
        for cluster in &hyp.clusters {
            let rows = &hyp.cluster_tracks[cluster.tracks.clone()];
            let cols = &hyp.cluster_dets[cluster.dets.clone()];
            for &j in cols {
                self.out.used[j] = true;
            }
            if self.kind != Association::Jpda && rows.len() == 1 && cols.len() == 1 {
                self.out.per_track[rows[0]] = Outcome::Hit(cols[0]);
                continue;
            }
            for (k, &i) in rows.iter().enumerate() {
                self.local_row[i] = k;
            }
            for (k, &j) in cols.iter().enumerate() {
                self.local_col[j] = k;
            }
            self.solve(hyp, cluster, tracks, meas, gate)?;
        }
        Ok(())
    }

    fn solve(
        &mut self,
        hyp: &Hypotheses,
        cluster: &Cluster,
        tracks: &[Track],
        meas: &[Measurement],
        gate: &Gate,
    ) -> Result<(), Error> {
        let rows = &hyp.cluster_tracks[cluster.tracks.clone()];
        let cols = &hyp.cluster_dets[cluster.dets.clone()];
        let mut cost = CostMatrix::filled(rows.len(), cols.len(), f64::INFINITY)?;
        let pairs = &hyp.candidates[cluster.candidates.clone()];
        for c in pairs {
            cost.set(self.local_row[c.track], self.local_col[c.det], c.d2)?;
        }
        match self.kind {
            Association::Gnn => {
                // c_u just above gamma / 2: every gated pair (d^2 <= gamma) is eligible.
                let unassigned = 0.5 * gate.threshold() * (1.0 + f64::EPSILON * 4.0);
                self.assigner.solve_into(&cost, unassigned, &mut self.assignment)?;
                for (r, c) in self.assignment.pairs() {
                    self.out.per_track[rows[r]] = Outcome::Hit(cols[c]);
                }
            }
            Association::Nn => {
                for (r, c) in nearest_neighbour(&cost, gate).into_iter().enumerate() {
                    if let Some(c) = c {
                        self.out.per_track[rows[r]] = Outcome::Hit(cols[c]);
                    }
                }
            }
            Association::Jpda => {
                let mut ln_det = CostMatrix::filled(rows.len(), cols.len(), 0.0)?;
                for c in pairs {
                    let fit = meas[c.det].fit(&tracks[c.track].state)?;
                    ln_det.set(self.local_row[c.track], self.local_col[c.det], fit.ln_det_2pi_s)?;
                }
                let Some(jpda) = &self.jpda else { return Ok(()) };
                let result = jpda.solve_mahalanobis(&cost, LnDetS::PerEntry2Pi(&ln_det), gate)?;
                for (r, &i) in rows.iter().enumerate() {
                    let weights: Vec<(usize, f64)> = cols
                        .iter()
                        .enumerate()
                        .filter_map(|(c, &j)| {
                            result.beta(r, c).filter(|b| *b > 0.0).map(|b| (j, b))
                        })
                        .collect();
                    let missed = result.beta_none(r).unwrap_or(1.0);
                    self.out.per_track[i] = Outcome::Weighted { weights, missed };
                }
            }
        }
        Ok(())
    }
}
