//! `[ros]`: the ROS 2 mapping (one for bags and live topics) and the adapter's settings.

use super::*;

/// `[ros]` of a file, and the refusal of its old home `[ros]`.
pub(crate) fn validate_ros(raw: &RawConfig, wheels: &[WheelSpec]) -> Result<RawRos, ConfigError> {
    if raw.recording.is_some() {
        return Err(ConfigError::Invalid {
            key: "recording.ros".into(),
            message: "the ROS 2 mapping is now [ros], read by the bag readers and the live adapter alike (the same keys): rename [recording.ros] to [ros] and [recording.ros.joints] to [ros.joints]".into(),
        });
    }
    validate_ros_mapping(&raw.ros, wheels)
}

pub(crate) fn validate_ros_mapping(
    ros: &RawRos,
    wheels: &[WheelSpec],
) -> Result<RawRos, ConfigError> {
    let name = |key: &str, v: &str| -> Result<(), ConfigError> {
        if v.len() > 200 || v.chars().any(|c| c.is_control()) {
            return Err(out_of_range(
                key,
                format!("{v:?}"),
                "a name of at most 200 printable characters",
            ));
        }
        Ok(())
    };
    for (key, v) in [
        ("ros.joint_states_topic", &ros.joint_states_topic),
        ("ros.pose_topic", &ros.pose_topic),
        ("ros.tf_static_topic", &ros.tf_static_topic),
        ("ros.map_frame", &ros.map_frame),
        ("ros.base_frame", &ros.base_frame),
    ] {
        name(key, v)?;
        if v.is_empty() {
            return Err(out_of_range(key, "\"\"", "a non-empty name"));
        }
    }
    name("ros.odom_topic", &ros.odom_topic)?;
    name("ros.imu_topic", &ros.imu_topic)?;
    for (wheel, joint) in &ros.joints {
        let key = format!("ros.joints.{wheel}");
        if !wheels.iter().any(|w| &w.name == wheel) {
            let names: Vec<&str> = wheels.iter().map(|w| w.name.as_str()).collect();
            return Err(ConfigError::Invalid {
                key,
                message: format!("no wheel is named {wheel:?}; the wheels are {names:?}"),
            });
        }
        name(&key, joint)?;
        if joint.is_empty() {
            return Err(out_of_range(key, "\"\"", "a non-empty joint name"));
        }
    }
    validate_adapter(&ros.adapter)?;
    Ok(ros.clone())
}

/// `v` within `[lo, hi]`, else the key with `allowed`.
fn range(key: &str, v: f64, lo: f64, hi: f64, allowed: &str) -> Result<(), ConfigError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(out_of_range(key, v, allowed))
    }
}

fn validate_adapter(a: &RawRosAdapter) -> Result<(), ConfigError> {
    validate_adapter_names(a)?;
    validate_adapter_rates(a)?;
    validate_adapter_resets(a)?;
    validate_adapter_stops(a)?;
    if a.use_sim_time {
        return Err(ConfigError::Invalid {
            key: "ros.adapter.use_sim_time".into(),
            message: "simulated time (Gazebo's /clock) is not supported: the contract's stamps are the robot computer's monotonic clock, and sim-time stamps are never forwarded as if they were; run the simulation on the system clock (use_sim_time false), or feed faultmon from the simulator over shared memory".into(),
        });
    }
    Ok(())
}

/// The adapter's names: its topics and services (absolute ROS 2 names), its node, its DDS domain.
fn validate_adapter_names(a: &RawRosAdapter) -> Result<(), ConfigError> {
    let topic = |key: &str, v: &str| -> Result<(), ConfigError> {
        let ok = v.starts_with('/')
            && v.len() > 1
            && v.len() <= 200
            && !v.ends_with('/')
            && !v.contains("//")
            && v[1..].split('/').all(|p| {
                !p.is_empty()
                    && !p.starts_with(|c: char| c.is_ascii_digit())
                    && p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            });
        if ok {
            Ok(())
        } else {
            Err(out_of_range(
                key,
                format!("{v:?}"),
                "an absolute ROS 2 name: /a/b, each part letters, digits and _ (not starting with a digit)",
            ))
        }
    };
    topic("ros.adapter.lock_topic", &a.lock_topic)?;
    topic("ros.adapter.diagnostics_topic", &a.diagnostics_topic)?;
    topic("ros.adapter.reset_service", &a.reset_service)?;
    topic("ros.adapter.stop_topic", &a.stop_topic)?;
    topic("ros.adapter.twist_mux_node", &a.twist_mux_node)?;
    topic("ros.adapter.base_command_topic", &a.base_command_topic)?;
    for t in &a.rearm_inputs {
        topic("ros.adapter.rearm_inputs", t)?;
    }
    if a.namespace != "/" {
        topic("ros.adapter.namespace", &a.namespace)?;
    }
    let node_ok = !a.node_name.is_empty()
        && a.node_name.len() <= 100
        && !a.node_name.starts_with(|c: char| c.is_ascii_digit())
        && a.node_name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_');
    if !node_ok {
        return Err(out_of_range(
            "ros.adapter.node_name",
            format!("{:?}", a.node_name),
            "letters, digits and _, not starting with a digit, at most 100",
        ));
    }
    if !(-1..=232).contains(&a.domain_id) {
        return Err(out_of_range(
            "ros.adapter.domain_id",
            a.domain_id,
            "0 to 232, or -1 for $ROS_DOMAIN_ID",
        ));
    }
    Ok(())
}

/// How often it publishes, how it frames services, and the clock it trusts.
fn validate_adapter_rates(a: &RawRosAdapter) -> Result<(), ConfigError> {
    range(
        "ros.adapter.lock_rate_hz",
        a.lock_rate_hz,
        20.0,
        1000.0,
        "must be ≥ 20 and ≤ 1000 (twist_mux locks when the lock's messages stop for its timeout)",
    )?;
    range(
        "ros.adapter.diagnostics_rate_hz",
        a.diagnostics_rate_hz,
        0.2,
        50.0,
        "must be ≥ 0.2 and ≤ 50",
    )?;
    if !["enhanced", "cyclone", "basic"].contains(&a.service_mapping.as_str()) {
        return Err(out_of_range(
            "ros.adapter.service_mapping",
            format!("{:?}", a.service_mapping),
            "\"enhanced\" (rmw_fastrtps_cpp, rmw_connextdds), \"cyclone\" (rmw_cyclonedds_cpp) or \"basic\"",
        ));
    }
    range(
        "ros.adapter.clock_step_ms",
        a.clock_step_ms,
        1.0,
        10_000.0,
        "must be ≥ 1 and ≤ 10000",
    )?;
    range(
        "ros.adapter.state_timeout_ms",
        a.state_timeout_ms,
        10.0,
        1000.0,
        "must be ≥ 10 and ≤ 1000",
    )?;
    Ok(())
}

/// Who may reset over ROS 2, and the enclave that says so.
fn validate_adapter_resets(a: &RawRosAdapter) -> Result<(), ConfigError> {
    match a.reset.as_str() {
        "disabled" | "unauthenticated" => {}
        "sros2" if a.security_enclave.is_empty() => {
            return Err(ConfigError::Invalid {
                key: "ros.adapter.reset".into(),
                message: "\"sros2\" limits resets to the participants DDS Security lets write the reset's requests: set ros.adapter.security_enclave to the adapter's SROS2 enclave (a directory of the keystore's enclaves/)".into(),
            })
        }
        "sros2" => {}
        other => {
            return Err(out_of_range(
                "ros.adapter.reset",
                format!("{other:?}"),
                "\"disabled\" (nobody resets over ROS 2), \"sros2\" (the enclaves DDS Security grants the reset's requests, with ros.adapter.security_enclave) or \"unauthenticated\" (any participant of the DDS domain), each only while the robot stands still",
            ))
        }
    }
    if !a.security_enclave.is_empty() && !a.security_enclave.starts_with('/') {
        return Err(ConfigError::Invalid {
            key: "ros.adapter.security_enclave".into(),
            message: format!(
                "{:?} is not an absolute path: the enclave is read by a service whose working directory is not the config's",
                a.security_enclave
            ),
        });
    }
    Ok(())
}

/// Standstill, the stop path's checks and the stop's measurement.
fn validate_adapter_stops(a: &RawRosAdapter) -> Result<(), ConfigError> {
    range(
        "ros.adapter.reset_standstill_rad_s",
        a.reset_standstill_rad_s,
        0.001,
        1.0,
        "must be ≥ 0.001 and ≤ 1",
    )?;
    range(
        "ros.adapter.reset_standstill_s",
        a.reset_standstill_s,
        0.5,
        10.0,
        "must be ≥ 0.5 and ≤ 10",
    )?;
    range(
        "ros.adapter.arm_check_s",
        a.arm_check_s,
        0.5,
        60.0,
        "must be ≥ 0.5 and ≤ 60",
    )?;
    range(
        "ros.adapter.rearm_ms",
        a.rearm_ms,
        0.0,
        10_000.0,
        "must be ≥ 0 and ≤ 10000",
    )?;
    range(
        "ros.adapter.stop_speed_rad_s",
        a.stop_speed_rad_s,
        0.001,
        1.0,
        "must be ≥ 0.001 and ≤ 1",
    )?;
    range(
        "ros.adapter.stop_timeout_s",
        a.stop_timeout_s,
        0.1,
        30.0,
        "must be ≥ 0.1 and ≤ 30",
    )?;
    Ok(())
}
