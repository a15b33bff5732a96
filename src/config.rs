//! The TOML config file: a raw serde layer close to the file, validated into typed values.
//!
//! Two stages, as ripgrep parses arguments: [`RawConfig`] mirrors the file (unknown keys are
//! rejected, omitted keys take the documented defaults) and [`Config`] holds what the monitor
//! runs on, with every cross-field check done and derived values (the kinematic inverse,
//! nanosecond deadlines) computed once. Every error names the key path and the allowed range.
//! `config/faultmon.toml` documents every key; a test keeps it in step with this file.

use crate::kinematics::{presets, Kinematics, WheelSpec};
pub use faultmon_core::params::{
    AlignmentParams as AlignmentConfig, DetectorKind, DetectorParams as DetectorConfig,
    MonitorSettings,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Exit code for an invalid config (`EX_USAGE`); the systemd unit does not restart on it.
pub const EXIT_CONFIG: u8 = 64;

/// Why a config file was refused.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config file {path}: {source}")]
    Read {
        /// The path given.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Not valid TOML, an unknown key, or a value of the wrong type.
    #[error("{message}")]
    Syntax {
        /// File name, or the origin the caller named.
        origin: String,
        /// One line: `origin:line:column: the parser's message`.
        message: String,
    },
    /// A value outside its allowed range.
    #[error("{key} = {value} is out of range: {allowed}")]
    OutOfRange {
        /// Dotted key path, e.g. `detectors.paper.sigma2[1]`.
        key: String,
        /// The value as given.
        value: String,
        /// The allowed range, in words.
        allowed: String,
    },
    /// A value that is wrong for another reason (a cross-field check, an unknown name).
    #[error("{key}: {message}")]
    Invalid {
        /// Dotted key path.
        key: String,
        /// What is wrong and what would be right.
        message: String,
    },
}

/// Names of the three dimensions, in the order of every per-dimension array.
pub const DIMS: [&str; 3] = ["x", "y", "theta"];

/// A per-dimension array must have exactly three elements (x, y, θ): serde's fixed-size array
/// takes the first three of a longer one and drops the rest silently.
fn exactly_three<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    let v: Vec<f64> = Deserialize::deserialize(d)?;
    <[f64; 3]>::try_from(v.as_slice()).map_err(|_| {
        serde::de::Error::custom(format!(
            "expected exactly 3 numbers (x, y, theta), found {}",
            v.len()
        ))
    })
}

/// The shortest interval of the daemon's loop (ms): below it the idle daemon would spin.
pub const MIN_DAEMON_INTERVAL_MS: f64 = 1.0;

/// One line for a TOML error: `origin:line:column: message` (the parser's own text spans
/// several lines with a source excerpt, which a journal line cannot hold).
fn toml_error_line(text: &str, origin: &str, e: &toml::de::Error) -> String {
    let msg = e.message().trim().replace('\n', " ");
    let Some(span) = e.span() else {
        return format!("{origin}: {msg}");
    };
    // Spans are byte offsets; a non-boundary offset must not panic (it falls back to no line).
    let Some(before) = text.get(..span.start.min(text.len())) else {
        return format!("{origin}: {msg}");
    };
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    // The dotted key, when the error sits in a `key = value` line: the parser's message for a
    // value that failed a check does not name it.
    let line_text = text.lines().nth(line - 1).unwrap_or("");
    let key = line_text
        .split_once('=')
        .map(|(k, _)| k.trim())
        .filter(|k| !k.is_empty() && !k.starts_with('['));
    let table = text
        .lines()
        .take(line - 1)
        .filter_map(|l| {
            let l = l.trim();
            l.starts_with('[')
                .then(|| l.trim_matches(|c| c == '[' || c == ']').trim().to_string())
        })
        .last();
    match (table, key) {
        (Some(t), Some(k)) => format!("{origin}:{line}:{col}: {t}.{k}: {msg}"),
        (None, Some(k)) => format!("{origin}:{line}:{col}: {k}: {msg}"),
        _ => format!("{origin}:{line}:{col}: {msg}"),
    }
}

// ---------------------------------------------------------------------------------------------
// Raw layer: what the file says.

/// The file as written; every section optional except `[robot]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    /// Wheel geometry.
    pub robot: RawRobot,
    /// How the two streams are aligned.
    #[serde(default)]
    pub alignment: RawAlignment,
    /// Detector parameters.
    #[serde(default)]
    pub detectors: RawDetectors,
    /// The daemon: shared-memory domain, services, deadlines.
    #[serde(default)]
    pub daemon: RawDaemon,
    /// Real-time options of the daemon, all off by default.
    #[serde(default)]
    pub realtime: RawRealtime,
}

/// `[realtime]`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawRealtime {
    /// Lock all current and future memory (mlockall).
    pub lock_memory: bool,
    /// SCHED_FIFO priority of the monitor thread, 1 to 99; 0 leaves the default scheduler.
    pub priority: u8,
    /// CPUs the monitor thread may run on; empty: any.
    pub cpu_affinity: Vec<usize>,
    /// Failing to obtain any of the above is an error (exit 70) instead of a warning.
    pub required: bool,
}

/// `[daemon]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawDaemon {
    /// iceoryx2 config file every robot process shares (default: iceoryx2's own lookup).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iceoryx2_config: Option<String>,
    /// Overrides `global.root-path` of the iceoryx2 config.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iceoryx2_root_path: Option<String>,
    /// Overrides `global.prefix` of the iceoryx2 config.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iceoryx2_prefix: Option<String>,
    /// iceoryx2 node name.
    pub node_name: String,
    /// Encoder samples come on this service.
    pub encoder_service: String,
    /// Pose samples come on this service.
    pub pose_service: String,
    /// The safety state goes out on this service.
    pub safety_service: String,
    /// Reset requests come on this service.
    pub reset_service: String,
    /// Diagnostics go out on this service.
    pub status_service: String,
    /// Encoders silent or invalid this long make the state STALE (ms).
    pub encoder_deadline_ms: f64,
    /// Poses silent or invalid this long make the state STALE (ms).
    pub pose_deadline_ms: f64,
    /// While both inputs flow, an observation (one aligned pose interval) must complete this
    /// often, else the state is STALE with the cause `no-evidence` (ms).
    pub observation_deadline_ms: f64,
    /// Where a latched FAULT is persisted so that it survives a restart. Empty: the file
    /// `latch` in `$STATE_DIRECTORY` (systemd's `StateDirectory=`), or nowhere when that is unset.
    pub state_file: String,
    /// Start in FAULT after every start, until a reset (the restart interlock).
    pub restart_interlock: bool,
    /// The safety state is republished at least this often (ms).
    pub heartbeat_ms: f64,
    /// Inputs are polled at least this often, for publishers that never notify (ms).
    pub poll_ms: f64,
    /// Spin on the inputs instead of sleeping in the WaitSet: the wake-up of a sleeping thread
    /// is most of the latency on a VM, so a dedicated core buys it back at 100 % of that core.
    pub busy_poll: bool,
    /// The status service is published this often (ms).
    pub status_ms: f64,
    /// STALE latches until reset (otherwise it clears when fresh valid data flows again).
    pub stale_latches: bool,
    /// A sample stamped further than this in the daemon's future is rejected (ms).
    pub max_future_ms: f64,
    /// A reset request older than this is ignored (ms).
    pub reset_max_age_ms: f64,
    /// The safety state carries the reset acknowledgement bit this long after a reset (ms).
    pub reset_ack_ms: f64,
    /// Subscriber buffer the daemon creates the input services with (samples).
    pub input_buffer: usize,
}

impl Default for RawDaemon {
    fn default() -> Self {
        RawDaemon {
            iceoryx2_config: None,
            iceoryx2_root_path: None,
            iceoryx2_prefix: None,
            node_name: "faultmon".into(),
            encoder_service: "robot/encoders".into(),
            pose_service: "robot/pose".into(),
            safety_service: "faultmon/safety".into(),
            reset_service: "faultmon/reset".into(),
            status_service: "faultmon/status".into(),
            encoder_deadline_ms: 100.0,
            pose_deadline_ms: 500.0,
            observation_deadline_ms: 1000.0,
            state_file: String::new(),
            restart_interlock: false,
            heartbeat_ms: 20.0,
            poll_ms: 10.0,
            busy_poll: false,
            status_ms: 100.0,
            stale_latches: false,
            max_future_ms: 50.0,
            reset_max_age_ms: 5000.0,
            reset_ack_ms: 500.0,
            input_buffer: 256,
        }
    }
}

/// The daemon's settings, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct DaemonConfig {
    /// See [`RawDaemon::iceoryx2_config`].
    pub iceoryx2_config: Option<PathBuf>,
    /// See [`RawDaemon::iceoryx2_root_path`].
    pub iceoryx2_root_path: Option<String>,
    /// See [`RawDaemon::iceoryx2_prefix`].
    pub iceoryx2_prefix: Option<String>,
    /// iceoryx2 node name.
    pub node_name: String,
    /// Encoder service name.
    pub encoder_service: String,
    /// Pose service name.
    pub pose_service: String,
    /// Safety service name.
    pub safety_service: String,
    /// Reset service name.
    pub reset_service: String,
    /// Status service name.
    pub status_service: String,
    /// Encoder deadline (ns).
    pub encoder_deadline_ns: u64,
    /// Pose deadline (ns).
    pub pose_deadline_ns: u64,
    /// Evidence deadline (ns).
    pub observation_deadline_ns: u64,
    /// See [`RawDaemon::state_file`] (`None`: empty in the file).
    pub state_file: Option<PathBuf>,
    /// See [`RawDaemon::restart_interlock`].
    pub restart_interlock: bool,
    /// Heartbeat interval (ns).
    pub heartbeat_ns: u64,
    /// Poll interval (ns).
    pub poll_ns: u64,
    /// See [`RawDaemon::busy_poll`].
    pub busy_poll: bool,
    /// Status interval (ns).
    pub status_ns: u64,
    /// STALE latches until reset.
    pub stale_latches: bool,
    /// Future-stamp tolerance (ns).
    pub max_future_ns: u64,
    /// Oldest reset request accepted (ns).
    pub reset_max_age_ns: u64,
    /// Reset acknowledgement period (ns).
    pub reset_ack_ns: u64,
    /// Input subscriber buffer when the daemon creates the service.
    pub input_buffer: usize,
}

/// `[robot]`: the wheel layout.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawRobot {
    /// `omni4`, `mecanum4`, `differential` or `custom`.
    pub geometry: String,
    /// Presets: wheel radius (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wheel_radius_m: Option<f64>,
    /// `omni4`/`mecanum4`: centre to the front/back axle line (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_length_m: Option<f64>,
    /// `omni4`/`mecanum4`: centre to the left/right wheel line (m); `differential`: half the track.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_width_m: Option<f64>,
    /// `custom`: assume no lateral motion (a differential-like base).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lateral_constrained: Option<bool>,
    /// `custom`: the wheels, in the order of `position_rad`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wheels: Option<Vec<RawWheel>>,
}

/// One `[[robot.wheels]]` entry.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawWheel {
    /// Name for messages and isolation reports.
    pub name: String,
    /// Contact point forward of the centre (m).
    pub x_m: f64,
    /// Contact point left of the centre (m).
    pub y_m: f64,
    /// Drive direction from the robot's x axis (degrees).
    pub heading_deg: f64,
    /// Free roller direction from the drive direction (degrees): 90 omni/plain, ±45 mecanum.
    #[serde(default = "default_roller")]
    pub roller_deg: f64,
    /// Rolling radius (m).
    pub radius_m: f64,
}

fn default_roller() -> f64 {
    90.0
}

/// `[alignment]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawAlignment {
    /// Longest pose interval that yields an observation (ms).
    pub max_pose_interval_ms: f64,
    /// Longest encoder gap inside an interval before the interval is rejected (ms).
    pub max_encoder_gap_ms: f64,
    /// How long an exactly repeated pose is merged into the next interval before it is believed (ms).
    pub repeat_hold_ms: f64,
    /// Fastest plausible wheel rate (rad/s); a faster step rejects the encoder sample.
    pub max_wheel_rate_rad_s: f64,
    /// Encoder samples kept to cover the pose latency.
    pub encoder_history: usize,
    /// Poses that may wait for the encoders to catch up.
    pub pose_queue: usize,
}

impl Default for RawAlignment {
    fn default() -> Self {
        RawAlignment {
            max_pose_interval_ms: 500.0,
            max_encoder_gap_ms: 100.0,
            repeat_hold_ms: 300.0,
            max_wheel_rate_rad_s: 200.0,
            encoder_history: 4096,
            pose_queue: 64,
        }
    }
}

/// `[detectors]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawDetectors {
    /// Detectors whose alarm is a fault: any of `paper`, `window`, `cusum`, `wheel`.
    pub active: Vec<String>,
    /// `[detectors.band]`: the acceptable interval of the mean residual per observation.
    pub band: RawBand,
    /// `[detectors.paper]`.
    pub paper: RawPaper,
    /// `[detectors.window]`.
    pub window: RawWindow,
    /// `[detectors.cusum]`.
    pub cusum: RawCusum,
    /// `[detectors.wheel]`.
    pub wheel: RawWheelSpace,
}

impl Default for RawDetectors {
    fn default() -> Self {
        RawDetectors {
            active: vec!["cusum".into(), "wheel".into()],
            band: RawBand::default(),
            paper: RawPaper::default(),
            window: RawWindow::default(),
            cusum: RawCusum::default(),
            wheel: RawWheelSpace::default(),
        }
    }
}

/// `[detectors.band]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawBand {
    /// μ− per dimension (m, m, rad per observation).
    #[serde(deserialize_with = "exactly_three")]
    pub mu_minus: [f64; 3],
    /// μ+ per dimension.
    #[serde(deserialize_with = "exactly_three")]
    pub mu_plus: [f64; 3],
}

impl Default for RawBand {
    fn default() -> Self {
        RawBand {
            mu_minus: [-0.001; 3],
            mu_plus: [0.001; 3],
        }
    }
}

/// `[detectors.paper]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawPaper {
    /// σ² of one observation per dimension.
    #[serde(deserialize_with = "exactly_three")]
    pub sigma2: [f64; 3],
    /// Fault when P(μ− ≤ μ ≤ μ+) falls below this.
    #[serde(deserialize_with = "exactly_three")]
    pub p_thresh: [f64; 3],
}

impl Default for RawPaper {
    fn default() -> Self {
        RawPaper {
            sigma2: [0.001; 3],
            p_thresh: [0.01; 3],
        }
    }
}

/// `[detectors.window]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawWindow {
    /// Window length (s).
    pub window_s: f64,
    /// Standard deviation of the sum of x over one window in normal driving.
    #[serde(deserialize_with = "exactly_three")]
    pub sum_std: [f64; 3],
    /// Fault when the window's P(μ− ≤ μ ≤ μ+) falls below this.
    #[serde(deserialize_with = "exactly_three")]
    pub p_thresh: [f64; 3],
}

impl Default for RawWindow {
    fn default() -> Self {
        RawWindow {
            window_s: 5.0,
            sum_std: [0.0234, 0.0251, 0.0095],
            p_thresh: [4.6e-6; 3],
        }
    }
}

/// `[detectors.cusum]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawCusum {
    /// Alarm when either one-sided sum exceeds this (m, m, rad).
    #[serde(deserialize_with = "exactly_three")]
    pub threshold: [f64; 3],
}

impl Default for RawCusum {
    fn default() -> Self {
        RawCusum {
            threshold: [0.173, 0.167, 0.069],
        }
    }
}

/// `[detectors.wheel]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawWheelSpace {
    /// Residuals are summed over chunks of this length (s).
    pub chunk_s: f64,
    /// The scale error is regressed over this many chunks.
    pub window_chunks: usize,
    /// A scale error within ±margin is normal.
    pub margin: f64,
    /// Fault when the scale error is this many standard errors beyond the margin.
    pub z: f64,
    /// No verdict until the window holds this much wheel travel (root of sum of squares, m).
    pub min_travel_m: f64,
}

impl Default for RawWheelSpace {
    fn default() -> Self {
        RawWheelSpace {
            chunk_s: 1.0,
            window_chunks: 10,
            margin: 0.05,
            z: 4.83,
            min_travel_m: 0.3,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Validated layer: what the monitor runs on.

/// The wheel layout family.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Geometry {
    /// CoBot-style four omni wheels at the corners.
    Omni4,
    /// Four mecanum wheels.
    Mecanum4,
    /// Two wheels, no lateral motion.
    Differential,
    /// Wheels listed one by one.
    Custom,
}

/// A validated config.
#[derive(Debug, Clone)]
pub struct Config {
    /// Layout family.
    pub geometry: Geometry,
    /// The wheels (presets expanded), in `position_rad` order.
    pub wheels: Vec<WheelSpec>,
    /// The kinematic model with its least-squares inverse.
    pub kinematics: Kinematics,
    /// Alignment limits.
    pub alignment: AlignmentConfig,
    /// Detector parameters.
    pub detectors: DetectorConfig,
    /// Daemon settings.
    pub daemon: DaemonConfig,
    /// Real-time options.
    pub realtime: RawRealtime,
    /// The raw config with every default filled in, for `check-config`.
    pub raw: RawConfig,
}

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

fn dims_positive(key: &str, vals: [f64; 3]) -> Result<[f64; 3], ConfigError> {
    each_dim(
        key,
        vals,
        |v| v.is_finite() && v > 0.0,
        "must be finite and > 0",
    )
}

fn dims_probability(key: &str, vals: [f64; 3]) -> Result<[f64; 3], ConfigError> {
    each_dim(key, vals, |v| v > 0.0 && v < 1.0, "must be > 0 and < 1")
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

impl Config {
    /// Reads and validates a config file.
    pub fn from_file(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Config::from_toml(&text, &path.display().to_string())
    }

    /// Parses and validates TOML text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Config, ConfigError> {
        let raw: RawConfig = toml::from_str(text).map_err(|e| ConfigError::Syntax {
            origin: origin.to_string(),
            message: toml_error_line(text, origin, &e),
        })?;
        Config::validate(raw)
    }

    /// Validates a raw config.
    pub fn validate(raw: RawConfig) -> Result<Config, ConfigError> {
        let (geometry, wheels, lateral) = validate_robot(&raw.robot)?;
        let kinematics = Kinematics::new(&wheels, lateral).map_err(|e| ConfigError::Invalid {
            key: if geometry == Geometry::Custom {
                "robot.wheels"
            } else {
                "robot"
            }
            .to_string(),
            message: e.to_string(),
        })?;
        let alignment = validate_alignment(&raw.alignment)?;
        let detectors = validate_detectors(&raw.detectors)?;
        let daemon = validate_daemon(&raw.daemon, raw.alignment.max_pose_interval_ms)?;
        let realtime = validate_realtime(&raw.realtime)?;
        Ok(Config {
            realtime,
            geometry,
            wheels,
            kinematics,
            alignment,
            detectors,
            daemon,
            raw,
        })
    }

    /// The effective config as TOML (every default written out), with the derived wheel table
    /// as comments.
    pub fn to_effective_toml(&self) -> String {
        let body = toml::to_string(&self.raw).unwrap_or_else(|e| format!("# cannot print: {e}\n"));
        let mut out = String::from("# effective faultmon configuration (defaults filled in)\n");
        out.push_str("# wheels (position_rad order): name  x_m  y_m  heading_deg  roller_deg  radius_m  |  J row (rad per m, m, rad)\n");
        for (w, row) in self.wheels.iter().zip(self.kinematics.jacobian()) {
            out.push_str(&format!(
                "#   {:<12} {:>7.4} {:>7.4} {:>8.2} {:>7.2} {:>7.4}  |  [{:>9.4}, {:>9.4}, {:>9.4}]\n",
                w.name,
                w.x_m,
                w.y_m,
                w.heading_rad.to_degrees(),
                w.roller_rad.to_degrees(),
                w.radius_m,
                row[0],
                row[1],
                row[2]
            ));
        }
        out.push('\n');
        out.push_str(&body);
        out
    }
}

fn validate_robot(r: &RawRobot) -> Result<(Geometry, Vec<WheelSpec>, bool), ConfigError> {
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
        if list.is_empty() || list.len() > crate::kinematics::MAX_WHEELS {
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
        return Ok((geometry, wheels, r.lateral_constrained.unwrap_or(false)));
    }
    no_key("robot.wheels", &r.wheels, g)?;
    no_key("robot.lateral_constrained", &r.lateral_constrained, g)?;
    let radius = need("robot.wheel_radius_m", r.wheel_radius_m, g, 2.0)?;
    let w = need("robot.half_width_m", r.half_width_m, g, MAX_LEN)?;
    Ok(match geometry {
        Geometry::Omni4 => {
            let l = need("robot.half_length_m", r.half_length_m, g, MAX_LEN)?;
            (geometry, presets::omni4(radius, l, w), false)
        }
        Geometry::Mecanum4 => {
            let l = need("robot.half_length_m", r.half_length_m, g, MAX_LEN)?;
            (geometry, presets::mecanum4(radius, l, w), false)
        }
        _ => {
            no_key("robot.half_length_m", &r.half_length_m, g)?;
            (geometry, presets::differential(radius, w), true)
        }
    })
}

fn validate_alignment(a: &RawAlignment) -> Result<AlignmentConfig, ConfigError> {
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
    Ok(AlignmentConfig {
        max_pose_interval_ns,
        max_encoder_gap_ns,
        repeat_hold_ns,
        max_wheel_rate_rad_s,
        encoder_history: a.encoder_history,
        pose_queue: a.pose_queue,
    })
}

fn validate_detectors(d: &RawDetectors) -> Result<DetectorConfig, ConfigError> {
    let mut active = 0u8;
    if d.active.is_empty() {
        return Err(ConfigError::Invalid {
            key: "detectors.active".into(),
            message:
                "at least one detector must be active: \"paper\", \"window\", \"cusum\", \"wheel\""
                    .into(),
        });
    }
    for (i, name) in d.active.iter().enumerate() {
        let kind = DetectorKind::from_name(name).ok_or_else(|| ConfigError::Invalid {
            key: format!("detectors.active[{i}]"),
            message: format!(
                "unknown detector \"{name}\"; one of \"paper\", \"window\", \"cusum\", \"wheel\""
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
        (positive("detectors.wheel.chunk_s", w.chunk_s, 60.0)? * 1e9).round() as u64;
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
    Ok(DetectorConfig {
        active,
        mu_minus,
        mu_plus,
        sigma2: dims_positive("detectors.paper.sigma2", d.paper.sigma2)?,
        p_thresh: dims_probability("detectors.paper.p_thresh", d.paper.p_thresh)?,
        window_ns: (positive("detectors.window.window_s", d.window.window_s, 600.0)? * 1e9).round()
            as u64,
        window_sum_std: dims_positive("detectors.window.sum_std", d.window.sum_std)?,
        window_p_thresh: dims_probability("detectors.window.p_thresh", d.window.p_thresh)?,
        cusum_threshold: dims_positive("detectors.cusum.threshold", d.cusum.threshold)?,
        wheel_chunk_ns,
        wheel_window_chunks: w.window_chunks,
        wheel_margin: w.margin,
        wheel_z: positive("detectors.wheel.z", w.z, 100.0)?,
        wheel_min_travel_m: w.min_travel_m,
    })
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

fn validate_daemon(d: &RawDaemon, max_pose_interval_ms: f64) -> Result<DaemonConfig, ConfigError> {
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
        iceoryx2_config: opt_str("daemon.iceoryx2_config", &d.iceoryx2_config)?.map(PathBuf::from),
        iceoryx2_root_path: opt_str("daemon.iceoryx2_root_path", &d.iceoryx2_root_path)?,
        iceoryx2_prefix: d.iceoryx2_prefix.clone(),
        node_name,
        encoder_service: service_name("daemon.encoder_service", &d.encoder_service)?,
        pose_service: service_name("daemon.pose_service", &d.pose_service)?,
        safety_service: service_name("daemon.safety_service", &d.safety_service)?,
        reset_service: service_name("daemon.reset_service", &d.reset_service)?,
        status_service: service_name("daemon.status_service", &d.status_service)?,
        encoder_deadline_ns,
        pose_deadline_ns,
        observation_deadline_ns,
        state_file,
        restart_interlock: d.restart_interlock,
        heartbeat_ns,
        poll_ns,
        busy_poll: d.busy_poll,
        status_ns: interval_ms("daemon.status_ms", d.status_ms, 60_000.0)?,
        stale_latches: d.stale_latches,
        max_future_ns: ms_to_ns("daemon.max_future_ms", d.max_future_ms, 60_000.0)?,
        reset_max_age_ns: ms_to_ns("daemon.reset_max_age_ms", d.reset_max_age_ms, 3_600_000.0)?,
        reset_ack_ns: interval_ms("daemon.reset_ack_ms", d.reset_ack_ms, 60_000.0)?,
        input_buffer: d.input_buffer,
    })
}

fn validate_realtime(r: &RawRealtime) -> Result<RawRealtime, ConfigError> {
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

impl MonitorSettings for Config {
    fn kinematics(&self) -> &Kinematics {
        &self.kinematics
    }
    fn alignment(&self) -> &AlignmentConfig {
        &self.alignment
    }
    fn detectors(&self) -> &DetectorConfig {
        &self.detectors
    }
}
