//! Configuration of the multi-target tracker: plain serde data, unknown keys rejected, validated
//! once by [`TrackerConfig::validate`] (a [`crate::config::Config`]). Every key is documented in
//! `examples/config/tracker.toml`; units are in the key names. An empty file is the default
//! `infraloc` tracker.
//!
//! ```
//! use infraloc_core::config;
//! use infraloc_core::track::{Association, Method, TrackerConfig};
//! let c: TrackerConfig = config::load("method = \"thesis\"").unwrap();
//! assert_eq!(c.association(), Association::Nn);
//! let d: TrackerConfig = config::load("").unwrap();
//! assert_eq!((d.method, d.association()), (Method::Infraloc, Association::Gnn));
//! assert!(config::load::<TrackerConfig>("gate_sigma = 3").is_err()); // unknown key
//! ```

use serde::{Deserialize, Serialize};

use crate::config::{Check, Config};
use crate::error::Error;
pub use crate::track::config_motion::{CtrvConfig, ImmConfig};

/// Which tracker runs: infraloc's (GNN by default, each detection's own covariance, M-of-N
/// confirmation) or the thesis' as printed (section 4: nearest neighbour, a constant position R
/// ([`ThesisConfig::position_sigma_m`]) instead of each detection's covariance — radar
/// detections become positions too, their range rate unused — and naive one-point initiation,
/// a track confirmed on its first detection).
pub use crate::method::Method;

/// How detections are associated to tracks inside each cluster of the gating graph.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Association {
    /// Global nearest neighbour: the optimal one-to-one assignment (`assoc::gnn`).
    Gnn,
    /// Nearest neighbour: each track takes its nearest gated detection, which several tracks
    /// may share (the thesis', `assoc::nn`).
    Nn,
    /// Joint probabilistic data association: each track is updated with every gated
    /// detection weighted by its marginal association probability (`assoc::jpda`).
    Jpda,
}

/// The per-track motion model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum MotionKind {
    /// Constant velocity `[x, vx, y, vy]`, piecewise-white acceleration noise.
    #[default]
    Cv,
    /// Constant acceleration `[x, vx, ax, y, vy, ay]`, piecewise-white jerk noise.
    Ca,
    /// Constant turn rate and velocity `[x, vx, y, vy, omega]` (EKF), `[motion.ctrv]`.
    Ctrv,
    /// The interacting multiple model of CV and CTRV, `[motion.imm]`.
    Imm,
}

/// The motion model and its noise (per axis).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionConfig {
    /// `cv` (default), `ca`, `ctrv` or `imm`.
    pub model: MotionKind,
    /// Constant velocity: acceleration sigma along east, m/s^2.
    pub accel_sigma_x_mps2: f64,
    /// Constant velocity: acceleration sigma along north, m/s^2.
    pub accel_sigma_y_mps2: f64,
    /// Constant acceleration: jerk sigma along east, m/s^3.
    pub jerk_sigma_x_mps3: f64,
    /// Constant acceleration: jerk sigma along north, m/s^3.
    pub jerk_sigma_y_mps3: f64,
    /// CTRV (`model = "ctrv"`).
    pub ctrv: CtrvConfig,
    /// The IMM of CV and CTRV (`model = "imm"`).
    pub imm: ImmConfig,
}

impl Default for MotionConfig {
    fn default() -> Self {
        // Road users: a car braking or accelerating moderately (about 0.2 g); the same
        // manoeuvre started or ended within about a second (jerk).
        Self {
            model: MotionKind::Cv,
            accel_sigma_x_mps2: 2.0,
            accel_sigma_y_mps2: 2.0,
            jerk_sigma_x_mps3: 2.0,
            jerk_sigma_y_mps3: 2.0,
            ctrv: CtrvConfig::default(),
            imm: ImmConfig::default(),
        }
    }
}

/// Track initiation and confirmation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitiatorConfig {
    /// Prior sigma of a new track's east velocity, m/s (its mean is 0).
    pub vx_sigma_mps: f64,
    /// Prior sigma of a new track's north velocity, m/s (its mean is 0).
    pub vy_sigma_mps: f64,
    /// Constant acceleration only: prior sigma of a new track's acceleration on each axis,
    /// m/s^2 (its mean is 0).
    pub accel_sigma_mps2: f64,
    /// M of M-of-N: hits needed among the last `confirm_window` looks to confirm.
    pub confirm_hits: usize,
    /// N of M-of-N: the looks considered (at most 32).
    pub confirm_window: usize,
}

impl Default for InitiatorConfig {
    fn default() -> Self {
        // 20 m/s covers urban traffic in either direction; 3 of 4 looks confirm in 0.3-0.4 s at
        // 10 Hz while two clutter hits in a row are rare.
        Self {
            vx_sigma_mps: 20.0,
            vy_sigma_mps: 20.0,
            accel_sigma_mps2: 3.0,
            confirm_hits: 3,
            confirm_window: 4,
        }
    }
}

/// Track deletion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeleterConfig {
    /// Consecutive misses that delete a tentative track.
    pub tentative_misses: usize,
    /// Consecutive misses that delete a confirmed (coasting) track that has been hit at least
    /// as often; a track with fewer hits is deleted after as many misses as hits (at least
    /// `tentative_misses`).
    pub coast_misses: usize,
    /// A track whose position sigma (square root of the largest eigenvalue of its 2x2 position
    /// covariance) exceeds this is deleted, m.
    pub max_position_sigma_m: f64,
}

impl Default for DeleterConfig {
    fn default() -> Self {
        Self { tentative_misses: 2, coast_misses: 10, max_position_sigma_m: 10.0 }
    }
}

/// Track-to-track duplicate merging (`track::merger`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MergerConfig {
    /// Merge duplicate confirmed tracks (`infraloc` only; the thesis method never merges). Off by
    /// default (see [`MergerConfig::default`]).
    pub enabled: bool,
    /// Chi-square probability of the test on the difference of two tracks' `[x, y, vx, vy]`
    /// (4 degrees of freedom), (0, 1).
    pub gate_probability: f64,
    /// How long a pair must pass the test on every step to be merged, s (>= 0).
    pub agreement_s: f64,
    /// Registration error of one road-side sensor's calibration, added to the test on each
    /// position axis of each track when the two tracks' last detections came from different
    /// sensors, m
    /// (1 sigma, >= 0).
    pub registration_sigma_m: f64,
}

impl Default for MergerConfig {
    fn default() -> Self {
        // 0.99: one object's two tracks pass each step with probability 0.99. 0.3 s of
        // agreement (4-5 frames of a 15 fps camera, 6 scans of a 20 Hz radar) before merging, so
        // two road users side by side for an instant are not; with the 0.2-0.3 s a duplicate
        // needs to be confirmed and a restart of the agreement when one step fails the test, it
        // is gone within the 1 s a spurious track may last (issue 9).
        // Registration: road-side calibrations from a drive-through are off by decimetres to
        // metres (thesis 4.5, cameras 1 and 4); the test can absorb at most what keeps two road
        // users in adjacent lanes of the narrowest width in use (3.0 m, 10 ft urban lanes) two
        // on position alone: 3.0^2 / (2 sigma^2) > chi2_4(0.99) = 13.28, sigma < 0.58 m.
        // Off by default: on the drive-through calibration it removes the long duplicates, but
        // with a well calibrated pack the camera front-end's own bias (about 2.4 m on the base
        // station) makes merged duplicates reappear and pull the kept track (measured, session 6:
        // HOTA 0.48 -> 0.30, track NEES 82 -> 1000 over 10 single-lane seeds).
        Self {
            enabled: false,
            gate_probability: 0.99,
            agreement_s: 0.3,
            registration_sigma_m: REGISTRATION_SIGMA_M,
        }
    }
}

/// JPDA's physical parameters (used with `association = "jpda"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct JpdaConfig {
    /// Probability that a sensor detects a target it looks at, (0, 1].
    pub detection_probability: f64,
    /// Expected false detections per m^2 of road per scan (> 0).
    pub clutter_density_per_m2: f64,
}

impl Default for JpdaConfig {
    fn default() -> Self {
        Self { detection_probability: 0.9, clutter_density_per_m2: 1e-4 }
    }
}

/// The thesis method's constant measurement noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThesisConfig {
    /// Sigma of every position measurement on each axis, m (R = sigma^2 I).
    pub position_sigma_m: f64,
}

impl Default for ThesisConfig {
    fn default() -> Self {
        Self { position_sigma_m: 1.0 }
    }
}

/// The tracker's configuration (every key documented in `examples/config/tracker.toml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerConfig {
    /// `infraloc` (default) or `thesis`.
    pub method: Method,
    /// `gnn`, `nn` or `jpda`; unset: `gnn` for `infraloc`, `nn` for `thesis` (which allows
    /// nothing else).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub association: Option<Association>,
    /// Chi-square gate probability of a detection's innovation, (0, 1).
    pub gate_probability: GateProbability,
    /// Uncertainty of the detections' stamps about the true sampling time, s (1 sigma; >= 0).
    pub stamp_sigma_s: StampSigma,
    /// Motion model noise.
    pub motion: MotionConfig,
    /// Initiation and confirmation.
    pub initiator: InitiatorConfig,
    /// Deletion.
    pub deleter: DeleterConfig,
    /// Duplicate merging.
    pub merger: MergerConfig,
    /// JPDA parameters.
    pub jpda: JpdaConfig,
    /// The thesis method's constant R.
    pub thesis: ThesisConfig,
}

/// The chi-square gate probability (default 0.99), a newtype so its default lives in one place.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct GateProbability(pub f64);

impl Default for GateProbability {
    fn default() -> Self {
        GateProbability(0.99)
    }
}

/// The stamp uncertainty of road-side detections (default 0.03 s), a newtype so its default
/// lives in one place. Road-side poles without PTP keep their clocks to tens of milliseconds
/// (docs/design.md 6) and their detectors' latency jitters by about 10 ms; what the calibration
/// does not estimate (a camera's clock offset) is carried as noise along the motion: a stamp
/// off by `dt` places a car at speed `v` off by `v dt` along its path. Since an offset is
/// shared by all of a sensor's detections, a track reports it as systematic too
/// (`v v^T sigma^2` in `Track::systematic_cov`). The thesis method ignores it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct StampSigma(pub f64);

impl Default for StampSigma {
    fn default() -> Self {
        StampSigma(0.03)
    }
}

/// Largest `stamp_sigma_s`, s: a sensor whose stamps are a second off is not synchronised but
/// broken (the pack's `time_offset_s` is where a known offset goes).
pub const MAX_STAMP_SIGMA_S: f64 = 1.0;

/// Default `merger.registration_sigma_m`, m (see [`MergerConfig::default`]).
pub const REGISTRATION_SIGMA_M: f64 = 0.5;

/// Largest `merger.agreement_s`, s: tracks agreeing for a minute are one object; a longer wait
/// is a typo.
pub const MAX_AGREEMENT_S: f64 = 60.0;

/// The most looks an M-of-N window may span (the hit history is a 32-bit mask).
pub const MAX_CONFIRM_WINDOW: usize = 32;

impl TrackerConfig {
    /// The association in force (the configured one, or the method's default).
    pub fn association(&self) -> Association {
        match (self.association, self.method) {
            (Some(a), _) => a,
            (None, Method::Infraloc) => Association::Gnn,
            (None, Method::Thesis) => Association::Nn,
        }
    }
}

impl Config for TrackerConfig {
    fn validate(&self) -> Result<(), Error> {
        let top = Check::at("");
        if self.method == Method::Thesis && self.association() != Association::Nn {
            return Err(top.fail("association", "the thesis method associates by `nn` only"));
        }
        top.in_open_range("gate_probability", self.gate_probability.0, 0.0, 1.0)?;
        top.in_range("stamp_sigma_s", self.stamp_sigma_s.0, 0.0, MAX_STAMP_SIGMA_S)?;
        let m = Check::at("motion");
        m.positive("accel_sigma_x_mps2", self.motion.accel_sigma_x_mps2)?;
        m.positive("accel_sigma_y_mps2", self.motion.accel_sigma_y_mps2)?;
        m.positive("jerk_sigma_x_mps3", self.motion.jerk_sigma_x_mps3)?;
        m.positive("jerk_sigma_y_mps3", self.motion.jerk_sigma_y_mps3)?;
        self.motion.ctrv.check(&m.child("ctrv"))?;
        self.motion.imm.check(&m.child("imm"))?;
        let i = Check::at("initiator");
        i.positive("vx_sigma_mps", self.initiator.vx_sigma_mps)?;
        i.positive("vy_sigma_mps", self.initiator.vy_sigma_mps)?;
        i.positive("accel_sigma_mps2", self.initiator.accel_sigma_mps2)?;
        i.at_least("confirm_hits", self.initiator.confirm_hits, 1)?;
        i.at_least("confirm_window", self.initiator.confirm_window, self.initiator.confirm_hits)?;
        if self.initiator.confirm_window > MAX_CONFIRM_WINDOW {
            return Err(i.fail(
                "confirm_window",
                format!("must be <= {MAX_CONFIRM_WINDOW}, got {}", self.initiator.confirm_window),
            ));
        }
        let d = Check::at("deleter");
        d.at_least("tentative_misses", self.deleter.tentative_misses, 1)?;
        d.at_least("coast_misses", self.deleter.coast_misses, 1)?;
        d.positive("max_position_sigma_m", self.deleter.max_position_sigma_m)?;
        let g = Check::at("merger");
        g.in_open_range("gate_probability", self.merger.gate_probability, 0.0, 1.0)?;
        g.in_range("agreement_s", self.merger.agreement_s, 0.0, MAX_AGREEMENT_S)?;
        g.non_negative("registration_sigma_m", self.merger.registration_sigma_m)?;
        let j = Check::at("jpda");
        j.in_left_open_range("detection_probability", self.jpda.detection_probability, 0.0, 1.0)?;
        j.positive("clutter_density_per_m2", self.jpda.clutter_density_per_m2)?;
        Check::at("thesis").positive("position_sigma_m", self.thesis.position_sigma_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config;

    #[test]
    fn the_example_file_loads_and_equals_the_defaults_it_documents() {
        let text = include_str!("../../../../examples/config/tracker.toml");
        let c: TrackerConfig = config::load(text).unwrap();
        assert_eq!(c.association(), Association::Gnn);
        let defaults = TrackerConfig { association: Some(Association::Gnn), ..Default::default() };
        assert_eq!(c, defaults);
    }

    #[test]
    fn bad_values_name_their_key() {
        let cases = [
            ("method = \"thesis\"\nassociation = \"gnn\"", "association"),
            ("gate_probability = 1.0", "gate_probability"),
            ("stamp_sigma_s = -0.01", "stamp_sigma_s"),
            ("[initiator]\nconfirm_hits = 4\nconfirm_window = 3", "initiator.confirm_window"),
            ("[initiator]\nconfirm_hits = 3\nconfirm_window = 40", "initiator.confirm_window"),
            ("[deleter]\nmax_position_sigma_m = -1", "deleter.max_position_sigma_m"),
            ("[jpda]\ndetection_probability = 0", "jpda.detection_probability"),
            ("[merger]\nagreement_s = -1", "merger.agreement_s"),
            ("[merger]\ngate_probability = 0", "merger.gate_probability"),
            ("[motion]\naccel_sigma_x_mps2 = nan", "motion.accel_sigma_x_mps2"),
        ];
        for (text, key) in cases {
            match config::load::<TrackerConfig>(text) {
                Err(Error::Config { key: k, .. }) => assert_eq!(k, key, "{text}"),
                other => panic!("{text}: expected an error at {key}, got {other:?}"),
            }
        }
        assert!(matches!(
            config::load::<TrackerConfig>("[deleter]\ncoast_frames = 3"),
            Err(Error::ConfigParse(_))
        ));
    }
}
