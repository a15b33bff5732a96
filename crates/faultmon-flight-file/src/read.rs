//! Reading a recording back.

use super::*;
use std::path::Path;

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
    /// The stop that followed the event, as the ROS 2 adapter measured it (files without the
    /// adapter, or older files: `None`).
    pub stop: Option<super::StopSeen>,
    /// The reset requests over ROS 2 in the window, from the adapter's statuses: (arrival ns,
    /// caller GUID, outcome name), one per request the statuses show.
    pub ros_resets: Vec<(u64, String, String)>,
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

/// A message's number in the engine's stream; 0 when the file predates it.
fn order(v: &Value, t: &str, i: usize) -> Result<u64, FileError> {
    match v.get("order") {
        None => Ok(0),
        Some(_) => u(v, "order", t, i),
    }
}

/// Reads a recording written by [`write()`](super::write()).
pub fn read(path: &Path) -> Result<Recorded, FileError> {
    let by_topic = messages(path)?;
    let take = |t: &'static str| by_topic.get(t).cloned().ok_or(FileError::Missing(t));
    // A stream without a message in the window has no message to show its channel by.
    let all = |t: &'static str| by_topic.get(t).map_or(&[][..], Vec::as_slice);
    let config = take(topic::CONFIG)?;
    let config_toml = config
        .first()
        .and_then(|c| c.get("toml"))
        .and_then(Value::as_str)
        .ok_or(FileError::Missing(topic::CONFIG))?
        .to_string();
    let mut inputs = Vec::new();
    encoders(all(topic::ENCODERS), &mut inputs)?;
    poses(all(topic::POSES), &mut inputs)?;
    resets(all(topic::RESETS), &mut inputs)?;
    imu(all(topic::IMU), &mut inputs)?;
    // The engine's numbers give the order it took the inputs in. A file written before they were
    // kept has none (all 0): then by arrival, and at equal arrival in the order the daemon of
    // that time drained its inputs (encoders, poses, IMU, resets); stable within a stream.
    inputs.sort_by_key(|(order, at, k, _)| (*order, *at, *k));
    let states = states(all(topic::SAFETY))?;
    let ev = take(topic::EVENT)?;
    let e = ev.first().ok_or(FileError::Missing(topic::EVENT))?;
    let t = topic::EVENT;
    let win = take(topic::WINDOW)?;
    let w = win.first().ok_or(FileError::Missing(topic::WINDOW))?;
    let s = |k: &str| e.get(k).and_then(Value::as_str).unwrap_or("").to_string();
    let stop = stop(e)?;
    let ros_resets = ros_resets(all(topic::ROS))?;
    Ok(Recorded {
        config_toml,
        inputs: inputs.into_iter().map(|(_, a, _, x)| (a, x)).collect(),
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
        stop,
        ros_resets,
    })
}

/// Every message of faultmon's channels, parsed, by topic.
fn messages(path: &Path) -> Result<BTreeMap<String, Vec<Value>>, FileError> {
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
    match bad {
        Some(e) => Err(e),
        None => Ok(by_topic),
    }
}

/// An input with its engine number, arrival and drain rank (for files without numbers).
type Read = (u64, u64, u8, Input);

fn encoders(msgs: &[Value], inputs: &mut Vec<Read>) -> Result<(), FileError> {
    for (i, v) in msgs.iter().enumerate() {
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
        inputs.push((
            order(v, t, i)?,
            u(v, "arrival_ns", t, i)?,
            0u8,
            Input::Encoder(s),
        ));
    }
    Ok(())
}

fn poses(msgs: &[Value], inputs: &mut Vec<Read>) -> Result<(), FileError> {
    for (i, v) in msgs.iter().enumerate() {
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
        inputs.push((
            order(v, t, i)?,
            u(v, "arrival_ns", t, i)?,
            1,
            Input::Pose(p),
        ));
    }
    Ok(())
}

fn resets(msgs: &[Value], inputs: &mut Vec<Read>) -> Result<(), FileError> {
    for (i, v) in msgs.iter().enumerate() {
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
        inputs.push((
            order(v, t, i)?,
            u(v, "arrival_ns", t, i)?,
            3,
            Input::Reset(r),
        ));
    }
    Ok(())
}

fn imu(msgs: &[Value], inputs: &mut Vec<Read>) -> Result<(), FileError> {
    for (i, v) in msgs.iter().enumerate() {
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
        inputs.push((order(v, t, i)?, u(v, "arrival_ns", t, i)?, 2, Input::Imu(s)));
    }
    Ok(())
}

fn states(msgs: &[Value]) -> Result<Vec<SafetyState>, FileError> {
    let mut states = Vec::new();
    for (i, v) in msgs.iter().enumerate() {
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
    Ok(states)
}

/// The stop after the event, as the ROS 2 adapter measured it.
fn stop(e: &Value) -> Result<Option<super::StopSeen>, FileError> {
    let t = topic::EVENT;
    Ok(match e.get("stop") {
        None | Some(Value::Null) => None,
        Some(v) => Some(super::StopSeen {
            started_ns: u(v, "started_ns", t, 0)?,
            stopped_ns: v.get("stopped_ns").and_then(Value::as_u64),
            distance_m: v
                .get("distance_m")
                .filter(|d| !d.is_null())
                .map(|d| f(d, t, 0))
                .transpose()?,
            overdue: v.get("overdue").and_then(Value::as_bool).unwrap_or(false),
        }),
    })
}

/// The reset requests over ROS 2, from the adapter's statuses.
fn ros_resets(msgs: &[Value]) -> Result<Vec<(u64, String, String)>, FileError> {
    let mut ros_resets = Vec::new();
    let mut requested: Option<u64> = None;
    for (i, v) in msgs.iter().enumerate() {
        let t = topic::ROS;
        let n = u(v, "resets_requested", t, i)?;
        let text = |k: &str| v.get(k).and_then(Value::as_str).unwrap_or("").to_string();
        let at = u(v, "last_reset_at_ns", t, i)?;
        if requested.is_some_and(|k| n > k) {
            ros_resets.push((at, text("last_reset_caller"), text("last_reset_outcome")));
        } else if let Some(last) = ros_resets.last_mut().filter(|l| l.0 == at) {
            // The daemon's answer to a request passed to it comes in a later status.
            last.2 = text("last_reset_outcome");
        }
        requested = Some(n);
    }
    Ok(ros_resets)
}
