//! infraloc I/O: configuration, sign database, sensor log formats.
//!
//! * [`signs`]: the surveyed sign database (GeoJSON / CSV / GeoPackage readers,
//!   GeoPackage writer, id lookup and spatial queries).
//! * [`error`]: the crate-wide error type [`IoError`].
#![deny(missing_docs)]

pub mod error;
pub mod signs;

pub use error::IoError;
