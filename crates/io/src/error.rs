//! The crate-wide error type, [`IoError`].
//!
//! Every variant names the file it is about, so that a message printed by the
//! command-line tool tells the user where to look. Problems with the *content*
//! of a sign database (a missing field, an impossible value, a duplicate id, a
//! non-Point geometry, …) are reported as [`IoError::Signs`], whose `location`
//! names the record (`features[3] (id "a1")` for GeoJSON, `line 5` for CSV,
//! `fid 3 (id "a1")` for GeoPackage) and whose `message` names the field.

use std::path::PathBuf;

/// The path used in errors about data that did not come from a file
/// (records built in memory, or text parsed from a string).
pub const IN_MEMORY: &str = "<in-memory>";

/// Errors of the infraloc I/O crate.
///
/// The enum is `#[non_exhaustive]`: other modules of the crate (configuration,
/// log formats) add variants, so match with a wildcard arm.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The content of a sign database is invalid: a record (or the file's
    /// overall structure) breaks the documented format.
    #[error("sign database {}: {location}: {message}", path.display())]
    Signs {
        /// The file (or [`IN_MEMORY`]).
        path: PathBuf,
        /// Where in the file: `features[3] (id "a1")`, `line 5`, `header`,
        /// `fid 3 (id "a1")`, `file`, …
        location: String,
        /// What is wrong, naming the field, e.g.
        /// ``field `code_width_m`: must be a finite number > 0, got -0.3``.
        message: String,
    },

    /// A sign database file was read successfully but holds no signs.
    ///
    /// The readers refuse empty files (an empty database is almost always a
    /// mistake, such as a wrong layer or a filter that matched nothing); an
    /// empty [`SignDatabase`](crate::signs::SignDatabase) can still be built
    /// in memory.
    #[error("sign database {} holds no signs", path.display())]
    EmptySignDatabase {
        /// The file.
        path: PathBuf,
    },

    /// The file's format is not supported (e.g. an unknown extension).
    #[error("{}: unsupported format: {message}", path.display())]
    UnsupportedFormat {
        /// The file.
        path: PathBuf,
        /// What was expected.
        message: String,
    },

    /// An argument or option passed by the caller is invalid.
    #[error("invalid {name}: {message}")]
    InvalidArgument {
        /// The argument's or option's name.
        name: String,
        /// What is wrong with it.
        message: String,
    },

    /// An operating-system I/O error while reading or writing a file.
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },

    /// An SQLite error (e.g. a GeoPackage that is not an SQLite database,
    /// or lacks a required table).
    #[error("{}: SQLite error: {source}", path.display())]
    Sqlite {
        /// The database file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: rusqlite::Error,
    },

    /// Malformed JSON (the message carries the line and column).
    #[error("{}: malformed JSON: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },

    /// Malformed CSV (the message carries the position).
    #[error("{}: malformed CSV: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: csv::Error,
    },

    /// A sensor log or ground-truth file could not be written or read: I/O failure,
    /// truncated or corrupt file, bad CDR payload, unknown schema, a number that must be
    /// finite is not, ...
    #[error("{}", fmt_log(path, channel.as_deref(), *offset, message))]
    Log {
        /// The log file.
        path: PathBuf,
        /// The channel (MCAP topic, e.g. `/radar_front/points`) concerned, if any.
        channel: Option<String>,
        /// Byte offset in the file where the problem was found (start of the record being
        /// read, or where the file ends), if known.
        offset: Option<u64>,
        /// What went wrong (names the message index and field where relevant).
        message: String,
    },

    /// A NumPy `.npy` file is malformed, truncated or of an unsupported dtype / version
    /// (see [`crate::npy`]), or a `.npy` array of a dataset has the wrong shape or content.
    #[error("{}: invalid .npy array: {message}", path.display())]
    Npy {
        /// The file.
        path: PathBuf,
        /// What is wrong, e.g. `data truncated: shape [4974] of <f8 needs 39792 bytes, the
        /// file has 39789`.
        message: String,
    },

    /// A config or calibration file (`MSSP.toml`, `CAM.toml`, `POSE.toml`) that does not
    /// parse or validate: the inner error names the key (and, for a parse error or an unknown
    /// key, the line and column); `referenced_by` names the pack file's key that referred to
    /// this file, if any.
    #[error("{}: {source}{}", path.display(), fmt_referenced(referenced_by.as_deref()))]
    Config {
        /// The file.
        path: PathBuf,
        /// The key and file that referred to it (`` `unit[0].camera.pose_file` of MSSP.toml ``).
        referenced_by: Option<String>,
        /// What is wrong.
        #[source]
        source: infraloc_core::Error,
    },

    /// An imported file (detector output, timing table, calibration CSV) breaks its documented
    /// layout.
    #[error("{}{}: {message}", path.display(), line.map(|l| format!(": line {l}")).unwrap_or_default())]
    Import {
        /// The file.
        path: PathBuf,
        /// The 1-based line, when the problem is on one.
        line: Option<u64>,
        /// What is wrong, naming the field.
        message: String,
    },

    /// A tracks CSV (see [`crate::tracks`]) breaks its format: a wrong header, a malformed or
    /// non-finite number, an invalid covariance or status, time going backwards.
    #[error("tracks file {}{}: {message}", path.display(), line.map(|l| format!(": line {l}")).unwrap_or_default())]
    Tracks {
        /// The file.
        path: PathBuf,
        /// The line (1 = the header), when known.
        line: Option<u64>,
        /// What is wrong, naming the column.
        message: String,
    },

    /// A log of the wrong kind was opened: a ground-truth file given to the sensor-log reader
    /// (estimators must never read ground truth), or a sensor log given to the truth reader.
    #[error("{}: is a {found} file, not a {expected} file{}", path.display(), kind_hint(expected))]
    LogKind {
        /// The file.
        path: PathBuf,
        /// The kind the reader expects (`"sensor_log"` or `"truth"`).
        expected: &'static str,
        /// The kind the file declares.
        found: String,
    },
}

impl IoError {
    /// The file the error is about, if any.
    pub fn path(&self) -> Option<&std::path::Path> {
        match self {
            IoError::Signs { path, .. }
            | IoError::EmptySignDatabase { path }
            | IoError::UnsupportedFormat { path, .. }
            | IoError::Io { path, .. }
            | IoError::Sqlite { path, .. }
            | IoError::Json { path, .. }
            | IoError::Csv { path, .. }
            | IoError::Log { path, .. }
            | IoError::LogKind { path, .. }
            | IoError::Config { path, .. }
            | IoError::Import { path, .. }
            | IoError::Tracks { path, .. }
            | IoError::Npy { path, .. } => Some(path),
            IoError::InvalidArgument { .. } => None,
        }
    }
}

fn fmt_log(
    path: &std::path::Path,
    channel: Option<&str>,
    offset: Option<u64>,
    message: &str,
) -> String {
    let mut s = path.display().to_string();
    if let Some(c) = channel {
        s.push_str(": channel ");
        s.push_str(c);
    }
    if let Some(o) = offset {
        s.push_str(&format!(": byte offset {o}"));
    }
    s.push_str(": ");
    s.push_str(message);
    s
}

fn fmt_referenced(by: Option<&str>) -> String {
    by.map(|b| format!(" (referenced by {b})")).unwrap_or_default()
}

fn kind_hint(expected: &str) -> &'static str {
    if expected == "truth" {
        " (open it with LogReader)"
    } else {
        " (ground truth must be opened with TruthReader, by evaluation only)"
    }
}
