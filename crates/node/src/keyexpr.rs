//! The key expressions of live mode: one fact, one place.
//!
//! | What | Key expression | Publisher |
//! |---|---|---|
//! | a sensor's frames | `infraloc/<region>/sensors/<sensor_id>` | `infraloc replay`, a sensor driver |
//! | a pack's tracks, every scan | `infraloc/<region>/<pack_id>/tracks` | `infraloc node mssp` |
//! | a vehicle's estimate | `infraloc/<region>/vehicle/<vehicle_id>/estimate` | `infraloc node vehicle` |
//!
//! A region is one chunk of the key space (a stretch of road, a district): a vehicle
//! subscribes to `infraloc/<region>/*/tracks` for each region it is in, and a Zenoh router only
//! forwards a region's keys to the sessions that subscribed to them. Every id is one key chunk,
//! an `infraloc_wire` id (1 to 64 ASCII letters, digits, `-`, `_`, `.`:
//! `infraloc_wire::schema::check_id`), and a pack id is neither `sensors` nor `vehicle` (the
//! chunks the other keys use at its place). The track and estimate keys are `infraloc_wire`'s
//! ([`infraloc_wire::tracks_key_expr`], [`infraloc_wire::vehicle_key_expr`]).

use crate::error::NodeError;

/// The first chunk of every key.
pub const ROOT: &str = "infraloc";
/// The chunk after the region that introduces a sensor id.
pub const SENSORS: &str = "sensors";
/// The chunk after the region that introduces a vehicle id.
pub const VEHICLE: &str = "vehicle";
/// The last chunk of a pack's track key.
pub const TRACKS: &str = "tracks";

/// Checks that `id` can stand as one key chunk (an `infraloc_wire` id); `what` names it.
pub fn check_chunk(what: &str, id: &str) -> Result<(), NodeError> {
    infraloc_wire::schema::check_id(what, id)
        .map_err(|e| NodeError::KeyExpr { key: id.to_string(), message: e.to_string() })
}

/// `infraloc/<region>/sensors/<sensor_id>`.
pub fn sensor_key(region: &str, sensor: &str) -> Result<String, NodeError> {
    check_chunk("a region", region)?;
    check_chunk("a sensor id", sensor)?;
    Ok(format!("{ROOT}/{region}/{SENSORS}/{sensor}"))
}

/// `infraloc/<region>/sensors/*`: every sensor of a region (what a replay publishes).
pub fn all_sensors_key(region: &str) -> Result<String, NodeError> {
    check_chunk("a region", region)?;
    Ok(format!("{ROOT}/{region}/{SENSORS}/*"))
}

/// `infraloc/<region>/<pack_id>/tracks`.
pub fn tracks_key(region: &str, pack: &str) -> Result<String, NodeError> {
    check_pack_id(pack)?;
    Ok(infraloc_wire::tracks_key_expr(region, pack)?)
}

/// `infraloc/<region>/*/tracks`: every pack of a region.
pub fn all_tracks_key(region: &str) -> Result<String, NodeError> {
    check_chunk("a region", region)?;
    Ok(format!("{ROOT}/{region}/*/{TRACKS}"))
}

/// `infraloc/<region>/vehicle/<vehicle_id>/estimate`.
pub fn estimate_key(region: &str, vehicle: &str) -> Result<String, NodeError> {
    Ok(infraloc_wire::vehicle_key_expr(region, vehicle)?)
}

/// A pack id: one chunk, and not one of the chunks other keys use at its place.
pub fn check_pack_id(pack: &str) -> Result<(), NodeError> {
    check_chunk("a pack id", pack)?;
    if pack == SENSORS || pack == VEHICLE {
        return Err(NodeError::KeyExpr {
            key: pack.to_string(),
            message: format!("a pack id may not be `{SENSORS}` or `{VEHICLE}`"),
        });
    }
    Ok(())
}

/// The sensor id at the end of a sensor key (`None` if `key` is not one).
pub fn sensor_of(key: &str) -> Option<&str> {
    let mut parts = key.split('/');
    match (parts.next(), parts.next(), parts.next(), parts.next(), parts.next()) {
        (Some(ROOT), Some(_), Some(SENSORS), Some(id), None) => Some(id),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_built_and_parsed_back() {
        let k = sensor_key("i95", "cam_a").unwrap();
        assert_eq!(k, "infraloc/i95/sensors/cam_a");
        assert_eq!(sensor_of(&k), Some("cam_a"));
        assert_eq!(sensor_of("infraloc/i95/p1/tracks"), None);
        assert_eq!(tracks_key("i95", "p1").unwrap(), "infraloc/i95/p1/tracks");
        assert_eq!(estimate_key("i95", "ego").unwrap(), "infraloc/i95/vehicle/ego/estimate");
    }

    #[test]
    fn bad_chunks_are_refused() {
        for bad in ["", "a/b", "a*", "$x", "a b", "q?"] {
            assert!(sensor_key("r", bad).is_err(), "{bad:?}");
            assert!(sensor_key(bad, "s").is_err(), "{bad:?}");
        }
        assert!(tracks_key("r", "sensors").is_err());
        assert!(tracks_key("r", "vehicle").is_err());
    }
}
