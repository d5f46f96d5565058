//! Cross-check of WGS84 <-> ECEF <-> ENU against pymap3d 3.2.0 (fixture copied from
//! `shared/fixtures/pymap3d/wgs84_enu.csv`; see the workspace `tests/data/README.md`).

use infraloc_core::frames::{Enu, Point3};
use infraloc_core::geo::{Geodetic, LocalTangentPlane};

#[test]
fn every_row_matches_pymap3d_to_1mm_and_1e9_deg() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/pymap3d/wgs84_enu.csv");
    let mut rdr = csv::Reader::from_path(path).expect("fixture present");
    let mut rows = 0;
    let (mut max_enu, mut max_ecef, mut max_deg, mut max_h) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for rec in rdr.records() {
        let rec = rec.unwrap();
        let v: Vec<f64> = rec.iter().map(|s| s.parse().unwrap()).collect();
        let origin = Geodetic::from_degrees(v[0], v[1], v[2]).unwrap();
        let point = Geodetic::from_degrees(v[3], v[4], v[5]).unwrap();
        let ltp = LocalTangentPlane::new(origin);
        let enu = ltp.enu_from_geodetic(&point);
        max_enu = max_enu
            .max((enu.x() - v[6]).abs())
            .max((enu.y() - v[7]).abs())
            .max((enu.z() - v[8]).abs());
        let ecef = point.to_ecef().0;
        max_ecef = max_ecef
            .max((ecef.x - v[9]).abs())
            .max((ecef.y - v[10]).abs())
            .max((ecef.z - v[11]).abs());
        // Inverse: ENU from the fixture back to geodetic.
        let back = ltp.geodetic_from_enu(&Point3::<Enu>::new(v[6], v[7], v[8]));
        max_deg = max_deg.max((back.lat_deg() - v[3]).abs()).max((back.lon_deg() - v[4]).abs());
        max_h = max_h.max((back.height_m - v[5]).abs());
        rows += 1;
    }
    assert_eq!(rows, 1000);
    assert!(max_enu < 1e-3, "ENU max diff {max_enu} m");
    assert!(max_ecef < 1e-3, "ECEF max diff {max_ecef} m");
    assert!(max_deg < 1e-9, "lat/lon max diff {max_deg} deg");
    assert!(max_h < 1e-3, "height max diff {max_h} m");
}
