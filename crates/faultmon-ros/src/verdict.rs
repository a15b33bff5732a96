//! What the adapter says on the ROS 2 side, from what the daemon said: the twist_mux lock and
//! the `/diagnostics` status. Pure: the caller gives the newest state, its judgment
//! ([`faultmon_client::SafetyClient::motion_allowed`]) and the counters.

use crate::inputs::{Stream, StreamCounters};
use crate::reset_gate::Authorization;
use faultmon_contract::{cause, counter, evidence, state, SafetyState, Status};
use faultmon_ros_map::msgs::{diagnostic_level, DiagnosticStatus, KeyValue};

/// The lock's value: `true` (locked) unless the daemon's fresh state allows motion.
pub fn locked(motion_allowed: bool) -> bool {
    !motion_allowed
}

/// The level and one-line message for a state.
pub fn level(latest: Option<&SafetyState>, motion_allowed: bool, live: bool) -> (u8, String) {
    let Some(s) = latest else {
        return (
            diagnostic_level::STALE,
            "no safety state from the daemon: is faultmon running on this domain? (locked)".into(),
        );
    };
    if !live {
        return (
            diagnostic_level::STALE,
            "the daemon's safety state is not fresh: it is dead, blocked or restarting (locked)"
                .into(),
        );
    }
    let causes = cause::names(s.cause, ", ");
    match s.state {
        state::FAULT => (
            diagnostic_level::ERROR,
            format!("FAULT: {causes} (locked until a reset)"),
        ),
        state::OK if motion_allowed && s.cause & cause::WARNING != 0 => (
            diagnostic_level::WARN,
            "OK with a warning: a detector is close to its threshold".into(),
        ),
        state::OK if motion_allowed => (diagnostic_level::OK, "OK: the motion adds up".into()),
        state::OK => (
            diagnostic_level::STALE,
            "OK from a publisher not yet established (locked)".into(),
        ),
        _ => (diagnostic_level::STALE, format!("STALE: {causes} (locked)")),
    }
}

/// What the graph says beside the daemon: who writes where, who may reset.
#[derive(Clone, Copy, Debug)]
pub struct Graph<'a> {
    /// Each problem of the graph, one line each (a quantity with more than one writer, a
    /// foreign writer on the adapter's own topic, pose writers of another type).
    pub problems: &'a [String],
    /// Who may reset over ROS 2.
    pub resets: Authorization,
    /// The stop path's key-values (armed, the last stop, the re-arm).
    pub values: &'a [(String, String)],
}

/// The level and message with the graph's word: a problem of the graph is ERROR whatever the
/// daemon says (its inputs or its lock are not the robot's alone); resets open to anyone are a
/// WARN on an otherwise OK robot.
pub fn graph_level(base: (u8, String), g: &Graph) -> (u8, String) {
    if !g.problems.is_empty() {
        return (
            diagnostic_level::ERROR,
            format!("graph: {} ({})", g.problems.join("; "), base.1),
        );
    }
    if g.resets == Authorization::Unauthenticated && base.0 == diagnostic_level::OK {
        return (
            diagnostic_level::WARN,
            format!(
                "{}; resets over ROS 2 are open to any participant (ros.adapter.reset = \"unauthenticated\")",
                base.1
            ),
        );
    }
    base
}

/// The diagnostics status: the level, and the details as key-values.
#[allow(clippy::too_many_arguments)]
pub fn diagnostics(
    hardware_id: &str,
    latest: Option<&SafetyState>,
    status: Option<&Status>,
    motion_allowed: bool,
    live: bool,
    graph: &Graph,
    counters: &[StreamCounters; 3],
    clock_steps: u64,
) -> DiagnosticStatus {
    let (lvl, message) = graph_level(level(latest, motion_allowed, live), graph);
    let mut values = Vec::with_capacity(16);
    let mut kv = |k: &str, v: String| {
        values.push(KeyValue {
            key: k.into(),
            value: v,
        })
    };
    kv("locked", locked(motion_allowed).to_string());
    kv("resets_over_ros", graph.resets.name().into());
    for (k, v) in graph.values {
        kv(k, v.clone());
    }
    kv(
        "graph",
        if graph.problems.is_empty() {
            "one writer per quantity; the lock is faultmon-ros's alone".into()
        } else {
            graph.problems.join("; ")
        },
    );
    if let Some(s) = latest {
        kv("state", state::name(s.state).into());
        kv("causes", cause::names(s.cause, ", "));
        let source = s.cause & cause::SOURCES;
        kv(
            "attribution",
            if source == 0 {
                "none".into()
            } else {
                cause::names(source, ", ")
            },
        );
        kv("min_probability", format!("{:.3e}", s.min_probability));
    }
    if let Some(st) = status {
        let n = st.wheel_count as usize;
        if st.isolated_wheel >= 0 && (st.isolated_wheel as usize) < n {
            let w = st.isolated_wheel as usize;
            kv("wheel", w.to_string());
            kv("wheel_eps_hat", format!("{:+.3}", st.wheel_scale_error[w]));
        } else {
            kv("wheel", "none".into());
        }
        kv("encoder_rate_hz", format!("{:.1}", st.encoder_rate_hz));
        kv("pose_rate_hz", format!("{:.1}", st.pose_rate_hz));
        let c = &st.counters;
        kv(
            "daemon_rejected",
            format!(
                "encoders {}, poses {}, future stamps {}, seq {}",
                c[counter::ENCODER_REJECTED],
                c[counter::POSE_REJECTED],
                c[counter::FUTURE_STAMPS],
                c[counter::SEQ_REJECTED]
            ),
        );
        if st.cause & cause::NO_EVIDENCE != 0 {
            kv(
                "no_evidence_reason",
                evidence::name(st.no_evidence_reason).into(),
            );
        }
    }
    for s in [Stream::Wheels, Stream::Pose, Stream::Imu] {
        let c = &counters[s as usize];
        kv(
            &format!("{}_messages", s.name()),
            format!(
                "{} received, {} forwarded, {} dropped (future {}, old {}, bad stamp {}, invalid {}, writers {}, other joints {})",
                c.received,
                c.forwarded,
                c.dropped(),
                c.future,
                c.old,
                c.bad_stamp,
                c.invalid,
                c.writers,
                c.other_joints
            ),
        );
    }
    kv("system_clock_steps", clock_steps.to_string());
    DiagnosticStatus {
        level: lvl,
        name: "faultmon: motion consistency".into(),
        message,
        hardware_id: hardware_id.into(),
        values,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn st(state: u32, cause: u32) -> SafetyState {
        SafetyState {
            stamp_ns: 1,
            seq: 1,
            input_stamp_ns: 1,
            state,
            cause,
            min_probability: 1.0,
        }
    }

    #[test]
    fn only_a_fresh_ok_that_the_client_allows_unlocks() {
        assert!(!locked(true));
        assert!(locked(false));
        assert_eq!(level(None, false, false).0, diagnostic_level::STALE);
        let ok = st(state::OK, 0);
        assert_eq!(level(Some(&ok), true, true).0, diagnostic_level::OK);
        assert_eq!(level(Some(&ok), false, false).0, diagnostic_level::STALE);
        let warn = st(state::OK, cause::WARNING);
        assert_eq!(level(Some(&warn), true, true).0, diagnostic_level::WARN);
        let fault = st(state::FAULT, cause::FAULT_WHEEL | cause::SOURCE_ENCODERS);
        let (l, m) = level(Some(&fault), false, true);
        assert_eq!(l, diagnostic_level::ERROR);
        assert!(m.contains("FAULT"), "{m}");
        let g = Graph {
            problems: &[],
            resets: Authorization::Disabled,
            values: &[],
        };
        let d = diagnostics(
            "x",
            Some(&fault),
            None,
            false,
            true,
            &g,
            &Default::default(),
            0,
        );
        assert!(
            d.values
                .iter()
                .any(|k| k.key == "attribution" && k.value.contains("encoders")),
            "{d:?}"
        );
    }

    #[test]
    fn a_problem_of_the_graph_is_an_error_and_open_resets_a_warning() {
        let ok = st(state::OK, 0);
        let problems = vec!["/faultmon/lock: written by another participant (x)".to_string()];
        let g = Graph {
            problems: &problems,
            resets: Authorization::Disabled,
            values: &[],
        };
        let d = diagnostics("x", Some(&ok), None, true, true, &g, &Default::default(), 0);
        assert_eq!(d.level, diagnostic_level::ERROR);
        assert!(d.message.contains("/faultmon/lock"), "{}", d.message);
        // Beats STALE too.
        let d = diagnostics("x", None, None, false, false, &g, &Default::default(), 0);
        assert_eq!(d.level, diagnostic_level::ERROR);
        let open = Graph {
            problems: &[],
            resets: Authorization::Unauthenticated,
            values: &[],
        };
        let d = diagnostics(
            "x",
            Some(&ok),
            None,
            true,
            true,
            &open,
            &Default::default(),
            0,
        );
        assert_eq!(d.level, diagnostic_level::WARN);
        // A FAULT stays an ERROR; a STALE stays STALE.
        let fault = st(state::FAULT, cause::FAULT_WHEEL);
        let d = diagnostics(
            "x",
            Some(&fault),
            None,
            false,
            true,
            &open,
            &Default::default(),
            0,
        );
        assert_eq!(d.level, diagnostic_level::ERROR);
    }
}
