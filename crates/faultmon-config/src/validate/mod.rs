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

/// The shortest status interval (ms): with `heartbeat_ms = 1` and this, the idle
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

mod detectors;
mod imu;
mod robot;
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

mod daemon;
mod fleet;
mod recording;
mod ros;

pub(super) use daemon::{distinct_services, validate_daemon, validate_realtime};
pub(super) use detectors::validate_detectors;
pub use fleet::is_robot_name;
pub(super) use fleet::{validate_fleet, validate_robot_name};
pub(super) use imu::{validate_attribution, validate_imu};
pub(super) use recording::validate_recorder;
pub(super) use robot::{validate_alignment, validate_robot};
pub(super) use ros::{validate_ros, validate_ros_mapping};
