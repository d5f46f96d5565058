//! What the front-ends return besides the detections: why a box or return was dropped (an
//! outcome, never an error), per scan and accumulated over a run in [`PackStats`].

use std::collections::BTreeMap;

use crate::stream::SensorId;
use crate::track::Scan;

/// Why a front-end dropped a box or a radar return.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DropReason {
    /// A box with a NaN or infinite edge or score, or a zero or negative width or height.
    InvalidBox,
    /// A class the camera does not keep (`classes`).
    ClassNotKept,
    /// A score below `min_score`.
    LowScore,
    /// A box wholly outside the image.
    OutsideImage,
    /// A box cut by the image border, with `border = "drop"`.
    BorderCut,
    /// A box whose bottom-centre ray does not meet the road plane in front of the camera (at or
    /// above the horizon), or whose bottom-centre pixel the lens model cannot undistort (far
    /// outside the image, beyond the distortion model's fold).
    AboveHorizon,
    /// A radar return with a NaN or infinite range, azimuth or (when used) radial velocity, or a
    /// negative range.
    InvalidReturn,
    /// A radar return outside the field of view.
    OutsideFov,
    /// A radar return beyond `max_range_m`.
    BeyondRange,
    /// A measurement whose covariance came out degenerate (not positive definite or not
    /// finite): a pixel at the fold of the distortion model, a zero-range return.
    Degenerate,
}

impl DropReason {
    /// Every reason, in the order of [`DropCounts::iter`].
    pub const ALL: [DropReason; 10] = [
        DropReason::InvalidBox,
        DropReason::ClassNotKept,
        DropReason::LowScore,
        DropReason::OutsideImage,
        DropReason::BorderCut,
        DropReason::AboveHorizon,
        DropReason::InvalidReturn,
        DropReason::OutsideFov,
        DropReason::BeyondRange,
        DropReason::Degenerate,
    ];

    /// A short snake-case name, for reports.
    pub fn name(self) -> &'static str {
        match self {
            DropReason::InvalidBox => "invalid_box",
            DropReason::ClassNotKept => "class_not_kept",
            DropReason::LowScore => "low_score",
            DropReason::OutsideImage => "outside_image",
            DropReason::BorderCut => "border_cut",
            DropReason::AboveHorizon => "above_horizon",
            DropReason::InvalidReturn => "invalid_return",
            DropReason::OutsideFov => "outside_fov",
            DropReason::BeyondRange => "beyond_range",
            DropReason::Degenerate => "degenerate",
        }
    }
}

/// How many boxes or returns were dropped, per reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DropCounts {
    counts: [usize; DropReason::ALL.len()],
}

impl DropCounts {
    /// Counts one drop.
    pub fn add(&mut self, reason: DropReason) {
        self.counts[reason as usize] += 1;
    }

    /// The drops of one reason.
    pub fn get(&self, reason: DropReason) -> usize {
        self.counts[reason as usize]
    }

    /// All drops.
    pub fn total(&self) -> usize {
        self.counts.iter().sum()
    }

    /// `(reason, count)` for every reason (zeros included), in [`DropReason::ALL`] order.
    pub fn iter(&self) -> impl Iterator<Item = (DropReason, usize)> + '_ {
        DropReason::ALL.iter().map(|r| (*r, self.get(*r)))
    }

    /// Adds another set of counts.
    pub fn merge(&mut self, other: &DropCounts) {
        for (a, b) in self.counts.iter_mut().zip(other.counts) {
            *a += b;
        }
    }
}

/// One sensor frame through its front-end: the scan for the tracker and what was dropped.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanOutcome {
    /// The detections kept (possibly none: the sensor looked and saw nothing usable).
    pub scan: Scan,
    /// The boxes or returns dropped, per reason.
    pub dropped: DropCounts,
    /// Boxes kept with an inflated covariance because the image border cut them.
    pub inflated: usize,
}

impl ScanOutcome {
    pub(crate) fn empty(scan: Scan) -> Self {
        ScanOutcome { scan, dropped: DropCounts::default(), inflated: 0 }
    }
}

/// What [`super::Pack::scan`] made of one sensor frame.
#[derive(Debug, Clone, PartialEq)]
pub enum FrameOutcome {
    /// Detections of a configured camera or radar.
    Scan(ScanOutcome),
    /// Camera detections or radar returns from a sensor id the pack has no front-end of that
    /// kind for (an unknown camera id, a radar frame under a camera's id): skipped and counted,
    /// since a log may hold sensors of other packs.
    Unconfigured {
        /// The frame's sensor id.
        sensor: SensorId,
        /// The frame's payload kind (`camera_detections`, `radar_objects`, ...).
        kind: &'static str,
    },
    /// A frame that is not a road-side detection (CAN, IMU, GNSS, sign camera): not the
    /// pack's.
    NotDetections,
}

/// One sensor's totals in [`PackStats`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SensorStats {
    /// Frames converted.
    pub frames: usize,
    /// Detections produced.
    pub detections: usize,
    /// Of those, inflated as cut by the border.
    pub inflated: usize,
    /// Drops per reason.
    pub dropped: DropCounts,
}

/// Totals over a run (one verb: counts), for reports.
///
/// ```
/// use infraloc_core::pack::{FrameOutcome, PackStats};
/// use infraloc_core::stream::SensorId;
/// let mut stats = PackStats::default();
/// stats.record(&FrameOutcome::Unconfigured { sensor: SensorId::new("cam9"), kind: "camera_detections" });
/// stats.record(&FrameOutcome::NotDetections);
/// assert_eq!(stats.unconfigured[&SensorId::new("cam9")], 1);
/// assert_eq!(stats.not_detections, 1);
/// ```
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct PackStats {
    /// Per configured sensor.
    pub sensors: BTreeMap<SensorId, SensorStats>,
    /// Frames from sensor ids the pack does not configure (for that kind), per id.
    pub unconfigured: BTreeMap<SensorId, usize>,
    /// Frames that were not road-side detections.
    pub not_detections: usize,
}

impl PackStats {
    /// Counts one frame's outcome.
    pub fn record(&mut self, outcome: &FrameOutcome) {
        match outcome {
            FrameOutcome::Scan(o) => {
                let s = self.sensors.entry(o.scan.sensor.clone()).or_default();
                s.frames += 1;
                s.detections += o.scan.detections.len();
                s.inflated += o.inflated;
                s.dropped.merge(&o.dropped);
            }
            FrameOutcome::Unconfigured { sensor, .. } => {
                *self.unconfigured.entry(sensor.clone()).or_default() += 1;
            }
            FrameOutcome::NotDetections => self.not_detections += 1,
        }
    }

    /// All drops over all sensors, per reason.
    pub fn dropped(&self) -> DropCounts {
        let mut d = DropCounts::default();
        for s in self.sensors.values() {
            d.merge(&s.dropped);
        }
        d
    }
}
