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
//! [`read`] reads a file back (for `faultmon replay --recording`); [`write`] and [`read`] share
//! the channel names and field names below, so they cannot drift apart.

use super::{Event, ResetRecord, Trigger, Window};
use crate::config::{Config, DetectorConfig};
use crate::contract::{
    cause, counter, state, EncoderSample, ImuSample, PoseSample, ResetRequest, SafetyState,
    MAX_WIRE_WHEELS, STATUS_COUNTERS,
};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;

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
    pub detectors: DetectorConfig,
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

fn counters_json(c: &[u64; STATUS_COUNTERS]) -> Value {
    let mut m = serde_json::Map::new();
    for (k, v) in COUNTER_NAMES.iter().zip(c) {
        m.insert((*k).to_string(), json!(v));
    }
    Value::Object(m)
}

fn state_json(s: &SafetyState) -> Value {
    json!({
        "stamp_ns": s.stamp_ns, "seq": s.seq, "input_stamp_ns": s.input_stamp_ns,
        "state": s.state, "state_name": state::name(s.state),
        "cause": s.cause, "cause_names": cause::names(s.cause, "|"),
        "min_probability": num(s.min_probability),
    })
}

fn event_json(e: &Event, wheels: &[String]) -> Value {
    json!({
        "trigger": e.trigger.name(), "at_ns": e.at_ns,
        "from_state": state::name(e.from.state), "state": state::name(e.to.state),
        "cause": e.to.cause, "cause_names": cause::names(e.to.cause, "|"),
        "input_stamp_ns": e.to.input_stamp_ns, "min_probability": num(e.to.min_probability),
        "isolated_wheel": e.isolated_wheel,
        "isolated_wheel_name": usize::try_from(e.isolated_wheel).ok().and_then(|i| wheels.get(i)).map_or("", |s| s.as_str()),
        "scale_error": num(e.scale_error),
        "reset_publisher_id": e.reset.map_or(String::new(), |r| format!("{:032x}", r.publisher)),
    })
}

/// Writes window `w` to `path`; `wall_offset_ns` is wall-clock minus monotonic time (ns).
pub fn write(path: &Path, w: &Window, wall_offset_ns: u64) -> Result<(), FileError> {
    let f = std::io::BufWriter::new(std::fs::File::create(path)?);
    // Uncompressed: the daemon's binary carries no compression codec (C code), and a file
    // must not depend on which features a build happened to unify.
    let mut out = mcap::WriteOptions::new()
        .compression(None)
        .profile("")
        .library(concat!("faultmon ", env!("CARGO_PKG_VERSION")))
        .create(f)?;
    let mut ids = BTreeMap::new();
    let sch = schemas();
    for t in topic::ALL {
        let (name, text) = &sch[t];
        let schema = out.add_schema(name, "jsonschema", text.as_bytes())?;
        ids.insert(t, out.add_channel(schema, t, "json", &BTreeMap::new())?);
    }
    let mut seq = 0u32;
    let mut put =
        |out: &mut mcap::Writer<_>, t: &str, at: u64, v: Value| -> Result<(), FileError> {
            seq = seq.wrapping_add(1);
            let data = serde_json::to_vec(&v).map_err(std::io::Error::other)?;
            out.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: ids[t],
                    sequence: seq,
                    log_time: at.wrapping_add(wall_offset_ns),
                    publish_time: at.wrapping_add(wall_offset_ns),
                },
                &data,
            )?;
            Ok(())
        };
    let cfg = &w.config;
    put(
        &mut out,
        topic::CONFIG,
        w.from_ns,
        json!({ "toml": cfg.toml }),
    )?;
    for e in &w.encoders {
        let s = &e.value;
        let n = (s.wheel_count as usize).min(MAX_WIRE_WHEELS);
        put(
            &mut out,
            topic::ENCODERS,
            e.at_ns,
            json!({
                "arrival_ns": e.at_ns, "stamp_ns": s.stamp_ns, "seq": s.seq,
                "wheel_count": s.wheel_count, "reserved": s._reserved,
                "position_rad": nums(&s.position_rad[..n]),
            }),
        )?;
    }
    for e in &w.poses {
        let p = &e.value;
        put(
            &mut out,
            topic::POSES,
            e.at_ns,
            json!({
                "arrival_ns": e.at_ns, "stamp_ns": p.stamp_ns, "seq": p.seq,
                "x_m": num(p.x_m), "y_m": num(p.y_m), "theta_rad": num(p.theta_rad),
                "flags": p.flags, "reserved": p._reserved,
            }),
        )?;
    }
    for e in &w.imu {
        let s = &e.value;
        put(
            &mut out,
            topic::IMU,
            e.at_ns,
            json!({
                "arrival_ns": e.at_ns, "stamp_ns": s.stamp_ns, "seq": s.seq,
                "angular_velocity_rad_s": nums(&s.angular_velocity_rad_s),
                "linear_acceleration_m_s2": nums(&s.linear_acceleration_m_s2),
                "flags": s.flags, "reserved": s._reserved,
            }),
        )?;
    }
    for e in &w.resets {
        let r = &e.value;
        put(
            &mut out,
            topic::RESETS,
            e.at_ns,
            json!({
                "arrival_ns": e.at_ns, "stamp_ns": r.request.stamp_ns, "seq": r.request.seq,
                "publisher_id": format!("{:032x}", r.publisher), "accepted": r.accepted,
            }),
        )?;
    }
    for e in &w.states {
        put(&mut out, topic::SAFETY, e.at_ns, state_json(&e.value))?;
    }
    for e in &w.statuses {
        let s = &e.value;
        put(
            &mut out,
            topic::STATUS,
            e.at_ns,
            json!({
                "stamp_ns": s.stamp_ns, "seq": s.seq, "state": s.state, "cause": s.cause, "n": s.n,
                "mean": nums(&s.mean), "p_paper": nums(&s.p_paper), "p_window": nums(&s.p_window),
                "cusum": nums(&s.cusum),
                "wheel_scale_error": nums(&s.wheel_scale_error[..cfg.wheels.len().min(MAX_WIRE_WHEELS)]),
                "wheel_z": nums(&s.wheel_z[..cfg.wheels.len().min(MAX_WIRE_WHEELS)]),
                "isolated_wheel": s.isolated_wheel, "encoder_rate_hz": num(s.encoder_rate_hz),
                "pose_rate_hz": num(s.pose_rate_hz), "counters": counters_json(&s.counters),
                "no_evidence_reason": s.no_evidence_reason,
            }),
        )?;
    }
    let d = &cfg.detectors;
    let nw = cfg.wheels.len();
    for e in &w.verdicts {
        let v = &e.value;
        let wh = &v.wheels[..nw.min(v.wheels.len())];
        put(
            &mut out,
            topic::OBSERVATIONS,
            e.at_ns,
            json!({
                "made_ns": e.at_ns, "t0_ns": v.observation.t0_ns, "t1_ns": v.observation.t1_ns,
                "residual": nums(&v.observation.residual),
                "paper_p": nums(&v.paper.map(|x| x.p)), "paper_p_thresh": nums(&d.p_thresh),
                "window_p": nums(&v.window.map(|x| x.p)), "window_p_thresh": nums(&d.window_p_thresh),
                "cusum": nums(&v.cusum.map(|x| x.upper.max(x.lower))),
                "cusum_threshold": nums(&d.cusum_threshold),
                "wheel_evaluated": wh.iter().map(|x| x.evaluated).collect::<Vec<_>>(),
                "wheel_scale_error": nums(&wh.iter().map(|x| x.scale_error).collect::<Vec<_>>()),
                "wheel_ci_low": nums(&wh.iter().map(|x| x.ci_low).collect::<Vec<_>>()),
                "wheel_ci_high": nums(&wh.iter().map(|x| x.ci_high).collect::<Vec<_>>()),
                "wheel_margin": num(d.wheel_margin),
                "wheel_z_excess": nums(&wh.iter().map(|x| x.z_excess).collect::<Vec<_>>()),
                "wheel_z": num(d.wheel_z),
                "wheel_seq": nums(&wh.iter().map(|x| x.seq).collect::<Vec<_>>()),
                "wheel_seq_threshold": num(d.wheel_seq_threshold),
                "fired": v.fired, "fault": v.fault, "cause": v.cause,
                "min_probability": num(v.min_probability),
            }),
        )?;
    }
    put(
        &mut out,
        topic::EVENT,
        w.event.at_ns,
        event_json(&w.event, &cfg.wheels),
    )?;
    put(
        &mut out,
        topic::WINDOW,
        w.to_ns,
        json!({
            "from_ns": w.from_ns, "to_ns": w.to_ns, "daemon_start_ns": w.daemon_start_ns,
            "complete_history": w.complete_history, "ring_overwrites": w.ring_overwrites,
            "counters_at_close": counters_json(&w.counters_at_close),
            "messages": {
                "encoders": w.encoders.len(), "poses": w.poses.len(), "imu": w.imu.len(),
                "resets": w.resets.len(),
                "safety": w.states.len(), "status": w.statuses.len(), "observations": w.verdicts.len(),
            },
        }),
    )?;
    let mut meta = BTreeMap::new();
    meta.insert("trigger".to_string(), w.event.trigger.name().to_string());
    meta.insert(
        "wall_clock_offset_ns".to_string(),
        wall_offset_ns.to_string(),
    );
    meta.insert(
        "clock".to_string(),
        "message fields: CLOCK_MONOTONIC of the robot computer (ns); log times: that + wall_clock_offset_ns (UTC)".to_string(),
    );
    meta.insert(
        "faultmon_version".to_string(),
        env!("CARGO_PKG_VERSION").to_string(),
    );
    out.write_metadata(&mcap::records::Metadata {
        name: "faultmon".into(),
        metadata: meta,
    })?;
    out.finish()?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Reading back.

/// One input of a recording, by arrival.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Input {
    /// An encoder sample.
    Encoder(EncoderSample),
    /// A pose sample.
    Pose(PoseSample),
    /// An IMU sample.
    Imu(ImuSample),
    /// A reset request.
    Reset(ResetRecord),
}

/// A recording read back.
#[derive(Debug, Clone)]
pub struct Recorded {
    /// The effective config it was made with.
    pub config_toml: String,
    /// The inputs, by arrival (`(arrival_ns, input)`).
    pub inputs: Vec<(u64, Input)>,
    /// The safety states the daemon published.
    pub states: Vec<SafetyState>,
    /// The transition.
    pub trigger: String,
    /// When it happened.
    pub event_at_ns: u64,
    /// The state published at it.
    pub event_state: String,
    /// The cause bits published at it.
    pub event_cause: u32,
    /// The input stamp of that publication.
    pub event_input_stamp_ns: u64,
    /// The window's start.
    pub from_ns: u64,
    /// The daemon's start.
    pub daemon_start_ns: u64,
    /// Whether the window holds every input since the statistics were last cleared.
    pub complete_history: bool,
}

fn get<'a>(v: &'a Value, k: &str, t: &str, i: usize) -> Result<&'a Value, FileError> {
    v.get(k).ok_or_else(|| FileError::Message {
        topic: t.into(),
        index: i,
        msg: format!("no field {k}"),
    })
}

fn u(v: &Value, k: &str, t: &str, i: usize) -> Result<u64, FileError> {
    get(v, k, t, i)?.as_u64().ok_or_else(|| FileError::Message {
        topic: t.into(),
        index: i,
        msg: format!("{k} is not an unsigned integer"),
    })
}

fn f(v: &Value, t: &str, i: usize) -> Result<f64, FileError> {
    match v {
        Value::Number(n) => n.as_f64(),
        Value::String(s) if s == "NaN" => Some(f64::NAN),
        Value::String(s) if s == "Infinity" => Some(f64::INFINITY),
        Value::String(s) if s == "-Infinity" => Some(f64::NEG_INFINITY),
        _ => None,
    }
    .ok_or_else(|| FileError::Message {
        topic: t.into(),
        index: i,
        msg: format!("{v} is not a number"),
    })
}

fn fk(v: &Value, k: &str, t: &str, i: usize) -> Result<f64, FileError> {
    f(get(v, k, t, i)?, t, i)
}

fn u32k(v: &Value, k: &str, t: &str, i: usize) -> Result<u32, FileError> {
    u32::try_from(u(v, k, t, i)?).map_err(|_| FileError::Message {
        topic: t.into(),
        index: i,
        msg: format!("{k} exceeds 32 bits"),
    })
}

/// Reads a recording written by [`write`].
pub fn read(path: &Path) -> Result<Recorded, FileError> {
    let buf = faultmon_client::files::read_bounded(path, faultmon_client::files::cap::BAG_FILE)
        .map_err(std::io::Error::from)?;
    let mut by_topic: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    let mut bad: Option<FileError> = None;
    crate::mcap_read::for_each_message(&buf, |m| {
        if bad.is_some() || !topic::ALL.contains(&m.topic) {
            // Another program's channel (a file merged with other data): not ours to read.
            return;
        }
        let index = by_topic.get(m.topic).map_or(0, Vec::len);
        match serde_json::from_slice::<Value>(m.data) {
            Ok(v) => by_topic.entry(m.topic.to_string()).or_default().push(v),
            Err(e) => {
                bad = Some(FileError::Message {
                    topic: m.topic.to_string(),
                    index,
                    msg: format!("not JSON: {e}"),
                })
            }
        }
    })?;
    if let Some(e) = bad {
        return Err(e);
    }
    let take = |t: &'static str| by_topic.get(t).cloned().ok_or(FileError::Missing(t));
    // A stream without a message in the window has no message to show its channel by.
    let all = |t: &'static str| by_topic.get(t).cloned().unwrap_or_default();
    let config = take(topic::CONFIG)?;
    let config_toml = config
        .first()
        .and_then(|c| c.get("toml"))
        .and_then(Value::as_str)
        .ok_or(FileError::Missing(topic::CONFIG))?
        .to_string();
    let mut inputs = Vec::new();
    for (i, v) in all(topic::ENCODERS).iter().enumerate() {
        let t = topic::ENCODERS;
        let mut s = EncoderSample {
            stamp_ns: u(v, "stamp_ns", t, i)?,
            seq: u(v, "seq", t, i)?,
            wheel_count: u32k(v, "wheel_count", t, i)?,
            _reserved: u32k(v, "reserved", t, i)?,
            position_rad: [0.0; MAX_WIRE_WHEELS],
        };
        let pos = get(v, "position_rad", t, i)?
            .as_array()
            .ok_or_else(|| FileError::Message {
                topic: t.into(),
                index: i,
                msg: "position_rad is not an array".into(),
            })?;
        for (k, p) in pos.iter().take(MAX_WIRE_WHEELS).enumerate() {
            s.position_rad[k] = f(p, t, i)?;
        }
        inputs.push((u(v, "arrival_ns", t, i)?, 0u8, Input::Encoder(s)));
    }
    for (i, v) in all(topic::POSES).iter().enumerate() {
        let t = topic::POSES;
        let p = PoseSample {
            stamp_ns: u(v, "stamp_ns", t, i)?,
            seq: u(v, "seq", t, i)?,
            x_m: fk(v, "x_m", t, i)?,
            y_m: fk(v, "y_m", t, i)?,
            theta_rad: fk(v, "theta_rad", t, i)?,
            flags: u32k(v, "flags", t, i)?,
            _reserved: u32k(v, "reserved", t, i)?,
        };
        inputs.push((u(v, "arrival_ns", t, i)?, 1, Input::Pose(p)));
    }
    for (i, v) in all(topic::RESETS).iter().enumerate() {
        let t = topic::RESETS;
        let publisher = get(v, "publisher_id", t, i)?
            .as_str()
            .and_then(|s| u128::from_str_radix(s, 16).ok())
            .unwrap_or(0);
        let r = ResetRecord {
            request: ResetRequest {
                stamp_ns: u(v, "stamp_ns", t, i)?,
                seq: u(v, "seq", t, i)?,
            },
            publisher,
            accepted: get(v, "accepted", t, i)?.as_bool().unwrap_or(false),
        };
        inputs.push((u(v, "arrival_ns", t, i)?, 3, Input::Reset(r)));
    }
    for (i, v) in all(topic::IMU).iter().enumerate() {
        let t = topic::IMU;
        let three = |k: &str| -> Result<[f64; 3], FileError> {
            let a = get(v, k, t, i)?
                .as_array()
                .filter(|a| a.len() == 3)
                .ok_or_else(|| FileError::Message {
                    topic: t.into(),
                    index: i,
                    msg: format!("{k} is not an array of 3 numbers"),
                })?;
            Ok([f(&a[0], t, i)?, f(&a[1], t, i)?, f(&a[2], t, i)?])
        };
        let s = ImuSample {
            stamp_ns: u(v, "stamp_ns", t, i)?,
            seq: u(v, "seq", t, i)?,
            angular_velocity_rad_s: three("angular_velocity_rad_s")?,
            linear_acceleration_m_s2: three("linear_acceleration_m_s2")?,
            flags: u32k(v, "flags", t, i)?,
            _reserved: u32k(v, "reserved", t, i)?,
        };
        inputs.push((u(v, "arrival_ns", t, i)?, 2, Input::Imu(s)));
    }
    // The daemon drains encoders, then poses, then the IMU, then resets at each wake-up: at equal arrival
    // times that is the order they were processed in. The sort is stable within a stream.
    inputs.sort_by_key(|(at, k, _)| (*at, *k));
    let mut states = Vec::new();
    for (i, v) in all(topic::SAFETY).iter().enumerate() {
        let t = topic::SAFETY;
        states.push(SafetyState {
            stamp_ns: u(v, "stamp_ns", t, i)?,
            seq: u(v, "seq", t, i)?,
            input_stamp_ns: u(v, "input_stamp_ns", t, i)?,
            state: u32k(v, "state", t, i)?,
            cause: u32k(v, "cause", t, i)?,
            min_probability: fk(v, "min_probability", t, i)?,
        });
    }
    let ev = take(topic::EVENT)?;
    let e = ev.first().ok_or(FileError::Missing(topic::EVENT))?;
    let t = topic::EVENT;
    let win = take(topic::WINDOW)?;
    let w = win.first().ok_or(FileError::Missing(topic::WINDOW))?;
    let s = |k: &str| e.get(k).and_then(Value::as_str).unwrap_or("").to_string();
    Ok(Recorded {
        config_toml,
        inputs: inputs.into_iter().map(|(a, _, x)| (a, x)).collect(),
        states,
        trigger: s("trigger"),
        event_at_ns: u(e, "at_ns", t, 0)?,
        event_state: s("state"),
        event_cause: u32k(e, "cause", t, 0)?,
        event_input_stamp_ns: u(e, "input_stamp_ns", t, 0)?,
        from_ns: u(w, "from_ns", topic::WINDOW, 0)?,
        daemon_start_ns: u(w, "daemon_start_ns", topic::WINDOW, 0)?,
        complete_history: w
            .get("complete_history")
            .and_then(Value::as_bool)
            .unwrap_or(false),
    })
}

/// The trigger named as in the files.
pub fn trigger_of(name: &str) -> Option<Trigger> {
    [Trigger::Fault, Trigger::Stale, Trigger::Reset]
        .into_iter()
        .find(|t| t.name() == name)
}
