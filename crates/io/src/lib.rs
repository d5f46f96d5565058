//! infraloc I/O: configuration, sign database, sensor log formats.
//!
//! * [`signs`]: the surveyed sign database (GeoJSON / CSV / GeoPackage readers,
//!   GeoPackage writer, id lookup and spatial queries).
//! * [`log`]: MCAP sensor logs (ROS 2 messages, CDR) and separate ground-truth files.
//! * [`npy`]: NumPy `.npy` arrays; [`comma2k19`]: a comma2k19 drive segment as frames + reference.
//! * [`calib`]: the calibration tables (chessboard corners, control points, radar pairs, RTK
//!   track) that `infraloc calibrate` reads.
//! * [`pack`]: the pack config (`MSSP.toml`) with its calibration files, resolved for
//!   `infraloc_core::pack::Pack`.
//! * [`import`]: other tools' files as sensor frames and logs (TI mmWave radar UART, Swift SBP,
//!   YOLO detector output).
//! * [`tracks`]: the tracks CSV the tracker writes (atomic writer, validating reader).
//! * [`foxglove`]: estimates and tracks as Foxglove messages (`LocationFix`, `FrameTransform`,
//!   `SceneUpdate`, JSON-encoded) in an MCAP file Foxglove opens.
//! * [`atomic`]: outputs written to a temporary file and renamed on success; an output that is
//!   also an input refused.
//! * [`error`]: the crate-wide error type [`IoError`].
#![deny(missing_docs)]

pub mod atomic;
pub mod calib;
pub mod comma2k19;
pub mod error;
pub mod foxglove;
pub mod import;
pub mod log;
pub mod npy;
pub mod pack;
pub mod signs;
pub mod tracks;

pub use error::IoError;
