//! # faultmon-config — what every faultmon binary shares
//!
//! The TOML config file and its validation, the exit codes, the signal flags, the logging set-up
//! and the command-line helpers: the plumbing the daemon, the ROS 2 adapter, the dashboard and the
//! lab all need, kept apart from the daemon so that none of them depends on another's binary.
//!
//! Two stages, as ripgrep parses arguments: [`raw::RawConfig`] mirrors the file (unknown keys are
//! rejected, omitted keys take the documented defaults) and [`Config`] holds what the monitor
//! runs on, with every cross-field check done and derived values (the kinematic inverse,
//! nanosecond deadlines) computed once. Every error names the key path and the allowed range.
//! `config/faultmon.toml` documents every key; a test keeps it in step with [`raw`].
//!
//! The files: [`raw`] (the serde types, their defaults), `validate/` (every check, one file per
//! section), `effective.rs` (the effective-config printer of `check-config`), [`exit`] (every exit
//! code), [`signals`] (the only code that sees a signal), [`logging`], [`cli`] (argument parsing
//! and the one-line failure report) and [`ipc`] (the iceoryx2 domain of a validated config); this
//! file holds the validated types and the entry points.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod annotated;
pub mod cli;
pub mod exit;
pub mod ipc;
pub mod keys;
pub mod logging;
pub mod signals;

mod effective;
pub mod raw;
mod validate;
pub use validate::is_robot_name;

use raw::*;

use faultmon_core::kinematics::{Kinematics, WheelSpec};
use faultmon_core::params::{
    AlignmentParams, DetectorKind, DetectorParams, HeadingParams, MonitorSettings,
};
use std::path::{Path, PathBuf};
use thiserror::Error;
use validate::{
    validate_alignment, validate_attribution, validate_daemon, validate_detectors, validate_imu,
    validate_realtime, validate_recorder, validate_robot, validate_ros,
};

/// Why a config file was refused.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read (missing, not a regular file, too large, not text).
    #[error("config file: {source}")]
    Read {
        /// The path given.
        path: PathBuf,
        /// The underlying error.
        source: faultmon_client::files::FileError,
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

/// The shortest interval of the daemon's loop (ms): below it the idle daemon would spin.
pub const MIN_DAEMON_INTERVAL_MS: f64 = 1.0;

/// One line for a TOML error: `origin:line:column: message` (the parser's own text spans
/// several lines with a source excerpt, which a journal line cannot hold).
pub(crate) fn toml_error_line(text: &str, origin: &str, e: &toml::de::Error) -> String {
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

/// The daemon's settings, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct DaemonConfig {
    /// The iceoryx2 domain and the service and node names (`iceoryx2_config`,
    /// `iceoryx2_root_path`, `iceoryx2_prefix`, `node_name`, `*_service`): exactly what a client
    /// needs to meet the daemon.
    pub domain: faultmon_client::Domain,
    /// Encoder deadline (ns).
    pub encoder_deadline_ns: u64,
    /// Pose deadline (ns).
    pub pose_deadline_ns: u64,
    /// Evidence deadline (ns).
    pub observation_deadline_ns: u64,
    /// See [`RawDaemon::evidence_floor`].
    pub evidence_floor: f64,
    /// See [`RawDaemon::state_file`] (`None`: empty in the file).
    pub state_file: Option<PathBuf>,
    /// See [`RawDaemon::restart_interlock`].
    pub restart_interlock: bool,
    /// Heartbeat interval (ns): also the loop's one wake-up interval, at which every input is
    /// read (for publishers that never notify) and every deadline checked.
    pub heartbeat_ns: u64,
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

/// The flight recorder's validated settings.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderConfig {
    /// On (and a directory to write to).
    pub enabled: bool,
    /// The directory given (`None`: `$STATE_DIRECTORY/recordings`, resolved at start).
    pub directory: Option<PathBuf>,
    /// Kept before a transition (ns).
    pub pre_ns: u64,
    /// Recorded after it (ns).
    pub post_ns: u64,
    /// Files kept.
    pub max_files: u64,
    /// Bytes kept.
    pub max_bytes: u64,
    /// Entries of each input's ring: (pre + post) × max_input_hz.
    pub input_capacity: usize,
}

impl RecorderConfig {
    /// Where the recordings go when the recorder is on: `directory`, else `recordings` in
    /// systemd's `$STATE_DIRECTORY` (`None`: off, or neither is set). The daemon writes there and
    /// `faultmon-fleet` serves from there: one rule for both.
    pub fn resolved_directory(&self) -> Option<PathBuf> {
        if !self.enabled {
            return None;
        }
        self.directory.clone().or_else(|| {
            std::env::var_os("STATE_DIRECTORY")
                .filter(|s| !s.is_empty())
                .map(|s| PathBuf::from(s).join("recordings"))
        })
    }
}

/// The IMU's validated settings (`[imu]` present with a service).
#[derive(Debug, Clone, PartialEq)]
pub struct ImuConfig {
    /// The service IMU samples come on.
    pub service: String,
    /// Silent or invalid this long: STALE (ns).
    pub deadline_ns: u64,
    /// The gyro's model and the heading test, as the core takes them.
    pub heading: HeadingParams,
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
    pub alignment: AlignmentParams,
    /// Detector parameters.
    pub detectors: DetectorParams,
    /// Daemon settings.
    pub daemon: DaemonConfig,
    /// Real-time options.
    pub realtime: RawRealtime,
    /// The flight recorder.
    pub recorder: RecorderConfig,
    /// The IMU, when one is configured.
    pub imu: Option<ImuConfig>,
    /// The ROS 2 mapping and adapter (validated: every joint names a wheel).
    pub ros: RawRos,
    /// `robot.name` as written (empty: the host's name; see [`Config::robot_name`]).
    pub name: String,
    /// How `faultmon-fleet` joins the fleet (validated).
    pub fleet: raw::RawFleet,
    /// The raw config with every default filled in, for `check-config`.
    pub raw: RawConfig,
}

impl Config {
    /// Reads and validates a config file.
    pub fn from_file(path: &Path) -> Result<Config, ConfigError> {
        let text =
            faultmon_client::files::read_text_bounded(path, faultmon_client::files::cap::CONFIG)
                .map_err(|source| ConfigError::Read {
                    path: path.to_path_buf(),
                    source,
                })?;
        Config::from_toml(&text, &path.display().to_string())
    }

    /// Parses and validates TOML text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Config, ConfigError> {
        // A removed key is named with what to write instead, before the parser would call it
        // merely unknown.
        if let Some(r) = text
            .parse::<toml::Table>()
            .ok()
            .and_then(|t| keys::removed_in(&toml::Value::Table(t)))
        {
            return Err(ConfigError::Invalid {
                key: r.name.to_string(),
                message: format!("this key was removed: {}", r.instead),
            });
        }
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
        let mut daemon = validate_daemon(&raw.daemon, raw.alignment.max_pose_interval_ms)?;
        let attribution = validate_attribution(&raw.detectors.attribution)?;
        let imu = validate_imu(
            &raw.imu,
            &attribution,
            detectors.active,
            raw.alignment.max_pose_interval_ms,
            detectors.cusum_reference_ns,
        )?;
        if let Some(i) = &imu {
            daemon.domain.imu_service = i.service.clone();
        }
        validate::distinct_services(&daemon.domain, imu.is_some())?;
        let realtime = validate_realtime(&raw.realtime)?;
        let ros = validate_ros(&raw, &wheels)?;
        let recorder = validate_recorder(&raw.recorder)?;
        let name = validate::validate_robot_name(&raw.robot.name)?;
        let fleet = validate::validate_fleet(&raw.fleet)?;
        Ok(Config {
            name,
            fleet,
            imu,
            recorder,
            realtime,
            ros,
            geometry,
            wheels,
            kinematics,
            alignment,
            detectors,
            daemon,
            raw,
        })
    }
}

impl Config {
    /// Validates a `[ros]` section for these wheels, as the file's is (the command line's
    /// overrides of the mapping go through here).
    pub fn check_ros(r: &RawRos, wheels: &[WheelSpec]) -> Result<RawRos, ConfigError> {
        validate::validate_ros_mapping(r, wheels)
    }

    /// The robot's name in the fleet: `robot.name`, or where that is empty the host's name
    /// (uname's nodename: no /proc, which a hardened unit hides) with every character a zenoh
    /// key cannot carry made `_` ("robot" when even that is empty). One name for the fleet's
    /// keys, the `/diagnostics` hardware_id and the flight recordings' metadata.
    pub fn robot_name(&self) -> String {
        if !self.name.is_empty() {
            return self.name.clone();
        }
        let uname = rustix::system::uname();
        let host = uname.nodename().to_string_lossy().into_owned();
        let cleaned: String = host
            .trim()
            .chars()
            .take(64)
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        if validate::is_robot_name(&cleaned) {
            cleaned
        } else {
            "robot".to_string()
        }
    }
}

impl MonitorSettings for Config {
    fn kinematics(&self) -> &Kinematics {
        &self.kinematics
    }
    fn alignment(&self) -> &AlignmentParams {
        &self.alignment
    }
    fn detectors(&self) -> &DetectorParams {
        &self.detectors
    }
    fn heading(&self) -> Option<&HeadingParams> {
        self.imu.as_ref().map(|i| &i.heading)
    }
}

/// A motor controller that reads the daemon's config opens the daemon's domain.
impl From<&Config> for faultmon_client::Domain {
    fn from(cfg: &Config) -> Self {
        cfg.daemon.domain.clone()
    }
}
