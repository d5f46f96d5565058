//! Importers: recordings made by other tools turned into infraloc sensor frames and logs (MCAP,
//! see [`crate::log`]). Each importer maps what it can to [`SensorFrame`]s and lists what it
//! could not (counted by type in an [`ImportReport`]); an unmappable message is never fatal.
//!
//! - [`ti_radar`]: TI mmWave SDK out-of-box demo UART output (TLV frames) -> radar points.
//! - [`sbp`]: Swift Navigation SBP logs -> GNSS fixes.
//! - [`yolo`]: a directory of YOLO-format detector output (one text file per frame) -> camera
//!   detection frames of one road-side camera.
//!
//! [`SensorFrame`]: infraloc_core::stream::SensorFrame
//! [`ImportReport`]: report::ImportReport

pub mod report;
pub mod sbp;
pub mod ti_radar;
pub mod yolo;
