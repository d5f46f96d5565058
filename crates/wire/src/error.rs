//! The crate's one error type, [`WireError`]: what goes wrong on the *sending* side and with
//! files (key files, trust stores, configs). What goes wrong with a *received* message is not an
//! error but an outcome, a [`Rejection`](crate::Rejection), counted by the
//! [`Verifier`](crate::Verifier).

use std::path::PathBuf;

/// Errors of the wire crate. Every variant names the file or the field it is about.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WireError {
    /// A payload to seal breaks the schema: the field and what is wrong with it.
    #[error("invalid message field `{field}`: {message}")]
    InvalidField {
        /// The field, e.g. `tracks[3].cov` or `vehicle_id`.
        field: String,
        /// What is wrong, with the value.
        message: String,
    },

    /// The payload names a publisher (`pack_id` / `vehicle_id`) other than the signing key's.
    #[error(
        "message published as {claimed:?} but signed with the key of {key_owner:?} (key id {key_id})"
    )]
    IdentityMismatch {
        /// The id the payload claims.
        claimed: String,
        /// The id the key belongs to.
        key_owner: String,
        /// The key's id.
        key_id: String,
    },

    /// A key file, trust store or config file is invalid.
    #[error("{}: {location}: {message}", path.display())]
    File {
        /// The file (or `<in-memory>`).
        path: PathBuf,
        /// Where in the file: `trusted[2].public_key_hex`, `secret_key_hex`, `file`, ...
        location: String,
        /// What is wrong.
        message: String,
    },

    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },

    /// Writing an output through `infraloc_io::atomic` failed.
    #[error(transparent)]
    Output(#[from] infraloc_io::error::IoError),
}

impl WireError {
    pub(crate) fn field(field: impl Into<String>, message: impl Into<String>) -> Self {
        WireError::InvalidField { field: field.into(), message: message.into() }
    }

    pub(crate) fn file(
        path: impl Into<PathBuf>,
        location: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        WireError::File { path: path.into(), location: location.into(), message: message.into() }
    }
}
