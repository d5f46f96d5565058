//! Live mode across processes, loopback only (feature `live`): a simulated `corridor` drive
//! (`simulate`, the six road-side cameras and three radars calibrated with `calibrate`, as
//! `active_pipeline.rs`), signing keys from `infraloc keys new`, then three `infraloc node mssp`
//! (one per pack of the corridor, each handing tracks over with its neighbours), two `infraloc
//! node vehicle` (one trusting the packs, one trusting nobody: passive only) and `infraloc
//! replay`, each its own process on 127.0.0.1. Mid-run the middle pack is killed and restarted.
//! Checks: every process exits cleanly; the packs took tracks over from their neighbours (before
//! and after the restart); the trusting vehicle fused the road, the restarted pack not taken
//! for a replay, and kept publishing through the outage; the passive-only vehicle's RMSE against
//! the truth is what `infraloc locate` gives offline on the same log, and the fused vehicle's is
//! no worse. (That the ids stay one per road user across the packs is checked on the same code
//! without processes: `crates/node/tests/corridor.rs`.)
//!
//! Bounded: every process has `--exit-after-s` and a guard that kills it if the test fails.
#![cfg(feature = "live")]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use infraloc::commands::{eval, read_estimates, simulate_to};
use infraloc::sim_outputs::{calib_dir, pack_mssp_path};
use infraloc_core::geo::LocalTangentPlane;
use infraloc_core::passive::config::RoadTrackConfig;
use infraloc_eval::active::combined::MKZ_TRACK_POINT_X_M;
use infraloc_eval::passive::{default_config, draw_prior};

const SEED: u64 = 1;
/// The corridor's packs, in road order.
const PACKS: [&str; 3] = ["mssp1", "mssp2", "mssp3"];
/// Replay speed-up over the log's timing. At 4x the debug-built nodes of three packs fell behind
/// (each pack and the fused vehicle dropped 600-3800 queued messages, counted, and the packs'
/// neighbour batches arrived stale, so nothing was handed over); at 2x nothing is dropped.
const RATE: f64 = 2.0;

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
    for cam in ["cam1", "cam2", "cam3", "cam4", "cam5", "cam6"] {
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
        // Every camera of the corridor has 40 control points with 5 % outliers (as
        // active_pipeline.rs's cameras 2 and 3).
        let threshold = "8";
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
    for radar in ["radar1", "radar2", "radar3"] {
        infraloc(&[
            "calibrate",
            "radar",
            "--points",
            s(&calib.join(format!("radar_{radar}.csv"))),
            "--out",
            s(&calib.join(format!("radar_{radar}.toml"))),
        ]);
    }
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
    let (_, _, signs) = simulate_to("corridor", Some(SEED), &log).unwrap();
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

    // One key per pack; the vehicles and the packs trust all three.
    let mut trust = String::new();
    let mut pack_keys = Vec::new();
    for p in PACKS {
        let (k, public) = key(&dir, p);
        trust.push_str(&std::fs::read_to_string(public).unwrap());
        pack_keys.push(k);
    }
    std::fs::write(dir.join("trust-pack.toml"), trust).unwrap();
    let (fused_key, _) = key(&dir, "fused");
    let (passive_key, _) = key(&dir, "passive");
    std::fs::write(dir.join("trust-none.toml"), "").unwrap();

    // Vehicles listen; the packs connect to them and to the replay; the replay listens and
    // connects to the vehicles (peers do not forward: every pair that talks is linked). The
    // outer packs listen too; the middle one, killed and restarted, only connects (to them
    // among others), so its restart binds nothing.
    let (p_replay, p_fused, p_passive) = (free_port(), free_port(), free_port());
    let (p_first, p_last) = (free_port(), free_port());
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
    let pack_cfg = |i: usize| {
        let neighbours: Vec<String> = [i.checked_sub(1), Some(i + 1)]
            .into_iter()
            .flatten()
            .filter_map(|j| PACKS.get(j).map(|p| format!("\"{p}\"")))
            .collect();
        let (listen, mut connect) = match i {
            0 => (vec![p_first], vec![]),
            1 => (vec![], vec![p_first, p_last]),
            _ => (vec![p_last], vec![]),
        };
        connect.extend([p_replay, p_fused, p_passive]);
        let p = dir.join(format!("{}-node.toml", PACKS[i]));
        std::fs::write(
            &p,
            format!(
                "region = \"{region}\"\npack_id = \"{id}\"\nmssp = \"{mssp}\"\nkey = \"{key}\"\n\
                 neighbours = [{neighbours}]\ntrust = \"trust-pack.toml\"\n\
                 [verify]\nmax_age_s = {latency_s}\nmax_future_s = {latency_s}\n\
                 [net]\nlisten = {listen}\nconnect = {connect}\n",
                id = PACKS[i],
                mssp = s(&pack_mssp_path(&log, PACKS[i])),
                key = s(&pack_keys[i]),
                neighbours = neighbours.join(", "),
                listen = endpoints(&listen),
                connect = endpoints(&connect),
            ),
        )
        .unwrap();
        p
    };
    let pack_cfgs: Vec<PathBuf> = (0..PACKS.len()).map(pack_cfg).collect();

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
    let mut packs: Vec<Option<Node>> = pack_cfgs
        .iter()
        .zip(PACKS)
        .map(|(cfg, id)| {
            Some(Node::start(
                id,
                &["node", "mssp", "--config", s(cfg), "--exit-after-s", &exit_after],
            ))
        })
        .collect();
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
    // Kill the middle pack 40 % into the run, restart it 10 % later (a few seconds of log time:
    // the ego is in the first pack's stretch then, the overtaking cars in the second's).
    std::thread::sleep(Duration::from_secs_f64(4.0 + 0.4 * run_s));
    packs[1].take().unwrap().kill();
    std::thread::sleep(Duration::from_secs_f64(0.1 * run_s));
    let rest = format!("{:.1}", 0.5 * run_s + 6.0);
    packs[1] = Some(Node::start(
        "restarted mssp2",
        &["node", "mssp", "--config", s(&pack_cfgs[1]), "--exit-after-s", &rest],
    ));

    let replay_out = replay.finish(Duration::from_secs_f64(run_s + 30.0));
    let pack_out: Vec<serde_json::Value> = packs
        .into_iter()
        .map(|p| serde_json::from_str(&p.unwrap().finish(Duration::from_secs(60))).unwrap())
        .collect();
    let fused_out = fused.finish(Duration::from_secs(60));
    let passive_out = passive.finish(Duration::from_secs(60));
    eprintln!(
        "replay {replay_out}\npacks (mssp2 restarted) {pack_out:?}\nfused {fused_out}\npassive \
         {passive_out}"
    );

    let replay_json: serde_json::Value = serde_json::from_str(&replay_out).unwrap();
    let unmatched = replay_json["unmatched"].as_array().unwrap();
    assert!(unmatched.iter().all(|u| u == "rtk"), "sensors nobody subscribed to: {unmatched:?}");
    let pack2 = &pack_out[1];
    assert!(pack2["batches"].as_u64().unwrap() > 50, "the restarted pack published {pack2}");
    // Hand-over: each pack heard its neighbours, and the downstream packs (the restarted one
    // among them) took road users over from the pack before them.
    for (p, out) in PACKS.iter().zip(&pack_out) {
        assert!(out["neighbour_batches"].as_u64().unwrap() > 50, "{p}: {out}");
        assert_eq!(out["verify"]["replayed"], 0, "{p}: {out}");
    }
    for k in [1, 2] {
        let inherited = pack_out[k]["handover"]["inherited"].as_u64().unwrap();
        assert!(inherited >= 1, "{}: {}", PACKS[k], pack_out[k]);
    }
    let fused_json: serde_json::Value = serde_json::from_str(&fused_out).unwrap();
    let node = &fused_json["node"];
    assert_eq!(node["verify"]["replayed"], 0, "the restarted pack was taken for a replay");
    let all: u64 = pack_out.iter().map(|p| p["batches"].as_u64().unwrap()).sum();
    assert!(node["batches_accepted"].as_u64().unwrap() > all / 2, "{node}");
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
