//! Sensitivities of the baseline to assumptions the thesis does not state.
//!
//! The thesis method's radar fixes at 30-40 mph rest on one assumed radar figure: the chirp's
//! maximum unambiguous radial speed (13 m/s in the embedded scenarios, a typical
//! AWR1843 traffic-monitoring chirp). Above it the measured Doppler aliases, the thesis'
//! velocity filter `|rdot + v| < threshold` rejects every sign return, and the method runs on
//! the camera alone (thesis Appendix A reports the real radar losing the signs at speed).
//! [`thesis_doppler_sensitivity`] reruns those speeds with a chirp that does not alias, so the
//! demo can show how much of the baseline's error is that one assumption.

use infraloc_core::passive::{LocalizerConfig, Method};
use infraloc_sim::{Scenario, simulate};
use serde::Serialize;

use crate::passive::{median, run_on};
use crate::{EvalError, Result};

/// The scenarios whose speeds alias at the embedded chirp (30 and 40 mph: 13.4 and 17.9 m/s).
pub const ALIASING_SCENARIOS: [&str; 2] = ["passive-30mph", "passive-40mph"];
/// A maximum unambiguous radial speed no road speed reaches, m/s (a short-chirp
/// configuration; 0 would disable aliasing altogether, which no real chirp does).
pub const NON_ALIASING_LIMIT_MPS: f64 = 40.0;

/// The thesis method on one scenario at one Doppler limit, medians over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DopplerSensitivityRow {
    /// Scenario name.
    pub scenario: String,
    /// The simulated radar's maximum unambiguous radial speed, m/s.
    pub max_unambiguous_speed_mps: f64,
    /// Median longitudinal RMSE, m.
    pub rmse_long_m: f64,
    /// Median lateral RMSE, m.
    pub rmse_lat_m: f64,
    /// Median number of radar fixes fused per run.
    pub radar_fixes: f64,
    /// Seeds.
    pub seeds: u64,
}

/// The thesis method at 30 and 40 mph with the scenario's own Doppler limit and with
/// [`NON_ALIASING_LIMIT_MPS`], on the same seeds (the estimator configuration `cfg` unchanged:
/// only the simulated radar differs).
pub fn thesis_doppler_sensitivity(
    cfg: &LocalizerConfig,
    seeds: u64,
) -> Result<Vec<DopplerSensitivityRow>> {
    doppler_sensitivity_on(&ALIASING_SCENARIOS, cfg, seeds)
}

/// [`thesis_doppler_sensitivity`] on the given embedded scenarios.
pub fn doppler_sensitivity_on(
    scenarios: &[&str],
    cfg: &LocalizerConfig,
    seeds: u64,
) -> Result<Vec<DopplerSensitivityRow>> {
    let mut rows = Vec::new();
    for &name in scenarios {
        let base = Scenario::embedded(name)?;
        let own = base
            .config()
            .sensors
            .radar
            .as_ref()
            .map(|r| r.max_unambiguous_speed_mps)
            .ok_or_else(|| EvalError::Experiment(format!("{name} has no radar")))?;
        for limit in [own, NON_ALIASING_LIMIT_MPS] {
            let mut config = base.config().clone();
            if let Some(r) = config.sensors.radar.as_mut() {
                r.max_unambiguous_speed_mps = limit;
            }
            let scenario = Scenario::from_config(config)?;
            let (mut long, mut lat, mut fixes) = (Vec::new(), Vec::new(), Vec::new());
            for seed in 1..=seeds {
                let out = simulate(&scenario.clone().with_seed(seed));
                let r = run_on(&out, name, seed, Method::Thesis, cfg)?;
                long.push(r.errors.rmse_long_m);
                lat.push(r.errors.rmse_lat_m);
                fixes.push(r.stats.radar_fixes as f64);
            }
            rows.push(DopplerSensitivityRow {
                scenario: name.to_string(),
                max_unambiguous_speed_mps: limit,
                rmse_long_m: median(&mut long),
                rmse_lat_m: median(&mut lat),
                radar_fixes: median(&mut fixes),
                seeds,
            });
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chirp_that_does_not_alias_gives_the_thesis_method_its_radar_back() {
        let cfg = crate::passive::default_config().unwrap();
        // One scenario and seed keep the test short (the demo runs both speeds on 20 seeds).
        let rows = doppler_sensitivity_on(&["passive-40mph"], &cfg, 1).unwrap();
        assert_eq!(rows.len(), 2);
        for pair in rows.chunks(2) {
            let (aliased, clean) = (&pair[0], &pair[1]);
            assert!(aliased.max_unambiguous_speed_mps < clean.max_unambiguous_speed_mps);
            assert!(
                clean.radar_fixes > 10.0 * aliased.radar_fixes.max(1.0),
                "{}: {} radar fixes without aliasing vs {} with",
                clean.scenario,
                clean.radar_fixes,
                aliased.radar_fixes
            );
        }
    }
}
