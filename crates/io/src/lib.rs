//! infraloc I/O: configuration, sign database, sensor log formats.
//!
//! * [`signs`]: the surveyed sign database (GeoJSON / CSV / GeoPackage readers,
//!   GeoPackage writer, id lookup and spatial queries).
//! * [`log`]: MCAP sensor logs (ROS 2 messages, CDR) and separate ground-truth files.
//! * [`npy`]: NumPy `.npy` arrays; [`comma2k19`]: a comma2k19 drive segment as frames + reference.
//! * [`import`]: importers of foreign recordings (TI mmWave radar UART, ...) to sensor logs.
//! * [`atomic`]: outputs written to a temporary file and renamed on success; an output that is
//!   also an input refused.
//! * [`error`]: the crate-wide error type [`IoError`].
#![deny(missing_docs)]

pub mod atomic;
pub mod comma2k19;
pub mod error;
pub mod import;
pub mod log;
pub mod npy;
pub mod signs;

pub use error::IoError;
