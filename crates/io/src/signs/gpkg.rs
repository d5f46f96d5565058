//! OGC GeoPackage writer and reader for the sign database.
//!
//! Layout written (GeoPackage 1.3, <https://www.geopackage.org/spec/>):
//! * SQLite header: `application_id` = 0x47504B47 ("GPKG"), `user_version` = 10300;
//! * `gpkg_spatial_ref_sys` with the required rows -1, 0 and 4326;
//! * `gpkg_contents`: one `features` row for table `signs` with its bounding box;
//! * `gpkg_geometry_columns`: `signs.geom`, `POINT`, srs 4326, z = 1, m = 0;
//! * feature table `signs` (`fid INTEGER PRIMARY KEY AUTOINCREMENT`, `geom POINT`
//!   and the attribute columns).
//!
//! A geometry blob is a GeoPackage binary header — magic `GP`, version 0,
//! flags (bit 0: little-endian header, bits 1-3: envelope indicator, bit 4:
//! empty, bit 5: extended), int32 srs_id, optional envelope — followed by an
//! ISO WKB `PointZ` (type 1001), little-endian, x = lon, y = lat, z = height.
//! As GDAL does for points, no envelope is written (indicator 0); the reader
//! accepts any envelope and either byte order.

use std::path::Path;

use rusqlite::{Connection, OpenFlags, params};

use super::{Facing, RawSign, SignRecord, locate, signs_error};
use crate::atomic::AtomicFile;
use crate::error::IoError;

/// Name of the feature table / layer.
pub(crate) const LAYER: &str = "signs";
const GPKG_APPLICATION_ID: i32 = 0x4750_4B47;
const GPKG_USER_VERSION: i32 = 10300;
const SRS_ID: i32 = 4326;
const WKB_POINT: u32 = 1;
const WKB_POINT_Z: u32 = 1001;
const EWKB_Z_FLAG: u32 = 0x8000_0000;

const WGS84_WKT: &str = "GEOGCS[\"WGS 84\",DATUM[\"WGS_1984\",SPHEROID[\"WGS 84\",6378137,298.257223563,\
AUTHORITY[\"EPSG\",\"7030\"]],AUTHORITY[\"EPSG\",\"6326\"]],PRIMEM[\"Greenwich\",0,\
AUTHORITY[\"EPSG\",\"8901\"]],UNIT[\"degree\",0.0174532925199433,AUTHORITY[\"EPSG\",\"9122\"]],\
AXIS[\"Latitude\",NORTH],AXIS[\"Longitude\",EAST],AUTHORITY[\"EPSG\",\"4326\"]]";

const SCHEMA: &str = r#"
CREATE TABLE gpkg_spatial_ref_sys (
  srs_name TEXT NOT NULL,
  srs_id INTEGER NOT NULL PRIMARY KEY,
  organization TEXT NOT NULL,
  organization_coordsys_id INTEGER NOT NULL,
  definition TEXT NOT NULL,
  description TEXT
);
CREATE TABLE gpkg_contents (
  table_name TEXT NOT NULL PRIMARY KEY,
  data_type TEXT NOT NULL,
  identifier TEXT UNIQUE,
  description TEXT DEFAULT '',
  last_change DATETIME NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ','now')),
  min_x DOUBLE,
  min_y DOUBLE,
  max_x DOUBLE,
  max_y DOUBLE,
  srs_id INTEGER,
  CONSTRAINT fk_gc_r_srs_id FOREIGN KEY (srs_id) REFERENCES gpkg_spatial_ref_sys(srs_id)
);
CREATE TABLE gpkg_geometry_columns (
  table_name TEXT NOT NULL,
  column_name TEXT NOT NULL,
  geometry_type_name TEXT NOT NULL,
  srs_id INTEGER NOT NULL,
  z TINYINT NOT NULL,
  m TINYINT NOT NULL,
  CONSTRAINT pk_geom_cols PRIMARY KEY (table_name, column_name),
  CONSTRAINT uk_gc_table_name UNIQUE (table_name),
  CONSTRAINT fk_gc_tn FOREIGN KEY (table_name) REFERENCES gpkg_contents(table_name),
  CONSTRAINT fk_gc_srs FOREIGN KEY (srs_id) REFERENCES gpkg_spatial_ref_sys (srs_id)
);
CREATE TABLE signs (
  fid INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL,
  geom POINT,
  id TEXT NOT NULL UNIQUE,
  code_width_m REAL NOT NULL,
  code_height_m REAL NOT NULL,
  facing TEXT,
  facing_deg REAL,
  sign_type TEXT NOT NULL,
  retroreflector BOOLEAN NOT NULL
);
"#;

/// Writes `records` to `path` as a GeoPackage, replacing any existing file.
pub(crate) fn write(path: &Path, records: &[SignRecord]) -> Result<(), IoError> {
    // Written beside the target and renamed on success; deleted on any error.
    let tmp = AtomicFile::create(path)?;
    let sql_err = |source| IoError::Sqlite { path: path.to_path_buf(), source };
    let mut conn = Connection::open(tmp.temp_path()).map_err(sql_err)?;
    fill(&mut conn, records).map_err(sql_err)?;
    conn.close().map_err(|(_, e)| sql_err(e))?;
    tmp.commit()
}

fn fill(conn: &mut Connection, records: &[SignRecord]) -> rusqlite::Result<()> {
    conn.pragma_update(None, "application_id", GPKG_APPLICATION_ID)?;
    conn.pragma_update(None, "user_version", GPKG_USER_VERSION)?;
    let tx = conn.transaction()?;
    tx.execute_batch(SCHEMA)?;
    {
        let mut srs = tx.prepare(
            "INSERT INTO gpkg_spatial_ref_sys \
             (srs_name, srs_id, organization, organization_coordsys_id, definition, description) \
             VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
        )?;
        srs.execute(params![
            "Undefined cartesian SRS",
            -1,
            "NONE",
            -1,
            "undefined",
            "undefined cartesian coordinate reference system"
        ])?;
        srs.execute(params![
            "Undefined geographic SRS",
            0,
            "NONE",
            0,
            "undefined",
            "undefined geographic coordinate reference system"
        ])?;
        srs.execute(params![
            "WGS 84 geodetic",
            SRS_ID,
            "EPSG",
            4326,
            WGS84_WKT,
            "longitude/latitude coordinates in decimal degrees on the WGS 84 spheroid"
        ])?;
    }
    let bbox = bounding_box(records);
    tx.execute(
        "INSERT INTO gpkg_contents \
         (table_name, data_type, identifier, description, min_x, min_y, max_x, max_y, srs_id) \
         VALUES (?1, 'features', ?1, ?2, ?3, ?4, ?5, ?6, ?7)",
        params![
            LAYER,
            "infraloc sign database: coded road signs (code centre, WGS84 ellipsoidal height as Z)",
            bbox.map(|b| b[0]),
            bbox.map(|b| b[1]),
            bbox.map(|b| b[2]),
            bbox.map(|b| b[3]),
            SRS_ID
        ],
    )?;
    tx.execute(
        "INSERT INTO gpkg_geometry_columns \
         (table_name, column_name, geometry_type_name, srs_id, z, m) \
         VALUES (?1, 'geom', 'POINT', ?2, 1, 0)",
        params![LAYER, SRS_ID],
    )?;
    {
        let mut insert = tx.prepare(
            "INSERT INTO signs \
             (geom, id, code_width_m, code_height_m, facing, facing_deg, sign_type, retroreflector) \
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
        )?;
        for r in records {
            let (facing, facing_deg) = match r.facing {
                Facing::PerpendicularToRoad => (Some("perpendicular"), None),
                Facing::Yaw { yaw_rad } => (None, Some(yaw_rad.to_degrees())),
            };
            insert.execute(params![
                encode_point_z(r.lon_deg, r.lat_deg, r.height_m),
                r.id,
                r.code_width_m,
                r.code_height_m,
                facing,
                facing_deg,
                r.sign_type,
                r.retroreflector
            ])?;
        }
    }
    tx.commit()
}

/// `[min_lon, min_lat, max_lon, max_lat]`, or `None` for no record.
fn bounding_box(records: &[SignRecord]) -> Option<[f64; 4]> {
    let first = records.first()?;
    let init = [first.lon_deg, first.lat_deg, first.lon_deg, first.lat_deg];
    Some(records.iter().fold(init, |b, r| {
        [b[0].min(r.lon_deg), b[1].min(r.lat_deg), b[2].max(r.lon_deg), b[3].max(r.lat_deg)]
    }))
}

/// GeoPackage binary geometry: header (no envelope, little-endian) + ISO WKB PointZ.
pub(crate) fn encode_point_z(x: f64, y: f64, z: f64) -> Vec<u8> {
    let mut b = Vec::with_capacity(8 + 5 + 24);
    b.extend_from_slice(b"GP");
    b.push(0); // version 1 of the binary format
    b.push(0b0000_0001); // standard binary, non-empty, no envelope, little-endian
    b.extend_from_slice(&SRS_ID.to_le_bytes());
    b.push(1); // WKB little-endian
    b.extend_from_slice(&WKB_POINT_Z.to_le_bytes());
    for v in [x, y, z] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b
}

/// Decodes a GeoPackage binary Point / PointZ into `(x, y, z)`.
pub(crate) fn decode_point(blob: &[u8]) -> Result<(f64, f64, Option<f64>), String> {
    let bad = |what: &str| format!("geometry: invalid GeoPackage geometry blob: {what}");
    if blob.len() < 8 || &blob[..2] != b"GP" {
        return Err(bad("missing the `GP` magic"));
    }
    if blob[2] != 0 {
        return Err(bad(&format!("unsupported binary version {}", blob[2])));
    }
    let flags = blob[3];
    if flags & 0b0010_0000 != 0 {
        return Err(bad("extended GeoPackage geometry is not supported"));
    }
    if flags & 0b0001_0000 != 0 {
        return Err("geometry: empty; expected a Point".to_owned());
    }
    let header_le = flags & 1 == 1;
    let srs = read_i32(&blob[4..8], header_le);
    if srs != SRS_ID {
        return Err(format!(
            "geometry: srs_id {srs}, expected {SRS_ID} (WGS 84 longitude/latitude)"
        ));
    }
    let envelope_doubles = match (flags >> 1) & 0b111 {
        0 => 0,
        1 => 4,
        2 | 3 => 6,
        4 => 8,
        e => return Err(bad(&format!("envelope indicator {e}"))),
    };
    let wkb = blob.get(8 + 8 * envelope_doubles..).ok_or_else(|| bad("truncated envelope"))?;
    if wkb.len() < 5 {
        return Err(bad("truncated WKB"));
    }
    let le = match wkb[0] {
        0 => false,
        1 => true,
        o => return Err(bad(&format!("WKB byte order {o}"))),
    };
    let raw_type = read_u32(&wkb[1..5], le);
    let (has_z, dims) = match raw_type {
        WKB_POINT => (false, 2),
        WKB_POINT_Z => (true, 3),
        t if t == WKB_POINT | EWKB_Z_FLAG => (true, 3),
        t => {
            return Err(format!("geometry: expected a Point, found WKB geometry type {t}"));
        }
    };
    let coords = &wkb[5..];
    if coords.len() < 8 * dims {
        return Err(bad("truncated coordinates"));
    }
    let c = |k: usize| read_f64(&coords[8 * k..8 * k + 8], le);
    let (x, y) = (c(0), c(1));
    if x.is_nan() && y.is_nan() {
        return Err("geometry: empty point; expected a Point".to_owned());
    }
    Ok((x, y, has_z.then(|| c(2))))
}

fn read_u32(b: &[u8], le: bool) -> u32 {
    let a = [b[0], b[1], b[2], b[3]];
    if le { u32::from_le_bytes(a) } else { u32::from_be_bytes(a) }
}

fn read_i32(b: &[u8], le: bool) -> i32 {
    read_u32(b, le) as i32
}

fn read_f64(b: &[u8], le: bool) -> f64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[..8]);
    if le { f64::from_le_bytes(a) } else { f64::from_be_bytes(a) }
}

/// Reads the `signs` layer of a GeoPackage written by [`write`] (or by GIS
/// software editing such a file).
pub(crate) fn read(path: &Path) -> Result<Vec<(String, SignRecord)>, IoError> {
    if !path.is_file() {
        // SQLite would happily "open" a missing file; report it like other readers.
        let source = std::fs::metadata(path).err().unwrap_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a regular file")
        });
        return Err(IoError::Io { path: path.to_path_buf(), source });
    }
    let sql_err = |source| IoError::Sqlite { path: path.to_path_buf(), source };
    let conn = Connection::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(sql_err)?;

    let app_id: i32 =
        conn.pragma_query_value(None, "application_id", |r| r.get(0)).map_err(sql_err)?;
    if app_id != GPKG_APPLICATION_ID {
        return Err(signs_error(
            path,
            "file",
            format!(
                "not a GeoPackage: SQLite application_id is {app_id:#x}, expected 0x47504b47 ('GPKG')"
            ),
        ));
    }
    let geometry: Option<(String, i32)> = conn
        .query_row(
            "SELECT column_name, srs_id FROM gpkg_geometry_columns WHERE table_name = ?1",
            [LAYER],
            |r| Ok((r.get(0)?, r.get(1)?)),
        )
        .map(Some)
        .or_else(|e| match e {
            rusqlite::Error::QueryReturnedNoRows => Ok(None),
            e => Err(sql_err(e)),
        })?;
    let Some((geom_col, srs)) = geometry else {
        return Err(signs_error(
            path,
            "file",
            format!("no feature layer `{LAYER}` in gpkg_geometry_columns"),
        ));
    };
    if srs != SRS_ID {
        return Err(signs_error(
            path,
            &format!("layer `{LAYER}`"),
            format!("srs_id {srs}, expected {SRS_ID} (WGS 84); reproject to EPSG:4326 first"),
        ));
    }

    // Which attribute columns exist (a layer edited in GIS software may have
    // lost an optional one, or gained others, which are ignored).
    let columns: Vec<String> = conn
        .prepare(&format!("PRAGMA table_info(\"{LAYER}\")"))
        .and_then(|mut st| {
            st.query_map([], |r| r.get::<_, String>(1))?.collect::<Result<Vec<_>, _>>()
        })
        .map_err(sql_err)?;
    let has = |c: &str| columns.iter().any(|x| x.eq_ignore_ascii_case(c));
    for required in ["id", "code_width_m", "code_height_m"] {
        if !has(required) {
            return Err(signs_error(
                path,
                &format!("layer `{LAYER}`"),
                format!("missing column `{required}`"),
            ));
        }
    }
    if !has("facing") && !has("facing_deg") {
        return Err(signs_error(
            path,
            &format!("layer `{LAYER}`"),
            "missing columns `facing` and `facing_deg` (at least one is needed)",
        ));
    }
    let optional = |c: &str| {
        if has(c) { format!("\"{c}\"") } else { "NULL".to_owned() }
    };
    // `rowid` is the feature table's INTEGER PRIMARY KEY (`fid`), whatever its name.
    let sql = format!(
        "SELECT rowid, \"{}\", id, code_width_m, code_height_m, {}, {}, {}, {} \
         FROM \"{LAYER}\" ORDER BY rowid",
        geom_col.replace('"', "\"\""),
        optional("facing"),
        optional("facing_deg"),
        optional("sign_type"),
        optional("retroreflector"),
    );
    let mut stmt = conn.prepare(&sql).map_err(sql_err)?;
    let mut rows = stmt.query([]).map_err(sql_err)?;
    let mut out = Vec::new();
    while let Some(row) = rows.next().map_err(sql_err)? {
        let fid: i64 = row.get(0).map_err(sql_err)?;
        let base = format!("fid {fid}");
        let id: Option<String> = row.get(2).ok().flatten();
        let location = locate(&base, id.as_deref());
        let raw = read_row(row, id).map_err(|m| signs_error(path, &location, m))?;
        let record = raw.finish().map_err(|m| signs_error(path, &location, m))?;
        out.push((location, record));
    }
    Ok(out)
}

fn read_row(row: &rusqlite::Row<'_>, id: Option<String>) -> Result<RawSign, String> {
    let column = |i: usize, name: &str| -> Result<rusqlite::types::Value, String> {
        row.get::<_, rusqlite::types::Value>(i).map_err(|e| format!("field `{name}`: {e}"))
    };
    use rusqlite::types::Value;
    let real = |i: usize, name: &str| -> Result<Option<f64>, String> {
        match column(i, name)? {
            Value::Null => Ok(None),
            Value::Real(v) => Ok(Some(v)),
            Value::Integer(v) => Ok(Some(v as f64)),
            other => Err(format!("field `{name}`: must be a number, got {other:?}")),
        }
    };
    let text = |i: usize, name: &str| -> Result<Option<String>, String> {
        match column(i, name)? {
            Value::Null => Ok(None),
            Value::Text(s) => Ok(Some(s)),
            other => Err(format!("field `{name}`: must be text, got {other:?}")),
        }
    };

    let (lon, lat, z) = match column(1, "geom")? {
        Value::Blob(b) => decode_point(&b)?,
        Value::Null => return Err("geometry: missing (NULL); expected a Point".to_owned()),
        other => return Err(format!("geometry: expected a blob, got {other:?}")),
    };
    if id.is_none() {
        // Distinguish NULL from a non-text id.
        text(2, "id")?;
    }
    let facing_text = text(5, "facing")?;
    let facing_deg = real(6, "facing_deg")?;
    let facing = match (facing_text.as_deref().map(str::trim), facing_deg) {
        (Some(t), None) if t.eq_ignore_ascii_case("perpendicular") => {
            Some(Facing::PerpendicularToRoad)
        }
        (Some(t), _) if !t.is_empty() => {
            return Err(format!(
                "field `facing`: must be 'perpendicular' (with `facing_deg` NULL) or NULL, got {t:?}"
            ));
        }
        (_, Some(deg)) => Some(Facing::from_yaw_deg(deg)),
        (_, None) => None,
    };
    let retroreflector = match column(8, "retroreflector")? {
        Value::Null => None,
        Value::Integer(0) => Some(false),
        Value::Integer(1) => Some(true),
        other => {
            return Err(format!(
                "field `retroreflector`: must be a boolean (0 or 1), got {other:?}"
            ));
        }
    };
    Ok(RawSign {
        id,
        lat_deg: Some(lat),
        lon_deg: Some(lon),
        height_m: z,
        code_width_m: real(3, "code_width_m")?,
        code_height_m: real(4, "code_height_m")?,
        facing,
        sign_type: text(7, "sign_type")?,
        retroreflector,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_blob_layout() {
        let b = encode_point_z(-96.3365, 30.6185, 101.5);
        assert_eq!(b.len(), 8 + 5 + 24);
        assert_eq!(&b[..4], &[b'G', b'P', 0, 1]);
        assert_eq!(i32::from_le_bytes([b[4], b[5], b[6], b[7]]), 4326);
        assert_eq!(b[8], 1);
        assert_eq!(u32::from_le_bytes([b[9], b[10], b[11], b[12]]), 1001);
        assert_eq!(decode_point(&b), Ok((-96.3365, 30.6185, Some(101.5))));
    }

    #[test]
    fn decodes_big_endian_with_envelope_and_2d() {
        // Big-endian header with an XY envelope, big-endian 2-D WKB point.
        let mut b = vec![b'G', b'P', 0, 0b0000_0010];
        b.extend_from_slice(&4326_i32.to_be_bytes());
        for v in [1.0_f64, 1.0, 2.0, 2.0] {
            b.extend_from_slice(&v.to_be_bytes());
        }
        b.push(0);
        b.extend_from_slice(&1_u32.to_be_bytes());
        b.extend_from_slice(&1.0_f64.to_be_bytes());
        b.extend_from_slice(&2.0_f64.to_be_bytes());
        assert_eq!(decode_point(&b), Ok((1.0, 2.0, None)));
    }

    #[test]
    fn rejects_bad_blobs() {
        assert!(decode_point(b"").is_err());
        assert!(decode_point(b"XX\0\x01\xe6\x10\0\0").is_err());
        let mut line = encode_point_z(0.0, 0.0, 0.0);
        line[9] = 2; // LineString
        assert!(decode_point(&line).unwrap_err().contains("expected a Point"));
        let truncated = &encode_point_z(0.0, 0.0, 0.0)[..20];
        assert!(decode_point(truncated).is_err());
        let mut other_srs = encode_point_z(0.0, 0.0, 0.0);
        other_srs[4..8].copy_from_slice(&3857_i32.to_le_bytes());
        assert!(decode_point(&other_srs).unwrap_err().contains("srs_id"));
    }
}
