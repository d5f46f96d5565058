//! The library behind the `infraloc` binary: each subcommand's work as a function, so that
//! tests, examples and benchmarks call exactly what the command line runs. The science it
//! runs (scoring, the bound, the experiments) lives in `infraloc-eval`; this crate parses,
//! calls and prints (and draws the plots).

pub mod bench;
pub mod calibrate;
pub mod calibrate_vehicle;
pub mod commands;
pub mod demo;
pub mod demo_active;
#[cfg(feature = "detect")]
pub mod detect;
pub mod eval_tracks;
pub mod foxglove;
pub mod import;
pub mod keys;
#[cfg(feature = "live")]
pub mod node;
pub mod plot;
pub mod report;
pub mod report_recording;
pub mod sim_outputs;
pub mod track;
