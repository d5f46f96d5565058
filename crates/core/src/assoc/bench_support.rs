//! Deterministic random association problems for benchmarks and the
//! `infraloc bench` command.
//!
//! The generators use a tiny self-contained [`SplitMix64`] PRNG, so the same
//! `(size, seed)` gives bit-identical problems on every platform and every
//! version of the `rand` ecosystem, and the library needs no `rand`
//! dependency.

use super::CostMatrix;

/// SplitMix64 pseudo-random generator (Steele, Lea & Flood 2014).
///
/// Small, fast and good enough for generating test problems; **not** for
/// statistics-grade Monte-Carlo or anything security related.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::bench_support::SplitMix64;
/// let mut a = SplitMix64::new(7);
/// let mut b = SplitMix64::new(7);
/// assert_eq!(a.next_u64(), b.next_u64());
/// let u = a.next_f64();
/// assert!((0.0..1.0).contains(&u));
/// ```
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// Creates a generator from a seed (any value, including 0).
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform sample in `[0, 1)` with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal sample (Box–Muller).
    pub fn next_normal(&mut self) -> f64 {
        let u1 = 1.0 - self.next_f64(); // (0, 1]
        let u2 = self.next_f64();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// Dense random `n x m` cost matrix with light gating: each entry is uniform
/// in `[0, 40)`, and entries above 30 are replaced by `+∞` (gated out), so
/// about 75 % of the pairs are feasible with costs in `[0, 30)`.
///
/// With `unassigned_cost = 15` every feasible pair is eligible for
/// [`crate::assoc::gnn_assign`], which makes this a hard, dense instance.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::bench_support::random_cost_matrix;
/// let c = random_cost_matrix(100, 80, 42);
/// assert_eq!(c.shape(), (100, 80));
/// assert_eq!(c, random_cost_matrix(100, 80, 42));
/// let frac = c.feasible_count() as f64 / 8000.0;
/// assert!((frac - 0.75).abs() < 0.05);
/// ```
pub fn random_cost_matrix(n: usize, m: usize, seed: u64) -> CostMatrix {
    let mut rng = SplitMix64::new(seed);
    let data = (0..n.saturating_mul(m))
        .map(|_| {
            let v = 40.0 * rng.next_f64();
            if v > 30.0 { f64::INFINITY } else { v }
        })
        .collect();
    // Entries are finite or +inf and the length is n*m by construction.
    CostMatrix { rows: n, cols: m, data }
}

/// Sparse, geometrically realistic problem: `n` tracks uniformly spread in a
/// 2-D square (about one track per 100 m²), `m` measurements of which the
/// first `min(n, m)` are noisy detections (σ = 1 m per axis) of the tracks and
/// the rest uniform clutter. Entries are squared Mahalanobis distances with
/// innovation covariance `2 I` m², gated at the 99 % chi-square gate
/// (`d² ≤ 9.21`), everything else `+∞`. Each track sees ~1–2 gated
/// measurements, so clusters are small.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::bench_support::random_scene;
/// let c = random_scene(200, 220, 1);
/// assert_eq!(c.shape(), (200, 220));
/// assert!(c.feasible_count() < 200 * 5);
/// ```
pub fn random_scene(n: usize, m: usize, seed: u64) -> CostMatrix {
    const GATE: f64 = 9.210_340_371_976_18;
    let mut rng = SplitMix64::new(seed ^ 0x5CE7_E5CE_7E5C_E7E5);
    let side = 10.0 * (n.max(1) as f64).sqrt();
    let tracks: Vec<(f64, f64)> =
        (0..n).map(|_| (side * rng.next_f64(), side * rng.next_f64())).collect();
    let meas: Vec<(f64, f64)> = (0..m)
        .map(|j| {
            if j < n {
                let (x, y) = tracks[j];
                (x + rng.next_normal(), y + rng.next_normal())
            } else {
                (side * rng.next_f64(), side * rng.next_f64())
            }
        })
        .collect();
    let mut data = Vec::with_capacity(n * m);
    for t in &tracks {
        for z in &meas {
            let (dx, dy) = (t.0 - z.0, t.1 - z.1);
            let d2 = (dx * dx + dy * dy) / 2.0;
            data.push(if d2 <= GATE { d2 } else { f64::INFINITY });
        }
    }
    CostMatrix { rows: n, cols: m, data }
}
