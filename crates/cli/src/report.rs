//! `infraloc report RUN_DIR` and `infraloc demo --out DIR`: one self-contained HTML page of a
//! demo run — its tables beside the thesis' numbers and its figures embedded as `data:` URIs (no
//! network, no script, no external file), so the page can be mailed or archived alone.
//!
//! A run directory (what `demo --out DIR` writes) holds:
//!
//! | file | what |
//! |---|---|
//! | `demo.json` | the demo's results, the object `demo --json` prints (`passive`, `active`, `combined`, ...) |
//! | `SCENARIO.png` | each passive scenario's errors over time, seed 1, both methods, with the filter's and the bound's ±2σ |
//! | `SCENARIO-long-distance.png`, `SCENARIO-lat-distance.png` | the longitudinal / lateral error against the distance travelled, seed 1, both methods, each sign's detections marked (the thesis' Figs. 3.9-3.12) |
//! | `passive-comma2k19.png` | the real drive's horizontal error over time (when the data is in the repository) |
//! | `nees.png` | the NEES averaged over the seeds over time at each speed, with its 95 % band |
//! | `crlb-ratio.png` | the RMSE-to-bound ratio per speed and method |
//! | `stanford-thesis.png`, `stanford-infraloc.png` | the Stanford integrity diagram at the fastest speed, seed 1 |
//! | `active-map.png` | the first active scenario, seed 1, infraloc: the true paths, the ego vehicle's track and the tracks far from every true object (Fig. 4.5) |
//! | `active-error.png` | the ego track's error along / across its true heading over time (Fig. 4.6) |
//! | `active-measurements.png` | each road-side sensor's measurements in the road plane over the true paths (Fig. 4.7) |
//! | `combined.png` | passive-only, road-only and fused horizontal RMSE per combined scenario |
//! | `figures.json` | the figures that could not be drawn, each with its reason (shown in the page) |
//! | `report.html` | the page |
//!
//! `infraloc report RUN_DIR` rewrites `report.html` from what is there; a figure that is missing
//! is named in the page with its reason, never left out silently.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use infraloc_core::metrics::monte_carlo_nees;
use infraloc_core::pack::FrameOutcome;
use infraloc_core::passive::Method;
use infraloc_core::stream::{FrameData, TrackStatus};
use infraloc_core::time::Timestamp;
use infraloc_core::track::DetectionMeasurement;
use infraloc_eval::active::experiment::ACTIVE_SCENARIOS;
use infraloc_eval::active::{ActiveSpec, calibrated_pack, run_on};
use infraloc_eval::mot::DEFAULT_MOT_GATE_M;
use infraloc_eval::passive::{default_config, run_on_with_estimates};
use infraloc_eval::score::{Score, score_estimates};
use infraloc_sim::{Scenario, SimOutput, simulate};

use crate::demo::PASSIVE_SCENARIOS;
use crate::plot::{GREY, Layer, Mark, bar_plot, layer_plot, stanford_plot, stanford_points};

/// The demo's results in a run directory.
pub const DEMO_JSON: &str = "demo.json";
/// The page.
pub const REPORT_HTML: &str = "report.html";
/// The figures that could not be drawn, with their reasons.
pub const FIGURES_JSON: &str = "figures.json";
/// The Stanford diagrams' alarm limit, m (the default of `infraloc eval --alarm-limit-m`).
pub const ALARM_LIMIT_M: f64 = 1.0;
/// The seed of the single-run figures (the demo's plots use seed 1 too).
pub const FIGURE_SEED: u64 = 1;

/// One figure of the page: its file in the run directory and its caption.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File name in the run directory.
    pub file: String,
    /// Caption.
    pub caption: String,
}

pub(crate) fn fig(file: impl Into<String>, caption: impl Into<String>) -> Figure {
    Figure { file: file.into(), caption: caption.into() }
}

/// The page's figures by section, in order.
pub fn figure_sections() -> Vec<(&'static str, Vec<Figure>)> {
    let mut passive = Vec::new();
    for (name, mph, ..) in PASSIVE_SCENARIOS {
        passive.push(fig(
            format!("{name}-long-distance.png"),
            format!("{mph:.0} mph: longitudinal error against distance, seed {FIGURE_SEED}, each sign's detections marked (thesis Figs. 3.9-3.12)"),
        ));
        passive.push(fig(
            format!("{name}-lat-distance.png"),
            format!("{mph:.0} mph: lateral error against distance, seed {FIGURE_SEED}, each sign's detections marked"),
        ));
        passive.push(fig(
            format!("{name}.png"),
            format!("{mph:.0} mph: errors over time with the filter's and the bound's ±2σ, seed {FIGURE_SEED}"),
        ));
    }
    let consistency = vec![
        fig(
            "nees.png",
            "Position NEES averaged over the seeds, over time, with its 95 % band (Bar-Shalom's Monte-Carlo test)",
        ),
        fig(
            "crlb-ratio.png",
            "RMSE over the posterior Cramér-Rao bound (horizontal), median over seeds; 1 is efficient",
        ),
        fig(
            "stanford-thesis.png",
            "Stanford diagram, thesis method, fastest speed, seed 1: true error against protection level",
        ),
        fig("stanford-infraloc.png", "Stanford diagram, infraloc, fastest speed, seed 1"),
        fig(
            "passive-comma2k19.png",
            "The real drive (comma2k19, GPS-denied): horizontal error over time against dead reckoning and the car's GPS",
        ),
    ];
    let active = vec![
        fig(
            "active-map.png",
            "Active run (first scenario, seed 1, infraloc): true paths, the ego vehicle's track, tracks far from every true object (thesis Fig. 4.5)",
        ),
        fig(
            "active-error.png",
            "The ego track's error along and across its true heading over time (thesis Fig. 4.6)",
        ),
        fig(
            "active-measurements.png",
            "Each road-side sensor's measurements in the road plane over the true paths (thesis Fig. 4.7)",
        ),
    ];
    let combined = vec![fig(
        "combined.png",
        "The vehicle fusing the road's track of itself: horizontal RMSE, median over seeds",
    )];
    vec![
        ("Passive: errors (thesis section 3.2)", passive),
        ("Passive: consistency, efficiency and integrity", consistency),
        ("Active (thesis section 4.5)", active),
        ("Combined fusion", combined),
    ]
}

/// Standard base64 (RFC 4648, padded), for the `data:` URIs.
///
/// ```
/// assert_eq!(infraloc::report::base64(b"infraloc"), "aW5mcmFsb2M=");
/// assert_eq!(infraloc::report::base64(b""), "");
/// ```
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], *chunk.get(1).unwrap_or(&0), *chunk.get(2).unwrap_or(&0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(char::from(ALPHABET[((n >> (18 - 6 * i)) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

pub(crate) fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A number of a JSON row, formatted, or `-` when absent / not a number.
fn num(v: &serde_json::Value, key: &str, digits: usize) -> String {
    let x = key.split('.').try_fold(v, |v, k| v.get(k)).and_then(serde_json::Value::as_f64);
    x.filter(|x| x.is_finite()).map_or_else(|| "-".into(), |x| format!("{x:.digits$}"))
}

fn text(v: &serde_json::Value, key: &str) -> String {
    v.get(key).and_then(serde_json::Value::as_str).unwrap_or("-").to_string()
}

pub(crate) fn table(out: &mut String, head: &[&str], rows: &[Vec<String>]) {
    out.push_str("<table><thead><tr>");
    for h in head {
        let _ = write!(out, "<th>{}</th>", esc(h));
    }
    out.push_str("</tr></thead><tbody>");
    for r in rows {
        out.push_str("<tr>");
        for c in r {
            let _ = write!(out, "<td>{}</td>", esc(c));
        }
        out.push_str("</tr>");
    }
    out.push_str("</tbody></table>\n");
}

fn rows_of<'a>(demo: &'a serde_json::Value, key: &str) -> &'a [serde_json::Value] {
    demo.get(key).and_then(serde_json::Value::as_array).map_or(&[], Vec::as_slice)
}

fn passive_table(out: &mut String, demo: &serde_json::Value) {
    let rows = rows_of(demo, "passive");
    let find = |sc: &str, m: &str| {
        rows.iter().find(|r| r["scenario"].as_str() == Some(sc) && r["method"].as_str() == Some(m))
    };
    let mut scenarios: Vec<String> = Vec::new();
    for r in rows {
        let s = text(r, "scenario");
        if !scenarios.contains(&s) {
            scenarios.push(s);
        }
    }
    let cell = |sc: &str, m: &str, key: &str, d: usize| {
        find(sc, m).map_or_else(|| "-".to_string(), |r| num(r, key, d))
    };
    let body: Vec<Vec<String>> = scenarios
        .iter()
        .map(|sc| {
            vec![
                sc.clone(),
                cell(sc, "thesis", "speed_mph", 0),
                cell(sc, "thesis", "thesis_rmse_long_m", 2),
                cell(sc, "thesis", "rmse_long_m", 3),
                cell(sc, "infraloc", "rmse_long_m", 3),
                cell(sc, "thesis", "thesis_rmse_lat_m", 2),
                cell(sc, "thesis", "rmse_lat_m", 3),
                cell(sc, "infraloc", "rmse_lat_m", 3),
                cell(sc, "thesis", "nees_mean", 2),
                cell(sc, "infraloc", "nees_mean", 2),
                cell(sc, "thesis", "nees_in_band", 2),
                cell(sc, "infraloc", "nees_in_band", 2),
                cell(sc, "thesis", "crlb_ratio", 2),
                cell(sc, "infraloc", "crlb_ratio", 2),
            ]
        })
        .collect();
    let seeds = rows.first().map_or_else(|| "-".into(), |r| num(r, "seeds", 0));
    let _ = write!(
        out,
        "<h2>Passive (thesis Table 3.1)</h2><p>RMSE in m, median over {seeds} seeds, both methods \
         on the same simulated logs, beside the thesis' published numbers. NEES: the time mean of \
         the seed-averaged position NEES (2 if consistent) and the fraction of steps inside its 95 % \
         band (about 0.95 if consistent). RMSE / PCRB: 1 is efficient.</p>"
    );
    table(
        out,
        &[
            "scenario",
            "mph",
            "long, thesis (published)",
            "long, thesis method",
            "long, infraloc",
            "lat, thesis (published)",
            "lat, thesis method",
            "lat, infraloc",
            "NEES thesis",
            "NEES infraloc",
            "in band thesis",
            "in band infraloc",
            "RMSE/PCRB thesis",
            "RMSE/PCRB infraloc",
        ],
        &body,
    );
}

fn active_table(out: &mut String, demo: &serde_json::Value) {
    let rows = rows_of(demo, "active");
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                text(r, "scenario"),
                text(r, "method"),
                num(r, "thesis_rmse_lat_m", 2),
                num(r, "rmse_lat_m", 3),
                num(r, "thesis_rmse_long_m", 2),
                num(r, "rmse_long_m", 3),
                num(r, "ego_coverage", 2),
                num(r, "spurious_tracks", 1),
                num(r, "gospa_mean", 2),
                num(r, "mota", 2),
                num(r, "hota", 2),
                num(r, "track_nees", 2),
                num(r, "seeds", 0),
            ]
        })
        .collect();
    out.push_str(
        "<h2>Active (thesis Table 4.1)</h2><p>The ego vehicle's road track, RMSE in m, median \
         over seeds, beside the thesis' published numbers ('-': the thesis ran no such \
         experiment).</p>",
    );
    table(
        out,
        &[
            "scenario",
            "method",
            "lat (published)",
            "lat",
            "long (published)",
            "long",
            "ego coverage",
            "spurious tracks",
            "GOSPA",
            "MOTA",
            "HOTA",
            "track NEES",
            "seeds",
        ],
        &body,
    );
}

fn combined_table(out: &mut String, demo: &serde_json::Value) {
    let rows = rows_of(demo, "combined");
    let body: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                text(r, "scenario"),
                num(r, "passive_only.rmse_m", 3),
                num(r, "road_only.rmse_m", 3),
                num(r, "fused.rmse_m", 3),
                num(r, "fused_over_best", 2),
                num(r, "seeds", 0),
            ]
        })
        .collect();
    out.push_str(
        "<h2>Combined fusion</h2><p>The vehicle fusing the road's track of itself: horizontal \
         RMSE in m, median over seeds (target: fused at most 0.7 of the better of the two).</p>",
    );
    table(out, &["scenario", "passive-only", "road-only", "fused", "fused / best", "seeds"], &body);
}

pub(crate) const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}\
table{border-collapse:collapse;margin:1em 0;font-size:13px}td,th{border:1px solid #ccc;\
padding:3px 6px;text-align:right}th{background:#f0f0f0}td:first-child{text-align:left}\
figure{margin:1.5em 0}img{max-width:100%;border:1px solid #ddd}figcaption{font-size:13px;\
color:#444}.missing{color:#a00;font-style:italic}";

/// The page for the run directory `dir` (reads `demo.json`, the figures, `figures.json`).
///
/// # Errors
/// When `demo.json` is missing or not JSON (naming the file).
pub fn render(dir: &Path) -> Result<String> {
    let json_path = dir.join(DEMO_JSON);
    let raw = std::fs::read_to_string(&json_path).with_context(|| {
        format!("reading {} (write a run with `infraloc demo --out DIR`)", json_path.display())
    })?;
    let demo: serde_json::Value = serde_json::from_str(&raw)
        .with_context(|| format!("{} is not JSON", json_path.display()))?;
    if !demo.is_object() {
        bail!("{}: expected the JSON object `demo --json` prints", json_path.display());
    }
    let missing: BTreeMap<String, String> = match std::fs::read_to_string(dir.join(FIGURES_JSON)) {
        Ok(t) => serde_json::from_str(&t).with_context(|| {
            format!("{} is not a JSON object of strings", dir.join(FIGURES_JSON).display())
        })?,
        Err(_) => BTreeMap::new(),
    };
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>infraloc report</title>\
         <style>{STYLE}</style></head><body><h1>infraloc report</h1><p>Run directory <code>{}</code>, \
         written by infraloc {}. Every figure is embedded in this page.</p>",
        esc(&dir.display().to_string()),
        env!("CARGO_PKG_VERSION")
    );
    passive_table(&mut out, &demo);
    active_table(&mut out, &demo);
    combined_table(&mut out, &demo);
    for (title, figures) in figure_sections() {
        let _ = write!(out, "<h2>{}</h2>", esc(title));
        for f in figures {
            embed_figure(&mut out, dir, &f, &missing);
        }
    }
    out.push_str("</body></html>\n");
    Ok(out)
}

/// Appends figure `f` of `dir` to the page, embedded as a `data:` URI, or, when it is not a PNG
/// there, a line naming it with the reason (`missing`'s, else why it could not be read).
pub(crate) fn embed_figure(
    out: &mut String,
    dir: &Path,
    f: &Figure,
    missing: &BTreeMap<String, String>,
) {
    match std::fs::read(dir.join(&f.file)) {
        Ok(bytes) if bytes.starts_with(b"\x89PNG") => {
            let _ = write!(
                out,
                "<figure><img alt=\"{}\" src=\"data:image/png;base64,{}\"><figcaption>{}</figcaption></figure>",
                esc(&f.file),
                base64(&bytes),
                esc(&f.caption)
            );
        }
        other => {
            let why = missing.get(&f.file).cloned().unwrap_or_else(|| match other {
                Ok(_) => "not a PNG file".into(),
                Err(e) => format!("not in this run ({e})"),
            });
            let _ = write!(
                out,
                "<p class=\"missing\">{}: {} — {}</p>",
                esc(&f.file),
                esc(&why),
                esc(&f.caption)
            );
        }
    }
}

/// `infraloc report RUN_DIR`: writes `RUN_DIR/report.html` atomically and returns its path:
/// the demo's page ([`render`]) when `RUN_DIR` holds `demo.json`, else the page of a recording
/// and what was computed from it ([`crate::report_recording`]: a sensor log, estimates, tracks,
/// truth).
pub fn write_report(dir: &Path) -> Result<PathBuf> {
    let html = if dir.join(DEMO_JSON).is_file() {
        render(dir)?
    } else {
        crate::report_recording::render(dir)?
    };
    let path = dir.join(REPORT_HTML);
    infraloc_io::atomic::write_atomic(&path, html.as_bytes())?;
    Ok(path)
}

/// Cumulative distance along the truth, m, at each truth state.
fn distances(out: &SimOutput) -> Vec<f64> {
    let mut d = Vec::with_capacity(out.truth.len());
    let mut acc = 0.0;
    for (i, t) in out.truth.iter().enumerate() {
        if i > 0 {
            let p = &out.truth[i - 1];
            acc += (t.x_m - p.x_m).hypot(t.y_m - p.y_m);
        }
        d.push(acc);
    }
    d
}

/// The distance travelled at `stamp` (the truth state at or just before it).
fn distance_at(out: &SimOutput, dist: &[f64], stamp: Timestamp) -> f64 {
    let i = out.truth.partition_point(|t| t.stamp <= stamp);
    dist.get(i.saturating_sub(1)).copied().unwrap_or(f64::NAN)
}

/// The passive figures of seed [`FIGURE_SEED`] at each speed and the NEES over `seeds` seeds.
fn passive_figures(dir: &Path, seeds: u64, failures: &mut BTreeMap<String, String>) -> Result<()> {
    let cfg = default_config()?;
    let methods = [Method::Thesis, Method::Infraloc];
    let mut nees_layers = Vec::new();
    for (k, (name, mph, ..)) in PASSIVE_SCENARIOS.into_iter().enumerate() {
        // Seed 1: the errors against distance, the detections, the Stanford points.
        let scenario = Scenario::embedded(name)?.with_seed(FIGURE_SEED);
        let out = simulate(&scenario);
        let dist = distances(&out);
        let mut scores: Vec<Score> = Vec::new();
        for m in methods {
            let (r, est) = run_on_with_estimates(&out, name, FIGURE_SEED, m, &cfg)?;
            let start = r.eval_start_s.map(Timestamp::from_secs_f64);
            scores.push(score_estimates(&est, &out.truth, start));
        }
        // Each sign's detections, by code id, at the distance of the frame.
        let mut seen: BTreeMap<String, Vec<Timestamp>> = BTreeMap::new();
        for f in &out.frames {
            if let FrameData::SignDetections(d) = &f.data {
                for s in d {
                    seen.entry(s.code_id.clone()).or_default().push(f.stamp);
                }
            }
        }
        for (axis, pick) in [
            ("long", (|e: &infraloc_core::metrics::SampleError| e.long_m) as fn(&_) -> f64),
            ("lat", |e| e.lat_m),
        ] {
            let mut layers = Vec::new();
            for (i, (m, s)) in methods.iter().zip(&scores).enumerate() {
                let pts = s
                    .samples
                    .iter()
                    .map(|x| (distance_at(&out, &dist, x.stamp), pick(&x.error)))
                    .collect();
                layers.push(Layer::new(format!("{} method", m.name()), pts, Mark::Line, i));
            }
            // Marks on the infraloc curve at each detection (the nearest scored sample).
            let ours = &scores[1].samples;
            for (j, (id, stamps)) in seen.iter().enumerate() {
                let pts: Vec<(f64, f64)> = stamps
                    .iter()
                    .filter_map(|t| {
                        let i = ours.partition_point(|x| x.stamp < *t);
                        ours.get(i).map(|x| (distance_at(&out, &dist, *t), pick(&x.error)))
                    })
                    .collect();
                if !pts.is_empty() {
                    let label = format!("sign {id} detected");
                    layers.push(Layer::new(label, pts, Mark::Dots, 2 + j % (GREY - 2)));
                }
            }
            let file = format!("{name}-{axis}-distance.png");
            let title = format!("{name}, seed {FIGURE_SEED}: {axis} error against distance");
            let axes = (
                "distance travelled (m)",
                if axis == "long" { "longitudinal error (m)" } else { "lateral error (m)" },
            );
            if let Err(e) = layer_plot(&dir.join(&file), &title, axes, &layers, false) {
                failures.insert(file, format!("{e:#}"));
            }
        }
        if k + 1 == PASSIVE_SCENARIOS.len() {
            for (m, s) in methods.iter().zip(&scores) {
                let file = format!("stanford-{}.png", m.name());
                let title =
                    format!("{name}, seed {FIGURE_SEED}, {} method: Stanford diagram", m.name());
                if let Err(e) =
                    stanford_plot(&dir.join(&file), &title, &stanford_points(s), ALARM_LIMIT_M)
                {
                    failures.insert(file, format!("{e:#}"));
                }
            }
        }
        // The seed-averaged NEES of the infraloc method over time (time of seed 1's samples).
        let times: Vec<f64> = scores[1]
            .samples
            .iter()
            .filter(|x| x.error.nees.is_some())
            .map(|x| x.stamp.as_secs_f64())
            .collect();
        let mut series = Vec::new();
        for seed in 1..=seeds {
            let out = simulate(&Scenario::embedded(name)?.with_seed(seed));
            let (r, _) = run_on_with_estimates(&out, name, seed, Method::Infraloc, &cfg)?;
            series.push(r.nees_series);
        }
        if let Some(mc) = monte_carlo_nees(2, &series, 0.95) {
            let n = series.iter().map(Vec::len).min().unwrap_or(0).min(times.len());
            let mean: Vec<(f64, f64)> = (0..n)
                .map(|i| (times[i], series.iter().map(|s| s[i]).sum::<f64>() / series.len() as f64))
                .collect();
            nees_layers.push(Layer::new(
                format!("{mph:.0} mph (in band {:.2})", mc.in_band),
                mean,
                Mark::Line,
                k,
            ));
            if k == 0 && n > 0 {
                let (t0, t1) = (times[0], times[n - 1]);
                nees_layers.push(Layer::new(
                    format!("95 % band over {seeds} seeds"),
                    vec![(t0, mc.band.0), (t1, mc.band.0)],
                    Mark::Dashed,
                    GREY,
                ));
                nees_layers.push(Layer::new(
                    "",
                    vec![(t0, mc.band.1), (t1, mc.band.1)],
                    Mark::Dashed,
                    GREY,
                ));
            }
        }
    }
    let title = format!("infraloc: position NEES averaged over {seeds} seeds");
    if let Err(e) =
        layer_plot(&dir.join("nees.png"), &title, ("time (s)", "NEES (2 dof)"), &nees_layers, false)
    {
        failures.insert("nees.png".into(), format!("{e:#}"));
    }
    Ok(())
}

/// The bar charts drawn from the demo's rows (`crlb-ratio.png`, `combined.png`); each figure
/// that could not be drawn goes into `failures` with its reason.
pub fn table_figures(
    dir: &Path,
    demo: &serde_json::Value,
    failures: &mut BTreeMap<String, String>,
) {
    let rows = rows_of(demo, "passive");
    let groups: Vec<String> = PASSIVE_SCENARIOS.iter().map(|(n, ..)| (*n).to_string()).collect();
    let bars: Vec<(String, Vec<f64>)> = ["thesis", "infraloc"]
        .iter()
        .map(|m| {
            let v = groups
                .iter()
                .map(|g| {
                    rows.iter()
                        .find(|r| {
                            r["scenario"].as_str() == Some(g) && r["method"].as_str() == Some(m)
                        })
                        .and_then(|r| r["crlb_ratio"].as_f64())
                        .unwrap_or(f64::NAN)
                })
                .collect();
            (format!("{m} method"), v)
        })
        .collect();
    let title = "Horizontal RMSE / posterior Cramér-Rao bound (median over seeds)";
    if let Err(e) =
        bar_plot(&dir.join("crlb-ratio.png"), title, "RMSE / bound", &groups, &bars, Some(1.0))
    {
        failures.insert("crlb-ratio.png".into(), format!("{e:#}"));
    }
    let rows = rows_of(demo, "combined");
    let groups: Vec<String> = rows.iter().map(|r| text(r, "scenario")).collect();
    let way = |key: &str| -> Vec<f64> {
        rows.iter().map(|r| r[key]["rmse_m"].as_f64().unwrap_or(f64::NAN)).collect()
    };
    let bars = vec![
        ("passive-only (signs)".to_string(), way("passive_only")),
        ("road-only (no signs)".to_string(), way("road_only")),
        ("fused".to_string(), way("fused")),
    ];
    let title = "The vehicle fusing the road's track of itself: horizontal RMSE (m)";
    if let Err(e) = bar_plot(&dir.join("combined.png"), title, "RMSE (m)", &groups, &bars, None) {
        failures.insert("combined.png".into(), format!("{e:#}"));
    }
}

/// The active figures: one run of the first active scenario, seed [`FIGURE_SEED`], infraloc.
fn active_figures(dir: &Path) -> Result<()> {
    let name = ACTIVE_SCENARIOS[0];
    let spec = ActiveSpec::embedded(name, FIGURE_SEED, Method::Infraloc)?;
    let scenario = spec.scenario.clone().with_seed(FIGURE_SEED);
    let sim = simulate(&scenario);
    let run = run_on(&scenario, &sim, &spec)?;
    // The true paths, by target id (0 is the ego vehicle), in time order.
    let mut truth: BTreeMap<u64, Vec<(Timestamp, f64, f64, f64)>> = BTreeMap::new();
    for t in &sim.targets {
        truth.entry(t.target_id).or_default().push((t.stamp, t.x_m, t.y_m, t.yaw_rad));
    }
    let at = |path: &[(Timestamp, f64, f64, f64)], t: Timestamp| {
        let i = path.partition_point(|p| p.0 < t);
        [i.checked_sub(1), Some(i)]
            .into_iter()
            .flatten()
            .filter_map(|i| path.get(i))
            .min_by_key(|p| (p.0.as_nanos() - t.as_nanos()).unsigned_abs())
            .copied()
    };
    // Each confirmed track's median distance to the ego truth and to the nearest true object.
    let mut by_track: BTreeMap<u64, Vec<&infraloc_io::tracks::TrackRow>> = BTreeMap::new();
    for r in run.tracks.iter().filter(|r| r.status != TrackStatus::Tentative) {
        by_track.entry(r.track_id).or_default().push(r);
    }
    let median = |mut v: Vec<f64>| infraloc_eval::passive::median(&mut v);
    let mut layers = Vec::new();
    for (id, path) in &truth {
        let label = if *id == 0 {
            "true path, ego vehicle".to_string()
        } else if *id == 1 {
            "true paths, other road users".to_string()
        } else {
            String::new()
        };
        let color = if *id == 0 { 2 } else { GREY };
        layers.push(Layer::new(
            label,
            path.iter().map(|p| (p.1, p.2)).collect(),
            Mark::Dashed,
            color,
        ));
    }
    let mut ego_error = (Vec::new(), Vec::new());
    let (mut first_ego, mut first_spurious) = (true, true);
    let ego = truth.get(&0).map_or(&[][..], Vec::as_slice);
    for rows in by_track.values() {
        let stamp = |r: &infraloc_io::tracks::TrackRow| Timestamp::from_secs_f64(r.t);
        let to_ego = median(
            rows.iter()
                .filter_map(|r| {
                    at(ego, stamp(r)).map(|p| (r.state[0] - p.1).hypot(r.state[1] - p.2))
                })
                .collect(),
        );
        let to_any = median(
            rows.iter()
                .map(|r| {
                    truth
                        .values()
                        .filter_map(|p| at(p, stamp(r)))
                        .map(|p| (r.state[0] - p.1).hypot(r.state[1] - p.2))
                        .fold(f64::INFINITY, f64::min)
                })
                .collect(),
        );
        let pts = rows.iter().map(|r| (r.state[0], r.state[1])).collect();
        if to_ego <= DEFAULT_MOT_GATE_M {
            let label = if first_ego { "ego vehicle's track" } else { "" };
            first_ego = false;
            layers.push(Layer::new(label, pts, Mark::Line, 0));
            for r in rows {
                if let Some(p) = at(ego, stamp(r)) {
                    let (dx, dy) = (r.state[0] - p.1, r.state[1] - p.2);
                    let (c, s) = (p.3.cos(), p.3.sin());
                    ego_error.0.push((r.t, dx * c + dy * s));
                    ego_error.1.push((r.t, -dx * s + dy * c));
                }
            }
        } else if to_any.is_nan() || to_any > DEFAULT_MOT_GATE_M {
            let label = if first_spurious {
                format!("tracks > {DEFAULT_MOT_GATE_M} m from every true object")
            } else {
                String::new()
            };
            first_spurious = false;
            layers.push(Layer::new(label, pts, Mark::Dots, 1));
        }
    }
    let title = format!("{name}, seed {FIGURE_SEED}, infraloc: truth, ego track, spurious tracks");
    layer_plot(&dir.join("active-map.png"), &title, ("east (m)", "north (m)"), &layers, true)?;
    ego_error.0.sort_by(|a, b| a.0.total_cmp(&b.0));
    ego_error.1.sort_by(|a, b| a.0.total_cmp(&b.0));
    let err_layers = [
        Layer::new("longitudinal", ego_error.0, Mark::Dots, 0),
        Layer::new("lateral", ego_error.1, Mark::Dots, 1),
    ];
    let title = format!("{name}, seed {FIGURE_SEED}, infraloc: the ego track's error");
    layer_plot(
        &dir.join("active-error.png"),
        &title,
        ("time (s)", "error (m)"),
        &err_layers,
        false,
    )?;
    // Each sensor's measurements through the calibrated pack's front-ends.
    let pack = calibrated_pack(&scenario, &run.calibrations, Method::Infraloc)?;
    let mut per_sensor: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for f in &sim.frames {
        if let FrameOutcome::Scan(o) = pack.scan(f) {
            for d in &o.scan.detections {
                let p = match &d.measurement {
                    DetectionMeasurement::Position { position, .. } => (position.x(), position.y()),
                    DetectionMeasurement::Radar {
                        enu_from_radar, range_m, azimuth_rad, ..
                    } => {
                        let local = infraloc_core::frames::Point2::new(
                            range_m * azimuth_rad.cos(),
                            range_m * azimuth_rad.sin(),
                        );
                        let w = *enu_from_radar * local;
                        (w.x(), w.y())
                    }
                };
                per_sensor.entry(d.sensor.to_string()).or_default().push(p);
            }
        }
    }
    let mut layers: Vec<Layer> = truth
        .values()
        .enumerate()
        .map(|(i, p)| {
            Layer::new(
                if i == 0 { "true paths" } else { "" },
                p.iter().map(|p| (p.1, p.2)).collect(),
                Mark::Line,
                GREY,
            )
        })
        .collect();
    for (i, (sensor, pts)) in per_sensor.into_iter().enumerate() {
        layers.push(Layer::new(sensor, pts, Mark::Dots, i % GREY));
    }
    let title = format!("{name}, seed {FIGURE_SEED}: each road-side sensor's measurements");
    layer_plot(
        &dir.join("active-measurements.png"),
        &title,
        ("east (m)", "north (m)"),
        &layers,
        true,
    )?;
    Ok(())
}

/// Draws the figures that `demo --out` adds to its plots (every one listed in the module docs),
/// from the demo's results `demo` and fresh runs of seed [`FIGURE_SEED`] (NEES over `seeds`
/// seeds), and writes `figures.json` with each figure that could not be drawn and why.
pub fn figures(dir: &Path, demo: &serde_json::Value, seeds: u64) -> Result<()> {
    let mut failures = BTreeMap::new();
    table_figures(dir, demo, &mut failures);
    if let Err(e) = passive_figures(dir, seeds, &mut failures) {
        // Every passive figure this step draws and did not: the same reason.
        for (_, figures) in figure_sections().into_iter().take(2) {
            for f in figures {
                let ours = f.file.contains("-distance") || f.file.starts_with("stanford-");
                if (ours || f.file == "nees.png") && !dir.join(&f.file).exists() {
                    failures.insert(f.file, format!("{e:#}"));
                }
            }
        }
    }
    if let Err(e) = active_figures(dir) {
        for f in ["active-map.png", "active-error.png", "active-measurements.png"] {
            if !dir.join(f).exists() {
                failures.insert(f.into(), format!("{e:#}"));
            }
        }
    }
    for (file, why) in &failures {
        tracing::warn!("figure {file} not drawn: {why}");
    }
    infraloc_io::atomic::write_atomic(
        dir.join(FIGURES_JSON),
        serde_json::to_string_pretty(&failures)?.as_bytes(),
    )?;
    Ok(())
}
