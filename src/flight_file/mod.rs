//! A recording as a file: standard MCAP, one channel per stream, JSON messages each with its
//! JSON Schema, so that Foxglove lists the channels and plots any field against time without
//! code. Log times are wall-clock (UTC, ns: what Foxglove's timeline shows): the daemon's
//! CLOCK_MONOTONIC instant of each message (arrival for inputs, the stamp for what the daemon
//! published) plus the offset the metadata record `faultmon` gives (`wall_clock_offset_ns`).
//! Every field inside the messages stays on the daemon's monotonic clock, as it was.
//!
//! Non-finite numbers, which JSON cannot carry, are written as the strings `"NaN"`,
//! `"Infinity"` and `"-Infinity"`: a sample that arrived with a NaN is kept as it arrived.
//!
//! The daemon's recorder writes files ([`write()`], `write.rs`); the lab reads them back for
//! `faultmon-lab replay --recording` ([`read()`], `read.rs`). Both share the channel names, field
//! names and schemas of this file, so they cannot drift apart.

use crate::config::{Config, DetectorParams};
use crate::daemon::recorder::Trigger;
use faultmon_contract::{
    cause, counter, state, EncoderSample, ImuSample, PoseSample, ResetRequest, SafetyState,
    MAX_WIRE_WHEELS, STATUS_COUNTERS,
};
use serde_json::{json, Value};
use std::collections::BTreeMap;

/// The channels, in the order they are created.
pub mod topic {
    /// Raw encoder samples as they arrived.
    pub const ENCODERS: &str = "/faultmon/encoders";
    /// Raw pose samples as they arrived.
    pub const POSES: &str = "/faultmon/poses";
    /// Raw IMU samples as they arrived (with `[imu]`).
    pub const IMU: &str = "/faultmon/imu";
    /// Reset requests as they arrived, with their publisher.
    pub const RESETS: &str = "/faultmon/resets";
    /// Every safety state published.
    pub const SAFETY: &str = "/faultmon/safety";
    /// Every status published.
    pub const STATUS: &str = "/faultmon/status";
    /// The statistics of every observation, against their thresholds.
    pub const OBSERVATIONS: &str = "/faultmon/observations";
    /// The transition (or reset) the recording is about.
    pub const EVENT: &str = "/faultmon/event";
    /// The effective config, once.
    pub const CONFIG: &str = "/faultmon/config";
    /// What the file covers, and the counters when it closed.
    pub const WINDOW: &str = "/faultmon/window";
    /// All of them.
    pub const ALL: [&str; 10] = [
        ENCODERS,
        POSES,
        IMU,
        RESETS,
        SAFETY,
        STATUS,
        OBSERVATIONS,
        EVENT,
        CONFIG,
        WINDOW,
    ];
}

/// The names of the status counters, in index order (README, "Status service").
pub const COUNTER_NAMES: [&str; STATUS_COUNTERS] = [
    "encoder_accepted",
    "encoder_rejected",
    "encoder_lost",
    "pose_accepted",
    "pose_rejected",
    "pose_lost",
    "observations",
    "intervals_rejected",
    "pose_repeats",
    "pose_discontinuities",
    "restarts",
    "resets",
    "resets_ignored",
    "future_stamps",
    "reloads",
    "reloads_refused",
    "seq_rejected",
    "pose_queue_overflow",
    "intervals_too_long",
    "intervals_encoder_gap",
    "intervals_no_coverage",
    "latch_write_failures",
];
const _: () = assert!(counter::LATCH_WRITE_FAILURES == STATUS_COUNTERS - 1);

/// What a recording says about the config it was made with.
#[derive(Debug, Clone)]
pub struct RecordedConfig {
    /// The effective config (`faultmon check-config`'s output).
    pub toml: String,
    /// The thresholds, for the observation messages.
    pub detectors: DetectorParams,
    /// Wheel names.
    pub wheels: Vec<String>,
}

impl RecordedConfig {
    /// Of `cfg`.
    pub fn of(cfg: &Config) -> RecordedConfig {
        RecordedConfig {
            toml: cfg.to_effective_toml(),
            detectors: cfg.detectors.clone(),
            wheels: cfg.kinematics.names().to_vec(),
        }
    }
}

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file system.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The MCAP layer.
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A message that is not what faultmon writes.
    #[error("{topic} message {index}: {msg}")]
    Message {
        /// The channel.
        topic: String,
        /// 0-based index on it.
        index: usize,
        /// What is wrong.
        msg: String,
    },
    /// A channel faultmon always writes is missing: not a faultmon recording.
    #[error("no {0} channel: not a faultmon flight recording")]
    Missing(&'static str),
}

fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else if v.is_nan() {
        json!("NaN")
    } else if v > 0.0 {
        json!("Infinity")
    } else {
        json!("-Infinity")
    }
}

fn nums(v: &[f64]) -> Value {
    Value::Array(v.iter().map(|x| num(*x)).collect())
}

const NUMBER: &str = r#"{"type":["number","string"],"description":"non-finite values are the strings NaN, Infinity, -Infinity"}"#;

fn schema(title: &str, fields: &[(&str, &str)]) -> String {
    let props: Vec<String> = fields
        .iter()
        .map(|(k, t)| {
            let t = match *t {
                "int" => r#"{"type":"integer"}"#.to_string(),
                "num" => NUMBER.to_string(),
                "nums" => format!(r#"{{"type":"array","items":{NUMBER}}}"#),
                "ints" => r#"{"type":"array","items":{"type":"integer"}}"#.to_string(),
                "str" => r#"{"type":"string"}"#.to_string(),
                "bool" => r#"{"type":"boolean"}"#.to_string(),
                "obj" => r#"{"type":"object"}"#.to_string(),
                other => other.to_string(),
            };
            format!(r#""{k}":{t}"#)
        })
        .collect();
    format!(
        r#"{{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"{title}","type":"object","properties":{{{}}}}}"#,
        props.join(",")
    )
}

fn schemas() -> BTreeMap<&'static str, (&'static str, String)> {
    let mut m = BTreeMap::new();
    m.insert(
        topic::ENCODERS,
        (
            "faultmon.EncoderSample",
            schema(
                "faultmon.EncoderSample",
                &[
                    ("arrival_ns", "int"),
                    ("stamp_ns", "int"),
                    ("seq", "int"),
                    ("wheel_count", "int"),
                    ("reserved", "int"),
                    ("position_rad", "nums"),
                ],
            ),
        ),
    );
    m.insert(
        topic::POSES,
        (
            "faultmon.PoseSample",
            schema(
                "faultmon.PoseSample",
                &[
                    ("arrival_ns", "int"),
                    ("stamp_ns", "int"),
                    ("seq", "int"),
                    ("x_m", "num"),
                    ("y_m", "num"),
                    ("theta_rad", "num"),
                    ("flags", "int"),
                    ("reserved", "int"),
                ],
            ),
        ),
    );
    m.insert(
        topic::IMU,
        (
            "faultmon.ImuSample",
            schema(
                "faultmon.ImuSample",
                &[
                    ("arrival_ns", "int"),
                    ("stamp_ns", "int"),
                    ("seq", "int"),
                    ("angular_velocity_rad_s", "nums"),
                    ("linear_acceleration_m_s2", "nums"),
                    ("flags", "int"),
                    ("reserved", "int"),
                ],
            ),
        ),
    );
    m.insert(
        topic::RESETS,
        (
            "faultmon.ResetRequest",
            schema(
                "faultmon.ResetRequest",
                &[
                    ("arrival_ns", "int"),
                    ("stamp_ns", "int"),
                    ("seq", "int"),
                    ("publisher_id", "str"),
                    ("accepted", "bool"),
                ],
            ),
        ),
    );
    m.insert(
        topic::SAFETY,
        (
            "faultmon.SafetyState",
            schema(
                "faultmon.SafetyState",
                &[
                    ("stamp_ns", "int"),
                    ("seq", "int"),
                    ("input_stamp_ns", "int"),
                    ("state", "int"),
                    ("state_name", "str"),
                    ("cause", "int"),
                    ("cause_names", "str"),
                    ("min_probability", "num"),
                ],
            ),
        ),
    );
    m.insert(
        topic::STATUS,
        (
            "faultmon.Status",
            schema(
                "faultmon.Status",
                &[
                    ("stamp_ns", "int"),
                    ("seq", "int"),
                    ("state", "int"),
                    ("cause", "int"),
                    ("n", "int"),
                    ("mean", "nums"),
                    ("p_paper", "nums"),
                    ("p_window", "nums"),
                    ("cusum", "nums"),
                    ("wheel_scale_error", "nums"),
                    ("wheel_z", "nums"),
                    ("isolated_wheel", "int"),
                    ("encoder_rate_hz", "num"),
                    ("pose_rate_hz", "num"),
                    ("counters", "obj"),
                    ("no_evidence_reason", "int"),
                ],
            ),
        ),
    );
    m.insert(
        topic::OBSERVATIONS,
        (
            "faultmon.Observation",
            schema(
                "faultmon.Observation",
                &[
                    ("made_ns", "int"),
                    ("t0_ns", "int"),
                    ("t1_ns", "int"),
                    ("residual", "nums"),
                    ("paper_p", "nums"),
                    ("paper_p_thresh", "nums"),
                    ("window_p", "nums"),
                    ("window_p_thresh", "nums"),
                    ("cusum", "nums"),
                    ("cusum_threshold", "nums"),
                    (
                        "wheel_evaluated",
                        r#"{"type":"array","items":{"type":"boolean"}}"#,
                    ),
                    ("wheel_scale_error", "nums"),
                    ("wheel_ci_low", "nums"),
                    ("wheel_ci_high", "nums"),
                    ("wheel_margin", "num"),
                    ("wheel_z_excess", "nums"),
                    ("wheel_z", "num"),
                    ("wheel_seq", "nums"),
                    ("wheel_seq_threshold", "num"),
                    ("fired", "int"),
                    ("fault", "bool"),
                    ("cause", "int"),
                    ("min_probability", "num"),
                ],
            ),
        ),
    );
    m.insert(
        topic::EVENT,
        (
            "faultmon.Event",
            schema(
                "faultmon.Event",
                &[
                    ("trigger", "str"),
                    ("at_ns", "int"),
                    ("from_state", "str"),
                    ("state", "str"),
                    ("cause", "int"),
                    ("cause_names", "str"),
                    ("input_stamp_ns", "int"),
                    ("min_probability", "num"),
                    ("isolated_wheel", "int"),
                    ("isolated_wheel_name", "str"),
                    ("scale_error", "num"),
                    ("reset_publisher_id", "str"),
                ],
            ),
        ),
    );
    m.insert(
        topic::CONFIG,
        (
            "faultmon.Config",
            schema("faultmon.Config", &[("toml", "str")]),
        ),
    );
    m.insert(
        topic::WINDOW,
        (
            "faultmon.Window",
            schema(
                "faultmon.Window",
                &[
                    ("from_ns", "int"),
                    ("to_ns", "int"),
                    ("daemon_start_ns", "int"),
                    ("complete_history", "bool"),
                    ("ring_overwrites", "int"),
                    ("counters_at_close", "obj"),
                    ("messages", "obj"),
                ],
            ),
        ),
    );
    m
}

/// The trigger named as in the files.
pub fn trigger_of(name: &str) -> Option<Trigger> {
    [Trigger::Fault, Trigger::Stale, Trigger::Reset]
        .into_iter()
        .find(|t| t.name() == name)
}

mod read;
mod write;

pub use read::{read, Input, Recorded};
pub use write::write;
