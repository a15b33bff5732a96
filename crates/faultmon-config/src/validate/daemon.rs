//! The daemon section: the domain, the deadlines and intervals, the state file; real-time options.

use super::*;

pub(crate) fn validate_daemon(
    d: &RawDaemon,
    max_pose_interval_ms: f64,
) -> Result<DaemonConfig, ConfigError> {
    let heartbeat_ns = interval_ms("daemon.heartbeat_ms", d.heartbeat_ms, 1000.0)?;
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
    let state_file = state_file(&d.state_file)?;
    if !(1..=65_536).contains(&d.input_buffer) {
        return Err(out_of_range(
            "daemon.input_buffer",
            d.input_buffer,
            "between 1 and 65536 samples",
        ));
    }
    let domain = domain(d)?;
    Ok(DaemonConfig {
        domain,
        encoder_deadline_ns,
        pose_deadline_ns,
        observation_deadline_ns,
        evidence_floor: d.evidence_floor,
        state_file,
        restart_interlock: d.restart_interlock,
        heartbeat_ns,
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

/// The iceoryx2 domain and the service names: the prefix and root path as file names allow.
fn domain(d: &RawDaemon) -> Result<faultmon_client::Domain, ConfigError> {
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
    let node_name = service_name("daemon.node_name", &d.node_name)?;
    Ok(faultmon_client::Domain {
        iceoryx2_config: opt_str("daemon.iceoryx2_config", &d.iceoryx2_config)?.map(PathBuf::from),
        root_path: opt_str("daemon.iceoryx2_root_path", &d.iceoryx2_root_path)?,
        prefix: d.iceoryx2_prefix.clone(),
        node_name,
        service_prefix: service_prefix(&d.service_prefix)?,
        encoder_service: service_name("daemon.encoder_service", &d.encoder_service)?,
        pose_service: service_name("daemon.pose_service", &d.pose_service)?,
        // The daemon subscribes to it only with [imu]; `Config::validate` sets it from there.
        imu_service: faultmon_client::Domain::default().imu_service,
    })
}

/// `daemon.state_file`: empty (`$STATE_DIRECTORY/latch`, or none) or an absolute file path.
fn state_file(path: &str) -> Result<Option<PathBuf>, ConfigError> {
    if path.is_empty() {
        Ok(None)
    } else if !path.starts_with('/')
        || path.len() > 4000
        || path.chars().any(|c| c.is_control())
        || path.ends_with('/')
    {
        Err(out_of_range(
            "daemon.state_file",
            format!("{:?}", path),
            "empty ($STATE_DIRECTORY/latch) or an absolute file path",
        ))
    } else {
        Ok(Some(PathBuf::from(path)))
    }
}

/// The daemon's own services' common part: every name made from it must be a valid service
/// name, so it is checked with the longest leaf appended.
fn service_prefix(prefix: &str) -> Result<String, ConfigError> {
    const KEY: &str = "daemon.service_prefix";
    if let Some(message) = faultmon_client::service_prefix_problem(prefix) {
        return Err(ConfigError::Invalid {
            key: KEY.into(),
            message,
        });
    }
    for (leaf, _) in faultmon_client::OWN_SERVICES {
        service_name(KEY, &format!("{prefix}/{leaf}"))?;
    }
    Ok(prefix.to_string())
}

/// Every service of the domain must have a name of its own: two that share one meet as one
/// iceoryx2 service of two payload types, which the daemon could only refuse when it opens it.
/// The daemon's own are distinct by construction (one prefix, distinct leaves); an input must
/// not take one of their names.
pub(crate) fn distinct_services(d: &faultmon_client::Domain, imu: bool) -> Result<(), ConfigError> {
    let mut inputs = vec![
        ("daemon.encoder_service", d.encoder_service.as_str()),
        ("daemon.pose_service", d.pose_service.as_str()),
    ];
    if imu {
        inputs.push(("imu.service", d.imu_service.as_str()));
    }
    for (i, (key, name)) in inputs.iter().enumerate() {
        if let Some((other, _)) = inputs[..i].iter().find(|(_, n)| n == name) {
            return Err(ConfigError::Invalid {
                key: (*key).to_string(),
                message: format!(
                    "{name:?} is already the name of {other}: every service needs a name of its own (they carry different types)"
                ),
            });
        }
        if let Some((leaf, what)) = faultmon_client::OWN_SERVICES
            .iter()
            .find(|(leaf, _)| d.own_service(leaf) == *name)
        {
            return Err(ConfigError::Invalid {
                key: (*key).to_string(),
                message: format!(
                    "{name:?} is the daemon's own service for {what} (daemon.service_prefix + \"/{leaf}\"): every service needs a name of its own"
                ),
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
