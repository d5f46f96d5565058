//! The surveyed sign database: coded road signs and where they stand.
//!
//! A [`SignDatabase`] holds [`SignRecord`]s, one per coded sign (SmartCode),
//! keyed by the hex id the code carries. It answers "which sign is this id?"
//! in O(1) ([`SignDatabase::get`]) and "which signs are within r metres of
//! here?" through a uniform grid over a local East-North plane
//! ([`SignDatabase::within`], [`SignDatabase::within_geodetic`],
//! [`SignDatabase::nearby`]).
//!
//! # Conventions and units
//!
//! * **Position** — the centre of the code, WGS84: `lat_deg`, `lon_deg` in
//!   degrees (latitude in [-90, 90], longitude in [-180, 180]) and `height_m`,
//!   the **ellipsoidal** height in metres (not the height above ground, not
//!   above mean sea level).
//! * **Code size** — `code_width_m`, `code_height_m`: the printed code's width
//!   and height in metres, finite and > 0.
//! * **Facing** — [`Facing`]: either a yaw, or `perpendicular`.
//!   * The yaw (`facing_deg` in files, [`Facing::Yaw`] in radians inside) is
//!     the horizontal direction of the sign's **outward normal** — the
//!     direction the printed face looks towards — measured in the local ENU
//!     (East-North-Up) frame, **counter-clockwise from East**, like every yaw
//!     in infraloc. It is *not* a compass bearing: 0° = the face looks East,
//!     90° = North, 180° = West, -90° (or 270°) = South. Files may give any
//!     finite number of degrees; it is normalised to (-180°, 180°].
//!   * `perpendicular`: the sign plate stands perpendicular to the road axis,
//!     facing the traffic that reads it (a normal roadside sign); the exact
//!     yaw is resolved later by the localizer from road geometry
//!     ([`Facing::PerpendicularToRoad`]).
//! * **`id`** — the hex string the code carries. It is normalised (surrounding
//!   whitespace trimmed, lower-cased) and must then be non-empty and consist of
//!   hex digits only (no `0x` prefix). Ids are unique after normalisation.
//! * **`sign_type`** — free text, default `"smartcode"` (e.g. `"speed_limit"`).
//!   Surrounding whitespace is trimmed; an empty value means the default.
//! * **`retroreflector`** — whether the sign carries a radar trihedral
//!   retro-reflector; default `false`.
//!
//! # File formats
//!
//! [`SignDatabase::from_path`] picks the reader from the extension
//! (case-insensitive): `.geojson`/`.json`, `.csv`, `.gpkg`.
//!
//! ## GeoJSON (`.geojson`, `.json`)
//!
//! A `FeatureCollection` (RFC 7946) of `Point` features. Coordinates are
//! `[lon, lat]` or `[lon, lat, height_m]` (longitude first, as RFC 7946 says).
//! Properties:
//!
//! | property         | type             | required | meaning |
//! |------------------|------------------|----------|---------|
//! | `id`             | string (hex)     | yes¹     | code id |
//! | `code_width_m`   | number (m)       | yes      | code width |
//! | `code_height_m`  | number (m)       | yes      | code height |
//! | `facing_deg`     | number (°)       | one of²  | yaw of the normal, CCW from East |
//! | `facing`         | `"perpendicular"` or number (°) | one of² | see above |
//! | `sign_type`      | string           | no       | default `"smartcode"` |
//! | `retroreflector` | boolean          | no       | default `false` |
//! | `height_m`       | number (m)       | if no 3rd coordinate³ | ellipsoidal height |
//!
//! ¹ If the property is absent, a string Feature `id` member is used instead.
//! ² Exactly one of `facing_deg` and `facing`. ³ If both the third coordinate
//! and `height_m` are given they must agree within 1 mm. A property whose
//! value is JSON `null` counts as absent. Unknown properties are rejected (so a
//! typo such as `facing_degs` cannot pass silently).
//!
//! ```json
//! {"type": "FeatureCollection", "features": [
//!   {"type": "Feature",
//!    "geometry": {"type": "Point", "coordinates": [-96.3365, 30.6185, 101.423]},
//!    "properties": {"id": "c0de01", "code_width_m": 0.374, "code_height_m": 0.374,
//!                   "facing": "perpendicular", "sign_type": "smartcode",
//!                   "retroreflector": false}}
//! ]}
//! ```
//!
//! ## CSV (`.csv`)
//!
//! Comma-separated, UTF-8, **header row required**, one sign per row; columns
//! may come in any order; surrounding whitespace is trimmed; lines starting
//! with `#` are comments. Unknown columns are rejected.
//!
//! | column           | required | meaning |
//! |------------------|----------|---------|
//! | `id`             | yes      | code id (hex) |
//! | `lat_deg`        | yes      | latitude (°) |
//! | `lon_deg`        | yes      | longitude (°) |
//! | `height_m`       | yes      | ellipsoidal height (m) |
//! | `code_width_m`   | yes      | code width (m) |
//! | `code_height_m`  | yes      | code height (m) |
//! | `facing`         | yes      | yaw in degrees CCW from East, or `perpendicular` |
//! | `sign_type`      | no       | default `smartcode` (also when the cell is empty) |
//! | `retroreflector` | no       | `true`/`false`/`1`/`0`, default `false` (also when empty) |
//!
//! ```text
//! id,lat_deg,lon_deg,height_m,code_width_m,code_height_m,facing,sign_type,retroreflector
//! c0de01,30.6185,-96.3365,101.423,0.374,0.374,perpendicular,smartcode,false
//! c0de02,30.6185,-96.3361,101.423,0.374,0.374,180,smartcode,true
//! ```
//!
//! ## GeoPackage (`.gpkg`)
//!
//! Written by [`SignDatabase::write_gpkg`] and read back by the reader: an OGC
//! GeoPackage (1.3) holding one point layer `signs` in EPSG:4326, geometry
//! `POINT` with Z = ellipsoidal height (x = lon, y = lat), and the attribute
//! columns `id`, `code_width_m`, `code_height_m`, `facing` (`'perpendicular'`
//! or NULL), `facing_deg` (degrees, or NULL when perpendicular), `sign_type`,
//! `retroreflector` (BOOLEAN). It opens in QGIS and GDAL/OGR, and may be
//! edited there and read back.
//!
//! # Errors
//!
//! Readers never panic on input. Every problem is an [`IoError`] naming the
//! file and, for content errors ([`IoError::Signs`]), the record —
//! `features[3] (id "a1")` (0-based index into `features`), `line 5` (CSV,
//! 1-based line number, header = line 1) or `fid 3 (id "a1")` (GeoPackage) —
//! and the field. A file that holds no sign is an error
//! ([`IoError::EmptySignDatabase`]: "sign database FILE holds no signs"); an
//! empty database can still be built in memory with [`SignDatabase::new`].
//!
//! # Local frame and spatial queries
//!
//! Every sign is projected once into a local ENU tangent plane about an
//! [`Origin`] (by default the centroid of the signs). Horizontal distances are
//! measured in that plane, which is accurate to millimetres over the tens of
//! kilometres a sign database covers; it is not meant for continent-wide
//! databases.
//!
//! ```
//! use infraloc_io::signs::{Facing, SignDatabase};
//!
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/signs/passive_straight.geojson");
//! let db = SignDatabase::from_path(path)?;
//! assert_eq!(db.len(), 8);
//! let sign = db.get("C0DE03").expect("ids are looked up case-insensitively");
//! assert_eq!(sign.facing, Facing::PerpendicularToRoad);
//! // Signs within 50 m of the third sign, nearest first.
//! let here = db.enu("c0de03").unwrap();
//! let near: Vec<&str> = db
//!     .within(here.x(), here.y(), 50.0)
//!     .iter()
//!     .map(|s| s.id.as_str())
//!     .collect();
//! assert_eq!(near[0], "c0de03");
//! assert_eq!(near.len(), 3);
//! # Ok::<(), infraloc_io::IoError>(())
//! ```

mod csv_fmt;
mod geojson_fmt;
mod gpkg;
mod grid;
mod record;

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{IN_MEMORY, IoError};
use grid::GridIndex;
use infraloc_core::angle::wrap_deg;
use infraloc_core::frames::{Enu, Point3};
use infraloc_core::geo::LocalTangentPlane;

/// The default side of a spatial-index grid cell, in metres.
pub const DEFAULT_GRID_CELL_M: f64 = 50.0;

pub use infraloc_core::stream::Facing;
pub use record::{
    DEFAULT_SIGN_TYPE, SignRecord, landmark_from_record, normalize_id, record_from_landmark,
};
pub(crate) use record::{RawSign, enu_of, geodetic, parse_facing_text};

/// A WGS84 geodetic position: degrees and ellipsoidal metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GeodeticPosition {
    /// Latitude, degrees, in [-90, 90].
    pub lat_deg: f64,
    /// Longitude, degrees, in [-180, 180].
    pub lon_deg: f64,
    /// Ellipsoidal height, metres.
    pub height_m: f64,
}

/// Where the local ENU frame of a [`SignDatabase`] is anchored.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Origin {
    /// The centroid of the signs (mean latitude, longitude unwrapped across
    /// the antimeridian, and height); independent of record order. Default.
    #[default]
    Centroid,
    /// The first sign's position.
    FirstSign,
    /// A fixed position, e.g. the localizer's map origin.
    Fixed(GeodeticPosition),
}

/// Options for building a [`SignDatabase`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SignDatabaseOptions {
    /// Origin of the local ENU frame.
    pub origin: Origin,
    /// Side of a spatial-index grid cell, metres (finite, > 0).
    pub grid_cell_m: f64,
}

impl Default for SignDatabaseOptions {
    fn default() -> Self {
        Self { origin: Origin::Centroid, grid_cell_m: DEFAULT_GRID_CELL_M }
    }
}

/// A sign found by a spatial query.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignHit<'a> {
    /// The sign.
    pub record: &'a SignRecord,
    /// Its position in the database's local ENU frame.
    pub enu: Point3<Enu>,
    /// Horizontal distance from the query point, metres.
    pub distance_m: f64,
}

/// The sign database: records with unique ids, an id map and a spatial index.
///
/// Build it from a file with [`SignDatabase::from_path`] or from records with
/// [`SignDatabase::new`]; it is immutable afterwards.
#[derive(Debug, Clone)]
pub struct SignDatabase {
    records: Vec<SignRecord>,
    enu: Vec<Point3<Enu>>,
    by_id: HashMap<String, usize>,
    origin: Option<GeodeticPosition>,
    frame: Option<LocalTangentPlane>,
    grid: GridIndex,
    options: SignDatabaseOptions,
}

impl SignDatabase {
    /// Builds a database from records with the default options, checking and
    /// normalising each record. An empty list gives an empty database.
    ///
    /// Errors ([`IoError::Signs`], path `<in-memory>`, location `record I`)
    /// on an invalid record or a duplicate id.
    ///
    /// ```
    /// use infraloc_io::signs::{Facing, SignDatabase, SignRecord};
    ///
    /// let sign = SignRecord {
    ///     id: "A1".into(),
    ///     lat_deg: 30.6185,
    ///     lon_deg: -96.3365,
    ///     height_m: 101.4,
    ///     code_width_m: 0.374,
    ///     code_height_m: 0.374,
    ///     facing: Facing::from_yaw_deg(180.0),
    ///     sign_type: "smartcode".into(),
    ///     retroreflector: false,
    /// };
    /// let db = SignDatabase::new(vec![sign.clone()])?;
    /// assert_eq!(db.get("a1").unwrap().id, "a1");
    /// assert!(SignDatabase::new(vec![sign.clone(), sign]).is_err()); // duplicate id
    /// assert!(SignDatabase::new(vec![])?.is_empty());
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn new(records: Vec<SignRecord>) -> Result<Self, IoError> {
        Self::with_options(records, &SignDatabaseOptions::default())
    }

    /// Like [`SignDatabase::new`], with explicit options (origin, grid cell).
    ///
    /// ```
    /// use infraloc_io::signs::{Facing, GeodeticPosition, Origin, SignDatabase,
    ///     SignDatabaseOptions, SignRecord};
    ///
    /// let origin = GeodeticPosition { lat_deg: 30.6185, lon_deg: -96.3365, height_m: 100.0 };
    /// let options = SignDatabaseOptions { origin: Origin::Fixed(origin), grid_cell_m: 25.0 };
    /// let sign = SignRecord {
    ///     id: "a1".into(), lat_deg: 30.6185, lon_deg: -96.3365, height_m: 101.0,
    ///     code_width_m: 0.374, code_height_m: 0.374,
    ///     facing: Facing::PerpendicularToRoad, sign_type: "smartcode".into(),
    ///     retroreflector: false,
    /// };
    /// let db = SignDatabase::with_options(vec![sign], &options)?;
    /// let enu = db.enu("a1").unwrap();
    /// assert!(enu.x().abs() < 1e-9 && (enu.z() - 1.0).abs() < 1e-9);
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn with_options(
        records: Vec<SignRecord>,
        options: &SignDatabaseOptions,
    ) -> Result<Self, IoError> {
        let located = records
            .into_iter()
            .enumerate()
            .map(|(i, r)| {
                let loc = format!("record {i} (id {:?})", r.id);
                (loc, r)
            })
            .collect();
        Self::build(Path::new(IN_MEMORY), located, options)
    }

    /// Reads a sign database file with the default options, choosing the
    /// format from the extension: `.geojson`/`.json`, `.csv` or `.gpkg`
    /// (case-insensitive). See the [module documentation](self) for the formats.
    ///
    /// A file holding no sign is an error ([`IoError::EmptySignDatabase`]).
    ///
    /// ```
    /// use infraloc_io::signs::SignDatabase;
    ///
    /// let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/signs");
    /// let from_csv = SignDatabase::from_path(format!("{dir}/passive_straight.csv"))?;
    /// let from_json = SignDatabase::from_path(format!("{dir}/passive_straight.geojson"))?;
    /// assert_eq!(from_csv.records(), from_json.records());
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, IoError> {
        Self::from_path_with_options(path, &SignDatabaseOptions::default())
    }

    /// Like [`SignDatabase::from_path`], with explicit options.
    ///
    /// ```
    /// use infraloc_io::signs::{Origin, SignDatabase, SignDatabaseOptions};
    ///
    /// let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/signs/passive_straight.csv");
    /// let options = SignDatabaseOptions { origin: Origin::FirstSign, ..Default::default() };
    /// let db = SignDatabase::from_path_with_options(path, &options)?;
    /// let first = db.enu("c0de01").unwrap();
    /// assert!(first.x().abs() < 1e-9 && first.y().abs() < 1e-9);
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn from_path_with_options(
        path: impl AsRef<Path>,
        options: &SignDatabaseOptions,
    ) -> Result<Self, IoError> {
        let path = path.as_ref();
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        let located = match ext.as_deref() {
            Some("geojson" | "json") => geojson_fmt::parse(path, &read_text(path)?)?,
            Some("csv") => csv_fmt::parse(path, &read_text(path)?)?,
            Some("gpkg") => gpkg::read(path)?,
            _ => {
                return Err(IoError::UnsupportedFormat {
                    path: path.to_path_buf(),
                    message: "a sign database must end in .geojson, .json, .csv or .gpkg"
                        .to_owned(),
                });
            }
        };
        if located.is_empty() {
            return Err(IoError::EmptySignDatabase { path: path.to_path_buf() });
        }
        Self::build(path, located, options)
    }

    /// Parses GeoJSON text (see the [module documentation](self)); errors name
    /// the path `<in-memory>`. Empty collections are an error, as for files.
    ///
    /// ```
    /// use infraloc_io::signs::SignDatabase;
    ///
    /// let db = SignDatabase::from_geojson_str(r#"{"type": "FeatureCollection", "features": [
    ///   {"type": "Feature", "geometry": {"type": "Point", "coordinates": [-96.3365, 30.6185, 101.4]},
    ///    "properties": {"id": "a1", "code_width_m": 0.374, "code_height_m": 0.374, "facing_deg": 180}}
    /// ]}"#)?;
    /// assert_eq!(db.get("a1").unwrap().facing.yaw_deg(), Some(180.0));
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn from_geojson_str(text: &str) -> Result<Self, IoError> {
        let path = Path::new(IN_MEMORY);
        let located = geojson_fmt::parse(path, text)?;
        Self::build_non_empty(path, located)
    }

    /// Parses CSV text (see the [module documentation](self)); errors name the
    /// path `<in-memory>`. A header-only text is an error, as for files.
    ///
    /// ```
    /// use infraloc_io::signs::SignDatabase;
    ///
    /// let db = SignDatabase::from_csv_str(
    ///     "id,lat_deg,lon_deg,height_m,code_width_m,code_height_m,facing\n\
    ///      a1,30.6185,-96.3365,101.4,0.374,0.374,perpendicular\n",
    /// )?;
    /// assert_eq!(db.get("a1").unwrap().sign_type, "smartcode");
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn from_csv_str(text: &str) -> Result<Self, IoError> {
        let path = Path::new(IN_MEMORY);
        let located = csv_fmt::parse(path, text)?;
        Self::build_non_empty(path, located)
    }

    /// Writes the database as an OGC GeoPackage with one point layer `signs`
    /// (see the [module documentation](self)). An existing file is replaced
    /// atomically (written to a temporary file in the same directory, then
    /// renamed). An empty database gives a valid, empty layer.
    ///
    /// ```
    /// use infraloc_io::signs::SignDatabase;
    ///
    /// let dir = tempfile::tempdir().unwrap();
    /// let input = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/signs/passive_straight.csv");
    /// let out = dir.path().join("signs.gpkg");
    /// SignDatabase::from_path(input)?.write_gpkg(&out)?;
    /// assert_eq!(SignDatabase::from_path(&out)?.len(), 8);
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn write_gpkg(&self, path: impl AsRef<Path>) -> Result<(), IoError> {
        gpkg::write(path.as_ref(), &self.records)
    }

    fn build_non_empty(path: &Path, located: Vec<(String, SignRecord)>) -> Result<Self, IoError> {
        if located.is_empty() {
            return Err(IoError::EmptySignDatabase { path: path.to_path_buf() });
        }
        Self::build(path, located, &SignDatabaseOptions::default())
    }

    /// Validates the located records, enforces unique ids and builds the index.
    fn build(
        path: &Path,
        located: Vec<(String, SignRecord)>,
        options: &SignDatabaseOptions,
    ) -> Result<Self, IoError> {
        if !(options.grid_cell_m.is_finite() && options.grid_cell_m > 0.0) {
            return Err(IoError::InvalidArgument {
                name: "grid_cell_m".to_owned(),
                message: format!(
                    "must be a finite cell size in metres > 0, got {}",
                    options.grid_cell_m
                ),
            });
        }
        let mut records = Vec::with_capacity(located.len());
        let mut locations: Vec<String> = Vec::with_capacity(located.len());
        let mut by_id = HashMap::with_capacity(located.len());
        for (location, record) in located {
            let record =
                record.validated().map_err(|message| signs_error(path, &location, message))?;
            match by_id.entry(record.id.clone()) {
                Entry::Occupied(first) => {
                    return Err(signs_error(
                        path,
                        &location,
                        format!(
                            "field `id`: duplicate id {:?}, already used by {}",
                            record.id,
                            locations[*first.get()]
                        ),
                    ));
                }
                Entry::Vacant(slot) => {
                    slot.insert(records.len());
                }
            }
            locations.push(location);
            records.push(record);
        }

        let origin = match options.origin {
            Origin::Fixed(o) => {
                check_origin(&o)?;
                Some(o)
            }
            Origin::FirstSign => records.first().map(|r| GeodeticPosition {
                lat_deg: r.lat_deg,
                lon_deg: r.lon_deg,
                height_m: r.height_m,
            }),
            Origin::Centroid => centroid(&records),
        };
        let frame =
            origin.map(|o| LocalTangentPlane::new(geodetic(o.lat_deg, o.lon_deg, o.height_m)));
        let enu: Vec<Point3<Enu>> = match &frame {
            Some(frame) => {
                records.iter().map(|r| enu_of(frame, r.lat_deg, r.lon_deg, r.height_m)).collect()
            }
            None => Vec::new(),
        };
        let grid = GridIndex::new(options.grid_cell_m, enu.iter().map(|p| (p.x(), p.y())));
        Ok(Self { records, enu, by_id, origin, frame, grid, options: *options })
    }

    /// Number of signs.
    pub fn len(&self) -> usize {
        self.records.len()
    }

    /// Whether the database holds no sign.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// The records, in file order.
    pub fn records(&self) -> &[SignRecord] {
        &self.records
    }

    /// Consumes the database, returning its records in file order.
    pub fn into_records(self) -> Vec<SignRecord> {
        self.records
    }

    /// Iterates over the records with their local ENU positions, in file order.
    ///
    /// ```
    /// use infraloc_io::signs::SignDatabase;
    /// let db = SignDatabase::from_path(concat!(env!("CARGO_MANIFEST_DIR"),
    ///     "/../../examples/signs/passive_straight.csv"))?;
    /// let easts: Vec<f64> = db.iter_enu().map(|(_, p)| p.x()).collect();
    /// assert!(easts.windows(2).all(|w| (w[1] - w[0] - 42.0).abs() < 1e-3));
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn iter_enu(&self) -> impl Iterator<Item = (&SignRecord, Point3<Enu>)> + '_ {
        self.records.iter().zip(self.enu.iter().copied())
    }

    /// The options the database was built with.
    pub fn options(&self) -> &SignDatabaseOptions {
        &self.options
    }

    /// The sign with this id (normalised first, so `"C0DE01"` and
    /// `" c0de01 "` find `"c0de01"`), in O(1).
    ///
    /// ```
    /// use infraloc_io::signs::SignDatabase;
    /// let db = SignDatabase::from_path(concat!(env!("CARGO_MANIFEST_DIR"),
    ///     "/../../examples/signs/passive_straight.csv"))?;
    /// assert!(db.get("C0DE01").is_some());
    /// assert!(db.get("ffff").is_none());
    /// assert!(db.get("not hex").is_none());
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn get(&self, id: &str) -> Option<&SignRecord> {
        self.index_of(id).map(|i| &self.records[i])
    }

    /// The local ENU position of the sign with this id (normalised like
    /// [`SignDatabase::get`]).
    ///
    /// ```
    /// use infraloc_io::signs::SignDatabase;
    /// let db = SignDatabase::from_path(concat!(env!("CARGO_MANIFEST_DIR"),
    ///     "/../../examples/signs/passive_straight.csv"))?;
    /// let (a, b) = (db.enu("c0de01").unwrap(), db.enu("c0de02").unwrap());
    /// assert!(((b - a).xy().norm() - 42.0).abs() < 1e-3);
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn enu(&self, id: &str) -> Option<Point3<Enu>> {
        self.index_of(id).map(|i| self.enu[i])
    }

    fn index_of(&self, id: &str) -> Option<usize> {
        let is_normal =
            !id.is_empty() && id.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
        if is_normal {
            self.by_id.get(id).copied()
        } else {
            let id = normalize_id(id).ok()?;
            self.by_id.get(&id).copied()
        }
    }

    /// The origin of the local ENU frame (`None` only for an empty database
    /// with an automatic origin).
    pub fn origin(&self) -> Option<GeodeticPosition> {
        self.origin
    }

    /// Projects a geodetic position into the database's local ENU frame
    /// (`None` when [`SignDatabase::origin`] is `None`).
    ///
    /// ```
    /// use infraloc_io::signs::SignDatabase;
    /// let db = SignDatabase::from_path(concat!(env!("CARGO_MANIFEST_DIR"),
    ///     "/../../examples/signs/passive_straight.csv"))?;
    /// let o = db.origin().unwrap();
    /// let enu = db.to_enu(o.lat_deg, o.lon_deg, o.height_m + 2.0).unwrap();
    /// assert!(enu.x().abs() < 1e-6 && (enu.z() - 2.0).abs() < 1e-6);
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn to_enu(&self, lat_deg: f64, lon_deg: f64, height_m: f64) -> Option<Point3<Enu>> {
        self.frame.map(|f| enu_of(&f, lat_deg, lon_deg, height_m))
    }

    /// Signs whose horizontal distance to `(east_m, north_m)` in the local ENU
    /// frame is at most `radius_m`, nearest first (ties by id). A negative or
    /// NaN radius or a non-finite point gives no sign; an infinite radius
    /// gives all.
    ///
    /// ```
    /// use infraloc_io::signs::SignDatabase;
    /// let db = SignDatabase::from_path(concat!(env!("CARGO_MANIFEST_DIR"),
    ///     "/../../examples/signs/passive_straight.geojson"))?;
    /// let first = db.enu("c0de01").unwrap();
    /// // The signs are 42 m apart: within 90 m of the first are the first three.
    /// let ids: Vec<&str> = db.within(first.x(), first.y(), 90.0)
    ///     .iter().map(|s| s.id.as_str()).collect();
    /// assert_eq!(ids, ["c0de01", "c0de02", "c0de03"]);
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn within(&self, east_m: f64, north_m: f64, radius_m: f64) -> Vec<&SignRecord> {
        self.nearby(east_m, north_m, radius_m).into_iter().map(|h| h.record).collect()
    }

    /// Like [`SignDatabase::within`], for a WGS84 query point (projected at
    /// the origin's height; only the horizontal distance counts).
    ///
    /// ```
    /// use infraloc_io::signs::SignDatabase;
    /// let db = SignDatabase::from_path(concat!(env!("CARGO_MANIFEST_DIR"),
    ///     "/../../examples/signs/passive_straight.csv"))?;
    /// // The road origin: the first sign is 42 m east and 7.5 m south of it.
    /// let near = db.within_geodetic(30.6185, -96.3365, 45.0);
    /// assert_eq!(near.len(), 1);
    /// assert_eq!(near[0].id, "c0de01");
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn within_geodetic(&self, lat_deg: f64, lon_deg: f64, radius_m: f64) -> Vec<&SignRecord> {
        self.nearby_geodetic(lat_deg, lon_deg, radius_m).into_iter().map(|h| h.record).collect()
    }

    /// Like [`SignDatabase::within`], also returning each sign's ENU position
    /// and distance.
    ///
    /// ```
    /// use infraloc_io::signs::SignDatabase;
    /// let db = SignDatabase::from_path(concat!(env!("CARGO_MANIFEST_DIR"),
    ///     "/../../examples/signs/passive_straight.csv"))?;
    /// let a = db.enu("c0de01").unwrap();
    /// let hits = db.nearby(a.x(), a.y(), 50.0);
    /// assert_eq!(hits.len(), 2);
    /// assert!((hits[1].distance_m - 42.0).abs() < 1e-3);
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn nearby(&self, east_m: f64, north_m: f64, radius_m: f64) -> Vec<SignHit<'_>> {
        let mut hits = Vec::new();
        if !(radius_m >= 0.0 && east_m.is_finite() && north_m.is_finite()) {
            return hits;
        }
        let mut consider = |i: usize| {
            let enu = self.enu[i];
            let distance_m = (enu.x() - east_m).hypot(enu.y() - north_m);
            if distance_m <= radius_m {
                hits.push(SignHit { record: &self.records[i], enu, distance_m });
            }
        };
        if radius_m.is_finite() {
            self.grid.candidates(east_m, north_m, radius_m, consider);
        } else {
            (0..self.records.len()).for_each(&mut consider);
        }
        hits.sort_by(|a, b| {
            a.distance_m.total_cmp(&b.distance_m).then_with(|| a.record.id.cmp(&b.record.id))
        });
        hits
    }

    /// Like [`SignDatabase::nearby`], for a WGS84 query point (projected at
    /// the origin's height).
    ///
    /// ```
    /// use infraloc_io::signs::SignDatabase;
    /// let db = SignDatabase::from_path(concat!(env!("CARGO_MANIFEST_DIR"),
    ///     "/../../examples/signs/passive_straight.csv"))?;
    /// let hits = db.nearby_geodetic(30.6185, -96.3365, 100.0);
    /// let ids: Vec<&str> = hits.iter().map(|h| h.record.id.as_str()).collect();
    /// assert_eq!(ids, ["c0de01", "c0de02"]);
    /// assert!((hits[0].distance_m - 42.0_f64.hypot(7.5)).abs() < 1e-2);
    /// # Ok::<(), infraloc_io::IoError>(())
    /// ```
    pub fn nearby_geodetic(&self, lat_deg: f64, lon_deg: f64, radius_m: f64) -> Vec<SignHit<'_>> {
        let Some(origin) = self.origin else {
            return Vec::new();
        };
        match self.to_enu(lat_deg, lon_deg, origin.height_m) {
            Some(p) => self.nearby(p.x(), p.y(), radius_m),
            None => Vec::new(),
        }
    }
}

/// Builds an [`IoError::Signs`].
pub(crate) fn signs_error(path: &Path, location: &str, message: impl Into<String>) -> IoError {
    IoError::Signs {
        path: PathBuf::from(path),
        location: location.to_owned(),
        message: message.into(),
    }
}

/// `base (id "x")`, or `base` when the id is unknown.
pub(crate) fn locate(base: &str, id: Option<&str>) -> String {
    match id {
        Some(id) => format!("{base} (id {id:?})"),
        None => base.to_owned(),
    }
}

fn read_text(path: &Path) -> Result<String, IoError> {
    std::fs::read_to_string(path).map_err(|source| IoError::Io { path: path.to_path_buf(), source })
}

fn check_origin(o: &GeodeticPosition) -> Result<(), IoError> {
    let ok = o.lat_deg.is_finite()
        && (-90.0..=90.0).contains(&o.lat_deg)
        && o.lon_deg.is_finite()
        && (-180.0..=180.0).contains(&o.lon_deg)
        && o.height_m.is_finite();
    if ok {
        Ok(())
    } else {
        Err(IoError::InvalidArgument {
            name: "origin".to_owned(),
            message: format!(
                "must have latitude in [-90, 90], longitude in [-180, 180] and a finite height, got {o:?}"
            ),
        })
    }
}

/// Mean latitude, longitude (unwrapped about the first sign, so signs either
/// side of the antimeridian average correctly) and height.
fn centroid(records: &[SignRecord]) -> Option<GeodeticPosition> {
    let first = records.first()?;
    let n = records.len() as f64;
    let (mut lat, mut dlon, mut h) = (0.0, 0.0, 0.0);
    for r in records {
        lat += r.lat_deg;
        dlon += wrap_deg(r.lon_deg - first.lon_deg);
        h += r.height_m;
    }
    let lon = wrap_deg(first.lon_deg + dlon / n);
    Some(GeodeticPosition { lat_deg: (lat / n).clamp(-90.0, 90.0), lon_deg: lon, height_m: h / n })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enu_matches_proj_topocentric_reference() {
        // Reference from PROJ 9.1: `cct +proj=pipeline +step +proj=cart +ellps=WGS84
        // +step +proj=topocentric +ellps=WGS84 +lat_0=30.6 +lon_0=-96.3 +h_0=50`.
        let frame = LocalTangentPlane::new(geodetic(30.6, -96.3, 50.0));
        let p = enu_of(&frame, 30.6185, -96.3365, 100.0);
        let expected = [-3_499.760_416, 2_051.561_016, 48.709_367];
        for (got, want) in p.to_array().into_iter().zip(expected) {
            assert!((got - want).abs() < 1e-5, "{p:?} vs {expected:?}");
        }
    }

    #[test]
    fn centroid_across_antimeridian() {
        let mk = |lon: f64| SignRecord {
            id: "a".into(),
            lat_deg: 0.0,
            lon_deg: lon,
            height_m: 0.0,
            code_width_m: 1.0,
            code_height_m: 1.0,
            facing: Facing::PerpendicularToRoad,
            sign_type: DEFAULT_SIGN_TYPE.into(),
            retroreflector: false,
        };
        let c = centroid(&[mk(179.999), mk(-179.999)]).unwrap();
        assert!((c.lon_deg.abs() - 180.0).abs() < 1e-9, "{c:?}");
    }
}
