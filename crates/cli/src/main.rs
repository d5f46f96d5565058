//! `infraloc`: localize vehicles where GPS fails, using the road's own infrastructure.

use anyhow::Result;
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "infraloc",
    version,
    about = "Infrastructure-enabled vehicle localization (passive signs + active road-side tracking)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the main job on embedded defaults and print the results table.
    Demo {
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Sign database tools.
    Signs {
        #[command(subcommand)]
        command: SignsCommand,
    },
    /// Short benchmarks on this machine (medians measured now).
    Bench {
        /// Print one JSON object (the default output is a table).
        #[arg(long)]
        json: bool,
        /// Smaller batches: faster, noisier.
        #[arg(long)]
        quick: bool,
    },
}

#[derive(Subcommand)]
enum SignsCommand {
    /// Read a sign database (GeoJSON, CSV or GeoPackage) and write it as a GeoPackage that QGIS
    /// and GDAL open as a point layer `signs`.
    Import {
        /// Input file: .geojson/.json, .csv or .gpkg.
        file: std::path::PathBuf,
        /// Output GeoPackage.
        #[arg(long)]
        out: std::path::PathBuf,
    },
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Demo { json } => infraloc::demo::run(json),
        Command::Signs { command: SignsCommand::Import { file, out } } => {
            let db = infraloc_io::signs::SignDatabase::from_path(&file)?;
            db.write_gpkg(&out)?;
            eprintln!("wrote {} signs from {} to {}", db.len(), file.display(), out.display());
            Ok(())
        }
        Command::Bench { json, quick } => {
            let report = infraloc::bench::run(quick);
            if json {
                println!("{report}");
            } else {
                println!("{}", serde_json::to_string_pretty(&report)?);
            }
            Ok(())
        }
    }
}
