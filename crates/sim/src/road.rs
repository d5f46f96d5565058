//! Road geometry: a reference line of straight and circular segments in the ENU plane, with
//! stations (arc length, m) and signed lateral offsets (left positive).

use infraloc_core::angle::{wrap_angle, yaw_from_heading_deg};

use crate::config::{RoadConfig, SegmentConfig, TurnDirection};

/// Length of the straight extensions before station 0 and after the last segment, m.
const EXTENSION_M: f64 = 1.0e5;

#[derive(Debug, Clone, Copy)]
struct Segment {
    /// Station of the segment start, m.
    s0: f64,
    /// Length, m.
    len: f64,
    /// Start point (ENU), m.
    p0: [f64; 2],
    /// Start yaw (CCW from East), rad (unwrapped).
    h0: f64,
    /// Signed curvature (left positive), 1/m.
    k: f64,
}

impl Segment {
    fn pose(&self, u: f64) -> ([f64; 2], f64) {
        if self.k == 0.0 {
            let (s, c) = self.h0.sin_cos();
            ([self.p0[0] + u * c, self.p0[1] + u * s], self.h0)
        } else {
            let h = self.h0 + self.k * u;
            (
                [
                    self.p0[0] + (h.sin() - self.h0.sin()) / self.k,
                    self.p0[1] - (h.cos() - self.h0.cos()) / self.k,
                ],
                h,
            )
        }
    }

    /// (local arc length of the closest point, clamped to the segment; distance).
    fn project(&self, p: [f64; 2]) -> (f64, f64) {
        let u = if self.k == 0.0 {
            let (s, c) = self.h0.sin_cos();
            (p[0] - self.p0[0]) * c + (p[1] - self.p0[1]) * s
        } else {
            let r = 1.0 / self.k;
            let cx = self.p0[0] - r * self.h0.sin();
            let cy = self.p0[1] + r * self.h0.cos();
            let phi = (p[1] - cy).atan2(p[0] - cx);
            let h = if self.k > 0.0 {
                phi + std::f64::consts::FRAC_PI_2
            } else {
                phi - std::f64::consts::FRAC_PI_2
            };
            let h_mid = self.h0 + self.k * 0.5 * self.len;
            0.5 * self.len + wrap_angle(h - h_mid) / self.k
        };
        let u = u.clamp(0.0, self.len);
        let (q, _) = self.pose(u);
        (u, ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
    }
}

/// The road: reference line, lanes.
#[derive(Debug, Clone)]
pub(crate) struct Road {
    segments: Vec<Segment>,
    lanes: u32,
    lane_width: f64,
}

impl Road {
    pub(crate) fn new(cfg: &RoadConfig) -> Self {
        let h0 = yaw_from_heading_deg(cfg.start_heading_deg);
        let mut segments = Vec::with_capacity(cfg.segments.len() + 2);
        let (s, c) = h0.sin_cos();
        segments.push(Segment {
            s0: -EXTENSION_M,
            len: EXTENSION_M,
            p0: [-EXTENSION_M * c, -EXTENSION_M * s],
            h0,
            k: 0.0,
        });
        let mut p = [0.0, 0.0];
        let mut h = h0;
        let mut s0 = 0.0;
        for seg in &cfg.segments {
            let (len, k) = match *seg {
                SegmentConfig::Straight { length_m } => (length_m, 0.0),
                SegmentConfig::Arc { length_m, radius_m, direction } => (
                    length_m,
                    match direction {
                        TurnDirection::Left => 1.0 / radius_m,
                        TurnDirection::Right => -1.0 / radius_m,
                    },
                ),
            };
            let sg = Segment { s0, len, p0: p, h0: h, k };
            let (pe, he) = sg.pose(len);
            segments.push(sg);
            p = pe;
            h = he;
            s0 += len;
        }
        segments.push(Segment { s0, len: EXTENSION_M, p0: p, h0: h, k: 0.0 });
        Road { segments, lanes: cfg.lanes, lane_width: cfg.lane_width_m }
    }

    fn segment_at(&self, s: f64) -> &Segment {
        let i = self.segments.partition_point(|g| g.s0 <= s).saturating_sub(1);
        &self.segments[i]
    }

    /// Reference-line point, yaw (unwrapped) and signed curvature at station `s`.
    pub(crate) fn pose(&self, s: f64) -> ([f64; 2], f64, f64) {
        let g = self.segment_at(s);
        let (p, h) = g.pose(s - g.s0);
        (p, h, g.k)
    }

    /// The ENU point at station `s`, lateral offset `d` (left positive).
    pub(crate) fn point(&self, s: f64, d: f64) -> [f64; 2] {
        let (p, h, _) = self.pose(s);
        let (sn, cs) = h.sin_cos();
        [p[0] - d * sn, p[1] + d * cs]
    }

    /// Road yaw (wrapped) at station `s`.
    pub(crate) fn yaw(&self, s: f64) -> f64 {
        wrap_angle(self.pose(s).1)
    }

    /// Station and lateral offset (left positive) of an ENU point; `hint` (the previous station)
    /// breaks ties where the road passes near itself.
    pub(crate) fn project(&self, p: [f64; 2], hint: f64) -> (f64, f64) {
        let mut best = (f64::INFINITY, 0.0);
        for g in &self.segments {
            let (u, dist) = g.project(p);
            let s = g.s0 + u;
            let cost = dist + if (s - hint).abs() > 50.0 { 1.0e3 } else { 0.0 };
            if cost < best.0 {
                best = (cost, s);
            }
        }
        let s = best.1;
        let (q, h, _) = self.pose(s);
        let d = -(p[0] - q[0]) * h.sin() + (p[1] - q[1]) * h.cos();
        (s, d)
    }

    /// Lateral offset of the centre of `lane` (1 = rightmost), m.
    pub(crate) fn lane_offset(&self, lane: f64) -> f64 {
        -0.5 * self.lanes as f64 * self.lane_width + (lane - 0.5) * self.lane_width
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn road(segs: Vec<SegmentConfig>) -> Road {
        Road::new(&RoadConfig {
            lanes: 2,
            lane_width_m: 3.66,
            start_heading_deg: 90.0,
            segments: segs,
        })
    }

    #[test]
    fn straight_and_arc_geometry() {
        let r = road(vec![
            SegmentConfig::Straight { length_m: 100.0 },
            SegmentConfig::Arc {
                length_m: 50.0 * std::f64::consts::FRAC_PI_2,
                radius_m: 50.0,
                direction: TurnDirection::Left,
            },
        ]);
        let (p, h, _) = r.pose(50.0);
        assert!((p[0] - 50.0).abs() < 1e-9 && p[1].abs() < 1e-9 && h.abs() < 1e-12);
        // End of the quarter circle: (150, 50), heading north.
        let (p, h, k) = r.pose(100.0 + 50.0 * std::f64::consts::FRAC_PI_2);
        assert!((p[0] - 150.0).abs() < 1e-9 && (p[1] - 50.0).abs() < 1e-9, "{p:?}");
        assert!((h - std::f64::consts::FRAC_PI_2).abs() < 1e-12 && k == 0.0);
        // Before the start: straight extension.
        let (p, _, _) = r.pose(-10.0);
        assert!((p[0] + 10.0).abs() < 1e-9);
        // Offsets: left positive.
        let q = r.point(50.0, 2.0);
        assert!((q[1] - 2.0).abs() < 1e-12);
        assert!((r.lane_offset(1.0) + 1.83).abs() < 1e-12);
        // Projection round trip on the arc, both sides.
        for (s, d) in [(120.0, 1.5), (160.0, -3.0), (30.0, -1.83), (-5.0, 0.4), (300.0, 2.0)] {
            let q = r.point(s, d);
            let (s2, d2) = r.project(q, s);
            assert!((s2 - s).abs() < 1e-6 && (d2 - d).abs() < 1e-6, "{s} {d} -> {s2} {d2}");
        }
    }

    #[test]
    fn right_arc_projection() {
        let r = road(vec![SegmentConfig::Arc {
            length_m: 200.0,
            radius_m: 150.0,
            direction: TurnDirection::Right,
        }]);
        for (s, d) in [(10.0, 1.0), (100.0, -2.0), (190.0, 5.0)] {
            let q = r.point(s, d);
            let (s2, d2) = r.project(q, s);
            assert!((s2 - s).abs() < 1e-6 && (d2 - d).abs() < 1e-6, "{s} {d} -> {s2} {d2}");
        }
        assert!(r.yaw(100.0) < 0.0);
    }
}
