//! The ego vehicle's GNSS receiver (an RTK rover): the antenna's position (the lever arm from
//! the centre of mass is a real effect: a road-side camera sees the box, not the antenna) with
//! independent N(0, position_sigma_m) east and north errors, as a WGS84 fix.

use infraloc_core::frames::Point3;
use infraloc_core::geo::LocalTangentPlane;
use infraloc_core::stream::{FrameData, GnssFix};

use super::{Mount, SimSensor};
use crate::config::GnssConfig;
use crate::rng::{self, SimRng};
use crate::world::World;

/// The GNSS receiver as a [`SimSensor`].
pub(crate) struct GnssSensor {
    sigma_m: f64,
    mount: Mount,
}

impl GnssSensor {
    pub(crate) fn new(cfg: &GnssConfig, mount: Mount) -> Self {
        GnssSensor { sigma_m: cfg.position_sigma_m, mount }
    }
}

/// The antenna's true ENU position at time `t` (the mount on the ego body).
pub(crate) fn antenna_position(
    world: &World,
    mount: &Mount,
    t: f64,
) -> Point3<infraloc_core::frames::Enu> {
    mount.pose_at(world, t).position
}

impl SimSensor for GnssSensor {
    fn sample(&mut self, t: f64, world: &World, rng: &mut SimRng) -> Vec<FrameData> {
        let p = antenna_position(world, &self.mount, t);
        let (ex, ny) = (rng::normal(rng, self.sigma_m), rng::normal(rng, self.sigma_m));
        let enu = Point3::new(p.x() + ex, p.y() + ny, p.z());
        let ltp = LocalTangentPlane::new(world.origin);
        let position = ltp.ecef_from_enu(&enu).to_geodetic();
        vec![FrameData::Gnss(GnssFix { position, horizontal_sigma_m: self.sigma_m })]
    }
}
