//! The crate-wide error type [`EvalError`].

use std::path::PathBuf;

use crate::mot::{RowProblem, Side};

/// Everything that can go wrong while evaluating, bounding or replaying.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// An error of the estimator or of core's maths (a filter step, the localizer's setup).
    #[error(transparent)]
    Core(#[from] infraloc_core::Error),
    /// An error of the simulator (scenario, synthetic observations).
    #[error(transparent)]
    Sim(#[from] infraloc_sim::SimError),
    /// An error reading a log, a sign database or a drive segment.
    #[error(transparent)]
    Io(#[from] infraloc_io::IoError),
    /// An embedded configuration (named by its file) that does not parse.
    #[error("{file}: {source}")]
    ConfigParse {
        /// The configuration file, relative to the repository.
        file: &'static str,
        /// The parser's message (key, line and column).
        source: toml::de::Error,
    },
    /// An embedded configuration (named by its file) whose values fail validation.
    #[error("{file}: {source}")]
    Config {
        /// The configuration file (and section), relative to the repository.
        file: &'static str,
        /// Which key and why.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// Two signs of a map share an id.
    #[error("duplicate sign id {id}")]
    DuplicateSign {
        /// The id.
        id: String,
    },
    /// A seeded noise draw with an invalid sigma.
    #[error("{what}: {source}")]
    Noise {
        /// What was drawn (which sigma).
        what: &'static str,
        /// The distribution's complaint.
        source: rand_distr::NormalError,
    },
    /// The posterior Cramer-Rao bound cannot be computed (a singular matrix, a bad schedule).
    #[error("posterior Cramer-Rao bound: {0}")]
    Bound(String),
    /// The input of an experiment lacks what it needs (no truth, no sign on the route).
    #[error("{0}")]
    Experiment(String),
    /// A file that cannot be read.
    #[error("reading {path}: {source}")]
    File {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A JSON file that does not parse.
    #[error("parsing {path}: {source}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        source: serde_json::Error,
    },
    /// A CSV file that cannot be opened or read.
    #[error("{path}: {source}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// The reader's error (with its line).
        source: csv::Error,
    },
    /// A FilterPy fixture whose content is not what the replay expects (a missing key or column,
    /// a value that is not a number).
    #[error("{path}: {message}")]
    Fixture {
        /// The fixture file (CSV or JSON).
        path: PathBuf,
        /// What is wrong, with the key or the line and column.
        message: String,
    },
    /// A filter step of the replay that fails on a fixture row.
    #[error("{path}: line {line}: {source}")]
    Filter {
        /// The fixture CSV.
        path: PathBuf,
        /// The CSV line (1 is the header).
        line: u64,
        /// The filter's error.
        source: infraloc_core::Error,
    },
    /// An input row of a tracking evaluation that is wrong, named by its side and index.
    #[error("{side} row {index}: {problem}")]
    ObjectRow {
        /// Truth or tracks.
        side: Side,
        /// The row's index (0-based) in its input.
        index: usize,
        /// What is wrong.
        problem: RowProblem,
    },
    /// A truth or tracks CSV of `eval tracks` that cannot be scored as a whole (a missing or
    /// ambiguous column, a truth file without rows).
    #[error("{path}: {message}")]
    TrackCsv {
        /// The CSV file.
        path: PathBuf,
        /// What is wrong, naming the column.
        message: String,
    },
    /// A row of a truth or tracks CSV that is wrong: a cell that is not a number or not finite,
    /// a duplicate id within one time step, an id whose time goes backwards.
    #[error("{path}: line {line}: {message}")]
    TrackRow {
        /// The CSV file.
        path: PathBuf,
        /// The line (1 is the header).
        line: u64,
        /// What is wrong, naming the column.
        message: String,
    },
    /// A tracking-evaluation option out of its range.
    #[error("{name} = {value}: must be {expected}")]
    TrackOption {
        /// The option (as the command line spells it).
        name: &'static str,
        /// The value given.
        value: f64,
        /// The range it must be in.
        expected: &'static str,
    },
}
