//! What the adapter tells the robot over shared memory about the ROS 2 side: one
//! `faultmon.RosStatus.v1` ([`RosStatus`]) on the status service's name + `/ros`, published on
//! every change and at the diagnostics' period. The daemon's flight recorder keeps each one in
//! the black box (so a stop's time and distance and every reset request over ROS 2, with its
//! caller, are in the recording), `faultmon-top` shows the newest. Pure: the loop hands in the
//! facts and the time; [`Report::due`] says whether to publish.

use crate::graph::Guid;
use faultmon_contract::{ros_flag, ros_reset, RosStatus};

/// The newest status and when it was last published.
pub struct Report {
    status: RosStatus,
    published: Option<RosStatus>,
    next_due: u64,
    period_ns: u64,
}

impl Report {
    /// Published at least every `period_ns`.
    pub fn new(period_ns: u64) -> Report {
        Report {
            status: RosStatus::default(),
            published: None,
            next_due: 0,
            period_ns,
        }
    }

    /// The status as it stands.
    pub fn status(&self) -> &RosStatus {
        &self.status
    }

    /// Sets the flags and the first problem.
    pub fn set_state(&mut self, flags: u32, problem: Option<&str>) {
        self.status.flags = flags;
        self.status.set_problem(problem.unwrap_or(""));
    }

    /// The stop meter's facts: the running or last stop's start, the last stop completed, and
    /// the counts.
    pub fn set_stops(&mut self, started_ns: u64, last: Option<(f64, f64)>, counts: (u64, u64)) {
        let s = &mut self.status;
        s.stop_started_ns = started_ns;
        (s.last_stop_time_s, s.last_stop_distance_m) = last.unwrap_or((f64::NAN, f64::NAN));
        (s.stops, s.stops_overdue) = counts;
    }

    /// A reset request arrived at `now` from `caller`, with this outcome so far (refused or
    /// asked).
    pub fn reset_requested(&mut self, now: u64, caller: Guid, outcome: u32) {
        let s = &mut self.status;
        s.resets_requested += 1;
        s.last_reset_at_ns = now;
        s.last_reset_caller = caller.0;
        s.last_reset_outcome = outcome;
    }

    /// The daemon answered the requests passed to it.
    pub fn reset_answered(&mut self, confirmed: bool) {
        let s = &mut self.status;
        if confirmed {
            s.resets_confirmed += 1;
            s.last_reset_outcome = ros_reset::CONFIRMED;
        } else {
            s.last_reset_outcome = ros_reset::UNCONFIRMED;
        }
    }

    /// The status to publish at `now`, stamped and numbered, when it changed or is due (every
    /// request counts as a change: each is published, so each reaches the black box).
    pub fn due(&mut self, now: u64) -> Option<RosStatus> {
        let unchanged = self.published.is_some_and(|p| same(&p, &self.status));
        if unchanged && now < self.next_due {
            return None;
        }
        self.status.stamp_ns = now;
        self.status.seq = self.status.seq.wrapping_add(1);
        self.published = Some(self.status);
        self.next_due = now + self.period_ns;
        Some(self.status)
    }
}

/// Equal but for the stamp and seq, NaN included (an absent stop is NaN and must not count as a
/// change each time).
fn same(a: &RosStatus, b: &RosStatus) -> bool {
    let f = |x: f64, y: f64| x.to_bits() == y.to_bits();
    a.flags == b.flags
        && a.last_reset_outcome == b.last_reset_outcome
        && a.stop_started_ns == b.stop_started_ns
        && f(a.last_stop_time_s, b.last_stop_time_s)
        && f(a.last_stop_distance_m, b.last_stop_distance_m)
        && a.stops == b.stops
        && a.stops_overdue == b.stops_overdue
        && a.resets_requested == b.resets_requested
        && a.resets_confirmed == b.resets_confirmed
        && a.last_reset_at_ns == b.last_reset_at_ns
        && a.last_reset_caller == b.last_reset_caller
        && a.problem == b.problem
}

/// The flags of what the loop knows.
#[allow(clippy::too_many_arguments)]
pub fn flags(
    allowed: bool,
    armed: bool,
    arm_required: bool,
    rearm_hold: bool,
    stopping: bool,
    overdue: bool,
    conflict: bool,
    foreign: bool,
    unauthenticated: bool,
    hears_itself: bool,
) -> u32 {
    [
        (allowed, ros_flag::MOTION_ALLOWED),
        (armed, ros_flag::ARMED),
        (arm_required, ros_flag::ARM_REQUIRED),
        (rearm_hold, ros_flag::REARM_HOLD),
        (stopping, ros_flag::STOPPING),
        (overdue, ros_flag::STOP_OVERDUE),
        (conflict, ros_flag::INPUT_CONFLICT),
        (foreign, ros_flag::FOREIGN_WRITER),
        (unauthenticated, ros_flag::RESET_UNAUTHENTICATED),
        (hears_itself, ros_flag::HEARS_ITSELF),
    ]
    .iter()
    .filter(|(on, _)| *on)
    .fold(0, |f, (_, b)| f | b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn published_on_change_and_when_due_not_otherwise() {
        let mut r = Report::new(1000);
        let first = r.due(10).expect("the first is always published");
        assert_eq!((first.seq, first.stamp_ns), (1, 10));
        assert!(r.due(20).is_none(), "nothing changed, not due");
        r.set_state(ros_flag::ARMED, None);
        let s = r.due(30).expect("a change is published at once");
        assert_eq!((s.seq, s.flags), (2, ros_flag::ARMED));
        assert!(r.due(40).is_none());
        assert_eq!(r.due(1031).map(|s| s.seq), Some(3), "due after the period");
    }

    #[test]
    fn every_request_is_a_publication_with_its_caller() {
        let mut r = Report::new(1_000_000);
        r.due(0);
        let (a, b) = (Guid([1; 16]), Guid([2; 16]));
        r.reset_requested(5, a, ros_reset::REFUSED);
        let s1 = r.due(5).expect("published");
        r.reset_requested(6, b, ros_reset::REFUSED);
        let s2 = r
            .due(6)
            .expect("the second request too, though its outcome is the same");
        assert_eq!((s1.resets_requested, s1.last_reset_caller), (1, [1; 16]));
        assert_eq!((s2.resets_requested, s2.last_reset_caller), (2, [2; 16]));
        r.reset_answered(true);
        assert_eq!(r.due(7).map(|s| s.resets_confirmed), Some(1));
    }

    #[test]
    fn an_absent_stop_is_no_change() {
        let mut r = Report::new(1_000_000);
        r.set_stops(0, None, (0, 0));
        r.due(0);
        r.set_stops(0, None, (0, 0));
        assert!(r.due(1).is_none());
        r.set_stops(100, Some((0.2, 0.05)), (1, 0));
        let s = r.due(2).expect("a stop completed");
        assert_eq!((s.last_stop_time_s, s.stops), (0.2, 1));
    }

    #[test]
    fn a_long_problem_is_cut_at_a_character() {
        let mut r = Report::new(1);
        let long = "é".repeat(200);
        r.set_state(0, Some(&long));
        let p = r.status().problem();
        assert!(p.len() <= faultmon_contract::ROS_PROBLEM_BYTES && p.chars().all(|c| c == 'é'));
        assert_eq!(p.chars().count(), 128);
    }
}
