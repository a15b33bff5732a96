//! Validation: raw values into the typed config, every error naming its key and allowed range.

use super::*;
use faultmon_core::kinematics::{presets, Lateral};

// ---------------------------------------------------------------------------------------------
// Validation helpers: each names the key and the range.

fn out_of_range(
    key: impl Into<String>,
    value: impl std::fmt::Display,
    allowed: &str,
) -> ConfigError {
    ConfigError::OutOfRange {
        key: key.into(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

fn positive(key: &str, v: f64, max: f64) -> Result<f64, ConfigError> {
    if v.is_finite() && v > 0.0 && v <= max {
        Ok(v)
    } else {
        Err(out_of_range(key, v, &format!("must be > 0 and ≤ {max}")))
    }
}

/// The shortest status interval (ms): with `heartbeat_ms = poll_ms = 1` and this, the idle
/// daemon measured 3.9 % of a core on the 2-core development machine (48 % at 1 ms).
const MIN_STATUS_MS: f64 = 50.0;

/// A parameter between a floor and a ceiling: the floor keeps its detector able to fire (below
/// it the statistic underflows, or the window holds no observation, and the detector is a
/// silent no-op).
fn within(key: &str, v: f64, min: f64, max: f64) -> Result<f64, ConfigError> {
    if v.is_finite() && v >= min && v <= max {
        Ok(v)
    } else {
        Err(out_of_range(
            key,
            v,
            &format!("must be ≥ {min:e} and ≤ {max} (below {min:e} the detector could never fire)"),
        ))
    }
}

fn ms_to_ns(key: &str, v: f64, max_ms: f64) -> Result<u64, ConfigError> {
    positive(key, v, max_ms).map(|ms| (ms * 1e6).round() as u64)
}

/// A daemon interval: at least [`MIN_DAEMON_INTERVAL_MS`], so that no setting makes the idle
/// daemon spin.
fn interval_ms(key: &str, v: f64, max_ms: f64) -> Result<u64, ConfigError> {
    if v.is_finite() && (MIN_DAEMON_INTERVAL_MS..=max_ms).contains(&v) {
        Ok((v * 1e6).round() as u64)
    } else {
        Err(out_of_range(
            key,
            v,
            &format!("must be ≥ {MIN_DAEMON_INTERVAL_MS} and ≤ {max_ms}"),
        ))
    }
}

fn each_dim(
    key: &str,
    vals: [f64; 3],
    check: impl Fn(f64) -> bool,
    allowed: &str,
) -> Result<[f64; 3], ConfigError> {
    for (i, &v) in vals.iter().enumerate() {
        if !check(v) {
            return Err(out_of_range(
                format!("{key}[{i}] ({})", DIMS[i]),
                v,
                allowed,
            ));
        }
    }
    Ok(vals)
}

/// The smallest spread (σ², a sum's standard deviation) accepted: below it the statistics
/// underflow to 0 or overflow to ∞ in `f64`.
const MIN_SPREAD: f64 = 1e-12;
/// The smallest alarm probability accepted: below it no realistic P ever falls.
const MIN_P_THRESH: f64 = 1e-15;

fn dims_positive(key: &str, vals: [f64; 3]) -> Result<[f64; 3], ConfigError> {
    each_dim(
        key,
        vals,
        |v| v.is_finite() && v >= MIN_SPREAD,
        &format!("must be finite and ≥ {MIN_SPREAD:e} (below it the statistic underflows and the detector could never fire)"),
    )
}

fn dims_probability(key: &str, vals: [f64; 3]) -> Result<[f64; 3], ConfigError> {
    each_dim(
        key,
        vals,
        |v| (MIN_P_THRESH..1.0).contains(&v),
        &format!("must be ≥ {MIN_P_THRESH:e} and < 1 (below it no P ever falls and the detector could never fire)"),
    )
}

fn no_key<T>(key: &str, v: &Option<T>, geometry: &str) -> Result<(), ConfigError> {
    match v {
        Some(_) => Err(ConfigError::Invalid {
            key: key.to_string(),
            message: format!("not used with geometry = \"{geometry}\"; remove it"),
        }),
        None => Ok(()),
    }
}

fn need(key: &str, v: Option<f64>, geometry: &str, max: f64) -> Result<f64, ConfigError> {
    match v {
        Some(v) => positive(key, v, max),
        None => Err(ConfigError::Invalid {
            key: key.to_string(),
            message: format!(
                "required with geometry = \"{geometry}\" (a length in metres, > 0 and ≤ {max})"
            ),
        }),
    }
}

pub(super) fn validate_robot(
    r: &RawRobot,
) -> Result<(Geometry, Vec<WheelSpec>, Lateral), ConfigError> {
    const MAX_LEN: f64 = 10.0;
    let g = r.geometry.as_str();
    let geometry = match g {
        "omni4" => Geometry::Omni4,
        "mecanum4" => Geometry::Mecanum4,
        "differential" => Geometry::Differential,
        "custom" => Geometry::Custom,
        other => {
            return Err(ConfigError::Invalid {
                key: "robot.geometry".into(),
                message: format!("unknown geometry \"{other}\"; one of \"omni4\", \"mecanum4\", \"differential\", \"custom\""),
            })
        }
    };
    if geometry == Geometry::Custom {
        no_key("robot.wheel_radius_m", &r.wheel_radius_m, g)?;
        no_key("robot.half_length_m", &r.half_length_m, g)?;
        no_key("robot.half_width_m", &r.half_width_m, g)?;
        let list = r.wheels.as_ref().ok_or_else(|| ConfigError::Invalid {
            key: "robot.wheels".into(),
            message: "required with geometry = \"custom\": one [[robot.wheels]] table per wheel"
                .into(),
        })?;
        if list.is_empty() || list.len() > faultmon_core::kinematics::MAX_WHEELS {
            return Err(out_of_range(
                "robot.wheels",
                list.len(),
                "between 1 and 8 wheels",
            ));
        }
        let mut wheels = Vec::with_capacity(list.len());
        for (i, w) in list.iter().enumerate() {
            let key = |f: &str| format!("robot.wheels[{i}].{f}");
            for (f, v) in [("x_m", w.x_m), ("y_m", w.y_m)] {
                if !(v.is_finite() && v.abs() <= MAX_LEN) {
                    return Err(out_of_range(key(f), v, "must be finite, |value| ≤ 10 m"));
                }
            }
            for (f, v) in [("heading_deg", w.heading_deg), ("roller_deg", w.roller_deg)] {
                if !(v.is_finite() && v.abs() <= 360.0) {
                    return Err(out_of_range(key(f), v, "must be finite, |value| ≤ 360°"));
                }
            }
            if w.roller_deg.to_radians().sin().abs() < 0.1 {
                return Err(out_of_range(
                    key("roller_deg"),
                    w.roller_deg,
                    "must not be parallel to the drive direction: |sin(roller_deg)| ≥ 0.1 (90 for omni and plain wheels, ±45 for mecanum)",
                ));
            }
            positive(&key("radius_m"), w.radius_m, 2.0)?;
            if w.name.trim().is_empty() {
                return Err(ConfigError::Invalid {
                    key: key("name"),
                    message: "must not be empty".into(),
                });
            }
            wheels.push(WheelSpec {
                name: w.name.clone(),
                x_m: w.x_m,
                y_m: w.y_m,
                heading_rad: w.heading_deg.to_radians(),
                roller_rad: w.roller_deg.to_radians(),
                radius_m: w.radius_m,
            });
        }
        let lateral = if r.lateral_constrained.unwrap_or(false) {
            Lateral::Constrained
        } else {
            Lateral::Free
        };
        return Ok((geometry, wheels, lateral));
    }
    no_key("robot.wheels", &r.wheels, g)?;
    no_key("robot.lateral_constrained", &r.lateral_constrained, g)?;
    let radius = need("robot.wheel_radius_m", r.wheel_radius_m, g, 2.0)?;
    let w = need("robot.half_width_m", r.half_width_m, g, MAX_LEN)?;
    Ok(match geometry {
        Geometry::Omni4 => {
            let l = need("robot.half_length_m", r.half_length_m, g, MAX_LEN)?;
            (geometry, presets::omni4(radius, l, w), Lateral::Free)
        }
        Geometry::Mecanum4 => {
            let l = need("robot.half_length_m", r.half_length_m, g, MAX_LEN)?;
            (geometry, presets::mecanum4(radius, l, w), Lateral::Free)
        }
        _ => {
            no_key("robot.half_length_m", &r.half_length_m, g)?;
            (
                geometry,
                presets::differential(radius, w),
                Lateral::Constrained,
            )
        }
    })
}

pub(super) fn validate_alignment(a: &RawAlignment) -> Result<AlignmentParams, ConfigError> {
    let max_pose_interval_ns = ms_to_ns(
        "alignment.max_pose_interval_ms",
        a.max_pose_interval_ms,
        10_000.0,
    )?;
    let max_encoder_gap_ns = ms_to_ns(
        "alignment.max_encoder_gap_ms",
        a.max_encoder_gap_ms,
        10_000.0,
    )?;
    let repeat_hold_ns = ms_to_ns("alignment.repeat_hold_ms", a.repeat_hold_ms, 10_000.0)?;
    if repeat_hold_ns > max_pose_interval_ns {
        return Err(out_of_range(
            "alignment.repeat_hold_ms",
            a.repeat_hold_ms,
            &format!(
                "must be ≤ alignment.max_pose_interval_ms ({})",
                a.max_pose_interval_ms
            ),
        ));
    }
    let max_wheel_rate_rad_s = positive(
        "alignment.max_wheel_rate_rad_s",
        a.max_wheel_rate_rad_s,
        1e4,
    )?;
    if !(16..=1_000_000).contains(&a.encoder_history) {
        return Err(out_of_range(
            "alignment.encoder_history",
            a.encoder_history,
            "between 16 and 1000000 samples",
        ));
    }
    if !(1..=4096).contains(&a.pose_queue) {
        return Err(out_of_range(
            "alignment.pose_queue",
            a.pose_queue,
            "between 1 and 4096 poses",
        ));
    }
    Ok(AlignmentParams {
        max_pose_interval_ns,
        max_encoder_gap_ns,
        repeat_hold_ns,
        max_wheel_rate_rad_s,
        encoder_history: a.encoder_history,
        pose_queue: a.pose_queue,
    })
}

pub(super) fn validate_detectors(d: &RawDetectors) -> Result<DetectorParams, ConfigError> {
    let mut active = 0u8;
    if d.active.is_empty() {
        return Err(ConfigError::Invalid {
            key: "detectors.active".into(),
            message:
                "at least one detector must be active: \"paper\", \"window\", \"cusum\", \"wheel\", \"wheel-seq\""
                    .into(),
        });
    }
    for (i, name) in d.active.iter().enumerate() {
        let kind = DetectorKind::from_name(name).ok_or_else(|| ConfigError::Invalid {
            key: format!("detectors.active[{i}]"),
            message: format!(
                "unknown detector \"{name}\"; one of \"paper\", \"window\", \"cusum\", \"wheel\", \"wheel-seq\", \"heading\""
            ),
        })?;
        if active & kind.bit() != 0 {
            return Err(ConfigError::Invalid {
                key: format!("detectors.active[{i}]"),
                message: format!("\"{name}\" is listed twice"),
            });
        }
        active |= kind.bit();
    }
    let finite = |key: &str, v: [f64; 3]| {
        each_dim(
            key,
            v,
            |x| x.is_finite() && x.abs() <= 1e3,
            "must be finite, |value| ≤ 1000",
        )
    };
    let mu_minus = finite("detectors.band.mu_minus", d.band.mu_minus)?;
    let mu_plus = finite("detectors.band.mu_plus", d.band.mu_plus)?;
    for i in 0..3 {
        if mu_minus[i] >= mu_plus[i] {
            return Err(out_of_range(
                format!("detectors.band.mu_minus[{i}] ({})", DIMS[i]),
                mu_minus[i],
                &format!("must be < detectors.band.mu_plus[{i}] ({})", mu_plus[i]),
            ));
        }
    }
    let w = &d.wheel;
    let wheel_chunk_ns =
        (within("detectors.wheel.chunk_s", w.chunk_s, 0.05, 60.0)? * 1e9).round() as u64;
    if !(2..=1000).contains(&w.window_chunks) {
        return Err(out_of_range(
            "detectors.wheel.window_chunks",
            w.window_chunks,
            "between 2 and 1000",
        ));
    }
    if !(w.margin.is_finite() && w.margin > 0.0 && w.margin < 1.0) {
        return Err(out_of_range(
            "detectors.wheel.margin",
            w.margin,
            "must be > 0 and < 1",
        ));
    }
    if !(w.min_travel_m.is_finite() && w.min_travel_m >= 0.0 && w.min_travel_m <= 100.0) {
        return Err(out_of_range(
            "detectors.wheel.min_travel_m",
            w.min_travel_m,
            "must be ≥ 0 and ≤ 100",
        ));
    }
    if !(w.seq_margin.is_finite() && w.seq_margin > 0.0 && w.seq_margin < 1.0) {
        return Err(out_of_range(
            "detectors.wheel.seq_margin",
            w.seq_margin,
            "must be > 0 and < 1",
        ));
    }
    // Its square is the variance: 1e-300 squared is 0, and the test skips every chunk.
    let seq_noise_m = within("detectors.wheel.seq_noise_m", w.seq_noise_m, 1e-6, 10.0)?;
    if !(w.seq_min_eps.is_finite() && w.seq_min_eps > w.seq_margin && w.seq_min_eps < 1.0) {
        return Err(out_of_range(
            "detectors.wheel.seq_min_eps",
            w.seq_min_eps,
            &format!(
                "must be > detectors.wheel.seq_margin ({}) and < 1",
                w.seq_margin
            ),
        ));
    }
    let seq_threshold = within(
        "detectors.wheel.seq_threshold",
        w.seq_threshold,
        1e-6,
        1000.0,
    )?;
    Ok(DetectorParams {
        active,
        mu_minus,
        mu_plus,
        sigma2: dims_positive("detectors.paper.sigma2", d.paper.sigma2)?,
        p_thresh: dims_probability("detectors.paper.p_thresh", d.paper.p_thresh)?,
        // Shorter than a pose interval, the window never holds an observation.
        window_ns: (within("detectors.window.window_s", d.window.window_s, 0.5, 600.0)? * 1e9)
            .round() as u64,
        window_sum_std: dims_positive("detectors.window.sum_std", d.window.sum_std)?,
        window_p_thresh: dims_probability("detectors.window.p_thresh", d.window.p_thresh)?,
        cusum_threshold: dims_positive("detectors.cusum.threshold", d.cusum.threshold)?,
        wheel_chunk_ns,
        wheel_window_chunks: w.window_chunks,
        wheel_margin: w.margin,
        wheel_z: within("detectors.wheel.z", w.z, 1e-6, 100.0)?,
        wheel_min_travel_m: w.min_travel_m,
        wheel_seq_margin: w.seq_margin,
        wheel_seq_noise_m: seq_noise_m,
        wheel_seq_min_eps: w.seq_min_eps,
        wheel_seq_threshold: seq_threshold,
        warn_fraction: if d.warn_fraction > 0.0 && d.warn_fraction <= 1.0 {
            d.warn_fraction
        } else {
            return Err(out_of_range(
                "detectors.warn_fraction",
                d.warn_fraction,
                "must be > 0 and ≤ 1 (1: a warning only at the threshold itself)",
            ));
        },
    })
}

/// `[imu]`: `None` when absent or its service is empty.
pub(super) fn validate_imu(
    i: &Option<RawImu>,
    active: u8,
    max_pose_interval_ms: f64,
) -> Result<Option<ImuConfig>, ConfigError> {
    let Some(i) = i.as_ref().filter(|i| !i.service.is_empty()) else {
        if active & DetectorKind::Heading.bit() != 0 {
            return Err(ConfigError::Invalid {
                key: "detectors.active".into(),
                message: "\"heading\" needs an IMU: add an [imu] section with its service".into(),
            });
        }
        return Ok(None);
    };
    let service = service_name("imu.service", &i.service)?;
    let deadline_ns = interval_ms("imu.deadline_ms", i.deadline_ms, 60_000.0)?;
    let max_gap_ns = ms_to_ns("imu.max_gap_ms", i.max_gap_ms, 10_000.0)?;
    let max_wait_ns = ms_to_ns(
        "imu.max_wait_ms",
        i.max_wait_ms,
        max_pose_interval_ms.max(1.0),
    )
    .map_err(|_| {
        out_of_range(
            "imu.max_wait_ms",
            i.max_wait_ms,
            &format!("must be > 0 and ≤ alignment.max_pose_interval_ms ({max_pose_interval_ms})"),
        )
    })?;
    if !(16..=1_000_000).contains(&i.history) {
        return Err(out_of_range(
            "imu.history",
            i.history,
            "between 16 and 1000000 samples",
        ));
    }
    let bias_limit = positive("imu.bias_limit_rad_s", i.bias_limit_rad_s, 1.0)?;
    if !(i.gyro_bias_rad_s.abs() <= bias_limit) {
        return Err(out_of_range(
            "imu.gyro_bias_rad_s",
            i.gyro_bias_rad_s,
            &format!("|value| must be ≤ imu.bias_limit_rad_s ({bias_limit})"),
        ));
    }
    let gyro_scale = positive("imu.gyro_scale", i.gyro_scale, 10.0)?;
    if gyro_scale < 0.1 {
        return Err(out_of_range(
            "imu.gyro_scale",
            gyro_scale,
            "must be ≥ 0.1 and ≤ 10",
        ));
    }
    let h = &i.heading;
    let finite = |key: &str, v: [f64; 3]| {
        each_pair(
            key,
            v,
            |x| x.is_finite() && x.abs() <= 10.0,
            "must be finite, |value| ≤ 10",
        )
    };
    let mu_minus = finite("imu.heading.mu_minus", h.mu_minus)?;
    let mu_plus = finite("imu.heading.mu_plus", h.mu_plus)?;
    for k in 0..3 {
        if mu_minus[k] >= mu_plus[k] {
            return Err(out_of_range(
                format!(
                    "imu.heading.mu_minus[{k}] ({})",
                    crate::contract::pair::NAMES[k]
                ),
                mu_minus[k],
                &format!("must be < imu.heading.mu_plus[{k}] ({})", mu_plus[k]),
            ));
        }
    }
    let threshold = each_pair(
        "imu.heading.threshold",
        h.threshold,
        |x| x.is_finite() && x > 0.0 && x <= 100.0,
        "must be > 0 and ≤ 100",
    )?;
    let secs = |key: &str, v: f64| positive(key, v, 86_400.0).map(|s| (s * 1e9).round() as u64);
    Ok(Some(ImuConfig {
        service,
        deadline_ns,
        heading: HeadingParams {
            history: i.history,
            max_gap_ns,
            max_rate_rad_s: positive("imu.max_rate_rad_s", i.max_rate_rad_s, 1000.0)?,
            max_wait_ns,
            gyro_scale,
            initial_bias_rad_s: i.gyro_bias_rad_s,
            bias_limit_rad_s: bias_limit,
            bias_tau_still_ns: secs("imu.bias_tau_still_s", i.bias_tau_still_s)?,
            bias_tau_moving_ns: secs("imu.bias_tau_moving_s", i.bias_tau_moving_s)?,
            still_travel_m: positive("imu.still_travel_m", i.still_travel_m, 1.0)?,
            mu_minus,
            mu_plus,
            cusum_threshold: threshold,
            window_ns: (positive("imu.heading.window_s", h.window_s, 600.0)? * 1e9).round() as u64,
            window_sum_std: each_pair(
                "imu.heading.sum_std",
                h.sum_std,
                |x| x.is_finite() && x > 0.0 && x <= 100.0,
                "must be > 0 and ≤ 100",
            )?,
            attribution_z: positive("imu.attribution_z", i.attribution_z, 100.0)?,
            attribution_margin: positive("imu.attribution_margin", i.attribution_margin, 100.0)?,
            attribution_persist: if (1..=1000).contains(&i.attribution_persist) {
                i.attribution_persist
            } else {
                return Err(out_of_range(
                    "imu.attribution_persist",
                    i.attribution_persist,
                    "between 1 and 1000 fault verdicts",
                ));
            },
            jump_z: positive("imu.jump_z", i.jump_z, 1000.0)?,
        },
    }))
}

fn each_pair(
    key: &str,
    vals: [f64; 3],
    check: impl Fn(f64) -> bool,
    allowed: &str,
) -> Result<[f64; 3], ConfigError> {
    for (k, &v) in vals.iter().enumerate() {
        if !check(v) {
            return Err(out_of_range(
                format!("{key}[{k}] ({})", crate::contract::pair::NAMES[k]),
                v,
                allowed,
            ));
        }
    }
    Ok(vals)
}

fn service_name(key: &str, v: &str) -> Result<String, ConfigError> {
    if v.is_empty() || v.len() > 200 || v.chars().any(|c| c.is_control()) {
        return Err(out_of_range(
            key,
            format!("{v:?}"),
            "a non-empty name of at most 200 printable characters",
        ));
    }
    Ok(v.to_string())
}

pub(super) fn validate_daemon(
    d: &RawDaemon,
    max_pose_interval_ms: f64,
) -> Result<DaemonConfig, ConfigError> {
    let opt_str = |key: &str, v: &Option<String>| -> Result<Option<String>, ConfigError> {
        match v {
            Some(s) => service_name(key, s).map(Some),
            None => Ok(None),
        }
    };
    if let Some(p) = &d.iceoryx2_prefix {
        if !p
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.')
            || p.is_empty()
            || p.len() > 64
        {
            return Err(out_of_range(
                "daemon.iceoryx2_prefix",
                format!("{p:?}"),
                "1 to 64 characters of [A-Za-z0-9_.-] (it becomes part of file names)",
            ));
        }
    }
    if let Some(r) = &d.iceoryx2_root_path {
        if !r.starts_with('/') {
            return Err(out_of_range(
                "daemon.iceoryx2_root_path",
                format!("{r:?}"),
                "an absolute path",
            ));
        }
    }
    let heartbeat_ns = interval_ms("daemon.heartbeat_ms", d.heartbeat_ms, 1000.0)?;
    let poll_ns = interval_ms("daemon.poll_ms", d.poll_ms, 1000.0)?;
    let encoder_deadline_ns = interval_ms(
        "daemon.encoder_deadline_ms",
        d.encoder_deadline_ms,
        60_000.0,
    )?;
    let pose_deadline_ns = interval_ms("daemon.pose_deadline_ms", d.pose_deadline_ms, 60_000.0)?;
    let observation_deadline_ns = interval_ms(
        "daemon.observation_deadline_ms",
        d.observation_deadline_ms,
        60_000.0,
    )?;
    if d.observation_deadline_ms < max_pose_interval_ms {
        return Err(out_of_range(
            "daemon.observation_deadline_ms",
            d.observation_deadline_ms,
            &format!("must be ≥ alignment.max_pose_interval_ms ({max_pose_interval_ms}): no observation can take longer than that, so a shorter deadline would never be met; about 2× is the usual choice"),
        ));
    }
    if !(0.05..=0.9).contains(&d.evidence_floor) {
        return Err(out_of_range(
            "daemon.evidence_floor",
            d.evidence_floor,
            "between 0.05 and 0.9 (the fraction of daemon.observation_deadline_ms that the observed intervals must cover)",
        ));
    }
    let state_file = if d.state_file.is_empty() {
        None
    } else if !d.state_file.starts_with('/')
        || d.state_file.len() > 4000
        || d.state_file.chars().any(|c| c.is_control())
        || d.state_file.ends_with('/')
    {
        return Err(out_of_range(
            "daemon.state_file",
            format!("{:?}", d.state_file),
            "empty ($STATE_DIRECTORY/latch) or an absolute file path",
        ));
    } else {
        Some(PathBuf::from(&d.state_file))
    };
    if !(1..=65_536).contains(&d.input_buffer) {
        return Err(out_of_range(
            "daemon.input_buffer",
            d.input_buffer,
            "between 1 and 65536 samples",
        ));
    }
    let node_name = service_name("daemon.node_name", &d.node_name)?;
    Ok(DaemonConfig {
        domain: faultmon_client::Domain {
            iceoryx2_config: opt_str("daemon.iceoryx2_config", &d.iceoryx2_config)?
                .map(PathBuf::from),
            root_path: opt_str("daemon.iceoryx2_root_path", &d.iceoryx2_root_path)?,
            prefix: d.iceoryx2_prefix.clone(),
            node_name,
            encoder_service: service_name("daemon.encoder_service", &d.encoder_service)?,
            pose_service: service_name("daemon.pose_service", &d.pose_service)?,
            safety_service: service_name("daemon.safety_service", &d.safety_service)?,
            reset_service: service_name("daemon.reset_service", &d.reset_service)?,
            status_service: service_name("daemon.status_service", &d.status_service)?,
            telemetry_service: service_name("daemon.telemetry_service", &d.telemetry_service)?,
            recorder_service: service_name("daemon.recorder_service", &d.recorder_service)?,
            // The daemon subscribes to it only with [imu]; `Config::validate` sets it from there.
            imu_service: faultmon_client::Domain::default().imu_service,
            heading_service: service_name("daemon.heading_service", &d.heading_service)?,
        },
        encoder_deadline_ns,
        pose_deadline_ns,
        observation_deadline_ns,
        evidence_floor: d.evidence_floor,
        state_file,
        restart_interlock: d.restart_interlock,
        heartbeat_ns,
        poll_ns,
        busy_poll: d.busy_poll,
        status_ns: if d.status_ms.is_finite() && (MIN_STATUS_MS..=60_000.0).contains(&d.status_ms) {
            (d.status_ms * 1e6).round() as u64
        } else {
            return Err(out_of_range(
                "daemon.status_ms",
                d.status_ms,
                &format!("must be ≥ {MIN_STATUS_MS} and ≤ 60000 (each status interval publishes five services and checks the domain's files: at 1 ms the idle daemon took half a core)"),
            ));
        },
        stale_latches: d.stale_latches,
        max_future_ns: ms_to_ns("daemon.max_future_ms", d.max_future_ms, 60_000.0)?,
        reset_max_age_ns: ms_to_ns("daemon.reset_max_age_ms", d.reset_max_age_ms, 3_600_000.0)?,
        reset_ack_ns: interval_ms("daemon.reset_ack_ms", d.reset_ack_ms, 60_000.0)?,
        input_buffer: d.input_buffer,
    })
}

/// Every service of the domain must have a name of its own: two that share one meet as one
/// iceoryx2 service of two payload types, which the daemon could only refuse when it opens it.
pub(super) fn distinct_services(d: &faultmon_client::Domain, imu: bool) -> Result<(), ConfigError> {
    let mut named: Vec<(&str, &str)> = vec![
        ("daemon.encoder_service", &d.encoder_service),
        ("daemon.pose_service", &d.pose_service),
        ("daemon.safety_service", &d.safety_service),
        ("daemon.reset_service", &d.reset_service),
        ("daemon.status_service", &d.status_service),
        ("daemon.telemetry_service", &d.telemetry_service),
        ("daemon.recorder_service", &d.recorder_service),
        ("daemon.heading_service", &d.heading_service),
    ];
    if imu {
        named.push(("imu.service", &d.imu_service));
    }
    for (i, (key, name)) in named.iter().enumerate() {
        if let Some((other, _)) = named[..i].iter().find(|(_, n)| n == name) {
            return Err(ConfigError::Invalid {
                key: (*key).to_string(),
                message: format!(
                    "{name:?} is already the name of {other}: every service needs a name of its own (they carry different types)"
                ),
            });
        }
    }
    Ok(())
}

pub(super) fn validate_realtime(r: &RawRealtime) -> Result<RawRealtime, ConfigError> {
    if r.priority > 99 {
        return Err(out_of_range(
            "realtime.priority",
            r.priority,
            "0 (off) or a SCHED_FIFO priority from 1 to 99",
        ));
    }
    for (i, &c) in r.cpu_affinity.iter().enumerate() {
        if c >= 1024 {
            return Err(out_of_range(
                format!("realtime.cpu_affinity[{i}]"),
                c,
                "a CPU index below 1024",
            ));
        }
    }
    Ok(r.clone())
}

pub(super) fn validate_recording(
    r: &RawRecording,
    wheels: &[WheelSpec],
) -> Result<RawRecording, ConfigError> {
    let ros = &r.ros;
    let name = |key: &str, v: &str| -> Result<(), ConfigError> {
        if v.len() > 200 || v.chars().any(|c| c.is_control()) {
            return Err(out_of_range(
                key,
                format!("{v:?}"),
                "a name of at most 200 printable characters",
            ));
        }
        Ok(())
    };
    for (key, v) in [
        ("recording.ros.joint_states_topic", &ros.joint_states_topic),
        ("recording.ros.pose_topic", &ros.pose_topic),
        ("recording.ros.tf_static_topic", &ros.tf_static_topic),
        ("recording.ros.map_frame", &ros.map_frame),
        ("recording.ros.base_frame", &ros.base_frame),
    ] {
        name(key, v)?;
        if v.is_empty() {
            return Err(out_of_range(key, "\"\"", "a non-empty name"));
        }
    }
    name("recording.ros.odom_topic", &ros.odom_topic)?;
    name("recording.ros.imu_topic", &ros.imu_topic)?;
    for (wheel, joint) in &ros.joints {
        let key = format!("recording.ros.joints.{wheel}");
        if !wheels.iter().any(|w| &w.name == wheel) {
            let names: Vec<&str> = wheels.iter().map(|w| w.name.as_str()).collect();
            return Err(ConfigError::Invalid {
                key,
                message: format!("no wheel is named {wheel:?}; the wheels are {names:?}"),
            });
        }
        name(&key, joint)?;
        if joint.is_empty() {
            return Err(out_of_range(key, "\"\"", "a non-empty joint name"));
        }
    }
    Ok(r.clone())
}

/// The most samples per input the recorder's rings may hold.
const MAX_RECORDER_SAMPLES: usize = 200_000;

pub(super) fn validate_recorder(r: &RawRecorder) -> Result<RecorderConfig, ConfigError> {
    let pre = positive("recorder.pre_s", r.pre_s, 600.0)?;
    if !(r.post_s.is_finite() && (0.0..=60.0).contains(&r.post_s)) {
        return Err(out_of_range(
            "recorder.post_s",
            r.post_s,
            "must be ≥ 0 and ≤ 60",
        ));
    }
    if !(1..=100_000).contains(&r.max_files) {
        return Err(out_of_range(
            "recorder.max_files",
            r.max_files,
            "must be ≥ 1 and ≤ 100000",
        ));
    }
    if r.max_bytes < 4096 {
        return Err(out_of_range(
            "recorder.max_bytes",
            r.max_bytes,
            "must be ≥ 4096",
        ));
    }
    let hz = positive("recorder.max_input_hz", r.max_input_hz, 10_000.0)?;
    let directory = if r.directory.is_empty() {
        None
    } else if !r.directory.starts_with('/')
        || r.directory.len() > 4000
        || r.directory.chars().any(|c| c.is_control())
    {
        return Err(out_of_range(
            "recorder.directory",
            format!("{:?}", r.directory),
            "an absolute path, or empty for $STATE_DIRECTORY/recordings",
        ));
    } else {
        Some(PathBuf::from(&r.directory))
    };
    // Per sample of capacity the rings and the hand-off buffer hold about 2.4 kB (an encoder
    // and a pose sample, two states, a 928-byte verdict; twice): 200 000 samples are ~480 MB,
    // more than a robot computer should lend a recorder.
    let capacity = ((pre + r.post_s) * hz).ceil();
    if capacity > MAX_RECORDER_SAMPLES as f64 {
        return Err(ConfigError::Invalid {
            key: "recorder.max_input_hz".into(),
            message: format!(
                "(pre_s + post_s) × max_input_hz = {capacity} samples per input, about {:.0} MB of rings; at most {MAX_RECORDER_SAMPLES}",
                capacity * 2.4e-3
            ),
        });
    }
    Ok(RecorderConfig {
        enabled: r.enabled,
        directory,
        pre_ns: (pre * 1e9).round() as u64,
        post_ns: (r.post_s * 1e9).round() as u64,
        max_files: r.max_files,
        max_bytes: r.max_bytes,
        input_capacity: capacity as usize,
    })
}
