//! The dashboard's drawing: one ratatui frame from a [`Dashboard`] at a given time. Fits 80×24
//! (the wheel and transition lists use what height there is).

use super::model::{Dashboard, Prompt};
use faultmon_contract::{cause, counter, state, SafetyState, Status, Telemetry};
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Paragraph};
use ratatui::Frame;

/// The filled and empty cells of a bar.
pub const BAR_FULL: char = '█';
/// See [`BAR_FULL`].
pub const BAR_EMPTY: char = '·';
/// Width of the statistic bars (cells).
pub const BAR_WIDTH: usize = 16;
/// Width of the wheel gauges (cells).
pub const GAUGE_WIDTH: usize = 29;

/// `ratio` (statistic / threshold) as a bar of `width` cells, full at 1.
pub fn bar(ratio: f64, width: usize) -> String {
    let r = if ratio.is_finite() {
        ratio.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let full = (r * width as f64).round() as usize;
    let mut s = String::with_capacity(width * 3);
    s.extend(std::iter::repeat_n(BAR_FULL, full));
    s.extend(std::iter::repeat_n(BAR_EMPTY, width - full));
    s
}

fn level(ratio: f64) -> Color {
    if !ratio.is_finite() || ratio >= 1.0 {
        Color::Red
    } else if ratio >= 0.5 {
        Color::Yellow
    } else {
        Color::Green
    }
}

/// A wheel's ε̂ and its interval on an axis ±`range` wide: `│` at ±margin, `┼` at 0, `═` over
/// the interval, `●` at ε̂ (`<` / `>` when beyond the axis).
pub fn wheel_gauge(eps: f64, low: f64, high: f64, margin: f64, width: usize) -> String {
    let range = (3.0 * margin).max(0.05);
    let cell = |v: f64| -> Option<usize> {
        if !v.is_finite() {
            return None;
        }
        let x = ((v + range) / (2.0 * range) * (width - 1) as f64).round();
        Some(x.clamp(0.0, (width - 1) as f64) as usize)
    };
    let mut cells = vec!['─'; width];
    if let (Some(a), Some(b)) = (cell(low), cell(high)) {
        for c in cells.iter_mut().take(b + 1).skip(a) {
            *c = '═';
        }
    }
    for m in [-margin, margin] {
        if let Some(i) = cell(m) {
            cells[i] = '│';
        }
    }
    if let Some(i) = cell(0.0) {
        if cells[i] == '─' {
            cells[i] = '┼';
        }
    }
    if let Some(i) = cell(eps) {
        cells[i] = if eps < -range {
            '<'
        } else if eps > range {
            '>'
        } else {
            '●'
        };
    }
    cells.into_iter().collect()
}

fn ms(ns: u64) -> String {
    let v = ns as f64 * 1e-6;
    if v < 10.0 {
        format!("{v:.1} ms")
    } else {
        format!("{v:.0} ms")
    }
}

fn us(ns: u64) -> String {
    if ns >= 10_000_000 {
        ms(ns)
    } else {
        format!("{:.0} µs", ns as f64 * 1e-3)
    }
}

fn state_color(s: u32) -> Color {
    match s {
        state::OK => Color::Green,
        state::FAULT => Color::Red,
        _ => Color::Yellow,
    }
}

/// The state block: the state big and coloured, its age, the cause, the isolated wheel.
fn state_lines(d: &Dashboard, now: u64) -> Vec<Line<'static>> {
    let mut lines = Vec::new();
    let status = d.status.as_ref().map(|(s, _)| s);
    match (d.safety, d.live) {
        (Some(s), true) => {
            lines.push(Line::from(vec![
                Span::styled(
                    format!("  {}  ", state::name(s.state)),
                    Style::new()
                        .fg(Color::Black)
                        .bg(state_color(s.state))
                        .add_modifier(Modifier::BOLD),
                ),
                Span::raw(format!(
                    "  age {} · seq {} · min P {:.2e}",
                    ms(now.saturating_sub(s.stamp_ns)),
                    s.seq,
                    s.min_probability
                )),
            ]));
            lines.push(Line::from(format!("cause: {}", cause_words(&s))));
        }
        (newest, _) => {
            lines.push(Line::from(vec![
                Span::styled(
                    "  NO MONITOR  ",
                    Style::new()
                        .fg(Color::White)
                        .bg(Color::Red)
                        .add_modifier(Modifier::BOLD),
                ),
                Span::raw(match newest {
                    Some(s) => format!(
                        "  no believable safety state for {} (motion not allowed)",
                        ms(now.saturating_sub(s.stamp_ns))
                    ),
                    None => "  no safety state received (motion not allowed)".to_string(),
                }),
            ]));
            lines.push(Line::from(format!(
                "timeout {}: a state older, from the future or from a new publisher is no news",
                ms(d.timeout_ns)
            )));
        }
    }
    let stale = if d.status_stale(now) {
        match d.status_age_ns(now) {
            Some(a) => format!("no daemon / status stale for {}", ms(a)),
            None => "no daemon / no status received".to_string(),
        }
    } else {
        String::new()
    };
    let wheel = status
        .filter(|s| s.isolated_wheel >= 0)
        .map(|s| {
            let i = s.isolated_wheel as usize;
            let name = d.wheel_names.get(i).map_or("?", String::as_str);
            let (lo, hi) = d.telemetry.map_or((f64::NAN, f64::NAN), |t| {
                (
                    t.wheel_ci_low.get(i).copied().unwrap_or(f64::NAN),
                    t.wheel_ci_high.get(i).copied().unwrap_or(f64::NAN),
                )
            });
            format!(
                "isolated wheel: {name} ε̂ {:+.3} [{lo:+.3}, {hi:+.3}]",
                s.wheel_scale_error.get(i).copied().unwrap_or(f64::NAN)
            )
        })
        .unwrap_or_else(|| "no wheel isolated".to_string());
    lines.push(Line::from(if stale.is_empty() {
        Span::raw(wheel)
    } else {
        Span::styled(
            stale,
            Style::new().fg(Color::Red).add_modifier(Modifier::BOLD),
        )
    }));
    lines
}

/// The cause in words.
fn cause_words(s: &SafetyState) -> String {
    let c = s.cause & !cause::RESET_ACK;
    if c == 0 {
        return if s.state == state::OK {
            "none: fresh evidence says the motion adds up".to_string()
        } else {
            "none".to_string()
        };
    }
    cause::names(c, ", ")
}

/// Per dimension: the CUSUM bar against its threshold, the window's and the paper's P, the
/// mean against the band.
fn detector_lines(status: Option<&Status>, tel: Option<&Telemetry>) -> Vec<Line<'static>> {
    let mut lines = vec![Line::from(format!(
        "     {:<w$}  CUSUM/h  P window  P paper  mean vs [μ−, μ+]",
        "CUSUM",
        w = BAR_WIDTH
    ))];
    for (k, dim) in ["x", "y", "θ"].iter().enumerate() {
        let Some(s) = status else {
            lines.push(Line::from(format!("  {dim}  (no status)")));
            continue;
        };
        let h = tel.map_or(f64::NAN, |t| t.cusum_threshold[k]);
        let ratio = s.cusum[k] / h;
        let (lo, hi) = tel.map_or((f64::NAN, f64::NAN), |t| (t.mu_minus[k], t.mu_plus[k]));
        let inside = s.mean[k] >= lo && s.mean[k] <= hi;
        lines.push(Line::from(vec![
            Span::raw(format!("  {dim}  ")),
            Span::styled(bar(ratio, BAR_WIDTH), Style::new().fg(level(ratio))),
            Span::raw(format!(
                "  {:>7.2}  {:>8.1e}  {:>7.1e}  {:+.1e} {} [{lo:+.0e},{hi:+.0e}]",
                ratio,
                s.p_window[k],
                s.p_paper[k],
                s.mean[k],
                if inside { "in" } else { "OUT" }
            )),
        ]));
    }
    lines
}

/// Per wheel: ε̂ and its interval against ±margin.
fn wheel_lines(
    d: &Dashboard,
    status: Option<&Status>,
    tel: Option<&Telemetry>,
) -> Vec<Line<'static>> {
    let margin = tel.map_or(0.05, |t| t.wheel_margin);
    let mut lines = Vec::new();
    for (i, name) in d
        .wheel_names
        .iter()
        .enumerate()
        .take(faultmon_contract::MAX_WIRE_WHEELS)
    {
        let eps = status.map_or(f64::NAN, |s| s.wheel_scale_error[i]);
        let (lo, hi) = tel.map_or((f64::NAN, f64::NAN), |t| {
            (t.wheel_ci_low[i], t.wheel_ci_high[i])
        });
        let isolated = status.is_some_and(|s| s.isolated_wheel == i as i32);
        let mut text = if eps.is_finite() {
            format!("ε̂ {eps:+.3} [{lo:+.3}, {hi:+.3}]")
        } else {
            "not evaluated yet".to_string()
        };
        // The sequential wheel test, when active: its statistic over its threshold.
        if let Some(t) = tel.filter(|t| t.active_detectors & 16 != 0) {
            text.push_str(&format!(
                " seq {:.2}",
                t.wheel_seq[i] / t.wheel_seq_threshold
            ));
        }
        let outside = lo > margin || hi < -margin;
        lines.push(Line::from(vec![
            Span::styled(
                format!("  {name:<12.12} "),
                if isolated {
                    Style::new().fg(Color::Red).add_modifier(Modifier::BOLD)
                } else {
                    Style::new()
                },
            ),
            Span::styled(
                wheel_gauge(eps, lo, hi, margin, GAUGE_WIDTH),
                Style::new().fg(if outside { Color::Red } else { Color::Green }),
            ),
            Span::raw(format!(" {text}")),
        ]));
    }
    lines
}

/// Input rates, observations, the counters per second, the daemon's latency.
fn input_lines(
    d: &Dashboard,
    status: Option<&Status>,
    tel: Option<&Telemetry>,
    now: u64,
) -> Vec<Line<'static>> {
    let first = match status {
        Some(s) => format!(
            "  encoders {:.1} Hz · poses {:.1} Hz · observations {:.1}/s ({} since start)",
            s.encoder_rate_hz,
            s.pose_rate_hz,
            d.rate(counter::OBSERVATIONS),
            s.counters[counter::OBSERVATIONS]
        ),
        None => "  no status".to_string(),
    };
    let losses: Vec<String> = d
        .losses()
        .iter()
        .map(|(n, v)| format!("{n} {v:.1}/s"))
        .collect();
    // The black box: is it keeping what a stop would need?
    let black_box = match &d.recorder {
        Some(r) if r.enabled == 0 => "  black box off".to_string(),
        Some(r) => format!(
            "  black box {} files · {} lost · {} failed · {} pending",
            r.files_written, r.recordings_lost, r.write_failures, r.pending
        ),
        None => "  black box: no recorder service".to_string(),
    };
    let latency = match tel {
        Some(t) => format!(
            "  daemon latency p50 {} · p99 {} · max {} · input age p99 {} · {:.0} wake-ups/s",
            us(t.interval_latency_p50_ns),
            us(t.interval_latency_p99_ns),
            us(t.latency_max_ns),
            us(t.interval_input_age_p99_ns),
            t.wakeups_per_s
        ),
        None => "  no telemetry".to_string(),
    };
    let mut lines = vec![
        Line::from(first),
        Line::from(format!("  {}", losses.join(" · "))),
        Line::from(latency),
        Line::from(black_box),
    ];
    lines.extend(ros_lines(d, now));
    // The third source, when there is one: its rate, the bias, the pairs' scores (1 = alarm).
    if let Some(h) = d.heading.filter(|h| h.configured == 1) {
        let source = match h.attribution {
            0 => String::new(),
            a => format!(" · {}", faultmon_contract::cause::names(a, ",")),
        };
        lines.push(Line::from(format!(
            "  imu {:.0} Hz · bias {:+.4}{}{} · pairs e−g {:.2} l−g {:.2} e−l {:.2}{source}",
            h.imu_rate_hz,
            h.gyro_bias_rad_s,
            // With its uncertainty when the bias service has it; "?" while it has not settled.
            match d.gyro_bias.filter(|b| b.configured == 1) {
                Some(b) if b.settled == 1 => format!("±{:.4}", b.bias_std_rad_s),
                Some(b) => format!("±{:.4}?", b.bias_std_rad_s),
                None => " rad/s".to_string(),
            },
            if h.bias_frozen == 1 { " (frozen)" } else { "" },
            h.pair_score[0],
            h.pair_score[1],
            h.pair_score[2]
        )));
    }
    lines
}

/// `faultmon-ros`'s view of the ROS 2 side, on robots that run it: the stop path, the last
/// stop, resets asked for over ROS 2, and its first problem (red).
fn ros_lines(d: &Dashboard, now: u64) -> Vec<Line<'static>> {
    use faultmon_contract::{ros_flag, ros_reset};
    let Some((r, at)) = &d.ros else {
        return Vec::new();
    };
    let age = now.saturating_sub(*at);
    if age > ROS_SILENT_NS {
        return vec![Line::styled(
            format!(
                "  ROS 2 adapter silent for {:.0} s (its last word: {})",
                age as f64 * 1e-9,
                if r.problem().is_empty() {
                    "no problem"
                } else {
                    r.problem()
                }
            ),
            Style::new().fg(Color::Red),
        )];
    }
    let f = r.flags;
    let path = if f & ros_flag::ARM_REQUIRED == 0 {
        "not checked"
    } else if f & ros_flag::ARMED != 0 {
        "armed"
    } else {
        "NOT ARMED"
    };
    let stop = if f & ros_flag::STOPPING != 0 {
        format!(
            "stopping for {:.1} s{}",
            now.saturating_sub(r.stop_started_ns) as f64 * 1e-9,
            if f & ros_flag::STOP_OVERDUE != 0 {
                " (late)"
            } else {
                ""
            }
        )
    } else if r.last_stop_time_s.is_finite() {
        format!(
            "last stop {:.3} s {:.3} m",
            r.last_stop_time_s, r.last_stop_distance_m
        )
    } else {
        "no stop yet".to_string()
    };
    let mut first = format!(
        "  ros: {path}{} · {stop} · {} stops ({} late)",
        if f & ros_flag::REARM_HOLD != 0 {
            " · re-arm hold"
        } else {
            ""
        },
        r.stops,
        r.stops_overdue
    );
    if r.resets_requested > 0 {
        first.push_str(&format!(
            " · {} resets ({})",
            r.resets_requested,
            ros_reset::NAMES
                .get(r.last_reset_outcome as usize)
                .copied()
                .unwrap_or("?")
        ));
    }
    let mut lines = vec![Line::from(first)];
    if !r.problem().is_empty() {
        lines.push(Line::styled(
            format!("  ros: {}", r.problem()),
            Style::new().fg(Color::Red),
        ));
    }
    lines
}

/// The adapter publishes at its diagnostics' period (1 Hz by default): silent this long, it is
/// gone.
const ROS_SILENT_NS: u64 = 3_000_000_000;

/// A section: its title on a rule above it (no side borders: 80×24 must hold it all).
fn block(title: &str) -> Block<'static> {
    Block::new()
        .borders(Borders::TOP)
        .title(format!(" {title} "))
}

/// Draws the whole dashboard at `now`.
pub fn draw(f: &mut Frame, d: &Dashboard, now: u64) {
    let status = d.status.as_ref().map(|(s, _)| s);
    let tel = d.telemetry.as_ref();
    let wheels = d.wheel_names.len().min(faultmon_contract::MAX_WIRE_WHEELS) as u16;
    let inputs = input_lines(d, status, tel, now);
    let [top, dets, whs, ins, trs, foot] = Layout::vertical([
        Constraint::Length(4),
        Constraint::Length(5),
        Constraint::Length(wheels + 1),
        // Its lines (the IMU's and the adapter's when there are) under the section's rule.
        Constraint::Length(1 + inputs.len() as u16),
        Constraint::Min(2),
        Constraint::Length(1),
    ])
    .areas(f.area());
    f.render_widget(
        Paragraph::new(state_lines(d, now)).block(block(&format!(
            "faultmon-top{}",
            if d.paused { " — PAUSED" } else { "" }
        ))),
        top,
    );
    f.render_widget(
        Paragraph::new(detector_lines(status, tel)).block(block("detectors")),
        dets,
    );
    f.render_widget(
        Paragraph::new(wheel_lines(d, status, tel)).block(block(&format!(
            "wheels: ε̂ and 95 % interval against ±{:.3}",
            tel.map_or(0.05, |t| t.wheel_margin)
        ))),
        whs,
    );
    f.render_widget(
        Paragraph::new(inputs).block(block("inputs and the daemon")),
        ins,
    );
    draw_transitions(f, d, trs);
    let footer = match &d.prompt {
        Prompt::None => "q quit · r reset a latched fault · p pause".to_string(),
        Prompt::ConfirmReset => "send a reset to the daemon? y / n".to_string(),
        Prompt::ResetSent => "reset sent; waiting for the daemon's confirmation…".to_string(),
        Prompt::Message(m) => m.clone(),
    };
    f.render_widget(
        Paragraph::new(Line::styled(
            footer,
            Style::new().add_modifier(Modifier::REVERSED),
        )),
        foot,
    );
}

fn draw_transitions(f: &mut Frame, d: &Dashboard, area: Rect) {
    let rows = area.height.saturating_sub(1) as usize;
    let lines: Vec<Line> = d
        .transitions
        .iter()
        .rev()
        .take(rows)
        .map(|t| {
            Line::from(format!(
                "  {:>9.3} s  {}",
                t.at_ns.saturating_sub(d.started_ns) as f64 * 1e-9,
                t.what
            ))
        })
        .collect();
    f.render_widget(
        Paragraph::new(lines).block(block("last transitions, newest first")),
        area,
    );
}
