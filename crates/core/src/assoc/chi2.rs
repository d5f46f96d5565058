//! Chi-square distribution: CDF, survival function, quantile, validation
//! gates and NEES consistency bands.
//!
//! The squared Mahalanobis distance `d² = νᵀ S⁻¹ ν` of a correctly modelled
//! `n`-dimensional Gaussian innovation `ν ~ N(0, S)` is chi-square
//! distributed with `n` degrees of freedom. Gating therefore accepts a
//! measurement when `d² ≤ γ` with `γ = chi2_quantile(P_G, n)`, and filter
//! consistency tests compare (averaged) NEES/NIS values against chi-square
//! quantiles.
//!
//! Implementation: the chi-square CDF with `k` degrees of freedom is the
//! regularized lower incomplete gamma function `P(k/2, x/2)`. It is evaluated
//! with the power series for `x < a + 1` and the Lentz continued fraction for
//! the complement otherwise (Numerical Recipes §6.2), with the common
//! prefactor `xᵃ e⁻ˣ / Γ(a)` computed in a cancellation-free form
//! (`a·(ln(1+t) − t)` with `t = (x − a)/a` plus the Stirling series) so that
//! the routines stay accurate for very large degrees of freedom (tested up to
//! 10⁶). The quantile starts from the Wilson–Hilferty approximation (or a
//! lower-tail power law) and is refined with a bracketed Halley iteration.
//! Checked against a 40-digit reference for dof 1…10⁵ and probabilities
//! 1e-10…1−1e-10: the quantile's relative error is below 2e-15.

use crate::error::Error;

/// `ln(2π)/2`.
const HALF_LN_2PI: f64 = 0.918_938_533_204_672_8;

/// Natural log of the gamma function for `x >= 0.5` (Lanczos, g = 7, n = 9;
/// relative error ~1e-15).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const COEF: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let x = x - 1.0;
    let mut acc = COEF[0];
    for (i, c) in COEF.iter().enumerate().skip(1) {
        acc += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    HALF_LN_2PI + (x + 0.5) * t.ln() - t + acc.ln()
}

/// `ln Γ(a) − [(a − ½) ln a − a + ½ ln 2π]` (Stirling series), valid for `a >= 10`.
fn stirling_correction(a: f64) -> f64 {
    let r = 1.0 / a;
    let r2 = r * r;
    r * (1.0 / 12.0 - r2 * (1.0 / 360.0 - r2 * (1.0 / 1260.0 - r2 * (1.0 / 1680.0 - r2 / 1188.0))))
}

/// `ln( xᵃ e⁻ˣ / Γ(a) )` for `a > 0`, `x > 0`, computed without catastrophic
/// cancellation for large `a`.
fn ln_gamma_prefactor(a: f64, x: f64) -> f64 {
    if a < 10.0 {
        a * x.ln() - x - ln_gamma(a)
    } else {
        let t = (x - a) / a;
        a * (t.ln_1p() - t) - stirling_correction(a) + 0.5 * (a / (2.0 * std::f64::consts::PI)).ln()
    }
}

/// Regularized incomplete gamma functions `(P(a, x), Q(a, x), xᵃe⁻ˣ/Γ(a))`
/// for `a > 0`, `x >= 0` (finite).
fn gamma_pq(a: f64, x: f64) -> (f64, f64, f64) {
    if x <= 0.0 {
        return (0.0, 1.0, 0.0);
    }
    let pre = ln_gamma_prefactor(a, x).exp();
    // Iteration cap: both expansions need O(sqrt(a)) terms near x ≈ a.
    let max_iter = 1_000 + 50 * (a.sqrt() as usize);
    if x < a + 1.0 {
        // Series: P = pre/a * Σ xⁿ / ((a+1)…(a+n)).
        let mut ap = a;
        let mut term = 1.0 / a;
        let mut sum = term;
        for _ in 0..max_iter {
            ap += 1.0;
            term *= x / ap;
            sum += term;
            if term.abs() < sum.abs() * 1e-17 {
                break;
            }
        }
        let p = (sum * pre).min(1.0);
        (p, 1.0 - p, pre)
    } else {
        // Continued fraction for Q (modified Lentz).
        const TINY: f64 = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / TINY;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..=max_iter {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < TINY {
                d = TINY;
            }
            c = b + an / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-16 {
                break;
            }
        }
        let q = (h * pre).clamp(0.0, 1.0);
        (1.0 - q, q, pre)
    }
}

fn check_dof(dof: usize) -> Result<f64, Error> {
    if dof == 0 { Err(Error::InvalidDof(dof)) } else { Ok(dof as f64) }
}

fn check_open_probability(name: &'static str, p: f64) -> Result<(), Error> {
    if p > 0.0 && p < 1.0 {
        Ok(())
    } else {
        Err(Error::InvalidProbability { name, value: p, expected: "strictly between 0 and 1" })
    }
}

fn check_x(x: f64) -> Result<(), Error> {
    if x.is_nan() {
        Err(Error::InvalidParameter { name: "x", value: x, expected: "not NaN" })
    } else {
        Ok(())
    }
}

/// `(CDF, SF)` of `χ²(dof)` at `x`: the checks and the `x = +∞` limit shared by [`chi2_cdf`]
/// and [`chi2_sf`].
fn chi2_cdf_sf(x: f64, dof: usize) -> Result<(f64, f64), Error> {
    let k = check_dof(dof)?;
    check_x(x)?;
    if x == f64::INFINITY {
        return Ok((1.0, 0.0));
    }
    let (p, q, _) = gamma_pq(0.5 * k, 0.5 * x);
    Ok((p, q))
}

/// Chi-square cumulative distribution function `P[X ≤ x]` for `X ~ χ²(dof)`.
///
/// `x ≤ 0` gives 0 and `x = +∞` gives 1.
///
/// # Errors
/// [`Error::InvalidDof`] if `dof == 0`, [`Error::InvalidParameter`]
/// if `x` is NaN.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::chi2_cdf;
/// // 95 % of a 1-D chi-square lies below 3.841458821.
/// let p = chi2_cdf(3.841_458_821, 1)?;
/// assert!((p - 0.95).abs() < 1e-9);
/// # Ok::<(), infraloc_core::Error>(())
/// ```
pub fn chi2_cdf(x: f64, dof: usize) -> Result<f64, Error> {
    chi2_cdf_sf(x, dof).map(|(cdf, _)| cdf)
}

/// Chi-square survival function `P[X > x] = 1 − CDF(x)` for `X ~ χ²(dof)`,
/// computed directly (accurate far in the upper tail, e.g. for p-values).
///
/// # Errors
/// [`Error::InvalidDof`] if `dof == 0`, [`Error::InvalidParameter`]
/// if `x` is NaN.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::chi2_sf;
/// // p-value of a 2-D innovation with d² = 9.21034037: 1 %.
/// let p = chi2_sf(9.210_340_372, 2)?;
/// assert!((p - 0.01).abs() < 1e-10);
/// # Ok::<(), infraloc_core::Error>(())
/// ```
pub fn chi2_sf(x: f64, dof: usize) -> Result<f64, Error> {
    chi2_cdf_sf(x, dof).map(|(_, sf)| sf)
}

/// Standard normal quantile (Acklam's rational approximation, relative error
/// ~1.2e-9). Only used as a starting point.
fn normal_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const P_LOW: f64 = 0.024_25;
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < P_LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p <= 1.0 - P_LOW {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    }
}

/// Quantile (inverse CDF) of the chi-square distribution: the `x` with
/// `P[X ≤ x] = prob` for `X ~ χ²(dof)`.
///
/// Works for any `dof ≥ 1` (tested up to 10⁶) and any `prob` in the open
/// interval `(0, 1)`; the relative error is ~1e-15 (verified against a
/// high-precision reference for dof 1…10⁵, probabilities 1e-10…1−1e-10).
/// For `prob > 0.5` the iteration works on the survival function, so upper
/// quantiles such as `prob = 1 − 1e-12` stay accurate.
///
/// # Errors
/// [`Error::InvalidDof`] if `dof == 0`,
/// [`Error::InvalidProbability`] if `prob` is NaN or not in `(0, 1)`.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::chi2_quantile;
/// // The classic 99 % gate for a 2-D position measurement.
/// let gamma = chi2_quantile(0.99, 2)?;
/// assert!((gamma - 9.210_340_372).abs() < 1e-8);
/// # Ok::<(), infraloc_core::Error>(())
/// ```
pub fn chi2_quantile(prob: f64, dof: usize) -> Result<f64, Error> {
    let k = check_dof(dof)?;
    check_open_probability("prob", prob)?;
    let a = 0.5 * k;
    let lower = prob <= 0.5;
    // Target on the better-conditioned side.
    let target = if lower { prob } else { 1.0 - prob };

    // Starting point (in x = q/2 units).
    let mut x = {
        let h = 2.0 / (9.0 * k);
        let z = normal_quantile(prob);
        let wh = 1.0 - h + z * h.sqrt();
        let q_wh = k * wh * wh * wh;
        // Lower-tail power law P(a, x) ≈ xᵃ / Γ(a + 1).
        let x_low = ((prob.ln() + ln_gamma_or_stirling(a + 1.0)) / a).exp();
        if lower && x_low < 1e-200 {
            // Far lower tail: the power law is exact to f64 precision (its
            // relative error is O(x)); also covers underflow to 0.
            return Ok(2.0 * x_low);
        }
        if q_wh > 0.0 && (wh > 0.3 || !lower) { 0.5 * q_wh } else { x_low }
    };
    if !(x > 0.0 && x.is_finite()) {
        x = a.max(1.0);
    }

    // Bracketed Halley iteration on f(x) = P(a, x) − prob (computed on the
    // tail that is numerically favourable).
    let mut lo = 0.0_f64;
    let mut hi = f64::INFINITY;
    for _ in 0..300 {
        let (p, q, pre) = gamma_pq(a, x);
        let err = if lower { p - target } else { target - q };
        if err == 0.0 {
            break;
        }
        if err < 0.0 {
            lo = lo.max(x);
        } else {
            hi = hi.min(x);
        }
        let dens = pre / x; // dP/dx
        let mut next = f64::NAN;
        if dens > 0.0 && dens.is_finite() {
            let t = err / dens;
            let u = (t * ((a - 1.0) / x - 1.0)).clamp(-1.0, 1.0);
            next = x - t / (1.0 - 0.5 * u);
        }
        if !(next > lo && next < hi) {
            next = if hi.is_finite() { 0.5 * (lo + hi) } else { 2.0 * x.max(lo) };
        }
        let done = (next - x).abs() <= 4.0 * f64::EPSILON * next.abs();
        x = next;
        if done || hi - lo <= 4.0 * f64::EPSILON * lo {
            break;
        }
    }
    Ok(2.0 * x)
}

/// `ln Γ(a)` for `a ≥ 0.5`, via Lanczos below 10 and Stirling above.
fn ln_gamma_or_stirling(a: f64) -> f64 {
    if a < 10.0 {
        ln_gamma(a)
    } else {
        (a - 0.5) * a.ln() - a + HALF_LN_2PI + stirling_correction(a)
    }
}

/// Two-sided probability band for the **mean** of `k` independent NEES (or
/// NIS) values of dimension `n`.
///
/// If the filter is consistent, `k · mean` is chi-square with `n·k` degrees
/// of freedom, so the band is
/// `(chi2_quantile((1−p)/2, n·k) / k, chi2_quantile((1+p)/2, n·k) / k)`.
/// With `prob = 0.95` this is the usual 95 % acceptance interval of
/// Bar-Shalom's normalized-error tests (Monte-Carlo runs or time averages).
///
/// # Errors
/// [`Error::InvalidDof`] if `n == 0`, `k == 0` or `n·k` overflows;
/// [`Error::InvalidProbability`] if `prob` is not in `(0, 1)`.
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::nees_mean_band;
/// // 50 Monte-Carlo runs of a 2-D state: the average NEES should lie in
/// // roughly [1.484, 2.591] with 95 % probability.
/// let (lo, hi) = nees_mean_band(2, 50, 0.95)?;
/// assert!((lo - 1.484_439).abs() < 1e-6 && (hi - 2.591_224).abs() < 1e-6);
/// # Ok::<(), infraloc_core::Error>(())
/// ```
pub fn nees_mean_band(n: usize, k: usize, prob: f64) -> Result<(f64, f64), Error> {
    check_open_probability("prob", prob)?;
    if n == 0 || k == 0 {
        return Err(Error::InvalidDof(0));
    }
    let dof = n.checked_mul(k).ok_or(Error::InvalidDof(usize::MAX))?;
    let kf = k as f64;
    let lo = chi2_quantile(0.5 * (1.0 - prob), dof)? / kf;
    let hi = chi2_quantile(0.5 * (1.0 + prob), dof)? / kf;
    Ok((lo, hi))
}

/// A chi-square validation gate: accepts a squared Mahalanobis distance
/// `d²` when `d² ≤ threshold`, where `threshold` is the `probability`
/// quantile of `χ²(dof)`.
///
/// `dof` is the measurement dimension and `probability` the gate probability
/// `P_G` (the probability that a correct, target-originated measurement falls
/// inside the gate).
///
/// # Example
/// ```rust
/// use infraloc_core::assoc::Gate;
/// let gate = Gate::new(2, 0.99)?;
/// assert!((gate.threshold() - 9.210_340_372).abs() < 1e-8);
/// assert!(gate.accepts(3.0));
/// assert!(!gate.accepts(12.0));
/// assert!(!gate.accepts(f64::INFINITY));
/// # Ok::<(), infraloc_core::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Gate {
    dof: usize,
    probability: f64,
    threshold: f64,
}

impl Gate {
    /// Builds the gate of dimension `dof` with gate probability `prob`
    /// (threshold `γ = chi2_quantile(prob, dof)`).
    ///
    /// # Errors
    /// [`Error::InvalidDof`] if `dof == 0`,
    /// [`Error::InvalidProbability`] if `prob` is not in `(0, 1)`.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::Gate;
    /// let gate = Gate::new(3, 0.95)?;
    /// assert!((gate.threshold() - 7.814_727_903).abs() < 1e-8);
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn new(dof: usize, prob: f64) -> Result<Self, Error> {
        let threshold = chi2_quantile(prob, dof)?;
        Ok(Self { dof, probability: prob, threshold })
    }

    /// Builds a gate from an explicit threshold `γ > 0`; the gate
    /// probability is then `chi2_cdf(γ, dof)`.
    ///
    /// # Errors
    /// [`Error::InvalidDof`] if `dof == 0`,
    /// [`Error::InvalidParameter`] if `threshold` is not finite and
    /// positive.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::Gate;
    /// let gate = Gate::with_threshold(1, 3.841_458_821)?;
    /// assert!((gate.probability() - 0.95).abs() < 1e-9);
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn with_threshold(dof: usize, threshold: f64) -> Result<Self, Error> {
        if !(threshold > 0.0 && threshold.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "threshold",
                value: threshold,
                expected: "finite and > 0",
            });
        }
        let probability = chi2_cdf(threshold, dof)?;
        Ok(Self { dof, probability, threshold })
    }

    /// Degrees of freedom (measurement dimension).
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Gate probability `P_G`.
    pub fn probability(&self) -> f64 {
        self.probability
    }

    /// Threshold `γ` on the squared Mahalanobis distance (dimensionless).
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// `true` if `d2 ≤ threshold`. NaN and `+∞` are never accepted.
    pub fn accepts(&self, d2: f64) -> bool {
        d2 <= self.threshold
    }

    /// Volume of the gate ellipsoid `{z : (z−ẑ)ᵀ S⁻¹ (z−ẑ) ≤ γ}` in
    /// measurement units to the power `dof`:
    /// `V = c_n γ^{n/2} √det S` with `c_n = π^{n/2} / Γ(n/2 + 1)`.
    ///
    /// Useful for the non-parametric clutter density `λ = m / V` of PDA/JPDA.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if `det_s` is NaN, negative or
    /// infinite.
    ///
    /// # Example
    /// ```rust
    /// use infraloc_core::assoc::Gate;
    /// let gate = Gate::with_threshold(2, 4.0)?;
    /// // Unit covariance, γ = 4: a disc of radius 2.
    /// let v = gate.volume(1.0)?;
    /// assert!((v - std::f64::consts::PI * 4.0).abs() < 1e-12);
    /// # Ok::<(), infraloc_core::Error>(())
    /// ```
    pub fn volume(&self, det_s: f64) -> Result<f64, Error> {
        if !(det_s >= 0.0 && det_s.is_finite()) {
            return Err(Error::InvalidParameter {
                name: "det_s",
                value: det_s,
                expected: "finite and >= 0",
            });
        }
        let half_n = 0.5 * self.dof as f64;
        let ln_cn = half_n * std::f64::consts::PI.ln() - ln_gamma_or_stirling(half_n + 1.0);
        Ok((ln_cn + half_n * self.threshold.ln()).exp() * det_s.sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn quantile_table_values() {
        let cases = [
            (0.99, 2, 9.210_340_371_976_18),
            (0.95, 1, 3.841_458_820_694_124),
            (0.99, 4, 13.276_704_135_987_62),
            (0.999, 6, 22.457_744_484_825_32),
            (0.95, 3, 7.814_727_903_251_178),
            (0.95, 2, 5.991_464_547_107_979),
            (0.05, 1, 0.003_932_140_000_019_523),
            (0.5, 1, 0.454_936_423_119_572_7),
            (0.9, 5, 9.236_356_899_781_123),
            (0.01, 6, 0.872_090_330_156_586_3),
            (0.975, 100, 129.561_197_185_836_6),
            (0.025, 100, 74.221_927_474_923_73),
        ];
        for (p, k, expected) in cases {
            let q = chi2_quantile(p, k).unwrap();
            assert!(rel(q, expected) < 1e-9, "p={p} k={k}: {q} vs {expected}");
        }
    }

    #[test]
    fn cdf_known_values() {
        // dof 2: CDF = 1 - exp(-x/2).
        for x in [1e-6, 0.1, 1.0, 5.0, 20.0, 80.0] {
            assert!(rel(chi2_cdf(x, 2).unwrap(), -(-x / 2.0_f64).exp_m1()) < 1e-13);
            assert!(rel(chi2_sf(x, 2).unwrap(), (-x / 2.0_f64).exp()) < 1e-13);
        }
        assert_eq!(chi2_cdf(0.0, 3).unwrap(), 0.0);
        assert_eq!(chi2_cdf(-1.0, 3).unwrap(), 0.0);
        assert_eq!(chi2_cdf(f64::INFINITY, 3).unwrap(), 1.0);
        assert_eq!(chi2_sf(f64::INFINITY, 3).unwrap(), 0.0);
    }

    #[test]
    fn quantile_roundtrip_many_dof() {
        let probs = [1e-12, 1e-6, 0.001, 0.025, 0.2, 0.5, 0.8, 0.975, 0.999, 1.0 - 1e-9];
        for k in [1, 2, 3, 4, 5, 6, 7, 10, 19, 20, 21, 50, 333, 1000, 12_345, 100_000, 1_000_000] {
            let mut prev = 0.0;
            for &p in &probs {
                let q = chi2_quantile(p, k).unwrap();
                assert!(q > prev, "monotone k={k} p={p}");
                prev = q;
                let back = if p <= 0.5 {
                    chi2_cdf(q, k).unwrap() / p
                } else {
                    chi2_sf(q, k).unwrap() / (1.0 - p)
                };
                assert!((back - 1.0).abs() < 1e-9, "k={k} p={p} q={q} back={back}");
            }
        }
    }

    #[test]
    fn extreme_lower_tail() {
        for k in 1..=6 {
            let q = chi2_quantile(1e-300, k).unwrap();
            assert!(q >= 0.0 && q.is_finite());
        }
        // Representable case: dof 2, CDF = 1 - exp(-x/2) ≈ x/2.
        // (Relative error here is ~|ln x|·ε from the exp/ln prefactor.)
        let q = chi2_quantile(1e-250, 2).unwrap();
        assert!(rel(q, 2e-250) < 1e-12, "{q:e}");
        let q = chi2_quantile(1e-150, 2).unwrap();
        assert!(rel(q, 2e-150) < 1e-12, "{q:e}");
    }

    #[test]
    fn large_dof_matches_normal_limit() {
        // For k = 1e5 the distribution is nearly N(k, 2k); the 97.5 % point
        // is about k + 1.96 sqrt(2k) (plus a small skewness correction).
        let k = 100_000usize;
        let q = chi2_quantile(0.975, k).unwrap();
        let approx = k as f64
            + 1.959_964 * (2.0 * k as f64).sqrt()
            + 2.0 / 3.0 * (1.959_964_f64.powi(2) - 1.0);
        assert!((q - approx).abs() < 0.05, "{q} vs {approx}");
    }

    #[test]
    fn nees_band_values() {
        let (lo, hi) = nees_mean_band(2, 50, 0.95).unwrap();
        assert!(rel(lo * 50.0, 74.221_927_474_923_73) < 1e-9);
        assert!(rel(hi * 50.0, 129.561_197_185_836_6) < 1e-9);
        let (lo, hi) = nees_mean_band(4, 25_000, 0.95).unwrap();
        assert!(lo < 4.0 && hi > 4.0 && hi - lo < 0.1);
        assert!(nees_mean_band(0, 3, 0.95).is_err());
        assert!(nees_mean_band(2, 0, 0.95).is_err());
    }

    #[test]
    fn invalid_inputs() {
        assert!(matches!(chi2_quantile(0.5, 0), Err(Error::InvalidDof(0))));
        for p in [0.0, 1.0, -0.1, 1.5, f64::NAN] {
            assert!(matches!(chi2_quantile(p, 2), Err(Error::InvalidProbability { .. })));
        }
        assert!(chi2_cdf(f64::NAN, 2).is_err());
        assert!(Gate::with_threshold(2, f64::NAN).is_err());
        assert!(Gate::with_threshold(2, -1.0).is_err());
        assert!(Gate::new(0, 0.9).is_err());
        let g = Gate::new(2, 0.9).unwrap();
        assert!(g.volume(-1.0).is_err());
        assert!(!g.accepts(f64::NAN));
    }

    #[test]
    fn gate_volume_3d() {
        let g = Gate::with_threshold(3, 9.0).unwrap();
        // Sphere of radius 3 scaled by sqrt(det S) = 2.
        let v = g.volume(4.0).unwrap();
        let expected = 4.0 / 3.0 * std::f64::consts::PI * 27.0 * 2.0;
        assert!(rel(v, expected) < 1e-13);
    }
}
