//! Live mode across processes, loopback only (feature `live`): a simulated `combined` drive
//! (`simulate`, the road-side cameras and radar calibrated with `calibrate`, as
//! `active_pipeline.rs`), signing keys from `infraloc keys new`, then `infraloc node mssp`,
//! two `infraloc node vehicle` (one trusting the pack, one trusting nobody: passive only) and
//! `infraloc replay`, each its own process on 127.0.0.1. Mid-run the pack is killed and
//! restarted. Checks: every process exits cleanly, the trusting vehicle fused the road (before
//! and after the restart, the restarted pack not taken for a replay) and kept publishing through
//! the outage; the passive-only vehicle's RMSE against the truth is what `infraloc locate` gives
//! offline on the same log, and the fused vehicle's is no worse.
//!
//! Bounded: every process has `--exit-after-s` and a guard that kills it if the test fails.
#![cfg(feature = "live")]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use infraloc::commands::{eval, read_estimates, simulate_to};
use infraloc::sim_outputs::{calib_dir, mssp_path};
use infraloc_core::geo::LocalTangentPlane;
use infraloc_core::passive::config::RoadTrackConfig;
use infraloc_eval::active::combined::MKZ_TRACK_POINT_X_M;
use infraloc_eval::passive::{default_config, draw_prior};

const SEED: u64 = 2;
/// Replay speed-up over the log's timing.
const RATE: f64 = 4.0;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("infraloc-live-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn infraloc(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_infraloc")).args(args).output().unwrap();
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A node process, killed on drop (a failing test leaves nothing running).
struct Node {
    name: String,
    child: Option<Child>,
}

impl Node {
    fn start(name: &str, args: &[&str]) -> Node {
        let child = Command::new(env!("CARGO_BIN_EXE_infraloc"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        Node { name: name.into(), child: Some(child) }
    }

    /// Waits (bounded) for a clean exit; returns its stdout (the node's JSON counts).
    fn finish(mut self, within: Duration) -> String {
        let mut child = self.child.take().unwrap();
        let deadline = Instant::now() + within;
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                let mut out = String::new();
                let mut err = String::new();
                child.stdout.take().unwrap().read_to_string(&mut out).unwrap();
                child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
                assert!(status.success(), "{} failed: {err}", self.name);
                return out;
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                let _ = child.wait();
                panic!("{} did not stop within {within:?}", self.name);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Kills it (SIGKILL: no clean-up, as a power cut).
    fn kill(mut self) {
        let mut child = self.child.take().unwrap();
        child.kill().unwrap();
        child.wait().unwrap();
    }
}

impl Drop for Node {
    fn drop(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn endpoints(ports: &[u16]) -> String {
    let v: Vec<String> = ports.iter().map(|p| format!("\"tcp/127.0.0.1:{p}\"")).collect();
    format!("[{}]", v.join(", "))
}

fn calibrate(log: &Path) {
    let calib = calib_dir(log);
    for cam in ["cam1", "cam2", "cam3", "cam4"] {
        let intr = calib.join(format!("{cam}.toml"));
        infraloc(&[
            "calibrate",
            "intrinsics",
            "--corners",
            s(&calib.join(format!("corners_{cam}.csv"))),
            "--rows",
            "6",
            "--cols",
            "9",
            "--square-m",
            "0.1",
            "--width",
            "1920",
            "--height",
            "1080",
            "--out",
            s(&intr),
        ]);
        // As active_pipeline.rs: cameras 1 and 4 have the thesis' poor control points, so their
        // inlier threshold is estimated from the points.
        let threshold = if cam == "cam1" || cam == "cam4" { "auto" } else { "8" };
        infraloc(&[
            "calibrate",
            "camera",
            "--points",
            s(&calib.join(format!("points_{cam}.csv"))),
            "--intrinsics",
            s(&intr),
            "--threshold-px",
            threshold,
            "--out",
            s(&calib.join(format!("pose_{cam}.toml"))),
        ]);
    }
    infraloc(&[
        "calibrate",
        "radar",
        "--points",
        s(&calib.join("radar_radar1.csv")),
        "--out",
        s(&calib.join("radar_radar1.toml")),
    ]);
}

/// `infraloc keys new` for `id`: (private key file, public entry file).
fn key(dir: &Path, id: &str) -> (PathBuf, PathBuf) {
    let (k, p) = (dir.join(format!("{id}.key")), dir.join(format!("{id}.pub.toml")));
    infraloc(&["keys", "new", "--pack-id", id, "--out", s(&k), "--public", s(&p)]);
    (k, p)
}

/// Horizontal RMSE `sqrt(long^2 + lat^2)` over `infraloc eval`'s window.
fn rms(log: &Path, est: &Path) -> f64 {
    let truth = infraloc_io::log::truth_path(log);
    let e = eval(est, &truth, None).unwrap().errors;
    e.rmse_long_m.hypot(e.rmse_lat_m)
}

#[test]
fn packs_and_vehicles_as_processes_with_a_pack_restart() {
    let dir = tmp("run");
    let log = dir.join("run.mcap");
    let (_, _, signs) = simulate_to("combined", Some(SEED), &log).unwrap();
    calibrate(&log);
    let (meta, frames) = infraloc_io::log::read_all(&log).unwrap();
    let t0 = frames.first().unwrap().stamp;
    let duration_s = frames.iter().map(|f| f.stamp.secs_since(t0)).fold(0.0, f64::max);
    let truth = infraloc_io::log::read_all_truth(infraloc_io::log::truth_path(&log)).unwrap().1;

    // The localizer: the embedded passive configuration, a coarse prior drawn around the first
    // true state (the simulated last GNSS fix, as the combined experiment), the MKZ's track point.
    let mut cfg = default_config().unwrap();
    draw_prior(&mut cfg, &LocalTangentPlane::new(meta.origin), &truth[0], SEED).unwrap();
    cfg.road_tracks = Some(RoadTrackConfig {
        track_point_x_m: MKZ_TRACK_POINT_X_M,
        ..RoadTrackConfig::default()
    });
    std::fs::write(dir.join("localizer.toml"), toml::to_string(&cfg).unwrap()).unwrap();

    let (pack_key, pack_pub) = key(&dir, "mssp1");
    let (fused_key, _) = key(&dir, "fused");
    let (passive_key, _) = key(&dir, "passive");
    std::fs::copy(&pack_pub, dir.join("trust-pack.toml")).unwrap();
    std::fs::write(dir.join("trust-none.toml"), "").unwrap();

    // Vehicles listen; the pack connects to them and to the replay; the replay listens and
    // connects to the vehicles (peers do not forward: every pair that talks is linked).
    // The pack only connects (no listener), so its restart binds nothing.
    let (p_replay, p_fused, p_passive) = (free_port(), free_port(), free_port());
    let region = "live";
    // The replay runs RATE times faster: the freshness limits and the road latency scale with it
    // (a lag of 0.1 s of wall time is RATE x 0.1 s of log time).
    let latency_s = 0.8 * RATE;
    let vehicle_cfg = |id: &str, key: &Path, trust: &str, port: u16| {
        let text = format!(
            "vehicle_id = \"{id}\"\nregion = \"{region}\"\n\
             sensors = [\"sign_camera\", \"radar\", \"can\", \"imu\"]\n\
             localizer = \"localizer.toml\"\nsigns = \"{signs}\"\ntrust = \"{trust}\"\nkey = \"{key}\"\n\
             road_latency_s = {latency_s}\n\
             [verify]\nmax_age_s = {latency_s}\nmax_future_s = {latency_s}\n\
             [origin]\nlat_deg = {lat}\nlon_deg = {lon}\nheight_m = {h}\n\
             [net]\nlisten = [\"tcp/127.0.0.1:{port}\"]\nconnect = []\n",
            signs = s(&signs),
            key = s(key),
            lat = meta.origin.lat_deg(),
            lon = meta.origin.lon_deg(),
            h = meta.origin.height_m,
        );
        let p = dir.join(format!("{id}.toml"));
        std::fs::write(&p, text).unwrap();
        p
    };
    let fused_cfg = vehicle_cfg("fused", &fused_key, "trust-pack.toml", p_fused);
    let passive_cfg = vehicle_cfg("passive", &passive_key, "trust-none.toml", p_passive);
    let pack_cfg = dir.join("mssp-node.toml");
    std::fs::write(
        &pack_cfg,
        format!(
            "region = \"{region}\"\npack_id = \"mssp1\"\nmssp = \"{}\"\nkey = \"{}\"\n[net]\nlisten = []\n\
             connect = {}\n",
            s(&mssp_path(&log)),
            s(&pack_key),
            endpoints(&[p_replay, p_fused, p_passive]),
        ),
    )
    .unwrap();

    let run_s = duration_s / RATE;
    // Each node stops on its own after the replay's wait, the run and a margin.
    let exit_after = format!("{:.1}", run_s + 12.0);
    let fused_est = dir.join("fused.csv");
    let passive_est = dir.join("passive.csv");
    let fused = Node::start(
        "fused vehicle",
        &[
            "node",
            "vehicle",
            "--config",
            s(&fused_cfg),
            "--exit-after-s",
            &exit_after,
            "--out",
            s(&fused_est),
        ],
    );
    let passive = Node::start(
        "passive vehicle",
        &[
            "node",
            "vehicle",
            "--config",
            s(&passive_cfg),
            "--exit-after-s",
            &exit_after,
            "--out",
            s(&passive_est),
        ],
    );
    let pack = Node::start(
        "pack",
        &["node", "mssp", "--config", s(&pack_cfg), "--exit-after-s", &exit_after],
    );
    std::thread::sleep(Duration::from_secs(2));
    let rate = RATE.to_string();
    let replay = Node::start(
        "replay",
        &[
            "replay",
            s(&log),
            "--region",
            region,
            "--rate",
            &rate,
            "--wait-s",
            "4",
            "--listen",
            &format!("tcp/127.0.0.1:{p_replay}"),
            "--connect",
            &format!("tcp/127.0.0.1:{p_fused}"),
            "--connect",
            &format!("tcp/127.0.0.1:{p_passive}"),
        ],
    );
    // Kill the pack 40 % into the run, restart it 10 % later (a few seconds of log time).
    std::thread::sleep(Duration::from_secs_f64(4.0 + 0.4 * run_s));
    pack.kill();
    std::thread::sleep(Duration::from_secs_f64(0.1 * run_s));
    let rest = format!("{:.1}", 0.5 * run_s + 6.0);
    let pack2 = Node::start(
        "restarted pack",
        &["node", "mssp", "--config", s(&pack_cfg), "--exit-after-s", &rest],
    );

    let replay_out = replay.finish(Duration::from_secs_f64(run_s + 30.0));
    let pack2_out = pack2.finish(Duration::from_secs(60));
    let fused_out = fused.finish(Duration::from_secs(60));
    let passive_out = passive.finish(Duration::from_secs(60));
    eprintln!(
        "replay {replay_out}\npack (restarted) {pack2_out}\nfused {fused_out}\npassive {passive_out}"
    );

    let replay_json: serde_json::Value = serde_json::from_str(&replay_out).unwrap();
    let unmatched = replay_json["unmatched"].as_array().unwrap();
    assert!(unmatched.iter().all(|u| u == "rtk"), "sensors nobody subscribed to: {unmatched:?}");
    let pack2: serde_json::Value = serde_json::from_str(&pack2_out).unwrap();
    assert!(pack2["batches"].as_u64().unwrap() > 50, "the restarted pack published {pack2}");
    let fused_json: serde_json::Value = serde_json::from_str(&fused_out).unwrap();
    let node = &fused_json["node"];
    assert_eq!(node["verify"]["replayed"], 0, "the restarted pack was taken for a replay");
    assert!(node["batches_accepted"].as_u64().unwrap() > pack2["batches"].as_u64().unwrap());
    let road_fixes = fused_json["localizer"]["road_fixes"].as_u64().unwrap();
    assert!(road_fixes > 20, "road fixes: {road_fixes}");
    let passive_json: serde_json::Value = serde_json::from_str(&passive_out).unwrap();
    assert_eq!(passive_json["node"]["batches_accepted"], 0);
    assert!(passive_json["node"]["verify"]["unknown_key"].as_u64().unwrap() > 50);

    // The vehicle kept publishing through the outage: no gap longer than a second of log time.
    let rows = read_estimates(&fused_est).unwrap();
    let gap = rows.windows(2).map(|w| (w[1].t_ns - w[0].t_ns) as f64 * 1e-9).fold(0.0, f64::max);
    assert!(gap < 1.0, "longest gap between estimates {gap} s");
    // The same log and localizer offline (`infraloc locate`, no road tracks): the passive-only
    // vehicle must give what it gives (the network, the queue and the reorder window change
    // nothing that matters), and the road's tracks, the pack's restart among them, must not
    // pull the fused vehicle away from it. The RMSE is over the whole run, the acquisition
    // before the first sign included (the experiments score from the first sign on, where
    // this log's passive-only error is centimetres).
    let offline_est = dir.join("offline.csv");
    let localizer = dir.join("localizer.toml");
    infraloc(&[
        "locate",
        s(&log),
        "--signs",
        s(&signs),
        "--config",
        s(&localizer),
        "--out",
        s(&offline_est),
    ]);
    let offline_rms = rms(&log, &offline_est);
    let (fused_rms, passive_rms) = (rms(&log, &fused_est), rms(&log, &passive_est));
    eprintln!(
        "fused rms {fused_rms:.3} m, passive-only rms {passive_rms:.3} m, offline passive-only \
         {offline_rms:.3} m"
    );
    assert!(
        passive_rms <= 1.1 * offline_rms + 0.01,
        "live passive-only {passive_rms} m, offline {offline_rms} m"
    );
    assert!(
        fused_rms <= 1.1 * passive_rms + 0.01,
        "fused {fused_rms} m, passive-only {passive_rms} m"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
