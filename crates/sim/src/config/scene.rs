//! `[clutter]` and `[[traffic]]`: the rest of the scene (stationary scatterers, other cars).

use serde::{Deserialize, Serialize};

use infraloc_core::config::Check;

use super::MPH;
use crate::error::SimError;

/// Most scatterers one clutter row may hold.
pub const MAX_CLUTTER_ROW: u32 = 100_000;

/// `[clutter]`: stationary radar scatterers (isotropic RCS).
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct ClutterConfig {
    /// Rows of evenly spaced scatterers: poles, guard-rail posts (`[[clutter.rows]]`).
    pub rows: Vec<ClutterRow>,
    /// Single scatterers (`[[clutter.points]]`).
    pub points: Vec<ClutterPoint>,
}

/// What a scatterer is, shared by rows and single points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ScattererSpec {
    pub offset_m: f64,
    pub height_m: f64,
    pub rcs_dbsm: f64,
    pub extent_m: f64,
}

impl ScattererSpec {
    fn check(&self, v: &Check) -> Result<(), SimError> {
        v.finite("offset_m", self.offset_m)?;
        v.finite("height_m", self.height_m)?;
        v.finite("rcs_dbsm", self.rcs_dbsm)?;
        Ok(v.non_negative("extent_m", self.extent_m)?)
    }
}

serde_defaults! {
    fn default_clutter_height_m() -> f64 = 1.0;
    fn default_clutter_extent_m() -> f64 = 0.2;
}

/// Declares a clutter entry: its own keys, then the scatterer keys rows and points share
/// (`offset_m`, `height_m`, `rcs_dbsm`, `extent_m`, documented and defaulted once here), and its
/// `spec()`.
macro_rules! clutter_entry {
    (
        $(#[$meta:meta])*
        pub struct $ty:ident {
            $( $(#[$fmeta:meta])* pub $field:ident : $ftype:ty, )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
        #[serde(deny_unknown_fields)]
        #[non_exhaustive]
        pub struct $ty {
            $( $(#[$fmeta])* pub $field: $ftype, )*
            /// Lateral offset, m, left positive.
            pub offset_m: f64,
            /// Height of the scattering centre above the ground, m. Default 1.
            #[serde(default = "default_clutter_height_m")]
            pub height_m: f64,
            /// RCS, dBsm.
            pub rcs_dbsm: f64,
            /// Extent along the road over which its points spread, m. Default 0.2.
            #[serde(default = "default_clutter_extent_m")]
            pub extent_m: f64,
        }

        impl $ty {
            pub(crate) fn spec(&self) -> ScattererSpec {
                ScattererSpec {
                    offset_m: self.offset_m,
                    height_m: self.height_m,
                    rcs_dbsm: self.rcs_dbsm,
                    extent_m: self.extent_m,
                }
            }
        }
    };
}

clutter_entry! {
    /// One `[[clutter.rows]]` entry.
    pub struct ClutterRow {
        /// A label ("pole", "rail", ...), for humans only.
        #[serde(default)]
        pub label: String,
        /// Station of the first scatterer, m.
        pub first_s_m: f64,
        /// Spacing, m.
        pub spacing_m: f64,
        /// Number of scatterers.
        pub count: u32,
    }
}

clutter_entry! {
    /// One `[[clutter.points]]` entry.
    pub struct ClutterPoint {
        /// A label, for humans only.
        #[serde(default)]
        pub label: String,
        /// Station, m.
        pub s_m: f64,
    }
}

impl ClutterConfig {
    /// Checks every key of `[clutter]`.
    pub(crate) fn check(&self) -> Result<(), SimError> {
        for (i, row) in self.rows.iter().enumerate() {
            let cv = Check::at(format!("clutter.rows[{i}]"));
            cv.finite("first_s_m", row.first_s_m)?;
            if row.count > 1 {
                cv.positive("spacing_m", row.spacing_m)?;
            }
            if row.count > MAX_CLUTTER_ROW {
                return Err(cv
                    .fail("count", format!("more than {MAX_CLUTTER_ROW} scatterers"))
                    .into());
            }
            row.spec().check(&cv)?;
        }
        for (i, p) in self.points.iter().enumerate() {
            let cv = Check::at(format!("clutter.points[{i}]"));
            cv.finite("s_m", p.s_m)?;
            p.spec().check(&cv)?;
        }
        Ok(())
    }
}

/// Direction of another vehicle relative to the road's direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TrafficDirection {
    /// Drives in the direction of increasing station.
    #[default]
    Same,
    /// Drives towards decreasing station.
    Oncoming,
}

/// One `[[traffic]]` entry: a road user (a car, a truck, a cyclist, a pedestrian, a stationary
/// RTK base station, ...) moving at constant speed along the road from time 0, in a lane
/// (`lane`) or at a lateral offset (`offset_m`, e.g. along the kerb), optionally moving sideways
/// once (`lateral_move`: a lane change, or a pedestrian crossing the road).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct TrafficConfig {
    /// Lane (1 = rightmost; may be outside `1..=lanes` for a parallel road). Give exactly one of
    /// `lane` / `offset_m`.
    #[serde(default)]
    pub lane: Option<i32>,
    /// Lateral offset of its centre, m, left positive (instead of `lane`).
    #[serde(default)]
    pub offset_m: Option<f64>,
    /// Station at time 0, m.
    pub start_s_m: f64,
    /// Speed, mph (exactly one of `speed_mph` / `speed_mps`).
    #[serde(default)]
    pub speed_mph: Option<f64>,
    /// Speed, m/s.
    #[serde(default)]
    pub speed_mps: Option<f64>,
    /// Direction. Default `"same"`.
    #[serde(default)]
    pub direction: TrafficDirection,
    /// Class label the road-side detectors report (`car`, `truck`, `pedestrian`, `cyclist`,
    /// `base_station`, ...). Default `"car"`.
    #[serde(default = "TrafficConfig::default_class")]
    pub class: String,
    /// RCS, dBsm. Default 10.
    #[serde(default = "TrafficConfig::default_rcs_dbsm")]
    pub rcs_dbsm: f64,
    /// Length of its box, m; the radar's points spread over it. Default 4.5.
    #[serde(default = "TrafficConfig::default_length_m")]
    pub length_m: f64,
    /// Width of its box, m. Default 1.8.
    #[serde(default = "TrafficConfig::default_width_m")]
    pub width_m: f64,
    /// Height of its box (ground to roof), m. Default 1.5.
    #[serde(default = "TrafficConfig::default_box_height_m")]
    pub box_height_m: f64,
    /// Height of the radar scattering centre, m. Default 0.6.
    #[serde(default = "TrafficConfig::default_height_m")]
    pub height_m: f64,
    /// One sideways move (`lateral_move = { start_t_s, duration_s, to_lane | to_offset_m }`).
    /// Default: none.
    #[serde(default)]
    pub lateral_move: Option<LateralMoveConfig>,
}

/// A road user's sideways move: from `start_t_s` its lateral offset blends (quintic smoothstep)
/// to the centre of `to_lane` or to `to_offset_m` over `duration_s`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct LateralMoveConfig {
    /// Time the move starts, s.
    pub start_t_s: f64,
    /// Duration, s.
    pub duration_s: f64,
    /// Target lane (exactly one of `to_lane` / `to_offset_m`).
    #[serde(default)]
    pub to_lane: Option<i32>,
    /// Target lateral offset, m, left positive.
    #[serde(default)]
    pub to_offset_m: Option<f64>,
}

impl TrafficConfig {
    serde_defaults! {
        pub(crate) fn default_rcs_dbsm() -> f64 = 10.0;
        pub(crate) fn default_length_m() -> f64 = 4.5;
        pub(crate) fn default_height_m() -> f64 = 0.6;
        pub(crate) fn default_width_m() -> f64 = 1.8;
        pub(crate) fn default_box_height_m() -> f64 = 1.5;
        pub(crate) fn default_class() -> String = "car".to_string();
    }

    /// The speed in m/s. Valid after validation.
    pub fn speed(&self) -> f64 {
        self.speed_mps.or(self.speed_mph.map(|m| m * MPH)).unwrap_or(0.0)
    }

    /// Checks every key of traffic entry `i`.
    pub(crate) fn check(&self, i: usize) -> Result<(), SimError> {
        let cv = Check::at(format!("traffic[{i}]"));
        match (self.lane, self.offset_m) {
            (Some(_), None) => {}
            (None, Some(d)) => cv.finite("offset_m", d)?,
            _ => return Err(cv.fail("lane", "give exactly one of `lane`, `offset_m`").into()),
        }
        cv.finite("start_s_m", self.start_s_m)?;
        match (self.speed_mph, self.speed_mps) {
            (Some(x), None) => cv.non_negative("speed_mph", x)?,
            (None, Some(x)) => cv.non_negative("speed_mps", x)?,
            _ => {
                return Err(cv
                    .fail("speed_mph", "give exactly one of `speed_mph`, `speed_mps`")
                    .into());
            }
        }
        if self.class.trim().is_empty() {
            return Err(cv.fail("class", "must not be empty").into());
        }
        cv.finite("rcs_dbsm", self.rcs_dbsm)?;
        cv.non_negative("length_m", self.length_m)?;
        cv.non_negative("width_m", self.width_m)?;
        cv.non_negative("box_height_m", self.box_height_m)?;
        if let Some(m) = &self.lateral_move {
            let mv = cv.child("lateral_move");
            mv.finite("start_t_s", m.start_t_s)?;
            mv.positive("duration_s", m.duration_s)?;
            match (m.to_lane, m.to_offset_m) {
                (Some(_), None) => {}
                (None, Some(d)) => mv.finite("to_offset_m", d)?,
                _ => {
                    return Err(mv
                        .fail("to_lane", "give exactly one of `to_lane`, `to_offset_m`")
                        .into());
                }
            }
        }
        Ok(cv.finite("height_m", self.height_m)?)
    }
}
