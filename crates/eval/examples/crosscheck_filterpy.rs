//! Replays a FilterPy fixture through infraloc's filter and prints, as its last line, one JSON
//! object `{"rows": N, "max_abs_state_diff": ..., "max_abs_cov_diff": ...}`; exits non-zero when
//! a difference exceeds 1e-6.
//!
//! ```text
//! cargo run --release -p infraloc-eval --example crosscheck_filterpy -- FIXTURE.csv FIXTURE.json
//! ```

use std::process::ExitCode;

const TOLERANCE: f64 = 1e-6;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() != 2 {
        eprintln!("usage: crosscheck_filterpy FIXTURE.csv FIXTURE.json");
        return ExitCode::from(2);
    }
    match infraloc_eval::crosscheck::run(args[0].as_ref(), args[1].as_ref()) {
        Ok(report) => {
            let pass =
                report.max_abs_state_diff <= TOLERANCE && report.max_abs_cov_diff <= TOLERANCE;
            if !pass {
                eprintln!("difference above {TOLERANCE}");
            }
            println!("{}", serde_json::to_string(&report).expect("report serialises"));
            if pass { ExitCode::SUCCESS } else { ExitCode::FAILURE }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
