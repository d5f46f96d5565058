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
    // A directory without demo.json is an error naming the file.
    let empty = tmp("empty");
    let e = write_report(&empty).unwrap_err();
    assert!(format!("{e:#}").contains(DEMO_JSON), "{e:#}");
    std::fs::remove_dir_all(&dir).ok();
    std::fs::remove_dir_all(&empty).ok();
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
    let html = std::fs::read_to_string(&page).unwrap();
    let images = html.matches("<img ").count();
    assert!(images > 0);
    // A copy of the page with a probe that counts the images decoded after `load`.
    let probe = "<script>window.addEventListener('load',()=>{const i=[...document.images];\
        document.body.setAttribute('data-images',i.filter(x=>x.complete&&x.naturalWidth>0).length\
        +'/'+i.length);});</script></body>";
    let probed = dir.join("probe.html");
    std::fs::write(&probed, html.replace("</body>", probe)).unwrap();
    let profile = tempfile::tempdir().unwrap();
    let dom = run_chromium(&bin, profile.path(), &probed, &["--dump-dom"]);
    assert!(dom.contains(&format!("data-images=\"{images}/{images}\"")), "not every image loaded");
    // The screenshot of the page against one of an empty page of the same size: plots and
    // tables compress far worse than white.
    let shot = |page: &Path, name: &str| -> u64 {
        let png = dir.join(name);
        let profile = tempfile::tempdir().unwrap();
        let arg = format!("--screenshot={}", png.display());
        run_chromium(&bin, profile.path(), page, &[&arg, "--window-size=1200,2400"]);
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        bytes.len() as u64
    };
    let blank = dir.join("blank.html");
    std::fs::write(&blank, "<!DOCTYPE html><html><body></body></html>").unwrap();
    let (report, empty) = (shot(&page, "report.png"), shot(&blank, "blank.png"));
    eprintln!("screenshot: the report {report} bytes, a blank page {empty} bytes");
    assert!(report > 10 * empty, "screenshot {report} bytes vs a blank page's {empty}");
    std::fs::remove_dir_all(&dir).ok();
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
