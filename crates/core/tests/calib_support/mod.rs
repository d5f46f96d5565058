//! Shared helpers of the calibration tests: the fixtures' numeric CSVs (NumPy 2 wrote some
//! values as `np.float64(...)`), seeded noise.
#![allow(dead_code)]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// A test-data file of the workspace `tests/data/`.
pub fn data(rel: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(rel)
}

/// Header and rows of a numeric CSV, values written plainly or as `np.float64(x)`.
pub fn numeric_csv(rel: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(data(rel)).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(str::to_owned).collect();
    let rows = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|v| {
                    let v = v.trim();
                    let v = v
                        .strip_prefix("np.float64(")
                        .and_then(|s| s.strip_suffix(')'))
                        .unwrap_or(v);
                    v.parse::<f64>().unwrap()
                })
                .collect()
        })
        .collect();
    (header, rows)
}

/// A JSON fixture.
pub fn json(rel: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(data(rel)).unwrap()).unwrap()
}

/// A seeded generator.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A standard normal draw.
pub fn normal(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// A uniform draw in `[lo, hi)`.
pub fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}
