//! The road-side poles as built: each pole's pose from its station and offset, and its sensors'
//! mounts with the installation errors the site plan does not know (`mount_error_sigma_deg`,
//! `mount_error_sigma_m`: a camera's yaw, pitch and roll and lever arm, a radar's boresight yaw
//! and lever arm, each off by a seeded normal draw). The scenario's keys are the nominal
//! installation (what an integrator's pack config says); the sensors observe from the as-built
//! one.

use infraloc_core::frames::{Enu, Pole, Pose3};

use crate::config::{PoleConfig, RadarConfig, RoadsideCameraConfig, ScenarioConfig};
use crate::rng::{self, stream};
use crate::world::World;

/// A pole as built.
#[derive(Debug, Clone)]
pub(crate) struct InstalledPole {
    /// The pole's body pose (on the ground at its foot, yawed by `yaw_deg`).
    pub enu_from_pole: Pose3<Enu, Pole>,
    /// Its camera with the as-built mount, pitch and roll.
    pub camera: Option<RoadsideCameraConfig>,
    /// Its radar with the as-built mount.
    pub radar: Option<RadarConfig>,
}

/// The body pose of pole `p` (on the ground at its station and offset, yawed by `yaw_deg`).
pub(crate) fn enu_from_pole(world: &World, p: &PoleConfig) -> Pose3<Enu, Pole> {
    let foot = world.road.point(p.s_m, p.offset_m);
    Pose3::from_planar(foot[0], foot[1], 0.0, p.yaw_deg.to_radians())
}

/// Every pole of `cfg` as built (the draws of pole `i` come from its own stream, camera first:
/// yaw, pitch, roll, x, y, z; then radar: yaw, x, y).
pub(crate) fn installed_poles(cfg: &ScenarioConfig, world: &World) -> Vec<InstalledPole> {
    cfg.poles
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut rng = rng::rng_for(cfg.seed, stream::INSTALL + i as u64);
            let (deg, m) = (p.mount_error_sigma_deg, p.mount_error_sigma_m);
            let camera = p.camera.as_ref().map(|c| {
                let mut c = c.clone();
                c.mount.yaw_deg += rng::normal(&mut rng, deg);
                c.pitch_deg += rng::normal(&mut rng, deg);
                c.roll_deg += rng::normal(&mut rng, deg);
                c.mount.x_m += rng::normal(&mut rng, m);
                c.mount.y_m += rng::normal(&mut rng, m);
                c.mount.z_m += rng::normal(&mut rng, m);
                c
            });
            let radar = p.radar.as_ref().map(|r| {
                let mut r = r.clone();
                r.mount.yaw_deg += rng::normal(&mut rng, deg);
                r.mount.x_m += rng::normal(&mut rng, m);
                r.mount.y_m += rng::normal(&mut rng, m);
                r
            });
            InstalledPole { enu_from_pole: enu_from_pole(world, p), camera, radar }
        })
        .collect()
}

/// The ENU point `[x, y]` (m) of station `s_m` and lateral offset `offset_m` (left positive) on
/// `scenario`'s road, and the road's direction there (rad, counter-clockwise from East): where a
/// site plan puts a pole and which way the road runs past it.
///
/// ```
/// let sc = infraloc_sim::Scenario::embedded("active-single-lane").unwrap();
/// let at = infraloc_sim::road_at(&sc);
/// assert_eq!(at(50.0, -8.16), ([50.0, -8.16], 0.0)); // the road runs due East from the origin
/// ```
pub fn road_at(scenario: &crate::Scenario) -> impl Fn(f64, f64) -> ([f64; 2], f64) + use<> {
    let road = crate::road::Road::new(&scenario.config().road);
    move |s, d| (road.point(s, d), infraloc_core::angle::wrap_angle(road.yaw(s)))
}
