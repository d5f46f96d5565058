//! The report page: built from a run directory, self-contained (every image a `data:` URI, no
//! network reference), missing figures named; and rendered in headless Chromium, where every
//! image must load and the screenshot must not be blank.
//!
//! Chromium is `$INFRALOC_CHROMIUM`, else `chromium` on the PATH. Without it the browser part
//! prints a note and is skipped; with `INFRALOC_CI=1` (set by `.ci/run`) it fails instead.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use infraloc::plot::{Layer, Mark, layer_plot};
use infraloc::report::{DEMO_JSON, FIGURES_JSON, REPORT_HTML, table_figures, write_report};
use infraloc_core::stream::TrackStatus;
use infraloc_io::tracks::{TrackRow, write_tracks};
use serde_json::json;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("infraloc-report-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small run directory: the demo's JSON for two speeds, the bar charts drawn from it, one
/// error-against-distance figure and a recorded figure failure.
fn run_dir(name: &str) -> PathBuf {
    let dir = tmp(name);
    let row = |sc: &str, mph: f64, m: &str, long: f64, ratio: f64| {
        json!({"scenario": sc, "speed_mph": mph, "method": m, "rmse_long_m": long,
               "rmse_lat_m": 0.05, "nees_mean": 2.1, "nees_in_band": 0.93, "crlb_ratio": ratio,
               "thesis_rmse_long_m": 0.39, "thesis_rmse_lat_m": 0.13, "seeds": 20})
    };
    let demo = json!({
        "passive": [row("passive-10mph", 10.0, "thesis", 0.2, 3.0),
                    row("passive-10mph", 10.0, "infraloc", 0.04, 1.3),
                    row("passive-40mph", 40.0, "thesis", 0.5, 6.0),
                    row("passive-40mph", 40.0, "infraloc", 0.06, 1.4)],
        "active": [{"scenario": "active-4.5", "method": "infraloc", "rmse_lat_m": 0.3,
                    "thesis_rmse_lat_m": 0.78, "rmse_long_m": 0.4, "thesis_rmse_long_m": null,
                    "ego_coverage": 0.97, "seeds": 5}],
        "combined": [{"scenario": "combined-1", "seeds": 5, "passive_only": {"rmse_m": 0.2},
                      "road_only": {"rmse_m": 0.3}, "fused": {"rmse_m": 0.12},
                      "fused_over_best": 0.6}],
    });
    std::fs::write(dir.join(DEMO_JSON), serde_json::to_string(&demo).unwrap()).unwrap();
    let mut failures = BTreeMap::new();
    table_figures(&dir, &demo, &mut failures);
    assert!(failures.is_empty(), "{failures:?}");
    let line: Vec<(f64, f64)> =
        (0..200).map(|k| (k as f64, 0.05 * (k as f64 / 9.0).sin())).collect();
    let layers = [
        Layer::new("infraloc method", line.clone(), Mark::Line, 1),
        Layer::new("sign a1 detected", line.iter().step_by(20).copied().collect(), Mark::Dots, 2),
    ];
    let axes = ("distance travelled (m)", "longitudinal error (m)");
    layer_plot(&dir.join("passive-10mph-long-distance.png"), "t", axes, &layers, false).unwrap();
    let failed = BTreeMap::from([("active-map.png", "scenario failed to calibrate (test)")]);
    std::fs::write(dir.join(FIGURES_JSON), serde_json::to_string(&failed).unwrap()).unwrap();
    dir
}

#[test]
fn the_page_embeds_every_figure_and_names_the_missing_ones() {
    let dir = run_dir("page");
    let page = write_report(&dir).unwrap();
    assert_eq!(page, dir.join(REPORT_HTML));
    let html = std::fs::read_to_string(&page).unwrap();
    // Three PNGs in the directory, three data URIs, and nothing fetched from elsewhere.
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), 3);
    assert!(!html.contains("http://") && !html.contains("https://") && !html.contains("src=\"/"));
    // The tables beside the thesis' numbers.
    assert!(
        html.contains("Table 3.1")
            && html.contains("<td>0.39</td>")
            && html.contains("<td>1.30</td>")
    );
    assert!(html.contains("Table 4.1") && html.contains("<td>0.78</td>"));
    assert!(html.contains("<td>0.600</td>") || html.contains("<td>0.60</td>"));
    // A figure that failed says why; one never drawn says it is not in this run.
    assert!(html.contains("active-map.png: scenario failed to calibrate (test)"));
    assert!(html.contains("nees.png: not in this run"));
    std::fs::remove_dir_all(&dir).ok();
}

fn chromium() -> Option<PathBuf> {
    let found = std::env::var_os("INFRALOC_CHROMIUM").map(PathBuf::from).or_else(|| {
        std::env::var_os("PATH").and_then(|paths| {
            std::env::split_paths(&paths)
                .flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n)))
                .find(|p| p.is_file())
        })
    });
    if found.is_none() {
        assert!(
            std::env::var_os("INFRALOC_CI").is_none(),
            "INFRALOC_CI is set but chromium is not installed (set INFRALOC_CHROMIUM)"
        );
        eprintln!("note: chromium not found: the browser check of the report is skipped");
    }
    found
}

/// Runs headless Chromium on `page` with a fresh profile and `args`; returns its stdout.
fn run_chromium(bin: &Path, profile: &Path, page: &Path, args: &[&str]) -> String {
    let out = Command::new(bin)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--no-first-run",
            "--disable-sync",
            "--hide-scrollbars",
            "--virtual-time-budget=10000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(out.status.success(), "chromium failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn chromium_loads_every_image_and_draws_a_page_that_is_not_blank() {
    let Some(bin) = chromium() else { return };
    let dir = run_dir("chromium");
    let page = write_report(&dir).unwrap();
    check_in_chromium(&bin, &dir, &page);
    std::fs::remove_dir_all(&dir).ok();
}

/// Every image of `page` (in `dir`) loads in Chromium and its screenshot is not blank.
fn check_in_chromium(bin: &Path, dir: &Path, page: &Path) {
    let html = std::fs::read_to_string(page).unwrap();
    let images = html.matches("<img ").count();
    assert!(images > 0);
    // A copy of the page with a probe that counts the images decoded after `load`.
    let probe = "<script>window.addEventListener('load',()=>{const i=[...document.images];\
        document.body.setAttribute('data-images',i.filter(x=>x.complete&&x.naturalWidth>0).length\
        +'/'+i.length);});</script></body>";
    let probed = dir.join("probe.html");
    std::fs::write(&probed, html.replace("</body>", probe)).unwrap();
    let profile = tempfile::tempdir().unwrap();
    let dom = run_chromium(bin, profile.path(), &probed, &["--dump-dom"]);
    assert!(dom.contains(&format!("data-images=\"{images}/{images}\"")), "not every image loaded");
    // The screenshot of the page against one of an empty page of the same size: plots and
    // tables compress far worse than white.
    let shot = |page: &Path, name: &str| -> u64 {
        let png = dir.join(name);
        let profile = tempfile::tempdir().unwrap();
        let arg = format!("--screenshot={}", png.display());
        run_chromium(bin, profile.path(), page, &[&arg, "--window-size=1200,2400"]);
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        bytes.len() as u64
    };
    let blank = dir.join("blank.html");
    std::fs::write(&blank, "<!DOCTYPE html><html><body></body></html>").unwrap();
    let (report, empty) = (shot(page, "report.png"), shot(&blank, "blank.png"));
    eprintln!("screenshot: the report {report} bytes, a blank page {empty} bytes");
    assert!(report > 10 * empty, "screenshot {report} bytes vs a blank page's {empty}");
    for f in ["probe.html", "blank.html", "report.png", "blank.png"] {
        std::fs::remove_file(dir.join(f)).ok();
    }
}

fn infraloc(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_infraloc")).args(args).output().unwrap();
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
}

/// A recording's run directory: a simulated drive (the sensor log, its truth and sign database),
/// `locate`'s estimates and a tracks CSV of two road users.
fn recording_dir(name: &str) -> PathBuf {
    let dir = tmp(name);
    let log = dir.join("drive.mcap");
    let s = |p: &Path| p.to_str().unwrap().to_owned();
    infraloc(&["simulate", "passive-10mph", "--out", &s(&log)]);
    let est = dir.join("estimates.csv");
    let signs = dir.join("drive.signs.gpkg");
    infraloc(&["locate", &s(&log), "--signs", &s(&signs), "--out", &s(&est)]);
    let cov = infraloc_core::linalg::Matrix::<4, 4>::identity() * 0.25;
    let rows: Vec<TrackRow> = (0..50)
        .flat_map(|k| {
            let t = 40.0 + 0.1 * k as f64;
            [(1, 5.0), (2, -5.0)].map(|(id, vx)| TrackRow {
                t,
                track_id: id,
                class: "car".into(),
                status: if k < 3 { TrackStatus::Tentative } else { TrackStatus::Confirmed },
                state: [vx * (t - 40.0), 3.5 * id as f64, vx, 0.0],
                cov,
            })
        })
        .collect();
    write_tracks(&dir.join("tracks.csv"), &rows).unwrap();
    dir
}

#[test]
fn a_recording_reports_its_log_estimates_truth_and_tracks() {
    let dir = recording_dir("recording");
    let page = write_report(&dir).unwrap();
    let html = std::fs::read_to_string(&page).unwrap();
    let figures = [
        "map",
        "speed",
        "yaw-rate",
        "detections",
        "radar",
        "est0-errors",
        "est0-stanford",
        "est0-trust",
        "est0-status",
        "tracks0-map",
        "tracks0-count",
    ];
    for f in figures {
        assert!(dir.join(format!("recording-{f}.png")).is_file(), "recording-{f}.png not drawn");
    }
    assert_eq!(html.matches("src=\"data:image/png;base64,").count(), figures.len());
    assert!(!html.contains("class=\"missing\""), "a figure is missing");
    assert!(!html.contains("http://") && !html.contains("https://"));
    // The files read and not read, the channels, the scores against the truth.
    assert!(html.contains("<td>drive.mcap</td><td>sensor log</td>"), "files table");
    assert!(html.contains("drive.signs.gpkg</td><td>not read"));
    assert!(html.contains("<td>wheel_speed</td>") || html.contains("wheel"), "channels table");
    let rmse = html.split("RMSE long (m)").count();
    assert!(rmse >= 2, "no RMSE column");
    // The same numbers as `infraloc eval` on the same files.
    let eval =
        infraloc::commands::eval(&dir.join("estimates.csv"), &dir.join("drive.truth.mcap"), None)
            .unwrap();
    assert!(html.contains(&format!("<td>{:.3}</td>", eval.errors.rmse_long_m)), "eval's RMSE");
    // Reported twice: the figures are rewritten, the page too, and nothing else is touched.
    let before: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    write_report(&dir).unwrap();
    let after: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    assert_eq!(before.len(), after.len());
    if let Some(bin) = chromium() {
        check_in_chromium(&bin, &dir, &page);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_real_ros_bag_goes_to_a_report_in_two_commands() {
    let dir = tmp("bag");
    let log = dir.join("bag.mcap");
    let bag =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/robot_localization/test1.bag");
    infraloc(&["import", "rosbag", bag.to_str().unwrap(), "--out", log.to_str().unwrap()]);
    infraloc(&["report", dir.to_str().unwrap()]);
    let html = std::fs::read_to_string(dir.join(REPORT_HTML)).unwrap();
    // GNSS on the map, the odometry's speed, the IMU's yaw rate; no camera or radar: named.
    for f in ["map", "speed", "yaw-rate"] {
        assert!(dir.join(format!("recording-{f}.png")).is_file(), "{f}");
    }
    assert!(html.contains("recording-radar.png: the log has no radar channel"), "radar named");
    // The channels as the bag holds them (the importer's counts of the same bag).
    for row in [
        "<td>fix</td><td>gnss</td><td>989</td>",
        "<td>imu_data</td><td>imu</td><td>11865</td>",
        "<td>husky_velocity_controller_odom</td><td>wheel_speed</td><td>3952</td>",
    ] {
        assert!(html.contains(row), "{row}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_ti_radar_capture_goes_to_a_report_of_its_tracks_in_three_commands() {
    let dir = tmp("ti");
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/ti_radar");
    let log = dir.join("radar.mcap");
    let origin =
        ["--origin-lat-deg", "30.6185", "--origin-lon-deg", "-96.3365", "--origin-height-m", "90"];
    let capture = data.join("oob_tracker.bin");
    let mut import = vec!["import", "ti-radar", capture.to_str().unwrap()];
    import.extend(["--out", log.to_str().unwrap(), "--frame-period-ms", "50"]);
    import.extend(origin);
    infraloc(&import);
    // A radar-only pack: the radar at the origin looking north.
    let cfg = tmp("ti-config");
    std::fs::write(cfg.join("radar1.toml"), "px_m = 0.0\npy_m = 0.0\ntheta_deg = 90.0\n").unwrap();
    let mssp = cfg.join("mssp.toml");
    std::fs::write(
        &mssp,
        "id = \"ti\"\n[origin]\nlat_deg = 30.6185\nlon_deg = -96.3365\nheight_m = 90.0\n\
         [[unit]]\nid = \"rsu1\"\nposition_m = [0.0, 0.0, 0.0]\n[unit.radar]\nid = \"radar\"\n\
         extrinsics_file = \"radar1.toml\"\nfov_deg = 120.0\nmax_range_m = 80.0\n\
         range_sigma_m = 0.1\nazimuth_sigma_deg = 1.0\nrange_rate_sigma_mps = 0.1\n",
    )
    .unwrap();
    let tracks = dir.join("tracks.csv");
    infraloc(&[
        "track",
        log.to_str().unwrap(),
        "--mssp",
        mssp.to_str().unwrap(),
        "--out",
        tracks.to_str().unwrap(),
    ]);
    infraloc(&["report", dir.to_str().unwrap()]);
    let html = std::fs::read_to_string(dir.join(REPORT_HTML)).unwrap();
    for f in ["radar", "detections", "tracks0-map", "tracks0-count"] {
        assert!(dir.join(format!("recording-{f}.png")).is_file(), "{f}");
    }
    assert!(html.contains("<td>tracks.csv</td><td>tracks (track)</td>"));
    assert!(html.contains("recording-map.png: no GNSS fix in the log"), "the empty map is named");
    for d in [dir, cfg] {
        std::fs::remove_dir_all(&d).ok();
    }
}

#[test]
fn a_directory_with_nothing_to_report_or_two_logs_is_an_error_naming_it() {
    let empty = tmp("nothing");
    std::fs::write(empty.join("notes.txt"), "x").unwrap();
    let e = format!("{:#}", write_report(&empty).unwrap_err());
    assert!(e.contains(DEMO_JSON) && e.contains(".mcap") && e.contains("nothing to report"), "{e}");
    assert!(!empty.join(REPORT_HTML).exists());
    let two = tmp("two-logs");
    let bag =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/robot_localization/test1.bag");
    for name in ["a.mcap", "b.mcap"] {
        infraloc(&[
            "import",
            "rosbag",
            bag.to_str().unwrap(),
            "--out",
            two.join(name).to_str().unwrap(),
        ]);
    }
    let e = format!("{:#}", write_report(&two).unwrap_err());
    assert!(e.contains("a.mcap") && e.contains("b.mcap") && e.contains("one sensor log"), "{e}");
    // A malformed estimate CSV is named with its line.
    let bad = tmp("bad-csv");
    std::fs::write(bad.join("est.csv"), "t_ns,x_m,y_m,var_x_m2\n1,nan_or_text,2,3\n").unwrap();
    let e = format!("{:#}", write_report(&bad).unwrap_err());
    assert!(e.contains("est.csv") && e.contains("line 2"), "{e}");
    for d in [empty, two, bad] {
        std::fs::remove_dir_all(&d).ok();
    }
}

/// The figures `demo --out` draws from fresh runs (2 seeds for the NEES; minutes in the dev
/// profile, so ignored by default: `cargo test -p infraloc --test report -- --ignored`).
#[test]
#[ignore = "minutes in the dev profile: simulates every passive speed and one active run"]
fn demo_figures_are_drawn_from_fresh_runs() {
    let dir = run_dir("figures");
    let demo: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join(DEMO_JSON)).unwrap()).unwrap();
    infraloc::report::figures(&dir, &demo, 2).unwrap();
    let failed: BTreeMap<String, String> =
        serde_json::from_str(&std::fs::read_to_string(dir.join(FIGURES_JSON)).unwrap()).unwrap();
    assert!(failed.is_empty(), "{failed:?}");
    for (_, figures) in infraloc::report::figure_sections() {
        for f in figures {
            // The demo's own plots (SCENARIO.png, the comma2k19 drive) come from `demo`.
            let from_demo = f.file == "passive-comma2k19.png"
                || infraloc::demo::PASSIVE_SCENARIOS
                    .iter()
                    .any(|(n, ..)| f.file == format!("{n}.png"));
            if !from_demo {
                assert!(dir.join(&f.file).exists(), "{} not drawn", f.file);
            }
        }
    }
    // INFRALOC_KEEP_FIGURES=1 keeps the directory to look at.
    if std::env::var_os("INFRALOC_KEEP_FIGURES").is_none() {
        std::fs::remove_dir_all(&dir).ok();
    } else {
        eprintln!("figures kept in {}", dir.display());
    }
}
