//! Criterion benchmarks of one filter step: CV KF (state 4, measurement 2), bicycle EKF and
//! bicycle UKF — the same workloads `infraloc bench` runs.

use criterion::{Criterion, criterion_group, criterion_main};
use infraloc::bench::{BicycleStep, KfCvStep};

fn filters(c: &mut Criterion) {
    let mut kf = KfCvStep::default();
    c.bench_function("kf_cv_predict_update", |b| b.iter(|| kf.step()));
    let mut ekf = BicycleStep::ekf();
    c.bench_function("ekf_bicycle_predict_update", |b| b.iter(|| ekf.step()));
    let mut ukf = BicycleStep::ukf();
    c.bench_function("ukf_bicycle_predict_update", |b| b.iter(|| ukf.step()));
}

criterion_group!(benches, filters);
criterion_main!(benches);
