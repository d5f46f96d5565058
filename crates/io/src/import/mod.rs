//! Importers: recordings made by other tools turned into infraloc sensor logs (MCAP, see
//! [`crate::log`]). Each importer maps what it can to [`SensorFrame`]s and lists what it could
//! not (counted by type in an [`ImportReport`]); an unmappable message is never fatal.
//!
//! [`SensorFrame`]: infraloc_core::stream::SensorFrame
//! [`ImportReport`]: report::ImportReport

pub mod report;
pub mod sbp;
pub mod ti_radar;
