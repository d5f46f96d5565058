//! The library behind the `infraloc` binary: each subcommand's work as a function, so that
//! tests, examples and benchmarks call exactly what the command line runs.

pub mod bench;
pub mod comma;
pub mod commands;
pub mod crlb;
pub mod crosscheck;
pub mod demo;
pub mod passive;
pub mod plot;
