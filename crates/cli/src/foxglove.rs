//! `locate ... --foxglove OUT.mcap` and `track ... --foxglove OUT.mcap`: the estimates CSV or the
//! tracks CSV a command has just written, also as a Foxglove MCAP file
//! ([`infraloc_io::foxglove`]). Topics:
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/infraloc/fix` | `foxglove.LocationFix` | each estimate's WGS84 position and covariance (Map panel) |
//! | `/tf` | `foxglove.FrameTransform` | `enu -> base_link` per estimate; `enu -> track/ID` per track row |
//! | `/infraloc/estimate` | `foxglove.SceneUpdate` | the estimate's 95 % covariance ellipse in `enu`, labelled with its status |
//! | `/infraloc/tracks` | `foxglove.SceneUpdate` | per scan, every track: a box of its class' size heading along its velocity, its 95 % ellipse and a label |
//!
//! `enu` is the log's local tangent plane (x east, y north), the frame of the CSVs.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Result, bail};
use infraloc_core::pack::ResolvedPack;
use infraloc_core::stream::TrackStatus;
use infraloc_io::atomic::refuse_output_over_input;
use infraloc_io::foxglove::{
    Color, CubePrimitive, FoxgloveWriter, FrameTransform, KeyValuePair, LocationFix, Pose,
    Quaternion, SceneEntity, SceneEntityDeletion, SceneUpdate, SpherePrimitive, TextPrimitive,
    Time, Vector3, covariance_ellipse,
};
use infraloc_io::tracks::TrackRow;

use crate::commands::EstimateRow;

/// The world frame of the scene: the log's ENU plane.
pub const WORLD_FRAME: &str = "enu";
/// The vehicle's frame (its centre of mass, x forward).
pub const VEHICLE_FRAME: &str = "base_link";
/// Topic of the estimates' fixes.
pub const FIX_TOPIC: &str = "/infraloc/fix";
/// Topic of the transforms.
pub const TF_TOPIC: &str = "/tf";
/// Topic of the estimate's ellipse.
pub const ESTIMATE_TOPIC: &str = "/infraloc/estimate";
/// Topic of the tracks.
pub const TRACKS_TOPIC: &str = "/infraloc/tracks";
/// Box drawn for a track whose class the pack does not size, m (length, width, height): a
/// marker, labelled as such, not a claimed extent.
pub const UNSIZED_BOX_M: [f64; 3] = [1.0, 1.0, 1.0];
/// Below this speed a track's heading is not drawn from its velocity (the direction of a
/// near-zero velocity is noise), m/s.
pub const MIN_HEADING_SPEED_MPS: f64 = 0.5;
/// Label font size, px (scale-invariant).
const LABEL_FONT_PX: f64 = 14.0;
/// Height of a label above the box, m.
const LABEL_LIFT_M: f64 = 0.5;
const NANOS_PER_SECOND: f64 = 1e9;

const CONFIRMED: Color = Color { r: 0.12, g: 0.47, b: 0.71, a: 0.8 };
const TENTATIVE: Color = Color { r: 0.6, g: 0.6, b: 0.6, a: 0.5 };
const COASTING: Color = Color { r: 1.0, g: 0.5, b: 0.05, a: 0.6 };
const ELLIPSE: Color = Color { r: 0.84, g: 0.15, b: 0.16, a: 0.35 };
const TEXT: Color = Color { r: 1.0, g: 1.0, b: 1.0, a: 1.0 };

/// The sizes (length, width, height, m) of the object classes the pack's cameras model, by class
/// name (the first camera that names a class gives its size).
pub fn class_sizes(pack: &ResolvedPack) -> BTreeMap<String, [f64; 3]> {
    let mut sizes = BTreeMap::new();
    for camera in pack.units.iter().filter_map(|unit| unit.camera.as_ref()) {
        for (name, c) in &camera.classes {
            sizes.entry(name.clone()).or_insert([c.length_m, c.width_m, c.height_m]);
        }
    }
    sizes
}

fn ellipse(pose_xy: (f64, f64), cov: [f64; 3]) -> Option<SpherePrimitive> {
    let (major, minor, yaw) = covariance_ellipse(cov)?;
    Some(SpherePrimitive {
        pose: Pose::planar(pose_xy.0, pose_xy.1, 0.0, yaw),
        size: Vector3 { x: major, y: minor, z: infraloc_io::foxglove::ELLIPSE_THICKNESS_M },
        color: ELLIPSE,
    })
}

fn label(x: f64, y: f64, z: f64, text: String) -> TextPrimitive {
    TextPrimitive {
        pose: Pose::planar(x, y, z, 0.0),
        billboard: true,
        font_size: LABEL_FONT_PX,
        scale_invariant: true,
        color: TEXT,
        text,
    }
}

/// Writes the estimates (`locate`'s CSV rows) to `out` as a Foxglove MCAP file; returns the
/// number of messages. `inputs` are refused as the output.
pub fn write_estimates(rows: &[EstimateRow], out: &Path, inputs: &[&Path]) -> Result<u64> {
    refuse_output_over_input(out, inputs)?;
    let mut w = FoxgloveWriter::create(out)?;
    for (i, r) in rows.iter().enumerate() {
        let values = [r.x_m, r.y_m, r.lat_deg, r.lon_deg, r.yaw_deg];
        if values.iter().any(|v| !v.is_finite()) {
            bail!(
                "estimate row {} (t_ns {}): a position or yaw is not finite; not written to {}",
                i + 1,
                r.t_ns,
                out.display()
            );
        }
        let t = Time::from_nanos(r.t_ns);
        let cov = [r.var_x_m2, r.cov_xy_m2, r.var_y_m2];
        w.location_fix(FIX_TOPIC, &LocationFix::new(t, VEHICLE_FRAME, r.lat_deg, r.lon_deg, cov))?;
        w.frame_transform(
            TF_TOPIC,
            &FrameTransform {
                timestamp: t,
                parent_frame_id: WORLD_FRAME.into(),
                child_frame_id: VEHICLE_FRAME.into(),
                translation: Vector3 { x: r.x_m, y: r.y_m, z: 0.0 },
                rotation: Quaternion::from_yaw(r.yaw_deg.to_radians()),
            },
        )?;
        let mut e = SceneEntity::new(t, WORLD_FRAME, "estimate", Time::default());
        e.spheres.extend(ellipse((r.x_m, r.y_m), cov));
        let status = r.status.map_or_else(|| "unknown".to_string(), |s| s.to_string());
        let hpl = r.hpl_m.map_or_else(String::new, |h| format!(", HPL {h:.2} m"));
        e.texts.push(label(r.x_m, r.y_m, LABEL_LIFT_M, format!("{status}{hpl}")));
        e.metadata.push(KeyValuePair { key: "status".into(), value: status });
        w.scene_update(
            ESTIMATE_TOPIC,
            t,
            &SceneUpdate { deletions: Vec::new(), entities: vec![e] },
        )?;
    }
    Ok(w.finish()?)
}

/// Writes the tracks (`track`'s CSV rows, grouped by their time: one scene update per scan,
/// replacing the previous scan's tracks) to `out` as a Foxglove MCAP file; `sizes` gives the
/// box of each class ([`class_sizes`]; others get [`UNSIZED_BOX_M`]). Returns the number of
/// messages.
pub fn write_tracks(
    rows: &[TrackRow],
    sizes: &BTreeMap<String, [f64; 3]>,
    out: &Path,
    inputs: &[&Path],
) -> Result<u64> {
    refuse_output_over_input(out, inputs)?;
    let mut w = FoxgloveWriter::create(out)?;
    let mut i = 0;
    while i < rows.len() {
        let t_s = rows[i].t;
        let end = rows[i..].iter().position(|r| r.t != t_s).map_or(rows.len(), |n| i + n);
        let t = Time::from_nanos((t_s * NANOS_PER_SECOND).round() as i64);
        // Every entity older than this scan goes: the update lists every live track.
        let mut update = SceneUpdate {
            deletions: vec![SceneEntityDeletion { timestamp: t, kind: 1, id: String::new() }],
            entities: Vec::new(),
        };
        for r in &rows[i..end] {
            let [x, y, vx, vy] = r.state;
            let speed = vx.hypot(vy);
            let yaw = if speed >= MIN_HEADING_SPEED_MPS { vy.atan2(vx) } else { 0.0 };
            let sized = sizes.get(&r.class);
            let [l, wd, h] = sized.copied().unwrap_or(UNSIZED_BOX_M);
            let color = match r.status {
                TrackStatus::Confirmed => CONFIRMED,
                TrackStatus::Coasting => COASTING,
                TrackStatus::Tentative => TENTATIVE,
            };
            let mut e = SceneEntity::new(t, WORLD_FRAME, format!("track/{}", r.track_id), t);
            e.lifetime = Time::default();
            e.cubes.push(CubePrimitive {
                pose: Pose::planar(x, y, 0.5 * h, yaw),
                size: Vector3 { x: l, y: wd, z: h },
                color,
            });
            e.spheres.extend(ellipse((x, y), [r.cov[(0, 0)], r.cov[(0, 1)], r.cov[(1, 1)]]));
            let marker = if sized.is_some() { "" } else { " (size unknown)" };
            let text =
                format!("{} {} {}{marker}, {speed:.1} m/s", r.track_id, r.class, r.status.as_str());
            e.texts.push(label(x, y, h + LABEL_LIFT_M, text));
            e.metadata.push(KeyValuePair { key: "class".into(), value: r.class.clone() });
            e.metadata.push(KeyValuePair { key: "status".into(), value: r.status.as_str().into() });
            update.entities.push(e);
            w.frame_transform(
                TF_TOPIC,
                &FrameTransform {
                    timestamp: t,
                    parent_frame_id: WORLD_FRAME.into(),
                    child_frame_id: format!("track/{}", r.track_id),
                    translation: Vector3 { x, y, z: 0.0 },
                    rotation: Quaternion::from_yaw(yaw),
                },
            )?;
        }
        w.scene_update(TRACKS_TOPIC, t, &update)?;
        i = end;
    }
    Ok(w.finish()?)
}
