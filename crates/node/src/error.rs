//! The crate-wide error type, [`NodeError`].

use std::path::PathBuf;

/// Errors of the live nodes. A message that fails verification is not an error (it is counted,
/// see [`crate::vehicle::VehicleStats`]); these are the problems that stop a node.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum NodeError {
    /// A node configuration file is invalid: the file, and the key or value at fault.
    #[error("{}: {message}", path.display())]
    Config {
        /// The file (or `<in-memory>`).
        path: PathBuf,
        /// What is wrong, naming the key.
        message: String,
    },
    /// A file could not be read.
    #[error("reading {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// An error of the I/O crate (sensor log, pack configuration, sign database).
    #[error(transparent)]
    Io(#[from] infraloc_io::IoError),
    /// An error of the core (an invalid localizer or tracker configuration, a tracker step).
    #[error(transparent)]
    Core(#[from] infraloc_core::Error),
    /// A key expression built from a configured id is not valid.
    #[error("key expression `{key}`: {message}")]
    KeyExpr {
        /// The expression.
        key: String,
        /// Why it is refused.
        message: String,
    },
    /// Zenoh failed (opening a session, declaring a publisher or subscriber, publishing).
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// A received sensor frame could not be decoded (see [`crate::codec`]).
    #[error(transparent)]
    Codec(#[from] crate::codec::CodecError),
    /// A signing key or trust store could not be loaded, or a message could not be sealed.
    #[error(transparent)]
    Wire(#[from] infraloc_wire::WireError),
}

impl NodeError {
    /// A configuration error about `path`.
    pub fn config(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        NodeError::Config { path: path.into(), message: message.into() }
    }
}

impl From<zenoh::Error> for NodeError {
    fn from(e: zenoh::Error) -> Self {
        NodeError::Zenoh(e.to_string())
    }
}
