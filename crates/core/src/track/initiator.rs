//! The initiator: a tentative track from each detection no track took, and confirmation M of N.
//!
//! A new track's position is the detection's (a radar return converted to ENU with its
//! first-order covariance), its velocity has mean 0 and the configured prior sigmas; a radar
//! return with a range rate then informs the radial velocity: one scalar Kalman update of the
//! velocity prior with `rdot = u . v` (`u` the unit line of sight from the radar). The thesis'
//! naive one-point initiation confirms a track on its first detection.

use crate::linalg::{Matrix, Vector};
use crate::time::Timestamp;
use crate::track::config::InitiatorConfig;
use crate::track::measurement::Measurement;
use crate::track::state::Motion;
use crate::track::track::{Track, TrackStatus};

/// Starts and confirms tracks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Initiator {
    cfg: InitiatorConfig,
    motion: Motion,
    one_point: bool,
}

impl Initiator {
    /// M-of-N initiation (`one_point = false`) or the thesis' one-point initiation, of tracks
    /// of the motion model `motion`.
    pub fn new(cfg: InitiatorConfig, motion: Motion, one_point: bool) -> Self {
        Self { cfg, motion, one_point }
    }

    /// A new track `id` from measurement `z` of sensor `sensor` at `stamp`.
    pub(crate) fn initiate(
        &self,
        z: &Measurement,
        id: u64,
        stamp: Timestamp,
        sensor: u16,
    ) -> Track {
        let mut v = Vector::<2>::zeros();
        let mut pv = Matrix::<2, 2>::from_diagonal(&Vector::<2>::new(
            self.cfg.vx_sigma_mps.powi(2),
            self.cfg.vy_sigma_mps.powi(2),
        ));
        if let Some((u, rate, var)) = z.radial() {
            let pu = pv * u;
            let s = u.dot(&pu) + var;
            let k = pu / s;
            v = k * rate;
            pv -= k * pu.transpose();
            pv = (pv + pv.transpose()) * 0.5;
        }
        let accel_var = self.cfg.accel_sigma_mps2.powi(2);
        let state = self.motion.initial_state(&z.position, &z.position_cov, &v, &pv, accel_var);
        let mut track = Track::new(id, state, stamp, sensor);
        if self.one_point {
            track.status = TrackStatus::Confirmed;
        }
        track
    }

    /// Confirms a tentative track with `confirm_hits` hits in its last `confirm_window` looks;
    /// `true` when it was confirmed now.
    pub fn confirm(&self, track: &mut Track) -> bool {
        if track.status == TrackStatus::Tentative
            && track.history.hits_in(self.cfg.confirm_window) >= self.cfg.confirm_hits
        {
            track.status = TrackStatus::Confirmed;
            return true;
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::Pose2;
    use crate::stream::SensorId;
    use crate::track::config::MotionConfig;
    use crate::track::detection::{Detection, DetectionMeasurement};

    fn radar(rate: Option<f64>) -> Measurement {
        let d = Detection {
            systematic_cov: None,
            stamp: Timestamp::ZERO,
            sensor: SensorId::new("r"),
            class: "unknown".into(),
            score: 1.0,
            measurement: DetectionMeasurement::Radar {
                // Looking north from the origin; a target 20 m ahead, 30 degrees left.
                enu_from_radar: Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2),
                range_m: 20.0,
                azimuth_rad: 30f64.to_radians(),
                range_rate_mps: rate,
                cov: Matrix::<3, 3>::from_diagonal(&Vector::<3>::new(0.25, 1e-4, 0.01)),
            },
        };
        Measurement::new(0, &d, None).unwrap()
    }

    #[test]
    fn a_range_rate_informs_the_radial_velocity_only() {
        let init = Initiator::new(
            InitiatorConfig::default(),
            Motion::new(&MotionConfig::default()),
            false,
        );
        let with = init.initiate(&radar(Some(-8.0)), 0, Timestamp::ZERO, 0);
        let without = init.initiate(&radar(None), 1, Timestamp::ZERO, 0);
        // Line of sight: 120 degrees from east.
        let u = Vector::<2>::new(120f64.to_radians().cos(), 120f64.to_radians().sin());
        let v = with.velocity();
        assert!((v.dot(&u) + 8.0).abs() < 0.05, "radial {}", v.dot(&u));
        assert!(v.dot(&Vector::<2>::new(-u[1], u[0])).abs() < 1e-9, "no tangential information");
        assert_eq!(without.velocity(), Vector::<2>::zeros());
        assert!(
            (with.position() - Vector::<2>::new(-10.0, 20.0 * 30f64.to_radians().cos())).norm()
                < 1e-9
        );
        assert_eq!(with.status, TrackStatus::Tentative);
        // The radial velocity variance shrank to about the range-rate variance.
        let (_, cov) = with.xy_vxvy();
        let pv = Matrix::<2, 2>::new(cov[(2, 2)], cov[(2, 3)], cov[(3, 2)], cov[(3, 3)]);
        assert!(u.dot(&(pv * u)) < 0.011);
    }

    #[test]
    fn one_point_initiation_confirms_at_birth() {
        let init =
            Initiator::new(InitiatorConfig::default(), Motion::new(&MotionConfig::default()), true);
        assert_eq!(
            init.initiate(&radar(None), 0, Timestamp::ZERO, 0).status,
            TrackStatus::Confirmed
        );
    }
}
