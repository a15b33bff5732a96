//! Figures, drawn with `plotters` (SVG or PNG by the file's extension): the paper's Figure 3
//! (time to detection against ε, mean ± one standard deviation, log scale) and one figure per
//! replayed run (each active detector's statistic over its threshold, the wheels' ε̂ with their
//! intervals against the margin, the robot's speed; the injected onset and each detection
//! marked).

use crate::replay_case::ReplayResult;
use faultmon_config::Config;
use faultmon_core::params::DetectorKind;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Why a figure could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The file's extension is neither `.svg` nor `.png`.
    #[error("{}: a figure is written as .svg or .png", .0.display())]
    Format(PathBuf),
    /// Drawing or writing failed.
    #[error("{}: cannot draw the figure: {source}", .path.display())]
    Draw {
        /// The file.
        path: PathBuf,
        /// plotters' error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

use plotters::coord::types::RangedCoordf64;

type Drawn = Result<(), Box<dyn std::error::Error + Send + Sync>>;

/// The two formats a figure is written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `.svg`.
    Svg,
    /// `.png`.
    Png,
}

/// The format `path`'s extension names (checked before any work is done).
pub fn format_of(path: &Path) -> Result<Format, PlotError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("svg") => Ok(Format::Svg),
        Some("png") => Ok(Format::Png),
        _ => Err(PlotError::Format(path.to_path_buf())),
    }
}

/// Size of Figure 3 (pixels).
pub const FIGURE3_SIZE: (u32, u32) = (800, 480);
/// Size of a replay figure (pixels).
pub const REPLAY_SIZE: (u32, u32) = (1000, 900);

/// Draws with the backend the extension of `path` names.
fn render(
    path: &Path,
    size: (u32, u32),
    draw_svg: impl FnOnce(DrawingArea<SVGBackend<'_>, Shift>) -> Drawn,
    draw_png: impl FnOnce(DrawingArea<BitMapBackend<'_>, Shift>) -> Drawn,
) -> Result<(), PlotError> {
    format_of(path)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| PlotError::Draw {
            path: path.to_path_buf(),
            source: Box::new(e),
        })?;
    }
    let r = match format_of(path)? {
        Format::Svg => draw_svg(SVGBackend::new(path, size).into_drawing_area()),
        Format::Png => draw_png(BitMapBackend::new(path, size).into_drawing_area()),
    };
    r.map_err(|source| PlotError::Draw {
        path: path.to_path_buf(),
        source,
    })
}

/// One series of Figure 3: name, colour, points `(ε, mean delay s, standard deviation s)`.
pub struct DelaySeries {
    /// Legend.
    pub name: String,
    /// Colour.
    pub color: RGBColor,
    /// `(ε, mean, sd)`; a non-finite mean (never detected) is left out.
    pub points: Vec<(f64, f64, f64)>,
}

/// Figure 3: mean time to detection (± one standard deviation) against ε, one series per
/// detector set, log time axis.
pub fn figure3(path: &Path, title: &str, series: &[DelaySeries]) -> Result<(), PlotError> {
    render(
        path,
        FIGURE3_SIZE,
        |a| draw_figure3(a, title, series),
        |a| draw_figure3(a, title, series),
    )
}

fn draw_figure3<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    series: &[DelaySeries],
) -> Drawn
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let pts = series.iter().flat_map(|s| s.points.iter());
    let (mut xmin, mut xmax, mut ymax) = (f64::INFINITY, f64::NEG_INFINITY, 1.0f64);
    for &(x, m, sd) in pts {
        xmin = xmin.min(x);
        xmax = xmax.max(x);
        if (m + sd).is_finite() {
            ymax = ymax.max(m + sd);
        }
    }
    if !xmin.is_finite() {
        (xmin, xmax) = (-0.5, 0.0);
    }
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(
            (xmin - 0.03)..(xmax + 0.03),
            (0.05f64..ymax * 2.0).log_scale(),
        )?;
    chart
        .configure_mesh()
        .x_desc("fractional encoder error ε (one wheel)")
        .y_desc("time to detection (s), log scale")
        .draw()?;
    let n = series.len().max(1) as f64;
    for (k, s) in series.iter().enumerate() {
        // Side by side, so that the bars of the two sets do not hide each other.
        let dx = (k as f64 - (n - 1.0) / 2.0) * 0.006;
        let color = s.color;
        let ok: Vec<_> = s
            .points
            .iter()
            .filter(|p| p.1.is_finite() && p.1 > 0.0)
            .map(|&(x, m, sd)| (x + dx, m, sd))
            .collect();
        chart
            .draw_series(ok.iter().map(|&(x, m, sd)| {
                ErrorBar::new_vertical(x, (m - sd).max(0.05), m, m + sd, color.filled(), 8)
            }))?
            .label(s.name.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}

/// One wheel's estimate at a time.
#[derive(Clone, Copy)]
struct WheelPoint {
    t: f64,
    eps: f64,
    low: f64,
    high: f64,
}

/// What one replayed run shows, as series over time (seconds from the start).
struct RunSeries {
    /// Per active detector: its name and `(t, statistic / threshold)`.
    detectors: Vec<(&'static str, Vec<(f64, f64)>)>,
    /// Per wheel: name, its estimates where evaluated.
    wheels: Vec<(String, Vec<WheelPoint>)>,
    /// `(t, speed m/s)` from the localization.
    speed: Vec<(f64, f64)>,
    /// Times the monitor turned to fault.
    detections: Vec<f64>,
}

/// Each detector's statistic over its threshold, 1 at the alarm: the CUSUM's max(S⁺, S⁻)/h, the
/// P tests' log P / log p_thresh, the wheel test's z excess over its z, the sequential wheel
/// test's log-likelihood ratio over its threshold (worst dimension or wheel).
fn run_series(cfg: &Config, r: &ReplayResult) -> RunSeries {
    let d = &cfg.detectors;
    let t0 = r.span_ns.0;
    let secs = |t: u64| t.saturating_sub(t0) as f64 * 1e-9;
    let n = cfg.kinematics.wheel_count();
    let mut out = RunSeries {
        detectors: DetectorKind::ALL
            .iter()
            .filter(|k| d.is_active(**k))
            .map(|k| (k.name(), Vec::new()))
            .collect(),
        wheels: cfg
            .kinematics
            .names()
            .iter()
            .map(|name| (name.clone(), Vec::new()))
            .collect(),
        speed: Vec::new(),
        detections: Vec::new(),
    };
    let log_ratio = |p: f64, thr: f64| {
        if p > 0.0 {
            p.ln() / thr.ln()
        } else {
            f64::INFINITY
        }
    };
    let mut was_fault = false;
    for v in &r.verdicts {
        let t = secs(v.observation.t1_ns);
        for (name, pts) in &mut out.detectors {
            let ratio = (0..3)
                .map(|k| match *name {
                    "paper" => log_ratio(v.paper[k].p, d.p_thresh[k]),
                    "window" => log_ratio(v.window[k].p, d.window_p_thresh[k]),
                    "cusum" => v.cusum[k].upper.max(v.cusum[k].lower) / d.cusum_threshold[k],
                    _ => f64::NEG_INFINITY,
                })
                .chain(
                    (*name == "wheel")
                        .then(|| {
                            v.wheels[..n]
                                .iter()
                                .filter(|w| w.evaluated)
                                .map(|w| w.z_excess / d.wheel_z)
                        })
                        .into_iter()
                        .flatten(),
                )
                .chain(
                    (*name == "wheel-seq")
                        .then(|| v.wheels[..n].iter().map(|w| w.seq / d.wheel_seq_threshold))
                        .into_iter()
                        .flatten(),
                )
                .fold(f64::NEG_INFINITY, f64::max);
            if ratio.is_finite() {
                pts.push((t, ratio));
            } else if ratio > 0.0 {
                pts.push((t, f64::MAX));
            }
        }
        for (i, (_, pts)) in out.wheels.iter_mut().enumerate() {
            let w = &v.wheels[i];
            if w.evaluated && w.scale_error.is_finite() {
                pts.push(WheelPoint {
                    t,
                    eps: w.scale_error,
                    low: w.ci_low,
                    high: w.ci_high,
                });
            }
        }
        let o = &v.observation;
        let dt = o.t1_ns.saturating_sub(o.t0_ns) as f64 * 1e-9;
        if dt > 0.0 {
            out.speed
                .push((t, o.localization.x.hypot(o.localization.y) / dt));
        }
        if v.fault && !was_fault {
            out.detections.push(t);
        }
        was_fault = v.fault;
    }
    out
}

/// One replayed run: `title`, the injected onset (ns, when there is one).
pub fn replay_figure(
    path: &Path,
    title: &str,
    cfg: &Config,
    r: &ReplayResult,
    onset_ns: Option<u64>,
) -> Result<(), PlotError> {
    let s = run_series(cfg, r);
    let onset = onset_ns.map(|t| t.saturating_sub(r.span_ns.0) as f64 * 1e-9);
    let margin = cfg.detectors.wheel_margin;
    render(
        path,
        REPLAY_SIZE,
        |a| draw_run(a, title, &s, onset, margin),
        |a| draw_run(a, title, &s, onset, margin),
    )
}

/// One panel's chart over time, `y` its value range and `y_desc` its axis.
fn time_chart<'a, DB: DrawingBackend>(
    panel: &'a DrawingArea<DB, Shift>,
    tmax: f64,
    (ylo, yhi): (f64, f64),
    y_desc: &str,
) -> Result<
    ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    Box<dyn std::error::Error + Send + Sync>,
>
where
    DB::ErrorType: 'static,
{
    let mut c = ChartBuilder::on(panel)
        .margin(8)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..tmax, ylo..yhi)?;
    c.configure_mesh()
        .y_desc(y_desc)
        .x_desc("time (s)")
        .draw()?;
    Ok(c)
}

/// A panel's legend, upper left.
fn legend<'a, DB: DrawingBackend + 'a>(
    c: &mut ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
) -> Drawn
where
    DB::ErrorType: 'static,
{
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// Vertical markers: the onset (black, dashed look by width) and each detection (red).
fn markers<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    onset: Option<f64>,
    detections: &[f64],
    (ylo, yhi): (f64, f64),
    legend: bool,
) -> Drawn
where
    DB::ErrorType: 'static,
{
    if let Some(t) = onset {
        let s = chart.draw_series(std::iter::once(PathElement::new(
            vec![(t, ylo), (t, yhi)],
            BLACK.stroke_width(2),
        )))?;
        if legend {
            s.label("injected onset").legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 14, y)], BLACK.stroke_width(2))
            });
        }
    }
    // At most 50 detections are marked (a real-data replay without latching may fault often).
    let s = chart.draw_series(
        detections
            .iter()
            .take(50)
            .map(|&t| PathElement::new(vec![(t, ylo), (t, yhi)], RED.stroke_width(1))),
    )?;
    if legend && !detections.is_empty() {
        s.label("detection")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], RED.stroke_width(1)));
    }
    Ok(())
}

fn draw_run<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    s: &RunSeries,
    onset: Option<f64>,
    margin: f64,
) -> Drawn
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 20))?;
    let panels = root.split_evenly((3, 1));
    let tmax = s
        .speed
        .last()
        .map(|p| p.0)
        .into_iter()
        .chain(s.detectors.iter().filter_map(|d| d.1.last().map(|p| p.0)))
        .fold(1.0f64, f64::max);
    draw_detectors(&panels[0], s, tmax, onset)?;
    draw_wheels(&panels[1], s, tmax, onset, margin)?;
    draw_speed(&panels[2], s, tmax, onset)?;
    root.present()?;
    Ok(())
}

/// The run's first panel: the detectors against their thresholds.
fn draw_detectors<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    s: &RunSeries,
    tmax: f64,
    onset: Option<f64>,
) -> Drawn
where
    DB::ErrorType: 'static,
{
    let top = s
        .detectors
        .iter()
        .flat_map(|d| d.1.iter().map(|p| p.1))
        .filter(|v| v.is_finite() && *v < 1e300)
        .fold(1.5f64, f64::max)
        .min(5.0);
    let mut c = time_chart(panel, tmax, (-1.0, top * 1.05), "statistic / threshold")?;
    for (k, (name, pts)) in s.detectors.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        c.draw_series(LineSeries::new(
            pts.iter().map(|&(t, v)| (t, v.clamp(-1.0, top * 1.05))),
            color.stroke_width(2),
        ))?
        .label(*name)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], color.stroke_width(2)));
    }
    c.draw_series(std::iter::once(PathElement::new(
        vec![(0.0, 1.0), (tmax, 1.0)],
        BLACK.mix(0.6).stroke_width(1),
    )))?
    .label("alarm (1)")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], BLACK.mix(0.6)));
    markers(&mut c, onset, &s.detections, (-1.0, top * 1.05), true)?;
    legend(&mut c)?;

    Ok(())
}

/// The second panel: the wheels' ε̂ with their 95 % intervals, against ±margin.
fn draw_wheels<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    s: &RunSeries,
    tmax: f64,
    onset: Option<f64>,
    margin: f64,
) -> Drawn
where
    DB::ErrorType: 'static,
{
    let range = s
        .wheels
        .iter()
        .flat_map(|w| w.1.iter().map(|p| p.eps.abs()))
        .filter(|v| v.is_finite())
        .fold(3.0 * margin, f64::max)
        .min(0.6);
    let mut c = time_chart(
        panel,
        tmax,
        (-range * 1.1, range * 1.1),
        "wheel ε̂ (95 % interval)",
    )?;
    let clip = |v: f64| v.clamp(-range * 1.1, range * 1.1);
    for (k, (name, pts)) in s.wheels.iter().enumerate() {
        let color = Palette99::pick(k + 4).to_rgba();
        // The interval's ends, thin and light; ε̂ bold between them.
        for end in [|p: &WheelPoint| p.low, |p: &WheelPoint| p.high] {
            c.draw_series(LineSeries::new(
                pts.iter().map(|p| (p.t, clip(end(p)))),
                color.mix(0.35).stroke_width(1),
            ))?;
        }
        c.draw_series(LineSeries::new(
            pts.iter().map(|p| (p.t, clip(p.eps))),
            color.stroke_width(2),
        ))?
        .label(name.as_str())
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], color.stroke_width(2)));
    }
    for m in [-margin, margin] {
        c.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, m), (tmax, m)],
            BLACK.mix(0.6).stroke_width(1),
        )))?;
    }
    markers(
        &mut c,
        onset,
        &s.detections,
        (-range * 1.1, range * 1.1),
        false,
    )?;
    legend(&mut c)?;

    Ok(())
}

/// The third panel: the robot's speed (from the localization).
fn draw_speed<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    s: &RunSeries,
    tmax: f64,
    onset: Option<f64>,
) -> Drawn
where
    DB::ErrorType: 'static,
{
    let vmax = s
        .speed
        .iter()
        .map(|p| p.1)
        .filter(|v| v.is_finite())
        .fold(0.1f64, f64::max)
        .min(10.0);
    let mut c = time_chart(panel, tmax, (0.0, vmax * 1.1), "speed (m/s)")?;
    c.draw_series(LineSeries::new(
        s.speed.iter().map(|&(t, v)| (t, v.min(vmax * 1.1))),
        BLUE.stroke_width(1),
    ))?;
    markers(&mut c, onset, &s.detections, (0.0, vmax * 1.1), false)?;
    Ok(())
}
