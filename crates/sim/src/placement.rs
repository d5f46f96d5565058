//! Virtual signs placed along a given trajectory (e.g. a real drive's reference pose): the
//! sign layout of an experiment whose sensors are then synthesised with
//! [`crate::observe::observe_along`].
//!
//! ```
//! use infraloc_core::stream::TruthState;
//! use infraloc_core::time::Timestamp;
//! use infraloc_sim::placement::{VirtualSigns, place_signs};
//! // 100 m due East.
//! let route: Vec<TruthState> = (0..=10)
//!     .map(|k| TruthState { stamp: Timestamp::from_nanos(k), x_m: 10.0 * k as f64, y_m: 0.0,
//!                           yaw_rad: 0.0, speed_mps: 10.0, yaw_rate_radps: 0.0 })
//!     .collect();
//! let p = VirtualSigns { first_m: 20.0, spacing_m: 42.0, offset_right_m: 4.0,
//!     center_height_m: 2.0, code_width_m: 0.4, code_height_m: 0.4, retroreflector: true,
//!     id_prefix: "c0de".into(), survey_sigma_m: 0.01 };
//! let signs = place_signs(&route, &p);
//! assert_eq!(signs.len(), 2); // at 20 m and 62 m
//! assert_eq!(signs[1].id, "c0de0002");
//! assert!((signs[1].position.x() - 62.0).abs() < 1e-9 && (signs[1].position.y() + 4.0).abs() < 1e-9);
//! ```

use infraloc_core::frames::Point3;
use infraloc_core::stream::{Facing, SignLandmark, TruthState};
use serde::{Deserialize, Serialize};

/// Placement of the virtual signs along the reference route (the `[signs]` table of an
/// experiment's sensors file, e.g. `crates/eval/config/comma2k19-sensors.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VirtualSigns {
    /// Path length from the start of the drive to the first sign, m.
    pub first_m: f64,
    /// Path length between signs, m.
    pub spacing_m: f64,
    /// Lateral offset to the right of the reference path, m.
    pub offset_right_m: f64,
    /// Height of the code centre above the road, m.
    pub center_height_m: f64,
    /// Code width, m.
    pub code_width_m: f64,
    /// Code height, m.
    pub code_height_m: f64,
    /// Whether the signs carry a trihedral radar retro-reflector.
    pub retroreflector: bool,
    /// Lower-case hex id prefix; sign k (from 0) is `format!("{prefix}{:04x}", k + 1)`.
    pub id_prefix: String,
    /// 1-sigma horizontal error of the surveyed positions in the estimator's map, m.
    pub survey_sigma_m: f64,
}

/// Signs every `spacing_m` of path length along `reference`, `offset_right_m` to its right,
/// facing the oncoming car (against the direction of travel there). Returns the true signs.
pub fn place_signs(reference: &[TruthState], p: &VirtualSigns) -> Vec<SignLandmark> {
    let mut out = Vec::new();
    if reference.len() < 2 || p.spacing_m.is_nan() || p.spacing_m <= 0.0 {
        return out;
    }
    let mut next = p.first_m;
    let mut s0 = 0.0;
    for w in reference.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let len = (b.x_m - a.x_m).hypot(b.y_m - a.y_m);
        while len > 0.0 && next <= s0 + len {
            let f = (next - s0) / len;
            let x = a.x_m + f * (b.x_m - a.x_m);
            let y = a.y_m + f * (b.y_m - a.y_m);
            let yaw = (b.y_m - a.y_m).atan2(b.x_m - a.x_m);
            let (s, c) = yaw.sin_cos();
            let k = out.len();
            out.push(SignLandmark {
                id: format!("{}{:04x}", p.id_prefix, k + 1),
                position: Point3::new(
                    x + p.offset_right_m * s,
                    y - p.offset_right_m * c,
                    p.center_height_m,
                ),
                code_width_m: p.code_width_m,
                code_height_m: p.code_height_m,
                facing: Facing::from_yaw_rad(yaw + std::f64::consts::PI),
                retroreflector: p.retroreflector,
            });
            next += p.spacing_m;
        }
        s0 += len;
    }
    out
}

/// Path length of a trajectory (the sum of its straight segments), m.
pub fn path_length(reference: &[TruthState]) -> f64 {
    reference.windows(2).map(|w| (w[1].x_m - w[0].x_m).hypot(w[1].y_m - w[0].y_m)).sum()
}
