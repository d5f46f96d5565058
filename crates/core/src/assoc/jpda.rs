//! Joint probabilistic data association (JPDA) marginals.
//!
//! # Model
//! Parametric JPDA with Poisson clutter (Bar-Shalom, Daum & Huang 2009,
//! "The probabilistic data association filter", IEEE CSM; Fortmann,
//! Bar-Shalom & Scheffe 1983). A *joint event* `θ` assigns each track at
//! most one gated measurement and each measurement at most one track;
//! unassigned measurements are clutter. With detection probability `P_D`,
//! gate probability `P_G`, clutter density `λ` (expected false measurements
//! per unit measurement volume) and Gaussian likelihoods
//! `g_ij = N(z_j; ẑ_i, S_ij) = exp(−d²_ij/2) / √det(2π S_ij)`,
//!
//! ```text
//!   P(θ | Z) ∝ Π_{(i,j) ∈ θ} [P_D g_ij / λ] · Π_{i undetected in θ} (1 − P_D P_G),
//! ```
//!
//! equivalently `P(θ) ∝ Π_{(i,j) ∈ θ} r_ij` with the likelihood ratio
//! `r_ij = P_D g_ij / (λ (1 − P_D P_G))`. The outputs are the marginal
//! association probabilities `β_ij = P(track i ↔ measurement j)` and
//! `β_i0 = P(track i undetected)`, with `β_i0 + Σ_j β_ij = 1`.
//!
//! # Algorithm
//! 1. **Clustering**: tracks and measurements are split into connected
//!    components of the bipartite graph of gated pairs (union–find). Clusters
//!    are independent, so each is solved separately.
//! 2. **Exact marginals** for clusters whose dynamic program fits in
//!    [`JpdaOptions::max_exact_states`]: instead of listing the joint events
//!    one by one, a forward–backward dynamic program runs over the larger side
//!    of the cluster with a bitmask of the used items of the smaller side
//!    (`(larger side) · 2^(smaller side)` states). This sums over *all*
//!    feasible joint events exactly, in time
//!    `O(2^q · Σ degrees)` instead of the (much larger) number of events.
//!    It runs in scaled linear arithmetic and, if that underflows for extreme
//!    likelihood ratios, is redone in log space.
//! 3. **Approximation** for larger clusters: loopy belief propagation on the
//!    association graph (Williams & Lau 2014, "Approximate evaluation of
//!    marginal association probabilities with belief propagation", IEEE
//!    TAES), which is guaranteed to converge for this problem and is
//!    typically accurate to ~1e-2 in the marginals; cost `O(#gated pairs)`
//!    per iteration. Which method was used is reported per cluster
//!    ([`JpdaMethod`]).

use super::{CostMatrix, Gate};
use crate::error::Error;

mod solve;
use solve::*;

/// Physical parameters of the JPDA model.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JpdaParams {
    /// Detection probability `P_D` in `(0, 1]`.
    pub detection_probability: f64,
    /// Gate probability `P_G` in `(0, 1]` (normally the probability of the
    /// chi-square gate used to gate the measurements). `P_D · P_G` must be
    /// `< 1`.
    pub gate_probability: f64,
    /// Clutter (false measurement) spatial density `λ > 0`, in expected false
    /// measurements per unit measurement volume (e.g. per m² for 2-D
    /// positions). Must be in the same units as the likelihoods.
    pub clutter_density: f64,
}

impl JpdaParams {
    /// Validated constructor.
    ///
    /// # Errors
    /// [`Error::InvalidProbability`] if `pd` or `pg` is not in `(0, 1]`
    /// or `pd · pg = 1`; [`Error::InvalidParameter`] if `lambda` is not
    /// finite and positive.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::JpdaParams;
    /// let p = JpdaParams::new(0.9, 0.99, 1e-3)?;
    /// assert_eq!(p.detection_probability, 0.9);
    /// assert!(JpdaParams::new(1.0, 1.0, 1e-3).is_err());
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn new(pd: f64, pg: f64, lambda: f64) -> Result<Self, Error> {
        let p = Self { detection_probability: pd, gate_probability: pg, clutter_density: lambda };
        p.validate()?;
        Ok(p)
    }

    fn validate(&self) -> Result<(), Error> {
        let unit = |name, v: f64| {
            if v > 0.0 && v <= 1.0 {
                Ok(())
            } else {
                Err(Error::InvalidProbability { name, value: v, expected: "in (0, 1]" })
            }
        };
        unit("detection_probability", self.detection_probability)?;
        unit("gate_probability", self.gate_probability)?;
        if self.detection_probability * self.gate_probability >= 1.0 {
            return Err(Error::InvalidProbability {
                name: "detection_probability * gate_probability",
                value: self.detection_probability * self.gate_probability,
                expected: "< 1",
            });
        }
        let l = self.clutter_density;
        if !(l > 0.0 && l.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "clutter_density",
                value: l,
                expected: "finite and > 0",
            });
        }
        Ok(())
    }

    /// `ln(P_D / (λ (1 − P_D P_G)))`: the log-ratio offset added to `ln g_ij`.
    fn log_offset(&self) -> f64 {
        self.detection_probability.ln()
            - self.clutter_density.ln()
            - (-self.detection_probability * self.gate_probability).ln_1p()
    }
}

/// Algorithmic options of [`Jpda`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JpdaOptions {
    /// A cluster with `p` items on its larger side and `q` on its smaller
    /// side is solved exactly if `p · 2^q ≤ max_exact_states` (and `q ≤ 30`);
    /// otherwise belief propagation is used. Memory of the exact solver is
    /// about `8 · p · 2^q` bytes. Default `1 << 20` (≤ 8 MiB; e.g. any 16x16
    /// cluster, or 12 tracks sharing 12 measurements in ~50k states).
    pub max_exact_states: usize,
    /// Maximum number of belief-propagation sweeps. Default 1000.
    pub bp_max_iterations: usize,
    /// Convergence tolerance of belief propagation on the messages
    /// (max absolute change). Default 1e-10.
    pub bp_tolerance: f64,
}

impl Default for JpdaOptions {
    fn default() -> Self {
        Self { max_exact_states: 1 << 20, bp_max_iterations: 1000, bp_tolerance: 1e-10 }
    }
}

/// How a cluster's marginals were computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum JpdaMethod {
    /// Exact marginalisation over all feasible joint events.
    Exact,
    /// Loopy belief propagation (approximate).
    BeliefPropagation {
        /// Sweeps performed.
        iterations: usize,
        /// Whether the tolerance was reached within the iteration limit.
        converged: bool,
    },
}

/// One independent cluster of tracks and measurements.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JpdaCluster {
    /// Global track (row) indices, increasing.
    pub tracks: Vec<usize>,
    /// Global measurement (column) indices, increasing. Empty for a track
    /// with no gated measurement.
    pub measurements: Vec<usize>,
    /// Method used for this cluster.
    pub method: JpdaMethod,
}

/// Marginal association probabilities of a JPDA solve.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JpdaResult {
    tracks: usize,
    measurements: usize,
    beta: Vec<f64>,
    beta_none: Vec<f64>,
    clusters: Vec<JpdaCluster>,
}

impl JpdaResult {
    /// Number of tracks (rows).
    pub fn tracks(&self) -> usize {
        self.tracks
    }

    /// Number of measurements (columns).
    pub fn measurements(&self) -> usize {
        self.measurements
    }

    /// `β_ij`: probability that measurement `j` originated from track `i`
    /// (0 for gated-out pairs); `None` if out of bounds.
    pub fn beta(&self, track: usize, measurement: usize) -> Option<f64> {
        (track < self.tracks && measurement < self.measurements)
            .then(|| self.beta[track * self.measurements + measurement])
    }

    /// `β_i0`: probability that track `i` was not detected (none of its gated
    /// measurements is its own); `None` if out of bounds.
    pub fn beta_none(&self, track: usize) -> Option<f64> {
        self.beta_none.get(track).copied()
    }

    /// `(β_i1, …, β_im)` for track `i`; `None` if out of bounds.
    pub fn beta_row(&self, track: usize) -> Option<&[f64]> {
        (track < self.tracks)
            .then(|| &self.beta[track * self.measurements..(track + 1) * self.measurements])
    }

    /// The full `tracks x measurements` matrix of `β_ij`, row-major.
    pub fn beta_matrix(&self) -> &[f64] {
        &self.beta
    }

    /// Probability that measurement `j` is clutter, `1 − Σ_i β_ij`;
    /// `None` if out of bounds.
    pub fn clutter_probability(&self, measurement: usize) -> Option<f64> {
        (measurement < self.measurements).then(|| {
            let s: f64 =
                (0..self.tracks).map(|i| self.beta[i * self.measurements + measurement]).sum();
            (1.0 - s).max(0.0)
        })
    }

    /// The independent clusters (tracks without gated measurements form
    /// singleton clusters; measurements gated by no track belong to none).
    pub fn clusters(&self) -> &[JpdaCluster] {
        &self.clusters
    }
}

/// Per-entry or per-track log-determinants of the innovation covariances,
/// for [`Jpda::solve_mahalanobis`]: either `ln det S` or `ln det(2πS)`
/// (the latter is what `Innovation::ln_det_2pi_s` of the filter module
/// returns).
#[derive(Debug, Clone, Copy)]
pub enum LnDetS<'a> {
    /// One `ln det S_i` per track (the usual case: `S` depends on the track
    /// only). Length must equal the number of rows.
    PerTrack(&'a [f64]),
    /// One `ln det S_ij` per pair, same shape as the distance matrix.
    PerEntry(&'a CostMatrix),
    /// One `ln det(2π S_i)` per track. Length must equal the number of rows.
    PerTrack2Pi(&'a [f64]),
    /// One `ln det(2π S_ij)` per pair, same shape as the distance matrix.
    PerEntry2Pi(&'a CostMatrix),
}

/// JPDA solver: model parameters plus algorithmic options.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::{CostMatrix, Jpda, JpdaParams};
/// // One track, two measurements with Gaussian likelihoods 0.05 and 0.02.
/// let jpda = Jpda::new(JpdaParams::new(0.9, 0.99, 0.01)?)?;
/// let g = CostMatrix::from_row_slice(1, 2, &[0.05, 0.02])?;
/// let r = jpda.solve_likelihoods(&g)?;
/// let total = r.beta_none(0).unwrap() + r.beta_row(0).unwrap().iter().sum::<f64>();
/// assert!((total - 1.0).abs() < 1e-12);
/// assert!(r.beta(0, 0).unwrap() > r.beta(0, 1).unwrap());
/// # Ok::<(), infraloc_core::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Jpda {
    params: JpdaParams,
    options: JpdaOptions,
}

impl Jpda {
    /// Creates a solver with default [`JpdaOptions`].
    ///
    /// # Errors
    /// As [`JpdaParams::new`].
    pub fn new(params: JpdaParams) -> Result<Self, Error> {
        params.validate()?;
        Ok(Self { params, options: JpdaOptions::default() })
    }

    /// Replaces the algorithmic options.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::{Jpda, JpdaOptions, JpdaParams};
    /// // Force belief propagation for every cluster with > 1 item per side.
    /// let jpda = Jpda::new(JpdaParams::new(0.9, 0.99, 1e-3)?)?
    ///     .with_options(JpdaOptions { max_exact_states: 2, ..Default::default() });
    /// assert_eq!(jpda.options().max_exact_states, 2);
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn with_options(mut self, options: JpdaOptions) -> Self {
        self.options = options;
        self
    }

    /// Model parameters.
    pub fn params(&self) -> &JpdaParams {
        &self.params
    }

    /// Algorithmic options.
    pub fn options(&self) -> &JpdaOptions {
        &self.options
    }

    /// Solves from a matrix of Gaussian likelihoods `g_ij ≥ 0` (densities in
    /// inverse measurement-volume units, the same units as
    /// [`JpdaParams::clutter_density`]). `g_ij = 0` marks a gated-out pair.
    ///
    /// # Errors
    /// [`Error::InvalidEntry`] for a negative or infinite likelihood.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::{CostMatrix, Jpda, JpdaParams};
    /// // Two tracks sharing one measurement, no other candidates.
    /// let jpda = Jpda::new(JpdaParams::new(0.9, 0.99, 0.01)?)?;
    /// let g = CostMatrix::from_row_slice(2, 1, &[0.05, 0.05])?;
    /// let r = jpda.solve_likelihoods(&g)?;
    /// assert!((r.beta(0, 0).unwrap() - r.beta(1, 0).unwrap()).abs() < 1e-15);
    /// assert_eq!(r.clusters().len(), 1);
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn solve_likelihoods(&self, likelihood: &CostMatrix) -> Result<JpdaResult, Error> {
        let (n, m) = likelihood.shape();
        let offset = self.params.log_offset();
        let mut edges = Vec::new();
        for i in 0..n {
            for (j, &g) in likelihood.row(i).iter().enumerate() {
                if !(g >= 0.0 && g.is_finite()) {
                    return Err(Error::InvalidEntry { row: i, col: j, value: g });
                }
                if g > 0.0 {
                    edges.push(Edge { t: i, m: j, l: g.ln() + offset });
                }
            }
        }
        Ok(self.solve_edges(n, m, edges))
    }

    /// Solves from squared Mahalanobis distances `d²_ij` and the
    /// log-determinants of the innovation covariances; a pair takes part iff
    /// `gate.accepts(d²_ij)`. The likelihood is
    /// `ln g_ij = −d²_ij/2 − (n/2) ln 2π − ½ ln det S_ij` with
    /// `n = gate.dof()` (or `−d²_ij/2 − ½ ln det(2π S_ij)` for the `…2Pi`
    /// variants of [`LnDetS`]), evaluated in log space (no underflow).
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if the `ln det S` input does not match
    /// `d2`; [`Error::InvalidEntry`] for a negative `d²` or if a needed
    /// `ln det S` is not finite.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::{CostMatrix, Gate, Jpda, JpdaParams, jpda::LnDetS};
    /// let gate = Gate::new(2, 0.99)?;
    /// let jpda = Jpda::new(JpdaParams::new(0.9, gate.probability(), 1e-3)?)?;
    /// let d2 = CostMatrix::from_row_slice(2, 2, &[1.0, 4.0, 50.0, 2.0])?;
    /// let ln_det = [2.0_f64.ln(), 3.0_f64.ln()]; // S_0, S_1 determinants in m^4
    /// let r = jpda.solve_mahalanobis(&d2, LnDetS::PerTrack(&ln_det), &gate)?;
    /// assert_eq!(r.beta(1, 0), Some(0.0)); // outside the gate
    /// assert!(r.beta(0, 0).unwrap() > 0.5);
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn solve_mahalanobis(
        &self,
        d2: &CostMatrix,
        ln_det_s: LnDetS<'_>,
        gate: &Gate,
    ) -> Result<JpdaResult, Error> {
        let (n, m) = d2.shape();
        match ln_det_s {
            LnDetS::PerTrack(v) | LnDetS::PerTrack2Pi(v) if v.len() != n => {
                return Err(Error::ShapeMismatch {
                    expected_rows: n,
                    expected_cols: 1,
                    rows: v.len(),
                    cols: 1,
                });
            }
            LnDetS::PerEntry(s) | LnDetS::PerEntry2Pi(s) if s.shape() != (n, m) => {
                return Err(Error::ShapeMismatch {
                    expected_rows: n,
                    expected_cols: m,
                    rows: s.rows(),
                    cols: s.cols(),
                });
            }
            _ => {}
        }
        // ½ n ln 2π, added for the variants that give ln det S only.
        let half_n_ln_2pi = 0.5 * gate.dof() as f64 * std::f64::consts::TAU.ln();
        let offset = self.params.log_offset();
        let mut edges = Vec::new();
        for i in 0..n {
            for (j, &d) in d2.row(i).iter().enumerate() {
                if d < 0.0 {
                    return Err(Error::InvalidEntry { row: i, col: j, value: d });
                }
                if !gate.accepts(d) {
                    continue;
                }
                // `ld` is ln det S or ln det(2πS); `extra` makes it the latter.
                let (ld, extra) = match ln_det_s {
                    LnDetS::PerTrack(v) => (v[i], half_n_ln_2pi),
                    LnDetS::PerEntry(s) => (s.as_slice()[i * m + j], half_n_ln_2pi),
                    LnDetS::PerTrack2Pi(v) => (v[i], 0.0),
                    LnDetS::PerEntry2Pi(s) => (s.as_slice()[i * m + j], 0.0),
                };
                if !ld.is_finite() {
                    return Err(Error::InvalidEntry { row: i, col: j, value: ld });
                }
                edges.push(Edge { t: i, m: j, l: offset - extra - 0.5 * d - 0.5 * ld });
            }
        }
        Ok(self.solve_edges(n, m, edges))
    }

    /// Core: `edges` sorted by (track, measurement), each with its log
    /// likelihood ratio `ln r_ij`.
    fn solve_edges(&self, n: usize, m: usize, edges: Vec<Edge>) -> JpdaResult {
        let mut beta = vec![0.0; n * m];
        let mut beta_none = vec![1.0; n];

        // Union–find over tracks 0..n and measurements n..n+m.
        let mut uf = UnionFind::new(n + m);
        for e in &edges {
            uf.union(e.t, n + e.m);
        }
        let mut cluster_of_root = vec![usize::MAX; n + m];
        let mut clusters: Vec<JpdaCluster> = Vec::new();
        let mut local = vec![0usize; n + m];
        for (i, local_i) in local.iter_mut().enumerate().take(n) {
            let r = uf.find(i);
            if cluster_of_root[r] == usize::MAX {
                cluster_of_root[r] = clusters.len();
                clusters.push(JpdaCluster {
                    tracks: Vec::new(),
                    measurements: Vec::new(),
                    method: JpdaMethod::Exact,
                });
            }
            let c = &mut clusters[cluster_of_root[r]];
            *local_i = c.tracks.len();
            c.tracks.push(i);
        }
        let mut has_edge = vec![false; m];
        for e in &edges {
            has_edge[e.m] = true;
        }
        for j in 0..m {
            if has_edge[j] {
                let r = uf.find(n + j);
                let c = &mut clusters[cluster_of_root[r]];
                local[n + j] = c.measurements.len();
                c.measurements.push(j);
            }
        }
        let mut cluster_edges: Vec<Vec<Edge>> = vec![Vec::new(); clusters.len()];
        for e in &edges {
            let c = cluster_of_root[uf.find(e.t)];
            cluster_edges[c].push(Edge { t: local[e.t], m: local[n + e.m], l: e.l });
        }

        for (c, cedges) in clusters.iter_mut().zip(cluster_edges) {
            if cedges.is_empty() {
                continue; // lone track: beta_none = 1 already
            }
            let nt = c.tracks.len();
            let nm = c.measurements.len();
            let sol = if exact_fits(nt, nm, self.options.max_exact_states) {
                exact_cluster(nt, nm, &cedges)
            } else {
                let (sol, iterations, converged) = bp_cluster(nt, nm, &cedges, &self.options);
                c.method = JpdaMethod::BeliefPropagation { iterations, converged };
                sol
            };
            for (k, e) in cedges.iter().enumerate() {
                beta[c.tracks[e.t] * m + c.measurements[e.m]] = sol.edge[k];
            }
            for (t, &gi) in c.tracks.iter().enumerate() {
                beta_none[gi] = sol.none[t];
            }
        }

        JpdaResult { tracks: n, measurements: m, beta, beta_none, clusters }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assoc::bench_support::SplitMix64;
    use proptest::prelude::{Just, Strategy, prop_assert, prop_oneof};

    fn params() -> JpdaParams {
        JpdaParams::new(0.9, 0.99, 0.01).unwrap()
    }

    fn ratio(p: &JpdaParams, g: f64) -> f64 {
        p.detection_probability * g
            / (p.clutter_density * (1.0 - p.detection_probability * p.gate_probability))
    }

    /// The hand-computed cases: likelihoods 0.05 and 0.02 laid out as `n x m`.
    fn solve_hand_case(p: JpdaParams, n: usize, m: usize) -> JpdaResult {
        Jpda::new(p)
            .unwrap()
            .solve_likelihoods(&CostMatrix::from_row_slice(n, m, &[0.05, 0.02]).unwrap())
            .unwrap()
    }

    fn assert_rows_sum_to_one(r: &JpdaResult) {
        for i in 0..r.tracks() {
            let s: f64 = r.beta_none(i).unwrap() + r.beta_row(i).unwrap().iter().sum::<f64>();
            assert!((s - 1.0).abs() < 1e-12, "track {i}: sum {s}");
            assert!(r.beta_row(i).unwrap().iter().all(|&b| (0.0..=1.0).contains(&b)));
        }
        for j in 0..r.measurements() {
            let c = r.clutter_probability(j).unwrap();
            assert!((-1e-12..=1.0).contains(&c));
        }
    }

    /// Brute-force JPDA by explicit enumeration of joint events.
    fn brute(p: &JpdaParams, g: &CostMatrix) -> (Vec<f64>, Vec<f64>) {
        let (n, m) = g.shape();
        let mut beta = vec![0.0; n * m];
        let mut none = vec![0.0; n];
        let mut total = 0.0;
        fn rec(
            i: usize,
            p: &JpdaParams,
            g: &CostMatrix,
            used: &mut Vec<bool>,
            choice: &mut Vec<Option<usize>>,
            w: f64,
            out: &mut (Vec<f64>, Vec<f64>, f64),
        ) {
            let (n, m) = g.shape();
            if i == n {
                out.2 += w;
                for (t, c) in choice.iter().enumerate() {
                    match c {
                        Some(j) => out.0[t * m + j] += w,
                        None => out.1[t] += w,
                    }
                }
                return;
            }
            choice[i] = None;
            rec(i + 1, p, g, used, choice, w, out);
            for j in 0..m {
                if !used[j] && g[(i, j)] > 0.0 {
                    used[j] = true;
                    choice[i] = Some(j);
                    rec(i + 1, p, g, used, choice, w * ratio(p, g[(i, j)]), out);
                    used[j] = false;
                }
            }
            choice[i] = None;
        }
        let mut out = (beta.clone(), none.clone(), 0.0);
        rec(0, p, g, &mut vec![false; m], &mut vec![None; n], 1.0, &mut out);
        total += out.2;
        for (b, x) in beta.iter_mut().zip(&out.0) {
            *b = x / total;
        }
        for (b, x) in none.iter_mut().zip(&out.1) {
            *b = x / total;
        }
        (beta, none)
    }

    fn random_likelihoods(n: usize, m: usize, density: f64, seed: u64) -> CostMatrix {
        let mut rng = SplitMix64::new(seed);
        CostMatrix::from_fn(n, m, |_, _| {
            if rng.next_f64() < density { 0.2 * rng.next_f64() + 1e-4 } else { 0.0 }
        })
        .unwrap()
    }

    #[test]
    fn one_track_two_measurements_hand_computed() {
        let p = params();
        let r = solve_hand_case(p, 1, 2);
        // r1 = 0.045 / 0.00109 = 41.2844, r2 = 16.5138, 1 + r1 + r2 = 58.7982,
        // so β1 = 0.7021376, β0 = 0.0170073.
        let (r1, r2) = (0.045 / 0.001_09, 0.018 / 0.001_09);
        let z = 1.0 + r1 + r2;
        assert!((r.beta(0, 0).unwrap() - r1 / z).abs() < 1e-12);
        assert!((r.beta(0, 1).unwrap() - r2 / z).abs() < 1e-12);
        assert!((r.beta_none(0).unwrap() - 1.0 / z).abs() < 1e-12);
        assert!((r.beta(0, 0).unwrap() - 0.702_137_6).abs() < 1e-6);
        assert!((r.beta_none(0).unwrap() - 0.017_007).abs() < 1e-6);
        assert_rows_sum_to_one(&r);
    }

    #[test]
    fn two_tracks_one_shared_measurement_hand_computed() {
        let p = params();
        let r = solve_hand_case(p, 2, 1);
        // Events: {none, none}: 1, {A-m}: rA, {B-m}: rB.
        let (ra, rb) = (ratio(&p, 0.05), ratio(&p, 0.02));
        let z = 1.0 + ra + rb;
        assert!((r.beta(0, 0).unwrap() - ra / z).abs() < 1e-12);
        assert!((r.beta(1, 0).unwrap() - rb / z).abs() < 1e-12);
        assert!((r.beta_none(0).unwrap() - (1.0 + rb) / z).abs() < 1e-12);
        assert!((r.beta_none(1).unwrap() - (1.0 + ra) / z).abs() < 1e-12);
        assert!((r.clutter_probability(0).unwrap() - 1.0 / z).abs() < 1e-12);
        assert_eq!(r.clusters().len(), 1);
        assert_eq!(r.clusters()[0].method, JpdaMethod::Exact);
        assert_rows_sum_to_one(&r);
    }

    #[test]
    fn exact_matches_enumeration_both_orientations() {
        let p = params();
        let jpda = Jpda::new(p).unwrap();
        for (seed, (n, m)) in
            [(3, 4), (4, 3), (5, 5), (2, 6), (6, 2), (4, 4), (1, 1)].into_iter().enumerate()
        {
            let g = random_likelihoods(n, m, 0.7, seed as u64);
            let r = jpda.solve_likelihoods(&g).unwrap();
            let (beta, none) = brute(&p, &g);
            for (a, b) in r.beta_matrix().iter().zip(&beta) {
                assert!((a - b).abs() < 1e-12, "{n}x{m}: {a} vs {b}");
            }
            for (i, expected) in none.iter().enumerate() {
                assert!((r.beta_none(i).unwrap() - expected).abs() < 1e-12);
            }
            assert_rows_sum_to_one(&r);
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(200))]
        #[test]
        fn exact_matches_enumeration_random(
            (n, m, g) in (0usize..=4, 0usize..=5).prop_flat_map(|(n, m)| {
                (Just(n), Just(m), proptest::collection::vec(
                    prop_oneof![1 => Just(0.0), 2 => 1e-3f64..0.3], n * m))
            }),
            pd in 0.5f64..=1.0,
            pg in 0.9f64..0.999,
            lambda in 1e-3f64..1.0,
        ) {
            let p = JpdaParams::new(pd, pg, lambda).unwrap();
            let g = CostMatrix::new(n, m, g).unwrap();
            let r = Jpda::new(p).unwrap().solve_likelihoods(&g).unwrap();
            let (beta, none) = brute(&p, &g);
            for (a, b) in r.beta_matrix().iter().zip(&beta) {
                prop_assert!((a - b).abs() < 1e-12, "{} vs {}", a, b);
            }
            for (i, expected) in none.iter().enumerate() {
                prop_assert!((r.beta_none(i).unwrap() - expected).abs() < 1e-12);
            }
            assert_rows_sum_to_one(&r);
        }
    }

    #[test]
    fn clusters_are_independent() {
        let p = params();
        let jpda = Jpda::new(p).unwrap();
        let a = random_likelihoods(3, 4, 0.8, 11);
        let b = random_likelihoods(4, 3, 0.8, 12);
        // Interleave: global track order a0 b0 a1 b1 a2 b2 b3, measurement
        // order b0 a0 a1 b1 a2 a3 b2, plus one lone track and one lone meas.
        let ta = [0, 2, 4];
        let tb = [1, 3, 5, 6];
        let ma = [1, 2, 4, 5];
        let mb = [0, 3, 6];
        let (n, m) = (8, 8);
        let mut g = CostMatrix::filled(n, m, 0.0).unwrap();
        for (li, &gi) in ta.iter().enumerate() {
            for (lj, &gj) in ma.iter().enumerate() {
                g.set(gi, gj, a[(li, lj)]).unwrap();
            }
        }
        for (li, &gi) in tb.iter().enumerate() {
            for (lj, &gj) in mb.iter().enumerate() {
                g.set(gi, gj, b[(li, lj)]).unwrap();
            }
        }
        let whole = jpda.solve_likelihoods(&g).unwrap();
        let ra = jpda.solve_likelihoods(&a).unwrap();
        let rb = jpda.solve_likelihoods(&b).unwrap();
        for (part, ts, ms) in [(&ra, &ta[..], &ma[..]), (&rb, &tb[..], &mb[..])] {
            for (li, &gi) in ts.iter().enumerate() {
                assert!((whole.beta_none(gi).unwrap() - part.beta_none(li).unwrap()).abs() < 1e-12);
                for (lj, &gj) in ms.iter().enumerate() {
                    assert!(
                        (whole.beta(gi, gj).unwrap() - part.beta(li, lj).unwrap()).abs() < 1e-12
                    );
                }
            }
        }
        // Track 7 has no gated measurement; measurement 7 none.
        assert_eq!(whole.beta_none(7), Some(1.0));
        assert_eq!(whole.clutter_probability(7), Some(1.0));
        assert!(whole.clusters().len() >= 3);
        assert!(whole.clusters().iter().any(|c| c.tracks == vec![7] && c.measurements.is_empty()));
        assert_rows_sum_to_one(&whole);
    }

    #[test]
    fn belief_propagation_close_to_exact() {
        let p = JpdaParams::new(0.9, 0.99, 0.05).unwrap();
        let exact = Jpda::new(p).unwrap();
        let approx =
            exact.clone().with_options(JpdaOptions { max_exact_states: 0, ..Default::default() });
        let (mut worst, mut sum, mut count) = (0.0_f64, 0.0, 0usize);
        for seed in 0..5 {
            let g = random_likelihoods(8, 9, 0.4, 100 + seed);
            let re = exact.solve_likelihoods(&g).unwrap();
            let ra = approx.solve_likelihoods(&g).unwrap();
            assert_rows_sum_to_one(&ra);
            for c in ra.clusters() {
                if !c.measurements.is_empty() {
                    assert!(matches!(
                        c.method,
                        JpdaMethod::BeliefPropagation { converged: true, .. }
                    ));
                }
            }
            for (a, b) in ra.beta_matrix().iter().zip(re.beta_matrix()) {
                worst = worst.max((a - b).abs());
                if *b > 0.0 {
                    sum += (a - b).abs();
                    count += 1;
                }
            }
        }
        let mean = sum / count as f64;
        // Heavily conflicting clusters (observed: max 0.042, mean 0.0093).
        assert!(worst < 0.05, "BP max abs error {worst}");
        assert!(mean < 0.015, "BP mean abs error {mean}");
    }

    #[test]
    fn belief_propagation_is_exact_on_trees() {
        // A path t0-m0, t0-m1, t1-m1, t1-m2, t2-m2, t2-m3 has no loops.
        let p = params();
        let g = CostMatrix::from_row_slice(
            3,
            4,
            &[0.05, 0.1, 0.0, 0.0, 0.0, 0.08, 0.02, 0.0, 0.0, 0.0, 0.15, 0.01],
        )
        .unwrap();
        let exact = Jpda::new(p).unwrap().solve_likelihoods(&g).unwrap();
        let bp = Jpda::new(p)
            .unwrap()
            .with_options(JpdaOptions { max_exact_states: 0, ..Default::default() })
            .solve_likelihoods(&g)
            .unwrap();
        assert!(matches!(
            bp.clusters()[0].method,
            JpdaMethod::BeliefPropagation { converged: true, .. }
        ));
        for (a, b) in bp.beta_matrix().iter().zip(exact.beta_matrix()) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
        for i in 0..3 {
            assert!((bp.beta_none(i).unwrap() - exact.beta_none(i).unwrap()).abs() < 1e-9);
        }
    }

    #[test]
    fn large_cluster_uses_fallback_without_blowing_up() {
        let p = params();
        let jpda = Jpda::new(p).unwrap();
        // 40 tracks x 40 measurements, all mutually gated: 2^40 states.
        let g = random_likelihoods(40, 40, 1.0, 5);
        let r = jpda.solve_likelihoods(&g).unwrap();
        assert_eq!(r.clusters().len(), 1);
        assert!(matches!(r.clusters()[0].method, JpdaMethod::BeliefPropagation { .. }));
        assert_rows_sum_to_one(&r);
        // Wide but shallow cluster stays exact: 200 tracks sharing 6 measurements.
        let g = random_likelihoods(200, 6, 1.0, 6);
        let r = jpda.solve_likelihoods(&g).unwrap();
        assert_eq!(r.clusters()[0].method, JpdaMethod::Exact);
        assert_rows_sum_to_one(&r);
    }

    #[test]
    fn extreme_ratios_fall_back_to_log_space() {
        // λ tiny: ln r ≈ 800; the scaled "none" weight underflows in
        // linear arithmetic; the log-space DP gives the symmetric answer.
        let p = JpdaParams::new(0.9, 0.99, 1e-300).unwrap();
        let jpda = Jpda::new(p).unwrap();
        let g = CostMatrix::from_row_slice(2, 1, &[1e50, 1e50]).unwrap();
        let r = jpda.solve_likelihoods(&g).unwrap();
        assert!((r.beta(0, 0).unwrap() - 0.5).abs() < 1e-12);
        assert!((r.beta(1, 0).unwrap() - 0.5).abs() < 1e-12);
        assert_rows_sum_to_one(&r);
        // Asymmetric: e^115 ratio between the two tracks -> all to track 1.
        let g = CostMatrix::from_row_slice(2, 1, &[1.0, 1e50]).unwrap();
        let r = jpda.solve_likelihoods(&g).unwrap();
        assert!(r.beta(1, 0).unwrap() > 1.0 - 1e-12);
    }

    #[test]
    fn mahalanobis_matches_likelihoods() {
        let gate = Gate::new(2, 0.99).unwrap();
        let p = JpdaParams::new(0.8, gate.probability(), 0.02).unwrap();
        let jpda = Jpda::new(p).unwrap();
        let d2 =
            CostMatrix::from_row_slice(2, 3, &[0.5, 3.0, 20.0, 4.0, f64::INFINITY, 1.0]).unwrap();
        let ln_det = [0.3, 1.1];
        let r = jpda.solve_mahalanobis(&d2, LnDetS::PerTrack(&ln_det), &gate).unwrap();
        let per_entry = CostMatrix::from_fn(2, 3, |i, _| ln_det[i]).unwrap();
        let r2 = jpda.solve_mahalanobis(&d2, LnDetS::PerEntry(&per_entry), &gate).unwrap();
        let g = CostMatrix::from_fn(2, 3, |i, j| {
            let d = d2[(i, j)];
            if gate.accepts(d) {
                (-0.5 * d).exp()
                    / (std::f64::consts::TAU * std::f64::consts::TAU * ln_det[i].exp()).sqrt()
            } else {
                0.0
            }
        })
        .unwrap();
        let r3 = jpda.solve_likelihoods(&g).unwrap();
        let ln_det_2pi: Vec<f64> =
            ln_det.iter().map(|l| l + 2.0 * std::f64::consts::TAU.ln()).collect();
        let r4 = jpda.solve_mahalanobis(&d2, LnDetS::PerTrack2Pi(&ln_det_2pi), &gate).unwrap();
        let per_entry_2pi = CostMatrix::from_fn(2, 3, |i, _| ln_det_2pi[i]).unwrap();
        let r5 = jpda.solve_mahalanobis(&d2, LnDetS::PerEntry2Pi(&per_entry_2pi), &gate).unwrap();
        for k in 0..6 {
            let a = r.beta_matrix()[k];
            assert!((a - r4.beta_matrix()[k]).abs() < 1e-14);
            assert!((a - r5.beta_matrix()[k]).abs() < 1e-14);
        }
        for k in 0..6 {
            let (a, b, c) = (r.beta_matrix()[k], r2.beta_matrix()[k], r3.beta_matrix()[k]);
            assert!((a - b).abs() < 1e-14 && (a - c).abs() < 1e-12, "{a} {b} {c}");
        }
        assert_eq!(r.beta(0, 2), Some(0.0));
    }

    #[test]
    fn invalid_inputs() {
        assert!(JpdaParams::new(0.0, 0.9, 1.0).is_err());
        assert!(JpdaParams::new(0.9, 1.1, 1.0).is_err());
        assert!(JpdaParams::new(f64::NAN, 0.9, 1.0).is_err());
        assert!(JpdaParams::new(0.9, 0.9, 0.0).is_err());
        assert!(JpdaParams::new(0.9, 0.9, f64::INFINITY).is_err());
        let bad =
            JpdaParams { detection_probability: 2.0, gate_probability: 0.5, clutter_density: 1.0 };
        assert!(Jpda::new(bad).is_err());
        let jpda = Jpda::new(params()).unwrap();
        let g = CostMatrix::from_row_slice(1, 2, &[0.1, -0.1]).unwrap();
        assert!(matches!(
            jpda.solve_likelihoods(&g),
            Err(Error::InvalidEntry { row: 0, col: 1, .. })
        ));
        let g = CostMatrix::from_row_slice(1, 1, &[f64::INFINITY]).unwrap();
        assert!(jpda.solve_likelihoods(&g).is_err());
        let gate = Gate::new(2, 0.99).unwrap();
        let d2 = CostMatrix::filled(2, 2, 1.0).unwrap();
        assert!(matches!(
            jpda.solve_mahalanobis(&d2, LnDetS::PerTrack(&[0.0]), &gate),
            Err(Error::ShapeMismatch { .. })
        ));
        assert!(jpda.solve_mahalanobis(&d2, LnDetS::PerTrack(&[0.0, f64::NAN]), &gate).is_err());
        let neg = CostMatrix::from_row_slice(1, 1, &[-1.0]).unwrap();
        assert!(matches!(
            jpda.solve_mahalanobis(&neg, LnDetS::PerTrack(&[0.0]), &gate),
            Err(Error::InvalidEntry { .. })
        ));
        let empty = jpda.solve_likelihoods(&CostMatrix::filled(0, 3, 0.0).unwrap()).unwrap();
        assert_eq!(empty.tracks(), 0);
        assert_eq!(empty.clutter_probability(2), Some(1.0));
        assert_eq!(empty.beta(0, 0), None);
    }
}
