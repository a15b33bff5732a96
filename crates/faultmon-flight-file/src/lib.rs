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

use faultmon_config::Config;
use faultmon_contract::{
    cause, counter, state, EncoderSample, ImuSample, PoseSample, ResetRequest, SafetyState,
    MAX_WIRE_WHEELS, STATUS_COUNTERS,
};
use faultmon_core::params::DetectorParams;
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
    /// The ROS 2 adapter's statuses as they arrived (the stop path, every stop measured, the
    /// resets asked for over ROS 2 with their callers); empty without `faultmon-ros`.
    pub const ROS: &str = "/faultmon/ros";
    /// All of them.
    pub const ALL: [&str; 11] = [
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
        ROS,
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
    /// The robot's name (`robot.name`, else the host's).
    pub robot: String,
    /// [`Config::fingerprint`].
    pub fingerprint: String,
}

impl RecordedConfig {
    /// Of `cfg`.
    pub fn of(cfg: &Config) -> RecordedConfig {
        RecordedConfig {
            toml: cfg.to_effective_toml(),
            detectors: cfg.detectors.clone(),
            wheels: cfg.kinematics.names().to_vec(),
            robot: cfg.robot_name(),
            fingerprint: cfg.fingerprint(),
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

/// Every channel: its topic, its schema's title, and its fields with their JSON types (`int`,
/// `num`, `nums`, `ints`, `str`, `bool`, `obj`, or a schema of its own).
#[allow(clippy::type_complexity)]
const SCHEMAS: [(&str, &str, &[(&str, &str)]); 11] = [
    (
        topic::ENCODERS,
        "faultmon.EncoderSample",
        &[
            ("arrival_ns", "int"),
            ("order", "int"),
            ("stamp_ns", "int"),
            ("seq", "int"),
            ("wheel_count", "int"),
            ("reserved", "int"),
            ("position_rad", "nums"),
        ],
    ),
    (
        topic::POSES,
        "faultmon.PoseSample",
        &[
            ("arrival_ns", "int"),
            ("order", "int"),
            ("stamp_ns", "int"),
            ("seq", "int"),
            ("x_m", "num"),
            ("y_m", "num"),
            ("theta_rad", "num"),
            ("flags", "int"),
            ("reserved", "int"),
        ],
    ),
    (
        topic::IMU,
        "faultmon.ImuSample",
        &[
            ("arrival_ns", "int"),
            ("order", "int"),
            ("stamp_ns", "int"),
            ("seq", "int"),
            ("angular_velocity_rad_s", "nums"),
            ("linear_acceleration_m_s2", "nums"),
            ("flags", "int"),
            ("reserved", "int"),
        ],
    ),
    (
        topic::RESETS,
        "faultmon.ResetRequest",
        &[
            ("arrival_ns", "int"),
            ("order", "int"),
            ("stamp_ns", "int"),
            ("seq", "int"),
            ("publisher_id", "str"),
            ("accepted", "bool"),
        ],
    ),
    (
        topic::SAFETY,
        "faultmon.SafetyState",
        &[
            ("order", "int"),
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
    (
        topic::STATUS,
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
    (
        topic::OBSERVATIONS,
        "faultmon.Observation",
        &[
            ("order", "int"),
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
                r#"{"type":"array","items":{"type":"boolean"},"description":"per wheel: the wheel test evaluated it this observation"}"#,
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
    (
        topic::EVENT,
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
            (
                "stop",
                r#"{"type":["object","null"],"description":"the stop that followed, as faultmon-ros measured it; null: no adapter status in the window, or a reset"}"#,
            ),
        ],
    ),
    (
        topic::ROS,
        "faultmon.RosStatus",
        &[
            ("arrival_ns", "int"),
            ("stamp_ns", "int"),
            ("seq", "int"),
            ("flags", "int"),
            ("flag_names", "str"),
            ("stop_started_ns", "int"),
            ("last_stop_time_s", "num"),
            ("last_stop_distance_m", "num"),
            ("stops", "int"),
            ("stops_overdue", "int"),
            ("resets_requested", "int"),
            ("resets_confirmed", "int"),
            ("last_reset_at_ns", "int"),
            ("last_reset_caller", "str"),
            ("last_reset_outcome", "str"),
            ("problem", "str"),
        ],
    ),
    (topic::CONFIG, "faultmon.Config", &[("toml", "str")]),
    (
        topic::WINDOW,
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
];

/// The fields channel `topic`'s schema declares (`None`: not one of faultmon's channels): what
/// every message on it carries, no more and no less.
pub fn schema_fields(topic: &str) -> Option<Vec<&'static str>> {
    SCHEMAS
        .iter()
        .find(|(t, _, _)| *t == topic)
        .map(|(_, _, fields)| fields.iter().map(|(k, _)| *k).collect())
}

fn schemas() -> BTreeMap<&'static str, (&'static str, String)> {
    SCHEMAS
        .iter()
        .map(|&(t, title, fields)| (t, (title, schema(title, fields))))
        .collect()
}

/// A stop as the ROS 2 adapter measured it, found for an event in the adapter's statuses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StopSeen {
    /// When motion became not allowed (the adapter's lock engaged; ns).
    pub started_ns: u64,
    /// When every wheel was still (ns; `None`: not within the window).
    pub stopped_ns: Option<u64>,
    /// What the wheels rolled meanwhile (m).
    pub distance_m: Option<f64>,
    /// The stop was past `ros.adapter.stop_timeout_s` at the window's end, not complete.
    pub overdue: bool,
}

/// The stop that followed an event at `at_ns`, from the adapter's statuses `(arrival, status)`
/// in arrival order: the first stop completed at or after the event; else, the one still
/// running at the window's end; `None` without statuses, or when motion was allowed again
/// without a stop (a reset, a short STALE).
pub fn stop_after<'a>(
    at_ns: u64,
    statuses: impl IntoIterator<Item = (u64, &'a faultmon_contract::RosStatus)>,
) -> Option<StopSeen> {
    use faultmon_contract::ros_flag;
    let mut last = None;
    for (arrival, s) in statuses {
        if arrival < at_ns {
            continue;
        }
        // While a stop runs, the last stop's time is the one before it.
        if s.flags & ros_flag::STOPPING == 0 && s.last_stop_time_s.is_finite() {
            let stopped = s
                .stop_started_ns
                .saturating_add((s.last_stop_time_s * 1e9) as u64);
            if stopped >= at_ns {
                return Some(StopSeen {
                    started_ns: s.stop_started_ns,
                    stopped_ns: Some(stopped),
                    distance_m: Some(s.last_stop_distance_m),
                    overdue: false,
                });
            }
        }
        last = Some(*s);
    }
    let s = last?;
    (s.flags & ros_flag::STOPPING != 0).then_some(StopSeen {
        started_ns: s.stop_started_ns,
        stopped_ns: None,
        distance_m: None,
        overdue: s.flags & ros_flag::STOP_OVERDUE != 0,
    })
}

/// The trigger named as in the files.
pub fn trigger_of(name: &str) -> Option<Trigger> {
    [Trigger::Fault, Trigger::Stale, Trigger::Reset]
        .into_iter()
        .find(|t| t.name() == name)
}

pub mod mcap_read;
mod read;
mod record;
mod write;

pub use read::{read, Input, Recorded};
pub use record::{Event, ResetRecord, Timed, Trigger, Window};
pub use write::write;

#[cfg(test)]
mod tests {
    use super::*;
    use faultmon_contract::{ros_flag, RosStatus};

    const S: u64 = 1_000_000_000;

    fn st(started: u64, last: Option<f64>, flags: u32) -> RosStatus {
        RosStatus {
            stop_started_ns: started,
            last_stop_time_s: last.unwrap_or(f64::NAN),
            last_stop_distance_m: last.map_or(f64::NAN, |_| 0.1),
            flags,
            ..RosStatus::default()
        }
    }

    #[test]
    fn a_stop_completed_before_the_event_is_not_its_stop() {
        // An earlier stop (started at 1 s, done at 1.2 s) is still the "last stop" after the
        // event at 5 s; the event's own stop runs at the window's end, overdue.
        let earlier = st(S, Some(0.2), 0);
        let running = st(
            5 * S,
            Some(0.2),
            ros_flag::STOPPING | ros_flag::STOP_OVERDUE,
        );
        let seen = stop_after(
            5 * S,
            [(2 * S, &earlier), (6 * S, &earlier), (7 * S, &running)],
        );
        assert_eq!(
            seen,
            Some(StopSeen {
                started_ns: 5 * S,
                stopped_ns: None,
                distance_m: None,
                overdue: true
            })
        );
    }

    #[test]
    fn the_first_stop_completed_after_the_event_is_taken() {
        let done = st(5 * S, Some(0.25), 0);
        let seen = stop_after(5 * S, [(5 * S + 300_000_000, &done)]).expect("a stop");
        assert_eq!(seen.stopped_ns, Some(5 * S + 250_000_000));
        // No status after the event, or motion allowed again without a stop: none.
        assert_eq!(stop_after(5 * S, [(4 * S, &done)]), None);
        assert_eq!(stop_after(5 * S, [(6 * S, &st(0, None, 0))]), None);
    }
}
