//! Converts a sign database (GeoJSON, CSV or GeoPackage) to a GeoPackage:
//! `cargo run -p infraloc-io --example signs_import -- IN OUT.gpkg`.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (Some(input), Some(output)) = (args.next(), args.next()) else {
        eprintln!("usage: signs_import INPUT(.geojson|.json|.csv|.gpkg) OUTPUT.gpkg");
        std::process::exit(2);
    };
    let db = infraloc_io::signs::SignDatabase::from_path(&input)?;
    db.write_gpkg(&output)?;
    println!("wrote {} signs to {output}", db.len());
    Ok(())
}
