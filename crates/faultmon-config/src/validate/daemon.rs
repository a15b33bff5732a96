//! The daemon section: the domain, the deadlines and intervals, the state file; real-time options.

use super::*;

pub(crate) fn validate_daemon(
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
                &format!("must be ≥ {MIN_STATUS_MS} and ≤ 60000 (each status interval publishes six services and checks the domain's files: at 1 ms the idle daemon took half a core)"),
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
pub(crate) fn distinct_services(d: &faultmon_client::Domain, imu: bool) -> Result<(), ConfigError> {
    let all = d.services();
    // The IMU's name counts only when an IMU is configured (it is last in the list).
    let named = &all[..all.len() - usize::from(!imu)];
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
    // Services without a key of their own travel beside another, under its name + a suffix.
    let derived = [
        (
            d.gyro_bias_service(),
            "the gyro-bias service (daemon.heading_service + \"/bias\")",
        ),
        (
            d.ros_status_service(),
            "the ROS 2 adapter's status service (daemon.status_service + \"/ros\")",
        ),
    ];
    for (service, what) in &derived {
        if let Some((key, _)) = named.iter().find(|(_, n)| *n == service) {
            return Err(ConfigError::Invalid {
                key: (*key).to_string(),
                message: format!("{service:?} is {what}: every service needs a name of its own"),
            });
        }
    }
    Ok(())
}

pub(crate) fn validate_realtime(r: &RawRealtime) -> Result<RawRealtime, ConfigError> {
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
