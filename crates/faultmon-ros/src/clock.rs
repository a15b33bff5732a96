//! ROS header stamps onto the contract's clock. A ROS 2 robot stamps its messages on the ROS
//! clock — the system clock (CLOCK_REALTIME) unless `use_sim_time` — while the contract's stamps
//! are CLOCK_MONOTONIC. The offset between the two is measured at every message (both clocks read
//! back to back by the caller), so the mapping follows NTP's slewing; a change of the offset
//! larger than the step tolerance is a step of the system clock (NTP, an operator): reported, and
//! the mapping re-based on the new offset. Pure: the clocks are read by the caller.

/// What a new reading of the two clocks showed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClockEvent {
    /// The first reading.
    Started,
    /// The offset moved within the tolerance (slewing, jitter).
    Steady,
    /// The system clock stepped by this much (ns, signed).
    Step(i64),
}

/// The offset system clock − monotonic clock, as last measured.
#[derive(Clone, Copy, Debug)]
pub struct ClockMap {
    offset_ns: Option<i128>,
    step_ns: i128,
    steps: u64,
}

impl ClockMap {
    /// A map that calls a change of the offset larger than `step_ns` a step.
    pub fn new(step_ns: u64) -> Self {
        ClockMap {
            offset_ns: None,
            step_ns: i128::from(step_ns),
            steps: 0,
        }
    }

    /// Records a reading of both clocks (ns), taken back to back.
    pub fn observe(&mut self, realtime_ns: u64, monotonic_ns: u64) -> ClockEvent {
        let offset = i128::from(realtime_ns) - i128::from(monotonic_ns);
        let event = match self.offset_ns {
            None => ClockEvent::Started,
            Some(old) if (offset - old).abs() > self.step_ns => {
                self.steps += 1;
                ClockEvent::Step(i64::try_from(offset - old).unwrap_or(i64::MAX))
            }
            Some(_) => ClockEvent::Steady,
        };
        self.offset_ns = Some(offset);
        event
    }

    /// A system-clock stamp on the monotonic clock; `None` before the first reading or when it
    /// would fall before the monotonic clock's zero.
    pub fn to_monotonic(&self, realtime_stamp_ns: u64) -> Option<u64> {
        let m = i128::from(realtime_stamp_ns) - self.offset_ns?;
        u64::try_from(m).ok()
    }

    /// Steps seen so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_with_the_offset_and_rebases_on_a_step() {
        let mut c = ClockMap::new(50_000_000);
        assert_eq!(c.to_monotonic(5), None);
        assert_eq!(c.observe(1_000_000_000_000, 1_000), ClockEvent::Started);
        assert_eq!(c.to_monotonic(1_000_000_000_500), Some(1_500));
        // Slewing by a microsecond is not a step.
        assert_eq!(
            c.observe(1_000_000_001_000 + 1_000, 2_000),
            ClockEvent::Steady
        );
        // +10 s.
        let e = c.observe(1_010_000_002_000, 3_000);
        assert!(
            matches!(e, ClockEvent::Step(s) if (s - 10_000_000_000).abs() < 10_000),
            "{e:?}"
        );
        assert_eq!(c.steps(), 1);
        // A stamp taken after the step maps continuously.
        assert_eq!(c.to_monotonic(1_010_000_002_000), Some(3_000));
        // Before zero: none.
        assert_eq!(c.to_monotonic(0), None);
    }
}
