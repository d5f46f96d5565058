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
            | IoError::Csv { path, .. } => Some(path),
            IoError::InvalidArgument { .. } => None,
        }
    }
}
