//! Benchmarks of the data-association solvers.
//!
//! Run with `cargo bench -p infraloc-core --bench assignment`
//! (add `-- --quick` for a fast pass).

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use infraloc_core::assoc::bench_support::{random_cost_matrix, random_scene};
use infraloc_core::assoc::{
    Assigner, Assignment, CostMatrix, Gate, Jpda, JpdaParams, LnDetS, greedy_nearest_neighbour,
};

/// Unassigned cost making every feasible pair of `random_cost_matrix`
/// (costs in [0, 30)) eligible: the hard, dense case.
const DENSE_UNASSIGNED: f64 = 15.0;

/// Benchmarks `Assigner::solve_into` with unassigned cost `unassigned` on `cost_of(n)` for
/// n = 10, 100, 1000; `few_samples_at_1000` cuts the sample count of the largest case.
fn bench_gnn(
    c: &mut Criterion,
    group_name: &str,
    few_samples_at_1000: bool,
    unassigned: f64,
    cost_of: impl Fn(usize) -> CostMatrix,
) {
    let mut group = c.benchmark_group(group_name);
    for &n in &[10usize, 100, 1000] {
        if few_samples_at_1000 && n >= 1000 {
            group.sample_size(10);
        }
        let cost = cost_of(n);
        let mut solver = Assigner::new();
        let mut out = Assignment::default();
        group.bench_with_input(BenchmarkId::from_parameter(n), &cost, |b, cost| {
            b.iter(|| {
                solver.solve_into(black_box(cost), unassigned, &mut out).expect("valid problem");
                black_box(out.total_cost)
            })
        });
    }
    group.finish();
}

fn gnn_dense(c: &mut Criterion) {
    bench_gnn(c, "gnn_dense", true, DENSE_UNASSIGNED, |n| {
        random_cost_matrix(n, n, 0xA55E_55ED + n as u64)
    });
}

fn gnn_scene(c: &mut Criterion) {
    let gate = Gate::new(2, 0.99).expect("valid gate");
    bench_gnn(c, "gnn_scene", false, gate.threshold() / 2.0, |n| {
        random_scene(n, n + n / 10, 7 + n as u64)
    });
}

fn greedy_dense(c: &mut Criterion) {
    let gate = Gate::with_threshold(2, 30.0).expect("valid gate");
    let mut group = c.benchmark_group("greedy_nn_dense");
    for &n in &[10usize, 100, 1000] {
        if n >= 1000 {
            group.sample_size(10);
        }
        let cost = random_cost_matrix(n, n, 0xA55E_55ED + n as u64);
        group.bench_with_input(BenchmarkId::from_parameter(n), &cost, |b, cost| {
            b.iter(|| black_box(greedy_nearest_neighbour(black_box(cost), &gate).total_cost))
        });
    }
    group.finish();
}

fn jpda_scene(c: &mut Criterion) {
    let gate = Gate::new(2, 0.99).expect("valid gate");
    // ~10 % clutter over ~100 m² per track -> λ ≈ 1e-3 per m².
    let params = JpdaParams::new(0.9, gate.probability(), 1e-3).expect("valid params");
    let jpda = Jpda::new(params).expect("valid params");
    let mut group = c.benchmark_group("jpda_scene");
    for &n in &[10usize, 100, 1000] {
        let d2 = random_scene(n, n + n / 10, 7 + n as u64);
        let ln_det = vec![4.0_f64.ln(); n]; // S = 2 I m²
        group.bench_with_input(BenchmarkId::from_parameter(n), &d2, |b, d2| {
            b.iter(|| {
                let r = jpda
                    .solve_mahalanobis(black_box(d2), LnDetS::PerTrack(&ln_det), &gate)
                    .expect("valid problem");
                black_box(r.beta_none(0))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, gnn_dense, gnn_scene, greedy_dense, jpda_scene);
criterion_main!(benches);
