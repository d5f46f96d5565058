//! Integration tests of the sign database: example data, queries, readers,
//! the GeoPackage writer (round trip, overwrite, GDAL check) and one test per
//! error class.

use std::path::{Path, PathBuf};

use infraloc_io::IoError;
use infraloc_io::signs::{
    DEFAULT_SIGN_TYPE, Facing, GeodeticPosition, Origin, SignDatabase, SignDatabaseOptions,
    SignRecord,
};

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/signs").join(name)
}

/// Writes `content` to `dir/name` and returns the path.
fn write(dir: &tempfile::TempDir, name: &str, content: &str) -> PathBuf {
    let p = dir.path().join(name);
    std::fs::write(&p, content).unwrap();
    p
}

/// Reads `content` as file `name` and returns the error's message, checking
/// that it names the file.
fn read_err(name: &str, content: &str) -> (IoError, String) {
    let dir = tempfile::tempdir().unwrap();
    let p = write(&dir, name, content);
    let err = SignDatabase::from_path(&p).expect_err("expected an error");
    let msg = err.to_string();
    assert!(msg.contains(&p.display().to_string()), "error does not name the file: {msg}");
    assert_eq!(err.path(), Some(p.as_path()));
    (err, msg)
}

fn assert_contains(msg: &str, parts: &[&str]) {
    for part in parts {
        assert!(msg.contains(part), "{msg:?} does not contain {part:?}");
    }
}

fn record(id: &str, lat: f64, lon: f64) -> SignRecord {
    SignRecord {
        id: id.into(),
        lat_deg: lat,
        lon_deg: lon,
        height_m: 101.423,
        code_width_m: 0.374,
        code_height_m: 0.374,
        facing: Facing::PerpendicularToRoad,
        sign_type: DEFAULT_SIGN_TYPE.into(),
        retroreflector: false,
    }
}

const CSV_HEADER: &str =
    "id,lat_deg,lon_deg,height_m,code_width_m,code_height_m,facing,sign_type,retroreflector\n";

fn feature(coords: &str, props: &str) -> String {
    format!(
        r#"{{"type": "Feature", "geometry": {{"type": "Point", "coordinates": {coords}}}, "properties": {{{props}}}}}"#
    )
}

fn collection(features: &[String]) -> String {
    format!(r#"{{"type": "FeatureCollection", "features": [{}]}}"#, features.join(",\n"))
}

const GOOD_PROPS: &str =
    r#""id": "a1", "code_width_m": 0.374, "code_height_m": 0.374, "facing": "perpendicular""#;

// ---------------------------------------------------------------- example data

#[test]
fn example_geojson_has_eight_signs_on_a_straight_east_road() {
    let db = SignDatabase::from_path(example("passive_straight.geojson")).unwrap();
    assert_eq!(db.len(), 8);
    let ids: Vec<&str> = db.records().iter().map(|r| r.id.as_str()).collect();
    assert_eq!(
        ids,
        ["c0de01", "c0de02", "c0de03", "c0de04", "c0de05", "c0de06", "c0de07", "c0de08"]
    );
    for r in db.records() {
        assert_eq!(r.facing, Facing::PerpendicularToRoad);
        assert_eq!(r.sign_type, "smartcode");
        assert!(!r.retroreflector);
        assert_eq!((r.code_width_m, r.code_height_m), (0.374, 0.374));
        // Code centre 1.61 m - half the code height above ~100 m ground.
        assert!((r.height_m - (100.0 + 1.61 - 0.374 / 2.0)).abs() < 1e-9);
    }
    // 42 m apart, 7.5 m right (south) of the road that starts at the origin.
    let road_origin = db.to_enu(30.6185, -96.3365, 100.0).unwrap();
    for (k, (r, enu)) in db.iter_enu().enumerate() {
        let along = enu.x() - road_origin.x();
        assert!((along - 42.0 * (k as f64 + 1.0)).abs() < 2e-3, "{} at {along}", r.id);
        let road_here = db.to_enu(30.6185, r.lon_deg, 100.0).unwrap();
        let offset = enu.y() - road_here.y();
        assert!((offset + 7.5).abs() < 2e-3, "{} offset {offset}", r.id);
    }
}

#[test]
fn example_csv_equals_example_geojson() {
    let csv = SignDatabase::from_path(example("passive_straight.csv")).unwrap();
    let json = SignDatabase::from_path(example("passive_straight.geojson")).unwrap();
    assert_eq!(csv.records(), json.records());
    assert_eq!(csv.origin(), json.origin());
}

// ---------------------------------------------------------------- lookups & queries

#[test]
fn database_is_shareable_across_threads() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<SignDatabase>();
    assert_send_sync::<IoError>();
}

#[test]
fn facing_serde_uses_radians() {
    let json = serde_json::to_string(&Facing::from_yaw_deg(90.0)).unwrap();
    assert_eq!(json, r#"{"kind":"yaw","yaw_rad":1.5707963267948966}"#);
    let back: Facing = serde_json::from_str(r#"{"kind":"perpendicular_to_road"}"#).unwrap();
    assert_eq!(back, Facing::PerpendicularToRoad);
}

#[test]
fn get_normalises_the_query() {
    let db = SignDatabase::from_path(example("passive_straight.csv")).unwrap();
    assert_eq!(db.get("c0de05").unwrap().id, "c0de05");
    assert_eq!(db.get(" C0De05\t").unwrap().id, "c0de05");
    assert!(db.get("c0de09").is_none());
    assert!(db.get("").is_none());
    assert!(db.get("zz").is_none());
    assert!(db.enu("C0DE05").is_some());
}

#[test]
fn ids_are_normalised_on_input() {
    let db = SignDatabase::from_csv_str(&format!(
        "{CSV_HEADER}  AB12 ,30.6,-96.3,100,0.3,0.3,perpendicular,,\n"
    ))
    .unwrap();
    let r = db.get("ab12").unwrap();
    assert_eq!(r.id, "ab12");
    assert_eq!(r.sign_type, DEFAULT_SIGN_TYPE);
    assert!(!r.retroreflector);
}

#[test]
fn within_is_sorted_and_inclusive() {
    let db = SignDatabase::from_path(example("passive_straight.geojson")).unwrap();
    let p = db.enu("c0de04").unwrap();
    let hits = db.nearby(p.x(), p.y(), 84.01);
    let ids: Vec<&str> = hits.iter().map(|h| h.record.id.as_str()).collect();
    // Ties (c0de03 / c0de05 at 42 m) are broken by id.
    assert_eq!(ids, ["c0de04", "c0de03", "c0de05", "c0de02", "c0de06"]);
    assert!(hits.windows(2).all(|w| w[0].distance_m <= w[1].distance_m));
    assert_eq!(hits[0].distance_m, 0.0);
    assert_eq!(hits[0].enu, p);
    // Exactly at the distance counts.
    let d = hits[4].distance_m;
    assert_eq!(db.within(p.x(), p.y(), d).len(), 5);
    assert_eq!(db.within(p.x(), p.y(), d * (1.0 - 1e-12)).len(), 4);
    // Degenerate radii and points.
    assert_eq!(db.within(p.x(), p.y(), 0.0).len(), 1);
    assert!(db.within(p.x(), p.y(), -1.0).is_empty());
    assert!(db.within(p.x(), p.y(), f64::NAN).is_empty());
    assert!(db.within(f64::NAN, p.y(), 10.0).is_empty());
    assert!(db.within(f64::INFINITY, p.y(), 10.0).is_empty());
    assert_eq!(db.within(p.x(), p.y(), f64::INFINITY).len(), 8);
    assert_eq!(db.within(1e300, -1e300, 1e308).len(), 8);
}

#[test]
fn within_geodetic_matches_within() {
    let db = SignDatabase::from_path(example("passive_straight.csv")).unwrap();
    let s = db.get("c0de06").unwrap();
    let by_geo = db.within_geodetic(s.lat_deg, s.lon_deg, 50.0);
    let p = db.enu("c0de06").unwrap();
    let by_enu = db.within(p.x(), p.y(), 50.0);
    assert_eq!(by_geo, by_enu);
    assert_eq!(by_geo.len(), 3);
    assert!(db.within_geodetic(0.0, 0.0, 1000.0).is_empty());
}

/// A tiny deterministic generator (no `rand` dependency needed).
fn lcg(state: &mut u64) -> f64 {
    *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

#[test]
fn grid_query_agrees_with_brute_force() {
    let mut s = 42;
    let records: Vec<SignRecord> = (0..300)
        .map(|i| {
            let lat = 30.61 + 0.02 * lcg(&mut s);
            let lon = -96.35 + 0.02 * lcg(&mut s);
            record(&format!("{i:x}"), lat, lon)
        })
        .collect();
    for cell in [0.5, 7.0, 50.0, 5000.0] {
        let options = SignDatabaseOptions { grid_cell_m: cell, ..Default::default() };
        let db = SignDatabase::with_options(records.clone(), &options).unwrap();
        for _ in 0..40 {
            let e = -1500.0 + 3000.0 * lcg(&mut s);
            let n = -1500.0 + 3000.0 * lcg(&mut s);
            let r = [0.0, 3.0, 60.0, 400.0, 5000.0][(lcg(&mut s) * 5.0) as usize];
            let got: Vec<&str> = db.within(e, n, r).iter().map(|x| x.id.as_str()).collect();
            let mut want: Vec<(f64, &str)> = db
                .iter_enu()
                .map(|(rec, p)| ((p.x() - e).hypot(p.y() - n), rec.id.as_str()))
                .filter(|(d, _)| *d <= r)
                .collect();
            want.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(b.1)));
            let want: Vec<&str> = want.into_iter().map(|x| x.1).collect();
            assert_eq!(got, want, "cell {cell}, query ({e}, {n}, {r})");
        }
    }
}

#[test]
fn origin_options() {
    let records = vec![record("a1", 30.6185, -96.3365), record("a2", 30.6195, -96.3355)];
    let first = SignDatabase::with_options(
        records.clone(),
        &SignDatabaseOptions { origin: Origin::FirstSign, ..Default::default() },
    )
    .unwrap();
    let e = first.enu("a1").unwrap();
    assert!(e.x().abs() < 1e-9 && e.y().abs() < 1e-9 && e.z().abs() < 1e-9);
    let a2 = first.enu("a2").unwrap();
    assert!(a2.x() > 90.0 && a2.y() > 100.0, "{a2:?}");

    let centroid = SignDatabase::new(records.clone()).unwrap();
    let o = centroid.origin().unwrap();
    assert!((o.lat_deg - 30.619).abs() < 1e-12 && (o.lon_deg + 96.336).abs() < 1e-12);
    let (c1, c2) = (centroid.enu("a1").unwrap(), centroid.enu("a2").unwrap());
    assert!((c1.x() + c2.x()).abs() < 1e-3 && (c1.y() + c2.y()).abs() < 1e-2);

    let fixed = GeodeticPosition { lat_deg: 30.6185, lon_deg: -96.3365, height_m: 100.0 };
    let db = SignDatabase::with_options(
        records.clone(),
        &SignDatabaseOptions { origin: Origin::Fixed(fixed), ..Default::default() },
    )
    .unwrap();
    assert_eq!(db.origin(), Some(fixed));
    assert!((db.enu("a1").unwrap().z() - 1.423).abs() < 1e-9);

    // An empty database has no automatic origin but keeps a fixed one.
    assert_eq!(SignDatabase::new(vec![]).unwrap().origin(), None);
    let empty_fixed = SignDatabase::with_options(
        vec![],
        &SignDatabaseOptions { origin: Origin::Fixed(fixed), ..Default::default() },
    )
    .unwrap();
    assert!(empty_fixed.within(0.0, 0.0, 1e9).is_empty());
    assert!(empty_fixed.to_enu(30.0, -96.0, 0.0).is_some());
}

#[test]
fn invalid_options_are_errors() {
    for cell in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = SignDatabase::with_options(
            vec![],
            &SignDatabaseOptions { grid_cell_m: cell, ..Default::default() },
        )
        .unwrap_err();
        assert!(matches!(err, IoError::InvalidArgument { .. }));
        assert_contains(&err.to_string(), &["grid_cell_m"]);
    }
    let err = SignDatabase::with_options(
        vec![],
        &SignDatabaseOptions {
            origin: Origin::Fixed(GeodeticPosition { lat_deg: 95.0, lon_deg: 0.0, height_m: 0.0 }),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert_contains(&err.to_string(), &["origin", "latitude"]);
}

#[test]
fn facing_yaw_is_read_in_degrees_and_normalised() {
    let text = collection(&[
        feature(
            "[-96.3, 30.6, 100]",
            r#""id": "1", "code_width_m": 0.3, "code_height_m": 0.3, "facing_deg": 270"#,
        ),
        feature(
            "[-96.3, 30.61, 100]",
            r#""id": "2", "code_width_m": 0.3, "code_height_m": 0.3, "facing": 90, "facing_deg": null"#,
        ),
    ]);
    let db = SignDatabase::from_geojson_str(&text).unwrap();
    let y1 = db.get("1").unwrap().facing.yaw_rad().unwrap();
    assert!((y1 + std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    assert_eq!(db.get("2").unwrap().facing.yaw_deg(), Some(90.0));

    let csv = SignDatabase::from_csv_str(&format!(
        "{CSV_HEADER}a,30.6,-96.3,100,0.3,0.3,-180,speed_limit,TRUE\nb,30.6,-96.31,100,0.3,0.3,PERPENDICULAR,,0\n"
    ))
    .unwrap();
    let a = csv.get("a").unwrap();
    assert_eq!(a.facing.yaw_deg(), Some(180.0));
    assert_eq!(a.sign_type, "speed_limit");
    assert!(a.retroreflector);
    assert_eq!(csv.get("b").unwrap().facing, Facing::PerpendicularToRoad);
}

#[test]
fn geojson_height_from_property_and_feature_id_member() {
    let text = collection(&[
        feature(
            "[-96.3, 30.6]",
            r#""id": "a1", "code_width_m": 0.3, "code_height_m": 0.3, "facing": "perpendicular", "height_m": 99.5"#,
        ),
        // Both given and agreeing is fine.
        feature(
            "[-96.3, 30.61, 99.5]",
            r#""id": "a2", "code_width_m": 0.3, "code_height_m": 0.3, "facing": "perpendicular", "height_m": 99.5"#,
        ),
        r#"{"type": "Feature", "id": "A3", "geometry": {"type": "Point", "coordinates": [-96.3, 30.62, 1]},
            "properties": {"code_width_m": 0.3, "code_height_m": 0.3, "facing": "perpendicular"}}"#
            .to_owned(),
    ]);
    let db = SignDatabase::from_geojson_str(&text).unwrap();
    assert_eq!(db.get("a1").unwrap().height_m, 99.5);
    assert_eq!(db.get("a2").unwrap().height_m, 99.5);
    assert_eq!(db.get("a3").unwrap().height_m, 1.0);
}

#[test]
fn byte_order_marks_are_accepted() {
    let csv = format!("\u{feff}{CSV_HEADER}a1,30.6,-96.3,100,0.3,0.3,0,,\n");
    assert_eq!(SignDatabase::from_csv_str(&csv).unwrap().len(), 1);
    let json = format!("\u{feff}{}", collection(&[feature("[-96.3, 30.6, 100]", GOOD_PROPS)]));
    assert_eq!(SignDatabase::from_geojson_str(&json).unwrap().len(), 1);
}

#[test]
fn csv_columns_in_any_order_with_comments() {
    let text = "# surveyed 2024\n\
                facing, ID ,lon_deg,lat_deg,code_height_m,code_width_m,height_m\n\
                90,ff,-96.3,30.6,0.2,0.3,100\n";
    let db = SignDatabase::from_csv_str(text).unwrap();
    let r = db.get("ff").unwrap();
    assert_eq!((r.lat_deg, r.lon_deg), (30.6, -96.3));
    assert_eq!((r.code_width_m, r.code_height_m), (0.3, 0.2));
}

// ---------------------------------------------------------------- GeoPackage

fn varied_records() -> Vec<SignRecord> {
    vec![
        SignRecord {
            facing: Facing::from_yaw_deg(180.0),
            retroreflector: true,
            ..record("c0de01", 30.618432349, -96.33606197)
        },
        SignRecord {
            facing: Facing::from_yaw_deg(-37.25),
            sign_type: "speed_limit".into(),
            height_m: -12.5,
            code_width_m: 0.6,
            code_height_m: 0.45,
            ..record("ff00", -33.8688, 151.2093)
        },
        record("0", 89.9, 179.99),
    ]
}

fn assert_same_records(a: &[SignRecord], b: &[SignRecord]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        // The yaw goes through degrees in the file: compare it with a tolerance.
        match (x.facing, y.facing) {
            (Facing::Yaw { yaw_rad: p }, Facing::Yaw { yaw_rad: q }) => {
                assert!((p - q).abs() < 1e-14, "{p} vs {q}")
            }
            (p, q) => assert_eq!(p, q),
        }
        let (mut x, mut y) = (x.clone(), y.clone());
        x.facing = Facing::PerpendicularToRoad;
        y.facing = Facing::PerpendicularToRoad;
        assert_eq!(x, y);
    }
}

#[test]
fn gpkg_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("signs.gpkg");
    let db = SignDatabase::new(varied_records()).unwrap();
    db.write_gpkg(&out).unwrap();
    let back = SignDatabase::from_path(&out).unwrap();
    assert_same_records(db.records(), back.records());

    let example = SignDatabase::from_path(example("passive_straight.geojson")).unwrap();
    example.write_gpkg(&out).unwrap();
    let back = SignDatabase::from_path(&out).unwrap();
    assert_eq!(example.records(), back.records());
}

#[test]
fn gpkg_header_and_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("signs.gpkg");
    SignDatabase::from_path(example("passive_straight.csv")).unwrap().write_gpkg(&out).unwrap();
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[..16], b"SQLite format 3\0");
    // SQLite header: user_version at offset 60, application_id at 68 (big-endian).
    assert_eq!(u32::from_be_bytes(bytes[60..64].try_into().unwrap()), 10300);
    assert_eq!(&bytes[68..72], b"GPKG");

    // The metadata tables (rusqlite is a dependency of the crate, so usable here).
    let conn = rusqlite::Connection::open(&out).unwrap();
    let srs: Vec<i64> = conn
        .prepare("SELECT srs_id FROM gpkg_spatial_ref_sys ORDER BY srs_id")
        .unwrap()
        .query_map([], |r| r.get(0))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(srs, [-1, 0, 4326]);
    let (data_type, min_x, min_y, max_x, max_y, srs_id): (String, f64, f64, f64, f64, i64) = conn
        .query_row(
            "SELECT data_type, min_x, min_y, max_x, max_y, srs_id FROM gpkg_contents \
             WHERE table_name = 'signs'",
            [],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?, r.get(5)?)),
        )
        .unwrap();
    assert_eq!(data_type, "features");
    assert_eq!(srs_id, 4326);
    assert_eq!((min_x, max_x), (-96.33606197, -96.332995764));
    assert_eq!((min_y, max_y), (30.618432349, 30.618432349));
    let geometry_column: (String, String, i64, i64, i64) = conn
        .query_row(
            "SELECT column_name, geometry_type_name, srs_id, z, m FROM gpkg_geometry_columns \
             WHERE table_name = 'signs'",
            [],
            |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, r.get(4)?)),
        )
        .unwrap();
    assert_eq!(geometry_column, ("geom".into(), "POINT".into(), 4326, 1, 0));
    let n: i64 = conn.query_row("SELECT count(*) FROM signs", [], |r| r.get(0)).unwrap();
    assert_eq!(n, 8);
}

#[test]
fn gpkg_overwrites_existing_file_atomically() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("signs.gpkg");
    std::fs::write(&out, "not a geopackage").unwrap();
    let big = SignDatabase::from_path(example("passive_straight.csv")).unwrap();
    big.write_gpkg(&out).unwrap();
    assert_eq!(SignDatabase::from_path(&out).unwrap().len(), 8);
    let small = SignDatabase::new(varied_records()).unwrap();
    small.write_gpkg(&out).unwrap();
    assert_eq!(SignDatabase::from_path(&out).unwrap().len(), 3);
    // No temporary or journal file is left behind.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["signs.gpkg"]);
}

#[test]
fn gpkg_write_to_missing_directory_is_an_io_error() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("no/such/dir/signs.gpkg");
    let db = SignDatabase::new(varied_records()).unwrap();
    let err = db.write_gpkg(&out).unwrap_err();
    assert!(matches!(err, IoError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("signs.gpkg"));
}

#[test]
fn gpkg_empty_database_writes_an_empty_layer() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("empty.gpkg");
    SignDatabase::new(vec![]).unwrap().write_gpkg(&out).unwrap();
    let err = SignDatabase::from_path(&out).unwrap_err();
    assert!(matches!(err, IoError::EmptySignDatabase { .. }));
    assert_contains(&err.to_string(), &["empty.gpkg", "holds no signs"]);
}

#[test]
fn gpkg_is_read_by_ogrinfo_when_available() {
    let Some(ogrinfo) = which("ogrinfo") else {
        println!(
            "note: `ogrinfo` (GDAL) is not on PATH; skipping the GDAL check of the GeoPackage"
        );
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("signs.gpkg");
    SignDatabase::from_path(example("passive_straight.geojson")).unwrap().write_gpkg(&out).unwrap();
    let output = std::process::Command::new(ogrinfo)
        .args(["-al", "-so"])
        .arg(&out)
        .output()
        .expect("running ogrinfo");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "ogrinfo failed: {stderr}");
    assert!(
        !stderr.contains("ERROR") && !stderr.contains("Warning"),
        "ogrinfo complained: {stderr}"
    );
    assert_contains(
        &stdout,
        &[
            "Layer name: signs",
            "Geometry: 3D Point",
            "Feature Count: 8",
            "WGS 84",
            "FID Column = fid",
            "Geometry Column = geom",
            "id: String",
            "code_width_m: Real",
            "code_height_m: Real",
            "facing: String",
            "facing_deg: Real",
            "sign_type: String",
            "retroreflector: Integer(Boolean)",
        ],
    );
}

fn which(program: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|dir| dir.join(program)).find(|p| p.is_file())
}

// ---------------------------------------------------------------- error classes

#[test]
fn error_duplicate_id() {
    let text = collection(&[
        feature("[-96.3, 30.6, 100]", GOOD_PROPS),
        feature(
            "[-96.3, 30.61, 100]",
            r#""id": " A1 ", "code_width_m": 0.3, "code_height_m": 0.3, "facing": "perpendicular""#,
        ),
    ]);
    let (_, msg) = read_err("dup.geojson", &text);
    assert_contains(&msg, &["features[1]", "duplicate id \"a1\"", "features[0]", "`id`"]);

    let csv = format!(
        "{CSV_HEADER}a1,30.6,-96.3,100,0.3,0.3,perpendicular,,\nb2,30.6,-96.3,100,0.3,0.3,0,,\nA1,30.6,-96.3,100,0.3,0.3,0,,\n"
    );
    let (_, msg) = read_err("dup.csv", &csv);
    assert_contains(&msg, &["line 4", "duplicate id", "line 2"]);

    let err =
        SignDatabase::new(vec![record("a1", 30.0, -96.0), record("A1", 31.0, -96.0)]).unwrap_err();
    assert_contains(&err.to_string(), &["<in-memory>", "record 1", "record 0", "duplicate"]);
}

#[test]
fn error_missing_field() {
    let text = collection(&[feature(
        "[-96.3, 30.6, 100]",
        r#""id": "a1", "code_height_m": 0.3, "facing": "perpendicular""#,
    )]);
    let (err, msg) = read_err("missing.geojson", &text);
    assert!(matches!(err, IoError::Signs { .. }));
    assert_contains(&msg, &["features[0] (id \"a1\")", "missing field `code_width_m`"]);

    let text = collection(&[feature(
        "[-96.3, 30.6, 100]",
        r#""id": "a1", "code_width_m": 0.3, "code_height_m": 0.3"#,
    )]);
    assert_contains(&read_err("f.geojson", &text).1, &["missing field `facing`"]);

    let text = collection(&[feature("[-96.3, 30.6]", GOOD_PROPS)]);
    assert_contains(&read_err("h.geojson", &text).1, &["missing field `height_m`"]);

    let text = collection(&[feature(
        "[-96.3, 30.6, 1]",
        r#""code_width_m": 0.3, "code_height_m": 0.3, "facing": "perpendicular""#,
    )]);
    assert_contains(&read_err("id.geojson", &text).1, &["features[0]", "missing field `id`"]);

    // CSV: a missing column, and an empty required cell.
    let (_, msg) = read_err(
        "col.csv",
        "id,lat_deg,lon_deg,height_m,code_width_m,facing\na1,30.6,-96.3,100,0.3,0\n",
    );
    assert_contains(&msg, &["header", "missing required column `code_height_m`"]);
    let (_, msg) = read_err(
        "cell.csv",
        &format!("{CSV_HEADER}a1,30.6,-96.3,100,0.3,0.3,0,,\na2,30.6,-96.3,,0.3,0.3,0,,\n"),
    );
    assert_contains(&msg, &["line 3 (id \"a2\")", "missing field `height_m`"]);
}

#[test]
fn error_impossible_values() {
    let cases: &[(&str, &str, &[&str])] = &[
        ("a1,30.6,-96.3,100,0,0.3,0,,", "zero.csv", &["line 2", "`code_width_m`", "> 0"]),
        ("a1,30.6,-96.3,100,0.3,-0.3,0,,", "neg.csv", &["line 2", "`code_height_m`", "-0.3"]),
        ("a1,91,-96.3,100,0.3,0.3,0,,", "lat.csv", &["`lat_deg`", "[-90, 90]", "91"]),
        ("a1,30.6,-181,100,0.3,0.3,0,,", "lon.csv", &["`lon_deg`", "[-180, 180]"]),
        ("a1,30.6,-96.3,NaN,0.3,0.3,0,,", "nan.csv", &["`height_m`", "NaN"]),
        ("a1,30.6,-96.3,100,inf,0.3,0,,", "inf.csv", &["`code_width_m`", "inf"]),
        ("a1,30.6,-96.3,100,0.3,0.3,inf,,", "yaw.csv", &["`facing`"]),
        ("a1,30.6,-96.3,100,0.3,0.3,sideways,,", "facing.csv", &["`facing`", "sideways"]),
        ("a1,30.6,-96.3,100,0.3,0.3,0,,maybe", "retro.csv", &["`retroreflector`", "maybe"]),
        ("a1,30.6,-96.3,100,0.3x,0.3,0,,", "num.csv", &["`code_width_m`", "must be a number"]),
        ("0xA1,30.6,-96.3,100,0.3,0.3,0,,", "hex.csv", &["line 2", "`id`", "hexadecimal", "0xA1"]),
        ("g1,30.6,-96.3,100,0.3,0.3,0,,", "hex2.csv", &["`id`", "hexadecimal"]),
    ];
    for (row, name, parts) in cases {
        let (err, msg) = read_err(name, &format!("{CSV_HEADER}{row}\n"));
        assert!(matches!(err, IoError::Signs { .. }), "{err:?}");
        assert_contains(&msg, parts);
    }

    let geo: &[(&str, &str, &[&str])] = &[
        ("[-96.3, 91, 1]", GOOD_PROPS, &["features[0] (id \"a1\")", "latitude", "91"]),
        ("[200, 30, 1]", GOOD_PROPS, &["longitude", "200"]),
        (
            "[-96.3, 30.6, 1]",
            r#""id": "a1", "code_width_m": -1, "code_height_m": 0.3, "facing": "perpendicular""#,
            &["`code_width_m`", "-1"],
        ),
        (
            "[-96.3, 30.6, 1]",
            r#""id": "a1", "code_width_m": "0.3", "code_height_m": 0.3, "facing": "perpendicular""#,
            &["`code_width_m`", "must be a number", "string"],
        ),
        (
            "[-96.3, 30.6, 1]",
            r#""id": "xyz", "code_width_m": 0.3, "code_height_m": 0.3, "facing": "perpendicular""#,
            &["`id`", "hexadecimal"],
        ),
        (
            "[-96.3, 30.6, 1]",
            r#""id": "", "code_width_m": 0.3, "code_height_m": 0.3, "facing": "perpendicular""#,
            &["`id`", "must not be empty"],
        ),
        (
            "[-96.3, 30.6, 1]",
            r#""id": 12, "code_width_m": 0.3, "code_height_m": 0.3, "facing": "perpendicular""#,
            &["features[0]", "`id`", "quote it"],
        ),
        (
            "[-96.3, 30.6, 1]",
            r#""id": "a1", "code_width_m": 0.3, "code_height_m": 0.3, "facing": "perpendicular", "facing_deg": 3"#,
            &["`facing` and `facing_deg`"],
        ),
        (
            "[-96.3, 30.6, 1]",
            r#""id": "a1", "code_width_m": 0.3, "code_height_m": 0.3, "facing": "perpendicular", "retroreflector": "yes""#,
            &["`retroreflector`", "true or false"],
        ),
        (
            "[-96.3, 30.6, 1]",
            r#""id": "a1", "code_width_m": 0.3, "code_height_m": 0.3, "facing": "perpendicular", "height_m": 5"#,
            &["`height_m`", "disagrees"],
        ),
        (
            "[-96.3, 30.6, 1]",
            r#""id": "a1", "code_width_m": 0.3, "code_height_m": 0.3, "facing_degs": 3"#,
            &["unknown property `facing_degs`"],
        ),
        ("[-96.3, 30.6, 1, 7]", GOOD_PROPS, &["geometry", "got 4 values"]),
    ];
    for (i, (coords, props, parts)) in geo.iter().enumerate() {
        let text = collection(&[feature(coords, props)]);
        let (_, msg) = read_err(&format!("bad{i}.geojson"), &text);
        assert_contains(&msg, parts);
    }

    // In-memory records are checked too.
    let mut r = record("a1", 30.0, -96.0);
    r.code_width_m = f64::NAN;
    let err = SignDatabase::new(vec![r]).unwrap_err();
    assert_contains(&err.to_string(), &["<in-memory>", "record 0 (id \"a1\")", "code_width_m"]);
}

#[test]
fn error_non_point_geometry() {
    let line = r#"{"type": "Feature", "geometry": {"type": "LineString", "coordinates": [[-96.3, 30.6], [-96.2, 30.6]]},
                  "properties": {"id": "b2", "code_width_m": 0.3, "code_height_m": 0.3, "facing": "perpendicular"}}"#;
    let text = collection(&[feature("[-96.3, 30.6, 1]", GOOD_PROPS), line.to_owned()]);
    let (_, msg) = read_err("line.geojson", &text);
    assert_contains(&msg, &["features[1] (id \"b2\")", "expected a Point", "LineString"]);

    let null = r#"{"type": "Feature", "geometry": null, "properties": {"id": "b2"}}"#;
    let (_, msg) = read_err("null.geojson", &collection(&[null.to_owned()]));
    assert_contains(&msg, &["features[0] (id \"b2\")", "geometry", "missing"]);

    let (_, msg) = read_err("single.geojson", &feature("[-96.3, 30.6, 1]", GOOD_PROPS));
    assert_contains(&msg, &["FeatureCollection", "single Feature"]);
}

#[test]
fn error_malformed_files() {
    // Malformed JSON names the line and column.
    let (err, msg) = read_err(
        "broken.geojson",
        "{\"type\": \"FeatureCollection\",\n \"features\": [\n  {\"type\": \"Feature\",, }]}",
    );
    assert!(matches!(err, IoError::Json { .. }), "{err:?}");
    assert_contains(&msg, &["malformed JSON", "line 3"]);
    let (err, _) = read_err("notgeo.json", r#"{"type": "Nonsense"}"#);
    assert!(matches!(err, IoError::Json { .. }), "{err:?}");

    // Malformed CSV: wrong number of fields, unknown or duplicate column,
    // missing header, invalid UTF-8.
    let (_, msg) = read_err(
        "fields.csv",
        &format!("{CSV_HEADER}a1,30.6,-96.3,100,0.3,0.3,0,,\na2,30.6,-96.3\n"),
    );
    assert_contains(&msg, &["line 3", "expected 9 fields", "found 3"]);
    let (_, msg) = read_err(
        "unknown.csv",
        "id,lat_deg,lon_deg,height_m,code_width_m,code_height_m,facing,colour\n",
    );
    assert_contains(&msg, &["line 1 (header)", "unknown column \"colour\""]);
    let (_, msg) =
        read_err("twice.csv", "id,lat_deg,lon_deg,height_m,code_width_m,code_height_m,facing,id\n");
    assert_contains(&msg, &["duplicate column"]);
    let (_, msg) = read_err("blank.csv", "\n\n");
    assert_contains(&msg, &["missing header row"]);
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("latin1.csv");
    let mut bytes = CSV_HEADER.as_bytes().to_vec();
    bytes.extend_from_slice(b"a1,30.6,-96.3,100,0.3,0.3,0,caf\xe9,\n");
    std::fs::write(&p, bytes).unwrap();
    let err = SignDatabase::from_path(&p).unwrap_err();
    assert!(err.to_string().contains("latin1.csv"), "{err}");

    // A GeoPackage that is not an SQLite database, or not a GeoPackage.
    let (err, msg) = read_err("garbage.gpkg", "this is not sqlite, not at all, no no no ....");
    assert!(matches!(err, IoError::Sqlite { .. }), "{err:?}");
    assert_contains(&msg, &["SQLite error"]);

    // Unsupported extension and missing file.
    let (err, msg) = read_err("signs.txt", "");
    assert!(matches!(err, IoError::UnsupportedFormat { .. }));
    assert_contains(&msg, &[".geojson", ".csv", ".gpkg"]);
    for name in ["nope.csv", "nope.geojson", "nope.gpkg"] {
        let missing = dir.path().join(name);
        let err = SignDatabase::from_path(&missing).unwrap_err();
        assert!(matches!(err, IoError::Io { .. }), "{err:?}");
        assert!(err.to_string().contains(name));
    }
}

#[test]
fn error_empty_database() {
    for (name, content) in [
        ("empty.geojson", r#"{"type": "FeatureCollection", "features": []}"#.to_owned()),
        ("empty.csv", CSV_HEADER.to_owned()),
    ] {
        let (err, msg) = read_err(name, &content);
        assert!(matches!(err, IoError::EmptySignDatabase { .. }), "{err:?}");
        assert!(msg.ends_with(&format!("{name} holds no signs")), "{msg}");
    }
    assert!(matches!(
        SignDatabase::from_csv_str(CSV_HEADER),
        Err(IoError::EmptySignDatabase { .. })
    ));
    // Building an empty database in memory is allowed.
    assert!(SignDatabase::new(vec![]).unwrap().is_empty());
}

#[test]
fn readers_never_panic_on_truncated_input() {
    for name in ["passive_straight.geojson", "passive_straight.csv"] {
        let text = std::fs::read_to_string(example(name)).unwrap();
        for cut in 0..text.len() {
            if !text.is_char_boundary(cut) {
                continue;
            }
            let prefix = &text[..cut];
            let _ = if name.ends_with(".csv") {
                SignDatabase::from_csv_str(prefix)
            } else {
                SignDatabase::from_geojson_str(prefix)
            };
        }
    }
}

#[test]
fn gpkg_passes_gdal_validator_when_available() {
    // GDAL's validate_gpkg.py (Debian: python3-gdal, pulled in by gdal-bin).
    let module = "osgeo_utils.samples.validate_gpkg";
    // The Python on PATH may not be the one GDAL's bindings were installed for.
    let python = ["python3", "/usr/bin/python3"].into_iter().find(|py| {
        std::process::Command::new(py)
            .args(["-c", &format!("import {module}")])
            .output()
            .is_ok_and(|o| o.status.success())
    });
    let Some(python) = python else {
        println!("note: GDAL's validate_gpkg.py is not importable; skipping the validation");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    for (name, db) in [
        ("signs.gpkg", SignDatabase::new(varied_records()).unwrap()),
        ("empty.gpkg", SignDatabase::new(vec![]).unwrap()),
    ] {
        let out = dir.path().join(name);
        db.write_gpkg(&out).unwrap();
        let output = std::process::Command::new(python)
            .args(["-m", module, "--extra", "--warning-as-error"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            output.status.success(),
            "{name}: {}{}",
            String::from_utf8_lossy(&output.stdout),
            String::from_utf8_lossy(&output.stderr)
        );
    }
}

/// Writes the example as a GeoPackage, applies `sql` to it and reads it back.
fn read_edited_gpkg(sql: &str) -> Result<SignDatabase, IoError> {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("edited.gpkg");
    SignDatabase::from_path(example("passive_straight.csv")).unwrap().write_gpkg(&out).unwrap();
    rusqlite::Connection::open(&out).unwrap().execute_batch(sql).unwrap();
    SignDatabase::from_path(&out)
}

#[test]
fn gpkg_edited_in_gis_software() {
    // Optional columns may be dropped, extra columns are ignored.
    let db = read_edited_gpkg(
        "ALTER TABLE signs DROP COLUMN sign_type; ALTER TABLE signs ADD COLUMN note TEXT;\
         UPDATE signs SET facing = NULL, facing_deg = 45, retroreflector = 1 WHERE id = 'c0de02';",
    )
    .unwrap();
    assert_eq!(db.len(), 8);
    let r = db.get("c0de02").unwrap();
    assert_eq!(r.sign_type, DEFAULT_SIGN_TYPE);
    assert_eq!(r.facing.yaw_deg(), Some(45.0));
    assert!(r.retroreflector);
}

#[test]
fn error_gpkg_content() {
    let cases: &[(&str, &[&str])] = &[
        (
            "UPDATE signs SET code_width_m = -1 WHERE fid = 3",
            &["edited.gpkg", "fid 3 (id \"c0de03\")", "`code_width_m`", "-1"],
        ),
        (
            "UPDATE signs SET geom = NULL WHERE fid = 2",
            &["fid 2 (id \"c0de02\")", "geometry", "missing"],
        ),
        (
            "UPDATE signs SET geom = x'47500001' WHERE fid = 2",
            &["fid 2", "geometry", "invalid GeoPackage geometry"],
        ),
        ("UPDATE signs SET facing_deg = 10 WHERE fid = 1", &["fid 1", "`facing`", "perpendicular"]),
        ("UPDATE signs SET facing = NULL WHERE fid = 1", &["fid 1", "missing field `facing`"]),
        ("UPDATE signs SET id = 'zz' WHERE fid = 4", &["fid 4 (id \"zz\")", "`id`", "hexadecimal"]),
        (
            "ALTER TABLE signs DROP COLUMN code_height_m",
            &["layer `signs`", "missing column `code_height_m`"],
        ),
        ("DELETE FROM gpkg_geometry_columns", &["no feature layer `signs`"]),
        ("PRAGMA application_id = 0", &["not a GeoPackage", "application_id"]),
    ];
    for (sql, parts) in cases {
        let err = read_edited_gpkg(sql).expect_err(sql);
        assert!(matches!(err, IoError::Signs { .. }), "{sql}: {err:?}");
        assert_contains(&err.to_string(), parts);
    }
}
