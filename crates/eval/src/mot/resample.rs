//! Tracks and truth on one clock: a tracker reports at its scans' stamps (every sensor's own
//! instants), the simulator's truth comes at a fixed rate. Scoring them step by step on the
//! union of both clocks would count every track as false at every truth instant and vice versa;
//! [`resample_tracks`] puts each track on the truth's instants first, by linear interpolation
//! between two reports of the same track no further apart than a gap.

use std::collections::BTreeMap;

use infraloc_core::frames::Point2;

use super::data::ObjectRow;

/// Each track of `tracks` (rows of any order, ids compared as text) interpolated at every
/// instant of `times_s` that lies between two of its reports at most `max_gap_s` apart (an
/// instant exactly on a report takes it). Tentative flags and covariances are taken from the
/// earlier report. Rows come back in time order.
pub fn resample_tracks(tracks: &[ObjectRow], times_s: &[f64], max_gap_s: f64) -> Vec<ObjectRow> {
    let mut by_id: BTreeMap<&str, Vec<&ObjectRow>> = BTreeMap::new();
    for r in tracks {
        by_id.entry(r.id.as_str()).or_default().push(r);
    }
    let mut times: Vec<f64> = times_s.iter().copied().filter(|t| t.is_finite()).collect();
    times.sort_by(f64::total_cmp);
    times.dedup();
    let mut out = Vec::new();
    for rows in by_id.values_mut() {
        rows.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        let (Some(first), Some(last)) = (rows.first(), rows.last()) else { continue };
        let start = times.partition_point(|t| *t < first.t_s);
        let mut k = 0;
        for &t in times[start..].iter().take_while(|t| **t <= last.t_s) {
            while k + 1 < rows.len() && rows[k + 1].t_s <= t {
                k += 1;
            }
            let a = rows[k];
            if a.t_s == t {
                out.push(ObjectRow { t_s: t, ..a.clone() });
                continue;
            }
            let Some(b) = rows.get(k + 1) else { continue };
            if b.t_s - a.t_s > max_gap_s {
                continue;
            }
            let w = (t - a.t_s) / (b.t_s - a.t_s);
            let lerp = |p: f64, q: f64| p + w * (q - p);
            let position = Point2::new(
                lerp(a.position.x(), b.position.x()),
                lerp(a.position.y(), b.position.y()),
            );
            out.push(ObjectRow { t_s: t, position, ..a.clone() });
        }
    }
    out.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_are_interpolated_at_the_truth_instants_within_the_gap() {
        let tracks = vec![
            ObjectRow::new(0.03, "1", 0.0, 0.0),
            ObjectRow::new(0.13, "1", 1.0, 2.0),
            ObjectRow::new(0.90, "1", 9.0, 2.0), // after a 0.77 s gap
            ObjectRow::new(0.10, "2", 5.0, 5.0),
        ];
        let out = resample_tracks(&tracks, &[0.0, 0.1, 0.2, 0.5, 0.9], 0.3);
        let got: Vec<(f64, &str, f64, f64)> =
            out.iter().map(|r| (r.t_s, r.id.as_str(), r.position.x(), r.position.y())).collect();
        assert_eq!(got.len(), 3, "{got:?}");
        assert_eq!(got[0].0, 0.1);
        let one = got.iter().find(|g| g.1 == "1" && g.0 == 0.1).unwrap();
        assert!((one.2 - 0.7).abs() < 1e-12 && (one.3 - 1.4).abs() < 1e-12, "{one:?}");
        assert!(got.iter().any(|g| g.1 == "2" && g.0 == 0.1 && g.2 == 5.0));
        assert!(got.iter().any(|g| g.1 == "1" && g.0 == 0.9 && g.2 == 9.0));
        // Nothing in the gap (0.5 s) and nothing outside a track's span (0.0, 0.2 for "2").
        assert!(!got.iter().any(|g| g.0 == 0.5 || g.0 == 0.0));
    }
}
