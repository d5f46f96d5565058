//! Converts a sign database (GeoJSON, CSV or GeoPackage) to a GeoPackage:
//! `cargo run -p infraloc-io --example signs_import -- IN OUT.gpkg`.

use infraloc_io::signs::SignDatabase;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, output] = args.as_slice() else {
        eprintln!("usage: signs_import INPUT(.geojson|.json|.csv|.gpkg) OUTPUT.gpkg");
        std::process::exit(2);
    };
    // The whole import is these two calls.
    let result = SignDatabase::from_path(input).and_then(|db| db.write_gpkg(output).map(|()| db));
    match result {
        Ok(db) => println!("wrote {} signs to {output}", db.len()),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
