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
    /// More log output on stderr: -v info, -vv debug, -vvv trace (RUST_LOG, when set, wins).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

/// A spinner with the elapsed time on stderr while `what` runs (hidden when stderr is not a
/// terminal, as indicatif does for every bar).
fn spinner(what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new_spinner();
    if let Ok(style) = indicatif::ProgressStyle::with_template("{spinner} {msg} ({elapsed})") {
        bar.set_style(style);
    }
    bar.set_message(what.to_string());
    bar.enable_steady_tick(std::time::Duration::from_millis(SPINNER_TICK_MS));
    bar
}

/// Spinner redraw interval, ms.
const SPINNER_TICK_MS: u64 = 120;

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
        /// Seeds per active scenario and for the combined fusion (20 for the medians).
        #[arg(long = "active-seeds", default_value_t = infraloc::demo_active::ACTIVE_DEMO_SEEDS)]
        active_seeds: u64,
        /// Also write a run directory: the plots, the figures, demo.json and report.html
        /// (the files are listed in README.md, "The report").
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
    },
    /// Write RUN_DIR/report.html from a run directory `demo --out` wrote: one self-contained
    /// page with the tables and figures.
    Report {
        /// The run directory.
        run_dir: PathBuf,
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
        /// Also fuse the road's tracks of this vehicle (a tracks CSV from `infraloc track`).
        #[arg(long, value_name = "TRACKS.csv")]
        road_tracks: Option<PathBuf>,
        /// A pose prior: WGS84 latitude and longitude, compass heading, optional horizontal
        /// sigma (default: the config's `prior.position_sigma_m`). Without it (and without one
        /// in the config) the localizer starts from the first signs it identifies.
        #[arg(long, value_name = "LAT,LON,HEADING_DEG[,SIGMA_M]")]
        prior: Option<infraloc::commands::PriorArg>,
        /// Output CSV (columns documented in README.md).
        #[arg(long)]
        out: PathBuf,
        /// Also write the estimates as a Foxglove MCAP file (map trace, vehicle frame,
        /// covariance ellipses; topics in `crates/cli/src/foxglove.rs`).
        #[arg(long, value_name = "OUT.mcap")]
        foxglove: Option<PathBuf>,
    },
    /// Track every road user a pack's cameras and radars see: the log's road-side detections
    /// through the pack's front-ends (MSSP.toml, examples/config/mssp.toml) and the
    /// multi-target tracker (examples/config/tracker.toml), to a tracks CSV.
    Track {
        /// Sensor log (MCAP) with road-side camera detections and radar objects.
        log: PathBuf,
        /// Pack configuration (units, cameras with their calibration files, radars).
        #[arg(long)]
        mssp: PathBuf,
        /// Tracker configuration (TOML, see examples/config/tracker.toml); default: its defaults.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Method (overrides the configuration's `method`).
        #[arg(long, value_enum)]
        method: Option<MethodArg>,
        /// Output tracks CSV (columns documented in README.md).
        #[arg(long)]
        out: PathBuf,
        /// Also write the tracks as a Foxglove MCAP file (boxes, covariance ellipses, frames;
        /// topics in `crates/cli/src/foxglove.rs`).
        #[arg(long, value_name = "OUT.mcap")]
        foxglove: Option<PathBuf>,
    },
    /// Evaluate an estimate CSV against ground truth (`eval EST.csv --truth TRUTH`), or a
    /// multi-target tracker's output against the true objects (`eval tracks`).
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Eval {
        #[command(subcommand)]
        command: Option<EvalCommand>,
        /// Estimates written by `locate`.
        #[arg(required = true)]
        estimates: Option<PathBuf>,
        /// Ground truth (LOG.truth.mcap).
        #[arg(long, required = true)]
        truth: Option<PathBuf>,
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
    /// Calibrate road-side sensors: camera intrinsics (chessboard), camera extrinsics (road
    /// control points), radar extrinsics (rover pairs).
    Calibrate {
        #[command(subcommand)]
        command: infraloc::calibrate::CalibrateCommand,
    },
    /// Signing keys for the live messages: `keys new --pack-id ID --out PACK.key`.
    Keys {
        #[command(subcommand)]
        command: infraloc::keys::KeysCommand,
    },
    /// Sign database tools.
    Signs {
        #[command(subcommand)]
        command: SignsCommand,
    },
    /// Import a foreign recording (ROS 1 bag, ROS 2 MCAP, CSV folder, comma2k19 segment, TI
    /// mmWave radar UART, Swift SBP) as a sensor log; prints what was mapped and what was not.
    Import {
        #[command(subcommand)]
        command: infraloc::import::ImportCommand,
    },
    /// Export a sensor log to other tools' formats (a folder of CSV files).
    Export {
        #[command(subcommand)]
        command: infraloc::import::ExportCommand,
    },
    /// Read coded signs (AprilTag) in IR camera images as sign-code detections (feature
    /// `detect`): `detect signs IMAGES... --out sign_detections.csv`.
    #[cfg(feature = "detect")]
    Detect {
        #[command(subcommand)]
        command: infraloc::detect::DetectCommand,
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
    /// Publish a sensor log's frames live over Zenoh with their timing (feature `live`).
    #[cfg(feature = "live")]
    Replay(infraloc::node::ReplayArgs),
    /// Run a live node over Zenoh: a road-side pack or a vehicle (feature `live`).
    #[cfg(feature = "live")]
    Node {
        #[command(subcommand)]
        command: infraloc::node::NodeCommand,
    },
}

#[derive(Subcommand)]
enum EvalCommand {
    /// Score a multi-target tracker's output against the true objects: GOSPA, CLEAR-MOT, HOTA,
    /// spurious tracks, track NEES (CSV columns in README.md).
    Tracks {
        /// The true objects (CSV: t, id / target_id / track_id, x, y).
        #[arg(long)]
        truth: PathBuf,
        /// The tracker's output (CSV: the same columns, optionally p_xx, p_xy, p_yy, status).
        #[arg(long)]
        tracks: PathBuf,
        /// GOSPA's cut-off c, m.
        #[arg(long, default_value_t = infraloc_eval::mot::DEFAULT_GOSPA_C_M)]
        gospa_c: f64,
        /// The CLEAR-MOT match gate and HOTA's zero-similarity distance, m.
        #[arg(long, default_value_t = infraloc_eval::mot::DEFAULT_MOT_GATE_M)]
        mot_gate_m: f64,
        /// Print one JSON object instead of the table.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum MethodArg {
    Infraloc,
    Thesis,
}

impl MethodArg {
    fn method(self) -> Method {
        match self {
            MethodArg::Infraloc => Method::Infraloc,
            MethodArg::Thesis => Method::Thesis,
        }
    }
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
    let level = match cli.verbose {
        0 => "error",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(level)),
        )
        .with_writer(std::io::stderr)
        .init();
    match cli.command {
        Command::Demo { json, plots, active_seeds, out } => {
            infraloc::demo::run(json, plots.as_deref(), active_seeds, out.as_deref())?;
            if let Some(dir) = plots {
                eprintln!("wrote the error plots into {}", dir.display());
            }
            if let Some(dir) = out {
                let page = dir.join(infraloc::report::REPORT_HTML);
                eprintln!("wrote the run into {} (open {})", dir.display(), page.display());
            }
            Ok(())
        }
        Command::Report { run_dir } => {
            let page = infraloc::report::write_report(&run_dir)?;
            eprintln!("wrote {}", page.display());
            Ok(())
        }
        Command::Simulate { scenario, out, seed } => {
            let bar = spinner(&format!("simulating {scenario}"));
            let result = infraloc::commands::simulate_to(&scenario, seed, &out);
            bar.finish_and_clear();
            let (log, truth, signs) = result?;
            let targets = infraloc::sim_outputs::targets_path(&log);
            eprintln!(
                "wrote {}, {}, {} and {}",
                log.display(),
                truth.display(),
                signs.display(),
                targets.display()
            );
            let calib = infraloc::sim_outputs::calib_dir(&log);
            if calib.is_dir() {
                eprintln!("wrote the calibration sessions in {}", calib.display());
            }
            Ok(())
        }
        Command::Locate { log, signs, config, method, road_tracks, prior, out, foxglove } => {
            let method = method.method();
            let road = road_tracks.as_deref();
            let bar = spinner(&format!("locating from {}", log.display()));
            let stats = infraloc::commands::locate_with_road_tracks(
                &log,
                &signs,
                config.as_deref(),
                method,
                road,
                prior,
                &out,
            );
            bar.finish_and_clear();
            let stats = stats?;
            eprintln!("wrote {}", out.display());
            if let Some(fox) = &foxglove {
                let rows = infraloc::commands::read_estimates(&out)?;
                let n = infraloc::foxglove::write_estimates(&rows, fox, &[&log, &signs, &out])?;
                eprintln!("wrote {} ({n} Foxglove messages)", fox.display());
            }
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
            if road.is_some() {
                eprintln!(
                    "road-track frames {}: fused {}, no track in the gate {}, ambiguous {}, own position too uncertain to match {}",
                    stats.road_frames,
                    stats.road_fixes,
                    stats.road_unmatched,
                    stats.road_ambiguous,
                    stats.road_too_uncertain
                );
            }
            for (sensor, from, to) in &stats.silences {
                eprintln!(
                    "warning: sensor {sensor} was silent from {from:.1} s to {to:.1} s (dead reckoning)"
                );
            }
            Ok(())
        }
        Command::Eval {
            command: Some(EvalCommand::Tracks { truth, tracks, gospa_c, mot_gate_m, json }),
            ..
        } => {
            let options = infraloc_eval::mot::TrackEvalOptions { gospa_c_m: gospa_c, mot_gate_m };
            let report = infraloc::eval_tracks::run(&truth, &tracks, &options)?;
            if json {
                println!("{}", serde_json::to_string(&report)?);
            } else {
                print!("{}", infraloc::eval_tracks::table(&report));
            }
            Ok(())
        }
        Command::Eval {
            command: None,
            estimates,
            truth,
            from_s,
            json,
            plot,
            stanford,
            alarm_limit_m,
        } => {
            let (Some(estimates), Some(truth)) = (estimates, truth) else {
                anyhow::bail!("eval needs EST.csv and --truth (or the subcommand `tracks`)");
            };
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
        Command::Track { log, mssp, config, method, out, foxglove } => {
            let method = method.map(MethodArg::method);
            let bar = spinner(&format!("tracking from {}", log.display()));
            let s = infraloc::track::track(&log, &mssp, config.as_deref(), method, &out);
            bar.finish_and_clear();
            let s = s?;
            eprintln!("wrote {}", out.display());
            if let Some(fox) = &foxglove {
                let rows = infraloc_io::tracks::read_tracks(&out)?;
                let sizes = infraloc::foxglove::class_sizes(&infraloc_io::pack::load(&mssp)?);
                let n = infraloc::foxglove::write_tracks(&rows, &sizes, fox, &[&log, &mssp, &out])?;
                eprintln!("wrote {} ({n} Foxglove messages)", fox.display());
            }
            eprintln!(
                "scans {}, rows {}, tracks confirmed {}, late frames {}, invalid frames {}",
                s.scans, s.rows, s.confirmed_tracks, s.late_frames, s.invalid_frames
            );
            for (sensor, st) in &s.pack.sensors {
                eprintln!("  {sensor}: {st:?}");
            }
            for (sensor, n) in &s.pack.unconfigured {
                eprintln!("  {sensor}: {n} frames from a sensor the pack does not configure");
            }
            Ok(())
        }
        Command::Calibrate { command } => infraloc::calibrate::run(command),
        Command::Keys { command } => infraloc::keys::run(command),
        Command::Signs { command: SignsCommand::Import { file, out } } => {
            let db = infraloc_io::signs::SignDatabase::from_path(&file)?;
            db.write_gpkg(&out)?;
            eprintln!("wrote {} signs from {} to {}", db.len(), file.display(), out.display());
            Ok(())
        }
        Command::Import { command } => {
            let bar = spinner("importing");
            let report = infraloc::import::run(&command);
            bar.finish_and_clear();
            let report = report?;
            eprint!("{report}");
            Ok(())
        }
        Command::Export { command } => {
            let report = infraloc::import::export(&command)?;
            eprint!("{report}");
            Ok(())
        }
        #[cfg(feature = "detect")]
        Command::Detect { command } => infraloc::detect::run(command),
        Command::Bench { json, quick } => {
            let bar = spinner("benchmarking");
            let report = infraloc::bench::run(quick);
            bar.finish_and_clear();
            if json {
                println!("{report}");
            } else {
                print!("{}", infraloc::bench::table(&report));
            }
            Ok(())
        }
        #[cfg(feature = "live")]
        Command::Replay(a) => infraloc::node::replay(&a),
        #[cfg(feature = "live")]
        Command::Node { command } => infraloc::node::node(&command),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_eval_forms_parse() {
        <Cli as clap::CommandFactory>::command().debug_assert();
        let cli =
            Cli::try_parse_from(["infraloc", "eval", "est.csv", "--truth", "t.mcap", "--json"])
                .unwrap();
        assert!(matches!(
            cli.command,
            Command::Eval { command: None, estimates: Some(_), truth: Some(_), json: true, .. }
        ));
        let cli = Cli::try_parse_from([
            "infraloc",
            "eval",
            "tracks",
            "--truth",
            "t.csv",
            "--tracks",
            "k.csv",
            "--gospa-c",
            "20",
        ])
        .unwrap();
        let Command::Eval {
            command: Some(EvalCommand::Tracks { gospa_c, mot_gate_m, json, .. }),
            ..
        } = cli.command
        else {
            panic!("not eval tracks");
        };
        assert_eq!((gospa_c, mot_gate_m, json), (20.0, 5.0, false));
        // The estimate form still requires its arguments; `tracks` requires its own.
        assert!(Cli::try_parse_from(["infraloc", "eval", "est.csv"]).is_err());
        assert!(Cli::try_parse_from(["infraloc", "eval"]).is_err());
        assert!(Cli::try_parse_from(["infraloc", "eval", "tracks", "--truth", "t.csv"]).is_err());
    }
}
