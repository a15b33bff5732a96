//! What a robot tells the fleet: one JSON document, `faultmon/<robot>/state`, built from the
//! daemon's services (pure: every time is passed in), and its schema.
//!
//! The document is a *receipt*, not a safety signal: nothing on the robot reads it, and a view
//! that stops hearing it shows the robot UNKNOWN. Its schema is
//! `crates/faultmon-fleet/schema/state.schema.json` ([`SCHEMA`]), documented in
//! `docs/contract.md`; a test holds every published document to it.

use faultmon_client::contract::{cause, state, RosStatus, SafetyState, Status, MAX_WIRE_WHEELS};
use serde::{Deserialize, Serialize};

/// The schema's identifier, the document's `schema` field.
pub const SCHEMA_ID: &str = "faultmon.fleet.state/1";

/// The JSON Schema of the document (draft 2020-12).
pub const SCHEMA: &str = include_str!("../schema/state.schema.json");

/// The state the fleet sees. `NO_MONITOR`: the sidecar runs but hears no believable state
/// from the daemon (dead, hung, restarting): the robot does not move.
pub const NO_MONITOR: &str = "NO_MONITOR";

/// One robot's state as published.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// [`SCHEMA_ID`].
    pub schema: String,
    /// The robot's name (`robot.name`, else the host's).
    pub robot: String,
    /// Counts the sidecar's publications (a restarted sidecar starts again at 1; set when
    /// it is published).
    pub seq: u64,
    /// "OK", "FAULT", "STALE" or "NO_MONITOR".
    pub state: String,
    /// The safety state's cause bits by name (`fault-wheel`, `pose-stale`, …), sources aside.
    pub causes: Vec<String>,
    /// Which source the fault is attributed to: "encoders", "localization", "imu",
    /// "ambiguous", or null.
    pub attribution: Option<String>,
    /// The wheel the wheel test isolated, by the config's name, or null.
    pub wheel: Option<String>,
    /// That wheel's estimated scale error ε̂ (−0.1: 10 % short), or null.
    pub epsilon: Option<f64>,
    /// The smallest probability of the paper's test in the last state, or null.
    pub min_probability: Option<f64>,
    /// When this state began (UNIX ms; the sidecar's first sight of it if it began before;
    /// causes that change within the state do not move it).
    pub since_unix_ms: u64,
    /// A FAULT is latched until someone resets it at the robot.
    pub latched: bool,
    /// Resets the daemon acted on since it started.
    pub resets: u64,
    /// The last stop's time to standstill where `faultmon-ros` measured it (s), or null.
    pub last_stop_time_s: Option<f64>,
    /// The config's fingerprint (`faultmon_config::Config::fingerprint`: `fnv1a64:` and 16
    /// hex digits of its effective TOML), as every flight recording's metadata carries it.
    pub config_hash: String,
    /// The config's tuning provenance: its `# faultmon-lab tune:` line, or null.
    pub tuning: Option<String>,
    /// When this document was published (UNIX ms).
    pub published_unix_ms: u64,
}

/// What the report says about the daemon, the parts that make a change worth publishing at
/// once (the rest waits for the next interval).
#[derive(Debug, Clone, PartialEq)]
pub struct Headline {
    state: String,
    causes: Vec<String>,
    attribution: Option<String>,
    wheel: Option<String>,
}

impl Report {
    /// The parts of the report whose change is news.
    pub fn headline(&self) -> Headline {
        Headline {
            state: self.state.clone(),
            causes: self.causes.clone(),
            attribution: self.attribution.clone(),
            wheel: self.wheel.clone(),
        }
    }
}

/// What the sidecar knows about the daemon at one instant.
#[derive(Debug, Clone, Copy, Default)]
pub struct Seen<'a> {
    /// The newest safety state, if the safety client believes it now (fresh, established).
    pub safety: Option<SafetyState>,
    /// The newest status.
    pub status: Option<Status>,
    /// The ROS 2 adapter's newest status, on a robot that runs it.
    pub ros: Option<RosStatus>,
    /// The config's wheel names, in wire order.
    pub wheels: &'a [String],
}

/// The config's identity: its fingerprint and tuning provenance.
#[derive(Debug, Clone, PartialEq)]
pub struct Provenance {
    /// `fnv1a64:<hex>`.
    pub config_hash: String,
    /// The `# faultmon-lab tune:` line, without the `# `.
    pub tuning: Option<String>,
}

impl Provenance {
    /// Of a config with its file's text (the tuning line is a comment).
    pub fn of(fingerprint: String, text: &[u8]) -> Provenance {
        let tuning = String::from_utf8_lossy(text)
            .lines()
            .find_map(|l| l.strip_prefix("# faultmon-lab tune:"))
            .map(|rest| format!("faultmon-lab tune:{rest}"));
        Provenance {
            config_hash: fingerprint,
            tuning,
        }
    }
}

/// The name of a source bit (`SOURCE_*`), as the document says it.
fn attribution_of(c: u32) -> Option<String> {
    [
        (cause::SOURCE_ENCODERS, "encoders"),
        (cause::SOURCE_LOCALIZATION, "localization"),
        (cause::SOURCE_IMU, "imu"),
        (cause::SOURCE_AMBIGUOUS, "ambiguous"),
    ]
    .iter()
    .find(|(bit, _)| c & bit != 0)
    .map(|(_, n)| (*n).to_string())
}

/// Builds the state's report parts that depend on the daemon (the rest is the sidecar's).
pub fn state_of(seen: &Seen<'_>) -> (String, Vec<String>, Option<String>) {
    match seen.safety {
        None => (NO_MONITOR.to_string(), Vec::new(), None),
        Some(s) => {
            let own = s.cause & !(cause::SOURCES | cause::RESET_ACK);
            let causes = if own == 0 {
                Vec::new()
            } else {
                cause::names(own, ",")
                    .split(',')
                    .map(str::to_string)
                    .collect()
            };
            (
                state::name(s.state).to_string(),
                causes,
                attribution_of(s.cause),
            )
        }
    }
}

/// The isolated wheel and its ε̂, from the status (null when none is isolated).
pub fn wheel_of(seen: &Seen<'_>) -> (Option<String>, Option<f64>) {
    let Some(st) = seen.status else {
        return (None, None);
    };
    let Ok(i) = usize::try_from(st.isolated_wheel) else {
        return (None, None);
    };
    if i >= MAX_WIRE_WHEELS {
        return (None, None);
    }
    let name = seen
        .wheels
        .get(i)
        .cloned()
        .unwrap_or_else(|| format!("wheel {i}"));
    let eps = st.wheel_scale_error[i];
    (Some(name), eps.is_finite().then_some(eps))
}

/// The finite numbers only: JSON has no NaN.
fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// Keeps the report between publications: its `since`.
#[derive(Debug, Clone)]
pub struct Reporter {
    robot: String,
    provenance: Provenance,
    current: Option<(Headline, u64)>,
}

impl Reporter {
    /// For this robot and config.
    pub fn new(robot: String, provenance: Provenance) -> Reporter {
        Reporter {
            robot,
            provenance,
            current: None,
        }
    }

    /// The report at `now_unix_ms`, and whether its headline changed since the last one.
    pub fn report(&mut self, seen: &Seen<'_>, now_unix_ms: u64) -> (Report, bool) {
        let (state, causes, attribution) = state_of(seen);
        let (wheel, epsilon) = wheel_of(seen);
        let headline = Headline {
            state: state.clone(),
            causes: causes.clone(),
            attribution: attribution.clone(),
            wheel: wheel.clone(),
        };
        // News: any change of the headline. `since`: when the state itself last changed (a
        // FAULT whose causes grow is still the same stop).
        let changed = self.current.as_ref().is_none_or(|(h, _)| *h != headline);
        let since = match &self.current {
            Some((h, t)) if h.state == headline.state => *t,
            _ => now_unix_ms,
        };
        if changed {
            self.current = Some((headline, since));
        }
        let report = Report {
            schema: SCHEMA_ID.to_string(),
            robot: self.robot.clone(),
            seq: 0,
            latched: state == state::name(state::FAULT),
            state,
            causes,
            attribution,
            wheel,
            epsilon,
            min_probability: seen.safety.and_then(|s| finite(s.min_probability)),
            since_unix_ms: since,
            resets: seen.status.map_or(0, |s| {
                s.counters[faultmon_client::contract::counter::RESETS]
            }),
            last_stop_time_s: seen
                .ros
                .and_then(|r| (r.stops > 0).then_some(r.last_stop_time_s))
                .and_then(finite),
            config_hash: self.provenance.config_hash.clone(),
            tuning: self.provenance.tuning.clone(),
            published_unix_ms: now_unix_ms,
        };
        (report, changed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn safety(st: u32, c: u32) -> SafetyState {
        SafetyState {
            stamp_ns: 1,
            seq: 1,
            input_stamp_ns: 1,
            state: st,
            cause: c,
            min_probability: f64::NAN,
        }
    }

    #[test]
    fn a_wheel_fault_names_its_wheel_source_and_epsilon_and_no_state_is_no_monitor() {
        let wheels = vec!["left".to_string(), "right".to_string()];
        let mut status = Status {
            stamp_ns: 0,
            seq: 0,
            state: 0,
            cause: 0,
            n: 0,
            mean: [0.0; 3],
            p_paper: [0.0; 3],
            p_window: [0.0; 3],
            cusum: [0.0; 3],
            wheel_scale_error: [0.0; MAX_WIRE_WHEELS],
            wheel_z: [0.0; MAX_WIRE_WHEELS],
            isolated_wheel: 1,
            wheel_count: 2,
            encoder_rate_hz: 0.0,
            pose_rate_hz: 0.0,
            last_reset_stamp_ns: 0,
            counters: [0; faultmon_client::contract::STATUS_COUNTERS],
            last_observation_ns: 0,
            no_evidence_reason: 0,
            _reserved: 0,
        };
        status.wheel_scale_error[1] = -0.2;
        status.counters[faultmon_client::contract::counter::RESETS] = 3;
        let seen = Seen {
            safety: Some(safety(
                state::FAULT,
                cause::FAULT_WHEEL | cause::SOURCE_ENCODERS | cause::RESET_ACK,
            )),
            status: Some(status),
            ros: None,
            wheels: &wheels,
        };
        let p = Provenance::of(
            "fnv1a64:0123456789abcdef".into(),
            b"# faultmon-lab tune: 4 session(s)\n[robot]\n",
        );
        assert_eq!(p.tuning.as_deref(), Some("faultmon-lab tune: 4 session(s)"));
        let mut r = Reporter::new("r1".into(), p);
        let (rep, changed) = r.report(&seen, 1000);
        assert!(changed && rep.latched);
        assert_eq!(rep.state, "FAULT");
        assert_eq!(rep.causes, vec!["wheel".to_string()]);
        assert_eq!(rep.attribution.as_deref(), Some("encoders"));
        assert_eq!(rep.wheel.as_deref(), Some("right"));
        assert_eq!(rep.epsilon, Some(-0.2));
        assert_eq!(rep.min_probability, None, "NaN is not JSON");
        assert_eq!(rep.resets, 3);
        // The same headline later: not news, since kept.
        let (rep2, changed) = r.report(&seen, 2000);
        assert!(!changed);
        assert_eq!(rep2.since_unix_ms, 1000);
        // More causes in the same FAULT: news, the same since.
        let more = Seen {
            safety: Some(safety(state::FAULT, cause::FAULT_WHEEL | cause::FAULT_X)),
            ..seen
        };
        let (rep2b, changed) = r.report(&more, 2500);
        assert!(changed);
        assert_eq!(rep2b.since_unix_ms, 1000);
        // No believable state: NO_MONITOR, news.
        let (rep3, changed) = r.report(
            &Seen {
                safety: None,
                ..seen
            },
            3000,
        );
        assert!(changed && !rep3.latched);
        assert_eq!(rep3.state, NO_MONITOR);
        assert_eq!(rep3.since_unix_ms, 3000);
        serde_json::to_string(&rep3).unwrap();
    }
}
