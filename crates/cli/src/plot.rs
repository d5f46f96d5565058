//! Error plots: the longitudinal and lateral error of an estimate against the truth over time,
//! with the filter's own ±2 sigma envelope and, when known, the ±2 sigma envelope of the posterior
//! Cramer-Rao bound. The classic consistency picture: a consistent filter's error stays inside
//! its envelope about 95 % of the time, and an efficient one's envelope hugs the bound's.
//!
//! The Stanford diagram ([`stanford_plot`], docs/design.md 6) puts each epoch's true horizontal
//! error against its protection level, log-log, with the diagonal and the regions of integrity
//! monitoring: below the diagonal the protection level failed to bound the error (misleading
//! information), above the alarm limit the system is unavailable.
//!
//! PNG or SVG by the file extension. Text is drawn with a bundled subset of DejaVu Sans
//! (`assets/fonts/`, Bitstream Vera licence), so no system font is needed.

use std::path::Path;
use std::sync::Once;

use anyhow::{Context, Result, anyhow, bail};
use infraloc_core::metrics::interpolate_truth;
use infraloc_core::passive::Status;
use infraloc_core::stream::TruthState;
use infraloc_core::time::Timestamp;
use infraloc_eval::crlb::PositionBound;
use infraloc_eval::score::{Score, sigma_along_across};
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans-subset.ttf");
static REGISTER: Once = Once::new();

fn register_font() -> Result<()> {
    let mut ok = true;
    REGISTER.call_once(|| {
        ok = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok();
    });
    if ok { Ok(()) } else { bail!("the bundled plot font could not be loaded") }
}

/// The error of one estimate series against the truth, along and across the true heading.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ErrorTrace {
    /// What the series is (a method name), for the panel titles.
    pub label: String,
    /// Time of each sample, s (the log's clock).
    pub t_s: Vec<f64>,
    /// Longitudinal error (estimate - truth, along the true heading), m.
    pub long_m: Vec<f64>,
    /// Lateral error (to the left of the true heading), m.
    pub lat_m: Vec<f64>,
    /// The estimate's own longitudinal sigma, m.
    pub sd_long_m: Vec<f64>,
    /// The estimate's own lateral sigma, m.
    pub sd_lat_m: Vec<f64>,
}

impl ErrorTrace {
    /// The trace of the samples of a [`Score`] ([`infraloc_eval::score::score`]: the estimates
    /// inside the scoring window that have a truth); samples without a covariance get a NaN
    /// sigma.
    ///
    /// ```
    /// use infraloc::plot::ErrorTrace;
    /// use infraloc_core::frames::Point2;
    /// use infraloc_core::linalg::Matrix;
    /// use infraloc_core::stream::TruthState;
    /// use infraloc_core::time::Timestamp;
    /// use infraloc_eval::score::{PositionSample, score};
    /// let at = |k: i64| Timestamp::from_nanos(k * 100_000_000);
    /// let truth: Vec<TruthState> = (0..10)
    ///     .map(|k| TruthState { stamp: at(k), x_m: k as f64, y_m: 0.0, yaw_rad: 0.0,
    ///                           speed_mps: 10.0, yaw_rate_radps: 0.0 })
    ///     .collect();
    /// // 0.2 m ahead of the truth and 0.1 m to its left, sigma 0.3 m along x (= along the road).
    /// let cov = Matrix::<2, 2>::new(0.09, 0.0, 0.0, 0.01);
    /// let samples = (0..10).map(|k| PositionSample {
    ///     stamp: at(k), position: Point2::new(k as f64 + 0.2, 0.1), cov: Some(cov), integrity: None });
    /// let tr = ErrorTrace::from_score("infraloc", &score(samples, &truth, Some(at(5))));
    /// assert_eq!(tr.t_s.len(), 5);
    /// assert!((tr.long_m[0] - 0.2).abs() < 1e-9 && (tr.lat_m[0] - 0.1).abs() < 1e-9);
    /// assert!((tr.sd_long_m[0] - 0.3).abs() < 1e-9);
    /// ```
    pub fn from_score(label: impl Into<String>, score: &Score) -> Self {
        let mut tr = ErrorTrace { label: label.into(), ..Default::default() };
        for s in &score.samples {
            let (sl, st) = s.sigma_long_lat_m.unwrap_or((f64::NAN, f64::NAN));
            tr.t_s.push(s.stamp.as_secs_f64());
            tr.long_m.push(s.error.long_m);
            tr.lat_m.push(s.error.lat_m);
            tr.sd_long_m.push(sl);
            tr.sd_lat_m.push(st);
        }
        tr
    }
}

/// The posterior Cramer-Rao bound along and across the true heading over time.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BoundTrace {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Bound on the longitudinal sigma, m.
    pub sd_long_m: Vec<f64>,
    /// Bound on the lateral sigma, m.
    pub sd_lat_m: Vec<f64>,
}

impl BoundTrace {
    /// The evaluation-grid steps of `bound` from `start` on, resolved along the true heading.
    pub fn new(bound: &[PositionBound], truth: &[TruthState], start: Option<Timestamp>) -> Self {
        let mut b = BoundTrace::default();
        for p in bound.iter().filter(|p| p.on_grid && start.is_none_or(|s| p.stamp >= s)) {
            let Some(t) = interpolate_truth(truth, p.stamp) else { continue };
            let (sl, st) = sigma_along_across(&p.cov_xy, t.yaw_rad);
            b.t_s.push(p.stamp.as_secs_f64());
            b.sd_long_m.push(sl);
            b.sd_lat_m.push(st);
        }
        b
    }
}

/// Runs `draw(root)` on a PNG or SVG drawing area of `size` px for `path`, by its extension;
/// the picture is drawn into a temporary file beside `path` and renamed over it only when the
/// drawing succeeded (a failed plot leaves an earlier one untouched).
macro_rules! on_backend {
    ($path:expr, $size:expr, |$root:ident| $draw:expr) => {{
        let path: &Path = $path;
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        if !matches!(ext.as_deref(), Some("png") | Some("svg")) {
            bail!("{}: the plot file must end in .png or .svg", path.display());
        }
        let out = infraloc_io::atomic::AtomicFile::create_keeping_extension(path)?;
        let tmp = out.temp_path().to_path_buf();
        let drawn: Result<()> = match ext.as_deref() {
            Some("png") => {
                let $root = BitMapBackend::new(&tmp, $size).into_drawing_area();
                $draw
            }
            _ => {
                let $root = SVGBackend::new(&tmp, $size).into_drawing_area();
                $draw
            }
        };
        drawn
            .and_then(|()| Ok(out.commit()?))
            .with_context(|| format!("drawing {}", path.display()))
    }};
}

const COLORS: [RGBColor; 4] =
    [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44), RGBColor(148, 103, 189)];

/// Writes the error plot of `traces` (one column each: longitudinal on top, lateral below) to
/// `path` (`.png` or `.svg`), with the bound's ±2 sigma when given.
///
/// ```no_run
/// # use infraloc::plot::{ErrorTrace, error_plot};
/// # let trace = ErrorTrace::default();
/// error_plot(std::path::Path::new("errors.png"), "passive-40mph, seed 1", &[trace], None)?;
/// # Ok::<(), anyhow::Error>(())
/// ```
pub fn error_plot(
    path: &Path,
    title: &str,
    traces: &[ErrorTrace],
    bound: Option<&BoundTrace>,
) -> Result<()> {
    if traces.is_empty() || traces.iter().all(|t| t.t_s.is_empty()) {
        bail!("nothing to plot in {}: no estimate overlaps the truth", path.display());
    }
    register_font()?;
    let size = (560 * traces.len() as u32 + 40, 720);
    on_backend!(path, size, |root| draw(root, title, traces, bound))
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    traces: &[ErrorTrace],
    bound: Option<&BoundTrace>,
) -> Result<()> {
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{err}");
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(e)?;
    let panels = root.split_evenly((2, traces.len()));
    for (col, tr) in traces.iter().enumerate() {
        let color = COLORS[col % COLORS.len()];
        for (row, (err, sd)) in
            [(&tr.long_m, &tr.sd_long_m), (&tr.lat_m, &tr.sd_lat_m)].into_iter().enumerate()
        {
            let area = &panels[row * traces.len() + col];
            let axis = if row == 0 { "longitudinal" } else { "lateral" };
            let bsd = bound.map(|b| if row == 0 { &b.sd_long_m } else { &b.sd_lat_m });
            panel(
                area,
                &format!("{}: {axis} error", tr.label),
                &tr.t_s,
                err,
                sd,
                bound,
                bsd,
                color,
            )
            .map_err(e)?;
        }
    }
    root.present().map_err(e)?;
    Ok(())
}

/// The half-height of a panel: the largest |error|, or the 95th percentile of the 2 sigma
/// envelope when that is larger (so a wide envelope during acquisition does not flatten the
/// rest), at least 1 mm.
fn half_range(err: &[f64], sd: &[f64]) -> f64 {
    let max_err = err.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut two_sd: Vec<f64> = sd.iter().map(|s| 2.0 * s).filter(|v| v.is_finite()).collect();
    two_sd.sort_by(f64::total_cmp);
    let p95 = two_sd.get((two_sd.len() * 95) / 100).copied().unwrap_or(0.0);
    1.15 * max_err.max(p95).max(1e-3)
}

#[allow(clippy::too_many_arguments)]
fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    t: &[f64],
    err: &[f64],
    sd: &[f64],
    bound: Option<&BoundTrace>,
    bound_sd: Option<&Vec<f64>>,
    color: RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (t0, t1) = match (t.first(), t.last()) {
        (Some(a), Some(b)) if b > a => (*a, *b),
        (Some(a), _) => (*a, *a + 1.0),
        _ => (0.0, 1.0),
    };
    let h = half_range(err, sd);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(34)
        .y_label_area_size(58)
        .build_cartesian_2d(t0..t1, -h..h)?;
    draw_mesh(&mut chart, ("time (s)", "error (m)"), 12)?;
    let clip = |v: f64| v.clamp(-h, h);
    if let (Some(b), Some(bsd)) = (bound, bound_sd) {
        let grey = RGBColor(140, 140, 140);
        for sign in [1.0, -1.0] {
            let s = chart.draw_series(LineSeries::new(
                b.t_s.iter().zip(bsd).map(|(x, s)| (*x, clip(sign * 2.0 * s))),
                grey.stroke_width(2),
            ))?;
            if sign > 0.0 {
                s.label("±2σ bound (PCRB)").legend(legend_line(grey.stroke_width(2)));
            }
        }
    }
    for sign in [1.0, -1.0] {
        let s = chart.draw_series(DashedLineSeries::new(
            t.iter().zip(sd).map(|(x, s)| (*x, clip(sign * 2.0 * s))),
            6,
            4,
            color.mix(0.7).stroke_width(1),
        ))?;
        if sign > 0.0 {
            s.label("±2σ of the filter").legend(legend_line(color.mix(0.7).stroke_width(1)));
        }
    }
    chart
        .draw_series(LineSeries::new(t.iter().zip(err).map(|(x, v)| (*x, clip(*v))), &color))?
        .label("error")
        .legend(legend_line(color));
    draw_legend(&mut chart, 12, SeriesLabelPosition::UpperRight)
}

/// Draws the grid of `chart` with the axis descriptions `(x, y)`, labels of `font_px`.
fn draw_mesh<DB, X, Y, XT, YT>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    (x_desc, y_desc): (&str, &str),
    font_px: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend,
    X: Ranged<ValueType = XT> + ValueFormatter<XT>,
    Y: Ranged<ValueType = YT> + ValueFormatter<YT>,
{
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", font_px))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
}

/// A legend entry's sample: a short horizontal stroke in `style`.
fn legend_line(style: impl Into<ShapeStyle>) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    let style = style.into();
    move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style)
}

/// Draws the legend box of `chart` at `position`, labels of `font_px`.
fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    font_px: u32,
    position: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .label_font(("sans-serif", font_px))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .position(position)
        .draw()
}

/// One epoch of a Stanford diagram.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StanfordPoint {
    /// True horizontal error, m.
    pub error_m: f64,
    /// Protection level, m.
    pub hpl_m: f64,
    /// Whether the localizer called the estimate usable (`tracking`).
    pub tracking: bool,
}

/// The Stanford points of the scored samples that carry a protection level.
pub fn stanford_points(score: &Score) -> Vec<StanfordPoint> {
    score
        .samples
        .iter()
        .filter_map(|s| {
            let i = s.integrity?;
            let tracking = i.status == Status::Tracking;
            Some(StanfordPoint { error_m: s.error.horizontal_m, hpl_m: i.hpl_m, tracking })
        })
        .collect()
}

/// Writes the Stanford diagram of `points` to `path` (`.png` or `.svg`): true horizontal error
/// (x) against protection level (y), log-log, the diagonal (below it: misleading information,
/// shaded red), and the alarm limit `alarm_limit_m` (above it: unavailable, shaded grey). Epochs
/// not `tracking` are drawn grey; the legend counts each kind.
///
/// ```no_run
/// use infraloc::plot::{StanfordPoint, stanford_plot};
/// let p = vec![StanfordPoint { error_m: 0.02, hpl_m: 0.2, tracking: true }];
/// stanford_plot(std::path::Path::new("stanford.png"), "run", &p, 1.0)?;
/// # Ok::<(), anyhow::Error>(())
/// ```
pub fn stanford_plot(
    path: &Path,
    title: &str,
    points: &[StanfordPoint],
    alarm_limit_m: f64,
) -> Result<()> {
    let finite = |p: &&StanfordPoint| {
        p.error_m.is_finite() && p.hpl_m.is_finite() && p.error_m > 0.0 && p.hpl_m > 0.0
    };
    let pts: Vec<StanfordPoint> = points.iter().filter(finite).copied().collect();
    if pts.is_empty() {
        bail!("nothing to plot in {}: no epoch with a protection level", path.display());
    }
    if !(alarm_limit_m.is_finite() && alarm_limit_m > 0.0) {
        bail!("the alarm limit must be a positive number of metres, got {alarm_limit_m}");
    }
    register_font()?;
    on_backend!(path, (760, 720), |root| draw_stanford(root, title, &pts, alarm_limit_m))
}

fn draw_stanford<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    pts: &[StanfordPoint],
    al: f64,
) -> Result<()> {
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{err}");
    root.fill(&WHITE).map_err(e)?;
    let values = pts.iter().flat_map(|p| [p.error_m, p.hpl_m]).chain([al]);
    let (lo, hi) = values.fold((f64::INFINITY, 0.0f64), |(l, h), v| (l.min(v), h.max(v)));
    let (lo, hi) = (lo / 2.0, (hi * 2.0).max(lo * 100.0));
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d((lo..hi).log_scale(), (lo..hi).log_scale())
        .map_err(e)?;
    draw_mesh(&mut chart, ("true horizontal error (m)", "horizontal protection level (m)"), 13)
        .map_err(e)?;
    let red = RGBColor(214, 39, 40);
    let mi = pts.iter().filter(|p| p.tracking && p.error_m > p.hpl_m).count();
    let tracking = pts.iter().filter(|p| p.tracking).count();
    chart
        .draw_series([Polygon::new(vec![(lo, lo), (hi, lo), (hi, hi)], red.mix(0.12))])
        .map_err(e)?
        .label(format!("misleading: error > protection level ({mi} while tracking)"))
        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], red.mix(0.3).filled()));
    chart
        .draw_series([Rectangle::new([(lo, al), (hi, hi)], RGBColor(120, 120, 120).mix(0.1))])
        .map_err(e)?
        .label(format!("unavailable: protection level > alarm limit {al} m"))
        .legend(|(x, y)| {
            Rectangle::new([(x, y - 5), (x + 18, y + 5)], RGBColor(120, 120, 120).mix(0.3).filled())
        });
    chart.draw_series(LineSeries::new([(lo, lo), (hi, hi)], BLACK.stroke_width(1))).map_err(e)?;
    chart
        .draw_series(DashedLineSeries::new([(al, lo), (al, hi)], 6, 4, BLACK.stroke_width(1)))
        .map_err(e)?;
    let grey = RGBColor(150, 150, 150);
    let dot = |p: &StanfordPoint, c: RGBColor| Circle::new((p.error_m, p.hpl_m), 2, c.filled());
    chart
        .draw_series(pts.iter().filter(|p| !p.tracking).map(|p| dot(p, grey)))
        .map_err(e)?
        .label(format!("not tracking ({} epochs)", pts.len() - tracking))
        .legend(move |(x, y)| Circle::new((x + 9, y), 3, grey.filled()));
    chart
        .draw_series(pts.iter().filter(|p| p.tracking).map(|p| dot(p, COLORS[0])))
        .map_err(e)?
        .label(format!("tracking ({tracking} epochs)"))
        .legend(|(x, y)| Circle::new((x + 9, y), 3, COLORS[0].filled()));
    draw_legend(&mut chart, 12, SeriesLabelPosition::UpperLeft).map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

/// One named curve of a [`series_plot`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// `(x, y)` points in drawing order.
    pub points: Vec<(f64, f64)>,
}

/// Writes a plot of `series` (one colour each, a legend) to `path` (`.png` or `.svg`), with a
/// logarithmic y axis when `log_y` (then only points with y > 0 are drawn): for quantities that
/// span orders of magnitude, like the error of a localizer beside dead reckoning.
///
/// ```no_run
/// use infraloc::plot::{Series, series_plot};
/// let s = Series { label: "dead reckoning".into(), points: vec![(0.0, 0.1), (60.0, 50.0)] };
/// series_plot(std::path::Path::new("drift.png"), "drift", ("time (s)", "error (m)"), true, &[s])?;
/// # Ok::<(), anyhow::Error>(())
/// ```
pub fn series_plot(
    path: &Path,
    title: &str,
    axes: (&str, &str),
    log_y: bool,
    series: &[Series],
) -> Result<()> {
    let keep = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite() && (!log_y || p.1 > 0.0);
    let pts: Vec<(f64, f64)> =
        series.iter().flat_map(|s| s.points.iter().filter(keep)).copied().collect();
    if pts.is_empty() {
        bail!("nothing to plot in {}: no finite points", path.display());
    }
    register_font()?;
    let size = (1000, 560);
    on_backend!(path, size, |root| draw_series(root, title, axes, log_y, series, &pts))
}

fn draw_series<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    (x_desc, y_desc): (&str, &str),
    log_y: bool,
    series: &[Series],
    pts: &[(f64, f64)],
) -> Result<()> {
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{err}");
    root.fill(&WHITE).map_err(e)?;
    let fold = |f: fn(f64, f64) -> f64, init: f64, by: fn(&(f64, f64)) -> f64| {
        pts.iter().map(by).fold(init, f)
    };
    let (x0, x1) =
        (fold(f64::min, f64::INFINITY, |p| p.0), fold(f64::max, f64::NEG_INFINITY, |p| p.0));
    let (y0, y1) =
        (fold(f64::min, f64::INFINITY, |p| p.1), fold(f64::max, f64::NEG_INFINITY, |p| p.1));
    let x1 = if x1 > x0 { x1 } else { x0 + 1.0 };
    let mut builder = ChartBuilder::on(&root);
    builder
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64);
    let keep = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite() && (!log_y || p.1 > 0.0);
    macro_rules! body {
        ($chart:expr) => {{
            let mut chart = $chart;
            draw_mesh(&mut chart, (x_desc, y_desc), 13).map_err(e)?;
            for (i, s) in series.iter().enumerate() {
                let color = COLORS[i % COLORS.len()];
                chart
                    .draw_series(LineSeries::new(
                        s.points.iter().filter(keep).copied(),
                        color.stroke_width(2),
                    ))
                    .map_err(e)?
                    .label(s.label.as_str())
                    .legend(legend_line(color.stroke_width(2)));
            }
            draw_legend(&mut chart, 13, SeriesLabelPosition::UpperLeft).map_err(e)?;
        }};
    }
    if log_y {
        let (lo, hi) = (y0 / 1.5, (y1 * 1.5).max(y0 * 10.0));
        body!(builder.build_cartesian_2d(x0..x1, (lo..hi).log_scale()).map_err(e)?);
    } else {
        let pad = 0.05 * (y1 - y0).max(1e-9);
        body!(builder.build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad)).map_err(e)?);
    }
    root.present().map_err(e)?;
    Ok(())
}

/// How a [`Layer`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// A solid line through the points in order.
    Line,
    /// A dashed line (a band edge, a reference).
    Dashed,
    /// A small filled circle per point (measurements, events).
    Dots,
}

/// One labelled set of points of a [`layer_plot`].
#[derive(Debug, Clone, PartialEq)]
pub struct Layer {
    /// Legend label (empty: no legend entry).
    pub label: String,
    /// `(x, y)` points in drawing order (non-finite ones are skipped).
    pub points: Vec<(f64, f64)>,
    /// How they are drawn.
    pub mark: Mark,
    /// Its colour, an index into the palette.
    pub color: usize,
}

impl Layer {
    /// A layer of `points` drawn as `mark` in palette colour `color`.
    pub fn new(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        mark: Mark,
        color: usize,
    ) -> Self {
        Layer { label: label.into(), points, mark, color }
    }
}

/// The palette of [`layer_plot`] and [`bar_plot`]: the four series colours, then grey.
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
    RGBColor(150, 150, 150),
];

/// Palette index of grey (the truth, references).
pub const GREY: usize = 7;

/// Writes the `layers` (lines, dashed lines, dots) on one pair of linear axes to `path`
/// (`.png` or `.svg`); with `equal_axes` one metre is as long on both axes (a map).
///
/// ```no_run
/// use infraloc::plot::{Layer, Mark, layer_plot};
/// let l = Layer::new("truth", vec![(0.0, 0.0), (10.0, 1.0)], Mark::Line, 0);
/// layer_plot(std::path::Path::new("map.png"), "map", ("east (m)", "north (m)"), &[l], true)?;
/// # Ok::<(), anyhow::Error>(())
/// ```
pub fn layer_plot(
    path: &Path,
    title: &str,
    axes: (&str, &str),
    layers: &[Layer],
    equal_axes: bool,
) -> Result<()> {
    let pts: Vec<(f64, f64)> = layers
        .iter()
        .flat_map(|l| l.points.iter().filter(|p| p.0.is_finite() && p.1.is_finite()))
        .copied()
        .collect();
    if pts.is_empty() {
        bail!("nothing to plot in {}: no finite points", path.display());
    }
    let span = |by: fn(&(f64, f64)) -> f64| {
        let (lo, hi) = pts
            .iter()
            .map(by)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
        let pad = 0.05 * (hi - lo).max(1e-6);
        (lo - pad, hi + pad)
    };
    let (mut x, mut y) = (span(|p| p.0), span(|p| p.1));
    let size = (1000u32, 560u32);
    if equal_axes {
        // Widen the narrower range so a metre has the same length on screen (plot area about
        // the image less its label margins).
        let (w, h) = (f64::from(size.0 - 90), f64::from(size.1 - 90));
        let per_px = ((x.1 - x.0) / w).max((y.1 - y.0) / h);
        let (cx, cy) = (0.5 * (x.0 + x.1), 0.5 * (y.0 + y.1));
        x = (cx - 0.5 * per_px * w, cx + 0.5 * per_px * w);
        y = (cy - 0.5 * per_px * h, cy + 0.5 * per_px * h);
    }
    register_font()?;
    on_backend!(path, size, |root| draw_layers(root, title, axes, layers, x, y))
}

fn draw_layers<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    axes: (&str, &str),
    layers: &[Layer],
    x: (f64, f64),
    y: (f64, f64),
) -> Result<()> {
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{err}");
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)
        .map_err(e)?;
    draw_mesh(&mut chart, axes, 13).map_err(e)?;
    let finite = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
    for l in layers {
        let color = PALETTE[l.color % PALETTE.len()];
        let pts = l.points.iter().filter(finite).copied();
        let drawn = match l.mark {
            Mark::Line => chart.draw_series(LineSeries::new(pts, color.stroke_width(2))),
            Mark::Dashed => chart.draw_series(DashedLineSeries::new(pts, 6, 4, color.into())),
            Mark::Dots => chart.draw_series(pts.map(|p| Circle::new(p, 2, color.filled()))),
        }
        .map_err(e)?;
        if !l.label.is_empty() {
            match l.mark {
                Mark::Dots => {
                    drawn
                        .label(l.label.as_str())
                        .legend(move |(x, y)| Circle::new((x + 9, y), 3, color.filled()));
                }
                _ => {
                    drawn.label(l.label.as_str()).legend(legend_line(color.stroke_width(2)));
                }
            }
        }
    }
    draw_legend(&mut chart, 12, SeriesLabelPosition::UpperRight).map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

/// Writes a grouped bar chart to `path` (`.png` or `.svg`): one group per entry of `groups`,
/// one bar per `(label, values)` of `bars` in each (`values[i]` for `groups[i]`; a non-finite
/// value leaves its bar out), with a dashed horizontal reference line when given.
///
/// ```no_run
/// use infraloc::plot::bar_plot;
/// let groups = vec!["10 mph".to_string(), "20 mph".to_string()];
/// let bars = vec![("infraloc".to_string(), vec![1.2, 1.4])];
/// bar_plot(std::path::Path::new("ratio.png"), "RMSE / bound", "ratio", &groups, &bars, Some(1.0))?;
/// # Ok::<(), anyhow::Error>(())
/// ```
pub fn bar_plot(
    path: &Path,
    title: &str,
    y_desc: &str,
    groups: &[String],
    bars: &[(String, Vec<f64>)],
    reference: Option<f64>,
) -> Result<()> {
    let top = bars
        .iter()
        .flat_map(|(_, v)| v.iter().copied())
        .chain(reference)
        .filter(|v| v.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    if groups.is_empty() || !top.is_finite() {
        bail!("nothing to plot in {}: no finite bar", path.display());
    }
    register_font()?;
    on_backend!(path, (1000, 560), |root| {
        draw_bars(root, title, y_desc, groups, bars, reference, top.max(0.0) * 1.15 + 1e-9)
    })
}

fn draw_bars<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    y_desc: &str,
    groups: &[String],
    bars: &[(String, Vec<f64>)],
    reference: Option<f64>,
    top: f64,
) -> Result<()> {
    let e = |err: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{err}");
    root.fill(&WHITE).map_err(e)?;
    let n = groups.len() as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(-0.5..n - 0.5, 0.0..top)
        .map_err(e)?;
    let label = |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-6 && i >= 0.0 {
            groups.get(i as usize).cloned().unwrap_or_default()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(groups.len() * 2 + 1)
        .x_label_formatter(&label)
        .y_desc(y_desc)
        .label_style(("sans-serif", 13))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e)?;
    let width = 0.8 / bars.len().max(1) as f64;
    for (b, (name, values)) in bars.iter().enumerate() {
        let color = PALETTE[b % PALETTE.len()];
        let x0 = |g: usize| g as f64 - 0.4 + b as f64 * width;
        chart
            .draw_series(values.iter().enumerate().filter(|(_, v)| v.is_finite()).map(|(g, v)| {
                Rectangle::new([(x0(g), 0.0), (x0(g) + 0.9 * width, v.max(0.0))], color.filled())
            }))
            .map_err(e)?
            .label(name.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 18, y + 5)], color.filled()));
    }
    if let Some(r) = reference {
        chart
            .draw_series(DashedLineSeries::new([(-0.5, r), (n - 0.5, r)], 6, 4, BLACK.into()))
            .map_err(e)?
            .label(format!("reference {r}"))
            .legend(legend_line(BLACK.stroke_width(1)));
    }
    draw_legend(&mut chart, 12, SeriesLabelPosition::UpperRight).map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_plot_draws_log_and_linear_axes() {
        let dir = tempfile::tempdir().unwrap();
        let s = [
            Series {
                label: "a".into(),
                points: (1..50).map(|k| (k as f64, 0.01 * k as f64)).collect(),
            },
            Series { label: "b".into(), points: vec![(0.0, 0.0), (10.0, 40.0), (20.0, f64::NAN)] },
        ];
        for (name, log) in [("log.png", true), ("lin.svg", false)] {
            let p = dir.path().join(name);
            series_plot(&p, "t", ("x", "y"), log, &s).unwrap();
            assert!(std::fs::metadata(&p).unwrap().len() > 1000);
        }
        let none = [Series { label: "z".into(), points: vec![(0.0, 0.0)] }];
        assert!(series_plot(&dir.path().join("z.png"), "t", ("x", "y"), true, &none).is_err());
    }

    #[test]
    fn layer_and_bar_plots_draw_and_refuse_empty_input() {
        let dir = tempfile::tempdir().unwrap();
        let line: Vec<(f64, f64)> = (0..50).map(|k| (k as f64, (k as f64 * 0.1).sin())).collect();
        let layers = [
            Layer::new("truth", line.clone(), Mark::Line, GREY),
            Layer::new("band", vec![(0.0, 0.5), (49.0, 0.5)], Mark::Dashed, 1),
            Layer::new("detections", line.iter().step_by(5).copied().collect(), Mark::Dots, 2),
        ];
        for (name, equal) in [("l.png", true), ("l.svg", false)] {
            let p = dir.path().join(name);
            layer_plot(&p, "t", ("x", "y"), &layers, equal).unwrap();
            assert!(std::fs::metadata(&p).unwrap().len() > 1000);
        }
        let empty = [Layer::new("z", vec![(f64::NAN, 0.0)], Mark::Dots, 0)];
        assert!(layer_plot(&dir.path().join("z.png"), "t", ("x", "y"), &empty, false).is_err());
        let groups = vec!["a".to_string(), "b".to_string()];
        let bars =
            vec![("m1".to_string(), vec![1.0, f64::NAN]), ("m2".to_string(), vec![2.0, 0.5])];
        let svg = dir.path().join("b.svg");
        bar_plot(&svg, "t", "y", &groups, &bars, Some(1.0)).unwrap();
        assert!(std::fs::read_to_string(&svg).unwrap().contains("m2"));
        let none = vec![("m".to_string(), vec![f64::NAN])];
        assert!(bar_plot(&svg, "t", "y", &groups, &none, None).is_err());
    }

    fn trace(label: &str, n: usize) -> ErrorTrace {
        let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
        ErrorTrace {
            label: label.into(),
            long_m: t.iter().map(|x| 0.02 * x.sin()).collect(),
            lat_m: t.iter().map(|x| 0.01 * x.cos()).collect(),
            sd_long_m: vec![0.015; n],
            sd_lat_m: vec![0.008; n],
            t_s: t,
        }
    }

    #[test]
    fn writes_png_and_svg_and_refuses_other_extensions() {
        let dir = tempfile::tempdir().unwrap();
        let b = BoundTrace {
            t_s: (0..50).map(|k| k as f64 * 0.1).collect(),
            sd_long_m: vec![0.01; 50],
            sd_lat_m: vec![0.007; 50],
        };
        let traces = [trace("thesis", 50), trace("infraloc", 50)];
        let png = dir.path().join("e.png");
        error_plot(&png, "test", &traces, Some(&b)).unwrap();
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let svg = dir.path().join("e.svg");
        error_plot(&svg, "test", &traces[1..], None).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("<svg") && text.contains("lateral error"));
        let err = error_plot(&dir.path().join("e.jpg"), "t", &traces, None).unwrap_err();
        assert!(err.to_string().contains(".png or .svg"), "{err}");
        let err = error_plot(&png, "t", &[ErrorTrace::default()], None).unwrap_err();
        assert!(err.to_string().contains("nothing to plot"), "{err}");
    }

    #[test]
    fn a_stanford_diagram_is_drawn_and_an_empty_one_refused() {
        let dir = tempfile::tempdir().unwrap();
        let pts: Vec<StanfordPoint> = (1..200)
            .map(|k| StanfordPoint {
                error_m: 0.001 * k as f64,
                hpl_m: 0.05 + 0.002 * k as f64,
                tracking: k % 7 != 0,
            })
            .chain([StanfordPoint { error_m: 0.5, hpl_m: 0.1, tracking: true }])
            .collect();
        let svg = dir.path().join("s.svg");
        stanford_plot(&svg, "t", &pts, 0.3).unwrap();
        let text = std::fs::read_to_string(&svg).unwrap();
        assert!(text.contains("misleading") && text.contains("(1 while tracking)"), "legend");
        assert!(text.contains("tracking (172 epochs)"), "count");
        let png = dir.path().join("s.png");
        stanford_plot(&png, "t", &pts, 0.3).unwrap();
        assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
        let none = [StanfordPoint { error_m: 0.0, hpl_m: f64::NAN, tracking: true }];
        assert!(stanford_plot(&png, "t", &none, 0.3).is_err());
        assert!(stanford_plot(&png, "t", &pts, -1.0).is_err());
    }

    #[test]
    fn the_range_ignores_a_wide_acquisition_envelope() {
        let mut sd = vec![0.01; 100];
        sd[0] = 3.0; // the prior
        let h = half_range(&[0.005, -0.012], &sd);
        assert!(h < 0.05, "{h}");
    }
}
