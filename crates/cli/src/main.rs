//! `infraloc`: localize vehicles where GPS fails, using the road's own infrastructure.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Parser, Subcommand};
use infraloc_core::passive::Method;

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
        /// Also write one error plot per passive scenario (PNG) into this directory.
        #[arg(long, value_name = "DIR")]
        plots: Option<PathBuf>,
    },
    /// Simulate a scenario: writes the sensor log LOG, its ground truth LOG.truth.mcap and the
    /// sign database LOG.signs.gpkg.
    Simulate {
        /// An embedded scenario (passive-10mph, passive-20mph, passive-30mph, passive-40mph,
        /// passive-retroreflector, passive-curve) or a scenario TOML file.
        scenario: String,
        /// Output sensor log (MCAP).
        #[arg(long)]
        out: PathBuf,
        /// Override the scenario's seed.
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Localize from a sensor log (GPS-denied) and write the estimates as CSV.
    Locate {
        /// Sensor log (MCAP).
        log: PathBuf,
        /// Sign database (.gpkg, .geojson or .csv).
        #[arg(long)]
        signs: PathBuf,
        /// Localizer configuration (TOML, see examples/config/passive.toml); default: that file.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Method: `infraloc` (default) or `thesis` (the thesis as printed).
        #[arg(long, default_value = "infraloc")]
        method: MethodArg,
        /// Output CSV (columns documented in README.md).
        #[arg(long)]
        out: PathBuf,
    },
    /// Evaluate an estimate CSV against ground truth.
    Eval {
        /// Estimates written by `locate`.
        estimates: PathBuf,
        /// Ground truth (LOG.truth.mcap).
        #[arg(long)]
        truth: PathBuf,
        /// Score only estimates from this time on, s.
        #[arg(long)]
        from_s: Option<f64>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Also plot the errors over time with the filter's ±2 sigma (.png or .svg).
        #[arg(long, value_name = "FILE")]
        plot: Option<PathBuf>,
        /// Also draw the Stanford diagram: true horizontal error vs protection level per epoch,
        /// log-log (.png or .svg).
        #[arg(long, value_name = "FILE")]
        stanford: Option<PathBuf>,
        /// The Stanford diagram's alarm limit, m (protection levels above it: unavailable).
        #[arg(long, default_value_t = 1.0)]
        alarm_limit_m: f64,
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

#[derive(Clone, Copy, clap::ValueEnum)]
enum MethodArg {
    Infraloc,
    Thesis,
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
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("error")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    match cli.command {
        Command::Demo { json, plots } => {
            infraloc::demo::run(json, plots.as_deref())?;
            if let Some(dir) = plots {
                eprintln!("wrote the error plots into {}", dir.display());
            }
            Ok(())
        }
        Command::Simulate { scenario, out, seed } => {
            let (log, truth, signs) = infraloc::commands::simulate_to(&scenario, seed, &out)?;
            eprintln!("wrote {}, {} and {}", log.display(), truth.display(), signs.display());
            Ok(())
        }
        Command::Locate { log, signs, config, method, out } => {
            let method = match method {
                MethodArg::Infraloc => Method::Infraloc,
                MethodArg::Thesis => Method::Thesis,
            };
            let stats = infraloc::commands::locate(&log, &signs, config.as_deref(), method, &out)?;
            eprintln!("wrote {}", out.display());
            eprintln!(
                "frames {} (late {}, invalid {}), camera fixes {} (gated {}), radar fixes {}, unknown sign ids {:?}, re-initialisations {}",
                stats.frames_processed,
                stats.late_frames,
                stats.invalid_frames,
                stats.camera_fixes,
                stats.camera_gated,
                stats.radar_fixes,
                stats.unknown_sign_ids,
                stats.reinitialisations
            );
            for (sensor, from, to) in &stats.silences {
                eprintln!(
                    "warning: sensor {sensor} was silent from {from:.1} s to {to:.1} s (dead reckoning)"
                );
            }
            Ok(())
        }
        Command::Eval { estimates, truth, from_s, json, plot, stanford, alarm_limit_m } => {
            let plots = infraloc::commands::EvalPlots { errors: plot, stanford, alarm_limit_m };
            let report = infraloc::commands::eval_with_plot(&estimates, &truth, from_s, &plots)?;
            for p in plots.errors.iter().chain(&plots.stanford) {
                eprintln!("wrote {}", p.display());
            }
            let s = &report.errors;
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                println!(
                    "samples {}  RMSE long {:.3} m  lat {:.3} m  max long {:.3} m  lat {:.3} m  mean NEES {:.2} (95 % band {:.2}-{:.2} if the samples were independent)",
                    s.samples,
                    s.rmse_long_m,
                    s.rmse_lat_m,
                    s.max_long_m,
                    s.max_lat_m,
                    s.nees_mean,
                    s.nees_band.0,
                    s.nees_band.1
                );
                let i = &report.integrity;
                if let (Some(a), Some(mi)) = (i.availability, i.misleading_information_rate) {
                    println!(
                        "availability {a:.3} ({} of {} epochs tracking)  misleading-information rate {mi:.2e} ({} epochs with the error above the protection level while tracking)",
                        i.tracking_epochs, i.integrity_epochs, i.misleading_epochs
                    );
                }
            }
            Ok(())
        }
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
