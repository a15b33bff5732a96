//! `[fleet]` and `robot.name`: what `faultmon-fleet` needs to join the fleet's zenoh network.

use super::*;
use crate::raw::RawFleet;

/// The characters a robot's name may hold: it is one chunk of a zenoh key
/// (`faultmon/<robot>/state`), where `/`, `*`, `$`, `?` and `#` mean something.
pub(crate) const ROBOT_NAME: &str = "empty (the host's name), or 1 to 64 letters, digits, - and _";

/// Whether `name` is a robot name (the host's name is made one by [`crate::Config::robot_name`]).
pub fn is_robot_name(name: &str) -> bool {
    (1..=64).contains(&name.len())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

pub(crate) fn validate_robot_name(name: &str) -> Result<String, ConfigError> {
    if name.is_empty() || is_robot_name(name) {
        Ok(name.to_string())
    } else {
        Err(out_of_range("robot.name", format!("{name:?}"), ROBOT_NAME))
    }
}

/// The endpoint forms the sidecar can use: TCP always, TLS where the build has it.
pub(crate) const ENDPOINT: &str = "a list of zenoh endpoints: tcp/HOST:PORT or tls/HOST:PORT";

fn endpoints(key: &str, list: &[String]) -> Result<(), ConfigError> {
    for e in list {
        let ok = e
            .strip_prefix("tcp/")
            .or_else(|| e.strip_prefix("tls/"))
            .and_then(|rest| rest.rsplit_once(':'))
            .is_some_and(|(host, port)| {
                !host.is_empty()
                    && !host.chars().any(|c| c.is_whitespace() || c.is_control())
                    && port.parse::<u16>().is_ok()
            });
        if !ok {
            return Err(out_of_range(key, format!("{e:?}"), ENDPOINT));
        }
    }
    Ok(())
}

pub(crate) fn validate_fleet(f: &RawFleet) -> Result<RawFleet, ConfigError> {
    if !matches!(f.mode.as_str(), "client" | "peer") {
        return Err(out_of_range(
            "fleet.mode",
            format!("{:?}", f.mode),
            "\"client\" | \"peer\"",
        ));
    }
    endpoints("fleet.connect", &f.connect)?;
    endpoints("fleet.listen", &f.listen)?;
    if !f.zenoh_config.is_empty() && !f.zenoh_config.starts_with('/') {
        return Err(out_of_range(
            "fleet.zenoh_config",
            format!("{:?}", f.zenoh_config),
            "empty, or an absolute path",
        ));
    }
    if !(500..=60_000).contains(&f.lease_ms) {
        return Err(out_of_range(
            "fleet.lease_ms",
            f.lease_ms,
            "integer 500 to 60000",
        ));
    }
    if !(f.publish_interval_s.is_finite() && (0.1..=60.0).contains(&f.publish_interval_s)) {
        return Err(out_of_range(
            "fleet.publish_interval_s",
            f.publish_interval_s,
            "≥ 0.1 and ≤ 60",
        ));
    }
    if !(f.state_timeout_ms.is_finite() && (10.0..=10_000.0).contains(&f.state_timeout_ms)) {
        return Err(out_of_range(
            "fleet.state_timeout_ms",
            f.state_timeout_ms,
            "≥ 10 and ≤ 10000",
        ));
    }
    if !(4096..=1 << 30).contains(&f.max_stop_bytes) {
        return Err(out_of_range(
            "fleet.max_stop_bytes",
            f.max_stop_bytes,
            "integer 4096 to 1073741824",
        ));
    }
    if !(1..=600).contains(&f.stop_queries_per_min) {
        return Err(out_of_range(
            "fleet.stop_queries_per_min",
            f.stop_queries_per_min,
            "integer 1 to 600",
        ));
    }
    Ok(f.clone())
}
