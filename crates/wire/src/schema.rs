//! The message schema, version [`SCHEMA_VERSION`](crate::SCHEMA_VERSION): what a pack and a
//! vehicle publish, as plain Rust values. [`crate::codec`] turns them into bytes and back;
//! `docs/wire.md` lists every field with its unit and its byte layout.
//!
//! Both ends check the same rules ([`Payload::check`]): the sender before sealing (an error
//! naming the field) and the receiver after the signature (a counted
//! [`Rejection::Malformed`](crate::Rejection::Malformed)), so a message that one side accepts
//! the other side accepts too.

use infraloc_core::frames::{Enu, Point2, Vector2F};
use infraloc_core::linalg::Matrix;
use infraloc_core::passive::integrity::Status;
use infraloc_core::stream::{RoadTrack, TrackStatus};
use infraloc_core::time::Timestamp;

use crate::error::WireError;

/// The longest pack, vehicle, region or announced id, bytes. Ids are Zenoh key-expression
/// chunks (`infraloc/<region>/<pack>/tracks`); 64 bytes hold any readable name or a UUID with
/// room to spare, and bound what a receiver allocates per string.
pub const MAX_ID_BYTES: usize = 64;

/// The longest class label, bytes (`"car"`, `"pedestrian"`, `"motorcycle"`: 32 is ample).
pub const MAX_CLASS_BYTES: usize = 32;

/// The most tracks in one batch. A pack sees at most a few hundred road users (issue 11 sizes a
/// busy pack at 200); sixteen times that is a corrupted or hostile count, not a road.
pub const MAX_TRACKS_PER_BATCH: usize = 4096;

/// Every vehicle status name, as the passive localizer's integrity monitor reports it (one fact
/// in one place: `infraloc_core::passive::integrity::Status`).
pub const VEHICLE_STATUSES: [Status; 4] =
    [Status::Acquiring, Status::Tracking, Status::Degraded, Status::Lost];

/// One track as a pack publishes it: the core's [`RoadTrack`] on the wire.
///
/// Positions and velocities are in the region's ENU frame (the same local frame the pack's
/// config and the vehicles' sign maps use).
#[derive(Debug, Clone, PartialEq)]
pub struct WireTrack {
    /// The pack's track id (unique within the pack while the track lives).
    pub track_id: u64,
    /// Class label (`"car"`, `"pedestrian"`, ...), at most [`MAX_CLASS_BYTES`] bytes.
    pub class: String,
    /// Life-cycle state.
    pub status: TrackStatus,
    /// Position of the tracked point `[x, y]`, ENU m.
    pub position_m: [f64; 2],
    /// Velocity `[vx, vy]`, ENU m/s.
    pub velocity_mps: [f64; 2],
    /// Covariance of `(x, y, vx, vy)`, row-major: m^2, m^2/s, (m/s)^2. Symmetric positive
    /// definite; the wire carries its upper triangle.
    pub cov: [[f64; 4]; 4],
    /// The identity a connected road user announced and the pack associated with this track.
    pub announced_id: Option<String>,
}

impl From<&RoadTrack> for WireTrack {
    fn from(t: &RoadTrack) -> Self {
        let mut cov = [[0.0; 4]; 4];
        for (r, row) in cov.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = t.cov[(r, c)];
            }
        }
        WireTrack {
            track_id: t.track_id,
            class: t.class.clone(),
            status: t.status,
            position_m: [t.position.x(), t.position.y()],
            velocity_mps: [t.velocity.x(), t.velocity.y()],
            cov,
            announced_id: t.announced_id.clone(),
        }
    }
}

impl WireTrack {
    /// The core's [`RoadTrack`] (what `FrameData::RoadTracks` carries to the localizer).
    ///
    /// ```
    /// use infraloc_core::frames::{Point2, Vector2F};
    /// use infraloc_core::linalg::Matrix;
    /// use infraloc_core::stream::{RoadTrack, TrackStatus};
    /// use infraloc_wire::WireTrack;
    ///
    /// let track = RoadTrack {
    ///     track_id: 7,
    ///     class: "car".into(),
    ///     status: TrackStatus::Confirmed,
    ///     position: Point2::new(12.0, -3.5),
    ///     velocity: Vector2F::new(8.0, 0.1),
    ///     cov: Matrix::<4, 4>::identity() * 0.25,
    ///     announced_id: Some("veh-1".into()),
    /// };
    /// assert_eq!(WireTrack::from(&track).to_road_track(), track);
    /// ```
    pub fn to_road_track(&self) -> RoadTrack {
        RoadTrack {
            track_id: self.track_id,
            class: self.class.clone(),
            status: self.status,
            position: Point2::<Enu>::new(self.position_m[0], self.position_m[1]),
            velocity: Vector2F::<Enu>::new(self.velocity_mps[0], self.velocity_mps[1]),
            cov: Matrix::<4, 4>::from_fn(|r, c| self.cov[r][c]),
            announced_id: self.announced_id.clone(),
        }
    }
}

/// What a pack publishes every scan on `infraloc/<region>/<pack>/tracks`
/// ([`tracks_key_expr`]).
#[derive(Debug, Clone, PartialEq)]
pub struct TrackBatch {
    /// The publishing pack (must be the signing key's `pack_id` in the trust store).
    pub pack_id: String,
    /// The region (the key expression's partition of the road).
    pub region: String,
    /// The scan's measurement time (the tracks' common stamp), ns.
    pub stamp: Timestamp,
    /// The tracks after the scan, at most [`MAX_TRACKS_PER_BATCH`].
    pub tracks: Vec<WireTrack>,
}

/// What a vehicle publishes on `infraloc/<region>/vehicle/<id>/estimate`
/// ([`vehicle_key_expr`]).
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleEstimate {
    /// The publishing vehicle (must be the signing key's `pack_id` in the trust store: the
    /// trust store's id names any publisher, pack or vehicle).
    pub vehicle_id: String,
    /// The estimate's time, ns.
    pub stamp: Timestamp,
    /// East position, ENU m.
    pub x_m: f64,
    /// North position, ENU m.
    pub y_m: f64,
    /// Yaw, rad, counter-clockwise from East, in `[-pi, pi]`.
    pub yaw_rad: f64,
    /// Covariance of `(x, y)`, m^2, symmetric positive definite.
    pub cov_xy: [[f64; 2]; 2],
    /// The integrity status: `acquiring`, `tracking`, `degraded` or `lost` ([`VEHICLE_STATUSES`]).
    pub status: String,
    /// Horizontal protection level, m (finite and >= 0; `f64::MAX` is not a protection level:
    /// a vehicle without one reports `lost`).
    pub hpl_m: f64,
}

/// One message's content.
#[derive(Debug, Clone, PartialEq)]
pub enum Payload {
    /// A pack's tracks after one scan.
    Tracks(TrackBatch),
    /// A vehicle's own estimate.
    Vehicle(VehicleEstimate),
}

/// Which payload a message carries (its byte in the envelope header).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum PayloadKind {
    /// [`Payload::Tracks`].
    Tracks = 1,
    /// [`Payload::Vehicle`].
    Vehicle = 2,
}

impl PayloadKind {
    /// The kind from its envelope byte.
    pub fn from_byte(b: u8) -> Option<Self> {
        match b {
            1 => Some(PayloadKind::Tracks),
            2 => Some(PayloadKind::Vehicle),
            _ => None,
        }
    }
}

impl Payload {
    /// Which payload this is.
    pub fn kind(&self) -> PayloadKind {
        match self {
            Payload::Tracks(_) => PayloadKind::Tracks,
            Payload::Vehicle(_) => PayloadKind::Vehicle,
        }
    }

    /// The publisher's id: the batch's `pack_id` or the estimate's `vehicle_id`.
    pub fn publisher_id(&self) -> &str {
        match self {
            Payload::Tracks(b) => &b.pack_id,
            Payload::Vehicle(v) => &v.vehicle_id,
        }
    }

    /// Checks the schema's rules (ids, string lengths, counts, finite numbers, covariances
    /// positive definite, known status); the error names the first field that breaks one.
    ///
    /// ```
    /// use infraloc_core::time::Timestamp;
    /// use infraloc_wire::{Payload, VehicleEstimate};
    ///
    /// let mut v = VehicleEstimate {
    ///     vehicle_id: "veh-1".into(), stamp: Timestamp::from_nanos(5), x_m: 1.0, y_m: 2.0,
    ///     yaw_rad: 0.3, cov_xy: [[0.04, 0.0], [0.0, 0.09]], status: "tracking".into(),
    ///     hpl_m: 0.9,
    /// };
    /// assert!(Payload::Vehicle(v.clone()).check().is_ok());
    /// v.status = "fine".into();
    /// let err = Payload::Vehicle(v).check().unwrap_err();
    /// assert!(err.to_string().contains("status"), "{err}");
    /// ```
    pub fn check(&self) -> Result<(), WireError> {
        match self {
            Payload::Tracks(b) => check_batch(b),
            Payload::Vehicle(v) => check_vehicle(v),
        }
    }
}

fn check_batch(b: &TrackBatch) -> Result<(), WireError> {
    check_id("pack_id", &b.pack_id)?;
    check_id("region", &b.region)?;
    if b.tracks.len() > MAX_TRACKS_PER_BATCH {
        return Err(WireError::field(
            "tracks",
            format!("{} tracks, at most {MAX_TRACKS_PER_BATCH}", b.tracks.len()),
        ));
    }
    for (i, t) in b.tracks.iter().enumerate() {
        check_track(t).map_err(|e| within(e, "tracks", i))?;
    }
    Ok(())
}

fn check_track(t: &WireTrack) -> Result<(), WireError> {
    check_label("class", &t.class, MAX_CLASS_BYTES)?;
    check_finite("position_m", &t.position_m)?;
    check_finite("velocity_mps", &t.velocity_mps)?;
    let flat: Vec<f64> = t.cov.iter().flatten().copied().collect();
    check_finite("cov", &flat)?;
    check_symmetric_pd("cov", &Matrix::<4, 4>::from_fn(|r, c| t.cov[r][c]))?;
    if let Some(id) = &t.announced_id {
        check_id("announced_id", id)?;
    }
    Ok(())
}

fn check_vehicle(v: &VehicleEstimate) -> Result<(), WireError> {
    check_id("vehicle_id", &v.vehicle_id)?;
    check_finite("x_m", &[v.x_m])?;
    check_finite("y_m", &[v.y_m])?;
    check_finite("yaw_rad", &[v.yaw_rad])?;
    if v.yaw_rad.abs() > std::f64::consts::PI {
        return Err(WireError::field(
            "yaw_rad",
            format!("{} outside [-pi, pi] (wrap it)", v.yaw_rad),
        ));
    }
    let flat: Vec<f64> = v.cov_xy.iter().flatten().copied().collect();
    check_finite("cov_xy", &flat)?;
    check_symmetric_pd("cov_xy", &Matrix::<2, 2>::from_fn(|r, c| v.cov_xy[r][c]))?;
    if parse_status(&v.status).is_none() {
        let names: Vec<&str> = VEHICLE_STATUSES.iter().map(|s| s.name()).collect();
        return Err(WireError::field(
            "status",
            format!("{:?} is not one of {}", v.status, names.join(", ")),
        ));
    }
    if !(v.hpl_m.is_finite() && v.hpl_m >= 0.0) {
        return Err(WireError::field("hpl_m", format!("{} is not a finite length >= 0", v.hpl_m)));
    }
    Ok(())
}

/// The vehicle status of a status name (`"tracking"` -> `Status::Tracking`), if it is one.
pub fn parse_status(name: &str) -> Option<Status> {
    VEHICLE_STATUSES.iter().copied().find(|s| s.name() == name)
}

/// Places a field error inside element `index` of `prefix`: `cov` becomes `tracks[3].cov`.
fn within(e: WireError, prefix: &str, index: usize) -> WireError {
    match e {
        WireError::InvalidField { field, message } => {
            WireError::InvalidField { field: format!("{prefix}[{index}].{field}"), message }
        }
        other => other,
    }
}

/// Checks an id: 1 to [`MAX_ID_BYTES`] bytes of ASCII letters, digits, `-`, `_` and `.`, so it
/// is one safe Zenoh key-expression chunk (no `/`, no wildcard `*`, no `$`, `?`, `#`) and one
/// file-name-safe word.
///
/// ```
/// use infraloc_wire::schema::check_id;
/// assert!(check_id("pack_id", "mssp-03.north_side").is_ok());
/// assert!(check_id("pack_id", "a/b").is_err());
/// assert!(check_id("pack_id", "**").is_err());
/// assert!(check_id("pack_id", "").is_err());
/// ```
pub fn check_id(field: &str, id: &str) -> Result<(), WireError> {
    if id.is_empty() || id.len() > MAX_ID_BYTES {
        return Err(WireError::field(
            field,
            format!("{id:?} must be 1 to {MAX_ID_BYTES} bytes long, is {}", id.len()),
        ));
    }
    if let Some(c) = id.chars().find(|c| !(c.is_ascii_alphanumeric() || "-_.".contains(*c))) {
        return Err(WireError::field(
            field,
            format!("{id:?} has {c:?}: only ASCII letters, digits, '-', '_' and '.' are allowed"),
        ));
    }
    Ok(())
}

/// Checks a free-text label: 1 to `max` bytes, printable (no control characters).
fn check_label(field: &str, s: &str, max: usize) -> Result<(), WireError> {
    if s.is_empty() || s.len() > max {
        return Err(WireError::field(
            field,
            format!("{s:?} must be 1 to {max} bytes long, is {}", s.len()),
        ));
    }
    if s.chars().any(char::is_control) {
        return Err(WireError::field(field, format!("{s:?} has a control character")));
    }
    Ok(())
}

fn check_finite(field: &str, v: &[f64]) -> Result<(), WireError> {
    match v.iter().find(|x| !x.is_finite()) {
        Some(x) => Err(WireError::field(field, format!("{x} where a finite number is required"))),
        None => Ok(()),
    }
}

/// Largest asymmetry a covariance may have, relative to its diagonal scale
/// (`|c_ij - c_ji| <= tol * sqrt(c_ii c_jj)`): rounding in a Joseph-form update leaves about
/// 1e-15; a thousand times that is still rounding, anything more is a bug in the sender.
const SYMMETRY_TOLERANCE_REL: f64 = 1e-12;

fn check_symmetric_pd<const N: usize>(field: &str, m: &Matrix<N, N>) -> Result<(), WireError> {
    for r in 0..N {
        for c in (r + 1)..N {
            let scale = (m[(r, r)].abs() * m[(c, c)].abs()).sqrt();
            if (m[(r, c)] - m[(c, r)]).abs() > SYMMETRY_TOLERANCE_REL * scale {
                return Err(WireError::field(
                    field,
                    format!(
                        "not symmetric: [{r}][{c}] = {} but [{c}][{r}] = {}",
                        m[(r, c)],
                        m[(c, r)]
                    ),
                ));
            }
        }
    }
    if m.cholesky().is_none() {
        return Err(WireError::field(field, "not positive definite"));
    }
    Ok(())
}

/// The key expression a pack publishes its [`TrackBatch`]es on:
/// `infraloc/<region>/<pack_id>/tracks`. Fails unless both are valid ids ([`check_id`]).
///
/// ```
/// assert_eq!(infraloc_wire::tracks_key_expr("a9", "mssp-2").unwrap(), "infraloc/a9/mssp-2/tracks");
/// ```
pub fn tracks_key_expr(region: &str, pack_id: &str) -> Result<String, WireError> {
    check_id("region", region)?;
    check_id("pack_id", pack_id)?;
    Ok(format!("infraloc/{region}/{pack_id}/tracks"))
}

/// The key expression a vehicle publishes its [`VehicleEstimate`]s on:
/// `infraloc/<region>/vehicle/<vehicle_id>/estimate`.
///
/// ```
/// assert_eq!(
///     infraloc_wire::vehicle_key_expr("a9", "veh-1").unwrap(),
///     "infraloc/a9/vehicle/veh-1/estimate"
/// );
/// ```
pub fn vehicle_key_expr(region: &str, vehicle_id: &str) -> Result<String, WireError> {
    check_id("region", region)?;
    check_id("vehicle_id", vehicle_id)?;
    Ok(format!("infraloc/{region}/vehicle/{vehicle_id}/estimate"))
}
