//! The posterior Cramer-Rao bound of the passive experiments against the localizer's RMSE.

use infraloc_core::passive::Method;
use infraloc_eval::crlb::{
    BoundConfig, ScenarioBound, crlb_ratio, prior_covariance, scenario_bound,
};
use infraloc_eval::passive::{default_config, run_on};
use infraloc_sim::{BoundOptions, RangeRatePolicy, Scenario, SimOutput, simulate};

fn bound_with(
    name: &str,
    seed: u64,
    opts: &BoundOptions,
    bc: &BoundConfig,
) -> (SimOutput, ScenarioBound) {
    let sc = Scenario::embedded(name).unwrap().with_seed(seed);
    let out = simulate(&sc);
    let cfg = default_config().unwrap();
    let b = scenario_bound(&sc, &out, &prior_covariance(&cfg), opts, bc).unwrap();
    (out, b)
}

fn bound_of(name: &str, seed: u64, opts: &BoundOptions) -> (SimOutput, ScenarioBound) {
    bound_with(name, seed, opts, &BoundConfig::default())
}

#[test]
fn bound_is_positive_and_below_the_localizer_rmse_at_10mph() {
    let name = "passive-10mph";
    let (out, b) = bound_of(name, 1, &BoundOptions::default());
    assert!(b.long_m > 0.0 && b.lat_m > 0.0, "{b:?}");
    assert!(b.long_m < 0.05 && b.lat_m < 0.05, "{} {}", b.long_m, b.lat_m);
    assert!(b.eval_start.is_some());
    // Every step's bound is a covariance.
    assert!(b.bound.iter().all(|p| p.cov_xy.cholesky().is_some()));
    let cfg = default_config().unwrap();
    // The tighter bound with the map's survey errors and the wheel-speed scale as unknowns.
    let (_, full) =
        bound_with(name, 1, &BoundOptions::default(), &BoundConfig::for_estimator(&cfg));
    assert!(full.long_m > b.long_m && full.lat_m > b.lat_m, "{full:?}");
    for m in [Method::Infraloc, Method::Thesis] {
        let r = run_on(&out, name, 1, m, &cfg).unwrap();
        let q = crlb_ratio(&r.errors, (b.long_m, b.lat_m));
        // An estimator cannot beat the bound (up to the noise of one run).
        assert!(q.long >= 0.8 && q.lat >= 0.8 && q.horizontal >= 0.8, "{m:?}: {q:?}");
        // ... and the bound is not uselessly loose either for infraloc's own method.
        if m == Method::Infraloc {
            assert!(q.horizontal < 20.0, "{q:?}");
        }
    }
}

#[test]
fn no_method_beats_the_full_bound_over_seeds() {
    // With the survey errors counted, one run's lateral error is mostly the survey errors of its
    // eight signs, which one seed may draw small: compare the median over seeds.
    let name = "passive-40mph";
    let cfg = default_config().unwrap();
    let full_cfg = BoundConfig::for_estimator(&cfg);
    let mut ratios = [Vec::new(), Vec::new()];
    for seed in 1..=5 {
        let (out, full) = bound_with(name, seed, &BoundOptions::default(), &full_cfg);
        for (k, m) in [Method::Infraloc, Method::Thesis].into_iter().enumerate() {
            let r = run_on(&out, name, seed, m, &cfg).unwrap();
            ratios[k].push(crlb_ratio(&r.errors, (full.long_m, full.lat_m)).horizontal);
        }
    }
    for (k, mut r) in ratios.into_iter().enumerate() {
        r.sort_by(f64::total_cmp);
        assert!(r[2] >= 0.9, "method {k}: median ratio {} of {r:?}", r[2]);
        // infraloc is near the bound, the thesis method far above it.
        if k == 0 {
            assert!(r[2] <= 1.3, "{r:?}"); // the target
        } else {
            assert!(r[2] > 2.0, "{r:?}");
        }
    }
}

#[test]
fn bound_grows_with_speed() {
    let (_, slow) = bound_of("passive-10mph", 1, &BoundOptions::default());
    let (_, fast) = bound_of("passive-40mph", 1, &BoundOptions::default());
    assert!(fast.lat_m > slow.lat_m, "{} vs {}", fast.lat_m, slow.lat_m);
    assert!(fast.long_m.hypot(fast.lat_m) > slow.long_m.hypot(slow.lat_m));
}

#[test]
fn evaluation_grid_rate_does_not_change_the_exact_bound() {
    let (_, a) = bound_of("passive-40mph", 1, &BoundOptions::default());
    let opts = BoundOptions { grid_rate_hz: 50.0, ..Default::default() };
    let (_, b) = bound_of("passive-40mph", 1, &opts);
    assert!((a.long_m / b.long_m - 1.0).abs() < 0.02 && (a.lat_m / b.lat_m - 1.0).abs() < 0.02);
    // Fewer usable measurements can only raise the bound.
    let opts = BoundOptions { range_rate: RangeRatePolicy::Never, ..Default::default() };
    let (_, c) = bound_of("passive-40mph", 1, &opts);
    assert!(c.long_m >= a.long_m * (1.0 - 1e-9) && c.lat_m >= a.lat_m * (1.0 - 1e-9));
}

/// The table of the report: `cargo test -p infraloc-eval --test crlb -- --ignored --nocapture`.
#[test]
#[ignore = "prints the bound of every passive scenario and the ratios of one seed"]
fn report_passive_bounds() {
    let cfg = default_config().unwrap();
    let full = BoundConfig::for_estimator(&cfg);
    for name in ["passive-10mph", "passive-20mph", "passive-30mph", "passive-40mph"] {
        let (out, b) = bound_of(name, 1, &BoundOptions::default());
        let unaliased =
            BoundOptions { range_rate: RangeRatePolicy::Unaliased, ..Default::default() };
        let (_, un) = bound_of(name, 1, &unaliased);
        let (_, f) = bound_with(name, 1, &BoundOptions::default(), &full);
        println!(
            "{name}: bound long {:.4} m lat {:.4} m (Doppler only unaliased: {:.4} {:.4}); \
             for_estimator {:.4} {:.4}",
            b.long_m, b.lat_m, un.long_m, un.lat_m, f.long_m, f.lat_m
        );
        for m in [Method::Infraloc, Method::Thesis] {
            let r = run_on(&out, name, 1, m, &cfg).unwrap();
            let q = crlb_ratio(&r.errors, (b.long_m, b.lat_m));
            let qf = crlb_ratio(&r.errors, (f.long_m, f.lat_m));
            println!(
                "  {:<8} rmse long {:.4} lat {:.4}  crlb_ratio long {:.2} lat {:.2} horizontal \
                 {:.2} | for_estimator {:.2} {:.2} {:.2}",
                m.name(),
                r.errors.rmse_long_m,
                r.errors.rmse_lat_m,
                q.long,
                q.lat,
                q.horizontal,
                qf.long,
                qf.lat,
                qf.horizontal
            );
        }
    }
}
