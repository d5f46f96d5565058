//! Integrity, as aviation does it (docs/design.md 6): each estimate carries a [`Status`] and a
//! horizontal protection level (HPL), and a consistency monitor watches the id-confirmed camera
//! fixes so that the filter never stays locked on a wrong position.
//!
//! The part, [`IntegrityMonitor`], monitors: it is told of every id-confirmed camera fix (its
//! normalised innovation squared, fused or gated out) and of every other accepted sign / road
//! fix, and judges each output epoch.
//!
//! - **Protection level.** `HPL = k sqrt(c lambda_max(P_xy))` with `k = sqrt(-2 ln alpha)` for
//!   the integrity risk `alpha` per epoch ([`protection_level_factor`]): for a Gaussian error,
//!   `|e|^2 <= lambda_max chi2_2` and `P(chi2_2 > k^2) = exp(-k^2 / 2) = alpha`, so the radial
//!   horizontal error exceeds HPL with probability at most `alpha` (4.80 at 1e-5; aviation's
//!   one-dimensional 4.42 bounds the error along the major axis only, not the radial error that
//!   the misleading-information test compares). `c >= 1` is the monitor's inflation: the mean
//!   NIS of the recent camera fixes over its expectation, when above 1 (a covariance the signs
//!   contradict is optimistic by about that factor, and the HPL is only as good as it).
//! - **Consistency monitor.** The NIS of the last `consistency_window_fixes` id-confirmed camera
//!   fixes (each capped at the gate, so one wild box counts as one rejection) is summed and
//!   compared with the chi-square quantile of `2 N` degrees of freedom at
//!   `consistency_probability`. A window above it, or `reacquire_after_rejections` consecutive
//!   rejected fixes of at least two signs whatever the covariance claims (one sign's fixes may
//!   all be off where its model is, close and oblique; a wrong position disagrees with every
//!   sign), means the filter disagrees with its signs and the localizer re-acquires: status
//!   `acquiring` until `acquire_fixes` fixes are accepted again; after a run of rejections the
//!   position is also re-initialised from the sightings (two that agree: a misread code names
//!   the wrong sign).
//! - **Noise adaptation** (consistency-driven inflation). The camera and radar noise is scaled
//!   by a variance factor `lambda` (`Fusion::noise_scale`) that follows the NIS:
//!   `ln lambda += noise_adaptation_rate (NIS / 2 - 1)` per fused camera fix (a rejected one
//!   may be an outlier, a misread code, that no noise level explains), held in
//!   `[1, max_noise_inflation]`. A sensor noisier than configured (2x the sigma: 4x the variance)
//!   is absorbed within a few fixes instead of rejecting every other fix and locking on; a
//!   noise configured too large leaves `lambda = 1` (conservative, never deflated below the
//!   configuration). The window test counts only while `lambda` is at its ceiling: a
//!   disagreement the adaptation can explain is noise, one it cannot is a wrong position.
//! - **Status.** `acquiring` until `acquire_fixes` camera fixes were accepted since the start or
//!   the last re-acquisition; then `tracking`; `degraded` when dead-reckoning (no accepted sign
//!   or road fix) for longer than `degraded_after_s` or `degraded_after_m` of path; `lost`
//!   beyond `lost_after_s` / `lost_after_m`. An accepted fix returns a degraded or lost filter to
//!   `tracking`.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::assoc::chi2_quantile;
use crate::config::Check;
use crate::error::Error;
use crate::linalg::Matrix;
use crate::time::Timestamp;

/// Degrees of freedom of a camera fix (range, bearing).
pub const CAMERA_FIX_DOF: usize = 2;

/// What the localizer says about an estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// No position yet, or re-acquiring after the signs contradicted the filter: not usable.
    #[default]
    Acquiring,
    /// Sign fixes are being accepted and agree with the filter: usable within `hpl_m`.
    Tracking,
    /// Dead-reckoning beyond `integrity.degraded_after_s` / `degraded_after_m`.
    Degraded,
    /// Dead-reckoning beyond `integrity.lost_after_s` / `lost_after_m`.
    Lost,
}

impl Status {
    /// Lower-case name (the est.csv `status` column).
    pub fn name(&self) -> &'static str {
        match self {
            Status::Acquiring => "acquiring",
            Status::Tracking => "tracking",
            Status::Degraded => "degraded",
            Status::Lost => "lost",
        }
    }
}

impl core::fmt::Display for Status {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// The integrity of one estimate: its status and horizontal protection level.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Integrity {
    /// The localizer's status at the estimate.
    pub status: Status,
    /// Horizontal protection level at `integrity.integrity_risk`, m.
    pub hpl_m: f64,
}

/// Integrity configuration (`[integrity]`; every key documented in
/// `examples/config/passive.toml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntegrityConfig {
    /// Probability per epoch that the horizontal error exceeds the protection level.
    pub integrity_risk: f64,
    /// Dead-reckoning longer than this since the last accepted sign / road fix is `degraded`, s.
    pub degraded_after_s: f64,
    /// ... or over more path than this, m.
    pub degraded_after_m: f64,
    /// Dead-reckoning longer than this is `lost`, s.
    pub lost_after_s: f64,
    /// ... or over more path than this, m.
    pub lost_after_m: f64,
    /// Accepted camera fixes after the start or a re-acquisition before the status is
    /// `tracking`.
    pub acquire_fixes: u32,
    /// Camera fixes in the consistency monitor's window.
    pub consistency_window_fixes: u32,
    /// The window's NIS sum must stay below its chi-square quantile at this probability.
    pub consistency_probability: f64,
    /// This many consecutive rejected camera fixes trigger a re-acquisition whatever the
    /// covariance claims.
    pub reacquire_after_rejections: u32,
    /// Largest factor on the configured camera / radar noise variance the adaptation may apply.
    pub max_noise_inflation: f64,
    /// Step of the noise adaptation per camera fix, in `ln lambda` per unit of `NIS / 2 - 1`.
    pub noise_adaptation_rate: f64,
}

impl Default for IntegrityConfig {
    fn default() -> Self {
        Self {
            integrity_risk: 1e-5,
            degraded_after_s: 10.0,
            degraded_after_m: 100.0,
            lost_after_s: 60.0,
            lost_after_m: 500.0,
            acquire_fixes: 5,
            consistency_window_fixes: 20,
            consistency_probability: 0.9999,
            reacquire_after_rejections: 15,
            max_noise_inflation: 16.0,
            noise_adaptation_rate: 0.1,
        }
    }
}

impl IntegrityConfig {
    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        let c = Check::at("integrity");
        c.in_open_range("integrity_risk", self.integrity_risk, 0.0, 1.0)?;
        c.positive("degraded_after_s", self.degraded_after_s)?;
        c.positive("degraded_after_m", self.degraded_after_m)?;
        c.in_range("lost_after_s", self.lost_after_s, self.degraded_after_s, f64::MAX)?;
        c.in_range("lost_after_m", self.lost_after_m, self.degraded_after_m, f64::MAX)?;
        c.at_least("acquire_fixes", self.acquire_fixes as usize, 1)?;
        c.at_least("consistency_window_fixes", self.consistency_window_fixes as usize, 2)?;
        c.in_open_range("consistency_probability", self.consistency_probability, 0.5, 1.0)?;
        c.at_least("reacquire_after_rejections", self.reacquire_after_rejections as usize, 1)?;
        c.in_range("max_noise_inflation", self.max_noise_inflation, 1.0, 1e4)?;
        c.in_range("noise_adaptation_rate", self.noise_adaptation_rate, 0.0, 1.0)
    }
}

/// The protection-level factor `k = sqrt(-2 ln alpha)` of the integrity risk `alpha`: a 2-D
/// Gaussian error leaves the circle of radius `k sqrt(lambda_max)` with probability at most
/// `alpha`.
///
/// ```
/// use infraloc_core::passive::integrity::protection_level_factor;
/// let k = protection_level_factor(1e-5);
/// assert!((k - 4.799).abs() < 1e-3);
/// assert!((-0.5 * k * k).exp() - 1e-5 < 1e-12);
/// ```
pub fn protection_level_factor(integrity_risk: f64) -> f64 {
    (-2.0 * integrity_risk.ln()).max(0.0).sqrt()
}

/// The largest eigenvalue of a symmetric 2x2 matrix (0 when it is not positive).
pub fn lambda_max(cov: &Matrix<2, 2>) -> f64 {
    let (a, b, c) = (cov[(0, 0)], 0.5 * (cov[(0, 1)] + cov[(1, 0)]), cov[(1, 1)]);
    let l = 0.5 * (a + c) + (0.25 * (a - c).powi(2) + b * b).sqrt();
    if l.is_finite() { l.max(0.0) } else { f64::INFINITY }
}

/// `k sqrt(inflation lambda_max(cov_xy))`, m (see the module docs).
///
/// ```
/// use infraloc_core::linalg::Matrix;
/// use infraloc_core::passive::integrity::horizontal_protection_level;
/// let cov = Matrix::<2, 2>::new(0.04, 0.0, 0.0, 0.01);
/// assert!((horizontal_protection_level(&cov, 5.0, 1.0) - 1.0).abs() < 1e-12);
/// assert!((horizontal_protection_level(&cov, 5.0, 4.0) - 2.0).abs() < 1e-12);
/// ```
pub fn horizontal_protection_level(cov_xy: &Matrix<2, 2>, k: f64, inflation: f64) -> f64 {
    k * (inflation.max(1.0) * lambda_max(cov_xy)).sqrt()
}

/// Why the monitor asks for a re-acquisition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reacquire {
    /// The window's NIS sum exceeded its band with the noise adaptation at its ceiling.
    Inconsistent {
        /// The window's (capped) NIS sum.
        window_nis: f64,
        /// Its chi-square quantile.
        band: f64,
    },
    /// This many consecutive camera fixes were rejected.
    Rejections(u32),
}

/// The integrity monitor (see the module docs).
#[derive(Debug, Clone)]
pub struct IntegrityMonitor {
    cfg: IntegrityConfig,
    /// [`protection_level_factor`] of the configured risk.
    k: f64,
    /// Chi-square quantile of the full window's NIS sum.
    band: f64,
    /// Each NIS counts at most this much (the camera gate).
    nis_cap: f64,
    window: VecDeque<f64>,
    fixes_since_acquire: u32,
    rejections: u32,
    /// The first sign of the current run of rejections, and whether another sign was rejected
    /// in it too.
    run_signs: (Option<usize>, bool),
    /// When the last sign / road fix was accepted.
    last_fix: Option<Timestamp>,
    /// Path length since then, m.
    path_m: f64,
    last_position: Option<(f64, f64)>,
    /// Factor on the configured camera / radar noise variance.
    noise_scale: f64,
}

impl IntegrityMonitor {
    /// A monitor for `cfg` (validated) whose camera fixes are gated at `gate` (squared
    /// Mahalanobis distance, 2 dof).
    pub fn new(cfg: IntegrityConfig, gate: f64) -> Result<Self, Error> {
        cfg.validate()?;
        let n = cfg.consistency_window_fixes as usize;
        let band = chi2_quantile(cfg.consistency_probability, CAMERA_FIX_DOF * n)?;
        Ok(Self {
            k: protection_level_factor(cfg.integrity_risk),
            band,
            nis_cap: gate,
            window: VecDeque::with_capacity(n),
            fixes_since_acquire: 0,
            rejections: 0,
            run_signs: (None, false),
            last_fix: None,
            path_m: 0.0,
            last_position: None,
            noise_scale: 1.0,
            cfg,
        })
    }

    /// The factor on the configured camera / radar noise variance, in
    /// `[1, max_noise_inflation]`.
    pub fn noise_scale(&self) -> f64 {
        self.noise_scale
    }

    /// An id-confirmed camera fix at `ts` with normalised innovation squared `nis`, `fused` or
    /// gated out. Returns why the localizer must re-acquire, if it must.
    pub fn camera_fix(
        &mut self,
        ts: Timestamp,
        sign: usize,
        nis: f64,
        fused: bool,
    ) -> Option<Reacquire> {
        let capped = if nis.is_finite() { nis.clamp(0.0, self.nis_cap) } else { self.nis_cap };
        if fused {
            self.rejections = 0;
            self.run_signs = (None, false);
            self.fixes_since_acquire = self.fixes_since_acquire.saturating_add(1);
            self.accepted(ts);
        } else {
            self.rejections = self.rejections.saturating_add(1);
            self.run_signs = match self.run_signs {
                (None, _) => (Some(sign), false),
                (Some(first), distinct) => (Some(first), distinct || first != sign),
            };
        }
        // Only fused fixes adapt the noise: a rejected one may be an outlier (a misread code
        // names the wrong sign) that no noise level explains.
        if fused {
            let step = self.cfg.noise_adaptation_rate * (capped / CAMERA_FIX_DOF as f64 - 1.0);
            self.noise_scale =
                (self.noise_scale.ln() + step).exp().clamp(1.0, self.cfg.max_noise_inflation);
        }
        if self.window.len() == self.cfg.consistency_window_fixes as usize {
            self.window.pop_front();
        }
        self.window.push_back(capped);
        if self.rejections >= self.cfg.reacquire_after_rejections && self.run_signs.1 {
            return Some(Reacquire::Rejections(self.rejections));
        }
        let full = self.window.len() == self.cfg.consistency_window_fixes as usize;
        let at_ceiling = self.noise_scale >= self.cfg.max_noise_inflation * (1.0 - 1e-9);
        let sum: f64 = self.window.iter().sum();
        (full && at_ceiling && sum > self.band)
            .then_some(Reacquire::Inconsistent { window_nis: sum, band: self.band })
    }

    /// Another accepted sign or road fix at `ts` (radar, road track): dead reckoning ends.
    pub fn accepted(&mut self, ts: Timestamp) {
        self.last_fix = Some(ts);
        self.path_m = 0.0;
    }

    /// The localizer re-initialised its position: acquiring again, with a fresh window and the
    /// noise at its configured value.
    pub fn reacquired(&mut self) {
        self.window.clear();
        self.fixes_since_acquire = 0;
        self.rejections = 0;
        self.run_signs = (None, false);
        self.noise_scale = 1.0;
    }

    /// Whether enough camera fixes were accepted since the start or the last re-acquisition
    /// (`acquire_fixes`) for the estimate to leave `acquiring`.
    pub fn acquired(&self) -> bool {
        self.fixes_since_acquire >= self.cfg.acquire_fixes
    }

    /// The mean NIS of the window over its expectation, at least 1 (the HPL's inflation).
    pub fn inflation(&self) -> f64 {
        if self.window.is_empty() {
            return 1.0;
        }
        let mean = self.window.iter().sum::<f64>() / self.window.len() as f64;
        (mean / CAMERA_FIX_DOF as f64).max(1.0)
    }

    /// The status and protection level of the estimate at `ts` with horizontal position
    /// `(x, y)` (m) and covariance `cov_xy`.
    pub fn assess(&mut self, ts: Timestamp, xy: (f64, f64), cov_xy: &Matrix<2, 2>) -> Integrity {
        if let Some((x0, y0)) = self.last_position {
            let step = (xy.0 - x0).hypot(xy.1 - y0);
            if step.is_finite() {
                self.path_m += step;
            }
        }
        self.last_position = Some(xy);
        let hpl_m = horizontal_protection_level(cov_xy, self.k, self.inflation());
        let status = match self.last_fix {
            _ if self.fixes_since_acquire < self.cfg.acquire_fixes => Status::Acquiring,
            None => Status::Acquiring,
            Some(t) => {
                let dt = ts.secs_since(t);
                if dt > self.cfg.lost_after_s || self.path_m > self.cfg.lost_after_m {
                    Status::Lost
                } else if dt > self.cfg.degraded_after_s || self.path_m > self.cfg.degraded_after_m
                {
                    Status::Degraded
                } else {
                    Status::Tracking
                }
            }
        };
        Integrity { status, hpl_m }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn monitor() -> IntegrityMonitor {
        IntegrityMonitor::new(IntegrityConfig::default(), 13.8).unwrap()
    }

    fn at(s: f64) -> Timestamp {
        Timestamp::from_secs_f64(s)
    }

    #[test]
    fn status_goes_acquiring_tracking_degraded_lost_and_back() {
        let mut m = monitor();
        let cov = Matrix::<2, 2>::identity() * 0.01;
        assert_eq!(m.assess(at(0.0), (0.0, 0.0), &cov).status, Status::Acquiring);
        for k in 0..5 {
            assert!(m.camera_fix(at(k as f64 * 0.1), 0, 2.0, true).is_none());
        }
        assert_eq!(m.assess(at(0.5), (0.0, 0.0), &cov).status, Status::Tracking);
        assert_eq!(m.assess(at(11.0), (1.0, 0.0), &cov).status, Status::Degraded);
        assert_eq!(m.assess(at(61.0), (2.0, 0.0), &cov).status, Status::Lost);
        m.accepted(at(62.0));
        assert_eq!(m.assess(at(62.0), (2.0, 0.0), &cov).status, Status::Tracking);
        // Distance counts as well as time.
        assert_eq!(m.assess(at(63.0), (150.0, 0.0), &cov).status, Status::Degraded);
    }

    #[test]
    fn the_protection_level_follows_the_major_axis_and_the_inflation() {
        let mut m = monitor();
        let cov = Matrix::<2, 2>::new(0.05, 0.03, 0.03, 0.05);
        let i = m.assess(at(0.0), (0.0, 0.0), &cov);
        assert!((i.hpl_m - protection_level_factor(1e-5) * 0.08f64.sqrt()).abs() < 1e-12);
        // Fixes twice as far out as the covariance says inflate it.
        for k in 0..10 {
            let _ = m.camera_fix(at(k as f64), 0, 8.0, true);
        }
        assert!(m.inflation() > 3.9, "{}", m.inflation());
        assert!(m.assess(at(10.0), (0.0, 0.0), &cov).hpl_m > 1.9 * i.hpl_m);
    }

    #[test]
    fn repeated_rejections_reacquire_whatever_the_covariance() {
        let mut m = monitor();
        // One sign's fixes all rejected: its model may be off there, not the position.
        for k in 0..30 {
            assert!(m.camera_fix(at(k as f64), 3, 1e6, false).is_none(), "fix {k}");
        }
        let mut m = monitor();
        let mut verdict = None;
        for k in 0..15 {
            verdict = m.camera_fix(at(k as f64), k / 10, 1e6, false);
            if k < 14 {
                assert!(verdict.is_none(), "fix {k}: {verdict:?}");
            }
        }
        assert_eq!(verdict, Some(Reacquire::Rejections(15)));
        m.reacquired();
        assert_eq!(m.noise_scale(), 1.0);
    }

    #[test]
    fn noisier_fixes_are_absorbed_but_a_disagreement_beyond_the_ceiling_is_not() {
        // NIS 4x its expectation (sensor sigma twice the configured one): the noise scale
        // rises towards 4 and no re-acquisition is asked for.
        let mut m = monitor();
        let mut lambda = 1.0;
        for k in 0..200 {
            let nis = 8.0 / lambda; // the NIS the inflated noise would see, to first order
            assert!(m.camera_fix(at(k as f64), 0, nis, true).is_none(), "fix {k}");
            lambda = m.noise_scale();
        }
        assert!((lambda - 4.0).abs() < 0.5, "{lambda}");
        // Fixes accepted at the gate edge every time: the adaptation tops out and the window
        // trips.
        let mut m = monitor();
        let tripped =
            (0..100).find_map(|k| m.camera_fix(at(k as f64), 0, 13.0, k % 3 != 0).map(|r| (k, r)));
        assert!(matches!(tripped, Some((_, Reacquire::Inconsistent { .. }))), "{tripped:?}");
    }

    #[test]
    fn bad_keys_are_named() {
        let cfg = IntegrityConfig { integrity_risk: 0.0, ..IntegrityConfig::default() };
        assert!(
            matches!(cfg.validate(), Err(Error::Config { key, .. }) if key == "integrity.integrity_risk")
        );
        let cfg = IntegrityConfig { lost_after_s: 1.0, ..IntegrityConfig::default() };
        assert!(
            matches!(cfg.validate(), Err(Error::Config { key, .. }) if key == "integrity.lost_after_s")
        );
    }
}
