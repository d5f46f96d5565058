//! `infraloc bench`'s `tracker_scan_us` (the multi-lane corridor of
//! `core::track::bench_support`) with the merger on and off, in whatever profile this is built:
//! median microseconds of one scan after the tracks are confirmed.
//!
//! `cargo run -p infraloc-eval --example tracker_bench -- [SCANS]`

use std::hint::black_box;
use std::time::Instant;

use infraloc_core::track::bench_support::{Corridor, WARM_UP_SCANS};
use infraloc_core::track::{Tracker, TrackerConfig};

fn scan_us(targets: usize, scans: usize, cfg: TrackerConfig) -> f64 {
    let mut corridor = Corridor::new(targets, 42 + targets as u64);
    let Ok(mut tracker) = Tracker::new(cfg) else { return f64::NAN };
    for _ in 0..WARM_UP_SCANS {
        let scan = corridor.next_scan();
        if tracker.step(&scan).is_err() {
            return f64::NAN;
        }
    }
    let mut samples: Vec<f64> = (0..scans.max(1))
        .map(|_| {
            let scan = corridor.next_scan();
            let t0 = Instant::now();
            let updated = tracker.step(black_box(&scan)).map(|r| r.stats.updated);
            let us = t0.elapsed().as_nanos() as f64 / 1000.0;
            black_box(updated.ok());
            us
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

fn main() {
    let scans: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let mut off = TrackerConfig::default();
    off.merger.enabled = false;
    for n in [100, 1000, 10000] {
        let before = scan_us(n, scans, off);
        let mut on = TrackerConfig::default();
        on.merger.enabled = true;
        let after = scan_us(n, scans, on);
        println!("targets {n}: merger off {before:.1} us, on {after:.1} us");
    }
}
