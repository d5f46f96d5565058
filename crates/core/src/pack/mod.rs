//! A multi smart sensor pack (MSSP): its config ([`config`]: `MSSP.toml`) and the front-ends
//! that turn its road-side sensors' frames into the [`Scan`](crate::track::Scan)s the tracker
//! takes ([`camera`]: boxes -> ground positions; [`radar`]: returns -> radar detections).
//!
//! [`Pack`] holds one front-end per configured sensor; [`Pack::scan`] converts one
//! [`SensorFrame`] and says what it made of it ([`FrameOutcome`]); [`PackStats`] counts the
//! outcomes over a run. Nothing here is an error: a dropped box is a counted [`DropReason`], a
//! frame of an unknown sensor id is [`FrameOutcome::Unconfigured`].
//!
//! ```
//! use infraloc_core::config;
//! use infraloc_core::pack::{FrameOutcome, Pack, PackConfig, PackStats};
//! use infraloc_core::stream::{BoxDetection, FrameData, PixelBox, SensorFrame, SensorId};
//! use infraloc_core::time::Timestamp;
//!
//! let text = r#"
//! id = "mssp1"
//! origin = { lat_deg = 30.6, lon_deg = -96.3, height_m = 100.0 }
//! objects.car = { length_m = 4.5, width_m = 1.8, height_m = 1.5 }
//! [[unit]]
//! id = "rsu1"
//! position_m = [0.0, -4.5, 0.0]
//! [unit.camera]
//! id = "cam1"
//! intrinsics = { fx = 1400.0, fy = 1400.0, cx = 960.0, cy = 540.0, width = 1920, height = 1080 }
//! ## Looking east, level: optical z = east, x = south, y = down.
//! pose = { rotation = [0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0], camera_centre_m = [0.0, -4.5, 5.5] }
//! edge_sigma_px = 2.0
//! classes = ["car"]
//! "#;
//! let pack = Pack::new(config::load::<PackConfig>(text).unwrap().resolve_inline().unwrap());
//! let car = BoxDetection {
//!     class: "car".into(),
//!     score: 0.9,
//!     bbox: PixelBox { u_min: 900.0, v_min: 560.0, u_max: 1020.0, v_max: 700.0 },
//! };
//! let frame = SensorFrame {
//!     stamp: Timestamp::from_nanos(0),
//!     sensor: SensorId::new("cam1"),
//!     data: FrameData::CameraDetections(vec![car]),
//! };
//! let mut stats = PackStats::default();
//! let outcome = pack.scan(&frame);
//! stats.record(&outcome);
//! let FrameOutcome::Scan(o) = outcome else { panic!("a configured camera") };
//! assert_eq!(o.scan.detections.len(), 1);
//! assert_eq!(stats.sensors[&SensorId::new("cam1")].detections, 1);
//! ```

pub mod camera;
pub mod config;
pub mod contact;
pub mod outcome;
pub mod radar;
pub mod resolved;

use std::collections::BTreeMap;

pub use camera::CameraFrontEnd;
pub use config::{PackConfig, PackFiles, ResolvedPack};
pub use outcome::{DropCounts, DropReason, FrameOutcome, PackStats, ScanOutcome, SensorStats};
pub use radar::{RadarFrontEnd, detection_position_enu, radar_position_enu};

use crate::geo::Geodetic;
use crate::passive::Method;
use crate::stream::{FrameData, SensorFrame, SensorId};

/// A pack's front-ends, one per configured camera and radar (one verb: scans).
#[derive(Debug, Clone, PartialEq)]
pub struct Pack {
    id: String,
    origin: Geodetic,
    cameras: BTreeMap<SensorId, CameraFrontEnd>,
    radars: BTreeMap<SensorId, RadarFrontEnd>,
}

impl Pack {
    /// The front-ends of a resolved pack, infraloc's method (sensor ids are unique: the config
    /// checked them).
    pub fn new(resolved: ResolvedPack) -> Self {
        Self::with_method(resolved, Method::Infraloc)
    }

    /// The front-ends of a resolved pack for `method`: [`Method::Thesis`] gives the cameras the
    /// thesis' constant covariance without border or contact-point handling
    /// ([`camera`]); the radars are the same for both methods.
    pub fn with_method(resolved: ResolvedPack, method: Method) -> Self {
        let mut cameras = BTreeMap::new();
        let mut radars = BTreeMap::new();
        for u in resolved.units {
            if let Some(c) = u.camera {
                cameras.insert(c.id.clone(), CameraFrontEnd::with_method(c, method));
            }
            if let Some(r) = u.radar {
                radars.insert(r.id.clone(), RadarFrontEnd::new(r));
            }
        }
        Pack { id: resolved.id, origin: resolved.origin, cameras, radars }
    }

    /// The pack's id.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// The WGS84 origin of the pack's ENU frame (the frame of every detection).
    pub fn origin(&self) -> Geodetic {
        self.origin
    }

    /// The camera front-ends, by sensor id.
    pub fn cameras(&self) -> &BTreeMap<SensorId, CameraFrontEnd> {
        &self.cameras
    }

    /// The radar front-ends, by sensor id.
    pub fn radars(&self) -> &BTreeMap<SensorId, RadarFrontEnd> {
        &self.radars
    }

    /// Converts one frame: camera detections of a configured camera and radar objects or points
    /// of a configured radar become a [`FrameOutcome::Scan`]; the same kinds from any other id
    /// are [`FrameOutcome::Unconfigured`]; other kinds are [`FrameOutcome::NotDetections`].
    pub fn scan(&self, frame: &SensorFrame) -> FrameOutcome {
        let unconfigured =
            || FrameOutcome::Unconfigured { sensor: frame.sensor.clone(), kind: frame.data.kind() };
        match &frame.data {
            FrameData::CameraDetections(boxes) => match self.cameras.get(&frame.sensor) {
                Some(fe) => FrameOutcome::Scan(fe.convert(frame.stamp, boxes)),
                None => unconfigured(),
            },
            FrameData::RadarObjects(objects) => match self.radars.get(&frame.sensor) {
                Some(fe) => {
                    FrameOutcome::Scan(fe.convert(frame.stamp, objects.iter().map(|o| &o.point)))
                }
                None => unconfigured(),
            },
            FrameData::RadarPoints(points) => match self.radars.get(&frame.sensor) {
                Some(fe) => FrameOutcome::Scan(fe.convert(frame.stamp, points)),
                None => unconfigured(),
            },
            _ => FrameOutcome::NotDetections,
        }
    }
}

#[cfg(test)]
mod tests;
