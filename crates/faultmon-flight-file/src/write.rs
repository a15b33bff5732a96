//! Writing a recording window as an MCAP file.

use super::*;
use faultmon_contract::{ros_flag, ros_reset, RosStatus, Status};
use faultmon_core::monitor::Verdict;
use std::path::Path;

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

fn stop_json(w: &Window) -> Value {
    if w.event.trigger == Trigger::Reset {
        return Value::Null;
    }
    match super::stop_after(w.event.at_ns, w.ros.iter().map(|t| (t.at_ns, &t.value))) {
        None => Value::Null,
        Some(s) => json!({
            "measured_by": "faultmon-ros",
            "started_ns": s.started_ns,
            "complete": s.stopped_ns.is_some(),
            "stopped_ns": s.stopped_ns,
            "time_s": s.stopped_ns.map(|t| t.saturating_sub(s.started_ns) as f64 * 1e-9),
            "after_event_s": s.stopped_ns.map(|t| (t as f64 - w.event.at_ns as f64) * 1e-9),
            "distance_m": s.distance_m.map(num),
            "overdue": s.overdue,
        }),
    }
}

fn event_json(e: &Event, wheels: &[String], stop: Value) -> Value {
    json!({
        "trigger": e.trigger.name(), "at_ns": e.at_ns,
        "from_state": state::name(e.from.state), "state": state::name(e.to.state),
        "cause": e.to.cause, "cause_names": cause::names(e.to.cause, "|"),
        "input_stamp_ns": e.to.input_stamp_ns, "min_probability": num(e.to.min_probability),
        "isolated_wheel": e.isolated_wheel,
        "isolated_wheel_name": usize::try_from(e.isolated_wheel).ok().and_then(|i| wheels.get(i)).map_or("", |s| s.as_str()),
        "scale_error": num(e.scale_error),
        "reset_publisher_id": e.reset.map_or(String::new(), |r| format!("{:032x}", r.publisher)),
        "stop": stop,
    })
}

/// Writes window `w` to `path`; `wall_offset_ns` is wall-clock minus monotonic time (ns).
pub fn write(path: &Path, w: &Window, wall_offset_ns: u64) -> Result<(), FileError> {
    let mut out = Out::create(path, wall_offset_ns)?;
    let cfg = &w.config;
    out.put(topic::CONFIG, w.from_ns, json!({ "toml": cfg.toml }))?;
    for e in &w.encoders {
        out.put(topic::ENCODERS, e.at_ns, encoder_json(e))?;
    }
    for e in &w.poses {
        out.put(topic::POSES, e.at_ns, pose_json(e))?;
    }
    for e in &w.imu {
        out.put(topic::IMU, e.at_ns, imu_json(e))?;
    }
    for e in &w.resets {
        out.put(topic::RESETS, e.at_ns, reset_json(e))?;
    }
    for e in &w.states {
        let mut v = state_json(&e.value);
        v["order"] = json!(e.order);
        out.put(topic::SAFETY, e.at_ns, v)?;
    }
    for e in &w.statuses {
        out.put(topic::STATUS, e.at_ns, status_json(e, cfg.wheels.len()))?;
    }
    for e in &w.ros {
        out.put(topic::ROS, e.at_ns, ros_json(e))?;
    }
    for e in &w.verdicts {
        out.put(topic::OBSERVATIONS, e.at_ns, observation_json(e, cfg))?;
    }
    out.put(
        topic::EVENT,
        w.event.at_ns,
        event_json(&w.event, &cfg.wheels, stop_json(w)),
    )?;
    out.put(topic::WINDOW, w.to_ns, window_json(w))?;
    out.finish(metadata(w, wall_offset_ns))
}

/// The file being written: its channels, and the messages' sequence and clock.
struct Out {
    writer: mcap::Writer<std::io::BufWriter<std::fs::File>>,
    ids: BTreeMap<&'static str, u16>,
    seq: u32,
    wall_offset_ns: u64,
}

impl Out {
    /// Creates `path` with every channel and its schema.
    fn create(path: &Path, wall_offset_ns: u64) -> Result<Out, FileError> {
        let f = std::io::BufWriter::new(std::fs::File::create(path)?);
        // Uncompressed: the daemon's binary carries no compression codec (C code), and a file
        // must not depend on which features a build happened to unify.
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("faultmon ", env!("CARGO_PKG_VERSION")))
            .create(f)?;
        let mut ids = BTreeMap::new();
        let sch = schemas();
        for t in topic::ALL {
            let (name, text) = &sch[t];
            let schema = writer.add_schema(name, "jsonschema", text.as_bytes())?;
            ids.insert(t, writer.add_channel(schema, t, "json", &BTreeMap::new())?);
        }
        Ok(Out {
            writer,
            ids,
            seq: 0,
            wall_offset_ns,
        })
    }

    /// One message on channel `t`, logged at monotonic time `at`.
    fn put(&mut self, t: &str, at: u64, v: Value) -> Result<(), FileError> {
        self.seq = self.seq.wrapping_add(1);
        let data = serde_json::to_vec(&v).map_err(std::io::Error::other)?;
        let time = at.wrapping_add(self.wall_offset_ns);
        self.writer.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: self.ids[t],
                sequence: self.seq,
                log_time: time,
                publish_time: time,
            },
            &data,
        )?;
        Ok(())
    }

    fn finish(mut self, meta: BTreeMap<String, String>) -> Result<(), FileError> {
        self.writer.write_metadata(&mcap::records::Metadata {
            name: "faultmon".into(),
            metadata: meta,
        })?;
        self.writer.finish()?;
        Ok(())
    }
}

fn encoder_json(e: &Timed<EncoderSample>) -> Value {
    let s = &e.value;
    let n = (s.wheel_count as usize).min(MAX_WIRE_WHEELS);
    json!({
        "order": e.order, "arrival_ns": e.at_ns, "stamp_ns": s.stamp_ns, "seq": s.seq,
        "wheel_count": s.wheel_count, "reserved": s._reserved,
        "position_rad": nums(&s.position_rad[..n]),
    })
}

fn pose_json(e: &Timed<PoseSample>) -> Value {
    let p = &e.value;
    json!({
        "order": e.order, "arrival_ns": e.at_ns, "stamp_ns": p.stamp_ns, "seq": p.seq,
        "x_m": num(p.x_m), "y_m": num(p.y_m), "theta_rad": num(p.theta_rad),
        "flags": p.flags, "reserved": p._reserved,
    })
}

fn imu_json(e: &Timed<ImuSample>) -> Value {
    let s = &e.value;
    json!({
        "order": e.order, "arrival_ns": e.at_ns, "stamp_ns": s.stamp_ns, "seq": s.seq,
        "angular_velocity_rad_s": nums(&s.angular_velocity_rad_s),
        "linear_acceleration_m_s2": nums(&s.linear_acceleration_m_s2),
        "flags": s.flags, "reserved": s._reserved,
    })
}

fn reset_json(e: &Timed<ResetRecord>) -> Value {
    let r = &e.value;
    json!({
        "order": e.order, "arrival_ns": e.at_ns, "stamp_ns": r.request.stamp_ns, "seq": r.request.seq,
        "publisher_id": format!("{:032x}", r.publisher), "accepted": r.accepted,
    })
}

fn status_json(e: &Timed<Status>, wheels: usize) -> Value {
    let s = &e.value;
    json!({
        "stamp_ns": s.stamp_ns, "seq": s.seq, "state": s.state, "cause": s.cause, "n": s.n,
        "mean": nums(&s.mean), "p_paper": nums(&s.p_paper), "p_window": nums(&s.p_window),
        "cusum": nums(&s.cusum),
        "wheel_scale_error": nums(&s.wheel_scale_error[..wheels.min(MAX_WIRE_WHEELS)]),
        "wheel_z": nums(&s.wheel_z[..wheels.min(MAX_WIRE_WHEELS)]),
        "isolated_wheel": s.isolated_wheel, "encoder_rate_hz": num(s.encoder_rate_hz),
        "pose_rate_hz": num(s.pose_rate_hz), "counters": counters_json(&s.counters),
        "no_evidence_reason": s.no_evidence_reason,
    })
}

fn ros_json(e: &Timed<RosStatus>) -> Value {
    let s = &e.value;
    json!({
        "arrival_ns": e.at_ns, "stamp_ns": s.stamp_ns, "seq": s.seq,
        "flags": s.flags, "flag_names": ros_flag::names(s.flags, "|"),
        "stop_started_ns": s.stop_started_ns,
        "last_stop_time_s": num(s.last_stop_time_s),
        "last_stop_distance_m": num(s.last_stop_distance_m),
        "stops": s.stops, "stops_overdue": s.stops_overdue,
        "resets_requested": s.resets_requested, "resets_confirmed": s.resets_confirmed,
        "last_reset_at_ns": s.last_reset_at_ns,
        "last_reset_caller": s.last_reset_caller_text(),
        "last_reset_outcome": ros_reset::NAMES.get(s.last_reset_outcome as usize).copied().unwrap_or("unknown"),
        "problem": s.problem(),
    })
}

fn observation_json(e: &Timed<Verdict>, cfg: &RecordedConfig) -> Value {
    let d = &cfg.detectors;
    let v = &e.value;
    let wh = &v.wheels[..cfg.wheels.len().min(v.wheels.len())];
    json!({
        "order": e.order, "made_ns": e.at_ns, "t0_ns": v.observation.t0_ns, "t1_ns": v.observation.t1_ns,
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
    })
}

fn window_json(w: &Window) -> Value {
    json!({
        "from_ns": w.from_ns, "to_ns": w.to_ns, "daemon_start_ns": w.daemon_start_ns,
        "complete_history": w.complete_history, "ring_overwrites": w.ring_overwrites,
        "counters_at_close": counters_json(&w.counters_at_close),
        "messages": {
            "encoders": w.encoders.len(), "poses": w.poses.len(), "imu": w.imu.len(),
            "resets": w.resets.len(), "ros": w.ros.len(),
            "safety": w.states.len(), "status": w.statuses.len(), "observations": w.verdicts.len(),
        },
    })
}

/// What a fleet searches its recordings by (Foxglove's metadata search): which robot, why, which
/// wheel, how far off, when, with which config; and the clocks.
fn metadata(w: &Window, wall_offset_ns: u64) -> BTreeMap<String, String> {
    let cfg = &w.config;
    let e = &w.event;
    let wheel = usize::try_from(e.isolated_wheel)
        .ok()
        .and_then(|i| cfg.wheels.get(i))
        .cloned()
        .unwrap_or_default();
    let scale_error = if e.scale_error.is_finite() && e.isolated_wheel >= 0 {
        format!("{:.4}", e.scale_error)
    } else {
        String::new()
    };
    [
        ("trigger", e.trigger.name().to_string()),
        ("wall_clock_offset_ns", wall_offset_ns.to_string()),
        (
            "clock",
            "message fields: CLOCK_MONOTONIC of the robot computer (ns); log times: that + wall_clock_offset_ns (UTC)".to_string(),
        ),
        ("faultmon_version", env!("CARGO_PKG_VERSION").to_string()),
        ("robot", cfg.robot.clone()),
        ("state", state::name(e.to.state).to_string()),
        ("cause", cause::names(e.to.cause, "|")),
        ("wheel", wheel),
        ("scale_error", scale_error),
        (
            "stop_unix_ns",
            e.at_ns.wrapping_add(wall_offset_ns).to_string(),
        ),
        ("config_hash", cfg.fingerprint.clone()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

// ---------------------------------------------------------------------------------------------
// Reading back.
