//! Live mode (cargo feature `live`): `infraloc replay`, `infraloc node mssp`, `infraloc node
//! vehicle`. The work is in `infraloc-node`; this module parses, runs the async runtime, stops on
//! Ctrl-C (or after `--exit-after-s`) and prints what each node counted as one JSON object.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use infraloc_core::geo::{Geodetic, LocalTangentPlane};
use infraloc_io::atomic::{AtomicFile, refuse_output_over_input};
use infraloc_node::net::NetConfig;

use crate::commands::EstimateRow;
use infraloc_node::{Shutdown, pack, replay, vehicle};

/// `infraloc replay LOG.mcap`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// Sensor log (MCAP).
    pub log: PathBuf,
    /// The region of the sensor keys (`infraloc/<region>/sensors/<sensor_id>`).
    #[arg(long, default_value = "local")]
    pub region: String,
    /// Speed-up over the log's timing (1: real time; `inf`: as fast as possible).
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// Wait at most this long for subscribers before the first frame, s.
    #[arg(long, default_value_t = 2.0)]
    pub wait_s: f64,
    /// Endpoint to listen on (`tcp/127.0.0.1:7447`); repeatable.
    #[arg(long)]
    pub listen: Vec<String>,
    /// Endpoint to connect to; repeatable.
    #[arg(long)]
    pub connect: Vec<String>,
}

/// `infraloc node ...`.
#[derive(Debug, Subcommand)]
pub enum NodeCommand {
    /// A road-side pack: tracks its sensors' frames and publishes signed track batches.
    Mssp(NodeArgs),
    /// A connected vehicle: the passive localizer fusing the verified tracks of the packs.
    Vehicle(VehicleArgs),
}

/// `infraloc node vehicle`.
#[derive(Debug, Args)]
pub struct VehicleArgs {
    #[command(flatten)]
    pub node: NodeArgs,
    /// Also write every estimate to this CSV (the columns of `infraloc locate`; written when
    /// the node stops cleanly, atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// The arguments every node takes.
#[derive(Debug, Args)]
pub struct NodeArgs {
    /// The node configuration (examples/config/mssp-node.toml, vehicle-node.toml).
    #[arg(long)]
    pub config: PathBuf,
    /// Stop after this long, s (default: at Ctrl-C).
    #[arg(long)]
    pub exit_after_s: Option<f64>,
}

fn runtime() -> Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread().enable_all().build().context("tokio runtime")
}

/// Triggers `shutdown` at Ctrl-C or after `after_s`.
fn stop_on(shutdown: &Shutdown, after_s: Option<f64>) {
    let s = shutdown.clone();
    tokio::spawn(async move {
        match after_s {
            Some(t) => {
                tokio::select! {
                    _ = tokio::time::sleep(std::time::Duration::from_secs_f64(t.max(0.0))) => {}
                    _ = tokio::signal::ctrl_c() => {}
                }
            }
            None => {
                let _ = tokio::signal::ctrl_c().await;
            }
        }
        s.trigger();
    });
}

/// `infraloc replay`.
pub fn replay(a: &ReplayArgs) -> Result<()> {
    let (_, frames) = infraloc_io::log::read_all(&a.log)?;
    let net = NetConfig { listen: a.listen.clone(), connect: a.connect.clone() };
    let opts = replay::ReplayOptions { region: a.region.clone(), rate: a.rate, wait_s: a.wait_s };
    runtime()?.block_on(async {
        let session = net.open().await?;
        let shutdown = Shutdown::new();
        stop_on(&shutdown, None);
        let stats = replay::replay(&session, &frames, &opts, shutdown).await?;
        session.close().await.map_err(|e| anyhow::anyhow!("zenoh: {e}"))?;
        println!("{}", serde_json::to_string(&stats)?);
        Ok(())
    })
}

/// `infraloc node mssp` / `infraloc node vehicle`.
pub fn node(c: &NodeCommand) -> Result<()> {
    match c {
        NodeCommand::Mssp(a) => {
            let cfg = pack::PackNodeConfig::load(&a.config)?;
            let (runner, key) = pack::load(&cfg)?;
            runtime()?.block_on(async {
                let session = cfg.net.open().await?;
                let shutdown = Shutdown::new();
                stop_on(&shutdown, a.exit_after_s);
                eprintln!("pack {} running (Ctrl-C stops)", runner.pack_id());
                let stats = pack::run(&session, runner, key, cfg.queue_capacity, shutdown).await?;
                session.close().await.map_err(|e| anyhow::anyhow!("zenoh: {e}"))?;
                println!("{}", serde_json::to_string(&stats)?);
                Ok(())
            })
        }
        NodeCommand::Vehicle(VehicleArgs { node: a, out }) => {
            if let Some(out) = out {
                refuse_output_over_input(out, &[a.config.as_path()])?;
            }
            let cfg = vehicle::VehicleNodeConfig::load(&a.config)?;
            let origin = Geodetic::from_degrees(
                cfg.origin.lat_deg,
                cfg.origin.lon_deg,
                cfg.origin.height_m,
            )?;
            let ltp = LocalTangentPlane::new(origin);
            let mut writer = match out {
                Some(p) => Some(csv::Writer::from_writer(AtomicFile::create(p)?)),
                None => None,
            };
            let mut write_error: Option<csv::Error> = None;
            let (runner, key) = vehicle::load(&cfg)?;
            let keys = vehicle::VehicleKeys::of(&cfg)?;
            runtime()?.block_on(async {
                let session = cfg.net.open().await?;
                let shutdown = Shutdown::new();
                stop_on(&shutdown, a.exit_after_s);
                eprintln!("vehicle {} running (Ctrl-C stops)", cfg.vehicle_id);
                let sink = |e: &infraloc_core::passive::PoseEstimate| {
                    if let Some(w) = writer.as_mut()
                        && write_error.is_none()
                        && let Err(err) = w.serialize(EstimateRow::from_estimate(e, &ltp))
                    {
                        write_error = Some(err);
                    }
                };
                let (stats, loc) =
                    vehicle::run(&session, runner, key, &keys, cfg.queue_capacity, shutdown, sink)
                        .await?;
                session.close().await.map_err(|e| anyhow::anyhow!("zenoh: {e}"))?;
                if let Some(e) = write_error {
                    return Err(anyhow::anyhow!(
                        "writing {}: {e}",
                        out.as_deref().unwrap_or_else(|| std::path::Path::new("?")).display()
                    ));
                }
                if let (Some(w), Some(p)) = (writer.take(), out) {
                    let file = w
                        .into_inner()
                        .map_err(|e| anyhow::anyhow!("writing {}: {}", p.display(), e.error()))?;
                    file.commit()?;
                }
                println!("{}", serde_json::json!({ "node": stats, "localizer": loc }));
                Ok(())
            })
        }
    }
}
