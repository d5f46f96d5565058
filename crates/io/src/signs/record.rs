//! One sign record: what a sign database holds per sign (WGS84, SI, validated), its
//! normalisation, and the conversion to and from the ENU landmark the estimators use.

use serde::{Deserialize, Serialize};

use crate::error::IoError;
use infraloc_core::frames::{Enu, Point3};
use infraloc_core::geo::{Geodetic, LocalTangentPlane};
use infraloc_core::stream::{Facing, SignLandmark};

/// The default [`SignRecord::sign_type`].
pub const DEFAULT_SIGN_TYPE: &str = "smartcode";

fn default_sign_type() -> String {
    DEFAULT_SIGN_TYPE.to_owned()
}

/// One surveyed coded sign. See the [module documentation](super) for units and
/// conventions.
///
/// Fields are public for convenient construction; a record is checked and
/// normalised (id lower-cased, yaw wrapped, empty `sign_type` defaulted) when
/// it enters a [`SignDatabase`](super::SignDatabase).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SignRecord {
    /// Code id: the hex string the code carries (lower-case, non-empty, unique).
    pub id: String,
    /// WGS84 latitude of the code centre, degrees, in [-90, 90].
    pub lat_deg: f64,
    /// WGS84 longitude of the code centre, degrees, in [-180, 180].
    pub lon_deg: f64,
    /// WGS84 ellipsoidal height of the code centre, metres.
    pub height_m: f64,
    /// Width of the printed code, metres (> 0).
    pub code_width_m: f64,
    /// Height of the printed code, metres (> 0).
    pub code_height_m: f64,
    /// Which way the sign faces.
    pub facing: Facing,
    /// Kind of sign, free text (default [`DEFAULT_SIGN_TYPE`]).
    #[serde(default = "default_sign_type")]
    pub sign_type: String,
    /// Whether the sign carries a radar trihedral retro-reflector.
    #[serde(default)]
    pub retroreflector: bool,
}

impl SignRecord {
    /// Checks the record and returns it normalised, or a message naming the
    /// offending field.
    pub(crate) fn validated(mut self) -> Result<Self, String> {
        self.id = normalize_id(&self.id)?;
        if !(self.lat_deg.is_finite() && (-90.0..=90.0).contains(&self.lat_deg)) {
            return Err(format!(
                "field `lat_deg`: must be a latitude in [-90, 90] degrees, got {}",
                self.lat_deg
            ));
        }
        if !(self.lon_deg.is_finite() && (-180.0..=180.0).contains(&self.lon_deg)) {
            return Err(format!(
                "field `lon_deg`: must be a longitude in [-180, 180] degrees, got {}",
                self.lon_deg
            ));
        }
        if !self.height_m.is_finite() {
            return Err(format!(
                "field `height_m`: must be a finite ellipsoidal height in metres, got {}",
                self.height_m
            ));
        }
        for (name, v) in
            [("code_width_m", self.code_width_m), ("code_height_m", self.code_height_m)]
        {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!(
                    "field `{name}`: must be a finite size in metres > 0, got {v}"
                ));
            }
        }
        if let Facing::Yaw { yaw_rad } = self.facing {
            if !yaw_rad.is_finite() {
                return Err(format!(
                    "field `facing`: the yaw must be a finite angle, got {yaw_rad}"
                ));
            }
            self.facing = Facing::from_yaw_rad(yaw_rad);
        }
        let trimmed = self.sign_type.trim();
        self.sign_type = if trimmed.is_empty() { default_sign_type() } else { trimmed.to_owned() };
        Ok(self)
    }
}

/// Normalises a code id: trims surrounding whitespace and lower-cases it.
/// Fails (naming the field `id`) unless the result is non-empty hex.
///
/// ```
/// use infraloc_io::signs::normalize_id;
/// assert_eq!(normalize_id("  C0DE01 ").unwrap(), "c0de01");
/// assert!(normalize_id("0x1f").is_err());
/// assert!(normalize_id(" ").is_err());
/// ```
pub fn normalize_id(raw: &str) -> Result<String, String> {
    let id = raw.trim();
    if id.is_empty() {
        return Err("field `id`: must not be empty".to_owned());
    }
    if !id.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(format!(
            "field `id`: must be hexadecimal digits only (0-9, a-f, no `0x`), got {raw:?}"
        ));
    }
    Ok(id.to_ascii_lowercase())
}

/// The collected fields of one record before defaults and checks.
#[derive(Debug, Default)]
pub(crate) struct RawSign {
    pub(crate) id: Option<String>,
    pub(crate) lat_deg: Option<f64>,
    pub(crate) lon_deg: Option<f64>,
    pub(crate) height_m: Option<f64>,
    pub(crate) code_width_m: Option<f64>,
    pub(crate) code_height_m: Option<f64>,
    pub(crate) facing: Option<Facing>,
    pub(crate) sign_type: Option<String>,
    pub(crate) retroreflector: Option<bool>,
}

impl RawSign {
    /// Applies defaults, requires the mandatory fields and validates.
    pub(crate) fn finish(self) -> Result<SignRecord, String> {
        fn need<T>(v: Option<T>, name: &str) -> Result<T, String> {
            v.ok_or_else(|| format!("missing field `{name}`"))
        }
        let facing = self.facing.ok_or_else(|| {
            "missing field `facing`: give a yaw in degrees counter-clockwise from East, \
             or \"perpendicular\""
                .to_owned()
        })?;
        SignRecord {
            id: need(self.id, "id")?,
            lat_deg: need(self.lat_deg, "lat_deg")?,
            lon_deg: need(self.lon_deg, "lon_deg")?,
            height_m: need(self.height_m, "height_m")?,
            code_width_m: need(self.code_width_m, "code_width_m")?,
            code_height_m: need(self.code_height_m, "code_height_m")?,
            facing,
            sign_type: self.sign_type.unwrap_or_else(default_sign_type),
            retroreflector: self.retroreflector.unwrap_or(false),
        }
        .validated()
    }
}

/// Parses a facing given as text: `perpendicular` (any case) or degrees.
pub(crate) fn parse_facing_text(text: &str) -> Result<Facing, String> {
    let t = text.trim();
    if t.eq_ignore_ascii_case("perpendicular") {
        return Ok(Facing::PerpendicularToRoad);
    }
    match t.parse::<f64>() {
        Ok(deg) if deg.is_finite() => Ok(Facing::from_yaw_deg(deg)),
        _ => Err(format!(
            "field `facing`: must be a yaw in degrees counter-clockwise from East \
             or \"perpendicular\", got {text:?}"
        )),
    }
}

/// A geodetic position from degrees, unchecked (the records are validated when read; `to_enu`
/// projects whatever it is given).
pub(crate) fn geodetic(lat_deg: f64, lon_deg: f64, height_m: f64) -> Geodetic {
    Geodetic { lat_rad: lat_deg.to_radians(), lon_rad: lon_deg.to_radians(), height_m }
}

/// ENU coordinates of a geodetic point in the tangent plane `frame` (exact WGS84, core's geodesy).
pub(crate) fn enu_of(
    frame: &LocalTangentPlane,
    lat_deg: f64,
    lon_deg: f64,
    height_m: f64,
) -> Point3<Enu> {
    frame.enu_from_geodetic(&geodetic(lat_deg, lon_deg, height_m))
}

/// The sign database record of a landmark given in the ENU frame of `ltp` (e.g. a simulated
/// sign), as WGS84; its type is [`DEFAULT_SIGN_TYPE`].
///
/// ```
/// use infraloc_core::frames::Point3;
/// use infraloc_core::geo::{Geodetic, LocalTangentPlane};
/// use infraloc_core::stream::{Facing, SignLandmark};
/// use infraloc_io::signs::{landmark_from_record, record_from_landmark};
/// let ltp = LocalTangentPlane::new(Geodetic::from_degrees(30.6185, -96.3365, 100.0)?);
/// let sign = SignLandmark { id: "c0de01".into(), position: Point3::new(42.0, -7.5, 2.0),
///     code_width_m: 0.374, code_height_m: 0.374, facing: Facing::from_yaw_deg(180.0),
///     retroreflector: true };
/// let record = record_from_landmark(&sign, &ltp);
/// assert!(record.lat_deg < 30.6185 && record.lon_deg > -96.3365);
/// let back = landmark_from_record(&record, &ltp)?;
/// assert!((back.position - sign.position).norm() < 1e-6);
/// assert_eq!((back.id, back.facing, back.retroreflector), (sign.id, sign.facing, true));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn record_from_landmark(s: &SignLandmark, ltp: &LocalTangentPlane) -> SignRecord {
    let g = ltp.geodetic_from_enu(&s.position);
    SignRecord {
        id: s.id.clone(),
        lat_deg: g.lat_deg(),
        lon_deg: g.lon_deg(),
        height_m: g.height_m,
        code_width_m: s.code_width_m,
        code_height_m: s.code_height_m,
        facing: s.facing,
        sign_type: DEFAULT_SIGN_TYPE.into(),
        retroreflector: s.retroreflector,
    }
}

/// The landmark of a sign database record in the ENU frame of `ltp` (what the localizer's map
/// holds). Fails, naming the sign, on a position that is not a valid WGS84 one.
pub fn landmark_from_record(
    r: &SignRecord,
    ltp: &LocalTangentPlane,
) -> Result<SignLandmark, IoError> {
    let g = Geodetic::from_degrees(r.lat_deg, r.lon_deg, r.height_m).map_err(|e| {
        IoError::InvalidArgument {
            name: format!("position of sign {}", r.id),
            message: e.to_string(),
        }
    })?;
    Ok(SignLandmark {
        id: r.id.clone(),
        position: ltp.enu_from_geodetic(&g),
        code_width_m: r.code_width_m,
        code_height_m: r.code_height_m,
        facing: r.facing,
        retroreflector: r.retroreflector,
    })
}
