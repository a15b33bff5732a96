//! Whether a reset asked for over ROS 2 may go to the daemon.
//!
//! A reset releases a latched FAULT: on a network anyone can join, that is the most dangerous
//! word there is. So resets over ROS 2 are off unless the owner turns them on
//! (`ros.adapter.reset`), and even then a reset acts only while the robot stands still (every
//! wheel slower than `reset_standstill_rad_s` for `reset_standstill_s`, from the wheels' own
//! bound writer): a reset permits a restart, it must never be one (ISO 13849-1's manual reset).
//! The shared-memory reset (`faultmon reset`, on the robot, as its user) is unaffected.
//!
//! Pure: the caller passes the forwarded wheel samples and the time.

use faultmon_contract::MAX_WIRE_WHEELS;

/// `ros.adapter.reset`: who may reset over ROS 2.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Authorization {
    /// Nobody: every request is answered `success: false`.
    Disabled,
    /// The participants DDS Security admits as writers of the reset's requests: authenticated
    /// by the identity CA, granted by permissions the permissions CA signed (`sros2`; DDS
    /// refuses the others before the adapter hears them).
    Sros2,
    /// Any participant of the DDS domain (the owner's explicit choice; WARN on /diagnostics
    /// for as long as it runs).
    Unauthenticated,
}

impl Authorization {
    /// From the config's value (validated there).
    pub fn from_config(v: &str) -> Authorization {
        match v {
            "unauthenticated" => Authorization::Unauthenticated,
            "sros2" => Authorization::Sros2,
            _ => Authorization::Disabled,
        }
    }

    /// Its name in logs and diagnostics.
    pub fn name(self) -> &'static str {
        match self {
            Authorization::Disabled => "disabled",
            Authorization::Sros2 => "sros2",
            Authorization::Unauthenticated => "unauthenticated",
        }
    }
}

/// The fastest wheel between two samples of cumulative angles `dt_s` apart: (index, rad/s).
/// NaN is never slow: it counts as infinitely fast. Shared with the stop meter
/// ([`crate::stop_path::StopMeter`]), so that "still" means one thing.
pub(crate) fn fastest_wheel(before: &[f64], after: &[f64], dt_s: f64) -> (usize, f64) {
    let mut fastest = (0, 0.0f64);
    for (i, (a0, a)) in before.iter().zip(after).enumerate() {
        let v = ((a - a0) / dt_s).abs();
        let v = if v.is_nan() { f64::INFINITY } else { v };
        if v > fastest.1 || i == 0 {
            fastest = (i, v);
        }
    }
    fastest
}

/// What the wheels say about standing still.
#[derive(Clone, Debug)]
pub struct Standstill {
    speed_rad_s: f64,
    hold_ns: u64,
    fresh_ns: u64,
    last: Option<(u64, [f64; MAX_WIRE_WHEELS])>,
    wheels: usize,
    /// The stamp from which every wheel has been slower than the speed.
    still_since: Option<u64>,
    /// The fastest wheel of the last interval (index, rad/s).
    fastest: (usize, f64),
}

impl Standstill {
    /// Still = every wheel below `speed_rad_s` for `hold_ns`, the last sample at most
    /// `fresh_ns` old.
    pub fn new(speed_rad_s: f64, hold_ns: u64, fresh_ns: u64) -> Self {
        Standstill {
            speed_rad_s,
            hold_ns,
            fresh_ns,
            last: None,
            wheels: 0,
            still_since: None,
            fastest: (0, 0.0),
        }
    }

    /// A forwarded wheel sample: cumulative angles (rad) stamped `t` (ns).
    pub fn observe(&mut self, t: u64, angles: &[f64]) {
        let n = angles.len().min(MAX_WIRE_WHEELS);
        let mut a = [0.0; MAX_WIRE_WHEELS];
        a[..n].copy_from_slice(&angles[..n]);
        if let Some((t0, a0)) = self.last {
            if t > t0 && n == self.wheels {
                let fastest = fastest_wheel(&a0[..n], &a[..n], (t - t0) as f64 * 1e-9);
                self.fastest = fastest;
                if fastest.1 < self.speed_rad_s {
                    self.still_since.get_or_insert(t0);
                } else {
                    self.still_since = None;
                }
            } else if t <= t0 {
                return;
            } else {
                self.still_since = None;
            }
        }
        self.last = Some((t, a));
        self.wheels = n;
    }

    /// Forgets everything (the wheels' writer changed, or their samples stopped).
    pub fn clear(&mut self) {
        self.last = None;
        self.still_since = None;
    }

    /// `Ok` when the robot has stood still long enough at `now`, else why not.
    pub fn check(&self, now: u64, wheel_names: &[String]) -> Result<(), String> {
        let Some((t, _)) = self.last else {
            return Err("no wheel speeds: the robot is not known to stand still".into());
        };
        let age = now.saturating_sub(t);
        if age > self.fresh_ns {
            return Err(format!(
                "the last wheel sample is {:.2} s old: the robot is not known to stand still",
                age as f64 * 1e-9
            ));
        }
        match self.still_since {
            Some(s) if t.saturating_sub(s) >= self.hold_ns => Ok(()),
            Some(s) => Err(format!(
                "the robot has stood still for {:.2} s of the {:.2} s a reset needs",
                t.saturating_sub(s) as f64 * 1e-9,
                self.hold_ns as f64 * 1e-9
            )),
            None => Err(format!(
                "the robot is moving (wheel {} at {:.3} rad/s, a reset needs every wheel below {} rad/s for {:.2} s)",
                wheel_names
                    .get(self.fastest.0)
                    .map_or("?", |s| s.as_str()),
                self.fastest.1,
                self.speed_rad_s,
                self.hold_ns as f64 * 1e-9
            )),
        }
    }
}

/// Whether a ROS 2 reset request may go to the daemon now; `Err` is the reply's message.
pub fn decide(
    auth: Authorization,
    still: &Standstill,
    wheels_in_conflict: bool,
    now: u64,
    wheel_names: &[String],
) -> Result<(), String> {
    if auth == Authorization::Disabled {
        return Err("resets over ROS 2 are disabled on this robot (ros.adapter.reset = \"disabled\"); reset on the robot: `faultmon reset`".into());
    }
    if wheels_in_conflict {
        return Err("refused: the wheels' topic has more than one writer, so the robot is not known to stand still".into());
    }
    still
        .check(now, wheel_names)
        .map_err(|why| format!("refused: {why}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn names() -> Vec<String> {
        vec!["left".into(), "right".into()]
    }

    fn still() -> Standstill {
        Standstill::new(0.05, 1000 * MS, 200 * MS)
    }

    #[test]
    fn disabled_refuses_whatever_the_wheels_say() {
        let mut s = still();
        for k in 0..200 {
            s.observe(k * 10 * MS, &[1.0, 1.0]);
        }
        let r = decide(Authorization::Disabled, &s, false, 1990 * MS, &names());
        assert!(r.unwrap_err().contains("faultmon reset"));
        assert!(decide(
            Authorization::Unauthenticated,
            &s,
            false,
            1990 * MS,
            &names()
        )
        .is_ok());
    }

    #[test]
    fn a_reset_needs_a_full_second_of_standstill_and_fresh_wheels() {
        let mut s = still();
        let n = names();
        let a = Authorization::Unauthenticated;
        assert!(decide(a, &s, false, 0, &n)
            .unwrap_err()
            .contains("no wheel"));
        // Moving: 1 rad/s on the right wheel.
        for k in 0..100u64 {
            s.observe(k * 10 * MS, &[0.0, k as f64 * 0.01]);
        }
        let e = decide(a, &s, false, 990 * MS, &n).unwrap_err();
        assert!(e.contains("moving") && e.contains("right"), "{e}");
        // Stopped from 990 ms: after 500 ms not yet, after 1 s yes.
        for k in 100..150u64 {
            s.observe(k * 10 * MS, &[0.0, 0.99]);
        }
        assert!(decide(a, &s, false, 1490 * MS, &n)
            .unwrap_err()
            .contains("stood still"));
        for k in 150..200u64 {
            s.observe(k * 10 * MS, &[0.0, 0.99]);
        }
        assert!(decide(a, &s, false, 1990 * MS, &n).is_ok());
        // Stale wheels, or a conflict on them: refused.
        assert!(decide(a, &s, false, 2500 * MS, &n)
            .unwrap_err()
            .contains("old"));
        assert!(decide(a, &s, true, 1990 * MS, &n)
            .unwrap_err()
            .contains("more than one writer"));
        // A creep of 0.06 rad/s is motion.
        s.observe(2000 * MS, &[0.0, 0.99 + 0.0006]);
        assert!(decide(a, &s, false, 2000 * MS, &n).is_err());
    }

    #[test]
    fn nan_speeds_are_never_standstill() {
        let mut s = still();
        for k in 0..200u64 {
            s.observe(k * 10 * MS, &[f64::NAN, 0.0]);
        }
        assert!(s.check(1990 * MS, &names()).is_err());
    }
}
