//! The cluster solvers of [`super::Jpda`]: union-find clustering, the exact forward-backward
//! dynamic program (linear and log-space semirings) and loopy belief propagation.

use super::*;

/// A gated pair with its log likelihood ratio.
#[derive(Debug, Clone, Copy)]
pub(super) struct Edge {
    pub(super) t: usize,
    pub(super) m: usize,
    pub(super) l: f64,
}

/// Marginals of one cluster: per edge (same order as the edge list) and per
/// local track.
pub(super) struct ClusterSolution {
    pub(super) edge: Vec<f64>,
    pub(super) none: Vec<f64>,
}

pub(super) struct UnionFind {
    parent: Vec<usize>,
    rank: Vec<u8>,
}

impl UnionFind {
    pub(super) fn new(n: usize) -> Self {
        Self { parent: (0..n).collect(), rank: vec![0; n] }
    }

    pub(super) fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] != x {
            self.parent[x] = self.parent[self.parent[x]];
            x = self.parent[x];
        }
        x
    }

    pub(super) fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        match self.rank[ra].cmp(&self.rank[rb]) {
            std::cmp::Ordering::Less => self.parent[ra] = rb,
            std::cmp::Ordering::Greater => self.parent[rb] = ra,
            std::cmp::Ordering::Equal => {
                self.parent[rb] = ra;
                self.rank[ra] += 1;
            }
        }
    }
}

pub(super) fn exact_fits(nt: usize, nm: usize, max_states: usize) -> bool {
    let (p, q) = if nt >= nm { (nt, nm) } else { (nm, nt) };
    q <= 30 && (1usize << q).checked_mul(p).is_some_and(|s| s <= max_states)
}

// ---------------------------------------------------------------------------
// Exact forward–backward over bitmask states.

/// Arithmetic used by the exact dynamic program: scaled linear, or log.
pub(super) trait Semiring {
    const ZERO: f64;
    const ONE: f64;
    /// Lifts a log weight.
    fn lift(ln: f64) -> f64;
    fn add(a: f64, b: f64) -> f64;
    fn mul(a: f64, b: f64) -> f64;
    /// Rescales so that the maximum is `ONE`; `false` if degenerate.
    fn normalize(v: &mut [f64]) -> bool;
    /// `a / total` as a probability; `None` if degenerate.
    fn ratio(a: f64, total: f64) -> Option<f64>;
}

pub(super) struct Linear;
pub(super) struct LogSpace;

impl Semiring for Linear {
    const ZERO: f64 = 0.0;
    const ONE: f64 = 1.0;
    fn lift(ln: f64) -> f64 {
        ln.exp()
    }
    fn add(a: f64, b: f64) -> f64 {
        a + b
    }
    fn mul(a: f64, b: f64) -> f64 {
        a * b
    }
    fn normalize(v: &mut [f64]) -> bool {
        let mx = v.iter().copied().fold(0.0, f64::max);
        if !(mx > 0.0 && mx.is_finite()) {
            return false;
        }
        let inv = 1.0 / mx;
        v.iter_mut().for_each(|x| *x *= inv);
        true
    }
    fn ratio(a: f64, total: f64) -> Option<f64> {
        (total > 0.0 && total.is_finite()).then(|| a / total)
    }
}

impl Semiring for LogSpace {
    const ZERO: f64 = f64::NEG_INFINITY;
    const ONE: f64 = 0.0;
    fn lift(ln: f64) -> f64 {
        ln
    }
    fn add(a: f64, b: f64) -> f64 {
        if a == f64::NEG_INFINITY {
            return b;
        }
        if b == f64::NEG_INFINITY {
            return a;
        }
        let (hi, lo) = if a > b { (a, b) } else { (b, a) };
        hi + (lo - hi).exp().ln_1p()
    }
    fn mul(a: f64, b: f64) -> f64 {
        a + b
    }
    fn normalize(v: &mut [f64]) -> bool {
        let mx = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !mx.is_finite() {
            return false;
        }
        v.iter_mut().for_each(|x| *x -= mx);
        true
    }
    fn ratio(a: f64, total: f64) -> Option<f64> {
        total.is_finite().then(|| (a - total).exp())
    }
}

pub(super) fn exact_cluster(nt: usize, nm: usize, edges: &[Edge]) -> ClusterSolution {
    exact_dp::<Linear>(nt, nm, edges)
        .or_else(|| exact_dp::<LogSpace>(nt, nm, edges))
        .unwrap_or_else(|| {
            // Unreachable in practice (the all-undetected event always has a
            // finite log weight); fall back to "nothing detected".
            ClusterSolution { edge: vec![0.0; edges.len()], none: vec![1.0; nt] }
        })
}

/// Exact marginals. The "outer" side (iterated) is the larger one, the
/// "bit" side (bitmask of used items) the smaller one.
pub(super) fn exact_dp<S: Semiring>(
    nt: usize,
    nm: usize,
    edges: &[Edge],
) -> Option<ClusterSolution> {
    let outer_is_tracks = nt >= nm;
    let (p, q) = if outer_is_tracks { (nt, nm) } else { (nm, nt) };
    let states = 1usize << q;

    // Adjacency of outer items: (bit, scaled weight, edge index); plus the
    // scaled weight of the outer item's "none" option.
    let mut adj: Vec<Vec<(usize, f64, usize)>> = vec![Vec::new(); p];
    let mut smax = vec![0.0_f64; p];
    for (k, e) in edges.iter().enumerate() {
        let (a, b) = if outer_is_tracks { (e.t, e.m) } else { (e.m, e.t) };
        adj[a].push((b, e.l, k));
        smax[a] = smax[a].max(e.l);
    }
    let mut w_none = vec![0.0; p];
    for a in 0..p {
        w_none[a] = S::lift(-smax[a]);
        for x in &mut adj[a] {
            x.1 = S::lift(x.1 - smax[a]);
        }
    }

    // Backward tables B_{a+1} for a = 0..p, stored as back[a * states ..].
    let mut back = vec![S::ZERO; p * states];
    back[(p - 1) * states..].fill(S::ONE);
    for a in (1..p).rev() {
        let (lower, upper) = back.split_at_mut(a * states);
        let next = &upper[..states];
        let cur = &mut lower[(a - 1) * states..];
        for s in 0..states {
            let mut acc = S::mul(w_none[a], next[s]);
            for &(b, w, _) in &adj[a] {
                if s & (1 << b) == 0 {
                    acc = S::add(acc, S::mul(w, next[s | (1 << b)]));
                }
            }
            cur[s] = acc;
        }
        if !S::normalize(cur) {
            return None;
        }
    }

    // Forward sweep with marginals.
    let mut edge_p = vec![0.0; edges.len()];
    let mut outer_none = vec![0.0; p];
    let mut fwd = vec![S::ZERO; states];
    fwd[0] = S::ONE;
    let mut next = vec![S::ZERO; states];
    let mut acc = Vec::new();
    for a in 0..p {
        let b_next = &back[a * states..(a + 1) * states];
        acc.clear();
        acc.resize(adj[a].len(), S::ZERO);
        let mut acc_none = S::ZERO;
        next.fill(S::ZERO);
        for s in 0..states {
            let f = fwd[s];
            if f == S::ZERO {
                continue;
            }
            acc_none = S::add(acc_none, S::mul(f, b_next[s]));
            next[s] = S::add(next[s], S::mul(f, w_none[a]));
            for (k, &(b, w, _)) in adj[a].iter().enumerate() {
                let bit = 1 << b;
                if s & bit == 0 {
                    acc[k] = S::add(acc[k], S::mul(f, b_next[s | bit]));
                    next[s | bit] = S::add(next[s | bit], S::mul(f, w));
                }
            }
        }
        acc_none = S::mul(acc_none, w_none[a]);
        let mut total = acc_none;
        for (k, &(_, w, _)) in adj[a].iter().enumerate() {
            acc[k] = S::mul(acc[k], w);
            total = S::add(total, acc[k]);
        }
        outer_none[a] = S::ratio(acc_none, total)?;
        for (k, &(_, _, e)) in adj[a].iter().enumerate() {
            edge_p[e] = S::ratio(acc[k], total)?;
        }
        if !S::normalize(&mut next) {
            return None;
        }
        std::mem::swap(&mut fwd, &mut next);
    }

    let none = if outer_is_tracks {
        outer_none
    } else {
        // Tracks are the bits: P(track b unused) from the final forward table.
        let mut total = S::ZERO;
        let mut unused = vec![S::ZERO; q];
        for (s, &f) in fwd.iter().enumerate() {
            total = S::add(total, f);
            for (b, u) in unused.iter_mut().enumerate() {
                if s & (1 << b) == 0 {
                    *u = S::add(*u, f);
                }
            }
        }
        let mut none = Vec::with_capacity(q);
        for u in unused {
            none.push(S::ratio(u, total)?);
        }
        none
    };
    Some(ClusterSolution { edge: edge_p, none })
}

// ---------------------------------------------------------------------------
// Loopy belief propagation (Williams & Lau 2014).

/// Log ratios are clamped to ±`BP_CLAMP` so that scaled weights stay
/// representable; this only matters for absurd likelihood ratios.
pub(super) const BP_CLAMP: f64 = 300.0;

pub(super) fn bp_cluster(
    nt: usize,
    nm: usize,
    edges: &[Edge],
    opts: &JpdaOptions,
) -> (ClusterSolution, usize, bool) {
    let ne = edges.len();
    // Edges are sorted by track: track CSR over edge indices.
    let mut t_start = vec![0usize; nt + 1];
    for e in edges {
        t_start[e.t + 1] += 1;
    }
    for t in 0..nt {
        t_start[t + 1] += t_start[t];
    }
    // Measurement CSR of edge indices.
    let mut m_start = vec![0usize; nm + 1];
    for e in edges {
        m_start[e.m + 1] += 1;
    }
    for j in 0..nm {
        m_start[j + 1] += m_start[j];
    }
    let mut m_edges = vec![0usize; ne];
    let mut fill = m_start.clone();
    for (k, e) in edges.iter().enumerate() {
        m_edges[fill[e.m]] = k;
        fill[e.m] += 1;
    }

    // Per-track scaled weights: ψ_i0 = exp(−s_i), ψ_ij = exp(L_ij − s_i).
    let mut psi = vec![0.0; ne];
    let mut psi0 = vec![0.0; nt];
    for t in 0..nt {
        let range = t_start[t]..t_start[t + 1];
        let s =
            edges[range.clone()].iter().map(|e| e.l.clamp(-BP_CLAMP, BP_CLAMP)).fold(0.0, f64::max);
        psi0[t] = (-s).exp();
        for k in range {
            psi[k] = (edges[k].l.clamp(-BP_CLAMP, BP_CLAMP) - s).exp();
        }
    }

    let mut nu = vec![1.0; ne];
    let mut mu = vec![0.0; ne];
    let mut excl = vec![0.0; ne];
    let mut iterations = 0;
    let mut converged = false;
    while iterations < opts.bp_max_iterations {
        iterations += 1;
        // Track → measurement: μ_ij = ψ_ij / (ψ_i0 + Σ_{j'≠j} ψ_ij' ν_j'i).
        for t in 0..nt {
            let (lo, hi) = (t_start[t], t_start[t + 1]);
            let mut run = psi0[t];
            for k in lo..hi {
                excl[k] = run;
                run += psi[k] * nu[k];
            }
            let mut suffix = 0.0;
            for k in (lo..hi).rev() {
                let d = (excl[k] + suffix).max(f64::MIN_POSITIVE);
                mu[k] = psi[k] / d;
                suffix += psi[k] * nu[k];
            }
        }
        // Measurement → track: ν_ji = 1 / (1 + Σ_{i'≠i} μ_i'j).
        let mut delta = 0.0_f64;
        for j in 0..nm {
            let ids = &m_edges[m_start[j]..m_start[j + 1]];
            let mut run = 1.0;
            for &k in ids {
                excl[k] = run;
                run += mu[k];
            }
            let mut suffix = 0.0;
            for &k in ids.iter().rev() {
                let new = 1.0 / (excl[k] + suffix);
                delta = delta.max((new - nu[k]).abs());
                nu[k] = new;
                suffix += mu[k];
            }
        }
        if delta < opts.bp_tolerance {
            converged = true;
            break;
        }
    }

    // Beliefs.
    let mut edge_p = vec![0.0; ne];
    let mut none = vec![0.0; nt];
    for t in 0..nt {
        let range = t_start[t]..t_start[t + 1];
        let total: f64 = psi0[t] + range.clone().map(|k| psi[k] * nu[k]).sum::<f64>();
        let total = total.max(f64::MIN_POSITIVE);
        none[t] = psi0[t] / total;
        for k in range {
            edge_p[k] = psi[k] * nu[k] / total;
        }
    }
    (ClusterSolution { edge: edge_p, none }, iterations, converged)
}
