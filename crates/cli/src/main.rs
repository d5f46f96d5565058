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

fn main() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Demo { json } => infraloc::demo::run(json),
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
