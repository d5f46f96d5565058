//! Benchmarks of the tracker's inner loop: one constant-velocity KF predict + update (the same
//! workload as `infraloc bench`'s `kf_cv_step_ns`).
//!
//! Run with `cargo bench -p infraloc-core --bench tracker` (add `-- --quick` for a fast pass;
//! `-- --save-baseline NAME` / `--baseline NAME` to compare two builds).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use infraloc_core::filter::kf;
use infraloc_core::gaussian::Gaussian;
use infraloc_core::linalg::{Matrix, Vector};
use infraloc_core::models::{ConstantVelocity, PositionSensor};

fn kf_cv(c: &mut Criterion) {
    let model = ConstantVelocity::new(1.0);
    let sensor = PositionSensor::new(0, 2, Matrix::<2, 2>::identity() * 0.25);
    let mut est = Gaussian { mean: Vector::<4>::zeros(), cov: Matrix::<4, 4>::identity() };
    let mut k = 0u64;
    c.bench_function("kf_cv_predict_update", |b| {
        b.iter(|| {
            k += 1;
            let t = k as f64 * 0.1;
            let z =
                Vector::<2>::new(10.0 * t + (k % 7) as f64 * 0.1, 5.0 * t - (k % 5) as f64 * 0.1);
            if let Ok(pred) = kf::predict(&model, &est, &Vector::<0>::zeros(), 0.1)
                && let Ok(up) = kf::update(&sensor, &pred, black_box(&z))
            {
                est = up.posterior;
            }
        })
    });
}

criterion_group!(benches, kf_cv);
criterion_main!(benches);
