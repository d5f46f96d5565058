//! `infraloc demo`: the main job on embedded defaults.
//!
//! Until the passive and active experiments land, the demo shows what exists: a seeded
//! constant-velocity target tracked with the KF, EKF and UKF side by side, with RMSE and the
//! NEES consistency check.

use anyhow::Result;
use infraloc_core::filter::{ekf, kf, ukf::Ukf};
use infraloc_core::gaussian::{Gaussian, Matrix, Vector};
use infraloc_core::models::{ConstantVelocity, LinearMotionModel, MotionModel, PositionSensor};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// One filter's result on the demo track.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FilterRow {
    /// Filter name.
    pub filter: &'static str,
    /// Position RMSE, m.
    pub rmse_pos_m: f64,
    /// Mean NEES (4-dof state; consistent ~ 4).
    pub nees_mean: f64,
}

/// Runs the demo track and returns one row per filter.
pub fn filter_rows(seed: u64, steps: usize) -> Result<Vec<FilterRow>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let unit = Normal::new(0.0, 1.0)?;
    let (q, r, dt) = (0.5, 0.25, 0.1);
    let cv = ConstantVelocity::new(q);
    let gps = PositionSensor::new(0, 2, Matrix::<2, 2>::identity() * r);
    let qm = cv.process_noise(&Vector::<4>::zeros(), &Vector::<0>::zeros(), dt);
    let eig = qm.symmetric_eigen();
    let lq = eig.eigenvectors
        * Matrix::<4, 4>::from_diagonal(&eig.eigenvalues.map(|v| v.max(0.0).sqrt()));
    let f = cv.transition_matrix(dt);
    let mut truth = Vector::<4>::new(0.0, 10.0, 0.0, 5.0);
    let p0 = Matrix::<4, 4>::from_diagonal(&Vector::<4>::new(1.0, 4.0, 1.0, 4.0));
    let mut est = [Gaussian::new(truth, p0)?; 3];
    let ukf = Ukf::default();
    let mut se = [0.0; 3];
    let mut nees = [0.0; 3];
    let u = Vector::<0>::zeros();
    for _ in 0..steps {
        truth = f * truth + lq * Vector::<4>::from_fn(|_, _| unit.sample(&mut rng));
        let z = Vector::<2>::new(truth[0], truth[2])
            + Vector::<2>::from_fn(|_, _| r.sqrt() * unit.sample(&mut rng));
        est[0] = kf::update(&gps, &kf::predict(&cv, &est[0], &u, dt)?, &z)?.posterior;
        est[1] = ekf::update(&gps, &ekf::predict(&cv, &est[1], &u, dt)?, &z)?.posterior;
        est[2] = ukf.update(&gps, &ukf.predict(&cv, &est[2], &u, dt)?, &z)?.posterior;
        for i in 0..3 {
            se[i] += (est[i].mean[0] - truth[0]).powi(2) + (est[i].mean[2] - truth[2]).powi(2);
            nees[i] += est[i].nees(&truth, &[])?;
        }
    }
    let n = steps as f64;
    Ok(["KF", "EKF", "UKF"]
        .iter()
        .enumerate()
        .map(|(i, name)| FilterRow {
            filter: name,
            rmse_pos_m: (se[i] / n).sqrt(),
            nees_mean: nees[i] / n,
        })
        .collect())
}

/// Runs the demo and prints a table (or one JSON object with `json`).
pub fn run(json: bool) -> Result<()> {
    let rows = filter_rows(42, 2000)?;
    if json {
        println!("{}", serde_json::json!({ "filters": rows }));
        return Ok(());
    }
    println!(
        "infraloc demo: constant-velocity target, position fixes sigma 0.5 m, 2000 steps of 0.1 s"
    );
    println!("{:<6} {:>12} {:>10}", "filter", "RMSE pos m", "mean NEES");
    for r in &rows {
        println!("{:<6} {:>12.3} {:>10.2}", r.filter, r.rmse_pos_m, r.nees_mean);
    }
    println!("(consistent filter: mean NEES near 4)");
    Ok(())
}
