//! Runs one passive scenario with both methods and prints the errors, and with `--trace` the
//! error along the run once a second (a development aid).
//!
//! `cargo run --release --example passive_one -- passive-40mph 1 [--trace]`

use infraloc_core::metrics::{interpolate_truth, long_lat_error};
use infraloc_core::passive::Method;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map(String::as_str).unwrap_or("passive-10mph");
    let seed: u64 = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(1);
    let trace = args.iter().any(|a| a == "--trace");
    let cfg = infraloc::passive::default_config()?;
    let out = infraloc_sim::simulate(&infraloc_sim::Scenario::embedded(name)?.with_seed(seed));
    for m in [Method::Thesis, Method::Infraloc] {
        let (r, est) = infraloc::passive::run_on_with_estimates(&out, name, seed, m, &cfg)?;
        println!(
            "{:<9} long {:.3} lat {:.3} (max {:.2}/{:.2}) nees {:.2} n {} start {:?}",
            r.method.name(),
            r.errors.rmse_long_m,
            r.errors.rmse_lat_m,
            r.errors.max_long_m,
            r.errors.max_lat_m,
            r.errors.nees_mean,
            r.errors.samples,
            r.eval_start_s
        );
        println!("  {}", serde_json::to_string(&r.stats)?);
        if trace {
            for e in est.iter().step_by(10) {
                if let Some(t) = interpolate_truth(&out.truth, e.stamp) {
                    let (lo, la) =
                        long_lat_error(e.state.mean[0], e.state.mean[1], t.x_m, t.y_m, t.yaw_rad);
                    println!(
                        "  t {:6.1} x {:7.1} long {:+.3} lat {:+.3} sd {:.3} {:.3} v {:.2}/{:.2} yaw {:+.4} s {:.4}",
                        e.stamp.as_secs_f64(),
                        t.x_m,
                        lo,
                        la,
                        e.state.cov[(0, 0)].sqrt(),
                        e.state.cov[(1, 1)].sqrt(),
                        e.state.mean[2],
                        t.speed_mps,
                        e.state.mean[3] - t.yaw_rad,
                        e.wheel_speed_scale
                    );
                }
            }
        }
    }
    Ok(())
}
