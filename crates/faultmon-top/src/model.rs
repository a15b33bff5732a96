//! What `faultmon-top` knows: the newest safety state (judged as a motor controller judges it),
//! status and telemetry, the counters' rates between the last two statuses, the last
//! transitions, and the operator's prompt. Pure: every time is passed in, so the view can be
//! tested from a synthetic dashboard.

use faultmon_contract::{
    cause, counter, state, GyroBiasStatus, HeadingStatus, RecorderStatus, RosStatus, SafetyState,
    Status, Telemetry, STATUS_COUNTERS,
};
use std::collections::VecDeque;

/// Transitions kept for the list.
pub const TRANSITIONS: usize = 32;

/// One change of what a motor controller would see.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    /// When `top` saw it (its clock, ns).
    pub at_ns: u64,
    /// What it became: a state name with its cause, or "NO MONITOR".
    pub what: String,
}

/// The operator's interaction.
#[derive(Clone, Debug, PartialEq)]
pub enum Prompt {
    /// Nothing asked.
    None,
    /// `r` was pressed: waiting for `y` / `n`.
    ConfirmReset,
    /// A reset request was sent; waiting for the daemon's confirmation.
    ResetSent,
    /// A one-line message (the reset's outcome).
    Message(String),
}

/// Counters per second between the last two statuses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rates {
    /// Per counter, per second.
    pub per_s: [f64; STATUS_COUNTERS],
}

/// The dashboard's state.
#[derive(Clone, Debug)]
pub struct Dashboard {
    /// The config's wheel names, in the wire order.
    pub wheel_names: Vec<String>,
    /// A safety state older than this is no news (ns).
    pub timeout_ns: u64,
    /// When `top` started (ns).
    pub started_ns: u64,
    /// The newest safety state received.
    pub safety: Option<SafetyState>,
    /// Whether it is believable now (fresh, not from the future, established publisher).
    pub live: bool,
    /// The newest status and when it was received.
    pub status: Option<(Status, u64)>,
    /// The newest telemetry.
    pub telemetry: Option<Telemetry>,
    /// The flight recorder's newest counters.
    pub recorder: Option<RecorderStatus>,
    /// The heading test's newest diagnostics (shown when an IMU is configured).
    pub heading: Option<HeadingStatus>,
    /// The gyro bias with its uncertainty (beside the heading diagnostics).
    pub gyro_bias: Option<GyroBiasStatus>,
    /// `faultmon-ros`'s newest status (the stop path, stops, resets over ROS 2) and when it was
    /// received; `None` on a robot without the adapter.
    pub ros: Option<(RosStatus, u64)>,
    /// Counter rates between the last two statuses.
    pub rates: Option<Rates>,
    /// The last transitions, newest last.
    pub transitions: VecDeque<Transition>,
    /// `p`: the display is frozen (the services are still read).
    pub paused: bool,
    /// The operator's prompt.
    pub prompt: Prompt,
    last_seen: Option<(bool, u32, u32)>,
}

impl Dashboard {
    /// An empty dashboard for a robot with these wheels.
    pub fn new(wheel_names: Vec<String>, timeout_ns: u64, now_ns: u64) -> Dashboard {
        Dashboard {
            wheel_names,
            timeout_ns,
            started_ns: now_ns,
            safety: None,
            live: false,
            status: None,
            telemetry: None,
            recorder: None,
            heading: None,
            gyro_bias: None,
            ros: None,
            rates: None,
            transitions: VecDeque::with_capacity(TRANSITIONS),
            paused: false,
            prompt: Prompt::None,
            last_seen: None,
        }
    }

    /// The safety client's view at `now`: the newest state received and whether it is live.
    pub fn on_safety(&mut self, newest: Option<SafetyState>, live: bool, now_ns: u64) {
        self.safety = newest;
        self.live = live && newest.is_some();
        let seen = match newest {
            Some(s) if self.live => (true, s.state, s.cause & !cause::RESET_ACK),
            _ => (false, 0, 0),
        };
        // Before anything was seen, "no monitor" is only news once the timeout has passed.
        let waiting = self.last_seen.is_none()
            && !seen.0
            && now_ns.saturating_sub(self.started_ns) < self.timeout_ns;
        if self.last_seen != Some(seen) && !waiting {
            let what = if seen.0 {
                let c = seen.2;
                format!(
                    "{}{}",
                    state::name(seen.1),
                    if c == 0 {
                        String::new()
                    } else {
                        format!(" [{}]", cause::names(c, ", "))
                    }
                )
            } else {
                "NO MONITOR".to_string()
            };
            if self.transitions.len() == TRANSITIONS {
                self.transitions.pop_front();
            }
            self.transitions.push_back(Transition {
                at_ns: now_ns,
                what,
            });
            self.last_seen = Some(seen);
        }
    }

    /// A status arrived at `now`.
    pub fn on_status(&mut self, s: Status, now_ns: u64) {
        if let Some((prev, _)) = &self.status {
            let dt = s.stamp_ns.saturating_sub(prev.stamp_ns) as f64 * 1e-9;
            if dt > 0.0 && s.seq > prev.seq {
                let mut per_s = [0.0; STATUS_COUNTERS];
                for (k, r) in per_s.iter_mut().enumerate() {
                    *r = s.counters[k].saturating_sub(prev.counters[k]) as f64 / dt;
                }
                self.rates = Some(Rates { per_s });
            }
        }
        self.status = Some((s, now_ns));
    }

    /// A telemetry sample arrived.
    pub fn on_telemetry(&mut self, t: Telemetry) {
        self.telemetry = Some(t);
    }

    /// The heading test's diagnostics arrived.
    pub fn on_heading(&mut self, h: HeadingStatus) {
        self.heading = Some(h);
    }

    /// The gyro bias arrived.
    pub fn on_gyro_bias(&mut self, b: GyroBiasStatus) {
        self.gyro_bias = Some(b);
    }

    /// Whether the daemon has an IMU (the dashboard then has a line for it).
    pub fn has_imu(&self) -> bool {
        self.heading.is_some_and(|h| h.configured == 1)
    }

    /// `faultmon-ros`'s status arrived at `now`.
    pub fn on_ros(&mut self, r: RosStatus, now_ns: u64) {
        self.ros = Some((r, now_ns));
    }

    /// The flight recorder's counters arrived.
    pub fn on_recorder(&mut self, r: RecorderStatus) {
        self.recorder = Some(r);
    }

    /// Age of the newest status at `now` (ns), `None` without one.
    pub fn status_age_ns(&self, now_ns: u64) -> Option<u64> {
        self.status
            .as_ref()
            .map(|(_, at)| now_ns.saturating_sub(*at))
    }

    /// Whether the status is silent: none yet, or older than the timeout (at least 3 status
    /// intervals of 100 ms, so one late status does not blink).
    pub fn status_stale(&self, now_ns: u64) -> bool {
        self.status_age_ns(now_ns)
            .is_none_or(|a| a > self.timeout_ns.max(300_000_000))
    }

    /// The rate of one counter, 0 before two statuses.
    pub fn rate(&self, k: usize) -> f64 {
        self.rates.map_or(0.0, |r| r.per_s[k])
    }

    /// The rates of the counters shown as "lost", "rejected", "merged", "restarts".
    pub fn losses(&self) -> [(&'static str, f64); 4] {
        [
            (
                "lost",
                self.rate(counter::ENCODER_LOST) + self.rate(counter::POSE_LOST),
            ),
            (
                "rejected",
                self.rate(counter::ENCODER_REJECTED) + self.rate(counter::POSE_REJECTED),
            ),
            ("merged", self.rate(counter::POSE_REPEATS)),
            ("restarts", self.rate(counter::RESTARTS)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn st(s: u32, c: u32) -> SafetyState {
        SafetyState {
            stamp_ns: 0,
            seq: 0,
            input_stamp_ns: 0,
            state: s,
            cause: c,
            min_probability: 1.0,
        }
    }

    #[test]
    fn transitions_record_changes_of_what_a_controller_sees() {
        let ms = 1_000_000;
        let mut d = Dashboard::new(vec![], 100 * ms, 0);
        d.on_safety(None, false, 50 * ms);
        assert!(d.transitions.is_empty(), "no news yet within the timeout");
        d.on_safety(Some(st(state::OK, 0)), true, 60 * ms);
        d.on_safety(Some(st(state::OK, cause::RESET_ACK)), true, 70 * ms);
        d.on_safety(Some(st(state::FAULT, cause::FAULT_WHEEL)), true, 80 * ms);
        d.on_safety(Some(st(state::FAULT, cause::FAULT_WHEEL)), false, 90 * ms);
        let what: Vec<_> = d.transitions.iter().map(|t| t.what.as_str()).collect();
        assert_eq!(what, ["OK", "FAULT [wheel]", "NO MONITOR"]);
        for k in 0..100 {
            d.on_safety(Some(st(state::STALE, (k % 2) as u32)), true, (100 + k) * ms);
        }
        assert_eq!(d.transitions.len(), TRANSITIONS);
    }
}
