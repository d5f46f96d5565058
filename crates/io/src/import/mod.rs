//! Importers: other tools' files -> [`SensorFrame`](infraloc_core::stream::SensorFrame)s.
//!
//! - [`yolo`]: a directory of YOLO-format detector output (one text file per frame) -> camera
//!   detection frames of one road-side camera.

pub mod yolo;
