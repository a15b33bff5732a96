//! The stop path behind the lock, checked rather than hoped for: is twist_mux wired so that
//! faultmon's word stops the base (armed), does a reset only permit the next command (re-arm),
//! and how long did each stop take (measured).
//!
//! - **Armed.** A twist_mux lock blocks only inputs of a priority strictly below its own, a lock
//!   with `timeout: 0` never expires, an input at 255 can never be locked, and anything that
//!   writes the base's command topic beside twist_mux goes around it. [`check`] turns
//!   twist_mux's own parameters (read over the ROS 2 parameter services) and the writers of the
//!   base's command topic into the rules that fail.
//! - **Re-arm.** After a reset, [`Rearm`] holds the stop until every velocity command input has
//!   been zero or silent for `rearm_ms`: a reset permits a restart, it never is one.
//! - **Measured.** [`StopMeter`] times each stop from the first state that disallows motion to
//!   the first wheel sample with every wheel below `stop_speed_rad_s`, and adds up the distance
//!   the wheels rolled meanwhile.
//!
//! Pure: the caller passes the parameters, the writers, the samples and the time.

use crate::graph::Guid;
use faultmon_contract::MAX_WIRE_WHEELS;

/// One entry of twist_mux's `topics` or `locks`.
#[derive(Clone, Debug, PartialEq)]
pub struct Entry {
    /// The entry's name (`topics.<name>.…`).
    pub name: String,
    /// Its topic.
    pub topic: String,
    /// Its timeout (s).
    pub timeout_s: f64,
    /// Its priority (0–255).
    pub priority: i64,
}

/// twist_mux's configuration as its parameters say.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MuxParams {
    /// `topics.*`: the velocity command inputs.
    pub inputs: Vec<Entry>,
    /// `locks.*`.
    pub locks: Vec<Entry>,
}

/// A parameter's value, as far as twist_mux's are concerned.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A string.
    Text(String),
    /// An integer.
    Int(i64),
    /// A double.
    Double(f64),
    /// Anything else (or not set).
    Other,
}

impl MuxParams {
    /// From the `(name, value)` pairs `GetParameters` returned for `ListParameters`' names;
    /// entries missing a topic are left out (twist_mux ignores them too).
    pub fn from_parameters(params: &[(String, Value)]) -> MuxParams {
        let mut m = MuxParams::default();
        for (section, list) in [("topics.", &mut m.inputs), ("locks.", &mut m.locks)] {
            let mut names: Vec<&str> = params
                .iter()
                .filter_map(|(n, _)| n.strip_prefix(section)?.split('.').next())
                .collect();
            names.sort_unstable();
            names.dedup();
            for name in names {
                let get = |key: &str| {
                    params
                        .iter()
                        .find(|(n, _)| *n == format!("{section}{name}.{key}"))
                        .map(|(_, v)| v)
                };
                let Some(Value::Text(topic)) = get("topic") else {
                    continue;
                };
                let timeout_s = match get("timeout") {
                    Some(Value::Double(d)) => *d,
                    Some(Value::Int(i)) => *i as f64,
                    _ => f64::NAN,
                };
                let priority = match get("priority") {
                    Some(Value::Int(i)) => *i,
                    Some(Value::Double(d)) => *d as i64,
                    _ => -1,
                };
                list.push(Entry {
                    name: name.to_string(),
                    topic: absolute(topic),
                    timeout_s,
                    priority,
                });
            }
        }
        m
    }
}

/// twist_mux's topics are relative to its namespace; faultmon's are absolute.
fn absolute(t: &str) -> String {
    if t.starts_with('/') {
        t.to_string()
    } else {
        format!("/{t}")
    }
}

/// The longest lock timeout that still stops a robot whose adapter died in time (s).
pub const MAX_LOCK_TIMEOUT_S: f64 = 0.5;

/// The rules the wiring breaks (empty: armed). `base_writers`: the writers of the base's
/// command topic other than this adapter, from discovery.
pub fn check(
    mux: &MuxParams,
    lock_topic: &str,
    stop_topic: &str,
    base_topic: &str,
    base_writers: &[Guid],
) -> Vec<String> {
    let mut failed = Vec::new();
    let lock = mux.locks.iter().find(|l| l.topic == lock_topic);
    let stop = mux.inputs.iter().find(|i| i.topic == stop_topic);
    match lock {
        None => failed.push(format!(
            "faultmon's lock {lock_topic} is not among twist_mux's locks ({})",
            list(&mux.locks)
        )),
        Some(l) => {
            if !(l.timeout_s > 0.0 && l.timeout_s <= MAX_LOCK_TIMEOUT_S) {
                failed.push(format!(
                    "the lock's timeout is {} s: it must be > 0 (0 never expires: a dead adapter would leave the robot unlocked) and ≤ {MAX_LOCK_TIMEOUT_S} s",
                    l.timeout_s
                ));
            }
            for i in &mux.inputs {
                if i.topic != stop_topic && i.priority >= l.priority {
                    failed.push(format!(
                        "input {} ({}) has priority {}, not below the lock's {}: a lock blocks only inputs of a strictly lower priority",
                        i.name, i.topic, i.priority, l.priority
                    ));
                }
            }
        }
    }
    match stop {
        None => failed.push(format!(
            "faultmon's stop topic {stop_topic} is not among twist_mux's inputs ({})",
            list(&mux.inputs)
        )),
        Some(s) => {
            if let Some(other) = mux
                .inputs
                .iter()
                .find(|i| i.topic != stop_topic && i.priority >= s.priority)
            {
                failed.push(format!(
                    "the stop topic's priority {} is not above input {}'s {}",
                    s.priority, other.name, other.priority
                ));
            }
            if let Some(l) = lock {
                if s.priority < l.priority {
                    failed.push(format!(
                        "the stop topic's priority {} is below the lock's {}: the lock would block faultmon's own zeros",
                        s.priority, l.priority
                    ));
                }
            }
        }
    }
    match base_writers.len() {
        1 => {}
        0 => failed.push(format!(
            "nobody writes the base's command topic {base_topic}: twist_mux's output is not there"
        )),
        n => {
            let w: Vec<String> = base_writers.iter().map(|g| g.to_string()).collect();
            failed.push(format!(
                "{n} writers publish to the base's command topic {base_topic} ({}): one goes around twist_mux",
                w.join(", ")
            ));
        }
    }
    failed
}

fn list(e: &[Entry]) -> String {
    if e.is_empty() {
        return "none".into();
    }
    e.iter()
        .map(|x| format!("{} {} p{}", x.name, x.topic, x.priority))
        .collect::<Vec<_>>()
        .join(", ")
}

/// After a reset: the stop is held until every command input has been zero or silent for
/// `rearm_ns`.
#[derive(Clone, Debug)]
pub struct Rearm {
    rearm_ns: u64,
    holding: bool,
    last_nonzero_ns: u64,
}

impl Rearm {
    /// Holds for `rearm_ns` of command silence after each reset.
    pub fn new(rearm_ns: u64) -> Self {
        Rearm {
            rearm_ns,
            holding: false,
            last_nonzero_ns: 0,
        }
    }

    /// A reset acted at `now`.
    pub fn reset(&mut self, _now: u64) {
        self.holding = true;
    }

    /// A velocity command arrived at `now`.
    pub fn command(&mut self, now: u64, nonzero: bool) {
        if nonzero {
            self.last_nonzero_ns = now;
        }
    }

    /// Whether the stop is held at `now`; `ok`: the monitor allows motion.
    pub fn holding(&mut self, now: u64, ok: bool) -> bool {
        if self.holding && ok && now.saturating_sub(self.last_nonzero_ns) >= self.rearm_ns {
            self.holding = false;
        }
        self.holding
    }

    /// Since when commands have been zero or silent (ns), while holding.
    pub fn quiet_for(&self, now: u64) -> Option<u64> {
        self.holding
            .then(|| now.saturating_sub(self.last_nonzero_ns))
    }
}

/// One stop, measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stop {
    /// From the first state that disallowed motion to the first sample with every wheel still
    /// (s).
    pub time_s: f64,
    /// What the wheels rolled meanwhile (m, the mean over the wheels).
    pub distance_m: f64,
}

/// Times the stops.
#[derive(Clone, Debug)]
pub struct StopMeter {
    speed_rad_s: f64,
    radius_m: Vec<f64>,
    timeout_ns: u64,
    last_sample: Option<(u64, [f64; MAX_WIRE_WHEELS])>,
    /// The running stop: when it began, and the distance so far.
    running: Option<(u64, f64)>,
    /// The last stop completed.
    pub last: Option<Stop>,
    /// Stops completed, and stops not complete within the timeout.
    pub counts: (u64, u64),
    /// When the running (or the last) stop began (0: none yet).
    pub started_ns: u64,
    overdue_counted: bool,
}

impl StopMeter {
    /// Still = every wheel below `speed_rad_s`; a stop not complete after `timeout_ns` is
    /// overdue.
    pub fn new(speed_rad_s: f64, radius_m: Vec<f64>, timeout_ns: u64) -> Self {
        StopMeter {
            speed_rad_s,
            radius_m,
            timeout_ns,
            last_sample: None,
            running: None,
            last: None,
            counts: (0, 0),
            started_ns: 0,
            overdue_counted: false,
        }
    }

    /// Motion became disallowed at `t` (the lock engaged): a stop begins.
    pub fn disallowed(&mut self, t: u64) {
        if self.running.is_none() {
            self.running = Some((t, 0.0));
            self.started_ns = t;
            self.overdue_counted = false;
        }
    }

    /// Whether a stop is running.
    pub fn running(&self) -> bool {
        self.running.is_some()
    }

    /// Motion is allowed again: a running stop is abandoned (not counted).
    pub fn allowed(&mut self) {
        self.running = None;
    }

    /// A wheel sample: cumulative angles (rad) stamped `t`. Returns the stop it completed.
    pub fn observe(&mut self, t: u64, angles: &[f64]) -> Option<Stop> {
        let n = angles.len().min(MAX_WIRE_WHEELS).min(self.radius_m.len());
        let mut a = [0.0; MAX_WIRE_WHEELS];
        a[..n].copy_from_slice(&angles[..n]);
        let prev = self.last_sample.replace((t, a));
        let (t0, a0) = prev?;
        if t <= t0 {
            return None;
        }
        let dt = (t - t0) as f64 * 1e-9;
        let (start, dist) = self.running.as_mut()?;
        let rolled: f64 = (0..n)
            .map(|i| (a[i] - a0[i]).abs() * self.radius_m[i])
            .sum::<f64>()
            / n.max(1) as f64;
        if rolled.is_finite() {
            *dist += rolled;
        }
        let still = crate::reset_gate::fastest_wheel(&a0[..n], &a[..n], dt).1 < self.speed_rad_s;
        if still && t >= *start {
            let stop = Stop {
                time_s: (t - *start) as f64 * 1e-9,
                distance_m: *dist,
            };
            self.running = None;
            self.last = Some(stop);
            self.counts.0 += 1;
            return Some(stop);
        }
        None
    }

    /// The running stop's age when it is past the timeout (s); counted once per stop.
    pub fn overdue(&mut self, now: u64) -> Option<f64> {
        let (start, _) = self.running?;
        let age = now.saturating_sub(start);
        if age > self.timeout_ns {
            if !self.overdue_counted {
                self.overdue_counted = true;
                self.counts.1 += 1;
            }
            Some(age as f64 * 1e-9)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn params(lock_p: i64, lock_t: f64, stop_p: i64, nav_p: i64) -> Vec<(String, Value)> {
        let t = |s: &str| Value::Text(s.into());
        vec![
            ("topics.navigation.topic".into(), t("cmd_vel_nav")),
            ("topics.navigation.timeout".into(), Value::Double(0.5)),
            ("topics.navigation.priority".into(), Value::Int(nav_p)),
            ("topics.faultmon.topic".into(), t("/faultmon/cmd_vel_stop")),
            ("topics.faultmon.timeout".into(), Value::Double(0.2)),
            ("topics.faultmon.priority".into(), Value::Int(stop_p)),
            ("locks.faultmon.topic".into(), t("/faultmon/lock")),
            ("locks.faultmon.timeout".into(), Value::Double(lock_t)),
            ("locks.faultmon.priority".into(), Value::Int(lock_p)),
            ("use_stamped".into(), Value::Other),
        ]
    }

    fn run(p: &[(String, Value)], writers: usize) -> Vec<String> {
        let m = MuxParams::from_parameters(p);
        let w: Vec<Guid> = (0..writers).map(|i| Guid([i as u8; 16])).collect();
        check(
            &m,
            "/faultmon/lock",
            "/faultmon/cmd_vel_stop",
            "/cmd_vel",
            &w,
        )
    }

    #[test]
    fn the_documented_wiring_is_armed_and_each_mistake_is_named() {
        assert!(run(&params(254, 0.2, 255, 10), 1).is_empty());
        let one = |p: Vec<(String, Value)>, w: usize, needle: &str| {
            let f = run(&p, w);
            assert!(
                f.iter().any(|r| r.contains(needle)),
                "{needle:?} not in {f:?}"
            );
        };
        // An input at the lock's priority is not locked (strictly lower only).
        one(params(100, 0.2, 255, 100), 1, "not below the lock's");
        one(params(254, 0.0, 255, 10), 1, "0 never expires");
        one(params(254, 1.0, 255, 10), 1, "≤ 0.5 s");
        one(params(254, 0.2, 200, 10), 1, "below the lock's");
        one(params(254, 0.2, 10, 10), 1, "not above input navigation");
        one(params(254, 0.2, 255, 10), 2, "goes around twist_mux");
        one(params(254, 0.2, 255, 10), 0, "nobody writes");
        let no_stop: Vec<_> = params(254, 0.2, 255, 10)
            .into_iter()
            .filter(|(n, _)| !n.starts_with("topics.faultmon"))
            .collect();
        one(no_stop, 1, "not among twist_mux's inputs");
        let no_lock: Vec<_> = params(254, 0.2, 255, 10)
            .into_iter()
            .filter(|(n, _)| !n.starts_with("locks."))
            .collect();
        one(no_lock, 1, "not among twist_mux's locks");
    }

    #[test]
    fn a_reset_holds_until_the_commands_have_been_quiet() {
        let mut r = Rearm::new(1000 * MS);
        assert!(!r.holding(0, true));
        r.command(100 * MS, true);
        r.reset(200 * MS);
        // Commands keep coming: held, OK or not.
        for k in 3..30u64 {
            r.command(k * 100 * MS, true);
            assert!(r.holding(k * 100 * MS, true));
        }
        // Zero commands after the last non-zero at 2.9 s: held until 3.9 s, released once OK.
        for k in 30..39u64 {
            r.command(k * 100 * MS, false);
            assert!(r.holding(k * 100 * MS, true));
        }
        assert!(r.holding(3900 * MS, false), "not OK: held");
        assert!(!r.holding(3900 * MS, true));
    }

    #[test]
    fn a_stop_is_timed_to_the_first_still_sample_with_its_distance() {
        let mut m = StopMeter::new(0.05, vec![0.1, 0.1], 2000 * MS);
        // 10 rad/s, 20 ms samples.
        let mut angle = 0.0;
        for k in 0..10u64 {
            angle += 0.2;
            assert_eq!(m.observe(k * 20 * MS, &[angle, angle]), None);
        }
        m.disallowed(190 * MS);
        // Decelerates over 5 samples, then still.
        let mut stop = None;
        for (i, v) in [8.0, 6.0, 4.0, 2.0, 0.0, 0.0].iter().enumerate() {
            angle += v * 0.02;
            stop = stop.or(m.observe(200 * MS + i as u64 * 20 * MS, &[angle, angle]));
        }
        let s = stop.expect("the stop completes");
        assert!((s.time_s - 0.09).abs() < 1e-6, "{s:?}");
        // 0.16 + 0.12 + 0.08 + 0.04 rad rolled after motion was disallowed, at 0.1 m.
        assert!(
            (s.distance_m - 0.1 * (0.16 + 0.12 + 0.08 + 0.04)).abs() < 1e-9,
            "{s:?}"
        );
        assert_eq!(m.counts, (1, 0));
        // A stop that never completes is overdue, counted once.
        m.disallowed(1000 * MS);
        for k in 0..10u64 {
            angle += 0.2;
            m.observe(1000 * MS + k * 20 * MS, &[angle, angle]);
        }
        assert_eq!(m.overdue(2500 * MS), None);
        assert!(m.overdue(3100 * MS).is_some());
        assert!(m.overdue(3200 * MS).is_some());
        assert_eq!(m.counts, (1, 1));
        // NaN is never still.
        let mut m = StopMeter::new(0.05, vec![0.1], 2000 * MS);
        m.observe(0, &[0.0]);
        m.disallowed(0);
        assert_eq!(m.observe(20 * MS, &[f64::NAN]), None);
    }
}
