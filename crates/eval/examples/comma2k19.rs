//! Runs the `passive-comma2k19` experiment on the shipped segment and prints the result as JSON:
//! `cargo run --release -p infraloc-eval --example comma2k19 [-- SEED [steering|gyro]]`.

use std::path::PathBuf;

use infraloc_core::passive::Method;
use infraloc_core::passive::config::YawSource;
use infraloc_eval::comma::{comma2k19_config, run_comma2k19_with};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let seed: u64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1);
    let mut cfg = comma2k19_config()?;
    match args.next().as_deref() {
        Some("steering") => cfg.filter.yaw_source = YawSource::Steering,
        Some("gyro") => cfg.filter.yaw_source = YawSource::Gyro,
        Some(other) => return Err(format!("unknown yaw source {other:?} (steering | gyro)").into()),
        None => {}
    }
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/comma2k19");
    for method in [Method::Infraloc, Method::Thesis] {
        let r = run_comma2k19_with(&dir, method, seed, cfg.clone())?;
        println!("{}", serde_json::to_string_pretty(&r)?);
    }
    Ok(())
}
