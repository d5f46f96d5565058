//! `[road]`: the carriageway geometry.

use serde::{Deserialize, Serialize};

use infraloc_core::config::Check;

use crate::error::SimError;

/// `[road]`: a carriageway of `lanes` lanes, all in the direction of travel, along a reference
/// line (the carriageway's centre line) made of straight and circular segments. The line starts
/// at the ENU origin; stations before 0 and after the last segment extend it straight.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct RoadConfig {
    /// Number of lanes (numbered from the right: lane 1 is the rightmost). Default 2.
    #[serde(default = "RoadConfig::default_lanes")]
    pub lanes: u32,
    /// Lane width, m. Default 3.66 (12 ft, thesis 3.2).
    #[serde(default = "RoadConfig::default_lane_width_m")]
    pub lane_width_m: f64,
    /// Compass heading of the road at its start, degrees clockwise from North. Default 90 (East).
    #[serde(default = "RoadConfig::default_start_heading_deg")]
    pub start_heading_deg: f64,
    /// The segments, in order (`[[road.segments]]`, each with a `kind`).
    pub segments: Vec<SegmentConfig>,
}

impl RoadConfig {
    serde_defaults! {
        fn default_lanes() -> u32 = 2;
        fn default_lane_width_m() -> f64 = 3.66;
        fn default_start_heading_deg() -> f64 = 90.0;
    }

    /// Checks every key of `[road]`.
    pub(crate) fn check(&self) -> Result<(), SimError> {
        let r = Check::at("road");
        if self.lanes == 0 {
            return Err(r.fail("lanes", "must be >= 1").into());
        }
        r.positive("lane_width_m", self.lane_width_m)?;
        r.finite("start_heading_deg", self.start_heading_deg)?;
        if self.segments.is_empty() {
            return Err(r.fail("segments", "needs at least one segment").into());
        }
        for (i, s) in self.segments.iter().enumerate() {
            let sv = r.child(&format!("segments[{i}]"));
            match *s {
                SegmentConfig::Straight { length_m } => sv.positive("length_m", length_m)?,
                SegmentConfig::Arc { length_m, radius_m, .. } => {
                    sv.positive("length_m", length_m)?;
                    sv.positive("radius_m", radius_m)?;
                    let half_road = 0.5 * self.lanes as f64 * self.lane_width_m;
                    if radius_m <= half_road + 1.0 {
                        return Err(sv
                            .fail(
                                "radius_m",
                                format!("{radius_m} m is too tight for the carriageway"),
                            )
                            .into());
                    }
                    if length_m / radius_m >= 1.9 * std::f64::consts::PI {
                        return Err(sv
                            .fail("length_m", "an arc must turn by less than 342 degrees")
                            .into());
                    }
                }
            }
        }
        Ok(())
    }
}

/// One road segment: `kind = "straight"` or `kind = "arc"`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum SegmentConfig {
    /// A straight segment.
    Straight {
        /// Length along the reference line, m.
        length_m: f64,
    },
    /// A circular arc.
    Arc {
        /// Length along the reference line, m.
        length_m: f64,
        /// Radius of the reference line, m.
        radius_m: f64,
        /// Which way it turns.
        direction: TurnDirection,
    },
}

/// Direction of an arc.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TurnDirection {
    /// Counter-clockwise seen from above.
    Left,
    /// Clockwise seen from above.
    Right,
}
