//! GeoJSON (RFC 7946) sign database reader.

use std::path::Path;

use geojson::feature::Id;
use geojson::{GeoJson, GeometryValue, JsonObject, JsonValue};

use super::{Facing, RawSign, SignRecord, locate, parse_facing_text, signs_error};
use crate::error::IoError;

/// The properties a sign feature may carry.
const KNOWN_PROPERTIES: &[&str] = &[
    "id",
    "code_width_m",
    "code_height_m",
    "facing_deg",
    "facing",
    "sign_type",
    "retroreflector",
    "height_m",
];

/// Tolerance for a height given both as third coordinate and as property.
const HEIGHT_AGREEMENT_M: f64 = 1e-3;

/// Parses a GeoJSON FeatureCollection of Point features into located records.
pub(crate) fn parse(path: &Path, text: &str) -> Result<Vec<(String, SignRecord)>, IoError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let geojson: GeoJson = serde_json::from_str(text)
        .map_err(|source| IoError::Json { path: path.to_path_buf(), source })?;
    let collection = match geojson {
        GeoJson::FeatureCollection(fc) => fc,
        GeoJson::Feature(_) => {
            return Err(signs_error(
                path,
                "file",
                "expected a GeoJSON FeatureCollection, found a single Feature \
                 (wrap it in {\"type\": \"FeatureCollection\", \"features\": [...]})",
            ));
        }
        GeoJson::Geometry(g) => {
            return Err(signs_error(
                path,
                "file",
                format!(
                    "expected a GeoJSON FeatureCollection of Point features, found a bare {} geometry",
                    g.value.type_name()
                ),
            ));
        }
    };
    let mut out = Vec::with_capacity(collection.features.len());
    for (i, feature) in collection.features.iter().enumerate() {
        let base = format!("features[{i}]");
        let empty = JsonObject::new();
        let props = feature.properties.as_ref().unwrap_or(&empty);
        // The id first, so that every later message can name it.
        let id = feature_id(props, feature.id.as_ref()).map_err(|m| signs_error(path, &base, m))?;
        let location = locate(&base, id.as_deref());
        let raw = parse_feature(props, feature.geometry.as_ref().map(|g| &g.value), id)
            .map_err(|m| signs_error(path, &location, m))?;
        let record = raw.finish().map_err(|m| signs_error(path, &location, m))?;
        out.push((location, record));
    }
    Ok(out)
}

/// The raw id: the `id` property, else a string Feature `id` member.
fn feature_id(props: &JsonObject, member: Option<&Id>) -> Result<Option<String>, String> {
    match props.get("id") {
        Some(JsonValue::String(s)) => Ok(Some(s.clone())),
        Some(JsonValue::Null) | None => match member {
            Some(Id::String(s)) => Ok(Some(s.clone())),
            Some(Id::Number(n)) => Err(format!(
                "field `id`: the Feature id member is the number {n}; give the code id as a \
                 hex string property, e.g. \"properties\": {{\"id\": \"{n}\"}}"
            )),
            None => Err("missing field `id` (the code's hex id, a string property)".to_owned()),
        },
        Some(JsonValue::Number(n)) => Err(format!(
            "field `id`: must be a string of hex digits, got the number {n} (quote it: \"{n}\")"
        )),
        Some(other) => {
            Err(format!("field `id`: must be a string of hex digits, got {}", describe(other)))
        }
    }
}

fn parse_feature(
    props: &JsonObject,
    geometry: Option<&GeometryValue>,
    id: Option<String>,
) -> Result<RawSign, String> {
    if let Some(unknown) = props.keys().find(|k| !KNOWN_PROPERTIES.contains(&k.as_str())) {
        return Err(format!(
            "unknown property `{unknown}` (allowed: {})",
            KNOWN_PROPERTIES.join(", ")
        ));
    }

    let coords = match geometry {
        None => return Err("geometry: missing (null); expected a Point".to_owned()),
        Some(GeometryValue::Point { coordinates }) => coordinates.as_slice(),
        Some(other) => {
            return Err(format!("geometry: expected a Point, found a {}", other.type_name()));
        }
    };
    if !(2..=3).contains(&coords.len()) {
        return Err(format!(
            "geometry: Point coordinates must be [lon, lat] or [lon, lat, height_m], got {} values",
            coords.len()
        ));
    }
    let (lon, lat) = (coords[0], coords[1]);
    if !(lon.is_finite() && (-180.0..=180.0).contains(&lon)) {
        return Err(format!(
            "geometry: longitude (coordinates[0]) must be in [-180, 180] degrees, got {lon} \
             (GeoJSON order is [lon, lat])"
        ));
    }
    if !(lat.is_finite() && (-90.0..=90.0).contains(&lat)) {
        return Err(format!(
            "geometry: latitude (coordinates[1]) must be in [-90, 90] degrees, got {lat} \
             (GeoJSON order is [lon, lat])"
        ));
    }

    let height_prop = number(props, "height_m")?;
    let height_m = match (coords.get(2).copied(), height_prop) {
        (Some(z), Some(h)) if (z - h).abs() > HEIGHT_AGREEMENT_M => {
            return Err(format!(
                "field `height_m`: property {h} disagrees with the third coordinate {z}"
            ));
        }
        (Some(z), _) => Some(z),
        (None, h) => h,
    };
    if height_m.is_none() {
        return Err("missing field `height_m`: give the ellipsoidal height (m) as the third \
                    coordinate or as the `height_m` property"
            .to_owned());
    }

    let facing = match (props.get("facing"), number(props, "facing_deg")?) {
        (Some(v), Some(_)) if !v.is_null() => {
            return Err("fields `facing` and `facing_deg`: give only one of them".to_owned());
        }
        (_, Some(deg)) => Some(Facing::from_yaw_deg(deg)),
        (None | Some(JsonValue::Null), None) => None,
        (Some(JsonValue::String(s)), None) => Some(parse_facing_text(s)?),
        (Some(JsonValue::Number(n)), None) => match n.as_f64() {
            Some(deg) => Some(Facing::from_yaw_deg(deg)),
            None => return Err(format!("field `facing`: not a usable number: {n}")),
        },
        (Some(other), None) => {
            return Err(format!(
                "field `facing`: must be \"perpendicular\" or a yaw in degrees, got {}",
                describe(other)
            ));
        }
    };

    let sign_type = match props.get("sign_type") {
        None | Some(JsonValue::Null) => None,
        Some(JsonValue::String(s)) => Some(s.clone()),
        Some(other) => {
            return Err(format!("field `sign_type`: must be a string, got {}", describe(other)));
        }
    };
    let retroreflector = match props.get("retroreflector") {
        None | Some(JsonValue::Null) => None,
        Some(JsonValue::Bool(b)) => Some(*b),
        Some(other) => {
            return Err(format!(
                "field `retroreflector`: must be true or false, got {}",
                describe(other)
            ));
        }
    };

    Ok(RawSign {
        id,
        lat_deg: Some(lat),
        lon_deg: Some(lon),
        height_m,
        code_width_m: number(props, "code_width_m")?,
        code_height_m: number(props, "code_height_m")?,
        facing,
        sign_type,
        retroreflector,
    })
}

/// A numeric property (`None` if absent or null).
fn number(props: &JsonObject, key: &str) -> Result<Option<f64>, String> {
    match props.get(key) {
        None | Some(JsonValue::Null) => Ok(None),
        Some(JsonValue::Number(n)) => {
            n.as_f64().map(Some).ok_or_else(|| format!("field `{key}`: not a usable number: {n}"))
        }
        Some(other) => Err(format!("field `{key}`: must be a number, got {}", describe(other))),
    }
}

/// A short description of a JSON value for error messages.
fn describe(v: &JsonValue) -> String {
    match v {
        JsonValue::Null => "null".to_owned(),
        JsonValue::Bool(b) => format!("the boolean {b}"),
        JsonValue::Number(n) => format!("the number {n}"),
        JsonValue::String(s) => format!("the string {s:?}"),
        JsonValue::Array(_) => "an array".to_owned(),
        JsonValue::Object(_) => "an object".to_owned(),
    }
}
